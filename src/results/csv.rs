//! The results CSV of DESIGN.md: header `run,<factors...>,status,<responses...>`,
//! one row per run in plan order, floats in shortest round-trip form, empty
//! cells for responses that did not occur.

use crate::metrics::{Outcome, Precision, Status, response_names};

/// A float in shortest round-trip form (Rust's `{:?}`), for CSV and tables.
pub fn fmt_float(x: f64) -> String {
    format!("{x:?}")
}

/// The header line (without newline).
pub fn header(factors: &[String], responses: &[usize]) -> String {
    let names = response_names();
    let mut cols = vec!["run".to_string()];
    cols.extend(factors.iter().cloned());
    cols.push("status".into());
    cols.extend(responses.iter().map(|&i| names[i].clone()));
    cols.join(",")
}

/// One row (with its newline): the run, the whole-number cells `ids` (a
/// robust run's point and sample), the factor values `point`, the status and
/// the `values` (empty where None) in `precision`'s shortest form.
pub fn row(
    run: usize,
    ids: &[usize],
    point: &[f64],
    status: Status,
    values: &[Option<f64>],
    precision: Precision,
) -> String {
    let mut line = run.to_string();
    for id in ids {
        line.push(',');
        line.push_str(&id.to_string());
    }
    for &x in point {
        line.push(',');
        line.push_str(&fmt_float(x));
    }
    line.push(',');
    line.push_str(status.name());
    for v in values {
        line.push(',');
        if let Some(v) = v {
            line.push_str(&precision.format(*v));
        }
    }
    line.push('\n');
    line
}

/// A run's row: [`row`] with its status and its `responses` (catalogue
/// indices) in its precision.
pub fn run_row(
    run: usize,
    ids: &[usize],
    point: &[f64],
    outcome: &Outcome,
    responses: &[usize],
) -> String {
    let values: Vec<Option<f64>> = responses.iter().map(|&r| outcome.responses[r]).collect();
    row(run, ids, point, outcome.status, &values, outcome.precision)
}

/// The run index a row starts with.
pub fn row_run(line: &str) -> Option<usize> {
    line.split(',').next()?.parse().ok()
}
