//! `calibrate`: model parameters estimated from measured shifts (a
//! calibration file), with uncertainties, identifiability and optionally
//! profile likelihoods, into DIR.

use std::path::PathBuf;

use shiftsweep::calibrate::{self, file::CalibrationProblem, output, report};

use super::Failure;
use super::args::{DeviceArgs, PrecisionArg, out_dir, print_json};

#[derive(clap::Args)]
pub struct Args {
    /// The calibration file (TOML).
    spec: PathBuf,
    /// Where parameters.csv, correlation.csv, residuals.csv, starts.csv,
    /// calibrated.toml, uncertain.toml and report.md go.
    #[arg(long, value_name = "DIR")]
    out_dir: PathBuf,
    #[command(flatten)]
    device: DeviceArgs,
    #[arg(long, value_enum, default_value = "f64")]
    precision: PrecisionArg,
    /// Also the profile likelihood of every parameter (likelihood-based 95 %
    /// intervals).
    #[arg(long)]
    profile: bool,
    /// Prints the estimates, χ², the starts and the identifiability as JSON.
    #[arg(long)]
    json: bool,
    /// No progress lines.
    #[arg(long)]
    quiet: bool,
}

pub fn run(args: &Args) -> Result<(), Failure> {
    let problem = CalibrationProblem::load(&args.spec)?;
    let backend = args.device.open(args.precision)?;
    out_dir("--out-dir", &args.out_dir)?;
    let quiet = args.quiet;
    let cal = calibrate::calibrate(&problem, backend.as_ref(), args.profile, &mut |line| {
        if !quiet {
            eprintln!("{line}");
        }
    })?;
    output::write(&args.out_dir, &problem, &cal)?;
    report::write(&args.out_dir, &problem, &cal)?;
    if args.json {
        return print_json(&output::json(&problem, &cal));
    }
    let u = &cal.uncertainty;
    for (j, q) in problem.parameters.iter().enumerate() {
        println!(
            "{:<28} {:>14} ± {:<10}",
            q.key,
            shiftsweep::report::sig(cal.theta[j], 6),
            shiftsweep::report::sig(u.se[j], 3)
        );
    }
    println!(
        "χ² {} ({} dof); {} not identifiable, {} poorly determined; fit: {} batches, {} runs, {:.1} s; {}",
        shiftsweep::report::sig(u.chi2, 6),
        u.dof,
        u.unidentified.len(),
        u.poorly_determined.len() + u.correlated.len() + u.at_bound.len(),
        cal.fit_work.batches,
        cal.fit_work.runs,
        cal.fit_work.wall_s,
        args.out_dir.join("report.md").display()
    );
    Ok(())
}
