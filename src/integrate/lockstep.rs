//! The lockstep integrator: classical RK4 on the fixed grid t_k = k·dt over
//! groups of W lanes (runs) in lane packs, with the clutch switches of
//! MODEL.md §8 located inside the step and the in-run accumulators of §9
//! updated as it goes. No trajectory is stored and nothing is allocated inside
//! the step loop.
//!
//! Every step first goes whole, in the held mode. Where no lane of the group
//! crossed a guard or has a schedule kink inside the step (nearly every step)
//! that is the step. Otherwise the group takes the step in passes (`passes`):
//! per lane, the crossing is located on the step's dense output, the step is
//! redone to it in the old mode, the switch applied there, and the rest of the
//! step taken in the new mode, so every lane still ends the step on t_(k+1).
//!
//! This is the CPU twin of `shaders/drivetrain.wgsl`: one lane here is one
//! invocation there, statement by statement, with `select` for every branch.
//! Batches live in flat arrays of groups (array-of-structures-of-packs), one
//! group per rayon task; a group runs any span of steps (`advance`) so the time
//! span can be chunked like the GPU's dispatches.

use rayon::prelude::*;
// Loops over the 12 states and 11 signals are unrolled by `seq!`: left as loops,
// LLVM vectorises them across the state index (gathers and scatters over the
// packs) instead of across the lanes.
use seq_macro::seq;

use super::consts::{KINKS, RunConsts};
use super::lanes::{Element, Mask, Pack, store};
use crate::metrics::{
    EXTREME_START, EventMetric, Lockstepped, NOT_SAMPLED, Outcome, Precision, Record,
    SignalSummary, UNSET, windows_of,
};
use crate::model::rhs::{FuelLimit, sig};
use crate::model::{Model, ix};

/// Per-lane constants, precomputed in f64 on the host and rounded once.
type Consts<E, const W: usize> = RunConsts<Pack<E, W>>;

/// The 12 continuous states and the discrete ones: the clutch mode
/// m ∈ {−1, 0, 1}, the one-way clutch's regime, the fuel limits.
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
    /// The one-way clutch's regime: [`OWC_FREE`], [`OWC_LOADED`] or
    /// [`OWC_SEPARATING`] (MODEL.md §8), held through every stage like m.
    owc: Pack<E, W>,
    /// Each engine's fuel limit (MODEL.md §6a): −1 clamped at 0, 0 free,
    /// +1 clamped at `engine.fuel_max`, ±2 sliding along them
    /// ([`FuelLimit::side`]), held like m.
    fuel: [Pack<E, W>; 2],
    /// The index of the lane's next schedule kink in its constants' kink
    /// list, and that kink's step index and fraction (see `RunConsts`).
    kink: Pack<E, W>,
    next_kink: Pack<E, W>,
    next_kink_frac: Pack<E, W>,
}

/// The controls of MODEL.md §6 at one time.
#[derive(Clone, Copy)]
struct Controls<E, const W: usize> {
    fuel1: Pack<E, W>,
    fuel2: Pack<E, W>,
    /// dFue_k/dt (right-sided at a ramp's ends), for the governor's sliding
    /// mode (MODEL.md §6a).
    fuel_rate: [Pack<E, W>; 2],
    pressure: Pack<E, W>,
    theta1: Pack<E, W>,
    theta2: Pack<E, W>,
}

/// The in-run accumulators of §9 and §10 for one group.
#[derive(Clone, Copy, Debug)]
struct Accumulators<E: Element, const W: usize> {
    first: [[Pack<E, W>; sig::N]; 2],
    last: [[Pack<E, W>; sig::N]; 2],
    max: [[Pack<E, W>; sig::N]; 2],
    min: [[Pack<E, W>; sig::N]; 2],
    rate: [[Pack<E, W>; sig::N]; 2],
    /// The previous sample, plus the jumps at the switches since (§9).
    prev: [Pack<E, W>; sig::N],
    /// lock, unlock, engage, release: the first located time (k + φ)·dt in
    /// the window at which each happened, as the step index k (a whole
    /// number, exact in f32 to 2²⁴ steps; UNSET if none) and the fraction φ.
    events: [[Pack<E, W>; 4]; 2],
    event_frac: [[Pack<E, W>; 4]; 2],
    clutch_energy: [Pack<E, W>; 2],
    non_finite: Mask<E, W>,
    overspeed: Mask<E, W>,
    mode_at_up_end: Pack<E, W>,
    delta_at_down_end: Pack<E, W>,
}

#[derive(Clone, Copy, Debug)]
struct Group<E: Element, const W: usize> {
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
    /// What the batch keeps of the windows' signals (every response unless
    /// [`Grid::recording`] says less).
    pub record: Record,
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
            record: Record::all(),
        };
        for (run, m) in models.iter().enumerate() {
            let p = &m.params;
            let what = if let Some(key) = p.grid_differs(p0) {
                key
            } else if windows_of(p) != grid.windows {
                "windows"
            } else {
                continue;
            };
            return Err(GridMismatch { run, what });
        }
        Ok(grid)
    }

    /// The grid keeping only what `record` names of the windows' signals.
    pub fn recording(self, record: Record) -> Grid {
        Grid { record, ..self }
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

// The seq! loops below count to 12 over the states and 11 over the signals.
const _: () = assert!(
    ix::N == 12 && sig::N == 11,
    "the seq! loops below count to 12 (states) and 11 (signals)"
);

/// A batch of runs advanced together, in precision E with W lanes per group.
struct Lockstep<E: Element, const W: usize> {
    groups: Vec<Group<E, W>>,
    runs: usize,
    grid: Grid,
    /// Steps taken so far.
    k: usize,
}

impl<E: Element, const W: usize> Lockstep<E, W> {
    /// Sets every run at its initial state (MODEL.md §5), to keep what
    /// `record` names.
    fn recording(models: &[Model], record: Record) -> Result<Self, GridMismatch> {
        let grid = Grid::of(models)?.recording(record);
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
}

/// A batch of runs on the lockstep integrator, advanced span by span: what
/// [`batch`] returns, whatever its precision and lanes per group.
pub trait Batch: Send {
    /// The steps taken so far and the number of steps of the whole span.
    fn progress(&self) -> (usize, usize);
    /// Advances every run by up to `steps` steps (not past t_end), in
    /// parallel over groups.
    fn advance(&mut self, steps: usize);
    /// Runs to t_end and reduces every run to its outcome, in run order.
    fn finish(self: Box<Self>) -> Vec<Outcome>;
}

impl<E: Element, const W: usize> Batch for Lockstep<E, W> {
    fn progress(&self) -> (usize, usize) {
        (self.k, self.grid.steps)
    }

    fn advance(&mut self, steps: usize) {
        let (k0, k1) = (self.k, (self.k + steps).min(self.grid.steps));
        let grid = self.grid;
        self.groups
            .par_iter_mut()
            .for_each(|g| dispatch::advance(g, &grid, k0, k1));
        self.k = k1;
    }

    fn finish(mut self: Box<Self>) -> Vec<Outcome> {
        let rest = self.grid.steps - self.k;
        self.advance(rest);
        let grid = self.grid;
        let mut out = Vec::with_capacity(self.runs);
        for g in &mut self.groups {
            g.final_sample(&grid);
            for lane in 0..W {
                if out.len() < self.runs {
                    out.push(g.outcome(lane, &grid));
                }
            }
        }
        out
    }
}

/// Sets every run at its initial state (MODEL.md §5) in one batch, to keep
/// what `record` names, in groups of [`Isa::lanes`] for the instruction set
/// the integrator uses here ([`vector_isa`]): one vector register of the
/// precision's values per pack.
///
/// Not generic, so that callers outside this crate (tests, benches) link the
/// instances compiled here instead of compiling the integrator again. Lanes
/// are independent, so every width gives every run the same bits.
pub fn batch(
    models: &[Model],
    precision: Precision,
    record: Record,
) -> Result<Box<dyn Batch>, GridMismatch> {
    /// The baseline's lanes ([`Isa::lanes`]), as constants.
    const BASELINE_F32: usize = if cfg!(target_arch = "x86_64") { 1 } else { 4 };
    const BASELINE_F64: usize = if cfg!(target_arch = "x86_64") { 1 } else { 2 };
    Ok(match (precision, vector_isa().lanes(precision)) {
        #[cfg(target_arch = "x86_64")]
        (Precision::F32, 16) => Box::new(Lockstep::<f32, 16>::recording(models, record)?),
        #[cfg(target_arch = "x86_64")]
        (Precision::F32, 8) => Box::new(Lockstep::<f32, 8>::recording(models, record)?),
        (Precision::F32, _) => Box::new(Lockstep::<f32, BASELINE_F32>::recording(models, record)?),
        #[cfg(target_arch = "x86_64")]
        (Precision::F64, 8) => Box::new(Lockstep::<f64, 8>::recording(models, record)?),
        #[cfg(target_arch = "x86_64")]
        (Precision::F64, 4) => Box::new(Lockstep::<f64, 4>::recording(models, record)?),
        (Precision::F64, _) => Box::new(Lockstep::<f64, BASELINE_F64>::recording(models, record)?),
    })
}

/// Runs every model to t_end in one batch ([`batch`]).
pub fn run(models: &[Model], precision: Precision) -> Result<Vec<Outcome>, GridMismatch> {
    run_recording(models, precision, Record::all())
}

/// [`run`], keeping only what `record` names (the other responses are None).
pub fn run_recording(
    models: &[Model],
    precision: Precision,
    record: Record,
) -> Result<Vec<Outcome>, GridMismatch> {
    Ok(batch(models, precision, record)?.finish())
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
        // The general step, whatever the regime: the same bits as the
        // step loop's short forms (`dispatch::advance`).
        let flat = g.flat(P::from_f64(k as f64));
        let signals = g.step::<false>(&grid, k, &mut sched, flat);
        trace(k, &signals.map(|s| s.0[0].to_f64()));
    }
    let signals = g.final_sample(&grid);
    trace(grid.steps, &signals.map(|s| s.0[0].to_f64()));
    g.outcome(0, &grid)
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

    /// The instruction set `name` names ([`Isa::name`]).
    pub fn parse(name: &str) -> Option<Isa> {
        [Isa::Avx512, Isa::Avx2, Isa::Baseline]
            .into_iter()
            .find(|i| i.name() == name)
    }

    /// The width of its vector registers in bytes (16 for the baseline:
    /// SSE2's, and NEON's on other processors).
    pub fn register_bytes(self) -> usize {
        match self {
            Isa::Avx512 => 64,
            Isa::Avx2 => 32,
            Isa::Baseline => 16,
        }
    }

    /// Lanes per group in `precision`: one vector register of its values
    /// (AVX-512: 16 f32, 8 f64; AVX2: 8 and 4). Measured with `bench
    /// --backend cpu --runs 4096` at dt = 1 ms: on the 2-core AVX-512 Xeon,
    /// 886 runs/s in f32 in groups of 16 against 665 in groups of 8; on the
    /// 2-core AVX2 EPYC, 951 against 687 in f32 (groups of 8 against 16,
    /// where each pack took two registers and spilled) and 426 against 438
    /// in f64 (4 against 8, even).
    ///
    /// The x86_64 baseline (SSE2) takes one lane: it has no fused
    /// multiply-add, so every `mul_add` is a software fma call per lane
    /// whatever the group: on the EPYC under `SHIFTSWEEP_ISA=baseline`, 44
    /// f32 runs/s in groups of 1 against 37 in groups of 4 (AVX2: 558–1,039),
    /// and SSE2-wide groups would cost two more compiled instances of the
    /// step loop. Elsewhere (NEON has FMA) it fills its 16-byte register.
    pub fn lanes(self, precision: Precision) -> usize {
        let bytes = match precision {
            Precision::F32 => 4,
            Precision::F64 => 8,
        };
        match self {
            Isa::Baseline if cfg!(target_arch = "x86_64") => 1,
            _ => self.register_bytes() / bytes,
        }
    }
}

/// The environment variable that caps the instruction set the lockstep
/// integrator uses (`avx512`, `avx2` or `baseline`), to compare them on one
/// machine; one the processor lacks is not taken.
pub const ISA_ENV: &str = "SHIFTSWEEP_ISA";

/// An [`ISA_ENV`] value that names no instruction set.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{ISA_ENV}={value:?} names no instruction set: expected avx512, avx2 or baseline")]
pub struct UnknownIsa {
    pub value: String,
}

/// The cap [`ISA_ENV`] sets: none where it is unset or empty.
pub fn isa_cap() -> Result<Option<Isa>, UnknownIsa> {
    match std::env::var(ISA_ENV) {
        Ok(v) if !v.is_empty() => Isa::parse(&v).map(Some).ok_or(UnknownIsa { value: v }),
        Ok(_) | Err(std::env::VarError::NotPresent) => Ok(None),
        Err(std::env::VarError::NotUnicode(v)) => Err(UnknownIsa {
            value: v.to_string_lossy().into_owned(),
        }),
    }
}

/// The vector instruction set the lockstep integrator uses on this
/// processor: the widest it has, no wider than [`ISA_ENV`] allows.
pub fn vector_isa() -> Isa {
    dispatch::isa()
}

/// Runtime choice of the widest vector instructions the processor has: the same
/// generic step loop compiled for AVX-512, AVX2+FMA and the baseline, each at
/// the lanes that fill its register ([`Isa::lanes`]). No floating-point
/// contraction happens in any of them; the products the loop writes as
/// `mul_add` are fused in all three (a vector FMA, or the correctly
/// rounded software fma in the baseline), and lanes are independent, so all
/// three give the same bits.
mod dispatch {
    use super::{Controls, Element, Grid, Group, Isa, Mask, OnPass, P, Regime, Sub, ix};

    /// The instruction set `advance` picks on this processor (detected
    /// once, capped by [`super::ISA_ENV`]). The command line refuses an
    /// unknown cap before any work ([`super::isa_cap`]); a library caller
    /// that set one is warned once and gets no cap.
    pub(super) fn isa() -> Isa {
        static ISA: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *ISA.get_or_init(|| {
            let cap = super::isa_cap()
                .unwrap_or_else(|e| {
                    eprintln!("warning: {e}; using the widest the processor has");
                    None
                })
                .unwrap_or(Isa::Avx512);
            let widest = detected();
            if cap.register_bytes() < widest.register_bytes() {
                cap
            } else {
                widest
            }
        })
    }

    /// The widest instruction set the processor has.
    fn detected() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512dq")
                && std::arch::is_x86_feature_detected!("avx512vl")
            {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Isa::Avx2;
            }
        }
        Isa::Baseline
    }

    /// `$call` on module `$m`: the build of the instruction set whose
    /// register a pack of W values of E fills (64 bytes: AVX-512, 32:
    /// AVX2, the rest, one lane on x86_64 as for `simulate` and NEON's 16
    /// bytes elsewhere: the baseline), in E's precision. The `const`
    /// conditions are decided when the function is instantiated (written
    /// inline, so that the compiler does not even instantiate the branches
    /// not taken), so each width and precision compiles one variant.
    macro_rules! pick {
        ($e:ty, $w:expr, |$m:ident| $call:expr) => {{
            #[cfg(target_arch = "x86_64")]
            {
                if const { $w * size_of::<$e>() == 64 } {
                    if const { size_of::<$e>() == 4 } {
                        use avx512_f32 as $m;
                        // SAFETY: the step loop runs 64-byte packs only
                        // where `isa` found AVX-512 (`advance`).
                        return unsafe { $call };
                    }
                    use avx512_f64 as $m;
                    // SAFETY: as above.
                    return unsafe { $call };
                }
                if const { $w * size_of::<$e>() == 32 } {
                    if const { size_of::<$e>() == 4 } {
                        use avx2_f32 as $m;
                        // SAFETY: 32-byte packs only where `isa` found
                        // AVX2 and FMA (AVX-512 machines have both).
                        return unsafe { $call };
                    }
                    use avx2_f64 as $m;
                    // SAFETY: as above.
                    return unsafe { $call };
                }
            }
            use baseline as $m;
            // SAFETY: the baseline build needs no feature.
            unsafe { $call }
        }};
    }

    /// Steps k0..k1 of a group, in the build its packs fill ([`pick`]).
    pub(super) fn advance<E: Element, const W: usize>(
        g: &mut Group<E, W>,
        grid: &Grid,
        k0: usize,
        k1: usize,
    ) {
        #[cfg(target_arch = "x86_64")]
        {
            if const { W * size_of::<E>() == 64 } {
                assert_eq!(isa(), Isa::Avx512, "a 64-byte pack needs AVX-512");
            }
            if const { W * size_of::<E>() == 32 } {
                assert_ne!(isa(), Isa::Baseline, "a 32-byte pack needs AVX2");
            }
        }
        pick!(E, W, |m| m::advance(g, grid, k0, k1))
    }

    /// [`Group::passes`], out of line (the fast path stays small) but
    /// compiled for the instruction set of the step loop that calls it.
    #[inline(always)]
    pub(super) fn passes<E: Element, const W: usize>(
        g: &mut Group<E, W>,
        grid: &Grid,
        k: usize,
        u0: &mut Controls<E, W>,
        first: Sub<E, W>,
    ) {
        pick!(E, W, |m| m::passes(g, grid, k, u0, first))
    }

    /// A pass's RK4 (sub)step, with controls, in a function of its own
    /// for the passes (the step loop inlines its own), in the passes'
    /// build: see `build!` for why.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn pass_rk4<E: Element, const W: usize>(
        g: &Group<E, W>,
        kf: P<E, W>,
        phi: P<E, W>,
        stop: P<E, W>,
        dt: P<E, W>,
        y: &[P<E, W>; ix::N],
        r: &Regime<E, W>,
        u0: &Controls<E, W>,
    ) -> Sub<E, W> {
        pick!(E, W, |m| m::pass_rk4(g, kf, phi, stop, dt, y, r, u0))
    }

    /// [`illinois`] on a pass's dense output, in a function of its own in
    /// the passes' build.
    #[inline(always)]
    pub(super) fn locate<E: Element, const W: usize>(
        on: &OnPass<'_, E, W>,
        g_start: P<E, W>,
        g_end: P<E, W>,
        strict: Mask<E, W>,
    ) -> P<E, W> {
        pick!(E, W, |m| m::locate(on, g_start, g_end, strict))
    }

    /// Module `$name`: the step loop (`Group::advance`) and, out of line,
    /// the event passes and two pieces of them, compiled under the target
    /// features given. Unsafe to call where the processor lacks them.
    ///
    /// For the build's sake: the compiler gives each module's instances a
    /// codegen unit of their own (in one module, the vector builds were
    /// compiled one after another on one core), and its loop passes cost
    /// about the square of a function's size (every pack operation is a
    /// W-trip loop, each unrolled by a pass over the whole function). LLVM's
    /// time trace on the 2-core EPYC: the four vector builds of the passes,
    /// with their RK4 and Illinois inlined, took 735 of the library's
    /// ~1,000 s.
    macro_rules! build {
        ($(#[$cfg:meta])* $name:ident, short_forms: $short:literal $(, $features:literal)?) => {
            $(#[$cfg])*
            mod $name {
                use super::super::{ix, illinois, Controls, Element, Grid, Group, Mask, OnPass, P, Regime, Sub};

                $(#[target_feature(enable = $features)])?
                pub(in super::super) unsafe fn advance<E: Element, const W: usize>(
                    g: &mut Group<E, W>,
                    grid: &Grid,
                    k0: usize,
                    k1: usize,
                ) {
                    let mut u = g.controls(k0);
                    for k in k0..k1 {
                        // Each kind of step a body of its own, out of line
                        // (one function holding them all grew past what
                        // LLVM vectorises, and its rotor went scalar): a
                        // step flat in every lane, without the controls'
                        // evaluation and the merges that choose between
                        // them and the start's, and one whose fuel commands
                        // are free in every lane, without the governor's
                        // limits. Same bits as the general step. The
                        // 16-lane f32 build takes the general step alone:
                        // its short forms held a gather (`tests/it/codegen.rs`).
                        let flat = g.flat(P::from_f64(k as f64));
                        // SAFETY: this module's features, as for the caller.
                        unsafe {
                            match ($short && g.free(), flat) {
                                (true, true) => step::<E, W, true, true>(g, grid, k, &mut u),
                                (true, false) => step::<E, W, true, false>(g, grid, k, &mut u),
                                (false, _) => step::<E, W, false, false>(g, grid, k, &mut u),
                            }
                        }
                    }
                }

                $(#[target_feature(enable = $features)])?
                #[inline(never)]
                unsafe fn step<E: Element, const W: usize, const FREE: bool, const FLAT: bool>(
                    g: &mut Group<E, W>,
                    grid: &Grid,
                    k: usize,
                    u: &mut Controls<E, W>,
                ) {
                    g.step::<FREE>(grid, k, u, FLAT);
                }

                $(#[target_feature(enable = $features)])?
                #[inline(never)]
                pub(in super::super) unsafe fn passes<E: Element, const W: usize>(
                    g: &mut Group<E, W>,
                    grid: &Grid,
                    k: usize,
                    u0: &mut Controls<E, W>,
                    first: Sub<E, W>,
                ) {
                    g.passes(grid, k, u0, first)
                }

                $(#[target_feature(enable = $features)])?
                #[inline(never)]
                #[allow(clippy::too_many_arguments)]
                pub(in super::super) unsafe fn pass_rk4<E: Element, const W: usize>(
                    g: &Group<E, W>,
                    kf: P<E, W>,
                    phi: P<E, W>,
                    stop: P<E, W>,
                    dt: P<E, W>,
                    y: &[P<E, W>; ix::N],
                    r: &Regime<E, W>,
                    u0: &Controls<E, W>,
                ) -> Sub<E, W> {
                    let (f1, signals) = g.rhs::<false>(u0, y, r);
                    g.rk4::<false>(kf, phi, stop, dt, y, &g.s.carry, r, u0, (&f1, &signals), false)
                }

                $(#[target_feature(enable = $features)])?
                #[inline(never)]
                pub(in super::super) unsafe fn locate<E: Element, const W: usize>(
                    on: &OnPass<'_, E, W>,
                    g_start: P<E, W>,
                    g_end: P<E, W>,
                    strict: Mask<E, W>,
                ) -> P<E, W> {
                    illinois(on, g_start, g_end, strict)
                }
            }
        };
    }

    build!(baseline, short_forms: true);
    build!(
        #[cfg(target_arch = "x86_64")]
        avx512_f32,
        short_forms: false,
        "avx512f,avx512dq,avx512vl,avx2,avx,fma"
    );
    build!(
        #[cfg(target_arch = "x86_64")]
        avx512_f64,
        short_forms: true,
        "avx512f,avx512dq,avx512vl,avx2,avx,fma"
    );
    build!(
        #[cfg(target_arch = "x86_64")]
        avx2_f32,
        short_forms: true,
        "avx2,avx,fma"
    );
    build!(
        #[cfg(target_arch = "x86_64")]
        avx2_f64,
        short_forms: true,
        "avx2,avx,fma"
    );
}

type P<E, const W: usize> = Pack<E, W>;

/// Passes per step. Each pass integrates from where the last one stopped to the
/// next schedule kink or the step end, and ends early at a located event; the
/// last pass always runs to the step end with no kink stop and applies any
/// switch still found there at that end (the first-order rule of old). Six
/// passes cover a clutch event, a kink and both engines' fuel limits reached
/// and left in one step (the two engines' guards cross within rounding of
/// each other where their schedules coincide); a sixth switch inside one
/// step is the only case left to the step end.
pub const PASSES: usize = 6;
/// Illinois iterations per located switch: the bracket [0, 1] of a pass
/// shrinks superlinearly, and ten iterations bring a guard that is nearly
/// linear over a step to the rounding of its evaluation.
pub const LOCATE_ITERATIONS: usize = 10;

/// The switching functions of MODEL.md §8 over one pass, each positive inside
/// the regime the pass started in and ≤ 0 (for the stuck clutch: < 0) where
/// that regime ends:
/// 0. friction clutch: m·ω_R2 while slipping (lock or reversal), μ_s·N − |λ|
///    while stuck (unlock);
/// 1. one-way clutch: loaded, its torque −(k_o δ + k_o3 δ³) − c_o ω_R1
///    (separate); separating, −δ (release); free, ω_R1 (engage);
/// 2. one-way clutch separating: minus its torque (reload); elsewhere none;
/// 3. engine 1's fuel command and 4. engine 2's (MODEL.md §6a), raw =
///    Fue_k + k_p·e + k_i·z: free, min(fuel_max − raw, raw) (a limit
///    reached); clamped at the maximum, raw − fuel_max; at 0, −raw (back
///    inside); sliding on a limit, min(−s·D0, s·(D0 + k_i·e)) (the slide
///    ends, either way).
pub const GUARDS: usize = 5;

/// The one-way clutch's regimes (MODEL.md §8) as lane values: free (δ = 0,
/// no torque, δ' = 0), loaded (τ_o = −(k_o δ + k_o3 δ³) − c_o ω_R1,
/// δ' = ω_R1), separating (δ < 0, no torque, δ' = ω_R1).
pub const OWC_FREE: f64 = 0.0;
pub const OWC_LOADED: f64 = 1.0;
pub const OWC_SEPARATING: f64 = 2.0;

/// What a pass starts from, per lane: the regimes its guards belong to.
#[derive(Clone, Copy)]
struct Regime<E, const W: usize> {
    mode: P<E, W>,
    owc: P<E, W>,
    fuel: [P<E, W>; 2],
    /// What the governor reads of the fuel limits, worked out once per pass
    /// rather than at every stage.
    held: Held<E, W>,
}

/// The fuel limits as the governor's right-hand side uses them (see
/// [`Group::governor`]); 0/1 factors, not masks, for its blends.
#[derive(Clone, Copy)]
struct Held<E, const W: usize> {
    /// 1 where a command is sliding along its limit.
    sliding: [P<E, W>; 2],
    /// The first sliding command's side (engine 1's where both slide).
    s: P<E, W>,
    /// 1 where either command slides.
    any_sliding: P<E, W>,
    /// Both commands' side where they are clamped on the same one, else 0.
    both: P<E, W>,
    /// 1 where a command is free.
    free: [P<E, W>; 2],
    /// The limit a clamped command holds (0 where free or at 0).
    cap: [P<E, W>; 2],
}

/// One RK4 (sub)step from fraction φ to `stop` of step k.
#[derive(Clone, Copy)]
struct Sub<E, const W: usize> {
    y: [P<E, W>; ix::N],
    carry: [P<E, W>; ix::N],
    /// The controls at the end.
    u1: Controls<E, W>,
    /// ∫ μ_d·N·|ω_R2| dt over the (sub)step where m ≠ 0 (MODEL.md §9).
    energy: P<E, W>,
}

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
            s: State {
                y,
                carry: [Pack::default(); ix::N],
                mode: Pack::from_f64(-1.0),
                owc: Pack::from_f64(OWC_LOADED),
                fuel: [Pack::from_f64(FuelLimit::Free.side()); 2],
                kink: Pack::default(),
                next_kink: c.kink_step[0],
                next_kink_frac: c.kink_frac[0],
            },
            c,
            acc: Accumulators {
                first: zero,
                last: zero,
                max: [[Pack::splat(E::from_f64(-EXTREME_START)); sig::N]; 2],
                min: [[Pack::splat(E::from_f64(EXTREME_START)); sig::N]; 2],
                rate: zero,
                prev: [Pack::default(); sig::N],
                events: [[unset; 4]; 2],
                event_frac: [[Pack::default(); 4]; 2],
                clutch_energy: [Pack::default(); 2],
                non_finite: Mask::splat(false),
                overspeed: Mask::splat(false),
                mode_at_up_end: not_sampled,
                delta_at_down_end: not_sampled,
            },
        }
    }

    /// ramp(t; t0, d) = clamp((t − t0)/d, 0, 1) for ramp `i` at t = (k + φ)·dt,
    /// with 1/d precomputed: t − t0 = ((k − n0) + φ)·dt − f0, exact in f32 up
    /// to the last roundings (k − n0 is a whole number).
    #[inline(always)]
    fn ramp(&self, kf: P<E, W>, phi: P<E, W>, i: usize, inv_d: P<E, W>) -> P<E, W> {
        let c = &self.c;
        let since = ((kf - c.start_step[i]) + phi).mul_add(c.dt, -c.start_frac[i]);
        (since * inv_d).clamp(P::from_f64(0.0), P::from_f64(1.0))
    }

    /// d/dt ramp(t; t0, d) for ramp `i` at t = (k + φ)·dt: 1/d on [t0, t0 + d),
    /// else 0.
    #[inline(always)]
    fn ramp_rate(&self, kf: P<E, W>, phi: P<E, W>, i: usize, inv_d: P<E, W>) -> P<E, W> {
        let c = &self.c;
        let since = ((kf - c.start_step[i]) + phi).mul_add(c.dt, -c.start_frac[i]);
        let s = since * inv_d;
        let on = s.ge(P::from_f64(0.0)) & s.lt(P::from_f64(1.0));
        // inv_d·[on], not a choice between inv_d's pack and 0, which was
        // compiled as a gather of lane pointers (`tests/it/codegen.rs`).
        inv_d * P::select(on, P::from_f64(1.0), P::from_f64(0.0))
    }

    /// dFue_k/dt = step·[ramp'(t; up) − ramp'(t; down)].
    #[inline(always)]
    fn fuel_rate(&self, kf: P<E, W>, phi: P<E, W>, up: usize, down: usize) -> P<E, W> {
        let c = &self.c;
        c.fuel_step
            * (self.ramp_rate(kf, phi, up, c.inv_dur[0])
                - self.ramp_rate(kf, phi, down, c.inv_dur[3]))
    }

    /// MODEL.md §6 at t = (k + φ)·dt, k whole and φ ∈ [0, 1].
    #[inline(always)]
    fn controls_at(&self, kf: P<E, W>, phi: P<E, W>) -> Controls<E, W> {
        let c = &self.c;
        let zero = P::from_f64(0.0);
        // exp_ramp(t; t0, d, κ) = (1 − e^(−κ s))/(1 − e^(−κ)), s = ramp; linear where κ = 0.
        let s = self.ramp(kf, phi, 2, c.inv_dur[1]);
        let curved = (P::from_f64(1.0) - (-c.kappa * s).exp()) * c.inv_exp_den;
        let rise = P::select(c.kappa.gt(zero), curved, s);
        let pressure = c.pressure_max * (rise - self.ramp(kf, phi, 7, c.inv_dur[3])).max(zero);
        Controls {
            fuel1: self.blend(kf, phi, c.fuel_low, c.fuel_step, 0, 0, 5),
            fuel2: self.blend(kf, phi, c.fuel_low, c.fuel_step, 0, 1, 6),
            fuel_rate: [self.fuel_rate(kf, phi, 0, 5), self.fuel_rate(kf, phi, 1, 6)],
            pressure,
            theta1: self.blend(kf, phi, c.theta_low, c.theta_step, 2, 3, 8),
            theta2: self.blend(kf, phi, c.theta_low, c.theta_step, 2, 4, 9),
        }
    }

    /// The clutch's normal capacity N = max(0, A_p·p − F_ret)·r_e·n at
    /// pressure p: evaluated where used rather than held with the controls,
    /// so that the kernel's controls take one register less through a step.
    #[inline(always)]
    fn normal(&self, pressure: P<E, W>) -> P<E, W> {
        let c = &self.c;
        c.piston_area
            .mul_add(pressure, -c.return_force)
            .max(P::from_f64(0.0))
            * c.radius_faces
    }

    /// low + step·[ramp(t; up) − ramp(t; down)]: the fuel and pitch schedules of §6.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn blend(
        &self,
        kf: P<E, W>,
        phi: P<E, W>,
        low: P<E, W>,
        step: P<E, W>,
        up_duration: usize,
        up: usize,
        down: usize,
    ) -> P<E, W> {
        let c = &self.c;
        step.mul_add(
            self.ramp(kf, phi, up, c.inv_dur[up_duration]) - self.ramp(kf, phi, down, c.inv_dur[3]),
            low,
        )
    }

    #[inline(always)]
    fn controls(&self, k: usize) -> Controls<E, W> {
        self.controls_at(P::from_f64(k as f64), P::from_f64(0.0))
    }

    /// The torques on the planetary apart from the clutch: T_in, T_out, τ_o and
    /// Q0 = (T_in + a1[0]·τ_o, −T_out + a1[1]·τ_o), plus ω_R1, ω_R2 and δ', in
    /// the one-way clutch's regime `owc`.
    #[inline(always)]
    fn planetary(&self, y: &[P<E, W>; ix::N], owc: P<E, W>) -> Planetary<E, W> {
        let c = &self.c;
        let zero = P::from_f64(0.0);
        let t_in = c
            .k_in
            .mul_add(y[ix::PHI_IN], c.c_in * (y[ix::OMEGA_E] - y[ix::OMEGA_S]));
        let mast_in = y[ix::OMEGA_C] * c.inv_ip;
        // ω_C/i_p − ω_Mk fused (the kernel's fma), not mast_in − ω_Mk.
        let t_m1 = c.k_m.mul_add(
            y[ix::PHI1],
            c.c_m * y[ix::OMEGA_C].mul_add(c.inv_ip, -y[ix::OMEGA_M1]),
        );
        let t_m2 = c.k_m.mul_add(
            y[ix::PHI2],
            c.c_m * y[ix::OMEGA_C].mul_add(c.inv_ip, -y[ix::OMEGA_M2]),
        );
        let t_out = (t_m1 + t_m2) * c.inv_ip;
        let omega_r1 = c.a1[0].mul_add(y[ix::OMEGA_S], c.a1[1] * y[ix::OMEGA_C]);
        let omega_r2 = c.a2[0].mul_add(y[ix::OMEGA_S], c.a2[1] * y[ix::OMEGA_C]);
        let delta = y[ix::DELTA];
        // δ' = ω_R1 unless free; τ_o = −(k_o δ + k_o3 δ³) − c_o ω_R1 where
        // loaded (≥ 0 there: the regime ends where it reaches 0), else 0.
        let delta_rate = P::select(owc.eq(P::from_f64(OWC_FREE)), zero, omega_r1);
        let spring = (c.k_o3 * delta * delta).mul_add(delta, c.k_o * delta);
        let owc_raw = (-c.c_o).mul_add(omega_r1, -spring);
        let tau_o = P::select(owc.eq(P::from_f64(OWC_LOADED)), owc_raw, zero);
        Planetary {
            t_in,
            t_m: [t_m1, t_m2],
            t_out,
            mast_in,
            omega_r1,
            omega_r2,
            delta_rate,
            owc_raw,
            tau_o,
            q0: [c.a1[0].mul_add(tau_o, t_in), c.a1[1].mul_add(tau_o, -t_out)],
        }
    }

    /// λ = −(a2ᵀM⁻¹Q0)/(a2ᵀM⁻¹a2): the friction torque holding ring R2 at rest.
    #[inline(always)]
    fn lambda(&self, q0: &[P<E, W>; 2]) -> P<E, W> {
        let c = &self.c;
        -c.minv_a2[0].mul_add(q0[0], c.minv_a2[1] * q0[1]) * c.inv_a2_minv_a2
    }

    /// §3: thrust and torque of one rotor at pitch θ and speed ω. u solves
    /// a·u² + b·u + c = 0 (a = 2ρA, b = KωR²/2 − a·v_c, c = −Kθω²R³/3);
    /// T = K(θω²R³/3 − uωR²/2); Q = K(θuωR³/3 − u²R²/2) + K_d·ω²R⁴/4.
    #[inline(always)]
    fn rotor(&self, theta: P<E, W>, om: P<E, W>) -> (P<E, W>, P<E, W>) {
        let c = &self.c;
        let b = c.k_r2_half.mul_add(om, -c.aero_a_vc);
        let minus_c = c.k_r3_third * theta * om * om;
        let disc = b.mul_add(b, c.aero_4a * minus_c).max(P::from_f64(0.0));
        let inflow = (disc.sqrt() - b) * c.aero_inv_2a;
        let thrust = (-c.k_r2_half * inflow).mul_add(om, minus_c);
        let torque = (c.kd_r4_quarter * om).mul_add(
            om,
            (c.k_r3_third * theta * inflow).mul_add(om, -(c.k_r2_half * inflow * inflow)),
        );
        (thrust, torque)
    }

    /// MODEL.md §6a at controls u, state y (w = Ωe/Ω_e0, Ωe' =
    /// `omega_e_rate`) in the regimes `r`: e = 1 − w, raw_k = Fue_k + k_p·e +
    /// k_i·z, the commands clamped by the held limits, D0_k = dFue_k/dt −
    /// k_p·Ωe'/Ω_e0, and z' by conditional integration: e, but 0 while both
    /// commands are clamped on the side e pushes them to, and between 0 and
    /// e the −D0_k/k_i that holds a sliding command at its limit
    /// (`model::rhs::FuelLimit`). With k_p = k_i = 0 the raw commands are
    /// Fue_k bit for bit (0·x + Fue_k is exact).
    #[inline(always)]
    fn governor<const FREE: bool>(
        &self,
        u: &Controls<E, W>,
        y: &[P<E, W>; ix::N],
        w: P<E, W>,
        omega_e_rate: P<E, W>,
        r: &Regime<E, W>,
    ) -> Governor<E, W> {
        let c = &self.c;
        let zero = P::from_f64(0.0);
        let one = P::from_f64(1.0);
        // 1 − w is exact near w = 1 (Sterbenz), where the governor works.
        let e = one - w;
        let raw = [
            c.ki.mul_add(y[ix::Z], c.kp.mul_add(e, u.fuel1)),
            c.ki.mul_add(y[ix::Z], c.kp.mul_add(e, u.fuel2)),
        ];
        if FREE {
            // Both commands free in every lane ([`Group::free`]): the
            // blends below with their factors at 1 and 0, bit for bit
            // (raw·1 + 0 = raw, slide·0 + e·1·1 = e), without the terms
            // that only a clamped or sliding command reads.
            return Governor {
                e,
                raw,
                command: raw,
                drift: [zero; 2],
                z_rate: e,
            };
        }
        // Choices between two computed packs are written as blends by 0/1
        // factors (the same bits: x·1 + y·0 = x for finite y): in the
        // 8-lane f64 build LLVM compiled such selects of spilled packs as
        // gathers of lane pointers (`tests/it/codegen.rs`).
        let h = &r.held;
        let de = -(omega_e_rate * c.inv_speed_rated);
        let drift = [
            c.kp.mul_add(de, u.fuel_rate[0]),
            c.kp.mul_add(de, u.fuel_rate[1]),
        ];
        // The most restrictive sliding command's need −D0_k/k_i, within [0, e].
        let need = [-(drift[0] * c.inv_ki), -(drift[1] * c.inv_ki)];
        let f = h.sliding;
        let a = need[0].mul_add(f[0], need[1] * (one - f[0]));
        let b = need[1].mul_add(f[1], need[0] * (one - f[1]));
        let s = h.s;
        // s·min(s·a, s·b): the smaller need at the maximum, the larger at 0.
        let slide = (s * (s * a).min(s * b)).max(e.min(zero)).min(e.max(zero));
        // Wound up: both clamped on the side e pushes them to.
        let fw = Self::flag((h.both * e).gt(zero));
        let fs = h.any_sliding;
        Governor {
            e,
            raw,
            command: [
                raw[0].mul_add(h.free[0], h.cap[0]),
                raw[1].mul_add(h.free[1], h.cap[1]),
            ],
            drift,
            z_rate: slide.mul_add(fs, e * ((one - fs) * (one - fw))),
        }
    }

    /// The fuel limits `fuel` as the governor reads them ([`Held`]).
    #[inline(always)]
    fn held(&self, fuel: [P<E, W>; 2]) -> Held<E, W> {
        let (zero, one, minus) = (P::from_f64(0.0), P::from_f64(1.0), P::from_f64(-1.0));
        let sign = [fuel[0].clamp(minus, one), fuel[1].clamp(minus, one)];
        // |side| = 2: sliding.
        let past_one = P::from_f64(1.5);
        let sliding = [
            Self::flag(fuel[0].abs().gt(past_one)),
            Self::flag(fuel[1].abs().gt(past_one)),
        ];
        let same = sign[0].ne(zero) & sign[1].eq(sign[0]);
        Held {
            sliding,
            s: sign[0].mul_add(sliding[0], sign[1] * (one - sliding[0])),
            any_sliding: sliding[0].max(sliding[1]),
            both: P::select(same, sign[0], zero),
            free: [Self::flag(sign[0].eq(zero)), Self::flag(sign[1].eq(zero))],
            cap: [
                self.c.fuel_max * sign[0].max(zero),
                self.c.fuel_max * sign[1].max(zero),
            ],
        }
    }

    /// 1 where `m` holds, else 0. Helpers of the step loop are functions, not
    /// closures: a closure does not inherit the loop's target features, so
    /// LLVM kept it out of line and called libm's fmaf from it.
    #[inline(always)]
    fn flag(m: Mask<E, W>) -> P<E, W> {
        P::select(m, P::from_f64(1.0), P::from_f64(0.0))
    }

    /// Guard 3 or 4 (MODEL.md §6a) of a command `raw` at limit `side` with
    /// drift D0 and speed error `e`: free, min(fuel_max − raw, raw); clamped,
    /// raw − fuel_max or −raw; sliding at s, min(−s·D0, s·(D0 + k_i·e)).
    #[inline(always)]
    fn fuel_guard(&self, side: P<E, W>, raw: P<E, W>, drift: P<E, W>, e: P<E, W>) -> P<E, W> {
        let c = &self.c;
        let zero = P::from_f64(0.0);
        let free = (c.fuel_max - raw).min(raw);
        let clamped = P::select(side.gt(zero), raw - c.fuel_max, -raw);
        let s = side.clamp(P::from_f64(-1.0), P::from_f64(1.0));
        let slide = (-(s * drift)).min(s * c.ki.mul_add(e, drift));
        let sliding = side.abs().gt(P::from_f64(1.5));
        P::select(side.eq(zero), free, P::select(sliding, slide, clamped))
    }

    /// MODEL.md §7: the derivatives at (t, y) in the regimes `r`, and the
    /// signals of §9.
    #[inline(always)]
    fn rhs<const FREE: bool>(
        &self,
        u: &Controls<E, W>,
        y: &[P<E, W>; ix::N],
        r: &Regime<E, W>,
    ) -> ([P<E, W>; ix::N], [P<E, W>; sig::N]) {
        let mode = r.mode;
        let c = &self.c;
        let zero = P::from_f64(0.0);
        let w = y[ix::OMEGA_E] * c.inv_speed_rated;
        let pl = self.planetary(y, r.owc);
        let engine_torque = y[ix::TE1] + y[ix::TE2];
        let omega_e_rate = (engine_torque - pl.t_in) * c.inv_je;
        let gov = self.governor::<FREE>(u, y, w, omega_e_rate, r);
        // Engines: T_cmd,k = Fue_cmd,k·(P_max/Ω_e0)·max(0, p1 + p2 w − p3 w²) for w > 0.
        let shape = (-(c.p3 * w)).mul_add(w, c.p2.mul_add(w, c.p1)).max(zero);
        let full = P::select(w.gt(zero), c.torque_rated * shape, zero);

        let (thrust1, q1) = self.rotor(u.theta1, y[ix::OMEGA_M1]);
        let (thrust2, q2) = self.rotor(u.theta2, y[ix::OMEGA_M2]);

        // Friction: slip τ_f = −μ_d·N·m; stuck τ_f = λ.
        let lambda = self.lambda(&pl.q0);
        let tau_f = P::select(
            mode.eq(zero),
            lambda,
            -c.mu_d * self.normal(u.pressure) * mode,
        );
        // (ω_S', ω_C') = M⁻¹(Q0 + a2·τ_f).
        let g0 = c.a2[0].mul_add(tau_f, pl.q0[0]);
        let g1 = c.a2[1].mul_add(tau_f, pl.q0[1]);

        let mut d = [zero; ix::N];
        d[ix::TE1] = gov.command[0].mul_add(full, -y[ix::TE1]) * c.inv_lag;
        d[ix::TE2] = gov.command[1].mul_add(full, -y[ix::TE2]) * c.inv_lag;
        d[ix::OMEGA_E] = omega_e_rate;
        d[ix::PHI_IN] = y[ix::OMEGA_E] - y[ix::OMEGA_S];
        d[ix::OMEGA_S] = c.minv[0].mul_add(g0, c.minv[1] * g1);
        d[ix::OMEGA_C] = c.minv[1].mul_add(g0, c.minv[2] * g1);
        d[ix::DELTA] = pl.delta_rate;
        d[ix::PHI1] = pl.mast_in - y[ix::OMEGA_M1];
        d[ix::PHI2] = pl.mast_in - y[ix::OMEGA_M2];
        d[ix::OMEGA_M1] = (pl.t_m[0] - q1) * c.inv_ir;
        d[ix::OMEGA_M2] = (pl.t_m[1] - q2) * c.inv_ir;
        d[ix::Z] = gov.z_rate;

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

    /// Takes sample k of the kept signals into the window accumulators
    /// ([`Grid::record`]: an unkept band or rate is skipped by a branch every
    /// lane of every step takes alike), and the status checks that look at
    /// samples.
    #[inline(always)]
    fn sample(&mut self, grid: &Grid, k: usize, s: &[P<E, W>; sig::N]) {
        let a = &mut self.acc;
        let omega_e = s[sig::ENGINE_SPEED];
        let over = omega_e.gt(self.c.overspeed) | omega_e.lt(P::from_f64(0.0));
        store(a.overspeed | over, &mut a.overspeed);
        let inv_dt = P::from_f64(1.0 / grid.dt);
        for (w, &(k0, k1)) in grid.windows.iter().enumerate() {
            if k < k0 || k > k1 {
                continue;
            }
            let band = &grid.record.band[w];
            let rate = &grid.record.rate[w];
            if k == k0 {
                seq!(i in 0..11 {
                    if band[i] {
                        a.first[w][i] = s[i];
                    }
                });
            } else {
                seq!(i in 0..11 {
                    if rate[i] {
                        let r = (s[i] - a.prev[i]).abs() * inv_dt;
                        store(a.rate[w][i].max(r), &mut a.rate[w][i]);
                    }
                });
            }
            // The extremes start beyond any signal (EXTREME_START), so that
            // a switch located before the window's first sample counts.
            seq!(i in 0..11 {
                if band[i] {
                    store(a.max[w][i].max(s[i]), &mut a.max[w][i]);
                    store(a.min[w][i].min(s[i]), &mut a.min[w][i]);
                }
            });
            if k == k1 {
                seq!(i in 0..11 {
                    if band[i] {
                        a.last[w][i] = s[i];
                    }
                });
            }
        }
        if k == grid.windows[0].1 {
            a.mode_at_up_end = self.s.mode;
        }
        if k == grid.windows[1].1 {
            a.delta_at_down_end = self.s.y[ix::DELTA];
        }
        // The previous sample, of the signals whose rate some window keeps.
        let rate = &grid.record.rate;
        seq!(i in 0..11 {
            if rate[0][i] | rate[1][i] {
                a.prev[i] = s[i];
            }
        });
    }

    /// One RK4 (sub)step of step k from fraction φ to `stop` (h = (stop − φ)·dt)
    /// in the held regimes `r`, with the slip energy as a quadrature component,
    /// from its first stage's derivatives and signals, `rhs(u0, y, r)`,
    /// evaluated by the caller: the step loop samples the signals before the
    /// other stages, so that they are not live through them. `flat`: the
    /// controls are constant over the step ([`Group::flat`]), so u0 serves
    /// every stage.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn rk4<const FREE: bool>(
        &self,
        kf: P<E, W>,
        phi: P<E, W>,
        stop: P<E, W>,
        dt: P<E, W>,
        y: &[P<E, W>; ix::N],
        carry: &[P<E, W>; ix::N],
        r: &Regime<E, W>,
        u0: &Controls<E, W>,
        (f1, signals): (&[P<E, W>; ix::N], &[P<E, W>; sig::N]),
        flat: bool,
    ) -> Sub<E, W> {
        let zero = P::from_f64(0.0);
        let two = P::from_f64(2.0);
        let span = stop - phi;
        let h = span * dt;
        let half = P::from_f64(0.5) * h;
        let sixth = P::from_f64(1.0 / 6.0) * h;
        let slipping = r.mode.ne(zero);
        // μ_d·N·|ω_R2| = |τ_f·ω_R2| while slipping.
        let slip = |s: &[P<E, W>; sig::N]| slip_power(slipping, s);

        let (u_half, u1) = if flat {
            (*u0, *u0)
        } else {
            (
                self.controls_at(kf, P::from_f64(0.5).mul_add(span, phi)),
                self.controls_at(kf, stop),
            )
        };
        let (f2, s2) = self.rhs::<FREE>(&u_half, &axpy(y, f1, half), r);
        let (f3, s3) = self.rhs::<FREE>(&u_half, &axpy(y, &f2, half), r);
        // f1 + 2(f2 + f3) and its energy twin, summed before the last stage
        // (the same operations in the same order as summing at the end, so
        // the same bits) so that f2 and f3 need not live through it.
        let mut inner = *f1;
        seq!(i in 0..12 {
            inner[i] = two.mul_add(f2[i] + f3[i], f1[i]);
        });
        let inner_energy = two.mul_add(slip(&s2) + slip(&s3), slip(signals));
        let (f4, s4) = self.rhs::<FREE>(&u1, &axpy(y, &f3, h), r);
        // y ← y + h/6·(f1 + 2f2 + 2f3 + f4), summed with compensation where
        // the precision needs it (Element::COMPENSATED; the carry stays 0 in f64).
        let mut yn = *y;
        // Uncompensated, the carry is 0 throughout: not read, so not copied.
        let mut cn = if E::COMPENSATED {
            *carry
        } else {
            [zero; ix::N]
        };
        if !E::COMPENSATED {
            seq!(i in 0..12 {
                yn[i] = sixth.mul_add(inner[i] + f4[i], y[i]);
            });
        } else {
            seq!(i in 0..12 {
                let inc = sixth.mul_add(inner[i] + f4[i], cn[i]);
                yn[i] = y[i] + inc;
                cn[i] = inc - (yn[i] - y[i]);
            });
        }
        let energy = sixth * (inner_energy + slip(&s4));
        Sub {
            y: yn,
            carry: cn,
            u1,
            energy,
        }
    }

    /// The guards of the regimes `r` at state y under the controls u (see
    /// [`GUARDS`]).
    #[inline(always)]
    fn guards<const FREE: bool>(
        &self,
        r: &Regime<E, W>,
        y: &[P<E, W>; ix::N],
        u: &Controls<E, W>,
    ) -> [P<E, W>; GUARDS] {
        let c = &self.c;
        let pl = self.planetary(y, r.owc);
        let stuck = r.mode.eq(P::from_f64(0.0));
        let hold = c
            .mu_s
            .mul_add(self.normal(u.pressure), -self.lambda(&pl.q0).abs());
        let omega_e_rate = (y[ix::TE1] + y[ix::TE2] - pl.t_in) * c.inv_je;
        let w = y[ix::OMEGA_E] * c.inv_speed_rated;
        let gov = self.governor::<FREE>(u, y, w, omega_e_rate, r);
        let fuel = if FREE {
            // Guards 3 and 4 of free commands (see `fuel_guard`).
            let c = &self.c;
            [
                (c.fuel_max - gov.raw[0]).min(gov.raw[0]),
                (c.fuel_max - gov.raw[1]).min(gov.raw[1]),
            ]
        } else {
            [
                self.fuel_guard(r.fuel[0], gov.raw[0], gov.drift[0], gov.e),
                self.fuel_guard(r.fuel[1], gov.raw[1], gov.drift[1], gov.e),
            ]
        };
        let loaded = r.owc.eq(P::from_f64(OWC_LOADED));
        let separating = r.owc.eq(P::from_f64(OWC_SEPARATING));
        let owc = P::select(
            loaded,
            pl.owc_raw,
            P::select(separating, -y[ix::DELTA], pl.omega_r1),
        );
        [
            P::select(stuck, hold, r.mode * pl.omega_r2),
            owc,
            P::select(separating, -pl.owc_raw, P::from_f64(1.0)),
            fuel[0],
            fuel[1],
        ]
    }

    /// Where guard `g` has left the regime: ≤ 0, or < 0 for the stuck clutch's.
    #[inline(always)]
    fn ended(g: P<E, W>, strict: Mask<E, W>) -> Mask<E, W> {
        let zero = P::from_f64(0.0);
        (strict & g.lt(zero)) | (!strict & g.le(zero))
    }

    /// The guards whose regime ends strictly below 0: the stuck clutch's
    /// (|λ| > μ_s·N unlocks; |λ| = μ_s·N still holds).
    #[inline(always)]
    fn strict(r: &Regime<E, W>) -> [Mask<E, W>; GUARDS] {
        let no = Mask::splat(false);
        [r.mode.eq(P::from_f64(0.0)), no, no, no, no]
    }

    /// Which guards a pass crossed: those past their threshold at its end.
    #[inline(always)]
    fn crossed(r: &Regime<E, W>, g1: &[P<E, W>; GUARDS]) -> [Mask<E, W>; GUARDS] {
        let strict = Self::strict(r);
        // One call per guard, written out: as a loop over the guards (each a
        // compare per lane) LLVM vectorised the 16-lane f32 build across the
        // three guards instead of the lanes, with 32 gathers and 32 scatters
        // a step (`tests/it/codegen.rs`); not `array::from_fn` or `map`
        // either, whose closures were left out of line.
        [
            Self::ended(g1[0], strict[0]),
            Self::ended(g1[1], strict[1]),
            Self::ended(g1[2], strict[2]),
            Self::ended(g1[3], strict[3]),
            Self::ended(g1[4], strict[4]),
        ]
    }

    /// Whether both engines' commands are free in every lane: the step
    /// then takes the governor's short form ([`Group::governor`]).
    #[inline(always)]
    fn free(&self) -> bool {
        let zero = P::from_f64(0.0);
        (self.s.fuel[0].eq(zero) & self.s.fuel[1].eq(zero)).all()
    }

    /// Whether step k lies outside both shifts' busy spans in every lane
    /// (`consts::busy`): its controls are those at its start, bit for bit.
    #[inline(always)]
    fn flat(&self, kf: P<E, W>) -> bool {
        let b = &self.c.busy;
        let next = kf + P::from_f64(1.0);
        ((next.lt(b[0]) | kf.gt(b[1])) & (next.lt(b[2]) | kf.gt(b[3]))).all()
    }

    /// One RK4 step k → k+1 with the switches of §8 located inside it: the
    /// step is taken in passes (see [`PASSES`]), each ending at the earliest of
    /// a located switch, the lane's next schedule kink and the step end, with
    /// the switch applied where it ends. `u0` holds the controls at t_k on
    /// entry and at t_(k+1) on return; `flat`: step k is flat in every lane
    /// ([`Group::flat`]). Returns the signals sampled at t_k.
    #[inline(always)]
    fn step<const FREE: bool>(
        &mut self,
        grid: &Grid,
        k: usize,
        u0: &mut Controls<E, W>,
        flat: bool,
    ) -> [P<E, W>; sig::N] {
        let zero = P::from_f64(0.0);
        let one = P::from_f64(1.0);
        let kf = P::from_f64(k as f64);
        let dt = P::from_f64(grid.dt);
        let r = self.regime();
        let y = self.s.y;

        // The first pass, to the lane's kink in this step or the step end.
        let kink_here = self.s.next_kink.eq(kf);
        let stop = P::select(kink_here, self.s.next_kink_frac, one);
        let carry = &self.s.carry;
        let (f1, signals) = self.rhs::<FREE>(u0, &y, &r);
        let sub = self.rk4::<FREE>(kf, zero, stop, dt, &y, carry, &r, u0, (&f1, &signals), flat);
        let g1 = self.guards::<FREE>(&r, &sub.y, &sub.u1);
        self.sample(grid, k, &signals);
        let crossed = Self::crossed(&r, &g1);
        if !(kink_here | any(&crossed)).any() {
            // No switch and no kink in any lane: the step as it stands.
            self.commit(grid, k, &sub);
            *u0 = sub.u1;
            return signals;
        }
        dispatch::passes(self, grid, k, u0, sub);
        signals
    }

    /// A step with no switch or kink in any lane: its end is the new state.
    #[inline(always)]
    fn commit(&mut self, grid: &Grid, k: usize, sub: &Sub<E, W>) {
        self.add_energy(grid, k, sub.energy, Mask::splat(true));
        let mut finite = Mask::splat(true);
        seq!(i in 0..12 {
            finite = finite & sub.y[i].is_finite();
        });
        store(self.acc.non_finite | !finite, &mut self.acc.non_finite);
        self.s.y = sub.y;
        if E::COMPENSATED {
            self.s.carry = sub.carry;
        }
    }

    /// The slip energy of a (sub)step of step k, in the lanes `active`.
    #[inline(always)]
    fn add_energy(&mut self, grid: &Grid, k: usize, energy: P<E, W>, active: Mask<E, W>) {
        let e = P::select(active, energy, P::from_f64(0.0));
        for (w, &(k0, k1)) in grid.windows.iter().enumerate() {
            if k >= k0 && k < k1 {
                self.acc.clutch_energy[w] += e;
            }
        }
    }

    /// The passes of a step in which some lane switches or reaches a kink
    /// (see [`PASSES`]); `first` is the first pass, already taken. Kept out
    /// of the step loop's fast path by `dispatch::passes`, which compiles it
    /// for the step loop's instruction set.
    #[inline(always)]
    fn passes(&mut self, grid: &Grid, k: usize, u0: &mut Controls<E, W>, first: Sub<E, W>) {
        let zero = P::from_f64(0.0);
        let one = P::from_f64(1.0);
        let never = P::from_f64(2.0);
        let kf = P::from_f64(k as f64);
        let dt = P::from_f64(grid.dt);
        let mut phi = zero;
        let mut u = *u0;
        let mut trial = Some(first);
        for pass in 0..PASSES {
            let active = phi.lt(one);
            if !active.any() {
                break;
            }
            let last = pass == PASSES - 1;
            let r = self.regime();
            let y = self.s.y;
            let kink_here = self.s.next_kink.eq(kf) & active & Mask::splat(!last);
            let stop = P::select(kink_here, self.s.next_kink_frac, one);
            let sub = match trial.take() {
                Some(sub) => sub,
                None => dispatch::pass_rk4(self, kf, phi, stop, dt, &y, &r, &u),
            };
            let strict = Self::strict(&r);
            let g0 = self.guards::<false>(&r, &y, &u);
            let g1 = self.guards::<false>(&r, &sub.y, &sub.u1);
            let mut crossed = Self::crossed(&r, &g1);
            // Per guard, written out (see `crossed`): as a loop over the
            // five guards LLVM vectorised it across them, with gathers.
            crossed = [
                crossed[0] & active,
                crossed[1] & active,
                crossed[2] & active,
                crossed[3] & active,
                crossed[4] & active,
            ];
            // Right after a switch of the friction clutch ω_R2 is zero up to
            // its rounding, 4 ulps of |a2x·ω_S| + |a2y·ω_C|; a slip that
            // starts inside that band is a reversal only once it leaves it
            // (else rounding alone could re-lock a clutch just unlocked).
            let c = &self.c;
            let noise = P::from_f64(4.0 * E::EPSILON)
                * ((c.a2[0] * y[ix::OMEGA_S]).abs() + (c.a2[1] * y[ix::OMEGA_C]).abs());
            crossed[0] = crossed[0] & (strict[0] | g0[0].gt(zero) | g1[0].lt(-noise));

            // The pass ends at the earliest located crossing, on its dense
            // output (cubic Hermite from the values and slopes at both ends,
            // all in the held regimes); on the last pass, at its end with
            // every crossing applied there.
            let mut end = sub;
            let mut at = stop;
            let mut fired = if last {
                crossed
            } else {
                [Mask::splat(false); GUARDS]
            };
            if !last && any(&crossed).any() {
                // The slopes at both ends, again: the start's as the pass's
                // first stage had it (same inputs, same bits), not carried
                // through the step loop's fast path.
                let (f_start, _) = self.rhs::<false>(&u, &y, &r);
                let (f_end, _) = self.rhs::<false>(&sub.u1, &sub.y, &r);
                let h = (stop - phi) * dt;
                let mut theta = [never; GUARDS];
                let mut on_pass = OnPass {
                    group: self,
                    r: &r,
                    y0: &y,
                    f0: &f_start,
                    y1: &sub.y,
                    f1: &f_end,
                    h,
                    kf,
                    phi,
                    span: stop - phi,
                    guard: 0,
                };
                // Only the guards some lane crossed (theta stays `never` in
                // the others, as the select below would leave it).
                for i in 0..GUARDS {
                    if !crossed[i].any() {
                        continue;
                    }
                    on_pass.guard = i;
                    let found = dispatch::locate(&on_pass, g0[i], g1[i], strict[i]);
                    // A guard that did not start inside switches at the pass start.
                    let inside = !Self::ended(g0[i], strict[i]);
                    theta[i] = P::select(crossed[i], P::select(inside, found, zero), never);
                }
                let earliest = theta[0]
                    .min(theta[1])
                    .min(theta[2])
                    .min(theta[3])
                    .min(theta[4]);
                let located = earliest.le(one);
                fired = [
                    located & theta[0].eq(earliest),
                    located & theta[1].eq(earliest),
                    located & theta[2].eq(earliest),
                    located & theta[3].eq(earliest),
                    located & theta[4].eq(earliest),
                ];
                if located.any() {
                    let at_event = earliest.mul_add(stop - phi, phi);
                    let redo = dispatch::pass_rk4(self, kf, phi, at_event, dt, &y, &r, &u);
                    end = select_sub(located, &redo, &sub);
                    at = P::select(located, at_event, stop);
                }
            }
            self.add_energy(grid, k, end.energy, active);
            self.switch(grid, k, &r, active, at, &end, fired);
            self.next_kinks(kink_here & at.ge(stop));
            store(select_controls(active, &end.u1, &u), &mut u);
            phi = P::select(active, at, phi);
        }
        // Kinks of this step left over when the passes ran out.
        loop {
            let stale = self.s.next_kink.le(kf);
            if !stale.any() {
                break;
            }
            self.next_kinks(stale);
        }
        *u0 = u;
    }

    /// The end of a pass at fraction `at` of step k, in the lanes `active`:
    /// §8 in order (clamp δ, the switches that `fired`, the finiteness
    /// check), then the signals on both sides of a switch (§9) and the event
    /// metrics at (k, at).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn switch(
        &mut self,
        grid: &Grid,
        k: usize,
        r: &Regime<E, W>,
        active: Mask<E, W>,
        at: P<E, W>,
        end: &Sub<E, W>,
        fired: [Mask<E, W>; GUARDS],
    ) {
        let zero = P::from_f64(0.0);
        let c = &self.c;
        let mode = r.mode;
        let is = |v: f64| r.owc.eq(P::from_f64(v));
        let (free, loaded, separating) = (is(OWC_FREE), is(OWC_LOADED), is(OWC_SEPARATING));
        // The one-way clutch: separate, release (onto δ = 0), engage, reload.
        let separate = fired[1] & loaded;
        let release = fired[1] & separating;
        let engage = fired[1] & free;
        let reload = fired[2] & separating & !release;
        let mut owc = P::select(separate, P::from_f64(OWC_SEPARATING), r.owc);
        owc = P::select(release, P::from_f64(OWC_FREE), owc);
        owc = P::select(engage | reload, P::from_f64(OWC_LOADED), owc);

        let mut yn = end.y;
        let mut carry = end.carry;
        // Clamp δ ← min(δ, 0); a release lands on δ = 0.
        let to_zero = yn[ix::DELTA].gt(zero) | release;
        yn[ix::DELTA] = P::select(to_zero, zero, yn[ix::DELTA]);
        carry[ix::DELTA] = P::select(to_zero, zero, carry[ix::DELTA]);

        let slipping = mode.ne(zero);
        let reached = fired[0] & slipping;
        let unlock = fired[0] & !slipping;
        // The inelastic lock: ω ← ω − M⁻¹a2·(a2·ω)/(a2ᵀM⁻¹a2), tried where R2
        // reached zero. The same projection at an unlock removes what rounding
        // left of ω_R2 while stuck (its constraint), so the slip starts from
        // ω_R2 = 0 and its guard from the sign m gives it.
        let project = reached | unlock;
        let omega_r2 = c.a2[0].mul_add(yn[ix::OMEGA_S], c.a2[1] * yn[ix::OMEGA_C]);
        let jump = omega_r2 * c.inv_a2_minv_a2;
        let mut ye = yn;
        ye[ix::OMEGA_S] = P::select(
            project,
            (-c.minv_a2[0]).mul_add(jump, yn[ix::OMEGA_S]),
            yn[ix::OMEGA_S],
        );
        ye[ix::OMEGA_C] = P::select(
            project,
            (-c.minv_a2[1]).mul_add(jump, yn[ix::OMEGA_C]),
            yn[ix::OMEGA_C],
        );
        let lambda = self.lambda(&self.planetary(&ye, owc).q0);
        let normal = self.normal(end.u1.pressure);
        let holds = lambda.abs().le(c.mu_s * normal);
        let lock = reached & normal.gt(zero) & holds;
        let flip = reached & !lock;
        let sign_lambda = P::select(lambda.gt(zero), P::from_f64(1.0), P::from_f64(-1.0));
        let mut new_mode = P::select(lock, zero, mode);
        new_mode = P::select(flip, -mode, new_mode);
        new_mode = P::select(unlock, -sign_lambda, new_mode);
        let keep = lock | unlock;
        yn[ix::OMEGA_S] = P::select(keep, ye[ix::OMEGA_S], yn[ix::OMEGA_S]);
        yn[ix::OMEGA_C] = P::select(keep, ye[ix::OMEGA_C], yn[ix::OMEGA_C]);
        carry[ix::OMEGA_S] = P::select(keep, zero, carry[ix::OMEGA_S]);
        carry[ix::OMEGA_C] = P::select(keep, zero, carry[ix::OMEGA_C]);

        // The fuel limits (§6a): `model::rhs::FuelLimit::next`, then `settle`.
        let fuel = self.fuel_limits(end, r, &fired);

        let mut finite = Mask::splat(true);
        seq!(i in 0..12 {
            finite = finite & yn[i].is_finite();
        });
        let failed = self.acc.non_finite | (active & !finite);
        store(failed, &mut self.acc.non_finite);

        // The signals on both sides of the switch, for the extremes and
        // rates of §9: before it in the regimes r at the pass end, after it
        // in the new ones at the switched state (the same values at a fuel
        // limit, where the right-hand side only has a kink).
        let switched = active & any(&fired);
        if switched.any() {
            let (_, before) = self.rhs::<false>(&end.u1, &end.y, r);
            let after_r = Regime {
                mode: new_mode,
                owc,
                fuel,
                held: self.held(fuel),
            };
            let (_, after) = self.rhs::<false>(&end.u1, &yn, &after_r);
            self.sample_switch(grid, k, at, switched, &before, &after);
        }

        self.record(
            grid,
            k,
            EventMetric::in_time_order(
                lock & active,
                unlock & active,
                engage & active,
                release & active,
            ),
            at,
        );
        seq!(i in 0..12 {
            store(P::select(active, yn[i], self.s.y[i]), &mut self.s.y[i]);
            store(P::select(active, carry[i], self.s.carry[i]), &mut self.s.carry[i]);
        });
        store(P::select(active, new_mode, mode), &mut self.s.mode);
        store(P::select(active, owc, r.owc), &mut self.s.owc);
        store(P::select(active, fuel[0], r.fuel[0]), &mut self.s.fuel[0]);
        store(P::select(active, fuel[1], r.fuel[1]), &mut self.s.fuel[1]);
    }

    /// The engines' fuel limits after a pass that ended at `end` with the
    /// guards `fired`, lane by lane as `model::rhs::FuelLimit::next` and
    /// `settle` decide them for the reference (see there).
    #[inline(always)]
    fn fuel_limits(
        &self,
        end: &Sub<E, W>,
        r: &Regime<E, W>,
        fired: &[Mask<E, W>; GUARDS],
    ) -> [P<E, W>; 2] {
        let c = &self.c;
        let y = &end.y;
        let pl = self.planetary(y, r.owc);
        let omega_e_rate = (y[ix::TE1] + y[ix::TE2] - pl.t_in) * c.inv_je;
        let w = y[ix::OMEGA_E] * c.inv_speed_rated;
        let g = self.governor::<false>(&end.u1, y, w, omega_e_rate, r);
        // Written per engine with its values, not indexed by k: LLVM
        // vectorised the indexed form across the two engines (gathers,
        // `tests/it/codegen.rs`).
        let f0 = self.next_fuel(r.fuel[0], r.fuel[1], g.raw[0], g.drift[0], g.e, fired[3]);
        let f1 = self.next_fuel(r.fuel[1], r.fuel[0], g.raw[1], g.drift[1], g.e, fired[4]);
        [Self::settle(f0, f1), Self::settle(f1, f0)]
    }

    /// One engine's fuel limit after a pass: `now` where its guard did not
    /// fire, else the next limit (`FuelLimit::next`), `other` the other
    /// engine's, `raw`, `drift` and `e` the governor's at the pass end.
    #[inline(always)]
    fn next_fuel(
        &self,
        now: P<E, W>,
        other: P<E, W>,
        raw: P<E, W>,
        drift: P<E, W>,
        e: P<E, W>,
        fired: Mask<E, W>,
    ) -> P<E, W> {
        let c = &self.c;
        let (zero, one, minus, two) = (
            P::from_f64(0.0),
            P::from_f64(1.0),
            P::from_f64(-1.0),
            P::from_f64(2.0),
        );
        let ki_on = c.ki.gt(zero);
        let s = now.clamp(minus, one);
        let other = other.clamp(minus, one);
        // Free: the nearer limit, clamped or sliding.
        let reach = P::select(raw.gt(P::from_f64(0.5) * c.fuel_max), one, minus);
        let slides = other.eq(reach) & (reach * e).gt(zero) & ki_on & (reach * drift).lt(zero);
        let from_free = P::select(slides, two * reach, reach);
        // Clamped: free, or sliding where freeing z' pushes it out again.
        let pushed = (s * c.ki.mul_add(e, drift)).gt(zero);
        let held = other.eq(s) & (s * e).gt(zero) & ki_on & pushed;
        let from_clamp = P::select(held, two * s, zero);
        // Sliding: clamped where the command moves out with z' = 0, else free.
        let from_slide = P::select((-(s * drift)).le(zero), s, zero);
        let sliding = now.abs().gt(P::from_f64(1.5));
        let to = P::select(
            now.eq(zero),
            from_free,
            P::select(sliding, from_slide, from_clamp),
        );
        P::select(fired, to, now)
    }

    /// A sliding command whose other engine is not held at its side is
    /// clamped (`FuelLimit::settle`).
    #[inline(always)]
    fn settle(side: P<E, W>, other: P<E, W>) -> P<E, W> {
        let (one, minus) = (P::from_f64(1.0), P::from_f64(-1.0));
        let s = side.clamp(minus, one);
        let alone = side.abs().gt(P::from_f64(1.5)) & other.clamp(minus, one).ne(s);
        P::select(alone, s, side)
    }

    /// The regimes the lanes hold now.
    #[inline(always)]
    fn regime(&self) -> Regime<E, W> {
        Regime {
            mode: self.s.mode,
            owc: self.s.owc,
            fuel: self.s.fuel,
            held: self.held(self.s.fuel),
        }
    }

    /// Takes a switch located at (k + at)·dt in the lanes `switched` (§9): the
    /// kept signals' one-sided values `before` and `after` it into the
    /// extremes of each window holding it, and its jump after − before out of
    /// the step's rate, by adding it to the previous sample.
    #[inline(always)]
    fn sample_switch(
        &mut self,
        grid: &Grid,
        k: usize,
        at: P<E, W>,
        switched: Mask<E, W>,
        before: &[P<E, W>; sig::N],
        after: &[P<E, W>; sig::N],
    ) {
        let a = &mut self.acc;
        for (w, &(k0, k1)) in grid.windows.iter().enumerate() {
            let band = &grid.record.band[w];
            let inside = switched & in_window(k, k0, k1, at);
            seq!(i in 0..11 {
                if band[i] {
                    let hi = a.max[w][i].max(before[i].max(after[i]));
                    let lo = a.min[w][i].min(before[i].min(after[i]));
                    store(P::select(inside, hi, a.max[w][i]), &mut a.max[w][i]);
                    store(P::select(inside, lo, a.min[w][i]), &mut a.min[w][i]);
                }
            });
        }
        let rate = &grid.record.rate;
        seq!(i in 0..11 {
            if rate[0][i] | rate[1][i] {
                let less = a.prev[i] + (after[i] - before[i]);
                store(P::select(switched, less, a.prev[i]), &mut a.prev[i]);
            }
        });
    }

    /// Event metrics: the first located time (k + φ)·dt in each window, kept
    /// as the step index k and the fraction φ (exact in f32 at any k).
    #[inline(always)]
    fn record(&mut self, grid: &Grid, k: usize, happened: [Mask<E, W>; 4], at: P<E, W>) {
        let kf = P::from_f64(k as f64);
        let unset = P::from_f64(UNSET);
        for (w, &(k0, k1)) in grid.windows.iter().enumerate() {
            let inside = in_window(k, k0, k1, at);
            for (e, &happened) in happened.iter().enumerate() {
                let cur = self.acc.events[w][e];
                let first = happened & inside & cur.eq(unset);
                store(P::select(first, kf, cur), &mut self.acc.events[w][e]);
                let frac = P::select(first, at, self.acc.event_frac[w][e]);
                store(frac, &mut self.acc.event_frac[w][e]);
            }
        }
    }

    /// Moves the lanes `passed` on to their next schedule kink (the list ends
    /// in a sentinel, where they stay).
    fn next_kinks(&mut self, passed: Mask<E, W>) {
        if !passed.any() {
            return;
        }
        for lane in 0..W {
            if passed.lane(lane) {
                let i = (self.s.kink.0[lane].to_f64() as usize + 1).min(KINKS - 1);
                self.s.kink.0[lane] = E::from_f64(i as f64);
                self.s.next_kink.0[lane] = self.c.kink_step[i].0[lane];
                self.s.next_kink_frac.0[lane] = self.c.kink_frac[i].0[lane];
            }
        }
    }

    /// Steps k0..k1.
    #[inline(always)]
    /// The sample at t_end, which no step takes.
    fn final_sample(&mut self, grid: &Grid) -> [P<E, W>; sig::N] {
        let u = self.controls(grid.steps);
        let r = self.regime();
        let (_, signals) = self.rhs::<false>(&u, &self.s.y, &r);
        self.sample(grid, grid.steps, &signals);
        signals
    }

    /// Lane `lane`'s outcome.
    fn outcome(&self, lane: usize, grid: &Grid) -> Outcome {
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
            event_frac: a.event_frac.map(|w| w.map(|f| v(&f))),
            clutch_energy: a.clutch_energy.map(|e| v(&e)),
            mode_at_up_end: v(&a.mode_at_up_end),
            delta_at_down_end: v(&a.delta_at_down_end),
            non_finite: a.non_finite.lane(lane),
            overspeed: a.overspeed.lane(lane),
        }
        .outcome(grid.dt, E::PRECISION, &grid.record)
    }
}

/// Whether (k + φ)·dt, φ ∈ [0, 1], lies in the window of samples k0..=k1.
#[inline(always)]
fn in_window<E: Element, const W: usize>(
    k: usize,
    k0: usize,
    k1: usize,
    phi: P<E, W>,
) -> Mask<E, W> {
    let all = Mask::splat(true);
    let none = Mask::splat(false);
    let after = if k >= k0 {
        all
    } else if k + 1 == k0 {
        phi.ge(P::from_f64(1.0))
    } else {
        none
    };
    let before = if k < k1 {
        all
    } else if k == k1 {
        phi.le(P::from_f64(0.0))
    } else {
        none
    };
    after & before
}

/// The slip power μ_d·N·|ω_R2| = |τ_f·ω_R2| from a stage's signals, where
/// `slipping`, else 0.
#[inline(always)]
fn slip_power<E: Element, const W: usize>(slipping: Mask<E, W>, s: &[P<E, W>; sig::N]) -> P<E, W> {
    P::select(
        slipping,
        (s[sig::FRICTION_TORQUE] * s[sig::RING2_SPEED]).abs(),
        P::from_f64(0.0),
    )
}

/// The cubic Hermite interpolant of a (sub)step of length h from y0 (slope
/// f0) to y1 (slope f1) at θ ∈ [0, 1]:
/// y(θ) = (1−θ)·y0 + θ·y1 + θ(θ−1)·[(1−2θ)(y1−y0) + (θ−1)·h·f0 + θ·h·f1].
/// Exact for cubics; with RK4's ends, its error is O(h⁴), the order of the
/// integrator's global error.
#[inline(always)]
fn dense<E: Element, const W: usize>(
    y0: &[P<E, W>; ix::N],
    f0: &[P<E, W>; ix::N],
    y1: &[P<E, W>; ix::N],
    f1: &[P<E, W>; ix::N],
    h: P<E, W>,
    theta: P<E, W>,
) -> [P<E, W>; ix::N] {
    let one = P::from_f64(1.0);
    let two = P::from_f64(2.0);
    let tm1 = theta - one;
    let bump = theta * tm1;
    let lin = (-two).mul_add(theta, one);
    let mut out = *y0;
    seq!(i in 0..12 {
        let diff = y1[i] - y0[i];
        let shape = (theta * h).mul_add(f1[i], (tm1 * h).mul_add(f0[i], lin * diff));
        out[i] = bump.mul_add(shape, theta.mul_add(diff, y0[i]));
    });
    out
}

/// A function of θ ∈ [0, 1] whose root [`illinois`] locates.
trait Guard<E: Element, const W: usize> {
    fn at(&self, theta: P<E, W>) -> P<E, W>;
}

/// Closures as guards, for the tests of [`illinois`].
#[cfg(test)]
impl<E: Element, const W: usize, F: Fn(P<E, W>) -> P<E, W>> Guard<E, W> for F {
    #[inline(always)]
    fn at(&self, theta: P<E, W>) -> P<E, W> {
        self(theta)
    }
}

/// Guard `guard` of a pass of fraction `span` of step k from φ, on the
/// pass's dense output ([`dense`], in the held regimes `r`) with the
/// controls at (k + φ + θ·span)·dt. A struct rather than a closure: its
/// evaluation is always inlined, so it is compiled for the instruction set
/// of the passes that locate with it (a closure's body would be a function
/// of its own, built for the baseline).
struct OnPass<'a, E: Element, const W: usize> {
    group: &'a Group<E, W>,
    r: &'a Regime<E, W>,
    y0: &'a [P<E, W>; ix::N],
    f0: &'a [P<E, W>; ix::N],
    y1: &'a [P<E, W>; ix::N],
    f1: &'a [P<E, W>; ix::N],
    h: P<E, W>,
    kf: P<E, W>,
    phi: P<E, W>,
    span: P<E, W>,
    guard: usize,
}

impl<E: Element, const W: usize> Guard<E, W> for OnPass<'_, E, W> {
    #[inline(always)]
    fn at(&self, theta: P<E, W>) -> P<E, W> {
        let yt = dense(self.y0, self.f0, self.y1, self.f1, self.h, theta);
        let ut = self
            .group
            .controls_at(self.kf, theta.mul_add(self.span, self.phi));
        self.group.guards::<false>(self.r, &yt, &ut)[self.guard]
    }
}

/// The root θ ∈ [0, 1] of a guard over a pass, from g(0) inside (> 0) and g(1)
/// past the threshold (see `ended`), by a fixed number of Illinois
/// (modified regula falsi) iterations: each keeps a bracket [a, b] with g(a)
/// inside and g(b) past, and halves the retained end's value when the same end
/// moves twice. Where the secant lands very close to the root at once, a then
/// converges while b stays put (halving |g(b)| down to |g(a)| would take more
/// iterations than there are), so one last evaluation steps from a by twice
/// the secant's correction, past the root of a nearly linear guard, and takes
/// that point for b if it is past. Returns b, the earliest point known to be
/// past the threshold, so that every switch starts its new regime inside it
/// (no switch fires again at once); for a strict guard that is exactly 0 at
/// a (the stuck clutch at |λ| = μ_s·N, seen in f64), a itself. Branch-free;
/// lanes without a bracket get garbage the caller discards.
#[inline(always)]
fn illinois<E: Element, const W: usize>(
    g: &impl Guard<E, W>,
    g_start: P<E, W>,
    g_end: P<E, W>,
    strict: Mask<E, W>,
) -> P<E, W> {
    let zero = P::from_f64(0.0);
    let half = P::from_f64(0.5);
    let (mut a, mut b) = (zero, P::from_f64(1.0));
    let (mut ga, mut gb) = (g_start, g_end);
    // +1 where a moved last, −1 where b did.
    let mut side = zero;
    for _ in 0..LOCATE_ITERATIONS {
        let denom = ga - gb;
        let secant = a + ga * (b - a) / denom;
        let x = P::select(denom.gt(zero), secant.clamp(a, b), half * (a + b));
        let gx = g.at(x);
        let past = (strict & gx.lt(zero)) | (!strict & gx.le(zero));
        ga = P::select(past & side.lt(zero), half * ga, ga);
        gb = P::select(!past & side.gt(zero), half * gb, gb);
        b = P::select(past, x, b);
        gb = P::select(past, gx, gb);
        a = P::select(past, a, x);
        ga = P::select(past, ga, gx);
        side = P::select(past, P::from_f64(-1.0), P::from_f64(1.0));
    }
    let denom = ga - gb;
    let two = P::from_f64(2.0);
    let step = P::select(denom.gt(zero), two * ga * (b - a) / denom, zero);
    let x = (a + step).clamp(a, b);
    let gx = g.at(x);
    let past = (strict & gx.lt(zero)) | (!strict & gx.le(zero));
    // A strict guard (< 0 past) that evaluates to exactly 0 at a is at its root.
    P::select(past, x, P::select(ga.eq(zero), a, b))
}

/// Lane-wise choice between two (sub)steps.
#[inline(always)]
fn select_sub<E: Element, const W: usize>(
    m: Mask<E, W>,
    t: &Sub<E, W>,
    f: &Sub<E, W>,
) -> Sub<E, W> {
    let mut out = *f;
    seq!(i in 0..12 {
        out.y[i] = P::select(m, t.y[i], f.y[i]);
        out.carry[i] = P::select(m, t.carry[i], f.carry[i]);
    });
    out.u1 = select_controls(m, &t.u1, &f.u1);
    out.energy = P::select(m, t.energy, f.energy);
    out
}

/// Lane-wise choice between two sets of controls.
#[inline(always)]
fn select_controls<E: Element, const W: usize>(
    m: Mask<E, W>,
    t: &Controls<E, W>,
    f: &Controls<E, W>,
) -> Controls<E, W> {
    Controls {
        fuel1: P::select(m, t.fuel1, f.fuel1),
        fuel2: P::select(m, t.fuel2, f.fuel2),
        fuel_rate: [
            P::select(m, t.fuel_rate[0], f.fuel_rate[0]),
            P::select(m, t.fuel_rate[1], f.fuel_rate[1]),
        ],
        pressure: P::select(m, t.pressure, f.pressure),
        theta1: P::select(m, t.theta1, f.theta1),
        theta2: P::select(m, t.theta2, f.theta2),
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
    seq!(i in 0..12 {
        out[i] = s.mul_add(f[i], y[i]);
    });
    out
}

/// Whether any of the guards' masks holds, lane by lane (written out, for
/// the reason [`Group::crossed`] gives).
#[inline(always)]
fn any<E: Element, const W: usize>(m: &[Mask<E, W>; GUARDS]) -> Mask<E, W> {
    m[0] | m[1] | m[2] | m[3] | m[4]
}

/// The governor of one evaluation (MODEL.md §6a; `model::rhs::Governor`).
#[derive(Clone, Copy)]
struct Governor<E, const W: usize> {
    e: P<E, W>,
    /// Fue_k + k_p·e + k_i·z, before the limits.
    raw: [P<E, W>; 2],
    /// The commands the engines follow: raw where free, else the limit held.
    command: [P<E, W>; 2],
    /// D0_k = dFue_k/dt − k_p·Ωe'/Ω_e0.
    drift: [P<E, W>; 2],
    /// z'.
    z_rate: P<E, W>,
}

/// The planetary loads of one evaluation.
#[derive(Clone, Copy)]
struct Planetary<E, const W: usize> {
    t_in: P<E, W>,
    t_m: [P<E, W>; 2],
    t_out: P<E, W>,
    mast_in: P<E, W>,
    omega_r1: P<E, W>,
    omega_r2: P<E, W>,
    delta_rate: P<E, W>,
    /// −(k_o δ + k_o3 δ³) − c_o ω_R1: τ_o before its max(0, ·).
    owc_raw: P<E, W>,
    tau_o: P<E, W>,
    q0: [P<E, W>; 2],
}

#[cfg(test)]
mod tests {
    use super::*;

    type P1 = Pack<f64, 1>;

    /// In a flat step (outside both shifts' busy spans) the controls at its
    /// middle and end are those at its start, bit for bit, so skipping their
    /// evaluation changes no result; and most steps of a shift study are flat.
    fn flat_steps_hold_their_controls<E: Element>(model: &Model) -> usize {
        let g = Group::<E, 1>::new(|_| model);
        let grid = Grid::of(std::slice::from_ref(model)).unwrap();
        let bits = |u: &Controls<E, 1>| {
            [u.fuel1, u.fuel2, u.pressure, u.theta1, u.theta2].map(|p| p.0[0].to_f64())
        };
        let mut flat = 0;
        for k in 0..grid.steps {
            let kf = P::<E, 1>::from_f64(k as f64);
            if !g.flat(kf) {
                continue;
            }
            flat += 1;
            let u0 = bits(&g.controls(k));
            for phi in [0.5, 1.0] {
                let u = bits(&g.controls_at(kf, P::from_f64(phi)));
                assert_eq!(
                    u.map(f64::to_bits),
                    u0.map(f64::to_bits),
                    "step {k} at {phi}"
                );
            }
        }
        flat
    }

    #[test]
    fn flat_steps_change_no_control() {
        let base = crate::model::Params::default();
        // Ramps off the grid, and an exponential pressure ramp.
        let moved = crate::model::Params {
            up_fue2_start: 15.0004,
            up_hyd_start: 12.3337,
            up_hyd_steepness: 3.0,
            down_pit1_start: base.down_pit1_start + 0.00051,
            ..base.clone()
        };
        for model in [Model::default(), Model::new(moved).unwrap()] {
            let steps = model.params.steps();
            for flat in [
                flat_steps_hold_their_controls::<f32>(&model),
                flat_steps_hold_their_controls::<f64>(&model),
            ] {
                assert!(flat > steps / 2, "{flat} of {steps} steps flat");
            }
        }
    }

    /// A flywheel braked by Coulomb and viscous friction, ω' = −a − b·ω, whose
    /// speed reaches 0 at t* = ln((ω0 + a/b)/(a/b))/b, integrated by RK4 and
    /// located by the lockstep's own dense output and Illinois iteration. The
    /// located time's error is the state error at t* over the slope there
    /// (|ω'(t*)| = a): RK4's global error, t*·b⁵h⁴/120·(ω0 + a/b) for this
    /// linear problem, plus the cubic Hermite's h⁴/384·max|ω''''| =
    /// h⁴/384·(ω0 + a/b)·b⁴; so |t − t*| ≤ (0.0082 + 0.0026)·h⁴/3 ≈ 0.0036·h⁴
    /// here, and we allow 0.004·h⁴ (plus rounding).
    #[test]
    fn a_braked_flywheel_stops_where_the_closed_form_says() {
        let (w0, a, b): (f64, f64, f64) = (10.0, 3.0, 0.5);
        let t_star = ((w0 + a / b) / (a / b)).ln() / b;
        let f = |w: f64| -a - b * w;
        let mut errors = Vec::new();
        for h in [0.1, 0.05, 0.025] {
            let (mut t, mut w) = (0.0, w0);
            let located = loop {
                let k1 = f(w);
                let k2 = f(w + 0.5 * h * k1);
                let k3 = f(w + 0.5 * h * k2);
                let k4 = f(w + h * k3);
                let w1 = w + h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4);
                if w1 <= 0.0 {
                    let lift = |x: f64| {
                        let mut y = [P1::from_f64(0.0); ix::N];
                        y[0] = P1::from_f64(x);
                        y
                    };
                    let (y0, f0, y1, fe) = (lift(w), lift(k1), lift(w1), lift(f(w1)));
                    let g = |th: P1| dense(&y0, &f0, &y1, &fe, P1::from_f64(h), th)[0];
                    let no = Mask::splat(false);
                    let theta = illinois(&g, P1::from_f64(w), P1::from_f64(w1), no).0[0];
                    break t + theta * h;
                }
                t += h;
                w = w1;
            };
            let err = (located - t_star).abs();
            assert!(
                err <= 0.004 * h.powi(4) + 1e-13,
                "h = {h}: located {located}, closed form {t_star}, error {err:e}"
            );
            errors.push(err);
        }
        // Fourth order: halving h divides the error by about 16.
        assert!(errors[0] / errors[2] > 64.0, "errors {errors:?}");
    }

    /// A guard that reaches its threshold exactly at the step end is located
    /// there (θ = 1), and a linear one at its root.
    #[test]
    fn illinois_finds_roots_at_and_inside_the_step_end() {
        let no = Mask::<f64, 1>::splat(false);
        let at_end = illinois(
            &|th: P1| P1::from_f64(1.0) - th,
            P1::from_f64(1.0),
            P1::from_f64(0.0),
            no,
        );
        assert_eq!(at_end.0[0], 1.0);
        let g = |th: P1| P1::from_f64(0.25) - th;
        let inside = illinois(&g, P1::from_f64(0.25), P1::from_f64(-0.75), no);
        assert!((inside.0[0] - 0.25).abs() <= 1e-15, "{:?}", inside);
    }

    /// Located times in a window of samples k0..=k1: (k + φ)·dt inside
    /// [k0, k1] in steps, the ends included.
    #[test]
    fn windows_hold_located_times_by_step_and_fraction() {
        let at = |phi: f64| P1::from_f64(phi);
        let holds = |k, phi| in_window(k, 10, 20, at(phi)).lane(0);
        assert!(!holds(8, 1.0));
        assert!(!holds(9, 0.5));
        assert!(holds(9, 1.0));
        assert!(holds(10, 0.0));
        assert!(holds(19, 1.0));
        assert!(holds(20, 0.0));
        assert!(!holds(20, 0.5));
    }
}
