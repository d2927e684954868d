//! `validate`: a backend against the f64 reference integrator on points spread
//! over a sweep's design, per response: the largest absolute and relative
//! difference, and whether every run lies within
//! [`budget::reference_tolerance`].

use crate::backend::Backend;
use crate::integrate::{budget, reference};
use crate::metrics::{Record, Status, catalogue};
use crate::sweep::SweepPlan;

/// `n` run indices spread evenly over `runs` (first and last included); all of
/// them where n ≥ runs.
pub fn spread(runs: usize, n: usize) -> Vec<usize> {
    if n >= runs {
        return (0..runs).collect();
    }
    if n == 1 {
        return vec![0];
    }
    let mut out: Vec<usize> = (0..n)
        .map(|i| ((i * (runs - 1)) as f64 / (n - 1) as f64).round() as usize)
        .collect();
    out.dedup();
    out
}

/// One response's comparison over every validated run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ResponseCheck {
    pub response: String,
    pub unit: String,
    /// Largest |backend − reference|.
    pub max_abs: f64,
    /// Largest |backend − reference| / |reference| (over nonzero references).
    pub max_rel: f64,
    /// Largest |backend − reference| / tolerance: above 1 fails.
    pub worst_ratio: f64,
    /// The run (sweep index) with the worst ratio.
    pub worst_run: usize,
    /// Runs where one side has the response and the other does not.
    pub missing: usize,
    pub ok: bool,
}

/// A run whose status differs between the backend and the reference.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StatusMismatch {
    pub run: usize,
    pub backend: Status,
    pub reference: Status,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Validation {
    pub runs: Vec<usize>,
    pub responses: Vec<ResponseCheck>,
    pub statuses: Vec<StatusMismatch>,
}

impl Validation {
    pub fn ok(&self) -> bool {
        self.statuses.is_empty() && self.responses.iter().all(|r| r.ok)
    }
}

/// Runs `samples` points of `plan` on `backend` and on the reference.
pub fn validate(
    plan: &SweepPlan,
    backend: &dyn Backend,
    samples: usize,
    progress: &dyn Fn(f64),
) -> Result<Validation, crate::backend::DeviceError> {
    let runs = spread(plan.runs(), samples);
    let models: Vec<_> = runs.iter().map(|&r| plan.model(r)).collect();
    let got = backend.run(&models, &|f| progress(0.5 * f))?;
    let reference = crate::backend::Reference {
        tolerance: reference::Tolerance::default(),
    };
    let want = reference.outcomes(&models, &Record::all(), &|f| progress(0.5 + 0.5 * f));
    let cat = catalogue();
    let statuses = runs
        .iter()
        .zip(got.iter().zip(&want))
        .filter(|(_, (a, b))| a.status != b.status)
        .map(|(&run, (a, b))| StatusMismatch {
            run,
            backend: a.status,
            reference: b.status,
        })
        .collect();
    // Per run: how far its switches moved against the reference, and the
    // signals' rate bounds (the f32 budget's effect 3).
    let moves: Vec<(budget::Shift, [f64; crate::model::rhs::sig::N])> = models
        .iter()
        .enumerate()
        .map(|(k, m)| {
            (
                budget::shifts(m, &got[k], &want[k]),
                budget::rate_bounds(m, &want[k]),
            )
        })
        .collect();
    let responses = plan
        .responses
        .iter()
        .map(|&i| {
            let r = cat[i];
            let mut c = ResponseCheck {
                response: r.name(),
                unit: r.unit(),
                max_abs: 0.0,
                max_rel: 0.0,
                worst_ratio: 0.0,
                worst_run: runs[0],
                missing: 0,
                ok: true,
            };
            for (k, m) in models.iter().enumerate() {
                match (got[k].responses[i], want[k].responses[i]) {
                    (Some(x), Some(y)) => {
                        let d = (x - y).abs();
                        c.max_abs = c.max_abs.max(d);
                        if y != 0.0 {
                            c.max_rel = c.max_rel.max(d / y.abs());
                        }
                        let (shift, rates) = &moves[k];
                        let by = budget::moved(m, r, rates, shift);
                        let tol = budget::reference_tolerance(m, r, y, backend.precision(), by);
                        let ratio = d / tol;
                        if ratio > c.worst_ratio {
                            c.worst_ratio = ratio;
                            c.worst_run = runs[k];
                        }
                    }
                    (None, None) => {}
                    _ => c.missing += 1,
                }
            }
            c.ok = c.worst_ratio <= 1.0 && c.missing == 0;
            c
        })
        .collect();
    Ok(Validation {
        runs,
        responses,
        statuses,
    })
}
