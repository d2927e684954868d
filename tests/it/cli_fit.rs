//! The `shiftsweep fit` command as a user runs it: the report, the JSON and
//! surface files, rows left out, and bad input (exit status 2).

use std::path::{Path, PathBuf};

use crate::common::{shiftsweep, stderr};

fn seed_up() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/seed_upshift_tables_6_8.csv")
}

#[test]
fn fit_json_has_every_number_and_the_surface_file_evaluates() {
    let dir = tempfile::tempdir().unwrap();
    let surface = dir.path().join("sub/surface.csv");
    let data = seed_up();
    let o = shiftsweep(&[
        "fit",
        data.to_str().unwrap(),
        "--factors",
        "tha,thb,thc",
        "--response",
        "dT_in",
        "--json",
        "--surface",
        surface.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "response",
        "model",
        "terms",
        "anova",
        "r2",
        "adj_r2",
        "pred_r2",
        "adeq_precision",
        "residual",
        "lack_of_fit",
    ] {
        assert!(v.get(key).is_some(), "no {key}");
    }
    assert_eq!(v["model"]["df"], 9);
    assert!((v["model"]["f"].as_f64().unwrap() - 69.28).abs() < 0.005);
    let terms = v["terms"].as_array().unwrap();
    assert_eq!(terms.len(), 10);
    for key in ["name", "coef_actual", "coef_coded", "se", "t", "p"] {
        assert!(terms[1].get(key).is_some(), "no terms[].{key}");
    }
    // The centre point is replicated five times: lack of fit is tested.
    assert_eq!(v["lack_of_fit"]["pure_error"]["df"], 4);

    // ŷ from the surface CSV's actual-unit coefficients at run 1 (15, 12.5, 12).
    let csv = std::fs::read_to_string(&surface).unwrap();
    assert!(csv.starts_with("term,coef_actual,coef_coded,se,t,p\n"));
    let x: [(&str, f64); 3] = [("tha", 15.0), ("thb", 12.5), ("thc", 12.0)];
    let (yhat, scale) = polynomial(
        csv.lines().skip(1).map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            (cells[0].to_string(), cells[1].parse::<f64>().unwrap())
        }),
        &x,
    );
    // The same prediction from the JSON's coded coefficients at the coded
    // point ((15, 12.5, 12) in the box [15, 18] × [12, 13] × [9, 12] is
    // (−1, 0, 1)): the two forms are one polynomial, so they agree to the
    // rounding of the sums, a few ε times the sum of the terms' magnitudes.
    let coded: [(&str, f64); 3] = [("tha", -1.0), ("thb", 0.0), ("thc", 1.0)];
    let (ycoded, coded_scale) = polynomial(
        terms.iter().map(|t| {
            (
                t["name"].as_str().unwrap().to_string(),
                t["coef_coded"].as_f64().unwrap(),
            )
        }),
        &coded,
    );
    let bound = 32.0 * f64::EPSILON * (scale + coded_scale);
    assert!(
        (yhat - ycoded).abs() <= bound,
        "actual {yhat} vs coded {ycoded} (bound {bound:e})"
    );
}

/// A surface term's monomial (`1`, `tha`, `tha^2`, `tha*thb`) at a point.
fn monomial(name: &str, at: &[(&str, f64)]) -> f64 {
    name.split('*')
        .map(|f| {
            let (base, pow) = f
                .split_once('^')
                .map_or((f, 1), |(b, p)| (b, p.parse().unwrap()));
            at.iter()
                .find(|(n, _)| *n == base)
                .map_or(1.0, |(_, v)| v.powi(pow))
        })
        .product()
}

/// Σ cᵢ·termᵢ(x) over (term, coefficient) pairs, and Σ |cᵢ·termᵢ(x)| for the
/// rounding bound.
fn polynomial(terms: impl Iterator<Item = (String, f64)>, at: &[(&str, f64)]) -> (f64, f64) {
    terms.fold((0.0, 0.0), |(s, a), (name, c)| {
        let t = c * monomial(&name, at);
        (s + t, a + t.abs())
    })
}

#[test]
fn fit_prints_the_anova_and_counts_rows_left_out() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("r.csv");
    let mut text = std::fs::read_to_string(seed_up()).unwrap();
    text.push_str("17,15,12,9,no_lock,,,,,\n18,18,13,12,non_finite,1,2,3,4,5\n");
    std::fs::write(&data, text).unwrap();
    let fit = |extra: &[&str]| {
        let mut args = vec![
            "fit",
            data.to_str().unwrap(),
            "--factors",
            "tha,thb,thc",
            "--response",
            "dOmega_e",
        ];
        args.extend_from_slice(extra);
        shiftsweep(&args)
    };
    let o = fit(&[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("2 rows with a status other than ok left out"),
        "{}",
        stderr(&o)
    );
    let out = String::from_utf8(o.stdout).unwrap();
    for section in [
        "ANOVA",
        "Lack of fit",
        "Pure error",
        "Cor total",
        "Predicted R²",
        "Adeq precision",
        "In actual units",
    ] {
        assert!(out.contains(section), "no {section} in\n{out}");
    }
    assert!(out.contains("Rows: 17"));
    // Kept, the failed rows without a value are still left out (and counted).
    let o = fit(&["--include-failed", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["rows"]["used"], 18);
    assert_eq!(v["rows"]["missing_left_out"], 1);
}

#[test]
fn fit_bad_input_exits_2_naming_what_is_wrong() {
    let data = seed_up();
    let d = data.to_str().unwrap();
    let cases: [(&[&str], &str); 4] = [
        (
            &["--factors", "tha,thb,thx", "--response", "dT_in"],
            "no column `thx` (did you mean `thc`?)",
        ),
        (
            &["--factors", "tha,thb,thc", "--response", "dT_inn"],
            "no column `dT_inn`",
        ),
        (
            &[
                "--factors",
                "tha,thb,thc",
                "--response",
                "dT_in",
                "--reduce",
                "1.5",
            ],
            "1.5 must lie in (0, 1)",
        ),
        (
            &[
                "--factors",
                "tha,thb,thc",
                "--response",
                "dT_in",
                "--model",
                "cubic",
            ],
            "cannot fit the 20 terms",
        ),
    ];
    for (args, message) in cases {
        let mut all = vec!["fit", d];
        all.extend_from_slice(args);
        let o = shiftsweep(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
        assert!(o.stdout.is_empty());
    }
}

#[test]
fn fit_codes_a_sweep_by_its_factor_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("up.csv");
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/paper-upshift-bbd.toml");
    let o = shiftsweep(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = shiftsweep(&[
        "fit",
        out.to_str().unwrap(),
        "--factors",
        "tha,thb,thc",
        "--response",
        "up.engine_speed.dip",
        "--model",
        "auto",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["coding"], "meta");
    assert_eq!(v["unit"], "rad/s");
    assert_eq!(v["factors"][0]["low"], 15.0);
    assert_eq!(v["factors"][0]["high"], 18.0);
    assert!(v["sequential"].as_array().unwrap().len() >= 3);
    // Replicated centre points of a deterministic simulator agree exactly.
    assert!(v["lack_of_fit"].is_null());
    assert_eq!(
        v["lack_of_fit_note"],
        "pure error is zero (the replicates agree exactly)"
    );
}

/// `fit --at` on the seed's Box–Behnken design at its centre, in closed
/// form: the quadratic's fitted mean there is the mean of the five centre
/// runs (b₀ = ȳ_centre on a BBD, so x₀ᵀ(XᵀX)⁻¹x₀ = 1/5), its 95 % confidence
/// interval ± t(0.975, 7)·√(MSE/5) and one new run's ± t·√(MSE·(1 + 1/5)).
/// A factor it does not know, or a value that is no number, exits 2.
#[test]
fn fit_predicts_at_a_point_with_its_intervals() {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    let data = seed_up();
    let d = data.to_str().unwrap();
    let args = ["fit", d, "--factors", "tha,thb,thc", "--response", "dT_out"];
    let mut with_at = args.to_vec();
    with_at.extend(["--at", "tha=16.5,thb=12.5", "--json"]);
    let o = shiftsweep(&with_at);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let p = &v["prediction"];
    assert_eq!(p["at"]["thc"], 10.5, "thc at the middle of its range");
    let text = std::fs::read_to_string(&data).unwrap();
    let centre: Vec<f64> = text
        .lines()
        .filter(|l| l.contains(",16.5,12.5,10.5,"))
        .map(|l| l.split(',').nth(8).unwrap().parse().unwrap())
        .collect();
    assert_eq!(centre.len(), 5);
    let mean = centre.iter().sum::<f64>() / 5.0;
    let value = p["value"].as_f64().unwrap();
    assert!(
        (value - mean).abs() <= 1e-9 * mean,
        "{value} against {mean}"
    );
    let mse = v["residual"]["ms"].as_f64().unwrap();
    let df = v["residual"]["df"].as_f64().unwrap();
    let t = StudentsT::new(0.0, 1.0, df).unwrap().inverse_cdf(0.975);
    for (key, h) in [("mean95", 0.2), ("new95", 1.2)] {
        let half = 0.5 * (p[key][1].as_f64().unwrap() - p[key][0].as_f64().unwrap());
        let want = t * (mse * h).sqrt();
        assert!(
            (half - want).abs() <= 1e-9 * want,
            "{key}: {half} against {want}"
        );
    }
    let mut plain = args.to_vec();
    plain.extend(["--at", "tha=16.5,thb=12.5"]);
    let o = shiftsweep(&plain);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("Prediction at tha = 16.5, thb = 12.5, thc = 10.5:"),
        "{out}"
    );
    for (bad, says) in [
        ("thx=1", "`thx` is not among the factors"),
        ("tha=fast", "is not a number"),
        ("tha", "is not FACTOR=VALUE"),
    ] {
        let mut all = args.to_vec();
        all.extend(["--at", bad]);
        let o = shiftsweep(&all);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(stderr(&o).contains(says), "{bad}: {}", stderr(&o));
    }
}
