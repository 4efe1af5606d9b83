//! The points of a sweep: `--grid` specifications (full factorial) or a `--points`
//! file, checked against the model's parameters.
//!
//! Guarantees: every value is finite; every name is a parameter of the model, named
//! once (in `--set`, a grid or a points-file column, never in two); a grid has at least
//! one value, ascending, without repeats; the number of points is at most the maximum
//! asked for. Anything else is an error message that names the offending word and says
//! how to fix it (the caller makes it a usage error).
//!
//! Point order: the first `--grid` varies slowest (row-major), so point `i` of grids
//! with counts `n_1 .. n_d` has index `i = ((j_1 n_2 + j_2) n_3 + ...) + j_d`; a points
//! file keeps its row order.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::cli::unknown;
use crate::model::ModelInfo;

/// How a grid's values were given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Spacing {
    /// `START:STOP:COUNT`, both ends included.
    Linear,
    /// `log:START:STOP:COUNT`, geometric, both ends included.
    Log,
    /// `V1,V2,...` as written.
    List,
}

/// One swept parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    /// The parameter's name.
    pub name: String,
    /// Its index in `ModelInfo::parameters`.
    pub parameter: usize,
    /// The unit annotation of the parameter, if it has one.
    pub unit: Option<String>,
    /// The specification as given after `NAME=`.
    pub spec: String,
    pub spacing: Spacing,
    pub values: Vec<f64>,
}

/// The points of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Points {
    /// The swept parameters, in column order.
    pub names: Vec<String>,
    /// Their indices in `ModelInfo::parameters`.
    pub parameters: Vec<usize>,
    /// The grids (empty for a points file).
    pub axes: Vec<Axis>,
    /// One row of values per point, aligned with `names`.
    pub values: Vec<Vec<f64>>,
}

/// A number of a specification: finite, or an error naming `what`.
fn number(text: &str, what: &str) -> Result<f64, String> {
    let t = text.trim();
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!(
            "{what}: `{t}` is not a finite number (NaN and infinities are not parameter values)"
        )),
        Err(_) => Err(format!("{what}: `{t}` is not a number")),
    }
}

/// Parses `NAME=START:STOP:COUNT`, `NAME=V1,V2,...` or `NAME=log:START:STOP:COUNT`
/// into the name, the spacing and the values.
pub fn parse_grid(spec: &str) -> Result<(String, Spacing, Vec<f64>), String> {
    let form = "expected NAME=START:STOP:COUNT, NAME=V1,V2,... or NAME=log:START:STOP:COUNT";
    let Some((name, rhs)) = spec.split_once('=') else {
        return Err(format!("--grid {spec}: {form}"));
    };
    let (name, rhs) = (name.trim(), rhs.trim());
    if name.is_empty() || rhs.is_empty() {
        return Err(format!("--grid {spec}: {form}"));
    }
    let what = format!("--grid {name}={rhs}");
    let (spacing, range) = match rhs.strip_prefix("log:") {
        Some(r) => (Spacing::Log, Some(r)),
        None if rhs.contains(':') => (Spacing::Linear, Some(rhs)),
        None => (Spacing::List, None),
    };
    let values = match range {
        None => {
            let mut values = Vec::new();
            for item in rhs.split(',') {
                if item.trim().is_empty() {
                    return Err(format!("{what}: an empty value in the list"));
                }
                values.push(number(item, &what)?);
            }
            for w in values.windows(2) {
                if w[1] <= w[0] {
                    return Err(format!(
                        "{what}: list the values in ascending order without repeats ({} follows {})",
                        w[1], w[0]
                    ));
                }
            }
            values
        }
        Some(range) => {
            let parts: Vec<&str> = range.split(':').collect();
            let [start, stop, count] = parts[..] else {
                return Err(format!("{what}: {form}"));
            };
            let (start, stop) = (number(start, &what)?, number(stop, &what)?);
            let count: usize = count.trim().parse().map_err(|_| {
                format!(
                    "{what}: COUNT `{}` is not a whole number of points",
                    count.trim()
                )
            })?;
            if count == 0 {
                return Err(format!("{what}: COUNT is 0; a grid needs at least 1 point"));
            }
            if start > stop {
                return Err(format!(
                    "{what}: START {start} is greater than STOP {stop}; write the range upwards ({name}={stop}:{start}:{count})"
                ));
            }
            if count == 1 && start != stop {
                return Err(format!(
                    "{what}: COUNT 1 cannot include both ends {start} and {stop}; give COUNT >= 2 or the single value ({name}={start})"
                ));
            }
            if count >= 2 && start == stop {
                return Err(format!(
                    "{what}: START = STOP = {start} with COUNT {count} repeats one value; use {name}={start}"
                ));
            }
            if spacing == Spacing::Log && start <= 0.0 {
                return Err(format!("{what}: a log grid needs START > 0, got {start}"));
            }
            spaced(spacing, start, stop, count)
        }
    };
    Ok((name.to_string(), spacing, values))
}

/// `count` values from `start` to `stop`, both exact.
fn spaced(spacing: Spacing, start: f64, stop: f64, count: usize) -> Vec<f64> {
    if count == 1 {
        return vec![start];
    }
    let last = (count - 1) as f64;
    (0..count)
        .map(|i| {
            if i == 0 {
                start
            } else if i == count - 1 {
                stop
            } else {
                let s = i as f64 / last;
                match spacing {
                    Spacing::Log => (start.ln() + (stop.ln() - start.ln()) * s).exp(),
                    _ => start + (stop - start) * s,
                }
            }
        })
        .collect()
}

fn parameter(info: &ModelInfo, name: &str, what: &str) -> Result<usize, String> {
    info.parameter_index(name).ok_or_else(|| {
        let names: Vec<&str> = info.parameters.iter().map(|p| p.name.as_str()).collect();
        format!("{what}: {}", unknown("parameter", name, &names))
    })
}

/// The full-factorial points of `specs`, each checked against `info`; `fixed` are the
/// parameters `--set` already gives (they may not be swept as well).
pub fn from_grids(
    info: &ModelInfo,
    specs: &[String],
    fixed: &[usize],
    max_points: usize,
) -> Result<Points, String> {
    let mut axes: Vec<Axis> = Vec::new();
    let mut errors = Vec::new();
    for spec in specs {
        let (name, spacing, values) = match parse_grid(spec) {
            Ok(g) => g,
            Err(e) => {
                errors.push(e);
                continue;
            }
        };
        let p = match parameter(info, &name, &format!("--grid {spec}")) {
            Ok(p) => p,
            Err(e) => {
                errors.push(e);
                continue;
            }
        };
        if fixed.contains(&p) {
            errors.push(format!(
                "--grid {spec}: `{name}` is also given by --set; drop one of them"
            ));
        }
        if axes.iter().any(|a| a.parameter == p) {
            errors.push(format!(
                "--grid {spec}: `{name}` has a grid already; give each parameter one --grid"
            ));
        }
        let spec_text = spec
            .split_once('=')
            .map_or("", |(_, r)| r)
            .trim()
            .to_string();
        axes.push(Axis {
            name,
            parameter: p,
            unit: info.parameters[p].unit.clone(),
            spec: spec_text,
            spacing,
            values,
        });
    }
    if !errors.is_empty() {
        return Err(errors.join("\n"));
    }
    if axes.is_empty() {
        return Err(
            "nothing to sweep: give at least one --grid NAME=SPEC or --points FILE.csv".into(),
        );
    }
    let total = axes
        .iter()
        .try_fold(1usize, |n, a| n.checked_mul(a.values.len()));
    match total {
        Some(n) if n <= max_points => {}
        _ => {
            let asked = axes
                .iter()
                .map(|a| a.values.len().to_string())
                .collect::<Vec<_>>()
                .join(" x ");
            let product: f64 = axes.iter().map(|a| a.values.len() as f64).product();
            return Err(format!(
                "the grids ask for {asked} = {product} points, more than the maximum of {max_points}; \
                 use coarser grids or raise --max-points"
            ));
        }
    }
    let n = total.unwrap_or(0);
    let mut values = Vec::with_capacity(n);
    for i in 0..n {
        let mut row = vec![0.0; axes.len()];
        let mut rest = i;
        for (d, a) in axes.iter().enumerate().rev() {
            row[d] = a.values[rest % a.values.len()];
            rest /= a.values.len();
        }
        values.push(row);
    }
    Ok(Points {
        names: axes.iter().map(|a| a.name.clone()).collect(),
        parameters: axes.iter().map(|a| a.parameter).collect(),
        axes,
        values,
    })
}

/// The points of a CSV file: a header of parameter names, one row per point.
pub fn from_file(
    info: &ModelInfo,
    path: &Path,
    fixed: &[usize],
    max_points: usize,
) -> Result<Points, String> {
    let file = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("--points {file}: cannot read it: {e}"))?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header = reader
        .headers()
        .map_err(|e| format!("--points {file}: {e}"))?
        .clone();
    let mut names = Vec::new();
    let mut parameters = Vec::new();
    let mut errors = Vec::new();
    for (c, name) in header.iter().enumerate() {
        let what = format!("--points {file}, line 1, column {}", c + 1);
        if name.is_empty() {
            errors.push(format!(
                "{what}: the column has no name; the header must name a parameter in every column"
            ));
            continue;
        }
        match parameter(info, name, &what) {
            Ok(p) if parameters.contains(&p) => {
                errors.push(format!("{what}: column `{name}` appears twice"))
            }
            Ok(p) if fixed.contains(&p) => errors.push(format!(
                "{what}: `{name}` is also given by --set; drop one of them"
            )),
            Ok(p) => {
                names.push(name.to_string());
                parameters.push(p);
            }
            Err(e) => errors.push(e),
        }
    }
    if !errors.is_empty() {
        return Err(errors.join("\n"));
    }
    if names.is_empty() {
        return Err(format!(
            "--points {file}: the header names no parameter; the first line lists the swept parameters"
        ));
    }
    let mut values = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| format!("--points {file}: {e}"))?;
        let line = record.position().map_or(0, |p| p.line());
        if record.iter().all(|f| f.is_empty()) {
            continue;
        }
        if record.len() != names.len() {
            let missing = names
                .get(record.len())
                .map_or(String::new(), |n| format!(" (no value for column `{n}`)"));
            return Err(format!(
                "--points {file}, line {line}: {} values for {} columns{missing}; every row needs one value per column",
                record.len(),
                names.len()
            ));
        }
        let mut row = Vec::with_capacity(names.len());
        for (c, field) in record.iter().enumerate() {
            if field.is_empty() {
                return Err(format!(
                    "--points {file}, line {line}: no value for column `{}`",
                    names[c]
                ));
            }
            row.push(number(
                field,
                &format!("--points {file}, line {line}, column `{}`", names[c]),
            )?);
        }
        values.push(row);
        if values.len() > max_points {
            return Err(format!(
                "--points {file}: more than the maximum of {max_points} points; split the file or raise --max-points"
            ));
        }
    }
    if values.is_empty() {
        return Err(format!(
            "--points {file}: the file has no points, only a header"
        ));
    }
    Ok(Points {
        names,
        parameters,
        axes: Vec::new(),
        values,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_and_log_grids_include_both_ends() {
        let (n, s, v) = parse_grid("omega=1:12:22").unwrap();
        assert_eq!((n.as_str(), s), ("omega", Spacing::Linear));
        assert_eq!(v.len(), 22);
        assert_eq!((v[0], v[21]), (1.0, 12.0));
        // Evenly spaced: (12 - 1) / 21 apart.
        for w in v.windows(2) {
            assert!((w[1] - w[0] - 11.0 / 21.0).abs() < 1e-12);
        }
        let (_, s, v) = parse_grid("m_L=log:0.1:1000:5").unwrap();
        assert_eq!(s, Spacing::Log);
        assert_eq!(v[0], 0.1);
        assert_eq!(v[4], 1000.0);
        for (i, x) in v.iter().enumerate() {
            let expected = 10f64.powi(i as i32 - 1);
            assert!((x / expected - 1.0).abs() < 1e-12, "{x} vs {expected}");
        }
        let (_, s, v) = parse_grid("A = 0.001, 0.005,0.01").unwrap();
        assert_eq!((s, v), (Spacing::List, vec![0.001, 0.005, 0.01]));
        assert_eq!(parse_grid("x=2:2:1").unwrap().2, vec![2.0]);
    }

    #[test]
    fn bad_grids_say_what_is_wrong() {
        let err = |s: &str| parse_grid(s).unwrap_err();
        assert!(err("omega=1:12:0").contains("COUNT is 0"));
        assert!(err("omega=12:1:5").contains("START 12 is greater than STOP 1"));
        assert!(err("omega=1:NaN:5").contains("not a finite number"));
        assert!(err("omega=1,inf").contains("not a finite number"));
        assert!(err("omega=1:2:x").contains("whole number"));
        assert!(err("omega").contains("expected NAME="));
        assert!(err("omega=1:2").contains("expected NAME="));
        assert!(err("omega=log:0:1:3").contains("START > 0"));
        assert!(err("omega=3,2").contains("ascending"));
        assert!(err("omega=1:2:1").contains("COUNT 1"));
    }
}
