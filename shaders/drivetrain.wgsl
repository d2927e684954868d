// The lockstep kernel: classical RK4 at fixed dt, one invocation per run, with
// the clutch mode logic at step ends (MODEL.md §7–§8) and the accumulators of
// §9–§10 updated as it goes, so that only the accumulators ever leave the
// device. One dispatch advances every run over the steps span.k0..span.k1; the
// host chunks the time span over dispatches.
//
// This is the GPU twin of `src/integrate/lockstep.rs`, statement by statement:
// the same constants (`Consts` is `RunConsts` there), the same operation order,
// the same exp. Written in `real`, defined by the precision prelude
// (real_f32.wgsl or real_f64.wgsl) the host puts in front.

// The grid every run of a batch shares (pipeline-overridable constants).
override STEPS: u32;
override UP_K0: u32;
override UP_K1: u32;
override DOWN_K0: u32;
override DOWN_K1: u32;
// dt, dt/2, dt/6 and 1/dt, each rounded once from f64.
override H: real;
override HALF_H: real;
override SIXTH_H: real;
override INV_DT: real;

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
const N: u32 = 11u;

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
}

// One run's state and accumulators: `RunState` of src/gpu/layout.rs. Window w's
// entry for signal i is at w·11 + i; events at w·4 + (lock, unlock, engage,
// release). Unset events are −1, unset end values NOT_SAMPLED (no NaN: the
// kernel never relies on NaN semantics, which Vulkan leaves loose).
struct RunState {
    y: array<real, 11>,
    carry: array<real, 11>,
    mode: real,
    first: array<real, 22>,
    last: array<real, 22>,
    max: array<real, 22>,
    min: array<real, 22>,
    rate: array<real, 22>,
    prev: array<real, 11>,
    events: array<real, 8>,
    clutch_energy: array<real, 2>,
    mode_at_up_end: real,
    delta_at_down_end: real,
    non_finite: real,
    overspeed: real,
}

const NOT_SAMPLED: real = 2.0;
const UNSET: real = -1.0;

// The steps of this dispatch, and `one`: the bits of 1.0f, read at run time so
// that no compiler can prove it is 1 (see the compensated sum in `step`).
struct Span {
    k0: u32,
    k1: u32,
    runs: u32,
    one: u32,
}

@group(0) @binding(0) var<storage, read> consts: array<Consts>;
@group(0) @binding(1) var<storage, read_write> states: array<RunState>;
@group(0) @binding(2) var<uniform> span: Span;

var<private> c: Consts;
var<private> s: RunState;

struct Controls {
    fuel1: real,
    fuel2: real,
    pressure: real,
    normal: real,
    theta1: real,
    theta2: real,
}

// e^x for x ≤ 0, as the CPU twin: x = n ln2 + r, e^x = 2^n·p(r).
fn exp_neg(x0: real) -> real {
    let x = min(max(x0, EXP_LO), 0.0);
    let n = floor(x * LOG2_E + 0.5);
    let r = (x - n * LN2_HI) - n * LN2_LO;
    return ldexp(exp_poly(r), i32(n));
}

// ramp(t; t0, d) = clamp((t − t0)/d, 0, 1) for ramp i at t = kf·dt.
fn ramp(kf: real, i: u32, inv_d: real) -> real {
    let since = (kf - c.start_step[i]) * c.dt - c.start_frac[i];
    return min(max(since * inv_d, 0.0), 1.0);
}

// low + step·[ramp(t; up) − ramp(t; down)]: the fuel and pitch schedules of §6.
fn blend(kf: real, low: real, step: real, up_duration: u32, up: u32, down: u32) -> real {
    return low + step * (ramp(kf, up, c.inv_dur[up_duration]) - ramp(kf, down, c.inv_dur[3]));
}

// MODEL.md §6 at t = kf·dt, kf a whole or half step index.
fn controls_at(kf: real) -> Controls {
    // exp_ramp(t; t0, d, κ) = (1 − e^(−κ s))/(1 − e^(−κ)), s = ramp; linear where κ = 0.
    let sr = ramp(kf, 2u, c.inv_dur[1]);
    let curved = (1.0 - exp_neg(-c.kappa * sr)) * c.inv_exp_den;
    let rise = select(sr, curved, c.kappa > 0.0);
    let pressure = c.pressure_max * max(rise - ramp(kf, 7u, c.inv_dur[3]), 0.0);
    // N = max(0, A_p·p − F_ret)·r_e·n.
    let normal = max(c.piston_area * pressure - c.return_force, 0.0) * c.radius_faces;
    return Controls(
        blend(kf, c.fuel_low, c.fuel_step, 0u, 0u, 5u),
        blend(kf, c.fuel_low, c.fuel_step, 0u, 1u, 6u),
        pressure,
        normal,
        blend(kf, c.theta_low, c.theta_step, 2u, 3u, 8u),
        blend(kf, c.theta_low, c.theta_step, 2u, 4u, 9u),
    );
}

fn controls(k: u32) -> Controls {
    return controls_at(real(k));
}

// The torques on the planetary apart from the clutch.
struct Planetary {
    t_in: real,
    t_m1: real,
    t_m2: real,
    t_out: real,
    mast_in: real,
    omega_r2: real,
    delta_rate: real,
    tau_o: real,
    q0: array<real, 2>,
}

fn planetary(y: array<real, 11>) -> Planetary {
    let t_in = c.k_in * y[PHI_IN] + c.c_in * (y[OMEGA_E] - y[OMEGA_S]);
    let mast_in = y[OMEGA_C] * c.inv_ip;
    let t_m1 = c.k_m * y[PHI1] + c.c_m * (mast_in - y[OMEGA_M1]);
    let t_m2 = c.k_m * y[PHI2] + c.c_m * (mast_in - y[OMEGA_M2]);
    let t_out = (t_m1 + t_m2) * c.inv_ip;
    let omega_r1 = c.a1[0] * y[OMEGA_S] + c.a1[1] * y[OMEGA_C];
    let omega_r2 = c.a2[0] * y[OMEGA_S] + c.a2[1] * y[OMEGA_C];
    let delta = y[DELTA];
    let engaged = delta < 0.0;
    // δ' = ω_R1 if δ < 0 or ω_R1 < 0, else 0.
    let delta_rate = select(0.0, omega_r1, engaged || omega_r1 < 0.0);
    // τ_o = max(0, −(k_o δ + k_o3 δ³) − c_o ω_R1) if δ < 0, else 0.
    let spring = c.k_o * delta + c.k_o3 * delta * delta * delta;
    let tau_o = select(0.0, max(-spring - c.c_o * omega_r1, 0.0), engaged);
    return Planetary(
        t_in,
        t_m1,
        t_m2,
        t_out,
        mast_in,
        omega_r2,
        delta_rate,
        tau_o,
        array<real, 2>(t_in + c.a1[0] * tau_o, -t_out + c.a1[1] * tau_o),
    );
}

// λ = −(a2ᵀM⁻¹Q0)/(a2ᵀM⁻¹a2): the friction torque holding ring R2 at rest.
fn lambda_of(q0: array<real, 2>) -> real {
    return -(c.minv_a2[0] * q0[0] + c.minv_a2[1] * q0[1]) * c.inv_a2_minv_a2;
}

// §3: thrust and torque of one rotor at pitch θ and speed ω. u solves
// a·u² + b·u + c = 0 (a = 2ρA, b = KωR²/2 − a·v_c, c = −Kθω²R³/3);
// T = K(θω²R³/3 − uωR²/2); Q = K(θuωR³/3 − u²R²/2) + K_d·ω²R⁴/4.
fn rotor(theta: real, om: real) -> vec2<real> {
    let b = c.k_r2_half * om - c.aero_a_vc;
    let minus_c = c.k_r3_third * theta * om * om;
    let disc = max(b * b + c.aero_4a * minus_c, 0.0);
    let inflow = (-b + sqrt(disc)) * c.aero_inv_2a;
    let thrust = minus_c - c.k_r2_half * inflow * om;
    let torque = c.k_r3_third * theta * inflow * om - c.k_r2_half * inflow * inflow
        + c.kd_r4_quarter * om * om;
    return vec2<real>(thrust, torque);
}

struct Eval {
    d: array<real, 11>,
    sg: array<real, 11>,
}

// MODEL.md §7: the derivatives at (t, y) in mode m, and the signals of §9.
fn rhs(u: Controls, y: array<real, 11>, mode: real) -> Eval {
    // Engines: T_cmd,k = Fue_k·(P_max/Ω_e0)·max(0, p1 + p2 w − p3 w²) for w > 0.
    let w = y[OMEGA_E] * c.inv_speed_rated;
    let shape = max(c.p1 + c.p2 * w - c.p3 * w * w, 0.0);
    let full = select(0.0, c.torque_rated * shape, w > 0.0);
    let pl = planetary(y);
    let engine_torque = y[TE1] + y[TE2];

    let r1 = rotor(u.theta1, y[OMEGA_M1]);
    let r2 = rotor(u.theta2, y[OMEGA_M2]);

    // Friction: slip τ_f = −μ_d·N·m; stuck τ_f = λ.
    let lambda = lambda_of(pl.q0);
    let tau_f = select(-c.mu_d * u.normal * mode, lambda, mode == 0.0);
    // (ω_S', ω_C') = M⁻¹(Q0 + a2·τ_f).
    let g0 = pl.q0[0] + c.a2[0] * tau_f;
    let g1 = pl.q0[1] + c.a2[1] * tau_f;

    var e: Eval;
    e.d[TE1] = (u.fuel1 * full - y[TE1]) * c.inv_lag;
    e.d[TE2] = (u.fuel2 * full - y[TE2]) * c.inv_lag;
    e.d[OMEGA_E] = (engine_torque - pl.t_in) * c.inv_je;
    e.d[PHI_IN] = y[OMEGA_E] - y[OMEGA_S];
    e.d[OMEGA_S] = c.minv[0] * g0 + c.minv[1] * g1;
    e.d[OMEGA_C] = c.minv[1] * g0 + c.minv[2] * g1;
    e.d[DELTA] = pl.delta_rate;
    e.d[PHI1] = pl.mast_in - y[OMEGA_M1];
    e.d[PHI2] = pl.mast_in - y[OMEGA_M2];
    e.d[OMEGA_M1] = (pl.t_m1 - r1.y) * c.inv_ir;
    e.d[OMEGA_M2] = (pl.t_m2 - r2.y) * c.inv_ir;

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

// Takes sample k of every signal into the window accumulators, and the status
// checks that look at samples.
fn sample(k: u32, sg: array<real, 11>) {
    let omega_e = sg[SIG_ENGINE_SPEED];
    if omega_e > c.overspeed || omega_e < 0.0 {
        s.overspeed = 1.0;
    }
    for (var w = 0u; w < 2u; w++) {
        let kw = window(w);
        if k < kw.x || k > kw.y {
            continue;
        }
        let o = w * N;
        if k == kw.x {
            for (var i = 0u; i < N; i++) {
                s.first[o + i] = sg[i];
                s.max[o + i] = sg[i];
                s.min[o + i] = sg[i];
            }
        } else {
            for (var i = 0u; i < N; i++) {
                s.max[o + i] = max(s.max[o + i], sg[i]);
                s.min[o + i] = min(s.min[o + i], sg[i]);
                s.rate[o + i] = max(s.rate[o + i], abs(sg[i] - s.prev[i]) * INV_DT);
            }
        }
        for (var i = 0u; i < N; i++) {
            s.last[o + i] = sg[i];
        }
    }
    if k == UP_K1 {
        s.mode_at_up_end = s.mode;
    }
    if k == DOWN_K1 {
        s.delta_at_down_end = s.y[DELTA];
    }
    s.prev = sg;
}

fn axpy(y: array<real, 11>, f: array<real, 11>, h: real) -> array<real, 11> {
    var out: array<real, 11>;
    for (var i = 0u; i < N; i++) {
        out[i] = y[i] + h * f[i];
    }
    return out;
}

// One RK4 step k → k+1, then the step-end logic of §8. `u0` holds the controls
// at t_k; returns those at t_(k+1).
fn step(k: u32, u0: Controls) -> Controls {
    let mode = s.mode;
    let y = s.y;

    let e1 = rhs(u0, y, mode);
    sample(k, e1.sg);
    let f1 = e1.d;

    let u_half = controls_at(real(k) + 0.5);
    let u1 = controls(k + 1u);
    let f2 = rhs(u_half, axpy(y, f1, HALF_H), mode).d;
    let f3 = rhs(u_half, axpy(y, f2, HALF_H), mode).d;
    let f4 = rhs(u1, axpy(y, f3, H), mode).d;
    // y ← y + dt/6·(f1 + 2f2 + 2f3 + f4), summed with compensation. WGSL
    // cannot mark an operation precise, and Vulkan compilers may simplify
    // (y + inc) − y to inc (Mesa's does), which zeroes the carry; y·one, with
    // `one` = 1 unknown to the compiler, blocks that and changes no bit.
    let one = real(bitcast<f32>(span.one));
    var yn = y;
    var carry = s.carry;
    for (var i = 0u; i < N; i++) {
        let inc = SIXTH_H * (f1[i] + 2.0 * (f2[i] + f3[i]) + f4[i]) + carry[i];
        yn[i] = y[i] + inc;
        carry[i] = inc - (yn[i] - y[i] * one);
    }

    // clutch_energy: μ_d·N(t_k)·|ω_R2(t_k)|·dt over steps in the window with m ≠ 0.
    let slip_power = select(0.0, c.mu_d * u0.normal * abs(e1.sg[SIG_RING2_SPEED]) * H, mode != 0.0);
    for (var w = 0u; w < 2u; w++) {
        let kw = window(w);
        if k >= kw.x && k < kw.y {
            s.clutch_energy[w] += slip_power;
        }
    }

    // §8, in order: clamp δ, the clutch rules, the finiteness check.
    let delta_old = y[DELTA];
    let clamped = yn[DELTA] > 0.0;
    yn[DELTA] = min(yn[DELTA], 0.0);
    carry[DELTA] = select(carry[DELTA], 0.0, clamped);
    let omega_r2 = c.a2[0] * yn[OMEGA_S] + c.a2[1] * yn[OMEGA_C];
    let slipping = mode != 0.0;
    let reached = slipping && mode * omega_r2 <= 0.0;
    // The inelastic lock: ω ← ω − M⁻¹a2·(a2·ω)/(a2ᵀM⁻¹a2), tried where R2 reached zero.
    let jump = omega_r2 * c.inv_a2_minv_a2;
    var ye = yn;
    ye[OMEGA_S] = select(yn[OMEGA_S], yn[OMEGA_S] - c.minv_a2[0] * jump, reached);
    ye[OMEGA_C] = select(yn[OMEGA_C], yn[OMEGA_C] - c.minv_a2[1] * jump, reached);
    let lambda = lambda_of(planetary(ye).q0);
    let capacity = c.mu_s * u1.normal;
    let holds = abs(lambda) <= capacity;
    let lock = reached && u1.normal > 0.0 && holds;
    let flip = reached && !lock;
    let unlock = !slipping && !holds;
    let sign_lambda = select(real(-1.0), real(1.0), lambda > 0.0);
    var new_mode = select(mode, 0.0, lock);
    new_mode = select(new_mode, -mode, flip);
    new_mode = select(new_mode, -sign_lambda, unlock);
    yn[OMEGA_S] = select(yn[OMEGA_S], ye[OMEGA_S], lock);
    yn[OMEGA_C] = select(yn[OMEGA_C], ye[OMEGA_C], lock);
    carry[OMEGA_S] = select(carry[OMEGA_S], 0.0, lock);
    carry[OMEGA_C] = select(carry[OMEGA_C], 0.0, lock);

    var finite = true;
    for (var i = 0u; i < N; i++) {
        finite = finite && is_finite(yn[i]);
    }
    if !finite {
        s.non_finite = 1.0;
    }

    // Event metrics: the first step-end index k+1 in each window.
    let engage = delta_old == 0.0 && yn[DELTA] < 0.0;
    let release = delta_old < 0.0 && yn[DELTA] == 0.0;
    let happened = array<bool, 4>(lock, unlock, engage, release);
    for (var w = 0u; w < 2u; w++) {
        let kw = window(w);
        if k + 1u < kw.x || k + 1u > kw.y {
            continue;
        }
        for (var ev = 0u; ev < 4u; ev++) {
            let cur = s.events[w * 4u + ev];
            s.events[w * 4u + ev] = select(cur, real(k + 1u), happened[ev] && cur == UNSET);
        }
    }

    s.y = yn;
    s.carry = carry;
    s.mode = new_mode;
    return u1;
}

@compute @workgroup_size(64)
fn advance(@builtin(global_invocation_id) gid: vec3<u32>) {
    let r = gid.x;
    if r >= span.runs {
        return;
    }
    c = consts[r];
    s = states[r];
    var u = controls(span.k0);
    for (var k = span.k0; k < span.k1; k++) {
        u = step(k, u);
    }
    if span.k1 == STEPS {
        // The sample at t_end, which no step takes.
        let e = rhs(controls(STEPS), s.y, s.mode);
        sample(STEPS, e.sg);
    }
    states[r] = s;
}
