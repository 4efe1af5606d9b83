//! `bgc plot RESULTS.csv [--columns NAMES] [--x COLUMN] -o FILE.svg|FILE.png`: draws
//! columns of an existing CSV result (what `bgc simulate` writes) against its first
//! column, as `bgc simulate --plot` does, as SVG or PNG by the output's extension.
//!
//! A header `x_body [m]` names the column `x_body` with the unit `m`; columns of one
//! unit share a panel with a legend, different units get stacked panels (see
//! [`bgc_runtime::plot`]). Exit codes: 0 drawn; 1 the file cannot be read or a cell is
//! not a number (file, line and column in the message) or the plot cannot be written; 2
//! bad arguments (an unknown column lists the columns and suggests the closest; an
//! output that is neither `.svg` nor `.png`).

use std::path::PathBuf;
use std::process::ExitCode;

use bgc_runtime::plot::{split_unit, write_time_plot, Series};
use bgc_runtime::suggest::closest;

use super::fit::Table;

#[derive(clap::Args)]
pub struct Args {
    /// The CSV result: a header line, then one row per sample.
    pub file: PathBuf,
    /// Columns to draw, e.g. `--columns body.p,x_body` (default: all but the x column).
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    pub columns: Vec<String>,
    /// The column along the horizontal axis (default: the first, `time`).
    #[arg(long, value_name = "COLUMN")]
    pub x: Option<String>,
    /// The plot's title (default: the file's name).
    #[arg(long)]
    pub title: Option<String>,
    /// The plot to write: SVG or PNG, by the extension (`.svg`, `.png`).
    #[arg(short = 'o', long = "output", value_name = "FILE.svg|FILE.png")]
    pub output: PathBuf,
}

pub fn run(args: Args) -> ExitCode {
    if let Err(e) = bgc_runtime::plot::check_plot_path(&args.output) {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let table = match Table::read(&args.file) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    match draw(&table, &args) {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, e)) => {
            for line in e.lines() {
                eprintln!("error: {line}");
            }
            ExitCode::from(code)
        }
    }
}

/// The column a name picks: the header as written, or its name without the unit.
fn find(table: &Table, name: &str) -> Result<usize, String> {
    let name = name.trim();
    if let Some(i) = table
        .header
        .iter()
        .position(|h| h == name || split_unit(h).0 == name)
    {
        return Ok(i);
    }
    let names: Vec<String> = table.header.iter().map(|h| split_unit(h).0).collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut m = format!("{}: no column `{name}`", table.path.display());
    if let Some(s) = closest(name, names.iter().copied()) {
        m.push_str(&format!(" (did you mean `{s}`?)"));
    }
    m.push_str(&format!("; the columns are: {}", names.join(", ")));
    Err(m)
}

fn series(table: &Table, c: usize) -> Result<Series, String> {
    let (name, unit) = split_unit(&table.header[c]);
    Ok(Series {
        name,
        unit,
        values: table.numbers(c)?,
    })
}

fn draw(table: &Table, args: &Args) -> Result<(), (u8, String)> {
    if table.header.len() < 2 {
        return Err((
            1,
            format!(
                "{}: needs at least two columns (the x column and one to draw), found {}",
                table.path.display(),
                table.header.len()
            ),
        ));
    }
    if table.rows.is_empty() {
        return Err((1, format!("{}: no rows to draw", table.path.display())));
    }
    let x = match &args.x {
        Some(name) => find(table, name).map_err(|e| (2, e))?,
        None => 0,
    };
    let mut wanted = Vec::new();
    let mut errors = Vec::new();
    for name in args.columns.iter().filter(|n| !n.trim().is_empty()) {
        match find(table, name) {
            Ok(c) if c == x => {}
            Ok(c) => wanted.push(c),
            Err(e) => errors.push(e),
        }
    }
    if !errors.is_empty() {
        return Err((2, errors.join("\n")));
    }
    if args.columns.is_empty() {
        wanted = (0..table.header.len()).filter(|&c| c != x).collect();
    }
    let time = series(table, x).map_err(|e| (1, e))?;
    let drawn = wanted
        .iter()
        .map(|&c| series(table, c))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| (1, e))?;
    let title = args.title.clone().unwrap_or_else(|| {
        args.file
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned())
    });
    write_time_plot(&args.output, &title, &time, &drawn).map_err(|e| (1, e))
}
