//! `merge`: the parts of a sharded sweep rejoined into the unsharded file;
//! a robust sweep's parts (its runs) into FILE.samples.csv and its
//! per-point FILE.csv, which needs the sweep file.

use std::path::{Path, PathBuf};

use shiftsweep::sweep::{Meta, SweepPlan, merge, points};

use super::args::out_file;
use super::{Failure, usage};

#[derive(clap::Args)]
pub struct Args {
    /// The parts (each with its .meta.json beside it).
    #[arg(required = true)]
    parts: Vec<PathBuf>,
    #[arg(long, value_name = "FILE.csv")]
    out: PathBuf,
    /// The sweep file: needed for a robust sweep's parts, whose per-point
    /// file is computed from every run.
    #[arg(long, value_name = "SPEC.toml")]
    spec: Option<PathBuf>,
}

/// A file's meta, where it has a readable one (merge names those it cannot read).
fn meta(path: &Path) -> Option<Meta> {
    Meta::read(path).ok()
}

pub fn run(args: &Args) -> Result<(), Failure> {
    out_file("--out", &args.out)?;
    let plan = args.spec.as_deref().map(SweepPlan::load).transpose()?;
    let first = args.parts.iter().find_map(|p| meta(p));
    let robust = first.as_ref().is_some_and(|m| m.robust);
    let plan = match plan {
        Some(plan) if robust && plan.robust.is_none() => {
            return usage!(
                "--spec: `{}` has no [robust] table, but the parts are a robust sweep's runs",
                plan.name
            );
        }
        // Checked before anything is written (merge checks that the parts
        // share one hash).
        Some(plan) if robust && first.is_some_and(|m| m.spec.hash != plan.hash) => {
            return usage!(
                "--spec: `{}` is not the sweep file the parts ran (its hash differs: edited since?)",
                args.spec.as_deref().unwrap_or(Path::new("")).display()
            );
        }
        Some(plan) => Some(plan),
        None if robust => {
            return usage!(
                "--spec: the parts are a robust sweep's runs; give its sweep file (--spec SPEC.toml) to write the per-point file"
            );
        }
        None => None,
    };
    let runs_out = if robust {
        points::samples_path(&args.out)
    } else {
        args.out.clone()
    };
    let parts: Vec<&Path> = args.parts.iter().map(PathBuf::as_path).collect();
    let rows = merge::merge(&parts, &runs_out)?;
    eprintln!(
        "{}: {rows} rows from {} parts",
        runs_out.display(),
        parts.len()
    );
    let Some(plan) = plan.filter(|_| robust) else {
        return Ok(());
    };
    let merged = Meta::read(&runs_out)?;
    points::write(&plan, &runs_out, &merged, &args.out)?;
    eprintln!(
        "{}: {} design points",
        args.out.display(),
        plan.points.len()
    );
    Ok(())
}
