//! The processor's own rates, read where `bench` runs and just before it
//! times: the clock, and how many f32 fused multiply-adds and vector stores
//! it retires a cycle at each vector width it has. A throughput figure means
//! little without them: a VM's clock moves with its host's load, and an
//! AVX-512 processor may run 512-bit operations at full width (Zen 5, Intel's
//! server cores) or as two 256-bit halves (Zen 4), which bounds what 16 f32
//! lanes can gain over 8 (docs/PERFORMANCE.md).
//!
//! Each rate is a loop of hand-written instructions (`asm!`, so no compiler
//! can change what is timed), timed five times round-robin with the others;
//! the fastest counts (a preempted repetition is only ever slower).
//! - The clock: a chain of dependent integer adds, one a cycle on every
//!   x86_64 core of the last two decades; f = adds / seconds.
//! - FMAs a cycle: twelve independent `vfmadd231ps` chains (more than
//!   latency × pipes = 4 × 2 on any current core, so the pipes, not the
//!   chains, set the rate) on zeros (no denormal assists); cycles =
//!   seconds · f.
//! - Stores a cycle: sixteen `vmovups` of one register to consecutive
//!   addresses of a buffer that stays in L1.

use std::hint::black_box;
use std::time::Instant;

/// What [`measure`] read.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Rates {
    /// The clock in GHz (dependent integer adds a nanosecond).
    pub clock_ghz: f64,
    /// f32 FMAs retired a cycle on 256-bit registers (AVX2 + FMA), if the
    /// processor has them.
    pub fma_256: Option<f64>,
    /// The same on 512-bit registers (AVX-512F).
    pub fma_512: Option<f64>,
    /// 256-bit stores a cycle.
    pub store_256: Option<f64>,
    /// 512-bit stores a cycle.
    pub store_512: Option<f64>,
}

impl Rates {
    /// Whether 512-bit FMAs retire at the 256-bit rate (full-width
    /// datapaths) rather than at half of it (two 256-bit halves), where the
    /// processor has both: above 3/4 of the 256-bit rate is full width.
    pub fn full_width_512(&self) -> Option<bool> {
        Some(self.fma_512? >= 0.75 * self.fma_256?)
    }

    /// One line for a person: the clock and each rate read.
    pub fn line(&self) -> String {
        let mut out = format!("clock {:.2} GHz", self.clock_ghz);
        let pair = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => Some(format!("256-bit {a:.2}, 512-bit {b:.2}")),
            (Some(a), None) => Some(format!("256-bit {a:.2}")),
            _ => None,
        };
        if let Some(f) = pair(self.fma_256, self.fma_512) {
            out += &format!("; f32 FMAs a cycle: {f}");
            match self.full_width_512() {
                Some(true) => out += " (512-bit at full width)",
                Some(false) => out += " (512-bit as two 256-bit halves)",
                None => {}
            }
        }
        if let Some(s) = pair(self.store_256, self.store_512) {
            out += &format!("; stores a cycle: {s}");
        }
        out
    }
}

/// Reads the rates (0.2–0.4 s); `None` off x86_64.
pub fn measure() -> Option<Rates> {
    imp::measure()
}

/// The fastest of [`ROUNDS`] timings of each of `loops`, in seconds, taken
/// round-robin, so that a burst of the host's load that slows one round
/// leaves the others' readings of every loop.
fn fastest<const N: usize>(loops: [&dyn Fn(); N]) -> [f64; N] {
    let mut best = [f64::INFINITY; N];
    for _ in 0..ROUNDS {
        for (b, f) in best.iter_mut().zip(loops) {
            let start = Instant::now();
            f();
            *b = b.min(start.elapsed().as_secs_f64());
        }
    }
    best
}

/// Timings of each loop; the fastest counts.
const ROUNDS: usize = 5;

#[cfg(target_arch = "x86_64")]
mod imp {
    use super::{Rates, black_box, fastest};
    use std::arch::asm;

    /// Loop trips of each timing: about 10 ms of adds and 5–25 ms of FMAs
    /// or stores at a few GHz (five rounds: 0.2–0.4 s in all).
    const ADD_TRIPS: u64 = 8_000_000;
    const FMA_TRIPS: u64 = 2_500_000;
    const STORE_TRIPS: u64 = 2_000_000;

    pub(super) fn measure() -> Option<Rates> {
        let avx2 = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
        let avx512 = is_x86_feature_detected!("avx512f");
        let none = || {};
        // SAFETY: each build runs only where the processor has its features.
        let (f256, f512) = (
            || unsafe { fma_256(FMA_TRIPS) },
            || unsafe { fma_512(FMA_TRIPS) },
        );
        let (s256, s512) = (
            || unsafe { store_256(STORE_TRIPS) },
            || unsafe { store_512(STORE_TRIPS) },
        );
        let t = fastest([
            &|| adds(ADD_TRIPS),
            if avx2 { &f256 } else { &none },
            if avx512 { &f512 } else { &none },
            if avx2 { &s256 } else { &none },
            if avx512 { &s512 } else { &none },
        ]);
        let hz = 4.0 * ADD_TRIPS as f64 / t[0];
        let per_cycle = |has: bool, trips: u64, per_trip: f64, s: f64| {
            has.then(|| per_trip * trips as f64 / (s * hz))
        };
        Some(Rates {
            clock_ghz: hz * 1e-9,
            fma_256: per_cycle(avx2, FMA_TRIPS, 12.0, t[1]),
            fma_512: per_cycle(avx512, FMA_TRIPS, 12.0, t[2]),
            store_256: per_cycle(avx2, STORE_TRIPS, 16.0, t[3]),
            store_512: per_cycle(avx512, STORE_TRIPS, 16.0, t[4]),
        })
    }

    /// `n` trips of four dependent adds.
    fn adds(n: u64) {
        let (mut x, mut i) = (0u64, n);
        // SAFETY: registers only.
        unsafe {
            asm!(
                "2:",
                "add {x}, 1",
                "add {x}, 1",
                "add {x}, 1",
                "add {x}, 1",
                "dec {i}",
                "jnz 2b",
                x = inout(reg) x,
                i = inout(reg) i,
                options(nomem, nostack),
            );
        }
        black_box((x, i));
    }

    /// The instruction that zeroes a register of the width: `vxorps` on ymm
    /// (AVX), `vpxord` on zmm (AVX-512F; `vxorps zmm` would need AVX512DQ,
    /// which the timing does not check).
    macro_rules! zero {
        ("ymm") => {
            "vxorps "
        };
        ("zmm") => {
            "vpxord "
        };
    }

    /// Twelve FMA chains `r_k ← r_k·m + c` on registers `$r`0–11, with m
    /// and c in `$r`12 and `$r`13, all zero.
    macro_rules! fmas {
        ($r:tt) => {
            fmas!($r; "0" "1" "2" "3" "4" "5" "6" "7" "8" "9" "10" "11")
        };
        ($r:tt; $($k:literal)*) => {
            concat!(
                zero!($r), $r, "12, ", $r, "12, ", $r, "12\n",
                zero!($r), $r, "13, ", $r, "13, ", $r, "13\n",
                "2:\n",
                $("vfmadd231ps ", $r, $k, ", ", $r, "12, ", $r, "13\n",)*
                "dec rcx\n",
                "jnz 2b",
            )
        };
    }

    /// Sixteen stores of register `$r`0: to `{p}` and to the 15 `$w`-byte
    /// slots after it.
    macro_rules! stores {
        ($r:tt, $w:literal) => {
            stores!($r, $w; "1" "2" "3" "4" "5" "6" "7" "8" "9" "10" "11" "12" "13" "14" "15")
        };
        ($r:tt, $w:literal; $($k:literal)*) => {
            concat!(
                zero!($r), $r, "0, ", $r, "0, ", $r, "0\n",
                "2:\n",
                "vmovups [{p}], ", $r, "0\n",
                $("vmovups [{p} + ", $w, "*", $k, "], ", $r, "0\n",)*
                "dec rcx\n",
                "jnz 2b",
            )
        };
    }

    /// Sixteen slots of 64 bytes, on a cache line of its own.
    #[repr(align(64))]
    struct Slots([u8; 16 * 64]);

    // Every vector register is caller-saved in the C ABI, so
    // `clobber_abi("C")` names those the loops write; with it, the trip
    // count's register is named too (rcx).

    #[target_feature(enable = "avx2,fma")]
    unsafe fn fma_256(mut i: u64) {
        // SAFETY: registers only; the caller checked the features.
        unsafe {
            asm!(
                fmas!("ymm"),
                inout("rcx") i,
                clobber_abi("C"),
                options(nomem, nostack),
            );
        }
        black_box(i);
    }

    #[target_feature(enable = "avx512f")]
    unsafe fn fma_512(mut i: u64) {
        // SAFETY: registers only; every instruction is AVX-512F (`vpxord`,
        // `vfmadd231ps zmm`), which the caller checked.
        unsafe {
            asm!(
                fmas!("zmm"),
                inout("rcx") i,
                clobber_abi("C"),
                options(nomem, nostack),
            );
        }
        black_box(i);
    }

    #[target_feature(enable = "avx2")]
    unsafe fn store_256(mut i: u64) {
        let mut slots = Slots([0; 16 * 64]);
        // SAFETY: the stores stay inside `slots` (16 × 32 of its 1,024 bytes).
        unsafe {
            asm!(
                stores!("ymm", "32"),
                inout("rcx") i,
                p = in(reg) slots.0.as_mut_ptr(),
                clobber_abi("C"),
                options(nostack),
            );
        }
        black_box((&slots, i));
    }

    #[target_feature(enable = "avx512f")]
    unsafe fn store_512(mut i: u64) {
        let mut slots = Slots([0; 16 * 64]);
        // SAFETY: the stores stay inside `slots` (16 × 64 bytes); every
        // instruction is AVX-512F (`vpxord`, `vmovups zmm`), which the caller
        // checked.
        unsafe {
            asm!(
                stores!("zmm", "64"),
                inout("rcx") i,
                p = in(reg) slots.0.as_mut_ptr(),
                clobber_abi("C"),
                options(nostack),
            );
        }
        black_box((&slots, i));
    }

    /// The 512-bit loops use AVX-512F instructions only (the processor is
    /// checked for avx512f alone): no `vxorps`/`vandps`/`vorps` on zmm,
    /// which are AVX512DQ.
    #[cfg(test)]
    #[test]
    fn the_512_bit_loops_need_only_avx512f() {
        for text in [fmas!("zmm"), stores!("zmm", "64")] {
            for dq in ["vxorps", "vandps", "vorps", "vxorpd"] {
                assert!(!text.contains(dq), "{dq} in {text}");
            }
            assert!(text.contains("vpxord zmm"), "{text}");
        }
        assert!(fmas!("ymm").contains("vxorps ymm"));
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    pub(super) fn measure() -> Option<super::Rates> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_are_read_and_named() {
        let Some(r) = measure() else { return };
        // A clock between 0.3 and 10 GHz, and rates a core can retire:
        // loose bounds, since a shared machine's timings are noisy; what
        // is checked is that each loop ran what it was meant to.
        assert!((0.3..10.0).contains(&r.clock_ghz), "{r:?}");
        for x in [r.fma_256, r.fma_512, r.store_256, r.store_512]
            .into_iter()
            .flatten()
        {
            assert!((0.05..8.0).contains(&x), "{r:?}");
        }
        #[cfg(target_arch = "x86_64")]
        assert_eq!(
            r.fma_512.is_some(),
            std::arch::is_x86_feature_detected!("avx512f")
        );
        let line = r.line();
        assert!(line.starts_with("clock "), "{line}");
        if r.fma_512.is_some() && r.fma_256.is_some() {
            assert!(line.contains("512-bit"), "{line}");
        }
    }

    #[test]
    fn width_verdict() {
        let r = |f256, f512| Rates {
            clock_ghz: 3.0,
            fma_256: Some(f256),
            fma_512: f512,
            store_256: None,
            store_512: None,
        };
        assert_eq!(r(1.9, Some(1.8)).full_width_512(), Some(true));
        assert_eq!(r(1.9, Some(0.8)).full_width_512(), Some(false));
        assert_eq!(r(1.9, None).full_width_512(), None);
        assert!(r(1.9, Some(0.8)).line().contains("two 256-bit halves"));
        assert!(r(1.9, Some(1.8)).line().contains("full width"));
    }
}
