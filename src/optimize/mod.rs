//! Constrained minimisation of smooth functions of a few factors: bounds on
//! every factor, linear inequalities between factors, nonlinear inequalities
//! (on responses), solved by the interior-point method of [`interior`] from
//! deterministic Sobol' starts, with infeasible problems reported as such.
//!
//! Internally every factor is coded to u ∈ [−1, 1] (x = mid + half·u), so the
//! difference steps and tolerances mean the same for every factor.

pub mod interior;
pub mod pareto;
pub mod pattern;
pub mod simulator;
pub mod strategy;
pub mod surrogate;

use interior::{Func, Settings};

use crate::sweep::Coding;
use crate::sweep::objective::Objective;

/// a·x ≤ b in actual units.
#[derive(Clone, Debug, PartialEq)]
pub struct Linear {
    pub a: Vec<f64>,
    pub b: f64,
}

impl Linear {
    /// An objective's constraints that name only factors, as a·x ≤ b.
    pub fn of(objective: &Objective) -> Vec<Linear> {
        objective
            .constraints
            .iter()
            .filter(|c| c.is_linear())
            .map(|c| Linear {
                a: c.factors.clone(),
                b: c.bound,
            })
            .collect()
    }
}

/// A problem: minimise `objective` over the box `bounds`, subject to
/// `linear` and `nonlinear` (each g(x) ≤ 0).
pub struct Problem<'a> {
    pub objective: Func<'a>,
    pub bounds: Vec<Coding>,
    pub linear: Vec<Linear>,
    pub nonlinear: Vec<Func<'a>>,
}

/// The answer.
#[derive(Clone, Debug)]
pub enum Solution {
    Optimum(Optimum),
    /// No start reached a point within `FEASIBILITY` of every constraint; the
    /// least violation found, and where.
    Infeasible {
        violation: f64,
        x: Vec<f64>,
    },
}

#[derive(Clone, Debug)]
pub struct Optimum {
    pub x: Vec<f64>,
    pub value: f64,
    /// Interior-point iterations of the winning start and of all starts.
    pub iterations: usize,
    pub total_iterations: usize,
    /// The first-order optimality error at `x` (coded units).
    pub kkt: f64,
    /// The start the optimum came from, and how many converged.
    pub start: usize,
    pub converged_starts: usize,
    pub starts: usize,
}

/// An owned scalar function.
pub(crate) type Boxed<'a> = Box<dyn Fn(&[f64]) -> f64 + 'a>;

/// A constraint counts as met within this (coded units, or the constraint's
/// own units for nonlinear ones).
pub const FEASIBILITY: f64 = 1e-6;

/// An interior point stops within the barrier's distance (≈ μ) of an active
/// bound: put such coordinates on the bound exactly (u = ±1) when that keeps
/// every constraint and does not raise the objective beyond rounding, so an
/// optimum on a face reads as 15, not 15.00000004.
fn snap(local: &interior::Local, f: &dyn Fn(&[f64]) -> f64, cons: &[Func]) -> (Vec<f64>, f64) {
    let near = |u: f64| {
        if (u.abs() - 1.0).abs() <= FEASIBILITY {
            u.signum()
        } else {
            u.clamp(-1.0, 1.0)
        }
    };
    let u: Vec<f64> = local.x.iter().map(|&u| near(u)).collect();
    let value = f(&u);
    let keeps = cons.iter().all(|c| c(&u) <= FEASIBILITY)
        && value <= local.value + 1e-9 * (1.0 + local.value.abs());
    if keeps {
        (u, value)
    } else {
        (
            local.x.iter().map(|u| u.clamp(-1.0, 1.0)).collect(),
            local.value,
        )
    }
}

/// Minimises from the box centre and `starts − 1` Sobol' points (seed 0),
/// returning the best feasible local optimum (the first, on ties to 1e-12).
pub fn minimize(problem: &Problem, starts: usize) -> Solution {
    let d = problem.bounds.len();
    let (mid, half): (Vec<f64>, Vec<f64>) =
        problem.bounds.iter().map(|c| (c.mid(), c.half())).unzip();
    // A fixed factor (low = high) has half = 0: it stays at its value.
    let to_x = |u: &[f64]| -> Vec<f64> { (0..d).map(|i| mid[i] + half[i] * u[i]).collect() };
    let f = |u: &[f64]| (problem.objective)(&to_x(u));
    let mut cons: Vec<Boxed> = Vec::new();
    for i in (0..d).filter(|&i| half[i] > 0.0) {
        cons.push(Box::new(move |u: &[f64]| u[i] - 1.0));
        cons.push(Box::new(move |u: &[f64]| -1.0 - u[i]));
    }
    for l in &problem.linear {
        // a·(mid + half∘u) ≤ b, scaled by ‖a∘half‖ so violations are in u units.
        let coef: Vec<f64> = l.a.iter().zip(&half).map(|(a, h)| a * h).collect();
        let norm = coef.iter().map(|c| c * c).sum::<f64>().sqrt().max(1e-300);
        let rhs = l.b - l.a.iter().zip(&mid).map(|(a, m)| a * m).sum::<f64>();
        cons.push(Box::new(move |u: &[f64]| {
            (coef.iter().zip(u).map(|(c, v)| c * v).sum::<f64>() - rhs) / norm
        }));
    }
    for g in &problem.nonlinear {
        cons.push(Box::new(move |u: &[f64]| g(&to_x(u))));
    }
    let cref: Vec<Func> = cons.iter().map(|b| b.as_ref() as Func).collect();
    let scale = vec![1.0; d];
    let settings = Settings::default();

    let mut points = vec![vec![0.0; d]];
    points.extend(crate::sweep::design::sobol(d, starts.saturating_sub(1), 0));
    let mut best: Option<(usize, interior::Local)> = None;
    let (mut total, mut converged) = (0, 0);
    let mut least: Option<interior::Local> = None;
    for (k, u0) in points.iter().enumerate() {
        let local = interior::solve(&f, &cref, u0, &scale, settings);
        total += local.iterations;
        // A start that broke down (non-finite values) proves nothing.
        let finite = local.value.is_finite() && local.x.iter().all(|v| v.is_finite());
        let feasible = finite && local.violation <= FEASIBILITY;
        if local.converged && feasible {
            converged += 1;
        }
        if feasible
            && best
                .as_ref()
                .is_none_or(|(_, b)| local.value < b.value - 1e-12 * (1.0 + b.value.abs()))
        {
            best = Some((k, local));
        } else if !feasible
            && finite
            && least.as_ref().is_none_or(|l| local.violation < l.violation)
        {
            least = Some(local);
        }
    }
    match best {
        Some((start, local)) => {
            let (u, value) = snap(&local, &f, &cref);
            Solution::Optimum(Optimum {
                x: to_x(&u),
                value,
                iterations: local.iterations,
                total_iterations: total,
                kkt: local.kkt,
                start,
                converged_starts: converged,
                starts: points.len(),
            })
        }
        None => match least {
            Some(l) => Solution::Infeasible {
                violation: l.violation,
                x: to_x(&l.x),
            },
            None => Solution::Infeasible {
                violation: f64::INFINITY,
                x: mid.clone(),
            },
        },
    }
}
