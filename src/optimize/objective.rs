//! Objectives from a sweep file's `[[objective]]` tables, validated against
//! its factors and recorded responses:
//! - `minimize`: f = Σ wᵢ·rᵢ/sᵢ (the seed's models Ha, Hb, La, Lb,
//!   equations (36)–(37), with the scales its normalisers);
//! - `desirability` (Derringer & Suich 1980): each response maps to
//!   dᵢ ∈ [0, 1] and D = (Π dᵢ^{Iᵢ})^{1/Σ Iᵢ} is maximised;
//! - `constraints`: linear inequalities in factors and responses.

use super::expr::{self, Inequality};
use crate::metrics::response_index;
use crate::sweep::spec::{DesireSpec, ObjectiveSpec, ScaledSpec};

/// wᵢ·rᵢ/sᵢ.
#[derive(Clone, Debug, PartialEq)]
pub struct Scaled {
    pub response: usize,
    pub scale: f64,
    pub weight: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Want {
    Minimize,
    Maximize,
    Target(f64),
}

/// One response's desirability: acceptable range [low, high], shape
/// exponent `weight`, `importance` Iᵢ.
#[derive(Clone, Debug, PartialEq)]
pub struct Desire {
    pub response: usize,
    pub want: Want,
    pub low: f64,
    pub high: f64,
    pub weight: f64,
    pub importance: f64,
}

impl Desire {
    /// Derringer–Suich dᵢ(y): 1 at the goal, 0 outside the acceptable side,
    /// a power ramp of exponent `weight` between.
    pub fn d(&self, y: f64) -> f64 {
        let ramp = |num: f64, den: f64| (num / den).clamp(0.0, 1.0).powf(self.weight);
        match self.want {
            Want::Minimize => ramp(self.high - y, self.high - self.low),
            Want::Maximize => ramp(y - self.low, self.high - self.low),
            Want::Target(t) if y <= t => ramp(y - self.low, t - self.low),
            Want::Target(t) => ramp(self.high - y, self.high - t),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Goal {
    Minimize(Vec<Scaled>),
    Desirability(Vec<Desire>),
}

/// A validated objective.
#[derive(Clone, Debug, PartialEq)]
pub struct Objective {
    pub name: String,
    pub goal: Goal,
    pub constraints: Vec<Inequality>,
}

impl Objective {
    /// Validates one `[[objective]]` table; `recorded` are the catalogue
    /// indices the sweep records (an objective can use only those).
    pub fn resolve(
        spec: &ObjectiveSpec,
        factors: &[String],
        recorded: &[usize],
    ) -> Result<Objective, String> {
        let here = format!("[[objective]] `{}`", spec.name);
        let response = |name: &str| -> Result<usize, String> {
            let i = response_index(name).map_err(|e| e.to_string())?;
            if !recorded.contains(&i) {
                return Err(format!(
                    "`{name}` is not among the sweep's `responses` (add it there)"
                ));
            }
            Ok(i)
        };
        let goal = match (&spec.minimize, &spec.desirability) {
            (Some(terms), None) if !terms.is_empty() => Goal::Minimize(
                terms
                    .iter()
                    .enumerate()
                    .map(|(i, t)| scaled(t, &response).map_err(|e| format!("minimize[{i}]: {e}")))
                    .collect::<Result<_, _>>()
                    .map_err(|e| format!("{here}: {e}"))?,
            ),
            (None, Some(terms)) if !terms.is_empty() => Goal::Desirability(
                terms
                    .iter()
                    .enumerate()
                    .map(|(i, t)| {
                        desire(t, &response).map_err(|e| format!("desirability[{i}]: {e}"))
                    })
                    .collect::<Result<_, _>>()
                    .map_err(|e| format!("{here}: {e}"))?,
            ),
            (Some(_), Some(_)) => {
                return Err(format!(
                    "{here}: give `minimize` or `desirability`, not both"
                ));
            }
            _ => {
                return Err(format!(
                    "{here}: needs a non-empty `minimize` or `desirability` list"
                ));
            }
        };
        let constraints = spec
            .constraints
            .iter()
            .enumerate()
            .map(|(i, c)| {
                expr::parse(c, factors, &response)
                    .map_err(|e| format!("{here}: constraints[{i}] `{c}`: {e}"))
            })
            .collect::<Result<_, _>>()?;
        Ok(Objective {
            name: spec.name.clone(),
            goal,
            constraints,
        })
    }

    /// Every response the objective or its constraints use, once each.
    pub fn responses(&self) -> Vec<usize> {
        let mut out: Vec<usize> = match &self.goal {
            Goal::Minimize(t) => t.iter().map(|t| t.response).collect(),
            Goal::Desirability(t) => t.iter().map(|t| t.response).collect(),
        };
        out.extend(
            self.constraints
                .iter()
                .flat_map(|c| c.responses.iter().map(|r| r.0)),
        );
        let mut seen = Vec::new();
        out.retain(|r| {
            let new = !seen.contains(r);
            seen.push(*r);
            new
        });
        out
    }

    /// The constraints that name only factors, as a·x ≤ b.
    pub fn linear(&self) -> Vec<super::Linear> {
        self.constraints
            .iter()
            .filter(|c| c.is_linear())
            .map(|c| super::Linear {
                a: c.factors.clone(),
                b: c.bound,
            })
            .collect()
    }

    /// What the optimiser minimises: Σ wᵢrᵢ/sᵢ, or 1 − D.
    pub fn cost(&self, r: &dyn Fn(usize) -> f64) -> f64 {
        match &self.goal {
            Goal::Minimize(t) => t.iter().map(|t| t.weight * r(t.response) / t.scale).sum(),
            Goal::Desirability(t) => {
                // D = exp(Σ Iᵢ ln dᵢ / Σ Iᵢ), 0 as soon as one dᵢ is.
                let total: f64 = t.iter().map(|t| t.importance).sum();
                let log: f64 = t
                    .iter()
                    .map(|t| t.importance * t.d(r(t.response)).ln())
                    .sum();
                1.0 - (log / total).exp()
            }
        }
    }

    /// The objective's own value from its cost: the sum, or D.
    pub fn value(&self, cost: f64) -> f64 {
        match self.goal {
            Goal::Minimize(_) => cost,
            Goal::Desirability(_) => 1.0 - cost,
        }
    }

    /// "minimize" or "maximize" (the desirability D).
    pub fn sense(&self) -> &'static str {
        match self.goal {
            Goal::Minimize(_) => "minimize",
            Goal::Desirability(_) => "maximize",
        }
    }
}

fn positive(what: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("`{what}` = {v} must be a positive number"))
    }
}

fn scaled(
    t: &ScaledSpec,
    response: &dyn Fn(&str) -> Result<usize, String>,
) -> Result<Scaled, String> {
    Ok(Scaled {
        response: response(&t.response)?,
        scale: positive("scale", t.scale)?,
        weight: positive("weight", t.weight)?,
    })
}

fn desire(
    t: &DesireSpec,
    response: &dyn Fn(&str) -> Result<usize, String>,
) -> Result<Desire, String> {
    if !(t.low.is_finite() && t.high.is_finite() && t.low < t.high) {
        return Err(format!(
            "`low` = {} must be below `high` = {}",
            t.low, t.high
        ));
    }
    let want = match (t.goal.as_str(), t.target) {
        ("minimize", None) => Want::Minimize,
        ("maximize", None) => Want::Maximize,
        ("target", Some(v)) if v > t.low && v < t.high => Want::Target(v),
        ("target", Some(v)) => {
            return Err(format!(
                "`target` = {v} must lie strictly between `low` and `high`"
            ));
        }
        ("target", None) => return Err("goal `target` needs `target = VALUE`".into()),
        ("minimize" | "maximize", Some(_)) => {
            return Err(format!(
                "`target` is only for goal `target`, not `{}`",
                t.goal
            ));
        }
        (g, _) => {
            return Err(format!(
                "`goal` = `{g}`: expected `minimize`, `maximize` or `target`"
            ));
        }
    };
    if !(1.0..=5.0).contains(&t.importance) {
        return Err(format!("`importance` = {} must lie in 1..5", t.importance));
    }
    Ok(Desire {
        response: response(&t.response)?,
        want,
        low: t.low,
        high: t.high,
        weight: positive("weight", t.weight)?,
        importance: t.importance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn desire(want: Want) -> Desire {
        Desire {
            response: 0,
            want,
            low: 10.0,
            high: 20.0,
            weight: 2.0,
            importance: 3.0,
        }
    }

    #[test]
    fn derringer_suich_ramps() {
        let d = desire(Want::Minimize);
        assert_eq!((d.d(5.0), d.d(25.0)), (1.0, 0.0));
        assert!((d.d(12.0) - 0.64).abs() < 1e-15);
        let d = desire(Want::Maximize);
        assert!((d.d(12.0) - 0.04).abs() < 1e-15);
        let d = desire(Want::Target(14.0));
        assert_eq!((d.d(14.0), d.d(9.0), d.d(21.0)), (1.0, 0.0, 0.0));
        assert!((d.d(12.0) - 0.25).abs() < 1e-15);
        assert!((d.d(17.0) - 0.25).abs() < 1e-15);
    }

    #[test]
    fn overall_desirability_is_the_importance_weighted_geometric_mean() {
        let mut a = desire(Want::Minimize);
        a.weight = 1.0;
        let mut b = a.clone();
        b.response = 1;
        b.importance = 1.0;
        let o = Objective {
            name: "D".into(),
            goal: Goal::Desirability(vec![a, b]),
            constraints: vec![],
        };
        // d₀ = 0.5 (importance 3), d₁ = 0.8 (importance 1).
        let r = |k: usize| if k == 0 { 15.0 } else { 12.0 };
        let want = (0.5f64.powi(3) * 0.8).powf(0.25);
        assert!((o.value(o.cost(&r)) - want).abs() < 1e-15);
    }
}
