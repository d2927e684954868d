//! The f64 reference integrator: adaptive Dormand–Prince 5(4) with error
//! control, the 4th-order dense output of Hairer, Nørsett & Wanner (II.6), and
//! event location of the mode switches (MODEL.md §8), stepping exactly onto
//! every lock, unlock, one-way-clutch regime change and schedule kink.
//! Signals are sampled from the dense output on the same grid t_k = k·dt as the
//! lockstep integrator, and on both sides of every switch it steps onto
//! (MODEL.md §9); the clutch energy and the energy ledger are integrated as
//! quadratures.

// Index loops over windows and state components follow MODEL.md.
#![allow(clippy::needless_range_loop)]

use super::dp5;
use crate::metrics::{Accumulator, Outcome, StatusFlags, grid_time};
use crate::model::rhs::{ClutchMode, Eval, OwcRegime, sig};
use crate::model::{Model, ix, schedule};

/// The state with its quadratures: engine work, aerodynamic work, dissipation,
/// clutch slip energy.
const NQ: usize = ix::N + 4;
const Q_ENGINE: usize = ix::N;
const Q_AERO: usize = ix::N + 1;
const Q_DISSIPATION: usize = ix::N + 2;
const Q_SLIP: usize = ix::N + 3;

type Y = [f64; NQ];

/// Error-control settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// Relative tolerance; the absolute tolerance of each state is this times its scale.
    pub rtol: f64,
    /// Largest step, s.
    pub h_max: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance {
            rtol: 1e-10,
            h_max: 0.05,
        }
    }
}

/// An event located during a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EventKind {
    Lock,
    Unlock,
    /// Ring R2 reached zero speed but the clutch could not hold it: m = −m.
    SlipReversal,
    Engage,
    Release,
    /// The one-way clutch's torque reached zero (loaded → separating) or back.
    Separate,
    Reload,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    pub t: f64,
    pub kind: EventKind,
}

/// The energy ledger of §11 at one sample, J.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ledger {
    pub t: f64,
    /// Kinetic + potential energy.
    pub stored: f64,
    pub engine_work: f64,
    pub aero_work: f64,
    /// Dampers, clutch slip and one-way clutch.
    pub dissipated: f64,
    /// Kinetic energy removed by lock projections so far.
    pub projection_loss: f64,
}

impl Ledger {
    /// stored + dissipated + projection loss − engine work + aero work: constant.
    pub fn total(&self) -> f64 {
        self.stored + self.dissipated + self.projection_loss - self.engine_work + self.aero_work
    }
}

/// Everything a reference run yields.
#[derive(Clone, Debug)]
pub struct Run {
    pub outcome: Outcome,
    pub events: Vec<Event>,
    pub steps_accepted: usize,
    pub steps_rejected: usize,
}

/// What the sampler sees at each grid time.
pub struct Sample<'a> {
    pub k: usize,
    pub t: f64,
    pub signals: &'a [f64; sig::N],
    /// The continuous state at t (MODEL.md §5).
    pub state: [f64; ix::N],
    pub mode: ClutchMode,
    pub owc: OwcRegime,
    pub ledger: Ledger,
}

/// One Dormand–Prince step of the augmented state.
type Step = dp5::Step<NQ>;

/// The discrete part of the state: clutch mode and one-way clutch regime.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Regime {
    mode: ClutchMode,
    owc: OwcRegime,
}

struct Integrator<'m> {
    model: &'m Model,
    tol: Tolerance,
    scale: [f64; NQ],
}

fn state(y: &Y) -> [f64; ix::N] {
    std::array::from_fn(|i| y[i])
}

impl Integrator<'_> {
    fn eval(&self, t: f64, y: &Y, r: Regime) -> Eval {
        self.model.evaluate(t, &state(y), r.mode, r.owc)
    }

    /// The derivative of the augmented state.
    fn f(&self, t: f64, y: &Y, r: Regime) -> Y {
        let e = self.eval(t, y, r);
        let mut out = [0.0; NQ];
        out[..ix::N].copy_from_slice(&e.deriv);
        out[Q_ENGINE] = e.powers.engine;
        out[Q_AERO] = e.powers.aero;
        out[Q_DISSIPATION] = e.powers.dissipation;
        out[Q_SLIP] = e.powers.slip;
        out
    }

    fn step(&self, t: f64, y0: &Y, k0: &Y, h: f64, r: Regime) -> Step {
        dp5::step(
            &|t, y| self.f(t, y, r),
            t,
            y0,
            k0,
            h,
            self.tol.rtol,
            &self.scale,
        )
    }

    /// Event functions of the current regime: positive inside it; the regime
    /// ends where one reaches ≤ 0. Unused slots are +∞.
    fn guards(&self, t: f64, y: &Y, r: Regime) -> [(f64, Switch); 3] {
        let e = self.eval(t, y, r);
        let p = &self.model.params;
        let clutch = match r.mode {
            // Slipping: m·ω_R2 > 0 until ring R2 reaches zero speed.
            ClutchMode::SlipBackward | ClutchMode::SlipForward => {
                (r.mode.m() * e.omega_r2, Switch::RingStop)
            }
            // Stuck: |λ| ≤ μ_s N until the holding torque exceeds the capacity.
            ClutchMode::Stuck => (
                p.mu_static * e.controls.normal - e.lambda.abs(),
                Switch::Breakaway,
            ),
        };
        let none = (f64::INFINITY, Switch::Release);
        match r.owc {
            OwcRegime::Loaded => [clutch, (e.owc_raw, Switch::Separate), none],
            // Either δ reaches 0 (release) or the torque turns positive again.
            OwcRegime::Separating => [
                clutch,
                (-y[ix::DELTA], Switch::Release),
                (-e.owc_raw, Switch::Reload),
            ],
            OwcRegime::Free => [clutch, (e.omega_r1, Switch::Engage), none],
        }
    }
}

/// What ends a regime.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Switch {
    RingStop,
    Breakaway,
    Separate,
    Reload,
    Release,
    Engage,
}

/// Runs the reference integrator, feeding every grid sample to `sampler`.
pub fn run_sampled(model: &Model, tol: Tolerance, sampler: &mut dyn FnMut(Sample)) -> Run {
    let p = &model.params;
    let d = &model.derived;
    let y0 = d.initial_state(p);
    let mut scale = [0.0; NQ];
    for i in 0..ix::N {
        scale[i] = y0[i].abs();
    }
    // Scales for states that start at or near zero: their natural sizes.
    scale[ix::DELTA] = d.owc_preload;
    scale[ix::PHI_IN] = d.high.input_torque / p.shaft_stiffness;
    let work = p.power_max * 2.0 * p.t_end;
    scale[Q_ENGINE] = work;
    scale[Q_AERO] = work;
    scale[Q_DISSIPATION] = work;
    scale[Q_SLIP] = work;
    let int = Integrator { model, tol, scale };

    let mut acc = Accumulator::new(p);
    let mut flags = StatusFlags::default();
    let mut events: Vec<Event> = Vec::new();
    let mut first_event: [[Option<f64>; 4]; 2] = [[None; 4]; 2];
    let mut slip_at: [[f64; 2]; 2] = [[0.0; 2]; 2];
    let mut projection_loss = 0.0;

    let dt = p.dt;
    let steps = p.steps();
    let t_end = p.t_end;
    let mut stops = schedule::breakpoints(p, d);
    stops.extend([
        p.window_up[0],
        p.window_up[1],
        p.window_down[0],
        p.window_down[1],
        t_end,
    ]);
    stops.retain(|&t| t > 0.0 && t <= t_end);
    stops.sort_by(f64::total_cmp);
    stops.dedup();

    let mut y: Y = [0.0; NQ];
    y[..ix::N].copy_from_slice(&y0);
    let mut r = Regime {
        mode: ClutchMode::SlipBackward,
        owc: OwcRegime::Loaded,
    };
    let mut t = 0.0;
    let mut next_k = 0usize;
    let mut h: f64 = 1e-4;
    let mut fy = int.f(t, &y, r);
    let (mut accepted, mut rejected) = (0usize, 0usize);
    let mut stop_ix = 0;

    // Emits the grid samples in (t_a, t_b] (and t = 0) from a step's dense output.
    let mut emit = |acc: &mut Accumulator,
                    step: &Step,
                    upto: f64,
                    r: Regime,
                    projection_loss: f64,
                    flags: &mut StatusFlags,
                    next_k: &mut usize| {
        while *next_k <= steps {
            let tk = grid_time(*next_k, dt);
            if tk > upto + 1e-12 * t_end {
                break;
            }
            let theta = if step.h > 0.0 {
                ((tk - step.t) / step.h).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let yk = if theta >= 1.0 {
                step.y1
            } else {
                step.dense(theta)
            };
            let e = int.eval(tk, &yk, r);
            let k = *next_k;
            acc.sample(k, &e.signals);
            let om = e.signals[sig::ENGINE_SPEED];
            flags.overspeed |= om > 2.0 * p.speed_rated || om < 0.0;
            for w in 0..2 {
                let (k0, k1) = acc.range(w);
                if k == k0 {
                    slip_at[w][0] = yk[Q_SLIP];
                }
                if k == k1 {
                    slip_at[w][1] = yk[Q_SLIP];
                }
            }
            if k == acc.range(0).1 {
                flags.locked_at_up_end = Some(r.mode == ClutchMode::Stuck);
            }
            if k == acc.range(1).1 {
                flags.engaged_at_down_end = Some(r.owc != OwcRegime::Free);
            }
            let ledger = Ledger {
                t: tk,
                stored: model.stored_energy(&state(&yk)),
                engine_work: yk[Q_ENGINE],
                aero_work: yk[Q_AERO],
                dissipated: yk[Q_DISSIPATION],
                projection_loss,
            };
            sampler(Sample {
                k,
                t: tk,
                signals: &e.signals,
                state: state(&yk),
                mode: r.mode,
                owc: r.owc,
                ledger,
            });
            *next_k += 1;
        }
    };
    let start = Step {
        t: 0.0,
        h: 0.0,
        y0: y,
        y1: y,
        k: [fy; 7],
        err: 0.0,
    };
    emit(&mut acc, &start, 0.0, r, 0.0, &mut flags, &mut next_k);

    while t < t_end {
        while stop_ix < stops.len() && stops[stop_ix] <= t {
            stop_ix += 1;
        }
        let t_stop = stops.get(stop_ix).copied().unwrap_or(t_end);
        let h_try = h.min(tol.h_max).min(t_stop - t);
        let landing = h_try >= t_stop - t;
        let mut st = int.step(t, &y, &fy, if landing { t_stop - t } else { h_try }, r);
        if !st.err.is_finite() || st.y1.iter().any(|v| !v.is_finite()) {
            h = h_try * 0.1;
            rejected += 1;
            if h < 1e-14 * t_end.max(1.0) {
                flags.non_finite = true;
                break;
            }
            continue;
        }
        // PI-free classic controller: h ← h·min(5, max(0.2, 0.9·err^(−1/5))).
        let factor = (0.9 * st.err.powf(-0.2)).clamp(0.2, 5.0);
        if st.err > 1.0 {
            h = st.h * factor;
            rejected += 1;
            if h < 1e-14 * t_end.max(1.0) {
                flags.non_finite = true;
                break;
            }
            continue;
        }
        accepted += 1;
        let h_next = st.h * factor;
        let t_new = if landing { t_stop } else { t + st.h };

        // Event location: the earliest guard to reach ≤ 0 in (t, t_new].
        let g_end = int.guards(t_new, &st.y1, r);
        let mut hit: Option<(f64, Switch)> = None;
        for (gi, &(g1, kind)) in g_end.iter().enumerate() {
            if g1 > 0.0 {
                continue;
            }
            let b = dp5::locate(
                &st,
                &|t, y| int.guards(t, y, r)[gi].0,
                1e-13 * t_end.max(1.0),
            );
            let te = t + b * st.h;
            if hit.is_none_or(|(th, _)| te < th) {
                hit = Some((te, kind));
            }
        }
        let t_done = if let Some((te, _)) = hit {
            // Retake the step exactly onto the event.
            if te > t {
                st = int.step(t, &y, &fy, te - t, r);
            }
            te
        } else {
            t_new
        };
        emit(
            &mut acc,
            &st,
            t_done,
            r,
            projection_loss,
            &mut flags,
            &mut next_k,
        );
        t = t_done;
        y = st.y1;

        if let Some((te, kind)) = hit {
            let e = int.eval(te, &y, r);
            let p = &model.params;
            let n = e.controls.normal;
            let (kind, new_r) = match kind {
                Switch::RingStop => {
                    let projected = model.lock_projection(&state(&y));
                    let mut yp = y;
                    yp[..ix::N].copy_from_slice(&projected);
                    let locked_r = Regime {
                        mode: ClutchMode::Stuck,
                        ..r
                    };
                    let lam = int.eval(te, &yp, locked_r).lambda;
                    if n > 0.0 && lam.abs() <= p.mu_static * n {
                        projection_loss +=
                            model.stored_energy(&state(&y)) - model.stored_energy(&projected);
                        y = yp;
                        (EventKind::Lock, locked_r)
                    } else {
                        (
                            EventKind::SlipReversal,
                            Regime {
                                mode: ClutchMode::slip(-r.mode.m()),
                                ..r
                            },
                        )
                    }
                }
                Switch::Breakaway => (
                    EventKind::Unlock,
                    Regime {
                        mode: ClutchMode::slip(-e.lambda.signum()),
                        ..r
                    },
                ),
                Switch::Separate => (
                    EventKind::Separate,
                    Regime {
                        owc: OwcRegime::Separating,
                        ..r
                    },
                ),
                Switch::Reload => (
                    EventKind::Reload,
                    Regime {
                        owc: OwcRegime::Loaded,
                        ..r
                    },
                ),
                Switch::Release => {
                    y[ix::DELTA] = 0.0;
                    (
                        EventKind::Release,
                        Regime {
                            owc: OwcRegime::Free,
                            ..r
                        },
                    )
                }
                Switch::Engage => (
                    EventKind::Engage,
                    Regime {
                        owc: OwcRegime::Loaded,
                        ..r
                    },
                ),
            };
            r = new_r;
            // The signals' one-sided values at the switch (MODEL.md §9).
            acc.switch(te, &e.signals, &int.eval(te, &y, r).signals);
            events.push(Event { t: te, kind });
            let slot = match kind {
                EventKind::Lock => Some(0),
                EventKind::Unlock => Some(1),
                EventKind::Engage => Some(2),
                EventKind::Release => Some(3),
                _ => None,
            };
            if let Some(e) = slot {
                for (w, win) in [p.window_up, p.window_down].iter().enumerate() {
                    if te >= win[0] && te <= win[1] && first_event[w][e].is_none() {
                        first_event[w][e] = Some(te);
                    }
                }
            }
            if events.len() > 10_000 {
                // Zeno behaviour: switches accumulating. Not a physical run.
                flags.non_finite = true;
                break;
            }
        }
        fy = int.f(t, &y, r);
        h = if hit.is_some() {
            h_next.min(1e-4)
        } else {
            h_next
        };
    }

    let mut summaries = acc.summaries;
    for w in 0..2 {
        summaries[w].events = first_event[w];
        summaries[w].clutch_energy = slip_at[w][1] - slip_at[w][0];
    }
    Run {
        outcome: Outcome::new(&summaries, &flags, crate::metrics::Precision::F64),
        events,
        steps_accepted: accepted,
        steps_rejected: rejected,
    }
}

/// Runs the reference integrator and reduces the run to its outcome.
pub fn run(model: &Model, tol: Tolerance) -> Run {
    run_sampled(model, tol, &mut |_| {})
}
