//! `compare`: the residual sums of two models' outputs ([`crate::compare`]) as a
//! command, the same for every backend: a generated pair simulator runs it with its two
//! compiled models ([`super::main_pair`]), `bgc compare --interpret` with two
//! interpreted ones.
//!
//! Guarantees:
//! - Exit codes: 0 success; 1 a model has no equilibrium it was asked to start from,
//!   or the run failed (the sums up to the failure are still printed); 2 usage errors:
//!   an output missing from either model or no common outputs, a `--set` name that one
//!   or both models lack (named, with the closest valid name), bad options.
//! - `--json` prints one object per output with `output`, `rs`, `rs_normalised`,
//!   `max_abs_diff`, `t_max_diff` (and `integral_abs_a`, `integral_diff`).
//! - `--csv FILE` writes `time`, then `A:y`, `B:y` for every compared output, on the
//!   run's output grid; each header carries its checked unit where the compiler knew it
//!   (`time [s]`, `A:v_x [m/s]`), and the numbers are in the shortest form that reads
//!   back exactly.

use std::ffi::OsString;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;

use super::{parse_overrides, solve_options, usage, with_model_defaults, SolverArgs};
use crate::compare::{compare, match_outputs, Comparison, Side};
use crate::model::{Model, ModelInfo};
use crate::solve::SolveError;

/// Options of `compare`.
#[derive(Args, Clone, Debug, PartialEq)]
pub struct CompareArgs {
    /// Set a parameter of both models (repeatable); both must have it.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// The outputs to compare (default: every output both models have).
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    pub outputs: Vec<String>,
    /// Print one JSON object per output instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write both trajectories of every compared output as CSV.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// How the table names model A (default: its name); `bgc compare` passes the file
    /// and its consts.
    #[arg(long, hide = true)]
    pub label_a: Option<String>,
    /// How the table names model B.
    #[arg(long, hide = true)]
    pub label_b: Option<String>,
    #[command(flatten)]
    pub solver: SolverArgs,
}

impl CompareArgs {
    /// The command-line words that parse back to these options.
    pub fn to_args(&self) -> Vec<OsString> {
        let mut words = super::Words::default();
        words.settings(&self.set);
        if !self.outputs.is_empty() {
            words.value("--outputs", self.outputs.join(","));
        }
        words.switch("--json", self.json);
        words.optional("--csv", self.csv.clone());
        words.optional("--label-a", self.label_a.clone());
        words.optional("--label-b", self.label_b.clone());
        words.extend(self.solver.to_args());
        words.into()
    }
}

/// `--set` names must exist in both models: a name only one has would make the
/// models differ in a way the user did not ask for. Names neither has are left to
/// [`parse_overrides`], which suggests the closest.
pub fn check_common_sets(a: &ModelInfo, b: &ModelInfo, set: &[String]) -> Result<(), String> {
    let mut errors = Vec::new();
    for s in set {
        let Some((name, _)) = s.split_once('=') else {
            continue; // parse_overrides reports the syntax
        };
        let name = name.trim();
        let in_a = a.parameter_index(name).is_some();
        let in_b = b.parameter_index(name).is_some();
        if in_a != in_b {
            let (has, lacks, other) = if in_a { ("A", "B", b) } else { ("B", "A", a) };
            errors.push(format!(
                "--set {name}: only model {has} has the parameter `{name}`, model {lacks} (`{}`) does not; \
                 both models run on the same parameters",
                other.name
            ));
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors.join("\n"))
    }
}

/// What `compare` checks before it runs, on the two models' metadata only (so `bgc`
/// can refuse bad input before it builds anything): the `--set` names and values
/// against both models, and the outputs. Returns both override vectors and the
/// compared outputs.
#[allow(clippy::type_complexity)]
pub fn check(
    a: &ModelInfo,
    b: &ModelInfo,
    set: &[String],
    outputs: &[String],
) -> Result<
    (
        Vec<Option<f64>>,
        Vec<Option<f64>>,
        Vec<(String, usize, usize)>,
    ),
    String,
> {
    check_common_sets(a, b, set)?;
    let oa = parse_overrides(a, set)?;
    let ob = parse_overrides(b, set)?;
    let outputs = match_outputs(a, b, outputs)?;
    Ok((oa, ob, outputs))
}

/// Runs the comparison of `a` and `b` with the parameter overrides `oa` / `ob` and the
/// run options `solver`: each model prepared with its overrides and started from its
/// own initial condition (the options' `--init`, else what the model declares), both
/// over model A's time span (the options' end time, else A's `t_end`, else 10). The
/// one place that turns options into a comparison: `compare` and a sweep's `rs`
/// metrics both call it, so they give the same numbers at the same point.
pub fn run_pair(
    a: &dyn Model,
    oa: &[Option<f64>],
    b: &dyn Model,
    ob: &[Option<f64>],
    outputs: &[(String, usize, usize)],
    solver: &SolverArgs,
) -> Result<Comparison, SolveError> {
    let (ka, kb) = (a.prepare(oa), b.prepare(ob));
    let sim = solver.run_args(&[]);
    let sim_a = with_model_defaults(&sim, a.info(), &ka);
    let (ia, ib) = (solver.initial(a.info()), solver.initial(b.info()));
    let options = solve_options(&sim_a, None);
    compare(
        Side {
            model: a,
            k: &ka,
            initial: &ia,
        },
        Side {
            model: b,
            k: &kb,
            initial: &ib,
        },
        outputs,
        &options,
    )
}

/// `compare`: see the module documentation.
pub fn run_compare(a: &dyn Model, b: &dyn Model, args: &CompareArgs) -> ExitCode {
    let (oa, ob, outputs) = match check(a.info(), b.info(), &args.set, &args.outputs) {
        Ok(c) => c,
        Err(e) => return usage(&e),
    };
    compare_and_report(a, &oa, b, &ob, &outputs, args)
}

/// The comparison at the overrides `oa` / `ob`, written as `args` ask (the table or
/// JSON, the CSV). For a caller whose two models name one parameter differently, so
/// that one `--set` cannot serve both: a reduced model holds the full model's `--set`
/// values as its defaults, under escaped names.
pub fn compare_and_report(
    a: &dyn Model,
    oa: &[Option<f64>],
    b: &dyn Model,
    ob: &[Option<f64>],
    outputs: &[(String, usize, usize)],
    args: &CompareArgs,
) -> ExitCode {
    let cmp = match run_pair(a, oa, b, ob, outputs, &args.solver) {
        Ok(c) => c,
        Err(SolveError::InvalidOptions(m)) => return usage(&m),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    if let Some(path) = &args.csv {
        if let Err(e) =
            super::write_file_atomically(path, |w| write_csv(w, a.info(), b.info(), outputs, &cmp))
        {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    }
    let written = super::write_output(None, |w| {
        if args.json {
            serde_json::to_writer_pretty(&mut *w, &cmp.outputs).map_err(super::json_io_error)?;
            writeln!(w)
        } else {
            write_table(w, a, b, args, &cmp)
        }
    });
    if let Err(e) = written {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    match &cmp.failure {
        None => ExitCode::SUCCESS,
        Some(f) => {
            eprintln!("error: {f}");
            eprintln!("note: the residual sums cover [0, {}] only", cmp.t_end);
            ExitCode::from(1)
        }
    }
}

fn write_table(
    w: &mut dyn Write,
    a: &dyn Model,
    b: &dyn Model,
    args: &CompareArgs,
    cmp: &Comparison,
) -> std::io::Result<()> {
    let label = |l: &Option<String>, m: &dyn Model| {
        let name = &m.info().name;
        match l {
            Some(l) => format!("{l} `{name}`"),
            None => format!("`{name}`"),
        }
    };
    writeln!(
        w,
        "A: {}\nB: {}\nT = {} s, rtol {}",
        label(&args.label_a, a),
        label(&args.label_b, b),
        cmp.t_end,
        args.solver.rtol
    )?;
    let width = cmp
        .outputs
        .iter()
        .map(|o| o.output.len())
        .max()
        .unwrap_or(0)
        .max(6);
    writeln!(
        w,
        "{:<width$}  {:>12}  {:>13}  {:>12}  {:>10}",
        "output", "RS", "RS/int|y_A|", "max |diff|", "at t"
    )?;
    for o in &cmp.outputs {
        writeln!(
            w,
            "{:<width$}  {:>12.5e}  {:>13.5e}  {:>12.5e}  {:>10.4}",
            o.output, o.rs, o.rs_normalised, o.max_abs_diff, o.t_max_diff
        )?;
    }
    Ok(())
}

/// The CSV of `--csv`: headers as `simulate` writes them (`time [s]`, `A:y [m/s]`: each
/// side's checked unit where its compiler knew it), numbers in the shortest form that
/// reads back exactly.
fn write_csv(
    w: &mut dyn Write,
    a: &ModelInfo,
    b: &ModelInfo,
    outputs: &[(String, usize, usize)],
    cmp: &Comparison,
) -> std::io::Result<()> {
    let mut csv = csv::Writer::from_writer(w);
    let m = cmp.outputs.len();
    let checked = !a.units.is_empty() && !b.units.is_empty();
    let time_unit = checked.then(|| Some("s".to_string()));
    let header = std::iter::once(crate::QuantityUnits::label("time", time_unit.as_ref())).chain(
        outputs.iter().flat_map(|(name, ia, ib)| {
            [
                crate::QuantityUnits::label(&format!("A:{name}"), a.units.outputs.get(*ia)),
                crate::QuantityUnits::label(&format!("B:{name}"), b.units.outputs.get(*ib)),
            ]
        }),
    );
    csv.write_record(header).map_err(super::csv_io_error)?;
    let s = &cmp.simulation;
    for (t, y) in s.times.iter().zip(&s.outputs) {
        let row = std::iter::once(*t).chain((0..m).flat_map(|j| [y[j], y[m + j]]));
        csv.write_record(row.map(super::shortest_number))
            .map_err(super::csv_io_error)?;
    }
    csv.flush()
}

/// The label of a model file with its `const` overrides: `FILE` or `FILE (N=V, ...)`.
pub fn variant_label(file: &Path, consts: &[String]) -> String {
    if consts.is_empty() {
        file.display().to_string()
    } else {
        format!("{} ({})", file.display(), consts.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Words {
        #[command(flatten)]
        compare: CompareArgs,
    }

    fn parse(words: &[OsString]) -> CompareArgs {
        Words::try_parse_from(std::iter::once(OsString::from("x")).chain(words.iter().cloned()))
            .map_err(|e| e.to_string())
            .unwrap()
            .compare
    }

    /// What bgc parsed is what the pair simulator parses from the printed words.
    #[test]
    fn parsed_options_print_back_to_the_same_options() {
        let words: Vec<OsString> = [
            "--set",
            "m_L=1450",
            "--outputs",
            "v_x,pitch",
            "--json",
            "--csv",
            "both.csv",
            "--label-b",
            "models/truck.bg (n_flex=0)",
            "--t-end",
            "0.30000000000000004",
            "--method",
            "tsit45",
            "--init",
            "equilibrium",
        ]
        .iter()
        .map(OsString::from)
        .collect();
        let first = parse(&words);
        assert_eq!(first.outputs, ["v_x", "pitch"]);
        assert_eq!(first.solver.t_end, Some(0.30000000000000004));
        let again = parse(&first.to_args());
        assert_eq!(
            CompareArgs {
                set: first.set.clone(),
                ..again.clone()
            },
            first
        );
        assert_eq!(again.set, ["m_L=1450.0"]);
        let defaults = parse(&[]);
        assert_eq!(parse(&defaults.to_args()), defaults);
        assert_eq!(defaults.solver, SolverArgs::default());
    }

    #[test]
    fn a_set_name_only_one_model_has_is_named() {
        let param = |name: &str| crate::ParameterInfo {
            name: name.into(),
            default: 1.0,
            unit: None,
        };
        let a = ModelInfo {
            name: "full".into(),
            parameters: vec![param("m"), param("k_flex")],
            ..ModelInfo::default()
        };
        let b = ModelInfo {
            name: "rigid".into(),
            parameters: vec![param("m")],
            ..ModelInfo::default()
        };
        assert!(check_common_sets(&a, &b, &["m=2".into()]).is_ok());
        let e = check_common_sets(&a, &b, &["k_flex=2".into()]).unwrap_err();
        assert!(
            e.contains("only model A has the parameter `k_flex`, model B (`rigid`) does not"),
            "{e}"
        );
    }
}
