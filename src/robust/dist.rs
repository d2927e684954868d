//! The distributions of `[[uncertain]]` parameters and their inverse CDFs:
//! uniform (low, high), normal (mean, sd, optionally truncated to
//! [low, high]), lognormal (median, sigma) and triangular (low, mode, high).
//! A draw is the quantile of a point u ∈ (0, 1) of a scrambled Sobol'
//! sequence, so the same u give the same values at every design point.

use serde::Deserialize;
use statrs::distribution::{ContinuousCDF, Normal};

/// `[[uncertain]]` as written.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct UncertainSpec {
    pub key: String,
    pub dist: String,
    #[serde(default)]
    pub low: Option<f64>,
    #[serde(default)]
    pub high: Option<f64>,
    #[serde(default)]
    pub mean: Option<f64>,
    #[serde(default)]
    pub sd: Option<f64>,
    #[serde(default)]
    pub median: Option<f64>,
    #[serde(default)]
    pub sigma: Option<f64>,
    #[serde(default)]
    pub mode: Option<f64>,
    /// The drawn value multiplies the value drawn for this earlier
    /// `[[uncertain]]` key (μ_s as μ_d times a ratio ≥ 1).
    #[serde(default)]
    pub times: Option<String>,
}

/// A validated distribution; in a meta file tagged by its `kind`, a
/// truncation bound that is infinite written as null.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Distribution {
    Uniform {
        low: f64,
        high: f64,
    },
    /// N(mean, sd²), truncated to [low, high] (±∞ where not given).
    Normal {
        mean: f64,
        sd: f64,
        #[serde(with = "lower")]
        low: f64,
        #[serde(with = "upper")]
        high: f64,
    },
    /// ln x ~ N(ln median, sigma²).
    LogNormal {
        median: f64,
        sigma: f64,
    },
    Triangular {
        low: f64,
        mode: f64,
        high: f64,
    },
}

/// An optional bound as JSON: a number, or null for −∞ (`lower`) or +∞
/// (`upper`), which JSON cannot write.
macro_rules! bound {
    ($name:ident, $infinity:expr) => {
        mod $name {
            use serde::{Deserialize, Deserializer, Serializer};

            pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
                match x.is_finite() {
                    true => s.serialize_some(x),
                    false => s.serialize_none(),
                }
            }

            pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
                Ok(Option::<f64>::deserialize(d)?.unwrap_or($infinity))
            }
        }
    };
}
bound!(lower, f64::NEG_INFINITY);
bound!(upper, f64::INFINITY);

/// Why an `[[uncertain]]` entry is refused.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{0}")]
pub struct DistError(pub String);

/// The parameters each distribution takes, the required ones first.
const PARAMETERS: [(&str, &[&str], &[&str]); 4] = [
    ("uniform", &["low", "high"], &[]),
    ("normal", &["mean", "sd"], &["low", "high"]),
    ("lognormal", &["median", "sigma"], &[]),
    ("triangular", &["low", "mode", "high"], &[]),
];

impl UncertainSpec {
    fn get(&self, name: &str) -> Option<f64> {
        match name {
            "low" => self.low,
            "high" => self.high,
            "mean" => self.mean,
            "sd" => self.sd,
            "median" => self.median,
            "sigma" => self.sigma,
            "mode" => self.mode,
            _ => unreachable!("a parameter of PARAMETERS"),
        }
    }

    /// The distribution, or what is wrong with the entry: an unknown `dist`,
    /// a missing or extra parameter, a value that is not finite, an empty
    /// range or a scale that is not positive.
    pub fn distribution(&self) -> Result<Distribution, DistError> {
        let fail = |m: String| Err(DistError(format!("{} ({}): {m}", self.key, self.dist)));
        let Some(&(_, required, optional)) = PARAMETERS.iter().find(|p| p.0 == self.dist) else {
            let names: Vec<&str> = PARAMETERS.iter().map(|p| p.0).collect();
            return Err(DistError(format!(
                "{}: unknown dist `{}` (one of {})",
                self.key,
                self.dist,
                names.join(", ")
            )));
        };
        for name in ["low", "high", "mean", "sd", "median", "sigma", "mode"] {
            let given = self.get(name);
            if given.is_some() && !required.contains(&name) && !optional.contains(&name) {
                return fail(format!("`{name}` is not a parameter of {}", self.dist));
            }
            if required.contains(&name) && given.is_none() {
                return fail(format!("needs `{name}`"));
            }
            if given.is_some_and(|v| !v.is_finite()) {
                return fail(format!("`{name}` must be finite"));
            }
        }
        let v = |name| self.get(name).expect("checked above");
        let d = match self.dist.as_str() {
            "uniform" => Distribution::Uniform {
                low: v("low"),
                high: v("high"),
            },
            "normal" => Distribution::Normal {
                mean: v("mean"),
                sd: v("sd"),
                low: self.low.unwrap_or(f64::NEG_INFINITY),
                high: self.high.unwrap_or(f64::INFINITY),
            },
            "lognormal" => Distribution::LogNormal {
                median: v("median"),
                sigma: v("sigma"),
            },
            _ => Distribution::Triangular {
                low: v("low"),
                mode: v("mode"),
                high: v("high"),
            },
        };
        match d {
            Distribution::Uniform { low, high } if low >= high => {
                fail(format!("low {low} must be below high {high}"))
            }
            Distribution::Normal { sd, .. } if sd <= 0.0 => fail(format!("sd {sd} must be > 0")),
            Distribution::Normal { low, high, .. } if low >= high => {
                fail(format!("low {low} must be below high {high}"))
            }
            Distribution::LogNormal { median, sigma } if median <= 0.0 || sigma <= 0.0 => {
                fail(format!("median {median} and sigma {sigma} must be > 0"))
            }
            Distribution::Triangular { low, mode, high }
                if !(low <= mode && mode <= high && low < high) =>
            {
                fail(format!(
                    "needs low ≤ mode ≤ high, low < high (got {low}, {mode}, {high})"
                ))
            }
            d => Ok(d),
        }
    }
}

fn standard() -> Normal {
    Normal::new(0.0, 1.0).expect("the standard normal")
}

impl Distribution {
    /// The quantile F⁻¹(u), u ∈ (0, 1).
    pub fn quantile(&self, u: f64) -> f64 {
        match *self {
            // low + u·(high − low)
            Distribution::Uniform { low, high } => low + u * (high - low),
            // Truncated: F⁻¹(Φ(a) + u·(Φ(b) − Φ(a))), a, b the standardised bounds.
            Distribution::Normal {
                mean,
                sd,
                low,
                high,
            } => {
                let n = standard();
                let (pa, pb) = (n.cdf((low - mean) / sd), n.cdf((high - mean) / sd));
                let x = mean + sd * n.inverse_cdf(pa + u * (pb - pa));
                x.clamp(low, high)
            }
            // median · e^(σ Φ⁻¹(u))
            Distribution::LogNormal { median, sigma } => {
                median * (sigma * standard().inverse_cdf(u)).exp()
            }
            // F(x) = (x − a)²/((b − a)(c − a)) below the mode c, so
            // x = a + √(u (b − a)(c − a)) for u ≤ (c − a)/(b − a), else
            // x = b − √((1 − u)(b − a)(b − c)).
            Distribution::Triangular { low, mode, high } => {
                let split = (mode - low) / (high - low);
                if u <= split {
                    low + (u * (high - low) * (mode - low)).sqrt()
                } else {
                    high - ((1.0 - u) * (high - low) * (high - mode)).sqrt()
                }
            }
        }
    }

    /// The median, F⁻¹(1/2): the value of the nominal model.
    pub fn median(&self) -> f64 {
        self.quantile(0.5)
    }

    /// The CDF F(x), for the tests of the quantiles and the draws' marginals.
    #[cfg(test)]
    fn cdf(&self, x: f64) -> f64 {
        match *self {
            Distribution::Uniform { low, high } => ((x - low) / (high - low)).clamp(0.0, 1.0),
            Distribution::Normal {
                mean,
                sd,
                low,
                high,
            } => {
                let n = standard();
                let (pa, pb) = (n.cdf((low - mean) / sd), n.cdf((high - mean) / sd));
                ((n.cdf((x.clamp(low, high) - mean) / sd) - pa) / (pb - pa)).clamp(0.0, 1.0)
            }
            Distribution::LogNormal { median, sigma } => {
                if x <= 0.0 {
                    0.0
                } else {
                    standard().cdf((x / median).ln() / sigma)
                }
            }
            Distribution::Triangular { low, mode, high } => {
                if x <= low {
                    0.0
                } else if x <= mode {
                    (x - low).powi(2) / ((high - low) * (mode - low))
                } else if x < high {
                    1.0 - (high - x).powi(2) / ((high - low) * (high - mode))
                } else {
                    1.0
                }
            }
        }
    }
}

/// M points u ∈ (0, 1)^d of an Owen-scrambled Sobol' sequence (`seed`): the
/// 24-bit values of `sobol_burley` moved to the middle of their cells, so
/// that no u is 0 (where a normal quantile is −∞).
pub fn unit_draws(d: usize, m: usize, seed: u32) -> Vec<Vec<f64>> {
    const CELL: f64 = 1.0 / (1u32 << 24) as f64;
    (0..m as u32)
        .map(|s| {
            (0..d as u32)
                .map(|k| f64::from(sobol_burley::sample(s, k, seed)) + 0.5 * CELL)
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(key: &str, dist: &str) -> UncertainSpec {
        UncertainSpec {
            key: key.into(),
            dist: dist.into(),
            low: None,
            high: None,
            mean: None,
            sd: None,
            median: None,
            sigma: None,
            mode: None,
            times: None,
        }
    }

    #[test]
    fn quantiles_of_known_distributions() {
        let u = Distribution::Uniform {
            low: 0.07,
            high: 0.09,
        };
        assert!((u.quantile(0.25) - 0.075).abs() < 1e-15);
        let n = Distribution::Normal {
            mean: 1.2e6,
            sd: 4e4,
            low: f64::NEG_INFINITY,
            high: f64::INFINITY,
        };
        // Φ⁻¹(0.975) = 1.959963984540054.
        assert!((n.quantile(0.975) - (1.2e6 + 4e4 * 1.959_963_984_540_054)).abs() < 1e-4);
        assert!((n.median() - 1.2e6).abs() < 1e-6);
        let ln = Distribution::LogNormal {
            median: 0.2,
            sigma: 0.1,
        };
        assert!((ln.median() - 0.2).abs() < 1e-15);
        assert!((ln.quantile(0.975) - 0.2 * (0.1f64 * 1.959_963_984_540_054).exp()).abs() < 1e-9);
        let t = Distribution::Triangular {
            low: 0.0,
            mode: 1.0,
            high: 4.0,
        };
        // F(1) = 1/4 at the mode; F(x) = 1 − (4 − x)²/12 above it.
        assert!((t.quantile(0.25) - 1.0).abs() < 1e-15);
        assert!((t.quantile(1.0 - 4.0 / 12.0) - 2.0).abs() < 1e-12);
        for d in [u, n, ln, t] {
            for p in [0.01, 0.3, 0.5, 0.9, 0.999] {
                assert!((d.cdf(d.quantile(p)) - p).abs() < 1e-9, "{d:?} at {p}");
            }
        }
    }

    #[test]
    fn truncation_keeps_draws_inside_and_renormalises() {
        let d = Distribution::Normal {
            mean: 1.2e6,
            sd: 4e4,
            low: 1.15e6,
            high: 1.35e6,
        };
        let n = standard();
        let (pa, pb) = (n.cdf(-1.25), n.cdf(3.75));
        for p in [1e-9, 0.2, 0.5, 0.8, 1.0 - 1e-9] {
            let x = d.quantile(p);
            assert!((1.15e6..=1.35e6).contains(&x));
            // The truncated CDF at x: (Φ(z) − Φ(a))/(Φ(b) − Φ(a)).
            let z = (x - 1.2e6) / 4e4;
            assert!(((n.cdf(z) - pa) / (pb - pa) - p).abs() < 1e-8);
        }
    }

    /// The Kolmogorov–Smirnov statistic of 1,024 scrambled Sobol' draws
    /// through each quantile: a QMC sample's discrepancy is O(log M / M),
    /// far below the 1.36/√M ≈ 0.042 a random sample passes at 5 %; 0.01
    /// holds with a margin.
    #[test]
    fn draws_have_their_marginals() {
        let u = unit_draws(4, 1024, 7);
        assert!(u.iter().flatten().all(|&v| v > 0.0 && v < 1.0));
        let dists = [
            Distribution::Uniform {
                low: 0.07,
                high: 0.09,
            },
            Distribution::Normal {
                mean: 1.2e6,
                sd: 4e4,
                low: 1.05e6,
                high: 1.35e6,
            },
            Distribution::LogNormal {
                median: 0.3,
                sigma: 0.2,
            },
            Distribution::Triangular {
                low: 1.0,
                mode: 1.1,
                high: 1.3,
            },
        ];
        for (k, d) in dists.iter().enumerate() {
            let mut x: Vec<f64> = u.iter().map(|row| d.quantile(row[k])).collect();
            x.sort_by(f64::total_cmp);
            let m = x.len() as f64;
            let ks = x
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    let f = d.cdf(v);
                    (f - i as f64 / m).abs().max((f - (i + 1) as f64 / m).abs())
                })
                .fold(0.0, f64::max);
            assert!(ks < 0.01, "{d:?}: KS {ks}");
        }
        assert_eq!(unit_draws(4, 16, 7), unit_draws(4, 16, 7));
        assert_ne!(unit_draws(4, 16, 7), unit_draws(4, 16, 8));
    }

    #[test]
    fn bad_entries_are_named() {
        let mut s = spec("clutch.mu_dynamic", "gaussian");
        assert!(
            s.distribution()
                .unwrap_err()
                .0
                .contains("unknown dist `gaussian`")
        );
        s.dist = "normal".into();
        s.mean = Some(0.08);
        let e = s.distribution().unwrap_err().0;
        assert!(e.contains("clutch.mu_dynamic (normal): needs `sd`"), "{e}");
        s.sd = Some(0.0);
        assert!(s.distribution().unwrap_err().0.contains("sd 0 must be > 0"));
        s.sd = Some(0.01);
        s.mode = Some(0.08);
        let e = s.distribution().unwrap_err().0;
        assert!(e.contains("`mode` is not a parameter of normal"), "{e}");
        let mut t = spec("engine.lag", "triangular");
        (t.low, t.mode, t.high) = (Some(0.2), Some(0.1), Some(0.3));
        assert!(
            t.distribution()
                .unwrap_err()
                .0
                .contains("low ≤ mode ≤ high")
        );
        t.mode = Some(0.25);
        assert!(t.distribution().is_ok());
    }
}
