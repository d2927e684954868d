//! shiftsweep: batched shift-strategy sweeps of a helicopter two-speed
//! drivetrain (MODEL.md), integrated in lockstep, validated against an f64
//! reference, reduced to shift-quality responses.

pub mod backend;
pub mod bench;
pub mod calibrate;
pub mod gpu;
pub mod integrate;
pub mod map;
pub mod metrics;
pub mod model;
pub mod optimize;
pub mod pipeline;
pub mod report;
pub mod results;
pub mod robust;
pub mod rsm;
pub mod sensitivity;
pub mod slurm;
pub mod suggest;
pub mod sweep;
pub mod validate;
pub mod workprecision;
