//! The data a response surface is fitted to: factor columns and one response
//! column read from a results CSV (DESIGN.md's layout), the rows left out and
//! why, and the coding of each factor (from `FILE.csv.meta.json` when it is
//! there, else from the data's range).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use thiserror::Error;

use super::terms::Coding;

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
    #[error("{file}: {source}")]
    Read { file: PathBuf, source: csv::Error },
    #[error("{file}: no column `{name}`{}", suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default())]
    NoColumn {
        file: PathBuf,
        name: String,
        suggestion: Option<String>,
    },
    #[error("{file}: line {line}, column `{column}`: `{value}` is not a number")]
    NotANumber {
        file: PathBuf,
        line: u64,
        column: String,
        value: String,
    },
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
    #[error("no factors given")]
    NoFactors,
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

/// Columns of a results CSV in memory: every row's factors and status, and
/// the response columns asked for (`None` for an empty cell).
#[derive(Clone, Debug)]
pub struct Table {
    pub factors: Vec<String>,
    /// Row-major: `x[i·d + j]` is factor j of row i.
    pub x: Vec<f64>,
    /// Each row's status; empty when the file has no status column.
    pub status: Vec<String>,
    /// One column per response asked for, in that order.
    pub columns: Vec<Vec<Option<f64>>>,
}

impl Table {
    /// Reads the named columns of every row; a cell that is not a finite
    /// number is an error naming its line and column.
    pub fn read(path: &Path, factors: &[String], responses: &[String]) -> Result<Table, DataError> {
        if factors.is_empty() {
            return Err(DataError::NoFactors);
        }
        let file = path.to_path_buf();
        let read = |source| DataError::Read {
            file: file.clone(),
            source,
        };
        let mut reader = csv::Reader::from_path(path).map_err(read)?;
        let headers = reader.headers().map_err(read)?.clone();
        let column = |name: &String| {
            headers
                .iter()
                .position(|h| h == name)
                .ok_or_else(|| DataError::NoColumn {
                    file: file.clone(),
                    name: name.clone(),
                    suggestion: crate::suggest::nearest(name, headers.iter()),
                })
        };
        let factor_cols: Vec<usize> = factors.iter().map(column).collect::<Result<_, _>>()?;
        let response_cols: Vec<usize> = responses.iter().map(column).collect::<Result<_, _>>()?;
        let status_col = headers.iter().position(|h| h == "status");
        let mut table = Table {
            factors: factors.to_vec(),
            x: Vec::new(),
            status: Vec::new(),
            columns: vec![Vec::new(); responses.len()],
        };
        let mut record = csv::StringRecord::new();
        while reader.read_record(&mut record).map_err(read)? {
            let line = record.position().map_or(0, |p| p.line());
            let number = |col: usize| -> Result<Option<f64>, DataError> {
                let cell = record.get(col).unwrap_or("").trim();
                if cell.is_empty() {
                    return Ok(None);
                }
                cell.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .map(Some)
                    .ok_or_else(|| DataError::NotANumber {
                        file: file.clone(),
                        line,
                        column: headers[col].to_string(),
                        value: cell.to_string(),
                    })
            };
            for &c in &factor_cols {
                let v = number(c)?.ok_or_else(|| DataError::NotANumber {
                    file: file.clone(),
                    line,
                    column: headers[c].to_string(),
                    value: String::new(),
                })?;
                table.x.push(v);
            }
            if let Some(c) = status_col {
                table.status.push(record.get(c).unwrap_or("").to_string());
            }
            for (out, &c) in table.columns.iter_mut().zip(&response_cols) {
                out.push(number(c)?);
            }
        }
        Ok(table)
    }

    pub fn rows(&self) -> usize {
        self.x.len() / self.factors.len()
    }

    pub fn row(&self, i: usize) -> &[f64] {
        let d = self.factors.len();
        &self.x[i * d..(i + 1) * d]
    }

    /// Whether row `i`'s status is `ok` (every row is, without a status column).
    pub fn ok(&self, i: usize) -> bool {
        self.status.get(i).is_none_or(|s| s == "ok")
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
    let meta = crate::sweep::run::sidecar(csv, ".meta.json");
    let Ok(text) = std::fs::read_to_string(&meta) else {
        return Ok(None);
    };
    let bad = |message: String| DataError::Meta {
        file: meta.clone(),
        name: "factors".into(),
        message,
    };
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let mut bounds = HashMap::new();
    for f in value["factors"].as_array().into_iter().flatten() {
        let (Some(name), Some(low), Some(high)) =
            (f["name"].as_str(), f["low"].as_f64(), f["high"].as_f64())
        else {
            return Err(bad(format!("entry {f} lacks name, low or high")));
        };
        bounds.insert(name.to_string(), Coding { low, high });
    }
    Ok(factors.iter().map(|f| bounds.get(f).copied()).collect())
}
