//! Levenberg–Marquardt with bounds, many problems in lockstep. Each problem
//! minimises ½‖r(u)‖² over the box u ∈ [0, 1]^p (the parameters' scaled
//! coordinates), some coordinates possibly held (a profile's fixed
//! parameter). One iteration is one call of the evaluator for every active
//! problem: its trial point and the central-difference stencil around it,
//! so when the trial is accepted its Jacobian is already there (the base
//! and every perturbed run of every start in one batch).
//!
//! The step solves min ‖[J_F; √λ I] δ + [r; 0]‖ by Householder QR (faer) over
//! the free coordinates F (those not held and not at a bound the gradient
//! g = Jᵀr pushes against), projected onto the box; the gain ratio
//! ρ = (c − c_trial)/(c − ½‖r + Jδ‖²) accepts (ρ > 1e-4) or rejects it, and λ
//! follows Nielsen's rule (λ·max(1/3, 1 − (2ρ − 1)³) on success, λ·ν, ν·2 on
//! failure). Stopping as MINPACK: gtol on max_j |g_j|/(‖J_j‖·‖r‖), xtol on
//! ‖δ‖ ≤ xtol·(xtol + ‖u‖), ftol on relative actual and predicted
//! reductions, and an iteration cap; a cost at the residuals' roundoff
//! ([`noise_floor`]) stops as ftol does.

use faer::Mat;
use faer::linalg::solvers::SolveLstsq;

use crate::backend::DeviceError;

/// The largest λ tried for a step the linear model predicts to descend
/// (beyond it the step is below roundoff of u).
const MAX_LAMBDA: f64 = 1e30;

/// The optimiser's tolerances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    pub max_iterations: usize,
    pub gtol: f64,
    pub xtol: f64,
    pub ftol: f64,
    /// The difference step in scaled coordinates.
    pub step: f64,
    /// The relative noise of one simulated value (flags derivatives whose
    /// halves disagree beyond it).
    pub noise: f64,
}

/// Why a problem stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    Gtol,
    Xtol,
    Ftol,
    MaxIterations,
    /// The start itself could not be simulated.
    Failed,
}

impl Stop {
    pub fn name(self) -> &'static str {
        match self {
            Stop::Gtol => "gtol",
            Stop::Xtol => "xtol",
            Stop::Ftol => "ftol",
            Stop::MaxIterations => "max_iterations",
            Stop::Failed => "failed",
        }
    }
}

/// A problem: its start and the coordinates it holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Start {
    pub u: Vec<f64>,
    pub held: Vec<bool>,
}

/// Where a problem ended.
#[derive(Clone, Debug)]
pub struct Solution {
    pub first: Vec<f64>,
    pub u: Vec<f64>,
    /// Residuals at u (empty for a failed start).
    pub r: Vec<f64>,
    /// ∂r/∂u at u, n × p (held columns zero).
    pub jacobian: Mat<f64>,
    /// ½‖r‖² (∞ for a failed start).
    pub cost: f64,
    pub iterations: usize,
    pub stop: Stop,
    /// Per coordinate, the residuals whose forward and backward differences
    /// disagree beyond noise at u.
    pub suspect: Vec<usize>,
}

/// The residual map of a batch of points: r at each (None where it cannot
/// be simulated), or the device that failed the batch.
pub type Eval<'a> = dyn FnMut(&[Vec<f64>]) -> Result<Vec<Option<Vec<f64>>>, DeviceError> + 'a;

/// A neighbour of the trial point: its offset in the batch and its step.
type Side = Option<(usize, f64)>;

/// What one problem asks of the evaluator in one iteration.
struct Stencil {
    /// Offsets into the batch: the trial point, then per coordinate its
    /// upper and lower neighbours (None where held or at the bound).
    base: usize,
    sides: Vec<(Side, Side)>,
}

struct State {
    start: Start,
    u: Vec<f64>,
    r: Vec<f64>,
    jac: Mat<f64>,
    suspect: Vec<usize>,
    cost: f64,
    trial: Vec<f64>,
    /// The predicted reduction of the trial.
    pred: f64,
    lambda: f64,
    nu: f64,
    iterations: usize,
    stop: Option<Stop>,
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Solves every problem; `eval(points)` returns r at each point (None where
/// it cannot be simulated), one batch per call. `progress(iteration, active,
/// best cost)` is told after each batch.
pub fn solve(
    starts: &[Start],
    settings: Settings,
    eval: &mut Eval<'_>,
    progress: &mut dyn FnMut(usize, usize, f64),
) -> Result<Vec<Solution>, DeviceError> {
    let mut states: Vec<State> = starts
        .iter()
        .map(|s| State {
            start: s.clone(),
            u: s.u.clone(),
            r: Vec::new(),
            jac: Mat::zeros(0, s.u.len()),
            suspect: vec![0; s.u.len()],
            cost: f64::INFINITY,
            trial: s.u.clone(),
            pred: 0.0,
            lambda: 0.0,
            nu: 2.0,
            iterations: 0,
            stop: None,
        })
        .collect();
    let mut iteration = 0;
    loop {
        let active: Vec<usize> = (0..states.len())
            .filter(|&i| states[i].stop.is_none())
            .collect();
        if active.is_empty() {
            break;
        }
        let mut points = Vec::new();
        let stencils: Vec<Stencil> = active
            .iter()
            .map(|&i| stencil(&states[i], settings.step, &mut points))
            .collect();
        let values = eval(&points)?;
        for (&i, st) in active.iter().zip(&stencils) {
            update(&mut states[i], st, &values, settings);
        }
        iteration += 1;
        let best = states.iter().map(|s| s.cost).fold(f64::INFINITY, f64::min);
        progress(iteration, active.len(), best);
    }
    Ok(states
        .into_iter()
        .map(|s| Solution {
            first: s.start.u,
            u: s.u,
            r: s.r,
            jacobian: s.jac,
            cost: s.cost,
            iterations: s.iterations,
            stop: s.stop.expect("every problem stops"),
            suspect: s.suspect,
        })
        .collect())
}

/// The trial point and its neighbours ±h along every free coordinate,
/// kept inside the box.
fn stencil(s: &State, h: f64, points: &mut Vec<Vec<f64>>) -> Stencil {
    let base = points.len();
    points.push(s.trial.clone());
    let mut sides = Vec::new();
    for j in 0..s.trial.len() {
        if s.start.held[j] {
            sides.push((None, None));
            continue;
        }
        let mut side = |to: f64| {
            let to = to.clamp(0.0, 1.0);
            (to != s.trial[j]).then(|| {
                let mut p = s.trial.clone();
                p[j] = to;
                points.push(p);
                (points.len() - 1, to - s.trial[j])
            })
        };
        let up = side(s.trial[j] + h);
        let down = side(s.trial[j] - h);
        sides.push((up, down));
    }
    Stencil { base, sides }
}

/// The Jacobian at the trial from its stencil's values, and per column the
/// rows whose halves disagree beyond noise.
fn jacobian(
    st: &Stencil,
    r0: &[f64],
    values: &[Option<Vec<f64>>],
    noise: f64,
) -> (Mat<f64>, Vec<usize>) {
    let n = r0.len();
    let p = st.sides.len();
    let mut jac = Mat::<f64>::zeros(n, p);
    let mut suspect = vec![0; p];
    for (j, &(up, down)) in st.sides.iter().enumerate() {
        let side = |s: Side| s.and_then(|(at, h)| values[at].as_ref().map(|r| (r.as_slice(), h)));
        let (up, down) = (side(up), side(down));
        for i in 0..n {
            let fwd = up.map(|(r, h)| (r[i] - r0[i]) / h);
            let bwd = down.map(|(r, h)| (r[i] - r0[i]) / h);
            jac[(i, j)] = match (up, down) {
                (Some((ru, hu)), Some((rd, hd))) => (ru[i] - rd[i]) / (hu - hd),
                _ => fwd.or(bwd).unwrap_or(0.0),
            };
            if let (Some(f), Some(b), Some((_, h))) = (fwd, bwd, up) {
                // A smooth residual's halves differ by ≈ h·r'', far below
                // their size; a kink or jump inside the stencil makes them
                // differ by their own size. Noise: the simulated value's
                // rounding over the step.
                let scale = 1.0 + r0[i].abs();
                let allowed = 0.1 * (f.abs() + b.abs()) + 4.0 * noise * scale / h.abs();
                if (f - b).abs() > allowed {
                    suspect[j] += 1;
                }
            }
        }
    }
    (jac, suspect)
}

fn update(s: &mut State, st: &Stencil, values: &[Option<Vec<f64>>], set: Settings) {
    s.iterations += 1;
    let first = s.r.is_empty();
    let step = norm(
        &s.trial
            .iter()
            .zip(&s.u)
            .map(|(a, b)| a - b)
            .collect::<Vec<_>>(),
    );
    let small_step = step <= set.xtol * (set.xtol + norm(&s.u));
    match &values[st.base] {
        None if first => {
            s.stop = Some(Stop::Failed);
            return;
        }
        None => reject(s, small_step),
        Some(r) => {
            let c = 0.5 * r.iter().map(|x| x * x).sum::<f64>();
            // The actual reduction ½Σ(r_i − r'_i)(r_i + r'_i): a residual the
            // step leaves unchanged adds exactly 0, so a reduction far below
            // the cost (a residual held at a bound) is not lost to c − c'.
            let actual = if first {
                0.0
            } else {
                0.5 * s
                    .r
                    .iter()
                    .zip(r)
                    .map(|(a, b)| (a - b) * (a + b))
                    .sum::<f64>()
            };
            let rho = if first { 1.0 } else { actual / s.pred };
            if first || (s.pred > 0.0 && rho > 1e-4) {
                let (jac, suspect) = jacobian(st, r, values, set.noise);
                if first {
                    let max_diag = (0..jac.ncols())
                        .map(|j| (0..jac.nrows()).map(|i| jac[(i, j)].powi(2)).sum::<f64>())
                        .fold(0.0, f64::max);
                    s.lambda = 1e-3 * max_diag.max(1e-12);
                } else {
                    s.lambda *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
                    s.nu = 2.0;
                }
                s.u = s.trial.clone();
                s.r = r.clone();
                s.jac = jac;
                s.suspect = suspect;
                s.cost = c;
                if !first {
                    if actual.abs() <= set.ftol * c && s.pred <= set.ftol * c && rho <= 2.0 {
                        s.stop = Some(Stop::Ftol);
                    } else if small_step {
                        s.stop = Some(Stop::Xtol);
                    }
                }
            } else {
                reject(s, small_step);
            }
        }
    }
    if s.stop.is_none() && s.cost <= noise_floor(s.r.len(), set.noise) {
        // The residuals are at the simulation's roundoff: no further
        // reduction could be told from noise.
        s.stop = Some(Stop::Ftol);
    }
    if s.stop.is_some() {
        return;
    }
    if s.iterations >= set.max_iterations {
        s.stop = Some(Stop::MaxIterations);
        return;
    }
    let (free, g) = free_set(s);
    if gradient_small(s, &free, &g, set.gtol) {
        s.stop = Some(Stop::Gtol);
        return;
    }
    // The projection onto the box can turn a long step uphill in the linear
    // model; a larger λ shortens it towards the (descent) gradient direction.
    while s.lambda < MAX_LAMBDA {
        propose(s, &free);
        if s.pred > 0.0 {
            return;
        }
        s.lambda *= s.nu;
        s.nu *= 2.0;
    }
    // No descent left along the free coordinates: the gradient is roundoff.
    s.stop = Some(Stop::Gtol);
}

/// The cost ½Σr² of n residuals each at 8 × the relative noise of a
/// simulated value: a residual weighted by its response's scale (its RMS or
/// its sd) rounds by about the noise, and 8 leaves room for the difference
/// of two such values and for the weight.
fn noise_floor(n: usize, noise: f64) -> f64 {
    0.5 * n as f64 * (8.0 * noise).powi(2)
}

fn reject(s: &mut State, small_step: bool) {
    s.lambda *= s.nu;
    s.nu *= 2.0;
    if small_step || s.lambda >= MAX_LAMBDA {
        s.stop = Some(Stop::Xtol);
    }
}

/// The free coordinates and the gradient g = Jᵀr.
fn free_set(s: &State) -> (Vec<usize>, Vec<f64>) {
    let (n, p) = (s.jac.nrows(), s.jac.ncols());
    let g: Vec<f64> = (0..p)
        .map(|j| (0..n).map(|i| s.jac[(i, j)] * s.r[i]).sum())
        .collect();
    let free = (0..p)
        .filter(|&j| {
            let pushed_out = (s.u[j] <= 0.0 && g[j] > 0.0) || (s.u[j] >= 1.0 && g[j] < 0.0);
            !(s.start.held[j] || pushed_out)
        })
        .collect();
    (free, g)
}

/// MINPACK's gtol test: the cosine between r and every free column.
fn gradient_small(s: &State, free: &[usize], g: &[f64], gtol: f64) -> bool {
    let rn = norm(&s.r);
    if rn == 0.0 || free.is_empty() {
        return true;
    }
    free.iter().all(|&j| {
        let cn = (0..s.jac.nrows())
            .map(|i| s.jac[(i, j)].powi(2))
            .sum::<f64>()
            .sqrt();
        cn == 0.0 || g[j].abs() / (cn * rn) <= gtol
    })
}

/// The damped step over the free coordinates, projected onto the box.
fn propose(s: &mut State, free: &[usize]) {
    let n = s.jac.nrows();
    let m = free.len();
    let sl = s.lambda.sqrt();
    let a = Mat::<f64>::from_fn(n + m, m, |i, k| {
        if i < n {
            s.jac[(i, free[k])]
        } else if i - n == k {
            sl
        } else {
            0.0
        }
    });
    let b = Mat::<f64>::from_fn(n + m, 1, |i, _| if i < n { -s.r[i] } else { 0.0 });
    let delta = a.qr().solve_lstsq(&b);
    let mut trial = s.u.clone();
    for (k, &j) in free.iter().enumerate() {
        trial[j] = (s.u[j] + delta[(k, 0)]).clamp(0.0, 1.0);
    }
    // Predicted: c − ½‖r + J·d‖² = −rᵀJd − ½‖Jd‖² (d = trial − u), summed
    // without cancelling against c.
    let d: Vec<f64> = trial.iter().zip(&s.u).map(|(t, u)| t - u).collect();
    let jd: Vec<f64> = (0..n)
        .map(|i| free.iter().map(|&j| s.jac[(i, j)] * d[j]).sum::<f64>())
        .collect();
    s.pred =
        -(0..n).map(|i| s.r[i] * jd[i]).sum::<f64>() - 0.5 * jd.iter().map(|v| v * v).sum::<f64>();
    s.trial = trial;
}

#[cfg(test)]
mod tests {
    use super::*;

    const SETTINGS: Settings = Settings {
        max_iterations: 200,
        gtol: 1e-12,
        xtol: 1e-14,
        ftol: 1e-15,
        step: 1e-6,
        noise: 1e-15,
    };

    /// Rosenbrock as residuals (10(u1 − u0²), 1 − u0) on [0, 1]² scaled to
    /// [−2, 2]: the minimum u = (0.75, 0.75), from a start far off.
    fn rosenbrock(points: &[Vec<f64>]) -> Vec<Option<Vec<f64>>> {
        points
            .iter()
            .map(|u| {
                let (x, y) = (4.0 * u[0] - 2.0, 4.0 * u[1] - 2.0);
                Some(vec![10.0 * (y - x * x), 1.0 - x])
            })
            .collect()
    }

    #[test]
    fn finds_rosenbrocks_minimum_with_one_batch_per_iteration() {
        let starts = [Start {
            u: vec![0.2, 0.9],
            held: vec![false, false],
        }];
        let mut batches = 0;
        let got = solve(
            &starts,
            SETTINGS,
            &mut |p| {
                batches += 1;
                Ok(rosenbrock(p))
            },
            &mut |_, _, _| {},
        )
        .unwrap();
        let s = &got[0];
        assert!(
            (s.u[0] - 0.75).abs() < 1e-9 && (s.u[1] - 0.75).abs() < 1e-9,
            "{:?}",
            s.u
        );
        assert!(s.cost < 1e-20, "{}", s.cost);
        assert_eq!(batches, s.iterations);
        assert_eq!(s.suspect, vec![0, 0]);
    }

    #[test]
    fn stops_at_an_active_bound_and_holds_coordinates() {
        // r = (u0 + 0.5, u1 − 0.3): u0's minimum −0.5 lies below the box.
        let f = |p: &[Vec<f64>]| -> Vec<Option<Vec<f64>>> {
            p.iter()
                .map(|u| Some(vec![u[0] + 0.5, u[1] - 0.3]))
                .collect()
        };
        let got = solve(
            &[
                Start {
                    u: vec![0.9, 0.9],
                    held: vec![false, false],
                },
                Start {
                    u: vec![0.9, 0.9],
                    held: vec![true, false],
                },
            ],
            SETTINGS,
            &mut |p| Ok(f(p)),
            &mut |_, _, _| {},
        )
        .unwrap();
        assert_eq!(got[0].u[0], 0.0);
        assert!((got[0].u[1] - 0.3).abs() < 1e-12);
        assert_eq!(got[1].u[0], 0.9);
        assert!((got[1].u[1] - 0.3).abs() < 1e-12);
    }

    #[test]
    fn flags_a_kink_inside_the_stencil() {
        // |u − 0.5| has a kink at the minimum; its halves disagree there.
        let f = |p: &[Vec<f64>]| -> Vec<Option<Vec<f64>>> {
            p.iter()
                .map(|u| Some(vec![(u[0] - 0.5).abs() + 0.1]))
                .collect()
        };
        let st = Stencil {
            base: 0,
            sides: vec![(Some((1, 1e-3)), Some((2, -1e-3)))],
        };
        let values = f(&[vec![0.5], vec![0.501], vec![0.499]]);
        let r0 = values[0].clone().unwrap();
        let (_, suspect) = jacobian(&st, &r0, &values, 1e-15);
        assert_eq!(suspect, vec![1]);
        let smooth = |u: f64| (u - 0.2).powi(2);
        let values = [0.5, 0.501, 0.499].map(|u| Some(vec![smooth(u)])).to_vec();
        let r0 = values[0].clone().unwrap();
        let (j, suspect) = jacobian(&st, &r0, &values, 1e-15);
        assert_eq!(suspect, vec![0]);
        assert!((j[(0, 0)] - 0.6).abs() < 1e-9);
    }

    #[test]
    fn a_start_that_cannot_be_simulated_fails() {
        let got = solve(
            &[Start {
                u: vec![0.5],
                held: vec![false],
            }],
            SETTINGS,
            &mut |p| Ok(vec![None; p.len()]),
            &mut |_, _, _| {},
        )
        .unwrap();
        assert_eq!(got[0].stop, Stop::Failed);
        assert!(got[0].cost.is_infinite());
    }
}
