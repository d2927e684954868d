//! The engines' speed governor (MODEL.md §6a) against §11's invariants: with
//! k_p = k_i = 0 every response is the open-loop engine's (held in
//! tests/data/open-loop.csv, written by the program before the governor
//! existed), the trims hold with z = 0, integral action is isochronous, and
//! where the commands saturate the lockstep integrator still converges to the
//! reference at RK4's order with the limits located.

use std::collections::HashMap;

use shiftsweep::integrate::reference::{self, EventKind, Tolerance};
use shiftsweep::integrate::{Precision, budget, lockstep};
use shiftsweep::metrics::{Status, catalogue};
use shiftsweep::model::{Model, Params, ix};
use shiftsweep::sweep::shipped;
use shiftsweep::workprecision;

fn model(overrides: &[String]) -> Model {
    let mut p = Params::default();
    for o in overrides {
        p.apply_override(o).unwrap();
    }
    Model::new(p).unwrap()
}

/// The seed's 17 upshift and 17 downshift strategies (Tables 6 and 7) and
/// the default one, with `extra` overrides: (label, model).
fn paper_strategies(extra: &[&str]) -> Vec<(String, Model)> {
    let mut out = vec![("default".to_string(), Params::default())];
    for plan in shipped::paper() {
        for (i, point) in plan.points.iter().enumerate() {
            out.push((format!("{}/{i}", plan.name), plan.params_at(point).unwrap()));
        }
    }
    out.into_iter()
        .map(|(label, mut p)| {
            for s in extra {
                p.apply_override(s).unwrap();
            }
            (label, Model::new(p).unwrap())
        })
        .collect()
}

/// tests/data/open-loop.csv: per label and precision, response name → value
/// (empty: none), as `shiftsweep simulate --json` printed them at 01ad8ba.
fn open_loop() -> HashMap<(String, String), HashMap<String, Option<f64>>> {
    let text = include_str!("../data/open-loop.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            let values = header[2..]
                .iter()
                .zip(&cells[2..])
                .map(|(h, c)| (h.to_string(), c.parse().ok()))
                .collect();
            ((cells[0].to_string(), cells[1].to_string()), values)
        })
        .collect()
}

/// §11: with k_p = k_i = 0 every response of the 35 strategies equals the
/// open-loop engine's, bit for bit in f64 (and to the f32 digits the file
/// holds in f32): the raw command is 0·z + (0·e + Fue_k) = Fue_k exactly, so
/// nothing downstream can differ.
#[test]
fn zero_gains_give_the_open_loop_engine() {
    let want = open_loop();
    let runs = paper_strategies(&[
        "engine.governor.kp=0",
        "engine.governor.ki=0",
        "clutch.pressure_max=1.2e6",
    ]);
    let models: Vec<Model> = runs.iter().map(|(_, m)| m.clone()).collect();
    let cat = catalogue();
    let mut compared = 0;
    for precision in [Precision::F64, Precision::F32] {
        let got = lockstep::run(&models, precision).unwrap();
        for ((label, _), o) in runs.iter().zip(&got) {
            let key = (label.clone(), precision.name().to_string());
            let old = want.get(&key).unwrap_or_else(|| panic!("{key:?} not held"));
            for (r, v) in cat.iter().zip(&o.responses) {
                let Some(w) = old.get(&r.name()) else {
                    continue; // rise and dip came with the governor
                };
                // `simulate --json` printed an f32 run's values to f32's
                // shortest round trip: compared as f32 there.
                let bits = |x: Option<f64>| match precision {
                    Precision::F64 => x.map(f64::to_bits),
                    Precision::F32 => x.map(|x| (x as f32).to_bits() as u64),
                };
                assert_eq!(
                    bits(*v),
                    bits(*w),
                    "{label} {}: {}: {v:?} against {w:?}",
                    precision.name(),
                    r.name()
                );
                compared += 1;
            }
        }
    }
    assert!(compared >= 2 * 35 * 70, "{compared} values compared");
}

/// §6a and §11: the trims hold with e = 0 and z = 0. Up to 8 s nothing is
/// scheduled, so with the governor's gains on z stays 0 (e is exactly 0
/// while Ωe is exactly Ω_e0; `model::rhs` checks both gears' derivatives).
#[test]
fn the_integral_stays_zero_at_the_trim() {
    let m = model(&[
        "engine.governor.kp=3".into(),
        "engine.governor.ki=2".into(),
        "sim.t_end=8".into(),
        "windows.up=[0, 4]".into(),
        "windows.down=[4, 8]".into(),
    ]);
    let mut worst = 0.0f64;
    reference::run_sampled(&m, Tolerance::default(), &mut |s| {
        worst = worst.max(s.state[ix::Z].abs());
    });
    assert!(worst <= 1e-12, "z reached {worst:e}");
}

/// A load step at fixed schedules: the pitch ramps from θ_L to θ_H at 9–12 s
/// while the fuel schedule, the clutch and the downshift stay put (their
/// ramps start after t_end). The open-loop engine settles at a new speed;
/// proportional action alone leaves a droop; with integral action the
/// engine comes back to Ω_e0 (isochronous, §11).
#[test]
fn integral_action_is_isochronous() {
    let step = |gains: [&str; 2]| {
        let mut sets: Vec<String> = [
            "schedule.up.pit1.start=9",
            "schedule.up.fue1.start=100",
            "schedule.up.fue2.start=100",
            "schedule.up.hyd.start=100",
            "schedule.down.fue1.start=100",
            "schedule.down.fue2.start=100",
            "schedule.down.hyd.start=100",
            "schedule.down.pit1.start=100",
            "schedule.down.pit2.start=100",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        sets.extend(gains.iter().map(|s| s.to_string()));
        let m = model(&sets);
        let mut last = 0.0;
        reference::run_sampled(&m, Tolerance::default(), &mut |s| {
            last = s.state[ix::OMEGA_E];
        });
        (last - m.params.speed_rated) / m.params.speed_rated
    };
    let open = step(["engine.governor.kp=0", "engine.governor.ki=0"]);
    let proportional = step(["engine.governor.kp=2", "engine.governor.ki=0"]);
    let integral = step(["engine.governor.kp=2", "engine.governor.ki=1"]);
    eprintln!("speed error at 60 s: open {open:e}, P {proportional:e}, PI {integral:e}");
    assert!(
        open.abs() > 1e-2,
        "the step moves the open-loop engine: {open}"
    );
    assert!(
        proportional.abs() < 0.5 * open.abs() && proportional.abs() > 1e-3,
        "proportional action leaves a droop: {proportional} (open {open})"
    );
    assert!(integral.abs() < 1e-6, "integral action: {integral}");
}

/// A fuel limit low enough that the upshift saturates both commands: the
/// reference locates every reach and leave of a limit, the f64 lockstep
/// integrator lands within `reference_tolerance` of it at 1 ms, and from
/// 4 ms to 1 ms its worst error falls at order ≥ 3, as without the limits.
#[test]
fn saturating_commands_converge_to_the_reference() {
    let saturating = [
        "engine.governor.kp=4",
        "engine.governor.ki=2",
        "engine.fuel_max=0.62",
    ];
    let mut params = vec![model(&saturating.map(String::from)).params];
    params.extend(
        workprecision::draw(&shipped::paper(), 6, 0x90)
            .unwrap()
            .into_iter()
            .map(|mut p| {
                for s in saturating {
                    p.apply_override(s).unwrap();
                }
                p
            }),
    );
    let base = Model::new(params[0].clone()).unwrap();
    let run = reference::run(&base, Tolerance::default());
    let clamps = run
        .events
        .iter()
        .filter(|e| e.kind == EventKind::FuelClamp)
        .count();
    let frees = run
        .events
        .iter()
        .filter(|e| e.kind == EventKind::FuelFree)
        .count();
    assert!(clamps >= 2 && frees >= 2, "{:?}", run.events);
    let cat = catalogue();
    let mut worst = Vec::new();
    for dt in [4e-3, 1e-3] {
        let models = workprecision::at_dt(&params, dt).unwrap();
        let want = workprecision::reference_outcomes(&models, &|_| {});
        let got = lockstep::run(&models, Precision::F64).unwrap();
        let mut relative = 0.0f64;
        for (k, m) in models.iter().enumerate() {
            assert_eq!(got[k].status, want[k].status, "run {k} at dt {dt}");
            assert_eq!(got[k].status, Status::Ok, "run {k} at dt {dt}");
            for (i, r) in cat.iter().enumerate() {
                let (Some(x), Some(y)) = (got[k].responses[i], want[k].responses[i]) else {
                    continue;
                };
                if !workprecision::Class::of(*r).absolute() {
                    relative = relative.max(workprecision::error(m, *r, x, y));
                }
                if dt == 1e-3 {
                    crate::common::assert_near_reference(m, *r, x, y, &format!("run {k}"));
                }
            }
        }
        worst.push(relative);
    }
    assert!(
        worst[0] >= 64.0 * worst[1],
        "worst relative errors {worst:?}"
    );
}

/// f32 against f64 within the budget where the commands saturate.
#[test]
fn saturating_f32_within_budget() {
    let models: Vec<Model> = paper_strategies(&[
        "engine.governor.kp=4",
        "engine.governor.ki=2",
        "engine.fuel_max=0.62",
    ])
    .into_iter()
    .map(|(_, m)| m)
    .collect();
    let low = lockstep::run(&models, Precision::F32).unwrap();
    let high = lockstep::run(&models, Precision::F64).unwrap();
    for (i, m) in models.iter().enumerate() {
        if let Err(v) = budget::check(m, &low[i], &high[i]) {
            panic!("run {i}: {v:#?}");
        }
    }
}
