//! Where a sharded sweep stands: each part's file read for its progress
//! ([`run::progress`]), the rows each part should hold, and which parts and
//! runs are still missing. Read by `status` and by `merge`'s error.

use std::path::{Path, PathBuf};

use super::run::{self, Progress};
use super::shard::Shard;

/// One part: its file, its shard (where known) and what it holds.
#[derive(Clone, Debug)]
pub struct Part {
    pub path: PathBuf,
    pub shard: Option<Shard>,
    pub progress: Progress,
}

impl Part {
    /// The part at `path`, as the `shard` of the sweep (where the caller knows).
    pub fn read(path: &Path, shard: Option<Shard>) -> Part {
        let progress = run::progress(path);
        let shard = shard.or(match &progress {
            Progress::Complete { shard, .. } | Progress::Partial { shard, .. } => *shard,
            Progress::Unreadable(_) | Progress::Missing => None,
        });
        Part {
            path: path.to_path_buf(),
            shard,
            progress,
        }
    }

    /// Rows written so far (finished or not).
    pub fn done(&self) -> usize {
        match self.progress {
            Progress::Complete { rows, .. } => rows,
            Progress::Partial { done, .. } => done,
            Progress::Unreadable(_) | Progress::Missing => 0,
        }
    }

    pub fn complete(&self) -> bool {
        matches!(self.progress, Progress::Complete { .. })
    }

    /// The spec hash its files record, if any.
    pub fn hash(&self) -> Option<&str> {
        match &self.progress {
            Progress::Complete { hash, .. } | Progress::Partial { hash, .. } => Some(hash),
            Progress::Unreadable(_) | Progress::Missing => None,
        }
    }

    /// The runs of the whole plan its files record (0 if unknown).
    fn plan_runs(&self) -> usize {
        match self.progress {
            Progress::Complete { runs, .. } | Progress::Partial { runs, .. } => runs,
            Progress::Unreadable(_) | Progress::Missing => 0,
        }
    }

    /// `part-1.csv: partial, 300 of 512 rows` (or `complete`, `nothing written`).
    pub fn describe(&self, runs: usize) -> String {
        let of = self
            .shard
            .filter(|_| runs > 0)
            .map(|s| format!(" of {}", s.runs(runs).len()))
            .unwrap_or_default();
        let state = match &self.progress {
            Progress::Complete { rows, .. } => format!("complete, {rows} rows"),
            Progress::Partial { done, .. } => format!("partial, {done}{of} rows"),
            Progress::Unreadable(why) => format!("unreadable ({why})"),
            Progress::Missing => "nothing written".into(),
        };
        format!("{}: {state}", self.path.display())
    }
}

/// The parts of one sweep of `runs` runs.
#[derive(Clone, Debug)]
pub struct Standing {
    /// The plan's runs (0 where no part's files say).
    pub runs: usize,
    pub parts: Vec<Part>,
    /// Shards K of N that no part holds: K/N.
    pub absent: Vec<Shard>,
}

impl Standing {
    /// Parts named by hand: the plan's size and N from their own files, and
    /// the shards of N that none of them holds.
    pub fn of_files(paths: &[PathBuf]) -> Standing {
        let parts: Vec<Part> = paths.iter().map(|p| Part::read(p, None)).collect();
        let runs = parts.iter().map(Part::plan_runs).max().unwrap_or(0);
        let n = parts.iter().filter_map(|p| p.shard).map(|s| s.n).max();
        let absent = n
            .map(|n| {
                (0..n)
                    .filter(|&k| !parts.iter().any(|p| p.shard.is_some_and(|s| s.k == k)))
                    .map(|k| Shard { k, n })
                    .collect()
            })
            .unwrap_or_default();
        Standing {
            runs,
            parts,
            absent,
        }
    }

    pub fn done(&self) -> usize {
        self.parts.iter().map(Part::done).sum()
    }

    pub fn complete(&self) -> bool {
        self.absent.is_empty() && self.parts.iter().all(Part::complete)
    }

    /// The parts not yet complete.
    pub fn unfinished(&self) -> impl Iterator<Item = &Part> {
        self.parts.iter().filter(|p| !p.complete())
    }
}
