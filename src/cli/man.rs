//! `man`: the manual page (roff), generated from the command line's own
//! definition (clap_mangen), on stdout: `shiftsweep man > shiftsweep.1`,
//! then `man ./shiftsweep.1`.

use clap::CommandFactory;

use super::Failure;

pub fn run() -> Result<(), Failure> {
    let page = clap_mangen::Man::new(super::Cli::command());
    page.render(&mut std::io::stdout().lock())?;
    Ok(())
}
