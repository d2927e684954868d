//! `simulate`: one run of the default (or given) model, every response
//! printed, with an optional trace CSV and picture.

use std::path::PathBuf;

use clap::ValueEnum;

use shiftsweep::integrate::{self, Method, Precision, reference};
use shiftsweep::model::Model;
use shiftsweep::report::figures::{Recording, run_picture};
use shiftsweep::report::{self, TraceWriter};

use super::args::{
    ModelArgs, PrecisionArg, at_least, out_file, positive, print_json, unit_interval,
};
use super::{Failure, Within, usage};

#[derive(Clone, Copy, ValueEnum)]
enum IntegratorArg {
    /// Fixed-step lockstep RK4 (the sweep and GPU algorithm).
    Rk4,
    /// Adaptive f64 Dormand–Prince 5(4) with located events.
    Reference,
}

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    model: ModelArgs,
    /// Which integrator runs.
    #[arg(long, value_enum, default_value = "rk4")]
    integrator: IntegratorArg,
    /// Precision of the rk4 integrator.
    #[arg(long, value_enum, default_value = "f64")]
    precision: PrecisionArg,
    /// Fixed step, s (shorthand for --set sim.dt=DT).
    #[arg(long, value_parser = positive)]
    dt: Option<f64>,
    /// Relative tolerance of the reference integrator, in (0, 1).
    #[arg(long, default_value_t = 1e-10, value_parser = unit_interval)]
    rtol: f64,
    /// Writes the time series of every signal as CSV.
    #[arg(long, value_name = "FILE.csv")]
    trace: Option<PathBuf>,
    /// Keep every N-th sample in the trace.
    #[arg(long, default_value_t = 10, value_name = "N", value_parser = at_least::<1>)]
    every: usize,
    /// Draws the main signals over time as PNG (windows shaded, clutch
    /// events marked).
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// Prints `{"status": ..., "responses": {...}}`.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &Args) -> Result<(), Failure> {
    let mut params = args.model.params()?;
    if let Some(dt) = args.dt {
        params.dt = dt;
    }
    let model = Model::new(params)?;
    let precision = Precision::from(args.precision);
    let (method, integrator) = match args.integrator {
        IntegratorArg::Rk4 => (Method::Rk4(precision), format!("rk4 {}", precision.name())),
        IntegratorArg::Reference => (
            Method::Reference(reference::Tolerance {
                rtol: args.rtol,
                ..Default::default()
            }),
            "reference".into(),
        ),
    };
    // The trace goes where it is named: a folder that does not exist is a
    // mistake in the name, not one to create.
    let mut trace = match &args.trace {
        Some(path) => {
            let steps = model.params.steps();
            match TraceWriter::create(path, model.params.dt, args.every, steps) {
                Ok(t) => Some(t),
                Err(e) => {
                    return usage!("--trace {}: cannot create the trace: {e}", path.display());
                }
            }
        }
        None => None,
    };
    if let Some(path) = &args.plot {
        out_file("--plot", path)?;
    }
    let mut recording = args.plot.as_ref().map(|_| Recording::new(&model.params));
    let outcome = integrate::simulate(&model, method, &mut |k, s| {
        if let Some(t) = trace.as_mut() {
            t.sample(k, s);
        }
        if let Some(r) = recording.as_mut() {
            r.sample(k, s);
        }
    });
    if let (Some(t), Some(path)) = (trace, &args.trace) {
        t.commit().map_err(|error| Within {
            context: format!("{}: cannot write the trace", path.display()),
            error,
        })?;
    }
    if let (Some(r), Some(path)) = (recording, &args.plot) {
        run_picture(
            path,
            &format!("simulate ({integrator})"),
            &model.params,
            &r,
            &outcome,
        )?;
    }
    if args.json {
        print_json(&report::responses_json(&outcome))
    } else {
        print!("{}", report::responses_table(&outcome));
        Ok(())
    }
}
