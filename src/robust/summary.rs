//! A robust sweep's per-point file from its samples: for every design point,
//! the share of its M draws whose status is `ok`, the point's status (`ok`
//! when every draw is, else its most frequent failure), and each recorded
//! response's statistics over the ok draws with the Monte Carlo standard
//! error of their mean.

use std::fmt::Write;

use super::draws::Robust;
use super::stats::mean_se;
use crate::metrics::Status;
use crate::results::Table;
use crate::results::csv::fmt_float;

/// Failures in priority order, for a tie between equally frequent ones
/// (MODEL.md §10's order).
const FAILURES: [Status; 4] = [
    Status::NonFinite,
    Status::Overspeed,
    Status::NoLock,
    Status::NoEngage,
];

/// The header: `run,<factors>,status,ok_fraction`, then per response every
/// statistic `<response>.<statistic>` and `<response>.mean_se`.
pub fn header(factors: &[String], responses: &[String], robust: &Robust) -> String {
    let mut cols = vec!["run".to_string()];
    cols.extend(factors.iter().cloned());
    cols.push("status".into());
    cols.push("ok_fraction".into());
    for r in responses {
        for (name, _) in &robust.statistics {
            cols.push(format!("{r}.{name}"));
        }
        cols.push(format!("{r}.mean_se"));
    }
    cols.join(",")
}

/// The per-point file (header and rows): `points` in design order, and the
/// samples (read with the factor column `point` and every recorded response)
/// in run order, M rows per point.
pub fn summarise(
    factors: &[String],
    responses: &[String],
    points: &[Vec<f64>],
    robust: &Robust,
    samples: &Table,
) -> String {
    let m = robust.samples;
    assert_eq!(samples.rows(), points.len() * m, "every run of the sweep");
    let mut out = header(factors, responses, robust) + "\n";
    for (p, x) in points.iter().enumerate() {
        let rows = p * m..(p + 1) * m;
        let ok: Vec<usize> = rows.clone().filter(|&i| samples.ok(i)).collect();
        let status = if ok.len() == m {
            Status::Ok.name()
        } else {
            let count = |s: Status| {
                rows.clone()
                    .filter(|&i| samples.status[i] == s.name())
                    .count()
            };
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
                .name()
        };
        let _ = write!(out, "{p}");
        for v in x {
            let _ = write!(out, ",{}", fmt_float(*v));
        }
        let _ = write!(out, ",{status},{}", fmt_float(ok.len() as f64 / m as f64));
        for column in &samples.columns {
            let mut v: Vec<f64> = ok.iter().filter_map(|&i| column[i]).collect();
            v.sort_by(f64::total_cmp);
            for (_, s) in &robust.statistics {
                let cell = if v.is_empty() { None } else { s.of(&v) };
                let _ = write!(out, ",{}", cell.map(fmt_float).unwrap_or_default());
            }
            let _ = write!(out, ",{}", mean_se(&v).map(fmt_float).unwrap_or_default());
        }
        out.push('\n');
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
        let text = summarise(
            &["tha".into()],
            &["up.lock_time".into()],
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
