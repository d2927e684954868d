//! The seed's optimisation models (36) on the seed's own surfaces (equations
//! (26)–(30), fitted to Table 8): values at the paper's optima and baseline
//! against Table 12, where the optimiser puts Ha and Hb, and how the optimum
//! moves with the normalisers the seed does not print (docs/OBJECTIVES.md).

use std::path::Path;

use shiftsweep::optimize::Solution;
use shiftsweep::optimize::surrogate::{self, Fitted, Surfaces};
use shiftsweep::robust::column::Column;
use shiftsweep::rsm::{ModelChoice, Order, data::Data};
use shiftsweep::sweep::Coding;
use shiftsweep::sweep::objective::{Goal, Objective, Scaled};

/// Seed columns and the catalogue responses they stand for (the seed's
/// Δω_MR is a speed overshoot in rad/s).
const COLUMNS: [(&str, &str); 5] = [
    ("dOmega_e", "up.engine_speed.overshoot"),
    ("dT_in", "up.input_torque.overshoot"),
    ("domega_MR", "up.rotor_speed.overshoot"),
    ("dT_out", "up.output_torque.overshoot"),
    ("dtau_f", "up.friction_torque.overshoot"),
];

const BOUNDS: [Coding; 3] = [
    Coding::new(15.0, 18.0),
    Coding::new(12.0, 13.0),
    Coding::new(9.0, 12.0),
];

fn seed_surfaces() -> Surfaces {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/seed_upshift_tables_6_8.csv");
    let factors = ["tha", "thb", "thc"].map(String::from);
    let fits: Vec<Fitted> = COLUMNS
        .iter()
        .map(|(col, name)| {
            let data = Data::from_csv(&file, &factors, col, false).unwrap();
            let f = Fitted::new(
                Column::parse(name).unwrap(),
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

fn idx(column: &str) -> Column {
    let name = COLUMNS.iter().find(|c| c.0 == column).unwrap().1;
    Column::parse(name).unwrap()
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

/// The best point of a 61 × 41 × 61 grid over the box (spacing 0.05 s,
/// 0.025 s, 0.05 s): a search that shares nothing with the optimiser.
fn grid_search(o: &Objective, s: &Surfaces) -> (Vec<f64>, f64) {
    let n = [61, 41, 61];
    let mut best = (Vec::new(), f64::INFINITY);
    for i in 0..n[0] {
        for j in 0..n[1] {
            for k in 0..n[2] {
                let x: Vec<f64> = [i, j, k]
                    .iter()
                    .zip(n)
                    .zip(&BOUNDS)
                    .map(|((&m, n), c)| c.low + (c.high - c.low) * m as f64 / (n - 1) as f64)
                    .collect();
                let f = o.cost(&|r| s.get(r).unwrap().predict(&x));
                if f < best.1 {
                    best = (x, f);
                }
            }
        }
    }
    best
}

#[test]
fn the_ha_optimum_moves_with_the_clutch_torque_normaliser() {
    // A larger τ_f^H weighs the clutch shock less: thc rises with it (9.84
    // at 300 N·m, 10.04 at 831, the paper's 10.60 near 2,800 N·m) and past
    // ≈ 4,000 N·m the optimum jumps to the tha = 18 face (docs/OBJECTIVES.md
    // prints the table). Each optimum is checked against a grid search of
    // the same surfaces: no grid point is better, and the best grid point
    // lies within two grid spacings of it.
    let s = seed_surfaces();
    let spacing = [0.05, 0.025, 0.05];
    let mut thc = Vec::new();
    for tau in [300.0, 831.0, 2000.0, 3000.0, 10000.0] {
        let o = ha(tau);
        let x = optimum(&o, &s);
        let f = o.cost(&|r| s.get(r).unwrap().predict(&x));
        let (g, fg) = grid_search(&o, &s);
        println!("τ_f^H = {tau}: {x:?} ({f}), grid {g:?} ({fg})");
        assert!(
            f <= fg + 1e-12 * fg.abs(),
            "τ_f^H = {tau}: {f} above the grid's {fg}"
        );
        for ((a, b), h) in x.iter().zip(&g).zip(spacing) {
            assert!(
                (a - b).abs() <= 2.0 * h,
                "τ_f^H = {tau}: {x:?} vs grid {g:?}"
            );
        }
        thc.push((x[0], x[2]));
    }
    // The trend the docs describe: thc rising on the tha = 15 face, then
    // the jump to tha = 18.
    assert!(thc[..4].iter().all(|&(a, _)| a == 15.0), "{thc:?}");
    assert!(thc[..4].windows(2).all(|w| w[1].1 > w[0].1), "{thc:?}");
    assert_eq!(thc[4].0, 18.0, "{thc:?}");
}
