//! `completions SHELL`: the shell's completion script for every command and
//! flag, generated from the command line's own definition (clap_complete), on
//! stdout: `shiftsweep completions bash > ~/.local/share/bash-completion/completions/shiftsweep`.

use clap::CommandFactory;

#[derive(clap::Args)]
pub struct Args {
    /// The shell: bash, zsh, fish, elvish or powershell.
    #[arg(value_enum)]
    shell: clap_complete::Shell,
}

pub fn run(args: &Args) {
    let mut cli = super::Cli::command();
    clap_complete::generate(args.shell, &mut cli, "shiftsweep", &mut std::io::stdout());
}
