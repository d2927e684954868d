//! The estimate's uncertainty: covariance C = s²·(JᵀJ)⁻¹ of θ from the SVD
//! J = U Σ Vᵀ (C = s²·V Σ⁻² Vᵀ), standard errors, 95 % Wald intervals,
//! correlations; and identifiability from the singular values of the
//! Jacobian in the scaled coordinates u: every direction with
//! σᵢ/σ_max < [`NON_IDENTIFIABLE`] is named as the parameter combination it
//! is. Practical identifiability besides: a direction whose 95 % confidence
//! region, ±q·s/σᵢ along it in u, is wider than [`POORLY_DETERMINED`] of the
//! scaled box is poorly determined, and so is every pair of parameters whose
//! correlation reaches [`CORRELATED`] in size; an estimate at a bound gets
//! no two-sided Wald interval (the local curvature does not describe it;
//! its profile says what the data allow).
//!
//! With every sd given the weights are absolute: s² = 1, the interval uses
//! the normal quantile and χ² = ‖r‖² is tested against χ²(n − p). Otherwise
//! s² = ‖r‖²/(n − p) (as `curve_fit` without `absolute_sigma`) and the
//! interval uses Student's t with n − p degrees of freedom.

use faer::Mat;
use statrs::distribution::{ChiSquared, ContinuousCDF, StudentsT};

use super::file::{Parameter, Scale};

/// Directions with σᵢ/σ_max below this are not identifiable.
pub const NON_IDENTIFIABLE: f64 = 1e-4;

/// A direction whose 95 % confidence region (its full width in the scaled
/// coordinates u ∈ [0, 1]) is wider than this is poorly determined.
pub const POORLY_DETERMINED: f64 = 0.1;

/// Pairs of parameters correlated at least this much (in size) are named.
pub const CORRELATED: f64 = 0.99;

/// Where an estimate is at a bound, in the scaled coordinates.
pub const AT_BOUND: f64 = 1e-4;

/// Δχ² of a 95 % likelihood interval of one parameter (χ²₁ quantile).
pub const DELTA_CHI2_95: f64 = 3.841458820694124;

/// A direction in the scaled coordinates the data do not determine.
#[derive(Clone, Debug, PartialEq)]
pub struct Direction {
    /// σᵢ/σ_max.
    pub ratio: f64,
    /// The right singular vector, largest component +1.
    pub vector: Vec<f64>,
    /// What it means, e.g. "only clutch.mu_dynamic·clutch.radius is determined".
    pub meaning: String,
    /// The full width of its 95 % confidence region in u, 2·q·s/σᵢ (∞ for σᵢ = 0).
    pub width95: f64,
}

/// A pair of parameters the data do not tell apart.
#[derive(Clone, Debug, PartialEq)]
pub struct Correlated {
    pub a: usize,
    pub b: usize,
    pub r: f64,
}

/// The uncertainty of an estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct Uncertainty {
    /// ‖r‖².
    pub chi2: f64,
    /// n − p.
    pub dof: i64,
    /// Whether the weights are absolute (every sd given).
    pub absolute: bool,
    /// The residual variance scale s² (1 with absolute weights).
    pub s2: f64,
    /// P(χ²(dof) ≥ χ²), with absolute weights.
    pub p_value: Option<f64>,
    pub se: Vec<f64>,
    pub low95: Vec<f64>,
    pub high95: Vec<f64>,
    pub covariance: Mat<f64>,
    pub correlation: Vec<Vec<f64>>,
    /// Singular values of the scaled Jacobian, largest first (p of them; 0
    /// where there are fewer residuals than parameters).
    pub singular: Vec<f64>,
    pub unidentified: Vec<Direction>,
    /// Directions above the null ones whose 95 % region is wider than
    /// [`POORLY_DETERMINED`] of the box.
    pub poorly_determined: Vec<Direction>,
    /// Pairs with |correlation| ≥ [`CORRELATED`].
    pub correlated: Vec<Correlated>,
    /// The parameters estimated at a bound (no Wald interval).
    pub at_bound: Vec<usize>,
}

impl Uncertainty {
    /// Whether every direction and parameter is determined: nothing null,
    /// poorly determined, correlated or at a bound.
    pub fn all_determined(&self) -> bool {
        self.unidentified.is_empty()
            && self.poorly_determined.is_empty()
            && self.correlated.is_empty()
            && self.at_bound.is_empty()
    }
}

/// The SVD of an n × p matrix as (σ, V columns), p values; σ = 0 beyond n.
fn svd(a: &Mat<f64>) -> (Vec<f64>, Vec<Vec<f64>>) {
    let p = a.ncols();
    let s = a.svd().expect("the SVD of a finite matrix converges");
    let sv = s.S().column_vector();
    let v = s.V();
    let sigma = (0..p)
        .map(|i| if i < sv.nrows() { sv[i] } else { 0.0 })
        .collect();
    let vectors = (0..p)
        .map(|i| (0..p).map(|j| v[(j, i)]).collect())
        .collect();
    (sigma, vectors)
}

/// The uncertainty at θ̂ (scaled: `u`) from r and ∂r/∂u there; `offsets`
/// free levels fitted besides the parameters ([`super::file::Levels`]).
#[allow(clippy::too_many_arguments)]
pub fn analyse(
    parameters: &[Parameter],
    theta: &[f64],
    u: &[f64],
    r: &[f64],
    jac_u: &Mat<f64>,
    absolute: bool,
    offsets: usize,
) -> Uncertainty {
    let (n, p) = (jac_u.nrows(), jac_u.ncols());
    let chi2: f64 = r.iter().map(|x| x * x).sum();
    // Each free level (an offset fitted in closed form) takes a degree of freedom.
    let dof = n as i64 - p as i64 - offsets as i64;
    let s2 = if absolute {
        1.0
    } else if dof > 0 {
        chi2 / dof as f64
    } else {
        f64::NAN
    };
    let p_value = (absolute && dof > 0)
        .then(|| 1.0 - ChiSquared::new(dof as f64).expect("dof > 0").cdf(chi2));
    // ∂r/∂θ_j = ∂r/∂u_j / (dθ_j/du_j).
    let dtheta: Vec<f64> = parameters
        .iter()
        .zip(theta)
        .map(|(q, &t)| q.dtheta_du(t))
        .collect();
    let jac = Mat::<f64>::from_fn(n, p, |i, j| jac_u[(i, j)] / dtheta[j]);
    let (sigma, v) = svd(&jac);
    let cutoff = f64::EPSILON * (n.max(p) as f64) * sigma[0];
    // C = s²·(JᵀJ)⁺ = V·diag(s²/σᵢ²)·Vᵀ over the directions above the
    // cutoff; a parameter that moves along a null direction has C_jj = ∞.
    let vm = Mat::<f64>::from_fn(p, p, |a, i| v[i][a]);
    let weights = Mat::<f64>::from_fn(p, p, |i, k| {
        if i == k && sigma[i] > cutoff {
            s2 / (sigma[i] * sigma[i])
        } else {
            0.0
        }
    });
    let mut covariance = &vm * &weights * vm.transpose();
    for (i, vec) in v.iter().enumerate() {
        if sigma[i] <= cutoff {
            for (j, x) in vec.iter().enumerate() {
                if x * x > 1e-12 {
                    covariance[(j, j)] = f64::INFINITY;
                }
            }
        }
    }
    let se: Vec<f64> = (0..p).map(|j| covariance[(j, j)].sqrt()).collect();
    let correlation: Vec<Vec<f64>> = (0..p)
        .map(|a| {
            (0..p)
                .map(|b| {
                    if a == b {
                        1.0
                    } else {
                        covariance[(a, b)] / (se[a] * se[b])
                    }
                })
                .collect()
        })
        .collect();
    let q = if absolute {
        1.959963984540054
    } else if dof > 0 {
        StudentsT::new(0.0, 1.0, dof as f64)
            .expect("dof > 0")
            .inverse_cdf(0.975)
    } else {
        f64::NAN
    };
    let at_bound: Vec<usize> = (0..p)
        .filter(|&j| u[j] <= AT_BOUND || u[j] >= 1.0 - AT_BOUND)
        .collect();
    let wald = |j: usize, sign: f64| {
        if at_bound.contains(&j) {
            f64::NAN
        } else {
            theta[j] + sign * q * se[j]
        }
    };
    let low95 = (0..p).map(|j| wald(j, -1.0)).collect();
    let high95 = (0..p).map(|j| wald(j, 1.0)).collect();
    let (singular, vectors) = svd(jac_u);
    let (mut unidentified, mut poorly_determined) = (Vec::new(), Vec::new());
    for (&sv, v) in singular.iter().zip(&vectors) {
        let ratio = if singular[0] > 0.0 {
            sv / singular[0]
        } else {
            0.0
        };
        let width95 = if sv > 0.0 {
            2.0 * q * s2.sqrt() / sv
        } else {
            f64::INFINITY
        };
        if ratio < NON_IDENTIFIABLE {
            unidentified.push(direction(parameters, ratio, v, width95));
        } else if width95 > POORLY_DETERMINED {
            poorly_determined.push(direction(parameters, ratio, v, width95));
        }
    }
    let correlated = (0..p)
        .flat_map(|a| (a + 1..p).map(move |b| (a, b)))
        .filter_map(|(a, b)| {
            let r: f64 = correlation[a][b];
            (r.abs() >= CORRELATED).then_some(Correlated { a, b, r })
        })
        .collect();
    Uncertainty {
        chi2,
        dof,
        absolute,
        s2,
        p_value,
        se,
        low95,
        high95,
        covariance,
        correlation,
        singular,
        unidentified,
        poorly_determined,
        correlated,
        at_bound,
    }
}

/// Names a null (or, past [`NON_IDENTIFIABLE`], a poorly determined)
/// direction: the parameters moving along it, and for two log-scaled ones
/// the product (or ratio) the data determine.
fn direction(parameters: &[Parameter], ratio: f64, v: &[f64], width95: f64) -> Direction {
    let null = ratio < NON_IDENTIFIABLE;
    let big = v
        .iter()
        .copied()
        .fold(0.0f64, |m, x| if x.abs() > m.abs() { x } else { m });
    let vector: Vec<f64> = v.iter().map(|x| x / big).collect();
    // A poorly determined direction is named by its main movers only (a
    // tenth of a component would turn "k alone" into "k^0.01/μ").
    let least = if null { 0.1 } else { 0.3 };
    let terms: Vec<usize> = (0..v.len()).filter(|&j| vector[j].abs() >= least).collect();
    let coordinate = |j: usize| match parameters[j].scale {
        Scale::Log => format!("ln {}", parameters[j].key),
        Scale::Linear => format!("{}/range", parameters[j].key),
    };
    let moves: Vec<String> = terms
        .iter()
        .map(|&j| format!("{:+.2}·{}", vector[j], coordinate(j)))
        .collect();
    let meaning = match terms.as_slice() {
        [j] if null => format!("{} does not change the fit", parameters[*j].key),
        [j] => format!("{} alone is poorly determined", parameters[*j].key),
        [a, b] if parameters[*a].scale == Scale::Log && parameters[*b].scale == Scale::Log => {
            // v is in the scaled coordinates u = ln(θ/low)/ln(high/low):
            // along it ln θ_j moves by v_j·ln(high_j/low_j). The invariant
            // is w·ln θ with w ⊥ that move, w = (|Δ ln θ_b|, ∓|Δ ln θ_a|).
            let span = |j: usize| (parameters[j].high / parameters[j].low).ln();
            let (va, vb) = (vector[*a] * span(*a), vector[*b] * span(*b));
            let power = |x: f64| {
                if (x - 1.0).abs() < 0.05 {
                    String::new()
                } else {
                    format!("^{x:.2}")
                }
            };
            let (wa, wb) = (
                vb.abs() / va.abs().max(vb.abs()),
                va.abs() / va.abs().max(vb.abs()),
            );
            let (ka, kb) = (&parameters[*a].key, &parameters[*b].key);
            if va * vb < 0.0 {
                format!(
                    "only the product {ka}{}·{kb}{} is {}determined",
                    power(wa),
                    power(wb),
                    if null { "" } else { "well " }
                )
            } else {
                format!(
                    "only the ratio {ka}{}/{kb}{} is {}determined",
                    power(wa),
                    power(wb),
                    if null { "" } else { "well " }
                )
            }
        }
        _ if null => format!("the fit does not change along {}", moves.join(" ")),
        _ => format!("the fit changes little along {}", moves.join(" ")),
    };
    Direction {
        ratio,
        vector,
        meaning: format!("{meaning} (direction {})", moves.join(" ")),
        width95,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parameter(key: &str, scale: Scale) -> Parameter {
        Parameter {
            key: key.into(),
            low: 0.5,
            high: 2.0,
            start: 1.0,
            scale,
        }
    }

    /// y = a·x + b on x = 0..9 with unit weights: the OLS covariance
    /// s²(XᵀX)⁻¹ in closed form.
    #[test]
    fn covariance_is_the_least_squares_one() {
        let ps = [parameter("a", Scale::Linear), parameter("b", Scale::Linear)];
        let n = 10;
        let range = 1.5;
        let jac_u = Mat::<f64>::from_fn(n, 2, |i, j| if j == 0 { i as f64 * range } else { range });
        let r: Vec<f64> = (0..n)
            .map(|i| if i % 2 == 0 { 0.1 } else { -0.1 })
            .collect();
        let u = analyse(&ps, &[1.0, 1.0], &[0.5, 0.5], &r, &jac_u, false, 0);
        let s2 = 0.1 / 8.0;
        let sxx: f64 = (0..n).map(|i| (i as f64 - 4.5).powi(2)).sum();
        assert!((u.s2 - s2).abs() < 1e-15);
        assert!((u.se[0] - (s2 / sxx).sqrt()).abs() < 1e-12);
        let var_b = s2 * (1.0 / n as f64 + 4.5f64.powi(2) / sxx);
        assert!((u.se[1] - var_b.sqrt()).abs() < 1e-12);
        let t = 2.306004135204166; // t(0.975, 8)
        assert!((u.high95[0] - 1.0 - t * u.se[0]).abs() < 1e-9);
        assert!(u.unidentified.is_empty());
        assert!(u.correlation[0][1] < -0.8);
    }

    #[test]
    fn a_product_is_named() {
        let ps = [parameter("mu", Scale::Log), parameter("r", Scale::Log)];
        // r depends on ln mu + ln r only.
        let jac_u = Mat::<f64>::from_fn(5, 2, |i, _| 1.0 + i as f64);
        let u = analyse(&ps, &[1.0, 1.0], &[0.5, 0.5], &[0.1; 5], &jac_u, true, 0);
        assert_eq!(u.unidentified.len(), 1);
        let d = &u.unidentified[0];
        assert!((d.vector[0].abs() - 1.0).abs() < 1e-9 && (d.vector[0] + d.vector[1]).abs() < 1e-9);
        assert!(
            d.meaning.starts_with("only the product mu·r is determined"),
            "{}",
            d.meaning
        );
        assert!(u.se[0].is_infinite());
        assert!(u.p_value.is_some());
    }

    /// The exponents of a named product come from the move in ln θ, not in
    /// the scaled u: with unequal log ranges (μ over a factor 4, r over a
    /// factor 100) data that depend on μ·r² only name μ^0.50·r (the same
    /// product), where the u-space vector alone would give μ^0.15·r.
    #[test]
    fn a_products_exponents_hold_with_unequal_log_ranges() {
        let mut ps = [parameter("mu", Scale::Log), parameter("r", Scale::Log)];
        (ps[1].low, ps[1].high) = (0.1, 10.0);
        // ∂r/∂u_j = ∂r/∂ln θ_j · ln(high_j/low_j), ∂r/∂ln θ ∝ (1, 2).
        let (la, lb) = (4.0f64.ln(), 100.0f64.ln());
        let jac_u = Mat::<f64>::from_fn(5, 2, |i, j| (1.0 + i as f64) * [la, 2.0 * lb][j]);
        let u = analyse(&ps, &[1.0, 1.0], &[0.5, 0.5], &[0.1; 5], &jac_u, true, 0);
        assert_eq!(u.unidentified.len(), 1);
        let d = &u.unidentified[0];
        assert!(
            d.meaning
                .starts_with("only the product mu^0.50·r is determined"),
            "{}",
            d.meaning
        );
    }

    /// Practical identifiability: two columns of size 100–1000 that differ
    /// by ±1 are a correlated pair (r ≈ −1) and one poorly determined
    /// direction (σ₂/σ₁ ≈ 8e-4, above the null cut, but a 95 % region of
    /// 2·1.96/σ₂ ≈ 1.8 ≫ 0.1 of the box; the other's is ≈ 0.0014), with a
    /// parameter at its bound left
    /// without a Wald interval; orthogonal columns of size 100 leave every
    /// direction determined (widths 2·1.96/(100·√5) ≈ 0.018).
    #[test]
    fn practical_identifiability_names_wide_correlated_and_bounded() {
        let ps = [parameter("a", Scale::Log), parameter("b", Scale::Log)];
        let n = 10;
        let jac_u = Mat::<f64>::from_fn(n, 2, |i, j| {
            let x = 100.0 * (1.0 + i as f64);
            if j == 0 {
                x
            } else {
                x + if i % 2 == 0 { 1.0 } else { -1.0 }
            }
        });
        let u = analyse(&ps, &[0.5, 1.0], &[0.0, 0.5], &[0.1; 10], &jac_u, true, 0);
        assert!(u.unidentified.is_empty(), "{:?}", u.unidentified);
        assert_eq!(u.poorly_determined.len(), 1);
        let d = &u.poorly_determined[0];
        assert!(d.width95 > POORLY_DETERMINED && d.ratio >= NON_IDENTIFIABLE);
        assert!(
            d.meaning
                .starts_with("only the product a·b is well determined"),
            "{}",
            d.meaning
        );
        assert_eq!(u.correlated.len(), 1);
        assert!(u.correlated[0].r <= -CORRELATED, "{:?}", u.correlated);
        assert_eq!(u.at_bound, vec![0]);
        assert!(u.low95[0].is_nan() && u.high95[0].is_nan());
        assert!(u.low95[1].is_finite() && u.high95[1].is_finite());
        assert!(!u.all_determined());

        let jac_u = Mat::<f64>::from_fn(n, 2, |i, j| if i % 2 == j { 100.0 } else { 0.0 });
        let u = analyse(&ps, &[1.0, 1.0], &[0.5, 0.5], &[0.1; 10], &jac_u, true, 0);
        assert!(u.all_determined(), "{:?}", u.poorly_determined);
    }
}
