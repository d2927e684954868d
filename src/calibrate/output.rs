//! A calibration's files: parameters.csv, correlation.csv, residuals.csv,
//! starts.csv, calibrated.toml (a model file `simulate --model` and a sweep's
//! `model_file` take), uncertain.toml (`[[uncertain]]` entries for a robust
//! sweep), profiles.csv (with `--profile`) and the `--json` summary. Each is written whole or not at all.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::{Value, json};

use super::Calibration;
use super::file::CalibrationProblem;
use crate::results::AtomicFile;
use crate::results::csv::fmt_float;

/// Correlations above this make independent draws of the estimates wrong.
pub const STRONG_CORRELATION: f64 = 0.5;

/// A CSV cell: shortest round-trip form, empty where not finite or absent.
fn cell(x: Option<f64>) -> String {
    x.filter(|v| v.is_finite())
        .map(fmt_float)
        .unwrap_or_default()
}

/// `key,estimate,se,low95,high95,profile_low95,profile_high95,start,low,high`.
pub fn parameters_csv(problem: &CalibrationProblem, cal: &Calibration) -> String {
    let mut out =
        String::from("key,estimate,se,low95,high95,profile_low95,profile_high95,start,low,high\n");
    let u = &cal.uncertainty;
    for (j, q) in problem.parameters.iter().enumerate() {
        let prof = cal.profiles.as_ref().map(|p| &p[j]);
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{}",
            q.key,
            cell(Some(cal.theta[j])),
            cell(Some(u.se[j])),
            cell(Some(u.low95[j])),
            cell(Some(u.high95[j])),
            cell(prof.and_then(|p| p.low95)),
            cell(prof.and_then(|p| p.high95)),
            cell(Some(q.start)),
            cell(Some(q.low)),
            cell(Some(q.high)),
        );
    }
    out
}

/// The correlation matrix with a `key` column.
pub fn correlation_csv(problem: &CalibrationProblem, cal: &Calibration) -> String {
    let keys: Vec<&str> = problem.parameters.iter().map(|q| q.key.as_str()).collect();
    let mut out = format!("key,{}\n", keys.join(","));
    for (k, row) in keys.iter().zip(&cal.uncertainty.correlation) {
        let cells: Vec<String> = row.iter().map(|&c| cell(Some(c))).collect();
        let _ = writeln!(out, "{k},{}", cells.join(","));
    }
    out
}

/// `test,response,measured,fitted,sd,residual`.
pub fn residuals_csv(cal: &Calibration) -> String {
    let mut out = String::from("test,response,measured,fitted,sd,residual\n");
    for (n, &f) in cal.rows.iter().zip(&cal.fitted) {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{}",
            n.test,
            n.response,
            cell(Some(n.row.measured)),
            cell(Some(f)),
            cell(Some(n.row.sd)),
            cell(Some((f - n.row.measured) / n.row.sd)),
        );
    }
    out
}

/// Each start: `start,status,iterations,cost,first.KEY…,final.KEY…`.
pub fn starts_csv(problem: &CalibrationProblem, cal: &Calibration) -> String {
    let keys: Vec<&str> = problem.parameters.iter().map(|q| q.key.as_str()).collect();
    let first: Vec<String> = keys.iter().map(|k| format!("first.{k}")).collect();
    let last: Vec<String> = keys.iter().map(|k| format!("final.{k}")).collect();
    let mut out = format!(
        "start,status,iterations,cost,{},{}\n",
        first.join(","),
        last.join(",")
    );
    for (i, s) in cal.starts.iter().enumerate() {
        let theta = |u: &[f64]| -> Vec<String> {
            super::theta_of(problem, u)
                .into_iter()
                .map(|t| cell(Some(t)))
                .collect()
        };
        let _ = writeln!(
            out,
            "{i},{},{},{},{},{}",
            s.stop.name(),
            s.iterations,
            cell(Some(s.cost)),
            theta(&s.first).join(","),
            theta(&s.u).join(",")
        );
    }
    out
}

/// `key,value,delta_chi2,wald_delta_chi2` per profile point: Δχ² of the
/// profile and of the Wald parabola ((θ − θ̂)/se)².
pub fn profiles_csv(cal: &Calibration, profiles: &[super::profile::Profile]) -> String {
    let mut out = String::from("key,value,delta_chi2,wald_delta_chi2\n");
    for (j, p) in profiles.iter().enumerate() {
        let (hat, se) = (cal.theta[j], cal.uncertainty.se[j]);
        for (&t, &d) in p.theta.iter().zip(&p.delta) {
            let _ = writeln!(
                out,
                "{},{},{},{}",
                p.key,
                cell(Some(t)),
                cell(Some(d)),
                cell(Some(((t - hat) / se).powi(2)))
            );
        }
    }
    out
}

/// A TOML float: always with a point or an exponent.
fn toml_float(x: f64) -> String {
    format!("{x:?}")
}

/// The `[model]` overrides plus the estimates, as a model file.
pub fn calibrated_toml(problem: &CalibrationProblem, cal: &Calibration) -> String {
    let mut out = format!(
        "# Calibrated model of `{}` ({}): the calibration's [model] overrides\n\
         # and the estimates. `shiftsweep simulate --model` takes it, and a sweep\n\
         # file takes it as `model_file = \"PATH\"`.\n",
        problem.name, problem.file
    );
    let estimated = |k: &str| problem.parameters.iter().any(|q| q.key == k);
    let mut fixed = Vec::new();
    crate::model::flatten("", &problem.model, &mut fixed);
    fixed.retain(|(k, _)| !estimated(k));
    if !fixed.is_empty() {
        out.push_str("\n# Fixed by the calibration file.\n");
        for (k, v) in fixed {
            let _ = writeln!(out, "\"{k}\" = {v}");
        }
    }
    out.push_str("\n# Estimated (± one standard error).\n");
    for (j, q) in problem.parameters.iter().enumerate() {
        let _ = writeln!(
            out,
            "\"{}\" = {}  # ± {}",
            q.key,
            toml_float(cal.theta[j]),
            crate::report::sig(cal.uncertainty.se[j], 3)
        );
    }
    out
}

/// `[[uncertain]]` normal entries (mean = estimate, sd = se, truncated to
/// the bounds), with a comment naming every strong correlation.
pub fn uncertain_toml(problem: &CalibrationProblem, cal: &Calibration) -> String {
    let u = &cal.uncertainty;
    let mut out = format!(
        "# The estimates of `{}` as uncertain parameters, to paste into a robust\n\
         # sweep: normal, mean = estimate, sd = standard error, truncated to the\n\
         # calibration's bounds.\n",
        problem.name
    );
    let p = problem.parameters.len();
    let mut strong = Vec::new();
    for a in 0..p {
        for b in a + 1..p {
            let r = u.correlation[a][b];
            if r.abs() > STRONG_CORRELATION {
                strong.push(format!(
                    "#   {} and {}: r = {:.2}",
                    problem.parameters[a].key, problem.parameters[b].key, r
                ));
            }
        }
    }
    if !strong.is_empty() {
        out.push_str(
            "#\n# These estimates are correlated beyond 0.5, so independent draws misstate\n\
             # their joint uncertainty (the robust study's spread is then too wide or\n\
             # too narrow along their combination):\n",
        );
        for s in strong {
            out.push_str(&s);
            out.push('\n');
        }
    }
    for (j, q) in problem.parameters.iter().enumerate() {
        if !(u.se[j].is_finite() && u.se[j] > 0.0) {
            let _ = writeln!(
                out,
                "\n# {}: no finite standard error (not identifiable); not drawn.",
                q.key
            );
            continue;
        }
        let _ = write!(
            out,
            "\n[[uncertain]]\nkey = \"{}\"\ndist = \"normal\"\nmean = {}\nsd = {}\nlow = {}\nhigh = {}\n",
            q.key,
            toml_float(cal.theta[j]),
            toml_float(u.se[j]),
            toml_float(q.low),
            toml_float(q.high)
        );
    }
    out
}

/// A number or null.
fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// The `--json` summary.
pub fn json(problem: &CalibrationProblem, cal: &Calibration) -> Value {
    let u = &cal.uncertainty;
    let parameters: Vec<Value> = problem
        .parameters
        .iter()
        .enumerate()
        .map(|(j, q)| {
            let prof = cal.profiles.as_ref().map(|p| &p[j]);
            json!({
                "key": q.key,
                "estimate": num(cal.theta[j]),
                "se": num(u.se[j]),
                "low95": num(u.low95[j]),
                "high95": num(u.high95[j]),
                "profile_low95": prof.and_then(|p| p.low95).map(num),
                "profile_high95": prof.and_then(|p| p.high95).map(num),
                "profile": prof.map(|p| p.verdict()),
                "suspect_derivatives": cal.solution().suspect[j],
            })
        })
        .collect();
    let direction = |d: &super::uncertainty::Direction| {
        json!({
            "ratio": num(d.ratio),
            "width95": num(d.width95),
            "direction": problem.parameters.iter().zip(&d.vector)
                .map(|(q, v)| (q.key.clone(), num(*v)))
                .collect::<serde_json::Map<_, _>>(),
            "meaning": d.meaning,
        })
    };
    let identifiability: Vec<Value> = u.unidentified.iter().map(direction).collect();
    let poorly: Vec<Value> = u.poorly_determined.iter().map(direction).collect();
    let keys = |j: usize| problem.parameters[j].key.clone();
    let correlated: Vec<Value> = u
        .correlated
        .iter()
        .map(|c| json!({"a": keys(c.a), "b": keys(c.b), "correlation": num(c.r)}))
        .collect();
    let at_bound: Vec<String> = u.at_bound.iter().map(|&j| keys(j)).collect();
    let starts: Vec<Value> = cal
        .starts
        .iter()
        .map(|s| {
            json!({
                "status": s.stop.name(),
                "iterations": s.iterations,
                "cost": num(s.cost),
                "estimate": super::theta_of(problem, &s.u),
            })
        })
        .collect();
    let work = |w: &super::Work| json!({"batches": w.batches, "runs": w.runs, "largest_batch": w.largest_batch, "wall_s": w.wall_s});
    json!({
        "name": problem.name,
        "parameters": parameters,
        "cost": num(cal.solution().cost),
        "chi2": num(u.chi2),
        "dof": u.dof,
        "free_levels": problem.offsets(),
        "absolute_sd": u.absolute,
        "s2": num(u.s2),
        "p_value": u.p_value.map(num),
        "best_start": cal.best,
        "starts": starts,
        "singular_values": u.singular.iter().map(|&s| num(s)).collect::<Vec<_>>(),
        "identifiability": identifiability,
        "poorly_determined": poorly,
        "correlated": correlated,
        "at_bound": at_bound,
        "work": {"fit": work(&cal.fit_work), "profiles": work(&cal.profile_work)},
        "device": cal.device,
    })
}

/// Writes every file but the report into `dir`.
pub fn write(dir: &Path, problem: &CalibrationProblem, cal: &Calibration) -> std::io::Result<()> {
    let files = [
        ("parameters.csv", parameters_csv(problem, cal)),
        ("correlation.csv", correlation_csv(problem, cal)),
        ("residuals.csv", residuals_csv(cal)),
        ("starts.csv", starts_csv(problem, cal)),
        ("calibrated.toml", calibrated_toml(problem, cal)),
        ("uncertain.toml", uncertain_toml(problem, cal)),
    ];
    for (name, text) in files {
        AtomicFile::write(&dir.join(name), text.as_bytes())?;
    }
    if let Some(p) = &cal.profiles {
        AtomicFile::write(&dir.join("profiles.csv"), profiles_csv(cal, p).as_bytes())?;
    }
    Ok(())
}
