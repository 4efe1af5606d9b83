//! `linearize`: the modes of a model about an operating point ([`crate::linearize`]) as
//! a command, the same for every backend: a generated simulator runs it with its
//! compiled model (and a pair simulator with the variant beside it,
//! [`super::main_pair`]), `bgc linearize --interpret` with interpreted ones.
//!
//! Guarantees:
//! - Exit codes: 0 success; 1 the operating point cannot be reached (no equilibrium,
//!   a run that fails before the time), or the Jacobian is not finite or its
//!   eigenvalues do not converge; 2 usage errors (unknown `--set` names, a negative
//!   time, bad numbers).
//! - `--json` prints one object per mode (`eigenvalue` {re, im},
//!   `natural_frequency_rad_s`, `frequency_hz`, `damping_ratio`, `dominant_states`,
//!   `kind`, `participation`); with a variant one object per matched pair, `{"a":
//!   mode or null, "b": mode or null}` (modes matched by frequency and shape,
//!   [`crate::linearize::match_modes`]).
//! - `--matrices DIR` writes `A.csv` (the Jacobian, rows and columns named by state)
//!   and `C.csv` (outputs by states), and with a variant also `A_vs.csv`, `C_vs.csv`.

use std::ffi::OsString;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use serde_json::json;

use super::{parse_overrides, solve_options, usage, with_model_defaults, SolverArgs};
use crate::linearize::{
    linearize, match_modes, output_matrix, Linearization, LinearizeError, Mode, ModeKind,
    OperatingPoint,
};
use crate::model::Model;

/// Where to linearise.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum At {
    /// The static equilibrium (from the model's initial state, at t = 0).
    Equilibrium,
}

/// Options of `linearize`.
#[derive(Args, Clone, Debug, PartialEq)]
pub struct LinearizeArgs {
    /// The operating point (the default).
    #[arg(long, value_enum, conflicts_with = "at_time")]
    pub at: Option<At>,
    /// Linearise about the state a run reaches at this time instead.
    #[arg(long, value_name = "T", allow_hyphen_values = true)]
    pub at_time: Option<f64>,
    /// Set a parameter (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write the matrices A and C as CSV into this directory.
    #[arg(long, value_name = "DIR")]
    pub matrices: Option<PathBuf>,
    /// How the text names the model (default: its name); `bgc linearize` passes the
    /// file.
    #[arg(long, hide = true)]
    pub label: Option<String>,
    /// How the side-by-side table names the first variant (default: `as written`).
    #[arg(long, hide = true)]
    pub label_a: Option<String>,
    /// How it names the second (default: `the variant`).
    #[arg(long, hide = true)]
    pub label_b: Option<String>,
    #[command(flatten)]
    pub solver: SolverArgs,
}

impl LinearizeArgs {
    /// The command-line words that parse back to these options.
    pub fn to_args(&self) -> Vec<OsString> {
        let mut words = super::Words::default();
        words.optional("--at", self.at.as_ref().map(|_| "equilibrium"));
        words.optional("--at-time", self.at_time.map(super::exact));
        words.settings(&self.set);
        words.switch("--json", self.json);
        words.optional("--matrices", self.matrices.clone());
        words.optional("--label", self.label.clone());
        words.optional("--label-a", self.label_a.clone());
        words.optional("--label-b", self.label_b.clone());
        words.extend(self.solver.to_args());
        words.into()
    }
}

/// Least shape overlap for two modes of the variants to be the same mode.
const MIN_OVERLAP: f64 = 0.3;

struct Linearized<'m> {
    model: &'m dyn Model,
    k: Vec<f64>,
    lin: Linearization,
}

fn one<'m>(
    model: &'m dyn Model,
    args: &LinearizeArgs,
    which: &str,
) -> Result<Linearized<'m>, ExitCode> {
    let overrides = parse_overrides(model.info(), &args.set).map_err(|e| usage(&e))?;
    let k = model.prepare(&overrides);
    let sim = with_model_defaults(&args.solver.run_args(&args.set), model.info(), &k);
    let options = solve_options(&sim, None);
    let at = match args.at_time {
        Some(t) => OperatingPoint::AtTime(t),
        None => OperatingPoint::Equilibrium,
    };
    let lin = linearize(model, &k, &at, &options).map_err(|e| match e {
        LinearizeError::InvalidOptions(m) => usage(&m),
        e => {
            eprintln!("error: {}{which}: {e}", label(args, model));
            ExitCode::from(1)
        }
    })?;
    Ok(Linearized { model, k, lin })
}

fn label(args: &LinearizeArgs, model: &dyn Model) -> String {
    args.label
        .clone()
        .unwrap_or_else(|| format!("`{}`", model.info().name))
}

/// `linearize`: see the module documentation. With `vs`, the variant's modes are
/// matched to the model's and printed beside them.
pub fn run_linearize(model: &dyn Model, vs: Option<&dyn Model>, args: &LinearizeArgs) -> ExitCode {
    let main = match one(model, args, "") {
        Ok(l) => l,
        Err(code) => return code,
    };
    let vs = match vs {
        None => None,
        Some(v) => {
            let which = format!(" ({})", args.label_b.as_deref().unwrap_or("the variant"));
            match one(v, args, &which) {
                Ok(l) => Some(l),
                Err(code) => return code,
            }
        }
    };
    if let Some(dir) = &args.matrices {
        let mut written = write_matrices(dir, "", &main);
        if let Some(v) = &vs {
            written = written.and_then(|_| write_matrices(dir, "_vs", v));
        }
        if let Err(e) = written {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    }
    let written = super::write_output(None, |w| match &vs {
        None if args.json => serde_json::to_writer_pretty(&mut *w, &main.lin.modes)
            .map_err(super::json_io_error)
            .and_then(|_| writeln!(w)),
        None => write_modes(w, args, &main),
        Some(v) => {
            let pairs = match_modes(
                &main.lin.modes,
                main.model.info(),
                &v.lin.modes,
                v.model.info(),
                MIN_OVERLAP,
            );
            if args.json {
                let list: Vec<_> = pairs
                    .iter()
                    .map(|(i, j)| {
                        json!({
                            "a": i.map(|i| &main.lin.modes[i]),
                            "b": j.map(|j| &v.lin.modes[j]),
                        })
                    })
                    .collect();
                serde_json::to_writer_pretty(&mut *w, &list)
                    .map_err(super::json_io_error)
                    .and_then(|_| writeln!(w))
            } else {
                write_side_by_side(w, args, &main, v, &pairs)
            }
        }
    });
    if let Err(e) = written {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}

fn point(args: &LinearizeArgs, l: &Linearized) -> String {
    match args.at_time {
        Some(t) => format!("the state at t = {t}"),
        None => format!("static equilibrium (t = {})", l.lin.t),
    }
}

fn fmt_or_dash(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "-".into()
    }
}

fn write_modes(w: &mut dyn Write, args: &LinearizeArgs, l: &Linearized) -> std::io::Result<()> {
    let info = l.model.info();
    let name = match &args.label {
        Some(file) => format!("{file} `{}`", info.name),
        None => format!("`{}`", info.name),
    };
    writeln!(
        w,
        "{name}: {} states, linearised about {}",
        info.states.len(),
        point(args, l)
    )?;
    let zero = l
        .lin
        .modes
        .iter()
        .filter(|m| matches!(m.kind, ModeKind::Zero | ModeKind::RigidBody))
        .count();
    if zero > 0 {
        writeln!(w, "the Jacobian is singular: {zero} zero mode(s)")?;
    }
    writeln!(
        w,
        "{:>3}  {:<12} {:>13} {:>13} {:>12} {:>10} {:>8}  dominant states",
        "#", "kind", "re", "im", "omega rad/s", "f Hz", "zeta"
    )?;
    for (i, m) in l.lin.modes.iter().enumerate() {
        writeln!(
            w,
            "{:>3}  {:<12} {:>13.6e} {:>13.6e} {:>12.4} {:>10.4} {:>8}  {}",
            i + 1,
            m.kind.name(),
            m.eigenvalue.re,
            m.eigenvalue.im,
            m.natural_frequency_rad_s,
            m.frequency_hz,
            fmt_or_dash(m.damping_ratio, 4),
            m.dominant_states.join(", ")
        )?;
    }
    Ok(())
}

fn write_side_by_side(
    w: &mut dyn Write,
    args: &LinearizeArgs,
    a: &Linearized,
    b: &Linearized,
    pairs: &[(Option<usize>, Option<usize>)],
) -> std::io::Result<()> {
    writeln!(
        w,
        "{}: A = {}, B = with {}; both linearised about {}",
        label(args, a.model),
        args.label_a.as_deref().unwrap_or("as written"),
        args.label_b.as_deref().unwrap_or("the variant"),
        point(args, a)
    )?;
    writeln!(
        w,
        "{:<12} {:>12} {:>8}   {:>12} {:>8}   dominant states",
        "kind", "A rad/s", "A zeta", "B rad/s", "B zeta"
    )?;
    for (i, j) in pairs {
        let ma = i.map(|i| &a.lin.modes[i]);
        let mb = j.map(|j| &b.lin.modes[j]);
        let cell = |m: Option<&Mode>| match m {
            Some(m) => (
                format!("{:.4}", m.natural_frequency_rad_s),
                fmt_or_dash(m.damping_ratio, 4),
            ),
            None => ("-".into(), "-".into()),
        };
        let (fa, za) = cell(ma);
        let (fb, zb) = cell(mb);
        // match_modes returns no pair with both sides empty.
        let Some(first) = ma.or(mb) else { continue };
        writeln!(
            w,
            "{:<12} {:>12} {:>8}   {:>12} {:>8}   {}",
            first.kind.name(),
            fa,
            za,
            fb,
            zb,
            first.dominant_states.join(", ")
        )?;
    }
    Ok(())
}

fn write_matrices(dir: &Path, suffix: &str, l: &Linearized) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)
        .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", dir.display())))?;
    let info = l.model.info();
    let states: Vec<&str> = info.states.iter().map(|s| s.name.as_str()).collect();
    let a = &l.lin.a;
    let c = output_matrix(l.model, &l.k, l.lin.t, &l.lin.x);
    let write = |name: &str, corner: &str, rows: &[&str], m: &nalgebra::DMatrix<f64>| {
        let path = dir.join(format!("{name}{suffix}.csv"));
        super::write_file_atomically(&path, |w| {
            let mut csv = csv::Writer::from_writer(w);
            csv.write_record(std::iter::once(corner).chain(states.iter().copied()))
                .map_err(super::csv_io_error)?;
            for (r, row) in rows.iter().enumerate() {
                let values = (0..m.ncols()).map(|j| m[(r, j)].to_string());
                csv.write_record(std::iter::once(row.to_string()).chain(values))
                    .map_err(super::csv_io_error)?;
            }
            csv.flush()
        })
    };
    let derivative_rows: Vec<String> = states.iter().map(|s| format!("d{s}/dt")).collect();
    let derivative_rows: Vec<&str> = derivative_rows.iter().map(String::as_str).collect();
    write("A", "A", &derivative_rows, a)?;
    let outputs: Vec<&str> = info.outputs.iter().map(String::as_str).collect();
    write("C", "C", &outputs, &c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Words {
        #[command(flatten)]
        linearize: LinearizeArgs,
    }

    fn parse(words: &[OsString]) -> LinearizeArgs {
        Words::try_parse_from(std::iter::once(OsString::from("x")).chain(words.iter().cloned()))
            .map_err(|e| e.to_string())
            .unwrap()
            .linearize
    }

    /// What bgc parsed is what the simulator parses from the printed words.
    #[test]
    fn parsed_options_print_back_to_the_same_options() {
        for words in [
            vec![
                "--at",
                "equilibrium",
                "--set",
                "m_L=1",
                "--json",
                "--label",
                "a b.bg",
            ],
            vec![
                "--at-time",
                "2.5",
                "--matrices",
                "out",
                "--label-a",
                "as written",
                "--label-b",
                "n_flex=0",
                "--rtol",
                "1e-9",
            ],
        ] {
            let words: Vec<OsString> = words.iter().map(OsString::from).collect();
            let first = parse(&words);
            let again = parse(&first.to_args());
            assert_eq!(
                LinearizeArgs {
                    set: first.set.clone(),
                    ..again.clone()
                },
                first
            );
        }
        let defaults = parse(&[]);
        assert_eq!(parse(&defaults.to_args()), defaults);
    }
}
