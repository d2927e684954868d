//! Tables for `validate` (backend against the reference) and `bench` (throughput).

use super::{aligned, sig};
use crate::bench::Timing;
use crate::validate::Validation;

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

/// One row per backend: runs/s and RK4 lane-steps/s.
pub fn bench_table(t: &[Timing]) -> String {
    let mut rows = vec![vec![
        "backend".to_string(),
        "precision".into(),
        "runs".into(),
        "wall s".into(),
        "runs/s".into(),
        "steps/s".into(),
        "device".into(),
    ]];
    for x in t {
        rows.push(vec![
            x.backend.clone(),
            x.precision.clone(),
            x.runs.to_string(),
            format!("{:.3}", x.wall_s),
            format!("{:.0}", x.runs_per_s),
            format!("{:.3e}", x.steps_per_s),
            x.adapter.clone(),
        ]);
    }
    aligned(&rows)
}
