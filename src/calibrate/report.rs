//! report.md of a calibration and its pictures: the parameter table, what
//! is not identifiable, the correlations, every response before and after
//! (mean relative error), the starts and their waterfall, measured against
//! fitted per response, residuals per test, trace overlays and profiles.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use super::Calibration;
use super::file::CalibrationProblem;
use super::residual::Source;
use super::uncertainty::DELTA_CHI2_95;
use crate::report::plot::{self, Curve, PlotError, Style};
use crate::report::sig;
use crate::results::AtomicFile;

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

/// Within this of a bound (in scaled coordinates) an estimate is at it.
const AT_BOUND: f64 = 1e-4;

fn file_name(prefix: &str, name: &str) -> String {
    let clean: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{prefix}-{clean}.png")
}

fn percent(x: f64) -> String {
    format!("{:.2} %", 100.0 * x)
}

/// Writes report.md and its pictures into `dir`.
pub fn write(dir: &Path, problem: &CalibrationProblem, cal: &Calibration) -> Result<(), PlotError> {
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
            format!("[{}, {}]", sig(u.low95[j], 5), sig(u.high95[j], 5)),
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
    if u.unidentified.is_empty() {
        md.push_str("Every direction is determined by the data (σᵢ/σ_max ≥ 1e-4).\n");
    }
    for d in &u.unidentified {
        let _ = writeln!(
            md,
            "- **not identifiable** (σ/σ_max = {}): {}",
            sig(d.ratio, 2),
            d.meaning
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

    let mut pictures: Vec<(String, String)> = Vec::new();
    let mut costs: Vec<f64> = cal.starts.iter().map(|s| 2.0 * s.cost).collect();
    costs.sort_by(f64::total_cmp);
    plot::chart(
        &dir.join("waterfall.png"),
        "Waterfall: final χ² of the starts, sorted",
        "start (sorted by χ²)",
        "χ²",
        &[Curve {
            name: "final χ²".into(),
            points: costs
                .iter()
                .enumerate()
                .map(|(i, &c)| (i as f64, c))
                .collect(),
            style: Style::LineDots,
        }],
        true,
    )?;
    pictures.push(("waterfall".into(), "waterfall.png".into()));

    // Measured against fitted, per response; residuals per test.
    let mut residual_curves: Vec<Curve> = Vec::new();
    for (j, &k) in problem.responses.iter().enumerate() {
        let name = crate::metrics::response_names()[k].clone();
        let idx: Vec<usize> = (0..cal.rows.len())
            .filter(|&i| matches!(cal.rows[i].row.source, Source::Response { response, .. } if response == j))
            .collect();
        let pts = |values: &[f64]| -> Vec<(f64, f64)> {
            idx.iter()
                .map(|&i| (cal.rows[i].row.measured, values[i]))
                .collect()
        };
        let lo = idx
            .iter()
            .map(|&i| cal.rows[i].row.measured)
            .fold(f64::INFINITY, f64::min);
        let hi = idx
            .iter()
            .map(|&i| cal.rows[i].row.measured)
            .fold(f64::NEG_INFINITY, f64::max);
        let mut curves = vec![Curve {
            name: "y = x".into(),
            points: vec![(lo, lo), (hi, hi)],
            style: Style::Reference,
        }];
        if let Some(b) = &cal.before {
            curves.push(Curve {
                name: "start".into(),
                points: pts(b),
                style: Style::Dots,
            });
        }
        curves.push(Curve {
            name: "estimate".into(),
            points: pts(&cal.fitted),
            style: Style::Dots,
        });
        let file = file_name("fit", &name);
        plot::chart(
            &dir.join(&file),
            &format!("{name}: simulated against measured"),
            "measured",
            "simulated",
            &curves,
            false,
        )?;
        pictures.push((format!("{name}: simulated against measured"), file));
        residual_curves.push(Curve {
            name,
            points: idx
                .iter()
                .map(|&i| {
                    let test = match cal.rows[i].row.source {
                        Source::Response { test, .. } => test,
                        Source::Trace { .. } => unreachable!("a response row"),
                    };
                    (
                        test as f64,
                        (cal.fitted[i] - cal.rows[i].row.measured) / cal.rows[i].row.sd,
                    )
                })
                .collect(),
            style: Style::Dots,
        });
    }
    if !problem.tests.is_empty() {
        let n = problem.tests.len() as f64;
        for level in [-2.0, 2.0] {
            residual_curves.push(Curve {
                name: "±2".into(),
                points: vec![(0.0, level), (n - 1.0, level)],
                style: Style::Reference,
            });
        }
        plot::chart(
            &dir.join("residuals.png"),
            "Weighted residuals per test",
            "test (row of the data file)",
            "(simulated − measured)/sd",
            &residual_curves,
            false,
        )?;
        pictures.push(("residuals per test".into(), "residuals.png".into()));
    }

    // Trace overlays.
    for (t, tr) in problem.traces.iter().enumerate() {
        for (s, &signal) in tr.signals.iter().enumerate() {
            let idx: Vec<usize> = (0..cal.rows.len())
                .filter(|&i| matches!(cal.rows[i].row.source, Source::Trace { trace, signal: g, .. } if trace == t && g == s))
                .collect();
            let at = |i: usize| match cal.rows[i].row.source {
                Source::Trace { sample, .. } => tr.t[sample],
                Source::Response { .. } => unreachable!("a trace row"),
            };
            let name = crate::model::rhs::SIGNAL_NAMES[signal];
            let mut curves = vec![Curve {
                name: "measured".into(),
                points: idx
                    .iter()
                    .map(|&i| (at(i), cal.rows[i].row.measured))
                    .collect(),
                style: Style::Dots,
            }];
            if let Some(b) = &cal.before {
                curves.push(Curve {
                    name: "start".into(),
                    points: idx.iter().map(|&i| (at(i), b[i])).collect(),
                    style: Style::Line,
                });
            }
            curves.push(Curve {
                name: "estimate".into(),
                points: idx.iter().map(|&i| (at(i), cal.fitted[i])).collect(),
                style: Style::Line,
            });
            let file = file_name(&format!("trace{}", t + 1), name);
            plot::chart(
                &dir.join(&file),
                &format!("{}: {name}", tr.file),
                "t (s)",
                name,
                &curves,
                false,
            )?;
            pictures.push((format!("trace {}: {name}", tr.file), file));
        }
    }

    // Profiles against the Wald parabola.
    if let Some(profiles) = &cal.profiles {
        for (j, p) in profiles.iter().enumerate() {
            let (hat, se) = (cal.theta[j], u.se[j]);
            let lo = p.theta.first().copied().unwrap_or(hat);
            let hi = p.theta.last().copied().unwrap_or(hat);
            let wald: Vec<(f64, f64)> = (0..=60)
                .map(|i| {
                    let t = lo + (hi - lo) * i as f64 / 60.0;
                    (t, ((t - hat) / se).powi(2))
                })
                .collect();
            let file = file_name("profile", &p.key);
            plot::chart(
                &dir.join(&file),
                &format!("Profile of {} ({})", p.key, p.verdict()),
                &p.key,
                "Δχ²",
                &[
                    Curve {
                        name: "profile".into(),
                        points: p
                            .theta
                            .iter()
                            .copied()
                            .zip(p.delta.iter().copied())
                            .collect(),
                        style: Style::LineDots,
                    },
                    Curve {
                        name: "Wald parabola".into(),
                        points: if se.is_finite() { wald } else { Vec::new() },
                        style: Style::Line,
                    },
                    Curve {
                        name: "Δχ² = 3.84".into(),
                        points: vec![(lo, DELTA_CHI2_95), (hi, DELTA_CHI2_95)],
                        style: Style::Reference,
                    },
                ],
                false,
            )?;
            pictures.push((format!("profile of {}", p.key), file));
        }
    }
    md.push_str(&crate::report::figures::markdown_section(
        "Pictures",
        "The waterfall (a plateau of equal χ² is a global optimum found again), simulated against measured per response, residuals per test, traces and profiles.",
        &pictures,
    ));
    AtomicFile::write(&dir.join("report.md"), md.as_bytes()).map_err(|e| PlotError {
        path: dir.join("report.md").display().to_string(),
        message: e.to_string(),
    })
}

/// A Markdown table from rows (the first the header).
fn table(rows: &[Vec<String>]) -> String {
    let mut out = String::new();
    for (i, r) in rows.iter().enumerate() {
        let _ = writeln!(out, "| {} |", r.join(" | "));
        if i == 0 {
            let _ = writeln!(out, "|{}", "---|".repeat(r.len()));
        }
    }
    out
}
