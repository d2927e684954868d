//! The analysis of variance Design-Expert prints for a fitted surface: model
//! and per-term (partial, Type III) sums of squares with F and p, residual,
//! lack of fit against pure error, and the fit statistics (std. dev., mean,
//! C.V. %, PRESS, R², adjusted and predicted R², adequate precision), plus the
//! coefficient table in coded and actual units. Every statistic that does not
//! exist for the data (no residual degrees of freedom, an exact fit, no
//! replicates) is `None` with the reason, never a NaN.

use rayon::slice::ParallelSliceMut;
use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};

use super::data::Data;
use super::fit::Fit;
use super::terms::actual_coefficients;

/// One row of the ANOVA table.
#[derive(Clone, Debug, PartialEq)]
pub struct Source {
    pub ss: f64,
    pub df: usize,
    pub ms: f64,
    pub f: Option<f64>,
    pub p: Option<f64>,
}

/// One coefficient with its tests (coded units; the actual-unit coefficient
/// beside it).
#[derive(Clone, Debug)]
pub struct TermStats {
    pub name: String,
    pub coef_coded: f64,
    pub coef_actual: f64,
    pub se: Option<f64>,
    pub t: Option<f64>,
    pub p: Option<f64>,
    pub ci95: Option<(f64, f64)>,
    pub vif: Option<f64>,
    /// Partial (Type III) sum of squares b²/[(XᵀX)⁻¹]ⱼⱼ and its F test; none
    /// for the intercept.
    pub anova: Option<Source>,
}

#[derive(Clone, Debug)]
pub struct LackOfFit {
    pub lack_of_fit: Source,
    pub pure_error: Source,
}

/// Replicated points: the rows that share their factor values exactly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PureError {
    /// Σ over groups Σ (yᵢ − ȳ_g)².
    pub ss: f64,
    /// Σ over groups (n_g − 1).
    pub df: usize,
    /// Rows in groups of two or more.
    pub rows: usize,
}

impl PureError {
    /// Groups the rows by sorting them on a 64-bit hash of their factor
    /// values, comparing the values themselves only where hashes tie, so equal
    /// rows end up adjacent at the cost of one parallel sort of integers.
    pub fn of(data: &Data) -> PureError {
        let key = |i: usize| data.row(i).iter().map(|v| v.to_bits());
        let mut order: Vec<(u64, usize)> = (0..data.rows())
            .map(|i| (row_hash(data.row(i)), i))
            .collect();
        order.par_sort_unstable_by(|a, b| {
            a.0.cmp(&b.0)
                .then_with(|| key(a.1).cmp(key(b.1)))
                .then(a.1.cmp(&b.1))
        });
        let (mut ss, mut df, mut rows) = (0.0, 0, 0);
        for group in order
            .chunk_by(|a, b| a.0 == b.0 && key(a.1).eq(key(b.1)))
            .filter(|g| g.len() > 1)
        {
            let mean = group.iter().map(|&(_, i)| data.y[i]).sum::<f64>() / group.len() as f64;
            ss += group
                .iter()
                .map(|&(_, i)| (data.y[i] - mean).powi(2))
                .sum::<f64>();
            df += group.len() - 1;
            rows += group.len();
        }
        PureError { ss, df, rows }
    }
}

/// A 64-bit mix of a row's bits (splitmix64's finaliser per value).
fn row_hash(row: &[f64]) -> u64 {
    row.iter().fold(0x9e37_79b9_7f4a_7c15u64, |h, v| {
        let mut z = (h ^ v.to_bits()).wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    })
}

#[derive(Clone, Debug)]
pub struct Anova {
    pub factors: Vec<String>,
    pub terms: Vec<TermStats>,
    pub model: Source,
    pub residual: Source,
    /// The lack-of-fit test, or why it is not available.
    pub lack_of_fit: Result<LackOfFit, &'static str>,
    pub cor_total: Source,
    pub rows: usize,
    /// The residuals are rounding only (the polynomial reproduces the data):
    /// F, t and p do not exist.
    pub exact: bool,
    /// The residual mean square σ̂² (None without residual degrees of
    /// freedom, or for an exact fit).
    pub mse: Option<f64>,
    /// t(0.975, n − p), the two-sided 95 % quantile (None without residual
    /// degrees of freedom).
    pub t975: Option<f64>,
    pub std_dev: Option<f64>,
    pub mean: f64,
    pub cv_percent: Option<f64>,
    pub press: Option<f64>,
    pub r2: f64,
    pub adj_r2: Option<f64>,
    pub pred_r2: Option<f64>,
    pub adeq_precision: Option<f64>,
}

/// Upper tail of F(df1, df2) at `f`.
pub fn f_sf(f: f64, df1: usize, df2: usize) -> f64 {
    FisherSnedecor::new(df1 as f64, df2 as f64)
        .expect("positive degrees of freedom")
        .sf(f)
}

impl Anova {
    pub fn new(fit: &Fit, data: &Data, pure: PureError) -> Anova {
        let n = fit.rows;
        let p = fit.terms.len();
        let df_resid = n - p;
        let exact = fit.is_exact();
        // The residual mean square is the denominator of every test; without
        // residual degrees of freedom or with an exact fit there is none.
        let mse = (df_resid > 0 && !exact).then(|| fit.sse / df_resid as f64);
        let test = |ss: f64, df: usize| -> Source {
            let ms = ss / df as f64;
            let f = mse.map(|mse| ms / mse);
            Source {
                ss,
                df,
                ms,
                f,
                p: f.map(|f| f_sf(f, df, df_resid)),
            }
        };

        let ss_model = (fit.sst - fit.sse).max(0.0);
        let model = test(ss_model, p - 1);
        let residual = Source {
            ss: fit.sse,
            df: df_resid,
            ms: if df_resid > 0 {
                fit.sse / df_resid as f64
            } else {
                0.0
            },
            f: None,
            p: None,
        };
        let cor_total = Source {
            ss: fit.sst,
            df: n - 1,
            ms: fit.sst / (n - 1).max(1) as f64,
            f: None,
            p: None,
        };

        let actual = actual_coefficients(&fit.terms, &fit.coef, &data.coding);
        let t_dist =
            (df_resid > 0).then(|| StudentsT::new(0.0, 1.0, df_resid as f64).expect("df > 0"));
        let t975 = t_dist.as_ref().map(|t| t.inverse_cdf(0.975));
        let terms = (0..p)
            .map(|j| {
                let b = fit.coef[j];
                let se = mse.map(|mse| (mse * fit.xtx_inv_diag[j]).sqrt());
                let t = se.map(|se| b / se);
                TermStats {
                    name: fit.terms[j].name(&data.factors),
                    coef_coded: b,
                    coef_actual: actual[j],
                    se,
                    t,
                    p: t.zip(t_dist.as_ref()).map(|(t, d)| 2.0 * d.sf(t.abs())),
                    ci95: se.zip(t975).map(|(se, q)| (b - q * se, b + q * se)),
                    vif: fit.vif[j],
                    anova: (!fit.terms[j].is_intercept())
                        .then(|| test(b * b / fit.xtx_inv_diag[j], 1)),
                }
            })
            .collect();

        let lack_of_fit = lack_of_fit(fit, pure, df_resid, exact);
        let std_dev = mse.map(f64::sqrt);
        let r2 = 1.0 - fit.sse / fit.sst;
        Anova {
            factors: data.factors.clone(),
            terms,
            model,
            residual,
            lack_of_fit,
            cor_total,
            rows: n,
            exact,
            mse,
            t975,
            std_dev,
            mean: fit.mean,
            cv_percent: std_dev
                .filter(|_| fit.mean != 0.0)
                .map(|s| 100.0 * s / fit.mean.abs()),
            press: fit.press,
            r2,
            adj_r2: (df_resid > 0)
                .then(|| 1.0 - (fit.sse / df_resid as f64) / (fit.sst / (n - 1) as f64)),
            pred_r2: fit.press.map(|press| 1.0 - press / fit.sst),
            // Adequate precision: the range of the predictions over their
            // average standard error, √(p·σ²/n) (the mean of the prediction
            // variances xᵢᵀ(XᵀX)⁻¹xᵢ·σ² over the design points is p·σ²/n).
            adeq_precision: mse.filter(|&m| m > 0.0).map(|mse| {
                (fit.fitted_range.1 - fit.fitted_range.0) / (p as f64 * mse / n as f64).sqrt()
            }),
        }
    }
}

/// Lack of fit = residual − pure error, tested against pure error.
fn lack_of_fit(
    fit: &Fit,
    pure: PureError,
    df_resid: usize,
    exact: bool,
) -> Result<LackOfFit, &'static str> {
    if pure.df == 0 {
        return Err("no replicated points");
    }
    if exact {
        return Err("the fit is exact");
    }
    // Replicates of a deterministic simulator agree to rounding: their mean
    // square is then a few ulp of the response, not an error estimate.
    if pure.ss <= pure.rows as f64 * (64.0 * f64::EPSILON * fit.y_scale).powi(2) {
        return Err("pure error is zero (the replicates agree exactly)");
    }
    let df_lof = df_resid
        .checked_sub(pure.df)
        .filter(|&d| d > 0)
        .ok_or("no degrees of freedom for lack of fit")?;
    let ss_lof = (fit.sse - pure.ss).max(0.0);
    let ms_pe = pure.ss / pure.df as f64;
    let ms_lof = ss_lof / df_lof as f64;
    let f = ms_lof / ms_pe;
    Ok(LackOfFit {
        lack_of_fit: Source {
            ss: ss_lof,
            df: df_lof,
            ms: ms_lof,
            f: Some(f),
            p: Some(f_sf(f, df_lof, pure.df)),
        },
        pure_error: Source {
            ss: pure.ss,
            df: pure.df,
            ms: ms_pe,
            f: None,
            p: None,
        },
    })
}
