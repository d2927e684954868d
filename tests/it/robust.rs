//! Robust sweeps: the plan's draws and runs, and the per-point file.
use shiftsweep::sweep::SweepPlan;

const SWEEP: &str = r#"
name = "robust-test"
responses = ["up.engine_speed.overshoot"]
[[factor]]
name = "tha"
key = "schedule.up.fue2.start"
low = 15.0
high = 18.0
jitter_sd = 0.02
[design]
kind = "lhs"
samples = 4
seed = 1
[[uncertain]]
key = "clutch.pressure_max"
dist = "normal"
mean = 1.2e6
sd = 4.0e4
low = 1.05e6
high = 1.35e6
[robust]
samples = 32
seed = 7
"#;

/// Run p·M + d is design point p under draw d: the same draws at every
/// point (common random numbers), the factor jittered inside its range.
#[test]
fn runs_are_points_times_draws() {
    let plan = SweepPlan::parse(SWEEP, "robust.toml").unwrap();
    assert_eq!(plan.runs(), 4 * 32);
    assert_eq!(
        plan.run_columns(),
        ["point", "sample", "tha", "clutch.pressure_max"]
    );
    for d in 0..32 {
        let at = |p: usize| plan.row_values(p * 32 + d);
        for p in 0..4 {
            let (ids, v) = at(p);
            assert_eq!(ids, [p, d]);
            assert_eq!(v[1].to_bits(), at(0).1[1].to_bits());
            assert!((15.0..=18.0).contains(&v[0]));
            assert!((v[0] - plan.points[p][0]).abs() < 0.2);
            let params = plan.params(p * 32 + d).unwrap();
            assert_eq!(params.get("clutch.pressure_max"), Some(v[1]));
            assert_eq!(params.get("schedule.up.fue2.start"), Some(v[0]));
        }
    }
}

#[test]
fn a_sweep_file_carries_its_robust_design() {
    let plan = SweepPlan::parse(SWEEP, "robust.toml").unwrap();
    let r = plan.robust.as_ref().unwrap();
    assert_eq!((r.samples, r.draws.len(), r.draws[0].len()), (32, 32, 2));
    let e = SweepPlan::parse(
        &SWEEP.replace("dist = \"normal\"", "dist = \"gauss\""),
        "robust.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("robust.toml") && e.contains("[[uncertain]] 1"),
        "{e}"
    );
    let e = SweepPlan::parse(
        &SWEEP.replace("sd = 4.0e4\n", "sd = 4.0e4\nsigma = 1\n"),
        "robust.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("`sigma` is not a parameter of normal"), "{e}");
}

/// `sweep` on a robust file: FILE.samples.csv with every run (point-major),
/// and FILE.csv with one row per point whose mean and ok_fraction are those
/// of its samples; `--shard` is refused for now.
#[test]
fn a_robust_sweep_writes_samples_and_points() {
    use crate::common::{shiftsweep, stderr};
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("robust.toml");
    std::fs::write(&spec, SWEEP.replace("samples = 32", "samples = 6")).unwrap();
    let out = dir.path().join("r.csv");
    crate::common::on_cpu("sweep", &spec, "--out", &out);
    let samples = std::fs::read_to_string(dir.path().join("r.samples.csv")).unwrap();
    let rows: Vec<Vec<&str>> = samples
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 4 * 6);
    assert!(samples.starts_with(
        "run,point,sample,tha,clutch.pressure_max,status,up.engine_speed.overshoot\n"
    ));
    let points = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = points.lines().collect();
    assert_eq!(lines.len(), 1 + 4);
    assert!(lines[0].starts_with("run,tha,status,ok_fraction,up.engine_speed.overshoot.mean,"));
    for (p, line) in lines[1..].iter().enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let mine: Vec<&Vec<&str>> = rows.iter().filter(|r| r[1] == p.to_string()).collect();
        let ok: Vec<f64> = mine
            .iter()
            .filter(|r| r[5] == "ok")
            .map(|r| r[6].parse().unwrap())
            .collect();
        let fraction: f64 = cells[3].parse().unwrap();
        assert_eq!(fraction, ok.len() as f64 / 6.0, "{line}");
        if !ok.is_empty() {
            let mean: f64 = cells[4].parse().unwrap();
            let want = ok.iter().sum::<f64>() / ok.len() as f64;
            assert!((mean - want).abs() <= 1e-12 * want.abs(), "{line}");
        }
    }
    // Two shards (each a part of the samples), merged with the sweep file:
    // the same bytes as the whole sweep, both files.
    let mut parts = Vec::new();
    for k in 0..2 {
        let part = dir.path().join(format!("part-{k}.csv"));
        let o = shiftsweep(&[
            "sweep",
            spec.to_str().unwrap(),
            "--out",
            part.to_str().unwrap(),
            "--shard",
            &format!("{k}/2"),
            "--backend",
            "cpu",
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        parts.push(part.to_str().unwrap().to_string());
    }
    let merged = dir.path().join("merged.csv");
    let mut args: Vec<&str> = vec!["merge"];
    args.extend(parts.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap()]);
    let o = shiftsweep(&args);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--spec"), "{}", stderr(&o));
    // A sweep file edited since the parts ran: refused, nothing written.
    let edited = dir.path().join("edited.toml");
    let text = std::fs::read_to_string(&spec).unwrap();
    std::fs::write(&edited, format!("{text}\n# edited\n")).unwrap();
    let mut refused = args.clone();
    refused.extend(["--spec", edited.to_str().unwrap()]);
    let o = shiftsweep(&refused);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("hash differs"), "{}", stderr(&o));
    assert!(!dir.path().join("merged.samples.csv").exists());
    args.extend(["--spec", spec.to_str().unwrap()]);
    let o = shiftsweep(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&merged).unwrap(), points);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("merged.samples.csv")).unwrap(),
        samples
    );
}

/// A `times` entry: μ_s drawn as μ_d times a ratio ≥ 1 keeps μ_s ≥ μ_d in
/// every draw even where μ_d's range passes the default μ_s; a `times`
/// naming no earlier key is refused.
#[test]
fn a_ratio_keeps_the_static_friction_above_the_dynamic() {
    let text = SWEEP.replace(
        "[robust]",
        "[[uncertain]]\nkey = \"clutch.mu_dynamic\"\ndist = \"uniform\"\nlow = 0.08\nhigh = 0.2\n\
         [[uncertain]]\nkey = \"clutch.mu_static\"\ndist = \"uniform\"\nlow = 1.0\nhigh = 1.3\ntimes = \"clutch.mu_dynamic\"\n[robust]",
    );
    let plan = SweepPlan::parse(&text, "ratio.toml").unwrap();
    for run in 0..plan.runs() {
        let p = plan.params(run).unwrap();
        let (d, s) = (
            p.get("clutch.mu_dynamic").unwrap(),
            p.get("clutch.mu_static").unwrap(),
        );
        assert!(
            s >= d && s <= 1.3 * d + 1e-15,
            "run {run}: mu_s {s}, mu_d {d}"
        );
    }
    let e = SweepPlan::parse(
        &text.replace(
            "times = \"clutch.mu_dynamic\"",
            "times = \"clutch.mu_dynamc\"",
        ),
        "ratio.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("times = `clutch.mu_dynamc`"), "{e}");
}

/// Objectives name the per-point columns; a robust sweep's objective on a
/// raw response is refused with what to write instead.
#[test]
fn robust_objectives_name_statistics() {
    let with = |objective: &str| {
        SweepPlan::parse(
            &format!("{SWEEP}\n[[objective]]\nname = \"o\"\n{objective}\n"),
            "robust.toml",
        )
    };
    let plan = with(
        "minimize = [{ response = \"up.engine_speed.overshoot.p95\", scale = 1.0 }]\n\
         constraints = [\"ok_fraction >= 0.99\"]",
    )
    .unwrap();
    assert_eq!(plan.objectives[0].responses().len(), 2);
    let e = with("minimize = [{ response = \"up.engine_speed.overshoot\", scale = 1.0 }]")
        .unwrap_err()
        .to_string();
    assert!(e.contains("`up.engine_speed.overshoot.p95`"), "{e}");
    let e = with("minimize = [{ response = \"up.engine_speed.overshoot.p99\", scale = 1.0 }]")
        .unwrap_err()
        .to_string();
    assert!(e.contains("add it to [robust] statistics"), "{e}");
    let e = with("minimize = [{ response = \"up.lock_time.p95\", scale = 1.0 }]")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not among the sweep's `responses`"), "{e}");
}

/// The shipped robust sweep (M cut to 12 to keep the test short) through
/// `run`: the per-point surfaces, the robust optimum against the nominal one
/// under fresh draws, robust.csv and report.md agreeing to their six
/// digits, the ECDF pictures, and the robust optimum's p95 objective not
/// worse than the nominal one's beyond their paired standard error.
#[test]
fn run_sets_the_robust_optimum_against_the_nominal() {
    let dir = tempfile::tempdir().unwrap();
    let shipped = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/robust-upshift.toml"),
    )
    .unwrap();
    let spec = dir.path().join("robust-upshift.toml");
    std::fs::write(&spec, shipped.replace("samples = 256", "samples = 12")).unwrap();
    let out = dir.path().join("out");
    crate::common::on_cpu("run", &spec, "--out-dir", &out);
    let csv = std::fs::read_to_string(out.join("robust.csv")).unwrap();
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    let cell = |strategy: &str, quantity: &str| -> (f64, Option<f64>) {
        let line = csv
            .lines()
            .find(|l| l.starts_with(&format!("Ha,{strategy},{quantity},")))
            .unwrap_or_else(|| panic!("no {strategy} {quantity} in\n{csv}"));
        let c: Vec<&str> = line.split(',').collect();
        (c[3].parse().unwrap(), c[4].parse().ok())
    };
    // report.md's table: every number is robust.csv's to six digits.
    let six = |v: f64| shiftsweep::report::sig(v, 6);
    let table: Vec<Vec<String>> = report
        .lines()
        .skip_while(|l| !l.starts_with("### Ha"))
        .filter(|l| {
            l.starts_with("| nominal") || l.starts_with("| robust") || l.starts_with("| saving")
        })
        .map(|l| l.split('|').map(|c| c.trim().to_string()).collect())
        .collect();
    assert_eq!(table.len(), 3, "{report}");
    let columns = [
        "up.engine_speed.dip.p95",
        "up.rotor_speed.rise.p95",
        "up.friction_torque.rise.p95",
        "ok_fraction",
    ];
    for (row, strategy) in table.iter().zip(["nominal", "robust", "saving"]) {
        let (v, e) = cell(strategy, "value");
        let pm = |v: f64, e: Option<f64>| match e {
            Some(e) => format!("{} ± {}", six(v), six(e)),
            None => six(v),
        };
        assert!(
            row.contains(&pm(v, e)),
            "{strategy}: {row:?} lacks {}",
            pm(v, e)
        );
        for c in columns {
            if strategy == "saving" && c == "ok_fraction" {
                continue;
            }
            let (v, e) = cell(strategy, c);
            assert!(
                row.contains(&pm(v, e)),
                "{strategy} {c}: {row:?} lacks {}",
                pm(v, e)
            );
        }
    }
    // The robust optimum is not worse than the nominal one beyond the paired
    // standard error (three of them: a one-sided 0.1 % test).
    let (saving, se) = cell("saving", "value");
    assert!(saving >= -3.0 * se.unwrap(), "saving {saving} ± {se:?}");
    let (ok, _) = cell("robust", "ok_fraction");
    assert!(ok >= 0.99, "robust ok_fraction {ok}");
    for r in [
        "up.engine_speed.dip",
        "up.rotor_speed.rise",
        "up.friction_torque.rise",
    ] {
        let png = out.join(format!("plots/ecdf-Ha-{r}.png"));
        assert!(png.is_file(), "{}", png.display());
        assert!(
            report.contains(&format!("plots/ecdf-Ha-{r}.png")),
            "{report}"
        );
    }
    assert!(out.join("nominal/results.csv").is_file());
    assert!(out.join("results.samples.csv").is_file());
}

/// A robust sweep killed with SIGKILL mid-run resumes from its samples'
/// partial file to the bytes of the uninterrupted sweep, both files.
#[test]
fn a_killed_robust_sweep_resumes_to_the_same_files() {
    use crate::common::{shiftsweep, stderr};
    use std::process::{Command, Stdio};
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("robust.toml");
    std::fs::write(&spec, SWEEP.replace("samples = 32", "samples = 64")).unwrap();
    let spec = spec.to_str().unwrap();
    let sweep = |out: &str, resume: bool| {
        let mut args = vec!["sweep", spec, "--out", out, "--backend", "cpu", "--quiet"];
        if resume {
            args.push("--resume");
        }
        let o = shiftsweep(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    let whole = dir.path().join("whole.csv");
    sweep(whole.to_str().unwrap(), false);
    let out = dir.path().join("killed.csv");
    let partial = dir.path().join("killed.samples.csv.partial");
    let mut child = Command::new(env!("CARGO_BIN_EXE_shiftsweep"))
        .args(["sweep", spec, "--out", out.to_str().unwrap()])
        .args(["--backend", "cpu", "--quiet", "--chunk", "8"])
        .env("RAYON_NUM_THREADS", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    crate::common::kill_after_rows(&mut child, &partial, 20);
    let rows = std::fs::read_to_string(&partial).unwrap().lines().count();
    assert!(rows > 1 && rows < 1 + 4 * 64, "{rows} rows when killed");
    assert!(!out.exists(), "a killed sweep leaves only its partial file");
    sweep(out.to_str().unwrap(), true);
    for (a, b) in [
        ("whole.csv", "killed.csv"),
        ("whole.samples.csv", "killed.samples.csv"),
    ] {
        assert_eq!(
            std::fs::read(dir.path().join(a)).unwrap(),
            std::fs::read(dir.path().join(b)).unwrap(),
            "{a} and {b}"
        );
    }
}

/// `optimize` (on the surfaces and on the simulator), `map` and
/// `sensitivity` take a robust sweep and its per-point columns.
#[test]
fn downstream_commands_take_a_robust_sweep() {
    use crate::common::{shiftsweep, stderr};
    let dir = tempfile::tempdir().unwrap();
    let objective = "[[objective]]\nname = \"p95\"\nminimize = [{ response = \"up.engine_speed.overshoot.p95\", scale = 100.0 }]\nconstraints = [\"ok_fraction >= 0.5\"]\n";
    let small = SWEEP.replace("samples = 32", "samples = 4");
    let lhs = dir.path().join("lhs.toml");
    std::fs::write(
        &lhs,
        format!("{small}{objective}").replace("samples = 4\nseed = 1", "samples = 8\nseed = 1"),
    )
    .unwrap();
    let lhs = lhs.to_str().unwrap();
    let data = dir.path().join("lhs.csv");
    let data = data.to_str().unwrap();
    let o = shiftsweep(&["sweep", lhs, "--out", data, "--backend", "cpu", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for on in ["surrogate", "simulator"] {
        let o = shiftsweep(&[
            "optimize",
            lhs,
            "--data",
            data,
            "--objective",
            "p95",
            "--on",
            on,
            "--backend",
            "cpu",
            "--max-runs",
            "40",
            "--json",
        ]);
        assert!(o.status.success(), "{on}: {}", stderr(&o));
        let json = String::from_utf8_lossy(&o.stdout);
        assert!(
            json.contains("up.engine_speed.overshoot.p95"),
            "{on}: {json}"
        );
    }
    // A grid: its maps are of the per-point columns.
    let grid = dir.path().join("grid.toml");
    let grid_text = small
        .replace("kind = \"lhs\"\nsamples = 4\nseed = 1", "kind = \"grid\"\nlevels = 3")
        .replace(
            "[design]",
            "[[factor]]\nname = \"thb\"\nkey = \"schedule.up.hyd.start\"\nlow = 12.0\nhigh = 13.0\n\n[design]",
        );
    std::fs::write(&grid, &grid_text).unwrap();
    let maps = dir.path().join("maps");
    let o = shiftsweep(&[
        "map",
        grid.to_str().unwrap(),
        "--out-dir",
        maps.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let names: Vec<String> = std::fs::read_dir(&maps)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names
            .iter()
            .any(|n| n.contains("up.engine_speed.overshoot.p95") && n.ends_with(".png")),
        "{names:?}"
    );
    let indices = dir.path().join("indices.csv");
    let o = shiftsweep(&[
        "sensitivity",
        grid.to_str().unwrap(),
        "--samples",
        "4",
        "--out",
        indices.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&indices).unwrap();
    assert!(text.contains("up.engine_speed.overshoot.p95"), "{text}");
}
