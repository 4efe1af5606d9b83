//! `bgc simulate FILE [--interpret | --compile] [--const N=V] [simulate options]`: runs a model and
//! writes CSV.
//!
//! By default the model's compiled simulator runs (built on first use and cached by a
//! hash of its generated code, see [`super::build`]) with the options as bgc parsed
//! them (the `--set` names checked against the model before anything is built);
//! `--interpret` evaluates the equations in-process with the interpreter, which is also
//! the default above [`super::COMPILE_UP_TO`] equations (`--compile` builds the simulator
//! all the same). Both take the runtime's [`bgc_runtime::cli::SimulateArgs`], so they accept the same
//! options and write the same CSV.

use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// Evaluate the equations with the interpreter instead of compiling a simulator
    /// (the default for a model of more than 20,000 equations).
    #[arg(long)]
    pub interpret: bool,
    /// Compile the model's simulator even when it is large enough that bgc would
    /// interpret it (more than 20,000 equations: rustc takes minutes).
    #[arg(long, conflicts_with = "interpret")]
    pub compile: bool,
    /// Override a compile-time `const`, e.g. `--const n_flex=0` (repeatable).
    #[arg(long = "const", value_name = "NAME=VALUE")]
    pub consts: Vec<String>,
    #[command(flatten)]
    pub sim: bgc_runtime::cli::SimulateArgs,
    #[command(flatten)]
    pub plot: bgc_runtime::plot::PlotArg,
}

pub fn run(args: Args) -> ExitCode {
    super::run_model(
        &args.file,
        super::Backend::from_flags(args.interpret, args.compile),
        &args.consts,
        "simulate",
        &args.sim.run.set,
        args.sim
            .to_args()
            .into_iter()
            .chain(args.plot.to_args())
            .collect(),
        |model| bgc_runtime::cli::run_simulate_plotted(model, &args.sim, &args.plot),
    )
}
