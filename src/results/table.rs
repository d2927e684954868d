//! The reader of the results CSV: every row's factors and status, and the
//! response columns asked for, with errors that name the file, line and
//! column.

use std::path::{Path, PathBuf};

use thiserror::Error;

/// A results CSV that cannot be read as asked.
#[derive(Debug, Error)]
pub enum TableError {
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
    #[error("no factors given")]
    NoFactors,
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
    pub fn read(
        path: &Path,
        factors: &[String],
        responses: &[String],
    ) -> Result<Table, TableError> {
        if factors.is_empty() {
            return Err(TableError::NoFactors);
        }
        let file = path.to_path_buf();
        let read = |source| TableError::Read {
            file: file.clone(),
            source,
        };
        let mut reader = csv::Reader::from_path(path).map_err(read)?;
        let headers = reader.headers().map_err(read)?.clone();
        let column = |name: &String| {
            headers
                .iter()
                .position(|h| h == name)
                .ok_or_else(|| TableError::NoColumn {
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
            let number = |col: usize| -> Result<Option<f64>, TableError> {
                let cell = record.get(col).unwrap_or("").trim();
                if cell.is_empty() {
                    return Ok(None);
                }
                cell.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .map(Some)
                    .ok_or_else(|| TableError::NotANumber {
                        file: file.clone(),
                        line,
                        column: headers[col].to_string(),
                        value: cell.to_string(),
                    })
            };
            for &c in &factor_cols {
                let v = number(c)?.ok_or_else(|| TableError::NotANumber {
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
