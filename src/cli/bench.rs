//! `bench`: runs/s and RK4 steps/s of the GPU and CPU backends on one plan.

use std::path::PathBuf;

use clap::ValueEnum;

use shiftsweep::backend::Backend;
use shiftsweep::report;
use shiftsweep::sweep::SweepPlan;
use shiftsweep::{bench, sweep};

use super::Failure;
use super::args::{BackendArg, DeviceArgs, PrecisionArg, at_least, print_json, runs_line};

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum BenchBackend {
    /// The GPU (any adapter, software ones too) where there is one, and the CPU.
    All,
    Cpu,
    Gpu,
}

#[derive(clap::Args)]
pub struct Args {
    /// The sweep whose factor ranges the runs are drawn from; the shipped
    /// upshift grid if none.
    spec: Option<PathBuf>,
    /// Runs per backend, drawn uniformly over the factor ranges.
    #[arg(long, default_value_t = 4096, value_name = "N", value_parser = at_least::<1>)]
    runs: usize,
    #[arg(long, value_enum, default_value = "all")]
    backend: BenchBackend,
    /// The GPU adapter whose name contains NAME; also SHIFTSWEEP_ADAPTER.
    #[arg(long, value_name = "NAME")]
    adapter: Option<String>,
    #[arg(long, value_enum, default_value = "f32")]
    precision: PrecisionArg,
    #[arg(long)]
    json: bool,
}

pub fn run(args: &Args) -> Result<(), Failure> {
    let plan = match &args.spec {
        Some(path) => SweepPlan::load(path)?,
        None => sweep::shipped::upshift_grid(),
    };
    let device = |backend| DeviceArgs {
        backend,
        adapter: args.adapter.clone(),
    };
    let mut backends: Vec<Box<dyn Backend>> = Vec::new();
    if args.backend != BenchBackend::Cpu {
        match (device(BackendArg::Gpu).open(args.precision), args.backend) {
            (Ok(g), _) => backends.push(g),
            (Err(f), BenchBackend::All) => {
                eprintln!("bench: no GPU backend ({})", super::message(&f.error))
            }
            (Err(f), _) => return Err(f),
        }
    }
    if args.backend != BenchBackend::Gpu {
        backends.push(device(BackendArg::Cpu).open(args.precision)?);
    }
    let models = bench::points(&plan, args.runs, 0x5eed);
    let mut timings = Vec::new();
    for b in &backends {
        eprintln!("bench: {}", runs_line(&plan.name, args.runs, b.as_ref()));
        let t = bench::time(b.as_ref(), &models, &|_| {});
        eprintln!(
            "bench: {}: {:.3} s, {:.0} runs/s, {:.3e} steps/s",
            t.backend, t.wall_s, t.runs_per_s, t.steps_per_s
        );
        timings.push(t);
    }
    if args.json {
        print_json(&timings)
    } else {
        print!("{}", report::bench_table(&timings));
        Ok(())
    }
}
