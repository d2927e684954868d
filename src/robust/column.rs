//! The columns a downstream command (fit, optimize, map, sensitivity, run)
//! can name as a response, as one type:
//! - a catalogue response ([`crate::metrics::catalogue`]), a column of a
//!   results file;
//! - `ok_fraction`, the share of a design point's draws that ran ok;
//! - statistic s of response r over a point's ok draws,
//!   `<response>.<statistic>` (`up.engine_speed.overshoot.p95`).
//!
//! The last two are the columns of a robust sweep's per-point file. An
//! objective, a surface or a strategy holds a [`Column`] whichever sweep it
//! belongs to; a catalogue index (`usize`) is only ever a response. What an
//! objective reads a column's value from, a run's [`Outcome`] or a robust
//! point's summary, is a [`Values`].

use super::stats::Statistic;
use crate::metrics::{Outcome, Status, catalogue, response_index};
use crate::model::ParamError;

/// A column of a results or per-point file.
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

impl Column {
    /// The column named `name`, or the catalogue's error (with the nearest
    /// response name) where it is none.
    pub fn parse(name: &str) -> Result<Column, ParamError> {
        if name == "ok_fraction" {
            return Ok(Column::OkFraction);
        }
        if let Ok(r) = response_index(name) {
            return Ok(Column::Response(r));
        }
        let stat = name.rsplit_once('.').and_then(|(base, s)| {
            Some(Column::Stat {
                statistic: Statistic::parse(s)?,
                response: response_index(base).ok()?,
            })
        });
        match stat {
            Some(c) => Ok(c),
            None => response_index(name).map(Column::Response),
        }
    }

    /// The response a column describes (None for `ok_fraction`).
    pub fn response(self) -> Option<usize> {
        match self {
            Column::Response(r) | Column::Stat { response: r, .. } => Some(r),
            Column::OkFraction => None,
        }
    }

    /// The column's name in a results or per-point file.
    pub fn name(self) -> String {
        match self {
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
    pub fn unit(self) -> String {
        match self.response() {
            Some(r) => catalogue()[r].unit(),
            None => "1".into(),
        }
    }
}

/// What an objective reads columns from: one run's outcome, or a robust
/// design point's summary over its draws.
pub trait Values {
    /// Whether an objective may use the values at all: a run only when it is
    /// `ok`; a point always (its statistics are over its ok draws, and its
    /// failures are the constraints' business, `ok_fraction >= 0.99`).
    fn usable(&self) -> bool;

    /// The value in column `c`; None where there is none.
    fn value(&self, c: Column) -> Option<f64>;
}

/// A run holds its responses, and no point column.
impl Values for Outcome {
    fn usable(&self) -> bool {
        self.status == Status::Ok
    }

    fn value(&self, c: Column) -> Option<f64> {
        match c {
            Column::Response(r) => self.responses[r],
            Column::OkFraction | Column::Stat { .. } => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_columns_round_trip() {
        let n = catalogue().len();
        let overshoot = response_index("up.engine_speed.overshoot").unwrap();
        let p95 = Column::Stat {
            response: overshoot,
            statistic: Statistic::Quantile(0.95),
        };
        for c in [
            Column::Response(0),
            Column::Response(n - 1),
            Column::OkFraction,
            p95,
            Column::Stat {
                response: n - 1,
                statistic: Statistic::MeanSe,
            },
        ] {
            assert_eq!(Column::parse(&c.name()), Ok(c), "{}", c.name());
        }
        assert_eq!(Column::parse("up.engine_speed.overshoot.p95"), Ok(p95));
        assert_eq!(p95.unit(), "rad/s");
        assert_eq!(Column::OkFraction.unit(), "1");
        assert!(Column::parse("up.engine_speed.overshoot.p5").is_err());
        assert!(Column::parse("up.engine_sped.overshoot").is_err());
    }
}
