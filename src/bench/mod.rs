//! `bench`: the throughput of backends on one plan, in runs per second and RK4
//! lane-steps per second (runs × steps / wall time), over one or more timed
//! repetitions: on a shared machine whose load changes from second to second
//! the median and the best of several say more than any one. Each timing
//! carries the processor's clock and vector rates, read just before it
//! ([`rates`]).

pub mod rates;

use std::time::Instant;

use crate::backend::{Backend, DeviceError};
use crate::metrics::Record;
use crate::model::Model;
use crate::sweep::{SweepPlan, design};

/// `n` points drawn uniformly over the plan's factor ranges from `seed`.
pub fn points(plan: &SweepPlan, n: usize, seed: u64) -> Vec<Model> {
    let ranges: Vec<(f64, f64)> = plan.factors.iter().map(|f| (f.low, f.high)).collect();
    design::uniform(&ranges, n, seed)
        .into_iter()
        .map(|x| {
            let p = plan
                .params_at(&x)
                .expect("a point inside the factor ranges is valid");
            Model::new(p).expect("a point inside the factor ranges is valid")
        })
        .collect()
}

/// One backend's timing: `wall_s`, `runs_per_s` and `steps_per_s` are the
/// median repetition's, `best_runs_per_s` the fastest one's.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Timing {
    pub backend: String,
    pub adapter: String,
    pub precision: String,
    pub runs: usize,
    pub steps_per_run: usize,
    pub wall_s: f64,
    pub runs_per_s: f64,
    pub steps_per_s: f64,
    pub best_runs_per_s: f64,
    /// Every repetition's wall time, in the order they ran.
    pub walls_s: Vec<f64>,
    /// Seconds the backend spent compiling its kernels, in the warm-up and
    /// never in the walls ([`Backend::compile_s`]; 0 on the CPU).
    pub compile_s: f64,
    /// The processor's clock and vector rates, read after the warm-up and
    /// before the repetitions (`None` off x86_64).
    pub rates: Option<rates::Rates>,
}

/// Times `backend` on `models` recording `record` (as a sweep does),
/// `repeat` times (at least once), after a warm-up batch of a few runs
/// (pipeline compilation, thread start-up) that is not counted.
pub fn time(
    backend: &dyn Backend,
    models: &[Model],
    record: &Record,
    repeat: usize,
    progress: &dyn Fn(f64),
) -> Result<Timing, DeviceError> {
    let compiled = backend.compile_s();
    backend.run_recording(&models[..models.len().min(64)], record, &|_| {})?;
    let compile_s = backend.compile_s() - compiled;
    let rates = rates::measure();
    let repeat = repeat.max(1);
    let walls_s = (0..repeat)
        .map(|i| {
            let start = Instant::now();
            let out = backend.run_recording(models, record, &|f| {
                progress((i as f64 + f) / repeat as f64)
            })?;
            assert_eq!(out.len(), models.len());
            Ok(start.elapsed().as_secs_f64())
        })
        .collect::<Result<Vec<f64>, DeviceError>>()?;
    let mut sorted = walls_s.clone();
    sorted.sort_by(f64::total_cmp);
    // The median of an even count: the slower of the middle two (a
    // repetition that was measured, not an average of two).
    let wall_s = sorted[repeat / 2];
    let steps = models[0].params.steps();
    Ok(Timing {
        backend: backend.name().to_string(),
        adapter: backend.adapter(),
        precision: backend.precision().name().to_string(),
        runs: models.len(),
        steps_per_run: steps,
        wall_s,
        runs_per_s: models.len() as f64 / wall_s,
        steps_per_s: (models.len() * steps) as f64 / wall_s,
        best_runs_per_s: models.len() as f64 / sorted[0],
        walls_s,
        compile_s,
        rates,
    })
}
