//! `status`: where a sharded sweep stands: the rows done per part and in
//! all, from the parts' finished and partial files, and what is missing.
//! Exits 0 when every part is complete, 1 otherwise.

use std::path::PathBuf;

use shiftsweep::slurm::Job;
use shiftsweep::sweep::parts::{Part, Standing};
use shiftsweep::sweep::run::{Progress, progress};

use super::{Failure, Within};

#[derive(clap::Args)]
pub struct Args {
    /// The results CSV a `slurm` job writes (its job folder FILE.csv.slurm/
    /// names the parts), or the parts of any sharded sweep.
    #[arg(required = true)]
    files: Vec<PathBuf>,
}

pub fn run(args: &Args) -> Result<(), Failure> {
    let job = match args.files.as_slice() {
        [one] => Job::load(one)?,
        _ => None,
    };
    let standing = match &job {
        Some(job) => {
            let s = job.standing();
            let merged = match progress(&job.out) {
                Progress::Complete { hash, .. } if hash == job.spec_hash => "yes",
                _ => "not yet",
            };
            println!(
                "sweep {}: {} runs in {} tasks (job folder {}{}); merged into {}: {merged}",
                job.name,
                job.runs,
                job.tasks,
                job.dir().display(),
                match (&job.array_job, &job.merge_job) {
                    (Some(a), Some(m)) => format!("; array job {a}, merge job {m}"),
                    _ => "; not submitted".into(),
                },
                job.out.display()
            );
            let foreign = job.foreign_parts(&s);
            if !foreign.is_empty() {
                return Err(Within {
                    context: format!("{}", job.dir().display()),
                    error: super::Usage(format!(
                        "parts of another sweep (their hash is not the job's): {}",
                        shown(&foreign)
                    )),
                }
                .into());
            }
            s
        }
        None => Standing::of_files(&args.files),
    };
    println!("{:>6} {:>8} {:>8}  state", "part", "runs", "done");
    for p in &standing.parts {
        let (label, runs) = match p.shard {
            Some(s) => (
                s.to_string(),
                (standing.runs > 0).then(|| s.runs(standing.runs).len()),
            ),
            None => ("?".into(), None),
        };
        println!(
            "{label:>6} {:>8} {:>8}  {}",
            runs.map_or("?".into(), |r| r.to_string()),
            p.done(),
            state(p)
        );
    }
    for s in &standing.absent {
        let runs = s.runs(standing.runs).len();
        println!("{:>6} {runs:>8} {:>8}  no file given", s.to_string(), 0);
    }
    println!(
        "{:>6} {:>8} {:>8}",
        "all",
        if standing.runs > 0 {
            standing.runs.to_string()
        } else {
            "?".into()
        },
        standing.done()
    );
    if standing.complete() {
        return Ok(());
    }
    let mut missing: Vec<String> = standing
        .unfinished()
        .map(|p| p.describe(standing.runs))
        .collect();
    missing.extend(
        standing
            .absent
            .iter()
            .map(|s| format!("shard {s}: no part given")),
    );
    if let Some(job) = &job {
        let tasks: Vec<String> = standing
            .unfinished()
            .filter_map(|p| p.shard.map(|s| s.k.to_string()))
            .collect();
        eprintln!(
            "to rerun them (each resumes its partial file): sbatch --array={} {}, \
             then sbatch --dependency=afterok:<that job id> {}",
            tasks.join(","),
            job.dir().join("array.sbatch").display(),
            job.dir().join("merge.sbatch").display()
        );
    }
    Err(Within {
        context: "incomplete".into(),
        error: Incomplete(missing.join("; ")),
    }
    .into())
}

fn state(p: &Part) -> &'static str {
    match p.progress {
        Progress::Complete { .. } => "complete",
        Progress::Partial { .. } => "partial",
        Progress::Unreadable(_) => "unreadable",
        Progress::Missing => "missing",
    }
}

fn shown(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Parts not finished: not bad input, exit 1.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Incomplete(pub String);
