//! The Sobol' indices of a sweep's responses: Saltelli's scheme over the
//! sweep's factor box (the same sweep with design kind `saltelli`),
//! simulated on a backend; and the same indices of the fitted response
//! surfaces at the same points, which shows how far a surrogate fitted to a
//! small design (the seed's 17 runs) reproduces the simulator's sensitivities.

use thiserror::Error;

use super::{Indices, complete, indices};
use crate::optimize::surrogate::Surfaces;
use crate::results::Table;
use crate::robust::column::Column;
use crate::sweep::SweepPlan;
use crate::sweep::plan::{DesignError, PlanError};
use crate::sweep::spec::DesignSpec;

/// Results that are not the scheme's runs.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StudyError {
    #[error("not a Saltelli design")]
    NotSaltelli,
    #[error("{rows} rows for the scheme's {runs} runs")]
    Rows { rows: usize, runs: usize },
    #[error("row {} is not run {row} of the scheme", .row + 1)]
    Point { row: usize },
}

/// Bootstrap resamples behind every interval.
pub const RESAMPLES: usize = 1000;
/// The bootstrap's seed: results repeat exactly.
const BOOTSTRAP_SEED: u64 = 0x50b0_1e55;

/// The sweep of `base`'s factors over Saltelli's scheme with `samples` base
/// samples: `samples`·(d + 2) runs.
pub fn plan(base: &SweepPlan, samples: usize, seed: u32) -> Result<SweepPlan, PlanError> {
    let samples = i64::try_from(samples)
        .map_err(|_| PlanError::Design(DesignError::TooManyRuns(samples.to_string())))?;
    base.with_design(
        &format!("{}-saltelli", base.name),
        DesignSpec::Saltelli {
            samples,
            seed: u64::from(seed),
        },
    )
}

/// One factor's indices of one response: from the simulations (`None` when
/// fewer than two of the scheme's rows are complete) and from the fitted
/// surface (`None` without one).
#[derive(Clone, Debug)]
pub struct FactorIndices {
    pub simulated: Option<Indices>,
    pub surface: Option<Indices>,
}

/// One response's indices for every factor (the plan's order).
#[derive(Clone, Debug)]
pub struct ResponseIndices {
    pub response: Column,
    /// Rows j of the scheme whose d + 2 runs all gave a value.
    pub complete: usize,
    pub factors: Vec<FactorIndices>,
}

/// The indices of every response of `saltelli` (a plan from [`plan`]) from
/// its results `table` (rows in run order, columns in the plan's response
/// order) and of `surfaces` at the same points.
pub fn analyse(
    saltelli: &SweepPlan,
    table: &Table,
    surfaces: &Surfaces,
) -> Result<Vec<ResponseIndices>, StudyError> {
    let DesignSpec::Saltelli { samples, .. } = saltelli.design else {
        return Err(StudyError::NotSaltelli);
    };
    let (d, n) = (saltelli.factors.len(), samples as usize);
    if table.rows() != saltelli.points.len() {
        return Err(StudyError::Rows {
            rows: table.rows(),
            runs: saltelli.points.len(),
        });
    }
    if let Some(row) = (0..table.rows()).find(|&r| table.row(r) != saltelli.points[r].as_slice()) {
        return Err(StudyError::Point { row });
    }
    // A robust point's statistics are over its ok draws whatever its status.
    let every_point = saltelli.robust.is_some();
    Ok(saltelli
        .outputs()
        .into_iter()
        .zip(&table.columns)
        .map(|(r, column)| {
            let y: Vec<Option<f64>> = column
                .iter()
                .enumerate()
                .map(|(i, v)| v.filter(|_| every_point || table.ok(i)))
                .collect();
            let (kept, used) = complete(&y, d, n);
            let simulated = (used >= 2).then(|| indices(&kept, d, used, RESAMPLES, BOOTSTRAP_SEED));
            let surface = surfaces.get(r).map(|s| {
                let y: Vec<f64> = saltelli.points.iter().map(|x| s.predict(x)).collect();
                indices(&y, d, n, RESAMPLES, BOOTSTRAP_SEED)
            });
            ResponseIndices {
                response: r,
                complete: used,
                factors: (0..d)
                    .map(|k| FactorIndices {
                        simulated: simulated.as_ref().map(|v| v[k]),
                        surface: surface.as_ref().map(|v| v[k]),
                    })
                    .collect(),
            }
        })
        .collect())
}
