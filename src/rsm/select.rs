//! Model selection: the sequential (Type I) model sums of squares that pick an
//! order (`--model auto`), and hierarchical backward elimination
//! (`--reduce ALPHA`).

use super::anova::{Anova, PureError, Source, f_sf};
use super::data::Data;
use super::fit::{Fit, FitError};
use super::terms::Term;
use crate::sweep::Order;

/// The significance level `auto` uses for the sequential F tests.
pub const AUTO_ALPHA: f64 = 0.05;

/// "Linear vs Mean", "2FI vs Linear", …: what adding an order's terms explains.
#[derive(Clone, Debug)]
pub struct Sequential {
    pub order: Order,
    /// The added sum of squares and its F test against the larger model's
    /// residual; `None` when the larger model is aliased on the design.
    pub test: Option<Source>,
    /// The larger model reproduces the data to rounding.
    pub exact: bool,
}

impl Sequential {
    pub fn label(&self) -> String {
        let prev = match self.order {
            Order::Linear => "Mean",
            Order::TwoFi => "Linear",
            Order::Quadratic => "2FI",
            _ => "Quadratic",
        };
        let name = match self.order {
            Order::TwoFi => "2FI".to_string(),
            o => capitalise(o.name()),
        };
        format!("{name} vs {prev}")
    }
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}

/// The sequential table over linear, 2FI, quadratic and cubic. Each row's F
/// is (ΔSS/Δdf)/MSE of the larger model; an aliased order ends the table.
pub fn sequential(data: &Data) -> Result<Vec<Sequential>, FitError> {
    let d = data.factors.len();
    let mut rows = Vec::new();
    let mut prev: Option<(f64, usize)> = None;
    for order in Order::FITTED {
        let terms = order.terms(d);
        if prev.is_some_and(|(_, p)| p == terms.len()) {
            // Adds no term (2FI of one factor is the linear model): no test.
            continue;
        }
        let fit = match Fit::new(data, &terms) {
            Ok(f) => f,
            Err(FitError::Aliased { .. } | FitError::TooFewRows { .. }) => {
                rows.push(Sequential {
                    order,
                    test: None,
                    exact: false,
                });
                break;
            }
            Err(e) => return Err(e),
        };
        let (sse_prev, p_prev) = prev.unwrap_or((fit.sst, 1));
        let df = terms.len() - p_prev;
        let ss = (sse_prev - fit.sse).max(0.0);
        let df_resid = fit.rows - terms.len();
        let mse = (df_resid > 0 && !fit.is_exact()).then(|| fit.sse / df_resid as f64);
        let ms = ss / df as f64;
        let f = mse.map(|m| ms / m);
        let p = f.map(|f| f_sf(f, df, df_resid));
        rows.push(Sequential {
            order,
            test: Some(Source { ss, df, ms, f, p }),
            exact: fit.is_exact(),
        });
        prev = Some((fit.sse, terms.len()));
    }
    Ok(rows)
}

/// The highest order whose added terms are significant at 0.05 and not
/// aliased. An exact fit of an order counts as significant (nothing is left to
/// explain); when no order is significant, the linear model.
pub fn auto_order(table: &[Sequential]) -> Order {
    table
        .iter()
        .filter(|row| {
            row.test
                .as_ref()
                .is_some_and(|t| t.p.map_or(row.exact, |p| p < AUTO_ALPHA))
        })
        .map(|row| row.order)
        .max()
        .unwrap_or(Order::Linear)
}

/// Hierarchical backward elimination: repeatedly drops the term with the
/// largest p-value above `alpha` among those no other term contains (a main
/// effect stays while an interaction or power of it stays). Returns the kept
/// terms and the dropped ones, in order of removal.
pub fn backward(
    data: &Data,
    mut terms: Vec<Term>,
    alpha: f64,
    pure: PureError,
) -> Result<(Vec<Term>, Vec<Term>), FitError> {
    let mut removed = Vec::new();
    loop {
        debug_assert!(super::terms::is_hierarchical(&terms));
        let fit = Fit::new(data, &terms)?;
        let anova = Anova::new(&fit, data, pure);
        let worst = (0..terms.len())
            .filter(|&j| {
                !terms[j].is_intercept() && !terms.iter().any(|u| terms[j].contained_in(u))
            })
            .filter_map(|j| anova.terms[j].p.filter(|&p| p > alpha).map(|p| (p, j)))
            .max_by(|a, b| a.0.total_cmp(&b.0));
        match worst {
            Some((_, j)) => removed.push(terms.remove(j)),
            None => return Ok((terms, removed)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::Coding;

    /// One factor: 2FI adds no term to the linear model, so the table skips
    /// it rather than testing zero degrees of freedom.
    #[test]
    fn an_order_that_adds_no_term_is_skipped() {
        let x: Vec<f64> = (0..8).map(|i| i as f64).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|v| 1.0 + v + 0.3 * v * v + (v * 7.0).sin())
            .collect();
        let data = Data::new(
            vec!["a".into()],
            vec![Coding {
                low: 0.0,
                high: 7.0,
            }],
            x,
            y,
        );
        let table = sequential(&data).unwrap();
        assert!(table.iter().all(|r| r.order != Order::TwoFi), "{table:?}");
        assert!(table.iter().any(|r| r.order == Order::Quadratic));
    }
}
