//! How a sweep's response surfaces are fitted (`[fit]`, `fit --model`): the
//! polynomial order or `auto`, and the backward-elimination level. The data
//! types live here, with the spec; `rsm` gives them their term sets.

/// The polynomial orders `fit --model` offers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Order {
    Mean,
    Linear,
    TwoFi,
    Quadratic,
    Cubic,
}

impl Order {
    pub const FITTED: [Order; 4] = [Order::Linear, Order::TwoFi, Order::Quadratic, Order::Cubic];

    pub fn name(self) -> &'static str {
        match self {
            Order::Mean => "mean",
            Order::Linear => "linear",
            Order::TwoFi => "2fi",
            Order::Quadratic => "quadratic",
            Order::Cubic => "cubic",
        }
    }
}

/// Which model to fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ModelChoice {
    Order(Order),
    /// The order the sequential sums of squares pick.
    Auto,
}

impl ModelChoice {
    /// `linear`, `2fi`, `quadratic`, `cubic` or `auto`, as written in `[fit]`.
    pub fn parse(name: &str) -> Option<ModelChoice> {
        Order::FITTED
            .into_iter()
            .find(|o| o.name() == name)
            .map(ModelChoice::Order)
            .or((name == "auto").then_some(ModelChoice::Auto))
    }

    pub fn name(self) -> &'static str {
        match self {
            ModelChoice::Order(o) => o.name(),
            ModelChoice::Auto => "auto",
        }
    }
}

/// How every response surface of the sweep is fitted (`[fit]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitSettings {
    pub model: ModelChoice,
    /// Backward elimination at this level.
    pub reduce: Option<f64>,
}
