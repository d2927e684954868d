//! `run` on a robust sweep, past what every sweep gets: each objective's
//! nominal optimum against its robust one.
//! - Nominal: the sweep's design on the nominal model (every uncertain key at
//!   its median, no jitter), its responses fitted and the objective's nominal
//!   form ([`Objective::nominal`]) optimised on those surfaces.
//! - Robust: the objective itself, on the surfaces of the per-point
//!   statistics (the strategy `run` already found).
//! - Both re-simulated under fresh draws: FRESH·M of them from another seed,
//!   so that the robust optimum is not judged on the draws it was chosen on.
//!   The same fresh draws for both (common random numbers), so their
//!   difference is paired.
//! - Standard errors by the bootstrap over the fresh draws (RESAMPLES
//!   resamples of the draws, the same resample for both strategies, so the
//!   difference's error is the paired one). The bootstrap treats the draws as
//!   independent; for a scrambled Sobol' sample that overstates the error.

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};

use super::{PipelineError, fit_all, io};
use crate::backend::Backend;
use crate::metrics::{Outcome, Status};
use crate::optimize::simulator::{self, Simulator};
use crate::optimize::strategy::{On, Strategy};
use crate::optimize::{pattern, surrogate::Surfaces};
use crate::report::plot;
use crate::robust::column::{self, Column};
use crate::robust::compare::{BOOTSTRAP_SEED, Checked, Comparison, FRESH, RESAMPLES, Study};
use crate::robust::draws::Robust;
use crate::robust::{stats, summary};
use crate::sweep::SweepPlan;
use crate::sweep::objective::Objective;
use crate::sweep::run::{self as sweep_run};

/// The nominal model's sweep: the design without draws, every uncertain key
/// at its median, the objectives in their nominal form.
pub fn nominal_plan(plan: &SweepPlan, robust: &Robust) -> SweepPlan {
    let mut n = plan.clone();
    n.robust = None;
    robust
        .set(&robust.nominal(), &mut n.base)
        .expect("validated keys");
    n.objectives = plan
        .objectives
        .iter()
        .filter_map(Objective::nominal)
        .collect();
    n.hash = format!("{}-nominal", plan.hash);
    n.name = format!("{}-nominal", plan.name);
    n
}

/// sd of a bootstrap sample (None below two finite values).
fn spread(v: &[f64]) -> Option<f64> {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    stats::sd(&v)
}

/// The nominal and robust optimum of every objective that `run` found
/// (`strategies`), re-simulated under fresh draws, with the pictures in
/// `dir/plots`.
pub fn study(
    plan: &SweepPlan,
    backend: &dyn Backend,
    opts: &sweep_run::Options,
    strategies: &[Strategy],
    dir: &Path,
) -> Result<Study, PipelineError> {
    let robust = plan.robust.as_ref().expect("a robust sweep");
    let nominal = nominal_plan(plan, robust);
    let nominal_dir = dir.join("nominal");
    std::fs::create_dir_all(&nominal_dir).map_err(io(&nominal_dir))?;
    let results = nominal_dir.join("results.csv");
    sweep_run::run(&nominal, backend, opts, &results)?;
    let fits = fit_all(&nominal, &results)?;
    let surfaces = Surfaces::of(&fits);
    let nominal_sim = Simulator::new(&nominal, backend);
    let mut files = vec![
        results.clone(),
        crate::results::sidecar(&results, ".meta.json"),
    ];

    let seed = robust.seed.wrapping_add(1);
    let fresh = robust
        .redrawn(FRESH * robust.samples, seed, &plan.base)
        .map_err(|e| PipelineError::Fresh(e.to_string()))?;
    // Each objective's pair of points, simulated in one batch.
    let mut pairs: Vec<(&Objective, Vec<f64>, Vec<f64>)> = Vec::new();
    for o in &plan.objectives {
        let (Some(n), Some(r)) = (
            nominal.objectives.iter().find(|n| n.name == o.name),
            strategies.iter().find(|s| s.name == o.name),
        ) else {
            continue;
        };
        let n = super::optimize(
            &nominal,
            n,
            &surfaces,
            &nominal_sim,
            On::Surrogate,
            pattern::Settings::default(),
        )?;
        pairs.push((o, n.x, r.x.clone()));
    }
    let sim = Simulator {
        plan,
        backend,
        draws: Some(&fresh),
    };
    let xs: Vec<Vec<f64>> = pairs
        .iter()
        .flat_map(|(_, n, r)| [n.clone(), r.clone()])
        .collect();
    let mut samples = sim.samples(&xs)?.into_iter();
    let m = fresh.samples;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
    let resamples: Vec<Vec<usize>> = (0..RESAMPLES)
        .map(|_| (0..m).map(|_| rng.random_range(0..m)).collect())
        .collect();
    let all: Vec<usize> = (0..m).collect();
    let mut comparisons = Vec::new();
    for (o, xn, xr) in pairs {
        // ok_fraction first (whether or not the objective names it), then
        // every other column the objective uses.
        let mut used = vec![column::ok_fraction()];
        used.extend(
            o.responses()
                .into_iter()
                .filter(|&k| k != column::ok_fraction()),
        );
        let value = |p: &Outcome| simulator::unconstrained_cost(o, p).map(|c| o.value(c));
        let check = |kind, x: Vec<f64>, draws: Option<Vec<Outcome>>| {
            let draws = draws.unwrap_or_default();
            let point = (!draws.is_empty())
                .then(|| summary::of_draws(&draws, &all, &plan.responses, &fresh));
            let boot: Vec<Outcome> = if draws.is_empty() {
                Vec::new()
            } else {
                resamples
                    .iter()
                    .map(|idx| summary::of_draws(&draws, idx, &plan.responses, &fresh))
                    .collect()
            };
            let se = |f: &dyn Fn(&Outcome) -> Option<f64>| {
                spread(
                    &boot
                        .iter()
                        .map(|b| f(b).unwrap_or(f64::NAN))
                        .collect::<Vec<_>>(),
                )
            };
            let columns = used
                .iter()
                .map(|&k| {
                    let v = point.as_ref().and_then(|p| p.value(k));
                    (k, v, se(&|b| b.value(k)))
                })
                .collect();
            let v = point.as_ref().and_then(&value);
            let feasible = point.as_ref().map(|p| simulator::feasible(o, &x, p));
            (
                Checked {
                    kind,
                    x,
                    value: v.zip(se(&value)),
                    columns,
                    feasible,
                    point,
                    draws,
                },
                boot,
            )
        };
        let (nominal, nb) = check("nominal", xn, samples.next().flatten());
        let (robust, rb) = check("robust", xr, samples.next().flatten());
        let paired = |f: &dyn Fn(&Outcome) -> Option<f64>| -> Option<(f64, f64)> {
            let d = f(nominal.point.as_ref()?)? - f(robust.point.as_ref()?)?;
            let diffs: Vec<f64> = nb
                .iter()
                .zip(&rb)
                .map(|(a, b)| match (f(a), f(b)) {
                    (Some(a), Some(b)) => a - b,
                    _ => f64::NAN,
                })
                .collect();
            Some((d, spread(&diffs)?))
        };
        let savings = used.iter().map(|&k| (k, paired(&|p| p.value(k)))).collect();
        comparisons.push(Comparison {
            objective: o.name.clone(),
            saving: paired(&value),
            savings,
            nominal,
            robust,
        });
    }
    files.extend(pictures(plan, &comparisons, &dir.join("plots"))?);
    Ok(Study {
        fresh: m,
        seed,
        comparisons,
        files,
    })
}

/// Per objective and response it uses, the ECDF of that response over the
/// fresh draws (ok draws) at the nominal and the robust optimum:
/// `plots/ecdf-<objective>-<response>.png`.
fn pictures(
    plan: &SweepPlan,
    comparisons: &[Comparison],
    dir: &Path,
) -> Result<Vec<PathBuf>, PipelineError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let mut files = Vec::new();
    for c in comparisons {
        let mut responses: Vec<usize> = Vec::new();
        for (k, ..) in &c.robust.columns {
            if let Some(r) = Column::of(*k).response()
                && !responses.contains(&r)
            {
                responses.push(r);
            }
        }
        for r in responses {
            let of = |s: &Checked| -> Vec<f64> {
                s.draws
                    .iter()
                    .filter(|o| o.status == Status::Ok)
                    .filter_map(|o| o.value(r))
                    .collect()
            };
            let path = dir.join(format!("ecdf-{}-{}.png", c.objective, column::name(r)));
            plot::ecdf(
                &path,
                &format!(
                    "{} {}: {} under {} fresh draws",
                    plan.name,
                    c.objective,
                    column::name(r),
                    c.robust.draws.len()
                ),
                &format!("{} ({})", column::name(r), column::unit(r)),
                &[
                    ("nominal optimum".to_string(), of(&c.nominal)),
                    ("robust optimum".to_string(), of(&c.robust)),
                ],
            )?;
            files.push(path);
        }
    }
    Ok(files)
}
