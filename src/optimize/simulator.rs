//! The simulator as a function of the factors: batches of points become
//! parameter sets of the sweep's base model, run on a backend. Used to
//! optimise on the simulator itself and to check every surface optimum.

use super::FEASIBILITY;
use super::pattern::{self, Found, Settings};
use crate::backend::Backend;
use crate::metrics::{Outcome, Record, Status};
use crate::model::Model;
use crate::sweep::SweepPlan;
use crate::sweep::objective::Objective;

pub struct Simulator<'a> {
    pub plan: &'a SweepPlan,
    pub backend: &'a dyn Backend,
}

impl Simulator<'_> {
    /// Runs every point as one batch; `None` where the point's parameter set
    /// is invalid (MODEL.md §1), which no run can represent.
    pub fn outcomes(&self, points: &[Vec<f64>]) -> Vec<Option<Outcome>> {
        let models: Vec<Option<Model>> = points
            .iter()
            .map(|x| self.plan.params_at(x).ok().and_then(|p| Model::new(p).ok()))
            .collect();
        let valid: Vec<Model> = models.iter().flatten().cloned().collect();
        let record = Record::of(&self.plan.responses);
        let mut out = self
            .backend
            .run_recording(&valid, &record, &|_| {})
            .into_iter();
        models
            .iter()
            .map(|m| m.as_ref().and_then(|_| out.next()))
            .collect()
    }

    /// Minimises `objective` on the simulator by [`pattern::search`] from a
    /// coarse pass that includes `starts`.
    pub fn optimize(
        &self,
        objective: &Objective,
        starts: &[Vec<f64>],
        settings: Settings,
    ) -> Option<Found> {
        let linear = super::Linear::of(objective);
        let eval = |xs: &[Vec<f64>]| -> Vec<Option<f64>> {
            self.outcomes(xs)
                .iter()
                .zip(xs)
                .map(|(o, x)| o.as_ref().and_then(|o| cost(objective, x, o)))
                .collect()
        };
        pattern::search(&self.plan.bounds(), &linear, &eval, starts, settings)
    }
}

/// The objective's cost of one run, constraints aside: `None` unless the
/// run is `ok` and every response it uses exists.
pub fn unconstrained_cost(objective: &Objective, o: &Outcome) -> Option<f64> {
    if o.status != Status::Ok
        || objective
            .responses()
            .iter()
            .any(|&k| o.responses[k].is_none())
    {
        return None;
    }
    Some(objective.cost(&|k| o.responses[k].expect("checked")))
}

/// Whether a run meets every response constraint (within FEASIBILITY
/// relative to the bound); linear ones hold by construction of the point.
pub fn feasible(objective: &Objective, x: &[f64], o: &Outcome) -> bool {
    objective
        .constraints
        .iter()
        .filter(|c| !c.is_linear())
        .all(|c| {
            let r = |k: usize| o.responses[k].unwrap_or(f64::NAN);
            // NaN (a missing response) fails the comparison: infeasible.
            c.excess(x, &r) <= FEASIBILITY * c.bound.abs().max(1.0)
        })
}

/// The cost the search sees: the unconstrained cost of a feasible run.
pub fn cost(objective: &Objective, x: &[f64], o: &Outcome) -> Option<f64> {
    unconstrained_cost(objective, o).filter(|_| feasible(objective, x, o))
}
