//! `map`: a grid sweep's response maps over every pair of factors, with
//! their local sensitivity (gradients, the most influential factor).

use std::path::PathBuf;

use shiftsweep::map::{self, lattice::Lattice};
use shiftsweep::results::Table;
use shiftsweep::sweep::SweepPlan;

use super::args::{Running, out_dir};
use super::{Failure, Within, usage};

#[derive(clap::Args)]
pub struct Args {
    /// A sweep file with a grid design.
    spec: PathBuf,
    /// Where the PNGs and slice CSVs go (and results.csv when the sweep runs).
    #[arg(long, value_name = "DIR")]
    out_dir: PathBuf,
    /// The sweep's results; without it the sweep runs into DIR/results.csv.
    #[arg(long, value_name = "FILE.csv")]
    data: Option<PathBuf>,
    /// Holds a factor at the grid level nearest VALUE (repeatable; the others
    /// sit at the level nearest their mid-range).
    #[arg(long = "at", value_name = "FACTOR=VALUE")]
    at: Vec<String>,
    #[command(flatten)]
    running: Running,
}

/// `--at FACTOR=VALUE` as level indices over the mid-range defaults.
fn fixed_levels(plan: &SweepPlan, lattice: &Lattice, at: &[String]) -> Result<Vec<usize>, Failure> {
    let mut fixed = map::mid_levels(plan, lattice);
    for a in at {
        let Some((name, value)) = a.split_once('=') else {
            return usage!("--at `{a}`: expected FACTOR=VALUE");
        };
        let (name, value) = (name.trim(), value.trim());
        let Some(k) = plan.factors.iter().position(|f| f.name == name) else {
            let hint =
                shiftsweep::suggest::nearest(name, plan.factors.iter().map(|f| f.name.as_str()))
                    .map(|s| format!(" (did you mean `{s}`?)"))
                    .unwrap_or_default();
            return usage!("--at: `{name}` is not a factor of the sweep{hint}");
        };
        let f = &plan.factors[k];
        let Some(v) = value.parse().ok().filter(|v: &f64| v.is_finite()) else {
            return usage!("--at {name}: `{value}` is not a number");
        };
        if v < f.low || v > f.high {
            return usage!(
                "--at {name} = {v} lies outside the factor's range [{}, {}]",
                f.low,
                f.high
            );
        }
        fixed[k] = lattice.nearest(k, v);
        let level = lattice.levels[k][fixed[k]];
        if level != v {
            eprintln!("--at {name} = {v}: the nearest grid level, {level}");
        }
    }
    Ok(fixed)
}

pub fn run(args: &Args) -> Result<(), Failure> {
    let plan = SweepPlan::load(&args.spec)?;
    let lattice = Lattice::of(&plan).map_err(|error| Within {
        context: args.spec.display().to_string(),
        error,
    })?;
    let fixed = fixed_levels(&plan, &lattice, &args.at)?;
    out_dir("--out-dir", &args.out_dir)?;
    let data = match &args.data {
        Some(d) => d.clone(),
        None => {
            let out = args.out_dir.join("results.csv");
            let backend = args.running.backend()?;
            args.running.sweep(&plan, backend.as_ref(), &out)?;
            out
        }
    };
    let table = Table::read(&data, &plan.factor_names(), &plan.output_names())?;
    let (fields, absent) = lattice.fields(&table).map_err(|error| Within {
        context: format!("{} (the grid of {})", data.display(), args.spec.display()),
        error,
    })?;
    if absent > 0 {
        eprintln!(
            "{}: no row for {absent} of the grid's {} points (drawn as no value)",
            data.display(),
            lattice.len()
        );
    }
    let files = map::grid_maps(&plan, &lattice, &fields, &fixed, &args.out_dir)?;
    let pngs = files
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .count();
    if !args.running.quiet {
        eprintln!(
            "wrote {pngs} PNGs and {} slice CSVs in {}",
            files.len() - pngs,
            args.out_dir.display()
        );
    }
    Ok(())
}
