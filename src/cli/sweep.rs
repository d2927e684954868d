//! `sweep`: every run of a sweep file (or one shard of it) into a results CSV.

use std::path::{Path, PathBuf};

use shiftsweep::results::{AtomicFile, Table, sidecar};
use shiftsweep::robust::summary;
use shiftsweep::sweep::SweepPlan;
use shiftsweep::sweep::run as sweep_run;
use shiftsweep::sweep::shard::{ShardArg, shard_runs};

use super::args::{DeviceArgs, PrecisionArg, at_least, out_file, runs_line};
use super::{Failure, usage};

#[derive(clap::Args)]
pub struct Args {
    /// The sweep file (TOML).
    spec: PathBuf,
    /// The results CSV; its meta file is written beside it (FILE.csv.meta.json).
    #[arg(long, value_name = "FILE.csv")]
    out: PathBuf,
    #[command(flatten)]
    device: DeviceArgs,
    #[arg(long, value_enum, default_value = "f32")]
    precision: PrecisionArg,
    /// Only the runs with run % N == K (for job arrays); rejoin with `merge`.
    /// `auto`: K and N from a Slurm array task's or a Kubernetes Indexed
    /// Job's environment.
    #[arg(long, value_name = "K/N|auto")]
    shard: Option<ShardArg>,
    /// Refuse to run unless the sweep file's SHA-256 is HASH (what a `slurm`
    /// job records, so an edited file cannot mix two sweeps).
    #[arg(long, value_name = "HASH")]
    spec_hash: Option<String>,
    /// Continue an interrupted sweep from FILE.csv.partial.
    #[arg(long)]
    resume: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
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
    if plan.robust.is_some() && shard.is_some() {
        return usage!(
            "--shard: a robust sweep is run whole for now (its per-point file needs every draw)"
        );
    }
    out_file("--out", &args.out)?;
    let backend = args.device.open(args.precision)?;
    let opts = sweep_run::Options {
        shard,
        resume: args.resume,
        progress: !args.quiet,
        chunk: args.chunk,
    };
    if !args.quiet {
        let runs = shard_runs(plan.runs(), shard).len();
        eprintln!("{}", runs_line(&plan.name, runs, backend.as_ref()));
    }
    // A robust sweep's runs go to FILE.samples.csv; FILE.csv has one row per
    // design point, from all of them.
    let samples = args.out.with_extension("samples.csv");
    let runs_out = if plan.robust.is_some() {
        &samples
    } else {
        &args.out
    };
    let summary = sweep_run::run(&plan, backend.as_ref(), &opts, runs_out)?;
    if plan.robust.is_some() {
        write_points(&plan, &samples, &args.out)?;
    }
    if !args.quiet {
        eprintln!(
            "{}: {} rows ({} computed) in {:.2} s, {:.0} runs/s, {:.3e} steps/s",
            args.out.display(),
            summary.rows,
            summary.computed,
            summary.wall_s,
            summary.runs_per_s,
            summary.meta["steps_per_s"].as_f64().unwrap_or(0.0)
        );
    }
    Ok(())
}

/// A robust sweep's per-point file and its meta file, from its samples.
fn write_points(plan: &SweepPlan, samples: &Path, out: &Path) -> Result<(), Failure> {
    let robust = plan.robust.as_ref().expect("a robust sweep");
    let responses = plan.response_names();
    let table = Table::read(samples, &["point".to_string()], &responses)?;
    let text = summary::summarise(
        &plan.factor_names(),
        &responses,
        &plan.points,
        robust,
        &table,
    );
    AtomicFile::write(out, text.as_bytes())?;
    let meta = serde_json::json!({
        "spec": { "name": plan.name, "hash": plan.hash },
        "samples_file": samples.display().to_string(),
        "points": plan.points.len(),
        "samples_per_point": robust.samples,
        "seed": robust.seed,
        "draws": "Owen-scrambled Sobol' points (sobol_burley), at the middle of their 2^-24 cells, through each inverse CDF; the same draws at every point",
        "quantiles": "linear interpolation between order statistics (numpy's default, type 7)",
        "uncertain": robust.uncertain.iter().map(|u| serde_json::json!({"key": u.key, "dist": format!("{:?}", u.dist)})).collect::<Vec<_>>(),
        "jitter": robust.jitter.iter().map(|j| serde_json::json!({"factor": plan.factors[j.factor].name, "sd": j.sd})).collect::<Vec<_>>(),
        "statistics": robust.statistics.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>(),
    });
    let mut bytes = serde_json::to_vec_pretty(&meta)?;
    bytes.push(b'\n');
    AtomicFile::write(&sidecar(out, ".meta.json"), &bytes)?;
    Ok(())
}
