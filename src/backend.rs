//! Backends: what turns a batch of models into outcomes. The CPU lockstep
//! backend runs the lockstep integrator over all cores; the reference backend
//! runs the f64 adaptive integrator (for validation). Backends know nothing of
//! files or sweep specs.

use rayon::prelude::*;

use crate::integrate::{Precision, lockstep, reference};
use crate::metrics::{Outcome, Record};
use crate::model::Model;

/// Steps advanced between progress reports.
const SLICE_STEPS: usize = 2_000;

/// Why a batch did not come back: only a device fails this way (the CPU
/// backends never do; a run that fails numerically is an outcome with a
/// status, not this). The command line exits 1 on it, naming the adapter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeviceError {
    #[error("the GPU `{adapter}` was lost: {reason}")]
    Lost { adapter: String, reason: String },
    #[error("the GPU `{adapter}` hung: a submission did not finish within {seconds} s")]
    Hung { adapter: String, seconds: u64 },
}

/// A batch's outcomes, or the device that failed it.
pub type Outcomes = Result<Vec<Outcome>, DeviceError>;

/// A way to integrate batches of runs.
pub trait Backend: Sync {
    /// `cpu`, `gpu` or `reference`.
    fn name(&self) -> &'static str;
    /// The device: processor or adapter name and driver.
    fn adapter(&self) -> String;
    fn precision(&self) -> Precision;
    /// A batch size that keeps the device busy for about a second.
    fn chunk_runs(&self) -> usize;
    /// Seconds this backend has spent compiling kernels so far (the GPU's
    /// shader modules and pipelines; nothing on the CPU).
    fn compile_s(&self) -> f64 {
        0.0
    }
    /// Integrates every model (sharing sim.dt, sim.t_end and the windows),
    /// calling `progress(fraction)` as the time span advances; computes the
    /// responses `record` keeps (the others are None).
    fn run_recording(&self, models: &[Model], record: &Record, progress: &dyn Fn(f64)) -> Outcomes;

    /// [`Backend::run_recording`] with every response.
    fn run(&self, models: &[Model], progress: &dyn Fn(f64)) -> Outcomes {
        self.run_recording(models, &Record::all(), progress)
    }
}

/// The lockstep integrator on the CPU, rayon over lane groups.
pub struct CpuLockstep {
    pub precision: Precision,
}

fn run_lockstep(
    models: &[Model],
    precision: Precision,
    record: &Record,
    progress: &dyn Fn(f64),
) -> Vec<Outcome> {
    let mut batch =
        lockstep::batch(models, precision, *record).expect("a plan's runs share the grid");
    loop {
        let (done, total) = batch.progress();
        progress(done as f64 / total as f64);
        if done == total {
            break;
        }
        batch.advance(SLICE_STEPS);
    }
    batch.finish()
}

impl Backend for CpuLockstep {
    fn name(&self) -> &'static str {
        "cpu"
    }

    fn adapter(&self) -> String {
        let lanes = lockstep::vector_isa().lanes(self.precision);
        format!(
            "{} ({} threads, {}, {lanes} lane{})",
            cpu_name(),
            rayon::current_num_threads(),
            lockstep::vector_isa().name(),
            if lanes == 1 { "" } else { "s" }
        )
    }

    fn precision(&self) -> Precision {
        self.precision
    }

    fn chunk_runs(&self) -> usize {
        16 * 16 * rayon::current_num_threads()
    }

    fn run_recording(&self, models: &[Model], record: &Record, progress: &dyn Fn(f64)) -> Outcomes {
        Ok(run_lockstep(models, self.precision, record, progress))
    }
}

/// The f64 reference integrator, one run per task.
pub struct Reference {
    pub tolerance: reference::Tolerance,
}

impl Reference {
    /// [`Backend::run_recording`], which cannot fail here. The reference
    /// integrator computes every response; `record` changes nothing but
    /// which are returned.
    pub fn outcomes(
        &self,
        models: &[Model],
        record: &Record,
        progress: &dyn Fn(f64),
    ) -> Vec<Outcome> {
        let out = models
            .par_iter()
            .map(|m| reference::run(m, self.tolerance).outcome.keeping(record))
            .collect();
        progress(1.0);
        out
    }
}

impl Backend for Reference {
    fn name(&self) -> &'static str {
        "reference"
    }

    fn adapter(&self) -> String {
        format!("{} ({} threads)", cpu_name(), rayon::current_num_threads())
    }

    fn precision(&self) -> Precision {
        Precision::F64
    }

    fn chunk_runs(&self) -> usize {
        8 * rayon::current_num_threads()
    }

    fn run_recording(&self, models: &[Model], record: &Record, progress: &dyn Fn(f64)) -> Outcomes {
        Ok(self.outcomes(models, record, progress))
    }
}

/// The processor's model name (Linux), else the architecture.
fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|n| n.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}
