//! The `shiftsweep` command line: parses arguments into validated inputs and
//! wires the library's stages together. Exit status 0 on success, 2 on bad
//! input (the message names the file, key or flag), 1 on other failures.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};

use shiftsweep::backend::{Backend, CpuLockstep};
use shiftsweep::gpu::{ADAPTER_ENV, AdapterError, GpuError, GpuLockstep, Request};
use shiftsweep::integrate::{self, Method, Precision, reference};
use shiftsweep::metrics::{catalogue, response_index};
use shiftsweep::model::{Bound, Model, Params, SCALAR_KEYS, WINDOW_KEYS};
use shiftsweep::optimize::pattern;
use shiftsweep::optimize::simulator::Simulator;
use shiftsweep::optimize::surrogate::Surfaces;
use shiftsweep::pipeline::{self, On, PipelineError};
use shiftsweep::report::figures::{Recording, run_picture};
use shiftsweep::report::{self, AtomicFile, TraceWriter};
use shiftsweep::rsm::{self, ModelChoice, data::Data, terms::Order};
use shiftsweep::sweep::SweepPlan;
use shiftsweep::sweep::merge::{self, MergeError};
use shiftsweep::sweep::run::{self as sweep_run, RunError, Shard};
use shiftsweep::{bench, validate};

#[path = "cli/explore.rs"]
mod explore;

#[derive(Parser)]
#[command(
    name = "shiftsweep",
    version,
    about = "Shift-strategy sweeps of a helicopter two-speed drivetrain"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// One run of the default (or given) model and schedule; prints every response.
    Simulate(SimulateArgs),
    /// Runs every point of a sweep file; one CSV row per run.
    Sweep(SweepArgs),
    /// Rejoins the parts of a sharded sweep into the unsharded file.
    Merge(MergeArgs),
    /// Fits a response surface to a results CSV and prints its ANOVA.
    Fit(FitArgs),
    /// Optimises an objective of a sweep file on its fitted surfaces or on the
    /// simulator, and simulates the optimum.
    Optimize(OptimizeArgs),
    /// The main job: sweep, fit every response, optimise every objective,
    /// report (results.csv, fits.json, anova.md, optimum.csv, report.md).
    Run(RunArgs),
    /// Checks a backend against the f64 reference integrator on points spread
    /// over a sweep; exits 1 if any response exceeds its tolerance.
    Validate(ValidateArgs),
    /// Throughput of the GPU and CPU backends on one plan: runs/s and RK4 steps/s.
    Bench(BenchArgs),
    /// Heatmaps of every response over every pair of factors of a grid sweep,
    /// with gradients and the most influential factor (PNG, slice CSV).
    Map(explore::MapArgs),
    /// First-order and total Sobol' indices of every response (Saltelli's
    /// scheme on the simulator, and on the fitted surfaces).
    Sensitivity(explore::SensitivityArgs),
    /// Lists every model and schedule key with its default and meaning.
    Keys,
}

#[derive(clap::Args)]
struct ValidateArgs {
    /// The sweep file (TOML).
    spec: PathBuf,
    #[command(flatten)]
    device: DeviceArgs,
    #[arg(long, value_enum, default_value = "f32")]
    precision: PrecisionArg,
    /// Points of the sweep to check, spread evenly over its runs.
    #[arg(long, default_value_t = 32, value_name = "N")]
    samples: usize,
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum BenchBackend {
    /// The GPU (any adapter, software ones too) where there is one, and the CPU.
    All,
    Cpu,
    Gpu,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// The sweep whose factor ranges the runs are drawn from; the shipped
    /// upshift grid if none.
    spec: Option<PathBuf>,
    /// Runs per backend, drawn uniformly over the factor ranges.
    #[arg(long, default_value_t = 4096, value_name = "N")]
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

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum BackendArg {
    /// A hardware GPU if there is one, else the CPU lockstep backend.
    Auto,
    /// The lockstep integrator on every core (rayon, SIMD lanes).
    Cpu,
    /// The WGSL kernel on a wgpu adapter; a software one (lavapipe) if no other.
    Gpu,
}

/// Where the runs are integrated.
#[derive(clap::Args)]
struct DeviceArgs {
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendArg,
    /// The GPU adapter whose name contains NAME (case-insensitive); also
    /// SHIFTSWEEP_ADAPTER.
    #[arg(long, value_name = "NAME")]
    adapter: Option<String>,
}

#[derive(clap::Args)]
struct SweepArgs {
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
    #[arg(long, value_name = "K/N")]
    shard: Option<Shard>,
    /// Continue an interrupted sweep from FILE.csv.partial.
    #[arg(long)]
    resume: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Runs per checkpointed chunk (default: about a second of work).
    #[arg(long, value_name = "N")]
    chunk: Option<usize>,
}

#[derive(Clone, Copy, ValueEnum)]
enum ModelArg {
    Linear,
    #[value(name = "2fi")]
    TwoFi,
    Quadratic,
    Cubic,
    /// The highest order the sequential sums of squares find significant (0.05).
    Auto,
}

#[derive(clap::Args)]
struct FitArgs {
    /// A results CSV (`run,<factors>,status,<responses>`).
    data: PathBuf,
    /// The factor columns, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    factors: Vec<String>,
    /// The response column.
    #[arg(long)]
    response: String,
    #[arg(long, value_enum, default_value = "quadratic")]
    model: ModelArg,
    /// Hierarchical backward elimination at this significance level.
    #[arg(long, value_name = "ALPHA")]
    reduce: Option<f64>,
    /// Keeps rows whose status is not ok.
    #[arg(long)]
    include_failed: bool,
    /// Prints every number as JSON.
    #[arg(long)]
    json: bool,
    /// Writes the coefficients as CSV (term, coef_actual, coef_coded, se, t, p).
    #[arg(long, value_name = "FILE.csv")]
    surface: Option<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
enum OnArg {
    /// The fitted response surfaces (interior point, multi-start).
    Surrogate,
    /// The simulator itself (a coarse pass, then batched pattern search).
    Simulator,
}

#[derive(clap::Args)]
struct OptimizeArgs {
    /// The sweep file with the `[[objective]]` tables.
    spec: PathBuf,
    /// The sweep's results CSV (needed for the surfaces; on the simulator it
    /// adds the surface optimum as a start and the predictions).
    #[arg(long, value_name = "FILE.csv")]
    data: Option<PathBuf>,
    /// The objective's name.
    #[arg(long, required_unless_present = "pareto")]
    objective: Option<String>,
    #[arg(long, value_enum, default_value = "surrogate")]
    on: OnArg,
    /// The trade-off of two responses on the surfaces (ε-constraints), as CSV
    /// on stdout (with --objective, its constraints apply).
    #[arg(long, value_delimiter = ',', num_args = 1, value_name = "R1,R2")]
    pareto: Option<Vec<String>>,
    /// Points on the Pareto front.
    #[arg(long, default_value_t = 21, value_name = "N")]
    points: usize,
    /// Where the simulations run.
    #[command(flatten)]
    device: DeviceArgs,
    /// Precision of the simulations.
    #[arg(long, value_enum, default_value = "f64")]
    precision: PrecisionArg,
    /// Mesh size (coded units) that ends the search on the simulator.
    #[arg(long, default_value_t = 1e-3)]
    tol: f64,
    /// Most runs the search on the simulator may use.
    #[arg(long, default_value_t = 5000, value_name = "N")]
    max_runs: usize,
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct RunArgs {
    /// The sweep file; without one, both shipped paper pipelines run, into
    /// DIR/paper-upshift-bbd and DIR/paper-downshift-bbd.
    spec: Option<PathBuf>,
    #[arg(long, value_name = "DIR")]
    out_dir: PathBuf,
    #[command(flatten)]
    running: Running,
}

/// How a command runs the sweep it needs.
#[derive(clap::Args)]
struct Running {
    #[command(flatten)]
    device: DeviceArgs,
    #[arg(long, value_enum, default_value = "f32")]
    precision: PrecisionArg,
    /// Continue an interrupted sweep from its .partial file.
    #[arg(long)]
    resume: bool,
    /// No progress bar or summary lines.
    #[arg(long)]
    quiet: bool,
}

impl Running {
    fn backend(&self) -> Result<Box<dyn Backend>, Failure> {
        make_backend(&self.device, self.precision)
    }

    fn options(&self) -> sweep_run::Options {
        sweep_run::Options {
            shard: None,
            resume: self.resume,
            progress: !self.quiet,
            chunk: None,
        }
    }

    /// `name: N runs on cpu (adapter), f32` on stderr, unless quiet.
    fn announce(&self, plan: &SweepPlan, backend: &dyn Backend) {
        if !self.quiet {
            eprintln!(
                "{}: {} runs on {} ({}), {}",
                plan.name,
                plan.runs(),
                backend.name(),
                backend.adapter(),
                backend.precision().name()
            );
        }
    }

    /// Runs every point of `plan` into the results CSV `out`.
    fn sweep(
        &self,
        plan: &SweepPlan,
        backend: &dyn Backend,
        out: &std::path::Path,
    ) -> Result<(), Failure> {
        self.announce(plan, backend);
        sweep_run::run(plan, backend, &self.options(), out).map_err(sweep_failure)?;
        Ok(())
    }
}

#[derive(clap::Args)]
struct MergeArgs {
    /// The parts (each with its .meta.json beside it).
    #[arg(required = true)]
    parts: Vec<PathBuf>,
    #[arg(long, value_name = "FILE.csv")]
    out: PathBuf,
}

#[derive(clap::Args)]
struct ModelArgs {
    /// A TOML model file (tables by the keys' dotted prefixes).
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    /// Overrides one key, e.g. `--set clutch.pressure_max=1.0e6` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

impl ModelArgs {
    /// Defaults, then the model file, then the overrides in order; validated.
    fn params(&self) -> Result<Params, shiftsweep::model::ParamError> {
        let mut p = Params::default();
        if let Some(path) = &self.model {
            p.apply_file(path)?;
        }
        for s in &self.set {
            p.apply_override(s)?;
        }
        Ok(p)
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum IntegratorArg {
    /// Fixed-step lockstep RK4 (the sweep and GPU algorithm).
    Rk4,
    /// Adaptive f64 Dormand–Prince 5(4) with located events.
    Reference,
}

#[derive(Clone, Copy, ValueEnum)]
enum PrecisionArg {
    F32,
    F64,
}

#[derive(clap::Args)]
struct SimulateArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Which integrator runs.
    #[arg(long, value_enum, default_value = "rk4")]
    integrator: IntegratorArg,
    /// Precision of the rk4 integrator.
    #[arg(long, value_enum, default_value = "f64")]
    precision: PrecisionArg,
    /// Fixed step, s (shorthand for --set sim.dt=DT).
    #[arg(long)]
    dt: Option<f64>,
    /// Relative tolerance of the reference integrator.
    #[arg(long, default_value_t = 1e-10)]
    rtol: f64,
    /// Writes the time series of every signal as CSV.
    #[arg(long, value_name = "FILE.csv")]
    trace: Option<PathBuf>,
    /// Keep every N-th sample in the trace.
    #[arg(long, default_value_t = 10, value_name = "N")]
    every: usize,
    /// Draws the main signals over time as PNG (windows shaded, clutch
    /// events marked).
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// Prints `{"status": ..., "responses": {...}}`.
    #[arg(long)]
    json: bool,
}

/// A failure and the exit status it maps to.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

/// Bad input: exit status 2.
fn bad(error: impl Into<anyhow::Error>) -> Failure {
    Failure {
        code: 2,
        error: error.into(),
    }
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure {
            code: 1,
            error: e.into(),
        }
    }
}

fn simulate(args: &SimulateArgs) -> Result<(), Failure> {
    let mut params = args.model.params().map_err(bad)?;
    if let Some(dt) = args.dt {
        params.dt = dt;
    }
    if !(args.rtol > 0.0 && args.rtol < 1.0) {
        return Err(bad(anyhow::anyhow!(
            "--rtol {} must lie in (0, 1)",
            args.rtol
        )));
    }
    let model = Model::new(params).map_err(bad)?;
    let method = match args.integrator {
        IntegratorArg::Rk4 => Method::Rk4(precision(args.precision)),
        IntegratorArg::Reference => Method::Reference(reference::Tolerance {
            rtol: args.rtol,
            ..Default::default()
        }),
    };
    let steps = model.params.steps();
    let mut trace = match &args.trace {
        Some(path) => Some(
            TraceWriter::create(path, model.params.dt, args.every, steps)
                .with_context(|| format!("{}: cannot create the trace", path.display()))
                .map_err(bad)?,
        ),
        None => None,
    };
    if let Some(path) = &args.plot {
        make_out_dir(path)?;
    }
    let mut recording = args.plot.as_ref().map(|_| Recording::new(&model.params));
    let outcome = integrate::simulate(&model, method, &mut |k, s| {
        if let Some(t) = trace.as_mut() {
            t.sample(k, s);
        }
        if let Some(r) = recording.as_mut() {
            r.sample(k, s);
        }
    });
    if let (Some(t), Some(path)) = (trace, &args.trace) {
        t.commit()
            .with_context(|| format!("{}: cannot write the trace", path.display()))?;
    }
    if let (Some(r), Some(path)) = (recording, &args.plot) {
        let integrator = match args.integrator {
            IntegratorArg::Rk4 => format!("rk4 {}", precision(args.precision).name()),
            IntegratorArg::Reference => "reference".into(),
        };
        run_picture(
            path,
            &format!("simulate ({integrator})"),
            &model.params,
            &r,
            &outcome,
        )?;
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report::responses_json(&outcome))?
        );
    } else {
        print!("{}", report::responses_table(&outcome));
    }
    Ok(())
}

/// The backend `--backend` and `--adapter` name. `auto` falls back to the CPU
/// (saying why on stderr) unless an adapter was named.
fn make_backend(d: &DeviceArgs, p: PrecisionArg) -> Result<Box<dyn Backend>, Failure> {
    let precision = precision(p);
    let name = d
        .adapter
        .clone()
        .or_else(|| std::env::var(ADAPTER_ENV).ok().filter(|n| !n.is_empty()));
    let cpu = || Box::new(CpuLockstep { precision });
    let gpu_failure = |e: GpuError| match e {
        GpuError::Adapter(AdapterError::NoMatch { .. }) => bad(e),
        e => Failure::from(anyhow::Error::new(e).context("--backend gpu")),
    };
    Ok(match d.backend {
        BackendArg::Cpu => cpu(),
        BackendArg::Gpu => Box::new(
            GpuLockstep::open(Request::Gpu, name.as_deref(), precision).map_err(gpu_failure)?,
        ),
        BackendArg::Auto => match GpuLockstep::open(Request::Auto, name.as_deref(), precision) {
            Ok(g) => Box::new(g),
            Err(e) if name.is_some() => return Err(gpu_failure(e)),
            Err(e) => {
                eprintln!("backend auto: cpu, since {e}");
                cpu()
            }
        },
    })
}

fn precision(p: PrecisionArg) -> Precision {
    match p {
        PrecisionArg::F32 => Precision::F32,
        PrecisionArg::F64 => Precision::F64,
    }
}

/// Creates the directory a file will be written into, if it is missing.
fn make_out_dir(out: &std::path::Path) -> Result<(), Failure> {
    match out.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(d) if !d.is_dir() => std::fs::create_dir_all(d)
            .with_context(|| {
                format!(
                    "{}: cannot create the directory {}",
                    out.display(),
                    d.display()
                )
            })
            .map_err(bad),
        _ => Ok(()),
    }
}

/// A resume that does not fit is bad input; a file that cannot be written is not.
fn sweep_failure(e: RunError) -> Failure {
    match e {
        RunError::Resume { .. } => bad(e),
        RunError::Io { .. } => Failure::from(e),
    }
}

fn sweep(args: &SweepArgs) -> Result<(), Failure> {
    let plan = SweepPlan::load(&args.spec).map_err(bad)?;
    make_out_dir(&args.out)?;
    let backend = make_backend(&args.device, args.precision)?;
    let opts = sweep_run::Options {
        shard: args.shard,
        resume: args.resume,
        progress: !args.quiet,
        chunk: args.chunk,
    };
    let runs = sweep_run::shard_runs(plan.runs(), args.shard).len();
    if !args.quiet {
        eprintln!(
            "{}: {runs} runs on {} ({}), {}",
            plan.name,
            backend.name(),
            backend.adapter(),
            backend.precision().name()
        );
    }
    let summary =
        sweep_run::run(&plan, backend.as_ref(), &opts, &args.out).map_err(sweep_failure)?;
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

fn merge_parts(args: &MergeArgs) -> Result<(), Failure> {
    make_out_dir(&args.out)?;
    let parts: Vec<&std::path::Path> = args.parts.iter().map(|p| p.as_path()).collect();
    let rows = merge::merge(&parts, &args.out).map_err(|e| match e {
        MergeError::Mismatch(_) => bad(e),
        MergeError::Io { .. } => Failure::from(e),
    })?;
    eprintln!(
        "{}: {rows} rows from {} parts",
        args.out.display(),
        parts.len()
    );
    Ok(())
}

fn fit(args: &FitArgs) -> Result<(), Failure> {
    if let Some(a) = args.reduce
        && !(a > 0.0 && a < 1.0)
    {
        return Err(bad(anyhow::anyhow!("--reduce {a} must lie in (0, 1)")));
    }
    let data = Data::from_csv(
        &args.data,
        &args.factors,
        &args.response,
        args.include_failed,
    )
    .map_err(bad)?;
    let choice = match args.model {
        ModelArg::Linear => ModelChoice::Order(Order::Linear),
        ModelArg::TwoFi => ModelChoice::Order(Order::TwoFi),
        ModelArg::Quadratic => ModelChoice::Order(Order::Quadratic),
        ModelArg::Cubic => ModelChoice::Order(Order::Cubic),
        ModelArg::Auto => ModelChoice::Auto,
    };
    let analysis = rsm::analyse(&data, choice, args.reduce)
        .with_context(|| format!("{}: {}", args.data.display(), args.response))
        .map_err(bad)?;
    if data.failed > 0 && !args.include_failed {
        eprintln!(
            "{}: {} rows with a status other than ok left out (--include-failed keeps them)",
            args.data.display(),
            data.failed
        );
    }
    if data.missing > 0 {
        eprintln!(
            "{}: {} rows without a value of {} left out",
            args.data.display(),
            data.missing,
            args.response
        );
    }
    let subject = report::fit::Subject {
        response: &args.response,
        unit: response_index(&args.response)
            .ok()
            .map(|i| catalogue()[i].unit()),
        model: analysis.model_name(args.reduce),
        data: &data,
    };
    if let Some(path) = &args.surface {
        make_out_dir(path)?;
        AtomicFile::write(path, report::fit::surface_csv(&analysis).as_bytes())
            .with_context(|| format!("{}: cannot write the surface", path.display()))?;
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report::fit::json(&analysis, &subject))?
        );
    } else {
        print!("{}", report::fit::table(&analysis, &subject));
    }
    Ok(())
}

/// The shipped paper pipelines, embedded so `run` works from anywhere.
/// The shipped upshift grid, `bench`'s default plan.
const UPSHIFT_GRID: &str = include_str!("../sweeps/upshift-grid.toml");

const PAPER: [(&str, &str); 2] = [
    (
        "sweeps/paper-upshift-bbd.toml",
        include_str!("../sweeps/paper-upshift-bbd.toml"),
    ),
    (
        "sweeps/paper-downshift-bbd.toml",
        include_str!("../sweeps/paper-downshift-bbd.toml"),
    ),
];

fn pipeline_error(e: PipelineError) -> Failure {
    match e {
        PipelineError::Sweep(RunError::Resume { .. })
        | PipelineError::Data(_)
        | PipelineError::Objective(_) => bad(e),
        _ => Failure::from(e),
    }
}

fn run_job(args: &RunArgs) -> Result<(), Failure> {
    let plans: Vec<(SweepPlan, PathBuf)> = match &args.spec {
        Some(path) => vec![(SweepPlan::load(path).map_err(bad)?, args.out_dir.clone())],
        None => PAPER
            .iter()
            .map(|(file, text)| {
                let plan = SweepPlan::parse(text, file).map_err(bad)?;
                let dir = args.out_dir.join(&plan.name);
                Ok((plan, dir))
            })
            .collect::<Result<_, Failure>>()?,
    };
    let backend = args.running.backend()?;
    let opts = args.running.options();
    for (plan, dir) in &plans {
        args.running.announce(plan, backend.as_ref());
        let written = pipeline::run(plan, backend.as_ref(), &opts, dir).map_err(pipeline_error)?;
        for s in &written.strategies {
            let x: Vec<String> = plan
                .factors
                .iter()
                .zip(&s.x)
                .map(|(f, v)| format!("{} = {}", f.name, report::sig(*v, 6)))
                .collect();
            // Every objective's simulated value at this strategy (the
            // surface values are in report.md).
            let values: Vec<String> = plan
                .objectives
                .iter()
                .map(|o| {
                    let v = s.values(o).1.map(|v| report::sig(v, 6));
                    let mark = if s.feasible(o) == Some(false) {
                        " (violates a constraint)"
                    } else {
                        ""
                    };
                    format!("{} {}{mark}", o.name, v.unwrap_or_else(|| "—".into()))
                })
                .collect();
            println!(
                "{}: {:<10} {:<10} {}  simulated: {}",
                plan.name,
                s.name,
                s.status(),
                x.join(", "),
                values.join(", ")
            );
        }
        if !args.running.quiet {
            let files: Vec<String> = written
                .files
                .iter()
                .map(|p| p.display().to_string())
                .collect();
            eprintln!("wrote {}", files.join(", "));
        }
    }
    Ok(())
}

fn optimize(args: &OptimizeArgs) -> Result<(), Failure> {
    let plan = SweepPlan::load(&args.spec).map_err(bad)?;
    let spec = args.spec.display();
    let on = match args.on {
        OnArg::Surrogate => On::Surrogate,
        OnArg::Simulator => On::Simulator,
    };
    if !(args.tol > 0.0 && args.tol < 1.0) {
        return Err(bad(anyhow::anyhow!(
            "--tol {} must lie in (0, 1)",
            args.tol
        )));
    }
    let objective = match &args.objective {
        Some(name) => Some(
            plan.objectives
                .iter()
                .find(|o| o.name == *name)
                .ok_or_else(|| {
                    let names: Vec<&str> =
                        plan.objectives.iter().map(|o| o.name.as_str()).collect();
                    bad(anyhow::anyhow!(
                        "{spec}: no [[objective]] `{name}`{}",
                        if names.is_empty() {
                            " (the file defines none)".to_string()
                        } else {
                            format!(" (defined: {})", names.join(", "))
                        }
                    ))
                })?,
        ),
        None => None,
    };
    let fits = match &args.data {
        Some(data) => pipeline::fit_all(&plan, data).map_err(bad)?,
        None if on == On::Simulator && args.pareto.is_none() => Vec::new(),
        None => {
            return Err(bad(anyhow::anyhow!(
                "--data FILE.csv is needed to fit the surfaces (run `shiftsweep sweep {spec}` first)"
            )));
        }
    };
    let surfaces = Surfaces::of(&fits);
    let backend = make_backend(&args.device, args.precision)?;
    let sim = Simulator {
        plan: &plan,
        backend: backend.as_ref(),
    };
    if let Some(pair) = &args.pareto {
        let [a, b] = pair.as_slice() else {
            return Err(bad(anyhow::anyhow!("--pareto takes two responses, R1,R2")));
        };
        let mut r = [0; 2];
        for (slot, name) in r.iter_mut().zip([a, b]) {
            *slot = response_index(name).map_err(bad).and_then(|i| {
                plan.responses.contains(&i).then_some(i).ok_or_else(|| {
                    bad(anyhow::anyhow!(
                        "--pareto: `{name}` is not among {spec}'s responses"
                    ))
                })
            })?;
        }
        if args.points < 2 {
            return Err(bad(anyhow::anyhow!("--points must be at least 2")));
        }
        let constraints = objective.map(|o| o.constraints.clone()).unwrap_or_default();
        let front =
            pipeline::pareto(&plan, r, &constraints, &surfaces, &sim, args.points).map_err(bad)?;
        print!("{}", report::optimum::pareto_csv(&plan, r, &front));
        return Ok(());
    }
    let objective = objective.expect("required without --pareto");
    let settings = pattern::Settings {
        tol: args.tol,
        max_runs: args.max_runs,
        ..Default::default()
    };
    let strategy =
        pipeline::optimize(&plan, objective, &surfaces, &sim, on, settings).map_err(bad)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report::optimum::json(
                &plan,
                objective,
                &strategy,
                &plan.responses
            ))?
        );
    } else {
        print!(
            "{}",
            report::optimum::text(&plan, objective, &strategy, &plan.responses)
        );
    }
    Ok(())
}

fn keys() {
    let p = Params::default();
    let w = SCALAR_KEYS.iter().map(|k| k.0.len()).max().unwrap_or(0);
    for (key, bound, doc) in SCALAR_KEYS {
        let rule = match bound {
            Bound::Positive => "> 0",
            Bound::NonNegative => "≥ 0",
            Bound::Finite => "finite",
        };
        let v = p.get(key).expect("listed key");
        println!("{key:<w$}  {:>12}  {rule:<6}  {doc}", report::fmt_float(v));
    }
    for (key, v) in WINDOW_KEYS.iter().zip([p.window_up, p.window_down]) {
        println!(
            "{key:<w$}  {:>12}  {:<6}  window [t0, t1], s",
            format!("[{}, {}]", v[0], v[1]),
            ""
        );
    }
}

fn validate(args: &ValidateArgs) -> Result<(), Failure> {
    let plan = SweepPlan::load(&args.spec).map_err(bad)?;
    if args.samples == 0 {
        return Err(bad(anyhow::anyhow!("--samples must be at least 1")));
    }
    let backend = make_backend(&args.device, args.precision)?;
    let runs = validate::spread(plan.runs(), args.samples).len();
    eprintln!(
        "{}: {runs} runs on {} ({}), {}, and on the f64 reference",
        plan.name,
        backend.name(),
        backend.adapter(),
        backend.precision().name()
    );
    let v = validate::validate(&plan, backend.as_ref(), args.samples, &|_| {});
    if args.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print!("{}", report::validation_table(&v));
    }
    if v.ok() {
        Ok(())
    } else {
        Err(Failure {
            code: 1,
            error: anyhow::anyhow!(
                "{}: the {} backend exceeds the tolerance against the reference",
                args.spec.display(),
                backend.name()
            ),
        })
    }
}

fn bench(args: &BenchArgs) -> Result<(), Failure> {
    let plan = match &args.spec {
        Some(path) => SweepPlan::load(path).map_err(bad)?,
        None => SweepPlan::parse(UPSHIFT_GRID, "sweeps/upshift-grid.toml").map_err(bad)?,
    };
    if args.runs == 0 {
        return Err(bad(anyhow::anyhow!("--runs must be at least 1")));
    }
    let device = |backend| DeviceArgs {
        backend,
        adapter: args.adapter.clone(),
    };
    let mut backends: Vec<Box<dyn Backend>> = Vec::new();
    if args.backend != BenchBackend::Cpu {
        let gpu = make_backend(&device(BackendArg::Gpu), args.precision);
        match (gpu, args.backend) {
            (Ok(g), _) => backends.push(g),
            (Err(f), BenchBackend::All) => eprintln!("bench: no GPU backend ({:#})", f.error),
            (Err(f), _) => return Err(f),
        }
    }
    if args.backend != BenchBackend::Gpu {
        backends.push(make_backend(&device(BackendArg::Cpu), args.precision)?);
    }
    let models = bench::points(&plan, args.runs, 0x5eed);
    let mut timings = Vec::new();
    for b in &backends {
        eprintln!(
            "bench: {} runs of {} on {} ({})",
            args.runs,
            plan.name,
            b.name(),
            b.adapter()
        );
        let t = bench::time(b.as_ref(), &models, &|_| {});
        eprintln!(
            "bench: {}: {:.3} s, {:.0} runs/s, {:.3e} steps/s",
            t.backend, t.wall_s, t.runs_per_s, t.steps_per_s
        );
        timings.push(t);
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&timings)?);
    } else {
        print!("{}", report::bench_table(&timings));
    }
    Ok(())
}

fn main() -> ExitCode {
    // Output piped into `head` and closed early ends the process quietly, as
    // for any Unix filter, instead of a panic in println!.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of one signal before any
    // thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // Mesa's Vulkan device-select layer probes the display server to order
    // the adapters (printing errors on a headless machine); the adapter choice
    // here is our own, so the layer is switched off by its documented variable.
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        // SAFETY: no other thread exists yet.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Simulate(args) => simulate(args),
        Command::Sweep(args) => sweep(args),
        Command::Merge(args) => merge_parts(args),
        Command::Fit(args) => fit(args),
        Command::Optimize(args) => optimize(args),
        Command::Run(args) => run_job(args),
        Command::Validate(args) => validate(args),
        Command::Bench(args) => bench(args),
        Command::Map(args) => explore::map_command(args),
        Command::Sensitivity(args) => explore::sensitivity_command(args),
        Command::Keys => {
            keys();
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}
