//! Derivative and Jacobian evaluations per second: generated code, the interpreter and
//! hand-written Rust of the same model, measured in one run and reported as ratios to
//! the hand-written one (see `BENCHMARKS.md`).
//!
//! `cargo run --release -p bgc-codegen-example --bin bench [-- SECONDS_PER_SAMPLE]`
//!
//! Each model is evaluated through `&dyn Model`, as the runtime calls it, at a fixed
//! state near its initial state. Samples of the three implementations are interleaved
//! and the best of five is kept, which filters out interference from other processes.

use bgc_codegen_example::{registry::ENTRIES, Source};
use bgc_lang::interpret::Interpreter;
use bgc_runtime::Model;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Instant;

struct Case {
    name: &'static str,
    file: &'static str,
    hand: Box<dyn Model>,
}

/// What is timed.
#[derive(Clone, Copy, PartialEq)]
enum What {
    Derivatives,
    Jacobian,
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn generated(file: &str) -> Option<&'static dyn Model> {
    let path = repo().join(file).canonicalize().ok()?;
    let path = path.display().to_string();
    ENTRIES.iter().find_map(|e| match (e.source, e.model) {
        (Source::File(p), Ok(m)) if p == path => Some(m),
        _ => None,
    })
}

/// A state near the initial one (every state moved a little, so no branch sits on a
/// special value).
fn point(model: &dyn Model) -> (Vec<f64>, Vec<f64>) {
    let k = model.prepare(&[]);
    let n = model.info().states.len();
    let mut x = vec![0.0; n];
    model.initial_state(&k, &mut x);
    for (i, v) in x.iter_mut().enumerate() {
        *v += 1e-3 * ((i as f64 * 0.7).sin() + 0.1) * (1.0 + v.abs());
    }
    (x, k)
}

/// Evaluations per second over about `seconds`.
fn rate(model: &dyn Model, what: What, x: &[f64], k: &[f64], seconds: f64) -> f64 {
    let n = x.len();
    let mut out = vec![0.0; if what == What::Jacobian { n * n } else { n }];
    let mut iters = 16u64;
    loop {
        let start = Instant::now();
        for i in 0..iters {
            let (t, x, k) = (black_box(i as f64 * 1e-9), black_box(x), black_box(k));
            match what {
                What::Derivatives => model.derivatives(t, x, k, &mut out),
                What::Jacobian => model.jacobian(t, x, k, &mut out),
            }
            black_box(&mut out);
        }
        let dt = start.elapsed().as_secs_f64();
        if dt >= seconds {
            return iters as f64 / dt;
        }
        iters = if dt > 0.0 {
            ((iters as f64 * 1.2 * seconds / dt) as u64).max(iters * 2)
        } else {
            iters * 16
        };
    }
}

fn main() {
    let seconds: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.2);
    let cases = vec![
        Case {
            name: "mass-spring-damper",
            file: "models/msd.bg",
            hand: Box::new(bgc_reference_models::msd::Msd),
        },
        Case {
            name: "beam vehicle (3 modes)",
            file: "models/beam.bg",
            hand: Box::new(bgc_reference_models::beam_vehicle::BeamVehicle::new(3)),
        },
        Case {
            name: "truck (2 modes)",
            file: "models/truck.bg",
            hand: Box::new(bgc_reference_models::truck::Truck::with_modes(2)),
        },
    ];
    let mut rows: [Vec<String>; 2] = [Vec::new(), Vec::new()];
    let mut run_rows: Vec<String> = Vec::new();
    for case in cases {
        let Some(gen) = generated(case.file) else {
            eprintln!(
                "{}: {} did not compile into the registry; skipped",
                case.name, case.file
            );
            continue;
        };
        let interp = match bgc_codegen::compile_file(&repo().join(case.file), &[]) {
            Ok(s) => Interpreter::new(s),
            Err(e) => {
                eprintln!("{}: {e}", case.name);
                continue;
            }
        };
        let models: [&dyn Model; 3] = [case.hand.as_ref(), gen, &interp];
        let points: Vec<(Vec<f64>, Vec<f64>)> = models.iter().map(|m| point(*m)).collect();
        for what in [What::Derivatives, What::Jacobian] {
            let mut best = [0.0f64; 3];
            for _ in 0..5 {
                for (i, m) in models.iter().enumerate() {
                    let (x, k) = &points[i];
                    best[i] = best[i].max(rate(*m, what, x, k, seconds));
                }
            }
            rows[what as usize].push(format!(
                "| {} | {} | {:.3e} | {:.3e} | {:.2} | {:.3e} | {:.3} |",
                case.name,
                gen.info().states.len(),
                best[0],
                best[1],
                best[1] / best[0],
                best[2],
                best[2] / best[0]
            ));
        }
        if case.file == "models/truck.bg" {
            run_rows.extend(whole_runs(&models));
        }
    }
    for (title, rows) in ["Derivatives", "Jacobian"].iter().zip(rows) {
        println!("\n{title} [evaluations per second]\n");
        println!(
            "| model | states | hand-written | generated | generated / hand | interpreter | interpreter / hand |"
        );
        println!("|---|---|---|---|---|---|---|");
        for r in rows {
            println!("{r}");
        }
    }
    if !run_rows.is_empty() {
        println!("\nTruck: one 60 s run from static equilibrium [wall seconds, best of 3]\n");
        println!(
            "| method | hand-written | generated | generated / hand | interpreter | interpreter / hand | steps hand / generated | bonds measured hand / generated |"
        );
        println!("|---|---|---|---|---|---|---|---|");
        for r in run_rows {
            println!("{r}");
        }
    }
}

/// Wall time of the whole 60 s truck run, as `bgc activity` does it (bond activity
/// integrated alongside), with the stiff and the explicit method, for the three
/// implementations `[hand-written, generated, interpreter]`.
fn whole_runs(models: &[&dyn Model; 3]) -> Vec<String> {
    use bgc_runtime::solve::{simulate, Initial, Method, Output, SolveOptions};
    let mut rows = Vec::new();
    for method in [Method::Bdf, Method::Tsit45] {
        let options = SolveOptions {
            method,
            t_end: 60.0,
            output: Output::Grid(0.06),
            max_step: Some(0.06),
            initial: Initial::Equilibrium,
            ..SolveOptions::default()
        };
        let mut best = [f64::INFINITY; 3];
        let mut steps = [0; 3];
        for _ in 0..3 {
            for (i, m) in models.iter().enumerate() {
                let k = m.prepare(&[]);
                let start = Instant::now();
                let run = simulate(*m, &k, &options);
                let elapsed = start.elapsed().as_secs_f64();
                match run {
                    Ok(sim) if sim.failure.is_none() => {
                        best[i] = best[i].min(elapsed);
                        steps[i] = sim.stats.steps;
                    }
                    Ok(sim) => eprintln!("{}: run failed: {:?}", method.name(), sim.failure),
                    Err(e) => eprintln!("{}: {e}", method.name()),
                }
            }
        }
        rows.push(format!(
            "| {} | {:.3} | {:.3} | {:.2} | {:.3} | {:.2} | {} / {} | {} / {} |",
            method.name(),
            best[0],
            best[1],
            best[1] / best[0],
            best[2],
            best[2] / best[0],
            steps[0],
            steps[1],
            models[0].info().bonds.len(),
            models[1].info().bonds.len(),
        ));
    }
    rows
}
