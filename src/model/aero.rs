//! Rotor aerodynamics (MODEL.md §3): momentum inflow, blade-element thrust and
//! torque of one rotor, quasi-steady, in f64.

use super::Params;

/// The constants of one rotor's aerodynamics (MODEL.md §2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rotor {
    /// Blade-element lift constant K = N_b·½ρ·c·a0.
    pub k: f64,
    /// Profile drag constant K_d = N_b·½ρ·c·C_D.
    pub k_d: f64,
    /// Rotor radius R.
    pub radius: f64,
    /// Disk area A = πR².
    pub area: f64,
    /// Air density ρ.
    pub rho: f64,
    /// Axial inflow v_c.
    pub climb_speed: f64,
}

/// Thrust, torque and total inflow u = v_c + v_i of one rotor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Loads {
    pub thrust: f64,
    pub torque: f64,
    pub inflow: f64,
}

impl Rotor {
    pub fn new(p: &Params) -> Rotor {
        // §2: c = σπR/N_b; K = N_b·½ρ·c·a0; K_d = N_b·½ρ·c·C_D; A = πR².
        let chord = p.solidity * std::f64::consts::PI * p.radius / p.blades;
        let half_rho_c = p.blades * 0.5 * p.rho * chord;
        Rotor {
            k: half_rho_c * p.lift_slope,
            k_d: half_rho_c * p.drag_coeff,
            radius: p.radius,
            area: std::f64::consts::PI * p.radius * p.radius,
            rho: p.rho,
            climb_speed: p.climb_speed,
        }
    }

    /// §3: u solves a·u² + b·u + c = 0 with a = 2ρA, b = KωR²/2 − a·v_c,
    /// c = −Kθω²R³/3; u = (−b + √max(b² − 4ac, 0)) / (2a).
    pub fn inflow(&self, theta: f64, omega: f64) -> f64 {
        let r = self.radius;
        let a = 2.0 * self.rho * self.area;
        let b = self.k * omega * r * r / 2.0 - a * self.climb_speed;
        let c = -self.k * theta * omega * omega * r * r * r / 3.0;
        (-b + (b * b - 4.0 * a * c).max(0.0).sqrt()) / (2.0 * a)
    }

    /// §3: T = K(θω²R³/3 − uωR²/2); Q = K(θuωR³/3 − u²R²/2) + K_d·ω²R⁴/4.
    pub fn loads(&self, theta: f64, omega: f64) -> Loads {
        let r = self.radius;
        let u = self.inflow(theta, omega);
        let thrust = self.k * (theta * omega * omega * r.powi(3) / 3.0 - u * omega * r * r / 2.0);
        let torque = self.k * (theta * u * omega * r.powi(3) / 3.0 - u * u * r * r / 2.0)
            + self.profile_torque(omega);
        Loads {
            thrust,
            torque,
            inflow: u,
        }
    }

    /// The profile-drag part of the torque, K_d·ω²R⁴/4.
    pub fn profile_torque(&self, omega: f64) -> f64 {
        self.k_d * omega * omega * self.radius.powi(4) / 4.0
    }
}
