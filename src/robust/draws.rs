//! A sweep's `[[uncertain]]` parameters, `jitter_sd` factors and `[robust]`
//! table, validated into the M draws every design point shares (common
//! random numbers): each draw's uncertain values and factor offsets, from one
//! scrambled Sobol' point per draw.

use serde::Deserialize;
use statrs::distribution::{ContinuousCDF, Normal};

use super::dist::{Distribution, UncertainSpec, unit_draws};
use super::stats::{DEFAULT, Statistic};
use crate::model::{GRID_KEYS, ParamError, Params, Value};

/// `[robust]` as written.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobustSpec {
    /// M: draws per design point.
    pub samples: usize,
    #[serde(default)]
    pub seed: u32,
    #[serde(default)]
    pub statistics: Option<Vec<String>>,
}

/// One uncertain parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Uncertain {
    pub key: String,
    pub dist: Distribution,
    /// The earlier entry whose value the drawn one multiplies (`times`).
    pub times: Option<usize>,
}

impl Uncertain {
    /// The key's value at unit draw u, given the values of the earlier keys.
    fn value(&self, u: f64, earlier: &[f64]) -> f64 {
        self.dist.quantile(u) * self.times.map_or(1.0, |j| earlier[j])
    }
}

/// A factor whose value every draw moves by N(0, sd²), clipped to its bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct Jitter {
    /// The factor's index.
    pub factor: usize,
    pub sd: f64,
    pub low: f64,
    pub high: f64,
}

/// What a factor is, as far as the draws need: its key, bounds and jitter.
pub struct FactorInfo<'a> {
    pub name: &'a str,
    pub key: &'a str,
    pub low: f64,
    pub high: f64,
    pub jitter_sd: Option<f64>,
}

/// The validated robust design of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Robust {
    pub uncertain: Vec<Uncertain>,
    pub jitter: Vec<Jitter>,
    pub samples: usize,
    pub seed: u32,
    /// The statistics of the per-point file, by name.
    pub statistics: Vec<(String, Statistic)>,
    /// Per draw: the uncertain values (in `uncertain` order), then the jitter
    /// offsets (in `jitter` order), in actual units.
    pub draws: Vec<Vec<f64>>,
}

/// Why a robust design is refused.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum RobustError {
    #[error("[[uncertain]] or jitter_sd without [robust]: say how many samples (`samples = 256`)")]
    NoRobust,
    #[error("[robust] without [[uncertain]] or a factor's jitter_sd: nothing is uncertain")]
    NothingUncertain,
    #[error("[robust]: `samples` = 0: at least 1")]
    NoSamples,
    #[error(
        "[robust]: statistic `{0}`: expected mean, sd, min, max or pNN (p05, p95), each once (mean_se is always written)"
    )]
    Statistic(String),
    #[error("[[uncertain]] {index}: {message}")]
    Entry { index: usize, message: String },
    #[error("[[uncertain]] {index}: `{key}` is {why}")]
    Key {
        index: usize,
        key: String,
        why: &'static str,
    },
    #[error("factor `{factor}`: jitter_sd = {sd} must be finite and > 0")]
    Jitter { factor: String, sd: f64 },
    /// A drawn parameter set that breaks MODEL.md §1.
    #[error("draw {draw} ({values}): {error}")]
    Draw {
        draw: usize,
        values: String,
        error: ParamError,
    },
}

impl Robust {
    /// The robust design of a sweep, or None where it has none. Each draw is
    /// applied to `base` and validated (MODEL.md §1), so that a draw that
    /// breaks μ_s ≥ μ_d stops the sweep before it starts, named.
    pub fn new(
        uncertain: &[UncertainSpec],
        robust: Option<&RobustSpec>,
        factors: &[FactorInfo],
        base: &Params,
    ) -> Result<Option<Robust>, RobustError> {
        let jitter = factors
            .iter()
            .enumerate()
            .filter_map(|(i, f)| f.jitter_sd.map(|sd| (i, f, sd)))
            .map(|(factor, f, sd)| {
                if sd.is_finite() && sd > 0.0 {
                    Ok(Jitter {
                        factor,
                        sd,
                        low: f.low,
                        high: f.high,
                    })
                } else {
                    Err(RobustError::Jitter {
                        factor: f.name.to_string(),
                        sd,
                    })
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        let Some(spec) = robust else {
            if uncertain.is_empty() && jitter.is_empty() {
                return Ok(None);
            }
            return Err(RobustError::NoRobust);
        };
        if uncertain.is_empty() && jitter.is_empty() {
            return Err(RobustError::NothingUncertain);
        }
        if spec.samples == 0 {
            return Err(RobustError::NoSamples);
        }
        let mut list: Vec<Uncertain> = Vec::new();
        for (i, u) in uncertain.iter().enumerate() {
            let index = i + 1;
            let refuse = |why| RobustError::Key {
                index,
                key: u.key.clone(),
                why,
            };
            if GRID_KEYS.contains(&u.key.as_str()) {
                return Err(refuse("the grid, which every run of a batch shares"));
            }
            if factors.iter().any(|f| f.key == u.key) {
                return Err(refuse(
                    "a factor's key (give the factor a jitter_sd instead)",
                ));
            }
            if list.iter().any(|l| l.key == u.key) {
                return Err(refuse("listed twice"));
            }
            let dist = u.distribution().map_err(|e| RobustError::Entry {
                index,
                message: e.0,
            })?;
            // An unknown key, named with the nearest known one.
            let mut probe = base.clone();
            probe
                .set(&u.key, Value::Number(dist.median()))
                .map_err(|e| RobustError::Entry {
                    index,
                    message: e.to_string(),
                })?;
            let times = match &u.times {
                None => None,
                Some(t) => Some(list.iter().position(|l| l.key == *t).ok_or_else(|| {
                    RobustError::Entry {
                        index,
                        message: format!("times = `{t}`: not an earlier [[uncertain]] key"),
                    }
                })?),
            };
            list.push(Uncertain {
                key: u.key.clone(),
                dist,
                times,
            });
        }
        let names = spec
            .statistics
            .clone()
            .unwrap_or_else(|| DEFAULT.iter().map(|s| s.to_string()).collect());
        let statistics = names
            .into_iter()
            .map(|n| {
                Statistic::parse(&n)
                    .filter(|&s| s != Statistic::MeanSe)
                    .map(|s| (n.clone(), s))
                    .ok_or(RobustError::Statistic(n))
            })
            .collect::<Result<Vec<(String, Statistic)>, _>>()?;
        if let Some(twice) = statistics
            .iter()
            .enumerate()
            .find(|(i, (_, s))| statistics[..*i].iter().any(|(_, t)| t == s))
        {
            return Err(RobustError::Statistic(twice.1.0.clone()));
        }
        let mut out = Robust {
            uncertain: list,
            jitter,
            samples: 0,
            seed: 0,
            statistics,
            draws: Vec::new(),
        };
        out.redraw(spec.samples, spec.seed, base)?;
        Ok(Some(out))
    }

    /// The same design with M = `samples` fresh draws from `seed` (each
    /// validated on `base`), e.g. to check an optimum on draws it was not
    /// chosen on.
    pub fn redrawn(&self, samples: usize, seed: u32, base: &Params) -> Result<Robust, RobustError> {
        let mut out = self.clone();
        out.redraw(samples, seed, base)?;
        Ok(out)
    }

    /// Draws M = `samples` points from `seed`: each scrambled Sobol' point's
    /// coordinates through the uncertain keys' inverse CDFs (a `times` key
    /// multiplied by its factor's value) and N(0, sd²) for the jitters; each
    /// draw applied to `base` and validated (MODEL.md §1).
    fn redraw(&mut self, samples: usize, seed: u32, base: &Params) -> Result<(), RobustError> {
        let standard = Normal::new(0.0, 1.0).expect("the standard normal");
        let k = self.uncertain.len();
        let d = k + self.jitter.len();
        self.draws = unit_draws(d, samples, seed)
            .into_iter()
            .map(|u| {
                let mut v: Vec<f64> = Vec::with_capacity(d);
                for (l, &p) in self.uncertain.iter().zip(&u) {
                    let x = l.value(p, &v);
                    v.push(x);
                }
                let offsets = self.jitter.iter().zip(&u[k..]);
                v.extend(offsets.map(|(j, &p)| j.sd * standard.inverse_cdf(p)));
                v
            })
            .collect();
        self.samples = samples;
        self.seed = seed;
        for draw in 0..samples {
            let mut p = base.clone();
            self.apply(draw, &mut p)
                .and_then(|()| p.validate().map(|_| ()))
                .map_err(|error| RobustError::Draw {
                    draw,
                    values: self.describe(draw),
                    error,
                })?;
        }
        Ok(())
    }

    /// The nominal model's uncertain values: every key at its median (a
    /// `times` key at its median times its factor's nominal value).
    pub fn nominal(&self) -> Vec<f64> {
        let mut v = Vec::new();
        for l in &self.uncertain {
            let x = l.value(0.5, &v);
            v.push(x);
        }
        v
    }

    /// Sets the uncertain keys of `p` to `values` (in `uncertain` order).
    pub fn set(&self, values: &[f64], p: &mut Params) -> Result<(), ParamError> {
        for (u, &x) in self.uncertain.iter().zip(values) {
            p.set(&u.key, Value::Number(x))?;
        }
        Ok(())
    }

    /// Sets draw `draw`'s uncertain values in `p`.
    pub fn apply(&self, draw: usize, p: &mut Params) -> Result<(), ParamError> {
        self.set(self.values(draw), p)
    }

    /// A design point moved by draw `draw`'s jitter, each factor clipped to
    /// [low, high].
    pub fn jittered(&self, draw: usize, point: &[f64]) -> Vec<f64> {
        let mut x = point.to_vec();
        let offsets = &self.draws[draw][self.uncertain.len()..];
        for (j, &o) in self.jitter.iter().zip(offsets) {
            x[j.factor] = (x[j.factor] + o).clamp(j.low, j.high);
        }
        x
    }

    /// Draw `draw`'s uncertain values, in `uncertain` order.
    pub fn values(&self, draw: usize) -> &[f64] {
        &self.draws[draw][..self.uncertain.len()]
    }

    /// `key = value, …` of one draw (for messages).
    pub fn describe(&self, draw: usize) -> String {
        self.uncertain
            .iter()
            .zip(&self.draws[draw])
            .map(|(u, x)| format!("{} = {x}", u.key))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(key: &str, text: &str) -> UncertainSpec {
        toml::from_str(&format!("key = \"{key}\"\n{text}")).unwrap()
    }

    fn spec(samples: usize) -> RobustSpec {
        RobustSpec {
            samples,
            seed: 7,
            statistics: None,
        }
    }

    fn factor(key: &str, jitter_sd: Option<f64>) -> FactorInfo<'_> {
        FactorInfo {
            name: "tha",
            key,
            low: 15.0,
            high: 18.0,
            jitter_sd,
        }
    }

    #[test]
    fn the_same_draws_for_the_same_seed_and_every_point() {
        let mu = entry(
            "clutch.mu_dynamic",
            "dist = \"uniform\"\nlow = 0.07\nhigh = 0.09",
        );
        let f = [factor("schedule.up.fue2.start", Some(0.02))];
        let base = Params::default();
        let r = Robust::new(std::slice::from_ref(&mu), Some(&spec(64)), &f, &base)
            .unwrap()
            .unwrap();
        assert_eq!(r.draws.len(), 64);
        assert!(r.draws.iter().all(|d| (0.07..=0.09).contains(&d[0])));
        let again = Robust::new(&[mu], Some(&spec(64)), &f, &base)
            .unwrap()
            .unwrap();
        assert_eq!(r, again);
        // Jitter moves a point and clips at the bounds.
        let near_top = r.jittered(0, &[17.999]);
        assert!((15.0..=18.0).contains(&near_top[0]));
        let names: Vec<&str> = r.statistics.iter().map(|s| s.0.as_str()).collect();
        assert_eq!(names, DEFAULT);
    }

    #[test]
    fn refusals_name_the_entry() {
        let base = Params::default();
        let f = [factor("schedule.up.fue2.start", None)];
        let mu = entry(
            "clutch.mu_dynamic",
            "dist = \"uniform\"\nlow = 0.07\nhigh = 0.09",
        );
        assert_eq!(
            Robust::new(std::slice::from_ref(&mu), None, &f, &base),
            Err(RobustError::NoRobust)
        );
        assert_eq!(Robust::new(&[], None, &f, &base), Ok(None));
        assert_eq!(
            Robust::new(&[], Some(&spec(8)), &f, &base),
            Err(RobustError::NothingUncertain)
        );
        let as_factor = entry(
            "schedule.up.fue2.start",
            "dist = \"uniform\"\nlow = 15\nhigh = 16",
        );
        let e = Robust::new(&[as_factor], Some(&spec(8)), &f, &base).unwrap_err();
        assert!(e.to_string().contains("a factor's key"), "{e}");
        let dt = entry("sim.dt", "dist = \"uniform\"\nlow = 1e-3\nhigh = 2e-3");
        let e = Robust::new(&[dt], Some(&spec(8)), &f, &base).unwrap_err();
        assert!(
            e.to_string()
                .contains("[[uncertain]] 1: `sim.dt` is the grid"),
            "{e}"
        );
        let typo = entry(
            "clutch.mu_dynamc",
            "dist = \"uniform\"\nlow = 0.07\nhigh = 0.09",
        );
        let e = Robust::new(&[typo], Some(&spec(8)), &f, &base).unwrap_err();
        assert!(e.to_string().contains("clutch.mu_dynamic"), "{e}");
        let bad = RobustSpec {
            statistics: Some(vec!["p5".into()]),
            ..spec(8)
        };
        assert_eq!(
            Robust::new(&[mu], Some(&bad), &f, &base),
            Err(RobustError::Statistic("p5".into()))
        );
    }

    /// μ_d drawn above the default μ_s breaks μ_s ≥ μ_d (MODEL.md §1): the
    /// first such draw is named, with its values.
    #[test]
    fn a_draw_that_breaks_the_model_is_named() {
        let base = Params::default();
        let mu_s = base.get("clutch.mu_static").unwrap();
        let mu = entry(
            "clutch.mu_dynamic",
            &format!(
                "dist = \"uniform\"\nlow = {}\nhigh = {}",
                mu_s * 0.5,
                mu_s * 1.5
            ),
        );
        let e = Robust::new(&[mu], Some(&spec(16)), &[], &base).unwrap_err();
        let RobustError::Draw { values, .. } = &e else {
            panic!("{e}")
        };
        assert!(values.starts_with("clutch.mu_dynamic = "), "{e}");
    }
}
