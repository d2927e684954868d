//! `merge`: rejoins the parts of a sharded sweep into the file the unsharded
//! sweep would have written, after checking that the parts share one sweep
//! file (hash) and header and that every run appears exactly once. A part
//! that is not finished is named with what it holds, with the missing runs.

use std::io::Write;
use std::path::Path;

use thiserror::Error;

use super::meta::Meta;
use super::parts::Part as PartState;
use crate::results::{AtomicFile, csv as results, sidecar};

#[derive(Debug, Error)]
pub enum MergeError {
    /// Parts that do not fit together: bad input.
    #[error("{0}")]
    Mismatch(String),
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

struct Part {
    path: String,
    header: String,
    rows: Vec<(usize, String)>,
    meta: Meta,
}

fn read_part(path: &Path) -> Result<Part, MergeError> {
    let shown = path.display().to_string();
    let io = |source| MergeError::Io {
        path: shown.clone(),
        source,
    };
    let text = std::fs::read_to_string(path).map_err(io)?;
    let meta = Meta::read(path).map_err(|e| {
        MergeError::Mismatch(format!(
            "{shown}: its meta file is missing or unreadable (is the part complete?): {e}"
        ))
    })?;
    let mut lines = text.lines();
    let header = lines
        .next()
        .ok_or_else(|| MergeError::Mismatch(format!("{shown}: empty file")))?
        .to_string();
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let run = results::row_run(line).ok_or_else(|| {
            MergeError::Mismatch(format!("{shown}: line {} has no run index", i + 2))
        })?;
        rows.push((run, format!("{line}\n")));
    }
    Ok(Part {
        path: shown,
        header,
        rows,
        meta,
    })
}

/// Merges `parts` into `out` (and its meta file). Returns the number of rows.
pub fn merge(parts: &[&Path], out: &Path) -> Result<usize, MergeError> {
    if parts.is_empty() {
        return Err(MergeError::Mismatch("no parts to merge".into()));
    }
    let (finished, unfinished): (Vec<PartState>, Vec<PartState>) = parts
        .iter()
        .map(|p| PartState::read(p, None))
        .partition(PartState::complete);
    if finished.is_empty() {
        return Err(MergeError::Mismatch(format!(
            "no part is finished: {}",
            describe(&unfinished, 0)
        )));
    }
    let parts: Vec<Part> = finished
        .iter()
        .map(|p| read_part(&p.path))
        .collect::<Result<_, _>>()?;
    let first = &parts[0];
    let hash = &first.meta.spec.hash;
    let total = first.meta.runs;
    for p in &parts[1..] {
        if &p.meta.spec.hash != hash {
            return Err(MergeError::Mismatch(format!(
                "{} and {} come from different sweep files (spec hashes differ)",
                first.path, p.path
            )));
        }
        if p.header != first.header {
            return Err(MergeError::Mismatch(format!(
                "{} and {} have different columns",
                first.path, p.path
            )));
        }
        let differ = [
            ("backend", &first.meta.backend, &p.meta.backend),
            (
                "precision",
                &first.meta.precision.name().to_string(),
                &p.meta.precision.name().to_string(),
            ),
        ];
        for (key, a, b) in differ {
            if a != b {
                return Err(MergeError::Mismatch(format!(
                    "{} and {} differ in {key} (\"{a}\" vs \"{b}\")",
                    first.path, p.path
                )));
            }
        }
    }
    let mut slots: Vec<Option<(&str, &String)>> = vec![None; total];
    for p in &parts {
        for (run, line) in &p.rows {
            let slot = slots.get_mut(*run).ok_or_else(|| {
                MergeError::Mismatch(format!(
                    "{}: run {run} is beyond the sweep's {total} runs",
                    p.path
                ))
            })?;
            if let Some((other, _)) = slot {
                return Err(MergeError::Mismatch(format!(
                    "run {run} appears twice ({other} and {})",
                    p.path
                )));
            }
            *slot = Some((&p.path, line));
        }
    }
    let missing: Vec<usize> = (0..total).filter(|&r| slots[r].is_none()).collect();
    if !missing.is_empty() {
        let shown: Vec<String> = missing.iter().take(10).map(|r| r.to_string()).collect();
        let parts = if unfinished.is_empty() {
            String::new()
        } else {
            format!("; not finished: {}", describe(&unfinished, total))
        };
        return Err(MergeError::Mismatch(format!(
            "{} of {total} runs are missing: {}{}{parts}",
            missing.len(),
            shown.join(", "),
            if missing.len() > 10 { ", …" } else { "" }
        )));
    }
    let io = |path: &Path| {
        let shown = path.display().to_string();
        move |source| MergeError::Io {
            path: shown.clone(),
            source,
        }
    };
    let mut f = AtomicFile::create(out).map_err(io(out))?;
    writeln!(f.writer(), "{}", first.header).map_err(io(out))?;
    for (_, line) in slots.into_iter().flatten() {
        f.writer().write_all(line.as_bytes()).map_err(io(out))?;
    }
    let mut meta = first.meta.clone();
    meta.shard = None;
    meta.rows = total;
    meta.wall_time_s = parts.iter().map(|p| p.meta.wall_time_s).sum();
    meta.computed_runs = parts.iter().map(|p| p.meta.computed_runs).sum();
    meta.merged_from = Some(parts.iter().map(|p| p.path.clone()).collect());
    let meta_path = sidecar(out, ".meta.json");
    let mf = meta.create(out).map_err(io(&meta_path))?;
    f.commit().map_err(io(out))?;
    mf.commit().map_err(io(&meta_path))?;
    Ok(total)
}

/// `a.csv: partial, 3 of 8 rows; b.csv: nothing written`.
fn describe(parts: &[PartState], total: usize) -> String {
    parts
        .iter()
        .map(|p| p.describe(total))
        .collect::<Vec<_>>()
        .join("; ")
}
