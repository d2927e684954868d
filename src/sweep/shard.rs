//! Shards: `--shard K/N` holds the runs with run % N == K (in plan order), and
//! `--shard auto` reads K and N from a job array's environment: Slurm's
//! (`SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_MIN`, `SLURM_ARRAY_TASK_STEP`,
//! `SLURM_ARRAY_TASK_COUNT`) or a Kubernetes Indexed Job's
//! (`JOB_COMPLETION_INDEX` with `SHIFTSWEEP_SHARDS`).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One shard of a sweep: the runs with run % n == k.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    /// K/N with 0 ≤ K < N, else why not.
    pub fn new(k: usize, n: usize) -> Result<Shard, String> {
        if n == 0 || k >= n {
            return Err(format!("{k}/{n}: expected K/N with 0 ≤ K < N"));
        }
        Ok(Shard { k, n })
    }

    /// The shard a job array's task is, from its environment (`var` looks a
    /// variable up): Slurm's array variables first, then a Kubernetes
    /// Indexed Job's completion index with `SHIFTSWEEP_SHARDS`.
    ///
    /// Slurm numbers the tasks of `--array=MIN-MAX:STEP` MIN, MIN+STEP, …, so
    /// K = (SLURM_ARRAY_TASK_ID − MIN) / STEP and N = SLURM_ARRAY_TASK_COUNT.
    pub fn from_env(var: impl Fn(&str) -> Option<String>) -> Result<Shard, ShardEnvError> {
        let number = |name: &str| -> Result<Option<usize>, ShardEnvError> {
            match var(name).filter(|v| !v.trim().is_empty()) {
                None => Ok(None),
                Some(v) => v.trim().parse().map(Some).map_err(|_| ShardEnvError::Bad {
                    variable: name.to_string(),
                    value: v,
                    why: "not a whole number".into(),
                }),
            }
        };
        let bad = |variable: &str, value: usize, why: String| ShardEnvError::Bad {
            variable: variable.into(),
            value: value.to_string(),
            why,
        };
        if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
            let need = |name: &str| {
                number(name)?.ok_or_else(|| ShardEnvError::Bad {
                    variable: name.into(),
                    value: String::new(),
                    why: "unset, while SLURM_ARRAY_TASK_ID is set".into(),
                })
            };
            let (min, count) = (
                need("SLURM_ARRAY_TASK_MIN")?,
                need("SLURM_ARRAY_TASK_COUNT")?,
            );
            let step = number("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
            if id < min || (id - min) % step != 0 {
                return Err(bad(
                    "SLURM_ARRAY_TASK_ID",
                    id,
                    format!("not one of the array's tasks {min}, {min}+{step}, …"),
                ));
            }
            return Shard::new((id - min) / step, count)
                .map_err(|why| bad("SLURM_ARRAY_TASK_COUNT", count, why));
        }
        if let Some(index) = number("JOB_COMPLETION_INDEX")? {
            let n = number("SHIFTSWEEP_SHARDS")?.ok_or_else(|| ShardEnvError::Bad {
                variable: "SHIFTSWEEP_SHARDS".into(),
                value: String::new(),
                why: "unset, while JOB_COMPLETION_INDEX is set: set it to the Job's completions"
                    .into(),
            })?;
            return Shard::new(index, n).map_err(|why| bad("JOB_COMPLETION_INDEX", index, why));
        }
        Err(ShardEnvError::Unset)
    }

    /// The runs of a `total`-run plan this shard holds, in plan order.
    pub fn runs(self, total: usize) -> Vec<usize> {
        (self.k..total).step_by(self.n).collect()
    }
}

/// The runs of a `total`-run plan that `shard` holds (all without one).
pub fn shard_runs(total: usize, shard: Option<Shard>) -> Vec<usize> {
    match shard {
        None => (0..total).collect(),
        Some(s) => s.runs(total),
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("`{s}`: expected K/N with 0 ≤ K < N");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k = k.trim().parse().map_err(|_| bad())?;
        let n = n.trim().parse().map_err(|_| bad())?;
        Shard::new(k, n).map_err(|_| bad())
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// `--shard`: a fixed K/N, or `auto` (from the job array's environment).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShardArg {
    Fixed(Shard),
    Auto,
}

impl std::str::FromStr for ShardArg {
    type Err = String;
    fn from_str(s: &str) -> Result<ShardArg, String> {
        if s.trim() == "auto" {
            return Ok(ShardArg::Auto);
        }
        s.parse()
            .map(ShardArg::Fixed)
            .map_err(|e| format!("{e}, or `auto`"))
    }
}

impl ShardArg {
    /// The shard, reading the process's environment for `auto`.
    pub fn resolve(self) -> Result<Shard, ShardEnvError> {
        match self {
            ShardArg::Fixed(s) => Ok(s),
            ShardArg::Auto => Shard::from_env(|name| std::env::var(name).ok()),
        }
    }
}

/// Why `--shard auto` found no shard: bad input.
#[derive(Debug, Error, PartialEq)]
pub enum ShardEnvError {
    #[error(
        "--shard auto: no job array in the environment: set SLURM_ARRAY_TASK_ID \
         (with SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT; Slurm sets them in \
         an array task) or JOB_COMPLETION_INDEX with SHIFTSWEEP_SHARDS (a Kubernetes \
         Indexed Job)"
    )]
    Unset,
    #[error("--shard auto: {variable}=`{value}`: {why}")]
    Bad {
        variable: String,
        value: String,
        why: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name| {
            vars.iter()
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn slurm_array_variables_give_k_and_n() {
        let vars = [
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(Shard::from_env(env(&vars)), Ok(Shard { k: 2, n: 4 }));
        // --array=1-7:2 numbers its tasks 1, 3, 5, 7.
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(Shard::from_env(env(&stepped)), Ok(Shard { k: 2, n: 4 }));
        // Slurm's variables win over Kubernetes'.
        let both = [
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
            ("JOB_COMPLETION_INDEX", "1"),
            ("SHIFTSWEEP_SHARDS", "3"),
        ];
        assert_eq!(Shard::from_env(env(&both)), Ok(Shard { k: 0, n: 2 }));
    }

    #[test]
    fn indexed_job_variables_give_k_and_n() {
        let vars = [("JOB_COMPLETION_INDEX", "2"), ("SHIFTSWEEP_SHARDS", "3")];
        assert_eq!(Shard::from_env(env(&vars)), Ok(Shard { k: 2, n: 3 }));
    }

    #[test]
    fn missing_or_bad_variables_are_named() {
        assert_eq!(Shard::from_env(env(&[])), Err(ShardEnvError::Unset));
        let msg = |vars: &[(&str, &str)]| Shard::from_env(env(vars)).unwrap_err().to_string();
        assert!(msg(&[("JOB_COMPLETION_INDEX", "2")]).contains("SHIFTSWEEP_SHARDS"));
        assert!(
            msg(&[("JOB_COMPLETION_INDEX", "3"), ("SHIFTSWEEP_SHARDS", "3")])
                .contains("JOB_COMPLETION_INDEX")
        );
        assert!(
            msg(&[("SLURM_ARRAY_TASK_ID", "x")]).contains("SLURM_ARRAY_TASK_ID=`x`: not a whole")
        );
        assert!(
            msg(&[("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_MIN", "0")])
                .contains("SLURM_ARRAY_TASK_COUNT")
        );
    }

    #[test]
    fn shards_partition_the_runs() {
        let mut all: Vec<usize> = (0..3).flat_map(|k| Shard { k, n: 3 }.runs(10)).collect();
        all.sort();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        assert_eq!("auto".parse(), Ok(ShardArg::Auto));
        assert_eq!("1/4".parse(), Ok(ShardArg::Fixed(Shard { k: 1, n: 4 })));
        assert!("4/4".parse::<ShardArg>().is_err());
    }
}
