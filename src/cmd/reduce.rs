//! `bgc reduce FILE [--const N=V] [--set N=V] [--threshold X] -o REDUCED.bg`: writes
//! the proper model of one operating point as a new `.bg` file;
//! `bgc reduce FILE --over SWEEP_DIR [--where COND] -o REDUCED.bg` the proper model of
//! a region of a sweep ([`region`]: the same steps on the region's worst point, keeping
//! every conditioning that does not hold at all of the region's points).
//!
//! The analysis is the one `bgc activity --interpret` prints (same run options, same
//! threshold). Its result is joined to the elaborated graph by names:
//! - every conditioned bond is replaced as Tables 4.1-4.2 say: removed when inactive
//!   at both ends, else a modulated source (MSe carrying the junction's effort, MSf
//!   its flow, through the absorbed 2-ports) on the far side;
//! - every driven partition, and every removable set of driving-and-driven
//!   partitions, is removed with its elements; an element left without bonds goes
//!   too; signals and outputs reading removed parts and groups losing all their
//!   elements are dropped, each named in the header;
//! - the model is written flattened (`bgc_lang::reduce::emit`): consts folded,
//!   hierarchical names escaped as identifiers (`front.tyre` -> `front__tyre`),
//!   top-level names and every parameter default kept; `--set` values become the
//!   defaults of the parameters they set.
//!
//! It never writes a model that cannot be simulated: when the conditioned model keeps
//! a causality issue after removal, nothing is written and the issues are listed; the
//! text to be written is compiled first (parse, elaboration, causality, equations, in
//! memory) and written only if that succeeds, else its diagnostics are shown against
//! that text and nothing is written.
//!
//! Kept, although inactive: chains whose conditioning would leave a storage element
//! in derivative causality (the neighbourhood of each such element, widened until the
//! model compiles), chains not conditioned the same way at every point of a region,
//! and chains holding a bond named by `--keep BOND`; each is listed in the header with
//! its reason.
//!
//! Validation (skipped with `--no-validate`): both models are run on the same inputs
//! by `bgc compare` (residual sums of every common output), and the state counts and
//! the run times of one interpreted run of each are printed; over a region, at its
//! worst point.
//!
//! What the truck shows (`tests/reduce.rs`): at the inactive point (A = 0.05,
//! lambda = 18, m_L = 650) the reduction removes both flexible modes (22 -> 18
//! states) and also bonds inactive at both ends that the rigid variant keeps: the
//! suspension arms (the longitudinal tyre force's lever on pitch, RA < 0.01), the
//! tyres' `rot_yt` couplings and the payload mount's damper. Its residual sums are
//! 3.9 (v_x), 2.5 (pitch) and 1.4 (payload_acc) times the rigid variant's. Most of
//! the excess is the arms': their small steady torque shifts the pitch, hence the tyre
//! loads and the rolling resistance, and the residual sums integrate that drift over
//! the window (activity measures power, not this accumulation). Keeping them
//! (`--keep 'front.hub->front.arm' --keep 'rear.hub->rear.arm'`) gives 1.6, 1.7 and
//! 1.2; keeping the `rot_yt` couplings as well (`--keep 'front.tyre.t->front.rot_yt'
//! --keep 'rear.tyre.t->rear.rot_yt'`) gives 1.01, 1.00 and 1.2, the rigid variant's
//! v_x and pitch; what is left of payload_acc's is the payload mount damper's (RA
//! 0.026). These couplings carry a large effort at a small flow (a torque at the
//! pitch rate), which power, and so activity, does not weigh. The default rule is not
//! changed for it: the activity analysis does not single those bonds out (their RA is
//! among the smallest), so a rule that kept them would be fitted to this model.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use bgc_lang::driver::{front_end, front_end_text, Until};
use bgc_lang::elaborate::{BondId, ElementId};
use bgc_lang::interpret::Interpreter;
use bgc_lang::reduce::{apply, emit, Edit, NewSource};
use bgc_runtime::activity::{analyze, ActivityReport, AnalysisOptions, Replacement, Role};
use bgc_runtime::cli::compare::{compare_and_report, variant_label, CompareArgs};
use bgc_runtime::cli::{parse_overrides, solve_options, with_model_defaults, ActivityArgs};

mod region;
use bgc_runtime::solve::simulate;
use bgc_runtime::Model;

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// Override a compile-time `const`, e.g. `--const n_flex=2` (repeatable).
    #[arg(long = "const", value_name = "NAME=VALUE")]
    pub consts: Vec<String>,
    /// Do not run the full and the reduced model against each other.
    #[arg(long)]
    pub no_validate: bool,
    /// Keep the conditioned bond (or chain of bonds) this bond is part of, although it
    /// is inactive, e.g. `--keep 'front.hub->front.arm'` (repeatable).
    #[arg(long = "keep", value_name = "BOND")]
    pub keep: Vec<String>,
    /// Reduce over a region of this sweep folder (`bgc sweep FILE ... -o DIR`): a bond
    /// is conditioned only if it is at every point of the region; the run options are
    /// the sweep's.
    #[arg(long, value_name = "SWEEP_DIR")]
    pub over: Option<PathBuf>,
    /// The region: the sweep's points whose `points.csv` columns satisfy this, e.g.
    /// `flexible.max_ra < 0.03` or `m_L <= 300 && omega > 2` (`<`, `<=`, `>`, `>=`,
    /// `==`, `!=`, `&&`, `||`, parentheses; default: every point that ran).
    #[arg(long = "where", value_name = "COND", requires = "over")]
    pub region_condition: Option<String>,
    /// The run and the analysis; `-o` names the reduced model's file (required).
    #[command(flatten)]
    pub activity: ActivityArgs,
}

/// The edit the activity analysis asks for: conditioned bonds replaced, driven
/// partitions and removable sets removed.
/// `keep` maps the conditioned chains to keep (indices into `report.conditioned`) to
/// why they are kept.
pub fn plan(report: &ActivityReport, keep: &BTreeMap<usize, &str>) -> (Edit, Vec<String>) {
    let mut edit = Edit::default();
    let mut why = Vec::new();
    // Elements a kept chain joins: their partitions stay.
    let mut held: BTreeSet<&str> = BTreeSet::new();
    for (i, c) in report.conditioned.iter().enumerate() {
        let Some(reason) = keep.get(&i) else {
            continue;
        };
        why.push(format!(
            "kept {} although inactive ({}): {reason}",
            c.bonds.join(", "),
            c.ends
                .iter()
                .map(|e| format!("RA {:.4} at {}", e.ra, e.junction))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        for r in &report.bonds {
            if c.bonds.contains(&r.name) {
                held.insert(&r.from);
                held.insert(&r.to);
            }
        }
        let (Replacement::Removed { elements }
        | Replacement::ModulatedSource {
            absorbed: elements, ..
        }) = &c.replacement;
        held.extend(elements.iter().map(String::as_str));
    }
    for (i, c) in report.conditioned.iter().enumerate() {
        if keep.contains_key(&i) {
            continue;
        }
        let ras: Vec<String> = c
            .ends
            .iter()
            .map(|e| format!("RA {:.4} at {}", e.ra, e.junction))
            .collect();
        why.push(format!(
            "conditioned {}: {}",
            c.bonds.join(", "),
            ras.join(", ")
        ));
        why.push(format!("  {}", c.description));
        match &c.replacement {
            Replacement::Removed { elements } => {
                edit.remove_bonds.extend(c.bonds.iter().cloned());
                edit.remove_elements.extend(elements.iter().cloned());
            }
            Replacement::ModulatedSource {
                source,
                modulating_junction,
                absorbed,
                attached_to,
                bond,
                ..
            } => {
                edit.remove_bonds
                    .extend(c.bonds.iter().filter(|b| *b != bond).cloned());
                edit.remove_elements.extend(absorbed.iter().cloned());
                edit.new_sources.push(NewSource {
                    effort: matches!(source, bgc_runtime::activity::SourceKind::MSe),
                    attached_to: attached_to.clone(),
                    bond: bond.clone(),
                    junction: modulating_junction.clone(),
                    chain_bonds: c.bonds.clone(),
                    absorbed: absorbed.clone(),
                });
            }
        }
    }
    for p in &report.partitions {
        if p.role == Role::Driven && !p.elements.iter().any(|e| held.contains(e.as_str())) {
            why.push(format!(
                "removed partition {} (driven by {:?}): {}",
                p.id,
                p.driven_by,
                p.elements.join(", ")
            ));
            edit.remove_elements.extend(p.elements.iter().cloned());
        }
    }
    for s in report
        .removable_sets
        .iter()
        .filter(|s| s.removable && !s.elements.iter().any(|e| held.contains(e.as_str())))
    {
        why.push(format!(
            "removed set of partitions {:?} (driven by {:?}, drives nothing else): {}",
            s.partitions,
            s.driven_by,
            s.elements.join(", ")
        ));
        edit.remove_elements.extend(s.elements.iter().cloned());
    }
    (edit, why)
}

fn fail(message: &str, code: u8) -> ExitCode {
    for line in message.lines() {
        eprintln!("error: {line}");
    }
    ExitCode::from(code)
}

fn header_lines(
    file: &Path,
    report: &ActivityReport,
    header: &[String],
    notes: &[String],
) -> Vec<String> {
    let mut lines = vec![
        format!(
            "Reduced from {} by bgc reduce (threshold {}, window [{}, {}]).",
            file.display(),
            report.threshold,
            report.t_from,
            report.t_to
        ),
        "Flattened: submodels, loops, imports and beams expanded; hierarchical names \
         written with `.` as `__` and `[i]` as `_i`."
            .to_string(),
    ];
    if header.is_empty() {
        lines.push("Nothing was inactive: the model is unchanged.".into());
    }
    lines.extend(header.iter().cloned());
    lines.extend(notes.iter().cloned());
    lines
}

/// The conditioned chains with a bond touching an element within `radius` bonds of
/// one of `elements`.
fn chains_near(
    report: &ActivityReport,
    graph: &bgc_lang::elaborate::Graph,
    elements: &[String],
    radius: usize,
) -> BTreeSet<usize> {
    if radius == 0 {
        return BTreeSet::new();
    }
    let mut near: BTreeSet<ElementId> = ElementId::all(graph.elements.len())
        .zip(&graph.elements)
        .filter(|(_, e)| elements.contains(&e.name))
        .map(|(i, _)| i)
        .collect();
    let mut bonds = BTreeSet::new();
    for _ in 0..radius {
        for (b, bond) in BondId::all(graph.bonds.len()).zip(&graph.bonds) {
            if near.contains(&bond.from) || near.contains(&bond.to) {
                bonds.insert(b);
            }
        }
        for &b in &bonds {
            near.insert(graph.bonds[b].from);
            near.insert(graph.bonds[b].to);
        }
    }
    let names: BTreeSet<&str> = bonds
        .iter()
        .map(|&b| graph.bonds[b].name.as_str())
        .collect();
    report
        .conditioned
        .iter()
        .enumerate()
        .filter(|(_, c)| c.bonds.iter().any(|b| names.contains(b.as_str())))
        .map(|(i, _)| i)
        .collect()
}

/// One run of `model` with `options` (its `--set` included) and the activity analysis
/// of it, with the run's wall time.
pub fn analyze_at<M: Model>(
    model: &M,
    options: &ActivityArgs,
) -> Result<(ActivityReport, Duration), String> {
    let info = model.info();
    let overrides = parse_overrides(info, &options.run.set)?;
    let k = model.prepare(&overrides);
    let sim_args = with_model_defaults(&options.run, info, &k);
    let t_end = sim_args
        .solver
        .t_end
        .unwrap_or(bgc_runtime::cli::DEFAULT_END_TIME);
    let window = (options.from.unwrap_or(0.0), options.to.unwrap_or(t_end));
    let started = Instant::now();
    let sim = simulate(model, &k, &solve_options(&sim_args, Some(window)))
        .map_err(|e| format!("the full model's run failed: {e}"))?;
    let elapsed = started.elapsed();
    let report = analyze(
        info,
        &sim.measurement,
        &AnalysisOptions {
            threshold: options.threshold,
        },
    );
    Ok((report, elapsed))
}

/// The analysis the reduction follows, at one point or over a region.
struct Analysis {
    /// The run options of the point the model is reduced at (its `--set` included):
    /// the command line's, or the sweep's at the region's worst point.
    options: ActivityArgs,
    report: ActivityReport,
    /// One run of the full model at that point.
    full_time: Duration,
    /// Conditioned chains kept because they are not conditioned at every point of
    /// the region.
    region_keep: BTreeSet<usize>,
    /// Header lines describing the region.
    region_header: Vec<String>,
}

fn analysis_at_one_point(args: &Args, full: &Interpreter) -> Result<Analysis, (String, u8)> {
    // Bad names are usage errors, before anything runs.
    parse_overrides(full.info(), &args.activity.run.set).map_err(|e| (e, 2))?;
    if !(args.activity.threshold.is_finite() && args.activity.threshold >= 0.0) {
        return Err(("--threshold must be a number >= 0".into(), 2));
    }
    let (report, full_time) = analyze_at(full, &args.activity).map_err(|e| (e, 1))?;
    Ok(Analysis {
        options: args.activity.clone(),
        report,
        full_time,
        region_keep: BTreeSet::new(),
        region_header: Vec::new(),
    })
}

fn analysis_over_region(
    args: &Args,
    dir: &Path,
    full: &Interpreter,
) -> Result<Analysis, (String, u8)> {
    let usage = |e: String| (e, 2);
    let sweep = region::read_sweep(dir).map_err(usage)?;
    region::check_same_model(dir, &sweep.record, &args.file, &args.consts).map_err(usage)?;
    let options = region::run_options(dir, &sweep.record, &args.activity).map_err(usage)?;
    let (points, summary) =
        region::select(dir, &sweep, args.region_condition.as_deref()).map_err(usage)?;
    eprintln!("region: {summary}");
    let reports = region::analyze_points(full, &options, &points).map_err(|e| (e, 1))?;
    let combined = region::combine(&reports);
    let worst = &points[combined.worst];
    let mut options = options;
    options.run.set = worst.set.clone();
    // The speed-up compares one run of each model, alone, at the worst point.
    let full_time = if args.no_validate {
        Duration::ZERO
    } else {
        analyze_at(full, &options).map_err(|e| (e, 1))?.1
    };
    let condition = args
        .region_condition
        .as_deref()
        .map_or(String::new(), |c| format!(" where `{c}`"));
    let region_header = vec![
        format!(
            "Valid over a region: {} points of sweep {}{condition} ({}).",
            points.len(),
            dir.display(),
            region::ranges(&sweep.record, &points)
        ),
        if combined.common == 0 {
            format!(
                "No bond is conditioned the same way at every one of these points, so none is \
                 conditioned; defaults are sweep point {}'s.",
                worst.index
            )
        } else {
            format!(
                "A bond is conditioned only if it is, the same way, at every one of these points \
                 ({} such); each RA on a `conditioned` line is its largest over them (the line \
                 under it is the worst point's). Defaults are the worst point's (sweep point \
                 {}), where the removed bonds come closest to the threshold.",
                combined.common, worst.index
            )
        },
    ];
    Ok(Analysis {
        options,
        report: combined.report,
        full_time,
        region_keep: combined.keep,
        region_header,
    })
}

pub fn run(args: Args) -> ExitCode {
    let Some(out_path) = args.activity.run.output.clone() else {
        return fail("bgc reduce needs -o REDUCED.bg, the file to write", 2);
    };
    if args.region_condition.is_some() && args.over.is_none() {
        return fail(
            "--where selects points of a sweep: give the sweep with --over SWEEP_DIR",
            2,
        );
    }
    let consts = match super::build::parse_consts(&args.consts) {
        Ok(c) => c,
        Err(e) => return fail(&e, 2),
    };
    let fe = front_end(&args.file, &consts, Until::System);
    eprint!("{}", fe.rendered());
    let (Some(graph), Some(system)) = (fe.graph, fe.system) else {
        return super::failed(&args.file, &fe.diagnostics);
    };
    let full = Interpreter::new(system);
    let info = full.info();
    let analysis = match &args.over {
        Some(dir) => analysis_over_region(&args, dir, &full),
        None => analysis_at_one_point(&args, &full),
    };
    let analysis = match analysis {
        Ok(a) => a,
        Err((message, code)) => return fail(&message, code),
    };
    let report = &analysis.report;
    let overrides = match parse_overrides(info, &analysis.options.run.set) {
        Ok(o) => o,
        Err(e) => return fail(&e, 2),
    };
    // The analysis's verdict on the split model; the written model is checked again
    // by the language's own causality stage below, which has the last word.
    let causality_issues: Vec<String> = report
        .causality
        .issues
        .iter()
        .filter(|i| !i.removed_by_split)
        .map(|i| format!("  {}", i.description))
        .collect();
    // `--set` values become defaults: the reduced model is the one at this point.
    let mut graph = graph;
    for (p, o) in overrides.iter().enumerate() {
        if let (Some(v), Some(param)) = (o, info.parameters.get(p)) {
            if let Some(gp) = graph.params.iter_mut().find(|gp| gp.name == param.name) {
                gp.default = bgc_lang::expr::Expr::num(*v);
            }
        }
    }
    // Conditioned chains near a storage element the split would put in derivative
    // causality are kept, widening the neighbourhood until the model compiles.
    let issue_elements: Vec<String> = report
        .causality
        .issues
        .iter()
        .filter(|i| !i.removed_by_split)
        .map(|i| i.element.clone())
        .collect();
    let mut asked: BTreeSet<usize> = BTreeSet::new();
    let mut unknown = Vec::new();
    for bond in &args.keep {
        if !graph.bonds.iter().any(|b| b.name == *bond) {
            let names = graph.bonds.iter().map(|b| b.name.as_str());
            let hint = bgc_runtime::suggest::did_you_mean(bond, names)
                .map(|h| format!("; {h}"))
                .unwrap_or_default();
            unknown.push(format!("--keep {bond}: no bond of that name{hint}"));
            continue;
        }
        let before = asked.len();
        asked.extend(
            report
                .conditioned
                .iter()
                .enumerate()
                .filter(|(_, c)| c.bonds.contains(bond))
                .map(|(i, _)| i),
        );
        if asked.len() == before {
            eprintln!("warning: --keep {bond}: the bond is not conditioned, so it stays anyway");
        }
    }
    if !unknown.is_empty() {
        return fail(&unknown.join("\n"), 2);
    }
    let mut radius = 0;
    let (applied, reduced_system) = loop {
        let mut keep: BTreeMap<usize, &str> = BTreeMap::new();
        for i in chains_near(report, &graph, &issue_elements, radius) {
            keep.insert(
                i,
                "conditioning it would leave a storage element in derivative causality",
            );
        }
        for &i in &asked {
            keep.entry(i).or_insert("asked for with --keep");
        }
        for &i in &analysis.region_keep {
            keep.entry(i)
                .or_insert("it is not conditioned the same way at every point of the region");
        }
        let (edit, mut header) = plan(report, &keep);
        for (p, o) in overrides.iter().enumerate() {
            if let (Some(v), Some(param)) = (o, info.parameters.get(p)) {
                header.push(format!("parameter {} set to {v}", param.name));
            }
        }
        let applied = match apply(&graph, &edit) {
            Ok(a) => a,
            Err(e) => return fail(&format!("cannot reduce {}: {e}", args.file.display()), 1),
        };
        let mut lines = analysis.region_header.clone();
        lines.extend(header);
        let text = emit(
            &applied.graph,
            &header_lines(&args.file, report, &lines, &applied.notes),
        );
        // Checked in memory before anything is written: diagnostics of a model that
        // cannot be simulated show the text that would have been written.
        let fe = front_end_text(&out_path, text.clone(), &[], Until::System);
        let check = fe
            .system
            .ok_or_else(|| bgc_lang::render_diagnostics(&fe.sources, &fe.diagnostics));
        match check {
            Ok(system) => {
                if let Err(e) = std::fs::write(&out_path, &text) {
                    return fail(&format!("cannot write {}: {e}", out_path.display()), 1);
                }
                break (applied, system);
            }
            Err(rendered) if radius >= 6 || issue_elements.is_empty() => {
                let analysis = if causality_issues.is_empty() {
                    String::new()
                } else {
                    format!(
                        "\nthe activity analysis found in the kept partitions:\n{}",
                        causality_issues.join("\n")
                    )
                };
                return fail(
                    &format!(
                        "the reduced model cannot be simulated, nothing written:\n{rendered}{analysis}"
                    ),
                    1,
                );
            }
            Err(_) => radius += 1,
        }
    };
    let reduced = Interpreter::new(reduced_system);
    eprintln!(
        "wrote {}: elements {} -> {}, bonds {} -> {}, states {} -> {}",
        out_path.display(),
        graph.elements.len(),
        applied.graph.elements.len(),
        graph.bonds.len(),
        applied.graph.bonds.len(),
        info.states.len(),
        reduced.info().states.len()
    );
    if args.no_validate {
        return ExitCode::SUCCESS;
    }
    validate(
        &args,
        &full,
        &analysis.options,
        &out_path,
        &reduced,
        analysis.full_time,
    )
}

/// Runs the full and the reduced model against each other at the point reduced at
/// (`options`, its `--set` included): one timed run of the reduced model, then
/// `bgc compare`'s residual sums of every common output.
fn validate(
    args: &Args,
    full: &Interpreter,
    options: &ActivityArgs,
    out_path: &Path,
    reduced: &Interpreter,
    full_time: Duration,
) -> ExitCode {
    let kb = reduced.prepare(&vec![None; reduced.info().parameters.len()]);
    let mut sim_b = with_model_defaults(&options.run, reduced.info(), &kb);
    sim_b.set.clear();
    let started = Instant::now();
    if let Err(e) = simulate(reduced, &kb, &solve_options(&sim_b, None)) {
        return fail(&format!("the reduced model's run failed: {e}"), 1);
    }
    let reduced_time = started.elapsed();
    eprintln!(
        "one run: full {:.3} s, reduced {:.3} s (speed-up {:.2})",
        full_time.as_secs_f64(),
        reduced_time.as_secs_f64(),
        full_time.as_secs_f64() / reduced_time.as_secs_f64().max(1e-9)
    );
    // The reduced model holds the `--set` values as its defaults, under escaped
    // names (`front.k` is `front__k` there): the full model gets them as overrides,
    // the reduced one runs on its defaults, so both run at the point reduced at.
    let sim = &options.run;
    let oa = match parse_overrides(full.info(), &sim.set) {
        Ok(o) => o,
        Err(e) => return fail(&e, 2),
    };
    let ob = vec![None; reduced.info().parameters.len()];
    let outputs = match bgc_runtime::compare::match_outputs(full.info(), reduced.info(), &[]) {
        Ok(o) => o,
        Err(e) => return fail(&e, 2),
    };
    let compare = CompareArgs {
        set: vec![],
        outputs: vec![],
        json: false,
        csv: None,
        label_a: Some(variant_label(&args.file, &args.consts)),
        label_b: Some(variant_label(out_path, &[])),
        solver: sim.solver.clone(),
    };
    compare_and_report(full, &oa, reduced, &ob, &outputs, &compare)
}
