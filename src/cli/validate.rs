//! `validate`: a backend against the f64 reference on points spread over a
//! sweep; exit 1 when a response exceeds its tolerance.

use std::path::PathBuf;

use shiftsweep::report;
use shiftsweep::sweep::SweepPlan;
use shiftsweep::validate;

use super::args::{DeviceArgs, PrecisionArg, at_least, print_json, runs_line};
use super::{Failure, Kind};

#[derive(clap::Args)]
pub struct Args {
    /// The sweep file (TOML).
    spec: PathBuf,
    #[command(flatten)]
    device: DeviceArgs,
    #[arg(long, value_enum, default_value = "f32")]
    precision: PrecisionArg,
    /// Points of the sweep to check, spread evenly over its runs.
    #[arg(long, default_value_t = 32, value_name = "N", value_parser = at_least::<1>)]
    samples: usize,
    #[arg(long)]
    json: bool,
}

pub fn run(args: &Args) -> Result<(), Failure> {
    let plan = SweepPlan::load(&args.spec)?;
    let backend = args.device.open(args.precision)?;
    let runs = validate::spread(plan.runs(), args.samples).len();
    eprintln!(
        "{}, and on the f64 reference",
        runs_line(&plan.name, runs, backend.as_ref())
    );
    let v = validate::validate(&plan, backend.as_ref(), args.samples, &|_| {})?;
    if args.json {
        print_json(&v)?;
    } else {
        print!("{}", report::validation_table(&v));
    }
    if v.ok() {
        Ok(())
    } else {
        Err(Failure {
            kind: Kind::Failed,
            error: anyhow::anyhow!(
                "{}: the {} backend exceeds the tolerance against the reference",
                args.spec.display(),
                backend.name()
            ),
        })
    }
}
