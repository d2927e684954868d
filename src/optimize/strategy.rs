//! A strategy (the baseline or an optimum): where and how it was found, its
//! surface predictions and its simulation, and the objective's value on both.

use super::Optimum;
use super::pattern::Found;
use super::simulator;
use crate::robust::column::{Column, Values};
use crate::robust::summary::Simulated;
use crate::sweep::objective::Objective;

/// Where an optimum was sought.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum On {
    Surrogate,
    Simulator,
}

impl On {
    pub fn name(self) -> &'static str {
        match self {
            On::Surrogate => "surrogate",
            On::Simulator => "simulator",
        }
    }
}

/// How the optimum was reached.
#[derive(Clone, Debug)]
pub enum Search {
    /// The baseline: no search.
    Baseline,
    Surface(Optimum),
    Simulator(Found),
    /// No feasible point: the least violation found (surfaces), if known.
    Infeasible(Option<f64>),
}

/// A strategy (the baseline or an optimum) with its surface predictions and
/// its simulation.
#[derive(Clone, Debug)]
pub struct Strategy {
    /// The objective's name, or "baseline".
    pub name: String,
    pub on: Option<On>,
    pub search: Search,
    /// Actual units, factor order.
    pub x: Vec<f64>,
    /// Every surface's prediction at `x`.
    pub predicted: Vec<(Column, f64)>,
    /// The objective's value on the surfaces and in the simulation at `x`.
    pub predicted_value: Option<f64>,
    pub simulated: Option<Simulated>,
    pub simulated_value: Option<f64>,
    /// Whether the simulation meets the objective's response constraints.
    pub simulated_feasible: Option<bool>,
}

/// What a strategy is: the baseline, an optimum, or the best of an
/// infeasible search.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StrategyKind {
    Baseline,
    Optimum,
    Infeasible,
}

impl StrategyKind {
    /// `optimum`, `infeasible` or `baseline`, as in optimum.csv.
    pub fn name(self) -> &'static str {
        match self {
            StrategyKind::Baseline => "baseline",
            StrategyKind::Optimum => "optimum",
            StrategyKind::Infeasible => "infeasible",
        }
    }
}

impl std::fmt::Display for StrategyKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

impl Strategy {
    pub fn status(&self) -> StrategyKind {
        match self.search {
            Search::Baseline => StrategyKind::Baseline,
            Search::Surface(_) | Search::Simulator(_) => StrategyKind::Optimum,
            Search::Infeasible(_) => StrategyKind::Infeasible,
        }
    }

    pub fn predicted(&self, response: Column) -> Option<f64> {
        self.predicted
            .iter()
            .find(|(r, _)| *r == response)
            .map(|(_, v)| *v)
    }

    pub fn simulated(&self, response: Column) -> Option<f64> {
        self.simulated.as_ref().and_then(|o| o.value(response))
    }

    /// An objective's value here, its constraints aside: on the surfaces
    /// (when every response it uses has one) and simulated (when the run is
    /// ok); see [`Strategy::feasible`].
    pub fn values(&self, o: &Objective) -> (Option<f64>, Option<f64>) {
        let used = o.responses();
        let predicted = used
            .iter()
            .all(|&k| self.predicted(k).is_some())
            .then(|| o.value(o.cost(&|k| self.predicted(k).expect("checked"))));
        let simulated = self
            .simulated
            .as_ref()
            .and_then(|r| simulator::unconstrained_cost(o, r))
            .map(|c| o.value(c));
        (predicted, simulated)
    }

    /// Whether the simulation meets the objective's response constraints
    /// (None without a simulation).
    pub fn feasible(&self, o: &Objective) -> Option<bool> {
        self.simulated
            .as_ref()
            .map(|r| simulator::feasible(o, &self.x, r))
    }
}
