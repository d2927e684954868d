//! What a robust sweep's comparison of its nominal and robust optima holds
//! (`pipeline::robust` computes it, `report::robust` writes it): each
//! strategy under FRESH·M fresh draws, its values with bootstrap standard
//! errors, and the paired saving.

use std::path::PathBuf;

use super::column::Column;
use super::summary::PointSummary;
use crate::metrics::Outcome;

/// Fresh draws per sweep draw.
pub const FRESH: usize = 4;
/// Bootstrap resamples of the fresh draws.
pub const RESAMPLES: usize = 400;
/// The bootstrap's generator seed.
pub const BOOTSTRAP_SEED: u64 = 0x5eed;

/// Which of an objective's two optima a strategy is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OptimumKind {
    /// Optimised on the nominal model's surfaces.
    Nominal,
    /// Optimised on the per-point statistics' surfaces.
    Robust,
}

impl OptimumKind {
    /// `nominal` or `robust`, as robust.csv and robust.md name it.
    pub fn name(self) -> &'static str {
        match self {
            OptimumKind::Nominal => "nominal",
            OptimumKind::Robust => "robust",
        }
    }
}

/// One strategy under the fresh draws.
#[derive(Clone, Debug)]
pub struct Checked {
    pub kind: OptimumKind,
    pub x: Vec<f64>,
    /// The point's summary over the fresh draws (None where a draw's
    /// parameter set is invalid there).
    pub point: Option<PointSummary>,
    /// The objective's value there and its bootstrap standard error.
    pub value: Option<(f64, f64)>,
    /// `ok_fraction`, then every other column the objective uses: (column,
    /// value, bootstrap SE).
    pub columns: Vec<(Column, Option<f64>, Option<f64>)>,
    /// Whether the point meets the objective's constraints.
    pub feasible: Option<bool>,
    /// The fresh draws' raw outcomes (for the pictures).
    pub draws: Vec<Outcome>,
}

/// One objective's comparison.
#[derive(Clone, Debug)]
pub struct Comparison {
    pub objective: String,
    pub nominal: Checked,
    pub robust: Checked,
    /// Nominal minus robust, with the paired bootstrap SE: the objective's
    /// value, then per column as in [`Checked::columns`].
    pub saving: Option<(f64, f64)>,
    pub savings: Vec<(Column, Option<(f64, f64)>)>,
}

/// The robust study: the fresh draws it was judged on and each objective's
/// comparison.
#[derive(Clone, Debug)]
pub struct Study {
    pub fresh: usize,
    pub seed: u32,
    pub comparisons: Vec<Comparison>,
    pub files: Vec<PathBuf>,
}
