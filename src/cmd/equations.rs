//! `bgc equations FILE [--json] [--const NAME=VALUE]...`: elaborates a model, assigns
//! causality and prints the ordered causal equations, one assignment a line in the
//! modeller's names (or the whole equation IR as JSON with `--json`). Diagnostics go to
//! stderr. Exit 0 success (warnings allowed), 1 errors in the model, 2 usage errors.

use super::check::parse_const;
use bgc_lang::driver::{front_end, Until};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// Print the equation IR as JSON instead of the readable listing.
    #[arg(long)]
    pub json: bool,
    /// Override a `const` of the model (compile-time number), e.g. `--const n_flex=0`.
    #[arg(long = "const", value_name = "NAME=VALUE", value_parser = parse_const)]
    pub consts: Vec<(String, f64)>,
}

pub fn run(args: Args) -> ExitCode {
    let out = front_end(&args.file, &args.consts, Until::System);
    if !out.diagnostics.is_empty() {
        eprint!("{}", out.rendered());
    }
    match &out.system {
        Some(s) => {
            if args.json {
                match serde_json::to_string_pretty(s) {
                    Ok(text) => super::print_stdout(&format!("{text}\n"), ExitCode::SUCCESS),
                    Err(e) => {
                        eprintln!("bgc equations: cannot write JSON: {e}");
                        ExitCode::from(1)
                    }
                }
            } else {
                super::print_stdout(&s.display(), ExitCode::SUCCESS)
            }
        }
        None => super::failed(&args.file, &out.diagnostics),
    }
}
