//! The files of a sweep folder: `points.csv`, `timing.csv`, `sweep.json`, and what
//! `--resume` and `merge` read back from them.
//!
//! Guarantees:
//! - A row of `points.csv` is a function of the point alone (its index, values and
//!   result), written as one line (messages have their line breaks replaced) with
//!   numbers in Rust's shortest round-trip form, so the file does not depend on the
//!   number of threads, on shards or on interruptions.
//! - Rows are appended whole, in point order, each with one write; after a `kill -9`
//!   the file is a header, complete rows of the first points, and at most one
//!   half-written last line, which [`resume_rows`] drops.

use std::fs::OpenOptions;
use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::grid::Axis;
use super::point::{GroupResult, PointResult};

/// FNV-1a, 64 bits, as 16 hex digits: the same on every platform and release.
pub fn content_hash(bytes: &[u8]) -> String {
    let h = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    });
    format!("{h:016x}")
}

/// Which model a sweep ran.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelRecord {
    pub name: String,
    /// The `.bg` file, when the sweep was started through `bgc sweep`.
    pub file: Option<String>,
    /// FNV-1a of the file's bytes.
    pub file_hash: Option<String>,
    /// FNV-1a of the model's metadata and default parameter vector: changes with the
    /// model's structure, a `const` or a default.
    pub fingerprint: String,
}

/// The reference model of `rs` metrics: `--reference FILE` (else the swept model's
/// file) with `--reference-const` overrides.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceRecord {
    pub name: String,
    pub file: Option<String>,
    pub file_hash: Option<String>,
    /// `--reference-const` as given.
    pub consts: Vec<String>,
    pub fingerprint: String,
}

/// A `--points` file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointsFileRecord {
    pub path: String,
    pub hash: String,
}

/// The solver settings every point shares.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverRecord {
    pub method: String,
    pub rtol: f64,
    pub atol: f64,
    /// `--t-end` (`None`: the model's `t_end` parameter, else 10).
    pub t_end: Option<f64>,
    pub dt: Option<f64>,
    pub max_steps: usize,
    pub max_step: Option<f64>,
    /// `--init` (`None`: what the model declares).
    pub init: Option<String>,
    /// The activity window (`None`: 0 and the end time).
    pub from: Option<f64>,
    pub to: Option<f64>,
}

/// Everything that decides the contents of `points.csv`: a `--resume` or a `merge`
/// must find it unchanged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Description {
    pub model: ModelRecord,
    /// `--set` overrides, in the order given.
    pub set: Vec<(String, f64)>,
    /// The grids (empty with a points file).
    pub grids: Vec<Axis>,
    pub points_file: Option<PointsFileRecord>,
    /// Points of the whole sweep (all shards).
    pub points: usize,
    pub threshold: f64,
    pub solver: SolverRecord,
    /// `KIND:OUTPUT` of every `--metric`.
    pub metrics: Vec<String>,
    /// The reference model of the residual-sum metrics (absent without one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<ReferenceRecord>,
    /// The swept parameters, in column order.
    pub parameters: Vec<String>,
    /// The model's groups, in column order.
    pub groups: Vec<String>,
    /// The header of `points.csv`.
    pub columns: Vec<String>,
}

/// `--shard I/N`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based.
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// Parses `I/N` with `1 <= I <= N`.
    pub fn parse(text: &str) -> Result<Shard, String> {
        let bad = || {
            format!("--shard {text}: expected I/N with 1 <= I <= N, e.g. --shard 2/8 for the second of 8 slices")
        };
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// Point `p` belongs to this shard: shards take every `count`-th point, so that
    /// slow regions of a grid spread over all of them.
    pub fn owns(&self, p: usize) -> bool {
        p % self.count == self.index - 1
    }
}

/// Per-group counts and, for a two-parameter grid, the threshold line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupSummary {
    pub group: String,
    pub valid: usize,
    pub invalid: usize,
    /// Points that ran but where the group's boundary could not be measured.
    pub unmeasured: usize,
    pub failed: usize,
    /// Polylines of `max_ra = threshold` in parameter values `[first grid, second
    /// grid]` (two-parameter grids only).
    pub boundary: Option<Vec<Vec<[f64; 2]>>>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub points: usize,
    pub ok: usize,
    pub failed: usize,
    pub groups: Vec<GroupSummary>,
}

/// `sweep.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRecord {
    /// Version of this file's layout.
    pub format: u32,
    pub bgc_version: String,
    /// The command that started (or last resumed) the sweep, word by word.
    pub command: Vec<String>,
    pub description: Description,
    pub shard: Option<Shard>,
    /// Every point of the folder is in `points.csv`.
    pub complete: bool,
    pub summary: Option<Summary>,
    /// The unit of every `points.csv` column that has one (the swept parameters and
    /// the metrics), by column name; `points.csv` keeps the bare names.
    #[serde(default)]
    pub units: std::collections::BTreeMap<String, String>,
}

pub const FORMAT: u32 = 1;

/// The columns of `points.csv` besides the parameters.
pub fn columns(parameters: &[String], groups: &[String], metrics: &[String]) -> Vec<String> {
    let mut c = vec!["point".to_string()];
    c.extend(parameters.iter().cloned());
    for g in groups {
        for suffix in ["max_ra", "bond", "junction", "valid"] {
            c.push(format!("{g}.{suffix}"));
        }
    }
    c.extend(metrics.iter().cloned());
    c.extend(["steps", "status", "error"].map(String::from));
    c
}

/// One CSV line (with its line break) of fields.
pub fn csv_line<I, S>(fields: I) -> String
where
    I: IntoIterator<Item = S>,
    S: AsRef<[u8]>,
{
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    // Writing to memory cannot fail.
    let _ = w.write_record(fields);
    let bytes = w.into_inner().unwrap_or_default();
    String::from_utf8_lossy(&bytes).into_owned()
}

fn one_line(s: &str) -> String {
    s.replace(['\r', '\n'], " ")
}

/// The `points.csv` line of point `index` of a sweep with `groups` groups and
/// `metrics` metrics (a failed point has empty fields for them).
pub fn point_line(
    index: usize,
    values: &[f64],
    groups: usize,
    metrics: usize,
    r: &PointResult,
) -> String {
    let mut f: Vec<String> = vec![index.to_string()];
    f.extend(values.iter().map(|v| v.to_string()));
    for g in 0..groups {
        let res = r.groups.get(g).cloned().unwrap_or_default();
        f.push(res.max_ra.map_or(String::new(), |v| v.to_string()));
        f.push(res.bond.as_deref().map_or(String::new(), one_line));
        f.push(res.junction.as_deref().map_or(String::new(), one_line));
        f.push(res.valid.map_or(String::new(), |v| v.to_string()));
    }
    for m in 0..metrics {
        let v = r.metrics.get(m).filter(|_| r.error.is_none());
        f.push(v.map_or(String::new(), |v| v.to_string()));
    }
    f.push(r.steps.map_or(String::new(), |s| s.to_string()));
    f.push(if r.error.is_none() { "ok" } else { "failed" }.into());
    f.push(r.error.as_deref().map_or(String::new(), one_line));
    csv_line(f)
}

/// A row of `points.csv` read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub index: usize,
    pub values: Vec<f64>,
    pub groups: Vec<GroupResult>,
    pub ok: bool,
}

/// Reads the rows of `points.csv` text with the given layout.
pub fn parse_rows(text: &str, parameters: usize, groups: usize) -> Result<Vec<Row>, String> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| e.to_string())?;
        let line = record.position().map_or(0, |p| p.line());
        let field = |i: usize| record.get(i).unwrap_or("");
        let bad = |what: &str| format!("line {line}: {what}");
        let index: usize = field(0).parse().map_err(|_| bad("no point index"))?;
        let mut values = Vec::with_capacity(parameters);
        for c in 1..=parameters {
            values.push(
                field(c)
                    .parse()
                    .map_err(|_| bad("a parameter is not a number"))?,
            );
        }
        let mut gs = Vec::with_capacity(groups);
        for g in 0..groups {
            let c = 1 + parameters + 4 * g;
            let opt = |s: &str| (!s.is_empty()).then(|| s.to_string());
            gs.push(GroupResult {
                max_ra: if field(c).is_empty() {
                    None
                } else {
                    Some(
                        field(c)
                            .parse()
                            .map_err(|_| bad("max_ra is not a number"))?,
                    )
                },
                bond: opt(field(c + 1)),
                junction: opt(field(c + 2)),
                valid: match field(c + 3) {
                    "true" => Some(true),
                    "false" => Some(false),
                    _ => None,
                },
            });
        }
        let status = record.get(record.len().saturating_sub(2)).unwrap_or("");
        rows.push(Row {
            index,
            values,
            groups: gs,
            ok: status == "ok",
        });
    }
    Ok(rows)
}

/// The complete lines of `text` after its header: a last line without its line break
/// (a write cut short) is left out.
pub fn complete_lines(text: &str) -> (Option<&str>, Vec<&str>) {
    let complete = match text.rfind('\n') {
        Some(end) => &text[..=end],
        None => "",
    };
    let mut lines = complete.split_inclusive('\n');
    let header = lines.next();
    (header, lines.collect())
}

/// For `--resume`: keeps the complete rows of `DIR/points.csv` that are the first
/// points of `expected` (the folder's point indices in order), truncates the file and
/// `timing.csv` to them and returns how many there are.
pub fn resume_rows(dir: &Path, header: &str, expected: &[usize]) -> Result<usize, String> {
    let points = dir.join("points.csv");
    let text = std::fs::read_to_string(&points).unwrap_or_default();
    let (head, lines) = complete_lines(&text);
    if head.is_some_and(|h| h != header) {
        return Err(format!(
            "{}: its header is not this sweep's columns; the folder holds another sweep",
            points.display()
        ));
    }
    let mut kept = 0;
    for (line, &want) in lines.iter().zip(expected) {
        let first = line.split(',').next().unwrap_or("");
        if first.parse::<usize>().ok() != Some(want) {
            break;
        }
        kept += 1;
    }
    let mut body = String::from(header);
    for l in &lines[..kept] {
        body.push_str(l);
    }
    std::fs::write(&points, body).map_err(|e| format!("{}: {e}", points.display()))?;

    let timing = dir.join("timing.csv");
    let t = std::fs::read_to_string(&timing).unwrap_or_default();
    let (_, tlines) = complete_lines(&t);
    let mut body = String::from(TIMING_HEADER);
    for l in tlines.iter().take(kept) {
        body.push_str(l);
    }
    std::fs::write(&timing, body).map_err(|e| format!("{}: {e}", timing.display()))?;
    Ok(kept)
}

pub const TIMING_HEADER: &str = "point,wall_s\n";

/// Appends whole lines to a file, one write each.
pub struct Appender {
    file: std::fs::File,
    path: String,
}

impl Appender {
    pub fn open(path: &Path) -> Result<Appender, String> {
        let file = OpenOptions::new()
            .append(true)
            .create(true)
            .open(path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Appender {
            file,
            path: path.display().to_string(),
        })
    }
    pub fn line(&mut self, line: &str) -> Result<(), String> {
        self.file
            .write_all(line.as_bytes())
            .map_err(|e| format!("{}: {e}", self.path))
    }
}

/// Reads `DIR/sweep.json`.
pub fn read_record(dir: &Path) -> Result<Option<SweepRecord>, String> {
    let path = dir.join("sweep.json");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("{}: {e}", path.display())),
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| format!("{}: not a sweep record ({e})", path.display()))
}

/// Writes `DIR/sweep.json` through a temporary file, so a kill leaves the old or the new
/// record, never half of one.
pub fn write_record(dir: &Path, record: &SweepRecord) -> Result<(), String> {
    let path = dir.join("sweep.json");
    let tmp = dir.join(".sweep.json.tmp");
    let mut text = serde_json::to_string_pretty(record).map_err(|e| e.to_string())?;
    text.push('\n');
    std::fs::write(&tmp, text).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, &path).map_err(|e| format!("{}: {e}", path.display()))
}

/// `value` as it reads back from the text `write_record` writes for it.
pub fn as_read_back(value: &serde_json::Value) -> serde_json::Value {
    let text = serde_json::to_string(value).expect("a JSON value serialises");
    serde_json::from_str(&text).expect("serde_json reads what it wrote")
}

/// The differences between two descriptions, each as `path: old vs new`.
pub fn differences(old: &serde_json::Value, new: &serde_json::Value) -> Vec<String> {
    fn walk(path: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
        use serde_json::Value;
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
                keys.sort();
                keys.dedup();
                for k in keys {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    walk(
                        &p,
                        x.get(k).unwrap_or(&Value::Null),
                        y.get(k).unwrap_or(&Value::Null),
                        out,
                    );
                }
            }
            _ if a != b => out.push(format!("{path}: {a} before, {b} now")),
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk("", old, new, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_half_written_last_line_is_not_a_row() {
        let (h, l) = complete_lines("point,x\n0,1\n1,2\n2,");
        assert_eq!(h, Some("point,x\n"));
        assert_eq!(l, ["0,1\n", "1,2\n"]);
        assert_eq!(complete_lines("poi").1.len(), 0);
    }

    #[test]
    fn shards_split_the_points_round_robin() {
        let shards: Vec<Shard> = (1..=3).map(|i| Shard { index: i, count: 3 }).collect();
        for p in 0..10 {
            assert_eq!(shards.iter().filter(|s| s.owns(p)).count(), 1);
        }
        assert!(Shard::parse("0/3").is_err());
        assert!(Shard::parse("4/3").is_err());
        assert!(Shard::parse("3").is_err());
        assert_eq!(Shard::parse("2/3").unwrap(), shards[1]);
    }

    #[test]
    fn differences_name_the_path() {
        let a = serde_json::json!({"threshold": 0.05, "solver": {"rtol": 1e-6}});
        let b = serde_json::json!({"threshold": 0.05, "solver": {"rtol": 1e-8}});
        assert_eq!(differences(&a, &b), ["solver.rtol: 1e-6 before, 1e-8 now"]);
        assert!(differences(&a, &a).is_empty());
    }
}
