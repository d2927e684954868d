//! Robust design: the distributions of uncertain parameters ([`dist`]), a
//! sweep's validated draws ([`draws`]), the statistics over them ([`stats`])
//! and a robust sweep's per-point file ([`summary`]). A robust sweep runs
//! every design point under the same M draws (common random numbers).

pub mod dist;
pub mod draws;
pub mod stats;
pub mod summary;
