//! `bgc sweep FILE [--interpret] [--const N=V] [sweep options] -o DIR` and
//! `bgc sweep merge DIR... -o OUT`: parameter sweeps, in one process.
//!
//! The sweep itself is the runtime's ([`bgc_runtime::sweep`], documented there with
//! its files and exit codes), so it works the same for every backend: by default the
//! model's compiled simulator (built and cached as for `bgc activity`) runs it, the
//! arguments forwarded, the process replaced by the simulator's so that a signal to
//! `bgc` (a `kill`, a batch system's time limit) reaches the sweep; with `--interpret`
//! the interpreter runs it in this process.
//!
//! A `const` given as `--grid` is refused before anything is built: a const is
//! compile-time, so each value needs a sweep of its own with `--const`.
//!
//! With `--metric rs:OUTPUT` the sweep needs a reference model, `--reference-const
//! N=V` (the swept file with its `--const`s and these) or `--reference B.bg` (with
//! `--reference-const` as its consts): bgc builds a simulator that holds both models
//! (cached like any other, [`super::build::pair_simulator`]) and runs its `sweep`, or
//! with `--interpret` runs both interpreted here.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use bgc_lang::interpret::Interpreter;
use bgc_lang::parse::ast::{Item, Stmt};

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    pub merge: Option<Merge>,
    /// The `.bg` model file.
    #[arg(required = true)]
    pub file: Option<PathBuf>,
    /// Evaluate the equations with the interpreter instead of compiling a simulator.
    #[arg(long)]
    pub interpret: bool,
    /// Override a compile-time `const`, e.g. `--const n_flex=0` (repeatable).
    #[arg(long = "const", value_name = "NAME=VALUE")]
    pub consts: Vec<String>,
    #[command(flatten)]
    pub sweep: bgc_runtime::sweep::SweepArgs,
}

#[derive(clap::Subcommand)]
pub enum Merge {
    /// Join the folders of the shards of one sweep (`--shard I/N`) into the files an
    /// unsharded run writes.
    Merge {
        /// The shard folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder.
        #[arg(short = 'o', long = "output", value_name = "DIR", required = true)]
        output: PathBuf,
    },
}

pub fn run(args: Args) -> ExitCode {
    if let Some(Merge::Merge { dirs, output }) = &args.merge {
        return bgc_runtime::sweep::run_merge(dirs, output);
    }
    let Some(file) = args.file.clone() else {
        eprintln!("error: give the model file: bgc sweep FILE --grid NAME=SPEC -o DIR");
        return ExitCode::from(2);
    };
    if let Err(e) = no_const_grids(&file, &args.sweep.grid) {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let recorded: Vec<String> = std::env::args().collect();
    let recorded = serde_json::to_string(&recorded).unwrap_or_default();
    let paired = args.sweep.reference.is_some() || !args.sweep.reference_const.is_empty();
    if paired {
        return run_with_reference(&args, &file, recorded);
    }
    if args.interpret {
        let mut sweep = args.sweep.clone();
        sweep.model_file = Some(file.clone());
        sweep.recorded_command = Some(recorded);
        return super::run_model(
            &file,
            super::Backend::Interpreted,
            &args.consts,
            "sweep",
            &[],
            Vec::new(),
            |model| bgc_runtime::sweep::run_sweep(model, None, &sweep),
        );
    }
    let consts = match super::build::parse_consts(&args.consts) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let bin = match super::build::simulator(&file, &consts, None, false) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(1);
        }
    };
    exec(sweep_command(&bin, &file, &recorded), &bin)
}

/// `<bin> sweep ARGS --model-file FILE --recorded-command JSON`: the arguments as
/// given, without the ones bgc consumed.
fn sweep_command(bin: &Path, file: &Path, recorded: &str) -> std::process::Command {
    let mut command = std::process::Command::new(bin);
    command
        .arg("sweep")
        .args(super::build::forwarded_args(file))
        .arg("--model-file")
        .arg(file)
        .arg("--recorded-command")
        .arg(recorded);
    command
}

/// A sweep with a reference model (`rs` metrics): the swept model is `FILE` with
/// `--const`; the reference is `--reference B.bg` with `--reference-const`, or, without
/// `--reference`, `FILE` with `--const` and then `--reference-const`. Both run in one
/// process: the pair simulator's `sweep`, or both interpreted.
fn run_with_reference(args: &Args, file: &Path, recorded: String) -> ExitCode {
    let a = match super::compare::load(file, &args.consts, "--const") {
        Ok(s) => s,
        Err(code) => return code,
    };
    let (reference_file, reference_consts) = match &args.sweep.reference {
        Some(b) => (b.clone(), args.sweep.reference_const.clone()),
        None => {
            let mut consts = args.consts.clone();
            consts.extend(args.sweep.reference_const.iter().cloned());
            (file.to_path_buf(), consts)
        }
    };
    if let Err(e) = no_const_grids(&reference_file, &args.sweep.grid) {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let b = match super::compare::load(&reference_file, &reference_consts, "--reference-const") {
        Ok(s) => s,
        Err(code) => return code,
    };
    if args.interpret {
        let mut sweep = args.sweep.clone();
        sweep.model_file = Some(file.to_path_buf());
        sweep.recorded_command = Some(recorded);
        let (a, b) = (Interpreter::new(a), Interpreter::new(b));
        return bgc_runtime::sweep::run_sweep(&a, Some(&b), &sweep);
    }
    match super::build::pair_simulator((&a, file), (&b, &reference_file)) {
        Ok(bin) => exec(sweep_command(&bin, file, &recorded), &bin),
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(1)
        }
    }
}

/// Replaces this process by the simulator's (Unix), else runs it and passes its exit
/// code on.
fn exec(mut command: std::process::Command, bin: &Path) -> ExitCode {
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        let e = command.exec();
        eprintln!("error: cannot run `{}`: {e}", bin.display());
        ExitCode::from(1)
    }
    #[cfg(not(unix))]
    match command.status() {
        Ok(status) => ExitCode::from(status.code().map_or(1, |c| c.clamp(0, 255) as u8)),
        Err(e) => {
            eprintln!("error: cannot run `{}`: {e}", bin.display());
            ExitCode::from(1)
        }
    }
}

/// Refuses a `--grid` over a name the model file declares as `const`.
fn no_const_grids(file: &Path, grids: &[String]) -> Result<(), String> {
    let consts = declared_consts(file);
    for spec in grids {
        let name = spec
            .split_once('=')
            .map_or(spec.as_str(), |(n, _)| n)
            .trim();
        if consts.iter().any(|c| c == name) {
            return Err(format!(
                "--grid {spec}: `{name}` is a const of {}, fixed when the model is compiled, so it cannot vary within a sweep; \
                 give it with --const {name}=VALUE and run one sweep per value",
                file.display()
            ));
        }
    }
    Ok(())
}

/// The names of the `const`s the file declares at file and model level (none when it
/// does not parse: the build reports that with its diagnostics).
fn declared_consts(file: &Path) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(file) else {
        return Vec::new();
    };
    let mut sources = bgc_lang::diagnostic::Sources::default();
    let id = sources.add(file, text.clone());
    let (Some(ast), _) = bgc_lang::parse::parse(id, &text) else {
        return Vec::new();
    };
    let mut names = Vec::new();
    for item in &ast.items {
        match item {
            Item::Const(c) => names.push(c.name.name.clone()),
            Item::Model(b) => {
                for s in &b.body {
                    if let Stmt::Const(c) = s {
                        names.push(c.name.name.clone());
                    }
                }
            }
            _ => {}
        }
    }
    names
}
