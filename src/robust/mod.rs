//! Robust design (work in progress, on the `robust-draws` branch): the
//! distributions of uncertain parameters ([`dist`]), a sweep's validated
//! draws ([`draws`]), and the per-point statistics over them ([`stats`]).

pub mod dist;
pub mod draws;
pub mod stats;
