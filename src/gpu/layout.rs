//! The buffers the host shares with `shaders/drivetrain.wgsl`: the batch's
//! constants ([`RunConsts`], one copy) with each run's own values of the
//! members that vary across the batch ([`Varying`]), each run's state with
//! the accumulators its batch keeps ([`StateLayout`]), and the per-dispatch
//! [`Span`]. All but `Span` are flat arrays of one float type. The shader's
//! `PerRun` and `RunState` structs are generated from these layouts
//! ([`super::specialise`]); the test `tests/it/gpu.rs::wgsl_layouts_match`
//! parses the shader with naga and checks every member's name and offset.

use bytemuck::{Pod, Zeroable};

use crate::integrate::consts::RunConsts;
use crate::integrate::lockstep::{Grid, OWC_LOADED};
use crate::metrics::{
    EXTREME_START, Lockstepped, NOT_SAMPLED, Outcome, Precision, Record, SignalSummary, UNSET,
};
use crate::model::rhs::{FuelLimit, sig};
use crate::model::{Model, ix};

/// One member of a flat device struct: a `real` or an `array<real, len>`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Member {
    pub name: &'static str,
    pub len: usize,
    pub array: bool,
}

const fn scalar(name: &'static str) -> Member {
    Member {
        name,
        len: 1,
        array: false,
    }
}

const fn array(name: &'static str, len: usize) -> Member {
    Member {
        name,
        len,
        array: true,
    }
}

/// The element offset of member `name`.
fn offset(members: &[Member], name: &str) -> usize {
    let mut o = 0;
    for m in members {
        if m.name == name {
            return o;
        }
        o += m.len;
    }
    panic!("no member {name}")
}

/// The layout of one run's state and accumulators for a batch that keeps
/// `record`: the band accumulators (first, last, max, min) only for the kept
/// bands, the rate ones (rate, prev) only for the kept rates, each as a slot
/// list; a batch that keeps no band (or no rate) has no such members at all
/// (a WGSL array needs one element, and an unused slot would cost the
/// kernel's private state two registers in f64).
#[derive(Clone, Debug, PartialEq)]
pub struct StateLayout {
    /// (window, signal) of every band slot.
    pub bands: Vec<(usize, usize)>,
    /// (window, signal) of every rate slot.
    pub rates: Vec<(usize, usize)>,
    members: Vec<Member>,
}

impl StateLayout {
    pub fn of(record: &Record) -> StateLayout {
        let (bands, rates) = (record.bands(), record.rates());
        StateLayout {
            members: Self::layout(bands.len(), rates.len()),
            bands,
            rates,
        }
    }

    /// The members in order. Events are at w·4 + (lock, unlock, engage,
    /// release), −1 while unset (a step index otherwise, with its fraction in
    /// `event_frac`); the end values are [`NOT_SAMPLED`] until sampled; the
    /// flags are 0 or 1. `owc` is the one-way clutch's regime
    /// (`lockstep::OWC_*`), `fuel1` and `fuel2` the engines' fuel limits
    /// ([`FuelLimit::side`]), `kink` the index of the run's next schedule kink.
    pub fn members(&self) -> &[Member] {
        &self.members
    }

    /// The members with `b` band and `r` rate slots (none where 0).
    fn layout(b: usize, r: usize) -> Vec<Member> {
        let mut m = vec![
            array("y", ix::N),
            array("carry", ix::N),
            scalar("mode"),
            scalar("owc"),
            scalar("fuel1"),
            scalar("fuel2"),
            scalar("kink"),
        ];
        if b > 0 {
            m.extend(["first", "last", "max", "min"].map(|n| array(n, b)));
        }
        if r > 0 {
            m.extend(["rate", "prev"].map(|n| array(n, r)));
        }
        m.extend([
            array("events", 8),
            array("event_frac", 8),
            array("clutch_energy", 2),
            scalar("mode_at_up_end"),
            scalar("delta_at_down_end"),
            scalar("non_finite"),
            scalar("overspeed"),
        ]);
        m
    }

    /// Elements per run.
    pub fn elements(&self) -> usize {
        self.members().iter().map(|m| m.len).sum()
    }

    /// The element offset of member `name`.
    pub fn offset(&self, name: &str) -> usize {
        offset(&self.members, name)
    }

    /// The initial state of a run (MODEL.md §5): at rest in the low gear,
    /// m = −1, accumulators unset, the extremes at ∓[`EXTREME_START`].
    pub fn initial(&self, m: &Model) -> Vec<f64> {
        let mut v = vec![0.0; self.elements()];
        let y = self.offset("y");
        v[y..y + ix::N].copy_from_slice(&m.derived.initial_state(&m.params));
        v[self.offset("mode")] = -1.0;
        v[self.offset("owc")] = OWC_LOADED;
        v[self.offset("fuel1")] = FuelLimit::Free.side();
        v[self.offset("fuel2")] = FuelLimit::Free.side();
        let b = self.bands.len();
        if b > 0 {
            let max = self.offset("max");
            v[max..max + b].fill(-EXTREME_START);
            let min = self.offset("min");
            v[min..min + b].fill(EXTREME_START);
        }
        let e = self.offset("events");
        v[e..e + 8].fill(UNSET);
        v[self.offset("mode_at_up_end")] = NOT_SAMPLED;
        v[self.offset("delta_at_down_end")] = NOT_SAMPLED;
        v
    }

    /// The outcome of a run from its final state `v` (responses the batch
    /// does not keep are None).
    pub fn outcome(&self, v: &[f64], grid: &Grid, precision: Precision) -> Outcome {
        let at = |name: &str, i: usize| v[self.offset(name) + i];
        let mut signals = [[SignalSummary::default(); sig::N]; 2];
        for (j, &(w, i)) in self.bands.iter().enumerate() {
            let s = &mut signals[w][i];
            s.first = at("first", j);
            s.last = at("last", j);
            s.max = at("max", j);
            s.min = at("min", j);
        }
        for (j, &(w, i)) in self.rates.iter().enumerate() {
            signals[w][i].peak_rate = at("rate", j);
        }
        Lockstepped {
            signals,
            events: std::array::from_fn(|w| std::array::from_fn(|e| at("events", w * 4 + e))),
            event_frac: std::array::from_fn(|w| {
                std::array::from_fn(|e| at("event_frac", w * 4 + e))
            }),
            clutch_energy: [at("clutch_energy", 0), at("clutch_energy", 1)],
            mode_at_up_end: at("mode_at_up_end", 0),
            delta_at_down_end: at("delta_at_down_end", 0),
            non_finite: at("non_finite", 0) != 0.0,
            overspeed: at("overspeed", 0) != 0.0,
        }
        .outcome(grid.dt, precision, &grid.record)
    }
}

/// [`RunConsts`]'s members (each of its arrays has two elements or more).
pub fn consts_members() -> Vec<Member> {
    let f = RunConsts::<u32>::FIELDS;
    (0..f.len())
        .map(|i| {
            let end = f.get(i + 1).map_or(RunConsts::<u32>::LEN, |n| n.1);
            match end - f[i].1 {
                1 => scalar(f[i].0),
                n => array(f[i].0, n),
            }
        })
        .collect()
}

/// Which members of [`RunConsts`] differ between the runs of a batch: those
/// come per run (`PerRun` in the shader); every other one is the batch's, read
/// from one copy.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Varying(Vec<bool>);

impl Varying {
    /// Every member per run (the most general kernel).
    pub fn all() -> Varying {
        Varying(vec![true; RunConsts::<u32>::FIELDS.len()])
    }

    /// The members whose elements (flat, as `RunConsts::to_array`) are not
    /// bitwise equal in every run.
    pub fn of(runs: &[Vec<f64>]) -> Varying {
        let mut o = 0;
        let flags = consts_members()
            .iter()
            .map(|m| {
                let range = o..o + m.len;
                o += m.len;
                runs.iter().any(|r| {
                    r[range.clone()]
                        .iter()
                        .zip(&runs[0][range.clone()])
                        .any(|(a, b)| a.to_bits() != b.to_bits())
                })
            })
            .collect();
        Varying(flags)
    }

    /// The varying members, in `RunConsts` order.
    pub fn members(&self) -> Vec<Member> {
        consts_members()
            .into_iter()
            .zip(&self.0)
            .filter(|(_, v)| **v)
            .map(|(m, _)| m)
            .collect()
    }

    /// Whether member `name` varies.
    pub fn varies(&self, name: &str) -> bool {
        let i = RunConsts::<u32>::FIELDS
            .iter()
            .position(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("no RunConsts member {name}"));
        self.0[i]
    }

    /// A run's varying elements, in order, from its flat constants (one
    /// unused zero where none varies: a WGSL struct needs a member).
    pub fn pick(&self, consts: &[f64]) -> Vec<f64> {
        let mut out = Vec::new();
        let mut o = 0;
        for (m, &v) in consts_members().iter().zip(&self.0) {
            if v {
                out.extend_from_slice(&consts[o..o + m.len]);
            }
            o += m.len;
        }
        if out.is_empty() {
            out.push(0.0);
        }
        out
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
    assert!(RunConsts::<u32>::LEN == 126);
    assert!(offset_of!(RunConsts<f32>, a1) == 4 * 24);
    assert!(offset_of!(RunConsts<f32>, inv_exp_den) == 4 * 73);
    assert!(offset_of!(RunConsts<f32>, busy) == 4 * 74);
    assert!(offset_of!(RunConsts<f32>, kink_step) == 4 * 78);
    assert!(size_of::<RunConsts<f64>>() == 8 * 126);
};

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

/// A device buffer image read back as f64.
pub fn read<E: DeviceFloat>(bytes: &[u8]) -> Vec<f64> {
    bytemuck::pod_collect_to_vec::<u8, E>(bytes)
        .into_iter()
        .map(E::to_f64)
        .collect()
}
