//! Robust design: the distributions of uncertain parameters ([`dist`]), a
//! sweep's validated draws ([`draws`]), the statistics over them ([`stats`]),
//! a robust sweep's per-point file ([`summary`]), the one index space of
//! responses and their statistics that downstream commands name ([`column`])
//! and what a nominal-against-robust comparison holds ([`compare`]). A robust sweep runs
//! every design point under the same M draws (common random numbers).

pub mod column;
pub mod compare;
pub mod dist;
pub mod draws;
pub mod stats;
pub mod summary;
