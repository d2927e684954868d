//! Variance-based global sensitivity: first-order and total Sobol' indices
//! from Saltelli's sampling scheme (Saltelli et al. 2010, "Variance based
//! sensitivity analysis of model output", Comput. Phys. Commun. 181), with
//! percentile-bootstrap confidence intervals.
//!
//! Two independent N × d sample matrices A and B (here the first and last d
//! dimensions of one scrambled Sobol' sequence) and, for every factor i, the
//! matrix A_B^(i): A with column i taken from B. That is N·(d + 2) model runs.
//! With f_A, f_B, f_ABi their outputs and V the variance of f over A ∪ B:
//! - first order, the estimator Saltelli et al. (2010) recommend, on outputs
//!   centred by their mean f̄ over A ∪ B:
//!   S_i = (1/N) Σ_j (f_B(j) − f̄)·(f_ABi(j) − f_A(j)) / V.
//!   Centring leaves the expectation alone (E[f_ABi − f_A] = 0) but removes
//!   the term f̄·Σ(f_ABi − f_A)/N, whose variance grows with f̄²: without it
//!   a response of large mean and small spread (an engine overshoot of
//!   150 ± 10 rad/s) gets a first-order interval wider than [0, 1] from a
//!   thousand samples. SALib centres and scales its outputs for the same reason;
//! - total, Jansen's (1999), which they recommend too:
//!   S_Ti = (1/2N) Σ_j (f_A(j) − f_ABi(j))² / V.
//!
//! The scheme itself is the sweep design `saltelli` (`sweep::design::saltelli`).
//! [`study`] runs the scheme of a sweep's factors on a backend (and on its
//! fitted surfaces) for the `sensitivity` command.

pub mod study;

use rand::{Rng, SeedableRng};

/// One factor's indices with their 95 % bootstrap intervals.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Indices {
    #[serde(rename = "S1")]
    pub s1: f64,
    #[serde(rename = "S1_ci")]
    pub s1_ci: [f64; 2],
    #[serde(rename = "ST")]
    pub st: f64,
    #[serde(rename = "ST_ci")]
    pub st_ci: [f64; 2],
}

/// S_i and S_Ti over the rows `rows` of the scheme (a bootstrap resample or all).
fn estimate(y: &[f64], d: usize, n: usize, rows: &[usize]) -> Vec<(f64, f64)> {
    let fa = |j: usize| y[j];
    let fb = |j: usize| y[n + j];
    let fab = |i: usize, j: usize| y[(2 + i) * n + j];
    let m = rows.len() as f64;
    // V over A ∪ B of the resample.
    let mean = rows.iter().map(|&j| fa(j) + fb(j)).sum::<f64>() / (2.0 * m);
    let var = rows
        .iter()
        .map(|&j| (fa(j) - mean).powi(2) + (fb(j) - mean).powi(2))
        .sum::<f64>()
        / (2.0 * m - 1.0);
    (0..d)
        .map(|i| {
            if var == 0.0 {
                return (0.0, 0.0);
            }
            let s1 = rows
                .iter()
                .map(|&j| (fb(j) - mean) * (fab(i, j) - fa(j)))
                .sum::<f64>()
                / m
                / var;
            let st = rows
                .iter()
                .map(|&j| (fa(j) - fab(i, j)).powi(2))
                .sum::<f64>()
                / (2.0 * m)
                / var;
            (s1, st)
        })
        .collect()
}

/// The indices of every factor from the outputs `y` of [`design`]'s points (in
/// its order), with 95 % percentile intervals from `resamples` bootstrap
/// resamples of the N rows.
pub fn indices(y: &[f64], d: usize, n: usize, resamples: usize, seed: u64) -> Vec<Indices> {
    assert_eq!(y.len(), n * (d + 2), "one output per point of the design");
    let all: Vec<usize> = (0..n).collect();
    let point = estimate(y, d, n, &all);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut draws: Vec<Vec<(f64, f64)>> = vec![Vec::with_capacity(resamples); d];
    let mut rows = vec![0; n];
    for _ in 0..resamples {
        for r in rows.iter_mut() {
            *r = rng.random_range(0..n);
        }
        for (i, e) in estimate(y, d, n, &rows).into_iter().enumerate() {
            draws[i].push(e);
        }
    }
    let interval = |mut v: Vec<f64>| -> [f64; 2] {
        if v.is_empty() {
            return [f64::NAN; 2];
        }
        v.sort_by(f64::total_cmp);
        let q = |p: f64| v[((p * (v.len() - 1) as f64).round()) as usize];
        [q(0.025), q(0.975)]
    };
    point
        .into_iter()
        .zip(draws)
        .map(|((s1, st), d)| Indices {
            s1,
            s1_ci: interval(d.iter().map(|e| e.0).collect()),
            st,
            st_ci: interval(d.iter().map(|e| e.1).collect()),
        })
        .collect()
}

/// The outputs of the scheme's rows j whose d + 2 runs all have a value
/// (a failed run or a missing event drops its row j from A, B and every
/// A_B^(i) alike, so the rest is still a valid scheme), and their number.
pub fn complete(y: &[Option<f64>], d: usize, n: usize) -> (Vec<f64>, usize) {
    assert_eq!(y.len(), n * (d + 2), "one output per point of the design");
    let keep: Vec<usize> = (0..n)
        .filter(|&j| (0..d + 2).all(|b| y[b * n + j].is_some()))
        .collect();
    let out = (0..d + 2)
        .flat_map(|b| keep.iter().map(move |&j| y[b * n + j].expect("kept")))
        .collect();
    (out, keep.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scheme in the unit cube [0, 1)^d.
    fn design(d: usize, n: usize, seed: u32) -> Vec<Vec<f64>> {
        crate::sweep::design::saltelli(d, n, seed)
            .into_iter()
            .map(|p| p.into_iter().map(|c| 0.5 * (c + 1.0)).collect())
            .collect()
    }
    use std::f64::consts::PI;

    /// The Ishigami function, a = 7, b = 0.1, on [−π, π]³, with a fourth
    /// factor it does not depend on.
    fn ishigami(x: &[f64]) -> f64 {
        let x: Vec<f64> = x.iter().map(|u| PI * (2.0 * u - 1.0)).collect();
        x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
    }

    /// Closed forms (Ishigami & Homma 1990; Sobol' & Levitan 1999):
    /// V = a²/8 + bπ⁴/5 + b²π⁸/18 + 1/2, V1 = (1 + bπ⁴/5)²/2, V2 = a²/8,
    /// V3 = 0, V13 = 8b²π⁸/225; S_T1 = (V1 + V13)/V, S_T2 = V2/V, S_T3 = V13/V.
    fn exact() -> ([f64; 4], [f64; 4]) {
        let (a, b) = (7.0, 0.1);
        let v = a * a / 8.0 + b * PI.powi(4) / 5.0 + b * b * PI.powi(8) / 18.0 + 0.5;
        let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
        let v2 = a * a / 8.0;
        let v13 = 8.0 * b * b * PI.powi(8) / 225.0;
        (
            [v1 / v, v2 / v, 0.0, 0.0],
            [(v1 + v13) / v, v2 / v, v13 / v, 0.0],
        )
    }

    #[test]
    fn ishigami_indices_match_closed_forms() {
        let (d, n) = (4, 1 << 13);
        let y: Vec<f64> = design(d, n, 7).iter().map(|x| ishigami(x)).collect();
        let got = indices(&y, d, n, 400, 1);
        let (s1, st) = exact();
        for i in 0..d {
            let g = got[i];
            // The estimators converge like 1/√N; the bootstrap interval is that
            // error's 95 % range, so the closed form must lie within it, widened
            // by half for the interval's own sampling error.
            let widen = |ci: [f64; 2], est: f64| {
                let h = 1.5 * (ci[1] - ci[0]) / 2.0;
                (est - h - 1e-12, est + h + 1e-12)
            };
            let (lo, hi) = widen(g.s1_ci, g.s1);
            assert!(
                lo <= s1[i] && s1[i] <= hi,
                "S1[{i}] = {} ({lo}, {hi}), exact {}",
                g.s1,
                s1[i]
            );
            let (lo, hi) = widen(g.st_ci, g.st);
            assert!(
                lo <= st[i] && st[i] <= hi,
                "ST[{i}] = {} ({lo}, {hi}), exact {}",
                g.st,
                st[i]
            );
            assert!(
                (g.s1 - s1[i]).abs() < 0.03 && (g.st - st[i]).abs() < 0.03,
                "{i}: {g:?}"
            );
        }
        // The factor the function ignores: f(A_B^(4)) = f(A) row by row, so
        // both estimators and their whole intervals are exactly 0.
        assert_eq!((got[3].s1, got[3].st), (0.0, 0.0));
        assert_eq!((got[3].s1_ci, got[3].st_ci), ([0.0; 2], [0.0; 2]));
    }

    #[test]
    fn a_large_mean_changes_nothing() {
        // The estimators see only deviations from the mean: shifting every
        // output by 10⁴ (a hundred times Ishigami's spread) moves the indices
        // and their intervals by rounding alone.
        let (d, n) = (3, 1 << 10);
        let y: Vec<f64> = design(d, n, 3).iter().map(|x| ishigami(x)).collect();
        let shifted: Vec<f64> = y.iter().map(|v| v + 1e4).collect();
        let (a, b) = (indices(&y, d, n, 200, 5), indices(&shifted, d, n, 200, 5));
        for (p, q) in a.iter().zip(&b) {
            for (u, v) in [
                (p.s1, q.s1),
                (p.st, q.st),
                (p.s1_ci[0], q.s1_ci[0]),
                (p.s1_ci[1], q.s1_ci[1]),
            ] {
                assert!((u - v).abs() < 1e-8, "{p:?} against {q:?}");
            }
        }
    }

    #[test]
    fn incomplete_rows_leave_every_block() {
        // d = 1, n = 3: blocks A, B, A_B^(1); row 1 loses its B run.
        let y = [
            Some(1.0),
            Some(2.0),
            Some(3.0),
            Some(4.0),
            None,
            Some(6.0),
            Some(7.0),
            Some(8.0),
            Some(9.0),
        ];
        let (kept, n) = complete(&y, 1, 3);
        assert_eq!(n, 2);
        assert_eq!(kept, vec![1.0, 3.0, 4.0, 6.0, 7.0, 9.0]);
    }

    #[test]
    fn design_order_and_swaps() {
        let (d, n) = (3, 8);
        let x = design(d, n, 1);
        assert_eq!(x.len(), n * (d + 2));
        for i in 0..d {
            for j in 0..n {
                let ab = &x[(2 + i) * n + j];
                for k in 0..d {
                    let from = if k == i { &x[n + j] } else { &x[j] };
                    assert_eq!(ab[k], from[k]);
                }
            }
        }
        assert!(x.iter().flatten().all(|c| (-1.0..1.0).contains(c)));
    }
}
