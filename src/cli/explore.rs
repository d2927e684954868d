//! The `map` and `sensitivity` commands: response maps of a grid sweep with
//! their local sensitivity, and Sobol' indices on the simulator and on the
//! fitted surfaces.

use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow};

use shiftsweep::backend::Backend;
use shiftsweep::map::{self, lattice::Lattice};
use shiftsweep::optimize::surrogate::Surfaces;
use shiftsweep::pipeline;
use shiftsweep::report::{self, AtomicFile};
use shiftsweep::rsm::data::Table;
use shiftsweep::sensitivity::study;
use shiftsweep::sweep::SweepPlan;

use super::{Failure, Running, bad, make_out_dir};

#[derive(clap::Args)]
pub struct MapArgs {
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

#[derive(clap::Args)]
pub struct SensitivityArgs {
    /// The sweep file: its factors, ranges, model and responses.
    spec: PathBuf,
    /// Base samples N: the scheme simulates N·(d + 2) runs.
    #[arg(long, value_name = "N")]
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

/// `--at FACTOR=VALUE` as level indices over the mid-range defaults.
fn fixed_levels(plan: &SweepPlan, lattice: &Lattice, at: &[String]) -> Result<Vec<usize>, Failure> {
    let mut fixed = map::mid_levels(plan, lattice);
    for a in at {
        let (name, value) = a
            .split_once('=')
            .ok_or_else(|| bad(anyhow!("--at `{a}`: expected FACTOR=VALUE")))?;
        let (name, value) = (name.trim(), value.trim());
        let k = plan
            .factors
            .iter()
            .position(|f| f.name == name)
            .ok_or_else(|| {
                let hint = shiftsweep::suggest::nearest(
                    name,
                    plan.factors.iter().map(|f| f.name.as_str()),
                )
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default();
                bad(anyhow!("--at: `{name}` is not a factor of the sweep{hint}"))
            })?;
        let f = &plan.factors[k];
        let v: f64 = value
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| bad(anyhow!("--at {name}: `{value}` is not a number")))?;
        if v < f.low || v > f.high {
            return Err(bad(anyhow!(
                "--at {name} = {v} lies outside the factor's range [{}, {}]",
                f.low,
                f.high
            )));
        }
        fixed[k] = lattice.nearest(k, v);
        let level = lattice.levels[k][fixed[k]];
        if level != v {
            eprintln!("--at {name} = {v}: the nearest grid level, {level}");
        }
    }
    Ok(fixed)
}

pub fn map_command(args: &MapArgs) -> Result<(), Failure> {
    let plan = SweepPlan::load(&args.spec).map_err(bad)?;
    let spec = args.spec.display();
    let lattice = Lattice::of(&plan).map_err(|m| bad(anyhow!("{spec}: {m}")))?;
    let fixed = fixed_levels(&plan, &lattice, &args.at)?;
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("{}: cannot create the directory", args.out_dir.display()))
        .map_err(bad)?;
    let data = match &args.data {
        Some(d) => d.clone(),
        None => {
            let out = args.out_dir.join("results.csv");
            let backend = args.running.backend()?;
            args.running.sweep(&plan, backend.as_ref(), &out)?;
            out
        }
    };
    let table = Table::read(&data, &plan.factor_names(), &plan.response_names()).map_err(bad)?;
    let (fields, absent) = lattice
        .fields(&table)
        .map_err(|m| bad(anyhow!("{}: {m} of {spec}", data.display())))?;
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
    let fits = pipeline::fit_all(plan, &data).map_err(bad)?;
    Ok(Surfaces::of(&fits))
}

pub fn sensitivity_command(args: &SensitivityArgs) -> Result<(), Failure> {
    let plan = SweepPlan::load(&args.spec).map_err(bad)?;
    let spec = args.spec.display();
    if args.samples < 2 {
        return Err(bad(anyhow!("--samples must be at least 2")));
    }
    let scheme = study::plan(&plan, args.samples, args.seed)
        .map_err(|m| bad(anyhow!("{spec}: Saltelli's scheme: {m}")))?;
    for path in [&args.runs, &args.out].into_iter().flatten() {
        make_out_dir(path)?;
    }
    if args.running.resume && args.runs.is_none() {
        return Err(bad(anyhow!(
            "--resume continues the scheme kept by --runs FILE.csv; name that file"
        )));
    }
    let backend = args.running.backend()?;
    let scratch = tempfile::tempdir().context("cannot create a scratch directory")?;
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
    let table = Table::read(&runs, &scheme.factor_names(), &scheme.response_names())?;
    let results = study::analyse(&scheme, &table, &surfaces)
        .map_err(|m| anyhow!("{}: {m}", runs.display()))?;
    if let Some(path) = &args.out {
        AtomicFile::write(path, report::sensitivity::csv(&plan, &results).as_bytes())
            .with_context(|| format!("{}: cannot write the indices", path.display()))?;
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report::sensitivity::json(&plan, &results))?
        );
    } else {
        print!(
            "{}",
            report::sensitivity::table(&plan, args.samples, &results)
        );
    }
    Ok(())
}
