// The lockstep kernel: classical RK4 on the fixed grid t_k = k·dt, one
// invocation per run, with the clutch switches of MODEL.md §8 located inside
// the step and the accumulators of §9–§10 updated as it goes, so that only the
// accumulators ever leave the device. One dispatch advances every run over the
// steps span.k0..span.k1; the host chunks the time span over dispatches.
//
// This is the GPU twin of `src/integrate/lockstep.rs`, statement by statement:
// the same constants (`Consts` is `RunConsts` there), the same operation order,
// the same exp. Every multiply-add inside a function is written `fma()` where
// the twin has `mul_add` (tests/it/gpu.rs `every_multiply_add_is_fused` finds
// any a·b + c left), so no driver's contraction heuristics choose them; naga
// marks nothing NoContraction, so a driver may still fuse a product handed
// across a function or struct (a derivative into the RK4 sum): bit claims
// between kernels compiled differently hold on software adapters (llvmpipe
// never contracts) and within the f32 budget on hardware. Written in `real`, defined by the precision prelude
// (real_f32.wgsl or real_f64.wgsl) the host puts in front.
//
// A template: the host (src/gpu/specialise.rs) fills each `//@generated`
// line for one batch, so that an invocation holds only what its batch needs,
// and writes each loop marked `//@unroll` out straight-line, one block per
// iteration with the index a literal, so that no private array is indexed at
// run time (a driver keeps such an array in local memory, not registers).
// A constant is read as c, a dot and its name: the host rewrites that to the
// name in `batch` (one copy for the batch) or, for a member that varies
// across the batch, in `per_run[run]` (read where used, never copied into the
// invocation). `RunState` keeps only the accumulators of the
// responses the batch records, `sample_windows` takes those samples and
// `switch_windows` the signals on both sides of a switch.

// The grid every run of a batch shares (pipeline-overridable constants).
override STEPS: u32;
override UP_K0: u32;
override UP_K1: u32;
override DOWN_K0: u32;
override DOWN_K1: u32;
// dt and 1/dt, each rounded once from f64.
override H: real;
override INV_DT: real;

// Passes per step, Illinois iterations per located switch and guards: the CPU
// twin's PASSES, LOCATE_ITERATIONS and GUARDS (see there).
const PASSES: u32 = 6u;
const LOCATE_ITERATIONS: u32 = 10u;
const GUARDS: u32 = 5u;
// Schedule-kink slots per run (`consts::KINKS`), the last an empty sentinel.
const KINKS: u32 = 24u;

const LOG2_E: real = 1.4426950408889634;

// States (MODEL.md §5) and signals (§9).
const TE1: u32 = 0u;
const TE2: u32 = 1u;
const OMEGA_E: u32 = 2u;
const PHI_IN: u32 = 3u;
const OMEGA_S: u32 = 4u;
const OMEGA_C: u32 = 5u;
const DELTA: u32 = 6u;
const PHI1: u32 = 7u;
const PHI2: u32 = 8u;
const OMEGA_M1: u32 = 9u;
const OMEGA_M2: u32 = 10u;
const Z: u32 = 11u;
const N: u32 = 12u;

const SIG_ENGINE_SPEED: u32 = 0u;
const SIG_INPUT_TORQUE: u32 = 1u;
const SIG_ROTOR_SPEED: u32 = 2u;
const SIG_ROTOR2_SPEED: u32 = 3u;
const SIG_OUTPUT_TORQUE: u32 = 4u;
const SIG_FRICTION_TORQUE: u32 = 5u;
const SIG_OWC_TORQUE: u32 = 6u;
const SIG_THRUST: u32 = 7u;
const SIG_RING2_SPEED: u32 = 8u;
const SIG_PRESSURE: u32 = 9u;
const SIG_ENGINE_TORQUE: u32 = 10u;

// Per-run constants: `RunConsts` of src/integrate/consts.rs, member for member.
struct Consts {
    inv_speed_rated: real,
    overspeed: real,
    p1: real,
    p2: real,
    p3: real,
    torque_rated: real,
    inv_lag: real,
    inv_je: real,
    kp: real,
    ki: real,
    inv_ki: real,
    fuel_max: real,
    k_in: real,
    c_in: real,
    inv_ip: real,
    k_m: real,
    c_m: real,
    inv_ir: real,
    aero_inv_2a: real,
    aero_4a: real,
    aero_a_vc: real,
    k_r2_half: real,
    k_r3_third: real,
    kd_r4_quarter: real,
    a1: array<real, 2>,
    a2: array<real, 2>,
    minv: array<real, 3>,
    minv_a2: array<real, 2>,
    inv_a2_minv_a2: real,
    k_o: real,
    k_o3: real,
    c_o: real,
    mu_d: real,
    mu_s: real,
    piston_area: real,
    return_force: real,
    radius_faces: real,
    pressure_max: real,
    fuel_low: real,
    fuel_step: real,
    theta_low: real,
    theta_step: real,
    start_step: array<real, 10>,
    start_frac: array<real, 10>,
    dt: real,
    inv_dur: array<real, 4>,
    kappa: real,
    inv_exp_den: real,
    busy: array<real, 4>,
    kink_step: array<real, KINKS>,
    kink_frac: array<real, KINKS>,
}

// One run's state and accumulators: `StateLayout` of src/gpu/layout.rs.
// Band slot j (first, last, max, min) and rate slot j (rate, prev) hold the
// window and signal the generated `sample_windows` names; events are at w·4 +
// (lock, unlock, engage, release), located at (events + event_frac)·dt. Unset
// events are −1, unset end values NOT_SAMPLED (no NaN: the kernel never relies
// on NaN semantics, which Vulkan leaves loose). `kink` indexes the run's next
// schedule kink.
//@generated RunState

// The members of `RunState` an invocation reads or writes in most steps,
// held in `s` (loaded at the dispatch's start, stored at its end); every
// other member (the events, the flags, the values sampled once per window)
// is written where it lives, `states[run]`, at most once per switch or window
// (src/gpu/specialise.rs `COLD`).
//@generated Hot

const NOT_SAMPLED: real = 2.0;
// The one-way clutch's regimes: the CPU twin's OWC_FREE, OWC_LOADED, OWC_SEPARATING.
const OWC_FREE: real = 0.0;
const OWC_LOADED: real = 1.0;
const OWC_SEPARATING: real = 2.0;
const UNSET: real = -1.0;

// The steps of this dispatch, and `one`: the bits of 1.0f, read at run time so
// that no compiler can prove it is 1 (see the compensated sum in `step`).
struct Span {
    k0: u32,
    k1: u32,
    runs: u32,
    one: u32,
}

// The batch's constants (one copy: a storage buffer, since a uniform's arrays
// need a 16-byte stride), and each run's varying members (`PerRun`, generated).
@group(0) @binding(0) var<storage, read> batch: Consts;
@group(0) @binding(1) var<storage, read_write> states: array<RunState>;
@group(0) @binding(2) var<uniform> span: Span;
@group(0) @binding(3) var<storage, read> per_run: array<PerRun>;

//@generated PerRun

var<private> s: Hot;
// This invocation's run, and its next schedule kink (step index, fraction).
var<private> run: u32;
var<private> next_kink: real;
var<private> next_kink_frac: real;

struct Controls {
    fuel1: real,
    fuel2: real,
    // dFue_k/dt, right-sided at a ramp's ends (the governor's sliding mode).
    fuel_rate1: real,
    fuel_rate2: real,
    pressure: real,
    theta1: real,
    theta2: real,
}

// e^x for x ≤ 0, as the CPU twin: x = n ln2 + r, e^x = 2^n·p(r).
fn exp_neg(x0: real) -> real {
    let x = min(max(x0, EXP_LO), 0.0);
    let n = floor(fma(x, LOG2_E, 0.5));
    let r = fma(-n, LN2_LO, fma(-n, LN2_HI, x));
    return ldexp(exp_poly(r), i32(n));
}

// ramp(t; t0, d) = clamp((t − t0)/d, 0, 1) for ramp i at t = (k + φ)·dt:
// t − t0 = ((k − n0) + φ)·dt − f0.
fn ramp(kf: real, phi: real, i: u32, inv_d: real) -> real {
    let since = fma((kf - c.start_step[i]) + phi, c.dt, -c.start_frac[i]);
    return min(max(since * inv_d, 0.0), 1.0);
}

// d/dt ramp(t; t0, d) for ramp i: 1/d on [t0, t0 + d), else 0.
fn ramp_rate(kf: real, phi: real, i: u32, inv_d: real) -> real {
    let since = fma((kf - c.start_step[i]) + phi, c.dt, -c.start_frac[i]);
    let sr = since * inv_d;
    return inv_d * select(real(0.0), real(1.0), sr >= 0.0 && sr < 1.0);
}

// dFue_k/dt = step·[ramp'(t; up) − ramp'(t; down)].
fn fuel_rate(kf: real, phi: real, up: u32, down: u32) -> real {
    return c.fuel_step * (ramp_rate(kf, phi, up, c.inv_dur[0]) - ramp_rate(kf, phi, down, c.inv_dur[3]));
}

// low + step·[ramp(t; up) − ramp(t; down)]: the fuel and pitch schedules of §6.
fn blend(kf: real, phi: real, low: real, step: real, up_duration: u32, up: u32, down: u32) -> real {
    return fma(step, ramp(kf, phi, up, c.inv_dur[up_duration]) - ramp(kf, phi, down, c.inv_dur[3]), low);
}

// MODEL.md §6 at t = (k + φ)·dt, k whole and φ ∈ [0, 1].
fn controls_at(kf: real, phi: real) -> Controls {
    // exp_ramp(t; t0, d, κ) = (1 − e^(−κ s))/(1 − e^(−κ)), s = ramp; linear where κ = 0.
    let sr = ramp(kf, phi, 2u, c.inv_dur[1]);
    let curved = (1.0 - exp_neg(-c.kappa * sr)) * c.inv_exp_den;
    let rise = select(sr, curved, c.kappa > 0.0);
    let pressure = c.pressure_max * max(rise - ramp(kf, phi, 7u, c.inv_dur[3]), 0.0);
    return Controls(
        blend(kf, phi, c.fuel_low, c.fuel_step, 0u, 0u, 5u),
        blend(kf, phi, c.fuel_low, c.fuel_step, 0u, 1u, 6u),
        fuel_rate(kf, phi, 0u, 5u),
        fuel_rate(kf, phi, 1u, 6u),
        pressure,
        blend(kf, phi, c.theta_low, c.theta_step, 2u, 3u, 8u),
        blend(kf, phi, c.theta_low, c.theta_step, 2u, 4u, 9u),
    );
}

// N = max(0, A_p·p − F_ret)·r_e·n at pressure p, evaluated where used (the
// CPU twin's `normal`): not held with the controls through a step.
fn normal_of(pressure: real) -> real {
    return max(fma(c.piston_area, pressure, -c.return_force), 0.0) * c.radius_faces;
}

fn controls(k: u32) -> Controls {
    return controls_at(real(k), 0.0);
}

// The torques on the planetary apart from the clutch.
struct Planetary {
    t_in: real,
    t_m1: real,
    t_m2: real,
    t_out: real,
    mast_in: real,
    omega_r1: real,
    omega_r2: real,
    delta_rate: real,
    // −(k_o δ + k_o3 δ³) − c_o ω_R1: τ_o before its max(0, ·).
    owc_raw: real,
    tau_o: real,
    q0: array<real, 2>,
}

// In the one-way clutch's regime `owc`.
fn planetary(y: array<real, 12>, owc: real) -> Planetary {
    let t_in = fma(c.k_in, y[PHI_IN], c.c_in * (y[OMEGA_E] - y[OMEGA_S]));
    let mast_in = y[OMEGA_C] * c.inv_ip;
    // ω_C/i_p − ω_Mk fused, not mast_in − ω_Mk.
    let t_m1 = fma(c.k_m, y[PHI1], c.c_m * fma(y[OMEGA_C], c.inv_ip, -y[OMEGA_M1]));
    let t_m2 = fma(c.k_m, y[PHI2], c.c_m * fma(y[OMEGA_C], c.inv_ip, -y[OMEGA_M2]));
    let t_out = (t_m1 + t_m2) * c.inv_ip;
    let omega_r1 = fma(c.a1[0], y[OMEGA_S], c.a1[1] * y[OMEGA_C]);
    let omega_r2 = fma(c.a2[0], y[OMEGA_S], c.a2[1] * y[OMEGA_C]);
    let delta = y[DELTA];
    // δ' = ω_R1 unless free; τ_o = −(k_o δ + k_o3 δ³) − c_o ω_R1 where
    // loaded (≥ 0 there: the regime ends where it reaches 0), else 0.
    let delta_rate = select(omega_r1, 0.0, owc == OWC_FREE);
    let spring = fma(c.k_o3 * delta * delta, delta, c.k_o * delta);
    let owc_raw = fma(-c.c_o, omega_r1, -spring);
    let tau_o = select(0.0, owc_raw, owc == OWC_LOADED);
    return Planetary(
        t_in,
        t_m1,
        t_m2,
        t_out,
        mast_in,
        omega_r1,
        omega_r2,
        delta_rate,
        owc_raw,
        tau_o,
        array<real, 2>(fma(c.a1[0], tau_o, t_in), fma(c.a1[1], tau_o, -t_out)),
    );
}

// λ = −(a2ᵀM⁻¹Q0)/(a2ᵀM⁻¹a2): the friction torque holding ring R2 at rest.
fn lambda_of(q0: array<real, 2>) -> real {
    return -fma(c.minv_a2[0], q0[0], c.minv_a2[1] * q0[1]) * c.inv_a2_minv_a2;
}

// §3: thrust and torque of one rotor at pitch θ and speed ω. u solves
// a·u² + b·u + c = 0 (a = 2ρA, b = KωR²/2 − a·v_c, c = −Kθω²R³/3);
// T = K(θω²R³/3 − uωR²/2); Q = K(θuωR³/3 − u²R²/2) + K_d·ω²R⁴/4.
fn rotor(theta: real, om: real) -> vec2<real> {
    let b = fma(c.k_r2_half, om, -c.aero_a_vc);
    let minus_c = c.k_r3_third * theta * om * om;
    let disc = max(fma(b, b, c.aero_4a * minus_c), 0.0);
    let inflow = (sqrt(disc) - b) * c.aero_inv_2a;
    let thrust = fma(-c.k_r2_half * inflow, om, minus_c);
    let torque = fma(
        c.kd_r4_quarter * om,
        om,
        fma(c.k_r3_third * theta * inflow, om, -(c.k_r2_half * inflow * inflow)),
    );
    return vec2<real>(thrust, torque);
}

struct Eval {
    d: array<real, 12>,
    sg: array<real, 11>,
}

// What a (sub)step holds through its stages: the friction clutch's mode m,
// the one-way clutch's regime and each engine's fuel limit (−1 at 0, 0 free,
// +1 at the maximum: the CPU twin's `fuel`).
struct Regime {
    mode: real,
    owc: real,
    fuel1: real,
    fuel2: real,
}

// The governor of one evaluation (MODEL.md §6a; the CPU twin's `Governor`).
struct Governor {
    e: real,
    raw1: real,
    raw2: real,
    command1: real,
    command2: real,
    // D0_k = dFue_k/dt − k_p·Ωe'/Ω_e0.
    drift1: real,
    drift2: real,
    z_rate: real,
}

// A command clamped by the side s (−1, 0, 1) of its held limit: the limit as
// fuel_max·max(s, 0), as the CPU twin writes it.
fn clamp_fuel(s: real, raw: real) -> real {
    return fma(raw, select(real(0.0), real(1.0), s == 0.0), c.fuel_max * max(s, 0.0));
}

// e = 1 − w, raw_k = Fue_k + k_p·e + k_i·z, the commands clamped by the held
// limits, D0_k, and z' = e, but 0 while both are clamped on the side e pushes
// them to, and between 0 and e the −D0_k/k_i that holds a sliding command at
// its limit (the CPU twin's `governor`).
fn governor(u: Controls, y: array<real, 12>, w: real, omega_e_rate: real, r: Regime) -> Governor {
    let e = 1.0 - w;
    let raw1 = fma(c.ki, y[Z], fma(c.kp, e, u.fuel1));
    let raw2 = fma(c.ki, y[Z], fma(c.kp, e, u.fuel2));
    let sign1 = clamp(r.fuel1, -1.0, 1.0);
    let sign2 = clamp(r.fuel2, -1.0, 1.0);
    let de = -(omega_e_rate * c.inv_speed_rated);
    let drift1 = fma(c.kp, de, u.fuel_rate1);
    let drift2 = fma(c.kp, de, u.fuel_rate2);
    let sliding1 = abs(r.fuel1) > 1.5;
    let sliding2 = abs(r.fuel2) > 1.5;
    let need1 = -(drift1 * c.inv_ki);
    let need2 = -(drift2 * c.inv_ki);
    // Blends by 0/1 factors, as the CPU twin writes them.
    let f1 = select(real(0.0), real(1.0), sliding1);
    let f2 = select(real(0.0), real(1.0), sliding2);
    let a = fma(need1, f1, need2 * (1.0 - f1));
    let b = fma(need2, f2, need1 * (1.0 - f2));
    let s = fma(sign1, f1, sign2 * (1.0 - f1));
    let slide = min(max(s * min(s * a, s * b), min(e, 0.0)), max(e, 0.0));
    let wound = sign1 != 0.0 && sign2 == sign1 && sign1 * e > 0.0;
    let fs = max(f1, f2);
    let fw = select(real(0.0), real(1.0), wound);
    let z_rate = fma(slide, fs, e * ((1.0 - fs) * (1.0 - fw)));
    return Governor(e, raw1, raw2, clamp_fuel(sign1, raw1), clamp_fuel(sign2, raw2), drift1, drift2, z_rate);
}

// Engine k's fuel limit after its guard fired (the CPU twin's
// `fuel_limits`, `model::rhs::FuelLimit::next`), before `settle`.
fn next_fuel(now: real, other_side: real, raw: real, drift: real, e: real, fired: bool) -> real {
    let s = clamp(now, -1.0, 1.0);
    let other = clamp(other_side, -1.0, 1.0);
    let ki_on = c.ki > 0.0;
    let reach = select(real(-1.0), real(1.0), raw > 0.5 * c.fuel_max);
    let slides = other == reach && reach * e > 0.0 && ki_on && reach * drift < 0.0;
    let from_free = select(reach, 2.0 * reach, slides);
    let pushed = s * fma(c.ki, e, drift) > 0.0;
    let held = other == s && s * e > 0.0 && ki_on && pushed;
    let from_clamp = select(0.0, 2.0 * s, held);
    let from_slide = select(0.0, s, -(s * drift) <= 0.0);
    let to = select(select(from_clamp, from_slide, abs(now) > 1.5), from_free, now == 0.0);
    return select(now, to, fired);
}

// A sliding command whose other engine is not held at its side is clamped.
fn settle(side: real, other_side: real) -> real {
    let s = clamp(side, -1.0, 1.0);
    return select(side, s, abs(side) > 1.5 && clamp(other_side, -1.0, 1.0) != s);
}

// MODEL.md §7: the derivatives at (t, y) in the regimes r, and the signals of §9.
fn rhs(u: Controls, y: array<real, 12>, r: Regime) -> Eval {
    let mode = r.mode;
    let w = y[OMEGA_E] * c.inv_speed_rated;
    let pl = planetary(y, r.owc);
    let engine_torque = y[TE1] + y[TE2];
    let omega_e_rate = (engine_torque - pl.t_in) * c.inv_je;
    let gov = governor(u, y, w, omega_e_rate, r);
    // Engines: T_cmd,k = Fue_cmd,k·(P_max/Ω_e0)·max(0, p1 + p2 w − p3 w²) for w > 0.
    let shape = max(fma(-(c.p3 * w), w, fma(c.p2, w, c.p1)), 0.0);
    let full = select(0.0, c.torque_rated * shape, w > 0.0);

    let r1 = rotor(u.theta1, y[OMEGA_M1]);
    let r2 = rotor(u.theta2, y[OMEGA_M2]);

    // Friction: slip τ_f = −μ_d·N·m; stuck τ_f = λ.
    let lambda = lambda_of(pl.q0);
    let tau_f = select(-c.mu_d * normal_of(u.pressure) * mode, lambda, mode == 0.0);
    // (ω_S', ω_C') = M⁻¹(Q0 + a2·τ_f).
    let g0 = fma(c.a2[0], tau_f, pl.q0[0]);
    let g1 = fma(c.a2[1], tau_f, pl.q0[1]);

    var e: Eval;
    e.d[TE1] = fma(gov.command1, full, -y[TE1]) * c.inv_lag;
    e.d[TE2] = fma(gov.command2, full, -y[TE2]) * c.inv_lag;
    e.d[OMEGA_E] = omega_e_rate;
    e.d[PHI_IN] = y[OMEGA_E] - y[OMEGA_S];
    e.d[OMEGA_S] = fma(c.minv[0], g0, c.minv[1] * g1);
    e.d[OMEGA_C] = fma(c.minv[1], g0, c.minv[2] * g1);
    e.d[DELTA] = pl.delta_rate;
    e.d[PHI1] = pl.mast_in - y[OMEGA_M1];
    e.d[PHI2] = pl.mast_in - y[OMEGA_M2];
    e.d[OMEGA_M1] = (pl.t_m1 - r1.y) * c.inv_ir;
    e.d[OMEGA_M2] = (pl.t_m2 - r2.y) * c.inv_ir;
    e.d[Z] = gov.z_rate;

    e.sg[SIG_ENGINE_SPEED] = y[OMEGA_E];
    e.sg[SIG_INPUT_TORQUE] = pl.t_in;
    e.sg[SIG_ROTOR_SPEED] = y[OMEGA_M1];
    e.sg[SIG_ROTOR2_SPEED] = y[OMEGA_M2];
    e.sg[SIG_OUTPUT_TORQUE] = pl.t_out;
    e.sg[SIG_FRICTION_TORQUE] = tau_f;
    e.sg[SIG_OWC_TORQUE] = pl.tau_o;
    e.sg[SIG_THRUST] = r1.x + r2.x;
    e.sg[SIG_RING2_SPEED] = pl.omega_r2;
    e.sg[SIG_PRESSURE] = u.pressure;
    e.sg[SIG_ENGINE_TORQUE] = engine_torque;
    return e;
}

fn window(w: u32) -> vec2<u32> {
    return select(vec2<u32>(UP_K0, UP_K1), vec2<u32>(DOWN_K0, DOWN_K1), w == 1u);
}

// Takes sample k of the kept signals into the window accumulators, and the
// status checks that look at samples.
fn sample(k: u32, sg: array<real, 11>) {
    let omega_e = sg[SIG_ENGINE_SPEED];
    if omega_e > c.overspeed || omega_e < 0.0 {
        states[run].overspeed = 1.0;
    }
    sample_windows(k, sg);
    if k == UP_K1 {
        states[run].mode_at_up_end = s.mode;
    }
    if k == DOWN_K1 {
        states[run].delta_at_down_end = s.y[DELTA];
    }
}

//@generated sample_windows

//@generated switch_windows

fn axpy(y: array<real, 12>, f: array<real, 12>, h: real) -> array<real, 12> {
    var out: array<real, 12>;
    //@unroll
    for (var i = 0u; i < N; i++) {
        out[i] = fma(h, f[i], y[i]);
    }
    return out;
}

// One RK4 (sub)step from fraction φ to `stop` of step k: the end, the
// controls at the end, and the slip energy ∫ μ_d·N·|ω_R2| dt where m ≠ 0
// (MODEL.md §9).
struct Sub {
    y: array<real, 12>,
    carry: array<real, 12>,
    u1: Controls,
    energy: real,
}

// μ_d·N·|ω_R2| = |τ_f·ω_R2| while slipping.
fn slip(sg: array<real, 11>, slipping: bool) -> real {
    return select(0.0, abs(sg[SIG_FRICTION_TORQUE] * sg[SIG_RING2_SPEED]), slipping);
}

// One RK4 (sub)step from its first stage e1 = rhs(u0, y, r), evaluated by
// the caller: `step` samples its signals before the other stages (the CPU
// twin's `rk4`), so that they are not live through them.
fn rk4(kf: real, phi: real, stop: real, y: array<real, 12>, carry_in: array<real, 12>, r: Regime, u0: Controls, e1: Eval, flat: bool) -> Sub {
    let span_ = stop - phi;
    let h = span_ * H;
    let half = 0.5 * h;
    let sixth = (1.0 / 6.0) * h;
    let slipping = r.mode != 0.0;

    var u_half = u0;
    var u1 = u0;
    if !flat {
        u_half = controls_at(kf, fma(0.5, span_, phi));
        u1 = controls_at(kf, stop);
    }
    let e2 = rhs(u_half, axpy(y, e1.d, half), r);
    let e3 = rhs(u_half, axpy(y, e2.d, half), r);
    let e4 = rhs(u1, axpy(y, e3.d, h), r);
    // y ← y + h/6·(f1 + 2f2 + 2f3 + f4), summed with compensation. WGSL
    // cannot mark an operation precise, and Vulkan compilers may simplify
    // (y + inc) − y to inc (Mesa's does), which zeroes the carry;
    // fma(y, −one, y + inc), with `one` = 1 unknown to the compiler, blocks
    // that and changes no bit (y·one is exact, so it rounds once, as the
    // difference does).
    let one = real(bitcast<f32>(span.one));
    var out: Sub;
    //@unroll
    for (var i = 0u; i < N; i++) {
        let sum = fma(2.0, e2.d[i] + e3.d[i], e1.d[i]) + e4.d[i];
        if COMPENSATED {
            let inc = fma(sixth, sum, carry_in[i]);
            out.y[i] = y[i] + inc;
            out.carry[i] = inc - fma(y[i], -one, out.y[i]);
        } else {
            out.y[i] = fma(sixth, sum, y[i]);
            out.carry[i] = 0.0;
        }
    }
    out.u1 = u1;
    out.energy = sixth * (fma(2.0, slip(e2.sg, slipping) + slip(e3.sg, slipping), slip(e1.sg, slipping)) + slip(e4.sg, slipping));
    return out;
}

// The guards of the regimes r at state y where the capacity is N: positive
// inside, ≤ 0 (the stuck clutch's: < 0) where the regime ends (the CPU twin's
// GUARDS). 0: friction clutch, m·ω_R2 slipping, μ_s·N − |λ| stuck; 1: one-way
// clutch, its torque loaded, −δ separating, ω_R1 free; 2: minus its torque
// separating (reload), else none; 3, 4: engine 1's and 2's fuel command, free
// min(fuel_max − raw, raw), at the maximum raw − fuel_max, at 0 −raw, sliding
// at side s min(−s·D0, s·(D0 + k_i·e)).
fn fuel_guard(side: real, raw: real, drift: real, e: real) -> real {
    let clamped = select(-raw, raw - c.fuel_max, side > 0.0);
    let s = clamp(side, -1.0, 1.0);
    let slide = min(-(s * drift), s * fma(c.ki, e, drift));
    return select(select(clamped, slide, abs(side) > 1.5), min(c.fuel_max - raw, raw), side == 0.0);
}

fn guards(r: Regime, y: array<real, 12>, u: Controls) -> array<real, 5> {
    let pl = planetary(y, r.owc);
    let hold = fma(c.mu_s, normal_of(u.pressure), -abs(lambda_of(pl.q0)));
    let omega_e_rate = (y[TE1] + y[TE2] - pl.t_in) * c.inv_je;
    let gov = governor(u, y, y[OMEGA_E] * c.inv_speed_rated, omega_e_rate, r);
    let loaded = r.owc == OWC_LOADED;
    let separating = r.owc == OWC_SEPARATING;
    let owc = select(select(pl.omega_r1, -y[DELTA], separating), pl.owc_raw, loaded);
    return array<real, 5>(
        select(r.mode * pl.omega_r2, hold, r.mode == 0.0),
        owc,
        select(real(1.0), -pl.owc_raw, separating),
        fuel_guard(r.fuel1, gov.raw1, gov.drift1, gov.e),
        fuel_guard(r.fuel2, gov.raw2, gov.drift2, gov.e),
    );
}

fn ended(g: real, strict: bool) -> bool {
    return (strict && g < 0.0) || (!strict && g <= 0.0);
}

fn strict_of(r: Regime, i: u32) -> bool {
    return i == 0u && r.mode == 0.0;
}

// Which guards a pass crossed: those past their threshold at its end.
fn crossed(r: Regime, g1: array<real, 5>) -> array<bool, 5> {
    return array<bool, 5>(ended(g1[0], strict_of(r, 0u)), ended(g1[1], false), ended(g1[2], false), ended(g1[3], false), ended(g1[4], false));
}

fn any_of(m: array<bool, 5>) -> bool {
    return m[0] || m[1] || m[2] || m[3] || m[4];
}

// The slip energy of a (sub)step of step k.
fn add_energy(k: u32, energy: real) {
    //@unroll
    for (var w = 0u; w < 2u; w++) {
        let kw = window(w);
        if k >= kw.x && k < kw.y {
            s.clutch_energy[w] += energy;
        }
    }
}

fn check_finite(y: array<real, 12>) {
    var finite = true;
    //@unroll
    for (var i = 0u; i < N; i++) {
        finite = finite && is_finite(y[i]);
    }
    if !finite {
        states[run].non_finite = 1.0;
    }
}

// The cubic Hermite interpolant of a (sub)step of length h (the CPU twin's `dense`).
fn dense(y0: array<real, 12>, f0: array<real, 12>, y1: array<real, 12>, f1: array<real, 12>, h: real, theta: real) -> array<real, 12> {
    let tm1 = theta - 1.0;
    let bump = theta * tm1;
    let lin = fma(-2.0, theta, 1.0);
    var out: array<real, 12>;
    //@unroll
    for (var i = 0u; i < N; i++) {
        let diff = y1[i] - y0[i];
        let shape = fma(theta * h, f1[i], fma(tm1 * h, f0[i], lin * diff));
        out[i] = fma(bump, shape, fma(theta, diff, y0[i]));
    }
    return out;
}

// Guard i of a pass at θ on its dense output.
fn guard_at(i: u32, r: Regime, kf: real, phi: real, stop: real, y0: array<real, 12>, f0: array<real, 12>, sub: Sub, f1: array<real, 12>, theta: real) -> real {
    let h = (stop - phi) * H;
    let yt = dense(y0, f0, sub.y, f1, h, theta);
    let ut = controls_at(kf, fma(theta, stop - phi, phi));
    // By selects, not g[i]: no private array is indexed at run time.
    let g = guards(r, yt, ut);
    return select(select(select(select(g[4], g[3], i == 3u), g[2], i == 2u), g[1], i == 1u), g[0], i == 0u);
}

// The root θ ∈ [0, 1] of guard i over a pass by Illinois iterations and a
// last step past the root (the CPU twin's `illinois`): the earliest point
// known past the threshold.
fn illinois(i: u32, r: Regime, kf: real, phi: real, stop: real, y0: array<real, 12>, f0: array<real, 12>, sub: Sub, f1: array<real, 12>, g_start: real, g_end: real) -> real {
    let strict = strict_of(r, i);
    var a: real = 0.0;
    var b: real = 1.0;
    var ga = g_start;
    var gb = g_end;
    var side: real = 0.0;
    for (var it = 0u; it < LOCATE_ITERATIONS; it++) {
        let denom = ga - gb;
        let secant = a + ga * (b - a) / denom;
        let x = select(0.5 * (a + b), min(max(secant, a), b), denom > 0.0);
        let gx = guard_at(i, r, kf, phi, stop, y0, f0, sub, f1, x);
        let past = ended(gx, strict);
        ga = select(ga, 0.5 * ga, past && side < 0.0);
        gb = select(gb, 0.5 * gb, !past && side > 0.0);
        b = select(b, x, past);
        gb = select(gb, gx, past);
        a = select(x, a, past);
        ga = select(gx, ga, past);
        side = select(real(1.0), real(-1.0), past);
    }
    // One step from a by twice the secant's correction (see the twin).
    let denom = ga - gb;
    let step = select(0.0, 2.0 * ga * (b - a) / denom, denom > 0.0);
    let x = min(max(a + step, a), b);
    let gx = guard_at(i, r, kf, phi, stop, y0, f0, sub, f1, x);
    // A strict guard that evaluates to exactly 0 at a is at its root.
    return select(select(b, a, ga == 0.0), x, ended(gx, strict));
}

// Whether (k + φ)·dt, φ ∈ [0, 1], lies in the window of samples kw.x..=kw.y.
fn in_window(k: u32, kw: vec2<u32>, phi: real) -> bool {
    let after = k >= kw.x || (k + 1u == kw.x && phi >= 1.0);
    let before = k < kw.y || (k == kw.y && phi <= 0.0);
    return after && before;
}

// Event metrics: the first located time (k + φ)·dt in each window.
fn record(k: u32, happened: array<bool, 4>, at: real) {
    //@unroll
    for (var w = 0u; w < 2u; w++) {
        let kw = window(w);
        //@unroll
        for (var ev = 0u; ev < 4u; ev++) {
            if happened[ev] && in_window(k, kw, at) && states[run].events[w * 4u + ev] == UNSET {
                states[run].events[w * 4u + ev] = real(k);
                states[run].event_frac[w * 4u + ev] = at;
            }
        }
    }
}

// The end of a pass at fraction `at` of step k (the CPU twin's `switch`): §8
// in order (clamp δ, the switches that fired, the finiteness check), then the
// signals on both sides of a switch (§9) and the event metrics.
fn switch_at(k: u32, r: Regime, at: real, end: Sub, fired: array<bool, 5>) {
    let mode = r.mode;
    // The one-way clutch: separate, release (onto δ = 0), engage, reload.
    let separate = fired[1] && r.owc == OWC_LOADED;
    let release = fired[1] && r.owc == OWC_SEPARATING;
    let engage = fired[1] && r.owc == OWC_FREE;
    let reload = fired[2] && r.owc == OWC_SEPARATING && !release;
    var owc = select(r.owc, OWC_SEPARATING, separate);
    owc = select(owc, OWC_FREE, release);
    owc = select(owc, OWC_LOADED, engage || reload);

    var yn = end.y;
    var carry = end.carry;
    // Clamp δ ← min(δ, 0); a release lands on δ = 0.
    let to_zero = yn[DELTA] > 0.0 || release;
    yn[DELTA] = select(yn[DELTA], 0.0, to_zero);
    carry[DELTA] = select(carry[DELTA], 0.0, to_zero);

    let slipping = mode != 0.0;
    let reached = fired[0] && slipping;
    let unlock = fired[0] && !slipping;
    // The inelastic lock: ω ← ω − M⁻¹a2·(a2·ω)/(a2ᵀM⁻¹a2), tried where R2
    // reached zero; at an unlock it removes what rounding left of ω_R2.
    let project = reached || unlock;
    let omega_r2 = fma(c.a2[0], yn[OMEGA_S], c.a2[1] * yn[OMEGA_C]);
    let jump = omega_r2 * c.inv_a2_minv_a2;
    var ye = yn;
    ye[OMEGA_S] = select(yn[OMEGA_S], fma(-c.minv_a2[0], jump, yn[OMEGA_S]), project);
    ye[OMEGA_C] = select(yn[OMEGA_C], fma(-c.minv_a2[1], jump, yn[OMEGA_C]), project);
    let lambda = lambda_of(planetary(ye, owc).q0);
    let normal = normal_of(end.u1.pressure);
    let holds = abs(lambda) <= c.mu_s * normal;
    let lock = reached && normal > 0.0 && holds;
    let flip = reached && !lock;
    let sign_lambda = select(real(-1.0), real(1.0), lambda > 0.0);
    var new_mode = select(mode, 0.0, lock);
    new_mode = select(new_mode, -mode, flip);
    new_mode = select(new_mode, -sign_lambda, unlock);
    let keep = lock || unlock;
    yn[OMEGA_S] = select(yn[OMEGA_S], ye[OMEGA_S], keep);
    yn[OMEGA_C] = select(yn[OMEGA_C], ye[OMEGA_C], keep);
    carry[OMEGA_S] = select(carry[OMEGA_S], 0.0, keep);
    carry[OMEGA_C] = select(carry[OMEGA_C], 0.0, keep);

    // The fuel limits (§6a): `model::rhs::FuelLimit::next`, then `settle`.
    let ple = planetary(end.y, r.owc);
    let rate_e = (end.y[TE1] + end.y[TE2] - ple.t_in) * c.inv_je;
    let gov = governor(end.u1, end.y, end.y[OMEGA_E] * c.inv_speed_rated, rate_e, r);
    let next1 = next_fuel(r.fuel1, r.fuel2, gov.raw1, gov.drift1, gov.e, fired[3]);
    let next2 = next_fuel(r.fuel2, r.fuel1, gov.raw2, gov.drift2, gov.e, fired[4]);
    let fuel1 = settle(next1, next2);
    let fuel2 = settle(next2, next1);
    check_finite(yn);

    // The signals on both sides of the switch, for the extremes and rates of
    // §9: before it in the regimes r at the pass end, after it in the new
    // ones at the switched state (the same values at a fuel limit).
    if any_of(fired) {
        let before = rhs(end.u1, end.y, r).sg;
        let after = rhs(end.u1, yn, Regime(new_mode, owc, fuel1, fuel2)).sg;
        switch_windows(k, at, before, after);
    }

    record(k, array<bool, 4>(lock, unlock, engage, release), at);
    s.y = yn;
    s.carry = carry;
    s.mode = new_mode;
    s.owc = owc;
    s.fuel1 = fuel1;
    s.fuel2 = fuel2;
}

// Moves on to the run's next schedule kink (the list ends in a sentinel).
fn next_kinks() {
    let i = min(u32(s.kink) + 1u, KINKS - 1u);
    s.kink = real(i);
    next_kink = c.kink_step[i];
    next_kink_frac = c.kink_frac[i];
}

// The passes of a step in which this run switches or reaches a kink (the CPU
// twin's `passes`); `first` is the first pass, already taken. Returns the
// controls at t_(k+1).
fn passes(k: u32, u0: Controls, first: Sub) -> Controls {
    let kf = real(k);
    var phi: real = 0.0;
    var u = u0;
    for (var pass_ix = 0u; pass_ix < PASSES; pass_ix++) {
        if phi >= 1.0 {
            break;
        }
        let last = pass_ix == PASSES - 1u;
        let r = Regime(s.mode, s.owc, s.fuel1, s.fuel2);
        let y = s.y;
        let kink_here = next_kink == kf && !last;
        let stop = select(real(1.0), next_kink_frac, kink_here);
        var sub: Sub;
        if pass_ix == 0u {
            sub = first;
        } else {
            sub = rk4(kf, phi, stop, y, s.carry, r, u, rhs(u, y, r), false);
        }
        let g0 = guards(r, y, u);
        let g1 = guards(r, sub.y, sub.u1);
        var cr = crossed(r, g1);
        // A slip that starts inside ω_R2's rounding band is a reversal only
        // once it leaves it (the CPU twin's `noise`).
        let noise = (4.0 * EPSILON) * (abs(c.a2[0] * y[OMEGA_S]) + abs(c.a2[1] * y[OMEGA_C]));
        cr[0] = cr[0] && (strict_of(r, 0u) || g0[0] > 0.0 || g1[0] < -noise);

        // The pass ends at the earliest located crossing, on its dense
        // output; on the last pass, at its end with every crossing applied.
        var end = sub;
        var at = stop;
        var fired = array<bool, 5>(false, false, false, false, false);
        if last {
            fired = cr;
        } else if any_of(cr) {
            // The slopes at both ends; the start's again, as the pass's first
            // stage had it, not carried through the fast path (the twin's).
            let f0 = rhs(u, y, r).d;
            let f1 = rhs(sub.u1, sub.y, r).d;
            var theta = array<real, 5>(2.0, 2.0, 2.0, 2.0, 2.0);
            //@unroll
            for (var i = 0u; i < GUARDS; i++) {
                if cr[i] {
                    // A guard that did not start inside switches at the pass start.
                    if ended(g0[i], strict_of(r, i)) {
                        theta[i] = 0.0;
                    } else {
                        theta[i] = illinois(i, r, kf, phi, stop, y, f0, sub, f1, g0[i], g1[i]);
                    }
                }
            }
            let earliest = min(min(min(min(theta[0], theta[1]), theta[2]), theta[3]), theta[4]);
            //@unroll
            for (var i = 0u; i < GUARDS; i++) {
                fired[i] = theta[i] == earliest;
            }
            let at_event = fma(earliest, stop - phi, phi);
            end = rk4(kf, phi, at_event, y, s.carry, r, u, rhs(u, y, r), false);
            at = at_event;
        }
        add_energy(k, end.energy);
        switch_at(k, r, at, end, fired);
        if kink_here && at >= stop {
            next_kinks();
        }
        u = end.u1;
        phi = at;
    }
    // Kinks of this step left over when the passes ran out.
    while next_kink <= kf {
        next_kinks();
    }
    return u;
}

// Whether step k lies outside both shifts' busy spans (the CPU twin's
// `flat`): its controls are those at its start, bit for bit.
fn flat(kf: real) -> bool {
    let next = kf + 1.0;
    return (next < c.busy[0] || kf > c.busy[1]) && (next < c.busy[2] || kf > c.busy[3]);
}

// One RK4 step k → k+1 with the switches of §8 located inside it (the CPU
// twin's `step`). `u0` holds the controls at t_k; returns those at t_(k+1).
fn step(k: u32, u0: Controls) -> Controls {
    let kf = real(k);
    let r = Regime(s.mode, s.owc, s.fuel1, s.fuel2);
    let y = s.y;

    // The first pass, to the run's kink in this step or the step end.
    let kink_here = next_kink == kf;
    let stop = select(real(1.0), next_kink_frac, kink_here);
    let e1 = rhs(u0, y, r);
    sample(k, e1.sg);
    let sub = rk4(kf, 0.0, stop, y, s.carry, r, u0, e1, flat(kf));
    let g1 = guards(r, sub.y, sub.u1);
    let cr = crossed(r, g1);
    if !(kink_here || any_of(cr)) {
        // No switch and no kink: the step as it stands.
        add_energy(k, sub.energy);
        check_finite(sub.y);
        s.y = sub.y;
        s.carry = sub.carry;
        return sub.u1;
    }
    return passes(k, u0, sub);
}

@compute @workgroup_size(64)
fn advance(@builtin(global_invocation_id) gid: vec3<u32>) {
    let r = gid.x;
    if r >= span.runs {
        return;
    }
    run = r;
    load_hot();
    next_kink = c.kink_step[u32(s.kink)];
    next_kink_frac = c.kink_frac[u32(s.kink)];
    var u = controls(span.k0);
    for (var k = span.k0; k < span.k1; k++) {
        u = step(k, u);
    }
    if span.k1 == STEPS {
        // The sample at t_end, which no step takes.
        let e = rhs(controls(STEPS), s.y, Regime(s.mode, s.owc, s.fuel1, s.fuel2));
        sample(STEPS, e.sg);
    }
    store_hot();
}
