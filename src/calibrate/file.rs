//! The calibration file (issue 30): serde mirror, and its validation into a
//! [`CalibrationProblem`]: the base model, the factors that differ between tests, the
//! estimated parameters with their bounds and scales, the measured tests
//! (one row of a CSV each) and traces, and the optimiser's settings. Every
//! refusal names the file and the entry; paths are relative to the
//! calibration file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use thiserror::Error;

use crate::metrics::response_index;
use crate::model::rhs::SIGNAL_NAMES;
use crate::model::{Model, Params, SCALAR_KEYS, Value, nearest_key};

/// A bad calibration file, or a bad file it names.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{file}: {entry}: {message}")]
pub struct CalError {
    pub file: String,
    pub entry: String,
    pub message: String,
}

/// The file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CalSpec {
    name: String,
    #[serde(default)]
    model: toml::Table,
    #[serde(default)]
    factor: Vec<FactorSpec>,
    #[serde(default)]
    parameter: Vec<ParameterSpec>,
    #[serde(default)]
    data: Option<DataSpec>,
    #[serde(default)]
    trace: Vec<TraceSpec>,
    #[serde(default)]
    calibrate: SettingsSpec,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FactorSpec {
    name: String,
    key: String,
    #[serde(default)]
    low: Option<f64>,
    #[serde(default)]
    high: Option<f64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ParameterSpec {
    key: String,
    low: f64,
    high: f64,
    #[serde(default)]
    start: Option<f64>,
    #[serde(default)]
    scale: Scale,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DataSpec {
    file: String,
    #[serde(default)]
    responses: Option<Vec<String>>,
    #[serde(default)]
    columns: BTreeMap<String, String>,
    #[serde(default)]
    sd: BTreeMap<String, f64>,
    #[serde(default)]
    levels: Levels,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TraceSpec {
    file: String,
    #[serde(default)]
    set: BTreeMap<String, f64>,
    #[serde(default)]
    signals: Option<Vec<String>>,
    #[serde(default)]
    sd: BTreeMap<String, f64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SettingsSpec {
    #[serde(default = "default_starts")]
    starts: i64,
    #[serde(default = "default_seed")]
    seed: u32,
    #[serde(default = "default_iterations")]
    max_iterations: i64,
    #[serde(default = "default_gtol")]
    gtol: f64,
    #[serde(default = "default_xtol")]
    xtol: f64,
    #[serde(default = "default_ftol")]
    ftol: f64,
    #[serde(default = "default_profile_points")]
    profile_points: i64,
}

impl Default for SettingsSpec {
    fn default() -> Self {
        SettingsSpec {
            starts: default_starts(),
            seed: default_seed(),
            max_iterations: default_iterations(),
            gtol: default_gtol(),
            xtol: default_xtol(),
            ftol: default_ftol(),
            profile_points: default_profile_points(),
        }
    }
}

fn default_starts() -> i64 {
    8
}
fn default_seed() -> u32 {
    1
}
fn default_iterations() -> i64 {
    100
}
fn default_gtol() -> f64 {
    1e-8
}
fn default_xtol() -> f64 {
    1e-8
}
fn default_ftol() -> f64 {
    1e-8
}
fn default_profile_points() -> i64 {
    20
}

/// A strategy setting that differs between tests.
#[derive(Clone, Debug, PartialEq)]
pub struct Factor {
    pub name: String,
    pub key: String,
}

/// How a parameter is searched: its optimisation coordinate u ∈ [0, 1]
/// (`scale = "linear"`, the default, or `"log"`; another value is an error
/// naming both).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// u = (θ − low)/(high − low).
    #[default]
    Linear,
    /// u = ln(θ/low)/ln(high/low).
    Log,
}

impl Scale {
    pub fn name(self) -> &'static str {
        match self {
            Scale::Linear => "linear",
            Scale::Log => "log",
        }
    }
}

/// What the fit makes of each measured response's level (`[data] levels`):
/// `"fitted"` (the default) fits the values as they are; `"free"` gives every
/// response an offset of its own, estimated with the parameters (in closed
/// form, the weighted mean of its residuals), so that only the response's
/// variation over the tests is fitted: for data from another model or rig
/// whose levels this model is not meant to match.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Levels {
    #[default]
    Fitted,
    Free,
}

/// An estimated parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    pub key: String,
    pub low: f64,
    pub high: f64,
    pub start: f64,
    pub scale: Scale,
}

impl Parameter {
    /// θ → u.
    pub fn to_u(&self, theta: f64) -> f64 {
        match self.scale {
            Scale::Linear => (theta - self.low) / (self.high - self.low),
            Scale::Log => (theta / self.low).ln() / (self.high / self.low).ln(),
        }
    }

    /// u → θ, clamped to the bounds.
    pub fn from_u(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        let theta = match self.scale {
            Scale::Linear => self.low + u * (self.high - self.low),
            Scale::Log => self.low * (u * (self.high / self.low).ln()).exp(),
        };
        theta.clamp(self.low, self.high)
    }

    /// dθ/du at θ.
    pub fn dtheta_du(&self, theta: f64) -> f64 {
        match self.scale {
            Scale::Linear => self.high - self.low,
            Scale::Log => theta * (self.high / self.low).ln(),
        }
    }
}

/// One measured test: its factor settings and measured responses.
#[derive(Clone, Debug, PartialEq)]
pub struct Test {
    /// The `run` column where the file has one, else the row's index.
    pub label: String,
    /// Factor values, in factor order.
    pub factors: Vec<f64>,
    /// Per response of [`CalibrationProblem::responses`]: the measured value (None
    /// where the cell is empty) and its sd (None where not given).
    pub measured: Vec<Option<f64>>,
    pub sd: Vec<Option<f64>>,
}

/// One measured time series of one test.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// The file, as written in the calibration file.
    pub file: String,
    pub factors: Vec<f64>,
    /// Indices into `SIGNAL_NAMES`.
    pub signals: Vec<usize>,
    /// Sample times, s, strictly increasing.
    pub t: Vec<f64>,
    /// `values[s][i]`: signal s at t[i] (None where the cell is empty).
    pub values: Vec<Vec<Option<f64>>>,
    /// Per signal, the sd where given.
    pub sd: Vec<Option<f64>>,
}

/// The optimiser's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    pub starts: usize,
    pub seed: u32,
    pub max_iterations: usize,
    pub gtol: f64,
    pub xtol: f64,
    pub ftol: f64,
    pub profile_points: usize,
}

/// A validated calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationProblem {
    pub name: String,
    /// The calibration file, for messages.
    pub file: String,
    /// The default model with the `[model]` overrides.
    pub base: Params,
    /// The `[model]` table as written (for `calibrated.toml`).
    pub model: toml::Table,
    pub factors: Vec<Factor>,
    pub parameters: Vec<Parameter>,
    /// Catalogue indices of the measured responses.
    pub responses: Vec<usize>,
    pub tests: Vec<Test>,
    pub traces: Vec<Trace>,
    pub settings: Settings,
    /// `[data] levels`: whether each response's offset is estimated.
    pub levels: Levels,
}

impl CalibrationProblem {
    /// The parameter set of one test (factor values `factors`) at θ.
    pub fn params(
        &self,
        factors: &[f64],
        theta: &[f64],
    ) -> Result<Params, crate::model::ParamError> {
        let mut p = self.base.clone();
        for (f, &x) in self.factors.iter().zip(factors) {
            p.set(&f.key, Value::Number(x))?;
        }
        for (q, &x) in self.parameters.iter().zip(theta) {
            p.set(&q.key, Value::Number(x))?;
        }
        Ok(p)
    }

    /// The offsets the fit estimates besides the parameters: one per
    /// measured response with free levels (`[data] levels = "free"`), else none.
    pub fn offsets(&self) -> usize {
        match self.levels {
            Levels::Fitted => 0,
            Levels::Free => (0..self.responses.len())
                .filter(|&j| self.tests.iter().any(|t| t.measured[j].is_some()))
                .count(),
        }
    }

    /// Whether every residual has a given sd (absolute weights).
    pub fn absolute(&self) -> bool {
        self.tests.iter().all(|t| {
            t.measured
                .iter()
                .zip(&t.sd)
                .all(|(m, s)| m.is_none() || s.is_some())
        }) && self.traces.iter().all(|t| t.sd.iter().all(Option::is_some))
    }

    /// The start θ of the parameters.
    pub fn start(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.start).collect()
    }

    /// Reads and validates a calibration file.
    pub fn load(path: &Path) -> Result<CalibrationProblem, CalError> {
        let file = path.display().to_string();
        let fail = |entry: &str, message: String| CalError {
            file: file.clone(),
            entry: entry.to_string(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| fail("read", e.to_string()))?;
        let spec: CalSpec = toml::from_str(&text)
            .map_err(|e| fail("syntax", e.to_string().trim_end().to_string()))?;
        let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
        Builder { file, dir }.build(spec)
    }
}

struct Builder {
    file: String,
    dir: PathBuf,
}

fn known_key(key: &str) -> Result<(), String> {
    if SCALAR_KEYS.iter().any(|(k, _, _)| *k == key) {
        return Ok(());
    }
    Err(match nearest_key(key) {
        Some(k) => format!("unknown model key `{key}` (did you mean `{k}`?)"),
        None => format!("unknown model key `{key}`"),
    })
}

/// A CSV file: its header (after renames) and its cells.
struct Csv {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Csv {
    fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
}

impl Builder {
    fn fail(&self, entry: impl Into<String>, message: impl Into<String>) -> CalError {
        CalError {
            file: self.file.clone(),
            entry: entry.into(),
            message: message.into(),
        }
    }

    fn build(&self, spec: CalSpec) -> Result<CalibrationProblem, CalError> {
        let mut base = Params::default();
        base.apply_table(&spec.model)
            .and_then(|_| base.validate())
            .map_err(|e| self.fail("[model]", e.to_string()))?;
        let factors = self.factors(&spec.factor)?;
        let parameters = self.parameters(&spec.parameter, &factors, &base)?;
        let settings = self.settings(&spec.calibrate, parameters.len())?;
        let (responses, tests) = match &spec.data {
            Some(d) => self.data(d, &factors, &spec.factor)?,
            None => (Vec::new(), Vec::new()),
        };
        let traces = spec
            .trace
            .iter()
            .enumerate()
            .map(|(i, t)| self.trace(i, t, &factors, &base))
            .collect::<Result<Vec<_>, _>>()?;
        if tests.is_empty() && traces.is_empty() {
            return Err(self.fail(
                "[data]",
                "nothing to fit: give [data] with at least one test, or a [[trace]]",
            ));
        }
        let problem = CalibrationProblem {
            name: spec.name,
            file: self.file.clone(),
            base,
            model: spec.model,
            factors,
            parameters,
            responses,
            tests,
            traces,
            settings,
            levels: spec.data.as_ref().map_or(Levels::Fitted, |d| d.levels),
        };
        // n > p (+ the free levels): with as many values as unknowns (or
        // fewer) the fit can pass through every one, and nothing is left to
        // estimate σ² or to say what the data determine.
        let n: usize = problem
            .tests
            .iter()
            .map(|t| t.measured.iter().flatten().count())
            .chain(
                problem
                    .traces
                    .iter()
                    .flat_map(|t| t.values.iter().map(|v| v.iter().flatten().count())),
            )
            .sum();
        let (p, k) = (problem.parameters.len(), problem.offsets());
        if n <= p + k {
            let plural =
                |k: usize, what: &str| format!("{k} {what}{}", if k == 1 { "" } else { "s" });
            let levels = if k > 0 {
                format!(" and {}", plural(k, "free level"))
            } else {
                String::new()
            };
            return Err(self.fail(
                "[data]",
                format!(
                    "{n} measured values for {}{levels}: a fit needs more values than unknowns",
                    plural(p, "parameter")
                ),
            ));
        }
        let theta = problem.start();
        for t in &problem.tests {
            problem
                .params(&t.factors, &theta)
                .map_err(|e| e.to_string())
                .and_then(|p| Model::new(p).map(|_| ()).map_err(|e| e.to_string()))
                .map_err(|m| self.fail(format!("[data] test {}", t.label), m))?;
        }
        for t in &problem.traces {
            problem
                .params(&t.factors, &theta)
                .map_err(|e| e.to_string())
                .and_then(|p| Model::new(p).map(|_| ()).map_err(|e| e.to_string()))
                .map_err(|m| self.fail(format!("[[trace]] `{}`", t.file), m))?;
        }
        Ok(problem)
    }

    fn factors(&self, specs: &[FactorSpec]) -> Result<Vec<Factor>, CalError> {
        let mut out: Vec<Factor> = Vec::new();
        for (i, f) in specs.iter().enumerate() {
            let entry = format!("[[factor]] {} (`{}`)", i + 1, f.name);
            known_key(&f.key).map_err(|m| self.fail(&entry, m))?;
            if out.iter().any(|o| o.name == f.name || o.key == f.key) {
                return Err(self.fail(&entry, "a name or key given twice"));
            }
            if let (Some(lo), Some(hi)) = (f.low, f.high)
                && lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less)
            {
                return Err(self.fail(&entry, format!("low = {lo} must be below high = {hi}")));
            }
            out.push(Factor {
                name: f.name.clone(),
                key: f.key.clone(),
            });
        }
        Ok(out)
    }

    fn parameters(
        &self,
        specs: &[ParameterSpec],
        factors: &[Factor],
        base: &Params,
    ) -> Result<Vec<Parameter>, CalError> {
        if specs.is_empty() {
            return Err(self.fail("[[parameter]]", "none given: nothing to estimate"));
        }
        let mut out: Vec<Parameter> = Vec::new();
        for (i, p) in specs.iter().enumerate() {
            let entry = format!("[[parameter]] {} (`{}`)", i + 1, p.key);
            let fail = |m: String| self.fail(&entry, m);
            known_key(&p.key).map_err(fail)?;
            if p.key.starts_with("sim.") {
                return Err(fail("the integrator's settings are not estimated".into()));
            }
            if out.iter().any(|o| o.key == p.key) {
                return Err(fail("estimated twice".into()));
            }
            if factors.iter().any(|f| f.key == p.key) {
                return Err(fail("is also a [[factor]]'s key".into()));
            }
            if !(p.low.is_finite() && p.high.is_finite() && p.low < p.high) {
                return Err(fail(format!(
                    "low = {} must be below high = {}, both finite",
                    p.low, p.high
                )));
            }
            let scale = p.scale;
            if scale == Scale::Log && p.low <= 0.0 {
                return Err(fail(format!("scale `log` needs low > 0, not {}", p.low)));
            }
            let start = p
                .start
                .unwrap_or_else(|| base.get(&p.key).expect("a known key"));
            if !(p.low..=p.high).contains(&start) {
                return Err(fail(format!(
                    "start = {start} lies outside [{}, {}]",
                    p.low, p.high
                )));
            }
            out.push(Parameter {
                key: p.key.clone(),
                low: p.low,
                high: p.high,
                start,
                scale,
            });
        }
        Ok(out)
    }

    fn settings(&self, s: &SettingsSpec, parameters: usize) -> Result<Settings, CalError> {
        let e = "[calibrate]";
        if s.starts < 1 {
            return Err(self.fail(e, format!("starts = {} must be at least 1", s.starts)));
        }
        if s.max_iterations < 1 {
            return Err(self.fail(e, "max_iterations must be at least 1"));
        }
        if s.profile_points < 4 {
            return Err(self.fail(e, "profile_points must be at least 4"));
        }
        for (name, v) in [("gtol", s.gtol), ("xtol", s.xtol), ("ftol", s.ftol)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(self.fail(e, format!("{name} = {v} must be ≥ 0")));
            }
        }
        if parameters > crate::sweep::design::SOBOL_MAX_DIMS {
            return Err(self.fail(e, "too many parameters for the Sobol' starts"));
        }
        Ok(Settings {
            starts: s.starts as usize,
            seed: s.seed,
            max_iterations: s.max_iterations as usize,
            gtol: s.gtol,
            xtol: s.xtol,
            ftol: s.ftol,
            profile_points: s.profile_points as usize,
        })
    }

    /// Reads a CSV named in the file, renaming columns.
    fn csv(
        &self,
        entry: &str,
        name: &str,
        renames: &BTreeMap<String, String>,
    ) -> Result<Csv, CalError> {
        let path = self.dir.join(name);
        let fail = |m: String| self.fail(entry, format!("`{name}`: {m}"));
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_path(&path)
            .map_err(|e| fail(e.to_string()))?;
        let mut header: Vec<String> = reader
            .headers()
            .map_err(|e| fail(e.to_string()))?
            .iter()
            .map(str::to_string)
            .collect();
        for (from, to) in renames {
            let i = header
                .iter()
                .position(|h| h == from)
                .ok_or_else(|| fail(format!("columns: no column `{from}` to rename")))?;
            header[i] = to.clone();
        }
        for (i, h) in header.iter().enumerate() {
            if header[..i].contains(h) {
                return Err(fail(format!("column `{h}` appears twice")));
            }
        }
        let mut rows = Vec::new();
        for r in reader.records() {
            let r = r.map_err(|e| fail(e.to_string()))?;
            rows.push(r.iter().map(str::to_string).collect());
        }
        Ok(Csv { header, rows })
    }

    /// A cell as a number: None if empty.
    fn cell(
        &self,
        entry: &str,
        name: &str,
        row: usize,
        column: &str,
        text: &str,
    ) -> Result<Option<f64>, CalError> {
        if text.is_empty() {
            return Ok(None);
        }
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(self.fail(
                entry,
                format!(
                    "`{name}` row {} column `{column}`: `{text}` is not a finite number",
                    row + 1
                ),
            )),
        }
    }

    fn positive_sd(&self, entry: &str, what: &str, v: f64) -> Result<f64, CalError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.fail(entry, format!("sd of `{what}` = {v} must be > 0")))
        }
    }

    fn data(
        &self,
        d: &DataSpec,
        factors: &[Factor],
        specs: &[FactorSpec],
    ) -> Result<(Vec<usize>, Vec<Test>), CalError> {
        let entry = "[data]";
        let csv = self.csv(entry, &d.file, &d.columns)?;
        let fail = |m: String| self.fail(entry, format!("`{}`: {m}", d.file));
        let names: Vec<String> = match &d.responses {
            Some(list) => list.clone(),
            None => csv
                .header
                .iter()
                .filter(|h| response_index(h).is_ok())
                .cloned()
                .collect(),
        };
        if names.is_empty() {
            return Err(fail(
                "no response columns (name them in `responses`, or rename with `columns`)".into(),
            ));
        }
        let mut responses = Vec::new();
        let mut columns = Vec::new();
        for n in &names {
            let i = response_index(n).map_err(|e| self.fail("[data] responses", e.to_string()))?;
            if responses.contains(&i) {
                return Err(self.fail("[data] responses", format!("`{n}` is listed twice")));
            }
            let c = csv
                .column(n)
                .ok_or_else(|| fail(format!("no column `{n}` (a listed response)")))?;
            responses.push(i);
            columns.push((c, csv.column(&format!("{n}.sd"))));
        }
        let mut sd_all = vec![None; names.len()];
        for (k, v) in &d.sd {
            let j = names
                .iter()
                .position(|n| n == k)
                .ok_or_else(|| self.fail("[data] sd", format!("`{k}` is not a fitted response")))?;
            sd_all[j] = Some(self.positive_sd("[data] sd", k, *v)?);
        }
        let factor_columns = factors
            .iter()
            .map(|f| {
                csv.column(&f.name)
                    .ok_or_else(|| fail(format!("no column `{}` (factor `{}`)", f.name, f.name)))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let run = csv.column("run");
        let mut tests = Vec::new();
        for (r, row) in csv.rows.iter().enumerate() {
            let cell = |c: usize| self.cell(entry, &d.file, r, &csv.header[c], &row[c]);
            let mut fx = Vec::new();
            for ((f, &c), s) in factors.iter().zip(&factor_columns).zip(specs) {
                let x = cell(c)?
                    .ok_or_else(|| fail(format!("row {}: factor `{}` is empty", r + 1, f.name)))?;
                if s.low.is_some_and(|lo| x < lo) || s.high.is_some_and(|hi| x > hi) {
                    return Err(fail(format!(
                        "row {}: factor `{}` = {x} lies outside its bounds",
                        r + 1,
                        f.name
                    )));
                }
                fx.push(x);
            }
            let mut measured = Vec::new();
            let mut sd = Vec::new();
            for (j, &(c, sdc)) in columns.iter().enumerate() {
                measured.push(cell(c)?);
                let given = match sdc {
                    Some(sc) => match cell(sc)? {
                        Some(v) => Some(self.positive_sd(entry, &csv.header[sc], v)?),
                        None => sd_all[j],
                    },
                    None => sd_all[j],
                };
                sd.push(given);
            }
            if measured.iter().all(Option::is_none) {
                continue;
            }
            let label = match run {
                Some(c) => row[c].clone(),
                None => r.to_string(),
            };
            tests.push(Test {
                label,
                factors: fx,
                measured,
                sd,
            });
        }
        if tests.is_empty() {
            return Err(fail("no row has a measured response".into()));
        }
        Ok((responses, tests))
    }

    fn trace(
        &self,
        index: usize,
        t: &TraceSpec,
        factors: &[Factor],
        base: &Params,
    ) -> Result<Trace, CalError> {
        let entry = format!("[[trace]] {}", index + 1);
        let csv = self.csv(&entry, &t.file, &BTreeMap::new())?;
        let fail = |m: String| self.fail(&entry, format!("`{}`: {m}", t.file));
        let tc = csv
            .column("t")
            .ok_or_else(|| fail("no column `t`".into()))?;
        let names: Vec<String> = match &t.signals {
            Some(list) => list.clone(),
            None => SIGNAL_NAMES
                .iter()
                .filter(|s| csv.column(s).is_some())
                .map(|s| s.to_string())
                .collect(),
        };
        if names.is_empty() {
            return Err(fail("no signal columns".into()));
        }
        let mut signals = Vec::new();
        let mut cols = Vec::new();
        for n in &names {
            let s = SIGNAL_NAMES.iter().position(|x| x == n).ok_or_else(|| {
                self.fail(
                    format!("{entry} signals"),
                    format!("`{n}` is not a signal (one of {})", SIGNAL_NAMES.join(", ")),
                )
            })?;
            cols.push(
                csv.column(n)
                    .ok_or_else(|| fail(format!("no column `{n}`")))?,
            );
            signals.push(s);
        }
        let mut sd = vec![None; names.len()];
        for (k, v) in &t.sd {
            let j = names.iter().position(|n| n == k).ok_or_else(|| {
                self.fail(
                    format!("{entry} sd"),
                    format!("`{k}` is not a fitted signal"),
                )
            })?;
            sd[j] = Some(self.positive_sd(&format!("{entry} sd"), k, *v)?);
        }
        let mut fx: Vec<f64> = factors
            .iter()
            .map(|f| base.get(&f.key).expect("a known key"))
            .collect();
        for (k, v) in &t.set {
            let j = factors.iter().position(|f| &f.name == k).ok_or_else(|| {
                self.fail(format!("{entry} set"), format!("`{k}` is not a [[factor]]"))
            })?;
            fx[j] = *v;
        }
        let mut times = Vec::new();
        let mut values = vec![Vec::new(); names.len()];
        for (r, row) in csv.rows.iter().enumerate() {
            let time = self
                .cell(&entry, &t.file, r, "t", &row[tc])?
                .ok_or_else(|| fail(format!("row {}: `t` is empty", r + 1)))?;
            if times.last().is_some_and(|&last| time <= last) {
                return Err(fail(format!("row {}: t = {time} does not increase", r + 1)));
            }
            if !(0.0..=base.t_end).contains(&time) {
                return Err(fail(format!(
                    "row {}: t = {time} lies outside the simulated [0, {}] s",
                    r + 1,
                    base.t_end
                )));
            }
            times.push(time);
            for (j, &c) in cols.iter().enumerate() {
                values[j].push(self.cell(&entry, &t.file, r, &csv.header[c], &row[c])?);
            }
        }
        if times.is_empty() {
            return Err(fail("no samples".into()));
        }
        Ok(Trace {
            file: t.file.clone(),
            factors: fx,
            signals,
            t: times,
            values,
            sd,
        })
    }
}
