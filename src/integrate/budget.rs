//! The f32 error budget: how far an f32 lockstep run (CPU twin or WGSL kernel)
//! may lie from the f64 lockstep run of the same algorithm, per response.
//!
//! Derivation. With unit roundoff u = 2⁻²⁴ ≈ 6e-8, three effects remain once the
//! state update is summed with compensation (lockstep.rs):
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
//!    through the lightly damped shaft and mast modes (ζ ≈ 0.1).
//! 3. A mode switch decided at a step end happens on the same step in both
//!    precisions unless the switching quantity passes its threshold within
//!    effects 1–2 of a grid time; then the two runs switch one step apart.
//!    That is not rare: the one-way clutch engages when ω_R1 = a1·(ω_S, ω_C)
//!    crosses zero, a difference of two ~440 rad/s terms good to ~3e-5 rad/s in
//!    f32, and where ω_R1 decelerates slowly the crossing is uncertain by a
//!    whole step (a few runs in a hundred). Event times are allowed one step,
//!    dt. A one-step shift of a switch is the same perturbation as the lockstep
//!    integrator's own event lateness (0 to dt, MODEL.md §8), which the
//!    convergence checks bound against the reference at 1 % for overshoots and
//!    peak-to-peaks; so in a window where (or after which) an event moved by a
//!    step, those responses get that 1 % more, and peak rates, whose difference
//!    quotient can straddle the switch, 2 %.
//!
//! Open item: [`check`] detects a shifted switch only through the first-event
//! times it can see (lock, unlock, engage, release). Of 256 random points of
//! the seed's ranges one (seed 7, run 186) misses the tight budget on the
//! down-window input and output torque overshoots by 1.3× (3e-4 relative) with
//! identical first-event times, and of 128 random points of the downshift grid
//! one more (1.6×, 6.5e-4). Traced sample by sample, that run switches at the
//! same steps in both precisions; what differs is the one-way clutch's
//! penetration at its first engaged sample (31.36 against 30.97 N·m of τ_o):
//! the engagement moved by a fraction of a step inside the same step, because
//! ω_R1 = a1·(ω_S, ω_C), a difference of two ~440 rad/s terms, is good to only
//! ~3e-5 rad/s in f32 and crosses zero slowly there. That is effect 3 below a
//! whole step, invisible in the event times; such runs stay within the
//! shifted-switch allowance ([`check_with`]). Bounding the sub-step shift from
//! the run itself (ω̇_R1 at the crossing) would make this exact.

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

/// Extra relative allowance after a one-step event shift (effect 3).
const SHIFTED: f64 = 1e-2;
const SHIFTED_RATE: f64 = 2e-2;

/// The largest |f32 − f64| allowed for `response` whose f64 value is `value`;
/// `shifted`: an event in this window or an earlier one fired a step apart.
pub fn f32_tolerance(m: &Model, response: Response, value: f64, shifted: bool) -> f64 {
    let dt = m.params.dt;
    match response {
        Response::Signal { signal, metric, .. } => {
            let sample = SAMPLE_ULPS * U32 * condition_scales(m)[signal];
            let (floor, shift) = match metric {
                Metric::Overshoot | Metric::PeakToPeak => (2.0 * sample, SHIFTED),
                Metric::PeakRate => (2.0 * sample / dt, SHIFTED_RATE),
            };
            floor + (DRIFT + if shifted { shift } else { 0.0 }) * value.abs()
        }
        Response::Event {
            event: EventMetric::ClutchEnergy,
            ..
        } => {
            // A sum of μ_d·N·|ω_R2|·dt: each term good to effect 1 on ω_R2, the sum to effect 2.
            let c = condition_scales(m);
            let n_max = crate::model::schedule::normal_capacity(&m.params, m.params.pressure_max);
            let per_step =
                m.params.mu_dynamic * n_max * SAMPLE_ULPS * U32 * c[sig::RING2_SPEED] * dt;
            let shift = if shifted { SHIFTED } else { 0.0 };
            per_step * m.params.steps() as f64 + (DRIFT + shift) * value.abs()
        }
        // Event times: one step (effect 3).
        Response::Event { .. } => dt * (1.0 + 1e-6),
    }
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
    check_with(m, low, high, false)
}

/// [`check`], granting every window the allowance of a shifted switch when
/// `assume_shifted` (effect 3 where it cannot be seen: see the open item).
pub fn check_with(
    m: &Model,
    low: &Outcome,
    high: &Outcome,
    assume_shifted: bool,
) -> Result<(), Vec<Violation>> {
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
    // Windows at or after one whose event times differ.
    let mut shifted = [assume_shifted; WINDOWS.len()];
    for (r, (a, b)) in cat.iter().zip(low.responses.iter().zip(&high.responses)) {
        if let Response::Event { window, event } = *r
            && event != EventMetric::ClutchEnergy
            && a != b
        {
            for s in shifted.iter_mut().skip(window) {
                *s = true;
            }
        }
    }
    for (r, (a, b)) in cat.iter().zip(low.responses.iter().zip(&high.responses)) {
        let window = match *r {
            Response::Signal { window, .. } | Response::Event { window, .. } => window,
        };
        let ok = match (a, b) {
            (Some(x), Some(y)) => {
                let tol = f32_tolerance(m, *r, *y, shifted[window]);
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
/// dt = 1 ms (MODEL.md §11, `tests/physics.rs::lockstep_converges_to_reference`).
const CONVERGED: f64 = 1e-2;
/// The floor of that comparison, as a fraction of the signal's scale C_s.
const CONVERGED_FLOOR: f64 = 1e-3;

/// The largest |lockstep − reference| allowed for `response` whose reference
/// value is `value`, for a lockstep run in `precision` (what `validate` checks).
///
/// The fixed-step algorithm differs from the reference by the lateness of its
/// step-end events (a lock or an engagement lands on the step end after the
/// located time: 0 to dt late, MODEL.md §8) and, far less, its truncation
/// error. Lateness is first order in dt, so the bounds measured at dt = 1 ms
/// scale with dt/1 ms:
/// - event times: one step, dt;
/// - overshoots, peak-to-peaks, peak rates and the clutch energy: 1 % of the
///   value, with a floor of 1e-3 of the signal's scale C_s where the value is
///   near zero.
///
/// In f32 the budget of [`f32_tolerance`] (with a shifted event) comes on top.
pub fn reference_tolerance(
    m: &Model,
    response: Response,
    value: f64,
    precision: crate::metrics::Precision,
) -> f64 {
    let dt = m.params.dt;
    let per_ms = dt / 1e-3;
    let base = match response {
        Response::Signal { signal, .. } => {
            CONVERGED
                * per_ms
                * value
                    .abs()
                    .max(CONVERGED_FLOOR * condition_scales(m)[signal])
        }
        Response::Event {
            event: EventMetric::ClutchEnergy,
            ..
        } => CONVERGED * per_ms * value.abs(),
        Response::Event { .. } => dt * (1.0 + 1e-6),
    };
    let f32_part = match precision {
        crate::metrics::Precision::F32 => f32_tolerance(m, response, value, true),
        crate::metrics::Precision::F64 => 0.0,
    };
    base + f32_part
}
