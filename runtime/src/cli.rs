//! The standard simulator command line, shared by generated simulators and `bgc`.
//!
//! A generated simulator's `main` is `bgc_runtime::cli::main(&MODEL)`, which offers
//! `simulate`, `activity`, `sweep`, `linearize` and `info`. A simulator of two models
//! (a model and its reduction, or two `const` variants of one file) has
//! `main_pair(&A, &B)`, which offers `compare` (A against B), `linearize` (A with B
//! beside it) and `sweep` (A swept, B the reference of `rs` metrics). `bgc simulate
//! FILE` and the other commands flatten the same argument structs ([`SimulateArgs`],
//! [`ActivityArgs`], [`crate::sweep::SweepArgs`], [`compare::CompareArgs`],
//! [`linearize::LinearizeArgs`]) into their own arguments and call the same `run_*`
//! functions with interpreted models under `--interpret`, so both backends speak the
//! same options and print the same results. Every command that runs a model takes the
//! solver options of [`SolverArgs`]; `simulate` and `activity` share the run's options
//! ([`RunArgs`]), and only `simulate`, which writes a CSV, takes the CSV's (`--columns`,
//! `--plain-header`), so `activity` refuses them rather than ignoring them.
//!
//! Guarantees:
//! - Exit codes: 0 success; 1 the run failed (the message says when and which state;
//!   what was computed is still written) or the model has no equilibrium; 2 usage
//!   errors (an unknown `--set` name or `--columns` entry lists the valid names and
//!   suggests the closest one).
//! - CSV: a header line, then one line per sample: `time`, the states, the outputs (or
//!   the `--columns` selection, `time` always first), numbers in the shortest text
//!   that reads back exactly ([`shortest_number`]: `1e-300`, `0.1`, `2795.85`). A
//!   column whose unit the compiler's dimension check knows is headed `name [unit]`
//!   (`time [s]`, `v_x [m/s]`; [`crate::QuantityUnits::label`], the form
//!   `crate::plot::split_unit` reads back), a dimensionless or unknown one by its bare
//!   name; `--plain-header` writes bare names only. `--columns` takes the bare names
//!   (or the headers as written).

use std::ffi::OsString;
use std::io::{self, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};

pub mod compare;
pub mod linearize;
mod stats;

use crate::activity::{analyze, AnalysisOptions};
use crate::model::{InitialCondition, Model, ModelInfo};
use crate::solve::{
    simulate, Initial, Method, Output, Simulation, SolveError, SolveOptions, Stopwatch,
};
use crate::suggest::closest;

/// How the run starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum InitArg {
    /// The model's initial state (its `init` lines, else zero).
    Default,
    /// Static equilibrium: momenta zero, displacements solved for rest.
    Equilibrium,
}

/// The solver options every command that runs a model takes (`simulate`, `activity`,
/// `sweep`, `compare`, `linearize`, `bgc zone`): flattened into each, so the flags and
/// their defaults are declared once.
#[derive(Args, Clone, Debug, PartialEq)]
pub struct SolverArgs {
    /// End time of the run (default: the model's `t_end` parameter if it has one, else
    /// 10).
    #[arg(long, allow_hyphen_values = true)]
    pub t_end: Option<f64>,
    /// Integration method.
    #[arg(long, value_enum, default_value_t = Method::Bdf)]
    pub method: Method,
    /// Relative tolerance.
    #[arg(long, default_value_t = 1e-6, allow_hyphen_values = true)]
    pub rtol: f64,
    /// Absolute tolerance, relative to each state's scale: the error allowed in a state
    /// is `rtol |x| + atol s`, where `s` is the largest of 1, `|x(0)|` and how far the
    /// state's initial rate (to second order) carries it over one output interval or the
    /// model's fastest time scale, whichever is shorter; so a model whose numbers are
    /// large is integrated as it would be in smaller units.
    #[arg(long, default_value_t = 1e-9, allow_hyphen_values = true)]
    pub atol: f64,
    /// Output interval (default: t-end / 1000).
    #[arg(long, allow_hyphen_values = true)]
    pub dt: Option<f64>,
    /// Steps before the run is given up.
    #[arg(long, default_value_t = 10_000_000)]
    pub max_steps: usize,
    /// Longest step the solver may take (default: the output interval with a grid, no
    /// limit with `--every-step`), so that no input shorter than it is stepped over.
    #[arg(long, allow_hyphen_values = true)]
    pub max_step: Option<f64>,
    /// Initial state (default: what the model declares; `init equilibrium;` in a model
    /// makes it `equilibrium`, otherwise `default`).
    #[arg(long, value_enum)]
    pub init: Option<InitArg>,
}

impl Default for SolverArgs {
    /// The defaults of the flags.
    fn default() -> Self {
        SolverArgs {
            t_end: None,
            method: Method::Bdf,
            rtol: 1e-6,
            atol: 1e-9,
            dt: None,
            max_steps: 10_000_000,
            max_step: None,
            init: None,
        }
    }
}

impl SolverArgs {
    /// The run arguments of a run on a grid with these options and `set`.
    pub fn run_args(&self, set: &[String]) -> RunArgs {
        RunArgs {
            set: set.to_vec(),
            solver: self.clone(),
            every_step: false,
            output: None,
            stats: false,
        }
    }

    /// The command-line words that parse back to these options.
    pub fn to_args(&self) -> Vec<OsString> {
        let mut words = Words::default();
        words.optional("--t-end", self.t_end.map(exact));
        words.value("--method", value_name(&self.method));
        words.value("--rtol", exact(self.rtol));
        words.value("--atol", exact(self.atol));
        words.optional("--dt", self.dt.map(exact));
        words.value("--max-steps", self.max_steps.to_string());
        words.optional("--max-step", self.max_step.map(exact));
        words.optional("--init", self.init.as_ref().map(value_name));
        words.into()
    }

    /// The initial condition these options ask for, the model's declaration filled in
    /// where they are silent (see [`with_model_defaults`]).
    pub fn initial(&self, info: &ModelInfo) -> Initial {
        let init = self.init.unwrap_or(match info.initial_condition {
            InitialCondition::Given => InitArg::Default,
            InitialCondition::Equilibrium => InitArg::Equilibrium,
        });
        match init {
            InitArg::Default => Initial::Default,
            InitArg::Equilibrium => Initial::Equilibrium,
        }
    }
}

/// Options of a run, shared by `simulate` and `activity` (and the runs of `sweep`,
/// `compare`, `linearize` and `reduce`).
#[derive(Args, Clone, Debug, PartialEq)]
pub struct RunArgs {
    /// Override a parameter, e.g. `--set front.k=2e5` (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    #[command(flatten)]
    pub solver: SolverArgs,
    /// Keep every accepted step instead of a fixed grid (`simulate` writes them all),
    /// and let steps grow beyond the grid's spacing.
    #[arg(long, conflicts_with = "dt")]
    pub every_step: bool,
    /// Output file (default: standard output).
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// After the run, print to standard error what the solver did (steps, right-hand
    /// sides, Jacobians, LU factorisations) and the time of one right-hand side and one
    /// Jacobian at the initial state (a timed loop of about 0.2 s each).
    #[arg(long)]
    pub stats: bool,
}

/// Options of `simulate`: the run and what its CSV holds. `activity` writes a report,
/// not a CSV, so it takes [`RunArgs`] alone and refuses `--columns`.
#[derive(Args, Clone, Debug, PartialEq)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub run: RunArgs,
    /// Columns to write, e.g. `--columns body.p,x_body` (default: all).
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    pub columns: Vec<String>,
    /// Write the CSV header with bare names (`time,v_x`) instead of `time [s],v_x [m/s]`,
    /// for scripts that look columns up by name.
    #[arg(long)]
    pub plain_header: bool,
}

/// Options of `activity`: the run, the window and the analysis.
#[derive(Args, Clone, Debug, PartialEq)]
pub struct ActivityArgs {
    #[command(flatten)]
    pub run: RunArgs,
    /// Start of the activity window (default 0).
    #[arg(long, allow_hyphen_values = true)]
    pub from: Option<f64>,
    /// End of the activity window (default: t-end).
    #[arg(long, allow_hyphen_values = true)]
    pub to: Option<f64>,
    /// Relative-activity threshold below which a bond is conditioned.
    #[arg(long, default_value_t = 0.05, allow_hyphen_values = true)]
    pub threshold: f64,
    /// Write the report as JSON (schema: runtime/ACTIVITY_SCHEMA.md).
    #[arg(long)]
    pub json: bool,
    /// Print every section of the report after the summary.
    #[arg(long)]
    pub detail: bool,
    /// Print this section after the summary (repeatable): bonds, junctions,
    /// conditioned, partitions, removable, causality, groups, power, warnings.
    #[arg(long = "section", value_name = "NAME")]
    pub sections: Vec<String>,
}

#[derive(Parser, Debug)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the model and write CSV: time, states, outputs.
    Simulate {
        #[command(flatten)]
        sim: SimulateArgs,
        #[command(flatten)]
        plot: crate::plot::PlotArg,
    },
    /// Run the model and report bond activity, conditioning and partitions.
    Activity {
        #[command(flatten)]
        activity: ActivityArgs,
        #[command(flatten)]
        plot: crate::plot::PlotArg,
    },
    /// Print the model's metadata (states, parameters, elements, bonds...) as JSON.
    Info,
    /// Run the model over a parameter grid: activity verdicts per point, maps.
    Sweep(crate::sweep::SweepArgs),
    /// Modes of the model linearised about an operating point.
    Linearize(linearize::LinearizeArgs),
}

#[derive(Parser, Debug)]
struct PairCli {
    #[command(subcommand)]
    command: PairCommand,
}

#[derive(Subcommand, Debug)]
enum PairCommand {
    /// Residual sums of the outputs of model A against model B on the same inputs.
    Compare(compare::CompareArgs),
    /// Modes of model A linearised about an operating point, model B's beside them.
    Linearize(linearize::LinearizeArgs),
    /// Run model A over a parameter grid; `rs` metrics compare it with model B.
    Sweep(crate::sweep::SweepArgs),
}

/// The `main` of a generated simulator: parses `std::env::args` and runs the subcommand.
pub fn main(model: &dyn Model) -> ExitCode {
    main_with_args(model, std::env::args_os())
}

/// [`main`] with the arguments given (the first is the program name).
pub fn main_with_args<I, T>(model: &dyn Model, args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let name = model.info().name.clone();
    let about = format!("Simulator of the bond-graph model `{name}` (generated by bgc)");
    let cli: Cli = match parse_command_line(name, about, args) {
        Ok(c) => c,
        Err(code) => return code,
    };
    match cli.command {
        Command::Simulate { sim, plot } => run_simulate_plotted(model, &sim, &plot),
        Command::Activity { activity, plot } => run_activity_plotted(model, &activity, &plot),
        Command::Sweep(args) => crate::sweep::run_sweep(model, None, &args),
        Command::Linearize(args) => linearize::run_linearize(model, None, &args),
        Command::Info => match serde_json::to_string_pretty(model.info()) {
            Ok(s) => print_stdout(&format!("{s}\n"), ExitCode::SUCCESS),
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(1)
            }
        },
    }
}

/// Parses a simulator's command line under its name; `Err` is the exit code after
/// clap printed the help, the version or the usage error.
fn parse_command_line<C, I, T>(name: String, about: String, args: I) -> Result<C, ExitCode>
where
    C: clap::Parser,
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    // clap wants a 'static name: leaked, once per call (once per simulator process).
    let static_name: &'static str = Box::leak(name.into_boxed_str());
    let command = <C as clap::CommandFactory>::command()
        .name(static_name)
        .about(about);
    let matches = match command.try_get_matches_from(args) {
        Ok(m) => m,
        Err(e) => {
            let _ = e.print();
            return Err(ExitCode::from(e.exit_code().clamp(0, 255) as u8));
        }
    };
    <C as clap::FromArgMatches>::from_arg_matches(&matches).map_err(|e| {
        let _ = e.print();
        ExitCode::from(2)
    })
}

/// The `main` of a generated simulator of two models, A and B: parses
/// `std::env::args` and runs `compare`, `linearize` or `sweep` with both.
pub fn main_pair(a: &dyn Model, b: &dyn Model) -> ExitCode {
    main_pair_with_args(a, b, std::env::args_os())
}

/// [`main_pair`] with the arguments given (the first is the program name).
pub fn main_pair_with_args<I, T>(a: &dyn Model, b: &dyn Model, args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let (na, nb) = (&a.info().name, &b.info().name);
    let about =
        format!("Simulator of the bond-graph models `{na}` (A) and `{nb}` (B) (generated by bgc)");
    let cli: PairCli = match parse_command_line(format!("{na}-vs-{nb}"), about, args) {
        Ok(c) => c,
        Err(code) => return code,
    };
    match cli.command {
        PairCommand::Compare(args) => compare::run_compare(a, b, &args),
        PairCommand::Linearize(args) => linearize::run_linearize(a, Some(b), &args),
        PairCommand::Sweep(args) => crate::sweep::run_sweep(a, Some(b), &args),
    }
}

/// `simulate`: runs the model and writes the CSV. See the module documentation.
pub fn run_simulate(model: &dyn Model, args: &SimulateArgs) -> ExitCode {
    run_simulate_plotted(model, args, &crate::plot::PlotArg::default())
}

/// [`run_simulate`], and with `--plot` the same columns drawn against time.
pub fn run_simulate_plotted(
    model: &dyn Model,
    args: &SimulateArgs,
    plot: &crate::plot::PlotArg,
) -> ExitCode {
    let info = model.info();
    if let Some(Err(e)) = plot.plot.as_deref().map(crate::plot::check_plot_path) {
        return usage(&e);
    }
    let overrides = match parse_overrides(info, &args.run.set) {
        Ok(o) => o,
        Err(e) => return usage(&e),
    };
    let columns = match select_columns(info, &args.columns) {
        Ok(c) => c,
        Err(e) => return usage(&e),
    };
    let k = model.prepare(&overrides);
    let run = &with_model_defaults(&args.run, info, &k);
    let options = solve_options(run, None);
    let clock = Stopwatch::start();
    let sim = match simulate(model, &k, &options) {
        Ok(s) => s,
        Err(e) => return setup_error(&e),
    };
    let run_time = clock.seconds();
    if let Err(e) = write_output(run.output.as_ref(), |w| {
        write_csv(w, info, &sim, &columns, args.plain_header)
    }) {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    if let Some(path) = &plot.plot {
        if let Err(e) = plot_columns(path, info, &sim, &columns) {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    }
    if run.stats {
        stats::print_stats(model, &k, &options, &sim, run_time);
    }
    report_failure(&sim, true)
}

/// `activity`: runs the model over the window, analyses the bond activity and prints
/// the report (text, or JSON with `--json`; `-o` writes it to a file).
pub fn run_activity(model: &dyn Model, args: &ActivityArgs) -> ExitCode {
    run_activity_plotted(model, args, &crate::plot::PlotArg::default())
}

/// [`run_activity`], and with `--plot` the report's bar charts.
pub fn run_activity_plotted(
    model: &dyn Model,
    args: &ActivityArgs,
    plot: &crate::plot::PlotArg,
) -> ExitCode {
    let info = model.info();
    if let Some(Err(e)) = plot.plot.as_deref().map(crate::plot::check_plot_path) {
        return usage(&e);
    }
    let overrides = match parse_overrides(info, &args.run.set) {
        Ok(o) => o,
        Err(e) => return usage(&e),
    };
    if !(args.threshold.is_finite() && args.threshold >= 0.0) {
        return usage(&format!(
            "--threshold must be a number >= 0, got {}",
            args.threshold
        ));
    }
    let mut sections = Vec::new();
    for name in &args.sections {
        match crate::activity::Section::from_name(name) {
            Some(section) => sections.push(section),
            None => {
                let valid: Vec<&str> = crate::activity::Section::ALL
                    .iter()
                    .map(|s| s.name())
                    .collect();
                return usage(&unknown("section", name, &valid));
            }
        }
    }
    let k = model.prepare(&overrides);
    let sim_args = with_model_defaults(&args.run, info, &k);
    let t_end = sim_args.solver.t_end.unwrap_or(DEFAULT_END_TIME);
    let window = (args.from.unwrap_or(0.0), args.to.unwrap_or(t_end));
    let options = solve_options(&sim_args, Some(window));
    let clock = Stopwatch::start();
    let sim = match simulate(model, &k, &options) {
        Ok(s) => s,
        Err(SolveError::InvalidOptions(m)) => return usage(&m),
        Err(e) => return setup_error(&e),
    };
    let run_time = clock.seconds();
    let report = analyze(
        info,
        &sim.measurement,
        &AnalysisOptions {
            threshold: args.threshold,
        },
    );
    let written = write_output(args.run.output.as_ref(), |w| {
        if args.json {
            serde_json::to_writer_pretty(&mut *w, &report).map_err(json_io_error)?;
            writeln!(w)
        } else {
            let text = if args.detail {
                report.render_text()
            } else {
                report.render_sections(&sections)
            };
            write!(w, "{text}")
        }
    });
    if let Err(e) = written {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    if let Some(path) = &plot.plot {
        if let Err(e) = crate::plot::write_activity_plot(path, &report) {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    }
    if args.run.stats {
        stats::print_stats(model, &k, &options, &sim, run_time);
    }
    if sim.failure.is_some() {
        eprintln!(
            "warning: the report covers [{}, {}] only, where the run stopped",
            sim.measurement.t_from, sim.measurement.t_to
        );
    }
    report_failure(&sim, false)
}

/// End time when neither `--t-end` nor a model parameter `t_end` gives one.
pub const DEFAULT_END_TIME: f64 = 10.0;

/// The arguments with what the model declares filled in where the command line is
/// silent: the end time (`--t-end`, else the model's `t_end` parameter, so `--set
/// t_end=...` works too, else [`DEFAULT_END_TIME`]) and the initial state (`--init`,
/// else the model's [`InitialCondition`]).
pub fn with_model_defaults(args: &RunArgs, info: &ModelInfo, k: &[f64]) -> RunArgs {
    let mut args = args.clone();
    if args.solver.t_end.is_none() {
        args.solver.t_end = info
            .parameter_index("t_end")
            .and_then(|i| k.get(i).copied());
    }
    if args.solver.init.is_none() {
        args.solver.init = Some(match info.initial_condition {
            InitialCondition::Given => InitArg::Default,
            InitialCondition::Equilibrium => InitArg::Equilibrium,
        });
    }
    args
}

/// The solver options the run arguments describe; `window` for `activity`.
pub fn solve_options(args: &RunArgs, window: Option<(f64, f64)>) -> SolveOptions {
    let every_step = args.every_step;
    let args = &args.solver;
    let t_end = args.t_end.unwrap_or(DEFAULT_END_TIME);
    let grid = args.dt.unwrap_or(t_end / 1000.0);
    SolveOptions {
        method: args.method,
        rtol: args.rtol,
        atol: args.atol,
        t_end,
        output: if every_step {
            Output::EveryStep
        } else {
            Output::Grid(grid)
        },
        max_steps: args.max_steps,
        max_step: if every_step {
            args.max_step
        } else {
            Some(args.max_step.unwrap_or(grid))
        },
        window,
        initial: match args.init {
            None | Some(InitArg::Default) => Initial::Default,
            Some(InitArg::Equilibrium) => Initial::Equilibrium,
        },
    }
}

/// One `--set NAME=VALUE`, parsed: the name as written (trimmed) and a finite value.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    pub name: String,
    pub value: f64,
}

impl Setting {
    /// The `NAME=VALUE` word that parses back to exactly this setting: `{:?}` prints
    /// the shortest decimal that round-trips, so the value is forwarded bit for bit.
    pub fn to_arg(&self) -> String {
        format!("{}={:?}", self.name, self.value)
    }
}

/// The one parser of a `--set` word (bgc and every simulator use it): `NAME=VALUE`
/// with a finite number, or why not.
pub fn parse_setting(word: &str) -> Result<Setting, String> {
    let Some((name, value)) = word.split_once('=') else {
        return Err(format!("--set {word}: expected NAME=VALUE"));
    };
    let (name, value) = (name.trim(), value.trim());
    match value.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Setting {
            name: name.to_string(),
            value: v,
        }),
        _ => Err(format!(
            "--set {name}={value}: `{value}` is not a finite number"
        )),
    }
}

/// Parses `--set NAME=VALUE` arguments into the overrides [`Model::prepare`] takes,
/// checking every name against the model's parameters (an unknown one lists the
/// valid names and suggests the closest). Later settings of the same name win; all
/// errors are reported together.
pub fn parse_overrides(info: &ModelInfo, set: &[String]) -> Result<Vec<Option<f64>>, String> {
    let mut overrides = vec![None; info.parameters.len()];
    let mut errors = Vec::new();
    for word in set {
        let setting = match parse_setting(word) {
            Ok(s) => s,
            Err(e) => {
                errors.push(e);
                continue;
            }
        };
        match info.parameter_index(&setting.name) {
            Some(i) => overrides[i] = Some(setting.value),
            None => {
                let names: Vec<&str> = info.parameters.iter().map(|p| p.name.as_str()).collect();
                errors.push(unknown("parameter", &setting.name, &names));
            }
        }
    }
    if errors.is_empty() {
        Ok(overrides)
    } else {
        Err(errors.join("\n"))
    }
}

impl RunArgs {
    /// The command-line words that parse back to these options (`--set` words
    /// re-printed from their values), so a caller that has parsed them can hand them
    /// to a simulator without re-reading its own command line.
    pub fn to_args(&self) -> Vec<OsString> {
        let mut words = Words::default();
        words.settings(&self.set);
        words.extend(self.solver.to_args());
        words.switch("--every-step", self.every_step);
        words.optional("--output", self.output.clone());
        words.switch("--stats", self.stats);
        words.into()
    }
}

impl SimulateArgs {
    /// The command-line words that parse back to these options (see
    /// [`RunArgs::to_args`]).
    pub fn to_args(&self) -> Vec<OsString> {
        let mut words = Words::default();
        words.extend(self.run.to_args());
        if !self.columns.is_empty() {
            words.value("--columns", self.columns.join(","));
        }
        words.switch("--plain-header", self.plain_header);
        words.into()
    }
}

impl ActivityArgs {
    /// The command-line words that parse back to these options (see
    /// [`RunArgs::to_args`]).
    pub fn to_args(&self) -> Vec<OsString> {
        let mut words = Words::default();
        words.extend(self.run.to_args());
        words.optional("--from", self.from.map(exact));
        words.optional("--to", self.to.map(exact));
        words.value("--threshold", exact(self.threshold));
        words.switch("--json", self.json);
        words.into()
    }
}

/// Parsed options written back as command-line words, for a caller that hands them
/// on to a simulator (each command's `to_args`).
#[derive(Default)]
pub(crate) struct Words(Vec<OsString>);

impl Words {
    /// `FLAG VALUE`.
    pub(crate) fn value(&mut self, flag: &str, value: impl Into<OsString>) {
        self.0.push(flag.into());
        self.0.push(value.into());
    }

    /// `FLAG VALUE` where the option was given.
    pub(crate) fn optional(&mut self, flag: &str, value: Option<impl Into<OsString>>) {
        if let Some(value) = value {
            self.value(flag, value);
        }
    }

    /// `FLAG` where the switch is on.
    pub(crate) fn switch(&mut self, flag: &str, on: bool) {
        if on {
            self.0.push(flag.into());
        }
    }

    /// `--set NAME=VALUE` for each word: a valid setting re-printed from its value (so
    /// it reads back exactly), an invalid one as given, for the receiver to refuse
    /// with its own message.
    pub(crate) fn settings(&mut self, set: &[String]) {
        for word in set {
            let word = parse_setting(word).map_or_else(|_| word.clone(), |s| s.to_arg());
            self.value("--set", word);
        }
    }

    pub(crate) fn extend(&mut self, words: Vec<OsString>) {
        self.0.extend(words);
    }
}

impl From<Words> for Vec<OsString> {
    fn from(words: Words) -> Self {
        words.0
    }
}

/// A number in the form that parses back to the same `f64`.
pub(crate) fn exact(value: f64) -> String {
    format!("{value:?}")
}

/// The command-line spelling of a value-enum variant.
fn value_name(v: &impl ValueEnum) -> String {
    v.to_possible_value()
        .map(|p| p.get_name().to_string())
        .unwrap_or_default()
}

/// A CSV column: a state or an output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Column {
    State(usize),
    Output(usize),
}

fn select_columns(info: &ModelInfo, wanted: &[String]) -> Result<Vec<Column>, String> {
    let all: Vec<Column> = (0..info.states.len())
        .map(Column::State)
        .chain((0..info.outputs.len()).map(Column::Output))
        .collect();
    if wanted.is_empty() {
        return Ok(all);
    }
    let mut names: Vec<&str> = vec!["time"];
    names.extend(info.states.iter().map(|s| s.name.as_str()));
    names.extend(info.outputs.iter().map(|s| s.as_str()));
    let mut columns = Vec::new();
    let mut errors = Vec::new();
    for w in wanted.iter().map(|w| w.trim()).filter(|w| !w.is_empty()) {
        if w == "time" {
            continue;
        }
        // A name that is both a state and an output is the state (listed first). The
        // header as written (`v_x [m/s]`) selects its column too.
        match all
            .iter()
            .find(|c| column_name(info, **c) == w || column_header(info, **c) == w)
        {
            Some(c) => columns.push(*c),
            None => errors.push(unknown("column", w, &names)),
        }
    }
    if errors.is_empty() {
        Ok(columns)
    } else {
        Err(errors.join("\n"))
    }
}

fn column_name(info: &ModelInfo, c: Column) -> &str {
    match c {
        Column::State(i) => &info.states[i].name,
        Column::Output(i) => &info.outputs[i],
    }
}

/// The checked unit of a column (`ModelInfo::units`), when the compiler knew it and it
/// is not dimensionless.
fn column_unit(info: &ModelInfo, c: Column) -> Option<String> {
    column_units(info, c)
        .cloned()
        .flatten()
        .filter(|u| u != "1")
}

/// The entry of `ModelInfo::units` for a column (`None`: the units were not checked).
fn column_units(info: &ModelInfo, c: Column) -> Option<&Option<String>> {
    match c {
        Column::State(i) => info.units.states.get(i),
        Column::Output(i) => info.units.outputs.get(i),
    }
}

/// The CSV header of a column: `name [unit]` where the unit is known, else the name.
fn column_header(info: &ModelInfo, c: Column) -> String {
    crate::QuantityUnits::label(column_name(info, c), column_units(info, c))
}

/// The CSV header of the time column: `time [s]` when the model's units were checked
/// (time is in seconds in every checked model), else `time`.
fn time_header(info: &ModelInfo) -> String {
    let unit = (!info.units.is_empty()).then(|| Some("s".to_string()));
    crate::QuantityUnits::label("time", unit.as_ref())
}

fn write_csv(
    w: &mut dyn Write,
    info: &ModelInfo,
    sim: &Simulation,
    columns: &[Column],
    plain_header: bool,
) -> io::Result<()> {
    let mut csv = csv::Writer::from_writer(w);
    let header: Vec<String> = if plain_header {
        std::iter::once("time".to_string())
            .chain(columns.iter().map(|c| column_name(info, *c).to_string()))
            .collect()
    } else {
        std::iter::once(time_header(info))
            .chain(columns.iter().map(|c| column_header(info, *c)))
            .collect()
    };
    csv.write_record(header).map_err(csv_io_error)?;
    for (s, t) in sim.times.iter().enumerate() {
        let row = std::iter::once(*t).chain(columns.iter().map(|c| match c {
            Column::State(i) => sim.states[s][*i],
            Column::Output(i) => sim.outputs[s][*i],
        }));
        csv.write_record(row.map(shortest_number))
            .map_err(csv_io_error)?;
    }
    csv.flush()
}

/// Draws the CSV's columns against time; the time axis takes the unit of the model's
/// `t_end` parameter when it declares one.
fn plot_columns(
    path: &std::path::Path,
    info: &ModelInfo,
    sim: &Simulation,
    columns: &[Column],
) -> Result<(), String> {
    let time_unit = info
        .parameter_index("t_end")
        .and_then(|i| info.parameters[i].unit.clone());
    let time = crate::plot::Series {
        name: "time".into(),
        unit: time_unit,
        values: sim.times.clone(),
    };
    let series: Vec<crate::plot::Series> = columns
        .iter()
        .map(|c| crate::plot::Series {
            name: column_name(info, *c).to_string(),
            unit: column_unit(info, *c),
            values: (0..sim.times.len())
                .map(|s| match c {
                    Column::State(i) => sim.states[s][*i],
                    Column::Output(i) => sim.outputs[s][*i],
                })
                .collect(),
        })
        .collect();
    crate::plot::write_time_plot(path, &info.name, &time, &series)
}

/// The shortest text that reads back as exactly `v`: Rust's `{}` and `{:e}` both
/// print the shortest digits that round-trip, `{}` without an exponent (so `1e-300`
/// would be 300 zeros) and `{:e}` always with one (`1e0`); the shorter is taken, `{}`
/// when they tie.
pub fn shortest_number(v: f64) -> String {
    let plain = v.to_string();
    let exponent = format!("{v:e}");
    if exponent.len() < plain.len() {
        exponent
    } else {
        plain
    }
}

/// A CSV error as the I/O error it is (so that a closed pipe is still recognised).
pub(crate) fn csv_io_error(e: csv::Error) -> io::Error {
    match e.into_kind() {
        csv::ErrorKind::Io(e) => e,
        other => io::Error::other(format!("{other:?}")),
    }
}

/// A JSON error as the I/O error it is, when it is one.
pub(crate) fn json_io_error(e: serde_json::Error) -> io::Error {
    match e.io_error_kind() {
        Some(kind) => io::Error::new(kind, e),
        None => io::Error::other(e),
    }
}

/// Writes what `f` writes to the file `path`, or to standard output.
///
/// A file is written whole or not at all: into a temporary file in the same folder,
/// flushed to disk, then renamed over `path`, so a run killed while writing leaves the
/// previous file intact and never a truncated one. On standard output a closed pipe
/// (the reader has seen enough, as `head` does) ends the output quietly and is not an
/// error.
pub fn write_output(
    path: Option<&PathBuf>,
    f: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> io::Result<()> {
    match path {
        Some(p) => write_file_atomically(p, f),
        None => {
            let stdout = io::stdout();
            let mut w = io::BufWriter::new(stdout.lock());
            match f(&mut w).and_then(|()| w.flush()) {
                Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Ok(()),
                Err(e) => Err(io::Error::new(
                    e.kind(),
                    format!("cannot write to standard output: {e}"),
                )),
                Ok(()) => Ok(()),
            }
        }
    }
}

/// Writes `text` to standard output and returns `done`; a closed pipe is a quiet
/// `done` too, any other failure (a full disk) a message and exit 1.
pub fn print_stdout(text: &str, done: ExitCode) -> ExitCode {
    match write_output(None, |w| w.write_all(text.as_bytes())) {
        Ok(()) => done,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

/// The temporary-file-and-rename write of [`write_output`].
pub fn write_file_atomically(
    path: &std::path::Path,
    f: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> io::Result<()> {
    let context = |e: io::Error| io::Error::new(e.kind(), format!("{}: {e}", path.display()));
    let name = path
        .file_name()
        .ok_or_else(|| context(io::Error::other("not a file name")))?;
    let mut temp_name = std::ffi::OsString::from(".");
    temp_name.push(name);
    temp_name.push(format!(".{}.tmp", std::process::id()));
    let temp = path.with_file_name(temp_name);
    let result = (|| {
        let create = || {
            std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&temp)
        };
        // A leftover of an earlier process of the same id (killed while writing).
        let file = match create() {
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
                std::fs::remove_file(&temp)?;
                create()?
            }
            other => other?,
        };
        let mut w = io::BufWriter::new(file);
        f(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&temp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result.map_err(context)
}

fn report_failure(sim: &Simulation, samples_written: bool) -> ExitCode {
    match &sim.failure {
        None => ExitCode::SUCCESS,
        Some(f) => {
            eprintln!("error: {f}");
            if samples_written {
                eprintln!(
                    "note: {} samples up to t = {} were written",
                    sim.times.len(),
                    f.time
                );
            }
            ExitCode::from(1)
        }
    }
}

pub(crate) fn usage(message: &str) -> ExitCode {
    for line in message.lines() {
        eprintln!("error: {line}");
    }
    ExitCode::from(2)
}

fn setup_error(e: &SolveError) -> ExitCode {
    match e {
        SolveError::InvalidOptions(m) => usage(m),
        SolveError::Equilibrium(_) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

/// "unknown parameter `x` (did you mean `y`?); valid: a, b, c".
pub(crate) fn unknown(what: &str, name: &str, valid: &[&str]) -> String {
    let mut m = format!("unknown {what} `{name}`");
    if let Some(s) = closest(name, valid.iter().copied()) {
        m.push_str(&format!(" (did you mean `{s}`?)"));
    }
    if valid.is_empty() {
        m.push_str(&format!("; the model has no {what}s"));
    } else {
        m.push_str(&format!("; valid {what}s: {}", valid.join(", ")));
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("bgc-cli-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn folder(dir: &std::path::Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_write_that_fails_midway_keeps_the_previous_file_and_leaves_nothing() {
        let dir = temp_dir("atomic-fail");
        let path = dir.join("out.csv");
        std::fs::write(&path, "previous\n").unwrap();
        let result = write_file_atomically(&path, |w| {
            w.write_all(b"time,x\n0,1\n")?;
            w.flush()?;
            Err(io::Error::other("the run was cut short"))
        });
        let message = result.unwrap_err().to_string();
        assert!(message.contains("out.csv"), "{message}");
        assert!(message.contains("cut short"), "{message}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "previous\n");
        assert_eq!(folder(&dir), ["out.csv"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_complete_write_replaces_the_file_through_a_temporary_in_the_same_folder() {
        let dir = temp_dir("atomic-ok");
        let path = dir.join("out.csv");
        std::fs::write(&path, "previous\n").unwrap();
        // A leftover of a killed earlier process with this id does not block the write.
        let leftover = dir.join(format!(".out.csv.{}.tmp", std::process::id()));
        std::fs::write(&leftover, "half a fil").unwrap();
        write_file_atomically(&path, |w| {
            // While writing, the previous file is still whole and the new text is in
            // the temporary next to it.
            assert_eq!(std::fs::read_to_string(&path).unwrap(), "previous\n");
            assert_eq!(folder(&dir).len(), 2);
            w.write_all(b"new\n")
        })
        .unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new\n");
        assert_eq!(folder(&dir), ["out.csv"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn negative_numbers_are_option_values() {
        #[derive(Parser)]
        struct Words {
            #[command(flatten)]
            run: RunArgs,
        }
        let args = Words::try_parse_from([
            "x",
            "--t-end",
            "-1",
            "--max-step",
            "-2e-3",
            "--atol",
            "-1e-9",
        ])
        .map_err(|e| e.to_string())
        .unwrap()
        .run;
        assert_eq!(args.solver.t_end, Some(-1.0));
        assert_eq!(args.solver.max_step, Some(-2e-3));
        assert_eq!(args.solver.atol, -1e-9);
    }

    #[test]
    fn parsed_options_print_back_to_words_that_parse_to_the_same_options() {
        #[derive(Parser)]
        struct Words {
            #[command(flatten)]
            activity: ActivityArgs,
        }
        let parse = |words: Vec<OsString>| {
            Words::try_parse_from(std::iter::once(OsString::from("x")).chain(words))
                .map_err(|e| e.to_string())
                .unwrap()
                .activity
        };
        let words = [
            "--set",
            "k=-1",
            "--set",
            " c = 1e-3",
            "--set",
            "m=0.1",
            "--set",
            "x=1e300",
            "--t-end",
            "-2.5e-7",
            "--method",
            "tr-bdf2",
            "--rtol",
            "1e-10",
            "--max-step",
            "3e-4",
            "--init",
            "equilibrium",
            "--every-step",
            "--stats",
            "-o",
            "out.csv",
            "--from",
            "0.30000000000000004",
            "--threshold",
            "0.1",
            "--json",
        ];
        let first = parse(words.iter().map(OsString::from).collect());
        let again = parse(first.to_args());
        // The same options, and every value bit for bit.
        assert_eq!(
            again.run.solver.t_end.map(f64::to_bits),
            Some((-2.5e-7f64).to_bits())
        );
        assert_eq!(
            again.from.map(f64::to_bits),
            Some(0.30000000000000004f64.to_bits())
        );
        let settings: Vec<Setting> = again
            .run
            .set
            .iter()
            .map(|w| parse_setting(w).unwrap())
            .collect();
        let values: Vec<u64> = settings.iter().map(|s| s.value.to_bits()).collect();
        assert_eq!(
            values,
            [
                (-1.0f64).to_bits(),
                1e-3f64.to_bits(),
                0.1f64.to_bits(),
                1e300f64.to_bits()
            ]
        );
        assert_eq!(settings[1].name, "c");
        assert_eq!(again.run.set, ["k=-1.0", "c=0.001", "m=0.1", "x=1e300"]);
        assert_eq!(
            ActivityArgs {
                run: RunArgs {
                    set: first.run.set.clone(),
                    ..again.run.clone()
                },
                ..again.clone()
            },
            first
        );
        // Defaults print too, and parse back the same.
        let defaults = parse(Vec::new());
        assert_eq!(parse(defaults.to_args()), defaults);

        // `simulate`'s CSV options print back as well; `activity` has none.
        #[derive(Parser)]
        struct SimulateWords {
            #[command(flatten)]
            simulate: SimulateArgs,
        }
        let parse_simulate = |words: Vec<OsString>| {
            SimulateWords::try_parse_from(std::iter::once(OsString::from("x")).chain(words))
                .map_err(|e| e.to_string())
                .unwrap()
                .simulate
        };
        let simulate = parse_simulate(
            [
                "--set",
                "k=2.0",
                "--columns",
                "a.p,b",
                "--plain-header",
                "--dt",
                "0.5",
            ]
            .iter()
            .map(OsString::from)
            .collect(),
        );
        assert_eq!(simulate.columns, ["a.p", "b"]);
        assert!(simulate.plain_header);
        assert_eq!(parse_simulate(simulate.to_args()), simulate);
        assert!(Words::try_parse_from(["x", "--columns", "a.p"]).is_err());
        assert!(Words::try_parse_from(["x", "--plain-header"]).is_err());
    }

    #[test]
    fn a_setting_is_parsed_or_said_why_not() {
        assert_eq!(
            parse_setting("front.k = 2e5").unwrap(),
            Setting {
                name: "front.k".into(),
                value: 2e5
            }
        );
        assert!(parse_setting("k").unwrap_err().contains("NAME=VALUE"));
        assert!(parse_setting("k=inf")
            .unwrap_err()
            .contains("not a finite number"));
        assert!(parse_setting("k=x")
            .unwrap_err()
            .contains("not a finite number"));
    }

    #[test]
    fn csv_numbers_are_the_shortest_text_that_reads_back_exactly() {
        for (v, text) in [
            (1e-300, "1e-300"),
            (0.0, "0"),
            (1.0, "1"),
            (-2.5, "-2.5"),
            (0.1, "0.1"),
            (4.503372328175895e-15, "4.503372328175895e-15"),
            (2795.8500000000004, "2795.8500000000004"),
            (1e21, "1e21"),
            (123456.0, "123456"),
            (f64::MAX, "1.7976931348623157e308"),
            (f64::MIN_POSITIVE / 4.0, "5.562684646268003e-309"),
        ] {
            assert_eq!(shortest_number(v), text);
        }
        // Every text reads back bit for bit, on a spread of magnitudes and signs.
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
            if !v.is_finite() {
                continue;
            }
            let text = shortest_number(v);
            assert_eq!(
                text.parse::<f64>().unwrap().to_bits(),
                v.to_bits(),
                "{text}"
            );
            assert!(text.len() <= format!("{v:e}").len(), "{text}");
        }
    }
}
