//! The compiled step loops as a test. The AVX2 builds of the lockstep
//! integrator (`lockstep::dispatch::avx2_*`: the step loop, its event passes,
//! their RK4 and Illinois iteration) hold no masked store, and no vector
//! build (AVX2 or AVX-512) a gather or scatter. AMD's Zen 1–3 run
//! `vmaskmovps/pd` and `vpmaskmovd/q` in microcode (14 cycles each on the
//! 2-core EPYC of docs/PERFORMANCE.md's figures, against 1.5 for a plain store), and
//! LLVM 22 folds an accumulator's load, select and store into one unless
//! `lanes::store` writes it. A gather or scatter means LLVM vectorised
//! across something other than the lanes: the 16-lane f32 step loop did
//! so across the three guards (a loop over them, each a compare per lane:
//! 32 gathers and 32 scatters of three values per step), which made it
//! slower than the 8-lane one. Read from the command-line binary with objdump
//! (binutils, which the Rust toolchain links with).
#![cfg(target_arch = "x86_64")]

use std::process::Command;

/// The instructions of the functions whose name contains `builds` that
/// contain one of `what`, and how many such functions there are.
fn offenders(builds: &str, what: &[&str]) -> (usize, Vec<String>) {
    let bin = env!("CARGO_BIN_EXE_shiftsweep");
    let out = Command::new("objdump")
        .args(["-d", "--no-show-raw-insn", "-C", bin])
        .output()
        .expect("objdump runs (binutils)");
    assert!(out.status.success(), "objdump -d {bin} failed");
    let text = String::from_utf8_lossy(&out.stdout);
    let mut found = 0;
    let mut offenders = Vec::new();
    let mut current: Option<&str> = None;
    for line in text.lines() {
        // A function starts at "ADDRESS <NAME>:".
        if let Some(name) = line.strip_suffix(">:").and_then(|l| l.split_once(" <")) {
            current = Some(name.1).filter(|n| n.contains(builds));
            found += usize::from(current.is_some());
        } else if what.iter().any(|w| line.contains(w)) {
            offenders.extend(current.map(|f| format!("{f}: {}", line.trim())));
        }
    }
    (found, offenders)
}

#[test]
fn avx2_step_loops_hold_no_masked_store() {
    let (found, offenders) = offenders("lockstep::dispatch::avx2_", &["maskmov"]);
    // advance, passes, pass_rk4 and locate, in f32 and f64.
    assert!(found >= 8, "expected the 8 AVX2 builds, found {found}");
    assert!(
        offenders.is_empty(),
        "masked stores in the AVX2 step loops (write the accumulator with lanes::store):\n{}",
        offenders.join("\n")
    );
}

#[test]
fn no_step_loop_gathers_or_scatters() {
    let (found, offenders) = offenders("lockstep::dispatch::avx", &["gather", "scatter"]);
    // The four functions in AVX2 and AVX-512, f32 and f64.
    assert!(found >= 16, "expected the 16 vector builds, found {found}");
    assert!(
        offenders.is_empty(),
        "gathers or scatters in the step loops (an operation vectorised across something other than the lanes; write it per item, not as a loop over items):\n{}",
        offenders.join("\n")
    );
}
