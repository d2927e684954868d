//! Argument groups several commands share (device, precision, model, how a
//! sweep runs), the value parsers that check ranges before any work, and the
//! helpers every command uses to open a backend, announce its runs and write
//! its files.

use std::path::{Path, PathBuf};

use clap::ValueEnum;

use shiftsweep::backend::{Backend, CpuLockstep};
use shiftsweep::gpu::{ADAPTER_ENV, GpuError, GpuLockstep, Request};
use shiftsweep::integrate::Precision;
use shiftsweep::model::{ParamError, Params};
use shiftsweep::results::AtomicFile;
use shiftsweep::sweep::SweepPlan;
use shiftsweep::sweep::run::{self as sweep_run, Summary};

use super::{Failure, Within, usage};

#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub enum BackendArg {
    /// A hardware GPU if there is one, else the CPU lockstep backend.
    Auto,
    /// The lockstep integrator on every core (rayon, SIMD lanes).
    Cpu,
    /// The WGSL kernel on a wgpu adapter; a software one (lavapipe) if no other.
    Gpu,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub enum PrecisionArg {
    F32,
    F64,
}

impl From<PrecisionArg> for Precision {
    fn from(p: PrecisionArg) -> Precision {
        match p {
            PrecisionArg::F32 => Precision::F32,
            PrecisionArg::F64 => Precision::F64,
        }
    }
}

/// Where the runs are integrated.
#[derive(clap::Args, Clone)]
pub struct DeviceArgs {
    #[arg(long, value_enum, default_value = "auto")]
    pub backend: BackendArg,
    /// The GPU adapter whose name contains NAME (case-insensitive); also
    /// SHIFTSWEEP_ADAPTER.
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
}

impl DeviceArgs {
    /// The backend `--backend` and `--adapter` name. `auto` falls back to the
    /// CPU (saying why on stderr) unless an adapter was named.
    pub fn open(&self, precision: PrecisionArg) -> Result<Box<dyn Backend>, Failure> {
        let precision = Precision::from(precision);
        let name = self
            .adapter
            .clone()
            .or_else(|| std::env::var(ADAPTER_ENV).ok().filter(|n| !n.is_empty()));
        let cpu = || Box::new(CpuLockstep { precision });
        let gpu = |e: GpuError| Within {
            context: "--backend gpu".into(),
            error: e,
        };
        Ok(match self.backend {
            BackendArg::Cpu => cpu(),
            BackendArg::Gpu => {
                Box::new(GpuLockstep::open(Request::Gpu, name.as_deref(), precision).map_err(gpu)?)
            }
            BackendArg::Auto => {
                match GpuLockstep::open(Request::Auto, name.as_deref(), precision) {
                    Ok(g) => Box::new(g),
                    Err(e) if name.is_some() => return Err(gpu(e).into()),
                    Err(e) => {
                        eprintln!("backend auto: cpu, since {e}");
                        cpu()
                    }
                }
            }
        })
    }
}

/// The model of one run: defaults, a file, overrides.
#[derive(clap::Args)]
pub struct ModelArgs {
    /// A TOML model file (tables by the keys' dotted prefixes).
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    /// Overrides one key, e.g. `--set clutch.pressure_max=1.0e6` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

impl ModelArgs {
    /// Defaults, then the model file, then the overrides in order; validated.
    pub fn params(&self) -> Result<Params, ParamError> {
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

/// How a command runs the sweep it needs.
#[derive(clap::Args)]
pub struct Running {
    #[command(flatten)]
    pub device: DeviceArgs,
    #[arg(long, value_enum, default_value = "f32")]
    pub precision: PrecisionArg,
    /// Continue an interrupted sweep from its .partial file.
    #[arg(long)]
    pub resume: bool,
    /// No progress bar or summary lines.
    #[arg(long)]
    pub quiet: bool,
}

impl Running {
    pub fn backend(&self) -> Result<Box<dyn Backend>, Failure> {
        self.device.open(self.precision)
    }

    pub fn options(&self) -> sweep_run::Options {
        sweep_run::Options {
            shard: None,
            resume: self.resume,
            progress: !self.quiet,
            chunk: None,
        }
    }

    /// Announces and runs every point of `plan` into the results CSV `out`.
    pub fn sweep(
        &self,
        plan: &SweepPlan,
        backend: &dyn Backend,
        out: &Path,
    ) -> Result<Summary, Failure> {
        if !self.quiet {
            eprintln!("{}", runs_line(&plan.name, plan.runs(), backend));
        }
        Ok(sweep_run::run(plan, backend, &self.options(), out)?)
    }
}

/// `name: N runs on cpu (adapter), f32`: what is about to run, and where.
pub fn runs_line(name: &str, runs: usize, backend: &dyn Backend) -> String {
    format!(
        "{name}: {runs} runs on {} ({}), {}",
        backend.name(),
        backend.adapter(),
        backend.precision().name()
    )
}

/// Checks that `out` (named by `flag`) can be a file and creates the
/// directory it will be written into, if it is missing.
pub fn out_file(flag: &str, out: &Path) -> Result<(), Failure> {
    if out.is_dir() {
        return usage!(
            "{flag} {}: is a directory; name the file to write (e.g. {})",
            out.display(),
            out.join("results.csv").display()
        );
    }
    match out.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(d) if !d.is_dir() => out_dir(flag, d),
        _ => Ok(()),
    }
}

/// Creates the directory `dir` (named by `flag`) if it is missing.
pub fn out_dir(flag: &str, dir: &Path) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).map_err(|error| {
        Within {
            context: format!("{flag} {}: cannot create the directory", dir.display()),
            error,
        }
        .into()
    })
}

/// Writes a whole file atomically; an error names it and what it held.
pub fn write(path: &Path, what: &str, bytes: &[u8]) -> Result<(), Failure> {
    AtomicFile::write(path, bytes).map_err(|error| {
        Within {
            context: format!("{}: cannot write the {what}", path.display()),
            error,
        }
        .into()
    })
}

/// Pretty JSON on stdout.
pub fn print_json(value: &impl serde::Serialize) -> Result<(), Failure> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

/// A count of at least `N` (`--runs`, `--samples`, `--points`).
pub fn at_least<const N: usize>(s: &str) -> Result<usize, String> {
    let n: usize = s
        .parse()
        .map_err(|_| format!("`{s}` is not a whole number"))?;
    if n < N {
        return Err(format!("must be at least {N}"));
    }
    Ok(n)
}

/// A number in the open interval (0, 1) (`--rtol`, `--tol`, `--reduce`).
pub fn unit_interval(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
    if !(v > 0.0 && v < 1.0) {
        return Err(format!("{v} must lie in (0, 1)"));
    }
    Ok(v)
}

/// A finite number above 0 (`--dt`).
pub fn positive(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("{v} must be a finite number above 0"));
    }
    Ok(v)
}
