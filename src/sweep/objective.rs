//! Objectives from a sweep file's `[[objective]]` tables, validated against
//! its factors and recorded responses:
//! - `minimize`: f = Σ wᵢ·rᵢ/sᵢ (the seed's models Ha, Hb, La, Lb,
//!   equations (36)–(37), with the scales its normalisers);
//! - `desirability` (Derringer & Suich 1980): each response maps to
//!   dᵢ ∈ [0, 1] and D = (Π dᵢ^{Iᵢ})^{1/Σ Iᵢ} is maximised;
//! - `constraints`: linear inequalities in factors and responses.

use thiserror::Error;

use super::expr::{self, ExprError, Inequality, ResponseError};
use super::spec::{DesireSpec, ObjectiveSpec, ScaledSpec};
use crate::robust::column::Column;
use crate::robust::stats::Statistic;

/// A bad `[[objective]]` table: names it and the entry.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("[[objective]] `{name}`: {problem}")]
pub struct ResolveError {
    pub name: String,
    pub problem: ObjectiveSpecError,
}

/// What is wrong in an `[[objective]]` table.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ObjectiveSpecError {
    #[error("minimize[{index}]: {term}")]
    Minimize { index: usize, term: TermError },
    #[error("desirability[{index}]: {term}")]
    Desirability { index: usize, term: TermError },
    #[error("give `minimize` or `desirability`, not both")]
    Both,
    #[error("needs a non-empty `minimize` or `desirability` list")]
    Neither,
    #[error("constraints[{index}] `{text}`: {error}")]
    Constraint {
        index: usize,
        text: String,
        error: ExprError,
    },
}

/// A bad entry of a `minimize` or `desirability` list.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TermError {
    #[error(transparent)]
    Response(#[from] ResponseError),
    #[error("`{what}` = {value} must be a positive number")]
    NotPositive { what: &'static str, value: f64 },
    #[error("`low` = {low} must be below `high` = {high}")]
    Range { low: f64, high: f64 },
    #[error("`target` = {0} must lie strictly between `low` and `high`")]
    TargetOutside(f64),
    #[error("goal `target` needs `target = VALUE`")]
    TargetMissing,
    #[error("`target` is only for goal `target`, not `{0}`")]
    TargetUnwanted(String),
    #[error("`goal` = `{0}`: expected `minimize`, `maximize` or `target`")]
    Goal(String),
    #[error("`importance` = {0} must lie in 1..5")]
    Importance(f64),
}

/// wᵢ·rᵢ/sᵢ.
#[derive(Clone, Debug, PartialEq)]
pub struct Scaled {
    pub response: Column,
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
    pub response: Column,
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
    /// Validates one `[[objective]]` table; `recorded` are the columns the
    /// sweep offers (an objective can use only
    /// those: its recorded responses, or a robust sweep's per-point columns).
    pub fn resolve(
        spec: &ObjectiveSpec,
        factors: &[String],
        recorded: &[Column],
    ) -> Result<Objective, ResolveError> {
        let fail = |problem| ResolveError {
            name: spec.name.clone(),
            problem,
        };
        let response = |name: &str| -> Result<Column, ResponseError> {
            let i = Column::parse(name)?;
            if !recorded.contains(&i) {
                let per_point = recorded.contains(&Column::OkFraction);
                return Err(match i {
                    Column::Response(_) if per_point => ResponseError::PerPoint(name.to_string()),
                    Column::Stat {
                        response,
                        statistic,
                    } if per_point
                        && recorded.contains(&Column::Stat {
                            response,
                            statistic: Statistic::MeanSe,
                        }) =>
                    {
                        ResponseError::Unwritten {
                            name: name.to_string(),
                            statistic: statistic.name(),
                        }
                    }
                    _ => ResponseError::NotRecorded(name.to_string()),
                });
            }
            Ok(i)
        };
        let goal = match (&spec.minimize, &spec.desirability) {
            (Some(terms), None) if !terms.is_empty() => Goal::Minimize(
                terms
                    .iter()
                    .enumerate()
                    .map(|(index, t)| {
                        scaled(t, &response)
                            .map_err(|term| fail(ObjectiveSpecError::Minimize { index, term }))
                    })
                    .collect::<Result<_, _>>()?,
            ),
            (None, Some(terms)) if !terms.is_empty() => Goal::Desirability(
                terms
                    .iter()
                    .enumerate()
                    .map(|(index, t)| {
                        desire(t, &response)
                            .map_err(|term| fail(ObjectiveSpecError::Desirability { index, term }))
                    })
                    .collect::<Result<_, _>>()?,
            ),
            (Some(_), Some(_)) => return Err(fail(ObjectiveSpecError::Both)),
            _ => return Err(fail(ObjectiveSpecError::Neither)),
        };
        let constraints = spec
            .constraints
            .iter()
            .enumerate()
            .map(|(index, c)| {
                expr::parse(c, factors, &response).map_err(|error| {
                    fail(ObjectiveSpecError::Constraint {
                        index,
                        text: c.clone(),
                        error,
                    })
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(Objective {
            name: spec.name.clone(),
            goal,
            constraints,
        })
    }

    /// The objective on one run of the nominal model, for a robust sweep's
    /// objective: every statistic of a response becomes the response itself
    /// (one run is its own mean, quantile, min and max) except the spreads
    /// (sd, mean_se), whose terms drop out with those of `ok_fraction`, as do
    /// the constraints on them (a nominal run is judged by its status).
    /// None where no term is left.
    pub fn nominal(&self) -> Option<Objective> {
        let base = |k: Column| match k {
            Column::Response(_) => Some(k),
            Column::Stat {
                response,
                statistic,
            } if !matches!(statistic, Statistic::Sd | Statistic::MeanSe) => {
                Some(Column::Response(response))
            }
            _ => None,
        };
        let goal = match &self.goal {
            Goal::Minimize(t) => Goal::Minimize(
                t.iter()
                    .filter_map(|t| {
                        base(t.response).map(|response| Scaled {
                            response,
                            ..t.clone()
                        })
                    })
                    .collect(),
            ),
            Goal::Desirability(t) => Goal::Desirability(
                t.iter()
                    .filter_map(|t| {
                        base(t.response).map(|response| Desire {
                            response,
                            ..t.clone()
                        })
                    })
                    .collect(),
            ),
        };
        let empty = match &goal {
            Goal::Minimize(t) => t.is_empty(),
            Goal::Desirability(t) => t.is_empty(),
        };
        let constraints = self
            .constraints
            .iter()
            .filter_map(|c| {
                let responses: Option<Vec<(Column, f64)>> = c
                    .responses
                    .iter()
                    .map(|&(k, a)| base(k).map(|r| (r, a)))
                    .collect();
                responses.map(|responses| Inequality {
                    responses,
                    ..c.clone()
                })
            })
            .collect();
        (!empty).then(|| Objective {
            name: self.name.clone(),
            goal,
            constraints,
        })
    }

    /// Every response the objective or its constraints use, once each.
    pub fn responses(&self) -> Vec<Column> {
        let mut out: Vec<Column> = match &self.goal {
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

    /// What the optimiser minimises: Σ wᵢrᵢ/sᵢ, or 1 − D.
    pub fn cost(&self, r: &dyn Fn(Column) -> f64) -> f64 {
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

fn positive(what: &'static str, value: f64) -> Result<f64, TermError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(TermError::NotPositive { what, value })
    }
}

type Resolve<'a> = &'a dyn Fn(&str) -> Result<Column, ResponseError>;

fn scaled(t: &ScaledSpec, response: Resolve) -> Result<Scaled, TermError> {
    Ok(Scaled {
        response: response(&t.response)?,
        scale: positive("scale", t.scale)?,
        weight: positive("weight", t.weight)?,
    })
}

fn desire(t: &DesireSpec, response: Resolve) -> Result<Desire, TermError> {
    if !(t.low.is_finite() && t.high.is_finite() && t.low < t.high) {
        return Err(TermError::Range {
            low: t.low,
            high: t.high,
        });
    }
    let want = match (t.goal.as_str(), t.target) {
        ("minimize", None) => Want::Minimize,
        ("maximize", None) => Want::Maximize,
        ("target", Some(v)) if v > t.low && v < t.high => Want::Target(v),
        ("target", Some(v)) => return Err(TermError::TargetOutside(v)),
        ("target", None) => return Err(TermError::TargetMissing),
        ("minimize" | "maximize", Some(_)) => {
            return Err(TermError::TargetUnwanted(t.goal.clone()));
        }
        (g, _) => return Err(TermError::Goal(g.to_string())),
    };
    if !(1.0..=5.0).contains(&t.importance) {
        return Err(TermError::Importance(t.importance));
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
            response: Column::Response(0),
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
        b.response = Column::Response(1);
        b.importance = 1.0;
        let o = Objective {
            name: "D".into(),
            goal: Goal::Desirability(vec![a, b]),
            constraints: vec![],
        };
        // d₀ = 0.5 (importance 3), d₁ = 0.8 (importance 1).
        let r = |k: Column| if k == Column::Response(0) { 15.0 } else { 12.0 };
        let want = (0.5f64.powi(3) * 0.8).powf(0.25);
        assert!((o.value(o.cost(&r)) - want).abs() < 1e-15);
    }
}
