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
use crate::robust::column::{Column, Values};
use crate::robust::compare::{
    BOOTSTRAP_SEED, Checked, Comparison, FRESH, OptimumKind, RESAMPLES, Study,
};
use crate::robust::draws::Robust;
use crate::robust::stats;
use crate::robust::summary::{self, PointSummary};
use crate::sweep::SweepPlan;
use crate::sweep::objective::Objective;
use crate::sweep::run::{self as sweep_run};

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
    let (pairs, mut files) = nominal_optima(plan, backend, opts, strategies, dir)?;
    let seed = robust.seed.wrapping_add(1);
    let fresh = robust
        .redrawn(FRESH * robust.samples, seed, &plan.base)
        .map_err(PipelineError::Fresh)?;
    // Every objective's pair of points, simulated in one batch.
    let sim = Simulator {
        plan,
        backend,
        draws: Some(&fresh),
    };
    let xs: Vec<Vec<f64>> = pairs
        .iter()
        .flat_map(|p| [p.nominal.clone(), p.robust.clone()])
        .collect();
    let mut samples = sim.samples(&xs)?.into_iter();
    let bootstrap = Bootstrap::new(fresh.samples);
    let mut comparisons = Vec::new();
    for pair in pairs {
        let judge = Judge {
            plan,
            fresh: &fresh,
            objective: pair.objective,
            used: used_columns(pair.objective),
            bootstrap: &bootstrap,
        };
        let nominal = judge.check(OptimumKind::Nominal, pair.nominal, samples.next().flatten());
        let robust = judge.check(OptimumKind::Robust, pair.robust, samples.next().flatten());
        comparisons.push(judge.compare(nominal, robust));
    }
    files.extend(pictures(plan, &comparisons, &dir.join("plots"))?);
    Ok(Study {
        fresh: fresh.samples,
        seed,
        comparisons,
        files,
    })
}

/// One objective's two optima, in actual units.
struct Pair<'a> {
    objective: &'a Objective,
    nominal: Vec<f64>,
    robust: Vec<f64>,
}

/// The nominal optimum of every objective `run` found a robust one for: the
/// nominal model's sweep (`SweepPlan::nominal`) into `dir/nominal/`, fitted,
/// and each objective's nominal form optimised on its surfaces. Returns the
/// pairs and the files written.
fn nominal_optima<'a>(
    plan: &'a SweepPlan,
    backend: &dyn Backend,
    opts: &sweep_run::Options,
    strategies: &[Strategy],
    dir: &Path,
) -> Result<(Vec<Pair<'a>>, Vec<PathBuf>), PipelineError> {
    let nominal = plan
        .nominal()
        .expect("a robust sweep")
        .map_err(PipelineError::Nominal)?;
    let nominal_dir = dir.join("nominal");
    std::fs::create_dir_all(&nominal_dir).map_err(io(&nominal_dir))?;
    let results = nominal_dir.join("results.csv");
    sweep_run::run(&nominal, backend, opts, &results)?;
    let fits = fit_all(&nominal, &results)?;
    let surfaces = Surfaces::of(&fits);
    let simulator = Simulator::new(&nominal, backend);
    let mut pairs = Vec::new();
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
            &simulator,
            On::Surrogate,
            pattern::Settings::default(),
        )?;
        pairs.push(Pair {
            objective: o,
            nominal: n.x,
            robust: r.x.clone(),
        });
    }
    let files = vec![
        results.clone(),
        crate::results::sidecar(&results, ".meta.json"),
    ];
    Ok((pairs, files))
}

/// The columns an objective's comparison shows: `ok_fraction` first
/// (whether or not the objective names it), then every other one it uses.
fn used_columns(o: &Objective) -> Vec<Column> {
    let mut used = vec![Column::OkFraction];
    used.extend(
        o.responses()
            .into_iter()
            .filter(|&k| k != Column::OkFraction),
    );
    used
}

/// The bootstrap over m fresh draws: every draw once, and RESAMPLES
/// resamples with replacement from BOOTSTRAP_SEED, the same for every
/// strategy (so differences are paired).
struct Bootstrap {
    all: Vec<usize>,
    resamples: Vec<Vec<usize>>,
}

impl Bootstrap {
    fn new(m: usize) -> Bootstrap {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
        Bootstrap {
            all: (0..m).collect(),
            resamples: (0..RESAMPLES)
                .map(|_| (0..m).map(|_| rng.random_range(0..m)).collect())
                .collect(),
        }
    }
}

/// One objective judged under the fresh draws.
struct Judge<'a> {
    plan: &'a SweepPlan,
    fresh: &'a Robust,
    objective: &'a Objective,
    used: Vec<Column>,
    bootstrap: &'a Bootstrap,
}

/// A strategy judged, with its statistics over every bootstrap resample.
struct Judged {
    checked: Checked,
    resampled: Vec<PointSummary>,
}

impl Judge<'_> {
    /// The objective's value without its constraints' penalties.
    fn value(&self, p: &PointSummary) -> Option<f64> {
        simulator::unconstrained_cost(self.objective, p).map(|c| self.objective.value(c))
    }

    /// Strategy `x` (the `kind` optimum) under its fresh `draws` (None where a
    /// draw's parameter set is invalid there): its statistics, their
    /// bootstrap SEs, the objective's value and feasibility.
    fn check(&self, kind: OptimumKind, x: Vec<f64>, draws: Option<Vec<Outcome>>) -> Judged {
        let draws = draws.unwrap_or_default();
        let of = |idx: &[usize]| summary::of_draws(&draws, idx, &self.plan.responses, self.fresh);
        let point = (!draws.is_empty()).then(|| of(&self.bootstrap.all));
        let resampled: Vec<PointSummary> = if draws.is_empty() {
            Vec::new()
        } else {
            self.bootstrap.resamples.iter().map(|idx| of(idx)).collect()
        };
        let se = |f: &dyn Fn(&PointSummary) -> Option<f64>| {
            let v: Vec<f64> = resampled.iter().map(|b| f(b).unwrap_or(f64::NAN)).collect();
            spread(&v)
        };
        let columns = self
            .used
            .iter()
            .map(|&k| {
                let v = point.as_ref().and_then(|p| p.value(k));
                (k, v, se(&|b| b.value(k)))
            })
            .collect();
        let v = point.as_ref().and_then(|p| self.value(p));
        let feasible = point
            .as_ref()
            .map(|p| simulator::feasible(self.objective, &x, p));
        Judged {
            checked: Checked {
                kind,
                x,
                value: v.zip(se(&|p| self.value(p))),
                columns,
                feasible,
                point,
                draws,
            },
            resampled,
        }
    }

    /// Nominal minus robust, with the paired bootstrap SE: the objective's
    /// value and every used column.
    fn compare(&self, nominal: Judged, robust: Judged) -> Comparison {
        let paired = |f: &dyn Fn(&PointSummary) -> Option<f64>| -> Option<(f64, f64)> {
            let d = f(nominal.checked.point.as_ref()?)? - f(robust.checked.point.as_ref()?)?;
            let diffs: Vec<f64> = nominal
                .resampled
                .iter()
                .zip(&robust.resampled)
                .map(|(a, b)| match (f(a), f(b)) {
                    (Some(a), Some(b)) => a - b,
                    _ => f64::NAN,
                })
                .collect();
            Some((d, spread(&diffs)?))
        };
        Comparison {
            objective: self.objective.name.clone(),
            saving: paired(&|p| self.value(p)),
            savings: self
                .used
                .iter()
                .map(|&k| (k, paired(&|p| p.value(k))))
                .collect(),
            nominal: nominal.checked,
            robust: robust.checked,
        }
    }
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
        let mut responses: Vec<Column> = Vec::new();
        for (k, ..) in &c.robust.columns {
            if let Some(r) = k.response().map(Column::Response)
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
            let path = dir.join(format!("ecdf-{}-{}.png", c.objective, r.name()));
            plot::ecdf(
                &path,
                &format!(
                    "{} {}: {} under {} fresh draws",
                    plan.name,
                    c.objective,
                    r.name(),
                    c.robust.draws.len()
                ),
                &format!("{} ({})", r.name(), r.unit()),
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
