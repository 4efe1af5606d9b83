//! `bgc linearize FILE [--at equilibrium | --at-time T] [--set N=V ...] [--json]
//! [--vs-const N=V ...] [--matrices DIR]`: the model's modes about an operating point,
//! from its exact Jacobian ([`bgc_runtime::linearize`]): natural frequencies, damping
//! ratios, dominant states; zero and rigid-body modes labelled.
//!
//! The model is evaluated in-process by the interpreter.
//!
//! Guarantees:
//! - Exit codes: 0 success; 1 the model does not compile, the operating point cannot
//!   be reached (no equilibrium, a run that fails before the time), or the Jacobian is
//!   not finite or its eigenvalues do not converge; 2 usage errors (unknown `--set`
//!   names, a negative time, bad numbers).
//! - `--json` prints one object per mode (`eigenvalue` {re, im},
//!   `natural_frequency_rad_s`, `frequency_hz`, `damping_ratio`, `dominant_states`,
//!   `kind`, `participation`); with `--vs-const` one object per matched pair, `{"a":
//!   mode or null, "b": mode or null}` (modes matched by frequency and shape,
//!   [`bgc_runtime::linearize::match_modes`]).
//! - `--matrices DIR` writes `A.csv` (the Jacobian, rows and columns named by state)
//!   and `C.csv` (outputs by states), and for `--vs-const` also `A_vs.csv`, `C_vs.csv`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use bgc_runtime::cli::{parse_overrides, solve_options, with_model_defaults};
use bgc_runtime::linearize::{
    linearize, match_modes, output_matrix, Linearization, LinearizeError, Mode, ModeKind,
    OperatingPoint,
};
use bgc_runtime::Model;
use serde_json::json;

use super::compare::{load_interpreted, RunArgs};

/// Where to linearise.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum At {
    /// The static equilibrium (from the model's initial state, at t = 0).
    Equilibrium,
}

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// Override a compile-time `const` (repeatable).
    #[arg(long = "const", value_name = "NAME=VALUE")]
    pub consts: Vec<String>,
    /// The operating point (the default).
    #[arg(long, value_enum, conflicts_with = "at_time")]
    pub at: Option<At>,
    /// Linearise about the state a run reaches at this time instead.
    #[arg(long, value_name = "T")]
    pub at_time: Option<f64>,
    /// Set a parameter (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Put a variant beside the model: the same file with this `const` (repeatable),
    /// modes matched by frequency and shape.
    #[arg(long = "vs-const", value_name = "NAME=VALUE")]
    pub vs_const: Vec<String>,
    /// Write the matrices A and C as CSV into this directory.
    #[arg(long, value_name = "DIR")]
    pub matrices: Option<PathBuf>,
    #[command(flatten)]
    pub run: RunArgs,
}

/// Least shape overlap for two modes of the variants to be the same mode.
const MIN_OVERLAP: f64 = 0.3;

struct Linearized {
    model: bgc_lang::interpret::Interpreter,
    k: Vec<f64>,
    lin: Linearization,
}

fn usage(message: &str) -> ExitCode {
    for line in message.lines() {
        eprintln!("error: {line}");
    }
    ExitCode::from(2)
}

fn one(args: &Args, consts: &[String], which: &str) -> Result<Linearized, ExitCode> {
    let model = load_interpreted(&args.file, consts, "--const")?;
    let overrides = parse_overrides(model.info(), &args.set).map_err(|e| usage(&e))?;
    let k = model.prepare(&overrides);
    let sim = with_model_defaults(&args.run.simulate_args(&args.set), model.info(), &k);
    let options = solve_options(&sim, None);
    let at = match args.at_time {
        Some(t) => OperatingPoint::AtTime(t),
        None => OperatingPoint::Equilibrium,
    };
    let lin = linearize(&model, &k, &at, &options).map_err(|e| match e {
        LinearizeError::InvalidOptions(m) => usage(&m),
        e => {
            eprintln!("error: {}{which}: {e}", args.file.display());
            ExitCode::from(1)
        }
    })?;
    Ok(Linearized { model, k, lin })
}

pub fn run(args: Args) -> ExitCode {
    let main = match one(&args, &args.consts, "") {
        Ok(l) => l,
        Err(code) => return code,
    };
    let vs = if args.vs_const.is_empty() {
        None
    } else {
        let mut consts = args.consts.clone();
        consts.extend(args.vs_const.iter().cloned());
        match one(&args, &consts, &format!(" ({})", args.vs_const.join(", "))) {
            Ok(l) => Some(l),
            Err(code) => return code,
        }
    };
    if let Some(dir) = &args.matrices {
        let mut written = write_matrices(dir, "", &main);
        if let Some(v) = &vs {
            written = written.and_then(|_| write_matrices(dir, "_vs", v));
        }
        if let Err(e) = written {
            eprintln!("error: {}: {e}", dir.display());
            return ExitCode::from(1);
        }
    }
    let stdout = std::io::stdout();
    let mut w = stdout.lock();
    let written = match &vs {
        None if args.json => serde_json::to_writer_pretty(&mut w, &main.lin.modes)
            .map_err(std::io::Error::other)
            .and_then(|_| writeln!(w)),
        None => write_modes(&mut w, &args, &main),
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
                serde_json::to_writer_pretty(&mut w, &list)
                    .map_err(std::io::Error::other)
                    .and_then(|_| writeln!(w))
            } else {
                write_side_by_side(&mut w, &args, &main, v, &pairs)
            }
        }
    };
    if let Err(e) = written {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}

fn point(args: &Args, l: &Linearized) -> String {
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

fn label(m: &Mode) -> &'static str {
    m.kind.name()
}

fn write_modes(w: &mut dyn Write, args: &Args, l: &Linearized) -> std::io::Result<()> {
    writeln!(
        w,
        "{} `{}`: {} states, linearised about {}",
        args.file.display(),
        l.model.info().name,
        l.model.info().states.len(),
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
            label(m),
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
    args: &Args,
    a: &Linearized,
    b: &Linearized,
    pairs: &[(Option<usize>, Option<usize>)],
) -> std::io::Result<()> {
    writeln!(
        w,
        "{}: A = {}, B = with {}; both linearised about {}",
        args.file.display(),
        if args.consts.is_empty() {
            "as written".to_string()
        } else {
            args.consts.join(", ")
        },
        args.vs_const.join(", "),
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
        let first = ma.or(mb).expect("a pair has at least one mode");
        writeln!(
            w,
            "{:<12} {:>12} {:>8}   {:>12} {:>8}   {}",
            label(first),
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
    std::fs::create_dir_all(dir)?;
    let info = l.model.info();
    let states: Vec<&str> = info.states.iter().map(|s| s.name.as_str()).collect();
    let a = &l.lin.a;
    let c = output_matrix(&l.model, &l.k, l.lin.t, &l.lin.x);
    let write = |name: &str, corner: &str, rows: &[&str], m: &nalgebra::DMatrix<f64>| {
        let path = dir.join(format!("{name}{suffix}.csv"));
        let mut csv = csv::Writer::from_path(&path).map_err(std::io::Error::other)?;
        csv.write_record(std::iter::once(corner).chain(states.iter().copied()))
            .map_err(std::io::Error::other)?;
        for (r, row) in rows.iter().enumerate() {
            let values = (0..m.ncols()).map(|j| m[(r, j)].to_string());
            csv.write_record(std::iter::once(row.to_string()).chain(values))
                .map_err(std::io::Error::other)?;
        }
        csv.flush()
    };
    let derivative_rows: Vec<String> = states.iter().map(|s| format!("d{s}/dt")).collect();
    let derivative_rows: Vec<&str> = derivative_rows.iter().map(String::as_str).collect();
    write("A", "A", &derivative_rows, a)?;
    let outputs: Vec<&str> = info.outputs.iter().map(String::as_str).collect();
    write("C", "C", &outputs, &c)
}
