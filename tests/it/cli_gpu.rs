//! The command line around the GPU backend: adapter choice and its failures,
//! `validate` and `bench`. Where the machine has no Vulkan device at all, the
//! tests that need one say "skipped" on stderr; the loader is hidden from the
//! others (VK_ICD_FILENAMES) to give the no-adapter case everywhere.

use std::process::{Command, Output};

use crate::common::{require_gpu, shiftsweep, skip_gpu, stderr};

/// The binary on a machine without a GPU adapter: every Vulkan driver hidden
/// from the loader, and no adapter named (the caller's environment may name
/// one, as `scripts/gpu-check` does).
fn shiftsweep_without_vulkan(args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_shiftsweep"));
    c.args(args);
    for k in ["VK_ICD_FILENAMES", "VK_DRIVER_FILES"] {
        c.env(k, "/nonexistent/icd.json");
    }
    c.env_remove(shiftsweep::gpu::ADAPTER_ENV);
    c.output().expect("the binary runs")
}

/// Whether the GPU backend opens here. "No adapter" (exit 1 with wgpu's
/// own words) skips, or fails under SHIFTSWEEP_REQUIRE_GPU; any other
/// failure of the backend (a crash, a shader that does not compile) fails.
pub fn has_adapter() -> bool {
    let o = shiftsweep(&["bench", "--backend", "gpu", "--runs", "1"]);
    if o.status.success() {
        return true;
    }
    let e = stderr(&o);
    assert!(
        o.status.code() == Some(1) && e.contains("no GPU adapter"),
        "the GPU backend failed (not for want of an adapter): {:?}\n{e}",
        o.status
    );
    skip_gpu(&format!("no wgpu adapter ({})", e.trim()));
    false
}

#[test]
fn no_adapter_auto_falls_back_and_gpu_fails() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.csv");
    let out = out.to_str().unwrap();
    let o = shiftsweep_without_vulkan(&[
        "sweep",
        "sweeps/paper-upshift-bbd.toml",
        "--out",
        out,
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("backend auto: cpu, since no GPU adapter"),
        "{}",
        stderr(&o)
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{out}.meta.json")).unwrap())
            .unwrap();
    assert_eq!(meta["backend"], "cpu");

    let o = shiftsweep_without_vulkan(&[
        "sweep",
        "sweeps/paper-upshift-bbd.toml",
        "--out",
        out,
        "--backend",
        "gpu",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--backend gpu: no GPU adapter"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn unknown_adapter_name_is_bad_input() {
    for args in [
        &[
            "validate",
            "sweeps/paper-upshift-bbd.toml",
            "--backend",
            "gpu",
            "--adapter",
            "no-such-card",
        ][..],
        &[
            "validate",
            "sweeps/paper-upshift-bbd.toml",
            "--adapter",
            "no-such-card",
        ][..],
    ] {
        let o = shiftsweep(args);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("`no-such-card` matches no adapter; found:"),
            "{}",
            stderr(&o)
        );
    }
}

/// The GPU backend writes its adapter and driver into the meta file, and its
/// rows have the statuses of the CPU backend's.
#[test]
fn gpu_sweep_records_the_adapter() {
    if !has_adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let gpu = dir.path().join("gpu.csv");
    let cpu = dir.path().join("cpu.csv");
    for (path, backend) in [(&gpu, "gpu"), (&cpu, "cpu")] {
        let o = shiftsweep(&[
            "sweep",
            "sweeps/paper-downshift-bbd.toml",
            "--out",
            path.to_str().unwrap(),
            "--backend",
            backend,
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{}.meta.json", gpu.display())).unwrap(),
    )
    .unwrap();
    assert_eq!(meta["backend"], "gpu");
    assert!(
        meta["adapter"].as_str().unwrap().contains("driver"),
        "{meta}"
    );
    let statuses = |p: &std::path::Path| -> Vec<String> {
        let mut r = csv::Reader::from_path(p).unwrap();
        let col = r
            .headers()
            .unwrap()
            .iter()
            .position(|h| h == "status")
            .unwrap();
        r.records().map(|x| x.unwrap()[col].to_string()).collect()
    };
    assert_eq!(statuses(&gpu), statuses(&cpu));
    assert_eq!(statuses(&gpu).len(), 17);
}

/// `validate` on both backends: within tolerance on the paper sweeps, the JSON
/// has a row per recorded response.
#[test]
fn validate_paper_sweeps() {
    let mut backends = vec!["cpu"];
    if has_adapter() {
        backends.push("gpu");
    }
    for backend in backends {
        for spec in [
            "sweeps/paper-upshift-bbd.toml",
            "sweeps/paper-downshift-bbd.toml",
        ] {
            let o = shiftsweep(&[
                "validate",
                spec,
                "--backend",
                backend,
                "--samples",
                "6",
                "--json",
            ]);
            assert!(
                o.status.success(),
                "{backend} {spec}: {}\n{}",
                stderr(&o),
                String::from_utf8_lossy(&o.stdout)
            );
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(v["runs"].as_array().unwrap().len(), 6);
            let rows = v["responses"].as_array().unwrap();
            assert!(rows.len() >= 6);
            for r in rows {
                assert_eq!(r["ok"], true, "{r}");
                assert!(r["worst_ratio"].as_f64().unwrap() <= 1.0);
            }
        }
    }
    let o = shiftsweep(&[
        "validate",
        "sweeps/paper-upshift-bbd.toml",
        "--backend",
        "cpu",
        "--samples",
        "3",
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("up.engine_speed.dip") && text.contains("3 runs: within tolerance"),
        "{text}"
    );
}

/// `validate` exits 1 when the backend disagrees with the reference: at
/// dt = 10 ms RK4 is unstable on the drivetrain's stiff shaft modes and every
/// lockstep run ends `non_finite`, while the adaptive reference runs fine, so
/// the statuses differ and the responses are missing on one side.
#[test]
fn validate_fails_out_of_tolerance() {
    let dir = tempfile::tempdir().unwrap();
    let spec = std::fs::read_to_string("sweeps/paper-upshift-bbd.toml").unwrap();
    let coarse = spec.replacen("[[factor]]", "[model]\n\"sim.dt\" = 0.01\n\n[[factor]]", 1);
    assert_ne!(coarse, spec);
    let path = dir.path().join("coarse.toml");
    std::fs::write(&path, coarse).unwrap();
    let o = shiftsweep(&[
        "validate",
        path.to_str().unwrap(),
        "--backend",
        "cpu",
        "--samples",
        "2",
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}\n{}",
        stderr(&o),
        String::from_utf8_lossy(&o.stdout)
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("FAIL"), "{text}");
    assert!(
        text.contains("status non_finite on the backend, ok on the reference"),
        "{text}"
    );
}

#[test]
fn bench_reports_both_backends() {
    let o = shiftsweep(&["bench", "--runs", "8", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = t.as_array().unwrap();
    let names: Vec<&str> = rows
        .iter()
        .map(|r| r["backend"].as_str().unwrap())
        .collect();
    // `--backend all`: the GPU row (where an adapter opens) before the CPU's.
    let want: &[&str] = if has_adapter() {
        &["gpu", "cpu"]
    } else {
        &["cpu"]
    };
    assert_eq!(names, want, "{}", stderr(&o));
    for r in rows {
        assert_eq!(r["runs"], 8, "{r}");
        // t_end / dt of the shipped grid's model: 60 s at 1 ms.
        assert_eq!(r["steps_per_run"], 60000, "{r}");
        for key in ["wall_s", "runs_per_s", "steps_per_s"] {
            let v = r[key].as_f64().unwrap();
            assert!(v.is_finite() && v > 0.0, "{key} = {v} in {r}");
        }
        assert!(!r["adapter"].as_str().unwrap_or("").is_empty(), "{r}");
        // The processor's clock and vector rates, read before the row's
        // repetitions (x86_64; `null` elsewhere).
        let rates = &r["rates"];
        if cfg!(target_arch = "x86_64") {
            let ghz = rates["clock_ghz"].as_f64().unwrap();
            assert!(ghz > 0.0 && ghz.is_finite(), "{r}");
            for key in ["fma_256", "fma_512", "store_256", "store_512"] {
                assert!(
                    rates[key].is_null() || rates[key].as_f64().unwrap() > 0.0,
                    "{r}"
                );
            }
        } else {
            assert!(rates.is_null(), "{r}");
        }
    }
    if cfg!(target_arch = "x86_64") {
        assert!(
            stderr(&o).contains("bench: processor before it: clock "),
            "{}",
            stderr(&o)
        );
    }
    assert!(require_gpu() <= (names.len() == 2));
    let o = shiftsweep(&["bench", "--runs", "0"]);
    assert_eq!(o.status.code(), Some(2));
}

/// `--repeat N`: N timed repetitions of the same runs, the median's figures in
/// `wall_s`, `runs_per_s` and `steps_per_s`, the fastest's in
/// `best_runs_per_s`, every wall time in `walls_s`.
#[test]
fn bench_repeats_report_the_median_and_the_best() {
    let o = shiftsweep(&[
        "bench",
        "--backend",
        "cpu",
        "--runs",
        "8",
        "--repeat",
        "3",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let r = &t.as_array().unwrap()[0];
    let mut walls: Vec<f64> = r["walls_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_f64().unwrap())
        .collect();
    assert_eq!(walls.len(), 3, "{r}");
    walls.sort_by(f64::total_cmp);
    let f = |key: &str| r[key].as_f64().unwrap();
    assert_eq!(f("wall_s"), walls[1], "{r}");
    assert_eq!(f("runs_per_s"), 8.0 / walls[1], "{r}");
    assert_eq!(f("steps_per_s"), 8.0 * 60000.0 / walls[1], "{r}");
    assert_eq!(f("best_runs_per_s"), 8.0 / walls[0], "{r}");
    for bad in [
        &["bench", "--repeat", "0"][..],
        &["bench", "--repeat", "2", "--work-precision"],
    ] {
        let o = shiftsweep(bad);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {}", stderr(&o));
    }
}
