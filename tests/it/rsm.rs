//! Response surfaces against the seed paper (Tables 6–11, equations (26)–(33))
//! and against closed-form cases.

use std::path::Path;

use shiftsweep::rsm::anova::PureError;
use shiftsweep::rsm::data::Data;
use shiftsweep::rsm::fit::{Fit, FitError};
use shiftsweep::rsm::{ModelChoice, analyse};
use shiftsweep::{rsm::Order, sweep::Coding};

fn seed(file: &str, factors: [&str; 3], response: &str) -> Data {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(file);
    let f: Vec<String> = factors.map(String::from).to_vec();
    Data::from_csv(&path, &f, response, false).unwrap()
}

fn up(response: &str) -> Data {
    seed(
        "seed_upshift_tables_6_8.csv",
        ["tha", "thb", "thc"],
        response,
    )
}

fn down(response: &str) -> Data {
    seed(
        "seed_downshift_tables_7_10.csv",
        ["tla", "tlb", "tlc"],
        response,
    )
}

/// Asserts `got` rounds to `printed` at the printed number of decimals: the
/// difference is at most half a unit in the last printed digit (plus 1e-12
/// relative, for values such as 6313.715 that sit on the rounding boundary).
fn printed(got: f64, printed: &str, what: &str) {
    let decimals = printed.split('.').nth(1).map_or(0, str::len) as i32;
    let want: f64 = printed.parse().unwrap();
    assert!(
        (got - want).abs() <= 0.5 * 10f64.powi(-decimals) + 1e-12 * want.abs(),
        "{what}: {got} does not print as {printed}"
    );
}

/// The actual-unit coefficients of a quadratic fit, by term name.
fn coefficients(a: &shiftsweep::rsm::Analysis) -> Vec<(String, f64)> {
    a.anova
        .terms
        .iter()
        .map(|t| (t.name.clone(), t.coef_actual))
        .collect()
}

/// Every coefficient against the printed equation, but those in `skip`.
fn check_equation(
    a: &shiftsweep::rsm::Analysis,
    equation: &[(&str, &str)],
    skip: &[&str],
    what: &str,
) {
    let got = coefficients(a);
    for (name, value) in got.iter().filter(|(n, _)| !skip.contains(&n.as_str())) {
        match equation.iter().find(|(n, _)| n == name) {
            Some((_, v)) => printed(*value, v, &format!("{what} {name}")),
            // The seed omits terms whose coefficient prints as 0.00.
            None => printed(
                *value,
                "0.00",
                &format!("{what} {name} (omitted in the seed)"),
            ),
        }
    }
    assert_eq!(got.len(), a.anova.terms.len());
}

fn stats(a: &shiftsweep::rsm::Analysis, f: &str, p: &str, r2: &str, adj: &str, what: &str) {
    printed(a.anova.model.f.unwrap(), f, &format!("{what} F"));
    match p.strip_prefix('<') {
        Some(bound) => assert!(
            a.anova.model.p.unwrap() < bound.parse().unwrap(),
            "{what} p"
        ),
        None => printed(a.anova.model.p.unwrap(), p, &format!("{what} p")),
    }
    printed(a.anova.r2, r2, &format!("{what} R²"));
    printed(a.anova.adj_r2.unwrap(), adj, &format!("{what} adjusted R²"));
}

fn quadratic(d: &Data) -> shiftsweep::rsm::Analysis {
    analyse(d, ModelChoice::Order(Order::Quadratic), None).unwrap()
}

#[test]
fn upshift_equations_26_to_30_and_table_9() {
    // (26) ΔΩe. Signs restored where the seed's text lost them.
    let a = quadratic(&up("dOmega_e"));
    let eq26 = [
        ("1", "2826.91"),
        ("tha", "-76.88"),
        ("thb", "-336.74"),
        ("thc", "28.44"),
        ("tha*thb", "9.34"),
        ("tha*thc", "0.05"),
        ("thb*thc", "-15.01"),
        ("tha^2", "-1.30"),
        ("thb^2", "12.35"),
        ("thc^2", "8.17"),
    ];
    // (26)'s thc² prints 8.17 in the seed; the data give 8.1758: 8.18. The
    // seed truncated rather than rounded this one digit, so check it to 0.01.
    let thc2 = a
        .anova
        .terms
        .iter()
        .find(|t| t.name == "thc^2")
        .unwrap()
        .coef_actual;
    assert!((thc2 - 8.17).abs() < 0.01);
    check_equation(&a, &eq26, &["thc^2"], "(26)");
    stats(&a, "28.61", "0.0001", "0.9735", "0.9395", "ΔΩe");

    // (27) ΔT_in: intercept −1811.35 (the minus sign lost in the seed).
    let a = quadratic(&up("dT_in"));
    let eq27 = [
        ("1", "-1811.35"),
        ("tha", "-235.59"),
        ("thb", "1063.21"),
        ("thc", "-313.59"),
        ("tha*thb", "36.34"),
        ("thb*thc", "-22.69"),
        ("tha^2", "-6.90"),
        ("thb^2", "-64.26"),
        ("thc^2", "31.26"),
    ];
    check_equation(&a, &eq27, &[], "(27)");
    stats(&a, "69.28", "<0.0001", "0.9889", "0.9746", "ΔT_in");

    // (28) Δω_MR: the seed's coefficients (53.65, 3.89, −16.48, 2.82, …) and
    // its F = 86.58 come from slightly different data than its Table 8
    // prints; refitting Table 8 gives the values below (numpy's lstsq agrees
    // to every digit), with Table 9's R² and adjusted R² unchanged.
    let a = quadratic(&up("domega_MR"));
    let eq28_refit = [
        ("1", "54.58"),
        ("tha", "3.96"),
        ("thb", "-16.83"),
        ("thc", "2.94"),
        ("tha*thb", "-0.513"),
        ("thb*thc", "0.28"),
        ("tha^2", "0.08"),
        ("thb^2", "0.99"),
        ("thc^2", "-0.35"),
    ];
    check_equation(&a, &eq28_refit, &[], "(28) refitted");
    stats(&a, "86.80", "<0.0001", "0.9911", "0.9797", "Δω_MR");

    // (29) ΔT_out.
    let a = quadratic(&up("dT_out"));
    let eq29 = [
        ("1", "6313.72"),
        ("tha", "-651.8"),
        ("thb", "833.43"),
        ("thc", "-637.87"),
        ("tha*thb", "89.75"),
        ("thb*thc", "-71.95"),
        ("tha^2", "-14.92"),
        ("thb^2", "-78.87"),
        ("thc^2", "79.25"),
    ];
    check_equation(&a, &eq29, &[], "(29)");
    stats(&a, "52.46", "<0.0001", "0.9854", "0.9666", "ΔT_out");

    // (30) Δτ_f. Table 9 prints R² = 0.9829, but its own adjusted R² 0.9753
    // implies R² = 1 − (1 − 0.9753)·7/16 = 0.9892: the seed swapped two digits.
    let a = quadratic(&up("dtau_f"));
    let eq30 = [
        ("1", "-1739.84"),
        ("tha", "-171.09"),
        ("thb", "846.96"),
        ("thc", "-233.04"),
        ("tha*thb", "26.77"),
        ("tha*thc", "0.004"),
        ("thb*thc", "-16.41"),
        ("tha^2", "-5.16"),
        ("thb^2", "-50.07"),
        ("thc^2", "22.98"),
    ];
    check_equation(&a, &eq30, &[], "(30)");
    stats(&a, "71.21", "<0.0001", "0.9892", "0.9753", "Δτ_f");
}

#[test]
fn downshift_backward_elimination_gives_equations_31_to_33_and_table_11() {
    // (31) ΔΩe = −468.61 + 24.13·tlb − 10.16·tlc (signs restored).
    let a = analyse(
        &down("dOmega_e"),
        ModelChoice::Order(Order::Quadratic),
        Some(0.1),
    )
    .unwrap();
    check_equation(
        &a,
        &[("1", "-468.61"), ("tlb", "24.13"), ("tlc", "-10.16")],
        &[],
        "(31)",
    );
    assert_eq!(a.anova.terms.len(), 3);
    stats(&a, "8.05", "0.0047", "0.5348", "0.4683", "ΔΩe");

    // (32) ΔT_in: elimination drops only tla*tlb and tla*tlc. The seed prints
    // tla's coefficient as −1512.67; Table 10 gives −1512.689 (numpy agrees),
    // and every other coefficient of (32) matches to the digit, so the seed's
    // last two digits are a misprint.
    let a = analyse(
        &down("dT_in"),
        ModelChoice::Order(Order::Quadratic),
        Some(0.1),
    )
    .unwrap();
    let eq32 = [
        ("1", "70489.29"),
        ("tla", "-1512.69"),
        ("tlb", "-3095.85"),
        ("tlc", "1388.96"),
        ("tlb*tlc", "-49.26"),
        ("tla^2", "16.27"),
        ("tlb^2", "61.77"),
        ("tlc^2", "8.37"),
    ];
    check_equation(&a, &eq32, &[], "(32)");
    assert_eq!(a.removed.len(), 2);
    assert_eq!(a.anova.terms.len(), 8);
    // Table 11 lists ΔT_in's full quadratic.
    stats(
        &quadratic(&down("dT_in")),
        "20.48",
        "0.0003",
        "0.9634",
        "0.9164",
        "ΔT_in",
    );

    // (33) Δω_MR = −30.83 + 1.71·tlb − 0.7·tlc.
    let a = analyse(
        &down("domega_MR"),
        ModelChoice::Order(Order::Quadratic),
        Some(0.1),
    )
    .unwrap();
    check_equation(
        &a,
        &[("1", "-30.83"), ("tlb", "1.71"), ("tlc", "-0.7")],
        &[],
        "(33)",
    );
    stats(&a, "7.84", "0.0052", "0.5283", "0.4609", "Δω_MR");
}

#[test]
fn auto_picks_the_quadratic_on_the_upshift_design() {
    let a = analyse(&up("dOmega_e"), ModelChoice::Auto, None).unwrap();
    assert_eq!(a.order, Order::Quadratic);
    let seq = a.sequential.unwrap();
    // The cubic terms cannot be estimated on 17 three-level points.
    assert!(seq.last().unwrap().test.is_none());
    // Sequential sums of squares add up to the model sum of squares.
    let added: f64 = seq
        .iter()
        .filter_map(|r| r.test.as_ref())
        .take(3)
        .map(|t| t.ss)
        .sum();
    assert!((added - a.anova.model.ss).abs() <= 1e-9 * a.anova.cor_total.ss);
}

/// A 3-level full factorial in two factors (actual units), twice.
fn factorial(noise: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let truth =
        |a: f64, b: f64| 3.0 - 2.0 * a + 0.5 * b + 0.25 * a * b - 0.1 * a * a + 0.04 * b * b;
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for _ in 0..2 {
        for a in [10.0, 12.5, 15.0] {
            for b in [-4.0, 0.0, 4.0] {
                // Box–Muller: one standard normal from two uniforms.
                let (u1, u2): (f64, f64) = (rng.random_range(f64::EPSILON..1.0), rng.random());
                let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                x.extend([a, b]);
                y.push(truth(a, b) + noise * z);
            }
        }
    }
    (x, y)
}

const TRUTH: [(&str, f64); 6] = [
    ("1", 3.0),
    ("A", -2.0),
    ("B", 0.5),
    ("A*B", 0.25),
    ("A^2", -0.1),
    ("B^2", 0.04),
];

fn synthetic(noise: f64, seed: u64) -> Data {
    let (x, y) = factorial(noise, seed);
    let coding = vec![
        Coding {
            low: 10.0,
            high: 15.0,
        },
        Coding {
            low: -4.0,
            high: 4.0,
        },
    ];
    Data::new(vec!["A".into(), "B".into()], coding, x, y)
}

#[test]
fn known_coefficients_are_recovered() {
    // Without noise: exactly (to rounding of the actual-unit expansion), and
    // the analysis says the fit is exact instead of printing infinite F.
    let a = quadratic(&synthetic(0.0, 1));
    assert!(a.anova.exact && a.anova.model.f.is_none() && a.anova.std_dev.is_none());
    for (t, (name, want)) in a.anova.terms.iter().zip(TRUTH) {
        assert_eq!(t.name, name);
        assert!(
            // Rounding only: coded coefficients of size ≲ 10 expand with
            // factors up to (mid/half)² = 25 and cancel, ≈ 1e3·ε ≈ 2e-13.
            (t.coef_actual - want).abs() <= 1e-10,
            "{name}: {}",
            t.coef_actual
        );
    }
    // With noise σ = 0.05: every coefficient within 3.5 standard errors (the
    // actual-unit error is the coded one mapped linearly; check coded
    // coefficients against the coded truth obtained from the exact fit).
    let exact: Vec<f64> = a.anova.terms.iter().map(|t| t.coef_coded).collect();
    let noisy = quadratic(&synthetic(0.05, 2));
    for (t, want) in noisy.anova.terms.iter().zip(exact) {
        let se = t.se.unwrap();
        assert!(
            (t.coef_coded - want).abs() <= 3.5 * se,
            "{}: {} vs {want} ± {se}",
            t.name,
            t.coef_coded
        );
    }
    // Replicates: lack of fit against pure error, with the residual split exactly.
    let lof = noisy.anova.lack_of_fit.as_ref().unwrap();
    assert_eq!((lof.lack_of_fit.df, lof.pure_error.df), (3, 9));
    assert!(
        (lof.lack_of_fit.ss + lof.pure_error.ss - noisy.anova.residual.ss).abs()
            <= 1e-12 * noisy.anova.residual.ss
    );
}

#[test]
fn press_equals_leave_one_out_refits() {
    let data = synthetic(0.05, 3);
    let a = quadratic(&data);
    let terms = Order::Quadratic.terms(2);
    let mut press = 0.0;
    for i in 0..data.rows() {
        let keep: Vec<usize> = (0..data.rows()).filter(|&k| k != i).collect();
        let x = keep.iter().flat_map(|&k| data.row(k).to_vec()).collect();
        let y = keep.iter().map(|&k| data.y[k]).collect();
        let loo = Fit::new(
            &Data::new(data.factors.clone(), data.coding.clone(), x, y),
            &terms,
        )
        .unwrap();
        let xc: Vec<f64> = data
            .row(i)
            .iter()
            .zip(&data.coding)
            .map(|(v, c)| c.code(*v))
            .collect();
        press += (data.y[i] - loo.predict_coded(&xc)).powi(2);
    }
    let got = a.anova.press.unwrap();
    assert!((got - press).abs() <= 1e-10 * press, "{got} vs {press}");
    assert!((a.anova.pred_r2.unwrap() - (1.0 - press / a.anova.cor_total.ss)).abs() < 1e-12);
}

#[test]
fn one_term_identities() {
    // With a single main effect, the model's F is the term's F and its t²,
    // and the model sum of squares is the term's partial sum of squares.
    let data = synthetic(0.05, 4);
    let a = analyse(&data, ModelChoice::Order(Order::Linear), None).unwrap();
    let b = &a.anova.terms[1];
    let term = b.anova.as_ref().unwrap();
    assert!((term.f.unwrap() - b.t.unwrap().powi(2)).abs() <= 1e-9 * term.f.unwrap());
    let one = Data::new(
        vec!["A".into()],
        vec![data.coding[0]],
        data.x.iter().step_by(2).copied().collect(),
        data.y.clone(),
    );
    let a1 = analyse(&one, ModelChoice::Order(Order::Linear), None).unwrap();
    let t1 = a1.anova.terms[1].anova.as_ref().unwrap();
    assert!((a1.anova.model.ss - t1.ss).abs() <= 1e-9 * t1.ss);
    assert!((a1.anova.model.f.unwrap() - t1.f.unwrap()).abs() <= 1e-9 * t1.f.unwrap());
    // Adequate precision: range of the predictions over √(p·σ²/n).
    let fitted = a1.fit.fitted_range.1 - a1.fit.fitted_range.0;
    let want = fitted / (2.0 * a1.anova.residual.ms / one.rows() as f64).sqrt();
    assert!((a1.anova.adeq_precision.unwrap() - want).abs() <= 1e-12 * want);
}

#[test]
fn aliased_terms_are_named() {
    // The Box–Behnken design with 10 centre points: 22 rows, yet the cubic's
    // A^3, B^3, C^3 and A*B*C-type terms repeat lower columns (three levels).
    let mut data = up("dT_in");
    for _ in 0..5 {
        data.x.extend([16.5, 12.5, 10.5]);
        data.y.push(342.9);
    }
    match analyse(&data, ModelChoice::Order(Order::Cubic), None) {
        Err(FitError::Aliased { aliased }) => {
            for t in ["tha^3", "thb^3", "thc^3"] {
                assert!(aliased.iter().any(|a| a == t), "{t} not in {aliased:?}");
            }
        }
        other => panic!("cubic on a BBD: {other:?}"),
    }
    // Two copies of one factor: the second is named.
    let d = synthetic(0.05, 5);
    let x: Vec<f64> = d.x.chunks(2).flat_map(|r| [r[0], r[1], r[0]]).collect();
    let mut coding = d.coding.clone();
    coding.push(d.coding[0]);
    let dup = Data::new(vec!["A".into(), "B".into(), "A2".into()], coding, x, d.y);
    assert_eq!(
        analyse(&dup, ModelChoice::Order(Order::Linear), None).unwrap_err(),
        FitError::Aliased {
            aliased: vec!["A2".into()]
        }
    );
}

#[test]
fn constant_responses_and_exact_replicates_are_reported() {
    let mut d = synthetic(0.0, 6);
    d.y.iter_mut().for_each(|y| *y = 7.25);
    assert_eq!(
        Fit::new(&d, &Order::Linear.terms(2)).unwrap_err(),
        FitError::ConstantResponse { value: 7.25 }
    );
    // A deterministic response replicated exactly, fitted by a model that
    // does not reproduce it: pure error is zero, so no lack-of-fit test.
    let mut d = synthetic(0.0, 7);
    d.y.iter_mut()
        .zip(d.x.chunks(2))
        .for_each(|(y, r)| *y = (r[0] * 0.3).sin() + r[1].powi(3) * 0.01);
    let a = analyse(&d, ModelChoice::Order(Order::Linear), None).unwrap();
    assert_eq!(
        a.anova.lack_of_fit.unwrap_err(),
        "pure error is zero (the replicates agree exactly)"
    );
    let pure = PureError::of(&d);
    assert_eq!((pure.df, pure.rows), (9, 18));
}

#[test]
fn the_fit_is_the_same_for_any_thread_count() {
    // 10,000 rows: five chunks, merged in a tree.
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    let x: Vec<f64> = (0..20_000).map(|_| rng.random_range(-1.0..1.0)).collect();
    let y = x
        .chunks(2)
        .map(|r| r[0] * r[1] + r[1].exp() + rng.random_range(-0.01..0.01))
        .collect();
    let d = Data::new(
        vec!["A".into(), "B".into()],
        vec![
            Coding {
                low: -1.0,
                high: 1.0
            };
            2
        ],
        x,
        y,
    );
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let a = one.install(|| Fit::new(&d, &Order::Quadratic.terms(2)).unwrap());
    let b = Fit::new(&d, &Order::Quadratic.terms(2)).unwrap();
    assert_eq!(a.coef, b.coef);
    assert_eq!(a.press, b.press);
}
