//! What report.md says about trusting the optima: each objective's surface
//! optimum against its refinement on the simulator (the objective gained by
//! refining, the surfaces' gap at both points), the responses whose surface
//! misses the simulation at its own optimum by more than the fit's 95 %
//! prediction interval, and the optima that sit on the factor box's edge.

use super::opt;
use super::table::{header, row, six};
use crate::optimize::strategy::{Strategy, StrategyKind};
use crate::optimize::surrogate::Fitted;
use crate::report::short;
use crate::sweep::SweepPlan;
use crate::sweep::objective::{Goal, Objective};

/// `tha = 18, thb = 12, thc = 12`.
fn at(plan: &SweepPlan, x: &[f64]) -> String {
    plan.assignments(x, |_| true, short).join(", ")
}

/// What refining gained: the simulated objective at the surface optimum
/// less at the refined one (more at it, for a desirability, which is
/// maximised), and that as a share of the surface optimum's.
fn gained(o: &Objective, surface: f64, refined: f64) -> (f64, f64) {
    let g = match o.goal {
        Goal::Minimize(_) => surface - refined,
        Goal::Desirability(_) => refined - surface,
    };
    (g, 100.0 * g / surface.abs().max(f64::MIN_POSITIVE))
}

/// predicted − simulated, where both exist.
fn gap(s: &Strategy) -> Option<f64> {
    Some(s.predicted_value? - s.simulated_value?)
}

/// The section `## Refined on the simulator`: per objective its surface
/// optimum and its refinement, both simulated, what refining gained and the
/// surfaces' gap at each point.
pub fn section(plan: &SweepPlan, surface: &[Strategy], refined: &[Strategy]) -> String {
    let mut out = String::from(
        "\n## Refined on the simulator\n\n\
         Each objective's surface optimum refined on the simulator itself (the batched pattern search of `optimize --on simulator`, the surface optimum among its starts, the same constraints). The surface gap is the objective on the surfaces less simulated.\n\n",
    );
    out.push_str(&header(&[
        "objective".into(),
        "surface optimum".into(),
        "simulated".into(),
        "refined optimum".into(),
        "simulated".into(),
        "gained by refining".into(),
        "surface gap at the surface optimum".into(),
        "at the refined optimum".into(),
    ]));
    for r in refined {
        let Some(o) = plan.objectives.iter().find(|o| o.name == r.name) else {
            continue;
        };
        let Some(s) = surface.iter().find(|s| s.name == r.name) else {
            continue;
        };
        let gain = match (s.simulated_value, r.simulated_value) {
            (Some(a), Some(b)) => {
                let (g, pct) = gained(o, a, b);
                format!("{} ({pct:+.2} %)", six(g))
            }
            _ => "—".into(),
        };
        out.push_str(&row(&[
            o.name.clone(),
            at(plan, &s.x),
            opt(s.simulated_value, six),
            at(plan, &r.x),
            opt(r.simulated_value, six),
            gain,
            opt(gap(s), six),
            opt(gap(r), six),
        ]));
    }
    out
}

/// Per objective, the responses it uses whose surface misses the
/// simulation at its surface optimum by more than the fit's 95 % prediction
/// interval for one new run: said in words, as the surrogate is not to be
/// trusted there.
pub fn trust(plan: &SweepPlan, fits: &[Fitted], surface: &[Strategy], refined: bool) -> String {
    let mut out = String::new();
    for s in surface
        .iter()
        .filter(|s| s.status() == StrategyKind::Optimum)
    {
        let Some(o) = plan.objectives.iter().find(|o| o.name == s.name) else {
            continue;
        };
        let misses: Vec<String> = o
            .responses()
            .into_iter()
            .filter_map(|k| {
                let f = fits.iter().find(|f| f.response == k)?;
                let (lo, hi) = f.prediction(&s.x)?.new95?;
                let (p, y) = (s.predicted(k)?, s.simulated(k)?);
                (y < lo || y > hi).then(|| {
                    // Relative to the simulation, or absolute where it is 0
                    // (a shock the simulated strategy does not have).
                    let off = if y != 0.0 {
                        format!("{:+.1} %", 100.0 * (p - y) / y.abs())
                    } else {
                        format!("{} absolute", six(p - y))
                    };
                    format!(
                        "{} (surface {}, simulated {}, off by {off}, beyond its ±{})",
                        k.name(),
                        six(p),
                        six(y),
                        six(0.5 * (hi - lo)),
                    )
                })
            })
            .collect();
        if misses.is_empty() {
            continue;
        }
        out.push_str(&format!(
            "\n**{}: the surfaces are not trustworthy at its optimum.** At {} the simulation falls outside the 95 % prediction interval of {}. The surface optimum and its predicted value are not the simulator's{}.\n",
            o.name,
            at(plan, &s.x),
            misses.join("; "),
            if refined {
                "; the refined optimum above is"
            } else {
                " (`[optimize] refine = true` refines it on the simulator)"
            }
        ));
    }
    out
}

/// The factors of `x` at a bound of the box: `tha at its upper bound 18`.
pub fn at_bounds(plan: &SweepPlan, x: &[f64]) -> Vec<String> {
    plan.factors
        .iter()
        .zip(x)
        .filter_map(|(f, &v)| {
            let tol = 1e-9 * (f.high - f.low);
            if (v - f.low).abs() <= tol {
                Some(format!("{} at its lower bound {}", f.name, short(f.low)))
            } else if (v - f.high).abs() <= tol {
                Some(format!("{} at its upper bound {}", f.name, short(f.high)))
            } else {
                None
            }
        })
        .collect()
}

/// One sentence per optimum (`what`: its name, x) on the box's edge.
pub fn edges<'a>(plan: &SweepPlan, optima: impl Iterator<Item = (String, &'a [f64])>) -> String {
    let mut out = String::new();
    for (what, x) in optima {
        let b = at_bounds(plan, x);
        if !b.is_empty() {
            out.push_str(&format!(
                "- **{what}** sits on the edge of the factor box: {}. The best strategy may lie outside the box the design spans; widening {} would show it.\n",
                b.join(", "),
                if b.len() == 1 { "that factor's range" } else { "those factors' ranges" }
            ));
        }
    }
    if out.is_empty() {
        out
    } else {
        format!("\n## Optima on the box's edge\n\n{out}")
    }
}
