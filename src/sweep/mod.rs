//! Sweeps: the sweep file (spec), designs, validation into a plan, running a
//! plan through a backend with shards and resume, and merging shards.

pub mod design;
pub mod merge;
pub mod plan;
pub mod run;
pub mod spec;

pub use plan::{Factor, SpecError, SweepPlan};
