//! `bgc compare A.bg B.bg [--const-a N=V] [--const-b N=V] [--set N=V ...]
//! [--outputs y1,y2,...] [--json] [--csv FILE]`: residual sums of the outputs of two
//! models run on the same inputs and parameters (a full model against its reduction;
//! often one file twice, e.g. `--const-b n_flex=0`).
//!
//! Both models are evaluated in-process by the interpreter and integrated in one solve
//! by [`bgc_runtime::compare::compare`], so the residual sums are integrated under the
//! solver's error control (see there for the accuracy).
//!
//! Guarantees:
//! - Exit codes: 0 success; 1 a model does not compile, has no equilibrium it was
//!   asked to start from, or the run failed (the sums up to the failure are still
//!   printed); 2 usage errors: an output missing from either model or no common
//!   outputs, a `--set` name that one or both models lack (named, with the closest
//!   valid name), bad numbers.
//! - `--json` prints one object per output with `output`, `rs`, `rs_normalised`,
//!   `max_abs_diff`, `t_max_diff` (and `integral_abs_a`, `integral_diff`).
//! - `--csv FILE` writes `time`, then `A:y`, `B:y` for every compared output, on the
//!   run's output grid.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use bgc_lang::interpret::Interpreter;
use bgc_runtime::cli::{
    parse_overrides, solve_options, with_model_defaults, InitArg, SimulateArgs,
};
use bgc_runtime::compare::{compare, match_outputs, Side};
use bgc_runtime::solve::{Initial, Method, SolveError};
use bgc_runtime::Model;

#[derive(clap::Args)]
pub struct Args {
    /// The full model (`.bg`).
    pub file_a: PathBuf,
    /// The model compared with it (may be the same file with other `--const-b`).
    pub file_b: PathBuf,
    /// Override a compile-time `const` of model A (repeatable).
    #[arg(long = "const-a", value_name = "NAME=VALUE")]
    pub const_a: Vec<String>,
    /// Override a compile-time `const` of model B, e.g. `--const-b n_flex=0`.
    #[arg(long = "const-b", value_name = "NAME=VALUE")]
    pub const_b: Vec<String>,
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
    #[command(flatten)]
    pub run: RunArgs,
}

/// The options of a run (shared with `bgc linearize --at-time`).
#[derive(clap::Args, Clone, Debug)]
pub struct RunArgs {
    /// End time (default: model A's `t_end` parameter, else 10).
    #[arg(long)]
    pub t_end: Option<f64>,
    /// Integration method.
    #[arg(long, value_enum, default_value_t = Method::Bdf)]
    pub method: Method,
    /// Relative tolerance (of the states and of the residual sums).
    #[arg(long, default_value_t = 1e-6)]
    pub rtol: f64,
    /// Absolute tolerance.
    #[arg(long, default_value_t = 1e-9)]
    pub atol: f64,
    /// Output interval (default: t-end / 1000); also the largest step.
    #[arg(long)]
    pub dt: Option<f64>,
    /// Steps before the run is given up.
    #[arg(long, default_value_t = 10_000_000)]
    pub max_steps: usize,
    /// Longest step the solver may take (default: the output interval).
    #[arg(long)]
    pub max_step: Option<f64>,
    /// Initial state of both models (default: what each model declares).
    #[arg(long, value_enum)]
    pub init: Option<InitArg>,
}

impl RunArgs {
    /// The runtime's simulate arguments these options (and `set`) describe.
    pub fn simulate_args(&self, set: &[String]) -> SimulateArgs {
        SimulateArgs {
            set: set.to_vec(),
            t_end: self.t_end,
            method: self.method,
            rtol: self.rtol,
            atol: self.atol,
            dt: self.dt,
            every_step: false,
            max_steps: self.max_steps,
            max_step: self.max_step,
            init: self.init,
            columns: vec![],
            output: None,
        }
    }
}

/// Compiles a model for the interpreter: `Err` is the exit code after the diagnostics
/// were printed (2 for bad `--const` syntax, 1 for a model that does not compile).
pub fn load_interpreted(
    file: &Path,
    consts: &[String],
    flag: &str,
) -> Result<Interpreter, ExitCode> {
    let consts = super::build::parse_consts(consts).map_err(|e| {
        eprintln!("error: {flag}: {e}");
        ExitCode::from(2)
    })?;
    match bgc_codegen::compile_file_with_warnings(file, &consts) {
        Ok((system, warnings)) => {
            eprint!("{warnings}");
            Ok(Interpreter::new(system))
        }
        Err(e) => {
            eprintln!("{e}");
            Err(ExitCode::from(1))
        }
    }
}

fn usage(message: &str) -> ExitCode {
    for line in message.lines() {
        eprintln!("error: {line}");
    }
    ExitCode::from(2)
}

/// `--set` names must exist in both models: a name only one has would make the
/// models differ in a way the user did not ask for.
fn check_common_sets(a: &dyn Model, b: &dyn Model, set: &[String]) -> Result<(), String> {
    let mut errors = Vec::new();
    for s in set {
        let Some((name, _)) = s.split_once('=') else {
            continue; // parse_overrides reports the syntax
        };
        let name = name.trim();
        let in_a = a.info().parameter_index(name).is_some();
        let in_b = b.info().parameter_index(name).is_some();
        if in_a != in_b {
            let (has, lacks) = if in_a { ("A", "B") } else { ("B", "A") };
            errors.push(format!(
                "--set {name}: only model {has} has the parameter `{name}`, model {lacks} (`{}`) does not; \
                 both models run on the same parameters",
                if in_a { &b.info().name } else { &a.info().name }
            ));
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors.join("\n"))
    }
}

pub fn run(args: Args) -> ExitCode {
    let a = match load_interpreted(&args.file_a, &args.const_a, "--const-a") {
        Ok(m) => m,
        Err(code) => return code,
    };
    let b = match load_interpreted(&args.file_b, &args.const_b, "--const-b") {
        Ok(m) => m,
        Err(code) => return code,
    };
    if let Err(e) = check_common_sets(&a, &b, &args.set) {
        return usage(&e);
    }
    let (oa, ob) = match (
        parse_overrides(a.info(), &args.set),
        parse_overrides(b.info(), &args.set),
    ) {
        (Ok(oa), Ok(ob)) => (oa, ob),
        (Err(e), _) | (_, Err(e)) => return usage(&e),
    };
    let outputs = match match_outputs(a.info(), b.info(), &args.outputs) {
        Ok(o) => o,
        Err(e) => return usage(&e),
    };
    let (ka, kb) = (a.prepare(&oa), b.prepare(&ob));
    let sim = args.run.simulate_args(&args.set);
    let sim_a = with_model_defaults(&sim, a.info(), &ka);
    let sim_b = with_model_defaults(&sim, b.info(), &kb);
    let initial = |s: &SimulateArgs| match s.init {
        Some(InitArg::Equilibrium) => Initial::Equilibrium,
        _ => Initial::Default,
    };
    let (ia, ib) = (initial(&sim_a), initial(&sim_b));
    // One time span for both: A's (the command line's, else A's `t_end`).
    let options = solve_options(&sim_a, None);
    let result = compare(
        Side {
            model: &a,
            k: &ka,
            initial: &ia,
        },
        Side {
            model: &b,
            k: &kb,
            initial: &ib,
        },
        &outputs,
        &options,
    );
    let cmp = match result {
        Ok(c) => c,
        Err(SolveError::InvalidOptions(m)) => return usage(&m),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    if let Some(path) = &args.csv {
        if let Err(e) = write_csv(path, &cmp) {
            eprintln!("error: {}: {e}", path.display());
            return ExitCode::from(1);
        }
    }
    let stdout = std::io::stdout();
    let mut w = stdout.lock();
    let written = if args.json {
        serde_json::to_writer_pretty(&mut w, &cmp.outputs)
            .map_err(std::io::Error::other)
            .and_then(|_| writeln!(w))
    } else {
        write_table(&mut w, &a, &b, &args, &cmp)
    };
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
    args: &Args,
    cmp: &bgc_runtime::compare::Comparison,
) -> std::io::Result<()> {
    let variant = |file: &Path, consts: &[String]| {
        if consts.is_empty() {
            file.display().to_string()
        } else {
            format!("{} ({})", file.display(), consts.join(", "))
        }
    };
    writeln!(
        w,
        "A: {} `{}`\nB: {} `{}`\nT = {} s, rtol {}",
        variant(&args.file_a, &args.const_a),
        a.info().name,
        variant(&args.file_b, &args.const_b),
        b.info().name,
        cmp.t_end,
        args.run.rtol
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

fn write_csv(path: &Path, cmp: &bgc_runtime::compare::Comparison) -> std::io::Result<()> {
    let mut csv = csv::Writer::from_path(path).map_err(std::io::Error::other)?;
    let m = cmp.outputs.len();
    let header = std::iter::once("time".to_string()).chain(
        cmp.outputs
            .iter()
            .flat_map(|o| [format!("A:{}", o.output), format!("B:{}", o.output)]),
    );
    csv.write_record(header).map_err(std::io::Error::other)?;
    let s = &cmp.simulation;
    for (t, y) in s.times.iter().zip(&s.outputs) {
        let row = std::iter::once(*t).chain((0..m).flat_map(|j| [y[j], y[m + j]]));
        csv.write_record(row.map(|v| v.to_string()))
            .map_err(std::io::Error::other)?;
    }
    csv.flush()
}
