//! `bgc`: the bond-graph model compiler's command line (the binary, `src/main.rs`, only
//! calls [`main`]). A library target so that cargo compiles it while the runtime's
//! code is still being generated: a binary waits for every dependency to finish, and
//! this crate was the last step of a fresh build.

mod cmd;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "bgc",
    version,
    about = "Bond-graph model compiler and activity analyser"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Read imports and CSV tables only from the model file's folder and below it
    /// (after resolving symbolic links and `..`), for services that compile models
    /// written by others. Applies to every command that reads a model.
    #[arg(long, global = true)]
    confine: bool,
    /// What a dimensional contradiction or an unknown unit is: `strict` (an error,
    /// the default) or `warn` (a warning, for a model under construction; a model can
    /// also say `units warn;`). Applies to every command that reads a model.
    #[arg(long = "unit-check", global = true, value_enum, default_value_t = UnitsArg::Strict)]
    unit_check: UnitsArg,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum UnitsArg {
    Strict,
    Warn,
}

#[derive(Subcommand)]
enum Command {
    /// Parse and elaborate a model; report every error and warning.
    #[command(
        after_help = "Examples:\n  bgc check models/truck.bg\n  bgc check models/truck.bg --const n_flex=0 --dump"
    )]
    Check(cmd::check::Args),
    /// Print the ordered causal equations of a model.
    #[command(
        after_help = "Examples:\n  bgc equations models/quarter_car.bg\n  bgc equations models/truck.bg --json --no-spans > truck.json"
    )]
    Equations(cmd::equations::Args),
    /// Write the bond graph with causal strokes as Graphviz DOT.
    #[command(
        after_help = "Example:\n  bgc dot models/quarter_car.bg | dot -Tsvg > quarter_car.svg"
    )]
    Dot(cmd::dot::Args),
    /// Generate and compile a simulator crate for a model.
    #[command(
        after_help = "Examples:\n  bgc build models/truck.bg\n  bgc build models/truck.bg --const n_flex=0 -o truck_rigid"
    )]
    Build(cmd::build::Args),
    /// Export a model as an FMI 2.0 unit (Model Exchange and Co-Simulation).
    #[command(
        after_help = "Examples:\n  bgc fmu models/quarter_car.bg -o quarter_car.fmu\n  bgc fmu models/truck.bg --activity --kind cs -o truck.fmu"
    )]
    Fmu(cmd::fmu::Args),
    /// Simulate a model and write CSV.
    #[command(
        after_help = "Examples:\n  bgc simulate models/quarter_car.bg --t-end 5 -o run.csv\n  bgc simulate models/quarter_car.bg --columns body_velocity,tyre_force --plot run.svg -o run.csv\n  bgc simulate models/msd.bg --interpret --set k=400 --plot msd.png"
    )]
    Simulate(cmd::simulate::Args),
    /// Draw columns of a CSV result against time as SVG or PNG.
    #[command(
        after_help = "Examples:\n  bgc plot run.csv --columns body_velocity,tyre_force -o run.svg\n  bgc plot run.csv -o run.png"
    )]
    Plot(cmd::plot::Args),
    /// Simulate a model and report bond activity, conditioning and partitions.
    #[command(
        after_help = "Examples:\n  bgc activity models/truck.bg\n  bgc activity models/beam.bg --set m_L=100 --set omega=6 --section groups --plot activity.svg\n  bgc activity models/truck.bg --const n_flex=0 --json -o rigid.json"
    )]
    Activity(cmd::activity::Args),
    /// Run a model over a parameter grid: activity verdicts per point, maps; `sweep
    /// merge` joins shards.
    #[command(
        after_help = "Examples:\n  bgc sweep models/beam.bg --grid m_L=0.1:300:30 --grid omega=1:12:22 -o fig6_6\n  bgc sweep merge shard1 shard2 -o fig6_6"
    )]
    Sweep(cmd::sweep::Args),
    /// Residual sums of the outputs of two models run on the same inputs.
    #[command(
        after_help = "Example:\n  bgc compare models/truck.bg models/truck.bg --const-b n_flex=0 --outputs v_x,pitch,payload_acc"
    )]
    Compare(cmd::compare::Args),
    /// Write the proper model of one operating point as a new .bg file.
    #[command(
        after_help = "Examples:\n  bgc reduce models/beam.bg --set m_L=100 --set omega=6 -o beam_reduced.bg\n  bgc reduce models/truck.bg --over truck_sweep --where 'flexible.max_ra < 0.03' -o truck_region.bg"
    )]
    Reduce(cmd::reduce::Args),
    /// The static equilibrium (or, with --steady, a steady motion) of a model: states,
    /// element forces, outputs, residual.
    #[command(
        after_help = "Examples:\n  bgc equilibrium models/truck.bg\n  bgc equilibrium models/quarter_car.bg --set m_s=300 --json\n  bgc equilibrium tests/textbook/dc_motor.bg --steady"
    )]
    Equilibrium(cmd::equilibrium::Args),
    /// Modes of a model linearised about an operating point.
    #[command(
        after_help = "Example:\n  bgc linearize models/truck.bg --vs-const n_flex=0 --set m_L=1450"
    )]
    Linearize(cmd::linearize::Args),
    /// Modes of a free-free beam, analytic and finite-element, side by side.
    #[command(after_help = "Example:\n  bgc beam --length 5.283 --rhoA 255.516 --EI 5.519e5")]
    Beam(cmd::beam::Args),
    /// Write an experiment design (factorial, CCD, Box-Behnken, ...) as CSV.
    #[command(
        after_help = "Example:\n  bgc design ccd --range m_L=0.1:300 --range omega=1:12 --centre 5 -o ccd.csv"
    )]
    Design(cmd::design::Args),
    /// Fit a response surface to points in a CSV: coefficients, R², ANOVA, contour.
    #[command(
        after_help = "Example:\n  bgc fit points.csv --response flexible.max_ra --model quadratic --threshold 0.05"
    )]
    Fit(cmd::fit::Args),
    /// Find where a group's maximum relative activity is below a threshold, in few runs.
    #[command(
        after_help = "Example:\n  bgc zone models/beam.bg --range m_L=0.1:300 --range omega=1:12 --group flexible --threshold 0.05 --strategy adaptive -o zone"
    )]
    Zone(cmd::zone::Args),
}

/// Parses the command line and runs the subcommand.
pub fn main() -> ExitCode {
    let matches = with_negative_numbers(Cli::command()).get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    bgc_lang::elaborate::ReadPolicy::set_process_default(bgc_lang::elaborate::ReadPolicy {
        confine: cli.confine,
    });
    bgc_lang::units::UnitsPolicy::set_process_default(match cli.unit_check {
        UnitsArg::Strict => bgc_lang::units::UnitsPolicy::Strict,
        UnitsArg::Warn => bgc_lang::units::UnitsPolicy::Warn,
    });
    match cli.command {
        Command::Check(args) => cmd::check::run(args),
        Command::Equations(args) => cmd::equations::run(args),
        Command::Dot(args) => cmd::dot::run(args),
        Command::Build(args) => cmd::build::run(args),
        Command::Fmu(args) => cmd::fmu::run(args),
        Command::Simulate(args) => cmd::simulate::run(args),
        Command::Plot(args) => cmd::plot::run(args),
        Command::Activity(args) => cmd::activity::run(args),
        Command::Sweep(args) => cmd::sweep::run(args),
        Command::Beam(args) => cmd::beam::run(args),
        Command::Compare(args) => cmd::compare::run(args),
        Command::Reduce(args) => cmd::reduce::run(args),
        Command::Equilibrium(args) => cmd::equilibrium::run(args),
        Command::Linearize(args) => cmd::linearize::run(args),
        Command::Design(args) => cmd::design::run(args),
        Command::Fit(args) => cmd::fit::run(args),
        Command::Zone(args) => cmd::zone::run(args),
    }
}

/// Every (sub)command takes negative numbers as option values (`--t-end -1`, then
/// refused by the command's own check with a message that says why), as `--t-end=-1`
/// already is.
fn with_negative_numbers(command: clap::Command) -> clap::Command {
    let names: Vec<String> = command
        .get_subcommands()
        .map(|s| s.get_name().to_string())
        .collect();
    names
        .into_iter()
        .fold(command.allow_negative_numbers(true), |c, name| {
            c.mut_subcommand(name, with_negative_numbers)
        })
}
