//! Physics checks of MODEL.md §11: trim, gear ratios, events, the energy ledger,
//! convergence of the lockstep integrator to the reference, the f32 budget, and
//! the run statuses of §10.

use shiftsweep::backend::{Backend, CpuLockstep};
use shiftsweep::integrate::reference::{self, EventKind, Tolerance};
use shiftsweep::integrate::{Precision, budget, lockstep};
use shiftsweep::metrics::{Metric, Response, Status, catalogue};
use shiftsweep::model::rhs::{ClutchMode, sig};
use shiftsweep::model::{Model, Params, ix};
use shiftsweep::sweep::shipped;
use shiftsweep::workprecision::{self, Class};

fn model(overrides: &[&str]) -> Model {
    let mut p = Params::default();
    for o in overrides {
        p.apply_override(o).unwrap();
    }
    Model::new(p).unwrap()
}

fn tol(rtol: f64) -> Tolerance {
    Tolerance {
        rtol,
        ..Default::default()
    }
}

/// The largest |y| of every signal over a reference run: the scale for absolute floors.
fn signal_scales(m: &Model) -> [f64; sig::N] {
    let mut scale = [0.0f64; sig::N];
    reference::run_sampled(m, tol(1e-10), &mut |s| {
        for (a, v) in scale.iter_mut().zip(s.signals) {
            *a = a.max(v.abs());
        }
    });
    scale
}

/// Up to t = 8 s nothing is scheduled (the first ramp starts at 9 s), so the
/// lockstep integrator must hold the trim: every signal's peak-to-peak stays at
/// rounding level. The trim's derivatives are ~1e-13 of their terms (the unit
/// test `trim_is_steady`), so over 8,000 steps a state moves ~1e-12 of its scale.
#[test]
fn lockstep_holds_the_trim() {
    let m = model(&["sim.t_end=8", "windows.up=[0, 4]", "windows.down=[4, 8]"]);
    let scales = signal_scales(&m);
    let o = lockstep::run(std::slice::from_ref(&m), Precision::F64)
        .unwrap()
        .remove(0);
    for r in catalogue() {
        if let Response::Signal {
            signal,
            metric: Metric::PeakToPeak,
            ..
        } = r
        {
            let v = o.responses[catalogue().iter().position(|x| *x == r).unwrap()].unwrap();
            assert!(v <= 1e-9 * scales[signal].max(1.0), "{}: {v}", r.name());
        }
    }
}

/// ω_S/ω_C = i_high while the clutch holds ring R2, = i_low in steady low gear.
#[test]
fn gear_ratios() {
    let m = Model::default();
    let p = &m.params;
    let mut locked_samples = 0;
    reference::run_sampled(&m, tol(1e-10), &mut |s| {
        let ratio = s.state[ix::OMEGA_S] / s.state[ix::OMEGA_C];
        if s.regime.mode == ClutchMode::Stuck {
            locked_samples += 1;
            assert!((ratio - p.ratio_high).abs() < 1e-9, "t = {}: {ratio}", s.t);
        }
        if s.t <= 8.9 {
            assert!((ratio - p.ratio_low).abs() < 1e-9, "t = {}: {ratio}", s.t);
        }
    });
    assert!(locked_samples > 20_000, "{locked_samples}");
    // The lockstep twin: ring R2 stays at rest (a2·ω = 0 ⇔ ω_S = i_high·ω_C)
    // from its lock to its unlock, to rounding of the 628 rad/s terms.
    let o = lockstep::run(std::slice::from_ref(&m), Precision::F64)
        .unwrap()
        .remove(0);
    let (lock, unlock) = (
        o.get("up.lock_time").unwrap(),
        o.get("down.unlock_time").unwrap(),
    );
    lockstep::run_one(&m, Precision::F64, &mut |k, s| {
        let t = k as f64 * p.dt;
        if t > lock + 1e-9 && t < unlock - 1e-9 {
            assert!(
                s[sig::RING2_SPEED].abs() < 1e-9 * p.speed_rated,
                "t = {t}: {}",
                s[sig::RING2_SPEED]
            );
        }
    });
}

/// The default schedule: one lock (in `up`), one unlock and one engagement (in
/// `down`), one release (in `up`), nothing else; the lockstep run sees the same.
#[test]
fn default_schedule_events() {
    let m = Model::default();
    let r = reference::run(&m, tol(1e-10));
    let count = |k: EventKind| r.events.iter().filter(|e| e.kind == k).count();
    assert_eq!(count(EventKind::Lock), 1, "{:?}", r.events);
    assert_eq!(count(EventKind::Unlock), 1, "{:?}", r.events);
    assert_eq!(count(EventKind::Engage), 1, "{:?}", r.events);
    assert_eq!(count(EventKind::Release), 1, "{:?}", r.events);
    assert_eq!(count(EventKind::SlipReversal), 0, "{:?}", r.events);
    assert_eq!(r.outcome.status, Status::Ok);
    let o = lockstep::run(&[m], Precision::F64).unwrap().remove(0);
    assert_eq!(o.status, Status::Ok);
    for (name, present) in [
        ("up.lock_time", true),
        ("up.release_time", true),
        ("up.unlock_time", false),
        ("up.engage_time", false),
        ("down.unlock_time", true),
        ("down.engage_time", true),
        ("down.lock_time", false),
        ("down.release_time", false),
    ] {
        assert_eq!(o.get(name).is_some(), present, "{name}");
        assert_eq!(r.outcome.get(name).is_some(), present, "{name} (reference)");
    }
}

/// §11's energy ledger with the reference integrator: stored (kinetic +
/// potential) + dissipated (shaft and mast dampers, clutch slip −τ_f·ω_R2,
/// one-way clutch −(k_o δ + k_o3 δ³ + τ_o)·ω_R1) + lock-projection loss −
/// engine work ∫(te1+te2)Ωe + aerodynamic work ∫(Q1ω_M1 + Q2ω_M2) stays constant.
/// Every term is integrated as a quadrature under the same error control, so
/// the ledger is good to the global error of the run; we allow 10·rtol of the
/// engine work.
#[test]
fn energy_ledger_closes() {
    let m = Model::default();
    let rtol = 1e-10;
    let (mut first, mut worst, mut last) = (None, 0.0f64, None);
    reference::run_sampled(&m, tol(rtol), &mut |s| {
        let total = s.ledger.total();
        let t0 = *first.get_or_insert(total);
        worst = worst.max((total - t0).abs());
        last = Some(s.ledger);
    });
    let l = last.unwrap();
    assert!(
        worst <= 10.0 * rtol * l.engine_work,
        "ledger drift {worst} J"
    );
    // The terms are not vacuous: each moves by far more than the drift.
    assert!(l.engine_work > 1e7 && l.aero_work > 1e7, "{l:?}");
    assert!(l.dissipated > 1e5, "{l:?}");
    // Stepping exactly onto the lock, the projection removes nothing.
    assert!(l.projection_loss.abs() < 1e-3, "{l:?}");
}

/// Convergence (§11, §8): with every switch and kink located, the f64
/// lockstep integrator approaches the reference sampled on the same grid at
/// RK4's order, event times included. Over the default run and 24 strategies
/// drawn over both shipped grids' ranges: at dt = 1 ms every event time within
/// 1e-5 s (MODEL.md §11) and every response within `reference_tolerance`; from
/// 4 ms to 1 ms the worst relative error and the worst event-time error each
/// fall by ≥ 4³ (order ≥ 3).
#[test]
fn lockstep_converges_to_reference() {
    let plans = [shipped::upshift_grid(), shipped::downshift_grid()];
    let mut params = vec![Params::default()];
    params.extend(workprecision::draw(&plans, 24, 0x5eed).unwrap());
    let cpu = CpuLockstep {
        precision: Precision::F64,
    };
    let cat = catalogue();
    let mut worst = Vec::new();
    for dt in [4e-3, 1e-3] {
        let models = workprecision::at_dt(&params, dt).unwrap();
        let want = workprecision::reference_outcomes(&models, &|_| {});
        let got = cpu.run(&models, &|_| {}).unwrap();
        let (mut relative, mut event) = (0.0f64, 0.0f64);
        for (k, m) in models.iter().enumerate() {
            assert_eq!(got[k].status, want[k].status, "run {k} at dt {dt}");
            for (i, r) in cat.iter().enumerate() {
                let (Some(x), Some(y)) = (got[k].responses[i], want[k].responses[i]) else {
                    continue;
                };
                let e = workprecision::error(m, *r, x, y);
                if Class::of(*r).absolute() {
                    event = event.max(e);
                } else {
                    relative = relative.max(e);
                }
                if dt == 1e-3 {
                    crate::common::assert_near_reference(m, *r, x, y, &format!("run {k}"));
                }
            }
        }
        if dt == 1e-3 {
            assert!(event <= 1e-5, "event times off by {event:e} s at 1 ms");
        }
        worst.push((relative, event));
    }
    let order = 64.0;
    assert!(
        worst[0].0 >= order * worst[1].0,
        "worst relative errors {worst:?}"
    );
    assert!(
        worst[0].1 >= order * worst[1].1,
        "worst event times {worst:?}"
    );
}

/// `n` strategies drawn over the seed's Tables 4 and 5 timing ranges (the
/// paper sweeps' factors), the model's defaults otherwise.
fn random_points(n: usize, seed: u64) -> Vec<Model> {
    workprecision::draw(&shipped::paper(), n, seed)
        .unwrap()
        .into_iter()
        .map(|p| Model::new(p).unwrap())
        .collect()
}

/// f32 lockstep against f64 lockstep within the budget of `integrate::budget`
/// (the error budget the GPU kernel has to meet), at the defaults and at 255
/// random points of the seed's timing ranges.
#[test]
fn f32_within_budget() {
    let mut models = vec![Model::default()];
    models.extend(random_points(255, 7));
    let low = lockstep::run(&models, Precision::F32).unwrap();
    let high = lockstep::run(&models, Precision::F64).unwrap();
    for (i, m) in models.iter().enumerate() {
        if let Err(v) = budget::check(m, &low[i], &high[i]) {
            panic!("run {i}: {v:#?}");
        }
    }
}

/// A lane's result does not depend on its group or its neighbours: the same
/// run alone (one lane) and as run 11 of a batch of 16 gives identical bits.
#[test]
fn lanes_are_independent() {
    let mut models = random_points(16, 3);
    let alone = lockstep::run_one(&models[11], Precision::F32, &mut |_, _| {});
    let batch = lockstep::run(&models, Precision::F32).unwrap();
    assert_eq!(alone, batch[11]);
    models.truncate(13);
    let alone = lockstep::run_one(&models[12], Precision::F64, &mut |_, _| {});
    assert_eq!(alone, lockstep::run(&models, Precision::F64).unwrap()[12]);
}

/// Every instruction set the lockstep integrator is compiled for, at its own
/// lanes per group (`SHIFTSWEEP_ISA` caps it; one this processor lacks falls
/// back to the widest it has), gives the same bytes in both precisions, on
/// both paper designs (17 runs: the last group padded at every width).
#[test]
fn every_instruction_set_gives_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for design in ["paper-upshift-bbd", "paper-downshift-bbd"] {
        let spec = root.join(format!("sweeps/{design}.toml"));
        for precision in ["f32", "f64"] {
            let mut files = Vec::new();
            for isa in ["baseline", "avx2", "avx512"] {
                let out = dir.path().join(format!("{design}-{precision}-{isa}.csv"));
                let o = std::process::Command::new(env!("CARGO_BIN_EXE_shiftsweep"))
                    .args(["sweep", spec.to_str().unwrap(), "--out"])
                    .arg(&out)
                    .args(["--backend", "cpu", "--precision", precision, "--quiet"])
                    .env(lockstep::ISA_ENV, isa)
                    .output()
                    .unwrap();
                assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
                // The cap took: the meta names the instruction set that ran,
                // which is the one asked for wherever the processor has it.
                let meta: serde_json::Value = serde_json::from_slice(
                    &std::fs::read(shiftsweep::results::sidecar(&out, ".meta.json")).unwrap(),
                )
                .unwrap();
                let adapter = meta["adapter"].as_str().unwrap();
                let ran = lockstep::Isa::parse(isa)
                    .filter(|i| i.register_bytes() <= lockstep::vector_isa().register_bytes())
                    .unwrap_or(lockstep::vector_isa());
                assert!(
                    adapter.contains(&format!("{}, ", ran.name())),
                    "{isa}: {adapter}"
                );
                files.push((isa, std::fs::read(&out).unwrap()));
            }
            for (isa, bytes) in &files[1..] {
                assert!(
                    *bytes == files[0].1,
                    "{design} {precision}: {isa} differs from baseline"
                );
            }
        }
    }
}

/// A cap that names no instruction set (a typo) is bad input: exit 2 with
/// the variable and the value named, before anything is written.
#[test]
fn an_unknown_instruction_set_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.csv");
    let spec =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/paper-upshift-bbd.toml");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_shiftsweep"))
        .args(["sweep", spec.to_str().unwrap(), "--out"])
        .arg(&out)
        .args(["--backend", "cpu", "--quiet"])
        .env(lockstep::ISA_ENV, "avx3")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("SHIFTSWEEP_ISA=\"avx3\"") && stderr.contains("avx2"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// A pressure too low for μ_s·N to reach the reaction torque: `no_lock`, with
/// the responses still reported, from every integrator.
#[test]
fn too_little_pressure_is_no_lock() {
    let m = model(&["clutch.pressure_max=2e5"]);
    let r = reference::run(&m, tol(1e-9)).outcome;
    let a = lockstep::run(std::slice::from_ref(&m), Precision::F32)
        .unwrap()
        .remove(0);
    let b = lockstep::run(std::slice::from_ref(&m), Precision::F64)
        .unwrap()
        .remove(0);
    for o in [&r, &a, &b] {
        assert_eq!(o.status, Status::NoLock);
        assert!(o.get("up.engine_speed.overshoot").is_some());
        assert!(o.get("up.lock_time").is_none());
    }
}

/// An unstable step (RK4 at dt = 0.1 s against ~30 Hz shaft modes) blows up:
/// `non_finite`, every response empty, no panic.
#[test]
fn blow_up_is_non_finite() {
    let m = model(&["sim.dt=0.1"]);
    for o in [
        lockstep::run(std::slice::from_ref(&m), Precision::F32)
            .unwrap()
            .remove(0),
        lockstep::run(std::slice::from_ref(&m), Precision::F64)
            .unwrap()
            .remove(0),
    ] {
        assert_eq!(o.status, Status::NonFinite);
        assert!(o.responses.iter().all(Option::is_none));
    }
}

/// Two switches inside one step: among the default run and random strategies,
/// one where two of the reference's located events (any kind, the one-way
/// clutch's separation and reload included) fall inside the same lockstep
/// step at dt = 4 ms; the lockstep run locates both in turn, so the event
/// times there match the reference within `reference_tolerance`.
#[test]
fn two_switches_in_one_step_are_both_located() {
    let dt = 4e-3;
    let mut candidates = vec![model(&[&format!("sim.dt={dt}")])];
    candidates.extend(random_points(64, 21).into_iter().map(|m| {
        let mut p = m.params.clone();
        p.apply_override(&format!("sim.dt={dt}")).unwrap();
        Model::new(p).unwrap()
    }));
    let found = candidates.iter().find_map(|m| {
        let r = reference::run(m, tol(1e-10));
        let shared = r
            .events
            .windows(2)
            .any(|w| (w[0].t / dt).floor() == (w[1].t / dt).floor());
        shared.then_some((m, r))
    });
    let (m, r) = found.expect("a strategy with two switches in one 4 ms step");
    let o = lockstep::run(std::slice::from_ref(m), Precision::F64)
        .unwrap()
        .remove(0);
    for (i, resp) in catalogue().iter().enumerate() {
        if let (Response::Event { event, .. }, Some(x), Some(y)) =
            (*resp, o.responses[i], r.outcome.responses[i])
            && event.time_index().is_some()
        {
            let tol = budget::reference_tolerance(m, *resp, y, Precision::F64, 0.0);
            assert!((x - y).abs() <= tol, "{}: {x} vs {y}", resp.name());
        }
    }
}
