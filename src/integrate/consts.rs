//! The per-run constants of the lockstep algorithm, computed once per run in
//! f64 on the host: the CPU twin holds them in lane packs, the WGSL kernel reads
//! them from one copy for the batch (`struct Consts` in
//! `shaders/drivetrain.wgsl`, member for member) and each run's copy of the
//! members that vary (`gpu::layout::Varying`). One definition serves both, so
//! the two cannot drift.

use crate::model::{Model, Params, schedule};

/// Declares a `#[repr(C)]` struct whose members are all `T` or `[T; n]`, with
/// `FIELDS` (names and offsets in elements) for the WGSL layout test.
/// Every member has the size and alignment of `T`, so the struct has no
/// padding and is laid out as `[T; LEN]`. Array members are [`Arr`].
macro_rules! flat_struct {
    ($(#[$m:meta])* pub struct $name:ident<T> { $($(#[$fm:meta])* pub $f:ident: $ty:ty,)* }) => {
        $(#[$m])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub struct $name<T> { $($(#[$fm])* pub $f: $ty,)* }

        impl<T: Copy> $name<T> {
            /// The number of elements.
            pub const LEN: usize = std::mem::size_of::<$name<u32>>() / 4;
            /// (name, offset in elements) of every member, in declaration order.
            pub const FIELDS: &'static [(&'static str, usize)] =
                &[$((stringify!($f), std::mem::offset_of!($name<u32>, $f) / 4)),*];

            /// Every element in declaration order.
            pub fn to_array(&self) -> Vec<T> {
                // SAFETY: repr(C) with every member T or Arr<T, n> (transparent
                // over [T; n]): no padding, LEN consecutive T.
                let p = self as *const Self as *const T;
                (0..Self::LEN).map(|i| unsafe { *p.add(i) }).collect()
            }

            /// The struct whose elements, in declaration order, are `a`.
            pub fn from_fn(mut a: impl FnMut(usize) -> T) -> Self
            where
                T: Default,
            {
                let mut out = Self::default();
                let p = &mut out as *mut Self as *mut T;
                for i in 0..Self::LEN {
                    // SAFETY: as in `to_array`.
                    unsafe { *p.add(i) = a(i) };
                }
                out
            }
        }
    };
}

/// n elements of T: an array member of a [`flat_struct!`].
#[repr(transparent)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arr<T, const N: usize>(pub [T; N]);

impl<T: Default, const N: usize> Default for Arr<T, N> {
    fn default() -> Self {
        Arr(std::array::from_fn(|_| T::default()))
    }
}

impl<T, const N: usize> std::ops::Index<usize> for Arr<T, N> {
    type Output = T;
    #[inline(always)]
    fn index(&self, i: usize) -> &T {
        &self.0[i]
    }
}

impl<T, const N: usize> std::ops::IndexMut<usize> for Arr<T, N> {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut T {
        &mut self.0[i]
    }
}

flat_struct! {
    /// Per-run constants of MODEL.md §2–§7, precomputed so that the step does
    /// no division and no transcendental other than √ and exp.
    pub struct RunConsts<T> {
        pub inv_speed_rated: T,
        /// 2Ω_e0: the overspeed limit of §10.
        pub overspeed: T,
        pub p1: T,
        pub p2: T,
        pub p3: T,
        pub torque_rated: T,
        pub inv_lag: T,
        pub inv_je: T,
        /// The speed governor (MODEL.md §6a): k_p, k_i, 1/k_i (0 where k_i
        /// = 0, which never slides) and the fuel limit.
        pub kp: T,
        pub ki: T,
        pub inv_ki: T,
        pub fuel_max: T,
        pub k_in: T,
        pub c_in: T,
        pub inv_ip: T,
        pub k_m: T,
        pub c_m: T,
        pub inv_ir: T,
        /// Aerodynamics (a = 2ρA): 1/(2a), 4a, a·v_c, K R²/2, K R³/3, K_d R⁴/4.
        pub aero_inv_2a: T,
        pub aero_4a: T,
        pub aero_a_vc: T,
        pub k_r2_half: T,
        pub k_r3_third: T,
        pub kd_r4_quarter: T,
        pub a1: Arr<T, 2>,
        pub a2: Arr<T, 2>,
        /// M⁻¹ (symmetric): m00, m01, m11.
        pub minv: Arr<T, 3>,
        /// M⁻¹a2 and 1/(a2ᵀM⁻¹a2).
        pub minv_a2: Arr<T, 2>,
        pub inv_a2_minv_a2: T,
        pub k_o: T,
        pub k_o3: T,
        pub c_o: T,
        pub mu_d: T,
        pub mu_s: T,
        pub piston_area: T,
        pub return_force: T,
        /// r_e·n.
        pub radius_faces: T,
        pub pressure_max: T,
        pub fuel_low: T,
        pub fuel_step: T,
        pub theta_low: T,
        pub theta_step: T,
        /// Ramp starts t0 = n0·dt + f0 (n0 whole, |f0| ≤ dt/2) as n0 and f0, so
        /// that t − t0 = (k − n0)·dt − f0 is exact in f32 up to the last rounding
        /// (k·dt itself would carry an error of ulp(60 s) ≈ 4e-6 s, 0.4 % of a
        /// step). Order: up fue1, fue2, hyd, pit1, pit2; down fue1, fue2, hyd,
        /// pit1, pit2.
        pub start_step: Arr<T, 10>,
        pub start_frac: Arr<T, 10>,
        pub dt: T,
        /// 1/duration: up fue, up hyd, up pit, down.
        pub inv_dur: Arr<T, 4>,
        pub kappa: T,
        /// 1/(1 − e^(−κ)), 0 where κ = 0 (then the linear ramp is used).
        pub inv_exp_den: T,
        /// Where the schedules move, per shift (up, down), as the whole steps
        /// [from, to] of [`busy`]: outside both, every control is constant.
        pub busy: Arr<T, 4>,
        /// The schedule kinks inside steps (MODEL.md §8: ramp starts and ends,
        /// A_p·p = F_ret), in time order, each at t = (n + φ)·dt as n and φ ∈
        /// (0, 1); the rest [`NO_KINK`]. Kinks on the grid need no split.
        pub kink_step: Arr<T, KINKS>,
        pub kink_frac: Arr<T, KINKS>,
    }
}

/// Slots for schedule kinks per run: the 20 ramp ends, the crossings of the
/// return force and a final [`NO_KINK`]. Kinks beyond the first `KINKS − 1`
/// (only schedules with many crossings have them) are not split at.
pub const KINKS: usize = 24;
/// The step index of an empty kink slot: past any run (2²⁴ steps, exact in f32).
pub const NO_KINK: f64 = 16_777_216.0;

/// The kinks of `m`'s schedules that fall inside a step, as (n, φ).
fn kinks(m: &Model) -> [(f64, f64); KINKS] {
    let p = &m.params;
    let mut out = [(NO_KINK, 0.0); KINKS];
    let inside = schedule::breakpoints(p, &m.derived)
        .into_iter()
        .filter_map(|t| {
            let x = t / p.dt;
            let n = x.floor();
            // Within 1e-9 of a step of the grid: on it.
            let frac = x - n;
            (frac > 1e-9 && frac < 1.0 - 1e-9).then_some((n, frac))
        });
    for (slot, kink) in out.iter_mut().zip(inside.take(KINKS - 1)) {
        *slot = kink;
    }
    out
}

/// The steps where the schedules of §6 move, up shift then down shift:
/// [from, to] = [⌊t_first/dt⌋ − 1, ⌈t_last/dt⌉ + 1] over the shift's ramps
/// (first start, last end). A step k with k + 1 < from or k > to lies a whole
/// step clear of every ramp of that shift, so each of its ramps clamps to
/// exactly 0 or 1 at every point of the step; where that holds for both
/// shifts the controls inside the step equal those at its start, bit for
/// bit, and the lockstep step does not evaluate them again.
fn busy(p: &Params) -> [f64; 4] {
    let up = [
        (p.up_fue1_start, p.up_fue_duration),
        (p.up_fue2_start, p.up_fue_duration),
        (p.up_hyd_start, p.up_hyd_duration),
        (p.up_pit1_start, p.up_pit_duration),
        (p.up_pit2_start, p.up_pit_duration),
    ];
    let down = [
        p.down_fue1_start,
        p.down_fue2_start,
        p.down_hyd_start,
        p.down_pit1_start,
        p.down_pit2_start,
    ]
    .map(|t0| (t0, p.down_duration));
    let hull = |ramps: &[(f64, f64)]| {
        let first = ramps.iter().map(|r| r.0).fold(f64::INFINITY, f64::min);
        let last = ramps
            .iter()
            .map(|r| r.0 + r.1)
            .fold(f64::NEG_INFINITY, f64::max);
        ((first / p.dt).floor() - 1.0, (last / p.dt).ceil() + 1.0)
    };
    let (up, down) = (hull(&up), hull(&down));
    [up.0, up.1, down.0, down.1]
}

impl RunConsts<f64> {
    /// The constants of one run.
    pub fn new(m: &Model) -> Self {
        let (p, d) = (&m.params, &m.derived);
        let starts = [
            p.up_fue1_start,
            p.up_fue2_start,
            p.up_hyd_start,
            p.up_pit1_start,
            p.up_pit2_start,
            p.down_fue1_start,
            p.down_fue2_start,
            p.down_hyd_start,
            p.down_pit1_start,
            p.down_pit2_start,
        ];
        let a = 2.0 * p.rho * d.rotor.area;
        let kinks = kinks(m);
        RunConsts {
            inv_speed_rated: 1.0 / p.speed_rated,
            overspeed: 2.0 * p.speed_rated,
            p1: p.p1,
            p2: p.p2,
            p3: p.p3,
            torque_rated: d.torque_rated,
            inv_lag: 1.0 / p.engine_lag,
            inv_je: 1.0 / p.engine_inertia,
            kp: p.governor_kp,
            ki: p.governor_ki,
            inv_ki: if p.governor_ki > 0.0 {
                1.0 / p.governor_ki
            } else {
                0.0
            },
            fuel_max: p.fuel_max,
            k_in: p.shaft_stiffness,
            c_in: p.shaft_damping,
            inv_ip: 1.0 / p.mast_ratio,
            k_m: p.mast_stiffness,
            c_m: p.mast_damping,
            inv_ir: 1.0 / p.rotor_inertia,
            aero_inv_2a: 1.0 / (2.0 * a),
            aero_4a: 4.0 * a,
            aero_a_vc: a * p.climb_speed,
            k_r2_half: d.rotor.k * p.radius.powi(2) / 2.0,
            k_r3_third: d.rotor.k * p.radius.powi(3) / 3.0,
            kd_r4_quarter: d.rotor.k_d * p.radius.powi(4) / 4.0,
            a1: Arr([d.a1.x, d.a1.y]),
            a2: Arr([d.a2.x, d.a2.y]),
            minv: Arr([
                d.mass_inv.x_axis.x,
                d.mass_inv.y_axis.x,
                d.mass_inv.y_axis.y,
            ]),
            minv_a2: Arr([d.minv_a2.x, d.minv_a2.y]),
            inv_a2_minv_a2: 1.0 / d.a2_minv_a2,
            k_o: p.owc_stiffness,
            k_o3: p.owc_stiffness_cubic,
            c_o: p.owc_damping,
            mu_d: p.mu_dynamic,
            mu_s: p.mu_static,
            piston_area: p.piston_area,
            return_force: p.return_force,
            radius_faces: p.clutch_radius * p.faces,
            pressure_max: p.pressure_max,
            fuel_low: d.low.fuel,
            fuel_step: d.high.fuel - d.low.fuel,
            theta_low: d.low.theta,
            theta_step: d.high.theta - d.low.theta,
            start_step: Arr(starts.map(|t0| (t0 / p.dt).round())),
            start_frac: Arr(starts.map(|t0| t0 - (t0 / p.dt).round() * p.dt)),
            dt: p.dt,
            inv_dur: Arr([
                1.0 / p.up_fue_duration,
                1.0 / p.up_hyd_duration,
                1.0 / p.up_pit_duration,
                1.0 / p.down_duration,
            ]),
            kappa: p.up_hyd_steepness,
            inv_exp_den: if p.up_hyd_steepness == 0.0 {
                0.0
            } else {
                1.0 / (-(-p.up_hyd_steepness).exp_m1())
            },
            busy: Arr(busy(p)),
            kink_step: Arr(kinks.map(|k| k.0)),
            kink_frac: Arr(kinks.map(|k| k.1)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_layout() {
        let n = RunConsts::<f32>::LEN;
        assert_eq!(std::mem::size_of::<RunConsts<f32>>(), 4 * n);
        assert_eq!(std::mem::size_of::<RunConsts<f64>>(), 8 * n);
        assert_eq!(
            RunConsts::<f32>::FIELDS.last().unwrap(),
            &("kink_frac", n - KINKS)
        );
        let c = RunConsts::new(&Model::default());
        let back = RunConsts::from_fn(|i| c.to_array()[i]);
        assert_eq!(back, c);
        assert_eq!(c.to_array()[RunConsts::<f64>::FIELDS[26].1], c.minv[0]);
        assert_eq!(RunConsts::<f64>::FIELDS[26].0, "minv");
    }

    /// The default schedule's ramps start and end on whole seconds, on the
    /// grid: its only kinks inside steps are the two crossings of the return
    /// force (rising pressure in the upshift, falling in the downshift), in
    /// order, each where A_p·p = F_ret; the rest of the list is empty. A ramp
    /// start moved off the grid adds its start and end.
    #[test]
    fn kinks_inside_steps() {
        let m = Model::default();
        let (p, d) = (&m.params, &m.derived);
        let c = RunConsts::new(&m);
        let real: Vec<(f64, f64)> = (0..KINKS)
            .map(|i| (c.kink_step[i], c.kink_frac[i]))
            .filter(|k| k.0 != NO_KINK)
            .collect();
        assert_eq!(real.len(), 2, "{real:?}");
        for &(n, frac) in &real {
            assert!(frac > 0.0 && frac < 1.0);
            let t = (n + frac) * p.dt;
            let excess = p.piston_area * schedule::controls(p, d, t).pressure - p.return_force;
            assert!(excess.abs() < 1e-6 * p.return_force, "t {t}: {excess}");
        }
        assert!(real[0].0 < real[1].0);
        assert_eq!(c.kink_step[KINKS - 1], NO_KINK);

        let mut q = p.clone();
        q.up_fue2_start = 15.0004;
        let moved = RunConsts::new(&Model::new(q).unwrap());
        let steps: Vec<f64> = (0..KINKS)
            .map(|i| moved.kink_step[i])
            .filter(|&k| k != NO_KINK)
            .collect();
        assert_eq!(steps.len(), 4, "{steps:?}");
        assert!(steps.contains(&15000.0) && steps.contains(&18000.0));
    }
}
