//! Optimisation on the simulator itself, where responses are only piecewise
//! smooth (events land on the step grid, so finite-difference gradients
//! would see jumps): a coarse dense pass, then a batched pattern search
//! (generalised pattern search, Torczon 1997) that polls every neighbour of
//! the incumbent at once, moves to the best improving one, and halves the
//! mesh when none improves. Each pass and each poll is one batch of runs, so
//! a backend integrates them in lockstep. Infeasible or failed runs count as
//! +∞ (the extreme barrier).
//!
//! Work is in coded units u ∈ [−1, 1] (x = mid + half·u), as in the
//! interior-point path.

use super::Linear;
use crate::backend::DeviceError;
use crate::sweep::Coding;

/// Costs of a batch of points (actual units); `None` where the run failed or
/// broke a response constraint; an error where the device failed.
pub type Batch<'a> = &'a dyn Fn(&[Vec<f64>]) -> Result<Vec<Option<f64>>, DeviceError>;

/// Settings of the search.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// Levels per factor of the coarse grid (levels^d points, at most
    /// `max_coarse`; Sobol' points beyond that).
    pub levels: usize,
    pub max_coarse: usize,
    /// First mesh size, coded units: half the coarse grid's spacing.
    pub step: f64,
    /// The mesh size that ends the search, coded units.
    pub tol: f64,
    /// A budget of runs, coarse pass included.
    pub max_runs: usize,
}

impl Default for Settings {
    fn default() -> Self {
        // 5 levels put the coarse grid 0.5 apart; the search starts at half
        // that and stops at 1e-3 (1.5 ms on a 3-s factor range, finer than the
        // 1-ms time step that quantises events).
        Settings {
            levels: 5,
            max_coarse: 1024,
            step: 0.25,
            tol: 1e-3,
            max_runs: 5_000,
        }
    }
}

/// The best point found.
#[derive(Clone, Debug)]
pub struct Found {
    pub x: Vec<f64>,
    pub cost: f64,
    /// Runs simulated (coarse pass included) and polls made.
    pub runs: usize,
    pub polls: usize,
    /// Mesh size at the end, coded units (below `tol` when converged).
    pub step: f64,
    pub converged: bool,
}

struct Search<'a> {
    mid: Vec<f64>,
    half: Vec<f64>,
    linear: &'a [Linear],
    eval: Batch<'a>,
    runs: usize,
}

impl Search<'_> {
    fn to_x(&self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .zip(self.mid.iter().zip(&self.half))
            .map(|(u, (m, h))| m + h * u)
            .collect()
    }

    /// Keeps the points that meet the linear constraints, in the box.
    fn admissible(&self, u: &[f64]) -> bool {
        let x = self.to_x(u);
        self.linear.iter().all(|l| {
            l.a.iter().zip(&x).map(|(a, v)| a * v).sum::<f64>()
                <= l.b + super::FEASIBILITY * l.a.iter().map(|a| a.abs()).sum::<f64>()
        })
    }

    /// Evaluates coded points as one batch: (u, cost) of the finite ones.
    fn batch(&mut self, us: Vec<Vec<f64>>) -> Result<Vec<(Vec<f64>, f64)>, DeviceError> {
        let us: Vec<Vec<f64>> = us.into_iter().filter(|u| self.admissible(u)).collect();
        if us.is_empty() {
            return Ok(Vec::new());
        }
        let xs: Vec<Vec<f64>> = us.iter().map(|u| self.to_x(u)).collect();
        self.runs += xs.len();
        let costs = (self.eval)(&xs)?;
        Ok(us
            .into_iter()
            .zip(costs)
            .filter_map(|(u, c)| c.filter(|c| c.is_finite()).map(|c| (u, c)))
            .collect())
    }
}

/// The first strictly smallest cost (ties keep the earlier point, so the
/// result does not depend on anything but the batch order).
fn best(points: Vec<(Vec<f64>, f64)>) -> Option<(Vec<f64>, f64)> {
    points.into_iter().fold(None, |b, p| match b {
        Some(b) if b.1 <= p.1 => Some(b),
        _ => Some(p),
    })
}

/// Poll directions: every vertex of the cube {−1, 0, 1}^d but 0 for d ≤ 4
/// (26 for three factors: the diagonals find valleys that run across the
/// axes), the 2d coordinate directions beyond.
fn directions(d: usize) -> Vec<Vec<f64>> {
    if d <= 4 {
        (0..3usize.pow(d as u32))
            .map(|mut k| {
                (0..d)
                    .map(|_| {
                        let v = (k % 3) as f64 - 1.0;
                        k /= 3;
                        v
                    })
                    .collect::<Vec<f64>>()
            })
            .filter(|v| v.iter().any(|&c| c != 0.0))
            .collect()
    } else {
        (0..2 * d)
            .map(|k| {
                let mut v = vec![0.0; d];
                v[k / 2] = if k % 2 == 0 { 1.0 } else { -1.0 };
                v
            })
            .collect()
    }
}

/// Minimises over the box `bounds` subject to `linear`, from a coarse pass
/// that includes `starts` (actual units; e.g. the surface's optimum, so the
/// result is never worse than it). `None` when no point evaluated is
/// feasible.
pub fn search(
    bounds: &[Coding],
    linear: &[Linear],
    eval: Batch,
    starts: &[Vec<f64>],
    s: Settings,
) -> Result<Option<Found>, DeviceError> {
    let d = bounds.len();
    let (mid, half): (Vec<f64>, Vec<f64>) = bounds.iter().map(|c| (c.mid(), c.half())).unzip();
    let mut search = Search {
        mid,
        half,
        linear,
        eval,
        runs: 0,
    };
    let code = |x: &[f64]| -> Vec<f64> {
        x.iter()
            .zip(search.mid.iter().zip(&search.half))
            .map(|(x, (m, h))| {
                if *h > 0.0 {
                    ((x - m) / h).clamp(-1.0, 1.0)
                } else {
                    0.0
                }
            })
            .collect()
    };
    let mut coarse: Vec<Vec<f64>> = starts.iter().map(|x| code(x)).collect();
    let grid = s
        .levels
        .checked_pow(d as u32)
        .filter(|&n| n <= s.max_coarse);
    match grid {
        Some(_) => coarse.extend(crate::sweep::design::grid(&vec![s.levels; d])),
        None => coarse.extend(crate::sweep::design::sobol(d, s.max_coarse, 0)),
    }
    let Some((mut u, mut cost)) = best(search.batch(coarse)?) else {
        return Ok(None);
    };
    let dirs = directions(d);
    let (mut step, mut polls) = (s.step, 0);
    while step >= s.tol && search.runs < s.max_runs {
        let poll: Vec<Vec<f64>> = dirs
            .iter()
            .map(|dir| {
                u.iter()
                    .zip(dir)
                    .map(|(u, v)| (u + step * v).clamp(-1.0, 1.0))
                    .collect::<Vec<f64>>()
            })
            .filter(|p| *p != u)
            .collect();
        polls += 1;
        match best(search.batch(poll)?) {
            Some((p, c)) if c < cost - 1e-12 * (1.0 + cost.abs()) => (u, cost) = (p, c),
            _ => step *= 0.5,
        }
    }
    Ok(Some(Found {
        x: search.to_x(&u),
        cost,
        runs: search.runs,
        polls,
        converged: step < s.tol,
        step,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_kinked_minimum_and_respects_a_linear_constraint() {
        // |x − 0.3| + 2|y + 0.2|: no gradient at the optimum.
        let f = |xs: &[Vec<f64>]| -> Result<Vec<Option<f64>>, DeviceError> {
            Ok(xs
                .iter()
                .map(|x| Some((x[0] - 0.3).abs() + 2.0 * (x[1] + 0.2).abs()))
                .collect())
        };
        let b = [Coding::new(-1.0, 1.0), Coding::new(-1.0, 1.0)];
        let found = search(&b, &[], &f, &[], Settings::default())
            .unwrap()
            .unwrap();
        assert!(found.converged);
        assert!((found.x[0] - 0.3).abs() < 2e-3 && (found.x[1] + 0.2).abs() < 2e-3);
        // x ≤ 0: the optimum moves onto the constraint.
        let l = [Linear {
            a: vec![1.0, 0.0],
            b: 0.0,
        }];
        let found = search(&b, &l, &f, &[], Settings::default())
            .unwrap()
            .unwrap();
        assert!(found.x[0] <= 1e-12 && found.x[0] > -2e-3, "{:?}", found.x);
    }

    #[test]
    fn failed_runs_are_a_barrier_and_all_failed_is_none() {
        let f = |xs: &[Vec<f64>]| -> Result<Vec<Option<f64>>, DeviceError> {
            Ok(xs.iter().map(|x| (x[0] >= 0.5).then_some(x[0])).collect())
        };
        let found = search(&[Coding::new(-1.0, 1.0)], &[], &f, &[], Settings::default())
            .unwrap()
            .unwrap();
        assert!((found.x[0] - 0.5).abs() < 2e-3);
        let none = |xs: &[Vec<f64>]| Ok(vec![None; xs.len()]);
        assert!(
            search(
                &[Coding::new(-1.0, 1.0)],
                &[],
                &none,
                &[],
                Settings::default()
            )
            .unwrap()
            .is_none()
        );
    }
}
