//! The simulator as a function of the factors: batches of points become
//! parameter sets of the sweep's base model, run on a backend. Used to
//! optimise on the simulator itself and to check every surface optimum.

use super::FEASIBILITY;
use super::pattern::{self, Found, Settings};
use crate::backend::{Backend, DeviceError};
use crate::metrics::{Outcome, Record};
use crate::model::Model;
use crate::robust::column::Values;
use crate::robust::draws::Robust;
use crate::robust::summary::{self, Simulated};
use crate::sweep::SweepPlan;
use crate::sweep::objective::Objective;

/// The simulator of a sweep: one run per point, or in a robust sweep M runs
/// per point (its draws, or fresh ones) reduced to the point's statistics.
pub struct Simulator<'a> {
    pub plan: &'a SweepPlan,
    pub backend: &'a dyn Backend,
    /// A robust sweep's draws (None for a nominal sweep).
    pub draws: Option<&'a Robust>,
}

impl<'a> Simulator<'a> {
    /// The sweep's own simulator: nominal, or robust over its draws.
    pub fn new(plan: &'a SweepPlan, backend: &'a dyn Backend) -> Simulator<'a> {
        Simulator {
            plan,
            backend,
            draws: plan.robust.as_ref(),
        }
    }

    /// Runs every point as one batch; `None` where the point's parameter set
    /// is invalid (MODEL.md §1), which no run can represent. A robust
    /// point is its summary (ok_fraction, statistics), computed as from its
    /// samples file.
    pub fn outcomes(&self, points: &[Vec<f64>]) -> Result<Vec<Option<Simulated>>, DeviceError> {
        let Some(robust) = self.draws else {
            let runs = self.runs(points)?;
            return Ok(runs.into_iter().map(|o| o.map(Simulated::Run)).collect());
        };
        let all: Vec<usize> = (0..robust.samples).collect();
        Ok(self
            .samples(points)?
            .into_iter()
            .map(|draws| {
                Some(Simulated::Point(summary::of_draws(
                    &draws?,
                    &all,
                    &self.plan.responses,
                    robust,
                )))
            })
            .collect())
    }

    /// Every draw's outcome at each point (values as the samples file holds
    /// them), the simulator's draws moving the point and setting the
    /// uncertain keys; `None` where a draw's parameter set at the point is
    /// invalid. Only for a robust simulator (`draws` set).
    pub fn samples(&self, points: &[Vec<f64>]) -> Result<Vec<Option<Vec<Outcome>>>, DeviceError> {
        let robust = self.draws.expect("a robust simulator");
        let m = robust.samples;
        let model = |x: &[f64], d: usize| {
            let mut p = self.plan.params_at(&robust.jittered(d, x)).ok()?;
            robust.apply(d, &mut p).ok()?;
            Model::new(p).ok()
        };
        let per_point: Vec<Option<Vec<Model>>> = points
            .iter()
            .map(|x| (0..m).map(|d| model(x, d)).collect())
            .collect();
        let models: Vec<Option<Model>> = per_point
            .iter()
            .flatten()
            .flat_map(|ms| ms.iter().cloned().map(Some))
            .collect();
        let mut out = self.batch(&models)?.into_iter().flatten();
        Ok(per_point
            .iter()
            .map(|ms| {
                ms.as_ref()?;
                let runs = out.by_ref().take(m).map(|mut o| {
                    for v in o.responses.iter_mut().flatten() {
                        *v = o.precision.shortest(*v);
                    }
                    o
                });
                Some(runs.collect())
            })
            .collect())
    }

    /// One run per point.
    fn runs(&self, points: &[Vec<f64>]) -> Result<Vec<Option<Outcome>>, DeviceError> {
        let models: Vec<Option<Model>> = points
            .iter()
            .map(|x| self.plan.params_at(x).ok().and_then(|p| Model::new(p).ok()))
            .collect();
        self.batch(&models)
    }

    /// The valid models as one batch, recording the sweep's responses.
    fn batch(&self, models: &[Option<Model>]) -> Result<Vec<Option<Outcome>>, DeviceError> {
        let valid: Vec<Model> = models.iter().flatten().cloned().collect();
        let record = Record::of(&self.plan.responses);
        let mut out = self
            .backend
            .run_recording(&valid, &record, &|_| {})?
            .into_iter();
        Ok(models
            .iter()
            .map(|m| m.as_ref().and_then(|_| out.next()))
            .collect())
    }

    /// Minimises `objective` on the simulator by [`pattern::search`] from a
    /// coarse pass that includes `starts`.
    pub fn optimize(
        &self,
        objective: &Objective,
        starts: &[Vec<f64>],
        settings: Settings,
    ) -> Result<Option<Found>, DeviceError> {
        let linear = super::Linear::of(objective);
        let eval = |xs: &[Vec<f64>]| -> Result<Vec<Option<f64>>, DeviceError> {
            Ok(self
                .outcomes(xs)?
                .iter()
                .zip(xs)
                .map(|(o, x)| o.as_ref().and_then(|o| cost(objective, x, o)))
                .collect())
        };
        pattern::search(&self.plan.bounds(), &linear, &eval, starts, settings)
    }
}

/// The objective's cost of one run or point, constraints aside: `None`
/// unless its values are [usable](Values::usable) and every column the
/// objective uses has one.
pub fn unconstrained_cost(objective: &Objective, o: &impl Values) -> Option<f64> {
    if !o.usable() || objective.responses().iter().any(|&k| o.value(k).is_none()) {
        return None;
    }
    Some(objective.cost(&|k| o.value(k).expect("checked")))
}

/// Whether a run meets every response constraint (within FEASIBILITY
/// relative to the bound); linear ones hold by construction of the point.
pub fn feasible(objective: &Objective, x: &[f64], o: &impl Values) -> bool {
    objective
        .constraints
        .iter()
        .filter(|c| !c.is_linear())
        .all(|c| {
            let r = |k| o.value(k).unwrap_or(f64::NAN);
            // NaN (a missing response) fails the comparison: infeasible.
            c.excess(x, &r) <= FEASIBILITY * c.bound.abs().max(1.0)
        })
}

/// The cost the search sees: the unconstrained cost of a feasible run.
pub fn cost(objective: &Objective, x: &[f64], o: &impl Values) -> Option<f64> {
    unconstrained_cost(objective, o).filter(|_| feasible(objective, x, o))
}
