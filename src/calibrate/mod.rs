//! Calibration (issue 30): model parameters estimated from measured shifts
//! by bounded Levenberg–Marquardt on the simulator, from a multi-start
//! (the given start and Owen-scrambled Sobol' points), every start and every
//! Jacobian column one lane of one batch per iteration; then the estimate's
//! uncertainty and identifiability, and optionally its profile likelihoods.
//!
//! - [`file`]: the calibration file and its validation;
//! - [`residual`]: the residual map θ ↦ (simulated − measured)/sd;
//! - [`lm`]: the optimiser; [`profile`]: profile likelihoods;
//! - [`uncertainty`]: covariance, intervals, identifiability;
//! - [`output`]: the CSV, TOML and JSON files; [`report`]: report.md and
//!   its pictures.

pub mod file;
pub mod lm;
pub mod output;
pub mod profile;
pub mod report;
pub mod residual;
pub mod uncertainty;

use std::time::Instant;

use thiserror::Error;

use crate::backend::{Backend, DeviceError};
use crate::integrate::Precision;
use crate::sweep::design;
use file::CalibrationProblem;
use lm::{Solution, Start};
use profile::Profile;
use residual::Residuals;
use uncertainty::Uncertainty;

/// A calibration that found nothing, or whose device failed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CalibrateError {
    #[error("{0}: no start can be simulated: every start has a test whose run is not ok")]
    NoStart(String),
    #[error(transparent)]
    Device(#[from] DeviceError),
}

/// The difference step in scaled coordinates and the relative noise of one
/// simulated value, per precision: h ≈ ε^(1/3) balances central
/// differences' truncation (h²) against the runs' roundoff (ε/h); ε is the
/// simulated responses' relative reproducibility (≈1e-12 in f64 with the
/// switches located, ≈1e-6 in f32).
fn difference(precision: Precision) -> (f64, f64) {
    match precision {
        Precision::F64 => (1e-5, 1e-12),
        Precision::F32 => (1e-2, 1e-6),
    }
}

/// Work done: batches (one per iteration of all problems), runs, wall time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Work {
    pub batches: usize,
    pub runs: usize,
    pub largest_batch: usize,
    pub wall_s: f64,
}

/// A finished calibration.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// Every start's solution (scaled coordinates), start 0 the given one.
    pub starts: Vec<Solution>,
    /// The start with the lowest cost.
    pub best: usize,
    /// The estimate θ̂.
    pub theta: Vec<f64>,
    /// Simulated value of every residual row at the given start and at θ̂.
    pub before: Option<Vec<f64>>,
    pub fitted: Vec<f64>,
    /// The residual rows, named.
    pub rows: Vec<residual::Named>,
    pub uncertainty: Uncertainty,
    pub profiles: Option<Vec<Profile>>,
    pub fit_work: Work,
    pub profile_work: Work,
    pub device: String,
}

impl Calibration {
    pub fn solution(&self) -> &Solution {
        &self.starts[self.best]
    }
}

/// The residual map as the optimiser sees it (scaled points), counting
/// the work.
struct Counted<'a> {
    problem: &'a CalibrationProblem,
    residuals: &'a Residuals<'a>,
    work: Work,
    clock: Instant,
}

impl<'a> Counted<'a> {
    fn new(problem: &'a CalibrationProblem, residuals: &'a Residuals<'a>) -> Counted<'a> {
        Counted {
            problem,
            residuals,
            work: Work::default(),
            clock: Instant::now(),
        }
    }

    /// One batch: every point's residuals.
    fn eval(&mut self, points: &[Vec<f64>]) -> Result<Vec<Option<Vec<f64>>>, DeviceError> {
        let runs = points.len() * self.residuals.runs_per_point();
        self.work.batches += 1;
        self.work.runs += runs;
        self.work.largest_batch = self.work.largest_batch.max(runs);
        let thetas: Vec<Vec<f64>> = points.iter().map(|u| theta_of(self.problem, u)).collect();
        self.residuals.residuals(&thetas)
    }

    fn done(self) -> Work {
        Work {
            wall_s: self.clock.elapsed().as_secs_f64(),
            ..self.work
        }
    }
}

/// The start points in scaled coordinates: the given start, then Sobol'
/// points of the box.
pub fn starts(problem: &CalibrationProblem) -> Vec<Start> {
    let p = problem.parameters.len();
    let first: Vec<f64> = problem
        .parameters
        .iter()
        .map(|q| q.to_u(q.start).clamp(0.0, 1.0))
        .collect();
    let more = problem.settings.starts - 1;
    std::iter::once(first)
        .chain(
            design::sobol(p, more, problem.settings.seed)
                .into_iter()
                .map(|x| x.iter().map(|c| 0.5 * (c + 1.0)).collect()),
        )
        .map(|u| Start {
            u,
            held: vec![false; p],
        })
        .collect()
}

/// θ of a scaled point.
pub fn theta_of(problem: &CalibrationProblem, u: &[f64]) -> Vec<f64> {
    problem
        .parameters
        .iter()
        .zip(u)
        .map(|(q, &x)| q.from_u(x))
        .collect()
}

/// Runs the calibration: multi-start fit, uncertainty, and with `profile`
/// the profile likelihoods. `log` hears one line per iteration.
pub fn calibrate(
    problem: &CalibrationProblem,
    backend: &dyn Backend,
    profile: bool,
    log: &mut dyn FnMut(String),
) -> Result<Calibration, CalibrateError> {
    let residuals = Residuals::new(problem, backend);
    let (step, noise) = difference(backend.precision());
    let s = problem.settings;
    let settings = lm::Settings {
        max_iterations: s.max_iterations,
        gtol: s.gtol,
        xtol: s.xtol,
        ftol: s.ftol,
        step,
        noise,
    };
    let mut fit = Counted::new(problem, &residuals);
    let solved = lm::solve(
        &starts(problem),
        settings,
        &mut |p| fit.eval(p),
        &mut |it, active, best| {
            log(format!(
                "fit: iteration {it}: {active} start{} active, best χ² {:.6e}",
                if active == 1 { "" } else { "s" },
                2.0 * best
            ))
        },
    )?;
    let fit_work = fit.done();
    let best = (0..solved.len())
        .min_by(|&a, &b| solved[a].cost.total_cmp(&solved[b].cost))
        .expect("at least one start");
    if !solved[best].cost.is_finite() {
        return Err(CalibrateError::NoStart(problem.file.clone()));
    }
    let sol = &solved[best];
    let theta = theta_of(problem, &sol.u);
    let fitted: Vec<f64> = sol
        .r
        .iter()
        .zip(&residuals.rows)
        .map(|(r, row)| row.measured + r * row.sd)
        .collect();
    let before = residuals
        .simulate(std::slice::from_ref(&problem.start()))?
        .pop()
        .flatten();
    let uncertainty = uncertainty::analyse(
        &problem.parameters,
        &theta,
        &sol.u,
        &sol.r,
        &sol.jacobian,
        problem.absolute(),
        problem.offsets(),
    );
    let (profiles, profile_work) = if profile {
        let se_u: Vec<f64> = problem
            .parameters
            .iter()
            .zip(&theta)
            .zip(&uncertainty.se)
            .map(|((q, &t), &se)| se / q.dtheta_du(t))
            .collect();
        let grids = profile::grids(&sol.u, &se_u, s.profile_points);
        let s2 = if uncertainty.s2.is_finite() && uncertainty.s2 > 0.0 {
            uncertainty.s2
        } else {
            1.0
        };
        let mut counted = Counted::new(problem, &residuals);
        let out = profile::profiles(
            &problem.parameters,
            &sol.u,
            uncertainty.chi2,
            s2,
            &grids,
            settings,
            &mut |p| counted.eval(p),
            &mut |it, active, _| {
                log(format!(
                    "profiles: iteration {it}: {active} problems active"
                ))
            },
        )?;
        (Some(out), counted.done())
    } else {
        (None, Work::default())
    };
    Ok(Calibration {
        best,
        theta,
        before,
        fitted,
        uncertainty,
        profiles,
        fit_work,
        profile_work,
        device: residuals.device(),
        rows: residuals.named(),
        starts: solved,
    })
}
