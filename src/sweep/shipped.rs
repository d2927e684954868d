//! The sweep files shipped in `sweeps/` that commands use without a path,
//! embedded so they work from any directory.

use super::SweepPlan;

/// The seed paper's two pipelines (`run` without a sweep file): (path, text).
pub const PAPER: [(&str, &str); 2] = [
    (
        "sweeps/paper-upshift-bbd.toml",
        include_str!("../../sweeps/paper-upshift-bbd.toml"),
    ),
    (
        "sweeps/paper-downshift-bbd.toml",
        include_str!("../../sweeps/paper-downshift-bbd.toml"),
    ),
];

/// The shipped upshift grid (`bench`'s default plan).
pub fn upshift_grid() -> SweepPlan {
    SweepPlan::parse(
        include_str!("../../sweeps/upshift-grid.toml"),
        "sweeps/upshift-grid.toml",
    )
    .expect("the shipped upshift grid is valid")
}

/// The shipped 32³ downshift grid.
pub fn downshift_grid() -> SweepPlan {
    SweepPlan::parse(
        include_str!("../../sweeps/downshift-grid.toml"),
        "sweeps/downshift-grid.toml",
    )
    .expect("the shipped downshift grid is valid")
}

/// The shipped paper pipelines as plans.
pub fn paper() -> Vec<SweepPlan> {
    PAPER
        .iter()
        .map(|(file, text)| SweepPlan::parse(text, file).expect("the shipped sweeps are valid"))
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn shipped_sweeps_are_valid() {
        assert_eq!(super::paper().len(), 2);
        assert!(super::upshift_grid().runs() > 0);
    }
}
