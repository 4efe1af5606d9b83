//! `bgc check FILE`.

use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
}

pub fn run(args: Args) -> ExitCode {
    let _ = args.file;
    ExitCode::from(2)
}
