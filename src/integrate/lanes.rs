//! Lane packs: W runs' values of one quantity side by side, with the element-wise
//! arithmetic, comparisons and selects the lockstep integrator is written in.
//!
//! Every operation is a loop over a fixed-size array marked `#[inline(always)]`,
//! so inside a function compiled for AVX-512 or AVX2 (see `lockstep::dispatch`)
//! each becomes one or two vector instructions. The integrator reads like the
//! WGSL kernel, one lane's scalar code, with `select` where the kernel has it.

// Index loops over lanes mirror the WGSL kernel's.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// The element type of a pack: f32 or f64.
pub trait Element:
    Copy
    + Default
    + PartialOrd
    + Send
    + Sync
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + 'static
{
    /// The precision this element type integrates in.
    const PRECISION: crate::metrics::Precision;
    /// The machine epsilon of the type (twice its unit roundoff).
    const EPSILON: f64;
    /// Whether the RK4 update y + h/6·Σ is summed with compensation (Kahan).
    /// Each step rounds y once, by at most u = EPSILON/2 of |y|; over the
    /// N = t_end/dt = 60,000 steps of a run at 1 ms that drifts by at most
    /// N·u = 3.6e-3 of |y| in f32 (36 times the budget's 1e-4 for rounding
    /// over a run, so f32 compensates) but 6.7e-12 in f64: 7 times below the
    /// smallest median RK4 error against the reference at 1 ms (4.7e-11, the
    /// clutch energy's) and eight orders below the reference tolerance
    /// (1e-3), so f64 does not (measured: its responses move by at most
    /// 2.1e-12, and it runs 45–60 % faster: 606–670 against 416 runs/s here).
    const COMPENSATED: bool;
    /// The unsigned integer of the type's width: a mask lane is all ones
    /// (true) or all zeros (false) in it, as a vector compare leaves it.
    type Bits: Copy
        + Default
        + PartialEq
        + Send
        + Sync
        + std::fmt::Debug
        + BitAnd<Output = Self::Bits>
        + BitOr<Output = Self::Bits>
        + Not<Output = Self::Bits>
        + 'static;
    /// The all-ones lane.
    const ONES: Self::Bits;
    fn to_bits(self) -> Self::Bits;
    fn from_bits(b: Self::Bits) -> Self;
    fn from_f64(x: f64) -> Self;
    fn to_f64(self) -> f64;
    fn sqrt(self) -> Self;
    /// self·a + b with one rounding (IEEE 754 fusedMultiplyAdd). Every
    /// `a.mul_add(b, c)` of the step loop stands where it had a·b + c, in
    /// the same order; fused, it rounds once instead of twice, which only
    /// shrinks its error, and it is one instruction instead of two. The f32
    /// step on the 2-core AVX-512 Xeon: a fifth fewer instructions, 1,061–1,139
    /// against 932–944 runs/s (`bench --backend cpu --runs 4096`). The f64
    /// step there spilled more with FMA and ran slower (557–673 against
    /// 689–694, with the old byte-per-lane masks); on the 2-core AVX2 EPYC,
    /// with lane-wide masks, FMA takes the f64 step from 2,879 to 2,368
    /// instructions and leaves no scalar code in it (unfused, the vectoriser
    /// had split some packs into scalar lanes), and f64 went from 0.43 to
    /// 0.50 of the f32 throughput measured in the same calls (f32 unchanged).
    /// The baseline build calls the correctly rounded software fma.
    fn mul_add(self, a: Self, b: Self) -> Self;
    fn max(self, o: Self) -> Self;
    fn min(self, o: Self) -> Self;
    fn abs(self) -> Self;
    fn is_finite(self) -> bool;
    fn exp(self) -> Self;
}

/// Implements [`Element`] for a float type. e^x (for x ≤ 0, clamped below) is
/// Cody–Waite reduction x = n·ln2 + r, |r| ≤ ln2/2, a Taylor polynomial for
/// e^r and 2^n built from the exponent bits: branch-free and free of
/// float-to-int casts (Rust's saturating `as` is scalar code), so it
/// vectorises; relative error below 2 ulp of the type. The polynomial has
/// `$terms` Taylor coefficients 1/k!, k = 0 … `$terms` − 1: enough that the
/// first omitted term, (ln2/2)^terms / terms!, is below one ulp of the type.
/// Each k! is exact in the type, so each coefficient is the correctly rounded
/// 1/k! that the WGSL preludes write as literals.
macro_rules! element_impl {
    ($t:ident, $bits:ident, $precision:ident, $compensated:expr, $mant:expr, $bias:expr, $lo:expr, $ln2_hi:expr, $ln2_lo:expr, $terms:expr) => {
        impl Element for $t {
            const PRECISION: crate::metrics::Precision = crate::metrics::Precision::$precision;
            const EPSILON: f64 = $t::EPSILON as f64;
            const COMPENSATED: bool = $compensated;
            type Bits = $bits;
            const ONES: $bits = $bits::MAX;
            #[inline(always)]
            fn to_bits(self) -> $bits {
                $t::to_bits(self)
            }
            #[inline(always)]
            fn from_bits(b: $bits) -> Self {
                $t::from_bits(b)
            }
            #[inline(always)]
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                $t::sqrt(self)
            }
            #[inline(always)]
            fn mul_add(self, a: Self, b: Self) -> Self {
                $t::mul_add(self, a, b)
            }
            #[inline(always)]
            fn max(self, o: Self) -> Self {
                if self > o { self } else { o }
            }
            #[inline(always)]
            fn min(self, o: Self) -> Self {
                if self < o { self } else { o }
            }
            #[inline(always)]
            fn abs(self) -> Self {
                $t::abs(self)
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                $t::is_finite(self)
            }
            #[inline(always)]
            fn exp(self) -> Self {
                let x = Element::min(Element::max(self, $lo), 0.0);
                let n = x.mul_add(std::f64::consts::LOG2_E as $t, 0.5).floor();
                let r = (-n).mul_add($ln2_lo, (-n).mul_add($ln2_hi, x));
                const COEFFS: [$t; $terms] = {
                    let mut c = [0.0; $terms];
                    let mut factorial: $t = 1.0;
                    let mut k = 0;
                    while k < $terms {
                        if k > 0 {
                            factorial *= k as $t;
                        }
                        c[k] = 1.0 / factorial;
                        k += 1;
                    }
                    c
                };
                let mut p: $t = 0.0;
                for &c in COEFFS.iter().rev() {
                    p = p.mul_add(r, c);
                }
                // 2^mant + (n + bias) holds the biased exponent n + bias in its low
                // mantissa bits; shifted into the exponent field it is 2^n.
                let magic: $t = (1u64 << $mant) as $t;
                let biased = (n + $bias as $t + magic).to_bits() - magic.to_bits();
                p * <$t>::from_bits(biased << $mant)
            }
        }
    };
}

element_impl!(
    f32,
    u32,
    F32,
    true,
    23,
    127,
    -87.0,
    0.693_145_75,
    1.428_606_8e-6,
    8
);

element_impl!(
    f64,
    u64,
    F64,
    false,
    52,
    1023,
    -708.0,
    6.931_471_803_691_238e-1,
    1.908_214_929_270_587_7e-10,
    13
);

/// W values of one quantity, one per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pack<E, const W: usize>(pub [E; W]);

/// W booleans, one per lane, each all ones or all zeros in the width of E:
/// the form a vector compare leaves in a register, so that compares, the
/// logic between them and `select` stay vector instructions (a `[bool; W]`
/// had LLVM move each lane through a byte: `vpextrb`, `vmaskmov`, scalar
/// code around them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mask<E: Element, const W: usize>(pub [E::Bits; W]);

impl<E: Element, const W: usize> Default for Pack<E, W> {
    fn default() -> Self {
        Pack([E::default(); W])
    }
}

impl<E: Element, const W: usize> Pack<E, W> {
    #[inline(always)]
    pub fn splat(x: E) -> Self {
        Pack([x; W])
    }
    #[inline(always)]
    pub fn from_f64(x: f64) -> Self {
        Pack([E::from_f64(x); W])
    }
    #[inline(always)]
    fn map(self, f: impl Fn(E) -> E) -> Self {
        let mut out = self.0;
        for v in out.iter_mut() {
            *v = f(*v);
        }
        Pack(out)
    }
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(E, E) -> E) -> Self {
        let mut out = self.0;
        for (v, w) in out.iter_mut().zip(o.0) {
            *v = f(*v, w);
        }
        Pack(out)
    }
    #[inline(always)]
    fn cmp(self, o: Self, f: impl Fn(E, E) -> bool) -> Mask<E, W> {
        let mut out = [E::Bits::default(); W];
        for i in 0..W {
            out[i] = Mask::<E, W>::lane_of(f(self.0[i], o.0[i]));
        }
        Mask(out)
    }
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        self.map(E::sqrt)
    }
    /// self·a + b in every lane ([`Element::mul_add`]): a vector FMA where
    /// the step loop is compiled for AVX-512 or AVX2+FMA and the correctly
    /// rounded software fma elsewhere (the same bits either way).
    #[inline(always)]
    pub fn mul_add(self, a: Self, b: Self) -> Self {
        let mut out = self.0;
        for i in 0..W {
            out[i] = E::mul_add(self.0[i], a.0[i], b.0[i]);
        }
        Pack(out)
    }
    #[inline(always)]
    pub fn exp(self) -> Self {
        self.map(E::exp)
    }
    #[inline(always)]
    pub fn abs(self) -> Self {
        self.map(E::abs)
    }
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        self.zip(o, E::max)
    }
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        self.zip(o, E::min)
    }
    /// clamp(x, lo, hi) as WGSL defines it: min(max(x, lo), hi).
    #[inline(always)]
    pub fn clamp(self, lo: Self, hi: Self) -> Self {
        self.max(lo).min(hi)
    }
    #[inline(always)]
    pub fn lt(self, o: Self) -> Mask<E, W> {
        self.cmp(o, |a, b| a < b)
    }
    #[inline(always)]
    pub fn le(self, o: Self) -> Mask<E, W> {
        self.cmp(o, |a, b| a <= b)
    }
    #[inline(always)]
    pub fn ge(self, o: Self) -> Mask<E, W> {
        self.cmp(o, |a, b| a >= b)
    }
    #[inline(always)]
    pub fn gt(self, o: Self) -> Mask<E, W> {
        self.cmp(o, |a, b| a > b)
    }
    #[inline(always)]
    pub fn eq(self, o: Self) -> Mask<E, W> {
        self.cmp(o, |a, b| a == b)
    }
    #[inline(always)]
    pub fn ne(self, o: Self) -> Mask<E, W> {
        self.cmp(o, |a, b| a != b)
    }
    #[inline(always)]
    pub fn is_finite(self) -> Mask<E, W> {
        let mut out = [E::Bits::default(); W];
        for i in 0..W {
            out[i] = Mask::<E, W>::lane_of(self.0[i].is_finite());
        }
        Mask(out)
    }
    /// WGSL's select(f, t, c): t where c, else f, as the bitwise blend
    /// (t & c) | (f & !c) (one vector blend).
    #[inline(always)]
    pub fn select(c: Mask<E, W>, t: Self, f: Self) -> Self {
        let mut out = f.0;
        for i in 0..W {
            let m = c.0[i];
            out[i] = E::from_bits((t.0[i].to_bits() & m) | (f.0[i].to_bits() & !m));
        }
        Pack(out)
    }
}

/// `*dst = value` as one whole-register store, for a pack or mask updated
/// from itself (`acc.max(x)`, `select(m, x, acc)`, `acc | m`). LLVM 22 folds
/// store(select(m, x, load p), p) into a masked store, which on AVX2 is
/// `vmaskmovps`: microcoded on AMD Zen 1–3, 14 cycles each on the EPYC here
/// against 1.5 for a plain store (llvm-project #213195, fixed after LLVM 22
/// by #214187). The compiler fence between the load and the store is a side
/// effect on the store's chain, so the fold does not apply; it emits no
/// instruction and changes no bits.
#[inline(always)]
pub fn store<T>(value: T, dst: &mut T) {
    std::sync::atomic::compiler_fence(std::sync::atomic::Ordering::SeqCst);
    *dst = value;
}

impl<E: Element, const W: usize> Mask<E, W> {
    /// The lane for `b`: all ones or all zeros.
    #[inline(always)]
    fn lane_of(b: bool) -> E::Bits {
        if b { E::ONES } else { E::Bits::default() }
    }

    #[inline(always)]
    pub fn splat(b: bool) -> Self {
        Mask([Self::lane_of(b); W])
    }

    /// Lane `i`'s boolean.
    #[inline(always)]
    pub fn lane(self, i: usize) -> bool {
        self.0[i] != E::Bits::default()
    }

    /// Whether any lane is set: a group-wide branch (the one kind the
    /// lockstep integrator takes, around its rare event passes). An OR over
    /// the lanes, which the vectoriser reduces without a branch per lane.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.0.iter().fold(E::Bits::default(), |acc, &b| acc | b) != E::Bits::default()
    }

    /// Whether every lane is set: a group-wide branch.
    #[inline(always)]
    pub fn all(self) -> bool {
        self.0.iter().fold(E::ONES, |acc, &b| acc & b) == E::ONES
    }

    /// Lane by lane `f(self, o)`.
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(E::Bits, E::Bits) -> E::Bits) -> Self {
        let mut out = self.0;
        for (a, b) in out.iter_mut().zip(o.0) {
            *a = f(*a, b);
        }
        Mask(out)
    }
}

macro_rules! binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<E: Element, const W: usize> $tr for Pack<E, W> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}
binop!(Add, add, +);
binop!(Sub, sub, -);
binop!(Mul, mul, *);
binop!(Div, div, /);

impl<E: Element, const W: usize> AddAssign for Pack<E, W> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<E: Element, const W: usize> Neg for Pack<E, W> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl<E: Element, const W: usize> BitAnd for Mask<E, W> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        self.zip(o, |a, b| a & b)
    }
}

impl<E: Element, const W: usize> BitOr for Mask<E, W> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        self.zip(o, |a, b| a | b)
    }
}

impl<E: Element, const W: usize> Not for Mask<E, W> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        let mut out = self.0;
        for a in out.iter_mut() {
            *a = !*a;
        }
        Mask(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_is_accurate_over_its_range() {
        let mut worst32 = 0.0f64;
        let mut worst64 = 0.0f64;
        for i in 0..=20_000 {
            let x = -80.0 * i as f64 / 20_000.0;
            let e = x.exp();
            worst64 = worst64.max(((Element::exp(x) - e) / e).abs());
            let x32 = x as f32;
            let e32 = (x32 as f64).exp();
            worst32 = worst32.max(((Element::exp(x32) as f64 - e32) / e32).abs());
        }
        assert!(worst64 < 4.0 * f64::EPSILON, "f64 exp error {worst64}");
        assert!(
            worst32 < 4.0 * f32::EPSILON as f64,
            "f32 exp error {worst32}"
        );
    }

    #[test]
    fn select_and_compare() {
        let a = Pack::<f32, 4>([1.0, -2.0, 3.0, 0.0]);
        let z = Pack::splat(0.0);
        let m = a.lt(z);
        assert_eq!(m, Mask([0, u32::MAX, 0, 0]));
        assert!(m.any() && !m.all() && m.lane(1) && !m.lane(0));
        assert_eq!(Pack::select(m, z, a), Pack([1.0, 0.0, 3.0, 0.0]));
        assert_eq!(a.max(z).0, [1.0, 0.0, 3.0, 0.0]);
    }
}
