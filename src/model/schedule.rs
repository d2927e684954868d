//! Control schedules (MODEL.md §6): fuel, clutch pressure and pitch as functions
//! of time, in f64, and the times where they have kinks.

use super::{Derived, Params};

/// The controls at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Controls {
    pub fuel1: f64,
    pub fuel2: f64,
    /// dFue_k/dt, the fuel schedules' slopes (right-sided at a ramp's ends):
    /// what the governor's sliding mode needs (MODEL.md §6a).
    pub fuel_rate: [f64; 2],
    /// Clutch pressure p, Pa.
    pub pressure: f64,
    /// Clutch normal capacity N = max(0, A_p·p − F_ret)·r_e·n (friction torque = μ·N).
    pub normal: f64,
    pub theta1: f64,
    pub theta2: f64,
}

/// ramp(t; t0, d) = clamp((t − t0)/d, 0, 1).
pub fn ramp(t: f64, t0: f64, d: f64) -> f64 {
    ((t - t0) / d).clamp(0.0, 1.0)
}

/// d/dt ramp(t; t0, d): 1/d on [t0, t0 + d), else 0 (the right-sided slope).
pub fn ramp_rate(t: f64, t0: f64, d: f64) -> f64 {
    let s = (t - t0) / d;
    if (0.0..1.0).contains(&s) {
        1.0 / d
    } else {
        0.0
    }
}

/// exp_ramp(t; t0, d, κ) = (1 − e^(−κ s))/(1 − e^(−κ)), s = ramp(t; t0, d); κ = 0 is s.
pub fn exp_ramp(t: f64, t0: f64, d: f64, kappa: f64) -> f64 {
    let s = ramp(t, t0, d);
    if kappa == 0.0 {
        s
    } else {
        (-(-kappa * s).exp_m1()) / (-(-kappa).exp_m1())
    }
}

/// The controls of MODEL.md §6 at time t.
pub fn controls(p: &Params, d: &Derived, t: f64) -> Controls {
    let fuel = |up: f64, down: f64| {
        d.low.fuel
            + (d.high.fuel - d.low.fuel)
                * (ramp(t, up, p.up_fue_duration) - ramp(t, down, p.down_duration))
    };
    let fuel_rate = |up: f64, down: f64| {
        (d.high.fuel - d.low.fuel)
            * (ramp_rate(t, up, p.up_fue_duration) - ramp_rate(t, down, p.down_duration))
    };
    let pitch = |up: f64, down: f64| {
        d.low.theta
            + (d.high.theta - d.low.theta)
                * (ramp(t, up, p.up_pit_duration) - ramp(t, down, p.down_duration))
    };
    let pressure = p.pressure_max
        * (exp_ramp(t, p.up_hyd_start, p.up_hyd_duration, p.up_hyd_steepness)
            - ramp(t, p.down_hyd_start, p.down_duration))
        .max(0.0);
    Controls {
        fuel1: fuel(p.up_fue1_start, p.down_fue1_start),
        fuel2: fuel(p.up_fue2_start, p.down_fue2_start),
        fuel_rate: [
            fuel_rate(p.up_fue1_start, p.down_fue1_start),
            fuel_rate(p.up_fue2_start, p.down_fue2_start),
        ],
        pressure,
        normal: normal_capacity(p, pressure),
        theta1: pitch(p.up_pit1_start, p.down_pit1_start),
        theta2: pitch(p.up_pit2_start, p.down_pit2_start),
    }
}

/// §7: N(t) = max(0, A_p·p(t) − F_ret)·r_e·n.
pub fn normal_capacity(p: &Params, pressure: f64) -> f64 {
    (p.piston_area * pressure - p.return_force).max(0.0) * p.clutch_radius * p.faces
}

/// Every time in (0, t_end) where a schedule has a kink: ramp starts and ends,
/// and where the pressure's max(0, ·) or the return force's max(0, ·) switches.
/// An adaptive integrator steps onto these rather than across them.
pub fn breakpoints(p: &Params, d: &Derived) -> Vec<f64> {
    let ramps = [
        (p.up_fue1_start, p.up_fue_duration),
        (p.up_fue2_start, p.up_fue_duration),
        (p.up_hyd_start, p.up_hyd_duration),
        (p.up_pit1_start, p.up_pit_duration),
        (p.up_pit2_start, p.up_pit_duration),
        (p.down_fue1_start, p.down_duration),
        (p.down_fue2_start, p.down_duration),
        (p.down_hyd_start, p.down_duration),
        (p.down_pit1_start, p.down_duration),
        (p.down_pit2_start, p.down_duration),
    ];
    let mut ts: Vec<f64> = ramps.iter().flat_map(|&(t0, dur)| [t0, t0 + dur]).collect();
    // The piston force crosses the return force where A_p·p = F_ret: the
    // capacity N has a kink there. Located by bisection on the monotone pieces.
    let excess = |t: f64| p.piston_area * controls(p, d, t).pressure - p.return_force;
    let mut grid: Vec<f64> = ts
        .iter()
        .copied()
        .filter(|t| *t > 0.0 && *t < p.t_end)
        .collect();
    grid.extend([0.0, p.t_end]);
    grid.sort_by(f64::total_cmp);
    for w in grid.windows(2) {
        let (mut a, mut b) = (w[0], w[1]);
        if b <= a {
            continue;
        }
        let (fa, fb) = (excess(a), excess(b));
        if (fa > 0.0) == (fb > 0.0) {
            continue;
        }
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if (excess(m) > 0.0) == (fa > 0.0) {
                a = m;
            } else {
                b = m;
            }
            if b - a <= 1e-14 * b.abs().max(1.0) {
                break;
            }
        }
        ts.push(0.5 * (a + b));
    }
    ts.retain(|t| *t > 0.0 && *t < p.t_end);
    ts.sort_by(f64::total_cmp);
    ts.dedup();
    ts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedules_hold_the_trims_outside_the_shifts() {
        let p = Params::default();
        let d = Derived::new(&p);
        let c0 = controls(&p, &d, 5.0);
        assert_eq!(
            (c0.fuel1, c0.theta2, c0.pressure),
            (d.low.fuel, d.low.theta, 0.0)
        );
        let c1 = controls(&p, &d, 30.0);
        assert!((c1.fuel2 - d.high.fuel).abs() < 1e-15 && (c1.theta1 - d.high.theta).abs() < 1e-15);
        assert_eq!(c1.pressure, p.pressure_max);
        let c2 = controls(&p, &d, 55.0);
        assert!((c2.fuel1 - d.low.fuel).abs() < 1e-15 && c2.pressure == 0.0);
    }

    #[test]
    fn exp_ramp_has_the_linear_limit() {
        for s in [0.0, 0.3, 1.0] {
            assert!((exp_ramp(s, 0.0, 1.0, 1e-9) - s).abs() < 1e-8);
        }
    }
}
