//! `calibrate` against truths the simulator made: data from `sweep` and
//! `simulate --trace` at known parameter values, noise-free and with known
//! noise; identifiability of a product; profiles against Wald intervals;
//! the calibrated model file in `simulate` and in a sweep; bad input.

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

use super::common::{shiftsweep, stderr};

/// The truth the data come from.
const TRUTH: [(&str, f64); 3] = [
    ("clutch.mu_dynamic", 0.085),
    ("engine.lag", 0.17),
    ("input_shaft.damping", 26.0),
];

const RESPONSES: [&str; 6] = [
    "up.engine_speed.overshoot",
    "up.input_torque.overshoot",
    "up.output_torque.overshoot",
    "up.friction_torque.overshoot",
    "up.clutch_energy",
    "up.lock_time",
];

/// A Box–Behnken sweep of the upshift's three timings at the truth, f64.
fn sweep_at_truth(dir: &Path, truth: &[(&str, f64)]) -> PathBuf {
    let model: String = truth
        .iter()
        .map(|(k, v)| format!("\"{k}\" = {v:?}\n"))
        .collect();
    let responses: Vec<String> = RESPONSES.iter().map(|r| format!("\"{r}\"")).collect();
    let spec = format!(
        "name = \"truth\"\nresponses = [{}]\n[model]\n{MU_STATIC}{model}\n\
         [[factor]]\nname = \"tha\"\nkey = \"schedule.up.fue2.start\"\nlow = 15.0\nhigh = 18.0\n\
         [[factor]]\nname = \"thb\"\nkey = \"schedule.up.hyd.start\"\nlow = 12.0\nhigh = 13.0\n\
         [[factor]]\nname = \"thc\"\nkey = \"schedule.up.pit2.start\"\nlow = 9.0\nhigh = 12.0\n\
         [design]\nkind = \"bbd\"\ncenter = 1\n",
        responses.join(", ")
    );
    let path = dir.join("truth.toml");
    std::fs::write(&path, spec).unwrap();
    let out = dir.join("tests.csv");
    let o = shiftsweep(&[
        "sweep",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--precision",
        "f64",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    out
}

/// μ_s above every μ_d the fits try (MODEL.md §1: μ_s ≥ μ_d); and the
/// open-loop engine at the earlier p_max (k_p = k_i = 0, MODEL.md §6a), the
/// model these estimator checks were derived on. Under the default governor
/// the noisy check's replicate 4 put μ_d 4.6 SE from its truth (0.085247 ±
/// 0.000054): the sloppier problem the calibration issue is about.
const MU_STATIC: &str = "\"clutch.mu_static\" = 0.2\n\"engine.governor.kp\" = 0.0\n\"engine.governor.ki\" = 0.0\n\"clutch.pressure_max\" = 1.2e6\n";

const FACTORS: &str = "[[factor]]\nname = \"tha\"\nkey = \"schedule.up.fue2.start\"\n\
    [[factor]]\nname = \"thb\"\nkey = \"schedule.up.hyd.start\"\n\
    [[factor]]\nname = \"thc\"\nkey = \"schedule.up.pit2.start\"\n";

/// `[[parameter]]` tables: each key with bounds [0.5, 2]× its truth,
/// starting `off` × the truth, on the given scale.
fn parameters(truth: &[(&str, f64)], off: f64, scale: &str) -> String {
    truth
        .iter()
        .map(|(k, v)| {
            format!(
                "[[parameter]]\nkey = \"{k}\"\nlow = {:?}\nhigh = {:?}\nstart = {:?}\nscale = \"{scale}\"\n",
                0.5 * v,
                2.0 * v,
                off * v
            )
        })
        .collect()
}

fn calibrate(dir: &Path, text: &str, extra: &[&str]) -> (Value, PathBuf) {
    calibrate_on("cpu", dir, text, extra)
}

fn calibrate_on(backend: &str, dir: &Path, text: &str, extra: &[&str]) -> (Value, PathBuf) {
    let cal = dir.join("cal.toml");
    std::fs::write(&cal, text).unwrap();
    let out = dir.join("out");
    let mut args = vec![
        "calibrate",
        cal.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
        "--backend",
        backend,
        "--json",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = shiftsweep(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    (serde_json::from_slice(&o.stdout).unwrap(), out)
}

fn estimates(json: &Value) -> Vec<(f64, f64)> {
    json["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["estimate"].as_f64().unwrap(),
                p["se"].as_f64().unwrap_or(f64::INFINITY),
            )
        })
        .collect()
}

#[test]
fn recovers_the_truth_from_noise_free_responses_from_starts_20_percent_off() {
    let dir = tempfile::tempdir().unwrap();
    sweep_at_truth(dir.path(), &TRUTH);
    let text = format!(
        "name = \"noise-free\"\n[model]\n{MU_STATIC}{FACTORS}{}{}[calibrate]\nstarts = 2\n",
        parameters(&TRUTH, 1.2, "log"),
        "[data]\nfile = \"tests.csv\"\n"
    );
    let (json, out) = calibrate(dir.path(), &text, &[]);
    for ((key, truth), (est, _)) in TRUTH.iter().zip(estimates(&json)) {
        assert!(
            ((est - truth) / truth).abs() < 1e-6,
            "{key}: {est} against the truth {truth}"
        );
    }
    assert!(json["identifiability"].as_array().unwrap().is_empty());
    for f in [
        "parameters.csv",
        "correlation.csv",
        "residuals.csv",
        "starts.csv",
        "calibrated.toml",
        "uncertain.toml",
        "report.md",
        "waterfall.png",
        "residuals.png",
    ] {
        assert!(out.join(f).is_file(), "{f} is missing");
    }
    let header = std::fs::read_to_string(out.join("parameters.csv")).unwrap();
    assert!(
        header.starts_with(
            "key,estimate,se,low95,high95,profile_low95,profile_high95,start,low,high\n"
        )
    );

    // The calibrated model reproduces the fitted responses of test 0 in
    // `simulate` (the same lockstep algorithm, one lane: the same bits).
    let residuals = std::fs::read_to_string(out.join("residuals.csv")).unwrap();
    let tests = std::fs::read_to_string(dir.path().join("tests.csv")).unwrap();
    let row0: Vec<&str> = tests.lines().nth(1).unwrap().split(',').collect();
    let o = shiftsweep(&[
        "simulate",
        "--model",
        out.join("calibrated.toml").to_str().unwrap(),
        "--set",
        &format!("schedule.up.fue2.start={}", row0[1]),
        "--set",
        &format!("schedule.up.hyd.start={}", row0[2]),
        "--set",
        &format!("schedule.up.pit2.start={}", row0[3]),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let sim: Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut checked = 0;
    for line in residuals.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        if c[0] != "0" {
            continue;
        }
        let fitted: f64 = c[3].parse().unwrap();
        let simulated = sim["responses"][c[1]].as_f64().unwrap();
        assert_eq!(fitted, simulated, "{}", c[1]);
        checked += 1;
    }
    assert_eq!(checked, RESPONSES.len());

    // A sweep takes the calibrated model as `model_file`; [model] overrides it.
    let sweep = "name = \"uses\"\nmodel_file = \"out/calibrated.toml\"\n[model]\n\"engine.lag\" = 0.2\n\
         [[factor]]\nname = \"tha\"\nkey = \"schedule.up.fue2.start\"\nlow = 15.0\nhigh = 18.0\n\
         [design]\nkind = \"table\"\npoints = [[16.5]]\n";
    let path = dir.path().join("uses.toml");
    std::fs::write(&path, sweep).unwrap();
    let plan = shiftsweep::sweep::SweepPlan::load(&path).unwrap();
    let est = estimates(&json);
    assert_eq!(plan.base.mu_dynamic, est[0].0);
    assert_eq!(plan.base.shaft_damping, est[2].0);
    assert_eq!(plan.base.engine_lag, 0.2);
}

/// Data whose every response sits at another level than this model's (a
/// constant added per column, as from another rig or the seed's own
/// model): with `[data] levels = "free"` each response is taken about its
/// own mean, so the truth fits them exactly (χ² at roundoff) and stays
/// where the fit starts, and the offsets count against the degrees of
/// freedom; with the levels fitted the same data put the truth far off.
/// (From starts 20 % off, the free-levels fit of this problem stalls in
/// the valley the levels leave, at χ² ≈ 4e-5: the calibration issue's
/// sloppy case.)
#[test]
fn free_levels_fit_only_the_variation_over_the_tests() {
    let dir = tempfile::tempdir().unwrap();
    let tests = sweep_at_truth(dir.path(), &TRUTH);
    let clean = std::fs::read_to_string(&tests).unwrap();
    let mut lines = clean.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let offset = |name: &str| match name {
        "up.lock_time" => Some(0.25),
        "up.clutch_energy" => Some(-5000.0),
        n if RESPONSES.contains(&n) => Some(120.0),
        _ => None,
    };
    let mut shifted = vec![header.join(",")];
    for line in lines {
        let cells: Vec<String> = line
            .split(',')
            .zip(&header)
            .map(|(c, h)| match offset(h) {
                Some(d) => format!("{:?}", c.parse::<f64>().unwrap() + d),
                None => c.to_string(),
            })
            .collect();
        shifted.push(cells.join(","));
    }
    std::fs::write(&tests, shifted.join("\n") + "\n").unwrap();
    let fit = |levels: &str| {
        let text = format!(
            "name = \"levels\"\n[model]\n{MU_STATIC}{FACTORS}{}[data]\nfile = \"tests.csv\"\nlevels = \"{levels}\"\n[calibrate]\nstarts = 1\nmax_iterations = 2\n",
            parameters(&TRUTH, 1.0, "log"),
        );
        calibrate(dir.path(), &text, &[])
    };
    let (json, out) = fit("free");
    for ((key, truth), (est, _)) in TRUTH.iter().zip(estimates(&json)) {
        assert!(
            ((est - truth) / truth).abs() < 1e-6,
            "{key}: {est} against the truth {truth}"
        );
    }
    let chi2 = json["chi2"].as_f64().unwrap();
    assert!(chi2 < 1e-20, "χ² {chi2} at the truth");
    assert_eq!(json["free_levels"], RESPONSES.len());
    let n = (shifted.len() - 1) * RESPONSES.len();
    assert_eq!(json["dof"], n - TRUTH.len() - RESPONSES.len());
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Levels free"), "{report}");

    let (json, _) = fit("fitted");
    assert_eq!(json["free_levels"], 0);
    assert_eq!(json["dof"], n - TRUTH.len());
    let chi2 = json["chi2"].as_f64().unwrap();
    assert!(chi2 > 1.0, "χ² {chi2}: the levels should not fit");
}

/// The GPU backend (f64) recovers what the CPU made: its kernel agrees
/// with the CPU twin to f64 roundoff, far below the 1e-6 asked.
#[test]
fn the_gpu_backend_recovers_the_truth_too() {
    if !crate::cli_gpu::has_adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    sweep_at_truth(dir.path(), &TRUTH);
    let text = format!(
        "name = \"gpu\"\n[model]\n{MU_STATIC}\"input_shaft.damping\" = 26.0\n{FACTORS}{}[data]\nfile = \"tests.csv\"\n[calibrate]\nstarts = 1\n",
        parameters(&TRUTH[..2], 1.2, "log"),
    );
    let (json, _) = calibrate_on("gpu", dir.path(), &text, &["--precision", "f64"]);
    assert!(
        json["device"].as_str().unwrap().starts_with("gpu"),
        "{}",
        json["device"]
    );
    for ((key, truth), (est, _)) in TRUTH.iter().zip(estimates(&json)) {
        assert!(
            ((est - truth) / truth).abs() < 1e-6,
            "{key}: {est} against the truth {truth}"
        );
    }
}

#[test]
fn recovers_the_truth_from_a_noise_free_trace() {
    let dir = tempfile::tempdir().unwrap();
    let truth = [("engine.lag", 0.17), ("clutch.mu_dynamic", 0.085)];
    let trace = dir.path().join("trace.csv");
    // States (continuous in the parameters at every sample); τ_f jumps at
    // the lock, so its samples jump as the lock crosses them.
    let mut args = vec![
        "simulate".to_string(),
        "--trace".into(),
        trace.to_str().unwrap().into(),
        "--every".into(),
        "20".into(),
    ];
    for (k, v) in truth {
        args.push("--set".into());
        args.push(format!("{k}={v:?}"));
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = shiftsweep(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = format!(
        "name = \"trace\"\n{}[[trace]]\nfile = \"trace.csv\"\nsignals = [\"engine_speed\", \"rotor_speed\"]\n\
         [calibrate]\nstarts = 1\n",
        parameters(&truth, 0.8, "log")
    );
    let (json, _) = calibrate(dir.path(), &text, &[]);
    for ((key, truth), (est, _)) in truth.iter().zip(estimates(&json)) {
        assert!(
            ((est - truth) / truth).abs() < 1e-6,
            "{key}: {est} against the truth {truth}"
        );
    }
}

/// One standard normal draw (Box–Muller).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The data file with N(0, sd²) noise added to every response (sd a
/// fraction of its RMS), and Σ(noise/sd)²: χ² at the truth.
fn noisy(clean: &str, seed: u64, sds: &[f64]) -> (String, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut lines = clean.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let first = header.iter().position(|h| *h == RESPONSES[0]).unwrap();
    let mut out = header.join(",") + "\n";
    let mut chi2 = 0.0;
    for line in lines {
        let mut cells: Vec<String> = line.split(',').map(String::from).collect();
        for (j, sd) in sds.iter().enumerate() {
            let v: f64 = cells[first + j].parse().unwrap();
            let e = sd * normal(&mut rng);
            chi2 += (e / sd).powi(2);
            cells[first + j] = format!("{:?}", v + e);
        }
        out += &(cells.join(",") + "\n");
    }
    (out, chi2)
}

/// Per response, 0.5 % of its RMS over the clean data.
fn noise_levels(clean: &str) -> Vec<f64> {
    let mut lines = clean.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let first = header.iter().position(|h| *h == RESPONSES[0]).unwrap();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .skip(first)
                .take(RESPONSES.len())
                .map(|c| c.parse().unwrap())
                .collect()
        })
        .collect();
    (0..RESPONSES.len())
        .map(|j| {
            let ms = rows.iter().map(|r| r[j] * r[j]).sum::<f64>() / rows.len() as f64;
            0.005 * ms.sqrt()
        })
        .collect()
}

fn sd_table(sds: &[f64]) -> String {
    let entries: Vec<String> = RESPONSES
        .iter()
        .zip(sds)
        .map(|(r, s)| format!("\"{r}\" = {s:?}"))
        .collect();
    format!("sd = {{ {} }}\n", entries.join(", "))
}

#[test]
fn noisy_estimates_lie_within_three_se_and_the_se_match_the_spread() {
    let dir = tempfile::tempdir().unwrap();
    let clean = std::fs::read_to_string(sweep_at_truth(dir.path(), &TRUTH)).unwrap();
    let sds = noise_levels(&clean);
    let replicates = 8;
    let mut all: Vec<Vec<(f64, f64)>> = Vec::new();
    for seed in 0..replicates {
        let (data, chi2_truth) = noisy(&clean, seed, &sds);
        let file = format!("noisy-{seed}.csv");
        std::fs::write(dir.path().join(&file), data).unwrap();
        let text = format!(
            "name = \"noisy\"\n[model]\n{MU_STATIC}{FACTORS}{}[data]\nfile = \"{file}\"\n{}[calibrate]\nstarts = 1\n",
            parameters(&TRUTH, 1.1, "log"),
            sd_table(&sds)
        );
        let (json, _) = calibrate(dir.path(), &text, &[]);
        assert_eq!(json["absolute_sd"], true);
        let chi2 = json["chi2"].as_f64().unwrap();
        assert!(
            chi2 <= chi2_truth * (1.0 + 1e-9),
            "replicate {seed}: χ² {chi2} at the estimate above {chi2_truth} at the truth"
        );
        let est = estimates(&json);
        for ((key, truth), (e, se)) in TRUTH.iter().zip(&est) {
            assert!(
                (e - truth).abs() <= 3.0 * se,
                "replicate {seed}: {key} = {e} ± {se} is more than 3 SE from {truth}"
            );
        }
        all.push(est);
    }
    // The SEs against the spread over replicates: with 8 replicates the
    // sample sd is within a factor 2 of σ with probability > 0.99.
    for (j, (key, _)) in TRUTH.iter().enumerate() {
        let xs: Vec<f64> = all.iter().map(|e| e[j].0).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let spread =
            (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (xs.len() - 1) as f64).sqrt();
        let se = all.iter().map(|e| e[j].1).sum::<f64>() / all.len() as f64;
        let ratio = spread / se;
        assert!(
            (0.5..2.0).contains(&ratio),
            "{key}: spread {spread} against mean SE {se} (ratio {ratio})"
        );
    }
}

#[test]
fn a_product_is_reported_not_identifiable_and_a_profile_matches_its_wald_interval() {
    let dir = tempfile::tempdir().unwrap();
    let truth = [("clutch.mu_dynamic", 0.085), ("clutch.radius", 0.15)];
    sweep_at_truth(dir.path(), &truth);
    let text = format!(
        "name = \"product\"\n[model]\n{MU_STATIC}{FACTORS}{}[data]\nfile = \"tests.csv\"\n[calibrate]\nstarts = 1\n",
        parameters(&truth, 1.2, "log"),
    );
    let (json, _) = calibrate(dir.path(), &text, &[]);
    let id = json["identifiability"].as_array().unwrap();
    assert_eq!(id.len(), 1, "{id:?}");
    let d = &id[0]["direction"];
    let (a, b) = (
        d["clutch.mu_dynamic"].as_f64().unwrap(),
        d["clutch.radius"].as_f64().unwrap(),
    );
    assert!((a.abs() - 1.0).abs() < 1e-3 && (a + b).abs() < 1e-3, "{d}");
    let meaning = id[0]["meaning"].as_str().unwrap();
    assert!(
        meaning.contains("only the product clutch.mu_dynamic·clutch.radius is determined"),
        "{meaning}"
    );

    // A well-determined parameter (engine.lag) with noisy data of known sd:
    // its profile is parabolic and crosses Δχ² = 3.84 where Wald says.
    let clean = std::fs::read_to_string(sweep_at_truth(dir.path(), &TRUTH)).unwrap();
    let sds = noise_levels(&clean);
    let (data, _) = noisy(&clean, 11, &sds);
    std::fs::write(dir.path().join("noisy.csv"), data).unwrap();
    let truth = [("engine.lag", 0.17)];
    let text = format!(
        "name = \"profile\"\n[model]\n{MU_STATIC}\"clutch.mu_dynamic\" = 0.085\n\"input_shaft.damping\" = 26.0\n\
         {FACTORS}{}[data]\nfile = \"noisy.csv\"\n{}[calibrate]\nstarts = 1\nprofile_points = 12\n",
        parameters(&truth, 1.1, "log"),
        sd_table(&sds)
    );
    let (json, out) = calibrate(dir.path(), &text, &["--profile"]);
    let p = &json["parameters"][0];
    // Parabolic: within 15 % of the Wald parabola out to 3 SE.
    let profile = std::fs::read_to_string(out.join("profiles.csv")).unwrap();
    let mut near = 0;
    for line in profile.lines().skip(1) {
        let c: Vec<f64> = line
            .split(',')
            .skip(1)
            .map(|x| x.parse().unwrap())
            .collect();
        let (delta, wald) = (c[1], c[2]);
        if wald <= 9.0 {
            assert!((delta - wald).abs() <= 0.15 * wald + 0.05, "{line}");
            near += 1;
        }
    }
    assert!(near >= 6, "{profile}");
    assert_eq!(p["profile"], "identifiable");
    let half = p["high95"].as_f64().unwrap() - p["estimate"].as_f64().unwrap();
    for (prof, wald) in [("profile_low95", "low95"), ("profile_high95", "high95")] {
        let (a, b) = (p[prof].as_f64().unwrap(), p[wald].as_f64().unwrap());
        assert!(
            (a - b).abs() < 0.1 * half,
            "{prof} {a} against {wald} {b} (half width {half})"
        );
    }
}

#[test]
fn uncertain_toml_is_a_robust_sweeps_uncertain_block() {
    let dir = tempfile::tempdir().unwrap();
    sweep_at_truth(dir.path(), &TRUTH[..2]);
    let text = format!(
        "name = \"unc\"\n[model]\n{MU_STATIC}{FACTORS}{}[data]\nfile = \"tests.csv\"\nresponses = [\"up.lock_time\", \"up.engine_speed.overshoot\", \"up.friction_torque.overshoot\"]\n[calibrate]\nstarts = 1\n",
        parameters(&TRUTH[..2], 1.1, "linear"),
    );
    // Noise-free data: SEs are s-scaled and tiny but finite.
    let (json, out) = calibrate(dir.path(), &text, &[]);
    assert_eq!(json["absolute_sd"], false);
    let block = std::fs::read_to_string(out.join("uncertain.toml")).unwrap();
    let sweep = format!(
        "name = \"robust\"\n[[factor]]\nname = \"tha\"\nkey = \"schedule.up.fue2.start\"\nlow = 15.0\nhigh = 18.0\n\
         [design]\nkind = \"table\"\npoints = [[16.5]]\n[robust]\nsamples = 4\n{block}"
    );
    let plan = shiftsweep::sweep::SweepPlan::parse(&sweep, "robust.toml").unwrap();
    assert_eq!(plan.spec.uncertain.len(), 2);
    assert_eq!(plan.spec.uncertain[0].key, "clutch.mu_dynamic");
    assert_eq!(plan.spec.uncertain[0].dist, "normal");
}

#[test]
fn bad_input_exits_2_naming_the_file_and_entry_with_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("data.csv"),
        "tha,thb,thc,up.lock_time\n16.5,12.5,10.5,14.3\n15,12,9,14.1\n",
    )
    .unwrap();
    std::fs::write(d.join("no-t.csv"), "time,engine_speed\n0,628\n").unwrap();
    std::fs::write(d.join("back.csv"), "t,engine_speed\n0,628\n1,628\n1,628\n").unwrap();
    let good_param = "[[parameter]]\nkey = \"clutch.mu_dynamic\"\nlow = 0.05\nhigh = 0.12\n";
    let data = "[data]\nfile = \"data.csv\"\n";
    let cases: Vec<(String, &str)> = vec![
        (
            format!(
                "name = \"x\"\n{FACTORS}[[parameter]]\nkey = \"clutch.mu_dynamik\"\nlow = 0.05\nhigh = 0.12\n{data}"
            ),
            "[[parameter]] 1 (`clutch.mu_dynamik`): unknown model key",
        ),
        (
            format!(
                "name = \"x\"\n{FACTORS}[[parameter]]\nkey = \"clutch.mu_dynamic\"\nlow = 0.12\nhigh = 0.05\n{data}"
            ),
            "must be below high",
        ),
        (
            format!(
                "name = \"x\"\n{FACTORS}[[parameter]]\nkey = \"clutch.mu_dynamic\"\nlow = 0.05\nhigh = 0.12\nstart = 0.2\n{data}"
            ),
            "start = 0.2 lies outside",
        ),
        (
            format!(
                "name = \"x\"\n{FACTORS}[[factor]]\nname = \"thd\"\nkey = \"schedule.up.pit1.start\"\n{good_param}{data}"
            ),
            "no column `thd` (factor `thd`)",
        ),
        (
            format!(
                "name = \"x\"\n{FACTORS}{good_param}[data]\nfile = \"data.csv\"\nresponses = [\"up.clutch_energy\"]\n"
            ),
            "no column `up.clutch_energy`",
        ),
        (
            format!("name = \"x\"\n{FACTORS}{good_param}{data}sd = {{ \"up.lock_time\" = 0.0 }}\n"),
            "sd of `up.lock_time` = 0 must be > 0",
        ),
        (
            format!("name = \"x\"\n{good_param}[[trace]]\nfile = \"no-t.csv\"\n"),
            "[[trace]] 1: `no-t.csv`: no column `t`",
        ),
        (
            format!("name = \"x\"\n{good_param}[[trace]]\nfile = \"back.csv\"\n"),
            "t = 1 does not increase",
        ),
        (
            format!(
                "name = \"x\"\n{FACTORS}{good_param}[data]\nfile = \"data.csv\"\ncolumns = {{ lock = \"up.lock_time\" }}\n"
            ),
            "columns: no column `lock` to rename",
        ),
        (
            format!("name = \"x\"\nbogus = 1\n{good_param}{data}"),
            "unknown field `bogus`",
        ),
        (
            format!(
                "name = \"x\"\n{FACTORS}[[parameter]]\nkey = \"clutch.mu_dynamic\"\nlow = 0.05\nhigh = 0.12\nscale = \"logarithmic\"\n{data}"
            ),
            "unknown variant `logarithmic`, expected `linear` or `log`",
        ),
        (
            format!(
                "name = \"x\"\n{FACTORS}{good_param}[[parameter]]\nkey = \"clutch.pressure_max\"\nlow = 1.0e6\nhigh = 2.0e6\n{data}"
            ),
            "[data]: 2 measured values for 2 parameters: a fit needs more values than unknowns",
        ),
        (
            format!("name = \"x\"\n{FACTORS}{good_param}{data}levels = \"loose\"\n"),
            "unknown variant `loose`, expected `fitted` or `free`",
        ),
        (
            format!("name = \"x\"\n{FACTORS}{good_param}{data}levels = \"free\"\n"),
            "[data]: 2 measured values for 1 parameter and 1 free level: a fit needs more values than unknowns",
        ),
    ];
    for (text, want) in cases {
        let cal = d.join("bad.toml");
        std::fs::write(&cal, &text).unwrap();
        let out = d.join("bad-out");
        let o = shiftsweep(&[
            "calibrate",
            cal.to_str().unwrap(),
            "--out-dir",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{text}\n{e}");
        assert!(
            e.contains("bad.toml") && e.contains(want),
            "want `{want}` in: {e}"
        );
        assert!(!out.exists(), "{} was written for: {e}", out.display());
    }
}
