//! A robust sweep's per-point file from its samples: for every design point,
//! the share of its M draws whose status is `ok`, the point's status (`ok`
//! when every draw is, else its most frequent failure), and each recorded
//! response's statistics over the ok draws with the Monte Carlo standard
//! error of their mean.

use super::column::{Column, Values};
use super::draws::Robust;
use super::stats::Statistic;
use crate::metrics::{Outcome, Precision, Status};
use crate::results::{Table, csv};

/// Failures in priority order, for a tie between equally frequent ones
/// (MODEL.md §10's order).
const FAILURES: [Status; 4] = [
    Status::NonFinite,
    Status::Overspeed,
    Status::NoLock,
    Status::NoEngage,
];

/// One design point of a robust sweep, summarised over its M draws: a row
/// of its per-point file.
#[derive(Clone, Debug, PartialEq)]
pub struct PointSummary {
    /// `ok` when every draw is, else the most frequent failure.
    pub status: Status,
    /// The share of the draws that ran ok.
    pub ok_fraction: f64,
    /// Every statistic column of the point's recorded responses (over its ok
    /// draws; None where none has the response).
    pub statistics: Vec<(Column, Option<f64>)>,
}

impl Values for PointSummary {
    fn usable(&self) -> bool {
        true
    }

    fn value(&self, c: Column) -> Option<f64> {
        match c {
            Column::OkFraction => Some(self.ok_fraction),
            Column::Response(_) => None,
            Column::Stat { .. } => self
                .statistics
                .iter()
                .find(|(k, _)| *k == c)
                .and_then(|(_, v)| *v),
        }
    }
}

/// What simulating a strategy gives: one run of a nominal sweep, or a robust
/// sweep's point over its draws.
#[derive(Clone, Debug, PartialEq)]
pub enum Simulated {
    Run(Outcome),
    Point(PointSummary),
}

impl Simulated {
    /// The run's status, or the point's.
    pub fn status(&self) -> Status {
        match self {
            Simulated::Run(o) => o.status,
            Simulated::Point(p) => p.status,
        }
    }
}

impl Values for Simulated {
    fn usable(&self) -> bool {
        match self {
            Simulated::Run(o) => o.usable(),
            Simulated::Point(p) => p.usable(),
        }
    }

    fn value(&self, c: Column) -> Option<f64> {
        match self {
            Simulated::Run(o) => o.value(c),
            Simulated::Point(p) => p.value(c),
        }
    }
}

/// The per-point columns of a robust sweep recording `responses` (catalogue
/// indices): `ok_fraction`, then per response every statistic and `mean_se`.
pub fn columns(responses: &[usize], robust: &Robust) -> Vec<Column> {
    let mut out = vec![Column::OkFraction];
    for &response in responses {
        let stats = robust.statistics.iter().map(|&(_, s)| s);
        out.extend(
            stats
                .chain([Statistic::MeanSe])
                .map(|statistic| Column::Stat {
                    response,
                    statistic,
                }),
        );
    }
    out
}

/// The header: `run,<factors>,status`, then the [`columns`].
pub fn header(factors: &[String], columns: &[Column]) -> String {
    let mut cols = vec!["run".to_string()];
    cols.extend(factors.iter().cloned());
    cols.push("status".into());
    cols.extend(columns.iter().map(|c| c.name()));
    cols.join(",")
}

/// One design point from its draws: `status[i]` of draw i and `values[j][i]`
/// of recorded response `responses[j]` (as the samples file holds them).
pub fn point(
    status: &[Status],
    values: &[Vec<Option<f64>>],
    responses: &[usize],
    robust: &Robust,
) -> PointSummary {
    let m = status.len();
    let ok: Vec<usize> = (0..m).filter(|&i| status[i] == Status::Ok).collect();
    let point_status = if ok.len() == m {
        Status::Ok
    } else {
        let count = |s: Status| status.iter().filter(|&&t| t == s).count();
        FAILURES
            .iter()
            .copied()
            .max_by_key(|&s| {
                (
                    count(s),
                    std::cmp::Reverse(FAILURES.iter().position(|&f| f == s)),
                )
            })
            .expect("four failures")
    };
    let mut statistics = Vec::new();
    for (&response, v) in responses.iter().zip(values) {
        let mut x: Vec<f64> = ok.iter().filter_map(|&i| v[i]).collect();
        x.sort_by(f64::total_cmp);
        let stats = robust.statistics.iter().map(|&(_, s)| s);
        for statistic in stats.chain([Statistic::MeanSe]) {
            let value = if x.is_empty() { None } else { statistic.of(&x) };
            statistics.push((
                Column::Stat {
                    response,
                    statistic,
                },
                value,
            ));
        }
    }
    PointSummary {
        status: point_status,
        ok_fraction: ok.len() as f64 / m as f64,
        statistics,
    }
}

/// One design point from its draws' outcomes (the draws `idx` of `draws`):
/// [`point`] over their statuses and the values of `responses`.
pub fn of_draws(
    draws: &[Outcome],
    idx: &[usize],
    responses: &[usize],
    robust: &Robust,
) -> PointSummary {
    let status: Vec<Status> = idx.iter().map(|&i| draws[i].status).collect();
    let values: Vec<Vec<Option<f64>>> = responses
        .iter()
        .map(|&r| idx.iter().map(|&i| draws[i].responses[r]).collect())
        .collect();
    point(&status, &values, responses, robust)
}

/// The per-point file (header and rows): `points` in design order, and the
/// samples (read with the factor column `point` and every recorded response)
/// in run order, M rows per point.
pub fn summarise(
    factors: &[String],
    responses: &[usize],
    points: &[Vec<f64>],
    robust: &Robust,
    samples: &Table,
) -> String {
    let m = robust.samples;
    assert_eq!(samples.rows(), points.len() * m, "every run of the sweep");
    let columns = columns(responses, robust);
    let mut out = header(factors, &columns) + "\n";
    for (p, x) in points.iter().enumerate() {
        let rows = p * m..(p + 1) * m;
        let status: Vec<Status> = rows
            .clone()
            .map(|i| Status::parse(&samples.status[i]).unwrap_or(Status::NonFinite))
            .collect();
        let values: Vec<Vec<Option<f64>>> = samples
            .columns
            .iter()
            .map(|c| c[rows.clone()].to_vec())
            .collect();
        let point = point(&status, &values, responses, robust);
        let cells: Vec<Option<f64>> = columns.iter().map(|&c| point.value(c)).collect();
        // The statistics are f64 sums over the draws, whatever their precision.
        out.push_str(&csv::row(p, &[], x, point.status, &cells, Precision::F64));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robust::draws::RobustSpec;
    use crate::robust::stats::DEFAULT;

    fn robust(m: usize) -> Robust {
        Robust::new(
            &[toml::from_str(
                "key = \"clutch.mu_dynamic\"\ndist = \"uniform\"\nlow = 0.07\nhigh = 0.09",
            )
            .unwrap()],
            Some(&RobustSpec {
                samples: m,
                seed: 1,
                statistics: None,
            }),
            &[],
            &crate::model::Params::default(),
        )
        .unwrap()
        .unwrap()
    }

    /// Two points of five draws: the first all ok with values 1, 2, 4, 8, 16
    /// (mean 6.2, sd √37.2, numpy's p05 1.2, p50 4, p95 14.4), the second
    /// with two no_lock and one overspeed among its five.
    #[test]
    fn per_point_statistics() {
        let r = robust(5);
        let status = [
            "ok",
            "ok",
            "ok",
            "ok",
            "ok",
            "ok",
            "no_lock",
            "overspeed",
            "no_lock",
            "ok",
        ];
        let values = [1.0, 2.0, 4.0, 8.0, 16.0, 3.0, 99.0, 99.0, 99.0, 5.0];
        let table = Table {
            factors: vec!["point".into()],
            x: (0..10).map(|i| (i / 5) as f64).collect(),
            status: status.iter().map(|s| s.to_string()).collect(),
            columns: vec![values.iter().map(|&v| Some(v)).collect()],
        };
        let lock = crate::metrics::response_index("up.lock_time").unwrap();
        let text = summarise(
            &["tha".into()],
            &[lock],
            &[vec![15.0], vec![16.0]],
            &r,
            &table,
        );
        let lines: Vec<&str> = text.lines().collect();
        let mut head = vec!["run", "tha", "status", "ok_fraction"];
        let cols: Vec<String> = DEFAULT
            .iter()
            .map(|s| format!("up.lock_time.{s}"))
            .collect();
        head.extend(cols.iter().map(String::as_str));
        head.push("up.lock_time.mean_se");
        assert_eq!(lines[0], head.join(","));
        let sd = 37.2f64.sqrt();
        let want = format!(
            "0,15.0,ok,1.0,6.2,{sd:?},1.2,4.0,14.4,16.0,{:?}",
            sd / 5f64.sqrt()
        );
        let got: Vec<f64> = lines[1]
            .split(',')
            .skip(4)
            .map(|c| c.parse().unwrap())
            .collect();
        let expect: Vec<f64> = want
            .split(',')
            .skip(4)
            .map(|c| c.parse().unwrap())
            .collect();
        assert_eq!(&lines[1][..11], &want[..11]);
        for (g, e) in got.iter().zip(&expect) {
            assert!((g - e).abs() <= 1e-12 * e.abs(), "{} vs {}", lines[1], want);
        }
        // Point 1: 2 of 5 ok; no_lock is the most frequent failure; statistics
        // over 3 and 5 only.
        assert!(
            lines[2].starts_with("1,16.0,no_lock,0.4,4.0,"),
            "{}",
            lines[2]
        );
    }
}
