//! How running a sweep fails ([`RunError`]), where both the runner
//! (`run.rs`) and the robust sweep's per-point file (`points.rs`) see it.

use std::path::Path;

use thiserror::Error;

use crate::backend::DeviceError;
use crate::results::TableError;

#[derive(Debug, Error)]
pub enum RunError {
    /// The partial file is not of this sweep, or is damaged: bad input.
    #[error("{path}: cannot resume: {message}")]
    Resume { path: String, message: String },
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// A robust sweep's samples file that cannot be read back.
    #[error(transparent)]
    Samples(#[from] TableError),
    /// The device failed; the rows written so far stay for a resume.
    #[error(transparent)]
    Device(#[from] DeviceError),
}

/// The `map_err` of an I/O failure on `path`.
pub(super) fn io(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.display().to_string(),
        source,
    }
}
