//! `FILE.csv.meta.json`: what a results file came from and how it was
//! computed. One serde type, written by `run`, `merge` and a robust sweep's
//! per-point file and read by everything that reads results back (resume,
//! merge, status, fit's factor coding, the report), so a renamed or missing
//! key is an error naming the file and the key, never a silent 0 or "?".

use std::path::Path;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::SweepPlan;
use super::shard::Shard;
use crate::metrics::Precision;
use crate::model::{Params, SCALAR_KEYS};
use crate::results::{AtomicFile, sidecar};
use crate::robust::dist::Distribution;

/// The sweep file a results file ran: its name and the hash of its text.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpecId {
    pub name: String,
    pub hash: String,
}

/// A factor as the design coded it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FactorRange {
    pub name: String,
    pub key: String,
    pub low: f64,
    pub high: f64,
}

/// A robust sweep's per-point file: how its statistics were made.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointsMeta {
    /// The runs it summarises.
    pub samples_file: String,
    pub points: usize,
    pub samples_per_point: usize,
    pub seed: u32,
    pub draws: String,
    pub quantiles: String,
    pub statistics_over: String,
    pub uncertain: Vec<UncertainMeta>,
    pub jitter: Vec<JitterMeta>,
    pub statistics: Vec<String>,
}

/// One uncertain parameter of a robust sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UncertainMeta {
    pub key: String,
    /// Its distribution, tagged by `kind` (`{"kind": "normal", "mean": …}`).
    pub dist: Distribution,
    /// The key it multiplies, where it is a factor on another.
    pub times: Option<String>,
}

/// The jitter of one factor's setting in a robust sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JitterMeta {
    pub factor: String,
    pub sd: f64,
}

/// The meta file of one results file (a sweep's, a shard's part, a merge's,
/// or a robust sweep's per-point file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    pub spec: SpecId,
    /// The design's kind (`bbd`, `grid`, …).
    pub design: String,
    pub factors: Vec<FactorRange>,
    /// Every key of the base parameter set.
    pub model: serde_json::Map<String, serde_json::Value>,
    /// The runs of the whole plan.
    pub runs: usize,
    pub robust: bool,
    /// The rows of this file.
    pub rows: usize,
    /// The shard this file holds, `K/N`; none for a whole sweep or a merge.
    #[serde(with = "shard_text")]
    pub shard: Option<Shard>,
    pub backend: String,
    pub adapter: String,
    pub precision: Precision,
    pub dt: f64,
    pub t_end: f64,
    pub steps_per_run: usize,
    /// The shiftsweep version that wrote it.
    pub version: String,
    /// Wall time over every call that computed rows of it, s.
    pub wall_time_s: f64,
    /// Rows computed by the last call (fewer than `rows` after a resume).
    pub computed_runs: usize,
    pub runs_per_s: f64,
    pub steps_per_s: f64,
    /// The parts a merge joined.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub merged_from: Option<Vec<String>>,
    /// A robust sweep's per-point file: how its statistics were made, an
    /// object of its own (`"per_point": {…}`), so that one lacking a key is
    /// refused by that key's name, not read as a plain sweep's meta.
    #[serde(rename = "per_point", default, skip_serializing_if = "Option::is_none")]
    pub points: Option<PointsMeta>,
}

/// A meta file that cannot be read: missing, not JSON, or not one of ours
/// (an old or foreign file lacking a key, or with a key of the wrong type).
#[derive(Debug, Error)]
#[error("{path}: {message}")]
pub struct MetaError {
    pub path: String,
    pub message: String,
}

/// Every key of a parameter set, for the meta file.
pub fn params_json(p: &Params) -> serde_json::Map<String, serde_json::Value> {
    let mut m = serde_json::Map::new();
    for (k, _, _) in SCALAR_KEYS {
        m.insert(k.to_string(), p.get(k).expect("listed key").into());
    }
    m.insert("windows.up".into(), serde_json::json!(p.window_up));
    m.insert("windows.down".into(), serde_json::json!(p.window_down));
    m
}

impl Meta {
    /// The meta of `rows` rows of `plan` (its shard `shard`), computed by a
    /// backend named `backend` on `adapter` in `precision`; the timing fields
    /// are zero, for the caller to set.
    pub fn of(
        plan: &SweepPlan,
        rows: usize,
        shard: Option<Shard>,
        backend: (&str, String, Precision),
    ) -> Meta {
        let p = &plan.base;
        Meta {
            spec: SpecId {
                name: plan.name.clone(),
                hash: plan.hash.clone(),
            },
            design: plan.design.kind().name().to_string(),
            factors: plan
                .factors
                .iter()
                .map(|f| FactorRange {
                    name: f.name.clone(),
                    key: f.key.clone(),
                    low: f.low,
                    high: f.high,
                })
                .collect(),
            model: params_json(p),
            runs: plan.runs(),
            robust: plan.robust.is_some(),
            rows,
            shard,
            backend: backend.0.to_string(),
            adapter: backend.1,
            precision: backend.2,
            dt: p.dt,
            t_end: p.t_end,
            steps_per_run: p.steps(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            wall_time_s: 0.0,
            computed_runs: 0,
            runs_per_s: 0.0,
            steps_per_s: 0.0,
            merged_from: None,
            points: None,
        }
    }

    /// The meta file of the results file `out` (`out.meta.json`).
    pub fn read(out: &Path) -> Result<Meta, MetaError> {
        let path = sidecar(out, ".meta.json");
        let shown = path.display().to_string();
        let bytes = std::fs::read(&path).map_err(|e| MetaError {
            path: shown.clone(),
            message: e.to_string(),
        })?;
        serde_json::from_slice(&bytes).map_err(|e| MetaError {
            path: shown,
            message: format!("not a shiftsweep meta file: {e}"),
        })
    }

    /// The file's text: pretty JSON and a newline.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut bytes = serde_json::to_vec_pretty(self).expect("a meta serialises");
        bytes.push(b'\n');
        bytes
    }

    /// An atomic file holding it, beside `out`, for the caller to commit
    /// (after the results file it describes is in place).
    pub fn create(&self, out: &Path) -> std::io::Result<AtomicFile> {
        let mut f = AtomicFile::create(&sidecar(out, ".meta.json"))?;
        std::io::Write::write_all(f.writer(), &self.to_bytes())?;
        Ok(f)
    }
}

/// `Option<Shard>` as its text `K/N`, or null.
mod shard_text {
    use serde::{Deserialize, Deserializer, Serializer};

    use super::Shard;

    pub fn serialize<S: Serializer>(shard: &Option<Shard>, s: S) -> Result<S::Ok, S::Error> {
        match shard {
            Some(shard) => s.collect_str(shard),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Shard>, D::Error> {
        Option::<String>::deserialize(d)?
            .map(|text| text.parse().map_err(serde::de::Error::custom))
            .transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Meta {
        let plan = crate::sweep::shipped::paper().remove(0);
        let mut m = Meta::of(
            &plan,
            17,
            Some(Shard::new(1, 4).unwrap()),
            ("cpu", "x86-64 avx512".into(), Precision::F32),
        );
        m.wall_time_s = 1.5;
        m
    }

    #[test]
    fn a_meta_reads_back_as_written() {
        let m = sample();
        let text = String::from_utf8(m.to_bytes()).unwrap();
        assert!(text.contains("\"shard\": \"1/4\""), "{text}");
        assert!(text.contains("\"precision\": \"f32\""), "{text}");
        assert!(!text.contains("merged_from") && !text.contains("samples_file"));
        let back: Meta = serde_json::from_str(&text).unwrap();
        assert_eq!(back, m);
    }

    /// A per-point meta reads back as written, its distributions by kind;
    /// one whose per-point part lacks a key, or names a distribution that
    /// does not exist, is refused by that name.
    #[test]
    fn a_per_point_meta_reads_back_and_fails_by_name() {
        let mut m = sample();
        m.points = Some(PointsMeta {
            samples_file: "r.samples.csv".into(),
            points: 4,
            samples_per_point: 8,
            seed: 7,
            draws: "d".into(),
            quantiles: "q".into(),
            statistics_over: "s".into(),
            uncertain: vec![UncertainMeta {
                key: "clutch.mu_dynamic".into(),
                dist: Distribution::Normal {
                    mean: 0.08,
                    sd: 0.004,
                    low: f64::NEG_INFINITY,
                    high: 0.1,
                },
                times: None,
            }],
            jitter: vec![],
            statistics: vec!["mean".into()],
        });
        let text = String::from_utf8(m.to_bytes()).unwrap();
        assert!(text.contains("\"kind\": \"normal\""), "{text}");
        let back: Meta = serde_json::from_str(&text).unwrap();
        assert_eq!(back, m);
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("r.csv");
        let meta = sidecar(&out, ".meta.json");
        let mut v = serde_json::to_value(&m).unwrap();
        v["per_point"].as_object_mut().unwrap().remove("seed");
        std::fs::write(&meta, v.to_string()).unwrap();
        let e = Meta::read(&out).unwrap_err().to_string();
        assert!(e.contains("r.csv.meta.json") && e.contains("`seed`"), "{e}");
        std::fs::write(&meta, text.replace("\"normal\"", "\"gaussian\"")).unwrap();
        let e = Meta::read(&out).unwrap_err().to_string();
        assert!(e.contains("`gaussian`") && e.contains("`normal`"), "{e}");
    }

    #[test]
    fn an_old_or_foreign_meta_is_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("r.csv");
        let meta = sidecar(&out, ".meta.json");
        let mut v = serde_json::to_value(sample()).unwrap();
        v.as_object_mut().unwrap().remove("steps_per_s");
        std::fs::write(&meta, v.to_string()).unwrap();
        let e = Meta::read(&out).unwrap_err().to_string();
        assert!(
            e.contains("r.csv.meta.json") && e.contains("steps_per_s"),
            "{e}"
        );
        std::fs::write(&meta, r#"{"name": "other tool", "rows": "many"}"#).unwrap();
        let e = Meta::read(&out).unwrap_err().to_string();
        assert!(
            e.contains("r.csv.meta.json: not a shiftsweep meta file"),
            "{e}"
        );
    }

    #[test]
    fn a_finished_file_with_a_foreign_meta_stands_as_unreadable() {
        use crate::sweep::run::{Progress, progress};
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("r.csv");
        std::fs::write(&out, "run,status\n").unwrap();
        std::fs::write(sidecar(&out, ".meta.json"), "{}").unwrap();
        match progress(&out) {
            Progress::Unreadable(why) => assert!(why.contains("r.csv.meta.json"), "{why}"),
            other => panic!("{other:?}"),
        }
        std::fs::write(sidecar(&out, ".meta.json"), sample().to_bytes()).unwrap();
        assert!(matches!(
            progress(&out),
            Progress::Complete { rows: 17, .. }
        ));
    }
}
