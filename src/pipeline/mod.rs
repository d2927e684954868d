//! The seed's workflow end to end, and past it: sweep → fit every response →
//! optimise every objective (on the surfaces, or on the simulator) → check
//! each optimum and the baseline by simulation → report. The `optimize` and
//! `run` commands are thin wrappers over this module. On a robust sweep,
//! `run` adds the nominal optimum against the robust one ([`robust`]).

pub mod robust;

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::backend::{Backend, DeviceError};
use crate::integrate::{self, Method};
use crate::map::lattice::{Lattice, LatticeError};
use crate::map::{self, MapError};
use crate::model::Model;
use crate::optimize::Solution;
use crate::optimize::pareto;
use crate::optimize::pattern;
use crate::optimize::simulator::Simulator;
use crate::optimize::strategy::{On, Search, Strategy, StrategyKind};
use crate::optimize::surrogate::{self, Fitted, NoSurface, Surfaces};
use crate::report;
use crate::report::figures::{self, Recording};
use crate::report::plot::PlotError;
use crate::results::{self, AtomicFile, Table, TableError};
use crate::robust::column::Column;
use crate::robust::draws::RobustError;
use crate::robust::summary::Simulated;
use crate::rsm::data::{Data, DataError};
use crate::sweep::error::RunError;
use crate::sweep::objective::Objective;
use crate::sweep::plan::PlanError;
use crate::sweep::run as sweep_run;
use crate::sweep::spec::DesignKind;
use crate::sweep::{Coding, SweepPlan};

/// Fits every output of the sweep ([`SweepPlan::outputs`]) from its results
/// CSV, with the sweep's `[fit]` model. A robust sweep's per-point
/// statistics are over the ok draws, so its points are fitted whatever
/// their status (a point with no ok draw has empty cells, left out).
pub fn fit_all(plan: &SweepPlan, data: &Path) -> Result<Vec<Fitted>, DataError> {
    let names = plan.factor_names();
    let every_point = plan.robust.is_some();
    plan.outputs()
        .into_iter()
        .map(|r| {
            let d = Data::from_csv(data, &names, &r.name(), every_point)?;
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
    outcome: Option<Simulated>,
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
/// Why an objective (or the Pareto front) could not be optimised: a response
/// it needs has no surface.
#[derive(Debug, Error)]
#[error("objective `{objective}`: {missing}")]
pub struct ObjectiveError {
    pub objective: String,
    pub missing: NoSurface,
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
) -> Result<Strategy, PipelineError> {
    let bounds = plan.bounds();
    let no_surface = |missing| ObjectiveError {
        objective: objective.name.clone(),
        missing,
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
            match sim.optimize(objective, &starts, settings)? {
                Some(f) => (Search::Simulator(f.clone()), f.x),
                None => (
                    Search::Infeasible(None),
                    bounds.iter().map(Coding::mid).collect(),
                ),
            }
        }
    };
    let outcome = sim.outcomes(std::slice::from_ref(&x))?.pop().flatten();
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
pub fn baseline(
    plan: &SweepPlan,
    surfaces: &Surfaces,
    sim: &Simulator,
) -> Result<Option<Strategy>, DeviceError> {
    let Some(x) = plan.baseline.clone() else {
        return Ok(None);
    };
    let outcome = sim.outcomes(std::slice::from_ref(&x))?.pop().flatten();
    Ok(Some(assess(
        "baseline",
        None,
        Search::Baseline,
        x,
        None,
        surfaces,
        outcome,
    )))
}

/// The ε-constraint front of two responses on the surfaces (with the
/// objective's constraints, if any), every point simulated in one batch.
pub fn pareto(
    plan: &SweepPlan,
    r: [Column; 2],
    constraints: &[crate::sweep::expr::Inequality],
    surfaces: &Surfaces,
    sim: &Simulator,
    points: usize,
) -> Result<Vec<(pareto::Point, Option<Strategy>)>, PipelineError> {
    let front =
        pareto::front(r, constraints, &plan.bounds(), surfaces, points).map_err(|missing| {
            ObjectiveError {
                objective: "pareto".into(),
                missing,
            }
        })?;
    let xs: Vec<Vec<f64>> = front
        .iter()
        .filter_map(|p| match &p.solution {
            Solution::Optimum(o) => Some(o.x.clone()),
            Solution::Infeasible { .. } => None,
        })
        .collect();
    let mut outcomes = sim.outcomes(&xs)?.into_iter();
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
    #[error("{path}: {error}")]
    Grid { path: PathBuf, error: LatticeError },
    #[error(transparent)]
    Table(#[from] TableError),
    /// The fresh draws of a robust study break the model (MODEL.md §1).
    #[error("the robust study's fresh draws: {0}")]
    Fresh(#[source] RobustError),
    /// The nominal model of a robust sweep (its uncertain keys at their
    /// medians) breaks the model's rules.
    #[error("the robust sweep's nominal model: {0}")]
    Nominal(#[source] PlanError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Device(#[from] DeviceError),
}

/// What `run` wrote.
#[derive(Debug)]
pub struct Written {
    pub files: Vec<PathBuf>,
    pub sweep: sweep_run::Summary,
    pub strategies: Vec<Strategy>,
    /// Each objective's optimum refined on the simulator (empty with
    /// `[optimize] refine = false`).
    pub refined: Vec<Strategy>,
}

/// The error of an I/O step on `path`.
pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> PipelineError {
    let path = path.to_path_buf();
    move |source| PipelineError::Io { path, source }
}

/// The pictures of `run`: DIR/maps (the grid's maps for a grid sweep, else
/// the surfaces', with the optima marked) and DIR/plots/<strategy>.png (each
/// strategy over time; a refined optimum's `<objective>-refined.png`).
/// Returns (maps and slice CSVs, strategy pictures).
fn pictures(
    plan: &SweepPlan,
    backend: &dyn Backend,
    surfaces: &Surfaces,
    strategies: &[Strategy],
    refined: &[Strategy],
    results: &Path,
    dir: &Path,
) -> Result<(Vec<PathBuf>, Vec<PathBuf>), PipelineError> {
    let maps_dir = dir.join("maps");
    let plots_dir = dir.join("plots");
    for d in [&maps_dir, &plots_dir] {
        std::fs::create_dir_all(d).map_err(io(d))?;
    }
    let maps = if plan.design.kind() == DesignKind::Grid {
        let grid = |error| PipelineError::Grid {
            path: results.to_path_buf(),
            error,
        };
        let lattice = Lattice::of(plan).map_err(grid)?;
        let table = Table::read(results, &plan.factor_names(), &plan.output_names())?;
        let (fields, _) = lattice.fields(&table).map_err(grid)?;
        let fixed = map::mid_levels(plan, &lattice);
        map::grid_maps(plan, &lattice, &fields, &fixed, &maps_dir)?
    } else {
        let optima: Vec<map::Marker> = strategies
            .iter()
            .filter(|s| s.status() == StrategyKind::Optimum)
            .map(|s| map::Marker {
                name: s.name.clone(),
                x: s.x.clone(),
            })
            .chain(refined.iter().map(|s| map::Marker {
                name: format!("{} refined", s.name),
                x: s.x.clone(),
            }))
            .collect();
        let at = optima
            .first()
            .map(|o| o.x.clone())
            .unwrap_or_else(|| plan.bounds().iter().map(Coding::mid).collect());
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
    };
    let mut traces = Vec::new();
    let named = strategies
        .iter()
        .map(|s| (s.name.clone(), s))
        .chain(refined.iter().map(|s| (format!("{}-refined", s.name), s)));
    for (name, s) in named {
        let Some(model) = plan.params_at(&s.x).ok().and_then(|p| Model::new(p).ok()) else {
            continue;
        };
        let mut rec = Recording::new(&model.params);
        let outcome = integrate::simulate(&model, Method::Rk4(backend.precision()), &mut |k, y| {
            rec.sample(k, y)
        });
        let x = plan.assignments(&s.x, |_| true, report::short);
        let path = plots_dir.join(format!("{name}.png"));
        figures::run_picture(
            &path,
            &format!("{} {name} ({})", plan.name, x.join(", ")),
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
/// (maps/, plots/), report.md embedding them and report.html (the same
/// with the interactive profiler and explorer). Each file appears whole or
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
    let mut files = vec![results.clone(), results::sidecar(&results, ".meta.json")];
    let mut write = |name: &str, text: String| -> Result<(), PipelineError> {
        let path = dir.join(name);
        AtomicFile::write(&path, text.as_bytes()).map_err(io(&path))?;
        files.push(path);
        Ok(())
    };
    // The fits first: an objective that cannot be optimised (a failed fit)
    // stops the job with the analysis that explains it already on disk.
    write("fits.json", report::fit::fits_json(plan, &fits))?;
    write("anova.md", report::fit::anova_md(plan, &fits))?;
    let surfaces = Surfaces::of(&fits);
    let sim = Simulator::new(plan, backend);
    let mut strategies: Vec<Strategy> = baseline(plan, &surfaces, &sim)?.into_iter().collect();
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
    // Each surface optimum refined on the simulator: the search `optimize
    // --on simulator` runs, the surface optimum among its starts.
    let refined: Vec<Strategy> = if plan.refine {
        plan.objectives
            .iter()
            .map(|o| {
                optimize(
                    plan,
                    o,
                    &surfaces,
                    &sim,
                    On::Simulator,
                    pattern::Settings::default(),
                )
            })
            .collect::<Result<_, _>>()?
    } else {
        Vec::new()
    };
    write(
        "optimum.csv",
        report::optimum::csv(plan, &strategies, &refined),
    )?;
    let (maps, traces) = pictures(
        plan,
        backend,
        &surfaces,
        &strategies,
        &refined,
        &results,
        dir,
    )?;
    let relative =
        |p: &PathBuf| -> String { p.strip_prefix(dir).unwrap_or(p).display().to_string() };
    let png = |p: &&PathBuf| p.extension().is_some_and(|e| e == "png");
    let caption = |p: &PathBuf| {
        p.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let mut md = report::optimum::markdown(plan, &fits, &strategies, &refined, &sweep);
    md.push_str(&figures::markdown_section(
        "Strategies over time",
        &format!(
            "Each strategy simulated (RK4, {}): the main signals, the response windows shaded, the clutch events marked.",
            backend.precision().name()
        ),
        &traces.iter().map(|p| (caption(p), relative(p))).collect::<Vec<_>>(),
    ));
    md.push_str(&figures::markdown_section(
        "Response maps",
        if plan.design.kind() == DesignKind::Grid {
            "The simulated grid over every pair of factors, the others at the level nearest mid-range; each objective's best grid point marked. The slices' data and gradients are in maps/slice-*.csv."
        } else {
            "The fitted surfaces over every pair of factors, the others at the first objective's optimum (mid-range without one); each optimum marked. The slices' data are in maps/slice-*.csv."
        },
        &maps.iter().filter(png).map(|p| (caption(p), relative(p))).collect::<Vec<_>>(),
    ));
    if plan.robust.is_some() {
        let study = robust::study(plan, backend, opts, &strategies, dir)?;
        md.push_str(&report::robust::markdown(plan, &study));
        md.push_str(&figures::markdown_section(
            "Distributions under the fresh draws",
            "Each objective's responses at its nominal and its robust optimum, over the fresh draws that ran ok.",
            &study.files.iter().filter(png).map(|p| (caption(p), relative(p))).collect::<Vec<_>>(),
        ));
        write("robust.csv", report::robust::csv(plan, &study))?;
        files.extend(study.files);
    }
    files.extend(traces);
    files.extend(maps);
    let path = dir.join("report.md");
    AtomicFile::write(&path, md.as_bytes()).map_err(io(&path))?;
    files.push(path);
    let path = dir.join("report.html");
    let page = report::html::page(plan, &fits, &strategies, &refined, &md);
    AtomicFile::write(&path, page.as_bytes()).map_err(io(&path))?;
    files.push(path);
    Ok(Written {
        files,
        sweep,
        strategies,
        refined,
    })
}
