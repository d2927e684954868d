//! The Dormand–Prince 5(4) step (Hairer, Nørsett & Wanner I, II.5) with its
//! 4th-order dense output (Hairer's dopri5 `contd5`) and the location of a
//! sign change along it, on any system of N states: the reference
//! integrator's stepper, tested here on problems with closed-form solutions.

// Index loops over stages and components follow the tableau.
#![allow(clippy::needless_range_loop)]

// Dormand–Prince 5(4) tableau.
// Dormand–Prince 5(4) tableau.
const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// y5 − y4 weights.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];
/// Dense-output weights (Hairer's dopri5 `contd5`).
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// One Dormand–Prince step and what its dense output needs.
#[derive(Clone, Copy, Debug)]
pub struct Step<const N: usize> {
    pub t: f64,
    pub h: f64,
    pub y0: [f64; N],
    /// The 5th-order solution at t + h.
    pub y1: [f64; N],
    /// The stages; k[6] = f(t + h, y1) (first same as last).
    pub k: [[f64; N]; 7],
    /// The weighted RMS of the embedded error estimate y5 − y4 (≤ 1: accepted).
    pub err: f64,
}

impl<const N: usize> Step<N> {
    /// The 4th-order continuous extension at t + θh.
    pub fn dense(&self, theta: f64) -> [f64; N] {
        let mut out = [0.0; N];
        for i in 0..N {
            let r1 = self.y1[i] - self.y0[i];
            let r2 = self.h * self.k[0][i] - r1;
            let r3 = r1 - self.h * self.k[6][i] - r2;
            let r4 = self.h * (0..7).map(|j| D[j] * self.k[j][i]).sum::<f64>();
            out[i] = self.y0[i]
                + theta * (r1 + (1.0 - theta) * (r2 + theta * (r3 + (1.0 - theta) * r4)));
        }
        out
    }
}

/// One step of y' = f(t, y) from (t, y0) with k0 = f(t, y0): the 5th-order
/// solution, the stages for the dense output, and the error estimate
/// weighted by rtol·(scale + max(|y0|, |y1|)) per component.
pub fn step<const N: usize>(
    f: &dyn Fn(f64, &[f64; N]) -> [f64; N],
    t: f64,
    y0: &[f64; N],
    k0: &[f64; N],
    h: f64,
    rtol: f64,
    scale: &[f64; N],
) -> Step<N> {
    let mut k = [[0.0; N]; 7];
    k[0] = *k0;
    let mut ys = *y0;
    for s in 1..7 {
        ys = *y0;
        for (i, v) in ys.iter_mut().enumerate() {
            *v += h * (0..s).map(|j| A[s][j] * k[j][i]).sum::<f64>();
        }
        k[s] = f(t + C[s] * h, &ys);
    }
    // FSAL: stage 7 is evaluated at y1 itself.
    let y1 = ys;
    let mut err = 0.0;
    for i in 0..N {
        let e = h * (0..7).map(|j| E[j] * k[j][i]).sum::<f64>();
        let sc = rtol * (scale[i] + y0[i].abs().max(y1[i].abs()));
        err += (e / sc).powi(2);
    }
    Step {
        t,
        h,
        y0: *y0,
        y1,
        k,
        err: (err / N as f64).sqrt(),
    }
}

/// Where `g(t, y)`, positive at the step's start and ≤ 0 at its end, first
/// reaches ≤ 0 along the dense output: bisection on θ ∈ (0, 1] until the
/// bracket is narrower than `tol_t` (s); the returned θ is the bracket's right
/// end, just past the root, so the guard has fired there.
pub fn locate<const N: usize>(st: &Step<N>, g: &dyn Fn(f64, &[f64; N]) -> f64, tol_t: f64) -> f64 {
    let (mut a, mut b) = (0.0f64, 1.0f64);
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if g(st.t + m * st.h, &st.dense(m)) > 0.0 {
            a = m;
        } else {
            b = m;
        }
        if (b - a) * st.h < tol_t {
            break;
        }
    }
    b
}

#[cfg(test)]
mod tests {
    //! diffsol-style checks on closed forms: the harmonic oscillator
    //! y₁' = y₂, y₂' = −y₁ (y = (cos t, −sin t) from (1, 0)) and exponential
    //! decay y' = −y.
    use super::*;

    fn oscillator(_: f64, y: &[f64; 2]) -> [f64; 2] {
        [y[1], -y[0]]
    }

    fn exact(t: f64) -> [f64; 2] {
        [t.cos(), -t.sin()]
    }

    /// Fixed steps of h over [0, 1]: the largest error against the exact
    /// solution at the step ends.
    fn global_error(n: usize) -> f64 {
        let h = 1.0 / n as f64;
        let mut y = [1.0, 0.0];
        let mut worst = 0.0f64;
        for i in 0..n {
            let t = i as f64 * h;
            let st = step(&oscillator, t, &y, &oscillator(t, &y), h, 1e-6, &[1.0; 2]);
            y = st.y1;
            let e = exact(t + h);
            worst = worst.max((y[0] - e[0]).abs()).max((y[1] - e[1]).abs());
        }
        worst
    }

    /// The observed order log₂(e(h)/e(h/2)) of the 5th-order solution is 5:
    /// at h = 1/8 … 1/32 the error is far above rounding (≈ 1e-10 and less),
    /// so the ratio is the method's, within ±0.3 of the asymptote.
    #[test]
    fn solution_converges_at_order_five() {
        for n in [8, 16] {
            let order = (global_error(n) / global_error(2 * n)).log2();
            assert!((4.7..5.5).contains(&order), "n = {n}: order {order}");
        }
    }

    /// The embedded estimate y5 − y4 is the error of the 4th-order solution:
    /// O(h⁵) per step, so halving h divides it by about 2⁵.
    #[test]
    fn error_estimate_scales_as_h_to_the_fifth() {
        let y = [1.0, 0.0];
        let est = |h: f64| {
            step(
                &oscillator,
                0.0,
                &y,
                &oscillator(0.0, &y),
                h,
                1.0,
                &[1.0; 2],
            )
            .err
        };
        let order = (est(0.2) / est(0.1)).log2();
        assert!((4.5..5.5).contains(&order), "order {order}");
    }

    /// The dense output is a 4th-order continuous extension: its largest
    /// error inside one step falls as h⁵ (order ≥ 4.5 observed) and it meets
    /// both ends exactly.
    #[test]
    fn dense_output_matches_the_exact_solution() {
        let y = [1.0, 0.0];
        let worst = |h: f64| {
            let st = step(
                &oscillator,
                0.0,
                &y,
                &oscillator(0.0, &y),
                h,
                1e-6,
                &[1.0; 2],
            );
            assert_eq!(st.dense(0.0), st.y0);
            let end = st.dense(1.0);
            assert!((end[0] - st.y1[0]).abs() <= 4.0 * f64::EPSILON);
            assert!((end[1] - st.y1[1]).abs() <= 4.0 * f64::EPSILON);
            (1..20)
                .map(|i| {
                    let th = i as f64 / 20.0;
                    let (d, e) = (st.dense(th), exact(th * h));
                    (d[0] - e[0]).abs().max((d[1] - e[1]).abs())
                })
                .fold(0.0, f64::max)
        };
        let order = (worst(0.4) / worst(0.2)).log2();
        assert!(order >= 4.5, "order {order}");
        assert!(worst(0.1) < 1e-8, "{}", worst(0.1));
    }

    /// y' = −y from 1 crosses 1/2 at t* = ln 2. Located inside one step of
    /// h = 0.2, the time is off by the dense output's error there over the
    /// slope |y'(t*)| = 1/2 (a factor 2 spare), plus the bisection's bracket;
    /// at this h that error is about C·h⁵ ≈ 1e-7 (the order found above).
    #[test]
    fn an_event_is_located_at_the_analytic_crossing() {
        let decay = |_: f64, y: &[f64; 1]| [-y[0]];
        let (t0, h): (f64, f64) = (0.6, 0.2);
        let y0 = [(-t0).exp()];
        let st = step(&decay, t0, &y0, &decay(t0, &y0), h, 1e-6, &[1.0]);
        let g = |_: f64, y: &[f64; 1]| y[0] - 0.5;
        let th = locate(&st, &g, 1e-14);
        let te = t0 + th * h;
        let dense_error = (st.dense(th)[0] - (-te).exp()).abs();
        let bound = 2.0 * dense_error / 0.5 + 1e-13;
        assert!(
            (te - 2f64.ln()).abs() <= bound.max(1e-12),
            "te = {te}, ln 2 = {}, bound {bound:e}",
            2f64.ln()
        );
        assert!((te - 2f64.ln()).abs() < 1e-5, "te = {te}");
        // The guard has fired at the returned θ.
        assert!(g(te, &st.dense(th)) <= 0.0);
    }
}
