//! report.md of a calibration and its pictures: the parameter table, what
//! is not identifiable, the correlations, every response before and after
//! (mean relative error), the starts and their waterfall, measured against
//! fitted per response, residuals per test, trace overlays and profiles;
//! the text section by section (`sections`), the pictures (`pictures`).

mod pictures;
mod sections;

use std::path::Path;

use super::Calibration;
use super::file::CalibrationProblem;
use crate::report::plot::PlotError;
use crate::results::AtomicFile;

pub use sections::relative_errors;

/// Writes report.md and its pictures into `dir`.
pub fn write(dir: &Path, problem: &CalibrationProblem, cal: &Calibration) -> Result<(), PlotError> {
    let mut md = sections::summary(problem, cal);
    md.push_str(&sections::parameters(problem, cal));
    md.push_str(&sections::identifiability(problem, cal));
    md.push_str(&sections::correlations(problem, cal));
    md.push_str(&sections::before_and_after(cal));
    md.push_str(&sections::starts(cal));
    let pictures = pictures::draw(dir, problem, cal)?;
    md.push_str(&crate::report::figures::markdown_section(
        "Pictures",
        "The waterfall (a plateau of equal χ² is a global optimum found again), simulated against measured per response, residuals per test, traces and profiles.",
        &pictures,
    ));
    AtomicFile::write(&dir.join("report.md"), md.as_bytes()).map_err(|e| PlotError {
        path: dir.join("report.md").display().to_string(),
        message: e.to_string(),
    })
}
