//! Response maps over every pair of factors, the other factors held fixed:
//! of a grid sweep's results (with local sensitivity: central-difference
//! gradients and the most influential factor at every point), or of the
//! fitted surfaces; each written as PNG heatmaps and the slice data as CSV.

pub mod lattice;

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::model::key_unit;
use crate::optimize::simulator;
use crate::optimize::surrogate::Surfaces;
use crate::report::plot::{self, Axes, Mark, PlotError};
use crate::report::short;
use crate::results::{AtomicFile, fmt_float};
use crate::robust::column::{Column, Values};
use crate::sweep::SweepPlan;
use crate::sweep::objective::Objective;
use lattice::{Field, Lattice, partial};

/// Levels per axis of a map of the fitted surfaces.
pub const SURFACE_LEVELS: usize = 81;

/// One slice: two factors on the axes, every other one fixed.
#[derive(Clone, Debug)]
pub struct Slice {
    /// Factor indices of the x and y axes.
    pub axes: [usize; 2],
    /// Every factor's value on the slice (the axes' entries are unused).
    pub at: Vec<f64>,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    /// Per response (the plan's order): `values[i·ny + j]` at (xs[i], ys[j]).
    pub values: Vec<Field>,
    /// Per response, on a grid: the local sensitivity at every cell.
    pub local: Vec<LocalSensitivity>,
}

/// The local sensitivity of one response over a slice.
#[derive(Clone, Debug)]
pub struct LocalSensitivity {
    /// `gradient[k][c]`: ∂y/∂x_k at cell c, in the response's unit per
    /// factor unit.
    pub gradient: Vec<Field>,
    /// The factor with the largest |∂y/∂x_k|·(high_k − low_k)/2 at each
    /// cell: the change of y over half the factor's range at the local
    /// slope, which puts factors of different units on one scale.
    pub influential: Vec<Option<usize>>,
}

/// Every pair (a, b) with a < b, in order.
pub fn pairs(d: usize) -> Vec<[usize; 2]> {
    (0..d)
        .flat_map(|a| (a + 1..d).map(move |b| [a, b]))
        .collect()
}

/// The slice of a grid through the level indices `fixed` (the axes' entries
/// are ignored), with the local sensitivity of every response.
pub fn grid_slice(
    plan: &SweepPlan,
    lattice: &Lattice,
    fields: &[Field],
    axes: [usize; 2],
    fixed: &[usize],
) -> Slice {
    let [a, b] = axes;
    let (xs, ys) = (lattice.levels[a].clone(), lattice.levels[b].clone());
    let cells: Vec<Vec<usize>> = (0..xs.len())
        .flat_map(|i| (0..ys.len()).map(move |j| (i, j)))
        .map(|(i, j)| {
            let mut m = fixed.to_vec();
            m[a] = i;
            m[b] = j;
            m
        })
        .collect();
    let half: Vec<f64> = plan
        .factors
        .iter()
        .map(|f| 0.5 * (f.high - f.low))
        .collect();
    let values = fields
        .iter()
        .map(|y| cells.iter().map(|m| y[lattice.index(m)]).collect())
        .collect();
    let local = fields
        .iter()
        .map(|y| {
            let gradient: Vec<Field> = (0..lattice.dims())
                .map(|k| cells.iter().map(|m| partial(lattice, y, m, k)).collect())
                .collect();
            let influential = (0..cells.len())
                .map(|c| {
                    (0..lattice.dims())
                        .filter_map(|k| gradient[k][c].map(|g| (k, (g * half[k]).abs())))
                        .max_by(|p, q| p.1.total_cmp(&q.1))
                        .map(|(k, _)| k)
                })
                .collect();
            LocalSensitivity {
                gradient,
                influential,
            }
        })
        .collect();
    let at = fixed
        .iter()
        .enumerate()
        .map(|(k, &i)| lattice.levels[k][i])
        .collect();
    Slice {
        axes,
        at,
        xs,
        ys,
        values,
        local,
    }
}

/// The slice of the fitted surfaces through `at` (actual units), on
/// [`SURFACE_LEVELS`] levels per axis; `None` for a response without a
/// surface.
pub fn surface_slice(plan: &SweepPlan, surfaces: &Surfaces, axes: [usize; 2], at: &[f64]) -> Slice {
    let levels = |k: usize| -> Vec<f64> {
        let f = &plan.factors[k];
        (0..SURFACE_LEVELS)
            .map(|i| f.low + (f.high - f.low) * i as f64 / (SURFACE_LEVELS - 1) as f64)
            .collect()
    };
    let (xs, ys) = (levels(axes[0]), levels(axes[1]));
    let values = plan
        .outputs()
        .into_iter()
        .map(|r| {
            let s = surfaces.get(r);
            xs.iter()
                .flat_map(|&x| ys.iter().map(move |&y| (x, y)))
                .map(|(x, y)| {
                    let mut p = at.to_vec();
                    p[axes[0]] = x;
                    p[axes[1]] = y;
                    s.map(|s| s.predict(&p))
                })
                .collect()
        })
        .collect();
    Slice {
        axes,
        at: at.to_vec(),
        xs,
        ys,
        values,
        local: Vec::new(),
    }
}

/// Grid point `i` of a map's fields, as an objective reads it: the value of
/// each output there (empty where its run failed, which the cost treats as
/// no value).
struct GridPoint<'a> {
    outputs: &'a [Column],
    fields: &'a [Field],
    i: usize,
}

impl Values for GridPoint<'_> {
    fn usable(&self) -> bool {
        true
    }

    fn value(&self, c: Column) -> Option<f64> {
        let k = self.outputs.iter().position(|&o| o == c)?;
        self.fields[k][self.i]
    }
}

/// The grid point that minimises an objective among the ok runs that meet
/// its constraints: its level indices and the objective's value.
pub fn grid_optimum(
    lattice: &Lattice,
    plan: &SweepPlan,
    fields: &[Field],
    objective: &Objective,
) -> Option<(Vec<usize>, f64)> {
    let outputs = plan.outputs();
    let mut best: Option<(usize, f64)> = None;
    let mut m = vec![0; lattice.dims()];
    for i in 0..lattice.len() {
        let outcome = GridPoint {
            outputs: &outputs,
            fields,
            i,
        };
        lattice.unflatten(i, &mut m);
        let x: Vec<f64> = m
            .iter()
            .enumerate()
            .map(|(k, &l)| lattice.levels[k][l])
            .collect();
        if let Some(c) = simulator::cost(objective, &x, &outcome)
            && best.is_none_or(|(_, b)| c < b)
        {
            best = Some((i, c));
        }
    }
    best.map(|(i, c)| {
        lattice.unflatten(i, &mut m);
        (m, objective.value(c))
    })
}

#[derive(Debug, Error)]
pub enum MapError {
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// An objective's optimum to mark: its name and point (actual units).
pub struct Marker {
    pub name: String,
    pub x: Vec<f64>,
}

/// `tha (schedule.up.fue2.start), s`
pub fn factor_label(plan: &SweepPlan, k: usize) -> String {
    let f = &plan.factors[k];
    match key_unit(&f.key) {
        Some(u) => format!("{} ({}), {u}", f.name, f.key),
        None => format!("{} ({})", f.name, f.key),
    }
}

/// `up.engine_speed.overshoot, rad/s`
pub fn response_label(r: Column) -> String {
    format!("{}, {}", r.name(), r.unit())
}

/// The fixed factors of a slice, `thc = 10.5`, for titles.
fn fixed_text(plan: &SweepPlan, s: &Slice) -> String {
    let parts = plan.assignments(&s.at, |k| !s.axes.contains(&k), short);
    if parts.is_empty() {
        String::new()
    } else {
        format!(" ({})", parts.join(", "))
    }
}

/// The file stem of a map: `map-tha-thb-up.engine_speed.overshoot`.
pub fn stem(kind: &str, plan: &SweepPlan, s: &Slice, r: Column) -> String {
    format!(
        "{kind}-{}-{}-{}",
        plan.factors[s.axes[0]].name,
        plan.factors[s.axes[1]].name,
        r.name()
    )
}

/// Writes a slice: `map-<a>-<b>-<response>.png` for every response (and
/// `influence-…png` on a grid), and `slice-<a>-<b>.csv`. `what` says what
/// the values are ("simulated", "fitted surface"). Returns the files.
pub fn write_slice(
    plan: &SweepPlan,
    s: &Slice,
    optima: &[Marker],
    what: &str,
    dir: &Path,
) -> Result<Vec<PathBuf>, MapError> {
    let [a, b] = s.axes;
    let axes = |title: String| Axes {
        title,
        x_label: factor_label(plan, a),
        y_label: factor_label(plan, b),
        xs: &s.xs,
        ys: &s.ys,
    };
    // Optima at one place of the slice share a mark, and its label names
    // each: `Ha, Hb optimum` where they coincide, `Ha optimum; Hb optimum
    // (tha = 18)` where they differ off the slice.
    let mut marks: Vec<Mark> = Vec::new();
    let mut labels: Vec<Vec<(Vec<String>, Vec<&str>)>> = Vec::new();
    for o in optima {
        let off = plan.assignments(&o.x, |k| !s.axes.contains(&k) && o.x[k] != s.at[k], short);
        let i = match marks.iter().position(|m| m.x == o.x[a] && m.y == o.x[b]) {
            Some(i) => i,
            None => {
                marks.push(Mark {
                    x: o.x[a],
                    y: o.x[b],
                    label: String::new(),
                });
                labels.push(Vec::new());
                marks.len() - 1
            }
        };
        match labels[i].iter_mut().find(|(x, _)| *x == off) {
            Some((_, names)) => names.push(&o.name),
            None => labels[i].push((off, vec![&o.name])),
        }
    }
    for (m, parts) in marks.iter_mut().zip(&labels) {
        let parts: Vec<String> = parts
            .iter()
            .map(|(off, names)| {
                let names = names.join(", ");
                if off.is_empty() {
                    format!("{names} optimum")
                } else {
                    format!("{names} optimum ({})", off.join(", "))
                }
            })
            .collect();
        m.label = parts.join("; ");
    }
    let mut files = Vec::new();
    let fixed = fixed_text(plan, s);
    for (ri, &r) in plan.outputs().iter().enumerate() {
        let path = dir.join(format!("{}.png", stem("map", plan, s, r)));
        plot::heatmap(
            &path,
            &axes(format!("{} ({what}){fixed}", r.name())),
            &s.values[ri],
            &response_label(r),
            &marks,
        )?;
        files.push(path);
        if let Some(local) = s.local.get(ri) {
            let path = dir.join(format!("{}.png", stem("influence", plan, s, r)));
            let factor_names = plan.factor_names();
            plot::categories(
                &path,
                &axes(format!("most influential factor on {}{fixed}", r.name())),
                &local.influential,
                &factor_names,
                "largest |∂y/∂x|·range/2",
            )?;
            files.push(path);
        }
    }
    let path = dir.join(format!(
        "slice-{}-{}.csv",
        plan.factors[a].name, plan.factors[b].name
    ));
    AtomicFile::write(&path, slice_csv(plan, s).as_bytes()).map_err(|source| MapError::Io {
        path: path.clone(),
        source,
    })?;
    files.push(path);
    Ok(files)
}

/// The slice as CSV: both axes, the fixed factors, every response; on a
/// grid also `d(<response>)/d(<factor>)` for every factor and
/// `influential(<response>)`. Rows: the x level slowest.
pub fn slice_csv(plan: &SweepPlan, s: &Slice) -> String {
    let mut head: Vec<String> = vec![
        plan.factors[s.axes[0]].name.clone(),
        plan.factors[s.axes[1]].name.clone(),
    ];
    let others: Vec<usize> = (0..plan.factors.len())
        .filter(|k| !s.axes.contains(k))
        .collect();
    head.extend(others.iter().map(|&k| plan.factors[k].name.clone()));
    head.extend(plan.outputs().iter().map(|&r| r.name()));
    for (&r, _) in plan.outputs().iter().zip(&s.local) {
        for f in &plan.factors {
            head.push(format!("d({})/d({})", r.name(), f.name));
        }
        head.push(format!("influential({})", r.name()));
    }
    let mut out = head.join(",");
    out.push('\n');
    let cell = |v: Option<f64>| v.map(fmt_float).unwrap_or_default();
    let ny = s.ys.len();
    for (i, x) in s.xs.iter().enumerate() {
        for (j, y) in s.ys.iter().enumerate() {
            let c = i * ny + j;
            let mut row = vec![fmt_float(*x), fmt_float(*y)];
            row.extend(others.iter().map(|&k| fmt_float(s.at[k])));
            row.extend(s.values.iter().map(|v| cell(v[c])));
            for l in &s.local {
                row.extend(l.gradient.iter().map(|g| cell(g[c])));
                row.push(
                    l.influential[c]
                        .map(|k| plan.factors[k].name.clone())
                        .unwrap_or_default(),
                );
            }
            out.push_str(&row.join(","));
            out.push('\n');
        }
    }
    out
}

/// Writes the maps of a grid sweep for every pair of factors, the others at
/// the level indices `fixed`, with each objective's grid optimum marked.
pub fn grid_maps(
    plan: &SweepPlan,
    lattice: &Lattice,
    fields: &[Field],
    fixed: &[usize],
    dir: &Path,
) -> Result<Vec<PathBuf>, MapError> {
    let optima: Vec<Marker> = plan
        .objectives
        .iter()
        .filter_map(|o| {
            grid_optimum(lattice, plan, fields, o).map(|(m, _)| Marker {
                name: o.name.clone(),
                x: m.iter()
                    .enumerate()
                    .map(|(k, &i)| lattice.levels[k][i])
                    .collect(),
            })
        })
        .collect();
    let mut files = Vec::new();
    for axes in pairs(plan.factors.len()) {
        let s = grid_slice(plan, lattice, fields, axes, fixed);
        files.extend(write_slice(plan, &s, &optima, "simulated", dir)?);
    }
    Ok(files)
}

/// The level index nearest each factor's mid-range.
pub fn mid_levels(plan: &SweepPlan, lattice: &Lattice) -> Vec<usize> {
    plan.factors
        .iter()
        .enumerate()
        .map(|(k, f)| lattice.nearest(k, 0.5 * (f.low + f.high)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 7×5 grid of tha × thb with one objective: minimise r0 + r1 subject
    /// to `thb <= tha - 3` and `up.lock_time <= 20`.
    fn grid_plan() -> SweepPlan {
        SweepPlan::parse(
            include_str!("../../tests/data/grid-optimum.toml"),
            "tests/data/grid-optimum.toml",
        )
        .unwrap()
    }

    /// grid_optimum against a brute-force search written out here: every
    /// point, its constraints checked by hand, a missing value and an
    /// infeasible point lower than the answer included.
    #[test]
    fn grid_optimum_is_the_best_feasible_ok_point() {
        let plan = grid_plan();
        let lattice = Lattice::of(&plan).unwrap();
        let n = lattice.len();
        let mut m = vec![0; 2];
        let point = |i: usize, m: &mut Vec<usize>| {
            lattice.unflatten(i, m);
            [lattice.levels[0][m[0]], lattice.levels[1][m[1]]]
        };
        // A bowl centred at (17.5, 12.9), where the lock time breaks its
        // bound (tha > 17): the unconstrained minimum is no answer.
        let (mut y, mut lock) = (vec![None; n], vec![None; n]);
        for i in 0..n {
            let [a, b] = point(i, &mut m);
            y[i] = Some((a - 17.5).powi(2) + 4.0 * (b - 12.9).powi(2));
            lock[i] = Some(if a > 17.0 { 25.0 } else { 15.0 });
        }
        // The brute force: the least y over the ok points that meet both constraints.
        let brute = |y: &[Option<f64>]| -> Option<(usize, f64)> {
            let mut m = vec![0; 2];
            let mut best: Option<(usize, f64)> = None;
            for i in 0..n {
                let [a, b] = point(i, &mut m);
                let (Some(v), Some(l)) = (y[i], lock[i]) else {
                    continue;
                };
                if b <= a - 3.0 && l <= 20.0 && best.is_none_or(|(_, w)| v < w) {
                    best = Some((i, v));
                }
            }
            best
        };
        let (wi, wv) = brute(&y).unwrap();
        let (lo, _) = y
            .iter()
            .enumerate()
            .filter_map(|(i, v)| v.map(|v| (i, v)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert_ne!(lo, wi, "the constraints must exclude the bowl's bottom");
        // Remove the brute-force answer (a failed run): the next best must come out.
        y[wi] = None;
        let (ni, nv) = brute(&y).unwrap();
        assert!(nv >= wv);
        let fields = vec![y, lock];
        let (got, value) = grid_optimum(&lattice, &plan, &fields, &plan.objectives[0]).unwrap();
        assert_eq!(lattice.index(&got), ni);
        assert_eq!(value, nv);
        // Nothing feasible: no optimum.
        let none = vec![vec![None; n], vec![Some(25.0); n]];
        assert!(grid_optimum(&lattice, &plan, &none, &plan.objectives[0]).is_none());
    }

    #[test]
    fn pairs_in_order() {
        assert_eq!(pairs(3), vec![[0, 1], [0, 2], [1, 2]]);
        assert!(pairs(1).is_empty());
    }
}
