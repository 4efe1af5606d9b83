//! `bgc equilibrium FILE [--set N=V] [--const N=V] [--steady] [--at T] [--json]`: the
//! operating point of a model on its own, without a run.
//!
//! By default the static equilibrium (what `--init equilibrium` starts a run from):
//! momenta zero, the displacements solved for rest by the runtime's
//! [`bgc_runtime::equilibrium::equilibrium`]. `--steady` frees the momenta too, for a
//! steady motion such as a DC motor at speed. Sources are evaluated at `--at` (default
//! 0). The report: the states found, the force of every C element (its effort: spring
//! forces, tyre loads), with `--steady` the flow of every I element (speeds,
//! currents), the outputs, and the residual (the norm of the derivatives and the
//! largest scaled one against its tolerance). Each value carries its unit where the
//! model's dimension check fixes it (`0.098 m`; `unit` in the JSON, `null` where
//! unknown). The equations are evaluated in-process
//! (the interpreter): a few evaluations need no compiled simulator.
//!
//! Exit codes: 0 found; 1 the model has errors, or no equilibrium exists (the message
//! says which derivative cannot vanish, and when a momentum's is the reason, that
//! `--steady` looks for a steady motion instead); 2 usage errors (an unknown `--set`
//! name lists the valid ones).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use bgc_lang::interpret::Interpreter;
use bgc_runtime::equilibrium::{equilibrium, steady_state, Equilibrium, EquilibriumOptions};
use bgc_runtime::{ElementKind, Model, StateKind};
use serde::Serialize;

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// Override a parameter, e.g. `--set front.k=2e5` (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Override a compile-time `const`, e.g. `--const n_flex=0` (repeatable).
    #[arg(long = "const", value_name = "NAME=VALUE")]
    pub consts: Vec<String>,
    /// A steady motion: the momenta are solved for too (a motor at speed), not zero.
    #[arg(long)]
    pub steady: bool,
    /// The time at which the sources are evaluated.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub at: f64,
    /// Write the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// One named number, with its unit where the model's dimension check fixes it.
#[derive(Serialize)]
struct Value {
    name: String,
    value: f64,
    unit: Option<String>,
}

/// The report, as printed and as JSON.
#[derive(Serialize)]
struct Report {
    model: String,
    /// `static` (momenta zero) or `steady` (momenta solved for).
    kind: &'static str,
    t: f64,
    /// Every state, momenta and displacements and integrators.
    states: Vec<Value>,
    /// The effort of every C element (`spring.e`: its force).
    forces: Vec<Value>,
    /// With `--steady`: the flow of every I element (`rotor.f`: its speed).
    flows: Vec<Value>,
    outputs: Vec<Value>,
    parameters: Vec<Value>,
    /// Euclidean norm of the state derivatives.
    residual_norm: f64,
    /// Largest derivative relative to the terms that cancel in it.
    scaled_residual: f64,
    tolerance: f64,
    iterations: usize,
}

pub fn run(args: Args) -> ExitCode {
    let consts = match super::build::parse_consts(&args.consts) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if !args.at.is_finite() {
        eprintln!("error: --at must be a finite time, got {}", args.at);
        return ExitCode::from(2);
    }
    let model = match bgc_lang::driver::compile_file_with_warnings(&args.file, &consts) {
        Ok((system, warnings)) => {
            eprint!("{warnings}");
            Interpreter::new(system)
        }
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(1);
        }
    };
    let info = model.info();
    let overrides = match bgc_runtime::cli::parse_overrides(info, &args.set) {
        Ok(o) => o,
        Err(e) => {
            for line in e.lines() {
                eprintln!("error: {line}");
            }
            return ExitCode::from(2);
        }
    };
    let k = model.prepare(&overrides);
    let mut x0 = vec![0.0; info.states.len()];
    model.initial_state(&k, &mut x0);
    let options = EquilibriumOptions {
        t: args.at,
        ..EquilibriumOptions::default()
    };
    let found = if args.steady {
        steady_state(&model, &k, &x0, &options)
    } else {
        equilibrium(&model, &k, &x0, &options)
    };
    let found = match found {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {}: {e}", args.file.display());
            let momentum = e
                .worst_state
                .as_deref()
                .and_then(|n| info.state_index(n))
                .is_some_and(|i| info.states[i].kind == StateKind::Momentum);
            if momentum && !args.steady {
                eprintln!(
                    "note: at rest the momentum `{}` cannot stay constant: a source drives \
                     the model; for a steady motion with the momenta solved for (a motor at \
                     speed), run with --steady",
                    e.worst_state.as_deref().unwrap_or("")
                );
            } else if args.steady {
                eprintln!(
                    "note: no steady state: the derivative of `{}` cannot vanish for any \
                     momenta and displacements (a net force on a free mass, a source into \
                     a storage element with no loss)",
                    e.worst_state.as_deref().unwrap_or("")
                );
            }
            return ExitCode::from(1);
        }
    };
    let report = report(&model, &k, &found, &args, &options);
    let text = if args.json {
        match serde_json::to_string_pretty(&report) {
            Ok(s) => format!("{s}\n"),
            Err(e) => {
                eprintln!("error: cannot write JSON: {e}");
                return ExitCode::from(1);
            }
        }
    } else {
        render(&report)
    };
    super::print_stdout(&text, ExitCode::SUCCESS)
}

fn report(
    model: &Interpreter,
    k: &[f64],
    found: &Equilibrium,
    args: &Args,
    options: &EquilibriumOptions,
) -> Report {
    let info = model.info();
    let n = info.states.len();
    let mut dx = vec![0.0; n];
    let mut effort = vec![0.0; info.bonds.len()];
    let mut flow = vec![0.0; info.bonds.len()];
    model.instrumented(args.at, &found.x, k, &mut dx, &mut effort, &mut flow);
    let mut y = vec![0.0; info.outputs.len()];
    model.outputs(args.at, &found.x, k, &mut y);
    let units = &info.units;
    let unit_of = |us: &[Option<String>], i: usize| us.get(i).cloned().flatten();
    let bond_unit = |b: usize, var: &str| {
        let u = units.bonds.get(b)?;
        if var == "e" {
            u.effort.clone()
        } else {
            u.flow.clone()
        }
    };
    let per_element = |kind: ElementKind, values: &[f64], var: &str| -> Vec<Value> {
        info.elements
            .iter()
            .filter(|e| e.kind == kind)
            .filter_map(|e| {
                let b = *e.bonds.first()?;
                Some(Value {
                    name: format!("{}.{var}", e.name),
                    value: values[b],
                    unit: bond_unit(b, var),
                })
            })
            .collect()
    };
    Report {
        model: info.name.clone(),
        kind: if args.steady { "steady" } else { "static" },
        t: args.at,
        states: info
            .states
            .iter()
            .zip(&found.x)
            .enumerate()
            .map(|(i, (s, v))| Value {
                name: s.name.clone(),
                value: *v,
                unit: unit_of(&units.states, i),
            })
            .collect(),
        forces: per_element(ElementKind::C, &effort, "e"),
        flows: if args.steady {
            per_element(ElementKind::I, &flow, "f")
        } else {
            Vec::new()
        },
        outputs: info
            .outputs
            .iter()
            .zip(&y)
            .enumerate()
            .map(|(i, (o, v))| Value {
                name: o.clone(),
                value: *v,
                unit: unit_of(&units.outputs, i),
            })
            .collect(),
        parameters: info
            .parameters
            .iter()
            .zip(k)
            .enumerate()
            .map(|(i, (p, v))| Value {
                name: p.name.clone(),
                value: *v,
                unit: unit_of(&units.parameters, i),
            })
            .collect(),
        residual_norm: found.residual_norm,
        scaled_residual: found.scaled_residual,
        tolerance: options.tol,
        iterations: found.iterations,
    }
}

fn render(r: &Report) -> String {
    let mut s = String::new();
    let what = if r.kind == "steady" {
        "steady state (every derivative zero, momenta solved for)"
    } else {
        "static equilibrium (momenta zero, displacements solved for)"
    };
    let _ = writeln!(s, "model {}: {what} at t = {}", r.model, r.t);
    let section = |s: &mut String, title: &str, values: &[Value]| {
        if values.is_empty() {
            return;
        }
        let _ = writeln!(s, "{title}:");
        let width = values
            .iter()
            .map(|v| v.name.chars().count())
            .max()
            .unwrap_or(0);
        for v in values {
            // A dimensionless value ("1") is written bare, as in the CSV headers.
            let unit = match v.unit.as_deref() {
                Some(u) if u != "1" => format!(" {u}"),
                _ => String::new(),
            };
            let _ = writeln!(s, "  {:<width$}  {}{unit}", v.name, v.value);
        }
    };
    section(&mut s, "states", &r.states);
    section(&mut s, "forces (effort of each C element)", &r.forces);
    section(&mut s, "flows (of each I element)", &r.flows);
    section(&mut s, "outputs", &r.outputs);
    let _ = writeln!(
        s,
        "residual: |dx/dt| = {:.3e}, largest scaled {:.3e} (tolerance {:e}), {} iterations",
        r.residual_norm, r.scaled_residual, r.tolerance, r.iterations
    );
    s
}
