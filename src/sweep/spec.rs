//! The sweep file (DESIGN.md "Sweep file"), parsed with serde exactly as
//! written; [`super::plan`] validates it into a plan.

use serde::{Deserialize, Serialize};

/// A sweep file as written.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    pub name: String,
    /// Responses to record; omitted means every response.
    #[serde(default)]
    pub responses: Option<Vec<String>>,
    /// A model file (relative to the sweep file) under the `[model]`
    /// overrides: a `calibrate` run's calibrated.toml.
    #[serde(default)]
    pub model_file: Option<String>,
    /// The model file's table, read by [`super::SweepPlan::parse`].
    #[serde(skip)]
    pub model_base: toml::Table,
    /// Model and schedule overrides (MODEL.md keys), applied to every run
    /// (over the model file).
    #[serde(default)]
    pub model: toml::Table,
    #[serde(default)]
    pub factor: Vec<FactorSpec>,
    pub design: DesignSpec,
    /// What `optimize` and `run` optimise (validated with the plan, so a bad
    /// objective stops a sweep before it starts).
    #[serde(default)]
    pub objective: Vec<ObjectiveSpec>,
    /// The strategy optimised ones are compared against: factor name → value.
    #[serde(default)]
    pub baseline: Option<toml::Table>,
    /// How `optimize` and `run` fit the response surfaces.
    #[serde(default)]
    pub fit: FitSpec,
    /// What `run` does after the surfaces' optima.
    #[serde(default)]
    pub optimize: OptimizeSpec,
    /// Uncertain model parameters, drawn at every design point.
    #[serde(default)]
    pub uncertain: Vec<crate::robust::dist::UncertainSpec>,
    /// How many draws, from which seed, summarised by which statistics.
    #[serde(default)]
    pub robust: Option<crate::robust::draws::RobustSpec>,
}

/// `[[objective]]`: exactly one of `minimize` and `desirability`, and
/// optional constraints such as `"thb <= tha - 2"` or
/// `"up.thrust.overshoot <= 4000"`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveSpec {
    pub name: String,
    #[serde(default)]
    pub minimize: Option<Vec<ScaledSpec>>,
    #[serde(default)]
    pub desirability: Option<Vec<DesireSpec>>,
    #[serde(default)]
    pub constraints: Vec<String>,
}

/// One term of a weighted sum: weight · response / scale.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScaledSpec {
    pub response: String,
    pub scale: f64,
    #[serde(default = "one")]
    pub weight: f64,
}

/// One Derringer–Suich desirability: goal `minimize`, `maximize` or
/// `target` (with `target`), acceptable range low..high, shape `weight`,
/// `importance` 1–5.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DesireSpec {
    pub response: String,
    pub goal: String,
    pub low: f64,
    pub high: f64,
    #[serde(default)]
    pub target: Option<f64>,
    #[serde(default = "one")]
    pub weight: f64,
    #[serde(default = "three")]
    pub importance: f64,
}

/// `[fit]`: the model every response surface gets.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FitSpec {
    /// `linear`, `2fi`, `quadratic`, `cubic` or `auto`.
    #[serde(default = "auto")]
    pub model: String,
    /// Hierarchical backward elimination at this level.
    #[serde(default)]
    pub reduce: Option<f64>,
}

/// `[optimize]`: whether `run` refines each objective's surface optimum on
/// the simulator (default: yes for a nominal sweep; no for a robust one,
/// where every point of the search costs M runs).
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OptimizeSpec {
    #[serde(default)]
    pub refine: Option<bool>,
}

impl Default for FitSpec {
    fn default() -> Self {
        FitSpec {
            model: auto(),
            reduce: None,
        }
    }
}

fn one() -> f64 {
    1.0
}

fn three() -> f64 {
    3.0
}

fn auto() -> String {
    "auto".into()
}

/// One swept factor: a name for the CSV column and the model key it sets.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FactorSpec {
    pub name: String,
    pub key: String,
    pub low: f64,
    pub high: f64,
    /// In a robust sweep: every draw moves the factor by N(0, sd²) (an
    /// actuation timing error), clipped to [low, high].
    #[serde(default)]
    pub jitter_sd: Option<f64>,
}

/// `levels = 32` or `levels = [32, 16, 8]`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum Levels {
    All(i64),
    Each(Vec<i64>),
}

/// `alpha = "face"`, `"rotatable"` or a number.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum Alpha {
    Named(String),
    Value(f64),
}

/// The design table, by kind.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum DesignSpec {
    /// Explicit points in actual units, one row per run, factor order.
    Table { points: Vec<Vec<f64>> },
    /// Full factorial, ends included.
    Grid { levels: Levels },
    /// Box–Behnken.
    Bbd {
        #[serde(default = "default_center")]
        center: i64,
    },
    /// Central composite.
    Ccd {
        #[serde(default = "default_alpha")]
        alpha: Alpha,
        #[serde(default = "default_center")]
        center: i64,
    },
    /// Latin hypercube.
    Lhs {
        samples: i64,
        #[serde(default)]
        seed: u64,
    },
    /// Owen-scrambled Sobol' sequence.
    Sobol {
        samples: i64,
        #[serde(default)]
        seed: u64,
    },
    /// Saltelli's scheme for Sobol' indices: `samples`·(d + 2) runs, in the
    /// order A, B, A_B^(1), …, A_B^(d) (see `design::saltelli`).
    Saltelli {
        samples: i64,
        #[serde(default)]
        seed: u64,
    },
}

/// The kinds of design.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DesignKind {
    Table,
    Grid,
    Bbd,
    Ccd,
    Lhs,
    Sobol,
    Saltelli,
}

impl DesignKind {
    /// The `kind` as written in the file.
    pub fn name(self) -> &'static str {
        match self {
            DesignKind::Table => "table",
            DesignKind::Grid => "grid",
            DesignKind::Bbd => "bbd",
            DesignKind::Ccd => "ccd",
            DesignKind::Lhs => "lhs",
            DesignKind::Sobol => "sobol",
            DesignKind::Saltelli => "saltelli",
        }
    }
}

impl std::fmt::Display for DesignKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl DesignSpec {
    pub fn kind(&self) -> DesignKind {
        match self {
            DesignSpec::Table { .. } => DesignKind::Table,
            DesignSpec::Grid { .. } => DesignKind::Grid,
            DesignSpec::Bbd { .. } => DesignKind::Bbd,
            DesignSpec::Ccd { .. } => DesignKind::Ccd,
            DesignSpec::Lhs { .. } => DesignKind::Lhs,
            DesignSpec::Sobol { .. } => DesignKind::Sobol,
            DesignSpec::Saltelli { .. } => DesignKind::Saltelli,
        }
    }

    /// A canonical serialisation (JSON, fields in declaration order, floats
    /// in shortest round-trip form) for hashing: stable across compiler
    /// versions, unlike `Debug`.
    pub fn canonical(&self) -> String {
        serde_json::to_string(self).expect("a design serialises")
    }
}

fn default_center() -> i64 {
    3
}

fn default_alpha() -> Alpha {
    Alpha::Named("rotatable".into())
}
