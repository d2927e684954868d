//! `shiftsweep sweep` and `merge` as a user runs them: rows equal to
//! `simulate`, identical bytes for any thread count, shards that merge into the
//! unsharded file, resume after kill -9, and bad sweep files rejected.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use shiftsweep::sweep::SweepPlan;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shiftsweep"))
}

fn run(args: &[&str], threads: Option<usize>) -> Output {
    let mut c = bin();
    c.args(args);
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t.to_string());
    }
    c.output().expect("the binary runs")
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A 4×3×3 grid over the upshift timings and the clutch pressure (a model key).
const GRID: &str = include_str!("../data/small-grid.toml");

fn sweep(dir: &Path, spec: &Path, out: &str, extra: &[&str], threads: Option<usize>) -> PathBuf {
    let out = dir.join(out);
    let mut args = vec![
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    ok(&run(&args, threads));
    out
}

#[test]
fn rows_equal_simulate_runs() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "lhs.toml",
        &GRID.replace(
            "kind = \"grid\"\nlevels = [4, 3, 3]",
            "kind = \"lhs\"\nsamples = 4\nseed = 5",
        ),
    );
    // The output directory is created if missing.
    let out = sweep(dir.path(), &spec, "nested/dir/lhs.csv", &[], None);
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let plan = SweepPlan::load(&spec).unwrap();
    let mut n = 0;
    for line in lines {
        n += 1;
        let cells: Vec<&str> = line.split(',').collect();
        let mut args = vec![
            "simulate".to_string(),
            "--json".into(),
            "--precision".into(),
            "f32".into(),
        ];
        for (f, x) in plan.factors.iter().zip(&cells[1..4]) {
            args.push("--set".into());
            args.push(format!("{}={x}", f.key));
        }
        let o = bin().args(&args).output().unwrap();
        ok(&o);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["status"], cells[4]);
        for (name, cell) in header[5..].iter().zip(&cells[5..]) {
            let sim = v["responses"][*name].as_f64();
            let row = if cell.is_empty() {
                None
            } else {
                Some(cell.parse::<f64>().unwrap())
            };
            assert_eq!(sim, row, "{name} in `{line}`");
        }
    }
    assert_eq!(n, 4);
}

#[test]
fn identical_bytes_for_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "grid.toml", GRID);
    let files: Vec<Vec<u8>> = [1, 2, 7]
        .iter()
        .map(|&t| {
            let out = sweep(
                dir.path(),
                &spec,
                &format!("t{t}.csv"),
                &["--chunk", "5"],
                Some(t),
            );
            std::fs::read(out).unwrap()
        })
        .collect();
    assert_eq!(files[0], files[1]);
    assert_eq!(files[0], files[2]);
    let text = String::from_utf8(files[0].clone()).unwrap();
    assert_eq!(text.lines().count(), 1 + 36);
    // The lowest pressures cannot hold the clutch: those rows say so.
    assert!(text.lines().any(|l| l.contains(",no_lock,")), "{text}");
    // The meta file names the sweep, its hash, the backend and the throughput.
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("t1.csv.meta.json")).unwrap())
            .unwrap();
    assert_eq!(meta["spec"]["name"], "small-grid");
    assert_eq!(meta["spec"]["hash"].as_str().unwrap().len(), 64);
    assert_eq!(meta["backend"], "cpu");
    assert_eq!(meta["precision"], "f32");
    assert_eq!(meta["dt"], 1e-3);
    assert_eq!(meta["model"]["clutch.mu_static"], 0.1);
    assert!(meta["runs_per_s"].as_f64().unwrap() > 0.0);
    assert!(meta["wall_time_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn shards_merge_into_the_unsharded_file() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "grid.toml", GRID);
    let whole = std::fs::read(sweep(dir.path(), &spec, "whole.csv", &[], None)).unwrap();
    let parts: Vec<PathBuf> = (0..3)
        .map(|k| {
            sweep(
                dir.path(),
                &spec,
                &format!("part{k}.csv"),
                &["--shard", &format!("{k}/3")],
                None,
            )
        })
        .collect();
    let p: Vec<&str> = parts.iter().map(|p| p.to_str().unwrap()).collect();
    let merged = dir.path().join("merged.csv");
    ok(&run(
        &["merge", p[2], p[0], p[1], "--out", merged.to_str().unwrap()],
        None,
    ));
    assert_eq!(std::fs::read(&merged).unwrap(), whole);

    let fails = |args: &[&str], needle: &str| {
        let o = run(args, None);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    let out2 = dir.path().join("bad.csv");
    let o2 = out2.to_str().unwrap();
    fails(&["merge", p[0], p[1], "--out", o2], "missing");
    fails(
        &["merge", p[0], p[1], p[2], p[1], "--out", o2],
        "appears twice",
    );
    let other = write(
        dir.path(),
        "other.toml",
        &GRID.replace("small-grid", "other-grid"),
    );
    let q = sweep(dir.path(), &other, "other0.csv", &["--shard", "0/3"], None);
    fails(
        &["merge", q.to_str().unwrap(), p[1], p[2], "--out", o2],
        "different sweep files",
    );
    assert!(!out2.exists());
}

/// A sweep in the background, one thread, checkpointing every `chunk` runs.
fn spawn_sweep(spec: &Path, out: &Path, chunk: usize) -> std::process::Child {
    bin()
        .args([
            "sweep",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .args(["--chunk", &chunk.to_string()])
        .env("RAYON_NUM_THREADS", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// `sweep SPEC --out OUT --quiet --resume`.
fn resume(spec: &Path, out: &Path) -> Output {
    let args = [
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--resume",
    ];
    run(&args, None)
}

#[test]
fn killed_sweep_resumes_to_the_same_file() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "grid.toml",
        &GRID.replace("levels = [4, 3, 3]", "levels = [8, 4, 6]"),
    );
    let whole = std::fs::read(sweep(dir.path(), &spec, "whole.csv", &[], None)).unwrap();

    let out = dir.path().join("killed.csv");
    let partial = dir.path().join("killed.csv.partial");
    let mut child = spawn_sweep(&spec, &out, 8);
    // Wait until some chunks are on disk, then kill -9.
    crate::common::kill_after_rows(&mut child, &partial, 20);
    assert!(!out.exists(), "a killed sweep leaves only its partial file");
    let rows_before = std::fs::read_to_string(&partial).unwrap().lines().count();
    assert!(
        rows_before > 1 && rows_before < 1 + 192,
        "{rows_before} rows"
    );
    // A torn last line, as a kill during a write leaves it.
    use std::io::Write;
    std::fs::OpenOptions::new()
        .append(true)
        .open(&partial)
        .unwrap()
        .write_all(b"99,15.0,12")
        .unwrap();

    let o = resume(&spec, &out);
    ok(&o);
    assert_eq!(std::fs::read(&out).unwrap(), whole);
    assert!(!partial.exists());
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("killed.csv.meta.json")).unwrap())
            .unwrap();
    assert!(meta["computed_runs"].as_u64().unwrap() < 192, "{meta}");

    // Resuming a finished sweep changes nothing.
    let o = run(
        &[
            "sweep",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--resume",
        ],
        None,
    );
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("(0 computed)"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(std::fs::read(&out).unwrap(), whole);
}

#[test]
fn resume_refuses_another_sweeps_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "grid.toml", GRID);
    let out = dir.path().join("r.csv");
    // Leave a partial file behind by killing the first run at once.
    let mut child = spawn_sweep(&spec, &out, 1);
    let partial = dir.path().join("r.csv.partial");
    let start = Instant::now();
    while !dir.path().join("r.csv.partial.json").exists()
        && start.elapsed() < Duration::from_secs(30)
    {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(partial.exists());
    let changed = write(
        dir.path(),
        "grid.toml",
        &GRID.replace("high = 18.0", "high = 17.0"),
    );
    let o = resume(&changed, &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("cannot resume"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn assert_rejected(dir: &Path, name: &str, text: &str, needles: &[&str]) {
    let spec = write(dir, name, text);
    let out = dir.join(format!("{name}.csv"));
    let o = run(
        &[
            "sweep",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ],
        None,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{name}: {err}");
    assert!(
        err.contains(name),
        "{name}: the message names the file: {err}"
    );
    for n in needles {
        assert!(err.contains(n), "{name}: `{n}` not in: {err}");
    }
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|f| f.starts_with(&format!("{name}.csv")))
        .collect();
    assert!(left.is_empty(), "{name}: left {left:?}");
}

#[test]
fn bad_sweep_files_exit_2_naming_the_entry() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let grid = "kind = \"grid\"\nlevels = [4, 3, 3]";
    assert_rejected(
        d,
        "kind.toml",
        &GRID.replace(grid, "kind = \"factorial\""),
        &["factorial"],
    );
    assert_rejected(
        d,
        "key.toml",
        &GRID.replace("schedule.up.hyd.start", "schedule.up.hyd.begin"),
        &["factor 2", "schedule.up.hyd.begin", "did you mean"],
    );
    assert_rejected(
        d,
        "bounds.toml",
        &GRID.replace("high = 13.0", "high = 11.0"),
        &["factor 2", "`thb`", "low"],
    );
    assert_rejected(
        d,
        "length.toml",
        &GRID.replace(
            grid,
            "kind = \"table\"\npoints = [[15.0, 12.5, 1e6], [16.0, 12.5]]",
        ),
        &["points[1]", "2 values for 3 factors"],
    );
    assert_rejected(
        d,
        "outside.toml",
        &GRID.replace(grid, "kind = \"table\"\npoints = [[15.0, 14.5, 1e6]]"),
        &["points[0]", "thb = 14.5", "outside"],
    );
    assert_rejected(
        d,
        "empty.toml",
        &GRID.replace(grid, "kind = \"table\"\npoints = []"),
        &["no runs"],
    );
    assert_rejected(
        d,
        "lhs0.toml",
        &GRID.replace(grid, "kind = \"lhs\"\nsamples = 0"),
        &["no runs"],
    );
    assert_rejected(
        d,
        "unknown.toml",
        &GRID.replace("[model]", "colour = 3\n[model]"),
        &["colour"],
    );
    assert_rejected(
        d,
        "model.toml",
        &GRID.replace(
            "\"sim.t_end\" = 60",
            "\"sim.t_end\" = 60\n\"rotor.inertia\" = -1",
        ),
        &["[model]", "rotor.inertia"],
    );
    assert_rejected(
        d,
        "response.toml",
        &GRID.replace("\"up.lock_time\"", "\"up.lock_tim\""),
        &["responses", "did you mean `up.lock_time`"],
    );
    assert_rejected(d, "bbd.toml", &GRID.replace(grid, "kind = \"bbd\"\ncenter = 3").replace(
        "[[factor]]\nname = \"pmax\"\nkey = \"clutch.pressure_max\"\nlow = 1.5e5\nhigh = 1.2e6\n", ""),
        &["Box–Behnken", "3 to 7 factors"]);
}

#[test]
fn shipped_sweeps_are_valid() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let up = SweepPlan::load(&root.join("paper-upshift-bbd.toml")).unwrap();
    assert_eq!(up.runs(), 17);
    assert_eq!(up.points[1], vec![15.0, 12.5, 12.0]);
    assert_eq!(up.responses.len(), 8);
    let names = |p: &SweepPlan| {
        p.objectives
            .iter()
            .map(|o| o.name.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(names(&up), ["Ha", "Hb", "Ha-lift"]);
    assert_eq!(up.baseline, Some(vec![15.0, 12.0, 9.0]));
    let down = SweepPlan::load(&root.join("paper-downshift-bbd.toml")).unwrap();
    assert_eq!(down.runs(), 17);
    assert_eq!(down.points[0], vec![48.0, 40.5, 42.0]);
    assert_eq!(names(&down), ["La", "Lb"]);
    assert_eq!(down.baseline, Some(vec![45.0, 42.0, 42.0]));
    let robust = SweepPlan::load(&root.join("robust-upshift.toml")).unwrap();
    assert_eq!(robust.points, up.points);
    assert_eq!(robust.runs(), 17 * 256);
    assert_eq!(names(&robust), ["Ha"]);
    for grid in ["upshift-grid.toml", "downshift-grid.toml"] {
        let g = SweepPlan::load(&root.join(grid)).unwrap();
        assert_eq!(g.runs(), 32 * 32 * 32, "{grid}");
    }
}
