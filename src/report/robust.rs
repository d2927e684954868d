//! The robust study of `run` ([`crate::robust::compare`]): robust.csv (every number,
//! full precision) and its section of report.md (the same numbers to six
//! significant digits).

use std::fmt::Write;

use super::sig;
use super::table::{header, row};
use crate::results::csv::fmt_float;
use crate::robust::compare::{Checked, RESAMPLES, Study};
use crate::sweep::SweepPlan;

fn full(v: Option<f64>) -> String {
    v.map(fmt_float).unwrap_or_default()
}

fn six(v: Option<f64>) -> String {
    v.map(|v| sig(v, 6)).unwrap_or_else(|| "—".into())
}

/// robust.csv: `objective,strategy,quantity,value,se`; strategy `nominal`,
/// `robust` or `saving` (nominal − robust); quantity `value` (the
/// objective), a column's name (`ok_fraction` first), or a factor's (the
/// point, no SE).
pub fn csv(plan: &SweepPlan, study: &Study) -> String {
    let mut out = String::from("objective,strategy,quantity,value,se\n");
    for c in &study.comparisons {
        for s in [&c.nominal, &c.robust] {
            for (f, x) in plan.factors.iter().zip(&s.x) {
                let _ = writeln!(
                    out,
                    "{},{},{},{},",
                    c.objective,
                    s.kind.name(),
                    f.name,
                    fmt_float(*x)
                );
            }
            let (v, e) = split(s.value);
            let _ = writeln!(
                out,
                "{},{},value,{},{}",
                c.objective,
                s.kind.name(),
                full(v),
                full(e)
            );
            for &(k, v, e) in &s.columns {
                let _ = writeln!(
                    out,
                    "{},{},{},{},{}",
                    c.objective,
                    s.kind.name(),
                    k.name(),
                    full(v),
                    full(e)
                );
            }
        }
        let (v, e) = split(c.saving);
        let _ = writeln!(out, "{},saving,value,{},{}", c.objective, full(v), full(e));
        for &(k, d) in &c.savings {
            let (v, e) = split(d);
            let _ = writeln!(
                out,
                "{},saving,{},{},{}",
                c.objective,
                k.name(),
                full(v),
                full(e)
            );
        }
    }
    out
}

fn split(v: Option<(f64, f64)>) -> (Option<f64>, Option<f64>) {
    (v.map(|v| v.0), v.map(|v| v.1))
}

/// `v ± se` to six significant digits.
fn pm(v: Option<f64>, e: Option<f64>) -> String {
    match (v, e) {
        (Some(v), Some(e)) => format!("{} ± {}", sig(v, 6), sig(e, 6)),
        (v, _) => six(v),
    }
}

fn strategy_row(plan: &SweepPlan, s: &Checked) -> Vec<String> {
    let (v, e) = split(s.value);
    let mut row = vec![s.kind.name().to_string()];
    row.extend(plan.assignments(&s.x, |_| true, |x| sig(x, 6)));
    row.push(pm(v, e));
    row.push(match s.feasible {
        Some(true) => "yes".into(),
        Some(false) => "no".into(),
        None => "—".into(),
    });
    row.extend(s.columns.iter().map(|&(_, v, e)| pm(v, e)));
    row
}

/// The section of report.md: per objective, the two strategies under the
/// fresh draws and what the robust one saves.
pub fn markdown(plan: &SweepPlan, study: &Study) -> String {
    let m = plan.robust.as_ref().map_or(0, |r| r.samples);
    let mut out = format!(
        "\n## Nominal against robust\n\n\
         Each objective optimised twice on fitted surfaces: on the nominal model \
         (every uncertain key at its median, no jitter; nominal/results.csv) and on the \
         per-point statistics of the {m} draws. Both optima re-simulated under {} fresh \
         draws (seed {}, the same for both), values ± bootstrap standard errors \
         ({} resamples of the draws; the saving's is paired). Every number is in robust.csv.\n",
        study.fresh, study.seed, RESAMPLES
    );
    for c in &study.comparisons {
        let _ = writeln!(out, "\n### {}\n", c.objective);
        let mut head = vec!["strategy".to_string()];
        head.extend(plan.factor_names());
        head.extend(["value".into(), "feasible".into()]);
        head.extend(c.robust.columns.iter().map(|&(k, ..)| k.name()));
        out.push_str(&header(&head));
        out.push_str(&row(&strategy_row(plan, &c.nominal)));
        out.push_str(&row(&strategy_row(plan, &c.robust)));
        let mut saving = vec!["saving".to_string()];
        saving.extend(plan.factors.iter().map(|_| String::new()));
        let (v, e) = split(c.saving);
        saving.extend([pm(v, e), String::new()]);
        saving.extend(c.savings.iter().map(|&(_, d)| {
            let (v, e) = split(d);
            pm(v, e)
        }));
        out.push_str(&row(&saving));
        for (what, k) in [("nominal", &c.nominal), ("robust", &c.robust)] {
            let b = super::refine::at_bounds(plan, &k.x);
            if !b.is_empty() {
                let _ = writeln!(
                    out,
                    "\nThe {what} optimum sits on the edge of the factor box: {}. The best strategy may lie outside the box the design spans.",
                    b.join(", ")
                );
            }
        }
    }
    out
}
