//! `sweep`: every run of a sweep file (or one shard of it) into a results CSV.

use std::path::PathBuf;

use shiftsweep::sweep::run as sweep_run;
use shiftsweep::sweep::shard::{ShardArg, shard_runs};
use shiftsweep::sweep::{SweepPlan, points};

use super::args::{Running, at_least, out_file, runs_line};
use super::{Failure, usage};

#[derive(clap::Args)]
pub struct Args {
    /// The sweep file (TOML).
    spec: PathBuf,
    /// The results CSV; its meta file is written beside it (FILE.csv.meta.json).
    /// A robust sweep writes its runs to FILE.samples.csv and one row per
    /// design point here (a shard of one: its runs here, for `merge`).
    #[arg(long, value_name = "FILE.csv")]
    out: PathBuf,
    #[command(flatten)]
    running: Running,
    /// Only the runs with run % N == K (for job arrays); rejoin with `merge`.
    /// `auto`: K and N from a Slurm array task's or a Kubernetes Indexed
    /// Job's environment.
    #[arg(long, value_name = "K/N|auto")]
    shard: Option<ShardArg>,
    /// Refuse to run unless the sweep file's SHA-256 is HASH (what a `slurm`
    /// job records, so an edited file cannot mix two sweeps).
    #[arg(long, value_name = "HASH")]
    spec_hash: Option<String>,
    /// Runs per checkpointed chunk (default: about a second of work).
    #[arg(long, value_name = "N", value_parser = at_least::<1>)]
    chunk: Option<usize>,
}

pub fn run(args: &Args) -> Result<(), Failure> {
    let plan = SweepPlan::load(&args.spec)?;
    if let Some(h) = &args.spec_hash
        && *h != plan.hash
    {
        return usage!(
            "{}: its hash is {}, not the {h} that --spec-hash expects (edited since the job was prepared?)",
            args.spec.display(),
            plan.hash
        );
    }
    let shard = args.shard.map(ShardArg::resolve).transpose()?;
    out_file("--out", &args.out)?;
    let backend = args.running.backend()?;
    let opts = sweep_run::Options {
        shard,
        chunk: args.chunk,
        ..args.running.options()
    };
    if !args.running.quiet {
        let runs = shard_runs(plan.runs(), shard).len();
        eprintln!("{}", runs_line(&plan.name, runs, backend.as_ref()));
    }
    let summary = sweep_run::run(&plan, backend.as_ref(), &opts, &args.out)?;
    if !args.running.quiet {
        eprintln!(
            "{}: {} rows ({} computed) in {:.2} s, {:.0} runs/s, {:.3e} steps/s",
            args.out.display(),
            summary.rows,
            summary.computed,
            summary.wall_s,
            summary.runs_per_s,
            summary.meta.steps_per_s
        );
        if plan.robust.is_some() && shard.is_none() {
            eprintln!(
                "{}: {} design points, their runs in {}",
                args.out.display(),
                plan.points.len(),
                points::samples_path(&args.out).display()
            );
        }
    }
    Ok(())
}
