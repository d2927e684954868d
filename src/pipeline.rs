//! The seed's workflow end to end, and past it: sweep → fit every response →
//! optimise every objective (on the surfaces, or on the simulator) → check
//! each optimum and the baseline by simulation → report. The `optimize` and
//! `run` commands are thin wrappers over this module.

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::backend::Backend;
use crate::integrate::{self, Method};
use crate::map::lattice::Lattice;
use crate::map::{self, MapError};
use crate::metrics::{Outcome, response_names};
use crate::model::Model;
use crate::optimize::objective::Objective;
use crate::optimize::pareto;
use crate::optimize::pattern::{self, Found};
use crate::optimize::simulator::{self, Simulator};
use crate::optimize::surrogate::{self, Fitted, Surfaces};
use crate::optimize::{Optimum, Solution};
use crate::report::figures::{self, Recording};
use crate::report::plot::PlotError;
use crate::report::{self, AtomicFile};
use crate::rsm::data::{Data, DataError, Table};
use crate::sweep::SweepPlan;
use crate::sweep::run::{self as sweep_run, RunError};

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
    /// Every surface's prediction at `x` (catalogue index, value).
    pub predicted: Vec<(usize, f64)>,
    /// The objective's value on the surfaces and in the simulation at `x`.
    pub predicted_value: Option<f64>,
    pub simulated: Option<Outcome>,
    pub simulated_value: Option<f64>,
    /// Whether the simulation meets the objective's response constraints.
    pub simulated_feasible: Option<bool>,
}

impl Strategy {
    /// `optimum`, `infeasible` or `baseline`.
    pub fn status(&self) -> &'static str {
        match self.search {
            Search::Baseline => "baseline",
            Search::Surface(_) | Search::Simulator(_) => "optimum",
            Search::Infeasible(_) => "infeasible",
        }
    }

    pub fn predicted(&self, response: usize) -> Option<f64> {
        self.predicted
            .iter()
            .find(|(r, _)| *r == response)
            .map(|(_, v)| *v)
    }

    pub fn simulated(&self, response: usize) -> Option<f64> {
        self.simulated.as_ref().and_then(|o| o.responses[response])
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

/// Fits every response the sweep records from its results CSV, with the
/// sweep's `[fit]` model.
pub fn fit_all(plan: &SweepPlan, data: &Path) -> Result<Vec<Fitted>, DataError> {
    let names = plan.factor_names();
    let all = response_names();
    plan.responses
        .iter()
        .map(|&r| {
            let d = Data::from_csv(data, &names, &all[r], false)?;
            Ok(Fitted::new(r, d, plan.fit.model, plan.fit.reduce))
        })
        .collect()
}

/// Fills in the predictions and the simulation of a point.
fn assess(
    name: &str,
    on: Option<On>,
    search: Search,
    x: Vec<f64>,
    objective: Option<&Objective>,
    surfaces: &Surfaces,
    outcome: Option<Outcome>,
) -> Strategy {
    let mut s = Strategy {
        name: name.to_string(),
        on,
        search,
        x: x.clone(),
        predicted: surfaces.predict_all(&x),
        predicted_value: None,
        simulated: outcome,
        simulated_value: None,
        simulated_feasible: None,
    };
    if let Some(o) = objective {
        (s.predicted_value, s.simulated_value) = s.values(o);
        s.simulated_feasible = s.feasible(o);
    }
    s
}
/// Why an objective could not be optimised.
#[derive(Debug, Error)]
#[error("objective `{objective}`: {message}")]
pub struct ObjectiveError {
    pub objective: String,
    pub message: String,
}

/// Optimises `objective` on the surfaces or on the simulator, then simulates
/// the optimum. On the simulator, the surfaces' optimum (when there are
/// surfaces) joins the coarse pass, so the result is never worse than it.
pub fn optimize(
    plan: &SweepPlan,
    objective: &Objective,
    surfaces: &Surfaces,
    sim: &Simulator,
    on: On,
    settings: pattern::Settings,
) -> Result<Strategy, ObjectiveError> {
    let bounds: Vec<(f64, f64)> = plan.factors.iter().map(|f| (f.low, f.high)).collect();
    let no_surface = |k: usize| ObjectiveError {
        objective: objective.name.clone(),
        message: format!(
            "`{}` has no response surface (its fit failed: see anova.md or `shiftsweep fit`)",
            response_names()[k]
        ),
    };
    let on_surfaces = || surrogate::optimize(objective, &bounds, surfaces).map_err(no_surface);
    let (search, x) = match on {
        On::Surrogate => match on_surfaces()? {
            Solution::Optimum(o) => (Search::Surface(o.clone()), o.x),
            Solution::Infeasible { violation, x } => (Search::Infeasible(Some(violation)), x),
        },
        On::Simulator => {
            let mut starts = Vec::new();
            if let Ok(Solution::Optimum(o)) = on_surfaces() {
                starts.push(o.x);
            }
            starts.extend(plan.baseline.clone());
            match sim.optimize(objective, &starts, settings) {
                Some(f) => (Search::Simulator(f.clone()), f.x),
                None => (
                    Search::Infeasible(None),
                    bounds.iter().map(|(l, h)| 0.5 * (l + h)).collect(),
                ),
            }
        }
    };
    let outcome = sim.outcomes(std::slice::from_ref(&x)).pop().flatten();
    Ok(assess(
        &objective.name,
        Some(on),
        search,
        x,
        Some(objective),
        surfaces,
        outcome,
    ))
}

/// The `[baseline]` strategy, predicted and simulated.
pub fn baseline(plan: &SweepPlan, surfaces: &Surfaces, sim: &Simulator) -> Option<Strategy> {
    let x = plan.baseline.clone()?;
    let outcome = sim.outcomes(std::slice::from_ref(&x)).pop().flatten();
    Some(assess(
        "baseline",
        None,
        Search::Baseline,
        x,
        None,
        surfaces,
        outcome,
    ))
}

/// The ε-constraint front of two responses on the surfaces (with the
/// objective's constraints, if any), every point simulated in one batch.
pub fn pareto(
    plan: &SweepPlan,
    r: [usize; 2],
    constraints: &[crate::optimize::expr::Inequality],
    surfaces: &Surfaces,
    sim: &Simulator,
    points: usize,
) -> Result<Vec<(pareto::Point, Option<Strategy>)>, ObjectiveError> {
    let bounds: Vec<(f64, f64)> = plan.factors.iter().map(|f| (f.low, f.high)).collect();
    let front =
        pareto::front(r, constraints, &bounds, surfaces, points).map_err(|k| ObjectiveError {
            objective: "pareto".into(),
            message: format!("`{}` has no response surface", response_names()[k]),
        })?;
    let xs: Vec<Vec<f64>> = front
        .iter()
        .filter_map(|p| match &p.solution {
            Solution::Optimum(o) => Some(o.x.clone()),
            Solution::Infeasible { .. } => None,
        })
        .collect();
    let mut outcomes = sim.outcomes(&xs).into_iter();
    Ok(front
        .into_iter()
        .map(|p| {
            let s = match &p.solution {
                Solution::Optimum(o) => Some(assess(
                    "pareto",
                    Some(On::Surrogate),
                    Search::Surface(o.clone()),
                    o.x.clone(),
                    None,
                    surfaces,
                    outcomes.next().flatten(),
                )),
                Solution::Infeasible { .. } => None,
            };
            (p, s)
        })
        .collect())
}

#[derive(Debug, Error)]
pub enum PipelineError {
    #[error(transparent)]
    Sweep(#[from] RunError),
    #[error(transparent)]
    Data(#[from] DataError),
    #[error(transparent)]
    Objective(#[from] ObjectiveError),
    #[error(transparent)]
    Map(#[from] MapError),
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// The results do not lie on the sweep's grid.
    #[error("{path}: {message}")]
    Grid { path: PathBuf, message: String },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// What `run` wrote.
#[derive(Debug)]
pub struct Written {
    pub files: Vec<PathBuf>,
    pub sweep: sweep_run::Summary,
    pub strategies: Vec<Strategy>,
}

/// The error of an I/O step on `path`.
fn io(path: &Path) -> impl FnOnce(std::io::Error) -> PipelineError {
    let path = path.to_path_buf();
    move |source| PipelineError::Io { path, source }
}

/// The pictures of `run`: DIR/maps (the grid's maps for a grid sweep, else
/// the surfaces', with the optima marked) and DIR/plots/<strategy>.png (each
/// strategy over time). Returns (maps and slice CSVs, strategy pictures).
fn pictures(
    plan: &SweepPlan,
    backend: &dyn Backend,
    surfaces: &Surfaces,
    strategies: &[Strategy],
    results: &Path,
    dir: &Path,
) -> Result<(Vec<PathBuf>, Vec<PathBuf>), PipelineError> {
    let maps_dir = dir.join("maps");
    let plots_dir = dir.join("plots");
    for d in [&maps_dir, &plots_dir] {
        std::fs::create_dir_all(d).map_err(io(d))?;
    }
    let maps = match Lattice::of(plan) {
        Ok(lattice) => {
            let table = Table::read(results, &plan.factor_names(), &plan.response_names())?;
            let (fields, _) = lattice
                .fields(&table)
                .map_err(|message| PipelineError::Grid {
                    path: results.to_path_buf(),
                    message,
                })?;
            let fixed = map::mid_levels(plan, &lattice);
            map::grid_maps(plan, &lattice, &fields, &fixed, &maps_dir)?
        }
        Err(_) => {
            let optima: Vec<map::Optimum> = strategies
                .iter()
                .filter(|s| s.status() == "optimum")
                .map(|s| map::Optimum {
                    name: s.name.clone(),
                    x: s.x.clone(),
                })
                .collect();
            let at = optima.first().map(|o| o.x.clone()).unwrap_or_else(|| {
                plan.factors
                    .iter()
                    .map(|f| 0.5 * (f.low + f.high))
                    .collect()
            });
            let mut files = Vec::new();
            for axes in map::pairs(plan.factors.len()) {
                let s = map::surface_slice(plan, surfaces, axes, &at);
                files.extend(map::write_slice(
                    plan,
                    &s,
                    &optima,
                    "fitted surface",
                    &maps_dir,
                )?);
            }
            files
        }
    };
    let mut traces = Vec::new();
    for s in strategies {
        let Some(model) = plan.params_at(&s.x).ok().and_then(|p| Model::new(p).ok()) else {
            continue;
        };
        let mut rec = Recording::new(&model.params);
        let outcome = integrate::simulate(&model, Method::Rk4(backend.precision()), &mut |k, y| {
            rec.sample(k, y)
        });
        let x: Vec<String> = plan
            .factors
            .iter()
            .zip(&s.x)
            .map(|(f, v)| format!("{} = {}", f.name, report::short(*v)))
            .collect();
        let path = plots_dir.join(format!("{}.png", s.name));
        figures::run_picture(
            &path,
            &format!("{} {} ({})", plan.name, s.name, x.join(", ")),
            &model.params,
            &rec,
            &outcome,
        )?;
        traces.push(path);
    }
    Ok((maps, traces))
}

/// The main job: the sweep into DIR/results.csv (and its meta), every
/// response fitted (fits.json, anova.md), every objective optimised on the
/// surfaces and simulated with the baseline (optimum.csv), the pictures
/// (maps/, plots/) and report.md embedding them. Each file appears whole or
/// not at all.
pub fn run(
    plan: &SweepPlan,
    backend: &dyn Backend,
    opts: &sweep_run::Options,
    dir: &Path,
) -> Result<Written, PipelineError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let results = dir.join("results.csv");
    let sweep = sweep_run::run(plan, backend, opts, &results)?;
    let fits = fit_all(plan, &results)?;
    let mut files = vec![results.clone(), sweep_run::sidecar(&results, ".meta.json")];
    let mut write = |name: &str, text: String| -> Result<(), PipelineError> {
        let path = dir.join(name);
        AtomicFile::write(&path, text.as_bytes()).map_err(io(&path))?;
        files.push(path);
        Ok(())
    };
    // The fits first: an objective that cannot be optimised (a failed fit)
    // stops the job with the analysis that explains it already on disk.
    write("fits.json", report::optimum::fits_json(plan, &fits))?;
    write("anova.md", report::optimum::anova_md(plan, &fits))?;
    let surfaces = Surfaces::of(&fits);
    let sim = Simulator { plan, backend };
    let mut strategies: Vec<Strategy> = baseline(plan, &surfaces, &sim).into_iter().collect();
    for o in &plan.objectives {
        strategies.push(optimize(
            plan,
            o,
            &surfaces,
            &sim,
            On::Surrogate,
            pattern::Settings::default(),
        )?);
    }
    write("optimum.csv", report::optimum::csv(plan, &strategies))?;
    let (maps, traces) = pictures(plan, backend, &surfaces, &strategies, &results, dir)?;
    let relative =
        |p: &PathBuf| -> String { p.strip_prefix(dir).unwrap_or(p).display().to_string() };
    let png = |p: &&PathBuf| p.extension().is_some_and(|e| e == "png");
    let caption = |p: &PathBuf| {
        p.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let mut md = report::optimum::markdown(plan, &fits, &strategies, &sweep);
    md.push_str(&figures::markdown_section(
        "Strategies over time",
        "Each strategy simulated (f64 RK4): the main signals, the response windows shaded, the clutch events marked.",
        &traces.iter().map(|p| (caption(p), relative(p))).collect::<Vec<_>>(),
    ));
    md.push_str(&figures::markdown_section(
        "Response maps",
        if plan.design.kind() == "grid" {
            "The simulated grid over every pair of factors, the others at the level nearest mid-range; each objective's best grid point marked. The slices' data and gradients are in maps/slice-*.csv."
        } else {
            "The fitted surfaces over every pair of factors, the others at the first objective's optimum (mid-range without one); each optimum marked. The slices' data are in maps/slice-*.csv."
        },
        &maps.iter().filter(png).map(|p| (caption(p), relative(p))).collect::<Vec<_>>(),
    ));
    files.extend(traces);
    files.extend(maps);
    let path = dir.join("report.md");
    AtomicFile::write(&path, md.as_bytes()).map_err(io(&path))?;
    files.push(path);
    Ok(Written {
        files,
        sweep,
        strategies,
    })
}
