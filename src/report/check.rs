//! Tables for `validate` (backend against the reference) and `bench`
//! (throughput, and the work-precision diagram).

use std::path::Path;

use super::plot::{self, PlotError, Series};
use super::{aligned, short, sig};
use crate::bench::Timing;
use crate::validate::Validation;
use crate::workprecision::{Class, Point};

/// Per response: largest absolute and relative difference, the worst
/// difference as a fraction of its tolerance, and the verdict.
pub fn validation_table(v: &Validation) -> String {
    let mut rows = vec![vec![
        "response".to_string(),
        "max |diff|".into(),
        "unit".into(),
        "max rel".into(),
        "of tolerance".into(),
        "worst run".into(),
        "".into(),
    ]];
    for r in &v.responses {
        rows.push(vec![
            r.response.clone(),
            sig(r.max_abs, 3),
            r.unit.clone(),
            format!("{:.2e}", r.max_rel),
            format!("{:.3}", r.worst_ratio),
            r.worst_run.to_string(),
            if r.ok {
                "ok".into()
            } else if r.missing > 0 {
                format!("FAIL ({} runs miss it on one side)", r.missing)
            } else {
                "FAIL".into()
            },
        ]);
    }
    let mut out = aligned(&rows);
    for s in &v.statuses {
        out.push_str(&format!(
            "run {}: status {} on the backend, {} on the reference\n",
            s.run,
            s.backend.name(),
            s.reference.name()
        ));
    }
    out.push_str(&format!(
        "{} runs: {}\n",
        v.runs.len(),
        if v.ok() {
            "within tolerance"
        } else {
            "OUT OF TOLERANCE"
        }
    ));
    out
}

/// One row per backend: runs/s (the median repetition's and the best), RK4
/// lane-steps/s (the median's) and the clock read before it.
pub fn bench_table(t: &[Timing]) -> String {
    let mut rows = vec![vec![
        "backend".to_string(),
        "precision".into(),
        "runs".into(),
        "wall s".into(),
        "runs/s".into(),
        "best".into(),
        "steps/s".into(),
        "compile s".into(),
        "GHz".into(),
        "device".into(),
    ]];
    for x in t {
        rows.push(vec![
            x.backend.clone(),
            x.precision.clone(),
            x.runs.to_string(),
            format!("{:.3}", x.wall_s),
            format!("{:.0}", x.runs_per_s),
            format!("{:.0}", x.best_runs_per_s),
            format!("{:.3e}", x.steps_per_s),
            format!("{:.3}", x.compile_s),
            x.rates
                .map_or("-".into(), |r| format!("{:.2}", r.clock_ghz)),
            x.adapter.clone(),
        ]);
    }
    aligned(&rows)
}

/// The work-precision table: per dt and backend, runs/s and the worst (median)
/// error of every response class; relative, event times in s.
pub fn work_precision_table(points: &[Point]) -> String {
    let mut head = vec![
        "dt ms".to_string(),
        "backend".into(),
        "precision".into(),
        "runs/s".into(),
    ];
    head.extend(Class::ALL.iter().map(|c| {
        if c.absolute() {
            format!("{} s", c.name())
        } else {
            c.name().to_string()
        }
    }));
    head.push("status ≠".into());
    let mut rows = vec![head];
    for p in points {
        let mut row = vec![
            short(p.dt * 1e3),
            p.backend.clone(),
            p.precision.clone(),
            format!("{:.0}", p.runs_per_s),
        ];
        row.extend(Class::ALL.iter().map(|&c| {
            let s = p.class(c);
            if s.n == 0 {
                "—".to_string()
            } else {
                format!("{:.1e} ({:.1e})", s.worst, s.median)
            }
        }));
        row.push(p.status_mismatches.to_string());
        rows.push(row);
    }
    format!(
        "{}worst (median) error against the f64 reference at the same dt; — where no run's status matched\n",
        aligned(&rows)
    )
}

/// The work-precision diagram: the worst relative error of every response
/// (event times excluded: they are absolute) against runs/s, one line per
/// backend and precision, each point labelled with its dt.
pub fn work_precision_plot(points: &[Point], path: &Path) -> Result<(), PlotError> {
    let mut series: Vec<Series> = Vec::new();
    for p in points {
        let name = format!("{} {}", p.backend, p.precision);
        let point = (
            p.runs_per_s,
            p.worst_relative(),
            format!(" {} ms", short(p.dt * 1e3)),
        );
        match series.iter_mut().find(|s| s.name == name) {
            Some(s) => s.points.push(point),
            None => series.push(Series {
                name,
                points: vec![point],
            }),
        }
    }
    plot::log_log(
        path,
        "work-precision: worst relative error against the reference",
        "runs/s",
        "worst relative error",
        &series,
    )
}
