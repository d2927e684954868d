//! `bench`: runs/s and RK4 steps/s of the GPU and CPU backends on one plan;
//! with `--work-precision`, error against the reference versus runs/s over
//! step sizes.

use std::path::PathBuf;

use clap::ValueEnum;

use shiftsweep::backend::Backend;
use shiftsweep::metrics::Record;
use shiftsweep::report;
use shiftsweep::sweep::SweepPlan;
use shiftsweep::{bench, sweep, workprecision};

use super::args::{
    BackendArg, DeviceArgs, PrecisionArg, at_least, out_file, print_json, runs_line,
};
use super::{Failure, Usage};

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum BenchBackend {
    /// The GPU (any adapter, software ones too) where there is one, and the CPU.
    All,
    Cpu,
    Gpu,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum BenchPrecision {
    F32,
    F64,
    Both,
}

impl BenchPrecision {
    fn each(self) -> Vec<PrecisionArg> {
        match self {
            BenchPrecision::F32 => vec![PrecisionArg::F32],
            BenchPrecision::F64 => vec![PrecisionArg::F64],
            BenchPrecision::Both => vec![PrecisionArg::F32, PrecisionArg::F64],
        }
    }
}

#[derive(clap::Args)]
pub struct Args {
    /// The sweep whose factor ranges the runs are drawn from; the shipped
    /// upshift grid if none (with --work-precision: the shipped upshift and
    /// downshift grids' factors together).
    spec: Option<PathBuf>,
    /// Runs per backend, drawn uniformly over the factor ranges [default:
    /// 4096; 32 with --work-precision].
    #[arg(long, value_name = "N", value_parser = at_least::<1>)]
    runs: Option<usize>,
    #[arg(long, value_enum, default_value = "all")]
    backend: BenchBackend,
    /// Times each backend N times on the same runs and reports the median
    /// and the best (a shared machine's load changes between repetitions).
    #[arg(
        long,
        value_name = "N",
        default_value = "1",
        value_parser = at_least::<1>,
        conflicts_with = "work_precision"
    )]
    repeat: usize,
    /// The GPU adapter whose name contains NAME; also SHIFTSWEEP_ADAPTER.
    #[arg(long, value_name = "NAME")]
    adapter: Option<String>,
    #[arg(long, value_enum, default_value = "f32")]
    precision: BenchPrecision,
    /// Error against the f64 reference and runs/s at dt = 8, 4, 2, 1, 0.5 ms.
    #[arg(long)]
    work_precision: bool,
    /// With --work-precision: a log-log plot of error against runs/s.
    #[arg(long, value_name = "FILE.png", requires = "work_precision")]
    plot: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

/// The backends `args` asks for, in each precision.
fn backends(args: &Args) -> Result<Vec<Box<dyn Backend>>, Failure> {
    let device = |backend| DeviceArgs {
        backend,
        adapter: args.adapter.clone(),
    };
    let mut out: Vec<Box<dyn Backend>> = Vec::new();
    for precision in args.precision.each() {
        if args.backend != BenchBackend::Cpu {
            match (device(BackendArg::Gpu).open(precision), args.backend) {
                (Ok(g), _) => out.push(g),
                (Err(f), BenchBackend::All) => {
                    eprintln!("bench: no GPU backend ({})", super::message(&f.error))
                }
                (Err(f), _) => return Err(f),
            }
        }
        if args.backend != BenchBackend::Gpu {
            out.push(device(BackendArg::Cpu).open(precision)?);
        }
    }
    Ok(out)
}

pub fn run(args: &Args) -> Result<(), Failure> {
    if args.work_precision {
        return work_precision(args);
    }
    let plan = match &args.spec {
        Some(path) => SweepPlan::load(path)?,
        None => sweep::shipped::upshift_grid(),
    };
    let backends = backends(args)?;
    let runs = args.runs.unwrap_or(4096);
    let models = bench::points(&plan, runs, 0x5eed);
    let mut timings = Vec::new();
    for b in &backends {
        eprintln!("bench: {}", runs_line(&plan.name, runs, b.as_ref()));
        let record = Record::of(&plan.responses);
        let t = bench::time(b.as_ref(), &models, &record, args.repeat, &|_| {})?;
        if let Some(r) = t.rates {
            eprintln!("bench: processor before it: {}", r.line());
        }
        if args.repeat == 1 {
            eprintln!(
                "bench: {}: {:.3} s, {:.0} runs/s, {:.3e} steps/s",
                t.backend, t.wall_s, t.runs_per_s, t.steps_per_s
            );
        } else {
            eprintln!(
                "bench: {}: median of {} {:.3} s, {:.0} runs/s (best {:.0}), {:.3e} steps/s",
                t.backend, args.repeat, t.wall_s, t.runs_per_s, t.best_runs_per_s, t.steps_per_s
            );
        }
        timings.push(t);
    }
    if args.json {
        print_json(&timings)
    } else {
        print!("{}", report::bench_table(&timings));
        Ok(())
    }
}

/// `bench --work-precision`: every backend at every dt of the diagram on the
/// same drawn strategies, against the reference at that dt.
fn work_precision(args: &Args) -> Result<(), Failure> {
    let plans = match &args.spec {
        Some(path) => vec![SweepPlan::load(path)?],
        None => vec![
            sweep::shipped::upshift_grid(),
            sweep::shipped::downshift_grid(),
        ],
    };
    if let Some(plot) = &args.plot {
        out_file("--plot", plot)?;
    }
    let backends = backends(args)?;
    let runs = args.runs.unwrap_or(32);
    let params = workprecision::draw(&plans, runs, 0x5eed).map_err(|e| Usage(e.to_string()))?;
    let mut points = Vec::new();
    for &dt in &workprecision::STEPS {
        let models = workprecision::at_dt(&params, dt).map_err(|e| Usage(e.to_string()))?;
        eprintln!(
            "bench: dt = {} ms: {runs} runs on the reference",
            report::short(dt * 1e3)
        );
        let want = workprecision::reference_outcomes(&models, &|_| {});
        for b in &backends {
            let p = workprecision::measure(b.as_ref(), &models, &want, &|_| {})?;
            eprintln!(
                "bench: dt = {} ms, {} {}: {:.0} runs/s, worst relative error {:.2e}, event times {:.2e} s",
                report::short(dt * 1e3),
                p.backend,
                p.precision,
                p.runs_per_s,
                p.worst_relative(),
                p.class(workprecision::Class::EventTime).worst,
            );
            points.push(p);
        }
    }
    if let Some(plot) = &args.plot {
        report::work_precision_plot(&points, plot)?;
        eprintln!("bench: wrote {}", plot.display());
    }
    if args.json {
        print_json(&serde_json::json!({
            "strategies": params
                .iter()
                .map(|p| plans
                    .iter()
                    .flat_map(|pl| &pl.factors)
                    .map(|f| (f.key.clone(), serde_json::Value::from(p.get(&f.key))))
                    .collect::<serde_json::Map<_, _>>())
                .collect::<Vec<_>>(),
            "points": points,
        }))
    } else {
        print!("{}", report::work_precision_table(&points));
        Ok(())
    }
}
