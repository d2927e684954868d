//! The trade-off between two responses on their surfaces, by ε-constraints
//! (Haimes et al. 1971): the anchors minimise each response alone; between
//! them, minimise r₁ subject to r₂ ≤ εₖ for εₖ evenly spaced from min r₂ to
//! r₂ at the r₁ anchor. Each point is a constrained problem for the same
//! interior-point solver; the objective's own constraints apply throughout.

use super::Solution;
use super::surrogate::{self, NoSurface, Surfaces};
use crate::robust::column::Column;
use crate::sweep::Coding;
use crate::sweep::expr::Inequality;
use crate::sweep::objective::{Goal, Objective, Scaled};

/// One point of the front.
#[derive(Clone, Debug)]
pub struct Point {
    /// The bound on r₂ (None at the r₂ anchor, solved unconstrained).
    pub epsilon: Option<f64>,
    pub solution: Solution,
}

fn single(response: Column, scale: f64, constraints: Vec<Inequality>) -> Objective {
    Objective {
        name: String::new(),
        goal: Goal::Minimize(vec![Scaled {
            response,
            scale,
            weight: 1.0,
        }]),
        constraints,
    }
}

/// `points` ≥ 2 points of the front of (r₁, r₂), from the r₂ anchor to the
/// r₁ anchor; `Err` names a response without a surface.
pub fn front(
    r: [Column; 2],
    constraints: &[Inequality],
    bounds: &[Coding],
    surfaces: &Surfaces,
    points: usize,
) -> Result<Vec<Point>, NoSurface> {
    let d = bounds.len();
    // Scale each response by its magnitude at the box centre so the solver's
    // tolerances mean the same for both.
    let centre: Vec<f64> = bounds.iter().map(Coding::mid).collect();
    let scale = |k: Column| -> Result<f64, NoSurface> {
        let s = surfaces.get(k).ok_or(NoSurface(k))?;
        Ok(s.predict(&centre).abs().max(1e-12))
    };
    let (s1, s2) = (scale(r[0])?, scale(r[1])?);
    let value_at = |k: Column, x: &[f64]| surfaces.get(k).expect("checked").predict(x);
    let anchor1 = surrogate::optimize(&single(r[0], s1, constraints.to_vec()), bounds, surfaces)?;
    let anchor2 = surrogate::optimize(&single(r[1], s2, constraints.to_vec()), bounds, surfaces)?;
    let (Solution::Optimum(a1), Solution::Optimum(a2)) = (&anchor1, &anchor2) else {
        // The constraints alone are infeasible: every point is.
        return Ok(vec![Point {
            epsilon: None,
            solution: anchor1,
        }]);
    };
    let (lo, hi) = (value_at(r[1], &a2.x), value_at(r[1], &a1.x));
    let mut out = vec![Point {
        epsilon: None,
        solution: Solution::Optimum(a2.clone()),
    }];
    for k in 1..points.max(2) - 1 {
        let eps = lo + (hi - lo) * k as f64 / (points.max(2) - 1) as f64;
        let mut cons = constraints.to_vec();
        cons.push(Inequality {
            factors: vec![0.0; d],
            responses: vec![(r[1], 1.0 / s2)],
            bound: eps / s2,
            text: format!("r2 <= {eps}"),
        });
        let solution = surrogate::optimize(&single(r[0], s1, cons), bounds, surfaces)?;
        out.push(Point {
            epsilon: Some(eps),
            solution,
        });
    }
    out.push(Point {
        epsilon: Some(hi),
        solution: Solution::Optimum(a1.clone()),
    });
    Ok(out)
}
