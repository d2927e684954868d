//! Derived constants (MODEL.md §2), trim of both gears (§4) and the initial
//! state (§5), computed once per parameter set in f64.

use glam::{DMat2, DVec2};

use super::{Params, Rotor};

/// Indices of the 12 continuous state variables (MODEL.md §5). The governor
/// integral z came last, so it is last here and the others keep their places.
pub mod ix {
    pub const TE1: usize = 0;
    pub const TE2: usize = 1;
    pub const OMEGA_E: usize = 2;
    pub const PHI_IN: usize = 3;
    pub const OMEGA_S: usize = 4;
    pub const OMEGA_C: usize = 5;
    pub const DELTA: usize = 6;
    pub const PHI1: usize = 7;
    pub const PHI2: usize = 8;
    pub const OMEGA_M1: usize = 9;
    pub const OMEGA_M2: usize = 10;
    /// The speed governor's integral z = ∫e dt (MODEL.md §6a).
    pub const Z: usize = 11;
    /// Number of continuous states.
    pub const N: usize = 12;
}

/// The steady hover trim in one gear (MODEL.md §4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trim {
    /// Rotor speed ω.
    pub omega: f64,
    /// Collective pitch θ.
    pub theta: f64,
    /// Total inflow u = v_c + v_i.
    pub inflow: f64,
    /// Rotor torque Q(θ, ω).
    pub torque: f64,
    /// Input torque T_in = 2Q/(i_p·i).
    pub input_torque: f64,
    /// Fuel command per engine, T_in / (2·P_max/Ω_e0).
    pub fuel: f64,
}

/// Everything the equations of motion need beyond the raw parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Derived {
    pub rotor: Rotor,
    /// k1 = i_low − 1, k2 = i_high − 1.
    pub k1: f64,
    pub k2: f64,
    /// Ring speed maps ω_R1 = a1·(ω_S, ω_C), ω_R2 = a2·(ω_S, ω_C).
    pub a1: DVec2,
    pub a2: DVec2,
    /// Planetary mass matrix M = diag(J_S, J_C) + J_R1·a1a1ᵀ + J_R2·a2a2ᵀ.
    pub mass: DMat2,
    pub mass_inv: DMat2,
    /// M⁻¹a2 and a2ᵀM⁻¹a2: the clutch constraint's direction and effective compliance.
    pub minv_a2: DVec2,
    pub a2_minv_a2: f64,
    /// Engine torque at full fuel and rated speed, P_max/Ω_e0.
    pub torque_rated: f64,
    pub low: Trim,
    pub high: Trim,
    /// One-way clutch preload deflection d (> 0): k_o d + k_o3 d³ = k1·T_in,L.
    pub owc_preload: f64,
}

impl Derived {
    pub fn new(p: &Params) -> Derived {
        let rotor = Rotor::new(p);
        let k1 = p.ratio_low - 1.0;
        let k2 = p.ratio_high - 1.0;
        let a1 = DVec2::new(-1.0 / k1, (1.0 + k1) / k1);
        let a2 = DVec2::new(-1.0 / k2, (1.0 + k2) / k2);
        let outer = |a: DVec2| DMat2::from_cols(a * a.x, a * a.y);
        let mass = DMat2::from_diagonal(DVec2::new(p.j_sun, p.j_carrier))
            + outer(a1) * p.j_ring1
            + outer(a2) * p.j_ring2;
        let mass_inv = mass.inverse();
        let minv_a2 = mass_inv * a2;
        let torque_rated = p.power_max / p.speed_rated;
        let trim = |ratio: f64| trim(p, &rotor, ratio, torque_rated);
        let low = trim(p.ratio_low);
        let owc_preload = solve_preload(
            p.owc_stiffness,
            p.owc_stiffness_cubic,
            k1 * low.input_torque,
        );
        Derived {
            rotor,
            k1,
            k2,
            a1,
            a2,
            mass,
            mass_inv,
            minv_a2,
            a2_minv_a2: a2.dot(minv_a2),
            torque_rated,
            low,
            high: trim(p.ratio_high),
            owc_preload,
        }
    }

    /// MODEL.md §5: the steady low-gear state (clutch mode m = −1).
    pub fn initial_state(&self, p: &Params) -> [f64; ix::N] {
        let mut y = [0.0; ix::N];
        y[ix::TE1] = self.low.input_torque / 2.0;
        y[ix::TE2] = self.low.input_torque / 2.0;
        y[ix::OMEGA_E] = p.speed_rated;
        y[ix::PHI_IN] = self.low.input_torque / p.shaft_stiffness;
        y[ix::OMEGA_S] = p.speed_rated;
        y[ix::OMEGA_C] = p.speed_rated / p.ratio_low;
        y[ix::DELTA] = -self.owc_preload;
        y[ix::PHI1] = self.low.torque / p.mast_stiffness;
        y[ix::PHI2] = self.low.torque / p.mast_stiffness;
        y[ix::OMEGA_M1] = self.low.omega;
        y[ix::OMEGA_M2] = self.low.omega;
        // z = 0: the trim needs no correction (§6a).
        y[ix::Z] = 0.0;
        y
    }
}

/// MODEL.md §4 for gear ratio `ratio`: T_req = mg/2, v_i from momentum theory,
/// θ from blade-element theory, Q = Q(θ, ω), T_in = 2Q/(i_p·i).
fn trim(p: &Params, rotor: &Rotor, ratio: f64, torque_rated: f64) -> Trim {
    let omega = p.speed_rated / (ratio * p.mast_ratio);
    let t_req = p.mass * p.g / 2.0;
    let vc = p.climb_speed;
    let v_i = -vc / 2.0 + (vc * vc / 4.0 + t_req / (2.0 * p.rho * rotor.area)).sqrt();
    let u = vc + v_i;
    let r = p.radius;
    let theta = (t_req / rotor.k + u * omega * r * r / 2.0) / (omega * omega * r.powi(3) / 3.0);
    let torque = rotor.loads(theta, omega).torque;
    let input_torque = 2.0 * torque / (p.mast_ratio * ratio);
    Trim {
        omega,
        theta,
        inflow: u,
        torque,
        input_torque,
        fuel: input_torque / (2.0 * torque_rated),
    }
}

/// The d > 0 with k d + k3 d³ = f (Newton from the linear solution; the cubic is
/// monotone for k, k3 ≥ 0, so the iteration decreases monotonically onto the root).
fn solve_preload(k: f64, k3: f64, f: f64) -> f64 {
    let mut d = f / k;
    for _ in 0..100 {
        let r = k * d + k3 * d * d * d - f;
        let step = r / (k + 3.0 * k3 * d * d);
        d -= step;
        if step.abs() <= 1e-15 * d.abs() {
            break;
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trim_matches_model_md() {
        let d = Derived::new(&Params::default());
        // MODEL.md §4 quotes these (to the digits shown).
        assert!((d.low.theta - 0.167).abs() < 5e-4, "{}", d.low.theta);
        assert!((d.high.theta - 0.104).abs() < 5e-4, "{}", d.high.theta);
        assert!((d.low.fuel - 0.373).abs() < 5e-4, "{}", d.low.fuel);
        assert!((d.high.fuel - 0.546).abs() < 5e-4, "{}", d.high.fuel);
        assert!(
            (d.low.input_torque - 797.0).abs() < 0.5,
            "{}",
            d.low.input_torque
        );
        assert!(
            (d.high.input_torque - 1167.0).abs() < 0.5,
            "{}",
            d.high.input_torque
        );
    }

    #[test]
    fn mass_matrix_is_spd_and_inverted() {
        let d = Derived::new(&Params::default());
        assert!(d.mass.determinant() > 0.0 && d.mass.x_axis.x > 0.0);
        let id = d.mass * d.mass_inv;
        assert!((id - DMat2::IDENTITY).abs_diff_eq(DMat2::ZERO, 1e-12));
    }

    #[test]
    fn cubic_preload_solves_its_equation() {
        let d = solve_preload(2e5, 1e9, 1000.0);
        assert!((2e5 * d + 1e9 * d.powi(3) - 1000.0).abs() < 1e-9);
    }
}
