//! Robust design (work in progress, on the `robust-draws` branch): the
//! distributions of uncertain parameters ([`dist`]), a sweep's validated
//! draws ([`draws`]), the statistics over them ([`stats`]) and a sweep's
//! per-point file ([`summary`]).

pub mod dist;
pub mod draws;
pub mod stats;
pub mod summary;
