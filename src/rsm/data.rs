//! The data a response surface is fitted to: factor columns and one response
//! column read from a results CSV (DESIGN.md's layout), the rows left out and
//! why, and the coding of each factor (from `FILE.csv.meta.json` when it is
//! there, else from the data's range).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::results::{Table, TableError};
use crate::sweep::Coding;

/// Rows in memory, row-major: `x[i·d + j]` is factor j of row i.
#[derive(Clone, Debug)]
pub struct Data {
    pub factors: Vec<String>,
    pub coding: Vec<Coding>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Rows whose status was not `ok` (kept with `include_failed`).
    pub failed: usize,
    /// Rows without a value of the response (the event did not occur).
    pub missing: usize,
    /// Where the coding came from: "meta" or "data".
    pub coding_source: &'static str,
}

#[derive(Debug, Error)]
pub enum DataError {
    #[error(transparent)]
    Table(#[from] TableError),
    #[error(
        "{file}: factor `{factor}` takes the single value {value} in the rows used: it cannot be coded or fitted"
    )]
    ConstantFactor {
        file: PathBuf,
        factor: String,
        value: f64,
    },
    #[error("{file}: `{name}`: {message}")]
    Meta {
        file: PathBuf,
        name: String,
        message: String,
    },
}

impl Data {
    /// Data already in memory, coded by `coding`.
    pub fn new(factors: Vec<String>, coding: Vec<Coding>, x: Vec<f64>, y: Vec<f64>) -> Data {
        assert_eq!(x.len(), y.len() * factors.len());
        Data {
            factors,
            coding,
            x,
            y,
            failed: 0,
            missing: 0,
            coding_source: "given",
        }
    }

    pub fn rows(&self) -> usize {
        self.y.len()
    }

    pub fn row(&self, i: usize) -> &[f64] {
        let d = self.factors.len();
        &self.x[i * d..(i + 1) * d]
    }

    /// Reads `factors` and `response` from a results CSV. Rows whose status is
    /// not `ok` are left out unless `include_failed`; rows with an empty
    /// response cell are always left out. Both counts are kept.
    pub fn from_csv(
        path: &Path,
        factors: &[String],
        response: &str,
        include_failed: bool,
    ) -> Result<Data, DataError> {
        let table = Table::read(path, factors, &[response.to_string()])?;
        let d = factors.len();
        let (mut x, mut y, mut failed, mut missing) = (Vec::new(), Vec::new(), 0, 0);
        for (i, cell) in table.columns[0].iter().enumerate() {
            if !table.ok(i) {
                failed += 1;
                if !include_failed {
                    continue;
                }
            }
            let Some(v) = cell else {
                missing += 1;
                continue;
            };
            x.extend_from_slice(&table.x[i * d..(i + 1) * d]);
            y.push(*v);
        }
        let file = path.to_path_buf();
        let (coding, coding_source) = match read_meta_coding(path, factors)? {
            Some(c) => (c, "meta"),
            None => (data_range(&x, d), "data"),
        };
        for (j, c) in coding.iter().enumerate() {
            if c.high <= c.low {
                return Err(DataError::ConstantFactor {
                    file,
                    factor: factors[j].clone(),
                    value: c.low,
                });
            }
        }
        Ok(Data {
            factors: factors.to_vec(),
            coding,
            x,
            y,
            failed,
            missing,
            coding_source,
        })
    }
}

/// The range of each factor over the rows.
fn data_range(x: &[f64], d: usize) -> Vec<Coding> {
    (0..d)
        .map(|j| {
            let col = x.iter().skip(j).step_by(d);
            let low = col.clone().copied().fold(f64::INFINITY, f64::min);
            let high = col.copied().fold(f64::NEG_INFINITY, f64::max);
            Coding { low, high }
        })
        .collect()
}

/// The factors' bounds from the sweep's meta file, when it exists and names
/// every factor asked for; `None` when there is no meta file or it lacks one
/// of the factors (then the data's range codes them all).
fn read_meta_coding(csv: &Path, factors: &[String]) -> Result<Option<Vec<Coding>>, DataError> {
    let path = crate::results::sidecar(csv, ".meta.json");
    if !path.is_file() {
        return Ok(None);
    }
    let meta = crate::sweep::Meta::read(csv).map_err(|e| DataError::Meta {
        file: path.clone(),
        name: "factors".into(),
        message: e.message,
    })?;
    let bounds: HashMap<String, Coding> = meta
        .factors
        .into_iter()
        .map(|f| {
            (
                f.name,
                Coding {
                    low: f.low,
                    high: f.high,
                },
            )
        })
        .collect();
    Ok(factors.iter().map(|f| bounds.get(f).copied()).collect())
}
