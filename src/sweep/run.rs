//! Running a plan: chunks of runs through a backend, each finished chunk
//! appended to `FILE.csv.partial` and synced before the next starts, so a sweep
//! killed at any moment loses at most the chunk in flight; `resume` picks the
//! partial file up where it ends. At the end the partial file becomes
//! `FILE.csv` and `FILE.csv.meta.json` is written beside it.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::error::{RunError, io};
use super::meta::Meta;
use super::shard::{Shard, shard_runs};
use super::{SweepPlan, points};
use crate::backend::Backend;
use crate::metrics::Record;
use crate::results::{AtomicFile, csv as results, sidecar};

/// How a sweep runs.
#[derive(Clone, Debug, Default)]
pub struct Options {
    pub shard: Option<Shard>,
    pub resume: bool,
    /// Show a progress bar on stderr (only drawn where stderr is a terminal).
    pub progress: bool,
    /// Runs per chunk; the backend's choice if None.
    pub chunk: Option<usize>,
}

/// What a finished sweep reports.
#[derive(Clone, Debug)]
pub struct Summary {
    pub rows: usize,
    /// Rows computed by this call (fewer than `rows` after a resume).
    pub computed: usize,
    pub wall_s: f64,
    pub runs_per_s: f64,
    pub meta: Meta,
}

/// The sidecar that ties a partial file to its sweep.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
struct Journal {
    hash: String,
    shard: Option<Shard>,
    backend: String,
    precision: String,
    header: String,
    /// The runs of the whole plan (0 in journals written before this field
    /// existed).
    #[serde(default)]
    runs: usize,
    /// Wall time spent on the rows already in the partial file, s.
    elapsed_s: f64,
}

/// Runs the plan (or its shard) into `out`. A robust sweep run whole writes
/// its runs to `FILE.samples.csv` and its per-point file to `out`
/// ([`super::points`]); a shard of one writes its runs to `out`, a part for
/// `merge`.
pub fn run(
    plan: &SweepPlan,
    backend: &dyn Backend,
    opts: &Options,
    out: &Path,
) -> Result<Summary, RunError> {
    if plan.robust.is_none() || opts.shard.is_some() {
        return rows(plan, backend, opts, out);
    }
    let samples = points::samples_path(out);
    let summary = rows(plan, backend, opts, &samples)?;
    points::write(plan, &samples, &summary.meta, out)?;
    Ok(summary)
}

/// Runs the plan (or its shard), one row per run, into `out`.
fn rows(
    plan: &SweepPlan,
    backend: &dyn Backend,
    opts: &Options,
    out: &Path,
) -> Result<Summary, RunError> {
    let partial = sidecar(out, ".partial");
    let journal_path = sidecar(out, ".partial.json");
    let header = results::header(&plan.run_columns(), &plan.responses);
    let runs = shard_runs(plan.runs(), opts.shard);
    let mut journal = Journal {
        hash: plan.hash.clone(),
        shard: opts.shard,
        backend: backend.name().to_string(),
        precision: backend.precision().name().to_string(),
        header: header.clone(),
        runs: plan.runs(),
        elapsed_s: 0.0,
    };

    let meta_path = sidecar(out, ".meta.json");
    if opts.resume
        && !partial.exists()
        && let Some(meta) = finished(out, &journal)
    {
        // Already complete: resuming it is a no-op.
        return Ok(Summary {
            rows: runs.len(),
            computed: 0,
            wall_s: meta.wall_time_s,
            runs_per_s: 0.0,
            meta,
        });
    }
    let mut done = 0;
    let mut file = if opts.resume && partial.exists() {
        let (f, rows, elapsed) = reopen(&partial, &journal_path, &journal, &runs)?;
        journal.elapsed_s = elapsed;
        done = rows;
        f
    } else {
        let mut f = File::create(&partial).map_err(io(&partial))?;
        writeln!(f, "{header}").map_err(io(&partial))?;
        f.sync_data().map_err(io(&partial))?;
        f
    };
    write_journal(&journal_path, &journal)?;

    let bar = progress_bar(opts.progress, runs.len() as u64, done as u64);
    let start = Instant::now();
    let prior_s = journal.elapsed_s;
    let chunk = opts.chunk.unwrap_or_else(|| backend.chunk_runs()).max(1);
    let computed = runs.len() - done;
    // Only the recorded responses are computed.
    let record = Record::of(&plan.responses);
    for ids in runs[done..].chunks(chunk) {
        let models: Vec<_> = ids.iter().map(|&r| plan.model(r)).collect();
        let base = bar.position();
        let outcomes = backend.run_recording(&models, &record, &|f| {
            bar.set_position(base + (f * ids.len() as f64) as u64)
        })?;
        let mut text = String::new();
        for (&r, o) in ids.iter().zip(&outcomes) {
            let (ids, values) = plan.row_values(r);
            text.push_str(&results::run_row(r, &ids, &values, o, &plan.responses));
        }
        file.write_all(text.as_bytes()).map_err(io(&partial))?;
        file.sync_data().map_err(io(&partial))?;
        bar.set_position(base + ids.len() as u64);
        journal.elapsed_s = prior_s + start.elapsed().as_secs_f64();
        write_journal(&journal_path, &journal)?;
    }
    bar.finish_and_clear();
    drop(file);
    let wall_this = start.elapsed().as_secs_f64();
    let wall = prior_s + wall_this;
    let runs_per_s = if wall_this > 0.0 {
        computed as f64 / wall_this
    } else {
        0.0
    };
    let mut meta = Meta::of(
        plan,
        runs.len(),
        opts.shard,
        (backend.name(), backend.adapter(), backend.precision()),
    );
    meta.wall_time_s = wall;
    meta.computed_runs = computed;
    meta.runs_per_s = runs_per_s;
    meta.steps_per_s = runs_per_s * plan.base.steps() as f64;
    let mf = meta.create(out).map_err(io(&meta_path))?;
    std::fs::rename(&partial, out).map_err(io(out))?;
    mf.commit().map_err(io(&meta_path))?;
    let _ = std::fs::remove_file(&journal_path);
    Ok(Summary {
        rows: runs.len(),
        computed,
        wall_s: wall,
        runs_per_s,
        meta,
    })
}

/// Where a sweep's output stands, read from its files alone (no plan).
#[derive(Clone, Debug, PartialEq)]
pub enum Progress {
    /// `out` and its meta file exist: the sweep (or shard) finished, with
    /// `rows` rows of a `runs`-run plan.
    Complete {
        rows: usize,
        runs: usize,
        hash: String,
        shard: Option<Shard>,
    },
    /// Only `out.partial` and its journal: `done` rows written, of a
    /// `runs`-run plan (0 where an older journal did not record it).
    Partial {
        done: usize,
        runs: usize,
        hash: String,
        shard: Option<Shard>,
    },
    /// `out` and a meta file that is not one of ours (old, foreign or
    /// damaged), and why.
    Unreadable(String),
    /// Nothing readable: not started, or its partial files are damaged.
    Missing,
}

/// What `out` holds: a finished file, a partial one (complete lines only, as
/// `resume` would keep them), or nothing.
pub fn progress(out: &Path) -> Progress {
    // A finished file's row count is its meta file's (the file is not read).
    if out.is_file() && sidecar(out, ".meta.json").is_file() {
        return match Meta::read(out) {
            Ok(meta) => Progress::Complete {
                rows: meta.rows,
                runs: meta.runs,
                hash: meta.spec.hash,
                shard: meta.shard,
            },
            Err(e) => Progress::Unreadable(e.to_string()),
        };
    }
    let journal: Option<Journal> = std::fs::read(sidecar(out, ".partial.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok());
    // Complete lines only, as `resume` keeps them.
    let rows_in = |path: &Path| -> Option<usize> {
        let text = std::fs::read_to_string(path).ok()?;
        let keep = text.rfind('\n').map_or(0, |i| i + 1);
        Some(text[..keep].lines().count().saturating_sub(1))
    };
    match (journal, rows_in(&sidecar(out, ".partial"))) {
        (Some(j), Some(done)) => Progress::Partial {
            done,
            runs: j.runs,
            hash: j.hash,
            shard: j.shard,
        },
        _ => Progress::Missing,
    }
}

/// The meta file of a finished `out` written by this very sweep, shard,
/// backend and precision, with a header that matches.
fn finished(out: &Path, j: &Journal) -> Option<Meta> {
    let meta = Meta::read(out).ok()?;
    let header = std::fs::read_to_string(out)
        .ok()?
        .lines()
        .next()?
        .to_string();
    let same = meta.spec.hash == j.hash
        && meta.shard == j.shard
        && meta.backend == j.backend
        && meta.precision.name() == j.precision
        && header == j.header;
    same.then_some(meta)
}

fn write_journal(path: &Path, j: &Journal) -> Result<(), RunError> {
    let mut f = AtomicFile::create(path).map_err(io(path))?;
    serde_json::to_writer(f.writer(), j).map_err(|e| io(path)(e.into()))?;
    f.commit().map_err(io(path))
}

/// Opens a partial file to continue it: checks that it belongs to this sweep,
/// drops a torn last line, checks the rows are the expected runs in order.
/// Returns the file positioned at its end, the rows kept and the time spent.
fn reopen(
    partial: &Path,
    journal_path: &Path,
    expect: &Journal,
    runs: &[usize],
) -> Result<(File, usize, f64), RunError> {
    let fail = |message: String| RunError::Resume {
        path: partial.display().to_string(),
        message,
    };
    let j: Journal = std::fs::read(journal_path)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .ok_or_else(|| {
            fail(format!(
                "{} is missing or unreadable",
                journal_path.display()
            ))
        })?;
    for (what, a, b) in [
        ("the sweep file (hash)", &j.hash, &expect.hash),
        ("the backend", &j.backend, &expect.backend),
        ("the precision", &j.precision, &expect.precision),
        (
            "the header (responses or factors)",
            &j.header,
            &expect.header,
        ),
    ] {
        if a != b {
            return Err(fail(format!("{what} differs: `{a}` there, `{b}` now")));
        }
    }
    if j.shard != expect.shard {
        return Err(fail("it was written for another shard".into()));
    }
    let mut f = OpenOptions::new()
        .read(true)
        .write(true)
        .open(partial)
        .map_err(io(partial))?;
    let mut text = String::new();
    f.read_to_string(&mut text).map_err(io(partial))?;
    // Keep only complete lines.
    let keep = text.rfind('\n').map_or(0, |i| i + 1);
    let lines: Vec<&str> = text[..keep].lines().collect();
    if lines.first() != Some(&expect.header.as_str()) {
        return Err(fail("its header is not this sweep's".into()));
    }
    let rows = lines.len() - 1;
    if rows > runs.len() {
        return Err(fail(format!(
            "it has {rows} rows, more than the {} runs",
            runs.len()
        )));
    }
    for (line, &r) in lines[1..].iter().zip(runs) {
        if results::row_run(line) != Some(r) {
            return Err(fail(format!(
                "row `{}` is not run {r}",
                line.split(',').next().unwrap_or("")
            )));
        }
    }
    f.set_len(keep as u64).map_err(io(partial))?;
    f.seek(SeekFrom::End(0)).map_err(io(partial))?;
    Ok((f, rows, j.elapsed_s))
}

fn progress_bar(show: bool, len: u64, pos: u64) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(len),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs  {per_sec}  ETA {eta}")
            .expect("valid template"),
    );
    bar.set_position(pos);
    bar.reset_eta();
    bar
}
