//! A sweep as a Slurm job array. [`Job::prepare`] writes the job folder
//! `FILE.csv.slurm/` ([`script`] writes its two batch scripts); [`submit`]
//! hands them to `sbatch`, the merge after the array (`afterok`); and
//! [`Job::standing`] reads where the parts stand for `status`.
//!
//! The folder holds `spec.toml` (a byte-for-byte copy of the sweep file:
//! every task runs the copy and checks its hash, so editing the original
//! while the job waits cannot mix two sweeps), `job.json` (this [`Job`]),
//! `array.sbatch`, `merge.sbatch`, the parts `part-K.csv` (with their
//! partial files and journals while they run) and `logs/`. Preparing the same
//! sweep with the same task count again keeps the parts, so a resubmission
//! resumes them; another sweep or task count is refused.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::results::{AtomicFile, sidecar};
use crate::sweep::SweepPlan;
use crate::sweep::parts::{Part, Standing};
use crate::sweep::shard::Shard;

pub mod script;

pub use script::Resources;

#[derive(Debug, Error)]
pub enum SlurmError {
    /// A request that cannot be a job: bad input (exit 2).
    #[error("{0}")]
    Input(String),
    /// `sbatch` refused or failed (exit 1); its own message follows.
    #[error("sbatch {script}: {message}")]
    Refused { script: String, message: String },
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> SlurmError + '_ {
    move |source| SlurmError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// `job.json`: what the job folder was prepared for.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Job {
    /// The sweep's name (from its file).
    pub name: String,
    /// The sweep file's hash; every task checks its copy against it.
    pub spec_hash: String,
    /// Runs in the whole plan.
    pub runs: usize,
    /// Array tasks: task K runs shard K/tasks.
    pub tasks: usize,
    /// The merged results file, absolute.
    pub out: PathBuf,
    /// The shiftsweep binary the tasks run, absolute.
    pub binary: PathBuf,
    /// Slurm's ids, once submitted.
    #[serde(default)]
    pub array_job: Option<String>,
    #[serde(default)]
    pub merge_job: Option<String>,
}

impl Job {
    /// The job folder of the results file `out`: `FILE.csv.slurm`.
    pub fn dir_of(out: &Path) -> PathBuf {
        sidecar(out, ".slurm")
    }

    pub fn dir(&self) -> PathBuf {
        Job::dir_of(&self.out)
    }

    /// Task K's part.
    pub fn part(&self, k: usize) -> PathBuf {
        self.dir().join(format!("part-{k}.csv"))
    }

    /// The job prepared for `out`, if its folder has one.
    pub fn load(out: &Path) -> Result<Option<Job>, SlurmError> {
        let path = Job::dir_of(out).join("job.json");
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io(&path)(e)),
        };
        serde_json::from_slice(&bytes)
            .map(Some)
            .map_err(|e| SlurmError::Input(format!("{}: not a job file: {e}", path.display())))
    }

    /// Writes the job folder for `plan` (read from `spec`) in `tasks` tasks
    /// into `out`'s folder, for `binary`. All checks come before any file is
    /// written; a new folder appears whole (built under a temporary name).
    pub fn prepare(
        spec: &Path,
        plan: &SweepPlan,
        tasks: usize,
        resources: &Resources,
        out: &Path,
        binary: &Path,
    ) -> Result<Job, SlurmError> {
        if tasks > plan.runs() {
            return Err(SlurmError::Input(format!(
                "--tasks {tasks}: more tasks than the sweep's {} runs",
                plan.runs()
            )));
        }
        let out = absolute(out)?;
        let job = Job {
            name: plan.name.clone(),
            spec_hash: plan.hash.clone(),
            runs: plan.runs(),
            tasks,
            out,
            binary: binary.to_path_buf(),
            array_job: None,
            merge_job: None,
        };
        let dir = job.dir();
        script::check_path(&dir)?;
        let text = std::fs::read(spec).map_err(io(spec))?;
        let array = script::array(&job, resources);
        let merge = script::merge(&job, resources);
        match Job::load(&job.out)? {
            Some(old) if old.spec_hash != job.spec_hash || old.tasks != job.tasks => {
                return Err(SlurmError::Input(format!(
                    "--out {}: {} holds a job of another sweep or task count ({} runs in {} tasks, \
                     spec hash {}…); remove it or choose another --out",
                    job.out.display(),
                    dir.display(),
                    old.runs,
                    old.tasks,
                    &old.spec_hash[..old.spec_hash.len().min(12)]
                )));
            }
            Some(_) => {
                // The same sweep again: new scripts, the parts kept.
                write(&dir.join("array.sbatch"), array.as_bytes())?;
                write(&dir.join("merge.sbatch"), merge.as_bytes())?;
                job.save()?;
            }
            None => {
                if dir.exists() {
                    return Err(SlurmError::Input(format!(
                        "--out {}: {} exists but holds no job.json; remove it",
                        job.out.display(),
                        dir.display()
                    )));
                }
                let tmp = sidecar(&dir, &format!(".tmp-{}", std::process::id()));
                let build = || -> Result<(), SlurmError> {
                    std::fs::create_dir_all(tmp.join("logs")).map_err(io(&tmp))?;
                    write(&tmp.join("spec.toml"), &text)?;
                    write(&tmp.join("array.sbatch"), array.as_bytes())?;
                    write(&tmp.join("merge.sbatch"), merge.as_bytes())?;
                    let json = serde_json::to_vec_pretty(&job).expect("a job serialises");
                    write(&tmp.join("job.json"), &json)?;
                    std::fs::rename(&tmp, &dir).map_err(io(&dir))
                };
                if let Err(e) = build() {
                    let _ = std::fs::remove_dir_all(&tmp);
                    return Err(e);
                }
            }
        }
        Ok(job)
    }

    fn save(&self) -> Result<(), SlurmError> {
        let json = serde_json::to_vec_pretty(self).expect("a job serialises");
        write(&self.dir().join("job.json"), &json)
    }

    /// Where every task's part stands, and whether the merged file is there.
    pub fn standing(&self) -> Standing {
        let parts = (0..self.tasks)
            .map(|k| Part::read(&self.part(k), Some(Shard { k, n: self.tasks })))
            .collect();
        Standing {
            runs: self.runs,
            parts,
            absent: Vec::new(),
        }
    }

    /// The parts whose files record another sweep's hash.
    pub fn foreign_parts(&self, standing: &Standing) -> Vec<PathBuf> {
        standing
            .parts
            .iter()
            .filter(|p| p.hash().is_some_and(|h| h != self.spec_hash))
            .map(|p| p.path.clone())
            .collect()
    }

    /// Hands the array to `sbatch`, then the merge with `afterok` on it;
    /// records both ids in `job.json`.
    pub fn submit(&mut self) -> Result<(), SlurmError> {
        let array = sbatch(&self.dir().join("array.sbatch"), &[])?;
        let merge = sbatch(
            &self.dir().join("merge.sbatch"),
            &[format!("--dependency=afterok:{array}")],
        )?;
        self.array_job = Some(array);
        self.merge_job = Some(merge);
        self.save()
    }
}

/// `sbatch --parsable ARGS SCRIPT`: the job id it prints (`id` or
/// `id;cluster`).
fn sbatch(script: &Path, args: &[String]) -> Result<String, SlurmError> {
    let refused = |message: String| SlurmError::Refused {
        script: script.display().to_string(),
        message,
    };
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .arg(script)
        .output()
        .map_err(|e| refused(format!("cannot run sbatch: {e}")))?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let id = stdout.trim().split(';').next().unwrap_or("").trim();
    if !out.status.success() || id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        let stderr = String::from_utf8_lossy(&out.stderr);
        return Err(refused(format!(
            "{} ({}){}",
            stderr.trim(),
            out.status,
            if stdout.trim().is_empty() {
                String::new()
            } else {
                format!("; stdout: {}", stdout.trim())
            }
        )));
    }
    Ok(id.to_string())
}

/// Whether an executable `name` is on PATH.
pub fn on_path(name: &str) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::env::var_os("PATH").is_some_and(|path| {
        std::env::split_paths(&path).any(|d| {
            std::fs::metadata(d.join(name))
                .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        })
    })
}

/// `out` made absolute, its folder created if missing and checked writable
/// (by creating a file there), so the scripts work from any directory on
/// any node and nothing fails after the folder is half written.
fn absolute(out: &Path) -> Result<PathBuf, SlurmError> {
    let bad = |why: String| SlurmError::Input(format!("--out {}: {why}", out.display()));
    let name = out.file_name().ok_or_else(|| bad("names no file".into()))?;
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent)
        .and_then(|()| std::fs::canonicalize(parent))
        .and_then(|dir| tempfile::tempfile_in(&dir).map(|_| dir))
        .map(|dir| dir.join(name))
        .map_err(|e| {
            bad(format!(
                "its folder {} is not writable: {e}",
                parent.display()
            ))
        })
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), SlurmError> {
    AtomicFile::write(path, bytes).map_err(io(path))
}
