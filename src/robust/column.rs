//! One index space for every column a downstream command (fit, optimize,
//! map, sensitivity, run) can name as a response:
//! - k < N: the catalogue's responses ([`crate::metrics::catalogue`]), the
//!   columns of a results file;
//! - k = N: `ok_fraction`, the share of a design point's draws that ran ok;
//! - k = N + 1 + s·N + r: statistic s ([`Statistic::slot`]) of response r
//!   over a point's ok draws, `<response>.<statistic>`
//!   (`up.engine_speed.overshoot.p95`).
//!
//! The last two are the columns of a robust sweep's per-point file. An
//! objective, a surface or a strategy holds such an index whichever sweep it
//! belongs to.

use std::sync::OnceLock;

use super::stats::{SLOTS, Statistic};
use crate::metrics::{catalogue, response_index};
use crate::model::ParamError;

/// A column, decoded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Column {
    /// A catalogue response (its index).
    Response(usize),
    OkFraction,
    Stat {
        response: usize,
        statistic: Statistic,
    },
}

/// N, the catalogue's length.
fn n() -> usize {
    static N: OnceLock<usize> = OnceLock::new();
    *N.get_or_init(|| catalogue().len())
}

/// How many indices there are: every column is below this.
pub fn count() -> usize {
    n() + 1 + SLOTS * n()
}

/// The index of `ok_fraction`.
pub fn ok_fraction() -> usize {
    n()
}

/// The index of statistic `s` of catalogue response `r`.
pub fn stat(r: usize, s: Statistic) -> usize {
    n() + 1 + s.slot() * n() + r
}

impl Column {
    pub fn of(k: usize) -> Column {
        let n = n();
        match k {
            k if k < n => Column::Response(k),
            k if k == n => Column::OkFraction,
            k => Column::Stat {
                response: (k - n - 1) % n,
                statistic: Statistic::of_slot((k - n - 1) / n),
            },
        }
    }

    /// The response a column describes (None for `ok_fraction`).
    pub fn response(self) -> Option<usize> {
        match self {
            Column::Response(r) | Column::Stat { response: r, .. } => Some(r),
            Column::OkFraction => None,
        }
    }
}

/// The column's name in a results or per-point file.
pub fn name(k: usize) -> String {
    match Column::of(k) {
        Column::Response(r) => catalogue()[r].name(),
        Column::OkFraction => "ok_fraction".into(),
        Column::Stat {
            response,
            statistic,
        } => format!("{}.{}", catalogue()[response].name(), statistic.name()),
    }
}

/// The column's unit: its response's (a statistic keeps it), `1` for
/// `ok_fraction`.
pub fn unit(k: usize) -> String {
    match Column::of(k).response() {
        Some(r) => catalogue()[r].unit(),
        None => "1".into(),
    }
}

/// The index of a column name, or the catalogue's error (with the nearest
/// response name) where it is none.
pub fn index(name: &str) -> Result<usize, ParamError> {
    if name == "ok_fraction" {
        return Ok(ok_fraction());
    }
    if let Ok(r) = response_index(name) {
        return Ok(r);
    }
    let stat = name.rsplit_once('.').and_then(|(base, s)| {
        let statistic = Statistic::parse(s)?;
        Some(stat(response_index(base).ok()?, statistic))
    });
    match stat {
        Some(k) => Ok(k),
        None => response_index(name),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_indices_round_trip() {
        for k in [0, 7, n() - 1, n(), n() + 1, count() - 1] {
            assert_eq!(index(&name(k)), Ok(k), "{}", name(k));
        }
        let r = response_index("up.engine_speed.overshoot").unwrap();
        let p95 = index("up.engine_speed.overshoot.p95").unwrap();
        assert_eq!(p95, stat(r, Statistic::Quantile(0.95)));
        assert_eq!(
            Column::of(p95),
            Column::Stat {
                response: r,
                statistic: Statistic::Quantile(0.95)
            }
        );
        assert_eq!(unit(p95), "rad/s");
        assert_eq!(unit(ok_fraction()), "1");
        assert!(index("up.engine_speed.overshoot.p5").is_err());
        assert!(index("up.engine_sped.overshoot").is_err());
    }
}
