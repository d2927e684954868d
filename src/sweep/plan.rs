//! Validation of a sweep file into a [`SweepPlan`]: factors resolved to model
//! keys, the design expanded to numbered runs in actual units, every run's
//! parameter set checked (MODEL.md §1) before anything runs.

use std::path::Path;

use sha2::{Digest, Sha256};
use thiserror::Error;

use super::design;
use super::fit_choice::{FitSettings, ModelChoice};
use super::objective::{Objective, ResolveError};
use super::spec::FitSpec;
use super::spec::{Alpha, DesignSpec, FactorSpec, Levels, SweepSpec};
use crate::metrics::{response_index, response_names};
use crate::model::{GRID_KEYS, Model, ParamError, Params, SCALAR_KEYS, Value, nearest_key};
use crate::robust::column::Column;
use crate::robust::draws::{FactorInfo, Robust, RobustError};
use crate::robust::summary;

/// A bad sweep file: names the file, and the entry in it.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{file}: {error}")]
pub struct SpecError {
    pub file: String,
    pub error: Box<PlanError>,
}

/// What is wrong in a sweep file.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlanError {
    #[error("{0}")]
    Read(String),
    #[error("not UTF-8 text")]
    NotText,
    /// The TOML does not parse, or does not fit the file's shape.
    #[error("{0}")]
    Syntax(String),
    #[error("[model]: {0}")]
    Model(ParamError),
    #[error("model_file `{name}`: {message}")]
    ModelFile { name: String, message: String },
    #[error("no [[factor]]: a sweep needs at least one")]
    NoFactors,
    #[error("factor {} (`{name}`): {problem}", .index + 1)]
    Factor {
        index: usize,
        name: String,
        problem: FactorError,
    },
    #[error("responses: {0}")]
    Response(ParamError),
    #[error("responses: `{0}` is listed twice")]
    ResponseTwice(String),
    #[error("[design]{0}")]
    Design(DesignError),
    #[error("[design]: the design has no runs")]
    NoRuns,
    #[error("[[objective]] `{0}` is defined twice")]
    ObjectiveTwice(String),
    #[error(transparent)]
    Objective(#[from] ResolveError),
    #[error("[baseline]: {0}")]
    Baseline(BaselineError),
    #[error("[fit]: `model` = `{0}`: expected linear, 2fi, quadratic, cubic or auto")]
    FitModel(String),
    #[error("[fit]: `reduce` = {0} must lie in (0, 1)")]
    FitReduce(f64),
    /// A design point whose parameter set breaks MODEL.md §1.
    #[error("run {run} ({point}): {error}")]
    Run {
        run: usize,
        point: String,
        error: ParamError,
    },
    #[error(transparent)]
    Robust(#[from] RobustError),
}

/// A bad `[[factor]]`.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FactorError {
    #[error("a factor name is letters, digits, `_` and `.`, and not `run` or `status`")]
    Name,
    #[error("the name is a response's")]
    ResponseName,
    #[error("another factor has this name")]
    NameTwice,
    #[error("another factor sets `{0}`")]
    KeyTwice(String),
    #[error("unknown key `{key}`{}", hint(.suggestion))]
    UnknownKey {
        key: String,
        suggestion: Option<String>,
    },
    #[error("`{0}` cannot vary within a sweep (runs integrate in lockstep); set it in [model]")]
    Fixed(String),
    #[error("low = {low} must be below high = {high}")]
    Range { low: f64, high: f64 },
}

/// A bad `[design]`.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DesignError {
    #[error(" points[{row}]: {got} values for {factors} factors")]
    PointLength {
        row: usize,
        got: usize,
        factors: usize,
    },
    #[error(" points[{row}]: {name} = {value} lies outside [{low}, {high}]")]
    PointOutside {
        row: usize,
        name: String,
        value: f64,
        low: f64,
        high: f64,
    },
    #[error(" levels: {got} counts for {factors} factors")]
    LevelCounts { got: usize, factors: usize },
    #[error(" levels: {levels} for `{name}`; a grid needs at least 2 (ends included)")]
    TooFewLevels { name: String, levels: i64 },
    #[error(" levels: the grid has more than 2^32 runs")]
    GridTooLarge,
    #[error(" bbd: Box–Behnken takes 3 to 7 factors, not {0}")]
    BbdFactors(usize),
    #[error(" alpha: `{0}`; expected \"face\", \"rotatable\" or a number")]
    AlphaName(String),
    #[error(" alpha: {0} must be > 0")]
    AlphaValue(f64),
    #[error(" ccd: {0} factors make 2^{0} factorial runs")]
    CcdTooLarge(usize),
    #[error(" {kind}: at most {max} factors")]
    TooManyFactors { kind: &'static str, max: usize },
    #[error(" seed: {0} must be below 2^32")]
    Seed(u64),
    #[error(": {what} = {value} must be ≥ 0")]
    Negative { what: &'static str, value: i64 },
    #[error(" samples: {0} runs exceed 2^32")]
    TooManyRuns(String),
}

/// A bad `[baseline]`.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BaselineError {
    #[error("`{key}` is not a factor{}", match .suggestion {
        Some(s) => format!(" (did you mean `{s}`?)"),
        None => format!(" (factors: {})", .factors.join(", ")),
    })]
    NotAFactor {
        key: String,
        suggestion: Option<String>,
        factors: Vec<String>,
    },
    #[error("`{name}` = {value} is not a number")]
    NotANumber { name: String, value: String },
    #[error("no value for factor `{0}`")]
    Missing(String),
    #[error(transparent)]
    Params(ParamError),
}

fn hint(s: &Option<String>) -> String {
    s.as_ref()
        .map(|k| format!(" (did you mean `{k}`?)"))
        .unwrap_or_default()
}

/// One validated factor.
#[derive(Clone, Debug, PartialEq)]
pub struct Factor {
    pub name: String,
    pub key: String,
    pub low: f64,
    pub high: f64,
}

/// Coding of one factor: coded = 2·(x − mid)/(high − low) (DESIGN.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coding {
    pub low: f64,
    pub high: f64,
}

impl Coding {
    pub const fn new(low: f64, high: f64) -> Coding {
        Coding { low, high }
    }

    pub fn mid(&self) -> f64 {
        0.5 * (self.low + self.high)
    }

    pub fn half(&self) -> f64 {
        0.5 * (self.high - self.low)
    }

    pub fn code(&self, x: f64) -> f64 {
        (x - self.mid()) / self.half()
    }

    /// A point in actual units coded factor by factor.
    pub fn code_point(coding: &[Coding], x: &[f64]) -> Vec<f64> {
        coding.iter().zip(x).map(|(c, v)| c.code(*v)).collect()
    }

    /// Coded c ∈ [−1, 1] to actual units; the ends and the centre map exactly.
    pub fn decode(&self, c: f64) -> f64 {
        if c == -1.0 {
            self.low
        } else if c == 1.0 {
            self.high
        } else {
            self.mid() + c * self.half()
        }
    }
}

impl Factor {
    /// The factor's coding to [−1, 1].
    pub fn coding(&self) -> Coding {
        Coding {
            low: self.low,
            high: self.high,
        }
    }
}

/// A validated sweep: what runs, in which order, recording which responses.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPlan {
    pub name: String,
    /// SHA-256 of the sweep file's bytes, hex.
    pub hash: String,
    /// Defaults plus the file's `[model]` overrides: every run starts here.
    pub base: Params,
    pub factors: Vec<Factor>,
    /// Design points in actual units, one per run, in run order.
    pub points: Vec<Vec<f64>>,
    /// Catalogue indices of the recorded responses, in the file's order.
    pub responses: Vec<usize>,
    /// The design as written.
    pub design: DesignSpec,
    /// What `optimize` and `run` optimise, and the strategy they compare with
    /// (actual units, factor order).
    pub objectives: Vec<Objective>,
    pub baseline: Option<Vec<f64>>,
    pub fit: FitSettings,
    /// Whether `run` refines each objective's surface optimum on the
    /// simulator (`[optimize] refine`; default: unless the sweep is robust).
    pub refine: bool,
    /// The draws of a robust sweep (`[[uncertain]]`, `[robust]`).
    pub robust: Option<Robust>,
    pub spec: SweepSpec,
}

impl SweepPlan {
    /// Reads and validates a sweep file.
    pub fn load(path: &Path) -> Result<SweepPlan, SpecError> {
        let file = path.display().to_string();
        let fail = |error| SpecError {
            file: file.clone(),
            error: Box::new(error),
        };
        let bytes = std::fs::read(path).map_err(|e| fail(PlanError::Read(e.to_string())))?;
        let text = String::from_utf8(bytes).map_err(|_| fail(PlanError::NotText))?;
        SweepPlan::parse(&text, &file)
    }

    /// Parses and validates a sweep file's text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<SweepPlan, SpecError> {
        let fail = |error| SpecError {
            file: file.to_string(),
            error: Box::new(error),
        };
        let mut spec: SweepSpec = toml::from_str(text)
            .map_err(|e| fail(PlanError::Syntax(e.to_string().trim_end().to_string())))?;
        let mut hashed = text.to_string();
        if let Some(name) = &spec.model_file {
            let path = Path::new(file).parent().unwrap_or(Path::new("")).join(name);
            let bad = |message: String| {
                fail(PlanError::ModelFile {
                    name: name.clone(),
                    message,
                })
            };
            let model = std::fs::read_to_string(&path).map_err(|e| bad(e.to_string()))?;
            spec.model_base =
                toml::from_str(&model).map_err(|e| bad(e.to_string().trim_end().to_string()))?;
            // The model file is part of the sweep: editing it changes the hash.
            hashed.push_str(&model);
        }
        let hash = format!("{:x}", Sha256::digest(hashed.as_bytes()));
        SweepPlan::new(spec, hash).map_err(fail)
    }

    /// The same sweep over another design, named `name`; its hash is the
    /// file's hash with the design folded in, so resuming one never picks up
    /// the other's rows.
    pub fn with_design(&self, name: &str, design: DesignSpec) -> Result<SweepPlan, PlanError> {
        let hash = format!(
            "{:x}",
            Sha256::digest(format!("{} {name} {}", self.hash, design.canonical()).as_bytes())
        );
        let mut spec = self.spec.clone();
        spec.name = name.to_string();
        spec.design = design;
        SweepPlan::new(spec, hash)
    }

    /// The nominal model's sweep of a robust one: the same design without
    /// draws or jitter, every uncertain key at its median, the objectives in
    /// their nominal form ([`Objective::nominal`]). Built by [`SweepPlan::new`]
    /// from the spec so changed, its hash the file's with "nominal" folded in
    /// (as [`SweepPlan::with_design`]'s), so that its results never resume
    /// from the robust sweep's or back. None for a sweep that is not robust.
    pub fn nominal(&self) -> Option<Result<SweepPlan, PlanError>> {
        let robust = self.robust.as_ref()?;
        let mut spec = self.spec.clone();
        spec.name = format!("{}-nominal", self.name);
        for (u, x) in robust.uncertain.iter().zip(robust.nominal()) {
            set_key(&mut spec.model, &u.key, toml::Value::Float(x));
        }
        spec.uncertain.clear();
        spec.robust = None;
        for f in &mut spec.factor {
            f.jitter_sd = None;
        }
        // The objectives name the robust sweep's statistics, which the
        // nominal sweep lacks: their nominal forms replace them.
        spec.objective.clear();
        let hash = format!(
            "{:x}",
            Sha256::digest(format!("{} nominal", self.hash).as_bytes())
        );
        Some(SweepPlan::new(spec, hash).map(|mut plan| {
            plan.objectives = self
                .objectives
                .iter()
                .filter_map(Objective::nominal)
                .collect();
            plan
        }))
    }

    /// Validates a parsed spec; errors name the entry.
    pub fn new(spec: SweepSpec, hash: String) -> Result<SweepPlan, PlanError> {
        let mut base = Params::default();
        base.apply_table(&spec.model_base)
            .map_err(|e| PlanError::ModelFile {
                name: spec.model_file.clone().unwrap_or_default(),
                message: e.to_string(),
            })?;
        base.apply_table(&spec.model).map_err(PlanError::Model)?;
        base.validate().map_err(PlanError::Model)?;
        let factors = spec
            .factor
            .iter()
            .enumerate()
            .map(|(i, f)| factor(i, f, &spec.factor))
            .collect::<Result<Vec<_>, _>>()?;
        let responses = match &spec.responses {
            None => (0..response_names().len()).collect(),
            Some(names) => {
                let mut out = Vec::new();
                for n in names {
                    let i = response_index(n).map_err(PlanError::Response)?;
                    if out.contains(&i) {
                        return Err(PlanError::ResponseTwice(n.clone()));
                    }
                    out.push(i);
                }
                out
            }
        };
        let points = points(&spec.design, &factors)?;
        if points.is_empty() {
            return Err(PlanError::NoRuns);
        }
        let baseline = spec
            .baseline
            .as_ref()
            .map(|t| baseline(t, &factors))
            .transpose()?;
        let infos: Vec<FactorInfo> = spec
            .factor
            .iter()
            .map(|f| FactorInfo {
                name: &f.name,
                key: &f.key,
                low: f.low,
                high: f.high,
                jitter_sd: f.jitter_sd,
            })
            .collect();
        let robust = Robust::new(&spec.uncertain, spec.robust.as_ref(), &infos, &base)?;
        let names: Vec<String> = factors.iter().map(|f| f.name.clone()).collect();
        let columns = match &robust {
            None => responses.iter().map(|&r| Column::Response(r)).collect(),
            Some(r) => summary::columns(&responses, r),
        };
        let mut objectives: Vec<Objective> = Vec::new();
        for o in &spec.objective {
            if objectives.iter().any(|p| p.name == o.name) {
                return Err(PlanError::ObjectiveTwice(o.name.clone()));
            }
            objectives.push(Objective::resolve(o, &names, &columns)?);
        }
        let plan = SweepPlan {
            refine: spec.optimize.refine.unwrap_or(robust.is_none()),
            robust,
            name: spec.name.clone(),
            hash,
            base,
            points,
            responses,
            design: spec.design.clone(),
            objectives,
            baseline,
            fit: fit_settings(&spec.fit)?,
            factors,
            spec,
        };
        if let Some(b) = &plan.baseline {
            plan.params_at(b)
                .and_then(|p| p.validate().map(|_| ()))
                .map_err(|e| PlanError::Baseline(BaselineError::Params(e)))?;
        }
        for (run, x) in plan.points.iter().enumerate() {
            plan.params_at(x)
                .and_then(|p| p.validate().map(|_| ()))
                .map_err(|error| PlanError::Run {
                    run,
                    point: plan.describe(run),
                    error,
                })?;
        }
        Ok(plan)
    }

    /// The runs: one per design point, or in a robust sweep one per design
    /// point and draw, point-major (run = point·M + draw).
    pub fn runs(&self) -> usize {
        self.points.len() * self.draws_per_point()
    }

    /// M in a robust sweep, else 1.
    pub fn draws_per_point(&self) -> usize {
        self.robust.as_ref().map_or(1, |r| r.samples)
    }

    /// The design point and (in a robust sweep) the draw of a run.
    pub fn locate(&self, run: usize) -> (usize, Option<usize>) {
        match &self.robust {
            None => (run, None),
            Some(r) => (run / r.samples, Some(run % r.samples)),
        }
    }

    /// The names of the columns between `run` and `status` in the results
    /// file: the factors; in a robust sweep `point`, `sample`, the factors
    /// (jittered) and the uncertain keys.
    pub fn run_columns(&self) -> Vec<String> {
        let Some(r) = &self.robust else {
            return self.factor_names();
        };
        let mut cols = vec!["point".to_string(), "sample".to_string()];
        cols.extend(self.factor_names());
        cols.extend(r.uncertain.iter().map(|u| u.key.clone()));
        cols
    }

    /// A run's values of [`SweepPlan::run_columns`]: the whole numbers (a
    /// robust run's point and sample), then the rest.
    pub fn row_values(&self, run: usize) -> (Vec<usize>, Vec<f64>) {
        match (self.locate(run), &self.robust) {
            ((p, Some(d)), Some(r)) => {
                let mut v = r.jittered(d, &self.points[p]);
                v.extend_from_slice(r.values(d));
                (vec![p, d], v)
            }
            _ => (Vec::new(), self.points[run].clone()),
        }
    }

    /// Every factor's coding (its bounds), in order.
    pub fn bounds(&self) -> Vec<Coding> {
        self.factors.iter().map(Factor::coding).collect()
    }

    /// The factors' names, in order (the results CSV's factor columns).
    pub fn factor_names(&self) -> Vec<String> {
        self.factors.iter().map(|f| f.name.clone()).collect()
    }

    /// What a downstream command can name as a response: the recorded
    /// responses; in a robust sweep the columns of its per-point file,
    /// `ok_fraction` and every response's statistics.
    pub fn outputs(&self) -> Vec<Column> {
        match &self.robust {
            None => self
                .responses
                .iter()
                .map(|&r| Column::Response(r))
                .collect(),
            Some(r) => summary::columns(&self.responses, r),
        }
    }

    /// The names of [`SweepPlan::outputs`].
    pub fn output_names(&self) -> Vec<String> {
        self.outputs().into_iter().map(Column::name).collect()
    }

    /// The recorded responses' names, in order (its response columns).
    pub fn response_names(&self) -> Vec<String> {
        let all = response_names();
        self.responses.iter().map(|&r| all[r].clone()).collect()
    }

    /// The parameter set of one run: the base with every factor's key set;
    /// in a robust sweep, at the point moved by the run's draw, with the
    /// draw's uncertain values.
    pub fn params(&self, run: usize) -> Result<Params, ParamError> {
        match (self.locate(run), &self.robust) {
            ((p, Some(d)), Some(r)) => {
                let mut params = self.params_at(&r.jittered(d, &self.points[p]))?;
                r.apply(d, &mut params)?;
                Ok(params)
            }
            _ => self.params_at(&self.points[run]),
        }
    }

    /// The parameter set at any point (actual units, factor order).
    pub fn params_at(&self, point: &[f64]) -> Result<Params, ParamError> {
        let mut p = self.base.clone();
        for (f, &x) in self.factors.iter().zip(point) {
            p.set(&f.key, Value::Number(x))?;
        }
        Ok(p)
    }

    /// The validated model of one run (validated at load, so this cannot fail).
    pub fn model(&self, run: usize) -> Model {
        Model::new(self.params(run).expect("checked at load")).expect("checked at load")
    }

    /// `tha = 15, thb = 12.5` for messages: design point `point`.
    pub fn describe(&self, point: usize) -> String {
        self.assignments(&self.points[point], |_| true, |x| x.to_string())
            .join(", ")
    }

    /// `name = value` for each factor `k` of the point `x` that `keep(k)`
    /// admits, values written by `fmt`: the one formatter of points in
    /// messages, titles and labels.
    pub fn assignments(
        &self,
        x: &[f64],
        keep: impl Fn(usize) -> bool,
        fmt: impl Fn(f64) -> String,
    ) -> Vec<String> {
        self.factors
            .iter()
            .zip(x)
            .enumerate()
            .filter(|(k, _)| keep(*k))
            .map(|(_, (f, &v))| format!("{} = {}", f.name, fmt(v)))
            .collect()
    }
}

/// Sets the dotted `key` (`clutch.mu_static`) in a model table to `value`,
/// creating or replacing the tables on its path.
fn set_key(table: &mut toml::Table, key: &str, value: toml::Value) {
    match key.split_once('.') {
        None => {
            table.insert(key.to_string(), value);
        }
        Some((head, rest)) => {
            let entry = table
                .entry(head.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if !entry.is_table() {
                *entry = toml::Value::Table(toml::Table::new());
            }
            let toml::Value::Table(inner) = entry else {
                unreachable!("made a table above")
            };
            set_key(inner, rest, value);
        }
    }
}

fn factor(index: usize, f: &FactorSpec, all: &[FactorSpec]) -> Result<Factor, PlanError> {
    let fail = |problem| PlanError::Factor {
        index,
        name: f.name.clone(),
        problem,
    };
    let valid_name = !f.name.is_empty()
        && f.name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.');
    if !valid_name || f.name == "run" || f.name == "status" {
        return Err(fail(FactorError::Name));
    }
    if response_names().contains(&f.name) {
        return Err(fail(FactorError::ResponseName));
    }
    if all[..index].iter().any(|g| g.name == f.name) {
        return Err(fail(FactorError::NameTwice));
    }
    if all[..index].iter().any(|g| g.key == f.key) {
        return Err(fail(FactorError::KeyTwice(f.key.clone())));
    }
    if !SCALAR_KEYS.iter().any(|(k, _, _)| *k == f.key) {
        return Err(fail(FactorError::UnknownKey {
            key: f.key.clone(),
            suggestion: nearest_key(&f.key),
        }));
    }
    if GRID_KEYS.contains(&f.key.as_str()) {
        return Err(fail(FactorError::Fixed(f.key.clone())));
    }
    if !(f.low.is_finite() && f.high.is_finite()) || f.low >= f.high {
        return Err(fail(FactorError::Range {
            low: f.low,
            high: f.high,
        }));
    }
    Ok(Factor {
        name: f.name.clone(),
        key: f.key.clone(),
        low: f.low,
        high: f.high,
    })
}

fn count(what: &'static str, value: i64) -> Result<usize, DesignError> {
    usize::try_from(value).map_err(|_| DesignError::Negative { what, value })
}

fn seed32(seed: u64) -> Result<u32, DesignError> {
    u32::try_from(seed).map_err(|_| DesignError::Seed(seed))
}

/// The design's points in actual units.
fn points(d: &DesignSpec, factors: &[Factor]) -> Result<Vec<Vec<f64>>, PlanError> {
    let k = factors.len();
    if k == 0 {
        return Err(PlanError::NoFactors);
    }
    let coded = coded_points(d, factors).map_err(PlanError::Design)?;
    let Some(coded) = coded else {
        let DesignSpec::Table { points } = d else {
            unreachable!("only a table is in actual units")
        };
        return Ok(points.clone());
    };
    Ok(coded
        .into_iter()
        .map(|p| {
            p.iter()
                .zip(factors)
                .map(|(&c, f)| f.coding().decode(c))
                .collect()
        })
        .collect())
}

/// The design's points in coded units, or None for a table (actual units,
/// checked against the bounds).
fn coded_points(d: &DesignSpec, factors: &[Factor]) -> Result<Option<Vec<Vec<f64>>>, DesignError> {
    let k = factors.len();
    Ok(Some(match d {
        DesignSpec::Table { points } => {
            for (row, p) in points.iter().enumerate() {
                if p.len() != k {
                    return Err(DesignError::PointLength {
                        row,
                        got: p.len(),
                        factors: k,
                    });
                }
                for (&value, f) in p.iter().zip(factors) {
                    if !(value.is_finite() && value >= f.low && value <= f.high) {
                        return Err(DesignError::PointOutside {
                            row,
                            name: f.name.clone(),
                            value,
                            low: f.low,
                            high: f.high,
                        });
                    }
                }
            }
            return Ok(None);
        }
        DesignSpec::Grid { levels } => {
            let levels: Vec<i64> = match levels {
                Levels::All(n) => vec![*n; k],
                Levels::Each(v) if v.len() == k => v.clone(),
                Levels::Each(v) => {
                    return Err(DesignError::LevelCounts {
                        got: v.len(),
                        factors: k,
                    });
                }
            };
            let mut ls = Vec::new();
            for (&l, f) in levels.iter().zip(factors) {
                if l < 2 {
                    return Err(DesignError::TooFewLevels {
                        name: f.name.clone(),
                        levels: l,
                    });
                }
                ls.push(l as usize);
            }
            let total = ls.iter().try_fold(1usize, |a, &l| a.checked_mul(l));
            if total.is_none_or(|t| t > 1 << 32) {
                return Err(DesignError::GridTooLarge);
            }
            design::grid(&ls)
        }
        DesignSpec::Bbd { center } => {
            if !(3..=7).contains(&k) {
                return Err(DesignError::BbdFactors(k));
            }
            design::bbd(k, count("center", *center)?)
        }
        DesignSpec::Ccd { alpha, center } => {
            let a = match alpha {
                Alpha::Named(s) if s == "face" => 1.0,
                Alpha::Named(s) if s == "rotatable" => design::rotatable_alpha(k),
                Alpha::Named(s) => return Err(DesignError::AlphaName(s.clone())),
                Alpha::Value(a) if a.is_finite() && *a > 0.0 => *a,
                Alpha::Value(a) => return Err(DesignError::AlphaValue(*a)),
            };
            if k > 20 {
                return Err(DesignError::CcdTooLarge(k));
            }
            design::ccd(k, a, count("center", *center)?)
        }
        DesignSpec::Lhs { samples, seed } => design::lhs(k, count("samples", *samples)?, *seed),
        DesignSpec::Sobol { samples, seed } => {
            if k > design::SOBOL_MAX_DIMS {
                return Err(DesignError::TooManyFactors {
                    kind: "sobol",
                    max: design::SOBOL_MAX_DIMS,
                });
            }
            let seed = seed32(*seed)?;
            let n = count("samples", *samples)?;
            if n > u32::MAX as usize {
                return Err(DesignError::TooManyRuns(n.to_string()));
            }
            design::sobol(k, n, seed)
        }
        DesignSpec::Saltelli { samples, seed } => {
            if 2 * k > design::SOBOL_MAX_DIMS {
                return Err(DesignError::TooManyFactors {
                    kind: "saltelli",
                    max: design::SOBOL_MAX_DIMS / 2,
                });
            }
            let seed = seed32(*seed)?;
            let n = count("samples", *samples)?;
            if n.checked_mul(k + 2).is_none_or(|r| r > u32::MAX as usize) {
                return Err(DesignError::TooManyRuns(format!("{n}·(d + 2)")));
            }
            design::saltelli(k, n, seed)
        }
    }))
}

/// `[baseline]`: a value for every factor, inside its range or not (a
/// baseline may sit outside the swept box), by factor name.
fn baseline(t: &toml::Table, factors: &[Factor]) -> Result<Vec<f64>, PlanError> {
    let names: Vec<String> = factors.iter().map(|f| f.name.clone()).collect();
    for key in t.keys() {
        if !names.contains(key) {
            return Err(PlanError::Baseline(BaselineError::NotAFactor {
                key: key.clone(),
                suggestion: crate::suggest::nearest(key, names.iter().map(String::as_str)),
                factors: names.clone(),
            }));
        }
    }
    factors
        .iter()
        .map(|f| match t.get(&f.name) {
            Some(toml::Value::Float(v)) if v.is_finite() => Ok(*v),
            Some(toml::Value::Integer(v)) => Ok(*v as f64),
            Some(v) => Err(BaselineError::NotANumber {
                name: f.name.clone(),
                value: v.to_string(),
            }),
            None => Err(BaselineError::Missing(f.name.clone())),
        })
        .collect::<Result<_, _>>()
        .map_err(PlanError::Baseline)
}

/// `[fit]`: model name and reduction level.
fn fit_settings(f: &FitSpec) -> Result<FitSettings, PlanError> {
    let model = ModelChoice::parse(&f.model).ok_or_else(|| PlanError::FitModel(f.model.clone()))?;
    if let Some(a) = f.reduce
        && !(a > 0.0 && a < 1.0)
    {
        return Err(PlanError::FitReduce(a));
    }
    Ok(FitSettings {
        model,
        reduce: f.reduce,
    })
}
