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
//! identical first-event times; presumably (not yet verified) a later switch or
//! a one-way-clutch separate/reload moved by a step unseen. Counting every
//! switch per window in the accumulators would tell.

use crate::metrics::{EVENT_METRICS, Metric, Outcome, Response, WINDOWS, catalogue};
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
        Response::Event { event, .. } if EVENT_METRICS[event] == "clutch_energy" => {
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
    let mut shifted = [false; WINDOWS.len()];
    for (r, (a, b)) in cat.iter().zip(low.responses.iter().zip(&high.responses)) {
        if let Response::Event { window, event } = *r
            && EVENT_METRICS[event] != "clutch_energy"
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
