//! `bench --work-precision`: how far a lockstep backend lies from the f64
//! reference (sampled on the same grid) against how fast it runs, over step
//! sizes. For each dt, on the same strategies drawn over the sweeps' factor
//! ranges, the worst and median error of every response class and of every
//! response, and the backend's runs/s.
//!
//! Errors: overshoots, peak-to-peaks and peak rates relative to the
//! reference's value, with the floor of MODEL.md §11 (1e-3 of the signal's
//! condition scale) where that is near zero; the clutch energy relative; event
//! times absolute, in seconds. A run whose status differs between the two is
//! counted, not compared.

use std::time::Instant;

use crate::backend::{Backend, DeviceError, Reference};
use crate::integrate::{budget, reference};
use crate::metrics::{EventMetric, Metric, Outcome, Record, Response, catalogue};
use crate::model::{Model, ParamError, Params, Value};
use crate::sweep::{Factor, SweepPlan, design};

/// The step sizes of the diagram, s.
pub const STEPS: [f64; 5] = [8e-3, 4e-3, 2e-3, 1e-3, 5e-4];

/// Response classes, each with its own error measure (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Class {
    Overshoot,
    PeakToPeak,
    PeakRate,
    ClutchEnergy,
    EventTime,
}

impl Class {
    pub const ALL: [Class; 5] = [
        Class::Overshoot,
        Class::PeakToPeak,
        Class::PeakRate,
        Class::ClutchEnergy,
        Class::EventTime,
    ];

    pub fn of(r: Response) -> Class {
        match r {
            Response::Signal { metric, .. } => match metric {
                // One-sided overshoots are overshoots for their error.
                Metric::Overshoot | Metric::Rise | Metric::Dip => Class::Overshoot,
                Metric::PeakToPeak => Class::PeakToPeak,
                Metric::PeakRate => Class::PeakRate,
            },
            Response::Event {
                event: EventMetric::ClutchEnergy,
                ..
            } => Class::ClutchEnergy,
            Response::Event { .. } => Class::EventTime,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Class::Overshoot => "overshoot",
            Class::PeakToPeak => "peak_to_peak",
            Class::PeakRate => "peak_rate",
            Class::ClutchEnergy => "clutch_energy",
            Class::EventTime => "event_time",
        }
    }

    /// Whether the error is absolute (s) rather than relative.
    pub fn absolute(self) -> bool {
        self == Class::EventTime
    }
}

/// The error of a backend's value `x` of `r` against the reference's `y`.
pub fn error(m: &Model, r: Response, x: f64, y: f64) -> f64 {
    let d = (x - y).abs();
    match r {
        Response::Signal { signal, .. } => d / y.abs().max(budget::near_zero(m, signal)),
        Response::Event {
            event: EventMetric::ClutchEnergy,
            ..
        } => d / y.abs().max(f64::MIN_POSITIVE),
        Response::Event { .. } => d,
    }
}

/// `n` parameter sets with every factor of every plan drawn uniformly over its
/// range from `seed` (the plans' bases are ignored: the model defaults).
pub fn draw(plans: &[SweepPlan], n: usize, seed: u64) -> Result<Vec<Params>, ParamError> {
    let factors: Vec<&Factor> = plans.iter().flat_map(|pl| &pl.factors).collect();
    let ranges: Vec<(f64, f64)> = factors.iter().map(|f| (f.low, f.high)).collect();
    design::uniform(&ranges, n, seed)
        .into_iter()
        .map(|x| {
            let mut p = Params::default();
            for (f, v) in factors.iter().zip(x) {
                p.set(&f.key, Value::Number(v))?;
            }
            Ok(p)
        })
        .collect()
}

/// The worst and median error over runs.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Spread {
    pub worst: f64,
    pub median: f64,
    /// Values compared.
    pub n: usize,
    /// The run (index into the drawn strategies) with the worst error.
    pub worst_run: usize,
}

impl Spread {
    /// Over (run, error) pairs.
    fn of(mut e: Vec<(usize, f64)>) -> Spread {
        if e.is_empty() {
            return Spread::default();
        }
        e.sort_by(|a, b| a.1.total_cmp(&b.1));
        let n = e.len();
        let median = if n % 2 == 1 {
            e[n / 2].1
        } else {
            0.5 * (e[n / 2 - 1].1 + e[n / 2].1)
        };
        Spread {
            worst: e[n - 1].1,
            median,
            n,
            worst_run: e[n - 1].0,
        }
    }
}

/// One response's errors at one dt.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ResponseError {
    pub response: String,
    pub class: Class,
    #[serde(flatten)]
    pub spread: Spread,
}

/// One dt of the diagram for one backend.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Point {
    pub dt: f64,
    pub backend: String,
    pub precision: String,
    pub runs: usize,
    pub runs_per_s: f64,
    pub steps_per_s: f64,
    /// Runs whose status differs from the reference's.
    pub status_mismatches: usize,
    pub classes: Vec<(Class, Spread)>,
    pub responses: Vec<ResponseError>,
}

impl Point {
    /// The worst relative error over every response but the event times.
    pub fn worst_relative(&self) -> f64 {
        Class::ALL
            .iter()
            .filter(|c| !c.absolute())
            .map(|&c| self.class(c).worst)
            .fold(0.0, f64::max)
    }

    pub fn class(&self, c: Class) -> Spread {
        self.classes
            .iter()
            .find(|(k, _)| *k == c)
            .map(|(_, s)| *s)
            .unwrap_or_default()
    }
}

/// The runs of `params` at step `dt`.
pub fn at_dt(params: &[Params], dt: f64) -> Result<Vec<Model>, ParamError> {
    params
        .iter()
        .map(|p| {
            let mut p = p.clone();
            p.set("sim.dt", Value::Number(dt))?;
            Model::new(p)
        })
        .collect()
}

/// The reference's outcomes of `models` (sampled on their grid).
pub fn reference_outcomes(models: &[Model], progress: &dyn Fn(f64)) -> Vec<Outcome> {
    Reference {
        tolerance: reference::Tolerance::default(),
    }
    .outcomes(models, &Record::all(), progress)
}

/// Runs `models` on `backend` (timed, after a warm-up) and compares every
/// response with the reference's outcomes `want`.
pub fn measure(
    backend: &dyn Backend,
    models: &[Model],
    want: &[Outcome],
    progress: &dyn Fn(f64),
) -> Result<Point, DeviceError> {
    backend.run(&models[..models.len().min(8)], &|_| {})?;
    let start = Instant::now();
    let got = backend.run(models, progress)?;
    let wall = start.elapsed().as_secs_f64();
    let cat = catalogue();
    let mut by_class: Vec<Vec<(usize, f64)>> = vec![Vec::new(); Class::ALL.len()];
    let mut responses = Vec::new();
    let same: Vec<bool> = got
        .iter()
        .zip(want)
        .map(|(a, b)| a.status == b.status)
        .collect();
    let status_mismatches = same.iter().filter(|s| !**s).count();
    for (i, &r) in cat.iter().enumerate() {
        let class = Class::of(r);
        let errors: Vec<(usize, f64)> = models
            .iter()
            .enumerate()
            .filter(|(k, _)| same[*k])
            .filter_map(|(k, m)| match (got[k].responses[i], want[k].responses[i]) {
                (Some(x), Some(y)) => Some((k, error(m, r, x, y))),
                _ => None,
            })
            .collect();
        by_class[Class::ALL.iter().position(|&c| c == class).unwrap()].extend(&errors);
        responses.push(ResponseError {
            response: r.name(),
            class,
            spread: Spread::of(errors),
        });
    }
    let steps = models[0].params.steps();
    Ok(Point {
        dt: models[0].params.dt,
        backend: backend.name().to_string(),
        precision: backend.precision().name().to_string(),
        runs: models.len(),
        runs_per_s: models.len() as f64 / wall,
        steps_per_s: (models.len() * steps) as f64 / wall,
        status_mismatches,
        classes: Class::ALL
            .iter()
            .zip(by_class)
            .map(|(&c, e)| (c, Spread::of(e)))
            .collect(),
        responses,
    })
}
