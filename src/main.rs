//! The `shiftsweep` command line: parses arguments into validated inputs and
//! wires the library's stages together. Exit status 0 on success, 2 on bad
//! input (the message names the file, key or flag), 1 on other failures.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};

use shiftsweep::integrate::{self, Method, Precision, reference};
use shiftsweep::model::{Bound, Model, Params, SCALAR_KEYS, WINDOW_KEYS};
use shiftsweep::report::{self, TraceWriter};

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
    /// Lists every model and schedule key with its default and meaning.
    Keys,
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
    let method = match (args.integrator, args.precision) {
        (IntegratorArg::Rk4, PrecisionArg::F32) => Method::Rk4(Precision::F32),
        (IntegratorArg::Rk4, PrecisionArg::F64) => Method::Rk4(Precision::F64),
        (IntegratorArg::Reference, _) => Method::Reference(reference::Tolerance {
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
    let outcome = integrate::simulate(&model, method, |k, s| {
        if let Some(t) = trace.as_mut() {
            t.sample(k, s);
        }
    });
    if let (Some(t), Some(path)) = (trace, &args.trace) {
        t.commit()
            .with_context(|| format!("{}: cannot write the trace", path.display()))?;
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Simulate(args) => simulate(args),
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
