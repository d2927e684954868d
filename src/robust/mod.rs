//! Robust design (work in progress, on the `robust-draws` branch): the
//! distributions of uncertain parameters and their draws ([`dist`]), and the
//! per-point statistics over the draws ([`stats`]).

pub mod dist;
pub mod stats;
