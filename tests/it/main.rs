//! The integration tests, one module per area, in one test binary (one link
//! of the library and its dependencies instead of one per file).

mod common;

mod architecture;
mod calibrate;
mod cli;
mod cli_fit;
mod cli_gpu;
mod cli_optimize;
mod codegen;
mod continuity;
mod fidelity;
mod governor;
mod gpu;
mod map;
mod objectives;
mod optimize;
mod physics;
mod report_html;
mod robust;
mod rsm;
mod sensitivity;
mod slurm;
mod sweep;
