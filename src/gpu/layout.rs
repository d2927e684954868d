//! The buffers the host shares with `shaders/drivetrain.wgsl`: each run's
//! constants ([`RunConsts`]) and state with accumulators ([`RunState`]), flat
//! `#[repr(C)]` structs of one float type, and the per-dispatch [`Span`]. The
//! test `tests/it/gpu.rs::wgsl_layouts_match` parses the shader with naga and
//! checks every member's name and offset against these.

use bytemuck::{Pod, Zeroable};

use crate::integrate::consts::{Arr, RunConsts, flat_struct};
use crate::integrate::lockstep::OWC_LOADED;
use crate::metrics::{Lockstepped, NOT_SAMPLED, Outcome, Precision, SignalSummary, UNSET};
use crate::model::rhs::sig;
use crate::model::{Model, ix};

flat_struct! {
    /// One run's integrator state and the accumulators of MODEL.md §9–§10, as
    /// the kernel keeps them. Window w's entry of signal i is at w·11 + i;
    /// events at w·4 + (lock, unlock, engage, release), −1 while unset (a step
    /// index otherwise, with its fraction in `event_frac`); the end values are
    /// [`NOT_SAMPLED`] until sampled; the flags are 0 or 1. `owc` is the
    /// one-way clutch's regime (`lockstep::OWC_*`), `kink` the index of the
    /// run's next schedule kink in its constants.
    pub struct RunState<T> {
        pub y: Arr<T, 11>,
        pub carry: Arr<T, 11>,
        pub mode: T,
        pub owc: T,
        pub kink: T,
        pub first: Arr<T, 22>,
        pub last: Arr<T, 22>,
        pub max: Arr<T, 22>,
        pub min: Arr<T, 22>,
        pub rate: Arr<T, 22>,
        pub prev: Arr<T, 11>,
        pub events: Arr<T, 8>,
        pub event_frac: Arr<T, 8>,
        pub clutch_energy: Arr<T, 2>,
        pub mode_at_up_end: T,
        pub delta_at_down_end: T,
        pub non_finite: T,
        pub overspeed: T,
    }
}

/// The uniform of one dispatch: steps k0..k1 (the final sample where k1 is the
/// last step) of the first `runs` runs of the bound buffers, and [`ONE`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Span {
    pub k0: u32,
    pub k1: u32,
    pub runs: u32,
    pub one: u32,
}

/// The bits of 1.0f32, which the kernel reads from [`Span`] so that its
/// compiler cannot fold the compensated sum away.
pub const ONE: u32 = 0x3f80_0000;

const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(offset_of!(Span, k0) == 0);
    assert!(offset_of!(Span, k1) == 4);
    assert!(offset_of!(Span, runs) == 8);
    assert!(offset_of!(Span, one) == 12);
    assert!(ONE == 1.0f32.to_bits());
    assert!(size_of::<Span>() == 16);
    assert!(RunState::<u32>::LEN == 168);
    assert!(offset_of!(RunState<f32>, mode) == 4 * 22);
    assert!(offset_of!(RunState<f32>, overspeed) == 4 * 167);
    assert!(RunConsts::<u32>::LEN == 122);
    assert!(offset_of!(RunConsts<f32>, a1) == 4 * 20);
    assert!(offset_of!(RunConsts<f32>, inv_exp_den) == 4 * 69);
    assert!(offset_of!(RunConsts<f32>, busy) == 4 * 70);
    assert!(offset_of!(RunConsts<f32>, kink_step) == 4 * 74);
    assert!(size_of::<RunConsts<f64>>() == 8 * 122);
};

/// The initial state of a run (MODEL.md §5): at rest in the low gear, m = −1,
/// accumulators unset.
pub fn initial_state(m: &Model) -> RunState<f64> {
    let y0 = m.derived.initial_state(&m.params);
    RunState {
        y: Arr(std::array::from_fn(|i| y0[i])),
        mode: -1.0,
        owc: OWC_LOADED,
        events: Arr([UNSET; 8]),
        mode_at_up_end: NOT_SAMPLED,
        delta_at_down_end: NOT_SAMPLED,
        ..RunState::default()
    }
}

/// The float type of the device buffers.
pub trait DeviceFloat: Pod + Default {
    fn from_f64(x: f64) -> Self;
    fn to_f64(self) -> f64;
}

impl DeviceFloat for f32 {
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    fn to_f64(self) -> f64 {
        self as f64
    }
}

impl DeviceFloat for f64 {
    fn from_f64(x: f64) -> Self {
        x
    }
    fn to_f64(self) -> f64 {
        self
    }
}

/// Appends a flat struct's elements, rounded once to E, to a device buffer image.
pub fn push<E: DeviceFloat>(buf: &mut Vec<u8>, elements: &[f64]) {
    for &x in elements {
        buf.extend_from_slice(bytemuck::bytes_of(&E::from_f64(x)));
    }
}

/// The outcome of a run from its final state read back in precision E.
pub fn outcome<E: DeviceFloat>(bytes: &[u8], dt: f64, precision: Precision) -> Outcome {
    let v: Vec<f64> = bytemuck::pod_collect_to_vec::<u8, E>(bytes)
        .into_iter()
        .map(E::to_f64)
        .collect();
    let s = RunState::from_fn(|i| v[i]);
    debug_assert_eq!(ix::N, 11);
    Lockstepped {
        signals: std::array::from_fn(|w| {
            std::array::from_fn(|i| {
                let j = w * sig::N + i;
                SignalSummary {
                    first: s.first[j],
                    last: s.last[j],
                    max: s.max[j],
                    min: s.min[j],
                    peak_rate: s.rate[j],
                }
            })
        }),
        events: std::array::from_fn(|w| std::array::from_fn(|e| s.events[w * 4 + e])),
        event_frac: std::array::from_fn(|w| std::array::from_fn(|e| s.event_frac[w * 4 + e])),
        clutch_energy: [s.clutch_energy[0], s.clutch_energy[1]],
        mode_at_up_end: s.mode_at_up_end,
        delta_at_down_end: s.delta_at_down_end,
        non_finite: s.non_finite != 0.0,
        overspeed: s.overspeed != 0.0,
    }
    .outcome(dt, precision)
}
