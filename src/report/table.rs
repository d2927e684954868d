//! The Markdown tables of every report (report.md's sections, the
//! calibration's report.md): a row, a header with the separator under it,
//! and the six significant digits their numbers are printed to.

use super::sig;

/// Significant digits in the Markdown and text reports.
const DIGITS: usize = 6;

/// `DIGITS` significant digits.
pub fn six(x: f64) -> String {
    sig(x, DIGITS)
}

/// A Markdown table row.
pub fn row(cells: &[String]) -> String {
    format!("| {} |\n", cells.join(" | "))
}

/// A Markdown table's header row and the separator under it.
pub fn header(cells: &[String]) -> String {
    row(cells) + &row(&vec!["---".to_string(); cells.len()])
}

/// A whole table from rows of cells, the first the header.
pub fn table(rows: &[Vec<String>]) -> String {
    let mut out = String::new();
    for (i, r) in rows.iter().enumerate() {
        out.push_str(&if i == 0 { header(r) } else { row(r) });
    }
    out
}
