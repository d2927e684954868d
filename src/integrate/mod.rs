//! Integrators of the drivetrain model: the lockstep fixed-step RK4 batch (the
//! WGSL kernel's CPU twin) and the adaptive f64 reference with located events.

pub mod lanes;
pub mod lockstep;
pub mod reference;
