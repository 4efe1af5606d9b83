//! `bgc reduce FILE --over SWEEP_DIR [--where COND]`: the reduction valid over a region
//! of a sweep (`bgc sweep ... -o SWEEP_DIR`).
//!
//! Guarantees:
//! - The sweep must be of this model: the hash of FILE's bytes is the one `sweep.json`
//!   recorded, and the `--const`s given are those the sweep was run with (read from
//!   its recorded command); otherwise a usage error names the difference.
//! - The region is the sweep's points that ran (`status` `ok`; a failed point is never
//!   in it) and pass `--where` ([`Condition`], a small grammar over the columns of
//!   `points.csv`); an empty region is a usage error.
//! - Every point of the region is analysed again in this process, in parallel, with
//!   the sweep's fixed parameters (`--set`), run options and threshold from
//!   `sweep.json` ([`run_options`]); command-line run options that contradict them are
//!   refused.
//! - A conditioned bond (or chain) counts only if it is conditioned the same way
//!   (same bonds, inactive at the same junctions, same replacement) at every point of
//!   the region ([`combine`]); the others are kept through the plan's keep set. The
//!   RA written for each is the largest over the region.
//! - The model written takes its defaults from the region's worst point: the point
//!   where the largest RA of a removed bond is largest, where validation then runs.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use bgc_runtime::activity::{ActivityReport, ConditionedBond, Replacement};
use bgc_runtime::cli::ActivityArgs;
use bgc_runtime::cli::InitArg;
use bgc_runtime::cli::SolverArgs;
use bgc_runtime::sweep::files::{content_hash, read_record, SweepRecord};
use bgc_runtime::Model;
use rayon::prelude::*;

/// A sweep folder read back: its record and the cells of `points.csv`.
pub struct Sweep {
    pub record: SweepRecord,
    pub columns: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

/// Reads `DIR/sweep.json` and `DIR/points.csv`.
pub fn read_sweep(dir: &Path) -> Result<Sweep, String> {
    let record = read_record(dir)?.ok_or_else(|| {
        format!(
            "{}: no sweep.json, so not a sweep folder (`bgc sweep FILE --grid ... -o DIR` writes one)",
            dir.display()
        )
    })?;
    let path = dir.join("points.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(text.as_bytes());
    let columns: Vec<String> = reader
        .headers()
        .map_err(|e| format!("{}: {e}", path.display()))?
        .iter()
        .map(String::from)
        .collect();
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| format!("{}: {e}", path.display()))?;
        rows.push(record.iter().map(String::from).collect());
    }
    Ok(Sweep {
        record,
        columns,
        rows,
    })
}

/// `NAME=VALUE` words as a map (the value as written, trimmed).
fn const_map(words: &[String]) -> BTreeMap<String, String> {
    words
        .iter()
        .filter_map(|w| w.split_once('='))
        .map(|(n, v)| (n.trim().to_string(), v.trim().to_string()))
        .collect()
}

/// The `--const` words of a recorded command line (`--const N=V` or `--const=N=V`).
pub fn recorded_consts(command: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut words = command.iter();
    while let Some(w) = words.next() {
        if w == "--const" {
            out.extend(words.next().cloned());
        } else if let Some(v) = w.strip_prefix("--const=") {
            out.push(v.to_string());
        }
    }
    out
}

/// Refuses a sweep of another file or of other `const`s, naming the difference.
pub fn check_same_model(
    dir: &Path,
    record: &SweepRecord,
    file: &Path,
    consts: &[String],
) -> Result<(), String> {
    let recorded = &record.description.model;
    let bytes = std::fs::read(file).map_err(|e| format!("{}: {e}", file.display()))?;
    let hash = content_hash(&bytes);
    match &recorded.file_hash {
        Some(h) if *h != hash => {
            return Err(format!(
                "{} is a sweep of another model: its sweep.json records {} with hash {h}, \
                 {} has hash {hash}; sweep this file again (bgc sweep {} ... -o DIR)",
                dir.display(),
                recorded.file.as_deref().unwrap_or("a model file"),
                file.display(),
                file.display()
            ))
        }
        Some(_) => {}
        None => {
            return Err(format!(
                "{}: sweep.json records no model file hash (the sweep was not run by `bgc sweep`), \
                 so it cannot be matched to {}; sweep it with bgc sweep",
                dir.display(),
                file.display()
            ))
        }
    }
    let swept = const_map(&recorded_consts(&record.command));
    let given = const_map(consts);
    let mut differences = Vec::new();
    let names: BTreeSet<&String> = swept.keys().chain(given.keys()).collect();
    for name in names {
        let (a, b) = (swept.get(name), given.get(name));
        let same = match (a, b) {
            (Some(a), Some(b)) => a == b || a.parse::<f64>().ok() == b.parse::<f64>().ok(),
            _ => false,
        };
        if !same {
            let show = |v: Option<&String>| v.map_or("not given".to_string(), |v| v.clone());
            differences.push(format!(
                "--const {name}: the sweep used {}, given here {}",
                show(a),
                show(b)
            ));
        }
    }
    if differences.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{} was swept with other consts than these:\n{}\ngive the sweep's --const values (or sweep again with these)",
            dir.display(),
            differences.join("\n")
        ))
    }
}

/// The run options of the sweep, as `bgc activity`'s arguments (no `--set`): what
/// every point of the region is re-run with. A run option given on the command line
/// (not its default) must agree with the sweep's.
pub fn run_options(
    dir: &Path,
    record: &SweepRecord,
    user: &ActivityArgs,
) -> Result<ActivityArgs, String> {
    let d = &record.description;
    let s = &d.solver;
    let method = <bgc_runtime::solve::Method as clap::ValueEnum>::from_str(&s.method, true)
        .map_err(|_| {
            format!(
                "{}: sweep.json: unknown method `{}`",
                dir.display(),
                s.method
            )
        })?;
    let init = match s.init.as_deref() {
        None => None,
        Some("default") => Some(InitArg::Default),
        Some("equilibrium") => Some(InitArg::Equilibrium),
        Some(other) => {
            return Err(format!(
                "{}: sweep.json: unknown init `{other}`",
                dir.display()
            ))
        }
    };
    let solver = SolverArgs {
        t_end: s.t_end,
        method,
        rtol: s.rtol,
        atol: s.atol,
        dt: s.dt,
        max_steps: s.max_steps,
        max_step: s.max_step,
        init,
    };
    let mut refused = Vec::new();
    if !user.run.set.is_empty() {
        refused.push(
            "--set: the parameters of every point come from the sweep (its --set and grids); \
             narrow the region with --where instead"
                .to_string(),
        );
    }
    if user.run.solver != SolverArgs::default() && user.run.solver != solver {
        refused.push(format!(
            "run options (--t-end, --method, --rtol, --atol, --dt, --max-steps, --max-step, --init) \
             differ from the sweep's ({} rtol {} atol {}); leave them out, the sweep's are used",
            s.method, s.rtol, s.atol
        ));
    }
    let default_threshold = 0.05;
    if user.threshold != default_threshold && user.threshold != d.threshold {
        refused.push(format!(
            "--threshold {}: the sweep used {}; leave it out, or sweep again with this threshold",
            user.threshold, d.threshold
        ));
    }
    for (flag, given, swept) in [("--from", user.from, s.from), ("--to", user.to, s.to)] {
        if given.is_some() && given != swept {
            refused.push(format!(
                "{flag} {}: the sweep's activity window is {:?}; leave it out",
                given.unwrap_or_default(),
                swept
            ));
        }
    }
    if !refused.is_empty() {
        return Err(format!(
            "with --over {}: {}",
            dir.display(),
            refused.join("\n")
        ));
    }
    let mut options = user.clone();
    options.run.solver = solver;
    options.threshold = d.threshold;
    options.from = s.from;
    options.to = s.to;
    Ok(options)
}

/// A comparison operator of [`Condition`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Op {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

/// One side of a comparison: a column of `points.csv` or a number.
#[derive(Clone, Debug, PartialEq)]
pub enum Operand {
    Column(usize),
    Number(f64),
}

/// `--where`: comparisons of columns of `points.csv` with numbers (or columns), joined
/// by `&&` and `||` (`&&` binds tighter) and grouped by parentheses:
///
/// ```text
/// condition  = conjunction { "||" conjunction }
/// conjunction = primary { "&&" primary }
/// primary    = "(" condition ")" | operand OP operand
/// OP         = "<" | "<=" | ">" | ">=" | "==" | "!="
/// operand    = COLUMN | NUMBER | "true" | "false"
/// ```
///
/// A column name is written as in the file's header (`flexible.max_ra`, `m_L`,
/// `rs:pitch`); `true` and `false` compare with the `G.valid` columns. A comparison
/// with an empty or non-numeric cell (a value the point does not have) is false.
#[derive(Clone, Debug, PartialEq)]
pub enum Condition {
    Any(Vec<Condition>),
    All(Vec<Condition>),
    Compare(Operand, Op, Operand),
}

#[derive(Clone, Debug, PartialEq)]
enum Token {
    Word(String),
    Op(Op),
    And,
    Or,
    Open,
    Close,
}

fn tokens(text: &str) -> Result<Vec<Token>, String> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    let special = |c: char| "<>=!&|()".contains(c) || c.is_whitespace();
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        let two = |t: Token| (t, 2);
        let (token, width) = match (c, next) {
            (c, _) if c.is_whitespace() => {
                i += 1;
                continue;
            }
            ('<', Some('=')) => two(Token::Op(Op::Le)),
            ('>', Some('=')) => two(Token::Op(Op::Ge)),
            ('=', Some('=')) => two(Token::Op(Op::Eq)),
            ('!', Some('=')) => two(Token::Op(Op::Ne)),
            ('&', Some('&')) => two(Token::And),
            ('|', Some('|')) => two(Token::Or),
            ('<', _) => (Token::Op(Op::Lt), 1),
            ('>', _) => (Token::Op(Op::Gt), 1),
            ('(', _) => (Token::Open, 1),
            (')', _) => (Token::Close, 1),
            ('=', _) => return Err("`=` is not a comparison; write `==`".into()),
            (c, _) if special(c) => {
                return Err(format!(
                    "unexpected `{c}`; join comparisons with `&&` or `||`"
                ))
            }
            _ => {
                let start = i;
                while i < chars.len() && !special(chars[i]) {
                    i += 1;
                }
                out.push(Token::Word(chars[start..i].iter().collect()));
                continue;
            }
        };
        out.push(token);
        i += width;
    }
    Ok(out)
}

struct Parser<'a> {
    tokens: Vec<Token>,
    at: usize,
    columns: &'a [String],
}

impl Parser<'_> {
    fn peek(&self) -> Option<&Token> {
        self.tokens.get(self.at)
    }

    fn condition(&mut self) -> Result<Condition, String> {
        let mut any = vec![self.conjunction()?];
        while self.peek() == Some(&Token::Or) {
            self.at += 1;
            any.push(self.conjunction()?);
        }
        Ok(if any.len() == 1 {
            any.remove(0)
        } else {
            Condition::Any(any)
        })
    }

    fn conjunction(&mut self) -> Result<Condition, String> {
        let mut all = vec![self.primary()?];
        while self.peek() == Some(&Token::And) {
            self.at += 1;
            all.push(self.primary()?);
        }
        Ok(if all.len() == 1 {
            all.remove(0)
        } else {
            Condition::All(all)
        })
    }

    fn primary(&mut self) -> Result<Condition, String> {
        if self.peek() == Some(&Token::Open) {
            self.at += 1;
            let inner = self.condition()?;
            if self.peek() != Some(&Token::Close) {
                return Err("a `(` is not closed".into());
            }
            self.at += 1;
            return Ok(inner);
        }
        let left = self.operand()?;
        let op = match self.peek() {
            Some(Token::Op(op)) => *op,
            _ => {
                return Err(
                    "expected a comparison (`<`, `<=`, `>`, `>=`, `==`, `!=`) after an operand"
                        .into(),
                )
            }
        };
        self.at += 1;
        let right = self.operand()?;
        Ok(Condition::Compare(left, op, right))
    }

    fn operand(&mut self) -> Result<Operand, String> {
        let Some(Token::Word(word)) = self.peek().cloned() else {
            return Err("expected a column name or a number".into());
        };
        self.at += 1;
        if let Some(i) = self.columns.iter().position(|c| *c == word) {
            return Ok(Operand::Column(i));
        }
        match word.as_str() {
            "true" => return Ok(Operand::Number(1.0)),
            "false" => return Ok(Operand::Number(0.0)),
            _ => {}
        }
        if let Ok(v) = word.parse::<f64>() {
            return Ok(Operand::Number(v));
        }
        let hint =
            bgc_runtime::suggest::did_you_mean(&word, self.columns.iter().map(String::as_str))
                .map(|h| format!("; {h}"))
                .unwrap_or_default();
        Err(format!(
            "no column `{word}` in points.csv{hint} (its columns: {})",
            self.columns.join(", ")
        ))
    }
}

impl Condition {
    /// Parses `text` against the header `columns`.
    pub fn parse(text: &str, columns: &[String]) -> Result<Condition, String> {
        let mut parser = Parser {
            tokens: tokens(text)?,
            at: 0,
            columns,
        };
        if parser.tokens.is_empty() {
            return Err("the condition is empty".into());
        }
        let condition = parser.condition()?;
        if parser.at < parser.tokens.len() {
            return Err(
                "unexpected text after a complete condition; join comparisons with `&&` or `||`"
                    .into(),
            );
        }
        Ok(condition)
    }

    /// Whether a row of `points.csv` satisfies the condition.
    pub fn holds(&self, row: &[String]) -> bool {
        let value = |o: &Operand| match o {
            Operand::Number(v) => Some(*v),
            Operand::Column(i) => match row.get(*i).map(String::as_str) {
                Some("true") => Some(1.0),
                Some("false") => Some(0.0),
                Some(cell) => cell.parse::<f64>().ok(),
                None => None,
            },
        };
        match self {
            Condition::Any(cs) => cs.iter().any(|c| c.holds(row)),
            Condition::All(cs) => cs.iter().all(|c| c.holds(row)),
            Condition::Compare(a, op, b) => match (value(a), value(b)) {
                (Some(a), Some(b)) => match op {
                    Op::Lt => a < b,
                    Op::Le => a <= b,
                    Op::Gt => a > b,
                    Op::Ge => a >= b,
                    Op::Eq => a == b,
                    Op::Ne => a != b,
                },
                _ => false,
            },
        }
    }
}

/// A point of the region: its index in the sweep and every parameter it sets.
#[derive(Clone, Debug, PartialEq)]
pub struct RegionPoint {
    pub index: usize,
    /// `NAME=VALUE`: the sweep's `--set`, then the swept parameters.
    pub set: Vec<String>,
}

/// The points of the sweep inside the region, and how many were left out why.
pub fn select(
    dir: &Path,
    sweep: &Sweep,
    condition: Option<&str>,
) -> Result<(Vec<RegionPoint>, String), String> {
    let d = &sweep.record.description;
    let column = |name: &str| sweep.columns.iter().position(|c| c == name);
    let status = column("status")
        .ok_or_else(|| format!("{}/points.csv has no `status` column", dir.display()))?;
    let condition = condition
        .map(|c| Condition::parse(c, &sweep.columns).map_err(|e| format!("--where `{c}`: {e}")))
        .transpose()?;
    let parameters: Vec<(usize, &String)> = d
        .parameters
        .iter()
        .map(|p| {
            column(p)
                .map(|i| (i, p))
                .ok_or_else(|| format!("{}/points.csv has no column `{p}`", dir.display()))
        })
        .collect::<Result<_, _>>()?;
    let (mut failed, mut outside) = (0, 0);
    let mut points = Vec::new();
    for row in &sweep.rows {
        if row.get(status).map(String::as_str) != Some("ok") {
            failed += 1;
            continue;
        }
        if condition.as_ref().is_some_and(|c| !c.holds(row)) {
            outside += 1;
            continue;
        }
        let mut set: Vec<String> = d.set.iter().map(|(n, v)| format!("{n}={v}")).collect();
        for &(i, name) in &parameters {
            set.push(format!("{name}={}", row[i]));
        }
        let index = row
            .first()
            .and_then(|c| c.parse().ok())
            .unwrap_or(points.len());
        points.push(RegionPoint { index, set });
    }
    let summary = format!(
        "{} of the {} points of {} ({} failed, never in the region; {} outside --where)",
        points.len(),
        sweep.rows.len(),
        dir.display(),
        failed,
        outside
    );
    if points.is_empty() {
        return Err(format!(
            "the region is empty: {summary}; widen --where or check the sweep"
        ));
    }
    Ok((points, summary))
}

/// What identifies a conditioning across points: the bonds, the junctions where they
/// are inactive, and the replacement.
fn key(c: &ConditionedBond) -> (Vec<String>, Vec<String>, String) {
    let mut inactive: Vec<String> = c
        .ends
        .iter()
        .filter(|e| e.inactive)
        .map(|e| e.junction.clone())
        .collect();
    inactive.sort();
    let replacement = match &c.replacement {
        Replacement::Removed { elements } => format!("removed {elements:?}"),
        Replacement::ModulatedSource {
            source,
            modulating_junction,
            attached_to,
            ..
        } => format!("{source:?} {modulating_junction} -> {attached_to}"),
    };
    (c.bonds.clone(), inactive, replacement)
}

/// The region's reduction: the report of its worst point with every common
/// conditioning's RA raised to its largest over the region, and the conditionings of
/// that report that are not common (to keep).
pub struct Combined {
    /// Index into the reports of the worst point.
    pub worst: usize,
    pub report: ActivityReport,
    pub keep: BTreeSet<usize>,
    /// The number of conditionings common to every point.
    pub common: usize,
}

/// Joins the reports of the region's points; see [`Combined`].
pub fn combine(reports: &[ActivityReport]) -> Combined {
    let mut common: BTreeSet<_> = reports[0].conditioned.iter().map(key).collect();
    for r in &reports[1..] {
        let here: BTreeSet<_> = r.conditioned.iter().map(key).collect();
        common.retain(|k| here.contains(k));
    }
    // The largest RA of each end of each common conditioning, and where the largest
    // of them all occurs.
    let mut largest: BTreeMap<(_, String), f64> = BTreeMap::new();
    let mut worst = (0, f64::NEG_INFINITY);
    for (p, r) in reports.iter().enumerate() {
        for c in r.conditioned.iter().filter(|c| common.contains(&key(c))) {
            for e in &c.ends {
                let slot = largest
                    .entry((key(c), e.junction.clone()))
                    .or_insert(f64::NEG_INFINITY);
                *slot = slot.max(e.ra);
                if e.inactive && e.ra > worst.1 {
                    worst = (p, e.ra);
                }
            }
        }
    }
    let worst = worst.0;
    let mut report = reports[worst].clone();
    let mut keep = BTreeSet::new();
    for (i, c) in report.conditioned.iter_mut().enumerate() {
        let k = key(c);
        if !common.contains(&k) {
            keep.insert(i);
            continue;
        }
        for e in &mut c.ends {
            if let Some(ra) = largest.get(&(k.clone(), e.junction.clone())) {
                e.ra = *ra;
            }
        }
    }
    Combined {
        worst,
        report,
        keep,
        common: common.len(),
    }
}

/// Runs the analysis at every point of the region, in parallel.
pub fn analyze_points<M: Model>(
    model: &M,
    options: &ActivityArgs,
    points: &[RegionPoint],
) -> Result<Vec<ActivityReport>, String> {
    points
        .par_iter()
        .map(|p| {
            let mut at = options.clone();
            at.run.set = p.set.clone();
            super::analyze_at(model, &at)
                .map(|(report, _)| report)
                .map_err(|e| format!("point {} ({}): {e}", p.index, p.set.join(", ")))
        })
        .collect()
}

/// The range of each swept parameter over the region, for the header.
pub fn ranges(record: &SweepRecord, points: &[RegionPoint]) -> String {
    let d = &record.description;
    let mut parts = Vec::new();
    for name in &d.parameters {
        let values: Vec<f64> = points
            .iter()
            .filter_map(|p| {
                p.set
                    .iter()
                    .rev()
                    .find_map(|w| w.strip_prefix(&format!("{name}=")))
                    .and_then(|v| v.parse().ok())
            })
            .collect();
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        parts.push(format!("{name} in [{lo}, {hi}]"));
    }
    for (n, v) in &d.set {
        parts.push(format!("{n} = {v}"));
    }
    parts.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn columns() -> Vec<String> {
        [
            "point",
            "A",
            "m_L",
            "flexible.max_ra",
            "flexible.valid",
            "rs:pitch",
            "status",
        ]
        .map(String::from)
        .to_vec()
    }

    fn row(cells: &[&str]) -> Vec<String> {
        cells.iter().map(|c| c.to_string()).collect()
    }

    #[test]
    fn conditions_compare_columns_with_and_binding_tighter_than_or() {
        let c = columns();
        let r = row(&["0", "0.05", "650", "0.02", "true", "1e-3", "ok"]);
        let holds = |text: &str| Condition::parse(text, &c).unwrap().holds(&r);
        assert!(holds("flexible.max_ra < 0.03"));
        assert!(!holds("flexible.max_ra >= 0.03"));
        assert!(holds("m_L <= 650 && A > 0.01"));
        assert!(!holds("m_L < 650 && A > 0.01"));
        // a || b && c is a || (b && c).
        assert!(holds("m_L == 650 || A > 1 && m_L > 1000"));
        assert!(!holds("(m_L == 650 || A > 1) && m_L > 1000"));
        assert!(holds("flexible.valid == true"));
        assert!(holds("rs:pitch != 0"));
        assert!(holds("0.01 < A"));
        // A cell the point does not have: no comparison holds.
        let failed = row(&["1", "0.05", "650", "", "", "", "failed"]);
        let c2 = Condition::parse("flexible.max_ra < 1", &c).unwrap();
        assert!(!c2.holds(&failed));
        let c3 = Condition::parse("flexible.max_ra >= 1", &c).unwrap();
        assert!(!c3.holds(&failed));
    }

    #[test]
    fn bad_conditions_say_what_is_wrong() {
        let c = columns();
        let e = Condition::parse("flexibel.max_ra < 0.03", &c).unwrap_err();
        assert!(e.contains("no column `flexibel.max_ra`"), "{e}");
        assert!(e.contains("did you mean `flexible.max_ra`?"), "{e}");
        for (text, says) in [
            ("m_L = 300", "write `==`"),
            ("m_L < ", "expected a column name or a number"),
            ("m_L", "expected a comparison"),
            ("(m_L < 3", "not closed"),
            ("m_L < 3 A > 1", "unexpected text"),
            ("m_L < 3 & A > 1", "unexpected `&`"),
            ("", "empty"),
        ] {
            let e = Condition::parse(text, &c).unwrap_err();
            assert!(e.contains(says), "{text}: {e}");
        }
    }

    #[test]
    fn consts_are_read_from_the_recorded_command() {
        let words = [
            "bgc",
            "sweep",
            "t.bg",
            "--const",
            "n_flex=0",
            "--const=n=2",
            "--grid",
            "A=1,2",
        ]
        .map(String::from);
        assert_eq!(recorded_consts(&words), ["n_flex=0", "n=2"]);
    }
}
