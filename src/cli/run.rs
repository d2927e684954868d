//! `run`: the main job, sweep → fit → optimise → report, for one sweep file
//! or both shipped paper pipelines.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use shiftsweep::pipeline::{self, Written};
use shiftsweep::report;
use shiftsweep::sweep::{SweepPlan, shipped};

use super::Failure;
use super::args::{Running, out_dir, runs_line};

#[derive(clap::Args)]
pub struct Args {
    /// The sweep file; without one, both shipped paper pipelines run, into
    /// DIR/paper-upshift-bbd and DIR/paper-downshift-bbd.
    spec: Option<PathBuf>,
    #[arg(long, value_name = "DIR")]
    out_dir: PathBuf,
    #[command(flatten)]
    running: Running,
}

pub fn run(args: &Args) -> Result<(), Failure> {
    let plans: Vec<(SweepPlan, PathBuf)> = match &args.spec {
        Some(path) => {
            let plan = SweepPlan::load(path)?;
            vec![(plan, args.out_dir.clone())]
        }
        None => shipped::paper()
            .into_iter()
            .map(|plan| {
                let dir = args.out_dir.join(&plan.name);
                (plan, dir)
            })
            .collect(),
    };
    let backend = args.running.backend()?;
    let opts = args.running.options();
    for (plan, dir) in &plans {
        out_dir("--out-dir", dir)?;
        if !args.running.quiet {
            eprintln!("{}", runs_line(&plan.name, plan.runs(), backend.as_ref()));
        }
        let written = pipeline::run(plan, backend.as_ref(), &opts, dir)?;
        let listed = written
            .strategies
            .iter()
            .map(|s| (s, s.status().to_string()))
            .chain(written.refined.iter().map(|s| (s, "refined".to_string())));
        for (s, kind) in listed {
            let x = plan.assignments(&s.x, |_| true, |v| report::sig(v, 6));
            // Every objective's simulated value at this strategy (the
            // surface values are in report.md).
            let values: Vec<String> = plan
                .objectives
                .iter()
                .map(|o| {
                    let v = s.values(o).1.map(|v| report::sig(v, 6));
                    let mark = if s.feasible(o) == Some(false) {
                        " (violates a constraint)"
                    } else {
                        ""
                    };
                    format!("{} {}{mark}", o.name, v.unwrap_or_else(|| "—".into()))
                })
                .collect();
            println!(
                "{}: {:<10} {:<10} {}  simulated: {}",
                plan.name,
                s.name,
                kind,
                x.join(", "),
                values.join(", ")
            );
        }
        if !args.running.quiet {
            eprint!("{}", inventory(dir, &written));
        }
    }
    Ok(())
}

/// What `run` wrote into `dir`, in a few lines: the top-level files by name,
/// each subfolder by its count of files per kind.
fn inventory(dir: &Path, written: &Written) -> String {
    let mut top = Vec::new();
    let mut sub: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    for p in &written.files {
        let rel = p.strip_prefix(dir).unwrap_or(p);
        let mut parts = rel.components();
        let first = parts
            .next()
            .map(|c| c.as_os_str().to_string_lossy().into_owned());
        match (first, parts.next()) {
            (Some(folder), Some(_)) => {
                let kind = p
                    .extension()
                    .map(|e| e.to_string_lossy().to_uppercase())
                    .unwrap_or_else(|| "other".into());
                *sub.entry(folder).or_default().entry(kind).or_default() += 1;
            }
            (Some(name), None) => top.push(name),
            _ => {}
        }
    }
    let mut out = format!("wrote {}:\n  {}\n", dir.display(), top.join(", "));
    for (folder, kinds) in sub {
        let counts: Vec<String> = kinds.iter().map(|(k, n)| format!("{n} {k}")).collect();
        out.push_str(&format!("  {folder}/: {}\n", counts.join(", ")));
    }
    out
}
