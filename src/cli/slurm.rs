//! `slurm`: a sweep as a Slurm job array in `FILE.csv.slurm/`, and with
//! `--submit` handed to `sbatch` (the merge after the array, `afterok`).

use std::path::PathBuf;

use clap::ValueEnum;

use shiftsweep::slurm::{Job, Resources, on_path};
use shiftsweep::sweep::SweepPlan;

use super::args::{BackendArg, PrecisionArg, at_least};
use super::{Failure, usage};

#[derive(clap::Args)]
pub struct Args {
    /// The sweep file (TOML); the job runs a copy of it.
    spec: PathBuf,
    /// Array tasks: task K runs the runs with run % N == K.
    #[arg(long, value_name = "N", value_parser = at_least::<1>)]
    tasks: usize,
    /// The merged results CSV; the job folder is FILE.csv.slurm/.
    #[arg(long, value_name = "FILE.csv")]
    out: PathBuf,
    /// Submit the array and the merge with sbatch (else print the commands).
    #[arg(long)]
    submit: bool,
    #[arg(long, value_name = "P")]
    partition: Option<String>,
    /// Each task's time limit (HH:MM:SS, or any of Slurm's forms).
    #[arg(long, value_name = "HH:MM:SS")]
    time: Option<String>,
    /// CPUs per task; the sweep's threads follow it.
    #[arg(long, value_name = "C", value_parser = at_least::<1>)]
    cpus_per_task: Option<usize>,
    /// Memory per task (e.g. 4G).
    #[arg(long, value_name = "M")]
    mem: Option<String>,
    /// GPUs per task; implies --backend gpu.
    #[arg(long, value_name = "G", value_parser = at_least::<1>)]
    gpus_per_task: Option<usize>,
    /// The backend every task uses (default auto; gpu with --gpus-per-task).
    #[arg(long, value_enum)]
    backend: Option<BackendArg>,
    #[arg(long, value_enum, default_value = "f32")]
    precision: PrecisionArg,
    /// Runs per checkpointed chunk in every task (default: about a second of work).
    #[arg(long, value_name = "N", value_parser = at_least::<1>)]
    chunk: Option<usize>,
    /// A further #SBATCH option for both scripts, e.g. --sbatch-arg=--account=proj (repeatable).
    #[arg(long = "sbatch-arg", value_name = "ARG", allow_hyphen_values = true)]
    sbatch_args: Vec<String>,
}

pub fn run(args: &Args) -> Result<(), Failure> {
    let plan = SweepPlan::load(&args.spec)?;
    let backend = match (args.backend, args.gpus_per_task) {
        (Some(b), Some(_)) if b != BackendArg::Gpu => {
            return usage!("--gpus-per-task asks for GPUs: it needs --backend gpu (or none)");
        }
        (_, Some(_)) => BackendArg::Gpu,
        (b, None) => b.unwrap_or(BackendArg::Auto),
    };
    if args.submit && !on_path("sbatch") {
        return usage!("--submit: sbatch is not on PATH (is this a Slurm login node?)");
    }
    let mut sweep_args = vec![
        "--backend".into(),
        value_name(&backend),
        "--precision".into(),
        value_name(&args.precision),
    ];
    if let Some(c) = args.chunk {
        sweep_args.extend(["--chunk".into(), c.to_string()]);
    }
    let resources = Resources {
        partition: args.partition.clone(),
        time: args.time.clone(),
        cpus_per_task: args.cpus_per_task,
        mem: args.mem.clone(),
        gpus_per_task: args.gpus_per_task,
        sweep_args,
        sbatch_args: args.sbatch_args.clone(),
    };
    resources.check()?;
    let binary = std::env::current_exe()
        .and_then(std::fs::canonicalize)
        .map_err(|e| super::Within {
            context: "the shiftsweep binary's path".into(),
            error: e,
        })?;
    let mut job = Job::prepare(
        &args.spec, &plan, args.tasks, &resources, &args.out, &binary,
    )?;
    let dir = job.dir();
    eprintln!(
        "{}: {} runs in {} tasks; job folder {}",
        plan.name,
        plan.runs(),
        job.tasks,
        dir.display()
    );
    if args.submit {
        job.submit()?;
        println!(
            "submitted: array job {}, merge job {}",
            job.array_job.as_deref().unwrap_or("?"),
            job.merge_job.as_deref().unwrap_or("?")
        );
    } else {
        println!("sbatch --parsable {}", dir.join("array.sbatch").display());
        println!(
            "sbatch --dependency=afterok:<array job id> {}",
            dir.join("merge.sbatch").display()
        );
    }
    Ok(())
}

/// A value as its flag spells it (`gpu`, `f64`).
fn value_name(v: &impl ValueEnum) -> String {
    v.to_possible_value()
        .expect("no skipped variants")
        .get_name()
        .to_string()
}
