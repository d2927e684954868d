//! Least squares by Householder QR (faer), never the normal equations. The
//! rows are factored in chunks and the chunks' R factors are merged in a fixed
//! binary tree (TSQR), so memory stays linear in the rows, both cores work,
//! and the result is the same bits for any thread count.
//!
//! With X the n×p model matrix in coded units and y the response,
//!   QR([X | y]) = [[R, z], [0, ρ]],  b = R⁻¹z,  (XᵀX)⁻¹ = R⁻¹R⁻ᵀ,
//! and the leverages are hᵢᵢ = ‖xᵢᵀR⁻¹‖², so PRESS = Σ (eᵢ/(1 − hᵢᵢ))² needs no
//! refit.

// Index loops over coefficients follow the algebra.
#![allow(clippy::needless_range_loop)]

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::qr::no_pivoting::factor as qr;
use faer::{Accum, Mat, MatRef, Par};
use rayon::prelude::*;
use thiserror::Error;

use super::data::Data;
use super::terms::Term;

/// Rows per chunk: big enough for faer's blocked kernels, small enough that a
/// chunk's model matrix (≤ 21 columns) stays in L2.
const CHUNK: usize = 2048;

/// A column whose part orthogonal to the earlier columns is below √ε of its
/// norm cannot be estimated: its coefficient would carry an error of at
/// least ε/√ε = √ε relative, half the digits gone. Exact aliasing (a cubic
/// term on a three-level design) sits at ε.
const ALIAS_TOLERANCE: f64 = 1.490_116_119_384_765_6e-8;

#[derive(Debug, Error, PartialEq)]
pub enum FitError {
    #[error("{rows} usable rows cannot fit the {terms} terms of the model")]
    TooFewRows { rows: usize, terms: usize },
    #[error(
        "the design cannot separate {} from the terms before {}: they are aliased (choose a lower order or add runs)",
        aliased.join(", "),
        if aliased.len() == 1 { "it" } else { "them" }
    )]
    Aliased { aliased: Vec<String> },
    #[error("the response is constant ({value}) over the rows used: there is nothing to fit")]
    ConstantResponse { value: f64 },
}

/// A fitted polynomial with what the ANOVA needs.
#[derive(Clone, Debug)]
pub struct Fit {
    pub terms: Vec<Term>,
    /// Coefficients in coded units.
    pub coef: Vec<f64>,
    /// [(XᵀX)⁻¹]ⱼⱼ, as the squared row norms of R⁻¹ (the ANOVA's standard
    /// errors and F tests use this form, not `xtx_inv`'s diagonal, whose sums
    /// round differently).
    pub xtx_inv_diag: Vec<f64>,
    /// (XᵀX)⁻¹ = R⁻¹R⁻ᵀ, p×p row-major: the coefficients' covariance over
    /// σ², for the variance x₀ᵀ(XᵀX)⁻¹x₀·σ² of the fitted mean at x₀.
    pub xtx_inv: Vec<f64>,
    /// Variance inflation factors (the intercept has none).
    pub vif: Vec<Option<f64>>,
    pub rows: usize,
    pub mean: f64,
    /// Σ (yᵢ − ȳ)².
    pub sst: f64,
    /// Σ eᵢ² of the residuals.
    pub sse: f64,
    /// Σ (eᵢ/(1 − hᵢᵢ))²; `None` when some row has leverage 1 (its
    /// leave-one-out fit does not exist).
    pub press: Option<f64>,
    /// The smallest and largest fitted value.
    pub fitted_range: (f64, f64),
    /// The largest |yᵢ|, the scale that decides when a residual is rounding.
    pub y_scale: f64,
}

impl Fit {
    /// Fits `terms` (a hierarchical set, intercept first) to the data.
    pub fn new(data: &Data, terms: &[Term]) -> Result<Fit, FitError> {
        let (n, p) = (data.rows(), terms.len());
        if n < p || n == 0 {
            return Err(FitError::TooFewRows { rows: n, terms: p });
        }
        let mean = data.y.iter().sum::<f64>() / n as f64;
        let sst: f64 = data.y.iter().map(|y| (y - mean).powi(2)).sum();
        let y_scale = data.y.iter().fold(0.0f64, |m, y| m.max(y.abs()));
        if sst <= (n as f64) * (f64::EPSILON * y_scale).powi(2) {
            return Err(FitError::ConstantResponse { value: data.y[0] });
        }
        let coded = coded_rows(data);
        let d = data.factors.len();
        let chunks: Vec<(usize, usize)> = (0..n)
            .step_by(CHUNK)
            .map(|s| (s, (s + CHUNK).min(n)))
            .collect();

        // Pass 1: R of [X | y] by TSQR, and the column norms ‖xⱼ‖.
        let leaves: Vec<(Mat<f64>, Vec<f64>)> = chunks
            .par_iter()
            .map(|&(s, e)| {
                let a = model_matrix(&coded[s * d..e * d], &data.y[s..e], terms);
                let norms2 = (0..p).map(|j| a.col(j).squared_norm_l2()).collect();
                (r_factor(a), norms2)
            })
            .collect();
        let (r, norms2) = tree_reduce(leaves, |(ra, na), (rb, nb)| {
            (
                r_factor(stack(ra.as_ref(), rb.as_ref())),
                na.iter().zip(&nb).map(|(a, b)| a + b).collect(),
            )
        });

        let aliased: Vec<String> = (0..p)
            .filter(|&j| r[(j, j)].abs() <= ALIAS_TOLERANCE * norms2[j].sqrt())
            .map(|j| terms[j].name(&data.factors))
            .collect();
        if !aliased.is_empty() {
            return Err(FitError::Aliased { aliased });
        }

        // b = R⁻¹z; (XᵀX)⁻¹ = R⁻¹R⁻ᵀ so its diagonal is the row norms of R⁻¹.
        let r_p = r.as_ref().get(..p, ..p);
        let mut rinv = Mat::<f64>::zeros(p, p);
        faer::linalg::triangular_inverse::invert_upper_triangular(rinv.as_mut(), r_p, Par::Seq);
        let coef: Vec<f64> = (0..p)
            .map(|i| (i..p).map(|k| rinv[(i, k)] * r[(k, p)]).sum())
            .collect();
        let xtx_inv_diag: Vec<f64> = (0..p).map(|i| rinv.row(i).squared_norm_l2()).collect();
        // R⁻¹ is upper triangular: [R⁻¹R⁻ᵀ]ᵢⱼ = Σ_{k ≥ max(i, j)} R⁻¹ᵢₖR⁻¹ⱼₖ.
        let xtx_inv: Vec<f64> = (0..p * p)
            .map(|ij| {
                let (i, j) = (ij / p, ij % p);
                (i.max(j)..p).map(|k| rinv[(i, k)] * rinv[(j, k)]).sum()
            })
            .collect();

        // Pass 2: residuals, leverages, fitted range, column moments for VIF.
        let parts: Vec<Pass2> = chunks
            .par_iter()
            .map(|&(s, e)| {
                pass2(
                    &coded[s * d..e * d],
                    &data.y[s..e],
                    terms,
                    &coef,
                    rinv.as_ref(),
                )
            })
            .collect();
        let mut total = Pass2::empty(p);
        for part in parts {
            total.absorb(part);
        }
        let vif = (0..p)
            .map(|j| {
                let centred = total.col_sum2[j] - total.col_sum[j].powi(2) / n as f64;
                (!terms[j].is_intercept()).then(|| xtx_inv_diag[j] * centred)
            })
            .collect();
        Ok(Fit {
            terms: terms.to_vec(),
            coef,
            xtx_inv_diag,
            xtx_inv,
            vif,
            rows: n,
            mean,
            sst,
            sse: total.sse,
            press: (!total.saturated).then_some(total.press),
            fitted_range: (total.fitted_min, total.fitted_max),
            y_scale,
        })
    }

    /// The fitted value at coded factor values.
    pub fn predict_coded(&self, xc: &[f64]) -> f64 {
        self.terms
            .iter()
            .zip(&self.coef)
            .map(|(t, b)| b * t.eval(xc))
            .sum()
    }

    /// The model row x₀ at coded factor values: every term's monomial.
    pub fn row(&self, xc: &[f64]) -> Vec<f64> {
        self.terms.iter().map(|t| t.eval(xc)).collect()
    }

    /// x₀ᵀ(XᵀX)⁻¹x₀ at coded factor values: the fitted mean's variance over
    /// σ² (its leverage, at a design point).
    pub fn variance_factor(&self, xc: &[f64]) -> f64 {
        let x = self.row(xc);
        let p = x.len();
        (0..p)
            .map(|i| x[i] * (0..p).map(|j| self.xtx_inv[i * p + j] * x[j]).sum::<f64>())
            .sum()
    }

    /// Whether the residuals are rounding only: the polynomial is exact.
    pub fn is_exact(&self) -> bool {
        self.sse <= self.rows as f64 * (64.0 * f64::EPSILON * self.y_scale).powi(2)
    }
}

/// The rows in coded units, row-major.
fn coded_rows(data: &Data) -> Vec<f64> {
    let d = data.factors.len();
    data.x
        .iter()
        .enumerate()
        .map(|(k, &v)| data.coding[k % d].code(v))
        .collect()
}

/// [X | y] of a chunk: one column per term, then the response. Each column
/// is a product of factor powers, built column by column from a table of
/// xᵢᵏ so the loops vectorise.
fn model_matrix(coded: &[f64], y: &[f64], terms: &[Term]) -> Mat<f64> {
    let (n, d) = (y.len(), terms[0].powers.len());
    let max_pow = terms
        .iter()
        .flat_map(|t| t.powers.iter().copied())
        .max()
        .unwrap_or(0) as usize;
    // powers[f][k - 1][i] = x_{i,f}^k for k ≥ 1.
    let mut powers: Vec<Vec<Vec<f64>>> = Vec::with_capacity(d);
    for f in 0..d {
        let base: Vec<f64> = (0..n).map(|i| coded[i * d + f]).collect();
        let mut table = vec![base.clone()];
        for k in 1..max_pow {
            let next = table[k - 1].iter().zip(&base).map(|(a, b)| a * b).collect();
            table.push(next);
        }
        powers.push(table);
    }
    let mut a = Mat::<f64>::zeros(n, terms.len() + 1);
    for (j, t) in terms.iter().enumerate() {
        let col = a.col_as_slice_mut(j);
        col.fill(1.0);
        for (f, &p) in t.powers.iter().enumerate().filter(|(_, p)| **p > 0) {
            col.iter_mut()
                .zip(&powers[f][p as usize - 1])
                .for_each(|(c, v)| *c *= v);
        }
    }
    a.col_as_slice_mut(terms.len()).copy_from_slice(y);
    a
}

/// The square upper-triangular R of a Householder QR (rows beyond the rank of
/// a short chunk are zero).
fn r_factor(mut a: Mat<f64>) -> Mat<f64> {
    let (m, n) = a.shape();
    let size = m.min(n);
    let block = qr::recommended_block_size::<f64>(m, n);
    let mut coeff = Mat::<f64>::zeros(block, size);
    let mut mem = MemBuffer::new(qr::qr_in_place_scratch::<f64>(
        m,
        n,
        block,
        Par::Seq,
        Default::default(),
    ));
    qr::qr_in_place(
        a.as_mut(),
        coeff.as_mut(),
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    );
    Mat::from_fn(n, n, |i, j| if i <= j && i < m { a[(i, j)] } else { 0.0 })
}

fn stack(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let m = a.nrows();
    Mat::from_fn(m + b.nrows(), a.ncols(), |i, j| {
        if i < m { a[(i, j)] } else { b[(i - m, j)] }
    })
}

/// Reduces pairwise, level by level: the tree depends only on the count.
fn tree_reduce<T: Send>(mut items: Vec<T>, merge: impl Fn(T, T) -> T + Sync) -> T {
    while items.len() > 1 {
        let mut pairs = Vec::with_capacity(items.len().div_ceil(2));
        let mut it = items.into_iter();
        while let Some(a) = it.next() {
            pairs.push((a, it.next()));
        }
        items = pairs
            .into_par_iter()
            .map(|(a, b)| match b {
                Some(b) => merge(a, b),
                None => a,
            })
            .collect();
    }
    items.pop().expect("at least one chunk")
}

struct Pass2 {
    sse: f64,
    press: f64,
    saturated: bool,
    fitted_min: f64,
    fitted_max: f64,
    col_sum: Vec<f64>,
    col_sum2: Vec<f64>,
}

impl Pass2 {
    fn empty(p: usize) -> Pass2 {
        Pass2 {
            sse: 0.0,
            press: 0.0,
            saturated: false,
            fitted_min: f64::INFINITY,
            fitted_max: f64::NEG_INFINITY,
            col_sum: vec![0.0; p],
            col_sum2: vec![0.0; p],
        }
    }

    fn absorb(&mut self, o: Pass2) {
        self.sse += o.sse;
        self.press += o.press;
        self.saturated |= o.saturated;
        self.fitted_min = self.fitted_min.min(o.fitted_min);
        self.fitted_max = self.fitted_max.max(o.fitted_max);
        for j in 0..self.col_sum.len() {
            self.col_sum[j] += o.col_sum[j];
            self.col_sum2[j] += o.col_sum2[j];
        }
    }
}

fn pass2(coded: &[f64], y: &[f64], terms: &[Term], coef: &[f64], rinv: MatRef<'_, f64>) -> Pass2 {
    let (n, p) = (y.len(), terms.len());
    let a = model_matrix(coded, y, terms);
    let x = a.as_ref().get(.., ..p);
    let mut w = Mat::<f64>::zeros(n, p);
    faer::linalg::matmul::matmul(w.as_mut(), Accum::Replace, x, rinv, 1.0, Par::Seq);
    let mut out = Pass2::empty(p);
    let (mut fitted, mut h) = (vec![0.0; n], vec![0.0; n]);
    for j in 0..p {
        let (xj, wj) = (a.col_as_slice(j), w.col_as_slice(j));
        for i in 0..n {
            fitted[i] += xj[i] * coef[j];
            // hᵢᵢ = ‖xᵢᵀR⁻¹‖².
            h[i] += wj[i] * wj[i];
        }
        out.col_sum[j] = xj.iter().sum();
        out.col_sum2[j] = xj.iter().map(|v| v * v).sum();
    }
    for i in 0..n {
        let e = y[i] - fitted[i];
        out.sse += e * e;
        // A row with hᵢᵢ = 1 is fitted exactly by every fit that contains it:
        // its leave-one-out prediction does not exist (1 − hᵢᵢ below 1e-10
        // would amplify rounding in eᵢ by 10¹⁰).
        if h[i] >= 1.0 - 1e-10 {
            out.saturated = true;
        } else {
            out.press += (e / (1.0 - h[i])).powi(2);
        }
        out.fitted_min = out.fitted_min.min(fitted[i]);
        out.fitted_max = out.fitted_max.max(fitted[i]);
    }
    out
}
