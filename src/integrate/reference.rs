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
use crate::metrics::{Accumulator, EventMetric, Outcome, StatusFlags, grid_time};
use crate::model::rhs::{ClutchMode, Eval, FuelLimit, OwcRegime, Regime, sig};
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
    /// An engine's fuel command reached a limit (MODEL.md §6a) and is held
    /// there, clamped or sliding; or it left the limit.
    FuelClamp,
    FuelFree,
}

impl EventKind {
    /// The event-time response it sets, where it has one.
    pub fn metric(self) -> Option<EventMetric> {
        match self {
            EventKind::Lock => Some(EventMetric::Lock),
            EventKind::Unlock => Some(EventMetric::Unlock),
            EventKind::Engage => Some(EventMetric::Engage),
            EventKind::Release => Some(EventMetric::Release),
            EventKind::SlipReversal
            | EventKind::Separate
            | EventKind::Reload
            | EventKind::FuelClamp
            | EventKind::FuelFree => None,
        }
    }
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
    pub regime: Regime,
    pub ledger: Ledger,
}

/// One Dormand–Prince step of the augmented state.
type Step = dp5::Step<NQ>;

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
        self.model.evaluate(t, &state(y), r)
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
    fn guards(&self, t: f64, y: &Y, r: Regime) -> [(f64, Switch); 5] {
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
        let [owc, reload] = match r.owc {
            OwcRegime::Loaded => [(e.owc_raw, Switch::Separate), none],
            // Either δ reaches 0 (release) or the torque turns positive again.
            OwcRegime::Separating => [
                (-y[ix::DELTA], Switch::Release),
                (-e.owc_raw, Switch::Reload),
            ],
            OwcRegime::Free => [(e.omega_r1, Switch::Engage), none],
        };
        // §6a: a free command ends at either limit, a clamped one where the
        // unclamped command comes back inside, a sliding one where either
        // neighbouring regime would hold it (FuelLimit).
        let g = &e.governor;
        let fuel = |k: usize| {
            let raw = g.raw[k];
            let s = r.fuel[k].sign();
            let guard = match r.fuel[k] {
                FuelLimit::Free => (p.fuel_max - raw).min(raw),
                FuelLimit::Max => raw - p.fuel_max,
                FuelLimit::Zero => -raw,
                FuelLimit::SlideZero | FuelLimit::SlideMax => {
                    (-s * g.drift[k]).min(s * (g.drift[k] + p.governor_ki * g.e))
                }
            };
            (guard, Switch::Fuel(k))
        };
        [clutch, owc, reload, fuel(0), fuel(1)]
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
    /// Engine k's command reached a limit, came back from one, or its
    /// sliding along one ended.
    Fuel(usize),
}

/// The driver's limits, each from the problem's scales (t_end, the grid)
/// rather than bare in the loop.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Limits {
    /// The first trial step, and the most a step after a switch may try: the
    /// new regime (a clutch that just locked) may be faster than the old, so
    /// the controller starts again from a step well below the drivetrain's
    /// fastest periods rather than from the last regime's step. 1e-4 s.
    h_restart: f64,
    /// A step shorter than this no longer advances t usefully (t + h moves
    /// by whole ulps of t_end ≈ 2.2e-16·t_end; this is ≈ 45 of them): a run
    /// driven here is stuck and is flagged non-finite. 1e-14·t_end.
    h_floor: f64,
    /// The width in t of an event's bracket at which location stops:
    /// ≈ 450 ulps of t_end, far below any time a response reports.
    /// 1e-13·t_end.
    locate: f64,
    /// A grid time this far past a step's end is still sampled from it: t is
    /// a sum of step sizes, with a roundoff of a few ulps of t_end per
    /// thousand steps. 1e-12·t_end.
    grid_slack: f64,
    /// Switches in one run past which it is Zeno behaviour (switches
    /// accumulating), not physics: a shift switches a few dozen times.
    max_events: usize,
}

impl Limits {
    fn of(t_end: f64) -> Limits {
        let t_scale = t_end.max(1.0);
        Limits {
            h_restart: 1e-4,
            h_floor: 1e-14 * t_scale,
            locate: 1e-13 * t_scale,
            grid_slack: 1e-12 * t_end,
            max_events: 10_000,
        }
    }
}

/// The error weights of the augmented state: each state's initial size,
/// the natural sizes of those that start at or near zero (the one-way
/// clutch's preload, the input shaft's twist at the high gear's torque), and
/// twice the engines' work over the run for the four quadratures.
fn scales(model: &Model) -> [f64; NQ] {
    let (p, d) = (&model.params, &model.derived);
    let y0 = d.initial_state(p);
    let mut scale = [0.0; NQ];
    for i in 0..ix::N {
        scale[i] = y0[i].abs();
    }
    scale[ix::DELTA] = d.owc_preload;
    scale[ix::PHI_IN] = d.high.input_torque / p.shaft_stiffness;
    // The governor's integral: a 10 % speed error held for a second.
    scale[ix::Z] = 0.1;
    let work = p.power_max * 2.0 * p.t_end;
    for q in [Q_ENGINE, Q_AERO, Q_DISSIPATION, Q_SLIP] {
        scale[q] = work;
    }
    scale
}

/// The times every step lands on exactly: the schedule's kinks, the
/// windows' ends and t_end, in (0, t_end], sorted, each once.
fn stops(model: &Model) -> Vec<f64> {
    let (p, d) = (&model.params, &model.derived);
    let mut stops = schedule::breakpoints(p, d);
    stops.extend([
        p.window_up[0],
        p.window_up[1],
        p.window_down[0],
        p.window_down[1],
        p.t_end,
    ]);
    stops.retain(|&t| t > 0.0 && t <= p.t_end);
    stops.sort_by(f64::total_cmp);
    stops.dedup();
    stops
}

/// The step-size factor after a step of scaled error `err` (the classic
/// controller, no PI term): min(5, max(0.2, 0.9·err^(−1/5))).
fn step_factor(err: f64) -> f64 {
    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
}

/// The grid's side of a run: the samples t_k = k·dt taken from each step's
/// dense output as the run passes them, their accumulators and flags, and
/// the slip energy at each window's ends.
struct Grid {
    acc: Accumulator,
    flags: StatusFlags,
    slip_at: [[f64; 2]; 2],
    /// The next grid index to sample.
    next_k: usize,
    steps: usize,
    dt: f64,
    slack: f64,
}

impl Grid {
    fn new(model: &Model, limits: &Limits) -> Grid {
        let p = &model.params;
        Grid {
            acc: Accumulator::new(p),
            flags: StatusFlags::default(),
            slip_at: [[0.0; 2]; 2],
            next_k: 0,
            steps: p.steps(),
            dt: p.dt,
            slack: limits.grid_slack,
        }
    }

    /// Takes the grid samples in (step.t, upto] (and t = 0 from the empty
    /// start step) from the step's dense output in the regimes `r`.
    fn emit(
        &mut self,
        int: &Integrator,
        step: &Step,
        upto: f64,
        r: Regime,
        projection_loss: f64,
        sampler: &mut dyn FnMut(Sample),
    ) {
        let p = &int.model.params;
        while self.next_k <= self.steps {
            let tk = grid_time(self.next_k, self.dt);
            if tk > upto + self.slack {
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
            let k = self.next_k;
            self.acc.sample(k, &e.signals);
            let om = e.signals[sig::ENGINE_SPEED];
            self.flags.overspeed |= om > 2.0 * p.speed_rated || om < 0.0;
            for w in 0..2 {
                let (k0, k1) = self.acc.range(w);
                if k == k0 {
                    self.slip_at[w][0] = yk[Q_SLIP];
                }
                if k == k1 {
                    self.slip_at[w][1] = yk[Q_SLIP];
                }
            }
            if k == self.acc.range(0).1 {
                self.flags.locked_at_up_end = Some(r.mode == ClutchMode::Stuck);
            }
            if k == self.acc.range(1).1 {
                self.flags.engaged_at_down_end = Some(r.owc != OwcRegime::Free);
            }
            let ledger = Ledger {
                t: tk,
                stored: int.model.stored_energy(&state(&yk)),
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
                regime: r,
                ledger,
            });
            self.next_k += 1;
        }
    }
}

/// The earliest guard of the regimes `r` to reach ≤ 0 over the accepted step
/// `st` from t to `t_end` (its end, exactly the stop it lands on), located on
/// its dense output to `tol` in t, and which switch it is.
fn earliest_switch(
    int: &Integrator,
    (t, t_end): (f64, f64),
    st: &Step,
    r: Regime,
    tol: f64,
) -> Option<(f64, Switch)> {
    let g_end = int.guards(t_end, &st.y1, r);
    let mut hit: Option<(f64, Switch)> = None;
    for (gi, &(g1, kind)) in g_end.iter().enumerate() {
        if g1 > 0.0 {
            continue;
        }
        let b = dp5::locate(st, &|t, y| int.guards(t, y, r)[gi].0, tol);
        let te = t + b * st.h;
        if hit.is_none_or(|(th, _)| te < th) {
            hit = Some((te, kind));
        }
    }
    hit
}

/// MODEL.md §8: the switch `kind` at te, from the state `y` in the regimes
/// `r`: the event it is and the new regimes. A lock projects the speeds onto
/// ω_R2 = 0 (its energy loss added to `projection_loss`) where the clutch can
/// hold there, and is a slip reversal where it cannot; a release lands on
/// δ = 0.
fn switch(
    model: &Model,
    te: f64,
    y: &mut Y,
    r: Regime,
    kind: Switch,
    projection_loss: &mut f64,
) -> (EventKind, Regime) {
    let e = model.evaluate(te, &state(y), r);
    let p = &model.params;
    let n = e.controls.normal;
    let regime = |mode: ClutchMode, owc: OwcRegime| Regime { mode, owc, ..r };
    match kind {
        Switch::RingStop => {
            let projected = model.lock_projection(&state(y));
            let stuck = Regime {
                mode: ClutchMode::Stuck,
                ..r
            };
            let lam = model.evaluate(te, &projected, stuck).lambda;
            if n > 0.0 && lam.abs() <= p.mu_static * n {
                *projection_loss +=
                    model.stored_energy(&state(y)) - model.stored_energy(&projected);
                y[..ix::N].copy_from_slice(&projected);
                (EventKind::Lock, regime(ClutchMode::Stuck, r.owc))
            } else {
                let reversed = ClutchMode::slip(-r.mode.m());
                (EventKind::SlipReversal, regime(reversed, r.owc))
            }
        }
        Switch::Breakaway => {
            let mode = ClutchMode::slip(-e.lambda.signum());
            (EventKind::Unlock, regime(mode, r.owc))
        }
        Switch::Separate => (EventKind::Separate, regime(r.mode, OwcRegime::Separating)),
        Switch::Reload => (EventKind::Reload, regime(r.mode, OwcRegime::Loaded)),
        Switch::Release => {
            y[ix::DELTA] = 0.0;
            (EventKind::Release, regime(r.mode, OwcRegime::Free))
        }
        Switch::Engage => (EventKind::Engage, regime(r.mode, OwcRegime::Loaded)),
        Switch::Fuel(k) => {
            let next = |j: usize| {
                FuelLimit::next(&r, &e.governor, j, j == k, p.governor_ki, 0.5 * p.fuel_max)
            };
            let fuel = FuelLimit::settle([next(0), next(1)]);
            let kind = if fuel[k] == FuelLimit::Free {
                EventKind::FuelFree
            } else {
                EventKind::FuelClamp
            };
            (kind, Regime { fuel, ..r })
        }
    }
}

/// Runs the reference integrator, feeding every grid sample to `sampler`:
/// steps controlled by [`step_factor`], landing on every one of [`stops`],
/// each accepted step searched for the [`earliest_switch`] and retaken onto
/// it, the grid sampled as the run passes ([`Grid::emit`]) and the switch
/// applied ([`switch`]), within the [`Limits`].
pub fn run_sampled(model: &Model, tol: Tolerance, sampler: &mut dyn FnMut(Sample)) -> Run {
    let p = &model.params;
    let limits = Limits::of(p.t_end);
    let int = Integrator {
        model,
        tol,
        scale: scales(model),
    };
    let stops = stops(model);
    let mut grid = Grid::new(model, &limits);
    let mut events: Vec<Event> = Vec::new();
    let mut first_event: [[Option<f64>; 4]; 2] = [[None; 4]; 2];
    let mut projection_loss = 0.0;

    let mut y: Y = [0.0; NQ];
    y[..ix::N].copy_from_slice(&model.derived.initial_state(p));
    let mut r = Regime::INITIAL;
    let t_end = p.t_end;
    let mut t = 0.0;
    let mut h = limits.h_restart;
    let mut fy = int.f(t, &y, r);
    let (mut accepted, mut rejected) = (0usize, 0usize);
    let mut stop_ix = 0;

    let start = Step {
        t: 0.0,
        h: 0.0,
        y0: y,
        y1: y,
        k: [fy; 7],
        err: 0.0,
    };
    grid.emit(&int, &start, 0.0, r, 0.0, sampler);

    while t < t_end {
        while stop_ix < stops.len() && stops[stop_ix] <= t {
            stop_ix += 1;
        }
        let t_stop = stops.get(stop_ix).copied().unwrap_or(t_end);
        let h_try = h.min(tol.h_max).min(t_stop - t);
        let landing = h_try >= t_stop - t;
        let mut st = int.step(t, &y, &fy, if landing { t_stop - t } else { h_try }, r);
        let finite = st.err.is_finite() && st.y1.iter().all(|v| v.is_finite());
        if !finite || st.err > 1.0 {
            // Rejected: a tenth of the step where it blew up, else the controller's.
            h = if finite {
                st.h * step_factor(st.err)
            } else {
                h_try * 0.1
            };
            rejected += 1;
            if h < limits.h_floor {
                grid.flags.non_finite = true;
                break;
            }
            continue;
        }
        accepted += 1;
        let h_next = st.h * step_factor(st.err);
        let t_new = if landing { t_stop } else { t + st.h };

        let hit = earliest_switch(&int, (t, t_new), &st, r, limits.locate);
        let t_done = match hit {
            // Retake the step exactly onto the switch.
            Some((te, _)) if te > t => {
                st = int.step(t, &y, &fy, te - t, r);
                te
            }
            Some((te, _)) => te,
            None => t_new,
        };
        grid.emit(&int, &st, t_done, r, projection_loss, sampler);
        t = t_done;
        y = st.y1;

        if let Some((te, kind)) = hit {
            let before = int.eval(te, &y, r).signals;
            let (kind, new_r) = switch(model, te, &mut y, r, kind, &mut projection_loss);
            r = new_r;
            // The signals' one-sided values at the switch (MODEL.md §9).
            grid.acc.switch(te, &before, &int.eval(te, &y, r).signals);
            events.push(Event { t: te, kind });
            if let Some(e) = kind.metric().and_then(EventMetric::time_index) {
                for (w, win) in [p.window_up, p.window_down].iter().enumerate() {
                    if te >= win[0] && te <= win[1] && first_event[w][e].is_none() {
                        first_event[w][e] = Some(te);
                    }
                }
            }
            if events.len() > limits.max_events {
                grid.flags.non_finite = true;
                break;
            }
        }
        fy = int.f(t, &y, r);
        h = if hit.is_some() {
            h_next.min(limits.h_restart)
        } else {
            h_next
        };
    }

    let mut summaries = grid.acc.summaries;
    for w in 0..2 {
        summaries[w].events = first_event[w];
        summaries[w].clutch_energy = grid.slip_at[w][1] - grid.slip_at[w][0];
    }
    Run {
        outcome: Outcome::new(&summaries, &grid.flags, crate::metrics::Precision::F64),
        events,
        steps_accepted: accepted,
        steps_rejected: rejected,
    }
}

/// Runs the reference integrator and reduces the run to its outcome.
pub fn run(model: &Model, tol: Tolerance) -> Run {
    run_sampled(model, tol, &mut |_| {})
}

#[cfg(test)]
mod tests {
    //! The driver's pieces on their own; the whole driver is checked against
    //! closed forms and invariants in tests/it/physics.rs.
    use super::*;

    fn model() -> Model {
        Model::new(crate::model::Params::default()).unwrap()
    }

    #[test]
    fn stops_are_sorted_once_each_inside_the_run() {
        let m = model();
        let s = stops(&m);
        let p = &m.params;
        assert!(s.windows(2).all(|w| w[0] < w[1]), "{s:?}");
        assert!(s.iter().all(|&t| t > 0.0 && t <= p.t_end));
        for t in [p.window_up[0], p.window_up[1], p.window_down[1], p.t_end] {
            assert!(s.contains(&t), "{t} not in {s:?}");
        }
        // Every schedule kink: the fuel ramps' starts and ends at least.
        assert!(s.contains(&p.up_fue2_start) && s.contains(&(p.up_fue2_start + p.up_fue_duration)));
    }

    #[test]
    fn every_weight_is_positive_and_the_quadratures_share_the_work() {
        let s = scales(&model());
        assert!(s.iter().all(|&x| x > 0.0 && x.is_finite()), "{s:?}");
        assert_eq!(s[Q_ENGINE], s[Q_SLIP]);
    }

    #[test]
    fn the_controller_grows_and_cuts_within_five_and_a_fifth() {
        assert_eq!(step_factor(0.0), 5.0);
        assert_eq!(step_factor(1e12), 0.2);
        assert_eq!(step_factor(1.0), 0.9);
        // err = (0.9/2)^5 asks for twice the step.
        assert!((step_factor(0.45f64.powi(5)) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn limits_scale_with_the_run() {
        let (a, b) = (Limits::of(60.0), Limits::of(120.0));
        assert_eq!(b.h_floor, 2.0 * a.h_floor);
        assert_eq!(b.locate, 2.0 * a.locate);
        assert_eq!(b.grid_slack, 2.0 * a.grid_slack);
        assert_eq!(a.h_restart, b.h_restart);
        // Each far below the grid step and far above t's roundoff.
        for l in [a.h_floor, a.locate, a.grid_slack] {
            assert!(l < 1e-6 * 1e-3 && l > 8.0 * f64::EPSILON * 60.0, "{l}");
        }
    }

    /// The switch rules of MODEL.md §8 on a state of the default run.
    #[test]
    fn switches_follow_the_rules() {
        let m = model();
        let mut y: Y = [0.0; NQ];
        y[..ix::N].copy_from_slice(&m.derived.initial_state(&m.params));
        let slipping = Regime {
            owc: OwcRegime::Separating,
            ..Regime::INITIAL
        };
        let mut loss = 0.0;
        // Release lands on δ = 0 and frees the one-way clutch.
        let mut yr = y;
        yr[ix::DELTA] = -1e-9;
        let (kind, r) = switch(&m, 1.0, &mut yr, slipping, Switch::Release, &mut loss);
        assert_eq!(
            (kind, r.owc, r.mode),
            (EventKind::Release, OwcRegime::Free, slipping.mode)
        );
        assert_eq!(yr[ix::DELTA], 0.0);
        // Before the clutch is pressed (t = 1 s, N = 0) a ring stop cannot
        // lock: the slip reverses, nothing is projected.
        let mut ys = y;
        let (kind, r) = switch(&m, 1.0, &mut ys, slipping, Switch::RingStop, &mut loss);
        assert_eq!(
            (kind, r.mode),
            (EventKind::SlipReversal, ClutchMode::SlipForward)
        );
        assert_eq!((ys, loss), (y, 0.0));
        // Where the default run locks, from its state at the last sample
        // before the lock, the ring stop locks onto ω_R2 = 0 and loses the
        // energy the projection removes.
        let lock = run(&m, Tolerance::default())
            .events
            .iter()
            .find(|e| e.kind == EventKind::Lock)
            .expect("the default upshift locks")
            .t;
        let mut before: Option<(f64, Y, Regime)> = None;
        run_sampled(&m, Tolerance::default(), &mut |s| {
            if s.t < lock {
                let mut y: Y = [0.0; NQ];
                y[..ix::N].copy_from_slice(&s.state);
                before = Some((s.t, y, s.regime));
            }
        });
        let (t_lock, mut yl, slipping) = before.expect("samples before the lock");
        assert_ne!(slipping.mode, ClutchMode::Stuck);
        let (kind, r) = switch(&m, t_lock, &mut yl, slipping, Switch::RingStop, &mut loss);
        assert_eq!((kind, r.mode), (EventKind::Lock, ClutchMode::Stuck));
        let e = m.evaluate(t_lock, &state(&yl), r);
        assert!(e.omega_r2.abs() < 1e-9, "ω_R2 = {}", e.omega_r2);
        assert!(loss >= 0.0);
        // Breakaway slips against the holding torque.
        let stuck = Regime {
            mode: ClutchMode::Stuck,
            ..slipping
        };
        let lam = m.evaluate(t_lock, &state(&yl), stuck).lambda;
        let (kind, r) = switch(&m, t_lock, &mut yl, stuck, Switch::Breakaway, &mut loss);
        assert_eq!(kind, EventKind::Unlock);
        assert_eq!(r.mode, ClutchMode::slip(-lam.signum()));
    }
}
