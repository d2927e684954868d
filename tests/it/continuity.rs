//! Responses continuous in every parameter (MODEL.md §9): the extremes and
//! rates see the located switches, so no response jumps or teeth where a
//! clutch switch crosses a sample time. Fine one-dimensional scans across
//! many lock and unlock crossings, in model parameters and in strategy
//! factors, on the f64 CPU twin and on the f64 kernel; and the responses that
//! peak at the lock, whatever the switch's phase on the grid.
//!
//! The criteria, and why:
//! - **No jump.** A response that is continuous has neighbour steps that
//!   shrink as the scan is refined; a jump keeps its size at every
//!   resolution. So every neighbour step of a response over 4× its median
//!   step is refined twice (32 steps inside it, then 32 inside the largest
//!   of those: 1/1,024 of the scan's spacing), and the largest step found
//!   must be under a quarter of the coarse one; a response present at some
//!   points and missing at others fails too. A continuous response passes unless its slope varies by
//!   more than 256× inside one coarse step; a jump J fails whenever J is over
//!   a quarter of its coarse step (on main, `up.friction_torque.overshoot`
//!   drops by 0.42 N·m at each of the 33 lock crossings of the μ_d scan).
//! - **No tooth at a switch.** A response whose extreme sits at a switch
//!   (τ_f jumps at the lock, T_in peaks there with a kink) sampled on the
//!   grid alone depends on where the switch falls between two samples: by
//!   the jump, or by |ẏ|·dt at a kink, once per grid crossing (on main,
//!   `up.input_torque.overshoot` teeth by up to 0.13 N·m). With the switch
//!   instant sampled it does not depend on that phase at all. So the whole
//!   shift (every schedule start) is translated by 32 fractions of one step,
//!   τ = j·dt/32: the same physics at 32 grid phases. What the translation
//!   does to the physics itself (the windows stay put, so the signals at
//!   their ends move by ẏ·τ) is linear in τ and fitted out; what is left,
//!   the grid's part, must be at rounding level (1e-9 relative; on main it
//!   is 1e-3).

use shiftsweep::backend::Backend;
use shiftsweep::gpu::GpuLockstep;
use shiftsweep::integrate::{Precision, budget, lockstep};
use shiftsweep::metrics::{Metric, Outcome, Response, Status, catalogue, response_index};
use shiftsweep::model::{Model, Params};

/// One scan: `key` over [lo, hi] on the defaults with `base` set.
#[derive(Clone, Copy)]
struct Scan {
    key: &'static str,
    lo: f64,
    hi: f64,
    base: &'static [&'static str],
}

const fn scan(key: &'static str, lo: f64, hi: f64) -> Scan {
    Scan {
        key,
        lo,
        hi,
        base: &[],
    }
}

/// The governor's gains where its commands saturate (MODEL.md §6a): a fuel
/// limit low enough that both engines reach it in the upshift and leave it.
const SATURATING: &[&str] = &[
    "engine.governor.kp=4",
    "engine.governor.ki=2",
    "engine.fuel_max=0.62",
];

/// The scans: a model parameter that moves the lock (μ_d, the issue's), one
/// that moves both the lock and the unlock (p_max), the strategy factors
/// t_hb and t_lb, which move the lock and the unlock, and the governor's
/// proportional gain where its commands saturate, which moves the limits'
/// switches. (A scan of k_i over [1.9, 2.1] there finds one point, k_i =
/// 1.9828, where the downshift's rotor-speed overshoot lies 7e-5 rad/s off
/// its neighbours while the reference's is smooth: an open defect where both
/// engines reach and leave their limits within 20 µs.)
const SCANS: [Scan; 5] = [
    scan("clutch.mu_dynamic", 0.072, 0.074),
    scan("clutch.pressure_max", 1.19e6, 1.21e6),
    scan("schedule.up.hyd.start", 12.0, 12.05),
    scan("schedule.down.hyd.start", 41.0, 41.05),
    Scan {
        base: SATURATING,
        ..scan("engine.governor.kp", 3.9, 4.1)
    },
];

/// Points per scan.
const POINTS: usize = 1001;
/// Steps per refinement level, and the levels of the CPU twin's test.
const REFINE: usize = 32;
const LEVELS: usize = 2;

fn model(overrides: &[String]) -> Model {
    let mut p = Params::default();
    for o in overrides {
        p.apply_override(o).unwrap();
    }
    Model::new(p).unwrap()
}

/// n points from a to b, the ends included.
fn points(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

fn at(scan: &Scan, x: f64) -> Model {
    let mut sets: Vec<String> = scan.base.iter().map(|s| s.to_string()).collect();
    sets.push(format!("{}={x:?}", scan.key));
    model(&sets)
}

/// The largest |v_(i+1) − v_i| and its i.
fn largest_step(v: &[f64]) -> (usize, f64) {
    v.windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .enumerate()
        .fold((0, 0.0), |a, (i, d)| if d > a.1 { (i, d) } else { a })
}

/// Response `r` of every outcome (each run `ok`, the response present).
fn column(outcomes: &[Outcome], r: usize) -> Option<Vec<f64>> {
    outcomes.iter().map(|o| o.responses[r]).collect()
}

type Runner<'a> = &'a dyn Fn(&[Model]) -> Vec<Outcome>;

/// The rounding floor of response r's steps: 1e-9 of its largest value or
/// of its signal's condition scale (`budget::condition_scales`; over dt for
/// a rate), whichever is larger. A response that is zero up to rounding
/// (the upshift's one-way-clutch overshoot, ~1e-11 N·m) has steps below it.
fn floor(r: Response, v: &[f64]) -> f64 {
    let m = Model::default();
    let largest = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let scale = match r {
        Response::Signal { signal, metric, .. } => {
            let c = budget::condition_scales(&m)[signal];
            if metric == Metric::PeakRate {
                c / m.params.dt
            } else {
                c
            }
        }
        Response::Event { .. } => 0.0,
    };
    1e-9 * largest.max(scale)
}

/// Steps larger than this multiple of a response's median step (and above
/// its rounding floor) are refined: every one, not only the largest, so a
/// jump beside a larger smooth step is not missed.
const OUTLIER: f64 = 4.0;

/// The median of `v` (which is not empty).
fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// The responses `keep` selects of a scan of `key` over [lo, hi]: every
/// neighbour step over [`OUTLIER`] × the median step, refined `levels`
/// times, shrinks below a quarter of its size; and no response goes missing
/// (present at some points of the scan or its refinements and not at
/// others). Returns the scan's outcomes.
fn no_jump(
    run: Runner,
    scan: Scan,
    keep: &dyn Fn(&str) -> bool,
    levels: usize,
    what: &str,
) -> Vec<Outcome> {
    let (key, xs) = (scan.key, points(scan.lo, scan.hi, POINTS));
    let outcomes = run(&xs.iter().map(|&x| at(&scan, x)).collect::<Vec<_>>());
    assert!(outcomes.iter().all(|o| o.status == Status::Ok), "{what}");
    let cat = catalogue();
    let mut missing: Vec<String> = Vec::new();
    // Per suspicious step: (response, its interval, its coarse step).
    let mut open: Vec<(usize, f64, f64, f64)> = Vec::new();
    for (r, response) in cat.iter().enumerate() {
        let present = outcomes.iter().filter(|o| o.responses[r].is_some()).count();
        if present == 0 {
            continue; // never defined here (an event that does not occur)
        }
        let Some(v) = column(&outcomes, r) else {
            missing.push(format!(
                "{} is missing at {} of {} points",
                response.name(),
                outcomes.len() - present,
                outcomes.len()
            ));
            continue;
        };
        if !keep(&response.name()) {
            continue;
        }
        let steps: Vec<f64> = v.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        // Steps at rounding level say nothing either way.
        let least = floor(*response, &v).max(OUTLIER * median(&steps));
        for (i, &step) in steps.iter().enumerate() {
            if step > least {
                open.push((r, xs[i], xs[i + 1], step));
            }
        }
    }
    assert!(missing.is_empty(), "{what}: {}", missing.join("\n"));
    let mut found: Vec<f64> = vec![0.0; open.len()];
    let mut spans: Vec<(f64, f64)> = open.iter().map(|&(_, a, b, _)| (a, b)).collect();
    for _ in 0..levels {
        if spans.is_empty() {
            break; // no step stands out: nothing to refine
        }
        // Each distinct interval is run once for every response refined in it.
        let mut distinct: Vec<(f64, f64)> = spans.clone();
        distinct.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
        distinct.dedup();
        let fine: Vec<Vec<f64>> = distinct
            .iter()
            .map(|&(a, b)| points(a, b, REFINE + 1))
            .collect();
        let models: Vec<Model> = fine.iter().flatten().map(|&x| at(&scan, x)).collect();
        let got = run(&models);
        let chunks: Vec<&[Outcome]> = got.chunks(REFINE + 1).collect();
        for (j, span) in spans.iter_mut().enumerate() {
            let k =
                distinct.binary_search_by(|x| x.0.total_cmp(&span.0).then(x.1.total_cmp(&span.1)));
            let k = k.expect("every span is among the distinct ones");
            let Some(v) = column(chunks[k], open[j].0) else {
                missing.push(format!(
                    "{} goes missing inside [{}, {}]",
                    cat[open[j].0].name(),
                    span.0,
                    span.1
                ));
                continue;
            };
            let (i, step) = largest_step(&v);
            found[j] = step;
            *span = (fine[k][i], fine[k][i + 1]);
        }
    }
    assert!(missing.is_empty(), "{what}: {}", missing.join("\n"));
    eprintln!("{what}: {} steps refined", open.len());
    let jumps: Vec<String> = open
        .iter()
        .zip(&found)
        .filter(|((.., coarse), fine)| **fine > 0.25 * coarse)
        .map(|((r, a, _, coarse), fine)| {
            format!(
                "{} near {key} = {a}: a step of {coarse:e} refined {} times is still {fine:e}",
                cat[*r].name(),
                REFINE.pow(levels as u32)
            )
        })
        .collect();
    assert!(jumps.is_empty(), "{what}: {}", jumps.join("\n"));
    outcomes
}

/// How many grid samples the first event `name` crossed over a scan.
fn crossings(outcomes: &[Outcome], name: &str) -> f64 {
    let t = column(outcomes, response_index(name).unwrap()).unwrap();
    let (a, b) = t
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    (b - a) / Params::default().dt
}

/// The f64 CPU twin: no response jumps in any scan, and the scans cross the
/// grid many times (each crossing was a jump or a tooth before).
#[test]
fn no_response_jumps_in_fine_scans() {
    let run = |m: &[Model]| lockstep::run(m, Precision::F64).unwrap();
    let mut lock = 0.0f64;
    let mut unlock = 0.0f64;
    for scan in SCANS {
        let o = no_jump(
            &run,
            scan,
            &|_| true,
            LEVELS,
            &format!("CPU f64, {}", scan.key),
        );
        let (l, u) = (
            crossings(&o, "up.lock_time"),
            crossings(&o, "down.unlock_time"),
        );
        eprintln!(
            "{}: the lock crosses {l:.0} samples, the unlock {u:.0}",
            scan.key
        );
        lock = lock.max(l);
        unlock = unlock.max(u);
    }
    assert!(lock >= 30.0 && unlock >= 30.0, "{lock} {unlock}");
}

/// The f64 kernel (lavapipe in CI) over the p_max scan, which moves both the
/// lock and the unlock: the responses of the signals that jump or kink at a
/// switch (τ_f, T_in, ω_R2) without a jump under one refinement, and at every
/// point within `gpu::f64_twin_tolerance` of the CPU twin's (so the kernel's are the
/// twin's continuous ones, to rounding; `gpu::f64_kernel_matches_twin`
/// checks every response). Fewer runs than the twin's test: lavapipe runs
/// the f64 kernel at some 40 runs/s.
#[test]
fn no_response_jumps_on_the_kernel() {
    let Some(kernel) = crate::gpu::kernel(Precision::F64) else {
        return;
    };
    let gpu = GpuLockstep::with_parts(kernel, usize::MAX);
    let run = |m: &[Model]| gpu.run(m, &|_| {}).unwrap();
    let switching = |name: &str| {
        ["friction_torque", "input_torque", "ring2_speed"]
            .iter()
            .any(|s| name.contains(s))
    };
    let scan = SCANS[1];
    let got = no_jump(&run, scan, &switching, 1, "kernel f64, p_max");
    let xs = points(scan.lo, scan.hi, POINTS);
    let models: Vec<Model> = xs.iter().map(|&x| at(&scan, x)).collect();
    let twin = lockstep::run(&models, Precision::F64).unwrap();
    let cat = catalogue();
    for ((m, a), b) in models.iter().zip(&got).zip(&twin) {
        for (r, (x, y)) in cat.iter().zip(a.responses.iter().zip(&b.responses)) {
            if !switching(&r.name()) {
                continue;
            }
            match (x, y) {
                (Some(x), Some(y)) => {
                    let tol = crate::gpu::f64_twin_tolerance(m, *r, *y);
                    assert!((x - y).abs() <= tol, "{}: {x} vs {y}", r.name());
                }
                _ => assert_eq!(x, y, "{}", r.name()),
            }
        }
    }
}

/// The responses whose extreme sits at the lock or the unlock of the default
/// shifts do not depend on where the switch falls between two samples: 32
/// translations of both shifts by fractions of a step (see the module's
/// criteria).
#[test]
fn extremes_at_a_switch_do_not_depend_on_the_grid() {
    let p = Params::default();
    let starts = [
        ("schedule.up.fue1.start", p.up_fue1_start),
        ("schedule.up.fue2.start", p.up_fue2_start),
        ("schedule.up.hyd.start", p.up_hyd_start),
        ("schedule.up.pit1.start", p.up_pit1_start),
        ("schedule.up.pit2.start", p.up_pit2_start),
        ("schedule.down.fue1.start", p.down_fue1_start),
        ("schedule.down.fue2.start", p.down_fue2_start),
        ("schedule.down.hyd.start", p.down_hyd_start),
        ("schedule.down.pit1.start", p.down_pit1_start),
        ("schedule.down.pit2.start", p.down_pit2_start),
    ];
    let taus = points(0.0, p.dt * 31.0 / 32.0, 32);
    let models: Vec<Model> = taus
        .iter()
        .map(|tau| {
            let moved: Vec<String> = starts
                .iter()
                .map(|(k, t)| format!("{k}={:?}", t + 3e-4 + tau))
                .collect();
            model(&moved)
        })
        .collect();
    let outcomes = lockstep::run(&models, Precision::F64).unwrap();
    for name in [
        "up.friction_torque.overshoot",
        "up.friction_torque.peak_to_peak",
        "up.input_torque.overshoot",
        "down.friction_torque.overshoot",
        "down.friction_torque.peak_to_peak",
    ] {
        let v = column(&outcomes, response_index(name).unwrap()).unwrap();
        // Least-squares line through (τ, v); the residual is the grid's part.
        let n = v.len() as f64;
        let (mt, mv) = (taus.iter().sum::<f64>() / n, v.iter().sum::<f64>() / n);
        let sxy: f64 = taus.iter().zip(&v).map(|(t, y)| (t - mt) * (y - mv)).sum();
        let sxx: f64 = taus.iter().map(|t| (t - mt) * (t - mt)).sum();
        let slope = sxy / sxx;
        let grid = taus
            .iter()
            .zip(&v)
            .map(|(t, y)| (y - mv - slope * (t - mt)).abs())
            .fold(0.0, f64::max);
        eprintln!("{name}: {:.3e} relative at 32 grid phases", grid / mv.abs());
        assert!(
            grid <= 1e-9 * mv.abs(),
            "{name} depends on the lock's grid phase by {grid:e} (value {mv})"
        );
    }
}
