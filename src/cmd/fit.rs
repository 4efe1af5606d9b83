//! `bgc fit POINTS.csv --response COLUMN --model linear|interaction|quadratic`: a
//! least-squares response surface over the points of a CSV (a design with its
//! responses, a sweep's output, a zone search's points).
//!
//! The factors are the columns named by `--factors`, else every column `NAME` that has
//! a `NAME.coded` partner (what `bgc design` writes). Their coding (-1 and +1 in
//! natural units) is, in this order: `--range NAME=LO:HI`, the `.coded` column (the
//! exact linear map between the two columns), the smallest and largest value in the
//! data. The report (standard output) gives the coefficients in coded and natural
//! units, R², adjusted and predicted R² (PRESS), the ANOVA table with lack of fit when
//! points are replicated and, with `--threshold`, the fitted surface's contour at the
//! threshold: polylines for two factors, points where it crosses a lattice's edges
//! otherwise (`--contour FILE` writes them as CSV: `line`, then the factors).
//!
//! Exit codes: 0 fitted; 1 the file cannot be read or holds no usable numbers (the
//! message gives file, line and column); 2 bad arguments (unknown column, with the
//! valid ones; fewer points than coefficients; ...).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use bgc_runtime::doe::contour;
use bgc_runtime::doe::fit::{self, Fit, SurfaceModel};
use bgc_runtime::doe::Factor;
use bgc_runtime::suggest::closest;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ModelArg {
    Linear,
    Interaction,
    Quadratic,
}

impl From<ModelArg> for SurfaceModel {
    fn from(m: ModelArg) -> Self {
        match m {
            ModelArg::Linear => SurfaceModel::Linear,
            ModelArg::Interaction => SurfaceModel::Interaction,
            ModelArg::Quadratic => SurfaceModel::Quadratic,
        }
    }
}

#[derive(clap::Args)]
pub struct Args {
    /// CSV with a header line: factor columns and the response column.
    pub points: PathBuf,
    /// The column to fit.
    #[arg(long)]
    pub response: String,
    /// The polynomial.
    #[arg(long, value_enum, default_value_t = ModelArg::Quadratic)]
    pub model: ModelArg,
    /// Factor columns, e.g. `--factors m_L,omega` (default: the columns with a
    /// `NAME.coded` partner).
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    pub factors: Vec<String>,
    /// The coding of a factor: -1 at LO, +1 at HI (repeatable).
    #[arg(long = "range", value_name = "NAME=LO:HI")]
    pub ranges: Vec<String>,
    /// Draw the fitted surface's contour at this value.
    #[arg(long)]
    pub threshold: Option<f64>,
    /// Write the contour as CSV (needs --threshold).
    #[arg(long, value_name = "FILE", requires = "threshold")]
    pub contour: Option<PathBuf>,
}

/// A CSV file read as text: the header and the records with their line numbers.
pub struct Table {
    pub path: PathBuf,
    pub header: Vec<String>,
    pub rows: Vec<(u64, Vec<String>)>,
}

impl Table {
    pub fn read(path: &Path) -> Result<Table, String> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_path(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let header: Vec<String> = reader
            .headers()
            .map_err(|e| format!("{}: {e}", path.display()))?
            .iter()
            .map(str::to_string)
            .collect();
        let mut rows = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| format!("{}: {e}", path.display()))?;
            let line = record.position().map_or(0, |p| p.line());
            rows.push((line, record.iter().map(str::to_string).collect()));
        }
        Ok(Table {
            path: path.to_path_buf(),
            header,
            rows,
        })
    }

    /// The index of a column, or an error listing the columns.
    pub fn column(&self, name: &str, what: &str) -> Result<usize, String> {
        self.header.iter().position(|h| h == name).ok_or_else(|| {
            let names: Vec<&str> = self.header.iter().map(String::as_str).collect();
            let mut m = format!("{}: no {what} column `{name}`", self.path.display());
            if let Some(s) = closest(name, names.iter().copied()) {
                let _ = write!(m, " (did you mean `{s}`?)");
            }
            let _ = write!(m, "; the columns are: {}", names.join(", "));
            m
        })
    }

    /// The numbers of a column; an empty or non-numeric cell is an error with file,
    /// line and column.
    pub fn numbers(&self, c: usize) -> Result<Vec<f64>, String> {
        self.rows
            .iter()
            .map(|(line, row)| {
                let cell = row.get(c).map_or("", String::as_str);
                cell.parse::<f64>().map_err(|_| {
                    format!(
                        "{}:{line}: column `{}`: `{cell}` is not a number",
                        self.path.display(),
                        self.header[c]
                    )
                })
            })
            .collect()
    }
}

pub fn run(args: Args) -> ExitCode {
    let table = match Table::read(&args.points) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    match fit_table(&table, &args) {
        Ok((fit, report, contour_csv)) => {
            let _ = fit;
            if let (Some(path), Some(text)) = (&args.contour, contour_csv) {
                let code = super::write_text(Some(path), &text);
                if code != ExitCode::SUCCESS {
                    return code;
                }
            }
            super::write_text(None, &report)
        }
        Err((code, e)) => {
            for line in e.lines() {
                eprintln!("error: {line}");
            }
            ExitCode::from(code)
        }
    }
}

type Failure = (u8, String);

fn fit_table(table: &Table, args: &Args) -> Result<(Fit, String, Option<String>), Failure> {
    let usage = |e: String| (2u8, e);
    let data = |e: String| (1u8, e);
    let response = table.column(&args.response, "response").map_err(usage)?;
    let names: Vec<String> = if args.factors.is_empty() {
        let coded: Vec<String> = table
            .header
            .iter()
            .filter(|h| table.header.contains(&format!("{h}.coded")))
            .cloned()
            .collect();
        if coded.is_empty() {
            return Err(usage(format!(
                "{}: name the factor columns with --factors (no column has a `NAME.coded` partner)",
                table.path.display()
            )));
        }
        coded
    } else {
        args.factors.iter().map(|f| f.trim().to_string()).collect()
    };
    if names.contains(&args.response) {
        return Err(usage(format!(
            "`{}` is both a factor and the response",
            args.response
        )));
    }
    let given: Vec<Factor> = args
        .ranges
        .iter()
        .map(|r| Factor::parse(r))
        .collect::<Result<_, _>>()
        .map_err(usage)?;
    if let Some(g) = given.iter().find(|g| !names.contains(&g.name)) {
        return Err(usage(format!(
            "--range {}: not one of the factors ({})",
            g.name,
            names.join(", ")
        )));
    }
    let mut columns = Vec::new();
    let mut factors = Vec::new();
    for name in &names {
        let c = table.column(name, "factor").map_err(usage)?;
        let values = table.numbers(c).map_err(data)?;
        let coding = if let Some(g) = given.iter().find(|g| &g.name == name) {
            g.clone()
        } else if let Ok(cc) = table.column(&format!("{name}.coded"), "coded") {
            let coded = table.numbers(cc).map_err(data)?;
            coding_from_columns(name, &values, &coded)
                .map_err(|e| data(format!("{}: {e}", table.path.display())))?
        } else {
            let lo = values.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            Factor::new(name, lo, hi)
                .map_err(|e| usage(format!("{}: factor `{name}`: {e}", table.path.display())))?
        };
        factors.push(coding);
        columns.push(values);
    }
    let y = table.numbers(response).map_err(data)?;
    let points: Vec<Vec<f64>> = (0..y.len())
        .map(|r| columns.iter().map(|c| c[r]).collect())
        .collect();
    let fit = fit::fit(&factors, &points, &y, args.model.into())
        .map_err(|e| usage(format!("{}: {e}", table.path.display())))?;
    let mut report = render(&fit, &args.response, table);
    let mut contour_csv = None;
    if let Some(level) = args.threshold {
        if !level.is_finite() {
            return Err(usage(format!("--threshold {level} is not a finite number")));
        }
        let (text, csv) = contour_report(&fit, level);
        report.push_str(&text);
        contour_csv = Some(csv);
    }
    Ok((fit, report, contour_csv))
}

/// The coding of a factor from its natural and coded columns: the line through
/// the two points farthest apart in coded units, checked on every row.
fn coding_from_columns(name: &str, natural: &[f64], coded: &[f64]) -> Result<Factor, String> {
    let (imin, imax) = (0..coded.len()).fold((0, 0), |(a, b), i| {
        (
            if coded[i] < coded[a] { i } else { a },
            if coded[i] > coded[b] { i } else { b },
        )
    });
    if coded.is_empty() || coded[imax] <= coded[imin] {
        return Err(format!("`{name}.coded` takes a single value: no coding can be read from it; give --range {name}=LO:HI"));
    }
    // Rows at exactly -1 and +1 give the range without rounding.
    let at = |level: f64| coded.iter().position(|c| *c == level).map(|i| natural[i]);
    let (low, high) = match (at(-1.0), at(1.0)) {
        (Some(lo), Some(hi)) => (lo, hi),
        _ => {
            let slope = (natural[imax] - natural[imin]) / (coded[imax] - coded[imin]);
            let centre = natural[imin] - slope * coded[imin];
            (centre - slope, centre + slope)
        }
    };
    let slope = 0.5 * (high - low);
    let f = Factor::new(name, low, high)
        .map_err(|e| format!("the coding of `{name}` read from `{name}.coded`: {e}"))?;
    let scale = natural
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(slope.abs());
    for (n, c) in natural.iter().zip(coded) {
        if (f.natural(*c) - n).abs() > 1e-9 * scale {
            return Err(format!(
                "`{name}` and `{name}.coded` are not one linear coding ({n} at coded {c}); give --range {name}=LO:HI"
            ));
        }
    }
    Ok(f)
}

fn number(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.6}"))
}

/// The text report.
pub fn render(fit: &Fit, response: &str, table: &Table) -> String {
    let names: Vec<&str> = fit.factors.iter().map(|f| f.name.as_str()).collect();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} surface of `{response}` from {} ({} points, {} distinct)",
        fit.model.name(),
        table.path.display(),
        fit.points,
        fit.distinct_points
    );
    let _ = writeln!(s, "\ncoding (coded -1 .. +1):");
    for f in &fit.factors {
        let _ = writeln!(s, "  {} = {} .. {}", f.name, f.low, f.high);
    }
    let _ = writeln!(s, "\n{:<28} {:>16} {:>16}", "term", "coded", "natural");
    for (t, (c, n)) in fit.terms.iter().zip(fit.coded.iter().zip(&fit.natural)) {
        let _ = writeln!(
            s,
            "{:<28} {:>16.8e} {:>16.8e}",
            fit::term_name(t, &names),
            c,
            n
        );
    }
    let _ = writeln!(s, "\nR²            {}", number(fit.r_squared));
    let _ = writeln!(s, "adjusted R²   {}", number(fit.adjusted_r_squared));
    let _ = writeln!(s, "predicted R²  {}", number(fit.predicted_r_squared));
    let _ = writeln!(
        s,
        "PRESS         {}",
        fit.press.map_or("-".into(), |p| format!("{p:.6e}"))
    );
    let _ = writeln!(
        s,
        "\n{:<12} {:>4} {:>16} {:>16} {:>12} {:>10}",
        "source", "df", "sum of squares", "mean square", "F", "p"
    );
    for r in &fit.anova {
        let _ = writeln!(
            s,
            "{:<12} {:>4} {:>16.8e} {:>16} {:>12} {:>10}",
            r.source,
            r.df,
            r.sum_of_squares,
            r.mean_square.map_or("-".into(), |v| format!("{v:.8e}")),
            r.f.map_or("-".into(), |v| format!("{v:.4}")),
            r.p_value.map_or("-".into(), |v| format!("{v:.4}"))
        );
    }
    if !fit.anova.iter().any(|r| r.source == "lack of fit") {
        let _ = writeln!(
            s,
            "(no lack-of-fit test: no replicated points beyond the model's coefficients)"
        );
    }
    s
}

/// Nodes per factor of the lattice the contour is drawn on.
fn contour_nodes(k: usize) -> usize {
    match k {
        1 => 1001,
        2 => 201,
        3 => 31,
        4 => 13,
        _ => 7,
    }
}

/// The contour of the fitted surface at `level` over the coding box: a text section
/// and the CSV (`line` then the factors; `line` numbers the polylines in 2-D, 0 for
/// crossing points otherwise).
pub fn contour_report(fit: &Fit, level: f64) -> (String, String) {
    let k = fit.factors.len();
    let per = contour_nodes(k);
    let to_natural = |p: &[f64]| -> Vec<f64> {
        p.iter()
            .zip(&fit.factors)
            .map(|(i, f)| f.natural(2.0 * i / (per - 1) as f64 - 1.0))
            .collect()
    };
    let mut text = String::new();
    let mut csv = String::from("line");
    for f in &fit.factors {
        csv.push(',');
        csv.push_str(&csv_field(&f.name));
    }
    csv.push('\n');
    if k == 2 {
        let values: Vec<Vec<f64>> = (0..per)
            .map(|i| {
                (0..per)
                    .map(|j| fit.predict(&to_natural(&[i as f64, j as f64])))
                    .collect()
            })
            .collect();
        let lines = contour::grid_level_lines(&values, level);
        let _ = writeln!(
            text,
            "\ncontour at {level}: {} polyline{} over the coding box",
            lines.len(),
            if lines.len() == 1 { "" } else { "s" }
        );
        for (n, l) in lines.iter().enumerate() {
            let a = to_natural(&l[0]);
            let b = to_natural(&l[l.len() - 1]);
            let _ = writeln!(
                text,
                "  line {}: {} points from ({}, {}) to ({}, {})",
                n + 1,
                l.len(),
                a[0],
                a[1],
                b[0],
                b[1]
            );
            for p in l {
                let x = to_natural(p);
                let _ = writeln!(csv, "{},{},{}", n + 1, x[0], x[1]);
            }
        }
    } else {
        let nodes: std::collections::HashMap<Vec<i64>, f64> = lattice(k, per)
            .into_iter()
            .map(|n| {
                let f: Vec<f64> = n.iter().map(|&i| i as f64).collect();
                let v = fit.predict(&to_natural(&f));
                (n, v)
            })
            .collect();
        let points = contour::edge_crossings(&nodes, level);
        let _ = writeln!(
            text,
            "\ncontour at {level}: {} points where it crosses a {per}^{k} lattice over the coding box",
            points.len()
        );
        for p in &points {
            let x = to_natural(p);
            let cells: Vec<String> = x.iter().map(|v| v.to_string()).collect();
            let _ = writeln!(csv, "0,{}", cells.join(","));
        }
    }
    (text, csv)
}

fn lattice(k: usize, per: usize) -> Vec<Vec<i64>> {
    (0..per.pow(k as u32))
        .map(|mut r| {
            (0..k)
                .map(|_| {
                    let d = (r % per) as i64;
                    r /= per;
                    d
                })
                .collect()
        })
        .collect()
}

/// A CSV field, quoted when it needs to be.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
