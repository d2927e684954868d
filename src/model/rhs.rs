//! The f64 equations of motion (MODEL.md §7) with the clutch mode, the
//! one-way clutch regime and the fuel commands' limits (§6a) explicit, the
//! signals of §9 and the power terms of the energy ledger (§11). This is the reference integrator's right-hand side; the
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

/// Where one engine's fuel command stands against its limits (MODEL.md §6a):
/// held through every stage of a (sub)step like the clutch mode, so the
/// clamp's kinks are switches located inside the step, never met in a stage.
///
/// Conditional integration makes z' jump where the second command reaches
/// a limit, or the first leaves it: z' = e with one command free, 0 with
/// both clamped. Where neither side keeps the command there (clamped, the
/// raw command moves back inside; free, the integrator pushes it out again)
/// the solution slides along the limit (Filippov): the command stays at the
/// limit and the integrator integrates just enough to hold it there,
/// z' = −D0/k_i, D0 the raw command's rate with z' = 0. Without the sliding
/// regimes every integrator would switch endlessly at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FuelLimit {
    /// Clamped at 0.
    Zero,
    /// Between the limits: the command is Fue_k + k_p·e + k_i·z.
    Free,
    /// Clamped at `engine.fuel_max`.
    Max,
    /// Sliding along 0, or along the maximum (see above).
    SlideZero,
    SlideMax,
}

impl FuelLimit {
    /// The limit as a number: −1 at 0, 0 free, +1 at the maximum, ±2 sliding
    /// along them: the lockstep integrators' lane value.
    pub fn side(self) -> f64 {
        match self {
            FuelLimit::Zero => -1.0,
            FuelLimit::Free => 0.0,
            FuelLimit::Max => 1.0,
            FuelLimit::SlideZero => -2.0,
            FuelLimit::SlideMax => 2.0,
        }
    }

    /// The side of the limit held, clamped or sliding: −1, 0 (free) or +1.
    pub fn sign(self) -> f64 {
        self.side().clamp(-1.0, 1.0)
    }

    /// Clamped (`sliding` false) or sliding at the side `s` (±1).
    fn at(s: f64, sliding: bool) -> FuelLimit {
        match (s > 0.0, sliding) {
            (true, false) => FuelLimit::Max,
            (false, false) => FuelLimit::Zero,
            (true, true) => FuelLimit::SlideMax,
            (false, true) => FuelLimit::SlideZero,
        }
    }

    /// MODEL.md §6a: engine k's limit after its guard fired (or, with
    /// `fired` false, as it stands), from the regimes `r` before the
    /// switch and the governor `g` there. A free command that reached a
    /// limit (the nearer) is clamped, or slides where the other command is
    /// already held there and the frozen integrator would let it back at
    /// once; a clamped one that came back is free, or slides where freeing
    /// the integrator would push it out at once; a sliding one is clamped
    /// where the command would move out with z' = 0, free where it moves in
    /// with z' = e. Then a sliding command whose other engine is no longer
    /// held at its side is clamped (z' = e keeps it out).
    pub fn next(r: &Regime, g: &Governor, k: usize, fired: bool, ki: f64, half_max: f64) -> Self {
        let now = r.fuel[k];
        let other = r.fuel[1 - k].sign();
        if !fired {
            return now;
        }
        {
            match now {
                FuelLimit::Free => {
                    let s = if g.raw[k] > half_max { 1.0 } else { -1.0 };
                    let slides = other == s && s * g.e > 0.0 && ki > 0.0 && s * g.drift[k] < 0.0;
                    FuelLimit::at(s, slides)
                }
                FuelLimit::Zero | FuelLimit::Max => {
                    let s = now.sign();
                    let pushed = s * (g.drift[k] + ki * g.e) > 0.0;
                    if other == s && s * g.e > 0.0 && ki > 0.0 && pushed {
                        FuelLimit::at(s, true)
                    } else {
                        FuelLimit::Free
                    }
                }
                FuelLimit::SlideZero | FuelLimit::SlideMax => {
                    let s = now.sign();
                    if -s * g.drift[k] <= 0.0 {
                        FuelLimit::at(s, false)
                    } else {
                        FuelLimit::Free
                    }
                }
            }
        }
    }

    /// The sliding commands whose other engine is not held at their side
    /// any more are clamped (see [`FuelLimit::next`]).
    pub fn settle(fuel: [FuelLimit; 2]) -> [FuelLimit; 2] {
        let mut out = fuel;
        for k in 0..2 {
            let s = fuel[k].sign();
            if matches!(fuel[k], FuelLimit::SlideZero | FuelLimit::SlideMax)
                && fuel[1 - k].sign() != s
            {
                out[k] = FuelLimit::at(s, false);
            }
        }
        out
    }
}

/// The governor of one evaluation (MODEL.md §6a).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Governor {
    /// e = (Ω_e0 − Ωe)/Ω_e0.
    pub e: f64,
    /// Each engine's unclamped command Fue_k + k_p·e + k_i·z.
    pub raw: [f64; 2],
    /// The commands the engines follow: raw where free, else the limit held.
    pub command: [f64; 2],
    /// D0_k = dFue_k/dt − k_p·Ωe'/Ω_e0: the raw commands' rates with z' = 0.
    pub drift: [f64; 2],
    /// z'.
    pub z_rate: f64,
}

/// The discrete state of MODEL.md §5, §6a and §8 that every stage holds:
/// the friction clutch's mode, the one-way clutch's regime, and each
/// engine's fuel limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Regime {
    pub mode: ClutchMode,
    pub owc: OwcRegime,
    pub fuel: [FuelLimit; 2],
}

impl Regime {
    /// The initial state's (§5): slipping backwards, the one-way clutch
    /// loaded, both fuel commands between their limits.
    pub const INITIAL: Regime = Regime {
        mode: ClutchMode::SlipBackward,
        owc: OwcRegime::Loaded,
        fuel: [FuelLimit::Free; 2],
    };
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
    /// The governor's commands, their rates and z' (§6a).
    pub governor: Governor,
    pub powers: Powers,
}

impl Model {
    /// MODEL.md §7 at time t, state y, in the regimes `r`.
    pub fn evaluate(&self, t: f64, y: &[f64; ix::N], r: Regime) -> Eval {
        let (p, d) = (&self.params, &self.derived);
        let (mode, owc) = (r.mode, r.owc);
        let c = schedule::controls(p, d, t);

        // Input shaft.
        let mut deriv = [0.0; ix::N];
        let slip_in = y[ix::OMEGA_E] - y[ix::OMEGA_S];
        let t_in = p.shaft_stiffness * y[ix::PHI_IN] + p.shaft_damping * slip_in;
        let engine_torque = y[ix::TE1] + y[ix::TE2];
        deriv[ix::OMEGA_E] = (engine_torque - t_in) / p.engine_inertia;
        deriv[ix::PHI_IN] = slip_in;

        let w = y[ix::OMEGA_E] / p.speed_rated;
        let governor = self.governor(&c, y, r, deriv[ix::OMEGA_E]);

        // Engines: T_cmd,k = Fue_cmd,k·(P_max/Ω_e0)·max(0, p1 + p2 w − p3 w²).
        let shape = if w > 0.0 {
            (p.p1 + p.p2 * w - p.p3 * w * w).max(0.0)
        } else {
            0.0
        };
        let full = d.torque_rated * shape;
        deriv[ix::TE1] = (governor.command[0] * full - y[ix::TE1]) / p.engine_lag;
        deriv[ix::TE2] = (governor.command[1] * full - y[ix::TE2]) / p.engine_lag;
        deriv[ix::Z] = governor.z_rate;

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
            governor,
            powers,
        }
    }

    /// MODEL.md §6a under the controls c at state y in the regimes r, with
    /// Ωe' = `omega_e_rate`: e = (Ω_e0 − Ωe)/Ω_e0 = 1 − Ωe/Ω_e0, the raw
    /// commands Fue_k + k_p·e + k_i·z, the commands clamp(raw, 0, fuel_max)
    /// by the held limits, and z' by conditional integration: e, but 0 while
    /// both commands are clamped on the side e pushes them to, and between 0
    /// and e what holds a sliding command at its limit ([`FuelLimit`]).
    pub fn governor(
        &self,
        c: &Controls,
        y: &[f64; ix::N],
        r: Regime,
        omega_e_rate: f64,
    ) -> Governor {
        let p = &self.params;
        let e = 1.0 - y[ix::OMEGA_E] / p.speed_rated;
        let correction = p.governor_kp * e + p.governor_ki * y[ix::Z];
        let raw = [c.fuel1 + correction, c.fuel2 + correction];
        let de = -omega_e_rate / p.speed_rated;
        let drift = c.fuel_rate.map(|rate| rate + p.governor_kp * de);
        let command = [0, 1].map(|k| match r.fuel[k].sign() {
            s if s > 0.0 => p.fuel_max,
            s if s < 0.0 => 0.0,
            _ => raw[k],
        });
        let sliding = |k: usize| matches!(r.fuel[k], FuelLimit::SlideZero | FuelLimit::SlideMax);
        let z_rate = if sliding(0) || sliding(1) {
            // The most restrictive of the sliding commands' needs, within [0, e].
            let need = |k: usize| -drift[k] / p.governor_ki;
            let s = if sliding(0) {
                r.fuel[0].sign()
            } else {
                r.fuel[1].sign()
            };
            let mut z = f64::INFINITY * s;
            for k in (0..2).filter(|&k| sliding(k)) {
                z = if s > 0.0 {
                    z.min(need(k))
                } else {
                    z.max(need(k))
                };
            }
            z.clamp(e.min(0.0), e.max(0.0))
        } else {
            let s = r.fuel[0].sign();
            let wound = s != 0.0 && r.fuel[1].sign() == s && s * e > 0.0;
            if wound { 0.0 } else { e }
        };
        Governor {
            e,
            raw,
            command,
            drift,
            z_rate,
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
        let e = m.evaluate(0.0, &y, Regime::INITIAL);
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
            // z' = e = 1 − Ωe/Ω_e0, exactly 0 at Ωe = Ω_e0.
            f64::MIN_POSITIVE,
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

    /// §6a and §11: the high-gear trim (clutch locked, one-way clutch free,
    /// the controls between the shifts) is steady with e = 0 and z = 0 under
    /// the governor, as the low-gear one is: z' = e = 0 exactly, and the
    /// commands are the trim's Fue_H.
    #[test]
    fn high_gear_trim_is_steady_under_the_governor() {
        let p = crate::model::Params {
            governor_kp: 3.0,
            governor_ki: 2.0,
            ..Default::default()
        };
        let m = Model::new(p).unwrap();
        let (p, d) = (&m.params, &m.derived);
        let mut y = d.initial_state(p);
        let t_in = d.high.input_torque;
        y[ix::TE1] = t_in / 2.0;
        y[ix::TE2] = t_in / 2.0;
        y[ix::PHI_IN] = t_in / p.shaft_stiffness;
        y[ix::OMEGA_C] = p.speed_rated / p.ratio_high;
        y[ix::DELTA] = 0.0;
        y[ix::PHI1] = d.high.torque / p.mast_stiffness;
        y[ix::PHI2] = d.high.torque / p.mast_stiffness;
        y[ix::OMEGA_M1] = d.high.omega;
        y[ix::OMEGA_M2] = d.high.omega;
        let r = Regime {
            mode: ClutchMode::Stuck,
            owc: OwcRegime::Free,
            ..Regime::INITIAL
        };
        // Between the shifts: every upshift ramp done, no downshift begun.
        let e = m.evaluate(30.0, &y, r);
        assert_eq!(e.deriv[ix::Z], 0.0);
        assert_eq!(e.governor.raw, [d.high.fuel; 2]);
        let torque = t_in / p.engine_lag;
        for (i, scale) in [
            (ix::TE1, torque),
            (ix::TE2, torque),
            (ix::OMEGA_E, t_in / p.engine_inertia),
            (ix::OMEGA_M1, d.high.torque / p.rotor_inertia),
            (ix::OMEGA_M2, d.high.torque / p.rotor_inertia),
        ] {
            assert!(
                e.deriv[i].abs() <= 256.0 * f64::EPSILON * scale,
                "derivative {i} = {} (scale {scale})",
                e.deriv[i]
            );
        }
        // The low gear's under the same gains.
        let y0 = d.initial_state(p);
        let e0 = m.evaluate(0.0, &y0, Regime::INITIAL);
        assert_eq!(e0.deriv[ix::Z], 0.0);
        assert_eq!(e0.governor.raw, [d.low.fuel; 2]);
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
