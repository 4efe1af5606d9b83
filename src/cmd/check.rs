//! `bgc check FILE [--const NAME=VALUE]...`: parse and elaborate a model, assign
//! causality and derive its causal equations (so that "valid" means "can be
//! simulated"), print every error and warning to stderr and, when the model is valid,
//! a one-line summary to stdout. Exit 0 valid (warnings allowed), 1 errors (including an unreadable file),
//! 2 usage errors (clap).

use bgc_lang::driver::{front_end, Until};
use bgc_lang::elaborate::ElementKind;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// Override a `const` of the model (compile-time number), e.g. `--const n_flex=0`.
    #[arg(long = "const", value_name = "NAME=VALUE", value_parser = parse_const)]
    pub consts: Vec<(String, f64)>,
    /// Also print the elaborated flat graph (parameters, elements, bonds, signals, ...).
    #[arg(long)]
    pub dump: bool,
}

/// `NAME=VALUE` with a numeric value.
pub fn parse_const(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=VALUE, found `{s}`"))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("expected NAME=VALUE, found `{s}`"));
    }
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{}` is not a number", value.trim()))?;
    Ok((name.to_string(), v))
}

fn count(n: usize, what: &str) -> String {
    format!("{n} {what}{}", if n == 1 { "" } else { "s" })
}

pub fn run(args: Args) -> ExitCode {
    // Causality and equations too: derivative causality, nonlinear algebraic loops and
    // inverted laws elaborate fine but cannot be simulated.
    let out = front_end(&args.file, &args.consts, Until::System);
    if !out.diagnostics.is_empty() {
        eprint!("{}", out.rendered());
    }
    let diags = &out.diagnostics;
    match (&out.graph, &out.system) {
        (Some(g), Some(_)) => {
            let mut text = String::new();
            if args.dump {
                text.push_str(&bgc_lang::elaborate::dump(g));
            }
            let states =
                g.elements.iter().filter(|e| e.kind.is_storage()).count() + g.integrators.len();
            let junctions = g
                .elements
                .iter()
                .filter(|e| matches!(e.kind, ElementKind::Zero | ElementKind::One))
                .count();
            let warnings = diags.len();
            text.push_str(&format!(
                "{}: model `{}` is valid: {}, {}, {}, {}{}\n",
                args.file.display(),
                g.name,
                count(g.elements.len(), "element")
                    + &format!(" ({})", count(junctions, "junction")),
                count(g.bonds.len(), "bond"),
                count(states, "state"),
                count(g.params.len(), "parameter"),
                if warnings > 0 {
                    format!(
                        ", {warnings} warning{}",
                        if warnings == 1 { "" } else { "s" }
                    )
                } else {
                    String::new()
                }
            ));
            super::print_stdout(&text, ExitCode::SUCCESS)
        }
        _ => super::failed(&args.file, diags),
    }
}
