//! `sensitivity`: first-order and total Sobol' indices of every response,
//! from Saltelli's scheme on the simulator and on the fitted surfaces.

use std::path::{Path, PathBuf};

use shiftsweep::backend::Backend;
use shiftsweep::optimize::surrogate::Surfaces;
use shiftsweep::pipeline;
use shiftsweep::report;
use shiftsweep::results::Table;
use shiftsweep::sensitivity::study;
use shiftsweep::sweep::SweepPlan;

use super::args::{Running, at_least, out_file, print_json, write};
use super::{Failure, Within, usage};

#[derive(clap::Args)]
pub struct Args {
    /// The sweep file: its factors, ranges, model and responses.
    spec: PathBuf,
    /// Base samples N: the scheme simulates N·(d + 2) runs.
    #[arg(long, value_name = "N", value_parser = at_least::<2>)]
    samples: usize,
    /// Seed of the scrambled Sobol' sequence.
    #[arg(long, default_value_t = 0)]
    seed: u32,
    /// The sweep's own results, to fit the surfaces; without it the sweep's
    /// design runs first.
    #[arg(long, value_name = "FILE.csv")]
    data: Option<PathBuf>,
    /// Keeps the scheme's runs as a results CSV (with --resume, an
    /// interrupted scheme continues from its .partial).
    #[arg(long, value_name = "FILE.csv")]
    runs: Option<PathBuf>,
    /// Writes the indices as CSV.
    #[arg(long, value_name = "FILE.csv")]
    out: Option<PathBuf>,
    #[command(flatten)]
    running: Running,
    /// `{"<response>": {"<factor>": {"S1", "S1_ci", "ST", "ST_ci", "surface"}}}`.
    #[arg(long)]
    json: bool,
}

/// The surfaces of the sweep's responses from its results (`data`) or, when
/// none are given, from its design run into `scratch`.
fn surfaces(
    plan: &SweepPlan,
    data: Option<&Path>,
    scratch: &Path,
    backend: &dyn Backend,
    running: &Running,
) -> Result<Surfaces, Failure> {
    let data = match data {
        Some(d) => d.to_path_buf(),
        None => {
            let out = scratch.join("design.csv");
            running.sweep(plan, backend, &out)?;
            out
        }
    };
    let fits = pipeline::fit_all(plan, &data)?;
    Ok(Surfaces::of(&fits))
}

pub fn run(args: &Args) -> Result<(), Failure> {
    if args.running.resume && args.runs.is_none() {
        return usage!("--resume continues the scheme kept by --runs FILE.csv; name that file");
    }
    let plan = SweepPlan::load(&args.spec)?;
    let scheme = study::plan(&plan, args.samples, args.seed).map_err(|error| Within {
        context: format!("{}: Saltelli's scheme", args.spec.display()),
        error,
    })?;
    for (flag, path) in [("--runs", &args.runs), ("--out", &args.out)] {
        if let Some(path) = path {
            out_file(flag, path)?;
        }
    }
    let backend = args.running.backend()?;
    let scratch = tempfile::tempdir().map_err(|error| Within {
        context: "cannot create a scratch directory".into(),
        error,
    })?;
    let surfaces = surfaces(
        &plan,
        args.data.as_deref(),
        scratch.path(),
        backend.as_ref(),
        &args.running,
    )?;
    let runs = args
        .runs
        .clone()
        .unwrap_or_else(|| scratch.path().join("saltelli.csv"));
    args.running.sweep(&scheme, backend.as_ref(), &runs)?;
    let table = Table::read(&runs, &scheme.factor_names(), &scheme.output_names())?;
    let results = study::analyse(&scheme, &table, &surfaces).map_err(|error| Within {
        context: runs.display().to_string(),
        error,
    })?;
    if let Some(path) = &args.out {
        let csv = report::sensitivity::csv(&plan, &results);
        write(path, "indices", csv.as_bytes())?;
    }
    if args.json {
        print_json(&report::sensitivity::json(&plan, &results))?;
    } else {
        print!(
            "{}",
            report::sensitivity::table(&plan, args.samples, &results)
        );
    }
    Ok(())
}
