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
        plan.columns(),
        ["point", "sample", "tha", "clutch.pressure_max"]
    );
    for d in 0..32 {
        let at = |p: usize| plan.row_values(p * 32 + d);
        for p in 0..4 {
            let v = at(p);
            assert_eq!((v[0], v[1]), (p as f64, d as f64));
            assert_eq!(v[3].to_bits(), at(0)[3].to_bits());
            assert!((15.0..=18.0).contains(&v[2]));
            assert!((v[2] - plan.points[p][0]).abs() < 0.2);
            let params = plan.params(p * 32 + d).unwrap();
            assert_eq!(params.get("clutch.pressure_max"), Some(v[3]));
            assert_eq!(params.get("schedule.up.fue2.start"), Some(v[2]));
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
    let o = shiftsweep(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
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
        let mine: Vec<&Vec<&str>> = rows.iter().filter(|r| r[1] == format!("{p}.0")).collect();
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
    let o = shiftsweep(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        dir.path().join("s.csv").to_str().unwrap(),
        "--shard",
        "0/2",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--shard"));
    // The commands that do not take a robust sweep yet say so.
    for command in ["run", "optimize", "map", "sensitivity", "slurm"] {
        let mut args = vec![command, spec.to_str().unwrap()];
        let target = dir.path().join(format!("{command}.out"));
        let t = target.to_str().unwrap();
        match command {
            "run" | "map" => args.extend(["--out-dir", t]),
            "slurm" => args.extend(["--tasks", "2", "--out", t]),
            "optimize" => args.extend(["--objective", "ha"]),
            _ => args.extend(["--samples", "4", "--out", t]),
        }
        let o = shiftsweep(&args);
        assert_eq!(o.status.code(), Some(2), "{command}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("is robust"),
            "{command}: {}",
            stderr(&o)
        );
        assert!(!target.exists(), "{command} wrote {}", target.display());
    }
}
