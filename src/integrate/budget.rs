//! The f32 error budget: how far an f32 lockstep run (CPU twin or WGSL kernel)
//! may lie from the f64 lockstep run of the same algorithm, per response.
//!
//! Derivation. With unit roundoff u = 2⁻²⁴ ≈ 6e-8, three effects remain once the
//! state update is summed with compensation (lockstep.rs; the f64 run it is
//! measured against sums without it and drifts by at most 6.7e-12 of |y|
//! over a run, nothing next to these: `Element::COMPENSATED`):
//! 1. Evaluating a signal rounds the largest terms that cancel in it: T_in =
//!    k_in φ_in + c_in(Ωe − ω_S) carries c_in·Ωe ≈ 12,600 N·m of terms for an
//!    800 N·m result. Each signal s has such a condition scale C_s (below); a
//!    sample is good to a few ulps of C_s, and we allow 16·u·C_s per sample.
//!    Overshoot and peak-to-peak combine up to three samples (max, min, an end),
//!    so 2·16·u·C_s; a peak rate differences two samples and divides by dt, so
//!    2·16·u·C_s/dt.
//! 2. Rounding in the 60,000 steps perturbs the trajectory; the drivetrain is
//!    damped (engine droop, aerodynamic damping), so the perturbations do not
//!    grow but add up like a random walk over the steps: √N·u ≈ 1.5e-5 relative
//!    for N = 6e4. We allow 1e-4 relative, a factor ~7 for the amplification
//!    through the lightly damped shaft and mast modes (ζ ≈ 0.1). The walk is
//!    relative to the signal's level, not to a response that is a difference
//!    of two of its samples: an overshoot of the rotor speed, ~0.4 rad/s under
//!    the governor (MODEL.md §6a) at a level of ~37 rad/s, combines two
//!    samples seconds apart, each walked by up to √N·u of the level (measured:
//!    1.2e-4 rad/s, 3e-6 of the level, on the seed's strategy [16.5, 13, 9]
//!    with the commands saturating). So a band metric also gets √N·u·C_s.
//! 3. Every switch is located inside its step (MODEL.md §8), at the root of
//!    its guard on the step's dense output. The f32 run locates it where the
//!    f32 guard crosses zero: t* + δ with δ ≈ ε_g/|ġ|, ε_g the guard's rounding
//!    (ω_R1 = a1·(ω_S, ω_C) is a difference of two ~440 rad/s terms, good to
//!    ~3e-5 rad/s) and ġ its slope at the crossing. The first event of each
//!    kind in a window is a response, so δ is seen: it is the difference of
//!    the two event times (no longer hidden inside a step: before location
//!    an engagement moved within one step changed τ_o's first engaged sample
//!    with identical event times). A switch moved by δ moves a jump of the
//!    state's derivative by δ, so what follows it in the window (and in later
//!    windows) moves by δ in time: a sample of a signal y by at most |ẏ|·δ.
//!    An overshoot or peak-to-peak combines two extremes, so it may move
//!    2·|ẏ|·δ; a peak rate differences two samples over dt, 2·|ẏ|·δ/dt; the
//!    clutch energy by the slip power over δ. |ẏ| is bounded by the signal's
//!    own peak rate in the f64 run (for τ_f and ω_R2, which have no peak rate,
//!    through λ's and the planetary's coefficients: `rate_bounds`). The
//!    extremes include the signals' one-sided values at every switch
//!    (MODEL.md §9), so a signal that jumps there (the friction torque at a
//!    lock or unlock) moves by |ẏ|·δ too, whether or not the switch crossed
//!    a sample time, and a peak rate has the jumps taken out. Event times
//!    themselves are allowed one step: a crossing so slow that ε_g/|ġ|
//!    exceeds dt is the one case this budget leaves open.

use crate::metrics::{EventMetric, Metric, Outcome, Response, WINDOWS, catalogue};
use crate::model::Model;
use crate::model::rhs::sig;

/// f32 unit roundoff.
const U32: f64 = f32::EPSILON as f64 / 2.0;
/// Ulps of the condition scale allowed per sample (effect 1).
const SAMPLE_ULPS: f64 = 16.0;
/// Relative allowance for accumulated rounding (effect 2).
const DRIFT: f64 = 1e-4;

/// The condition scale C_s of every signal: the magnitude of the terms that
/// cancel when it is evaluated (MODEL.md §3, §7).
pub fn condition_scales(m: &Model) -> [f64; sig::N] {
    let (p, d) = (&m.params, &m.derived);
    let omega_e = p.speed_rated;
    let omega_c = omega_e / p.ratio_high;
    let omega_m = d.high.omega;
    let c_in = d.high.input_torque + p.shaft_damping * 2.0 * omega_e;
    let c_out = 2.0 * (d.high.torque + p.mast_damping * 2.0 * omega_m) / p.mast_ratio;
    let c_owc = p.owc_stiffness * d.owc_preload
        + p.owc_damping * (d.a1.x.abs() * omega_e + d.a1.y.abs() * omega_c);
    let c_friction = (d.minv_a2.x.abs() * (c_in + d.a1.x.abs() * c_owc)
        + d.minv_a2.y.abs() * (c_out + d.a1.y.abs() * c_owc))
        / d.a2_minv_a2;
    let mut c = [0.0; sig::N];
    c[sig::ENGINE_SPEED] = 2.0 * omega_e;
    c[sig::INPUT_TORQUE] = c_in;
    c[sig::ROTOR_SPEED] = omega_m;
    c[sig::ROTOR2_SPEED] = omega_m;
    c[sig::OUTPUT_TORQUE] = c_out;
    c[sig::FRICTION_TORQUE] = c_friction;
    c[sig::OWC_TORQUE] = c_owc;
    c[sig::THRUST] = 3.0 * p.mass * p.g;
    c[sig::RING2_SPEED] = d.a2.x.abs() * omega_e + d.a2.y.abs() * omega_c;
    c[sig::PRESSURE] = p.pressure_max;
    c[sig::ENGINE_TORQUE] = 2.0 * d.high.input_torque;
    c
}

/// Bounds on |ẏ| of every signal from an f64 outcome: each signal's largest
/// peak rate over both windows; for the friction torque (λ while stuck) and
/// ring R2's speed, which jump at lock and unlock and have no peak rate,
/// λ̇ through λ = −(a2ᵀM⁻¹Q0)/(a2ᵀM⁻¹a2) from the rates of T_in, T_out and
/// τ_o, and ω̇_R2 = a2ᵀM⁻¹(Q0 + a2·τ_f) from the torques' condition scales.
pub fn rate_bounds(m: &Model, high: &Outcome) -> [f64; sig::N] {
    let d = &m.derived;
    let cat = catalogue();
    let mut rate = [0.0f64; sig::N];
    for (r, v) in cat.iter().zip(&high.responses) {
        if let (
            Response::Signal {
                signal,
                metric: Metric::PeakRate,
                ..
            },
            Some(v),
        ) = (*r, v)
        {
            rate[signal] = rate[signal].max(v.abs());
        }
    }
    let (a1, a2, minv_a2) = (d.a1.abs(), d.a2.abs(), d.minv_a2.abs());
    let r_o = rate[sig::OWC_TORQUE];
    rate[sig::FRICTION_TORQUE] = (minv_a2.x * (rate[sig::INPUT_TORQUE] + a1.x * r_o)
        + minv_a2.y * (rate[sig::OUTPUT_TORQUE] + a1.y * r_o))
        / d.a2_minv_a2;
    let c = condition_scales(m);
    let q0x = c[sig::INPUT_TORQUE] + a1.x * c[sig::OWC_TORQUE];
    let q0y = c[sig::OUTPUT_TORQUE] + a1.y * c[sig::OWC_TORQUE];
    let gx = q0x + a2.x * c[sig::FRICTION_TORQUE];
    let gy = q0y + a2.y * c[sig::FRICTION_TORQUE];
    let mi = d.mass_inv;
    rate[sig::RING2_SPEED] = a2.x * (mi.x_axis.x.abs() * gx + mi.y_axis.x.abs() * gy)
        + a2.y * (mi.y_axis.x.abs() * gx + mi.y_axis.y.abs() * gy);
    rate
}

/// How far the located switches moved between two outcomes of one run, per
/// window (this window's events and earlier windows'): the largest shift of an
/// event time, s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Shift {
    pub by: [f64; 2],
}

/// How far switches moved by `shift` can move `response` (effect 3), with the
/// signals' rate bounds `rates` ([`rate_bounds`]).
pub fn moved(m: &Model, response: Response, rates: &[f64; sig::N], shift: &Shift) -> f64 {
    let w = response.window();
    let by = shift.by[w];
    let p = &m.params;
    let n_max = crate::model::schedule::normal_capacity(p, p.pressure_max);
    match response {
        Response::Signal { signal, metric, .. } => match metric {
            Metric::Overshoot | Metric::Rise | Metric::Dip | Metric::PeakToPeak => {
                2.0 * rates[signal] * by
            }
            Metric::PeakRate => 2.0 * rates[signal] * by / p.dt,
        },
        Response::Event {
            event: EventMetric::ClutchEnergy,
            ..
        } => p.mu_dynamic * n_max * condition_scales(m)[sig::RING2_SPEED] * by,
        Response::Event { .. } => 0.0,
    }
}

/// The largest |f32 − f64| allowed for `response` whose f64 value is `value`,
/// where located switches moved the response by up to `moved` ([`moved`]).
pub fn f32_tolerance(m: &Model, response: Response, value: f64, moved: f64) -> f64 {
    let dt = m.params.dt;
    match response {
        Response::Signal { signal, metric, .. } => {
            let sample = SAMPLE_ULPS * U32 * condition_scales(m)[signal];
            let walk = (m.params.steps() as f64).sqrt() * U32 * condition_scales(m)[signal];
            let floor = match metric {
                Metric::Overshoot | Metric::Rise | Metric::Dip | Metric::PeakToPeak => {
                    2.0 * sample + walk
                }
                Metric::PeakRate => 2.0 * sample / dt,
            };
            floor + DRIFT * value.abs() + moved
        }
        Response::Event {
            event: EventMetric::ClutchEnergy,
            ..
        } => {
            // A quadrature of μ_d·N·|ω_R2| over the steps: each step's share
            // good to effect 1 on ω_R2, the sum to effect 2.
            let c = condition_scales(m);
            let n_max = crate::model::schedule::normal_capacity(&m.params, m.params.pressure_max);
            let per_step =
                m.params.mu_dynamic * n_max * SAMPLE_ULPS * U32 * c[sig::RING2_SPEED] * dt;
            per_step * m.params.steps() as f64 + DRIFT * value.abs() + moved
        }
        // Event times: one step (effect 3).
        Response::Event { .. } => dt * (1.0 + 1e-6),
    }
}

/// The [`Shift`] between two outcomes of one run: an event on one side only
/// counts as a whole step.
pub fn shifts(m: &Model, low: &Outcome, high: &Outcome) -> Shift {
    let dt = m.params.dt;
    let mut shift = Shift {
        by: [0.0; WINDOWS.len()],
    };
    for (r, (a, b)) in catalogue()
        .iter()
        .zip(low.responses.iter().zip(&high.responses))
    {
        if let Response::Event { window, event } = *r
            && event != EventMetric::ClutchEnergy
        {
            let by = match (a, b) {
                (Some(x), Some(y)) => (x - y).abs(),
                (None, None) => 0.0,
                _ => dt,
            };
            for w in window..WINDOWS.len() {
                shift.by[w] = shift.by[w].max(by);
            }
        }
    }
    shift
}

/// One response outside the budget.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    pub response: String,
    pub f32: Option<f64>,
    pub f64: Option<f64>,
    pub tolerance: f64,
}

/// Checks an f32 outcome against the f64 outcome of the same run: same status,
/// same responses present, every difference within [`f32_tolerance`].
pub fn check(m: &Model, low: &Outcome, high: &Outcome) -> Result<(), Vec<Violation>> {
    let cat = catalogue();
    let mut bad = Vec::new();
    if low.status != high.status {
        bad.push(Violation {
            response: format!("status ({} vs {})", low.status.name(), high.status.name()),
            f32: None,
            f64: None,
            tolerance: 0.0,
        });
    }
    let shifted = shifts(m, low, high);
    let rates = rate_bounds(m, high);
    for (r, (a, b)) in cat.iter().zip(low.responses.iter().zip(&high.responses)) {
        let ok = match (a, b) {
            (Some(x), Some(y)) => {
                let by = moved(m, *r, &rates, &shifted);
                let tol = f32_tolerance(m, *r, *y, by);
                if (x - y).abs() > tol {
                    bad.push(Violation {
                        response: r.name(),
                        f32: *a,
                        f64: *b,
                        tolerance: tol,
                    });
                }
                true
            }
            (None, None) => true,
            _ => false,
        };
        if !ok {
            bad.push(Violation {
                response: r.name(),
                f32: *a,
                f64: *b,
                tolerance: 0.0,
            });
        }
    }
    if bad.is_empty() { Ok(()) } else { Err(bad) }
}

/// Relative agreement of the lockstep integrator with the reference at
/// dt = 1 ms (MODEL.md §11, `tests/it/physics.rs::lockstep_converges_to_reference`),
/// and the agreement of event times there, s.
const CONVERGED: f64 = 1e-3;
const CONVERGED_TIME: f64 = 1e-6;
/// The floor of that comparison, as a fraction of the signal's scale C_s.
const CONVERGED_FLOOR: f64 = 1e-3;
/// The scale below which a response of `signal` is compared absolutely, not
/// relatively: 1e-3 of the signal's condition scale C_s (MODEL.md §11).
pub fn near_zero(m: &Model, signal: usize) -> f64 {
    CONVERGED_FLOOR * condition_scales(m)[signal]
}

/// The order in dt of the lockstep integrator's error once every switch and
/// kink is located: RK4's, whose dense output (cubic Hermite) locates the
/// switches to the same order.
const ORDER: i32 = 4;

/// The largest |lockstep − reference| allowed for `response` whose reference
/// value is `value`, for a lockstep run in `precision` (what `validate` checks).
///
/// With every switch located (MODEL.md §8) the fixed-step algorithm differs
/// from the reference by its truncation error alone, of order 4 in dt: the
/// state's global error, the located times' error (the state error over the
/// guard's slope plus the dense output's O(h⁴)) and, through both, every
/// response. Measured at dt = 1 ms over 24 random strategies of both windows
/// (`bench --work-precision`), the worst relative error is 2.3e-4 (a peak rate:
/// the input shaft's ~30 Hz mode, |λ|·dt ≈ 0.19, is what RK4 resolves least
/// well) and the worst event time 2e-8 s; the bounds are 1e-3 and 1e-6 s there,
/// scaled by (dt/1 ms)⁴ above 1 ms and held below it (where the reference's
/// own tolerance and the switches' rounding are the floor):
/// - overshoots, peak-to-peaks, peak rates: 1e-3 of the value, with a floor
///   of 1e-3 of the signal's scale C_s where the value is near zero;
/// - the clutch energy: 1e-3 of the value;
/// - event times: 1e-6 s.
///
/// In f32 the budget of [`f32_tolerance`] comes on top, with `moved` (see
/// [`moved`]) from the switches' shift between the two runs.
pub fn reference_tolerance(
    m: &Model,
    response: Response,
    value: f64,
    precision: crate::metrics::Precision,
    moved: f64,
) -> f64 {
    let dt = m.params.dt;
    let scale = (dt / 1e-3).powi(ORDER).max(1.0);
    let base = match response {
        Response::Signal { signal, .. } => {
            CONVERGED * scale * value.abs().max(near_zero(m, signal))
        }
        Response::Event {
            event: EventMetric::ClutchEnergy,
            ..
        } => CONVERGED * scale * value.abs(),
        Response::Event { .. } => CONVERGED_TIME * scale,
    };
    let f32_part = match precision {
        crate::metrics::Precision::F32 => f32_tolerance(m, response, value, moved),
        crate::metrics::Precision::F64 => 0.0,
    };
    base + f32_part
}
