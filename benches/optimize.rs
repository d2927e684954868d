//! One objective on a 3-factor quadratic surface: the seed's Ha on its own
//! fitted surfaces (equations (26)–(30)), by the multi-start interior-point
//! method, unconstrained but for the box and with a linear and a response
//! constraint.

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use shiftsweep::optimize::surrogate::{self, Fitted, Surfaces};
use shiftsweep::robust::column::Column;
use shiftsweep::rsm::{ModelChoice, Order, data::Data};
use shiftsweep::sweep::Coding;
use shiftsweep::sweep::expr;
use shiftsweep::sweep::objective::{Goal, Objective, Scaled};

fn surfaces() -> Surfaces {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/seed_upshift_tables_6_8.csv");
    let factors = ["tha", "thb", "thc"].map(String::from);
    let fits: Vec<Fitted> = [
        ("dOmega_e", "up.engine_speed.overshoot"),
        ("domega_MR", "up.rotor_speed.overshoot"),
        ("dtau_f", "up.friction_torque.overshoot"),
    ]
    .iter()
    .map(|(col, name)| {
        let d = Data::from_csv(&file, &factors, col, false).unwrap();
        Fitted::new(
            Column::parse(name).unwrap(),
            d,
            ModelChoice::Order(Order::Quadratic),
            None,
        )
    })
    .collect();
    Surfaces::of(&fits)
}

fn ha() -> Objective {
    let term = |name: &str, scale: f64| Scaled {
        response: Column::parse(name).unwrap(),
        scale,
        weight: 1.0,
    };
    Objective {
        name: "Ha".into(),
        goal: Goal::Minimize(vec![
            term("up.engine_speed.overshoot", 628.3),
            term("up.rotor_speed.overshoot", 36.70),
            term("up.friction_torque.overshoot", 831.0),
        ]),
        constraints: vec![],
    }
}

fn optimise(c: &mut Criterion) {
    let s = surfaces();
    let bounds = [
        Coding::new(15.0, 18.0),
        Coding::new(12.0, 13.0),
        Coding::new(9.0, 12.0),
    ];
    let plain = ha();
    let mut constrained = ha();
    let factors = ["tha", "thb", "thc"].map(String::from);
    let resolve = |n: &str| Column::parse(n).map_err(expr::ResponseError::from);
    for text in ["thb <= tha - 3.5", "up.engine_speed.overshoot <= 90"] {
        constrained
            .constraints
            .push(expr::parse(text, &factors, &resolve).unwrap());
    }
    let mut g = c.benchmark_group("optimize_quadratic_3");
    g.bench_function("box", |b| {
        b.iter(|| surrogate::optimize(&plain, &bounds, &s).unwrap())
    });
    g.bench_function("linear+response", |b| {
        b.iter(|| surrogate::optimize(&constrained, &bounds, &s).unwrap())
    });
    g.finish();
}

criterion_group!(benches, optimise);
criterion_main!(benches);
