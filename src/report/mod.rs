//! Output formats: aligned tables, JSON and CSV for responses and traces,
//! PNG pictures.
//! Every file goes through `results::AtomicFile`: written beside its
//! destination and renamed into place when complete, so a failure never
//! leaves half a file.

use std::io::Write;
use std::path::Path;

pub mod check;
pub mod figures;
pub mod fit;
pub mod html;
pub mod optimum;
pub mod plot;
pub mod refine;
pub mod robust;
pub mod sensitivity;
pub mod table;

use serde_json::{Map, Value, json};

use crate::metrics::{Outcome, catalogue};
use crate::model::rhs::SIGNAL_NAMES;
use crate::results::AtomicFile;
pub use crate::results::fmt_float;

pub use check::{bench_table, validation_table, work_precision_plot, work_precision_table};

/// `x` with `sig` significant digits, without exponent where it reads well.
pub fn sig(x: f64, sig: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor() as i32;
    if !(-4..=8).contains(&mag) {
        return format!("{:.*e}", sig - 1, x);
    }
    let decimals = (sig as i32 - 1 - mag).max(0) as usize;
    format!("{x:.decimals$}")
}

/// `x` to five significant digits, trailing zeros dropped (10.5, 12.478, 13),
/// for titles and labels.
pub fn short(x: f64) -> String {
    let s = sig(x, 5);
    if s.contains('.') && !s.contains('e') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `f(x)`, or "—" without a value.
pub fn opt(x: Option<f64>, f: impl Fn(f64) -> String) -> String {
    x.map(f).unwrap_or_else(|| "—".into())
}

/// Columns padded to their widest cell; the first left-aligned, the rest
/// right, two spaces apart (rows may be ragged).
pub fn aligned(rows: &[Vec<String>]) -> String {
    let cols = rows.iter().map(Vec::len).max().unwrap_or(0);
    let width: Vec<usize> = (0..cols)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for r in rows {
        let mut line = String::new();
        for (c, cell) in r.iter().enumerate() {
            let pad = " ".repeat(width[c] - cell.chars().count());
            if c == 0 {
                line.push_str(&format!("{cell}{pad}"));
            } else {
                line.push_str(&format!("  {pad}{cell}"));
            }
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

/// Every response of one run as an aligned table: name, value, unit; then the status.
pub fn responses_table(o: &Outcome) -> String {
    let rows: Vec<(String, String, String)> = catalogue()
        .into_iter()
        .zip(&o.responses)
        .map(|(r, v)| {
            let value = v.map(|x| format!("{x:.6e}")).unwrap_or_else(|| "—".into());
            (r.name(), value, r.unit())
        })
        .collect();
    let w0 = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let w1 = rows.iter().map(|r| r.1.chars().count()).max().unwrap_or(0);
    let mut out = String::new();
    for (name, value, unit) in rows {
        let pad = w1 - value.chars().count();
        out.push_str(&format!(
            "{name:<w0$}  {}{value}  {unit}\n",
            " ".repeat(pad)
        ));
    }
    out.push_str(&format!("{:<w0$}  {}\n", "status", o.status.name()));
    out
}

/// `{"status": ..., "responses": {"<name>": value or null, ...}}`.
pub fn responses_json(o: &Outcome) -> Value {
    let mut responses = Map::new();
    for (r, v) in catalogue().into_iter().zip(&o.responses) {
        let value = v.map(|x| json!(o.precision.shortest(x)));
        responses.insert(r.name(), value.unwrap_or(Value::Null));
    }
    json!({ "status": o.status.name(), "responses": responses })
}

/// A trace CSV: `t` and every signal of MODEL.md §9, one row per kept sample.
pub struct TraceWriter {
    file: AtomicFile,
    dt: f64,
    every: usize,
    last: usize,
    error: Option<std::io::Error>,
}

impl TraceWriter {
    /// Keeps every `every`-th sample (and the last, at sample index `last`).
    pub fn create(dest: &Path, dt: f64, every: usize, last: usize) -> std::io::Result<TraceWriter> {
        let mut file = AtomicFile::create(dest)?;
        writeln!(file.writer(), "t,{}", SIGNAL_NAMES.join(","))?;
        Ok(TraceWriter {
            file,
            dt,
            every: every.max(1),
            last,
            error: None,
        })
    }

    pub fn sample(&mut self, k: usize, signals: &[f64]) {
        if self.error.is_some() || (!k.is_multiple_of(self.every) && k != self.last) {
            return;
        }
        let mut line = fmt_float(crate::metrics::grid_time(k, self.dt));
        for &v in signals {
            line.push(',');
            line.push_str(&fmt_float(v));
        }
        line.push('\n');
        if let Err(e) = self.file.writer().write_all(line.as_bytes()) {
            self.error = Some(e);
        }
    }

    pub fn commit(self) -> std::io::Result<()> {
        match self.error {
            Some(e) => Err(e),
            None => self.file.commit(),
        }
    }
}
