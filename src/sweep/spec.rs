//! The sweep file (DESIGN.md "Sweep file"), parsed with serde exactly as
//! written; [`super::plan`] validates it into a plan.

use serde::Deserialize;

/// A sweep file as written.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    pub name: String,
    /// Responses to record; omitted means every response.
    #[serde(default)]
    pub responses: Option<Vec<String>>,
    /// Model and schedule overrides (MODEL.md keys), applied to every run.
    #[serde(default)]
    pub model: toml::Table,
    #[serde(default)]
    pub factor: Vec<FactorSpec>,
    pub design: DesignSpec,
    /// Objectives, the baseline and fit settings belong to `optimize` and `run`,
    /// which validate them; a sweep carries them along untouched.
    #[serde(default)]
    pub objective: Vec<toml::Value>,
    #[serde(default)]
    pub baseline: Option<toml::Value>,
    #[serde(default)]
    pub fit: Option<toml::Value>,
}

/// One swept factor: a name for the CSV column and the model key it sets.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FactorSpec {
    pub name: String,
    pub key: String,
    pub low: f64,
    pub high: f64,
}

/// `levels = 32` or `levels = [32, 16, 8]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Levels {
    All(i64),
    Each(Vec<i64>),
}

/// `alpha = "face"`, `"rotatable"` or a number.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Alpha {
    Named(String),
    Value(f64),
}

/// The design table, by kind.
#[derive(Clone, Debug, Deserialize, PartialEq)]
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
}

fn default_center() -> i64 {
    3
}

fn default_alpha() -> Alpha {
    Alpha::Named("rotatable".into())
}
