//! The `shiftsweep` command line: the command enum, one module per command
//! (its arguments and handler), the shared argument groups ([`args`]), and
//! the one place that maps error kinds to exit codes ([`Classify`]): 0 on
//! success, 2 on bad input (the message names the file, key or flag), 1 on
//! any other failure. `anyhow` is used here and nowhere in the library.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod args;
mod bench;
mod calibrate;
mod completions;
mod fit;
mod keys;
mod man;
mod map;
mod merge;
mod optimize;
mod run;
mod sensitivity;
mod simulate;
mod slurm;
mod status;
mod sweep;
mod validate;

#[derive(Parser)]
#[command(
    name = "shiftsweep",
    version,
    about = "Shift-strategy sweeps of a helicopter two-speed drivetrain"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// One run of the default (or given) model and schedule; prints every response.
    Simulate(simulate::Args),
    /// Runs every point of a sweep file; one CSV row per run.
    Sweep(sweep::Args),
    /// Rejoins the parts of a sharded sweep into the unsharded file.
    Merge(merge::Args),
    /// A sweep as a Slurm job array (FILE.csv.slurm/), submitted with --submit.
    Slurm(slurm::Args),
    /// Where a sharded sweep stands: rows done per part, what is missing.
    Status(status::Args),
    /// Fits a response surface to a results CSV and prints its ANOVA.
    Fit(fit::Args),
    /// Optimises an objective of a sweep file on its fitted surfaces or on the
    /// simulator, and simulates the optimum.
    Optimize(optimize::Args),
    /// The main job: sweep, fit every response, optimise every objective,
    /// report (results.csv, fits.json, anova.md, optimum.csv, report.md).
    Run(run::Args),
    /// Checks a backend against the f64 reference integrator on points spread
    /// over a sweep; exits 1 if any response exceeds its tolerance.
    Validate(validate::Args),
    /// Throughput of the GPU and CPU backends on one plan: runs/s and RK4 steps/s.
    Bench(bench::Args),
    /// Heatmaps of every response over every pair of factors of a grid sweep,
    /// with gradients and the most influential factor (PNG, slice CSV).
    Map(map::Args),
    /// First-order and total Sobol' indices of every response (Saltelli's
    /// scheme on the simulator, and on the fitted surfaces).
    Sensitivity(sensitivity::Args),
    /// Estimates model parameters from measured shifts (a calibration file):
    /// estimates, uncertainties, identifiability, calibrated.toml, uncertain.toml.
    Calibrate(calibrate::Args),
    /// Lists every model and schedule key with its default and meaning.
    Keys,
    /// Prints the completion script for a shell (bash, zsh, fish, …).
    Completions(completions::Args),
    /// Prints the manual page (roff): `shiftsweep man > shiftsweep.1`.
    Man,
}

impl Cli {
    /// Runs the command; prints the error (if any) and returns the exit status.
    pub fn run(&self) -> ExitCode {
        // A typo in the instruction-set cap is refused before any work.
        let result = lockstep::isa_cap()
            .map_err(Failure::from)
            .and_then(|_| match &self.command {
                Command::Simulate(a) => simulate::run(a),
                Command::Sweep(a) => sweep::run(a),
                Command::Merge(a) => merge::run(a),
                Command::Slurm(a) => slurm::run(a),
                Command::Status(a) => status::run(a),
                Command::Fit(a) => fit::run(a),
                Command::Optimize(a) => optimize::run(a),
                Command::Run(a) => run::run(a),
                Command::Validate(a) => validate::run(a),
                Command::Bench(a) => bench::run(a),
                Command::Map(a) => map::run(a),
                Command::Sensitivity(a) => sensitivity::run(a),
                Command::Calibrate(a) => calibrate::run(a),
                Command::Keys => {
                    keys::run();
                    Ok(())
                }
                Command::Completions(a) => {
                    completions::run(a);
                    Ok(())
                }
                Command::Man => man::run(),
            });
        match result {
            Ok(()) => ExitCode::SUCCESS,
            Err(f) => {
                eprintln!("error: {}", message(&f.error));
                ExitCode::from(match f.kind {
                    Kind::Input => 2,
                    Kind::Failed => 1,
                })
            }
        }
    }
}

/// What an error means for the exit status.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Bad input: a malformed or impossible file, key, flag or value (exit 2).
    Input,
    /// Anything else: a file that cannot be written, a device that fails (exit 1).
    Failed,
}

/// Every error a command can meet says which kind it is; `?` on any of them
/// carries the kind into [`Failure`]. An error type without an impl here does
/// not convert, so no error exits with a status nobody chose.
pub trait Classify: std::error::Error + Send + Sync + 'static {
    fn kind(&self) -> Kind;
}

/// A command's failure: the error and its kind.
pub struct Failure {
    kind: Kind,
    error: anyhow::Error,
}

impl<E: Classify> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure {
            kind: e.kind(),
            error: e.into(),
        }
    }
}

/// A bad command line or input found by a command itself.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Usage(pub String);

/// An error with what was being done (a file, a flag) in front of it.
#[derive(Debug, thiserror::Error)]
#[error("{context}: {error}")]
pub struct Within<E: std::error::Error + 'static> {
    pub context: String,
    pub error: E,
}

/// `Err(Usage)`, formatted.
macro_rules! usage {
    ($($t:tt)*) => {
        Err($crate::cli::Usage(format!($($t)*)).into())
    };
}
pub(crate) use usage;

/// The top error and each cause not already part of its text (a
/// `"{path}: {source}"` message already holds its source).
fn message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !out.contains(&text) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&text);
        }
    }
    out
}

macro_rules! classify {
    ($kind:ident: $($t:ty),* $(,)?) => {
        $(impl Classify for $t {
            fn kind(&self) -> Kind {
                Kind::$kind
            }
        })*
    };
}

use shiftsweep::backend::DeviceError;
use shiftsweep::calibrate::CalibrateError;
use shiftsweep::calibrate::file::CalError;
use shiftsweep::gpu::{AdapterError, GpuError};
use shiftsweep::integrate::lockstep::{self, UnknownIsa};
use shiftsweep::map::MapError;
use shiftsweep::map::lattice::LatticeError;
use shiftsweep::model::ParamError;
use shiftsweep::pipeline::{ObjectiveError, PipelineError};
use shiftsweep::report::plot::PlotError;
use shiftsweep::results::TableError;
use shiftsweep::rsm::data::DataError;
use shiftsweep::rsm::fit::FitError;
use shiftsweep::sensitivity::study::StudyError;
use shiftsweep::slurm::SlurmError;
use shiftsweep::sweep::SpecError;
use shiftsweep::sweep::error::RunError;
use shiftsweep::sweep::merge::MergeError;
use shiftsweep::sweep::meta::MetaError;
use shiftsweep::sweep::plan::PlanError;
use shiftsweep::sweep::shard::ShardEnvError;

classify!(Input: Usage, SpecError, PlanError, ParamError, DataError, TableError, FitError,
    LatticeError, ObjectiveError, ShardEnvError, UnknownIsa, CalError, MetaError);
classify!(Failed: std::io::Error, serde_json::Error, MapError, PlotError, StudyError,
    status::Incomplete, CalibrateError, DeviceError);

impl Classify for SlurmError {
    fn kind(&self) -> Kind {
        match self {
            SlurmError::Input(_) => Kind::Input,
            SlurmError::Refused { .. } | SlurmError::Io { .. } => Kind::Failed,
        }
    }
}

impl<E: Classify> Classify for Within<E> {
    fn kind(&self) -> Kind {
        self.error.kind()
    }
}

impl Classify for RunError {
    fn kind(&self) -> Kind {
        match self {
            RunError::Resume { .. } => Kind::Input,
            RunError::Io { .. } | RunError::Samples(_) | RunError::Device(_) => Kind::Failed,
        }
    }
}

impl Classify for MergeError {
    fn kind(&self) -> Kind {
        match self {
            MergeError::Mismatch(_) => Kind::Input,
            MergeError::Io { .. } => Kind::Failed,
        }
    }
}

impl Classify for GpuError {
    fn kind(&self) -> Kind {
        match self {
            GpuError::Adapter(AdapterError::NoMatch { .. }) => Kind::Input,
            _ => Kind::Failed,
        }
    }
}

impl Classify for PipelineError {
    fn kind(&self) -> Kind {
        match self {
            PipelineError::Sweep(e) => e.kind(),
            PipelineError::Data(_)
            | PipelineError::Table(_)
            | PipelineError::Objective(_)
            | PipelineError::Grid { .. }
            | PipelineError::Fresh(_)
            | PipelineError::Nominal(_) => Kind::Input,
            PipelineError::Map(_)
            | PipelineError::Plot(_)
            | PipelineError::Io { .. }
            | PipelineError::Device(_) => Kind::Failed,
        }
    }
}
