//! Profile likelihoods (Raue et al. 2009): for each parameter, χ² along a
//! grid of its values with the other parameters re-optimised at each, every
//! grid point of every parameter one problem of one lockstep
//! [`super::lm::solve`]. Δ = (χ²_profile − χ²_min)/s² crossing
//! [`DELTA_CHI2_95`] gives the likelihood-based 95 % interval; a side that
//! never crosses within the bounds is open, and a profile open on both
//! sides is flat: the parameter is not identifiable.

use super::file::Parameter;
use super::lm::{self, Start};
use super::uncertainty::DELTA_CHI2_95;
use crate::backend::DeviceError;

/// The narrowest half-width of a profile's grid in scaled coordinates: a
/// hundred difference steps (f64), so a nearly exact fit still gets a
/// profile wider than the derivatives' stencil.
pub const MIN_HALF_WIDTH: f64 = 1e-3;

/// One parameter's profile.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    pub key: String,
    /// Grid values θ (ascending) and Δχ² there (NaN where the
    /// re-optimisation could not be simulated).
    pub theta: Vec<f64>,
    pub delta: Vec<f64>,
    pub low95: Option<f64>,
    pub high95: Option<f64>,
}

/// What a profile says of its parameter: which ends of the 95 % interval
/// it found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Verdict {
    /// Both ends.
    #[serde(rename = "identifiable")]
    Identifiable,
    /// The upper end only.
    #[serde(rename = "open below")]
    OpenBelow,
    /// The lower end only.
    #[serde(rename = "open above")]
    OpenAbove,
    /// Neither.
    #[serde(rename = "flat")]
    Flat,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Verdict::Identifiable => "identifiable",
            Verdict::OpenBelow => "open below",
            Verdict::OpenAbove => "open above",
            Verdict::Flat => "flat",
        })
    }
}

impl Profile {
    pub fn verdict(&self) -> Verdict {
        match (self.low95, self.high95) {
            (Some(_), Some(_)) => Verdict::Identifiable,
            (None, Some(_)) => Verdict::OpenBelow,
            (Some(_), None) => Verdict::OpenAbove,
            (None, None) => Verdict::Flat,
        }
    }
}

/// The grid of each parameter in scaled coordinates: `points` values over
/// û ± 4 standard errors (at least ±[`MIN_HALF_WIDTH`], within [0, 1]), and
/// û itself.
pub fn grids(u_hat: &[f64], se_u: &[f64], points: usize) -> Vec<Vec<f64>> {
    u_hat
        .iter()
        .zip(se_u)
        .map(|(&u, &s)| {
            let w = if s.is_finite() {
                (4.0 * s).clamp(MIN_HALF_WIDTH, 1.0)
            } else {
                1.0
            };
            let (lo, hi) = ((u - w).max(0.0), (u + w).min(1.0));
            let mut g: Vec<f64> = (0..points)
                .map(|i| lo + (hi - lo) * i as f64 / (points - 1) as f64)
                .collect();
            g.push(u);
            g.sort_by(f64::total_cmp);
            g.dedup();
            g
        })
        .collect()
}

/// Profiles every parameter from the estimate û: the problems of all grids
/// solved together.
#[allow(clippy::too_many_arguments)]
pub fn profiles(
    parameters: &[Parameter],
    u_hat: &[f64],
    chi2_min: f64,
    s2: f64,
    grids: &[Vec<f64>],
    settings: lm::Settings,
    eval: &mut lm::Eval<'_>,
    progress: &mut dyn FnMut(usize, usize, f64),
) -> Result<Vec<Profile>, DeviceError> {
    let p = u_hat.len();
    let mut starts = Vec::new();
    for (j, grid) in grids.iter().enumerate() {
        for &v in grid {
            let mut u = u_hat.to_vec();
            u[j] = v;
            let mut held = vec![false; p];
            held[j] = true;
            starts.push(Start { u, held });
        }
    }
    let solved = lm::solve(&starts, settings, eval, progress)?;
    let mut it = solved.into_iter();
    Ok(grids
        .iter()
        .enumerate()
        .map(|(j, grid)| {
            let q = &parameters[j];
            let theta: Vec<f64> = grid.iter().map(|&u| q.from_u(u)).collect();
            let delta: Vec<f64> = it
                .by_ref()
                .take(grid.len())
                .map(|s| {
                    if s.cost.is_finite() {
                        ((2.0 * s.cost - chi2_min) / s2).max(0.0)
                    } else {
                        f64::NAN
                    }
                })
                .collect();
            let centre = q.from_u(u_hat[j]);
            let (low95, high95) = crossings(&theta, &delta, centre);
            Profile {
                key: q.key.clone(),
                theta,
                delta,
                low95,
                high95,
            }
        })
        .collect())
}

/// Where Δ first reaches the threshold walking out from the estimate on
/// each side, interpolated linearly.
fn crossings(theta: &[f64], delta: &[f64], centre: f64) -> (Option<f64>, Option<f64>) {
    let c = theta
        .iter()
        .position(|&t| t >= centre)
        .unwrap_or(theta.len() - 1);
    let cross = |a: usize, b: usize| {
        let (da, db) = (delta[a], delta[b]);
        let f = (DELTA_CHI2_95 - da) / (db - da);
        theta[a] + f * (theta[b] - theta[a])
    };
    let walk = |order: &mut dyn Iterator<Item = usize>| {
        let mut last = c;
        for i in order {
            if delta[i].is_nan() {
                continue;
            }
            if delta[i] >= DELTA_CHI2_95 {
                return Some(cross(last, i));
            }
            last = i;
        }
        None
    };
    let low = walk(&mut (0..c).rev());
    let high = walk(&mut (c + 1..theta.len()));
    (low, high)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_parabola_crosses_at_1_96_standard_errors() {
        let theta: Vec<f64> = (0..41).map(|i| -4.0 + 0.2 * i as f64).collect();
        let delta: Vec<f64> = theta.iter().map(|t| t * t).collect();
        let (lo, hi) = crossings(&theta, &delta, 0.0);
        // Linear interpolation of t² between 1.8 and 2.0.
        let want = 1.8 + (DELTA_CHI2_95 - 3.24) / (4.0 - 3.24) * 0.2;
        assert!((hi.unwrap() - want).abs() < 1e-12);
        assert!((lo.unwrap() + want).abs() < 1e-12);
        let flat = vec![0.5; 41];
        assert_eq!(crossings(&theta, &flat, 0.0), (None, None));
    }
}
