//! The compiled step loops as a test: the AVX2 builds of the lockstep
//! integrator (`lockstep::dispatch::avx2_*`: the step loop, its event passes,
//! their RK4 and Illinois iteration) hold no masked store. AMD's Zen 1–3 run
//! `vmaskmovps/pd` and `vpmaskmovd/q` in microcode (14 cycles each on the
//! 2-core EPYC of docs/PERFORMANCE.md's figures, against 1.5 for a plain store), and
//! LLVM 22 folds an accumulator's load, select and store into one unless
//! `lanes::store` writes it. Read from the command-line binary with objdump
//! (binutils, which the Rust toolchain links with).
#![cfg(target_arch = "x86_64")]

use std::process::Command;

#[test]
fn avx2_step_loops_hold_no_masked_store() {
    let bin = env!("CARGO_BIN_EXE_shiftsweep");
    let out = Command::new("objdump")
        .args(["-d", "--no-show-raw-insn", "-C", bin])
        .output()
        .expect("objdump runs (binutils)");
    assert!(out.status.success(), "objdump -d {bin} failed");
    let text = String::from_utf8_lossy(&out.stdout);
    let mut builds = Vec::new();
    let mut offenders = Vec::new();
    let mut current: Option<&str> = None;
    for line in text.lines() {
        // A function starts at "ADDRESS <NAME>:".
        if let Some(name) = line.strip_suffix(">:").and_then(|l| l.split_once(" <")) {
            current = Some(name.1).filter(|n| n.contains("lockstep::dispatch::avx2_"));
            builds.extend(current);
        } else if line.contains("maskmov") {
            offenders.extend(current.map(|f| format!("{f}: {}", line.trim())));
        }
    }
    // advance, passes, pass_rk4 and locate, in f32 and f64.
    assert!(
        builds.len() >= 8,
        "expected the 8 AVX2 builds in {bin}, found {builds:?}"
    );
    assert!(
        offenders.is_empty(),
        "masked stores in the AVX2 step loops (write the accumulator with lanes::store):\n{}",
        offenders.join("\n")
    );
}
