//! A grid sweep as a lattice: every factor's levels (actual units, ascending),
//! the flat index of a lattice point (the first factor slowest, as
//! `sweep::design::grid` orders its runs), and each response's value at every
//! point, read from a results CSV.

use thiserror::Error;

use crate::results::Table;
use crate::sweep::SweepPlan;
use crate::sweep::spec::DesignKind;

/// A sweep that is not a grid, or data that does not lie on its grid.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LatticeError {
    #[error(
        "[design] kind = \"{0}\": a map needs a grid design (kind = \"grid\"), \
         whose runs cover every combination of the factors' levels"
    )]
    NotAGrid(DesignKind),
    #[error("data row {}: {factor} = {value} is not a level of the grid", .row + 1)]
    OffGrid {
        row: usize,
        factor: String,
        value: f64,
    },
    #[error("data row {}: a second row for the same grid point", .row + 1)]
    Twice { row: usize },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Lattice {
    pub levels: Vec<Vec<f64>>,
}

/// A response over the lattice: `None` where the run failed, its event did
/// not occur, or the data has no row for the point.
pub type Field = Vec<Option<f64>>;

impl Lattice {
    /// The lattice of a grid sweep; `Err` names the design of any other.
    pub fn of(plan: &SweepPlan) -> Result<Lattice, LatticeError> {
        let kind = plan.design.kind();
        if kind != DesignKind::Grid {
            return Err(LatticeError::NotAGrid(kind));
        }
        let levels = (0..plan.factors.len())
            .map(|k| {
                let mut v: Vec<f64> = plan.points.iter().map(|p| p[k]).collect();
                v.sort_by(f64::total_cmp);
                v.dedup();
                v
            })
            .collect();
        Ok(Lattice { levels })
    }

    pub fn dims(&self) -> usize {
        self.levels.len()
    }

    pub fn len(&self) -> usize {
        self.levels.iter().map(Vec::len).product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The flat index of the point with level indices `m`.
    pub fn index(&self, m: &[usize]) -> usize {
        m.iter()
            .zip(&self.levels)
            .fold(0, |acc, (&i, l)| acc * l.len() + i)
    }

    /// The level indices of the point with flat index `i` (the inverse of
    /// [`Lattice::index`]).
    pub fn unflatten(&self, mut i: usize, m: &mut [usize]) {
        for (k, l) in self.levels.iter().enumerate().rev() {
            m[k] = i % l.len();
            i /= l.len();
        }
    }

    /// The level index of `x` along factor `k`, if `x` is one of its levels
    /// (to 1e-9 of the factor's range: the CSV holds them round-trip exact).
    pub fn level(&self, k: usize, x: f64) -> Option<usize> {
        let i = self.nearest(k, x);
        let l = &self.levels[k];
        let range = (l[l.len() - 1] - l[0]).abs().max(f64::MIN_POSITIVE);
        ((l[i] - x).abs() <= 1e-9 * range).then_some(i)
    }

    /// The index of the level nearest `x` along factor `k` (the lower one of two
    /// equally near).
    pub fn nearest(&self, k: usize, x: f64) -> usize {
        let l = &self.levels[k];
        (0..l.len())
            .min_by(|&a, &b| (l[a] - x).abs().total_cmp(&(l[b] - x).abs()))
            .expect("a factor has levels")
    }

    /// Every response column of `table` over the lattice, and the number of
    /// lattice points the table has no row for. A row off the lattice, or a
    /// second row for one point, is an error naming its row.
    pub fn fields(&self, table: &Table) -> Result<(Vec<Field>, usize), LatticeError> {
        let mut fields = vec![vec![None; self.len()]; table.columns.len()];
        let mut seen = vec![false; self.len()];
        let mut m = vec![0; self.dims()];
        for r in 0..table.rows() {
            let x = table.row(r);
            for (k, slot) in m.iter_mut().enumerate() {
                *slot = self.level(k, x[k]).ok_or_else(|| LatticeError::OffGrid {
                    row: r,
                    factor: table.factors[k].clone(),
                    value: x[k],
                })?;
            }
            let i = self.index(&m);
            if std::mem::replace(&mut seen[i], true) {
                return Err(LatticeError::Twice { row: r });
            }
            if table.ok(r) {
                for (f, col) in fields.iter_mut().zip(&table.columns) {
                    f[i] = col[r];
                }
            }
        }
        Ok((fields, seen.iter().filter(|s| !**s).count()))
    }
}

/// ∂y/∂x_k at the lattice point `m`: the central difference
/// (y(m + e_k) − y(m − e_k)) / (2h) inside, the second-order one-sided
/// difference ∓(3y₀ − 4y₁ + y₂) / (2h) at the ends (both O(h²), as
/// numpy.gradient's edge_order = 2), the first-order difference along a
/// factor with two levels. Grid levels are equally spaced by h. `None` where
/// a value it needs is missing.
pub fn partial(lattice: &Lattice, y: &Field, m: &[usize], k: usize) -> Option<f64> {
    let l = &lattice.levels[k];
    let n = l.len();
    let h = (l[n - 1] - l[0]) / (n - 1) as f64;
    let at = |i: usize| {
        let mut p = m.to_vec();
        p[k] = i;
        y[lattice.index(&p)]
    };
    let i = m[k];
    Some(if n == 2 {
        (at(1)? - at(0)?) / h
    } else if i == 0 {
        (-3.0 * at(0)? + 4.0 * at(1)? - at(2)?) / (2.0 * h)
    } else if i == n - 1 {
        (3.0 * at(n - 1)? - 4.0 * at(n - 2)? + at(n - 3)?) / (2.0 * h)
    } else {
        (at(i + 1)? - at(i - 1)?) / (2.0 * h)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice() -> Lattice {
        Lattice {
            levels: vec![vec![0.0, 0.5, 1.0, 1.5], vec![10.0, 12.0, 14.0]],
        }
    }

    #[test]
    fn the_first_factor_varies_slowest() {
        let l = lattice();
        assert_eq!(l.index(&[0, 0]), 0);
        assert_eq!(l.index(&[0, 2]), 2);
        assert_eq!(l.index(&[1, 0]), 3);
        assert_eq!(l.index(&[3, 2]), 11);
    }

    #[test]
    fn differences_are_exact_on_quadratics() {
        // y = 3x² − x·z + z: both differences are O(h²) with no h² error
        // term left on a quadratic, so they are exact to rounding.
        let l = lattice();
        let mut y = vec![None; l.len()];
        for (a, x) in l.levels[0].iter().enumerate() {
            for (b, z) in l.levels[1].iter().enumerate() {
                y[l.index(&[a, b])] = Some(3.0 * x * x - x * z + z);
            }
        }
        for (a, x) in l.levels[0].iter().enumerate() {
            for (b, z) in l.levels[1].iter().enumerate() {
                let dx = partial(&l, &y, &[a, b], 0).unwrap();
                let dz = partial(&l, &y, &[a, b], 1).unwrap();
                assert!((dx - (6.0 * x - z)).abs() < 1e-12, "∂x at ({x}, {z}): {dx}");
                assert!((dz - (1.0 - x)).abs() < 1e-12, "∂z at ({x}, {z}): {dz}");
            }
        }
        // A missing value spoils every difference that uses it, and no other.
        y[l.index(&[1, 1])] = None;
        for m in [[0, 1], [2, 1], [3, 1]] {
            assert_eq!(partial(&l, &y, &m, 0), None, "{m:?}");
        }
        assert_eq!(partial(&l, &y, &[1, 2], 1), None);
        assert!(partial(&l, &y, &[1, 0], 0).is_some());
        assert!(partial(&l, &y, &[0, 1], 1).is_some());
    }

    #[test]
    fn levels_match_to_a_relative_tolerance() {
        let l = lattice();
        assert_eq!(l.level(0, 0.5 + 1e-12), Some(1));
        assert_eq!(l.level(0, 0.6), None);
        assert_eq!(l.nearest(1, 11.0), 0);
        assert_eq!(l.nearest(1, 13.5), 2);
    }
}
