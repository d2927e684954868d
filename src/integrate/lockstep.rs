//! The lockstep integrator: classical RK4 at fixed dt over groups of W lanes
//! (runs) in lane packs, with the clutch mode logic at step ends (MODEL.md §8)
//! and the in-run accumulators of §9 updated as it goes. No trajectory is
//! stored and nothing is allocated inside the step loop.
//!
//! This is the CPU twin of `shaders/drivetrain.wgsl`: one lane here is one
//! invocation there, statement by statement, with `select` for every branch.
//! Batches live in flat arrays of groups (array-of-structures-of-packs), one
//! group per rayon task; a group runs any span of steps (`advance`) so the time
//! span can be chunked like the GPU's dispatches.

use rayon::prelude::*;
// Loops over the 11 states and 11 signals are unrolled by `seq!`: left as loops,
// LLVM vectorises them across the state index (gathers and scatters over the
// packs) instead of across the lanes.
use seq_macro::seq;

use super::consts::RunConsts;
use super::lanes::{Element, Mask, Pack};
use crate::metrics::{
    Lockstepped, NOT_SAMPLED, Outcome, Precision, SignalSummary, UNSET, windows_of,
};
use crate::model::rhs::sig;
use crate::model::{Model, ix};

/// Per-lane constants, precomputed in f64 on the host and rounded once.
type Consts<E, const W: usize> = RunConsts<Pack<E, W>>;

/// The 11 continuous states and the clutch mode m ∈ {−1, 0, 1}.
#[derive(Clone, Copy, Debug)]
struct State<E, const W: usize> {
    y: [Pack<E, W>; ix::N],
    /// Compensated (Kahan) summation: the part of each update that rounding
    /// dropped, added back next step. In f32 a rotor-speed update (≈ 3e-3 rad/s
    /// on 36 rad/s) would otherwise lose ulp/2 ≈ 1e-6 every step, and increments
    /// below half an ulp would vanish, stalling each state ~2e-3 rad/s short of
    /// its equilibrium.
    carry: [Pack<E, W>; ix::N],
    mode: Pack<E, W>,
}

/// The controls of MODEL.md §6 at one time.
#[derive(Clone, Copy)]
struct Controls<E, const W: usize> {
    fuel1: Pack<E, W>,
    fuel2: Pack<E, W>,
    pressure: Pack<E, W>,
    normal: Pack<E, W>,
    theta1: Pack<E, W>,
    theta2: Pack<E, W>,
}

/// The in-run accumulators of §9 and §10 for one group.
#[derive(Clone, Copy, Debug)]
struct Accumulators<E, const W: usize> {
    first: [[Pack<E, W>; sig::N]; 2],
    last: [[Pack<E, W>; sig::N]; 2],
    max: [[Pack<E, W>; sig::N]; 2],
    min: [[Pack<E, W>; sig::N]; 2],
    rate: [[Pack<E, W>; sig::N]; 2],
    prev: [Pack<E, W>; sig::N],
    /// lock, unlock, engage, release: the first step end k+1 in the window at
    /// which each happened (a whole number, exact in f32 to 2²⁴ steps), UNSET if none.
    events: [[Pack<E, W>; 4]; 2],
    clutch_energy: [Pack<E, W>; 2],
    non_finite: Mask<W>,
    overspeed: Mask<W>,
    mode_at_up_end: Pack<E, W>,
    delta_at_down_end: Pack<E, W>,
}

#[derive(Clone, Copy, Debug)]
struct Group<E, const W: usize> {
    c: Consts<E, W>,
    s: State<E, W>,
    acc: Accumulators<E, W>,
}

/// What every lane of a batch shares: the step, the step count, the windows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub dt: f64,
    pub steps: usize,
    /// The sample ranges k0..=k1 of the up and down windows.
    pub windows: [(usize, usize); 2],
}

impl Grid {
    /// The grid of a batch, checking that every run shares it.
    pub fn of(models: &[Model]) -> Result<Grid, GridMismatch> {
        assert!(!models.is_empty(), "a batch needs at least one run");
        let p0 = &models[0].params;
        let grid = Grid {
            dt: p0.dt,
            steps: p0.steps(),
            windows: windows_of(p0),
        };
        for (run, m) in models.iter().enumerate() {
            let p = &m.params;
            let what = if p.dt != p0.dt {
                "sim.dt"
            } else if p.t_end != p0.t_end {
                "sim.t_end"
            } else if windows_of(p) != grid.windows {
                "windows"
            } else {
                continue;
            };
            return Err(GridMismatch { run, what });
        }
        Ok(grid)
    }
}

/// Why a set of runs cannot share one lockstep batch.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error(
    "run {run}: {what} differs from run 0's; runs in one lockstep batch share sim.dt, sim.t_end and the windows"
)]
pub struct GridMismatch {
    pub run: usize,
    pub what: &'static str,
}

// The seq! loops below count to 11.
const _: () = assert!(
    ix::N == 11 && sig::N == 11,
    "the seq! loops below count to 11"
);

/// Lanes per group in f32: one AVX-512 register of 16 floats.
pub const LANES_F32: usize = 16;
/// Lanes per group in f64: one AVX-512 register of 8 doubles.
pub const LANES_F64: usize = 8;

/// A batch of runs advanced together, in precision E with W lanes per group.
pub struct Lockstep<E: Element, const W: usize> {
    groups: Vec<Group<E, W>>,
    runs: usize,
    grid: Grid,
    /// Steps taken so far.
    k: usize,
}

impl<E: Element, const W: usize> Lockstep<E, W> {
    /// Sets every run at its initial state (MODEL.md §5).
    pub fn new(models: &[Model]) -> Result<Self, GridMismatch> {
        let grid = Grid::of(models)?;
        let groups = models
            .chunks(W)
            .map(|chunk| {
                // Padding lanes repeat the chunk's last run; their results are dropped.
                let lane = |i: usize| &chunk[i.min(chunk.len() - 1)];
                Group::new(lane)
            })
            .collect();
        Ok(Lockstep {
            groups,
            runs: models.len(),
            grid,
            k: 0,
        })
    }

    /// The steps taken so far and the number of steps of the whole span.
    pub fn progress(&self) -> (usize, usize) {
        (self.k, self.grid.steps)
    }

    /// Advances every run by up to `steps` steps (not past t_end), in parallel over groups.
    pub fn advance(&mut self, steps: usize) {
        let (k0, k1) = (self.k, (self.k + steps).min(self.grid.steps));
        let grid = self.grid;
        self.groups
            .par_iter_mut()
            .for_each(|g| dispatch::advance(g, &grid, k0, k1));
        self.k = k1;
    }

    /// Runs to t_end and reduces every run to its outcome, in run order.
    pub fn finish(mut self) -> Vec<Outcome> {
        self.advance(self.grid.steps - self.k);
        let grid = self.grid;
        let mut out = Vec::with_capacity(self.runs);
        for g in &mut self.groups {
            g.final_sample(&grid);
            for lane in 0..W {
                if out.len() < self.runs {
                    out.push(g.outcome(lane, grid.dt));
                }
            }
        }
        out
    }
}

/// Runs every model to t_end in one batch.
///
/// Not generic, so that callers outside this crate (tests, benches) link the
/// instances compiled here instead of compiling the integrator again: f32 in
/// groups of [`LANES_F32`], f64 in groups of [`LANES_F64`].
pub fn run(models: &[Model], precision: Precision) -> Result<Vec<Outcome>, GridMismatch> {
    Ok(match precision {
        Precision::F32 => Lockstep::<f32, LANES_F32>::new(models)?.finish(),
        Precision::F64 => Lockstep::<f64, LANES_F64>::new(models)?.finish(),
    })
}

/// Runs one model alone (a one-lane group), calling `trace(k, signals)` at
/// every sample: the `simulate` path. Lanes are independent, so this gives
/// the bits the same run gets in any lane of any batch.
pub fn run_one(
    model: &Model,
    precision: Precision,
    trace: &mut dyn FnMut(usize, &[f64; sig::N]),
) -> Outcome {
    match precision {
        Precision::F32 => run_traced::<f32>(model, trace),
        Precision::F64 => run_traced::<f64>(model, trace),
    }
}

fn run_traced<E: Element>(model: &Model, trace: &mut dyn FnMut(usize, &[f64; sig::N])) -> Outcome {
    const W: usize = 1;
    let mut g = Group::<E, W>::new(|_| model);
    let grid = Grid::of(std::slice::from_ref(model)).expect("one run shares its own grid");
    let mut sched = g.controls(0);
    for k in 0..grid.steps {
        let signals = g.step(&grid, k, &mut sched);
        trace(k, &signals.map(|s| s.0[0].to_f64()));
    }
    let signals = g.final_sample(&grid);
    trace(grid.steps, &signals.map(|s| s.0[0].to_f64()));
    g.outcome(0, grid.dt)
}

/// The vector instruction sets the lockstep integrator is compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    Avx512,
    Avx2,
    Baseline,
}

impl Isa {
    pub fn name(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512",
            Isa::Avx2 => "avx2",
            Isa::Baseline => "baseline",
        }
    }
}

/// The vector instruction set the lockstep integrator uses on this processor.
pub fn vector_isa() -> Isa {
    dispatch::isa()
}

/// Runtime choice of the widest vector instructions the processor has: the same
/// generic step loop compiled three times (AVX-512, AVX2+FMA, baseline). No
/// floating-point contraction happens in any of them, so all three give the
/// same bits.
mod dispatch {
    use super::{Element, Grid, Group, Isa};

    /// The instruction set `advance` picks on this processor.
    pub(super) fn isa() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512dq")
                && std::arch::is_x86_feature_detected!("avx512vl")
            {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Baseline
    }

    pub(super) fn advance<E: Element, const W: usize>(
        g: &mut Group<E, W>,
        grid: &Grid,
        k0: usize,
        k1: usize,
    ) {
        #[cfg(target_arch = "x86_64")]
        match isa() {
            // SAFETY: `isa` detected the features on this processor.
            Isa::Avx512 => return unsafe { advance_avx512(g, grid, k0, k1) },
            // SAFETY: as above.
            Isa::Avx2 => return unsafe { advance_avx2(g, grid, k0, k1) },
            Isa::Baseline => {}
        }
        g.advance(grid, k0, k1)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,avx")]
    unsafe fn advance_avx512<E: Element, const W: usize>(
        g: &mut Group<E, W>,
        grid: &Grid,
        k0: usize,
        k1: usize,
    ) {
        g.advance(grid, k0, k1)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx")]
    unsafe fn advance_avx2<E: Element, const W: usize>(
        g: &mut Group<E, W>,
        grid: &Grid,
        k0: usize,
        k1: usize,
    ) {
        g.advance(grid, k0, k1)
    }
}

type P<E, const W: usize> = Pack<E, W>;

impl<E: Element, const W: usize> Group<E, W> {
    fn new<'a>(lane: impl Fn(usize) -> &'a Model) -> Self {
        let lanes: [Vec<f64>; W] = std::array::from_fn(|i| RunConsts::new(lane(i)).to_array());
        let c = RunConsts::from_fn(|j| Pack(std::array::from_fn(|i| E::from_f64(lanes[i][j]))));
        let f = |g: &dyn Fn(&Model) -> f64| {
            let mut v = [E::default(); W];
            for (i, x) in v.iter_mut().enumerate() {
                *x = E::from_f64(g(lane(i)));
            }
            Pack(v)
        };
        let mut y = [Pack::default(); ix::N];
        for (i, v) in y.iter_mut().enumerate() {
            *v = f(&|m| m.derived.initial_state(&m.params)[i]);
        }
        let unset = Pack::splat(E::from_f64(UNSET));
        let not_sampled = Pack::splat(E::from_f64(NOT_SAMPLED));
        let zero = [[Pack::default(); sig::N]; 2];
        Group {
            c,
            s: State {
                y,
                carry: [Pack::default(); ix::N],
                mode: Pack::from_f64(-1.0),
            },
            acc: Accumulators {
                first: zero,
                last: zero,
                max: zero,
                min: zero,
                rate: zero,
                prev: [Pack::default(); sig::N],
                events: [[unset; 4]; 2],
                clutch_energy: [Pack::default(); 2],
                non_finite: Mask::splat(false),
                overspeed: Mask::splat(false),
                mode_at_up_end: not_sampled,
                delta_at_down_end: not_sampled,
            },
        }
    }

    /// ramp(t; t0, d) = clamp((t − t0)/d, 0, 1) for ramp `i` at t = kf·dt, with 1/d precomputed.
    #[inline(always)]
    fn ramp(&self, kf: P<E, W>, i: usize, inv_d: P<E, W>) -> P<E, W> {
        let c = &self.c;
        let since = (kf - c.start_step[i]) * c.dt - c.start_frac[i];
        (since * inv_d).clamp(P::from_f64(0.0), P::from_f64(1.0))
    }

    /// MODEL.md §6 at t = kf·dt, kf a whole or half step index.
    #[inline(always)]
    fn controls_at(&self, kf: P<E, W>) -> Controls<E, W> {
        let c = &self.c;
        let zero = P::from_f64(0.0);
        // exp_ramp(t; t0, d, κ) = (1 − e^(−κ s))/(1 − e^(−κ)), s = ramp; linear where κ = 0.
        let s = self.ramp(kf, 2, c.inv_dur[1]);
        let curved = (P::from_f64(1.0) - (-c.kappa * s).exp()) * c.inv_exp_den;
        let rise = P::select(c.kappa.gt(zero), curved, s);
        let pressure = c.pressure_max * (rise - self.ramp(kf, 7, c.inv_dur[3])).max(zero);
        // N = max(0, A_p·p − F_ret)·r_e·n.
        let normal = (c.piston_area * pressure - c.return_force).max(zero) * c.radius_faces;
        Controls {
            fuel1: self.blend(kf, c.fuel_low, c.fuel_step, 0, 0, 5),
            fuel2: self.blend(kf, c.fuel_low, c.fuel_step, 0, 1, 6),
            pressure,
            normal,
            theta1: self.blend(kf, c.theta_low, c.theta_step, 2, 3, 8),
            theta2: self.blend(kf, c.theta_low, c.theta_step, 2, 4, 9),
        }
    }

    /// low + step·[ramp(t; up) − ramp(t; down)]: the fuel and pitch schedules of §6.
    #[inline(always)]
    fn blend(
        &self,
        kf: P<E, W>,
        low: P<E, W>,
        step: P<E, W>,
        up_duration: usize,
        up: usize,
        down: usize,
    ) -> P<E, W> {
        let c = &self.c;
        low + step * (self.ramp(kf, up, c.inv_dur[up_duration]) - self.ramp(kf, down, c.inv_dur[3]))
    }

    #[inline(always)]
    fn controls(&self, k: usize) -> Controls<E, W> {
        self.controls_at(P::from_f64(k as f64))
    }

    /// The torques on the planetary apart from the clutch: T_in, T_out, τ_o and
    /// Q0 = (T_in + a1[0]·τ_o, −T_out + a1[1]·τ_o), plus ω_R1, ω_R2 and δ'.
    #[inline(always)]
    fn planetary(&self, y: &[P<E, W>; ix::N]) -> Planetary<E, W> {
        let c = &self.c;
        let zero = P::from_f64(0.0);
        let t_in = c.k_in * y[ix::PHI_IN] + c.c_in * (y[ix::OMEGA_E] - y[ix::OMEGA_S]);
        let mast_in = y[ix::OMEGA_C] * c.inv_ip;
        let t_m1 = c.k_m * y[ix::PHI1] + c.c_m * (mast_in - y[ix::OMEGA_M1]);
        let t_m2 = c.k_m * y[ix::PHI2] + c.c_m * (mast_in - y[ix::OMEGA_M2]);
        let t_out = (t_m1 + t_m2) * c.inv_ip;
        let omega_r1 = c.a1[0] * y[ix::OMEGA_S] + c.a1[1] * y[ix::OMEGA_C];
        let omega_r2 = c.a2[0] * y[ix::OMEGA_S] + c.a2[1] * y[ix::OMEGA_C];
        let delta = y[ix::DELTA];
        let engaged = delta.lt(zero);
        // δ' = ω_R1 if δ < 0 or ω_R1 < 0, else 0.
        let delta_rate = P::select(engaged | omega_r1.lt(zero), omega_r1, zero);
        // τ_o = max(0, −(k_o δ + k_o3 δ³) − c_o ω_R1) if δ < 0, else 0.
        let spring = c.k_o * delta + c.k_o3 * delta * delta * delta;
        let tau_o = P::select(engaged, (-spring - c.c_o * omega_r1).max(zero), zero);
        Planetary {
            t_in,
            t_m: [t_m1, t_m2],
            t_out,
            mast_in,
            omega_r2,
            delta_rate,
            tau_o,
            q0: [t_in + c.a1[0] * tau_o, -t_out + c.a1[1] * tau_o],
        }
    }

    /// λ = −(a2ᵀM⁻¹Q0)/(a2ᵀM⁻¹a2): the friction torque holding ring R2 at rest.
    #[inline(always)]
    fn lambda(&self, q0: &[P<E, W>; 2]) -> P<E, W> {
        let c = &self.c;
        -(c.minv_a2[0] * q0[0] + c.minv_a2[1] * q0[1]) * c.inv_a2_minv_a2
    }

    /// §3: thrust and torque of one rotor at pitch θ and speed ω. u solves
    /// a·u² + b·u + c = 0 (a = 2ρA, b = KωR²/2 − a·v_c, c = −Kθω²R³/3);
    /// T = K(θω²R³/3 − uωR²/2); Q = K(θuωR³/3 − u²R²/2) + K_d·ω²R⁴/4.
    #[inline(always)]
    fn rotor(&self, theta: P<E, W>, om: P<E, W>) -> (P<E, W>, P<E, W>) {
        let c = &self.c;
        let b = c.k_r2_half * om - c.aero_a_vc;
        let minus_c = c.k_r3_third * theta * om * om;
        let disc = (b * b + c.aero_4a * minus_c).max(P::from_f64(0.0));
        let inflow = (-b + disc.sqrt()) * c.aero_inv_2a;
        let thrust = minus_c - c.k_r2_half * inflow * om;
        let torque = c.k_r3_third * theta * inflow * om - c.k_r2_half * inflow * inflow
            + c.kd_r4_quarter * om * om;
        (thrust, torque)
    }

    /// MODEL.md §7: the derivatives at (t, y) in mode m, and the signals of §9.
    #[inline(always)]
    fn rhs(
        &self,
        u: &Controls<E, W>,
        y: &[P<E, W>; ix::N],
        mode: P<E, W>,
    ) -> ([P<E, W>; ix::N], [P<E, W>; sig::N]) {
        let c = &self.c;
        let zero = P::from_f64(0.0);
        // Engines: T_cmd,k = Fue_k·(P_max/Ω_e0)·max(0, p1 + p2 w − p3 w²) for w > 0.
        let w = y[ix::OMEGA_E] * c.inv_speed_rated;
        let shape = (c.p1 + c.p2 * w - c.p3 * w * w).max(zero);
        let full = P::select(w.gt(zero), c.torque_rated * shape, zero);
        let pl = self.planetary(y);
        let engine_torque = y[ix::TE1] + y[ix::TE2];

        let (thrust1, q1) = self.rotor(u.theta1, y[ix::OMEGA_M1]);
        let (thrust2, q2) = self.rotor(u.theta2, y[ix::OMEGA_M2]);

        // Friction: slip τ_f = −μ_d·N·m; stuck τ_f = λ.
        let lambda = self.lambda(&pl.q0);
        let tau_f = P::select(mode.eq(zero), lambda, -c.mu_d * u.normal * mode);
        // (ω_S', ω_C') = M⁻¹(Q0 + a2·τ_f).
        let g0 = pl.q0[0] + c.a2[0] * tau_f;
        let g1 = pl.q0[1] + c.a2[1] * tau_f;

        let mut d = [zero; ix::N];
        d[ix::TE1] = (u.fuel1 * full - y[ix::TE1]) * c.inv_lag;
        d[ix::TE2] = (u.fuel2 * full - y[ix::TE2]) * c.inv_lag;
        d[ix::OMEGA_E] = (engine_torque - pl.t_in) * c.inv_je;
        d[ix::PHI_IN] = y[ix::OMEGA_E] - y[ix::OMEGA_S];
        d[ix::OMEGA_S] = c.minv[0] * g0 + c.minv[1] * g1;
        d[ix::OMEGA_C] = c.minv[1] * g0 + c.minv[2] * g1;
        d[ix::DELTA] = pl.delta_rate;
        d[ix::PHI1] = pl.mast_in - y[ix::OMEGA_M1];
        d[ix::PHI2] = pl.mast_in - y[ix::OMEGA_M2];
        d[ix::OMEGA_M1] = (pl.t_m[0] - q1) * c.inv_ir;
        d[ix::OMEGA_M2] = (pl.t_m[1] - q2) * c.inv_ir;

        let mut s = [zero; sig::N];
        s[sig::ENGINE_SPEED] = y[ix::OMEGA_E];
        s[sig::INPUT_TORQUE] = pl.t_in;
        s[sig::ROTOR_SPEED] = y[ix::OMEGA_M1];
        s[sig::ROTOR2_SPEED] = y[ix::OMEGA_M2];
        s[sig::OUTPUT_TORQUE] = pl.t_out;
        s[sig::FRICTION_TORQUE] = tau_f;
        s[sig::OWC_TORQUE] = pl.tau_o;
        s[sig::THRUST] = thrust1 + thrust2;
        s[sig::RING2_SPEED] = pl.omega_r2;
        s[sig::PRESSURE] = u.pressure;
        s[sig::ENGINE_TORQUE] = engine_torque;
        (d, s)
    }

    /// Takes sample k of every signal into the window accumulators, and the
    /// status checks that look at samples.
    #[inline(always)]
    fn sample(&mut self, grid: &Grid, k: usize, s: &[P<E, W>; sig::N]) {
        let a = &mut self.acc;
        let omega_e = s[sig::ENGINE_SPEED];
        a.overspeed = a.overspeed | omega_e.gt(self.c.overspeed) | omega_e.lt(P::from_f64(0.0));
        let inv_dt = P::from_f64(1.0 / grid.dt);
        for (w, &(k0, k1)) in grid.windows.iter().enumerate() {
            if k < k0 || k > k1 {
                continue;
            }
            if k == k0 {
                a.first[w] = *s;
                a.max[w] = *s;
                a.min[w] = *s;
            } else {
                seq!(i in 0..11 {
                    a.max[w][i] = a.max[w][i].max(s[i]);
                    a.min[w][i] = a.min[w][i].min(s[i]);
                    a.rate[w][i] = a.rate[w][i].max((s[i] - a.prev[i]).abs() * inv_dt);
                });
            }
            a.last[w] = *s;
        }
        if k == grid.windows[0].1 {
            a.mode_at_up_end = self.s.mode;
        }
        if k == grid.windows[1].1 {
            a.delta_at_down_end = self.s.y[ix::DELTA];
        }
        a.prev = *s;
    }

    /// One RK4 step k → k+1, then the step-end logic of §8. `u0` holds the
    /// controls at t_k on entry and at t_(k+1) on return. Returns the signals
    /// sampled at t_k.
    #[inline(always)]
    fn step(&mut self, grid: &Grid, k: usize, u0: &mut Controls<E, W>) -> [P<E, W>; sig::N] {
        let h = P::from_f64(grid.dt);
        let half = P::from_f64(0.5 * grid.dt);
        let sixth = P::from_f64(grid.dt / 6.0);
        let two = P::from_f64(2.0);
        let zero = P::from_f64(0.0);
        let mode = self.s.mode;
        let y = self.s.y;

        let (f1, signals) = self.rhs(u0, &y, mode);
        self.sample(grid, k, &signals);

        let u_half = self.controls_at(P::from_f64(k as f64 + 0.5));
        let u1 = self.controls(k + 1);
        let (f2, _) = self.rhs(&u_half, &axpy(&y, &f1, half), mode);
        let (f3, _) = self.rhs(&u_half, &axpy(&y, &f2, half), mode);
        let (f4, _) = self.rhs(&u1, &axpy(&y, &f3, h), mode);
        // y ← y + dt/6·(f1 + 2f2 + 2f3 + f4), summed with compensation.
        let mut yn = y;
        let mut carry = self.s.carry;
        seq!(i in 0..11 {
            let inc = sixth * (f1[i] + two * (f2[i] + f3[i]) + f4[i]) + carry[i];
            yn[i] = y[i] + inc;
            carry[i] = inc - (yn[i] - y[i]);
        });

        // clutch_energy: μ_d·N(t_k)·|ω_R2(t_k)|·dt over steps in the window with m ≠ 0.
        let slip_power = P::select(
            mode.ne(zero),
            self.c.mu_d * u0.normal * signals[sig::RING2_SPEED].abs() * h,
            zero,
        );
        for (w, &(k0, k1)) in grid.windows.iter().enumerate() {
            if k >= k0 && k < k1 {
                self.acc.clutch_energy[w] += slip_power;
            }
        }

        // §8, in order: clamp δ, the clutch rules, the finiteness check.
        let delta_old = y[ix::DELTA];
        let clamped = yn[ix::DELTA].gt(zero);
        yn[ix::DELTA] = yn[ix::DELTA].min(zero);
        carry[ix::DELTA] = P::select(clamped, zero, carry[ix::DELTA]);
        let c = &self.c;
        let omega_r2 = c.a2[0] * yn[ix::OMEGA_S] + c.a2[1] * yn[ix::OMEGA_C];
        let slipping = mode.ne(zero);
        let reached = slipping & (mode * omega_r2).le(zero);
        // The inelastic lock: ω ← ω − M⁻¹a2·(a2·ω)/(a2ᵀM⁻¹a2), tried where R2 reached zero.
        let jump = omega_r2 * c.inv_a2_minv_a2;
        let mut ye = yn;
        ye[ix::OMEGA_S] = P::select(
            reached,
            yn[ix::OMEGA_S] - c.minv_a2[0] * jump,
            yn[ix::OMEGA_S],
        );
        ye[ix::OMEGA_C] = P::select(
            reached,
            yn[ix::OMEGA_C] - c.minv_a2[1] * jump,
            yn[ix::OMEGA_C],
        );
        let lambda = self.lambda(&self.planetary(&ye).q0);
        let capacity = c.mu_s * u1.normal;
        let holds = lambda.abs().le(capacity);
        let lock = reached & u1.normal.gt(zero) & holds;
        let flip = reached & !lock;
        let unlock = !slipping & !holds;
        let sign_lambda = P::select(lambda.gt(zero), P::from_f64(1.0), P::from_f64(-1.0));
        let mut new_mode = P::select(lock, zero, mode);
        new_mode = P::select(flip, -mode, new_mode);
        new_mode = P::select(unlock, -sign_lambda, new_mode);
        yn[ix::OMEGA_S] = P::select(lock, ye[ix::OMEGA_S], yn[ix::OMEGA_S]);
        yn[ix::OMEGA_C] = P::select(lock, ye[ix::OMEGA_C], yn[ix::OMEGA_C]);
        carry[ix::OMEGA_S] = P::select(lock, zero, carry[ix::OMEGA_S]);
        carry[ix::OMEGA_C] = P::select(lock, zero, carry[ix::OMEGA_C]);

        let mut finite = Mask::splat(true);
        seq!(i in 0..11 {
            finite = finite & yn[i].is_finite();
        });
        self.acc.non_finite = self.acc.non_finite | !finite;

        // Event metrics: the first step-end time t_(k+1) in each window.
        let engage = delta_old.eq(zero) & yn[ix::DELTA].lt(zero);
        let release = delta_old.lt(zero) & yn[ix::DELTA].eq(zero);
        let k1f = P::from_f64((k + 1) as f64);
        for (w, &(k0, k1)) in grid.windows.iter().enumerate() {
            if k + 1 < k0 || k + 1 > k1 {
                continue;
            }
            for (e, happened) in [lock, unlock, engage, release].into_iter().enumerate() {
                let cur = self.acc.events[w][e];
                let unset = cur.eq(P::from_f64(UNSET));
                self.acc.events[w][e] = P::select(happened & unset, k1f, cur);
            }
        }

        self.s.y = yn;
        self.s.carry = carry;
        self.s.mode = new_mode;
        *u0 = u1;
        signals
    }

    /// Steps k0..k1.
    #[inline(always)]
    fn advance(&mut self, grid: &Grid, k0: usize, k1: usize) {
        let mut u = self.controls(k0);
        for k in k0..k1 {
            self.step(grid, k, &mut u);
        }
    }

    /// The sample at t_end, which no step takes.
    fn final_sample(&mut self, grid: &Grid) -> [P<E, W>; sig::N] {
        let u = self.controls(grid.steps);
        let (_, signals) = self.rhs(&u, &self.s.y, self.s.mode);
        self.sample(grid, grid.steps, &signals);
        signals
    }

    /// Lane `lane`'s outcome.
    fn outcome(&self, lane: usize, dt: f64) -> Outcome {
        let a = &self.acc;
        let v = |p: &P<E, W>| p.0[lane].to_f64();
        Lockstepped {
            signals: std::array::from_fn(|w| {
                std::array::from_fn(|i| SignalSummary {
                    first: v(&a.first[w][i]),
                    last: v(&a.last[w][i]),
                    max: v(&a.max[w][i]),
                    min: v(&a.min[w][i]),
                    peak_rate: v(&a.rate[w][i]),
                })
            }),
            events: a.events.map(|w| w.map(|k| v(&k))),
            clutch_energy: a.clutch_energy.map(|e| v(&e)),
            mode_at_up_end: v(&a.mode_at_up_end),
            delta_at_down_end: v(&a.delta_at_down_end),
            non_finite: a.non_finite.0[lane],
            overspeed: a.overspeed.0[lane],
        }
        .outcome(dt, E::PRECISION)
    }
}

/// An RK4 stage's state, y + s·f.
#[inline(always)]
fn axpy<E: Element, const W: usize>(
    y: &[P<E, W>; ix::N],
    f: &[P<E, W>; ix::N],
    s: P<E, W>,
) -> [P<E, W>; ix::N] {
    let mut out = *y;
    seq!(i in 0..11 {
        out[i] = y[i] + s * f[i];
    });
    out
}

/// The planetary loads of one evaluation.
#[derive(Clone, Copy)]
struct Planetary<E, const W: usize> {
    t_in: P<E, W>,
    t_m: [P<E, W>; 2],
    t_out: P<E, W>,
    mast_in: P<E, W>,
    omega_r2: P<E, W>,
    delta_rate: P<E, W>,
    tau_o: P<E, W>,
    q0: [P<E, W>; 2],
}
