//! `shiftsweep sensitivity` as a user runs it: the JSON contract, a factor
//! the responses cannot depend on (a downshift time, after the upshift
//! window) gets indices of exactly zero on the simulator, the surface's
//! indices match the closed forms of the linear function it is fitted to,
//! the CSV, and a resumed scheme that gives the same numbers.

use std::path::Path;

use crate::common::{shiftsweep, stderr};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

const SPEC: &str = include_str!("../data/sobol-sensitivity.toml");

#[test]
fn indices_of_the_simulator_and_of_the_surface() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("sobol.toml");
    std::fs::write(&spec, SPEC).unwrap();
    // The design's results the surfaces are fitted to: a known linear
    // function (and a trace of the dummy, so that the fit is not exact).
    let plan = shiftsweep::sweep::SweepPlan::parse(SPEC, "sobol.toml").unwrap();
    let mut data = String::from(
        "run,tha,thb,dummy,status,up.engine_speed.overshoot,up.friction_torque.overshoot\n",
    );
    for (r, x) in plan.points.iter().enumerate() {
        let y = 2.0 * x[0] + 10.0 * x[1] + 1e-6 * (x[2] - 45.0) * r as f64;
        data.push_str(&format!("{r},{},{},{},ok,{y:?},{y:?}\n", x[0], x[1], x[2]));
    }
    let design = dir.path().join("design.csv");
    std::fs::write(&design, data).unwrap();
    let runs = dir.path().join("runs/saltelli.csv");
    let table = dir.path().join("indices.csv");
    let args = |extra: &[&'static str]| {
        let mut a: Vec<String> = [
            "sensitivity",
            s(&spec),
            "--samples",
            "256",
            "--backend",
            "cpu",
            "--quiet",
            "--json",
            "--runs",
            s(&runs),
            "--out",
            s(&table),
            "--data",
            s(&design),
        ]
        .iter()
        .map(|x| x.to_string())
        .collect();
        a.extend(extra.iter().map(|x| x.to_string()));
        a
    };
    let run = |extra: &[&'static str]| {
        let a = args(extra);
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        shiftsweep(&refs)
    };
    let o = run(&[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();

    // 256·(3 + 2) runs, kept.
    let kept = std::fs::read_to_string(&runs).unwrap();
    assert_eq!(kept.lines().count(), 1 + 256 * 5);

    for r in ["up.engine_speed.overshoot", "up.friction_torque.overshoot"] {
        let f = &v[r];
        for name in ["tha", "thb", "dummy"] {
            for key in ["S1", "ST"] {
                assert!(f[name][key].is_f64(), "{r} {name} {key}: {}", f[name]);
                assert_eq!(f[name][format!("{key}_ci")].as_array().unwrap().len(), 2);
                assert!(f[name]["surface"][key].is_f64(), "{r} {name}: {}", f[name]);
            }
        }
        // f(A_B^(dummy)) = f(A) run by run: both estimators, and their
        // bootstrap intervals, are exactly zero.
        let d = &f["dummy"];
        assert_eq!(d["S1"], 0.0, "{r}: {d}");
        assert_eq!(d["ST"], 0.0, "{r}: {d}");
        assert_eq!(d["ST_ci"], serde_json::json!([0.0, 0.0]), "{r}: {d}");
        // The surface here is fitted to the data given (--data): y = 2·tha +
        // 10·thb, plus a trace of the dummy. Sobol' indices of a linear
        // function of uniform inputs: S_i = S_Ti = a_i²·Var(x_i) / Σ a_j²·Var(x_j),
        // Var(x) = (high − low)²/12: 3 / (3 + 25/3) for tha, 25/3 / (3 + 25/3)
        // for thb. The bootstrap interval is the estimate's 95 % error range
        // (conservative on a Sobol' sequence, whose error it cannot see), so
        // the closed form must lie inside it.
        //
        // The interval must also be as narrow as N = 256 rows allow. With
        // zᵢ = aᵢ(xᵢ − mᵢ) uniform on [−c, c] (E z² = v = c²/3, E z⁴ = 9v²/5)
        // and S = v/V, the estimators are means of N independent summands
        // (the bootstrap treats rows so) whose standard deviations are:
        // - Jansen's total, (z_A − z_B)²/2V: E d⁴ = 2E z⁴ + 6v² = 9.6v², so
        //   sd = √(9.6 − 4)/2 · S = 1.183·S;
        // - the first order, (z_B + R)(z_B − z_A)/V with R the other factors'
        //   part (variance V − v): E[(·)²] = 2.8v² + 2v(V − v), so
        //   sd = √(2S − 0.2S²).
        // A 95 % interval spans about 2·1.96·sd/√N; half as much again
        // covers the bootstrap's own noise and the estimated V.
        let total: f64 = 3.0 + 25.0 / 3.0;
        let n = 256f64;
        for (name, exact) in [("tha", 3.0 / total), ("thb", 25.0 / 3.0 / total)] {
            for (key, sd) in [
                ("S1", (2.0 * exact - 0.2 * exact * exact).sqrt()),
                ("ST", ((9.6f64 - 4.0).sqrt() / 2.0) * exact),
            ] {
                let ci = &f[name]["surface"][format!("{key}_ci")];
                let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
                assert!(
                    lo <= exact && exact <= hi,
                    "{r}: surface {key}({name}) in [{lo}, {hi}], exact {exact}"
                );
                let width = 1.5 * 2.0 * 1.96 * sd / n.sqrt();
                assert!(
                    hi - lo <= width,
                    "{r}: surface {key}({name}) interval [{lo}, {hi}] wider than {width}"
                );
            }
        }
        let sd = d["surface"]["ST"].as_f64().unwrap();
        assert!(sd.abs() < 1e-4, "{r}: surface ST(dummy) = {sd}");
        // The variance is all the real factors': their total indices sum to
        // at least 1 in theory; the margin covers 256 samples' error.
        let st = f["tha"]["ST"].as_f64().unwrap() + f["thb"]["ST"].as_f64().unwrap();
        assert!(st > 0.5, "{r}: ST(tha) + ST(thb) = {st}");
    }

    let csv = std::fs::read_to_string(&table).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 3 * 2);
    assert!(csv.starts_with("response,factor,source,S1,S1_lo,S1_hi,ST,ST_lo,ST_hi,complete\n"));

    // The finished scheme is reused, not rerun: the same numbers.
    let again = run(&["--resume"]);
    assert!(again.status.success(), "{}", stderr(&again));
    assert_eq!(again.stdout, o.stdout);
}

#[test]
fn sensitivity_refuses_too_few_samples() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("sobol.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let o = shiftsweep(&["sensitivity", s(&spec), "--samples", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--samples"), "{}", stderr(&o));
}
