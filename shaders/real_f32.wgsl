// Precision prelude: f32. The host puts this (or real_f64.wgsl) in front of
// drivetrain.wgsl; everything there is written in `real`.

alias real = f32;

// Whether the RK4 update is summed with compensation: the CPU twin's
// `Element::COMPENSATED` (the f64 drift without it, 6.7e-12 over a run, is far
// below any error that matters).
const COMPENSATED: bool = true;

// Machine epsilon: the CPU twin's `Element::EPSILON`.
const EPSILON: real = 1.1920928955078125e-7;

// e^r on |r| ≤ ln2/2 and the split ln 2, as the CPU twin's `Element::exp`.
const EXP_LO: real = -87.0;
const LN2_HI: real = 0.69314575;
const LN2_LO: real = 1.4286068e-6;

fn exp_poly(r: real) -> real {
    var p: real = 1.0 / 5040.0;
    p = fma(p, r, 1.0 / 720.0);
    p = fma(p, r, 1.0 / 120.0);
    p = fma(p, r, 1.0 / 24.0);
    p = fma(p, r, 1.0 / 6.0);
    p = fma(p, r, 0.5);
    p = fma(p, r, 1.0);
    return fma(p, r, 1.0);
}

// From the exponent bits, so that no fast-math assumption can fold it away.
fn is_finite(x: real) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}
