//! `bgc`: the bond-graph model compiler's command line.

mod cmd;

use clap::{Parser, Subcommand};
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
}

#[derive(Subcommand)]
enum Command {
    /// Parse and elaborate a model; report every error and warning.
    Check(cmd::check::Args),
    /// Print the ordered causal equations of a model.
    Equations(cmd::equations::Args),
    /// Write the bond graph with causal strokes as Graphviz DOT.
    Dot(cmd::dot::Args),
    /// Generate and compile a simulator crate for a model.
    Build(cmd::build::Args),
    /// Simulate a model and write CSV.
    Simulate(cmd::simulate::Args),
    /// Draw columns of a CSV result against time as SVG.
    Plot(cmd::plot::Args),
    /// Simulate a model and report bond activity, conditioning and partitions.
    Activity(cmd::activity::Args),
    /// Run a model over a parameter grid: activity verdicts per point, maps; `sweep
    /// merge` joins shards.
    Sweep(cmd::sweep::Args),
    /// Residual sums of the outputs of two models run on the same inputs.
    Compare(cmd::compare::Args),
    /// Write the proper model of one operating point as a new .bg file.
    Reduce(cmd::reduce::Args),
    /// The static equilibrium (or, with --steady, a steady motion) of a model: states,
    /// element forces, outputs, residual.
    Equilibrium(cmd::equilibrium::Args),
    /// Modes of a model linearised about an operating point.
    Linearize(cmd::linearize::Args),
    /// Modes of a free-free beam, analytic and finite-element, side by side.
    Beam(cmd::beam::Args),
    /// Write an experiment design (factorial, CCD, Box-Behnken, ...) as CSV.
    Design(cmd::design::Args),
    /// Fit a response surface to points in a CSV: coefficients, R², ANOVA, contour.
    Fit(cmd::fit::Args),
    /// Find where a group's maximum relative activity is below a threshold, in few runs.
    Zone(cmd::zone::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check(args) => cmd::check::run(args),
        Command::Equations(args) => cmd::equations::run(args),
        Command::Dot(args) => cmd::dot::run(args),
        Command::Build(args) => cmd::build::run(args),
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
