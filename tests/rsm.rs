//! Response surfaces against the seed paper (Tables 6–11, equations (26)–(33))
//! and against closed-form cases.

use std::path::Path;

use shiftsweep::rsm::data::Data;
use shiftsweep::rsm::terms::Order;
use shiftsweep::rsm::{ModelChoice, analyse};

fn seed(file: &str, factors: [&str; 3], response: &str) -> Data {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(file);
    let f: Vec<String> = factors.map(String::from).to_vec();
    Data::from_csv(&path, &f, response, false).unwrap()
}

fn up(response: &str) -> Data {
    seed("seed_upshift_tables_6_8.csv", ["tha", "thb", "thc"], response)
}

fn down(response: &str) -> Data {
    seed("seed_downshift_tables_7_10.csv", ["tla", "tlb", "tlc"], response)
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
    a.anova.terms.iter().map(|t| (t.name.clone(), t.coef_actual)).collect()
}

fn check_equation(a: &shiftsweep::rsm::Analysis, equation: &[(&str, &str)], what: &str) {
    let got = coefficients(a);
    for (name, value) in &got {
        match equation.iter().find(|(n, _)| n == name) {
            Some((_, v)) => printed(*value, v, &format!("{what} {name}")),
            // The seed omits terms whose coefficient prints as 0.00.
            None => printed(*value, "0.00", &format!("{what} {name} (omitted in the seed)")),
        }
    }
    assert_eq!(got.len(), a.anova.terms.len());
}

fn stats(a: &shiftsweep::rsm::Analysis, f: &str, p: &str, r2: &str, adj: &str, what: &str) {
    printed(a.anova.model.f.unwrap(), f, &format!("{what} F"));
    match p.strip_prefix('<') {
        Some(bound) => assert!(a.anova.model.p.unwrap() < bound.parse().unwrap(), "{what} p"),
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
        ("1", "2826.91"), ("tha", "-76.88"), ("thb", "-336.74"), ("thc", "28.44"), ("tha*thb", "9.34"),
        ("tha*thc", "0.05"), ("thb*thc", "-15.01"), ("tha^2", "-1.30"), ("thb^2", "12.35"), ("thc^2", "8.17"),
    ];
    // (26)'s thc² prints 8.17 in the seed; the data give 8.1758: 8.18. The
    // seed truncated rather than rounded this one digit, so check it to 0.01.
    let thc2 = a.anova.terms.iter().find(|t| t.name == "thc^2").unwrap().coef_actual;
    assert!((thc2 - 8.17).abs() < 0.01);
    check_equation_except(&a, &eq26, "thc^2", "(26)");
    stats(&a, "28.61", "0.0001", "0.9735", "0.9395", "ΔΩe");

    // (27) ΔT_in: intercept −1811.35 (the minus sign lost in the seed).
    let a = quadratic(&up("dT_in"));
    let eq27 = [
        ("1", "-1811.35"), ("tha", "-235.59"), ("thb", "1063.21"), ("thc", "-313.59"), ("tha*thb", "36.34"),
        ("thb*thc", "-22.69"), ("tha^2", "-6.90"), ("thb^2", "-64.26"), ("thc^2", "31.26"),
    ];
    check_equation(&a, &eq27, "(27)");
    stats(&a, "69.28", "<0.0001", "0.9889", "0.9746", "ΔT_in");

    // (28) Δω_MR: the seed's coefficients (53.65, 3.89, −16.48, 2.82, …) and
    // its F = 86.58 come from slightly different data than its Table 8
    // prints; refitting Table 8 gives the values below (numpy's lstsq agrees
    // to every digit), with Table 9's R² and adjusted R² unchanged.
    let a = quadratic(&up("domega_MR"));
    let eq28_refit = [
        ("1", "54.58"), ("tha", "3.96"), ("thb", "-16.83"), ("thc", "2.94"), ("tha*thb", "-0.513"),
        ("thb*thc", "0.28"), ("tha^2", "0.08"), ("thb^2", "0.99"), ("thc^2", "-0.35"),
    ];
    check_equation(&a, &eq28_refit, "(28) refitted");
    stats(&a, "86.80", "<0.0001", "0.9911", "0.9797", "Δω_MR");

    // (29) ΔT_out.
    let a = quadratic(&up("dT_out"));
    let eq29 = [
        ("1", "6313.72"), ("tha", "-651.8"), ("thb", "833.43"), ("thc", "-637.87"), ("tha*thb", "89.75"),
        ("thb*thc", "-71.95"), ("tha^2", "-14.92"), ("thb^2", "-78.87"), ("thc^2", "79.25"),
    ];
    check_equation(&a, &eq29, "(29)");
    stats(&a, "52.46", "<0.0001", "0.9854", "0.9666", "ΔT_out");

    // (30) Δτ_f. Table 9 prints R² = 0.9829, but its own adjusted R² 0.9753
    // implies R² = 1 − (1 − 0.9753)·7/16 = 0.9892: the seed swapped two digits.
    let a = quadratic(&up("dtau_f"));
    let eq30 = [
        ("1", "-1739.84"), ("tha", "-171.09"), ("thb", "846.96"), ("thc", "-233.04"), ("tha*thb", "26.77"),
        ("tha*thc", "0.004"), ("thb*thc", "-16.41"), ("tha^2", "-5.16"), ("thb^2", "-50.07"), ("thc^2", "22.98"),
    ];
    check_equation(&a, &eq30, "(30)");
    stats(&a, "71.21", "<0.0001", "0.9892", "0.9753", "Δτ_f");
}

fn check_equation_except(a: &shiftsweep::rsm::Analysis, eq: &[(&str, &str)], skip: &str, what: &str) {
    let kept: Vec<(&str, &str)> = eq.iter().copied().filter(|(n, _)| *n != skip).collect();
    let got = coefficients(a);
    for (name, value) in got.iter().filter(|(n, _)| n != skip) {
        let (_, v) = kept.iter().find(|(n, _)| n == name).unwrap();
        printed(*value, v, &format!("{what} {name}"));
    }
}

#[test]
fn downshift_backward_elimination_gives_equations_31_to_33_and_table_11() {
    // (31) ΔΩe = −468.61 + 24.13·tlb − 10.16·tlc (signs restored).
    let a = analyse(&down("dOmega_e"), ModelChoice::Order(Order::Quadratic), Some(0.1)).unwrap();
    check_equation(&a, &[("1", "-468.61"), ("tlb", "24.13"), ("tlc", "-10.16")], "(31)");
    assert_eq!(a.anova.terms.len(), 3);
    stats(&a, "8.05", "0.0047", "0.5348", "0.4683", "ΔΩe");

    // (32) ΔT_in: elimination drops only tla*tlb and tla*tlc. The seed prints
    // tla's coefficient as −1512.67; Table 10 gives −1512.689 (numpy agrees),
    // and every other coefficient of (32) matches to the digit, so the seed's
    // last two digits are a misprint.
    let a = analyse(&down("dT_in"), ModelChoice::Order(Order::Quadratic), Some(0.1)).unwrap();
    let eq32 = [
        ("1", "70489.29"), ("tla", "-1512.69"), ("tlb", "-3095.85"), ("tlc", "1388.96"), ("tlb*tlc", "-49.26"),
        ("tla^2", "16.27"), ("tlb^2", "61.77"), ("tlc^2", "8.37"),
    ];
    check_equation(&a, &eq32, "(32)");
    assert_eq!(a.removed.len(), 2);
    assert_eq!(a.anova.terms.len(), 8);
    // Table 11 lists ΔT_in's full quadratic.
    stats(&quadratic(&down("dT_in")), "20.48", "0.0003", "0.9634", "0.9164", "ΔT_in");

    // (33) Δω_MR = −30.83 + 1.71·tlb − 0.7·tlc.
    let a = analyse(&down("domega_MR"), ModelChoice::Order(Order::Quadratic), Some(0.1)).unwrap();
    check_equation(&a, &[("1", "-30.83"), ("tlb", "1.71"), ("tlc", "-0.7")], "(33)");
    stats(&a, "7.84", "0.0052", "0.5283", "0.4609", "Δω_MR");
}
