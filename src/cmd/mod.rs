//! One module per subcommand; each exposes `Args` (clap) and `run(Args) -> ExitCode`.
//! Exit codes: 0 success, 1 the model or the run has errors, 2 usage error.

pub mod activity;
pub mod beam;
pub mod build;
pub mod check;
pub mod dot;
pub mod equations;
pub mod simulate;
