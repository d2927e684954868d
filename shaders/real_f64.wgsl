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
    p = p * r + 1.0 / 39916800.0;
    p = p * r + 1.0 / 3628800.0;
    p = p * r + 1.0 / 362880.0;
    p = p * r + 1.0 / 40320.0;
    p = p * r + 1.0 / 5040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    return p * r + 1.0;
}

// Vulkan has no 64-bit bitcast to test the exponent bits; a NaN fails the
// comparison and an infinity exceeds the largest finite double.
fn is_finite(x: real) -> bool {
    return abs(x) <= 1.7976931348623157e308;
}
