//! The `sensitivity` command's output: Sobol' indices per response and
//! factor, simulated and on the fitted surface, as a table, JSON
//! (`{"<response>": {"<factor>": {"S1", "S1_ci", "ST", "ST_ci", "surface"}}}`)
//! and CSV.

use serde_json::{Map, Value, json};

use super::{fmt_float, sig};
use crate::sensitivity::Indices;
use crate::sensitivity::study::ResponseIndices;
use crate::sweep::SweepPlan;

fn indices_json(i: Option<&Indices>) -> Value {
    match i {
        Some(i) => json!({"S1": i.s1, "S1_ci": i.s1_ci, "ST": i.st, "ST_ci": i.st_ci}),
        None => json!({"S1": null, "S1_ci": null, "ST": null, "ST_ci": null}),
    }
}

/// The simulated indices at the top of each factor's object, the surface's
/// under `surface` (null without a surface).
pub fn json(plan: &SweepPlan, results: &[ResponseIndices]) -> Value {
    let mut out = Map::new();
    for r in results {
        let mut factors = Map::new();
        for (f, fi) in plan.factors.iter().zip(&r.factors) {
            let mut v = indices_json(fi.simulated.as_ref());
            v["surface"] = fi
                .surface
                .as_ref()
                .map_or(Value::Null, |s| indices_json(Some(s)));
            factors.insert(f.name.clone(), v);
        }
        out.insert(r.response.name(), Value::Object(factors));
    }
    Value::Object(out)
}

fn with_ci(v: f64, ci: [f64; 2]) -> String {
    format!("{} [{}, {}]", sig(v, 3), sig(ci[0], 3), sig(ci[1], 3))
}

/// One block per response: each factor's S1 and ST with 95 % intervals,
/// simulated and on the surface.
pub fn table(plan: &SweepPlan, samples: usize, results: &[ResponseIndices]) -> String {
    let w = plan
        .factors
        .iter()
        .map(|f| f.name.len())
        .max()
        .unwrap_or(0)
        .max(6);
    let mut out = String::new();
    for r in results {
        out.push_str(&format!(
            "{} ({} of {samples} samples complete)\n",
            r.response.name(),
            r.complete
        ));
        out.push_str(&format!(
            "  {:<w$}  {:<26}  {:<26}  {:<10}  {:<10}\n",
            "factor", "S1 [95 % CI]", "ST [95 % CI]", "S1 surface", "ST surface"
        ));
        for (f, fi) in plan.factors.iter().zip(&r.factors) {
            let (s1, st) = fi.simulated.map_or(("—".into(), "—".into()), |i| {
                (with_ci(i.s1, i.s1_ci), with_ci(i.st, i.st_ci))
            });
            let (u1, ut) = fi.surface.map_or(("—".into(), "—".into()), |i| {
                (sig(i.s1, 3), sig(i.st, 3))
            });
            out.push_str(&format!(
                "  {:<w$}  {s1:<26}  {st:<26}  {u1:<10}  {ut:<10}\n",
                f.name
            ));
        }
    }
    out
}

/// `response,factor,source,S1,S1_lo,S1_hi,ST,ST_lo,ST_hi,complete`, one row
/// per response, factor and source (simulated, surface).
pub fn csv(plan: &SweepPlan, results: &[ResponseIndices]) -> String {
    let mut out = String::from("response,factor,source,S1,S1_lo,S1_hi,ST,ST_lo,ST_hi,complete\n");
    for r in results {
        for (f, fi) in plan.factors.iter().zip(&r.factors) {
            for (source, i) in [("simulated", fi.simulated), ("surface", fi.surface)] {
                let cells = i.map_or(vec![String::new(); 6], |i| {
                    [i.s1, i.s1_ci[0], i.s1_ci[1], i.st, i.st_ci[0], i.st_ci[1]]
                        .map(fmt_float)
                        .to_vec()
                });
                out.push_str(&format!(
                    "{},{},{source},{},{}\n",
                    r.response.name(),
                    f.name,
                    cells.join(","),
                    r.complete
                ));
            }
        }
    }
    out
}
