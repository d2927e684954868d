//! What the command-line tests share: running the binary and reading its
//! error stream.

use std::process::{Command, Output};

pub fn shiftsweep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shiftsweep"))
        .args(args)
        .output()
        .expect("the binary runs")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
