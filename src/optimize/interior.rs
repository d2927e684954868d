//! A primal-dual interior-point method for small smooth problems,
//!   minimise f(x) subject to cᵢ(x) ≤ 0,
//! with slacks s > 0 (c(x) + s = 0) and multipliers z > 0. Each iteration
//! takes a Newton step on the perturbed KKT conditions
//!   ∇f + Jᵀz = 0,   c + s = 0,   s∘z = μ,
//! reduced to (H + JᵀS⁻¹ZJ)Δx = −∇f − Jᵀz − JᵀS⁻¹(Z(c + s) − (s∘z − μ)),
//! keeps s and z inside the positive orthant (fraction to the boundary
//! τ = 0.995), and backtracks on the ℓ₁ merit
//!   φ(x, s) = f − μ Σ ln sᵢ + ν ‖c + s‖₁.
//! H is the Hessian of the Lagrangian by central differences of gradients,
//! themselves central differences, made positive definite by adding δI where
//! Cholesky fails. μ falls monotonically (Fiacco–McCormick) once the barrier
//! problem is solved to κ·μ. Dimensions are small (a handful of factors and
//! constraints), so everything is dense.

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

/// A scalar function of the variables.
pub type Func<'a> = &'a dyn Fn(&[f64]) -> f64;

/// Where a local solve ended.
#[derive(Clone, Debug)]
pub struct Local {
    pub x: Vec<f64>,
    pub value: f64,
    /// Multipliers of the constraints.
    pub z: Vec<f64>,
    pub iterations: usize,
    /// max(‖∇f + Jᵀz‖∞ / (1 + ‖∇f‖∞), max |cᵢ + sᵢ|, max |sᵢzᵢ|): the
    /// first-order optimality error at `x` with its slacks s ≥ 0 (c(x) + s = 0
    /// at a solution), as `kkt_of` measures it.
    pub kkt: f64,
    /// Largest constraint violation max(0, cᵢ).
    pub violation: f64,
    pub converged: bool,
}

/// Settings of the local solver.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    pub tol: f64,
    pub max_iter: usize,
    /// Central-difference step per variable, relative to its scale.
    pub fd_step: f64,
}

impl Default for Settings {
    fn default() -> Self {
        // ε^(1/3) balances truncation against rounding in central differences
        // of smooth functions; second differences of gradients then carry
        // ≈ ε^(1/3) relative error in H, which slows the final iterations but
        // does not move the solution (it is fixed by the KKT residual, whose
        // gradient error is ≈ ε^(2/3)).
        Settings {
            tol: 1e-8,
            max_iter: 200,
            fd_step: 6.0e-6,
        }
    }
}

/// Step for differencing gradients into a Hessian: the gradients carry
/// ≈ ε^(2/3) ≈ 4e-11 error, so an error of that over the step plus the step²
/// truncation is smallest near (4e-11)^(1/3) ≈ 3e-4; 1e-4 leaves margin for
/// curvature that varies on the unit scale.
const HESSIAN_STEP: f64 = 1e-4;

/// The objective and constraints with the steps their derivatives are
/// differenced with.
struct Differenced<'a> {
    f: Func<'a>,
    c: &'a [Func<'a>],
    /// Per-variable scale for the difference steps.
    scale: Vec<f64>,
    h: f64,
}

impl Differenced<'_> {
    fn grad(&self, g: Func, x: &[f64]) -> Vec<f64> {
        let mut xp = x.to_vec();
        (0..x.len())
            .map(|i| {
                let h = self.h * self.scale[i];
                xp[i] = x[i] + h;
                let up = g(&xp);
                xp[i] = x[i] - h;
                let down = g(&xp);
                xp[i] = x[i];
                (up - down) / (2.0 * h)
            })
            .collect()
    }

    fn lagrangian_grad(&self, x: &[f64], z: &[f64]) -> Vec<f64> {
        let mut g = self.grad(self.f, x);
        for (ci, zi) in self.c.iter().zip(z) {
            for (gj, dj) in g.iter_mut().zip(self.grad(*ci, x)) {
                *gj += zi * dj;
            }
        }
        g
    }

    /// ∇²L by central differences of ∇L, symmetrised.
    fn hessian(&self, x: &[f64], z: &[f64]) -> Mat<f64> {
        let n = x.len();
        let step = HESSIAN_STEP;
        let mut hm = Mat::<f64>::zeros(n, n);
        let mut xp = x.to_vec();
        for j in 0..n {
            let h = step * self.scale[j];
            xp[j] = x[j] + h;
            let up = self.lagrangian_grad(&xp, z);
            xp[j] = x[j] - h;
            let down = self.lagrangian_grad(&xp, z);
            xp[j] = x[j];
            for i in 0..n {
                hm[(i, j)] = (up[i] - down[i]) / (2.0 * h);
            }
        }
        Mat::from_fn(n, n, |i, j| 0.5 * (hm[(i, j)] + hm[(j, i)]))
    }
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Solves from `x0` (any point; it need not be feasible).
pub fn solve(f: Func, c: &[Func], x0: &[f64], scale: &[f64], settings: Settings) -> Local {
    let p = Differenced {
        f,
        c,
        scale: scale.to_vec(),
        h: settings.fd_step,
    };
    let (n, m) = (x0.len(), c.len());
    let mut x = x0.to_vec();
    let cv = |x: &[f64]| -> Vec<f64> { c.iter().map(|ci| ci(x)).collect() };
    let mut s: Vec<f64> = cv(&x).iter().map(|ci| (-ci).max(1e-2)).collect();
    let mut z = vec![1.0; m];
    let mut mu: f64 = 0.1;
    let mut nu: f64 = 1.0;
    let (kappa, tau) = (10.0, 0.995);
    let mut iterations = 0;

    let kkt_of = |x: &[f64], s: &[f64], z: &[f64], mu: f64| -> f64 {
        let g = p.grad(f, x);
        let rd = p.lagrangian_grad(x, z);
        let cx = cv(x);
        let dual = inf_norm(&rd) / (1.0 + inf_norm(&g));
        let primal = cx
            .iter()
            .zip(s)
            .fold(0.0f64, |a, (ci, si)| a.max((ci + si).abs()));
        let comp = s
            .iter()
            .zip(z)
            .fold(0.0f64, |a, (si, zi)| a.max((si * zi - mu).abs()));
        dual.max(primal).max(comp)
    };

    // μ updates do not count as iterations; bound them too.
    let mut rounds = 0;
    while iterations < settings.max_iter && rounds < 4 * settings.max_iter {
        rounds += 1;
        if kkt_of(&x, &s, &z, 0.0) <= settings.tol {
            break;
        }
        if kkt_of(&x, &s, &z, mu) <= kappa * mu {
            let next = (settings.tol / 10.0).max((0.2 * mu).min(mu.powf(1.5)));
            if next < mu {
                mu = next;
                continue;
            }
        }
        iterations += 1;
        let cx = cv(&x);
        let jac: Vec<Vec<f64>> = c.iter().map(|ci| p.grad(*ci, &x)).collect();
        let rd = p.lagrangian_grad(&x, &z);
        let h = p.hessian(&x, &z);
        // K = H + JᵀS⁻¹ZJ; rhs = −rd − JᵀS⁻¹(Z rp − rc).
        let sigma: Vec<f64> = z.iter().zip(&s).map(|(zi, si)| zi / si).collect();
        let rp: Vec<f64> = cx.iter().zip(&s).map(|(ci, si)| ci + si).collect();
        let rc: Vec<f64> = s.iter().zip(&z).map(|(si, zi)| si * zi - mu).collect();
        let k = Mat::from_fn(n, n, |a, b| {
            h[(a, b)]
                + (0..m)
                    .map(|i| jac[i][a] * sigma[i] * jac[i][b])
                    .sum::<f64>()
        });
        let rhs = Mat::from_fn(n, 1, |a, _| {
            -rd[a]
                - (0..m)
                    .map(|i| jac[i][a] * (z[i] * rp[i] - rc[i]) / s[i])
                    .sum::<f64>()
        });
        let Some(dx) = regularised_solve(&k, &rhs) else {
            break;
        };
        let ds: Vec<f64> = (0..m).map(|i| -rp[i] - dot(&jac[i], &dx)).collect();
        let dz: Vec<f64> = (0..m).map(|i| (-rc[i] - z[i] * ds[i]) / s[i]).collect();

        let alpha_s = max_step(&s, &ds, tau);
        let alpha_z = max_step(&z, &dz, tau);
        // The penalty dominates the multipliers so that φ decreases along Δ.
        nu = nu.max(1.1 * inf_norm(&z).max(inf_norm(&dz)));
        let merit = |x: &[f64], s: &[f64]| -> f64 {
            let cx = cv(x);
            f(x) - mu * s.iter().map(|v| v.ln()).sum::<f64>()
                + nu * cx
                    .iter()
                    .zip(s)
                    .map(|(ci, si)| (ci + si).abs())
                    .sum::<f64>()
        };
        let phi0 = merit(&x, &s);
        let mut alpha = alpha_s;
        let (mut xn, mut sn);
        loop {
            xn = x
                .iter()
                .zip(&dx)
                .map(|(a, b)| a + alpha * b)
                .collect::<Vec<_>>();
            sn = s
                .iter()
                .zip(&ds)
                .map(|(a, b)| a + alpha * b)
                .collect::<Vec<_>>();
            if merit(&xn, &sn)
                <= phi0 - 1e-4 * alpha * directional(&p, &x, &dx, &s, &ds, &rp, mu, nu)
                || alpha < 1e-12
            {
                break;
            }
            alpha *= 0.5;
        }
        x = xn;
        s = sn;
        for (zi, dzi) in z.iter_mut().zip(&dz) {
            *zi = (*zi + alpha_z * dzi).max(1e-14);
        }
    }
    let cx = cv(&x);
    let kkt = kkt_of(&x, &s, &z, 0.0);
    Local {
        value: f(&x),
        violation: cx.iter().fold(0.0f64, |a, ci| {
            if ci.is_nan() {
                f64::INFINITY
            } else {
                a.max(*ci)
            }
        }),
        converged: kkt <= settings.tol * 10.0,
        x,
        z,
        iterations,
        kkt,
    }
}

/// −(directional derivative of φ along (Δx, Δs)), a positive number when Δ
/// descends: ∇f·Δx − μ Σ Δsᵢ/sᵢ − ν ‖c + s‖₁ (the linearised constraint
/// residual vanishes along the Newton step).
#[allow(clippy::too_many_arguments)]
fn directional(
    p: &Differenced,
    x: &[f64],
    dx: &[f64],
    s: &[f64],
    ds: &[f64],
    rp: &[f64],
    mu: f64,
    nu: f64,
) -> f64 {
    let g = p.grad(p.f, x);
    let d = dot(&g, dx)
        - mu * s.iter().zip(ds).map(|(si, dsi)| dsi / si).sum::<f64>()
        - nu * rp.iter().map(|r| r.abs()).sum::<f64>();
    (-d).max(0.0)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The largest α ≤ 1 with v + α·dv ≥ (1 − τ)·v.
fn max_step(v: &[f64], dv: &[f64], tau: f64) -> f64 {
    v.iter()
        .zip(dv)
        .filter(|(_, d)| **d < 0.0)
        .map(|(vi, di)| -tau * vi / di)
        .fold(1.0, f64::min)
}

/// Solves K Δ = rhs by Cholesky, adding δI (δ = 1e-8·‖K‖, growing ×10)
/// until K is positive definite; `None` when K is not finite.
fn regularised_solve(k: &Mat<f64>, rhs: &Mat<f64>) -> Option<Vec<f64>> {
    let n = k.nrows();
    let finite = (0..n).all(|i| (0..n).all(|j| k[(i, j)].is_finite()) && rhs[(i, 0)].is_finite());
    if !finite {
        return None;
    }
    let norm = (0..n).map(|i| k[(i, i)].abs()).fold(1e-300f64, f64::max);
    let mut delta = 0.0;
    for _ in 0..40 {
        let shifted = Mat::from_fn(n, n, |i, j| k[(i, j)] + if i == j { delta } else { 0.0 });
        if let Ok(llt) = shifted.llt(Side::Lower) {
            let sol = llt.solve(rhs);
            if (0..n).all(|i| sol[(i, 0)].is_finite()) {
                return Some((0..n).map(|i| sol[(i, 0)]).collect());
            }
        }
        delta = if delta == 0.0 {
            1e-8 * norm
        } else {
            delta * 10.0
        };
    }
    None
}
