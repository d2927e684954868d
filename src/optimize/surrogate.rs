//! Optimisation on the fitted response surfaces: every response an
//! objective uses becomes a polynomial in the factors (actual units), and the
//! objective, its linear constraints and its response constraints go to the
//! interior-point minimiser.

use super::{Boxed, Problem, Solution, minimize};
use crate::robust::column::Column;
use crate::rsm::fit::{Fit, FitError};
use crate::rsm::{Analysis, ModelChoice, Prediction, analyse, data::Data};
use crate::sweep::Coding;
use crate::sweep::expr::Inequality;
use crate::sweep::objective::Objective;

/// One response as a function of the factors.
#[derive(Clone, Debug)]
pub enum Surface {
    Fitted {
        fit: Box<Fit>,
        coding: Vec<Coding>,
    },
    /// The response took one value on every row (a surface of degree 0).
    Constant(f64),
}

impl Surface {
    /// The prediction at `x` (actual units).
    pub fn predict(&self, x: &[f64]) -> f64 {
        match self {
            Surface::Fitted { fit, coding } => fit.predict_coded(&Coding::code_point(coding, x)),
            Surface::Constant(v) => *v,
        }
    }
}

/// A response's data and its fitted, analysed surface (or why it has none).
#[derive(Debug)]
pub struct Fitted {
    pub response: Column,
    pub data: Data,
    pub analysis: Result<Analysis, FitError>,
}

impl Fitted {
    /// Fits `data` with `model` (reduced at `reduce` when given).
    pub fn new(response: Column, data: Data, model: ModelChoice, reduce: Option<f64>) -> Fitted {
        let analysis = analyse(&data, model, reduce);
        Fitted {
            response,
            data,
            analysis,
        }
    }

    /// The prediction at `x` (actual units) with its intervals, where there
    /// is a surface (a constant one has none).
    pub fn prediction(&self, x: &[f64]) -> Option<Prediction> {
        match &self.analysis {
            Ok(a) => Some(a.predict_coded(&Coding::code_point(&self.data.coding, x))),
            Err(FitError::ConstantResponse { value }) => Some(Prediction {
                value: *value,
                mean95: None,
                new95: None,
            }),
            Err(_) => None,
        }
    }

    /// The surface, where there is one.
    pub fn surface(&self) -> Option<Surface> {
        match &self.analysis {
            Ok(a) => Some(Surface::Fitted {
                fit: Box::new(a.fit.clone()),
                coding: self.data.coding.clone(),
            }),
            Err(FitError::ConstantResponse { value }) => Some(Surface::Constant(*value)),
            Err(_) => None,
        }
    }
}

/// The surfaces of a sweep's responses, by column.
#[derive(Clone, Debug, Default)]
pub struct Surfaces(pub Vec<(Column, Surface)>);

impl Surfaces {
    pub fn of(fits: &[Fitted]) -> Surfaces {
        Surfaces(
            fits.iter()
                .filter_map(|f| f.surface().map(|s| (f.response, s)))
                .collect(),
        )
    }

    pub fn get(&self, response: Column) -> Option<&Surface> {
        self.0.iter().find(|(r, _)| *r == response).map(|(_, s)| s)
    }

    /// Every surface's prediction at `x`, by column.
    pub fn predict_all(&self, x: &[f64]) -> Vec<(Column, f64)> {
        self.0.iter().map(|(r, s)| (*r, s.predict(x))).collect()
    }
}

/// Multi-start count: the centre and 4·2^d Sobol' points (enough to land in
/// each basin of a quadratic, whose local minima on a box lie at faces).
pub fn starts(factors: usize) -> usize {
    1 + 4 * (1 << factors.min(6))
}

/// A response an objective needs that has no fitted surface.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("`{}` has no response surface (its fit failed: see anova.md or `shiftsweep fit`)", self.0.name())]
pub struct NoSurface(pub Column);

/// A constraint's magnitude on the surfaces: the larger of |b| and its left
/// side a·x + c·r at the box centre (never 0). The optimiser divides each
/// response constraint by it, so FEASIBILITY is relative to it, and
/// report.html judges feasibility with the same number.
pub fn magnitude(
    c: &Inequality,
    bounds: &[Coding],
    predict: &dyn Fn(&[f64], Column) -> f64,
) -> f64 {
    let centre: Vec<f64> = bounds.iter().map(Coding::mid).collect();
    let lhs = c.excess(&centre, &|k| predict(&centre, k)) + c.bound;
    c.bound.abs().max(lhs.abs()).max(f64::MIN_POSITIVE)
}

/// Minimises `objective` on `surfaces` over the box `bounds`; `Err` names the
/// first response without a surface.
pub fn optimize(
    objective: &Objective,
    bounds: &[Coding],
    surfaces: &Surfaces,
) -> Result<Solution, NoSurface> {
    let used = objective.responses();
    if let Some(&missing) = used.iter().find(|&&r| surfaces.get(r).is_none()) {
        return Err(NoSurface(missing));
    }
    let predict = |x: &[f64], k: Column| surfaces.get(k).expect("checked").predict(x);
    let f = |x: &[f64]| objective.cost(&|k| predict(x, k));
    let linear = super::Linear::of(objective);
    // Response constraints in their own units can be 10⁵ times the
    // objective; the merit function and the slacks then fight the scale.
    // Each is divided by its magnitude: the larger of |b| and its left side
    // at the box centre, so FEASIBILITY is relative to it.
    let g: Vec<Boxed> = objective
        .constraints
        .iter()
        .filter(|c| !c.is_linear())
        .map(|c| {
            let scale = magnitude(c, bounds, &predict);
            Box::new(move |x: &[f64]| c.excess(x, &|k| predict(x, k)) / scale) as Box<_>
        })
        .collect();
    let problem = Problem {
        objective: &f,
        bounds: bounds.to_vec(),
        linear,
        nonlinear: g
            .iter()
            .map(|b| b.as_ref() as &dyn Fn(&[f64]) -> f64)
            .collect(),
    };
    Ok(minimize(&problem, starts(bounds.len())))
}
