//! Parameter sweeps in one process: the range-of-validity studies (thesis Fig. 6.6,
//! Tables 5.2-5.4).
//!
//! `sweep` runs any [`Model`] over a full-factorial grid (`--grid`) or a list of points
//! (`--points`), in parallel (rayon, `--jobs`), each point through [`Model::prepare`]:
//! no process and no recompilation per point. A generated simulator offers it as its
//! `sweep` subcommand ([`crate::cli`]); `bgc sweep` builds that simulator (or uses the
//! interpreter with `--interpret`) and hands it the arguments.
//!
//! Files in the output folder (`-o DIR`):
//! - `points.csv`: one row per point, in point order ([`grid`] defines it). Columns:
//!   `point` (0-based index), the swept parameters under their own names, then for
//!   every group `G` of the model `G.max_ra` (the maximum boundary relative activity),
//!   `G.bond` and `G.junction` (where it occurs), `G.valid` (`true` when `max_ra` is
//!   below `--threshold`: the group may be removed), then each `--metric` as
//!   `KIND:OUTPUT`, `steps` (accepted solver steps), `status` (`ok` or `failed`) and
//!   `error` (the failure's message). `--metric rs:OUTPUT` gives two columns,
//!   `rs:OUTPUT` (`integral_0^T |y - y_ref| dt`) and `rs_normalised:OUTPUT` (that over
//!   `integral_0^T |y| dt`), the residual sum of the output against the reference
//!   model (`--reference-const` / `--reference`) run with the same parameters: the
//!   numbers `compare` prints for that point (one function,
//!   [`crate::cli::compare::run_pair`], computes both; a second solve of the swept
//!   model, paired with the reference). Empty fields are values a failed point does not
//!   have. The file is byte-identical whatever `--jobs` is, sharded and merged or
//!   interrupted and resumed.
//! - `timing.csv`: `point,wall_s`, each point's wall time, apart so that `points.csv`
//!   is reproducible.
//! - `sweep.json`: the model (name, file and its hash, a fingerprint of the compiled
//!   model; the same for the reference model when there is one), the bgc version, the command, the grids, `--set`, threshold, solver method
//!   and tolerances, metrics, shard, and once complete a summary: points valid /
//!   invalid / unmeasured / failed per group and, for a two-parameter grid, the
//!   threshold line (`boundary`, in parameter values). `units` gives the unit of every
//!   `points.csv` column that has one (the swept parameters as the model declares
//!   them, `max_abs:`/`rms:`/`final:` metrics in their output's unit, `rs:` in the
//!   output's unit times s, `rs_normalised:` dimensionless), since `points.csv`
//!   keeps the parameters under their bare names.
//! - For a two-parameter grid, `map_<group>.svg` per group ([`map`]); the pivot table
//!   of each group is printed on standard output.
//!
//! Guarantees:
//! - A failed point (solver failure, non-finite value, panic in model code) is recorded
//!   with its message and the sweep goes on.
//! - `--resume` after a `kill -9` at any moment finishes the sweep with no point missing
//!   or repeated and the same `points.csv` as an uninterrupted run; a half-written last
//!   line is dropped. A resume whose model, grids, settings or shard differ from the
//!   folder's is refused, naming each difference.
//! - `--shard I/N` runs the points `p` with `p mod N = I - 1`; [`run_merge`] joins the
//!   N shard folders into the files an unsharded run writes.
//! - Exit codes: 0 every point ran; 1 some points failed (all files are complete and
//!   say which) or a file could not be written; 2 usage errors (bad grids, unknown
//!   names with a suggestion, too many points, a refused resume or merge), before
//!   anything runs.
//! - Progress (points done of total, rate, ETA, failures) goes to standard error when
//!   it is a terminal, unless `--quiet`.

pub mod files;
pub mod grid;
pub mod map;
pub mod point;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use clap::Args;

use crate::cli::{parse_overrides, InitArg, RunArgs, SolverArgs};
use crate::model::{Model, ModelInfo};
use files::{Description, ModelRecord, PointsFileRecord, Shard, SolverRecord, SweepRecord};
use point::{Evaluator, Metric, MetricKind};

/// Options of `sweep`.
#[derive(Args, Clone, Debug, PartialEq)]
pub struct SweepArgs {
    /// Fix a parameter for every point, e.g. `--set A=0.05` (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// A swept parameter: `NAME=START:STOP:COUNT` (linear, both ends included),
    /// `NAME=V1,V2,...` or `NAME=log:START:STOP:COUNT` (repeatable; full factorial, the
    /// first grid varying slowest).
    #[arg(long = "grid", value_name = "SPEC")]
    pub grid: Vec<String>,
    /// Explicit points: a CSV file with one column per parameter, one row per point.
    #[arg(long, value_name = "FILE.csv", conflicts_with = "grid")]
    pub points: Option<PathBuf>,
    /// Output folder (created if needed).
    #[arg(short = 'o', long = "output", value_name = "DIR", required = true)]
    pub output: Option<PathBuf>,
    /// Points run at once (default: all cores).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// A group is removable (`valid`) where its max RA is below this.
    #[arg(long, default_value_t = 0.05)]
    pub threshold: f64,
    /// An output metric per point: `max_abs:OUTPUT`, `rms:OUTPUT` or `final:OUTPUT`
    /// (a state name works too), or the residual sum against the reference model,
    /// `rs:OUTPUT` (the columns `rs:OUTPUT` and `rs_normalised:OUTPUT`) or
    /// `rs_normalised:OUTPUT` alone (repeatable).
    #[arg(long = "metric", value_name = "KIND:OUTPUT")]
    pub metric: Vec<String>,
    /// The reference of `rs` metrics: another model file, run at every point with the
    /// same parameters (default: the swept file, with `--reference-const`).
    #[arg(long, value_name = "B.bg")]
    pub reference: Option<PathBuf>,
    /// A `const` of the reference model, e.g. `--reference-const n_flex=0` for the
    /// rigid truck against the flexible one (repeatable; without `--reference` it is
    /// added to the swept model's `--const`s).
    #[arg(long = "reference-const", value_name = "NAME=VALUE")]
    pub reference_const: Vec<String>,
    /// Continue an interrupted sweep in the same folder.
    #[arg(long)]
    pub resume: bool,
    /// Run only the I-th of N deterministic slices (1 <= I <= N); join the folders
    /// with `bgc sweep merge`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Refuse sweeps of more points than this.
    #[arg(long, default_value_t = 100_000, value_name = "N")]
    pub max_points: usize,
    #[command(flatten)]
    pub solver: SolverArgs,
    /// Start of the activity window (default 0).
    #[arg(long)]
    pub from: Option<f64>,
    /// End of the activity window (default: the end time).
    #[arg(long)]
    pub to: Option<f64>,
    /// The model's source file, recorded with its hash in sweep.json (`bgc sweep`
    /// passes it).
    #[arg(long, hide = true)]
    pub model_file: Option<PathBuf>,
    /// The command to record in sweep.json instead of this process's arguments, as a
    /// JSON array of words (`bgc sweep` passes its own).
    #[arg(long, hide = true)]
    pub recorded_command: Option<String>,
}

fn usage(message: &str) -> ExitCode {
    for line in message.lines() {
        eprintln!("error: {line}");
    }
    ExitCode::from(2)
}

fn io_error(message: &str) -> ExitCode {
    eprintln!("error: {message}");
    ExitCode::from(1)
}

/// The units of the swept parameters and of the metrics, where the model's dimension
/// check knows them: a metric of an output is in the output's unit (`max_abs`,
/// `rms`, `final`), a residual sum in the output's unit times s, a normalised one
/// is dimensionless.
fn column_units(
    info: &ModelInfo,
    parameters: &[String],
    metrics: &[Metric],
) -> std::collections::BTreeMap<String, String> {
    let mut units = std::collections::BTreeMap::new();
    let known = |u: Option<&Option<String>>| u.cloned().flatten();
    for name in parameters {
        let unit = info
            .parameter_index(name)
            .and_then(|i| known(info.units.parameters.get(i)));
        if let Some(u) = unit {
            units.insert(name.clone(), u);
        }
    }
    for m in metrics {
        let signal = match m.signal {
            point::Signal::State(i) => known(info.units.states.get(i)),
            point::Signal::Output(i) => known(info.units.outputs.get(i)),
        };
        let unit = match m.kind {
            MetricKind::RsNormalised => Some("1".to_string()),
            MetricKind::Rs => signal.map(|u| match u.as_str() {
                "1" => "s".to_string(),
                _ if u.contains('/') => format!("({u})·s"),
                _ => format!("{u}·s"),
            }),
            MetricKind::MaxAbs | MetricKind::Rms | MetricKind::Final => signal,
        };
        if let Some(u) = unit {
            units.insert(m.column(), u);
        }
    }
    units
}

/// The run options every point shares, as the run arguments the `activity`
/// command builds its runs from.
fn run_args(args: &SweepArgs) -> RunArgs {
    args.solver.run_args(&[])
}

/// The fingerprint of a compiled model: its metadata and default parameter vector.
pub fn model_fingerprint(model: &dyn Model) -> String {
    let info = model.info();
    let mut text = serde_json::to_string(info).unwrap_or_default();
    for v in model.prepare(&vec![None; info.parameters.len()]) {
        text.push_str(&format!(",{:016x}", v.to_bits()));
    }
    files::content_hash(text.as_bytes())
}

/// Everything checked before a point runs.
struct Plan<'a> {
    dir: PathBuf,
    record: SweepRecord,
    points: grid::Points,
    evaluator: Evaluator<'a>,
    /// The point indices this folder holds, in order.
    indices: Vec<usize>,
    jobs: usize,
}

fn plan<'a>(
    model: &'a dyn Model,
    reference: Option<&'a dyn Model>,
    args: &SweepArgs,
) -> Result<Plan<'a>, String> {
    let info = model.info();
    let Some(dir) = args.output.clone() else {
        return Err(
            "-o DIR is required: the folder for points.csv, timing.csv and sweep.json".into(),
        );
    };
    let base = parse_overrides(info, &args.set)?;
    let fixed: Vec<usize> = (0..base.len()).filter(|&i| base[i].is_some()).collect();
    if !(args.threshold.is_finite() && args.threshold >= 0.0) {
        return Err(format!(
            "--threshold must be a number >= 0, got {}",
            args.threshold
        ));
    }
    if args.jobs == Some(0) {
        return Err("--jobs 0: give at least 1 (or leave it out for all cores)".into());
    }
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    let points = match &args.points {
        Some(path) => grid::from_file(info, path, &fixed, args.max_points)?,
        None => grid::from_grids(info, &args.grid, &fixed, args.max_points)?,
    };
    let mut metrics = Vec::new();
    let mut errors = Vec::new();
    for m in &args.metric {
        match Metric::parse(info, m) {
            Ok(m) if metrics.iter().any(|x: &Metric| x.column() == m.column()) => {
                errors.push(format!("--metric {}: given twice", m.column()))
            }
            Ok(m) if m.kind == point::MetricKind::Rs => {
                // `rs:y` gives the normalised sum too, unless it is asked for apart.
                let normalised = Metric {
                    kind: point::MetricKind::RsNormalised,
                    ..m.clone()
                };
                metrics.push(m);
                if !args.metric.iter().any(|w| {
                    Metric::parse(info, w).is_ok_and(|x| x.column() == normalised.column())
                }) {
                    metrics.push(normalised);
                }
            }
            Ok(m) => metrics.push(m),
            Err(e) => errors.push(e),
        }
    }
    if !errors.is_empty() {
        return Err(errors.join("\n"));
    }
    let reference = plan_reference(model, reference, args, &points, &metrics)?;
    // The options themselves (tolerances, window, end time) are checked by the solver
    // on a trial of the first point's settings, so that bad options are a usage error
    // and not a sweep of failed points.
    let sim = run_args(args);
    {
        let mut o = base.clone();
        for (&p, &v) in points.parameters.iter().zip(&points.values[0]) {
            o[p] = Some(v);
        }
        let k = model.prepare(&o);
        let a = crate::cli::with_model_defaults(&sim, info, &k);
        let t_end = a.solver.t_end.unwrap_or(crate::cli::DEFAULT_END_TIME);
        let window = (args.from.unwrap_or(0.0), args.to.unwrap_or(t_end));
        let options = crate::cli::solve_options(&a, Some(window));
        crate::solve::check_options(&options).map_err(|e| e.to_string())?;
    }

    let set: Vec<(String, f64)> = args
        .set
        .iter()
        .filter_map(|s| s.split_once('='))
        .map(|(n, v)| (n.trim().to_string(), v.trim().parse().unwrap_or(f64::NAN)))
        .collect();
    let points_file = args.points.as_ref().map(|p| PointsFileRecord {
        path: p.display().to_string(),
        hash: files::content_hash(&std::fs::read(p).unwrap_or_default()),
    });
    let file_text = args.model_file.as_ref().and_then(|f| std::fs::read(f).ok());
    let groups: Vec<String> = info.groups.iter().map(|g| g.name.clone()).collect();
    let metric_names: Vec<String> = metrics.iter().map(Metric::column).collect();
    let description = Description {
        model: ModelRecord {
            name: info.name.clone(),
            file: args.model_file.as_ref().map(|f| f.display().to_string()),
            file_hash: file_text.as_deref().map(files::content_hash),
            fingerprint: model_fingerprint(model),
        },
        set,
        grids: points.axes.clone(),
        points_file,
        points: points.values.len(),
        threshold: args.threshold,
        solver: SolverRecord {
            method: args.solver.method.name().into(),
            rtol: args.solver.rtol,
            atol: args.solver.atol,
            t_end: args.solver.t_end,
            dt: args.solver.dt,
            max_steps: args.solver.max_steps,
            max_step: args.solver.max_step,
            init: args.solver.init.map(|i| match i {
                InitArg::Default => "default".into(),
                InitArg::Equilibrium => "equilibrium".into(),
            }),
            from: args.from,
            to: args.to,
        },
        metrics: metric_names.clone(),
        reference: reference.as_ref().map(|r| {
            let file = args.reference.as_ref().or(args.model_file.as_ref());
            let text = file.and_then(|f| std::fs::read(f).ok());
            files::ReferenceRecord {
                name: r.model.info().name.clone(),
                file: file.map(|f| f.display().to_string()),
                file_hash: text.as_deref().map(files::content_hash),
                consts: args.reference_const.clone(),
                fingerprint: model_fingerprint(r.model),
            }
        }),
        parameters: points.names.clone(),
        groups: groups.clone(),
        columns: files::columns(&points.names, &groups, &metric_names),
    };
    let command = match &args.recorded_command {
        Some(c) => serde_json::from_str(c).unwrap_or_else(|_| vec![c.clone()]),
        None => std::env::args().collect(),
    };
    let record = SweepRecord {
        format: files::FORMAT,
        bgc_version: env!("CARGO_PKG_VERSION").into(),
        command,
        description,
        shard,
        complete: false,
        summary: None,
        units: column_units(info, &points.names, &metrics),
    };
    let indices: Vec<usize> = (0..points.values.len())
        .filter(|&p| shard.is_none_or(|s| s.owns(p)))
        .collect();
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let evaluator = Evaluator {
        model,
        base,
        parameters: points.parameters.clone(),
        run: sim,
        from: args.from,
        to: args.to,
        threshold: args.threshold,
        metrics,
        reference,
    };
    Ok(Plan {
        dir,
        record,
        points,
        evaluator,
        indices,
        jobs,
    })
}

/// The reference of the residual-sum metrics, checked against the swept model: the
/// `--set` names and the swept parameters must be parameters of both models, the
/// compared outputs outputs of both. `None` when no metric is a residual sum (a
/// reference given then is an error: it would be compiled and never run).
fn plan_reference<'a>(
    model: &'a dyn Model,
    reference: Option<&'a dyn Model>,
    args: &SweepArgs,
    points: &grid::Points,
    metrics: &[Metric],
) -> Result<Option<point::Reference<'a>>, String> {
    let residual: Vec<&Metric> = metrics.iter().filter(|m| m.kind.is_residual()).collect();
    let asked = args.reference.is_some() || !args.reference_const.is_empty();
    let Some(b) = reference else {
        if let Some(m) = residual.first() {
            return Err(format!(
                "--metric {}: a residual sum needs a reference model to compare with: give \
                 `bgc sweep` --reference-const NAME=VALUE (the same file with other consts, \
                 e.g. n_flex=0) or --reference B.bg",
                m.column()
            ));
        }
        if asked {
            return Err(
                "--reference / --reference-const: this simulator holds one model; the reference \
                 is compiled by `bgc sweep`, so run the sweep through it"
                    .into(),
            );
        }
        return Ok(None);
    };
    if residual.is_empty() {
        return Err(
            "--reference / --reference-const: no metric uses the reference; add --metric \
             rs:OUTPUT for the residual sum of an output against it"
                .into(),
        );
    }
    let (ia, ib) = (model.info(), b.info());
    crate::cli::compare::check_common_sets(ia, ib, &args.set)?;
    let base = parse_overrides(ib, &args.set)?;
    let mut parameters = Vec::new();
    let mut errors = Vec::new();
    for name in &points.names {
        match ib.parameter_index(name) {
            Some(i) => parameters.push(i),
            None => errors.push(format!(
                "`{name}` is swept but the reference model `{}` has no parameter `{name}`; \
                 both models run on the same parameters",
                ib.name
            )),
        }
    }
    let mut outputs: Vec<(String, usize, usize)> = Vec::new();
    for m in &residual {
        if outputs.iter().any(|o| o.0 == m.signal_name) {
            continue;
        }
        match crate::compare::match_outputs(ia, ib, std::slice::from_ref(&m.signal_name)) {
            Ok(o) => outputs.extend(o),
            Err(e) => errors.push(format!("--metric {}: {e}", m.column())),
        }
    }
    if !errors.is_empty() {
        return Err(errors.join("\n"));
    }
    Ok(Some(point::Reference {
        model: b,
        base,
        parameters,
        outputs,
    }))
}

/// `sweep`: see the module documentation. `reference` is the model the `rs` metrics
/// compare with (a pair simulator's model B, or the interpreted reference of `bgc
/// sweep --interpret`).
pub fn run_sweep(model: &dyn Model, reference: Option<&dyn Model>, args: &SweepArgs) -> ExitCode {
    let plan = match plan(model, reference, args) {
        Ok(p) => p,
        Err(e) => return usage(&e),
    };
    let dir = &plan.dir;
    if let Err(e) = std::fs::create_dir_all(dir) {
        return io_error(&format!("cannot create {}: {e}", dir.display()));
    }
    let header = files::csv_line(&plan.record.description.columns);
    let done = match files::read_record(dir) {
        Err(e) => return usage(&e),
        Ok(Some(old)) if args.resume => {
            let a = serde_json::json!({"description": old.description, "shard": old.shard});
            let b = serde_json::json!({"description": plan.record.description, "shard": plan.record.shard});
            // The old side was read back from its text: compare the new side after the
            // same write and read, so that a grid value is never called different for
            // the last bit a float parser may give it.
            let b = files::as_read_back(&b);
            let diffs = files::differences(&a, &b);
            if !diffs.is_empty() {
                return usage(&format!(
                    "--resume refused: {} holds a different sweep:\n{}\nrun the original command with --resume, or use another folder",
                    dir.join("sweep.json").display(),
                    diffs.join("\n")
                ));
            }
            match files::resume_rows(dir, &header, &plan.indices) {
                Ok(n) => n,
                Err(e) => return usage(&e),
            }
        }
        Ok(Some(_)) => {
            return usage(&format!(
                "{} already holds a sweep: add --resume to continue it, or choose another folder",
                dir.display()
            ))
        }
        Ok(None) => {
            if args.resume && !args.quiet {
                eprintln!(
                    "note: nothing to resume in {}: starting the sweep",
                    dir.display()
                );
            }
            let start = [
                (dir.join("points.csv"), header.clone()),
                (dir.join("timing.csv"), files::TIMING_HEADER.to_string()),
            ];
            for (path, text) in start {
                if let Err(e) = std::fs::write(&path, text) {
                    return io_error(&format!("{}: {e}", path.display()));
                }
            }
            0
        }
    };
    let mut record = plan.record.clone();
    if let Err(e) = files::write_record(dir, &record) {
        return io_error(&e);
    }
    if let Err(e) = run_points(&plan, done, args.quiet) {
        return io_error(&e);
    }
    record.complete = true;
    finalize(dir, record, true)
}

/// Runs the folder's points from the `done`-th on, appending their rows in order.
fn run_points(plan: &Plan, done: usize, quiet: bool) -> Result<(), String> {
    let todo = &plan.indices[done..];
    let total = plan.indices.len();
    let groups = plan.evaluator.model.info().groups.len();
    let metrics = plan.evaluator.metrics.len();
    let mut points_file = files::Appender::open(&plan.dir.join("points.csv"))?;
    let mut timing_file = files::Appender::open(&plan.dir.join("timing.csv"))?;
    let bar = progress(total, done, quiet);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(plan.jobs.min(todo.len().max(1)))
        .build()
        .map_err(|e| format!("cannot start the worker threads: {e}"))?;
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<(usize, String, Duration, bool)>();
    std::thread::scope(|scope| -> Result<(), String> {
        let workers = pool.current_num_threads();
        let next = &next;
        scope.spawn(move || {
            // Workers take points in order from a shared counter, so the rows that
            // wait for a slower earlier point stay few.
            pool.scope(|s| {
                for _ in 0..workers {
                    let tx = tx.clone();
                    s.spawn(move |_| loop {
                        let n = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&p) = todo.get(n) else { break };
                        let start = Instant::now();
                        let values = &plan.points.values[p];
                        let result = plan.evaluator.evaluate(values);
                        let line = files::point_line(p, values, groups, metrics, &result);
                        if tx
                            .send((n, line, start.elapsed(), result.error.is_some()))
                            .is_err()
                        {
                            break;
                        }
                    });
                }
            });
            drop(tx);
        });
        // This thread writes rows strictly in order.
        let mut pending = std::collections::BTreeMap::new();
        let mut written = 0usize;
        let mut failures = 0usize;
        for (n, line, wall, failed) in rx {
            pending.insert(n, (line, wall));
            failures += failed as usize;
            while let Some((line, wall)) = pending.remove(&written) {
                let p = todo[written];
                timing_file.line(&format!("{p},{}\n", wall.as_secs_f64()))?;
                points_file.line(&line)?;
                written += 1;
                if let Some(b) = &bar {
                    b.inc(1);
                    if failures > 0 {
                        b.set_message(format!("{failures} failed"));
                    }
                }
            }
        }
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        if written != todo.len() {
            return Err(format!(
                "only {written} of {} points came back from the workers",
                todo.len()
            ));
        }
        Ok(())
    })
}

fn progress(total: usize, done: usize, quiet: bool) -> Option<indicatif::ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} points, {per_sec}, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_position(done as u64);
    bar.reset_eta();
    Some(bar)
}

/// Reads the folder's `points.csv` back: the summary into `sweep.json`, and for a
/// complete two-parameter sweep the maps and the pivot tables.
fn finalize(dir: &Path, mut record: SweepRecord, print: bool) -> ExitCode {
    let d = &record.description;
    let text = match std::fs::read_to_string(dir.join("points.csv")) {
        Ok(t) => t,
        Err(e) => return io_error(&format!("{}: {e}", dir.join("points.csv").display())),
    };
    let (parameters, groups) = (d.parameters.len(), &d.groups);
    let rows = match files::parse_rows(&text, parameters, groups.len()) {
        Ok(r) => r,
        Err(e) => return io_error(&format!("{}: {e}", dir.join("points.csv").display())),
    };
    let failed = rows.iter().filter(|r| !r.ok).count();
    let two_d = d.grids.len() == 2 && record.shard.is_none() && rows.len() == d.points;
    let mut summaries = Vec::new();
    let mut pivots = String::new();
    for (g, name) in groups.iter().enumerate() {
        let count = |f: &dyn Fn(&files::Row) -> bool| rows.iter().filter(|r| f(r)).count();
        let mut s = files::GroupSummary {
            group: name.clone(),
            valid: count(&|r| r.ok && r.groups[g].valid == Some(true)),
            invalid: count(&|r| r.ok && r.groups[g].valid == Some(false)),
            unmeasured: count(&|r| r.ok && r.groups[g].valid.is_none()),
            failed,
            boundary: None,
        };
        if two_d {
            let (x, y) = (&d.grids[0], &d.grids[1]);
            let mut values = vec![vec![None; y.values.len()]; x.values.len()];
            for r in &rows {
                let (i, j) = (r.index / y.values.len(), r.index % y.values.len());
                if r.ok && i < x.values.len() {
                    values[i][j] = r.groups[g].max_ra;
                }
            }
            let field = map::Field {
                group: name,
                x,
                y,
                values,
                threshold: d.threshold,
            };
            s.boundary = Some(field.threshold_line());
            pivots.push_str(&field.pivot());
            pivots.push('\n');
            let file = dir.join(format!("map_{}.svg", file_safe(name)));
            if let Err(e) = field.write_svg(&file, &d.model.name) {
                return io_error(&e);
            }
        }
        summaries.push(s);
    }
    record.summary = Some(files::Summary {
        points: rows.len(),
        ok: rows.len() - failed,
        failed,
        groups: summaries,
    });
    if let Err(e) = files::write_record(dir, &record) {
        return io_error(&e);
    }
    if print {
        print!("{pivots}");
    }
    if failed > 0 {
        eprintln!(
            "error: {failed} of {} points failed; their messages are in the `error` column of {}",
            rows.len(),
            dir.join("points.csv").display()
        );
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}

/// A group name as part of a file name: letters, digits, `_`, `-` and `.` kept, the
/// rest `_`.
fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_-.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// `sweep merge DIR... -o OUT`: joins the folders of the N shards of one sweep into
/// the files an unsharded run writes (`timing.csv` too, in point order).
pub fn run_merge(dirs: &[PathBuf], out: &Path) -> ExitCode {
    match merge(dirs, out) {
        Ok(record) => finalize(out, record, true),
        Err(e) => usage(&e),
    }
}

fn merge(dirs: &[PathBuf], out: &Path) -> Result<SweepRecord, String> {
    if dirs.is_empty() {
        return Err("merge: give the shard folders to join".into());
    }
    let mut records = Vec::new();
    for d in dirs {
        match files::read_record(d)? {
            Some(r) => records.push((d, r)),
            None => return Err(format!("merge: {} holds no sweep.json", d.display())),
        }
    }
    let (first_dir, first) = &records[0];
    let Some(shard) = first.shard else {
        return Err(format!(
            "merge: {} is not a shard (it ran without --shard)",
            first_dir.display()
        ));
    };
    let mut seen = vec![None; shard.count];
    for (d, r) in &records {
        let diffs = files::differences(
            &serde_json::to_value(&first.description).unwrap_or_default(),
            &serde_json::to_value(&r.description).unwrap_or_default(),
        );
        if !diffs.is_empty() {
            return Err(format!(
                "merge: {} is a shard of another sweep than {}:\n{}",
                d.display(),
                first_dir.display(),
                diffs.join("\n")
            ));
        }
        let Some(s) = r.shard.filter(|s| s.count == shard.count) else {
            return Err(format!(
                "merge: {} is not one of the {} shards of {}",
                d.display(),
                shard.count,
                first_dir.display()
            ));
        };
        if let Some(other) = seen[s.index - 1].replace(d) {
            return Err(format!(
                "merge: {} and {} are both shard {}/{}",
                other.display(),
                d.display(),
                s.index,
                s.count
            ));
        }
        if !r.complete {
            return Err(format!(
                "merge: shard {}/{} in {} is not complete; finish it with --resume first",
                s.index,
                s.count,
                d.display()
            ));
        }
    }
    let missing: Vec<String> = (0..shard.count)
        .filter(|&i| seen[i].is_none())
        .map(|i| format!("{}/{}", i + 1, shard.count))
        .collect();
    if !missing.is_empty() {
        return Err(format!("merge: shard(s) {} missing", missing.join(", ")));
    }
    let header = files::csv_line(&first.description.columns);
    let mut rows: Vec<(usize, String)> = Vec::new();
    let mut timing: Vec<(usize, String)> = Vec::new();
    for (d, _) in &records {
        let read = |name: &str| {
            std::fs::read_to_string(d.join(name))
                .map_err(|e| format!("{}: {e}", d.join(name).display()))
        };
        let points = read("points.csv")?;
        let (head, lines) = files::complete_lines(&points);
        if head != Some(header.as_str()) {
            return Err(format!(
                "merge: {} has other columns",
                d.join("points.csv").display()
            ));
        }
        for l in lines {
            let p = l
                .split(',')
                .next()
                .unwrap_or("")
                .parse()
                .unwrap_or(usize::MAX);
            rows.push((p, l.to_string()));
        }
        let t = read("timing.csv")?;
        for l in files::complete_lines(&t).1 {
            let p = l
                .split(',')
                .next()
                .unwrap_or("")
                .parse()
                .unwrap_or(usize::MAX);
            timing.push((p, l.to_string()));
        }
    }
    rows.sort_by_key(|r| r.0);
    timing.sort_by_key(|r| r.0);
    let n = first.description.points;
    if rows.len() != n || rows.iter().enumerate().any(|(i, r)| r.0 != i) {
        return Err(format!(
            "merge: the shards hold {} rows, not the points 0..{} once each",
            rows.len(),
            n
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    if files::read_record(out)?.is_some() && !dirs.iter().any(|d| d == out) {
        return Err(format!(
            "merge: {} already holds a sweep; choose another folder",
            out.display()
        ));
    }
    let mut body = header;
    rows.iter().for_each(|r| body.push_str(&r.1));
    std::fs::write(out.join("points.csv"), body).map_err(|e| e.to_string())?;
    let mut body = files::TIMING_HEADER.to_string();
    timing.iter().for_each(|r| body.push_str(&r.1));
    std::fs::write(out.join("timing.csv"), body).map_err(|e| e.to_string())?;
    let mut record = first.clone();
    record.shard = None;
    record.complete = true;
    Ok(record)
}
