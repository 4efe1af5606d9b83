//! `bgc build`.

use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The input file.
    pub file: PathBuf,
}

pub fn run(args: Args) -> ExitCode {
    eprintln!("bgc build: not available yet ({})", args.file.display());
    ExitCode::from(2)
}
