// Precision prelude: f64 (adapters with SHADER_F64). The host puts this (or
// real_f32.wgsl) in front of drivetrain.wgsl; everything there is written in
// `real`.

alias real = f64;

// Whether the RK4 update is summed with compensation: the CPU twin's
// `Element::COMPENSATED` (the f64 drift without it, 6.7e-12 over a run, is far
// below any error that matters).
const COMPENSATED: bool = false;

// Machine epsilon: the CPU twin's `Element::EPSILON`.
const EPSILON: real = 2.220446049250313e-16;

// e^r on |r| ≤ ln2/2 and the split ln 2, as the CPU twin's `Element::exp`.
const EXP_LO: real = -708.0;
const LN2_HI: real = 6.931471803691238e-1;
const LN2_LO: real = 1.9082149292705877e-10;

fn exp_poly(r: real) -> real {
    var p: real = 1.0 / 479001600.0;
    p = fma(p, r, 1.0 / 39916800.0);
    p = fma(p, r, 1.0 / 3628800.0);
    p = fma(p, r, 1.0 / 362880.0);
    p = fma(p, r, 1.0 / 40320.0);
    p = fma(p, r, 1.0 / 5040.0);
    p = fma(p, r, 1.0 / 720.0);
    p = fma(p, r, 1.0 / 120.0);
    p = fma(p, r, 1.0 / 24.0);
    p = fma(p, r, 1.0 / 6.0);
    p = fma(p, r, 0.5);
    p = fma(p, r, 1.0);
    return fma(p, r, 1.0);
}

// From the exponent bits, as the f32 prelude: Vulkan lets a compiler assume
// no NaN or infinity unless SignedZeroInfNanPreserve is declared (naga
// declares nothing), so a float comparison such as |x| ≤ DBL_MAX may fold to
// true; the integer test cannot. The bitcast to u64 needs SHADER_INT64, which
// the f64 kernel requires with SHADER_F64 (naga bitcasts only between types
// of one size and shape, so not to vec2<u32>).
fn is_finite(x: real) -> bool {
    return (bitcast<u64>(x) & 0x7ff0000000000000lu) != 0x7ff0000000000000lu;
}
