//! report.md's text, section by section: the summary, the parameter table,
//! what the data do not determine, the correlations, every response before
//! and after, and the starts.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::calibrate::Calibration;
use crate::calibrate::file::CalibrationProblem;
use crate::calibrate::uncertainty::AT_BOUND;
use crate::report::sig;
use crate::report::table::table;

/// Per response (or trace signal), in order of appearance: the mean of
/// |simulated − measured|/|measured| at the start and at the estimate.
pub fn relative_errors(cal: &Calibration) -> Vec<(String, Option<f64>, f64)> {
    let mut order: Vec<String> = Vec::new();
    let mut sums: BTreeMap<String, (f64, f64, usize)> = BTreeMap::new();
    for (i, n) in cal.rows.iter().enumerate() {
        let m = n.row.measured;
        if m == 0.0 {
            continue;
        }
        let before = cal
            .before
            .as_ref()
            .map_or(f64::NAN, |b| (b[i] - m).abs() / m.abs());
        let after = (cal.fitted[i] - m).abs() / m.abs();
        let e = sums.entry(n.response.clone()).or_insert_with(|| {
            order.push(n.response.clone());
            (0.0, 0.0, 0)
        });
        e.0 += before;
        e.1 += after;
        e.2 += 1;
    }
    order
        .into_iter()
        .map(|k| {
            let (b, a, c) = sums[&k];
            let before = b / c as f64;
            (k, before.is_finite().then_some(before), a / c as f64)
        })
        .collect()
}

fn percent(x: f64) -> String {
    format!("{:.2} %", 100.0 * x)
}

/// The title, the data and the best start's fit, and the work it took.
pub fn summary(problem: &CalibrationProblem, cal: &Calibration) -> String {
    let mut md = String::new();
    let u = &cal.uncertainty;
    let sol = cal.solution();
    let _ = writeln!(md, "# Calibration `{}`\n", problem.name);
    let _ = writeln!(
        md,
        "{} residuals from {} tests and {} traces; {} parameters; {} starts on {}.\n",
        cal.rows.len(),
        problem.tests.len(),
        problem.traces.len(),
        problem.parameters.len(),
        cal.starts.len(),
        cal.device
    );
    if problem.offsets() > 0 {
        let _ = writeln!(
            md,
            "Levels free (`[data] levels = \"free\"`): each of the {} measured responses has an offset of its own, fitted with the parameters, so only their variation over the tests is fitted; a fitted value is the simulation less its response's offset.\n",
            problem.offsets()
        );
    }
    let _ = writeln!(
        md,
        "Best start {}: χ² = {} with {} degrees of freedom{}; stopped by {} after {} iterations.\n",
        cal.best,
        sig(u.chi2, 6),
        u.dof,
        match u.p_value {
            Some(p) => format!(
                " (every sd given: χ²/dof = {}, p = {})",
                sig(u.chi2 / u.dof as f64, 4),
                sig(p, 3)
            ),
            None => format!(
                " (weights without sd: standard errors scaled by s = √(χ²/dof) = {})",
                sig(u.s2.sqrt(), 4)
            ),
        },
        sol.stop.name(),
        sol.iterations
    );
    let _ = writeln!(
        md,
        "Work: fit {} batches, {} runs (largest batch {}), {:.1} s; profiles {} batches, {} runs, {:.1} s.\n",
        cal.fit_work.batches,
        cal.fit_work.runs,
        cal.fit_work.largest_batch,
        cal.fit_work.wall_s,
        cal.profile_work.batches,
        cal.profile_work.runs,
        cal.profile_work.wall_s
    );

    md
}

/// The estimates with their standard errors, Wald and profile intervals,
/// starts, bounds and scales.
pub fn parameters(problem: &CalibrationProblem, cal: &Calibration) -> String {
    let mut md = String::new();
    let u = &cal.uncertainty;
    let sol = cal.solution();
    md.push_str("## Parameters\n\n");
    let mut rows = vec![vec![
        "key".to_string(),
        "estimate".into(),
        "se".into(),
        "Wald 95 %".into(),
        "profile 95 %".into(),
        "start".into(),
        "bounds".into(),
        "scale".into(),
    ]];
    for (j, q) in problem.parameters.iter().enumerate() {
        let prof = cal.profiles.as_ref().map(|p| &p[j]);
        let side = |x: Option<f64>| x.map_or("open".to_string(), |v| sig(v, 5));
        let at_bound = match sol.u[j] {
            u if u <= AT_BOUND => " (at low)",
            u if u >= 1.0 - AT_BOUND => " (at high)",
            _ => "",
        };
        rows.push(vec![
            format!("`{}`", q.key),
            format!("{}{at_bound}", sig(cal.theta[j], 6)),
            sig(u.se[j], 3),
            if u.low95[j].is_finite() {
                format!("[{}, {}]", sig(u.low95[j], 5), sig(u.high95[j], 5))
            } else {
                "—".into()
            },
            prof.map_or("—".into(), |p| {
                format!("[{}, {}] ({})", side(p.low95), side(p.high95), p.verdict())
            }),
            sig(q.start, 5),
            format!("[{}, {}]", sig(q.low, 4), sig(q.high, 4)),
            q.scale.name().into(),
        ]);
    }
    md.push_str(&table(&rows));
    if sol.u.iter().any(|&u| u <= AT_BOUND || u >= 1.0 - AT_BOUND) {
        md.push_str(
            "\nAn estimate at a bound is where the data push the parameter past its range: \
             its Wald interval (from the local curvature) does not describe it, and the model \
             may lack what the data show.\n",
        );
    }

    md
}

/// The scaled Jacobian's singular values, the directions the data do not
/// determine, and the derivatives that disagree.
pub fn identifiability(problem: &CalibrationProblem, cal: &Calibration) -> String {
    let mut md = String::new();
    let u = &cal.uncertainty;
    let sol = cal.solution();
    md.push_str("\n## Identifiability\n\n");
    let ratios: Vec<String> = u
        .singular
        .iter()
        .map(|s| sig(s / u.singular[0].max(f64::MIN_POSITIVE), 3))
        .collect();
    let _ = writeln!(
        md,
        "Singular values of the scaled Jacobian relative to the largest: {}.\n",
        ratios.join(", ")
    );
    if u.all_determined() {
        md.push_str(
            "Every direction is determined by the data (σᵢ/σ_max ≥ 1e-4, every 95 % region \
             narrower than a tenth of the scaled box, no pair correlated at 0.99, no estimate \
             at a bound).\n",
        );
    }
    for d in &u.unidentified {
        let _ = writeln!(
            md,
            "- **not identifiable** (σ/σ_max = {}): {}",
            sig(d.ratio, 2),
            d.meaning
        );
    }
    for d in &u.poorly_determined {
        let _ = writeln!(
            md,
            "- **poorly determined** (its 95 % region spans {} of the scaled box; σ/σ_max = {}): {}",
            sig(d.width95, 2),
            sig(d.ratio, 2),
            d.meaning
        );
    }
    for c in &u.correlated {
        let _ = writeln!(
            md,
            "- **poorly determined**: `{}` and `{}` (correlation {}): the data do not tell them apart",
            problem.parameters[c.a].key,
            problem.parameters[c.b].key,
            sig(c.r, 4)
        );
    }
    for &j in &u.at_bound {
        let _ = writeln!(
            md,
            "- **at a bound**: `{}` = {} (no Wald interval: its profile, `--profile`, says what the data allow)",
            problem.parameters[j].key,
            sig(cal.theta[j], 6)
        );
    }
    let suspect: Vec<String> = problem
        .parameters
        .iter()
        .zip(&sol.suspect)
        .filter(|(_, n)| **n > 0)
        .map(|(q, n)| format!("`{}` ({n} residuals)", q.key))
        .collect();
    if !suspect.is_empty() {
        let _ = writeln!(
            md,
            "\nDerivatives whose forward and backward differences disagree beyond noise at the \
             estimate (a kink or jump inside the difference step; the central difference was \
             used): {}.",
            suspect.join(", ")
        );
    }

    md
}

/// The estimates' correlation matrix.
pub fn correlations(problem: &CalibrationProblem, cal: &Calibration) -> String {
    let mut md = String::new();
    let u = &cal.uncertainty;
    md.push_str("\n## Correlations\n\n");
    let mut rows = vec![
        std::iter::once(String::new())
            .chain(problem.parameters.iter().map(|q| format!("`{}`", q.key)))
            .collect::<Vec<_>>(),
    ];
    for (q, r) in problem.parameters.iter().zip(&u.correlation) {
        rows.push(
            std::iter::once(format!("`{}`", q.key))
                .chain(r.iter().map(|c| format!("{c:.3}")))
                .collect(),
        );
    }
    md.push_str(&table(&rows));

    md
}

/// Every response's mean relative error at the start and at the estimate.
pub fn before_and_after(cal: &Calibration) -> String {
    let mut md = String::new();
    md.push_str("\n## Before and after\n\nMean relative error |simulated − measured|/|measured| per response, at the start and at the estimate.\n\n");
    let mut rows = vec![vec![
        "response".to_string(),
        "start".into(),
        "estimate".into(),
    ]];
    for (name, before, after) in relative_errors(cal) {
        rows.push(vec![
            format!("`{name}`"),
            before.map_or("—".into(), percent),
            percent(after),
        ]);
    }
    md.push_str(&table(&rows));

    md
}

/// Every start's status, iterations and χ².
pub fn starts(cal: &Calibration) -> String {
    let mut md = String::new();
    md.push_str("\n## Starts\n\n");
    let mut rows = vec![vec![
        "start".to_string(),
        "status".into(),
        "iterations".into(),
        "χ²".into(),
    ]];
    for (i, s) in cal.starts.iter().enumerate() {
        rows.push(vec![
            i.to_string(),
            s.stop.name().into(),
            s.iterations.to_string(),
            sig(2.0 * s.cost, 6),
        ]);
    }
    md.push_str(&table(&rows));

    md
}
