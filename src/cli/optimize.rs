//! `optimize`: one objective of a sweep file optimised on its fitted surfaces
//! or on the simulator (or the Pareto front of two responses), and simulated.

use std::path::PathBuf;

use clap::ValueEnum;

use shiftsweep::optimize::pattern;
use shiftsweep::optimize::simulator::Simulator;
use shiftsweep::optimize::strategy::On;
use shiftsweep::optimize::surrogate::Surfaces;
use shiftsweep::pipeline;
use shiftsweep::report;
use shiftsweep::robust::column::Column;
use shiftsweep::sweep::SweepPlan;

use super::args::{DeviceArgs, PrecisionArg, at_least, print_json, unit_interval};
use super::{Failure, usage};

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum OnArg {
    /// The fitted response surfaces (interior point, multi-start).
    Surrogate,
    /// The simulator itself (a coarse pass, then batched pattern search).
    Simulator,
}

#[derive(clap::Args)]
pub struct Args {
    /// The sweep file with the `[[objective]]` tables.
    spec: PathBuf,
    /// The sweep's results CSV (needed for the surfaces; on the simulator it
    /// adds the surface optimum as a start and the predictions).
    #[arg(long, value_name = "FILE.csv")]
    data: Option<PathBuf>,
    /// The objective's name.
    #[arg(long, required_unless_present = "pareto")]
    objective: Option<String>,
    #[arg(long, value_enum, default_value = "surrogate")]
    on: OnArg,
    /// The trade-off of two responses on the surfaces (ε-constraints), as CSV
    /// on stdout (with --objective, its constraints apply).
    #[arg(long, value_delimiter = ',', num_args = 1, value_name = "R1,R2")]
    pareto: Option<Vec<String>>,
    /// Points on the Pareto front (at least 2).
    #[arg(long, default_value_t = 21, value_name = "N", value_parser = at_least::<2>)]
    points: usize,
    /// Where the simulations run.
    #[command(flatten)]
    device: DeviceArgs,
    /// Precision of the simulations.
    #[arg(long, value_enum, default_value = "f64")]
    precision: PrecisionArg,
    /// Mesh size (coded units, in (0, 1)) that ends the search on the simulator.
    #[arg(long, default_value_t = 1e-3, value_parser = unit_interval)]
    tol: f64,
    /// Most points the search on the simulator may simulate (each of a
    /// robust sweep's is M runs).
    #[arg(long, default_value_t = 5000, value_name = "N", value_parser = at_least::<1>)]
    max_runs: usize,
    #[arg(long)]
    json: bool,
}

pub fn run(args: &Args) -> Result<(), Failure> {
    let plan = SweepPlan::load(&args.spec)?;
    let spec = args.spec.display();
    let on = match args.on {
        OnArg::Surrogate => On::Surrogate,
        OnArg::Simulator => On::Simulator,
    };
    let objective = match &args.objective {
        Some(name) => match plan.objectives.iter().find(|o| o.name == *name) {
            Some(o) => Some(o),
            None => {
                let names: Vec<&str> = plan.objectives.iter().map(|o| o.name.as_str()).collect();
                return usage!(
                    "{spec}: no [[objective]] `{name}`{}",
                    if names.is_empty() {
                        " (the file defines none)".to_string()
                    } else {
                        format!(" (defined: {})", names.join(", "))
                    }
                );
            }
        },
        None => None,
    };
    let pareto = match &args.pareto {
        Some(pair) => {
            let [a, b] = pair.as_slice() else {
                return usage!("--pareto takes two responses, R1,R2");
            };
            let column = |name: &str| -> Result<Column, Failure> {
                let c = Column::parse(name)?;
                if !plan.outputs().contains(&c) {
                    return usage!("--pareto: `{name}` is not among {spec}'s responses");
                }
                Ok(c)
            };
            Some([column(a)?, column(b)?])
        }
        None => None,
    };
    let fits = match &args.data {
        Some(data) => pipeline::fit_all(&plan, data)?,
        None if on == On::Simulator && pareto.is_none() => Vec::new(),
        None => {
            return usage!(
                "--data FILE.csv is needed to fit the surfaces (run `shiftsweep sweep {spec}` first)"
            );
        }
    };
    let surfaces = Surfaces::of(&fits);
    let backend = args.device.open(args.precision)?;
    let sim = Simulator::new(&plan, backend.as_ref());
    if let Some(r) = pareto {
        let constraints = objective.map(|o| o.constraints.clone()).unwrap_or_default();
        let front = pipeline::pareto(&plan, r, &constraints, &surfaces, &sim, args.points)?;
        print!("{}", report::optimum::pareto_csv(&plan, r, &front));
        return Ok(());
    }
    let objective = objective.expect("required without --pareto");
    let settings = pattern::Settings {
        tol: args.tol,
        max_runs: args.max_runs,
        ..Default::default()
    };
    let strategy = pipeline::optimize(&plan, objective, &surfaces, &sim, on, settings)?;
    if args.json {
        print_json(&report::optimum::json(
            &plan,
            objective,
            &strategy,
            &plan.outputs(),
        ))
    } else {
        print!(
            "{}",
            report::optimum::text(&plan, objective, &strategy, &plan.outputs())
        );
        Ok(())
    }
}
