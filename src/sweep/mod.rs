//! Sweeps: the sweep file (spec), designs, validation into a plan, running a
//! plan through a backend with shards and resume, a robust sweep's per-point
//! file, where a sharded sweep's parts stand, merging them, and the meta
//! file beside every results file.

pub mod design;
pub mod error;
pub mod expr;
pub mod fit_choice;
pub mod merge;
pub mod meta;
pub mod objective;
pub mod parts;
pub mod plan;
pub mod points;
pub mod run;
pub mod shard;
pub mod shipped;
pub mod spec;

pub use fit_choice::{FitSettings, ModelChoice, Order};
pub use meta::Meta;
pub use plan::{Coding, Factor, SpecError, SweepPlan};
