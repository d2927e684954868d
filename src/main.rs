//! The `shiftsweep` binary: parses the command line and hands it to
//! [`cli::Cli::run`], which dispatches to one module per command.

use std::process::ExitCode;

use clap::Parser;

mod cli;

fn main() -> ExitCode {
    // Output piped into `head` and closed early ends the process quietly, as
    // for any Unix filter, instead of a panic in println!.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of one signal before any
    // thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // Mesa's Vulkan device-select layer probes the display server to order
    // the adapters (printing errors on a headless machine); the adapter choice
    // here is our own, so the layer is switched off by its documented variable.
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        // SAFETY: no other thread exists yet.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
    cli::Cli::parse().run()
}
