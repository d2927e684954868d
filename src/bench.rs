//! `bench`: the throughput of backends on one plan, in runs per second and RK4
//! lane-steps per second (runs × steps / wall time).

use std::time::Instant;

use rand::{Rng, SeedableRng};

use crate::backend::Backend;
use crate::metrics::Record;
use crate::model::Model;
use crate::sweep::SweepPlan;

/// `n` points drawn uniformly over the plan's factor ranges from `seed`.
pub fn points(plan: &SweepPlan, n: usize, seed: u64) -> Vec<Model> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let x: Vec<f64> = plan
                .factors
                .iter()
                .map(|f| rng.random_range(f.low..=f.high))
                .collect();
            let p = plan
                .params_at(&x)
                .expect("a point inside the factor ranges is valid");
            Model::new(p).expect("a point inside the factor ranges is valid")
        })
        .collect()
}

/// One backend's timing.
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
}

/// Times `backend` on `models` recording `record` (as a sweep does), after a
/// warm-up batch of a few runs (pipeline compilation, thread start-up) that
/// is not counted.
pub fn time(
    backend: &dyn Backend,
    models: &[Model],
    record: &Record,
    progress: &dyn Fn(f64),
) -> Timing {
    backend.run_recording(&models[..models.len().min(64)], record, &|_| {});
    let start = Instant::now();
    let out = backend.run_recording(models, record, progress);
    let wall_s = start.elapsed().as_secs_f64();
    assert_eq!(out.len(), models.len());
    let steps = models[0].params.steps();
    Timing {
        backend: backend.name().to_string(),
        adapter: backend.adapter(),
        precision: backend.precision().name().to_string(),
        runs: models.len(),
        steps_per_run: steps,
        wall_s,
        runs_per_s: models.len() as f64 / wall_s,
        steps_per_s: (models.len() * steps) as f64 / wall_s,
    }
}
