//! Validation of a sweep file into a [`SweepPlan`]: factors resolved to model
//! keys, the design expanded to numbered runs in actual units, every run's
//! parameter set checked (MODEL.md §1) before anything runs.

use std::path::Path;

use sha2::{Digest, Sha256};
use thiserror::Error;

use super::design;
use super::spec::FitSpec;
use super::spec::{Alpha, DesignSpec, FactorSpec, Levels, SweepSpec};
use crate::metrics::{response_index, response_names};
use crate::model::{Model, ParamError, Params, SCALAR_KEYS, Value, nearest_key};
use crate::optimize::objective::Objective;
use crate::rsm::{ModelChoice, terms::Order};

/// A bad sweep file: the message names the file and the entry.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{file}: {message}")]
pub struct SpecError {
    pub file: String,
    pub message: String,
}

/// One validated factor.
#[derive(Clone, Debug, PartialEq)]
pub struct Factor {
    pub name: String,
    pub key: String,
    pub low: f64,
    pub high: f64,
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
    pub spec: SweepSpec,
}

/// How every response surface of the sweep is fitted (`[fit]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitSettings {
    pub model: ModelChoice,
    /// Backward elimination at this level.
    pub reduce: Option<f64>,
}

impl SweepPlan {
    /// Reads and validates a sweep file.
    pub fn load(path: &Path) -> Result<SweepPlan, SpecError> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| SpecError {
            file: file.clone(),
            message: e.to_string(),
        })?;
        let text = String::from_utf8(bytes).map_err(|_| SpecError {
            file: file.clone(),
            message: "not UTF-8 text".into(),
        })?;
        SweepPlan::parse(&text, &file)
    }

    /// Parses and validates a sweep file's text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<SweepPlan, SpecError> {
        let spec: SweepSpec = toml::from_str(text).map_err(|e| SpecError {
            file: file.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let hash = format!("{:x}", Sha256::digest(text.as_bytes()));
        SweepPlan::new(spec, hash).map_err(|message| SpecError {
            file: file.to_string(),
            message,
        })
    }

    /// The same sweep over another design, named `name`; its hash is the
    /// file's hash with the design folded in, so resuming one never picks up
    /// the other's rows.
    pub fn with_design(&self, name: &str, design: DesignSpec) -> Result<SweepPlan, String> {
        let hash = format!(
            "{:x}",
            Sha256::digest(format!("{} {name} {design:?}", self.hash).as_bytes())
        );
        let mut spec = self.spec.clone();
        spec.name = name.to_string();
        spec.design = design;
        SweepPlan::new(spec, hash)
    }

    /// Validates a parsed spec; errors name the entry.
    pub fn new(spec: SweepSpec, hash: String) -> Result<SweepPlan, String> {
        let mut base = Params::default();
        base.apply_table(&spec.model)
            .map_err(|e| format!("[model]: {e}"))?;
        base.validate().map_err(|e| format!("[model]: {e}"))?;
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
                    let i = response_index(n).map_err(|e| format!("responses: {e}"))?;
                    if out.contains(&i) {
                        return Err(format!("responses: `{n}` is listed twice"));
                    }
                    out.push(i);
                }
                out
            }
        };
        let points = points(&spec.design, &factors)?;
        if points.is_empty() {
            return Err("[design]: the design has no runs".into());
        }
        let names: Vec<String> = factors.iter().map(|f| f.name.clone()).collect();
        let mut objectives: Vec<Objective> = Vec::new();
        for o in &spec.objective {
            if objectives.iter().any(|p| p.name == o.name) {
                return Err(format!("[[objective]] `{}` is defined twice", o.name));
            }
            objectives.push(Objective::resolve(o, &names, &responses)?);
        }
        let baseline = spec
            .baseline
            .as_ref()
            .map(|t| baseline(t, &factors))
            .transpose()?;
        let plan = SweepPlan {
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
                .map_err(|e| format!("[baseline]: {e}"))?;
        }
        for run in 0..plan.points.len() {
            plan.params(run)
                .and_then(|p| p.validate().map(|_| ()))
                .map_err(|e| format!("run {run} ({}): {e}", plan.describe(run)))?;
        }
        Ok(plan)
    }

    pub fn runs(&self) -> usize {
        self.points.len()
    }

    /// The factors' names, in order (the results CSV's factor columns).
    pub fn factor_names(&self) -> Vec<String> {
        self.factors.iter().map(|f| f.name.clone()).collect()
    }

    /// The recorded responses' names, in order (its response columns).
    pub fn response_names(&self) -> Vec<String> {
        let all = response_names();
        self.responses.iter().map(|&r| all[r].clone()).collect()
    }

    /// The parameter set of one run: the base with every factor's key set.
    pub fn params(&self, run: usize) -> Result<Params, ParamError> {
        self.params_at(&self.points[run])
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

    /// `tha = 15, thb = 12.5` for messages.
    pub fn describe(&self, run: usize) -> String {
        self.factors
            .iter()
            .zip(&self.points[run])
            .map(|(f, x)| format!("{} = {x}", f.name))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

fn factor(i: usize, f: &FactorSpec, all: &[FactorSpec]) -> Result<Factor, String> {
    let at = format!("factor {} (`{}`)", i + 1, f.name);
    let valid_name = !f.name.is_empty()
        && f.name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.');
    if !valid_name || f.name == "run" || f.name == "status" {
        return Err(format!(
            "{at}: a factor name is letters, digits, `_` and `.`, and not `run` or `status`"
        ));
    }
    if response_names().contains(&f.name) {
        return Err(format!("{at}: the name is a response's"));
    }
    if all[..i].iter().any(|g| g.name == f.name) {
        return Err(format!("{at}: another factor has this name"));
    }
    if all[..i].iter().any(|g| g.key == f.key) {
        return Err(format!("{at}: another factor sets `{}`", f.key));
    }
    if !SCALAR_KEYS.iter().any(|(k, _, _)| *k == f.key) {
        let hint = nearest_key(&f.key)
            .map(|k| format!(" (did you mean `{k}`?)"))
            .unwrap_or_default();
        return Err(format!("{at}: unknown key `{}`{hint}", f.key));
    }
    if f.key == "sim.dt" || f.key == "sim.t_end" {
        return Err(format!(
            "{at}: `{}` cannot vary within a sweep (runs integrate in lockstep); set it in [model]",
            f.key
        ));
    }
    if !(f.low.is_finite() && f.high.is_finite()) || f.low >= f.high {
        return Err(format!(
            "{at}: low = {} must be below high = {}",
            f.low, f.high
        ));
    }
    Ok(Factor {
        name: f.name.clone(),
        key: f.key.clone(),
        low: f.low,
        high: f.high,
    })
}

fn count(what: &str, n: i64) -> Result<usize, String> {
    usize::try_from(n).map_err(|_| format!("[design]: {what} = {n} must be ≥ 0"))
}

/// The design's points in actual units.
fn points(d: &DesignSpec, factors: &[Factor]) -> Result<Vec<Vec<f64>>, String> {
    let k = factors.len();
    if k == 0 {
        return Err("no [[factor]]: a sweep needs at least one".into());
    }
    let coded = match d {
        DesignSpec::Table { points } => {
            for (r, p) in points.iter().enumerate() {
                if p.len() != k {
                    return Err(format!(
                        "[design] points[{r}]: {} values for {k} factors",
                        p.len()
                    ));
                }
                for (x, f) in p.iter().zip(factors) {
                    if !(x.is_finite() && *x >= f.low && *x <= f.high) {
                        return Err(format!(
                            "[design] points[{r}]: {} = {x} lies outside [{}, {}]",
                            f.name, f.low, f.high
                        ));
                    }
                }
            }
            return Ok(points.clone());
        }
        DesignSpec::Grid { levels } => {
            let levels: Vec<i64> = match levels {
                Levels::All(n) => vec![*n; k],
                Levels::Each(v) if v.len() == k => v.clone(),
                Levels::Each(v) => {
                    return Err(format!(
                        "[design] levels: {} counts for {k} factors",
                        v.len()
                    ));
                }
            };
            let mut ls = Vec::new();
            for (l, f) in levels.iter().zip(factors) {
                if *l < 2 {
                    return Err(format!(
                        "[design] levels: {} for `{}`; a grid needs at least 2 (ends included)",
                        l, f.name
                    ));
                }
                ls.push(*l as usize);
            }
            let total = ls.iter().try_fold(1usize, |a, &l| a.checked_mul(l));
            if total.is_none_or(|t| t > 1 << 32) {
                return Err("[design] levels: the grid has more than 2^32 runs".into());
            }
            design::grid(&ls)
        }
        DesignSpec::Bbd { center } => {
            if !(3..=7).contains(&k) {
                return Err(format!(
                    "[design] bbd: Box–Behnken takes 3 to 7 factors, not {k}"
                ));
            }
            design::bbd(k, count("center", *center)?)
        }
        DesignSpec::Ccd { alpha, center } => {
            let a = match alpha {
                Alpha::Named(s) if s == "face" => 1.0,
                Alpha::Named(s) if s == "rotatable" => design::rotatable_alpha(k),
                Alpha::Named(s) => {
                    return Err(format!(
                        "[design] alpha: `{s}`; expected \"face\", \"rotatable\" or a number"
                    ));
                }
                Alpha::Value(a) if a.is_finite() && *a > 0.0 => *a,
                Alpha::Value(a) => return Err(format!("[design] alpha: {a} must be > 0")),
            };
            if k > 20 {
                return Err(format!(
                    "[design] ccd: {k} factors make 2^{k} factorial runs"
                ));
            }
            design::ccd(k, a, count("center", *center)?)
        }
        DesignSpec::Lhs { samples, seed } => design::lhs(k, count("samples", *samples)?, *seed),
        DesignSpec::Sobol { samples, seed } => {
            if k > design::SOBOL_MAX_DIMS {
                return Err(format!(
                    "[design] sobol: at most {} factors",
                    design::SOBOL_MAX_DIMS
                ));
            }
            let seed = u32::try_from(*seed)
                .map_err(|_| format!("[design] seed: {seed} must be below 2^32"))?;
            let n = count("samples", *samples)?;
            if n > u32::MAX as usize {
                return Err(format!("[design] samples: {n} exceeds 2^32"));
            }
            design::sobol(k, n, seed)
        }
        DesignSpec::Saltelli { samples, seed } => {
            if 2 * k > design::SOBOL_MAX_DIMS {
                return Err(format!(
                    "[design] saltelli: at most {} factors",
                    design::SOBOL_MAX_DIMS / 2
                ));
            }
            let seed = u32::try_from(*seed)
                .map_err(|_| format!("[design] seed: {seed} must be below 2^32"))?;
            let n = count("samples", *samples)?;
            if n.checked_mul(k + 2).is_none_or(|r| r > u32::MAX as usize) {
                return Err(format!("[design] samples: {n}·(d + 2) runs exceed 2^32"));
            }
            // The scheme's unit cube [0, 1)^d in coded units.
            crate::sensitivity::design(k, n, seed)
                .into_iter()
                .map(|p| p.into_iter().map(|u| 2.0 * u - 1.0).collect())
                .collect()
        }
    };
    Ok(coded
        .into_iter()
        .map(|p| {
            p.iter()
                .zip(factors)
                .map(|(&c, f)| design::decode(c, f.low, f.high))
                .collect()
        })
        .collect())
}

/// `[baseline]`: a value for every factor, inside its range or not (a
/// baseline may sit outside the swept box), by factor name.
fn baseline(t: &toml::Table, factors: &[Factor]) -> Result<Vec<f64>, String> {
    for key in t.keys() {
        if !factors.iter().any(|f| f.name == *key) {
            let names: Vec<&str> = factors.iter().map(|f| f.name.as_str()).collect();
            return Err(format!(
                "[baseline]: `{key}` is not a factor{}",
                crate::suggest::nearest(key, names.iter().copied())
                    .map(|s| format!(" (did you mean `{s}`?)"))
                    .unwrap_or_else(|| format!(" (factors: {})", names.join(", ")))
            ));
        }
    }
    factors
        .iter()
        .map(|f| match t.get(&f.name) {
            Some(toml::Value::Float(v)) if v.is_finite() => Ok(*v),
            Some(toml::Value::Integer(v)) => Ok(*v as f64),
            Some(v) => Err(format!("[baseline]: `{}` = {v} is not a number", f.name)),
            None => Err(format!("[baseline]: no value for factor `{}`", f.name)),
        })
        .collect()
}

/// `[fit]`: model name and reduction level.
fn fit_settings(f: &FitSpec) -> Result<FitSettings, String> {
    let model = match f.model.as_str() {
        "linear" => ModelChoice::Order(Order::Linear),
        "2fi" => ModelChoice::Order(Order::TwoFi),
        "quadratic" => ModelChoice::Order(Order::Quadratic),
        "cubic" => ModelChoice::Order(Order::Cubic),
        "auto" => ModelChoice::Auto,
        m => {
            return Err(format!(
                "[fit]: `model` = `{m}`: expected linear, 2fi, quadratic, cubic or auto"
            ));
        }
    };
    if let Some(a) = f.reduce
        && !(a > 0.0 && a < 1.0)
    {
        return Err(format!("[fit]: `reduce` = {a} must lie in (0, 1)"));
    }
    Ok(FitSettings {
        model,
        reduce: f.reduce,
    })
}
