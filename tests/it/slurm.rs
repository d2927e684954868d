//! `shiftsweep slurm`, `status` and `sweep --shard auto`, the Slurm ones
//! against a real cluster (`scripts/slurm-single-node start`; `.ci/run`
//! starts one and sets `SHIFTSWEEP_REQUIRE_SLURM=1`, which turns a missing
//! controller from a skip into a failure): sharded job arrays that merge into
//! the unsharded file byte for byte, a task killed with SIGKILL mid-run that
//! requeues and resumes, a task that fails for good and holds the merge back,
//! a robust sweep whose merge writes both its files,
//! and bad requests refused before anything is written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use crate::common::stderr;
use shiftsweep::results::sidecar;
use shiftsweep::sweep::points::samples_path;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_shiftsweep"));
    for v in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_STEP",
        "SLURM_ARRAY_TASK_COUNT",
        "JOB_COMPLETION_INDEX",
        "SHIFTSWEEP_SHARDS",
    ] {
        c.env_remove(v);
    }
    c
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", stderr(o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Exit 2 with `needle` in the message.
fn refused(o: &Output, needle: &str) {
    assert_eq!(o.status.code(), Some(2), "{}", stderr(o));
    assert!(
        stderr(o).contains(needle),
        "`{needle}` not in: {}",
        stderr(o)
    );
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The seed paper's upshift Box–Behnken design (17 runs).
fn paper_bbd() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/paper-upshift-bbd.toml")
}

/// A Latin hypercube of `samples` runs over the paper's upshift factors.
fn lhs(dir: &Path, name: &str, samples: usize) -> PathBuf {
    let text = std::fs::read_to_string(paper_bbd()).unwrap();
    let head = &text[..text.find("[design]").unwrap()];
    let spec = dir.join(format!("{name}.toml"));
    std::fs::write(
        &spec,
        format!(
            "{}[design]\nkind = \"lhs\"\nsamples = {samples}\nseed = 11\n",
            head.replace(
                "name = \"paper-upshift-bbd\"",
                &format!("name = \"{name}\"")
            )
        ),
    )
    .unwrap();
    spec
}

/// The unsharded sweep's bytes, on the backend the jobs use.
fn unsharded(spec: &Path, out: &Path) -> Vec<u8> {
    ok(&run(&[
        "sweep",
        s(spec),
        "--out",
        s(out),
        "--backend",
        "cpu",
        "--quiet",
    ]));
    std::fs::read(out).unwrap()
}

/// Whether a Slurm controller answers; else a skip, or a failure under
/// `SHIFTSWEEP_REQUIRE_SLURM=1`.
fn cluster() -> bool {
    let up = Command::new("scontrol")
        .arg("ping")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).contains("UP"));
    if !up {
        assert!(
            !std::env::var("SHIFTSWEEP_REQUIRE_SLURM").is_ok_and(|v| v == "1"),
            "SHIFTSWEEP_REQUIRE_SLURM=1, but no Slurm controller answers `scontrol ping` \
             (scripts/slurm-single-node start)"
        );
        eprintln!("skipped: no Slurm controller answers (scripts/slurm-single-node start)");
    }
    up
}

/// `slurm SPEC --tasks N --out OUT --submit --backend cpu EXTRA`: the array
/// and merge job ids from its last line.
fn submit(spec: &Path, tasks: usize, out: &Path, extra: &[&str]) -> (String, String) {
    let n = tasks.to_string();
    let mut args = vec![
        "slurm",
        s(spec),
        "--tasks",
        &n,
        "--out",
        s(out),
        "--submit",
        "--backend",
        "cpu",
    ];
    args.extend_from_slice(extra);
    let stdout = ok(&run(&args));
    let last = stdout.lines().last().unwrap_or_default();
    let ids = last
        .strip_prefix("submitted: array job ")
        .and_then(|rest| rest.split_once(", merge job "))
        .unwrap_or_else(|| panic!("not a submission line: {last}"));
    (ids.0.to_string(), ids.1.trim().to_string())
}

/// `scontrol show job -o ID`: one line per job (one per array task).
fn show(id: &str) -> Vec<String> {
    let o = Command::new("scontrol")
        .args(["show", "job", "-o", id])
        .output()
        .unwrap();
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(str::to_string)
        .collect()
}

/// The value of `Key=` in a `scontrol show job -o` line.
fn field<'a>(line: &'a str, key: &str) -> &'a str {
    line.split_whitespace()
        .find_map(|w| w.strip_prefix(&format!("{key}=")))
        .unwrap_or("")
}

/// Waits until `ok(states)` holds for the job's lines, or panics after `limit`.
fn wait_for(id: &str, limit: Duration, what: &str, ok: impl Fn(&[String]) -> bool) -> Vec<String> {
    let start = Instant::now();
    loop {
        let lines = show(id);
        if ok(&lines) {
            return lines;
        }
        assert!(
            start.elapsed() < limit,
            "job {id}: {what} within {limit:?}: {lines:#?}"
        );
        std::thread::sleep(Duration::from_millis(250));
    }
}

/// Waits for the job to complete; if it fails, panics with its states and
/// the job folder's logs.
fn completed(id: &str, job: &Path) {
    wait_for(id, Duration::from_secs(600), "completed", |lines| {
        let done = !lines.is_empty() && lines.iter().all(|l| field(l, "JobState") == "COMPLETED");
        let failed = lines.iter().any(|l| {
            matches!(
                field(l, "JobState"),
                "FAILED" | "CANCELLED" | "TIMEOUT" | "NODE_FAIL" | "OUT_OF_MEMORY"
            )
        });
        assert!(
            !failed,
            "job {id} did not complete: {lines:#?}\n{}",
            logs(job)
        );
        done
    });
}

/// Every log in the job folder, each under its name.
fn logs(job: &Path) -> String {
    let mut names: Vec<PathBuf> = std::fs::read_dir(job.join("logs"))
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    names.sort();
    names
        .iter()
        .map(|p| {
            format!(
                "--- {}\n{}",
                p.display(),
                std::fs::read_to_string(p).unwrap_or_default()
            )
        })
        .collect()
}

#[test]
fn shard_auto_reads_the_job_arrays_environment() {
    let dir = tempfile::tempdir().unwrap();
    let spec = paper_bbd();
    let sweep = |out: &str, shard: &str, env: &[(&str, &str)]| {
        let out = dir.path().join(out);
        let mut c = bin();
        c.args([
            "sweep",
            s(&spec),
            "--out",
            s(&out),
            "--backend",
            "cpu",
            "--quiet",
        ])
        .args(["--shard", shard]);
        for (k, v) in env {
            c.env(k, v);
        }
        (c.output().unwrap(), out)
    };
    let (o, fixed) = sweep("fixed.csv", "1/3", &[]);
    ok(&o);
    let fixed = std::fs::read(fixed).unwrap();
    // Slurm: tasks 4, 5, 6 of --array=4-6; task 5 is shard 1/3.
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "5"),
        ("SLURM_ARRAY_TASK_MIN", "4"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
    ];
    let (o, out) = sweep("slurm.csv", "auto", &slurm);
    ok(&o);
    assert_eq!(std::fs::read(out).unwrap(), fixed);
    let indexed = [("JOB_COMPLETION_INDEX", "1"), ("SHIFTSWEEP_SHARDS", "3")];
    let (o, out) = sweep("k8s.csv", "auto", &indexed);
    ok(&o);
    assert_eq!(std::fs::read(out).unwrap(), fixed);

    let (o, out) = sweep("none.csv", "auto", &[]);
    refused(&o, "SLURM_ARRAY_TASK_ID");
    refused(&o, "JOB_COMPLETION_INDEX");
    assert!(!out.exists());
    let (o, _) = sweep("half.csv", "auto", &[("JOB_COMPLETION_INDEX", "1")]);
    refused(&o, "SHIFTSWEEP_SHARDS");
}

#[test]
fn a_job_folder_holds_the_spec_copy_and_both_scripts() {
    let dir = tempfile::tempdir().unwrap();
    let spec = lhs(dir.path(), "folder", 40);
    let out = dir.path().join("res/out.csv");
    let stdout = ok(&run(&[
        "slurm",
        s(&spec),
        "--tasks",
        "4",
        "--out",
        s(&out),
        "--partition",
        "debug",
        "--time",
        "00:10:00",
        "--cpus-per-task",
        "2",
        "--mem",
        "2G",
        "--gpus-per-task",
        "1",
        "--sbatch-arg=--account=proj",
    ]));
    let job = dir.path().join("res/out.csv.slurm");
    // Without --submit: the two commands to run.
    assert!(stdout.contains(&format!(
        "sbatch --parsable {}",
        job.join("array.sbatch").display()
    )));
    assert!(stdout.contains("--dependency=afterok:"));
    assert_eq!(
        std::fs::read(job.join("spec.toml")).unwrap(),
        std::fs::read(&spec).unwrap()
    );
    let array = std::fs::read_to_string(job.join("array.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-3",
        "#SBATCH --requeue",
        "#SBATCH --partition=debug",
        "#SBATCH --time=00:10:00",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --mem=2G",
        "#SBATCH --gpus-per-task=1",
        "#SBATCH --account=proj",
        "--shard \"$k/4\"",
        "--resume --quiet --backend gpu --precision f32",
        env!("CARGO_BIN_EXE_shiftsweep"),
    ] {
        assert!(array.contains(line), "`{line}` not in:\n{array}");
    }
    let merge = std::fs::read_to_string(job.join("merge.sbatch")).unwrap();
    assert!(merge.contains("merge \"${parts[@]}\" --out"), "{merge}");
    assert!(!merge.contains("--gpus-per-task"), "{merge}");

    // The same sweep again keeps the folder; another task count is refused.
    ok(&run(&["slurm", s(&spec), "--tasks", "4", "--out", s(&out)]));
    refused(
        &run(&["slurm", s(&spec), "--tasks", "3", "--out", s(&out)]),
        "another sweep or task count",
    );
    // A task refuses a spec copy edited after the job was prepared.
    let hash = array
        .split("--spec-hash ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap();
    std::fs::write(
        job.join("spec.toml"),
        std::fs::read_to_string(&spec).unwrap() + "\n",
    )
    .unwrap();
    refused(
        &run(&[
            "sweep",
            s(&job.join("spec.toml")),
            "--spec-hash",
            hash,
            "--shard",
            "0/4",
            "--out",
            s(&job.join("part-0.csv")),
        ]),
        "--spec-hash",
    );
    assert!(!job.join("part-0.csv.partial").exists());
}

#[test]
fn bad_requests_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let spec = paper_bbd();
    let out = dir.path().join("out.csv");
    // `slurm SPEC --tasks N --out OUT EXTRA` with PATH as given.
    let slurm = |tasks: &str, out: &Path, extra: &[&str], path: Option<&Path>| {
        let mut c = bin();
        c.args(["slurm", s(&spec), "--tasks", tasks, "--out", s(out)])
            .args(extra);
        if let Some(p) = path {
            c.env("PATH", p);
        }
        c.output().unwrap()
    };
    refused(&slurm("0", &out, &[], None), "--tasks");
    refused(
        &slurm("18", &out, &[], None),
        "more tasks than the sweep's 17 runs",
    );
    refused(
        &slurm("3", &out, &["--submit"], Some(dir.path())),
        "sbatch is not on PATH",
    );
    // A folder that cannot be written (a file in its place: root writes anywhere else).
    let file = dir.path().join("a-file");
    std::fs::write(&file, "").unwrap();
    refused(&slurm("3", &file.join("out.csv"), &[], None), "--out");
    refused(&slurm("3", &out, &["--time", "1 0"], None), "--time");
    refused(
        &slurm(
            "3",
            &out,
            &["--gpus-per-task", "1", "--backend", "cpu"],
            None,
        ),
        "--gpus-per-task",
    );
    // Nothing written: the folder holds only the file put there.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn job_arrays_merge_into_the_unsharded_file() {
    if !cluster() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let bbd = paper_bbd();
    let lhs = lhs(dir.path(), "lhs512", 512);
    let bbd_out = dir.path().join("bbd.csv");
    let lhs_out = dir.path().join("lhs.csv");
    let (_, bbd_merge) = submit(&bbd, 3, &bbd_out, &[]);
    let (_, lhs_merge) = submit(&lhs, 4, &lhs_out, &[]);
    completed(&bbd_merge, &sidecar(&bbd_out, ".slurm"));
    completed(&lhs_merge, &sidecar(&lhs_out, ".slurm"));
    assert_eq!(
        std::fs::read(&bbd_out).unwrap(),
        unsharded(&bbd, &dir.path().join("bbd-whole.csv"))
    );
    assert_eq!(
        std::fs::read(&lhs_out).unwrap(),
        unsharded(&lhs, &dir.path().join("lhs-whole.csv"))
    );
    let stdout = ok(&run(&["status", s(&lhs_out)]));
    assert!(stdout.contains("merged into"), "{stdout}");
    assert!(stdout.contains("yes"), "{stdout}");
    assert!(
        stdout
            .lines()
            .any(|l| l.split_whitespace().collect::<Vec<_>>() == ["all", "512", "512"])
    );
    // An sbatch refusal is passed through (exit 1).
    let o = run(&[
        "slurm",
        s(&bbd),
        "--tasks",
        "3",
        "--out",
        s(&dir.path().join("x.csv")),
        "--submit",
        "--partition",
        "no-such-partition",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("sbatch"), "{}", stderr(&o));
}

/// A robust sweep (the shipped study, its draws cut to 12 per point) in 3
/// tasks: the merge job writes the per-point file and the samples file, both
/// byte-identical to the unsharded sweep's.
#[test]
fn a_robust_sweep_merges_both_its_files() {
    if !cluster() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/robust-upshift.toml"),
    )
    .unwrap();
    let spec = dir.path().join("robust.toml");
    std::fs::write(&spec, shipped.replace("samples = 256", "samples = 12")).unwrap();
    let out = dir.path().join("robust.csv");
    let (_, merge) = submit(&spec, 3, &out, &[]);
    completed(&merge, &sidecar(&out, ".slurm"));
    let whole = dir.path().join("whole.csv");
    assert_eq!(std::fs::read(&out).unwrap(), unsharded(&spec, &whole));
    assert_eq!(
        std::fs::read(samples_path(&out)).unwrap(),
        std::fs::read(samples_path(&whole)).unwrap()
    );
    let stdout = ok(&run(&["status", s(&out)]));
    assert!(stdout.contains("merged into"), "{stdout}");
}

#[test]
fn a_task_killed_mid_run_is_requeued_and_resumes() {
    if !cluster() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let spec = lhs(dir.path(), "lhs-fault", 1200);
    let out = dir.path().join("fault.csv");
    let (array, merge) = submit(&spec, 2, &out, &["--chunk", "16"]);
    let job = dir.path().join("fault.csv.slurm");
    let partial = job.join("part-1.csv.partial");
    // Once task 1 has checkpointed a few chunks, SIGKILL its sweep.
    let start = Instant::now();
    let rows =
        || std::fs::read_to_string(&partial).map_or(0, |t| t.lines().count().saturating_sub(1));
    while rows() < 48 {
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "task 1 never checkpointed"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let pattern = format!("sweep .*{}", job.join("part-1.csv").display());
    let kill = Command::new("pkill")
        .args(["-KILL", "-f", &pattern])
        .status()
        .unwrap();
    assert!(kill.success(), "no sweep process of task 1 to kill");
    let kept = rows();
    completed(&array, &job);
    completed(&merge, &job);
    assert_eq!(
        std::fs::read(&out).unwrap(),
        unsharded(&spec, &dir.path().join("whole.csv"))
    );
    // Task 1 ran twice, and its second attempt resumed: it computed only the
    // rows the first had not written.
    let log = std::fs::read_to_string(job.join("logs/task-1.log")).unwrap();
    assert!(log.contains("attempt 2"), "{log}");
    assert!(log.contains("requeueing"), "{log}");
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(job.join("part-1.csv.meta.json")).unwrap()).unwrap();
    assert!(
        meta["computed_runs"].as_u64().unwrap() <= 600 - kept as u64,
        "resumed from {kept} rows: {meta}"
    );
    // Only the killed task was requeued.
    for (k, n) in [(0, "0"), (1, "1")] {
        let task = show(&format!("{array}_{k}"));
        assert_eq!(field(&task[0], "Restarts"), n, "{task:#?}");
    }
}

#[test]
fn a_task_that_fails_for_good_holds_the_merge_back() {
    if !cluster() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let spec = lhs(dir.path(), "lhs-fail", 60);
    let out = dir.path().join("fail.csv");
    // Task 1's partial file cannot be created: a folder stands in its place.
    let job = dir.path().join("fail.csv.slurm");
    ok(&run(&[
        "slurm",
        s(&spec),
        "--tasks",
        "3",
        "--out",
        s(&out),
        "--backend",
        "cpu",
    ]));
    std::fs::create_dir(job.join("part-1.csv.partial")).unwrap();
    let (array, merge) = submit(&spec, 3, &out, &[]);
    wait_for(
        &array,
        Duration::from_secs(600),
        "every task finished",
        |lines| {
            !lines.is_empty()
                && lines
                    .iter()
                    .all(|l| !matches!(field(l, "JobState"), "PENDING" | "RUNNING" | "REQUEUED"))
        },
    );
    let lines = wait_for(&merge, Duration::from_secs(120), "held back", |lines| {
        lines
            .iter()
            .any(|l| field(l, "Reason") == "DependencyNeverSatisfied")
    });
    assert_eq!(field(&lines[0], "JobState"), "PENDING", "{lines:#?}");
    let _ = Command::new("scancel").arg(&merge).status();
    assert!(!out.exists());

    let o = run(&["status", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout
            .lines()
            .any(|l| l.trim_start().starts_with("1/3") && l.ends_with("missing")),
        "{stdout}"
    );
    assert!(
        stderr(&o).contains("part-1.csv: nothing written"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("sbatch --array=1 "), "{}", stderr(&o));
    // `merge` by hand names the missing runs and the part.
    let parts: Vec<String> = (0..3)
        .map(|k| s(&job.join(format!("part-{k}.csv"))).to_string())
        .collect();
    let o = run(&["merge", &parts[0], &parts[1], &parts[2], "--out", s(&out)]);
    refused(&o, "20 of 60 runs are missing: 1, 4, 7");
    refused(&o, "part-1.csv: nothing written");
}
