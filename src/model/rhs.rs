//! The f64 equations of motion (MODEL.md §7) with the clutch mode and the
//! one-way clutch regime explicit, the signals of §9 and the power terms of the
//! energy ledger (§11). This is the reference integrator's right-hand side; the
//! lockstep integrator has its own branch-free twin of §7.

// Index loops over state components mirror the WGSL kernel's.
#![allow(clippy::needless_range_loop)]

use glam::DVec2;

use super::schedule::{self, Controls};
use super::{Model, ix};

/// The friction clutch mode m of MODEL.md §5.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClutchMode {
    /// m = −1: ring R2 turning backwards, slipping.
    SlipBackward,
    /// m = 0: locked (stuck).
    Stuck,
    /// m = +1: slipping forwards.
    SlipForward,
}

impl ClutchMode {
    /// The mode as the number m ∈ {−1, 0, +1}.
    pub fn m(self) -> f64 {
        match self {
            ClutchMode::SlipBackward => -1.0,
            ClutchMode::Stuck => 0.0,
            ClutchMode::SlipForward => 1.0,
        }
    }

    /// The slip mode of sign `s` (s ≠ 0).
    pub fn slip(s: f64) -> ClutchMode {
        if s > 0.0 {
            ClutchMode::SlipForward
        } else {
            ClutchMode::SlipBackward
        }
    }
}

/// The smooth regimes of the one-way clutch (MODEL.md §8).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OwcRegime {
    /// δ < 0 and τ_o = −(k_o δ + k_o3 δ³) − c_o ω_R1 > 0.
    Loaded,
    /// δ < 0 with the max(0, ·) active: τ_o = 0 while δ recovers.
    Separating,
    /// δ = 0 and ω_R1 ≥ 0: overrunning, no torque.
    Free,
}

/// Names of the signals of MODEL.md §9, in their order.
pub const SIGNAL_NAMES: [&str; 11] = [
    "engine_speed",
    "input_torque",
    "rotor_speed",
    "rotor2_speed",
    "output_torque",
    "friction_torque",
    "owc_torque",
    "thrust",
    "ring2_speed",
    "pressure",
    "engine_torque",
];

/// Indices into [`SIGNAL_NAMES`].
pub mod sig {
    pub const ENGINE_SPEED: usize = 0;
    pub const INPUT_TORQUE: usize = 1;
    pub const ROTOR_SPEED: usize = 2;
    pub const ROTOR2_SPEED: usize = 3;
    pub const OUTPUT_TORQUE: usize = 4;
    pub const FRICTION_TORQUE: usize = 5;
    pub const OWC_TORQUE: usize = 6;
    pub const THRUST: usize = 7;
    pub const RING2_SPEED: usize = 8;
    pub const PRESSURE: usize = 9;
    pub const ENGINE_TORQUE: usize = 10;
    pub const N: usize = 11;
}

/// Rates of the energy ledger's terms, W.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Powers {
    /// Engine work rate (te1 + te2)·Ωe.
    pub engine: f64,
    /// Aerodynamic absorption Q1·ω_M1 + Q2·ω_M2.
    pub aero: f64,
    /// Dissipation: shaft and mast dampers, clutch slip, one-way clutch.
    pub dissipation: f64,
    /// Clutch slip alone, μ_d·N·|ω_R2| while m ≠ 0 (the `clutch_energy` integrand).
    pub slip: f64,
}

/// Everything one evaluation of §7 yields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eval {
    pub deriv: [f64; ix::N],
    pub signals: [f64; sig::N],
    pub controls: Controls,
    /// λ: the friction torque that holds ring R2 at rest (meaningful in any mode).
    pub lambda: f64,
    pub omega_r1: f64,
    pub omega_r2: f64,
    /// −(k_o δ + k_o3 δ³) − c_o ω_R1: the one-way clutch torque before max(0, ·).
    pub owc_raw: f64,
    pub powers: Powers,
}

impl Model {
    /// MODEL.md §7 at time t, state y, clutch mode and one-way clutch regime.
    pub fn evaluate(&self, t: f64, y: &[f64; ix::N], mode: ClutchMode, owc: OwcRegime) -> Eval {
        let (p, d) = (&self.params, &self.derived);
        let c = schedule::controls(p, d, t);

        // Engines: w = Ωe/Ω_e0, T_cmd,k = Fue_k·(P_max/Ω_e0)·max(0, p1 + p2 w − p3 w²).
        let w = y[ix::OMEGA_E] / p.speed_rated;
        let shape = if w > 0.0 {
            (p.p1 + p.p2 * w - p.p3 * w * w).max(0.0)
        } else {
            0.0
        };
        let full = d.torque_rated * shape;
        let mut deriv = [0.0; ix::N];
        deriv[ix::TE1] = (c.fuel1 * full - y[ix::TE1]) / p.engine_lag;
        deriv[ix::TE2] = (c.fuel2 * full - y[ix::TE2]) / p.engine_lag;

        // Input shaft.
        let slip_in = y[ix::OMEGA_E] - y[ix::OMEGA_S];
        let t_in = p.shaft_stiffness * y[ix::PHI_IN] + p.shaft_damping * slip_in;
        let engine_torque = y[ix::TE1] + y[ix::TE2];
        deriv[ix::OMEGA_E] = (engine_torque - t_in) / p.engine_inertia;
        deriv[ix::PHI_IN] = slip_in;

        // Masts and rotors.
        let mast_in = y[ix::OMEGA_C] / p.mast_ratio;
        let rotor = |phi: usize, om: usize, theta: f64| {
            let twist_rate = mast_in - y[om];
            let t_m = p.mast_stiffness * y[phi] + p.mast_damping * twist_rate;
            let loads = d.rotor.loads(theta, y[om]);
            (t_m, twist_rate, loads)
        };
        let (t_m1, rate1, l1) = rotor(ix::PHI1, ix::OMEGA_M1, c.theta1);
        let (t_m2, rate2, l2) = rotor(ix::PHI2, ix::OMEGA_M2, c.theta2);
        deriv[ix::PHI1] = rate1;
        deriv[ix::PHI2] = rate2;
        deriv[ix::OMEGA_M1] = (t_m1 - l1.torque) / p.rotor_inertia;
        deriv[ix::OMEGA_M2] = (t_m2 - l2.torque) / p.rotor_inertia;
        let t_out = (t_m1 + t_m2) / p.mast_ratio;

        // One-way clutch on R1, by regime.
        let om = DVec2::new(y[ix::OMEGA_S], y[ix::OMEGA_C]);
        let omega_r1 = d.a1.dot(om);
        let omega_r2 = d.a2.dot(om);
        let delta = y[ix::DELTA];
        let spring = p.owc_stiffness * delta + p.owc_stiffness_cubic * delta.powi(3);
        let owc_raw = -spring - p.owc_damping * omega_r1;
        let (tau_o, delta_rate) = match owc {
            OwcRegime::Loaded => (owc_raw, omega_r1),
            OwcRegime::Separating => (0.0, omega_r1),
            OwcRegime::Free => (0.0, 0.0),
        };
        deriv[ix::DELTA] = delta_rate;

        // Planetary: Q0 = (T_in + a1[0]·τ_o, −T_out + a1[1]·τ_o);
        // λ = −(a2ᵀM⁻¹Q0)/(a2ᵀM⁻¹a2); ω' = M⁻¹(Q0 + a2·τ_f).
        let q0 = DVec2::new(t_in, -t_out) + d.a1 * tau_o;
        let lambda = -d.minv_a2.dot(q0) / d.a2_minv_a2;
        let tau_f = match mode {
            ClutchMode::Stuck => lambda,
            slip => -p.mu_dynamic * c.normal * slip.m(),
        };
        let accel = d.mass_inv * (q0 + d.a2 * tau_f);
        deriv[ix::OMEGA_S] = accel.x;
        deriv[ix::OMEGA_C] = accel.y;

        let mut signals = [0.0; sig::N];
        signals[sig::ENGINE_SPEED] = y[ix::OMEGA_E];
        signals[sig::INPUT_TORQUE] = t_in;
        signals[sig::ROTOR_SPEED] = y[ix::OMEGA_M1];
        signals[sig::ROTOR2_SPEED] = y[ix::OMEGA_M2];
        signals[sig::OUTPUT_TORQUE] = t_out;
        signals[sig::FRICTION_TORQUE] = tau_f;
        signals[sig::OWC_TORQUE] = tau_o;
        signals[sig::THRUST] = l1.thrust + l2.thrust;
        signals[sig::RING2_SPEED] = omega_r2;
        signals[sig::PRESSURE] = c.pressure;
        signals[sig::ENGINE_TORQUE] = engine_torque;

        let owc_loss = match owc {
            // −(k_o δ + k_o3 δ³ + τ_o)·ω_R1: what the clutch takes from the spring and the ring.
            OwcRegime::Loaded | OwcRegime::Separating => -(spring + tau_o) * omega_r1,
            OwcRegime::Free => 0.0,
        };
        let slip = -tau_f * omega_r2;
        let powers = Powers {
            engine: engine_torque * y[ix::OMEGA_E],
            aero: l1.torque * y[ix::OMEGA_M1] + l2.torque * y[ix::OMEGA_M2],
            dissipation: p.shaft_damping * slip_in * slip_in
                + p.mast_damping * (rate1 * rate1 + rate2 * rate2)
                + slip
                + owc_loss,
            slip: if mode == ClutchMode::Stuck { 0.0 } else { slip },
        };
        Eval {
            deriv,
            signals,
            controls: c,
            lambda,
            omega_r1,
            omega_r2,
            owc_raw,
            powers,
        }
    }

    /// Kinetic plus potential energy of the state (§11's ledger), J.
    pub fn stored_energy(&self, y: &[f64; ix::N]) -> f64 {
        let p = &self.params;
        let om = DVec2::new(y[ix::OMEGA_S], y[ix::OMEGA_C]);
        let delta = y[ix::DELTA].min(0.0);
        0.5 * p.engine_inertia * y[ix::OMEGA_E].powi(2)
            + 0.5 * om.dot(self.derived.mass * om)
            + 0.5 * p.rotor_inertia * (y[ix::OMEGA_M1].powi(2) + y[ix::OMEGA_M2].powi(2))
            + 0.5 * p.shaft_stiffness * y[ix::PHI_IN].powi(2)
            + 0.5 * p.mast_stiffness * (y[ix::PHI1].powi(2) + y[ix::PHI2].powi(2))
            + 0.5 * p.owc_stiffness * delta * delta
            + 0.25 * p.owc_stiffness_cubic * delta.powi(4)
    }

    /// The inelastic, momentum-conserving lock of §8: removes the ring-R2 speed
    /// along M⁻¹a2, (ω_S, ω_C) ← (ω_S, ω_C) − M⁻¹a2·(a2·ω)/(a2ᵀM⁻¹a2).
    pub fn lock_projection(&self, y: &[f64; ix::N]) -> [f64; ix::N] {
        let d = &self.derived;
        let om = DVec2::new(y[ix::OMEGA_S], y[ix::OMEGA_C]);
        let om = om - d.minv_a2 * (d.a2.dot(om) / d.a2_minv_a2);
        let mut out = *y;
        out[ix::OMEGA_S] = om.x;
        out[ix::OMEGA_C] = om.y;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// MODEL.md §11: the steady low-gear state has every derivative ≈ 0.
    /// Each derivative is compared with the size of the terms that cancel in it
    /// (e.g. Ωe' = (Σte − T_in)/J_e with Σte ≈ 797 N·m), times a few hundred ulps:
    /// the trim is solved in closed form, so only rounding remains.
    #[test]
    fn trim_is_steady() {
        let m = Model::default();
        let y = m.derived.initial_state(&m.params);
        let e = m.evaluate(0.0, &y, ClutchMode::SlipBackward, OwcRegime::Loaded);
        let p = &m.params;
        let scale = [
            m.derived.low.input_torque / p.engine_lag,
            m.derived.low.input_torque / p.engine_lag,
            m.derived.low.input_torque / p.engine_inertia,
            p.speed_rated,
            m.derived.low.input_torque * m.derived.mass_inv.x_axis.length() * 4.0,
            m.derived.low.input_torque * m.derived.mass_inv.y_axis.length() * 4.0,
            p.speed_rated,
            m.derived.low.omega,
            m.derived.low.omega,
            m.derived.low.torque / p.rotor_inertia,
            m.derived.low.torque / p.rotor_inertia,
        ];
        for i in 0..ix::N {
            assert!(
                e.deriv[i].abs() <= 256.0 * f64::EPSILON * scale[i],
                "derivative {i} = {} (scale {})",
                e.deriv[i],
                scale[i]
            );
        }
        // The clutch is open: ring R2 turns backwards, nothing transmitted.
        assert!(e.omega_r2 < 0.0);
        assert_eq!(e.signals[sig::FRICTION_TORQUE], 0.0);
        // Steady low gear: ω_S/ω_C = i_low.
        assert!((y[ix::OMEGA_S] / y[ix::OMEGA_C] - p.ratio_low).abs() < 1e-12);
    }

    /// §3: (Q − K_d ω²R⁴/4)·ω = T·u, and the quadratic reproduces the trim inflow.
    #[test]
    fn induced_power_identity() {
        let m = Model::default();
        let r = &m.derived.rotor;
        for &(theta, omega) in &[(0.167, 26.0), (0.104, 36.7), (0.05, 20.0), (0.2, 40.0)] {
            let l = r.loads(theta, omega);
            let lhs = (l.torque - r.profile_torque(omega)) * omega;
            let rhs = l.thrust * l.inflow;
            assert!((lhs - rhs).abs() <= 1e-12 * lhs.abs(), "{lhs} vs {rhs}");
        }
        for trim in [m.derived.low, m.derived.high] {
            let u = r.inflow(trim.theta, trim.omega);
            assert!((u - trim.inflow).abs() <= 1e-12 * trim.inflow);
            let thrust = r.loads(trim.theta, trim.omega).thrust;
            let req = m.params.mass * m.params.g / 2.0;
            assert!((thrust - req).abs() <= 1e-9 * req);
        }
    }

    /// The lock removes exactly the ring-R2 speed and conserves the momentum
    /// conjugate to the constraint-free direction.
    #[test]
    fn lock_projection_stops_ring2() {
        let m = Model::default();
        let y = m.derived.initial_state(&m.params);
        let z = m.lock_projection(&y);
        let om = DVec2::new(z[ix::OMEGA_S], z[ix::OMEGA_C]);
        assert!(m.derived.a2.dot(om).abs() < 1e-12 * y[ix::OMEGA_S]);
        // Along any direction v with a2ᵀv = 0... the generalized momentum Mω changes only along a2.
        let before = m.derived.mass * DVec2::new(y[ix::OMEGA_S], y[ix::OMEGA_C]);
        let dp = m.derived.mass * om - before;
        assert!(dp.perp_dot(m.derived.a2).abs() < 1e-12 * before.length());
        assert!(m.stored_energy(&z) < m.stored_energy(&y));
    }
}
