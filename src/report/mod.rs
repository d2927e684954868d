//! Output formats: aligned tables, JSON and CSV for responses and traces,
//! PNG pictures.
//! Files are written beside their destination and renamed into place when
//! complete, so a failure never leaves half a file.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

pub mod check;
pub mod figures;
pub mod fit;
pub mod optimum;
pub mod plot;
pub mod results;
pub mod sensitivity;

use serde_json::{Map, Value, json};

use crate::metrics::{Outcome, catalogue};
use crate::model::rhs::SIGNAL_NAMES;

pub use check::{bench_table, validation_table};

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

/// A float in shortest round-trip form (Rust's `{:?}`), for CSV and tables.
pub fn fmt_float(x: f64) -> String {
    format!("{x:?}")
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

/// A file written under a temporary name and renamed into place by [`AtomicFile::commit`];
/// dropped uncommitted, it removes itself.
pub struct AtomicFile {
    tmp: PathBuf,
    dest: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    pub fn create(dest: &Path) -> std::io::Result<AtomicFile> {
        let mut name = dest.file_name().unwrap_or_default().to_os_string();
        name.push(format!(".partial-{}", std::process::id()));
        let tmp = dest.with_file_name(name);
        let writer = BufWriter::new(File::create(&tmp)?);
        Ok(AtomicFile {
            tmp,
            dest: dest.to_path_buf(),
            writer: Some(writer),
        })
    }

    /// Writes a whole file atomically.
    pub fn write(dest: &Path, bytes: &[u8]) -> std::io::Result<()> {
        let mut f = AtomicFile::create(dest)?;
        f.writer().write_all(bytes)?;
        f.commit()
    }

    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("open until committed")
    }

    /// Flushes and renames into place.
    pub fn commit(mut self) -> std::io::Result<()> {
        let w = self.writer.take().expect("open until committed");
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&self.tmp, &self.dest)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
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
        if self.error.is_some() || (k % self.every != 0 && k != self.last) {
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
