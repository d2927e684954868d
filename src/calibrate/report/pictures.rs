//! report.md's pictures, each with its caption: the starts' waterfall,
//! simulated against measured per response, residuals per test, trace
//! overlays and the profiles against their Wald parabolas.

use std::path::Path;

use crate::calibrate::Calibration;
use crate::calibrate::file::CalibrationProblem;
use crate::calibrate::residual::Source;
use crate::calibrate::uncertainty::DELTA_CHI2_95;
use crate::report::plot::{self, Curve, PlotError, Style};

/// A captioned picture: (caption, file name in the report's folder).
type Picture = (String, String);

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

/// The waterfall: the starts' final χ², sorted.
fn waterfall(dir: &Path, cal: &Calibration) -> Result<Vec<Picture>, PlotError> {
    let mut pictures: Vec<Picture> = Vec::new();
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

    Ok(pictures)
}

/// Simulated against measured per response, and the weighted residuals
/// per test.
fn fits(
    dir: &Path,
    problem: &CalibrationProblem,
    cal: &Calibration,
) -> Result<Vec<Picture>, PlotError> {
    let mut pictures: Vec<Picture> = Vec::new();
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

    Ok(pictures)
}

/// Each trace's signals, measured, at the start and at the estimate.
fn traces(
    dir: &Path,
    problem: &CalibrationProblem,
    cal: &Calibration,
) -> Result<Vec<Picture>, PlotError> {
    let mut pictures: Vec<Picture> = Vec::new();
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

    Ok(pictures)
}

/// Each profile against the Wald parabola and the 95 % threshold.
fn profiles(dir: &Path, cal: &Calibration) -> Result<Vec<Picture>, PlotError> {
    let mut pictures: Vec<Picture> = Vec::new();
    let u = &cal.uncertainty;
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
    Ok(pictures)
}

/// Draws every picture into `dir`; their captions and files, in order.
pub fn draw(
    dir: &Path,
    problem: &CalibrationProblem,
    cal: &Calibration,
) -> Result<Vec<Picture>, PlotError> {
    let mut all = waterfall(dir, cal)?;
    all.extend(fits(dir, problem, cal)?);
    all.extend(traces(dir, problem, cal)?);
    all.extend(profiles(dir, cal)?);
    Ok(all)
}
