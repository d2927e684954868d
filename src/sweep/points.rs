//! A robust sweep's two files: every run (point × draw) in
//! `FILE.samples.csv`, written and resumed like any results file, then
//! `FILE.csv` with one row per design point (`robust::summary`) and its meta
//! file: the samples' meta with the distributions, M, the seed and the draw
//! method.

use std::path::{Path, PathBuf};

use super::SweepPlan;
use super::error::{RunError, io};
use super::meta::{JitterMeta, Meta, PointsMeta, UncertainMeta};
use crate::results::{AtomicFile, Table, sidecar};
use crate::robust::summary;

/// `FILE.samples.csv` beside the per-point `FILE.csv`.
pub fn samples_path(out: &Path) -> PathBuf {
    out.with_extension("samples.csv")
}

/// Writes the per-point file `out` and its meta from the finished samples
/// file `samples` (whose meta is `samples_meta`).
pub fn write(
    plan: &SweepPlan,
    samples: &Path,
    samples_meta: &Meta,
    out: &Path,
) -> Result<(), RunError> {
    let robust = plan.robust.as_ref().expect("a robust sweep");
    let table = Table::read(samples, &["point".to_string()], &plan.response_names())?;
    if table.rows() != plan.runs() {
        return Err(RunError::Resume {
            path: samples.display().to_string(),
            message: format!(
                "{} rows, not the sweep's {} (is it a shard's part? merge the parts first)",
                table.rows(),
                plan.runs()
            ),
        });
    }
    let text = summary::summarise(
        &plan.factor_names(),
        &plan.responses,
        &plan.points,
        robust,
        &table,
    );
    let mut meta = samples_meta.clone();
    meta.rows = plan.points.len();
    meta.points = Some(PointsMeta {
        samples_file: samples.display().to_string(),
        points: plan.points.len(),
        samples_per_point: robust.samples,
        seed: robust.seed,
        draws: "Owen-scrambled Sobol' points (sobol_burley), at the middle of their 2^-24 cells, through each inverse CDF; the same draws at every point".into(),
        quantiles: "linear interpolation between order statistics (numpy's default, type 7)".into(),
        statistics_over: "the ok draws of each point; ok_fraction is their share".into(),
        uncertain: robust
            .uncertain
            .iter()
            .map(|u| UncertainMeta {
                key: u.key.clone(),
                dist: u.dist.clone(),
                times: u.times.map(|j| robust.uncertain[j].key.clone()),
            })
            .collect(),
        jitter: robust
            .jitter
            .iter()
            .map(|j| JitterMeta {
                factor: plan.factors[j.factor].name.clone(),
                sd: j.sd,
            })
            .collect(),
        statistics: robust.statistics.iter().map(|(n, _)| n.clone()).collect(),
    });
    AtomicFile::write(out, text.as_bytes()).map_err(io(out))?;
    let meta_path = sidecar(out, ".meta.json");
    AtomicFile::write(&meta_path, &meta.to_bytes()).map_err(io(&meta_path))
}
