//! Response surfaces: polynomial terms and coding, the faer least-squares fit,
//! the ANOVA, and model selection, behind one entry point, [`analyse`].

pub mod anova;
pub mod data;
pub mod fit;
pub mod select;
pub mod terms;

use anova::{Anova, PureError};
use data::Data;
use fit::{Fit, FitError};
use select::Sequential;
use terms::Term;

pub use crate::sweep::fit_choice::{ModelChoice, Order};

/// A fitted, analysed surface and how its model was chosen.
#[derive(Clone, Debug)]
pub struct Analysis {
    /// The order fitted before any reduction.
    pub order: Order,
    /// The sequential table, when `auto` chose the order.
    pub sequential: Option<Vec<Sequential>>,
    /// Terms dropped by backward elimination, in order of removal.
    pub removed: Vec<String>,
    pub fit: Fit,
    pub anova: Anova,
}

impl Analysis {
    /// "quadratic", or "quadratic reduced (backward, α = 0.1)".
    pub fn model_name(&self, reduce: Option<f64>) -> String {
        match reduce {
            Some(a) => format!("{} reduced (backward, alpha = {a})", self.order.name()),
            None => self.order.name().to_string(),
        }
    }

    /// The prediction at coded factor values `xc`.
    pub fn predict_coded(&self, xc: &[f64]) -> Prediction {
        let value = self.fit.predict_coded(xc);
        let h = self.fit.variance_factor(xc);
        let half = |extra: f64| {
            let (mse, t) = (self.anova.mse?, self.anova.t975?);
            let w = t * (mse * (extra + h)).sqrt();
            Some((value - w, value + w))
        };
        Prediction {
            value,
            mean95: half(0.0),
            new95: half(1.0),
        }
    }
}

/// The fitted mean at a point with its 95 % intervals: the confidence
/// interval of the mean, ŷ ± t(0.975, n − p)·σ̂·√(x₀ᵀ(XᵀX)⁻¹x₀), and the
/// prediction interval of one new run, ŷ ± t·σ̂·√(1 + x₀ᵀ(XᵀX)⁻¹x₀)
/// (Montgomery, Design and Analysis of Experiments, §10.6). Both are None
/// where the fit has no residual mean square (saturated, or exact).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    pub value: f64,
    pub mean95: Option<(f64, f64)>,
    pub new95: Option<(f64, f64)>,
}

/// Chooses, fits and analyses a surface; with `reduce`, eliminates terms
/// hierarchically at that level first.
pub fn analyse(
    data: &Data,
    choice: ModelChoice,
    reduce: Option<f64>,
) -> Result<Analysis, FitError> {
    let (order, sequential) = match choice {
        ModelChoice::Order(o) => (o, None),
        ModelChoice::Auto => {
            let table = select::sequential(data)?;
            (select::auto_order(&table), Some(table))
        }
    };
    let pure = PureError::of(data);
    let full: Vec<Term> = order.terms(data.factors.len());
    let (terms, removed) = match reduce {
        Some(alpha) => select::backward(data, full, alpha, pure)?,
        None => (full, Vec::new()),
    };
    let fit = Fit::new(data, &terms)?;
    let anova = Anova::new(&fit, data, pure);
    let removed = removed.iter().map(|t| t.name(&data.factors)).collect();
    Ok(Analysis {
        order,
        sequential,
        removed,
        fit,
        anova,
    })
}
