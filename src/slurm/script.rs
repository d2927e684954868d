//! The job folder's two batch scripts: `array.sbatch` (task K sweeps shard
//! K/N of the spec copy into `part-K.csv`, resuming its partial file, and
//! requeues itself if the sweep is killed by a signal) and `merge.sbatch`
//! (every part into the results file). Every path is absolute and every
//! shell word quoted; the `#SBATCH` lines, which Slurm parses itself, only
//! carry checked values.

use std::fmt::Write;
use std::path::Path;

use super::{Job, SlurmError};

/// How many times a task killed by a signal requeues itself before it
/// fails for good (the OOM killer on every try is not a transient fault).
pub const REQUEUES: usize = 3;

/// What every task asks Slurm for, and how it runs the sweep.
#[derive(Clone, Debug, Default)]
pub struct Resources {
    pub partition: Option<String>,
    /// `--time`, in any of Slurm's forms (HH:MM:SS, D-HH:MM, minutes).
    pub time: Option<String>,
    pub cpus_per_task: Option<usize>,
    /// `--mem`, e.g. `4G`.
    pub mem: Option<String>,
    pub gpus_per_task: Option<usize>,
    /// `sweep`'s own options for every task (`--backend`, `--precision`, …).
    pub sweep_args: Vec<String>,
    /// Further `#SBATCH` lines, for both scripts (`--account=…`, `--qos=…`).
    pub sbatch_args: Vec<String>,
}

impl Resources {
    /// Refuses a value that cannot sit on an `#SBATCH` line (empty, or with
    /// whitespace, which would end it or start another option).
    pub fn check(&self) -> Result<(), SlurmError> {
        let named = [
            ("--partition", &self.partition),
            ("--time", &self.time),
            ("--mem", &self.mem),
        ];
        for (flag, value) in named {
            if let Some(v) = value {
                one_word(flag, v)?;
            }
        }
        for v in &self.sbatch_args {
            if !v.starts_with('-') {
                return Err(SlurmError::Input(format!(
                    "--sbatch-arg `{v}`: an sbatch option starts with - (e.g. --account=proj)"
                )));
            }
            one_word("--sbatch-arg", v)?;
        }
        Ok(())
    }

    /// The `#SBATCH` lines both scripts share.
    fn shared_lines(&self, out: &mut String) {
        if let Some(p) = &self.partition {
            let _ = writeln!(out, "#SBATCH --partition={p}");
        }
        if let Some(t) = &self.time {
            let _ = writeln!(out, "#SBATCH --time={t}");
        }
        for a in &self.sbatch_args {
            let _ = writeln!(out, "#SBATCH {a}");
        }
    }
}

fn one_word(flag: &str, v: &str) -> Result<(), SlurmError> {
    if v.is_empty() || v.chars().any(char::is_whitespace) {
        return Err(SlurmError::Input(format!(
            "{flag} `{v}`: must be one word (no spaces or line breaks)"
        )));
    }
    Ok(())
}

/// Refuses a job folder whose path the `#SBATCH --output` lines cannot
/// carry: Slurm splits them at whitespace and expands `%` patterns.
pub fn check_path(dir: &Path) -> Result<(), SlurmError> {
    let shown = dir.display().to_string();
    if shown
        .chars()
        .any(|c| c.is_whitespace() || c == '%' || c == '"')
    {
        return Err(SlurmError::Input(format!(
            "--out: the job folder {shown} may not hold whitespace, % or \" \
             (Slurm's #SBATCH --output lines cannot carry them)"
        )));
    }
    Ok(())
}

/// The sweep's name as a job name: one word of letters, digits, `.`, `_`, `-`.
fn job_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn quote(s: &str) -> String {
    shlex::try_quote(s)
        .expect("paths and options hold no NUL")
        .into_owned()
}

fn path(p: &Path) -> String {
    quote(&p.display().to_string())
}

/// `array.sbatch`.
pub fn array(job: &Job, r: &Resources) -> String {
    let dir = job.dir();
    let n = job.tasks;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "#!/bin/bash\n\
         # shiftsweep job array, written by `shiftsweep slurm`: sweep {name}, {runs} runs in\n\
         # {n} tasks. Task K runs the runs with run % {n} == K into part-K.csv, resuming\n\
         # from its partial file whenever Slurm reruns it (requeue, node failure).\n\
         # Rerun task K by hand: sbatch --array=K {dir}/array.sbatch\n\
         #SBATCH --job-name=shiftsweep-{name}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --requeue\n\
         #SBATCH --open-mode=append\n\
         #SBATCH --output={dir}/logs/task-%a.log",
        name = job_name(&job.name),
        runs = job.runs,
        last = n - 1,
        dir = dir.display(),
    );
    r.shared_lines(&mut s);
    if let Some(c) = r.cpus_per_task {
        let _ = writeln!(s, "#SBATCH --cpus-per-task={c}");
    }
    if let Some(m) = &r.mem {
        let _ = writeln!(s, "#SBATCH --mem={m}");
    }
    if let Some(g) = r.gpus_per_task {
        let _ = writeln!(s, "#SBATCH --gpus-per-task={g}");
    }
    let args: Vec<String> = r.sweep_args.iter().map(|a| quote(a)).collect();
    let _ = write!(
        s,
        r#"set -u
k=${{SLURM_ARRAY_TASK_ID:?this script runs as a Slurm array task (sbatch it)}}
dir={dir}
# rayon's threads: the CPUs Slurm gave this task, not every core of the node.
export RAYON_NUM_THREADS=${{SLURM_CPUS_PER_TASK:-${{SLURM_CPUS_ON_NODE:-1}}}}
echo "task $k of {n}, attempt $(( ${{SLURM_RESTART_COUNT:-0}} + 1 )), on $(hostname) at $(date -u +%FT%TZ)"
{bin} sweep "$dir/spec.toml" --spec-hash {hash} --shard "$k/{n}" \
    --out "$dir/part-$k.csv" --resume --quiet{args}
status=$?
# Killed by a signal (the OOM killer, a kill -9): requeue this task, at most
# {requeues} times. Its rerun resumes from the partial file, and the merge job's
# afterok dependency still waits for it. (Slurm requeues a task on a failed
# node by itself: --requeue.)
if [ "$status" -gt 128 ] && [ "${{SLURM_RESTART_COUNT:-0}}" -lt {requeues} ]; then
    echo "task $k: the sweep was killed by signal $((status - 128)); requeueing"
    # (the task by array id and index: a task's SLURM_JOB_ID can be the array's own id)
    scontrol requeue "${{SLURM_ARRAY_JOB_ID}}_$k" && sleep 600
fi
exit "$status"
"#,
        dir = path(&dir),
        bin = path(&job.binary),
        hash = job.spec_hash,
        args = args.iter().map(|a| format!(" {a}")).collect::<String>(),
        requeues = REQUEUES,
    );
    s
}

/// `merge.sbatch`.
pub fn merge(job: &Job, r: &Resources) -> String {
    let dir = job.dir();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "#!/bin/bash\n\
         # shiftsweep merge, written by `shiftsweep slurm`: the {n} parts of sweep {name}\n\
         # into {out}. Submitted with --dependency=afterok:<array job>.\n\
         #SBATCH --job-name=shiftsweep-{name}-merge\n\
         #SBATCH --open-mode=append\n\
         #SBATCH --output={dir}/logs/merge.log",
        n = job.tasks,
        name = job_name(&job.name),
        out = job.out.display(),
        dir = dir.display(),
    );
    r.shared_lines(&mut s);
    let _ = write!(
        s,
        r#"set -u
dir={dir}
parts=()
for k in $(seq 0 {last}); do parts+=("$dir/part-$k.csv"); done
exec {bin} merge "${{parts[@]}}" --out {out} --spec "$dir/spec.toml"
"#,
        dir = path(&dir),
        last = job.tasks - 1,
        bin = path(&job.binary),
        out = path(&job.out),
    );
    s
}
