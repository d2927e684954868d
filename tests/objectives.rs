//! The seed's optimisation models (36) on the seed's own surfaces (equations
//! (26)–(30), fitted to Table 8): values at the paper's optima and baseline
//! against Table 12, where the optimiser puts Ha and Hb, and how the optimum
//! moves with the normalisers the seed does not print (docs/OBJECTIVES.md).

use std::path::Path;

use shiftsweep::metrics::response_index;
use shiftsweep::optimize::Solution;
use shiftsweep::optimize::objective::{Goal, Objective, Scaled};
use shiftsweep::optimize::surrogate::{self, Fitted, Surfaces};
use shiftsweep::rsm::{ModelChoice, data::Data, terms::Order};

/// Seed columns and the catalogue responses they stand for (the seed's
/// Δω_MR is a speed overshoot in rad/s).
const COLUMNS: [(&str, &str); 5] = [
    ("dOmega_e", "up.engine_speed.overshoot"),
    ("dT_in", "up.input_torque.overshoot"),
    ("domega_MR", "up.rotor_speed.overshoot"),
    ("dT_out", "up.output_torque.overshoot"),
    ("dtau_f", "up.friction_torque.overshoot"),
];

const BOUNDS: [(f64, f64); 3] = [(15.0, 18.0), (12.0, 13.0), (9.0, 12.0)];

fn seed_surfaces() -> Surfaces {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/seed_upshift_tables_6_8.csv");
    let factors = ["tha", "thb", "thc"].map(String::from);
    let fits: Vec<Fitted> = COLUMNS
        .iter()
        .map(|(col, name)| {
            let data = Data::from_csv(&file, &factors, col, false).unwrap();
            let f = Fitted::new(
                response_index(name).unwrap(),
                data,
                ModelChoice::Order(Order::Quadratic),
                None,
            );
            assert!(f.analysis.is_ok(), "{col}");
            f
        })
        .collect();
    Surfaces::of(&fits)
}

fn idx(column: &str) -> usize {
    let name = COLUMNS.iter().find(|c| c.0 == column).unwrap().1;
    response_index(name).unwrap()
}

fn model(terms: &[(&str, f64)]) -> Objective {
    Objective {
        name: "seed".into(),
        goal: Goal::Minimize(
            terms
                .iter()
                .map(|&(c, scale)| Scaled {
                    response: idx(c),
                    scale,
                    weight: 1.0,
                })
                .collect(),
        ),
        constraints: vec![],
    }
}

/// The steady high-gear normalisers of sweeps/paper-upshift-bbd.toml; the
/// rotor term uses ω_H = 36.70 rad/s because the seed's Δω_MR is a speed.
fn ha(tau_f: f64) -> Objective {
    model(&[("dOmega_e", 628.3), ("domega_MR", 36.70), ("dtau_f", tau_f)])
}

fn hb() -> Objective {
    model(&[("dT_in", 1167.1), ("dT_out", 1998.1), ("dtau_f", 831.0)])
}

fn optimum(o: &Objective, s: &Surfaces) -> Vec<f64> {
    match surrogate::optimize(o, &BOUNDS, s).unwrap() {
        Solution::Optimum(opt) => {
            assert!(opt.kkt < 1e-6, "KKT {}", opt.kkt);
            opt.x
        }
        Solution::Infeasible { .. } => panic!("the box alone is feasible"),
    }
}

#[test]
fn surfaces_at_the_papers_strategies_against_table_12() {
    // Table 12 lists simulated values at three strategies that are not
    // design points; the surfaces differ from them by their lack of fit
    // there. Observed: at most 2.5 % (ΔΩe at Hb's point), typically < 1 %.
    let s = seed_surfaces();
    let table = [
        ([15.0, 12.0, 9.0], [104.14, 407.66, 8.34, 885.56, 297.31]),
        ([15.0, 13.0, 10.60], [71.90, 209.80, 10.56, 410.03, 151.31]),
        ([18.0, 13.0, 9.80], [77.82, 215.92, 10.73, 446.53, 155.09]),
    ];
    for (x, want) in table {
        for ((col, _), w) in COLUMNS.iter().zip(want) {
            let got = s.get(idx(col)).unwrap().predict(&x);
            let rel = (got - w) / w;
            println!(
                "{x:?} {col}: surface {got:.2}, Table 12 {w} ({:+.2} %)",
                100.0 * rel
            );
            assert!(rel.abs() < 0.03, "{x:?} {col}: {got} vs {w}");
        }
    }
    // Table 12's "variation" row (−5.13 % for ΔΩe) does not follow from its
    // own values (71.90 against 104.14 is −31 %): the percentages are not
    // checked.
}

#[test]
fn ha_and_hb_optima_sit_on_the_papers_bounds() {
    let s = seed_surfaces();
    // Ha: the paper's (15.0, 13.0, 10.60); with the steady normalisers the
    // surfaces put it at (15, 13, 10.04).
    let x = optimum(&ha(831.0), &s);
    assert_eq!((x[0], x[1]), (15.0, 13.0), "{x:?}");
    assert!((x[2] - 10.04).abs() < 0.01, "{x:?}");
    // Hb: the paper's (18.0, 13.0, 9.80). thb = 13 and thc = 9.81 agree; tha
    // goes to the other bound: the paper's point is worse on its own
    // surfaces (0.595 against 0.514).
    let o = hb();
    let x = optimum(&o, &s);
    assert_eq!((x[0], x[1]), (15.0, 13.0), "{x:?}");
    assert!((x[2] - 9.807).abs() < 0.01, "{x:?}");
    let f = |x: &[f64]| o.cost(&|k| s.get(k).unwrap().predict(x));
    assert!(f(&x) < f(&[18.0, 13.0, 9.8]) - 0.05);
}

#[test]
fn the_ha_optimum_moves_with_the_clutch_torque_normaliser() {
    // A larger τ_f^H weighs the clutch shock less: thc rises from 9.84
    // (τ_f^H = 300 N·m) through 10.04 (831, the steady locked torque) to the
    // paper's 10.60 near 2,800 N·m; past ≈ 4,000 N·m the optimum jumps to
    // the tha = 18 face. (docs/OBJECTIVES.md prints this table.)
    let s = seed_surfaces();
    let want = [
        (300.0, [15.0, 13.0, 9.839]),
        (831.0, [15.0, 13.0, 10.041]),
        (2000.0, [15.0, 13.0, 10.401]),
        (3000.0, [15.0, 13.0, 10.641]),
        (10000.0, [18.0, 12.397, 10.544]),
    ];
    for (tau, w) in want {
        let x = optimum(&ha(tau), &s);
        println!("τ_f^H = {tau}: {x:?}");
        for (a, b) in x.iter().zip(w) {
            assert!((a - b).abs() < 2e-3, "τ_f^H = {tau}: {x:?} vs {w:?}");
        }
    }
}

/// The shipped sweeps' normalisers are this model's steady values in the
/// gear each shift ends in (docs/OBJECTIVES.md): high gear at t = 35 s,
/// after the upshift, low gear at the end of the run. The files print four
/// or five significant digits: 2e-4 relative.
#[test]
fn the_paper_normalisers_are_the_models_steady_values() {
    use shiftsweep::integrate::{self, Method, Precision};
    use shiftsweep::model::{Model, rhs::sig};
    use shiftsweep::sweep::SweepPlan;
    let m = Model::default();
    let k_high = (35.0 / m.params.dt).round() as usize;
    let (mut high, mut low) = ([0.0; sig::N], [0.0; sig::N]);
    integrate::simulate(&m, Method::Rk4(Precision::F64), &mut |k, s| {
        if k == k_high {
            high = *s;
        }
        low = *s;
    });
    let rate = (m.derived.high.omega - m.derived.low.omega) / m.params.up_pit_duration;
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let expect = |window: &str, steady: &[f64; sig::N], name: &str| -> f64 {
        match name.strip_prefix(window).unwrap() {
            "engine_speed.overshoot" => m.params.speed_rated,
            "rotor_speed.peak_rate" => rate,
            "friction_torque.overshoot" => steady[sig::FRICTION_TORQUE],
            "owc_torque.overshoot" => steady[sig::OWC_TORQUE],
            "input_torque.overshoot" => steady[sig::INPUT_TORQUE],
            "output_torque.overshoot" => steady[sig::OUTPUT_TORQUE],
            other => panic!("no normaliser for {other}"),
        }
    };
    let names = shiftsweep::metrics::response_names();
    for (file, window, steady) in [
        ("paper-upshift-bbd.toml", "up.", &high),
        ("paper-downshift-bbd.toml", "down.", &low),
    ] {
        let plan = SweepPlan::load(&root.join(file)).unwrap();
        for o in &plan.objectives {
            let Goal::Minimize(terms) = &o.goal else {
                panic!("{}: a weighted sum", o.name)
            };
            for t in terms {
                let name = &names[t.response];
                let want = expect(window, steady, name);
                assert!(
                    (t.scale - want).abs() <= 2e-4 * want,
                    "{file} {} {name}: scale {} vs steady {want}",
                    o.name,
                    t.scale
                );
            }
        }
    }
}
