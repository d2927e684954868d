//! What the tests share: running the binary, reading its error stream,
//! killing a sweep mid-run, and a response against the reference's.

use std::path::Path;
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

/// Asserts an f64 lockstep response `x` of model `m` within the f64
/// reference's tolerance (`budget::reference_tolerance`) of the reference's
/// `y`.
pub fn assert_near_reference(
    m: &shiftsweep::model::Model,
    r: shiftsweep::metrics::Response,
    x: f64,
    y: f64,
    what: &str,
) {
    use shiftsweep::integrate::{Precision, budget};
    let tol = budget::reference_tolerance(m, r, y, Precision::F64, 0.0);
    assert!(
        (x - y).abs() <= tol,
        "{what}, {}: {x} vs {y} (tolerance {tol:e})",
        r.name()
    );
}

pub fn shiftsweep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shiftsweep"))
        .args(args)
        .output()
        .expect("the binary runs")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `shiftsweep COMMAND SPEC FLAG OUT --backend cpu --quiet` (`sweep` with
/// `--out`, `run` with `--out-dir`), which must succeed.
pub fn on_cpu(command: &str, spec: &Path, flag: &str, out: &Path) {
    let o = shiftsweep(&[
        command,
        spec.to_str().unwrap(),
        flag,
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Whether the GPU tests must find an adapter (`SHIFTSWEEP_REQUIRE_GPU=1`,
/// set by `.ci/run`, where lavapipe is installed): then a missing adapter
/// fails the test instead of skipping it.
pub fn require_gpu() -> bool {
    std::env::var("SHIFTSWEEP_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

/// The one skip of a GPU test: a note on stderr, or a failure when
/// [`require_gpu`].
pub fn skip_gpu(why: &str) {
    assert!(!require_gpu(), "SHIFTSWEEP_REQUIRE_GPU=1, but {why}");
    eprintln!("skipped: {why}");
}

/// Waits until the partial file `partial` holds more than `rows` lines (a
/// minute at most), then kills `child` with SIGKILL and reaps it.
pub fn kill_after_rows(child: &mut Child, partial: &Path, rows: usize) {
    let start = Instant::now();
    loop {
        let written = std::fs::read_to_string(partial)
            .map(|t| t.lines().count())
            .unwrap_or(0);
        if written > rows || start.elapsed() > Duration::from_secs(60) {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
}
