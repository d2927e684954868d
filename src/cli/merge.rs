//! `merge`: the parts of a sharded sweep rejoined into the unsharded file.

use std::path::{Path, PathBuf};

use shiftsweep::sweep::merge;

use super::Failure;
use super::args::out_file;

#[derive(clap::Args)]
pub struct Args {
    /// The parts (each with its .meta.json beside it).
    #[arg(required = true)]
    parts: Vec<PathBuf>,
    #[arg(long, value_name = "FILE.csv")]
    out: PathBuf,
}

pub fn run(args: &Args) -> Result<(), Failure> {
    out_file("--out", &args.out)?;
    let parts: Vec<&Path> = args.parts.iter().map(PathBuf::as_path).collect();
    let rows = merge::merge(&parts, &args.out)?;
    eprintln!(
        "{}: {rows} rows from {} parts",
        args.out.display(),
        parts.len()
    );
    Ok(())
}
