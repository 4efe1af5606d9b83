//! `bgc zone FILE --range NAME=LO:HI ... --group G --threshold X --strategy
//! rsm|adaptive`: where a group's maximum relative activity stays below the threshold
//! (the rigid model's validity zone), found with few runs.
//!
//! The search itself is [`bgc_runtime::doe::zone`] (its module documentation explains
//! both strategies); this command only turns points into runs of the model. Each
//! batch of the search (the coarse grid, then each refinement round) is one sweep
//! over its points (`sweep --points`, [`bgc_runtime::sweep`]): by default in the
//! model's compiled simulator (built and cached as for `bgc activity`), with
//! `--interpret` in this process; either way the points of a batch run in parallel
//! (`--jobs`, default all cores). A run is the sweep's point, `bgc activity` at the
//! point's parameter values (the other parameters from the model or `--set`), and its
//! response is the group's `max_ra`; a failed run counts as outside and is listed.
//! The runs go through [`sweep_evaluator`], the one place that knows how a point is
//! evaluated.
//!
//! Outputs: a summary (standard output, or standard error with `--classify`): runs,
//! batches, the share of the box inside, the boundary; with `-o DIR`:
//! - `DIR/points.csv`: every point evaluated, in order: the factors, `GROUP.max_ra`
//!   (empty when the run failed), `inside`, `error`;
//! - `DIR/boundary.csv`: `line` then the factors: polylines (numbered from 1) in
//!   2-D, boundary points (`line` 0) in other dimensions;
//! - `DIR/zone.svg`: the points and the boundary over the first two factors.
//!
//! `--reuse DIR/points.csv` takes the responses of an earlier search's points from
//! that file: the search is deterministic, so the same command finds the same zone
//! with no new run. `--classify POINTS.csv` then labels the points of any CSV with
//! the factors' columns (a brute-force map, a design) and writes it to standard output
//! with a column `inside`.
//!
//! Exit codes: 0 done; 1 the model does not compile, a file cannot be read or
//! written; 2 bad arguments (unknown parameter or group, a range without width, ...).

use std::cell::RefCell;
use std::collections::HashMap;
use std::ffi::OsString;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use bgc_lang::interpret::Interpreter;
use bgc_runtime::cli;
use bgc_runtime::doe::svg::{self, Mark};
use bgc_runtime::doe::zone::{self, AdaptiveOptions, RsmOptions, Zone};
use bgc_runtime::doe::Factor;
use bgc_runtime::suggest::closest;
use bgc_runtime::ModelInfo;

use super::fit::{csv_field, Table};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum StrategyArg {
    /// The thesis's response-surface algorithm (Fig. 6.5).
    Rsm,
    /// Coarse grid refined where the cells disagree about the threshold.
    Adaptive,
}

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// A parameter and the range to search (repeatable, any number).
    #[arg(long = "range", value_name = "NAME=LO:HI", required = true)]
    pub ranges: Vec<String>,
    /// The group whose maximum relative activity is the response.
    #[arg(long)]
    pub group: String,
    /// Inside the zone: the group's maximum RA below this.
    #[arg(long, default_value_t = 0.05)]
    pub threshold: f64,
    #[arg(long, value_enum, default_value_t = StrategyArg::Adaptive)]
    pub strategy: StrategyArg,
    /// Evaluate the equations with the interpreter, in this process, instead of
    /// compiling a simulator.
    #[arg(long)]
    pub interpret: bool,
    /// Points run at once (default: all cores).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Override a compile-time `const`, e.g. `--const n_flex=0` (repeatable).
    #[arg(long = "const", value_name = "NAME=VALUE")]
    pub consts: Vec<String>,
    /// Set a parameter outside the search, e.g. `--set A=0.05` (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    #[command(flatten)]
    pub solver: cli::SolverArgs,
    /// Start of the activity window (default 0).
    #[arg(long)]
    pub from: Option<f64>,
    /// End of the activity window (default: t-end).
    #[arg(long)]
    pub to: Option<f64>,
    /// adaptive: cells per factor of the coarse grid.
    #[arg(long, default_value_t = 4)]
    pub cells: usize,
    /// adaptive: levels of refinement.
    #[arg(long, default_value_t = 3)]
    pub depth: u32,
    /// adaptive: a boundary cell is not split when its parent predicted its corners
    /// to within this share of their spread.
    #[arg(long, default_value_t = 0.2)]
    pub tolerance: f64,
    /// rsm: deepest subdivision.
    #[arg(long, default_value_t = 3)]
    pub max_depth: u32,
    /// rsm: share of a region's check points on which its surface and its parent's
    /// must agree for it to be kept.
    #[arg(long, default_value_t = 0.98)]
    pub agreement: f64,
    /// rsm: how far the search may expand beyond the ranges (repeatable; one per
    /// range, all or none).
    #[arg(long = "bound", value_name = "NAME=LO:HI")]
    pub bounds: Vec<String>,
    /// Take the responses of the points in this file (an earlier `points.csv`)
    /// instead of running them again.
    #[arg(long, value_name = "POINTS.csv")]
    pub reuse: Option<PathBuf>,
    /// Label the points of this CSV inside or outside the zone; CSV to standard output.
    #[arg(long, value_name = "POINTS.csv")]
    pub classify: Option<PathBuf>,
    /// Write points.csv, boundary.csv and zone.svg into this directory.
    #[arg(short = 'o', long = "output-dir", value_name = "DIR")]
    pub output: Option<PathBuf>,
}

fn usage(message: &str) -> ExitCode {
    for line in message.lines() {
        eprintln!("error: {line}");
    }
    ExitCode::from(2)
}

fn fail(message: &str) -> ExitCode {
    for line in message.lines() {
        eprintln!("error: {line}");
    }
    ExitCode::from(1)
}

pub fn run(args: Args) -> ExitCode {
    if args.jobs == Some(0) {
        return usage("--jobs 0: give at least 1 (or leave it out for all cores)");
    }
    let factors = match super::design::parse_factors(&args.ranges) {
        Ok(f) => f,
        Err(e) => return usage(&e),
    };
    if !args.threshold.is_finite() {
        return usage(&format!(
            "--threshold {} is not a finite number",
            args.threshold
        ));
    }
    let consts = match super::build::parse_consts(&args.consts) {
        Ok(c) => c,
        Err(e) => return usage(&e),
    };
    let system = match bgc_codegen::compile_file_with_warnings(&args.file, &consts) {
        Ok((system, warnings)) => {
            eprint!("{warnings}");
            system
        }
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(1);
        }
    };
    if let Err(e) = check_names(&system.info, &args, &factors) {
        return usage(&e);
    }
    let backend = if args.interpret {
        Backend::Interpreted(Box::new(Interpreter::new(system)))
    } else {
        match super::build::simulator_of(&system, &args.file, None, false) {
            Ok(bin) => Backend::Compiled(bin),
            Err(e) => {
                eprintln!("{e}");
                return ExitCode::from(1);
            }
        }
    };
    let scratch = std::env::temp_dir().join(format!("bgc-zone-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    if let Err(e) = std::fs::create_dir_all(&scratch) {
        return fail(&format!("cannot create {}: {e}", scratch.display()));
    }
    let fatal = RefCell::new(None);
    let mut evaluate = sweep_evaluator(&backend, &args, &factors, &scratch, &fatal);
    let reused = match &args.reuse {
        Some(path) => match read_points(path, &factors, &response_column(&args.group)) {
            Ok(r) => r,
            Err(e) => return fail(&e),
        },
        None => HashMap::new(),
    };
    let mut new_runs = 0usize;
    let mut evaluator = |points: &[Vec<f64>]| -> Vec<Result<f64, String>> {
        let missing: Vec<Vec<f64>> = points
            .iter()
            .filter(|p| !reused.contains_key(&key(p)))
            .cloned()
            .collect();
        new_runs += missing.len();
        let mut fresh = evaluate(&missing).into_iter();
        points
            .iter()
            .map(|p| match reused.get(&key(p)) {
                Some(v) => v.clone(),
                None => fresh.next().unwrap_or_else(|| Err("no result".into())),
            })
            .collect()
    };
    let found = match args.strategy {
        StrategyArg::Adaptive => zone::adaptive(
            &factors,
            args.threshold,
            &AdaptiveOptions {
                cells: args.cells,
                depth: args.depth,
                tolerance: args.tolerance,
            },
            &mut evaluator,
        ),
        StrategyArg::Rsm => {
            let bounds = match rsm_bounds(&args.bounds, &factors) {
                Ok(b) => b,
                Err(e) => return usage(&e),
            };
            zone::rsm(
                &factors,
                args.threshold,
                &RsmOptions {
                    max_depth: args.max_depth,
                    agreement: args.agreement,
                    bounds,
                },
                &mut evaluator,
            )
        }
    };
    let _ = std::fs::remove_dir_all(&scratch);
    if let Some((code, message)) = fatal.borrow_mut().take() {
        eprintln!("error: {message}");
        return ExitCode::from(code);
    }
    let found = match found {
        Ok(z) => z,
        Err(e) => return usage(&e),
    };
    let summary = summary(&found, &args, new_runs, reused.len());
    if let Some(dir) = &args.output {
        if let Err(e) = write_outputs(dir, &found, &args) {
            return fail(&e);
        }
    }
    match &args.classify {
        Some(path) => {
            eprint!("{summary}");
            match classify(path, &found) {
                Ok(text) => super::write_text(None, &text),
                Err(e) => fail(&e),
            }
        }
        None => super::write_text(None, &summary),
    }
}

/// The column of the response in `points.csv`.
pub fn response_column(group: &str) -> String {
    format!("{group}.max_ra")
}

/// The exact bits of a point, so reused points match only when identical.
fn key(p: &[f64]) -> Vec<u64> {
    p.iter().map(|v| v.to_bits()).collect()
}

fn rsm_bounds(specs: &[String], factors: &[Factor]) -> Result<Option<Vec<Factor>>, String> {
    if specs.is_empty() {
        return Ok(None);
    }
    let given = super::design::parse_factors(specs).map_err(|e| format!("--bound: {e}"))?;
    factors
        .iter()
        .map(|f| {
            given
                .iter()
                .find(|g| g.name == f.name)
                .cloned()
                .ok_or_else(|| format!("--bound: give one for every range; `{}` has none", f.name))
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

/// Checks the names before anything runs: the ranges' parameters (an unknown one is
/// an error listing the valid ones, a `--set` one too) and the group.
fn check_names(info: &ModelInfo, args: &Args, factors: &[Factor]) -> Result<(), String> {
    cli::parse_overrides(info, &args.set)?;
    let names: Vec<String> = factors.iter().map(|f| format!("{}=0", f.name)).collect();
    cli::parse_overrides(info, &names)?;
    if !info.groups.iter().any(|g| g.name == args.group) {
        let valid: Vec<&str> = info.groups.iter().map(|g| g.name.as_str()).collect();
        let mut m = format!("unknown group `{}`", args.group);
        if let Some(s) = closest(&args.group, valid.iter().copied()) {
            let _ = write!(m, " (did you mean `{s}`?)");
        }
        if valid.is_empty() {
            m.push_str("; the model declares no groups (`group NAME = [...]`)");
        } else {
            let _ = write!(m, "; valid groups: {}", valid.join(", "));
        }
        return Err(m);
    }
    Ok(())
}

/// Where the points of a search are run: the model's compiled simulator (built and
/// cached as for `bgc activity`), or the interpreter in this process.
enum Backend {
    Compiled(PathBuf),
    Interpreted(Box<Interpreter>),
}

/// The evaluator of points through the model: each batch of the search (a refinement
/// round) is one `sweep --points` over its points, so every point is the sweep's own
/// point (`bgc activity` at the point's values, the other parameters from the model or
/// `--set`), all of a batch in parallel; the response is the group's `max_ra`, a
/// failed point an error with its message. A sweep that cannot run at all (bad
/// options) stops the search: its message is kept in `fatal`.
fn sweep_evaluator<'a>(
    backend: &'a Backend,
    args: &'a Args,
    factors: &'a [Factor],
    scratch: &'a Path,
    fatal: &'a RefCell<Option<(u8, String)>>,
) -> impl FnMut(&[Vec<f64>]) -> Vec<Result<f64, String>> + 'a {
    let mut round = 0usize;
    move |points: &[Vec<f64>]| {
        if points.is_empty() || fatal.borrow().is_some() {
            return vec![Err("not run".into()); points.len()];
        }
        round += 1;
        match sweep_batch(
            backend,
            args,
            factors,
            points,
            &scratch.join(format!("round-{round}")),
        ) {
            Ok(results) => results,
            Err(e) => {
                let message = format!("evaluating {} points: {}", points.len(), e.1);
                *fatal.borrow_mut() = Some((e.0, message));
                vec![Err("not run".into()); points.len()]
            }
        }
    }
}

/// One batch as a sweep in `dir`: `dir.csv` holds the points, `dir/points.csv` the
/// results. Err: (exit code, message) when the sweep did not run.
fn sweep_batch(
    backend: &Backend,
    args: &Args,
    factors: &[Factor],
    points: &[Vec<f64>],
    dir: &Path,
) -> Result<Vec<Result<f64, String>>, (u8, String)> {
    let input = dir.with_extension("csv");
    let mut text: String = factors
        .iter()
        .map(|f| csv_field(&f.name))
        .collect::<Vec<_>>()
        .join(",");
    text.push('\n');
    for p in points {
        // `{}` of an f64 is the shortest text that parses back to the same number.
        let cells: Vec<String> = p.iter().map(|v| v.to_string()).collect();
        let _ = writeln!(text, "{}", cells.join(","));
    }
    std::fs::write(&input, text)
        .map_err(|e| (1, format!("cannot write {}: {e}", input.display())))?;
    let words = sweep_words(args, &input, dir);
    let code = match backend {
        Backend::Interpreted(model) => {
            let mut all: Vec<OsString> = vec!["bgc".into(), "sweep".into()];
            all.extend(words);
            let code = cli::main_with_args(model.as_ref(), all);
            (code != ExitCode::SUCCESS).then_some(())
        }
        Backend::Compiled(bin) => {
            let status = std::process::Command::new(bin)
                .arg("sweep")
                .args(&words)
                .stdout(std::process::Stdio::null())
                .status()
                .map_err(|e| (1, format!("cannot run `{}`: {e}", bin.display())))?;
            if status.code() == Some(2) {
                return Err((2, "the sweep refused its arguments (see above)".into()));
            }
            (!status.success()).then_some(())
        }
    };
    // Exit code 1 with a complete points.csv means some points failed: they are read
    // as failures. Anything else without the file is an error of the sweep itself.
    let results = dir.join("points.csv");
    let table = Table::read(&results).map_err(|e| {
        (
            if code.is_some() { 2 } else { 1 },
            format!("the sweep gave no results ({e})"),
        )
    })?;
    let column = |name: &str| table.column(name, "result").map_err(|e| (1, e));
    let (index, response, error) = (
        column("point")?,
        column(&response_column(&args.group))?,
        column("error")?,
    );
    let mut out: Vec<Result<f64, String>> = vec![Err("no result".into()); points.len()];
    for (_, cells) in &table.rows {
        let cell = |c: usize| cells.get(c).map_or("", String::as_str);
        let Some(slot) = cell(index)
            .parse::<usize>()
            .ok()
            .and_then(|i| out.get_mut(i))
        else {
            continue;
        };
        *slot = match cell(response).parse::<f64>() {
            Ok(v) => Ok(v),
            Err(_) if !cell(error).is_empty() => Err(cell(error).to_string()),
            Err(_) => Err(format!(
                "group `{}` has no measured boundary bond",
                args.group
            )),
        };
    }
    Ok(out)
}

/// The `sweep` arguments of one batch: the points file, the folder, the threshold,
/// `--set`, the solver options and the window.
fn sweep_words(args: &Args, input: &Path, dir: &Path) -> Vec<OsString> {
    let mut words: Vec<OsString> = vec![
        "--points".into(),
        input.into(),
        "-o".into(),
        dir.into(),
        "--quiet".into(),
        "--threshold".into(),
        format!("{:?}", args.threshold.max(0.0)).into(),
    ];
    for s in &args.set {
        words.push("--set".into());
        words.push(s.into());
    }
    if let Some(j) = args.jobs {
        words.push("--jobs".into());
        words.push(j.to_string().into());
    }
    for (flag, value) in [("--from", args.from), ("--to", args.to)] {
        if let Some(v) = value {
            words.push(flag.into());
            words.push(format!("{v:?}").into());
        }
    }
    words.extend(args.solver.to_args());
    words
}

/// The responses of an earlier `points.csv`, by the exact bits of each point.
fn read_points(
    path: &Path,
    factors: &[Factor],
    response: &str,
) -> Result<HashMap<Vec<u64>, Result<f64, String>>, String> {
    let table = Table::read(path)?;
    let columns: Vec<usize> = factors
        .iter()
        .map(|f| table.column(&f.name, "factor"))
        .collect::<Result<_, _>>()?;
    let values: Vec<Vec<f64>> = columns
        .iter()
        .map(|c| table.numbers(*c))
        .collect::<Result<_, _>>()?;
    let r = table.column(response, "response")?;
    let error = table.header.iter().position(|h| h == "error");
    let mut out = HashMap::new();
    for (row, (line, cells)) in table.rows.iter().enumerate() {
        let point: Vec<f64> = values.iter().map(|v| v[row]).collect();
        let cell = cells.get(r).map_or("", String::as_str);
        let value = if cell.is_empty() {
            let message = error
                .and_then(|e| cells.get(e))
                .filter(|m| !m.is_empty())
                .cloned()
                .unwrap_or_else(|| "failed".into());
            Err(message)
        } else {
            Ok(cell
                .parse::<f64>()
                .map_err(|_| format!("{}:{line}: `{cell}` is not a number", path.display()))?)
        };
        out.insert(key(&point), value);
    }
    Ok(out)
}

fn summary(z: &Zone, args: &Args, new_runs: usize, reusable: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: zone where `{}` max RA < {} ({} strategy)",
        args.file.display(),
        args.group,
        z.threshold,
        z.strategy.name()
    );
    for f in &z.factors {
        let _ = writeln!(s, "  {} in {} .. {}", f.name, f.low, f.high);
    }
    let inside = z
        .evaluations
        .iter()
        .filter(|e| e.inside(z.threshold))
        .count();
    let _ = writeln!(
        s,
        "runs: {} in {} batches ({} inside the zone)",
        z.runs(),
        z.batches,
        inside
    );
    if args.reuse.is_some() {
        let _ = writeln!(
            s,
            "  {new_runs} new, {} taken from the {reusable} points of {}",
            z.runs() - new_runs,
            args.reuse
                .as_ref()
                .map_or(String::new(), |p| p.display().to_string())
        );
    }
    let _ = writeln!(
        s,
        "share of the box inside: {:.4} (on a lattice of {} points)",
        share_inside(z),
        lattice_size(z.factors.len()).pow(z.factors.len() as u32)
    );
    if z.factors.len() == 2 {
        let lines = z.boundary_polylines();
        let _ = writeln!(
            s,
            "boundary: {} polyline{}, {} points",
            lines.len(),
            if lines.len() == 1 { "" } else { "s" },
            lines.iter().map(Vec::len).sum::<usize>()
        );
    } else {
        let _ = writeln!(s, "boundary: {} points", z.boundary_points().len());
    }
    for w in &z.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    s
}

fn lattice_size(k: usize) -> usize {
    match k {
        1 => 1001,
        2 => 101,
        3 => 21,
        _ => 7,
    }
}

fn share_inside(z: &Zone) -> f64 {
    let k = z.factors.len();
    let per = lattice_size(k);
    let total = per.pow(k as u32);
    let inside = (0..total)
        .filter(|&r| {
            let mut r = r;
            let x: Vec<f64> = z
                .factors
                .iter()
                .map(|f| {
                    let i = r % per;
                    r /= per;
                    f.natural(2.0 * i as f64 / (per - 1) as f64 - 1.0)
                })
                .collect();
            z.inside(&x)
        })
        .count();
    inside as f64 / total as f64
}

fn write_outputs(dir: &Path, z: &Zone, args: &Args) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("cannot write {}: {e}", p.display()))
    };
    write("points.csv", &points_csv(z, &args.group))?;
    let mut boundary = String::from("line");
    for f in &z.factors {
        boundary.push(',');
        boundary.push_str(&csv_field(&f.name));
    }
    boundary.push('\n');
    let lines = z.boundary_polylines();
    if z.factors.len() == 2 {
        for (n, l) in lines.iter().enumerate() {
            for p in l {
                let _ = writeln!(boundary, "{},{},{}", n + 1, p[0], p[1]);
            }
        }
    } else {
        for p in z.boundary_points() {
            let cells: Vec<String> = p.iter().map(|v| v.to_string()).collect();
            let _ = writeln!(boundary, "0,{}", cells.join(","));
        }
    }
    write("boundary.csv", &boundary)?;
    if z.factors.len() >= 2 {
        let points: Vec<([f64; 2], Mark)> = z
            .evaluations
            .iter()
            .map(|e| {
                let mark = match e.value {
                    Err(_) => Mark::Failed,
                    Ok(v) if v < z.threshold => Mark::Inside,
                    Ok(_) => Mark::Outside,
                };
                ([e.point[0], e.point[1]], mark)
            })
            .collect();
        let title = format!(
            "{}: {} max RA < {} ({}, {} runs)",
            args.file.display(),
            args.group,
            z.threshold,
            z.strategy.name(),
            z.runs()
        );
        let map = svg::Map {
            title: &title,
            x_name: &z.factors[0].name,
            y_name: &z.factors[1].name,
            x_range: (z.factors[0].low, z.factors[0].high),
            y_range: (z.factors[1].low, z.factors[1].high),
            points: &points,
            lines: &lines,
        };
        write("zone.svg", &svg::render(&map))?;
    }
    Ok(())
}

/// Every evaluation as CSV: the factors, the response, `inside`, `error`.
pub fn points_csv(z: &Zone, group: &str) -> String {
    let mut s = String::new();
    let mut header: Vec<String> = z.factors.iter().map(|f| csv_field(&f.name)).collect();
    header.push(csv_field(&response_column(group)));
    header.push("inside".into());
    header.push("error".into());
    let _ = writeln!(s, "{}", header.join(","));
    for e in &z.evaluations {
        let mut row: Vec<String> = e.point.iter().map(|v| v.to_string()).collect();
        match &e.value {
            Ok(v) => {
                row.push(v.to_string());
                row.push((*v < z.threshold).to_string());
                row.push(String::new());
            }
            Err(m) => {
                row.push(String::new());
                row.push("false".into());
                row.push(csv_field(m));
            }
        }
        let _ = writeln!(s, "{}", row.join(","));
    }
    s
}

/// The given CSV with a column `inside` from the zone.
fn classify(path: &Path, z: &Zone) -> Result<String, String> {
    let table = Table::read(path)?;
    let columns: Vec<usize> = z
        .factors
        .iter()
        .map(|f| table.column(&f.name, "factor"))
        .collect::<Result<_, _>>()?;
    let values: Vec<Vec<f64>> = columns
        .iter()
        .map(|c| table.numbers(*c))
        .collect::<Result<_, _>>()?;
    let mut s = String::new();
    let mut header: Vec<String> = table.header.iter().map(|h| csv_field(h)).collect();
    header.push("inside".into());
    let _ = writeln!(s, "{}", header.join(","));
    for (row, (_, cells)) in table.rows.iter().enumerate() {
        let point: Vec<f64> = values.iter().map(|v| v[row]).collect();
        let mut out: Vec<String> = cells.iter().map(|c| csv_field(c)).collect();
        out.push(z.inside(&point).to_string());
        let _ = writeln!(s, "{}", out.join(","));
    }
    Ok(s)
}
