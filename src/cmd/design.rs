//! `bgc design KIND --range NAME=LO:HI ... [-o FILE]`: writes an experiment design as
//! CSV.
//!
//! Columns: one per factor under its own name in natural units (what `bgc sweep
//! --points` reads as parameter values), then the same factors in coded units under
//! `NAME.coded` (`-1` at LO, `+1` at HI). `--units natural` leaves the coded columns
//! out, `--units coded` the natural ones. `bgc fit` recognises the `.coded` columns
//! and takes the coding from them. One line per run, in the design's order
//! (factorials in Yates order). The design's description goes to standard error.
//!
//! Exit codes: 0 written; 2 bad arguments (a range without width, an unknown
//! generator letter, ...), with a message saying what to change.

use std::path::PathBuf;
use std::process::ExitCode;

use bgc_runtime::doe::design::{self, Alpha, Design, Generator};
use bgc_runtime::doe::Factor;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Kind {
    /// Two-level full factorial 2^k in Yates order.
    Factorial,
    /// Two-level fractional factorial 2^(k-p) from `--generator`s.
    Fractional,
    /// Central composite design (`--alpha`, `--centre`).
    Ccd,
    /// Box-Behnken design, 3 to 5 factors (`--centre`).
    BoxBehnken,
    /// Latin hypercube (`--runs`, `--seed`).
    Lhs,
    /// The thesis's 17-point design for two factors.
    Thesis17,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Units {
    Both,
    Natural,
    Coded,
}

#[derive(clap::Args)]
pub struct Args {
    /// Which design.
    #[arg(value_enum)]
    pub kind: Kind,
    /// A factor and its range: coded -1 at LO, +1 at HI (repeatable, in order; the
    /// first is factor A of the generators).
    #[arg(long = "range", value_name = "NAME=LO:HI", required = true)]
    pub ranges: Vec<String>,
    /// Generator of a fractional factorial, e.g. `D=ABC` or `E=-ABD` (repeatable).
    #[arg(long = "generator", value_name = "LETTER=WORD")]
    pub generators: Vec<String>,
    /// Axial distance of a central composite design: `rotatable` ((2^k)^(1/4)),
    /// `face-centred` (1) or a number.
    #[arg(long, default_value = "rotatable")]
    pub alpha: String,
    /// Centre points of a central composite or Box-Behnken design.
    #[arg(long, default_value_t = 1)]
    pub centre: usize,
    /// Runs of a Latin hypercube.
    #[arg(long)]
    pub runs: Option<usize>,
    /// Seed of a Latin hypercube.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Which columns to write.
    #[arg(long, value_enum, default_value_t = Units::Both)]
    pub units: Units,
    /// Output file (default: standard output).
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
}

pub fn run(args: Args) -> ExitCode {
    let made = parse_factors(&args.ranges).and_then(|factors| {
        let design = make(&args, factors.len())?;
        Ok((factors, design))
    });
    let (factors, design) = match made {
        Ok(x) => x,
        Err(e) => return usage(&e),
    };
    eprintln!("{} ({} runs)", design.description, design.runs());
    let text = match to_csv(&design, &factors, args.units) {
        Ok(t) => t,
        Err(e) => return usage(&e),
    };
    super::write_text(args.output.as_ref(), &text)
}

/// The factors of `--range` arguments, checked (widths, distinct names).
pub fn parse_factors(ranges: &[String]) -> Result<Vec<Factor>, String> {
    let factors = ranges
        .iter()
        .map(|r| Factor::parse(r))
        .collect::<Result<Vec<_>, _>>()?;
    bgc_runtime::doe::check_distinct(&factors)?;
    Ok(factors)
}

fn make(args: &Args, k: usize) -> Result<Design, String> {
    let needs = |what: &str, ok: bool| {
        if ok {
            Ok(())
        } else {
            Err(format!("{what} applies to another kind of design"))
        }
    };
    needs(
        "--generator",
        args.generators.is_empty() || args.kind == Kind::Fractional,
    )?;
    needs("--runs", args.runs.is_none() || args.kind == Kind::Lhs)?;
    match args.kind {
        Kind::Factorial => design::full_factorial(k),
        Kind::Fractional => {
            let gens = args
                .generators
                .iter()
                .map(|g| Generator::parse(g))
                .collect::<Result<Vec<_>, _>>()?;
            design::fractional_factorial(k, &gens)
        }
        Kind::Ccd => design::central_composite(k, parse_alpha(&args.alpha)?, args.centre),
        Kind::BoxBehnken => design::box_behnken(k, args.centre),
        Kind::Lhs => {
            let n = args
                .runs
                .ok_or("a Latin hypercube needs --runs N (e.g. --runs 20)")?;
            design::latin_hypercube(k, n, args.seed)
        }
        Kind::Thesis17 => {
            if k == 2 {
                Ok(design::thesis17())
            } else {
                Err(format!(
                    "the 17-point design is for two factors, got {k}; use ccd or box-behnken"
                ))
            }
        }
    }
}

fn parse_alpha(s: &str) -> Result<Alpha, String> {
    match s.trim() {
        "rotatable" => Ok(Alpha::Rotatable),
        "face-centred" | "face-centered" | "face" => Ok(Alpha::FaceCentred),
        other => match other.parse::<f64>() {
            Ok(a) if a.is_finite() && a > 0.0 => Ok(Alpha::Value(a)),
            _ => Err(format!(
                "--alpha {other}: expected `rotatable`, `face-centred` or a positive number"
            )),
        },
    }
}

/// The design as CSV text (see the module documentation for the columns).
pub fn to_csv(design: &Design, factors: &[Factor], units: Units) -> Result<String, String> {
    let natural = design.natural(factors)?;
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = Vec::new();
    if units != Units::Coded {
        header.extend(factors.iter().map(|f| f.name.clone()));
    }
    if units != Units::Natural {
        header.extend(factors.iter().map(|f| format!("{}.coded", f.name)));
    }
    w.write_record(&header).map_err(|e| e.to_string())?;
    for (coded, nat) in design.coded.iter().zip(&natural) {
        let mut row: Vec<String> = Vec::new();
        if units != Units::Coded {
            row.extend(nat.iter().map(|v| v.to_string()));
        }
        if units != Units::Natural {
            row.extend(coded.iter().map(|v| v.to_string()));
        }
        w.write_record(&row).map_err(|e| e.to_string())?;
    }
    w.flush().map_err(|e| e.to_string())?;
    let bytes = w.into_inner().map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| e.to_string())
}

fn usage(message: &str) -> ExitCode {
    for line in message.lines() {
        eprintln!("error: {line}");
    }
    ExitCode::from(2)
}
