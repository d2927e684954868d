//! Shift-quality responses (MODEL.md §9) and run status (§10): the response
//! catalogue, per-window signal summaries, and their reduction to responses.
//! Integrators fill [`WindowSummary`]s; everything after that is shared.

use serde::Serialize;

use crate::model::rhs::{SIGNAL_NAMES, sig};
use crate::model::{ParamError, Params};

/// The two windows, in response order.
pub const WINDOWS: [&str; 2] = ["up", "down"];

/// Per-signal metrics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    Overshoot,
    PeakToPeak,
    PeakRate,
    /// The overshoot's side above the band alone.
    Rise,
    /// The overshoot's side below the band alone.
    Dip,
}

impl Metric {
    /// In catalogue order per signal (`rise` and `dip` came later, so they
    /// follow the others and leave the earlier responses' order as it was).
    pub const ALL: [Metric; 5] = [
        Metric::Overshoot,
        Metric::PeakToPeak,
        Metric::PeakRate,
        Metric::Rise,
        Metric::Dip,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Metric::Overshoot => "overshoot",
            Metric::PeakToPeak => "peak_to_peak",
            Metric::PeakRate => "peak_rate",
            Metric::Rise => "rise",
            Metric::Dip => "dip",
        }
    }

    /// `peak_rate` is not offered for the signals that jump at lock and unlock.
    pub fn offered(self, signal: usize) -> bool {
        !(self == Metric::PeakRate
            && (signal == sig::FRICTION_TORQUE || signal == sig::RING2_SPEED))
    }
}

/// Event metrics per window, in response order: the first time of each
/// clutch event in the window (MODEL.md §9), and the friction clutch's slip
/// energy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventMetric {
    Lock,
    Unlock,
    Engage,
    Release,
    ClutchEnergy,
}

impl EventMetric {
    pub const ALL: [EventMetric; 5] = [
        EventMetric::Lock,
        EventMetric::Unlock,
        EventMetric::Engage,
        EventMetric::Release,
        EventMetric::ClutchEnergy,
    ];
    /// The four event times, in the order of a window's `events`.
    pub const TIMES: [EventMetric; 4] = [
        EventMetric::Lock,
        EventMetric::Unlock,
        EventMetric::Engage,
        EventMetric::Release,
    ];

    pub fn name(self) -> &'static str {
        match self {
            EventMetric::Lock => "lock_time",
            EventMetric::Unlock => "unlock_time",
            EventMetric::Engage => "engage_time",
            EventMetric::Release => "release_time",
            EventMetric::ClutchEnergy => "clutch_energy",
        }
    }

    /// The index into a window's event times; None for the clutch energy.
    pub fn time_index(self) -> Option<usize> {
        EventMetric::TIMES.iter().position(|&e| e == self)
    }

    /// One value per event time, placed in the order of [`Self::TIMES`]
    /// (a window's `events`), so that no caller builds that order by position.
    pub fn in_time_order<T: Copy>(lock: T, unlock: T, engage: T, release: T) -> [T; 4] {
        EventMetric::TIMES.map(|e| match e {
            EventMetric::Lock => lock,
            EventMetric::Unlock => unlock,
            EventMetric::Engage => engage,
            EventMetric::Release => release,
            EventMetric::ClutchEnergy => unreachable!("the clutch energy is not an event time"),
        })
    }
}

/// One response of the catalogue.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Response {
    Signal {
        window: usize,
        signal: usize,
        metric: Metric,
    },
    Event {
        window: usize,
        event: EventMetric,
    },
}

impl Response {
    /// The window (index into [`WINDOWS`]) the response belongs to.
    pub fn window(self) -> usize {
        match self {
            Response::Signal { window, .. } | Response::Event { window, .. } => window,
        }
    }

    pub fn name(self) -> String {
        match self {
            Response::Signal {
                window,
                signal,
                metric,
            } => format!(
                "{}.{}.{}",
                WINDOWS[window],
                SIGNAL_NAMES[signal],
                metric.name()
            ),
            Response::Event { window, event } => {
                format!("{}.{}", WINDOWS[window], event.name())
            }
        }
    }
}

/// Every response in catalogue order: per window, every signal × offered metric,
/// then the event metrics.
pub fn catalogue() -> Vec<Response> {
    let mut out = Vec::new();
    for window in 0..WINDOWS.len() {
        for signal in 0..sig::N {
            for metric in Metric::ALL {
                if metric.offered(signal) {
                    out.push(Response::Signal {
                        window,
                        signal,
                        metric,
                    });
                }
            }
        }
        for event in EventMetric::ALL {
            out.push(Response::Event { window, event });
        }
    }
    out
}

/// The names of [`catalogue`], in order.
pub fn response_names() -> Vec<String> {
    catalogue().into_iter().map(Response::name).collect()
}

/// What a lockstep batch keeps of each window's signals: the band (first,
/// last, max, min: overshoot and peak-to-peak) and the peak rate, per window
/// and signal. The backends sample only what is kept, so a sweep that
/// records 8 responses does not pay for the other 64; a kept response's value
/// is bit for bit what recording everything gives. Event metrics, the clutch
/// energy and the status are always kept.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Record {
    pub band: [[bool; sig::N]; 2],
    pub rate: [[bool; sig::N]; 2],
}

impl Record {
    /// Every response of the catalogue.
    pub fn all() -> Record {
        Record::of(&(0..catalogue().len()).collect::<Vec<_>>())
    }

    /// What the responses with these catalogue indices need.
    pub fn of(responses: &[usize]) -> Record {
        let all = catalogue();
        let mut r = Record {
            band: [[false; sig::N]; 2],
            rate: [[false; sig::N]; 2],
        };
        for &i in responses {
            if let Response::Signal {
                window,
                signal,
                metric,
            } = all[i]
            {
                match metric {
                    Metric::PeakRate => r.rate[window][signal] = true,
                    Metric::Overshoot | Metric::PeakToPeak | Metric::Rise | Metric::Dip => {
                        r.band[window][signal] = true
                    }
                }
            }
        }
        r
    }

    /// Whether the batch computes response `r`.
    pub fn keeps(&self, r: Response) -> bool {
        match r {
            Response::Signal {
                window,
                signal,
                metric: Metric::PeakRate,
            } => self.rate[window][signal],
            Response::Signal { window, signal, .. } => self.band[window][signal],
            Response::Event { .. } => true,
        }
    }

    /// The (window, signal) pairs whose band is kept, window-major.
    pub fn bands(&self) -> Vec<(usize, usize)> {
        pairs(&self.band)
    }

    /// The (window, signal) pairs whose peak rate is kept, window-major.
    pub fn rates(&self) -> Vec<(usize, usize)> {
        pairs(&self.rate)
    }
}

fn pairs(kept: &[[bool; sig::N]; 2]) -> Vec<(usize, usize)> {
    (0..2)
        .flat_map(|w| {
            (0..sig::N)
                .filter(move |&i| kept[w][i])
                .map(move |i| (w, i))
        })
        .collect()
}

/// The unit of each signal of §9, in [`SIGNAL_NAMES`] order.
pub const SIGNAL_UNITS: [&str; sig::N] = [
    "rad/s", "N·m", "rad/s", "rad/s", "N·m", "N·m", "N·m", "N", "rad/s", "Pa", "N·m",
];

impl Response {
    /// The response's unit.
    pub fn unit(self) -> String {
        match self {
            Response::Signal { signal, metric, .. } => match metric {
                Metric::PeakRate => format!("{}/s", SIGNAL_UNITS[signal]),
                _ => SIGNAL_UNITS[signal].to_string(),
            },
            Response::Event { event, .. } => match event {
                EventMetric::ClutchEnergy => "J",
                _ => "s",
            }
            .to_string(),
        }
    }
}

/// The catalogue index of a response name, or an error suggesting the nearest name.
pub fn response_index(name: &str) -> Result<usize, ParamError> {
    let names = response_names();
    names.iter().position(|n| n == name).ok_or_else(|| {
        let suggestion = crate::suggest::nearest(name, names.iter().map(String::as_str));
        ParamError::UnknownKey {
            key: name.to_string(),
            suggestion,
        }
    })
}

/// The sample indices k0..=k1 of a window [t0, t1] on the grid t_k = k·dt.
pub fn window_samples(window: [f64; 2], dt: f64) -> (usize, usize) {
    // Closed interval: a sample within 1e-9 of a step of an end belongs to it.
    let k0 = (window[0] / dt - 1e-9).ceil().max(0.0) as usize;
    let k1 = (window[1] / dt + 1e-9).floor() as usize;
    (k0, k1)
}

/// The sample ranges of both windows.
pub fn windows_of(p: &Params) -> [(usize, usize); 2] {
    [
        window_samples(p.window_up, p.dt),
        window_samples(p.window_down, p.dt),
    ]
}

/// What a window's samples of one signal reduce to.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SignalSummary {
    pub first: f64,
    pub last: f64,
    pub max: f64,
    pub min: f64,
    /// max |y_k − y_(k−1) − J_k|/dt over steps with both samples in the
    /// window, J_k the signal's jumps at the switches inside the step.
    pub peak_rate: f64,
}

impl SignalSummary {
    /// overshoot = max(0, y_max − max(y_first, y_last), min(y_first, y_last) − y_min)
    /// = max(rise, dip).
    pub fn overshoot(&self) -> f64 {
        self.rise().max(self.dip())
    }

    /// rise = max(0, y_max − max(y_first, y_last)): the excursion above the band.
    pub fn rise(&self) -> f64 {
        (self.max - self.first.max(self.last)).max(0.0)
    }

    /// dip = max(0, min(y_first, y_last) − y_min): the excursion below the band.
    pub fn dip(&self) -> f64 {
        (self.first.min(self.last) - self.min).max(0.0)
    }

    pub fn metric(&self, m: Metric) -> f64 {
        match m {
            Metric::Overshoot => self.overshoot(),
            Metric::Rise => self.rise(),
            Metric::Dip => self.dip(),
            Metric::PeakToPeak => self.max - self.min,
            Metric::PeakRate => self.peak_rate,
        }
    }
}

/// A window's reduction: every signal's summary, the first event times, the clutch energy.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WindowSummary {
    pub signals: [SignalSummary; sig::N],
    /// lock, unlock, engage, release: absolute time of the first occurrence.
    pub events: [Option<f64>; 4],
    pub clutch_energy: f64,
}

/// Where every integrator starts a window's y_max (at −EXTREME_START) and
/// y_min (at +EXTREME_START): the largest finite f32, beyond any signal that
/// is finite in f32. The extremes start there rather than at the window's
/// first sample because a switch located at the window's start, before that
/// sample is taken, counts too (MODEL.md §9). The kernel's host writes the
/// same start (`gpu::layout`).
pub const EXTREME_START: f64 = f32::MAX as f64;

/// An event the lockstep twins have not seen yet; a step index otherwise.
/// The same marker in the CPU twin and the WGSL kernel (`UNSET`, checked by
/// tests/it/gpu.rs), which never relies on NaN.
pub const UNSET: f64 = -1.0;
/// `mode_at_up_end` and `delta_at_down_end` before their sample: neither a
/// mode (−1, 0, 1) nor a δ (≤ 0). The kernel's `NOT_SAMPLED`.
pub const NOT_SAMPLED: f64 = 2.0;

/// What a lockstep twin (the CPU's or the kernel's) holds for one run at its
/// end, with the markers above; [`Lockstepped::outcome`] is the one reader.
#[derive(Clone, Copy, Debug)]
pub struct Lockstepped {
    pub signals: [[SignalSummary; sig::N]; 2],
    /// Per window: lock, unlock, engage, release at (k + φ)·dt, as the step
    /// indices k, or [`UNSET`], and the fractions φ ∈ [0, 1].
    pub events: [[f64; 4]; 2],
    pub event_frac: [[f64; 4]; 2],
    pub clutch_energy: [f64; 2],
    pub mode_at_up_end: f64,
    pub delta_at_down_end: f64,
    pub non_finite: bool,
    pub overspeed: bool,
}

impl Lockstepped {
    /// The run's outcome: events at (k + φ)·dt to times, the end samples to
    /// the lock and engagement flags of §10.
    /// Responses `record` does not keep are None.
    pub fn outcome(&self, dt: f64, precision: Precision, record: &Record) -> Outcome {
        let windows: [WindowSummary; 2] = std::array::from_fn(|w| WindowSummary {
            signals: self.signals[w],
            events: std::array::from_fn(|e| {
                let k = self.events[w][e];
                (k != UNSET).then(|| grid_time(k as usize, dt) + self.event_frac[w][e] * dt)
            }),
            clutch_energy: self.clutch_energy[w],
        });
        let sampled = |x: f64| x != NOT_SAMPLED;
        let flags = StatusFlags {
            non_finite: self.non_finite,
            overspeed: self.overspeed,
            locked_at_up_end: sampled(self.mode_at_up_end).then_some(self.mode_at_up_end == 0.0),
            engaged_at_down_end: sampled(self.delta_at_down_end)
                .then_some(self.delta_at_down_end < 0.0),
        };
        Outcome::new(&windows, &flags, precision).keeping(record)
    }
}

/// Run status, MODEL.md §10.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Ok,
    NoLock,
    NoEngage,
    Overspeed,
    NonFinite,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::NoLock => "no_lock",
            Status::NoEngage => "no_engage",
            Status::Overspeed => "overspeed",
            Status::NonFinite => "non_finite",
        }
    }

    /// The status a results file names.
    pub fn parse(name: &str) -> Option<Status> {
        [
            Status::Ok,
            Status::NoLock,
            Status::NoEngage,
            Status::Overspeed,
            Status::NonFinite,
        ]
        .into_iter()
        .find(|s| s.name() == name)
    }

    /// Priority: non_finite > overspeed > no_lock > no_engage.
    pub fn from_flags(f: &StatusFlags) -> Status {
        if f.non_finite {
            Status::NonFinite
        } else if f.overspeed {
            Status::Overspeed
        } else if f.locked_at_up_end == Some(false) {
            Status::NoLock
        } else if f.engaged_at_down_end == Some(false) {
            Status::NoEngage
        } else {
            Status::Ok
        }
    }
}

/// What decides the status, gathered while integrating.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StatusFlags {
    pub non_finite: bool,
    pub overspeed: bool,
    /// m = 0 at the last sample of `up` (None if never sampled).
    pub locked_at_up_end: Option<bool>,
    /// δ < 0 at the last sample of `down`.
    pub engaged_at_down_end: Option<bool>,
}

/// The floating-point type a run was integrated in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    F32,
    F64,
}

impl Precision {
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }

    /// A value in the shortest form that round-trips at this precision: an f32
    /// result is written as the f32 it is ("152.926"), not its f64 widening.
    pub fn format(self, x: f64) -> String {
        match self {
            Precision::F32 => format!("{:?}", x as f32),
            Precision::F64 => format!("{x:?}"),
        }
    }

    /// The f64 that [`Precision::format`]'s text denotes (for JSON numbers).
    pub fn shortest(self, x: f64) -> f64 {
        match self {
            Precision::F32 => self.format(x).parse().expect("a formatted float parses"),
            Precision::F64 => x,
        }
    }
}

/// t_k = k·dt, computed as k/(1/dt) where 1/dt is whole (1e-3 → 1000), so
/// that grid times print as 13.591 rather than 13.591000000000001.
pub fn grid_time(k: usize, dt: f64) -> f64 {
    let per_s = 1.0 / dt;
    if (per_s - per_s.round()).abs() <= 1e-9 * per_s {
        k as f64 / per_s.round()
    } else {
        k as f64 * dt
    }
}

/// One run's result: status and every response (None where an event did not
/// occur, or every one for a non-finite run).
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub status: Status,
    pub responses: Vec<Option<f64>>,
    pub precision: Precision,
}

impl Outcome {
    /// Reduces the window summaries to the catalogue's responses.
    pub fn new(windows: &[WindowSummary; 2], flags: &StatusFlags, precision: Precision) -> Outcome {
        let status = Status::from_flags(flags);
        let responses = catalogue()
            .into_iter()
            .map(|r| {
                if status == Status::NonFinite {
                    return None;
                }
                match r {
                    Response::Signal {
                        window,
                        signal,
                        metric,
                    } => Some(windows[window].signals[signal].metric(metric)),
                    Response::Event { window, event } => match event.time_index() {
                        None => Some(windows[window].clutch_energy),
                        Some(e) => windows[window].events[e],
                    },
                }
            })
            .collect();
        Outcome {
            status,
            responses,
            precision,
        }
    }

    /// The outcome with the responses `record` does not keep set to None.
    pub fn keeping(mut self, record: &Record) -> Outcome {
        for (value, r) in self.responses.iter_mut().zip(catalogue()) {
            if !record.keeps(r) {
                *value = None;
            }
        }
        self
    }

    /// The value of a named response.
    pub fn get(&self, name: &str) -> Option<f64> {
        response_index(name).ok().and_then(|i| self.responses[i])
    }
}

/// Accumulates one run's f64 samples into window summaries (the reference
/// integrator's and the trace's sink; the lockstep integrator keeps the same
/// quantities in lane packs).
#[derive(Clone, Debug)]
pub struct Accumulator {
    windows: [(usize, usize); 2],
    /// The windows [t0, t1], s: where a switch counts.
    times: [[f64; 2]; 2],
    dt: f64,
    /// The previous sample, plus the jumps at the switches since (§9).
    prev: [f64; sig::N],
    pub summaries: [WindowSummary; 2],
}

impl Accumulator {
    pub fn new(p: &Params) -> Accumulator {
        let start = SignalSummary {
            max: -EXTREME_START,
            min: EXTREME_START,
            ..SignalSummary::default()
        };
        Accumulator {
            windows: windows_of(p),
            times: [p.window_up, p.window_down],
            dt: p.dt,
            prev: [0.0; sig::N],
            summaries: [WindowSummary {
                signals: [start; sig::N],
                ..WindowSummary::default()
            }; 2],
        }
    }

    /// The window sample range of window w.
    pub fn range(&self, w: usize) -> (usize, usize) {
        self.windows[w]
    }

    /// Takes sample k of every signal.
    pub fn sample(&mut self, k: usize, y: &[f64; sig::N]) {
        for w in 0..2 {
            let (k0, k1) = self.windows[w];
            if k < k0 || k > k1 {
                continue;
            }
            for (s, &v) in self.summaries[w].signals.iter_mut().zip(y) {
                if k == k0 {
                    s.first = v;
                }
                s.max = s.max.max(v);
                s.min = s.min.min(v);
                s.last = v;
            }
            if k > k0 {
                for (s, (&v, &u)) in self.summaries[w]
                    .signals
                    .iter_mut()
                    .zip(y.iter().zip(&self.prev))
                {
                    s.peak_rate = s.peak_rate.max((v - u).abs() / self.dt);
                }
            }
        }
        self.prev = *y;
    }

    /// Takes a switch located at time t (MODEL.md §9): every signal's
    /// one-sided values there, `before` the switch is applied and `after`,
    /// into the extremes of each window holding t, and its jump after −
    /// before out of the rate of the step that holds it (subtracted from the
    /// next sample's difference by adding it to the previous sample).
    pub fn switch(&mut self, t: f64, before: &[f64; sig::N], after: &[f64; sig::N]) {
        for w in 0..2 {
            let [t0, t1] = self.times[w];
            if t < t0 || t > t1 {
                continue;
            }
            for (s, (&b, &a)) in self.summaries[w]
                .signals
                .iter_mut()
                .zip(before.iter().zip(after))
            {
                s.max = s.max.max(b.max(a));
                s.min = s.min.min(b.min(a));
            }
        }
        for (p, (&b, &a)) in self.prev.iter_mut().zip(before.iter().zip(after)) {
            *p += a - b;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catalogue_has_every_response_once() {
        let names = response_names();
        assert_eq!(names.len(), 2 * (11 * 5 - 2 + 5));
        let mut sorted = names.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len());
        assert!(names.contains(&"up.engine_speed.overshoot".to_string()));
        assert!(names.contains(&"down.engage_time".to_string()));
        assert!(!names.contains(&"up.friction_torque.peak_rate".to_string()));
        assert!(
            response_index("up.lock_tme")
                .unwrap_err()
                .to_string()
                .contains("up.lock_time")
        );
    }

    #[test]
    fn a_record_keeps_what_its_responses_need() {
        let names = [
            "up.engine_speed.overshoot",
            "down.thrust.peak_rate",
            "down.lock_time",
        ];
        let ids: Vec<usize> = names.iter().map(|n| response_index(n).unwrap()).collect();
        let r = Record::of(&ids);
        assert_eq!(r.bands(), [(0, sig::ENGINE_SPEED)]);
        assert_eq!(r.rates(), [(1, sig::THRUST)]);
        let kept: Vec<String> = catalogue()
            .into_iter()
            .filter(|&c| r.keeps(c) && matches!(c, Response::Signal { .. }))
            .map(Response::name)
            .collect();
        // The band serves every band metric; events are always kept.
        assert_eq!(
            kept,
            [
                "up.engine_speed.overshoot",
                "up.engine_speed.peak_to_peak",
                "up.engine_speed.rise",
                "up.engine_speed.dip",
                "down.thrust.peak_rate"
            ]
        );
        assert!(r.keeps(catalogue()[response_index("up.unlock_time").unwrap()]));
        let all = Record::all();
        assert!(catalogue().into_iter().all(|c| all.keeps(c)));
    }

    #[test]
    fn overshoot_is_the_excursion_beyond_the_band() {
        let band = |first, last, max, min| SignalSummary {
            first,
            last,
            max,
            min,
            peak_rate: 0.0,
        };
        // Both sides out of the band: the larger is the overshoot.
        let s = band(1.0, 3.0, 4.5, 0.5);
        assert_eq!((s.overshoot(), s.rise(), s.dip()), (1.5, 1.5, 0.5));
        let s = band(3.0, 1.0, 3.0, -1.0);
        assert_eq!((s.overshoot(), s.rise(), s.dip()), (2.0, 0.0, 2.0));
        let s = band(0.0, 1.0, 1.0, 0.0);
        assert_eq!((s.overshoot(), s.rise(), s.dip()), (0.0, 0.0, 0.0));
        // A small rise and a larger dip: the overshoot reports the dip, the
        // rise alone what went above.
        let s = band(1.0, 1.0, 1.2, 0.3);
        assert_eq!(s.metric(Metric::Rise), 1.2 - 1.0);
        assert_eq!(s.metric(Metric::Dip), 1.0 - 0.3);
        assert_eq!(s.metric(Metric::Overshoot), s.dip());
    }

    /// A signal that rises at 4/s, drops by 1.5 at a switch at t = 0.45 s and
    /// rises at 1/s after it, sampled at dt = 0.1 s over the window [0, 1]:
    /// y_max is the value just before the switch (1.8, between samples 1.6
    /// and 0.35), and the step that holds the jump has its own rate,
    /// (0.35 − 1.6 − (−1.5))/0.1 = 2.5, not 12.5.
    #[test]
    fn a_jump_between_samples_counts_at_its_instant() {
        let p = Params {
            dt: 0.1,
            t_end: 1.0,
            window_up: [0.0, 1.0],
            window_down: [0.0, 1.0],
            ..Params::default()
        };
        let (t_e, drop) = (0.45, 1.5);
        let y = |t: f64| {
            if t < t_e {
                4.0 * t
            } else {
                4.0 * t_e - drop + (t - t_e)
            }
        };
        let mut acc = Accumulator::new(&p);
        for k in 0..=10 {
            let t = k as f64 * 0.1;
            if k == 5 {
                let before = [4.0 * t_e; sig::N];
                acc.switch(t_e, &before, &[4.0 * t_e - drop; sig::N]);
            }
            acc.sample(k, &[y(t); sig::N]);
        }
        let s = acc.summaries[0].signals[0];
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(s.max, 1.8) && close(s.min, 0.0), "{s:?}");
        // overshoot = y_max − max(y_first, y_last) = 1.8 − 0.85.
        assert!(close(s.overshoot(), 0.95), "{s:?}");
        assert!(close(s.metric(Metric::PeakToPeak), 1.8), "{s:?}");
        // The rise before the switch, 4/s, is the fastest.
        assert!(close(s.peak_rate, 4.0), "{s:?}");
        assert_eq!(acc.summaries[1].signals[0], s);
    }

    #[test]
    fn windows_are_closed_on_the_grid() {
        assert_eq!(window_samples([8.0, 38.0], 1e-3), (8000, 38000));
        assert_eq!(window_samples([38.0, 60.0], 1e-3), (38000, 60000));
        assert_eq!(window_samples([0.0, 1.0], 0.3), (0, 3));
    }
}
