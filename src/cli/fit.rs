//! `fit`: one response surface fitted to a results CSV, with its ANOVA.

use std::path::PathBuf;

use clap::ValueEnum;

use shiftsweep::report;
use shiftsweep::robust::column::Column;
use shiftsweep::rsm::{self, ModelChoice, Order, data::Data};
use shiftsweep::sweep::Coding;

use super::args::{out_file, print_json, unit_interval, write};
use super::{Failure, Within, usage};

#[derive(Clone, Copy, ValueEnum)]
enum ModelArg {
    Linear,
    #[value(name = "2fi")]
    TwoFi,
    Quadratic,
    Cubic,
    /// The highest order the sequential sums of squares find significant (0.05).
    Auto,
}

impl From<ModelArg> for ModelChoice {
    fn from(m: ModelArg) -> ModelChoice {
        match m {
            ModelArg::Linear => ModelChoice::Order(Order::Linear),
            ModelArg::TwoFi => ModelChoice::Order(Order::TwoFi),
            ModelArg::Quadratic => ModelChoice::Order(Order::Quadratic),
            ModelArg::Cubic => ModelChoice::Order(Order::Cubic),
            ModelArg::Auto => ModelChoice::Auto,
        }
    }
}

#[derive(clap::Args)]
pub struct Args {
    /// A results CSV (`run,<factors>,status,<responses>`).
    data: PathBuf,
    /// The factor columns, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    factors: Vec<String>,
    /// The response column.
    #[arg(long)]
    response: String,
    #[arg(long, value_enum, default_value = "quadratic")]
    model: ModelArg,
    /// Hierarchical backward elimination at this significance level, in (0, 1).
    #[arg(long, value_name = "ALPHA", value_parser = unit_interval)]
    reduce: Option<f64>,
    /// Keeps rows whose status is not ok.
    #[arg(long)]
    include_failed: bool,
    /// Prints every number as JSON.
    #[arg(long)]
    json: bool,
    /// Writes the coefficients as CSV (term, coef_actual, coef_coded, se, t, p).
    #[arg(long, value_name = "FILE.csv")]
    surface: Option<PathBuf>,
    /// Predicts at a point: the fitted mean with its 95 % confidence interval
    /// and the 95 % prediction interval of one new run; factors not named
    /// sit at the middle of their coding range.
    #[arg(long, value_delimiter = ',', value_name = "FACTOR=VALUE")]
    at: Vec<String>,
}

/// The point `--at` names, in actual units: each factor at the middle of its
/// coding range unless given.
fn point(data: &Data, at: &[String]) -> Result<Vec<f64>, Failure> {
    let mut x: Vec<f64> = data.coding.iter().map(|c| c.mid()).collect();
    for item in at {
        let Some((name, value)) = item.split_once('=') else {
            return usage!("--at: `{item}` is not FACTOR=VALUE");
        };
        let Some(j) = data.factors.iter().position(|f| f == name.trim()) else {
            return usage!(
                "--at: `{name}` is not among the factors ({})",
                data.factors.join(", ")
            );
        };
        match value.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => x[j] = v,
            _ => return usage!("--at: {name} = `{value}` is not a number"),
        }
    }
    Ok(x)
}

pub fn run(args: &Args) -> Result<(), Failure> {
    let data = Data::from_csv(
        &args.data,
        &args.factors,
        &args.response,
        args.include_failed,
    )?;
    let at = (!args.at.is_empty())
        .then(|| point(&data, &args.at))
        .transpose()?;
    let analysis = rsm::analyse(&data, args.model.into(), args.reduce).map_err(|error| Within {
        context: format!("{}: {}", args.data.display(), args.response),
        error,
    })?;
    if data.failed > 0 && !args.include_failed {
        eprintln!(
            "{}: {} rows with a status other than ok left out (--include-failed keeps them)",
            args.data.display(),
            data.failed
        );
    }
    if data.missing > 0 {
        eprintln!(
            "{}: {} rows without a value of {} left out",
            args.data.display(),
            data.missing,
            args.response
        );
    }
    let subject = report::fit::Subject {
        response: &args.response,
        unit: Column::parse(&args.response).ok().map(Column::unit),
        model: analysis.model_name(args.reduce),
        data: &data,
    };
    if let Some(path) = &args.surface {
        out_file("--surface", path)?;
        write(
            path,
            "surface",
            report::fit::surface_csv(&analysis).as_bytes(),
        )?;
    }
    let prediction = at.map(|x| {
        let p = analysis.predict_coded(&Coding::code_point(&data.coding, &x));
        (x, p)
    });
    if args.json {
        let mut v = report::fit::json(&analysis, &subject);
        if let Some((x, p)) = &prediction {
            v["prediction"] = report::fit::prediction_json(&data.factors, x, p);
        }
        print_json(&v)
    } else {
        print!("{}", report::fit::table(&analysis, &subject));
        if let Some((x, p)) = &prediction {
            print!("{}", report::fit::prediction_text(&data.factors, x, p));
        }
        Ok(())
    }
}
