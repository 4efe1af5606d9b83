//! Plots as SVG or PNG, chosen by the file name's extension: outputs against time, the
//! activity of the top bonds and the relative activity of each group's boundary bonds.
//!
//! Guarantees:
//! - Every axis carries a name, with the unit in brackets where it is known
//!   (`x_body [m]`).
//! - Several series against time: series of one unit share a panel with a legend; series
//!   of different units go in stacked panels, one per unit, with the time axis below
//!   each (series without a unit share a panel when their magnitudes are within a
//!   factor of 10). Each series is one `<polyline>` (or several where it has non-finite values:
//!   the line breaks there instead of jumping).
//! - SVG and PNG are drawn by the same code (generic over plotters' `DrawingBackend`),
//!   so both hold the same panels, axes, labels and legends. PNG is plotters' bitmap
//!   backend, encoded as 8-bit RGB by the `png` crate; its text is drawn with DejaVu Sans,
//!   built into the runtime (`runtime/assets/`, licence beside it), so no system font
//!   library is needed. Every plot, SVG too, measures its text with that font.
//! - Names from a model or a CSV header become SVG text only escaped (plotters escapes
//!   `<`, `>`, `&`, `"`); control and bidirectional-override characters, which XML
//!   cannot hold or which would reorder the text a reader sees, are written as `\u{..}`.
//! - A file name ending in anything but `.svg` or `.png` is refused with a message
//!   naming both ([`check_plot_path`]).

use std::error::Error;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::activity::ActivityReport;

/// The `--plot FILE.svg|FILE.png` option of `simulate` and `activity`.
#[derive(clap::Args, Clone, Debug, Default, PartialEq)]
pub struct PlotArg {
    /// Also draw the result, as SVG or PNG by the file name's extension: the columns
    /// against time (`simulate`), or the activity of the top bonds and each group's RA
    /// against the threshold (`activity`).
    #[arg(long = "plot", value_name = "FILE.svg|FILE.png")]
    pub plot: Option<PathBuf>,
}

impl PlotArg {
    /// The command-line words that parse back to this option.
    pub fn to_args(&self) -> Vec<std::ffi::OsString> {
        match &self.plot {
            Some(p) => vec!["--plot".into(), p.clone().into_os_string()],
            None => Vec::new(),
        }
    }
}

/// One curve: its name, its unit if known, one value per time.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub unit: Option<String>,
    pub values: Vec<f64>,
}

/// `name [unit]`, or the name alone.
pub fn axis_label(name: &str, unit: Option<&str>) -> String {
    match unit {
        Some(u) if !u.trim().is_empty() => format!("{} [{}]", safe_text(name), safe_text(u)),
        _ => safe_text(name),
    }
}

pub use crate::text::split_unit;

/// The text with control and bidirectional-formatting characters written as
/// `\u{XXXX}`: XML cannot hold the first, and the second would show the reader text
/// in another order than it is.
pub fn safe_text(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_control() || is_bidi_control(c) {
            out.push_str(&format!("\\u{{{:04x}}}", c as u32));
        } else {
            out.push(c);
        }
    }
    out
}

pub use crate::text::is_bidi_control;

/// The file formats a plot is written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlotFormat {
    Svg,
    Png,
}

/// The format a plot file name asks for by its extension (`.svg`, `.png`, in any case),
/// or a message naming both.
pub fn check_plot_path(path: &Path) -> Result<PlotFormat, String> {
    let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if extension.eq_ignore_ascii_case("svg") {
        Ok(PlotFormat::Svg)
    } else if extension.eq_ignore_ascii_case("png") {
        Ok(PlotFormat::Png)
    } else {
        Err(format!(
            "{}: plots are written as SVG or PNG, chosen by the extension; give a file \
             name ending in .svg or .png",
            path.display()
        ))
    }
}

/// DejaVu Sans, the font of every plot's text (licence: `runtime/assets/DejaVuSans-LICENSE.txt`).
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Registers the built-in font as plotters' `sans-serif`, once per process. plotters
/// measures text with it for every backend (legend boxes, label areas) and draws it
/// for the bitmap one, so this runs before any plot, the sweep's maps included.
pub(crate) fn register_fonts() -> Result<(), String> {
    static REGISTERED: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
                .map_err(|_| "the built-in font DejaVu Sans does not parse".to_string())
        })
        .clone()
}

/// A picture drawn the same way on any plotters backend.
trait Figure {
    /// Width and height in pixels.
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), Box<dyn Error>>
    where
        DB::ErrorType: 'static;
}

/// Draws `figure` into `path` in `format`.
fn render(path: &Path, format: PlotFormat, figure: &impl Figure) -> Result<(), Box<dyn Error>> {
    register_fonts()?;
    let (width, height) = figure.size();
    match format {
        PlotFormat::Svg => {
            let root = SVGBackend::new(path, (width, height)).into_drawing_area();
            figure.draw(&root)?;
            root.present()?;
        }
        PlotFormat::Png => write_png(path, (width, height), &bitmap(figure)?)?,
    }
    Ok(())
}

/// The figure drawn into 8-bit RGB pixels, row by row from the top.
fn bitmap(figure: &impl Figure) -> Result<Vec<u8>, Box<dyn Error>> {
    register_fonts()?;
    let (width, height) = figure.size();
    let mut rgb = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        figure.draw(&root)?;
        root.present()?;
    }
    Ok(rgb)
}

/// Writes 8-bit RGB pixels, row by row from the top, as a PNG file.
fn write_png(path: &Path, (width, height): (u32, u32), rgb: &[u8]) -> Result<(), Box<dyn Error>> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut encoder = png::Encoder::new(file, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(())
}

/// The colours of successive series (colour-blind safe, Okabe-Ito).
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// The range of the finite values, widened when it is a single value.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (-1.0, 1.0);
    }
    if hi - lo <= f64::EPSILON * hi.abs().max(lo.abs()) {
        let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        return (lo - pad, hi + pad);
    }
    let pad = (hi - lo) * 0.05;
    (lo - pad, hi + pad)
}

/// The runs of consecutive finite points: one polyline each.
fn segments(time: &[f64], values: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut current = Vec::new();
    for (t, v) in time.iter().zip(values) {
        if t.is_finite() && v.is_finite() {
            current.push((*t, *v));
        } else if !current.is_empty() {
            out.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// Series grouped by unit, in the order their units first appear. Series without a
/// unit share a panel only when their largest magnitudes are within a factor of 10 of
/// the panel's first series, so that a force of 3000 does not flatten a momentum of 0.1.
fn panels(series: &[Series]) -> Vec<(Option<&str>, Vec<usize>)> {
    let magnitude = |s: &Series| {
        s.values
            .iter()
            .filter(|v| v.is_finite())
            .fold(0.0f64, |m, v| m.max(v.abs()))
    };
    let comparable = |a: f64, b: f64| {
        let (lo, hi) = (a.min(b), a.max(b));
        hi == 0.0 || lo * 10.0 >= hi
    };
    let mut out: Vec<(Option<&str>, Vec<usize>)> = Vec::new();
    for (i, s) in series.iter().enumerate() {
        let unit = s.unit.as_deref();
        let m = magnitude(s);
        let joins = out.iter_mut().find(|(u, members)| {
            *u == unit && (unit.is_some() || comparable(magnitude(&series[members[0]]), m))
        });
        match joins {
            Some((_, members)) => members.push(i),
            None => out.push((unit, vec![i])),
        }
    }
    out
}

/// Writes `series` against `time` to `path` (SVG or PNG by its extension), titled
/// `title`.
pub fn write_time_plot(
    path: &Path,
    title: &str,
    time: &Series,
    series: &[Series],
) -> Result<(), String> {
    let format = check_plot_path(path)?;
    if series.is_empty() {
        return Err(format!("{}: nothing to plot (no columns)", path.display()));
    }
    if let Some(s) = series.iter().find(|s| s.values.len() != time.values.len()) {
        return Err(format!(
            "{}: the column `{}` has {} values for {} times",
            path.display(),
            s.name,
            s.values.len(),
            time.values.len()
        ));
    }
    let plot = TimePlot {
        title,
        time,
        series,
        groups: panels(series),
    };
    render(path, format, &plot)
        .map_err(|e| format!("{}: cannot draw the plot: {e}", path.display()))
}

/// Series against time, one panel per group of [`panels`].
struct TimePlot<'a> {
    title: &'a str,
    time: &'a Series,
    series: &'a [Series],
    groups: Vec<(Option<&'a str>, Vec<usize>)>,
}

impl Figure for TimePlot<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 120 + 320 * self.groups.len() as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), Box<dyn Error>>
    where
        DB::ErrorType: 'static,
    {
        let TimePlot {
            title,
            time,
            series,
            ref groups,
        } = *self;
        root.fill(&WHITE)?;
        let root = root.titled(&safe_text(title), ("sans-serif", 20))?;
        let areas = root.split_evenly((groups.len(), 1));
        let (t0, t1) = range(time.values.iter().copied());
        let (t0, t1) = match (time.values.first(), time.values.last()) {
            (Some(a), Some(b)) if a.is_finite() && b.is_finite() && b > a => (*a, *b),
            _ => (t0, t1),
        };
        let time_label = axis_label(&time.name, time.unit.as_deref());
        for ((unit, members), area) in groups.iter().zip(&areas) {
            let (lo, hi) = range(
                members
                    .iter()
                    .flat_map(|&i| series[i].values.iter().copied()),
            );
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(80)
                .build_cartesian_2d(t0..t1, lo..hi)?;
            let names: Vec<&str> = members.iter().map(|&i| series[i].name.as_str()).collect();
            let joined = names.join(", ");
            let y_name = if joined.chars().count() <= 40 {
                joined
            } else {
                "value".to_string()
            };
            chart
                .configure_mesh()
                .light_line_style(RGBColor(235, 235, 235))
                .x_desc(time_label.clone())
                .y_desc(axis_label(&y_name, *unit))
                .x_label_formatter(&|v| short(*v))
                .y_label_formatter(&|v| short(*v))
                .draw()?;
            for &i in members {
                let s = &series[i];
                let c = colour(i);
                let mut first = true;
                for segment in segments(&time.values, &s.values) {
                    let drawn = chart.draw_series(std::iter::once(PathElement::new(
                        segment,
                        c.stroke_width(2),
                    )))?;
                    if first {
                        drawn.label(safe_text(&s.name)).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                        });
                        first = false;
                    }
                }
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()?;
        }
        Ok(())
    }
}

/// How many bonds the activity plot shows, most active first.
pub const TOP_BONDS: usize = 15;

/// Writes the activity plot of `report` to `path` (SVG or PNG by its extension): the
/// activity of the [`TOP_BONDS`] most active bonds, then for each group (groups with
/// the same members once) the RA of its boundary bonds at their outside junctions
/// against the threshold, as horizontal bars with their values written beside them.
pub fn write_activity_plot(path: &Path, report: &ActivityReport) -> Result<(), String> {
    let format = check_plot_path(path)?;
    let plot = ActivityPlot {
        model: &report.model,
        charts: activity_charts(report),
    };
    render(path, format, &plot)
        .map_err(|e| format!("{}: cannot draw the plot: {e}", path.display()))
}

/// One bar chart: `(label, value)` bars.
struct Bars {
    title: String,
    axis: String,
    bars: Vec<(String, f64)>,
    /// The vertical threshold line, for RA.
    threshold: Option<f64>,
    /// The bar axis ends at 1 at least (RA).
    at_least_one: bool,
}

/// The groups to draw: one of each set with the same members, named with the others.
fn distinct_groups(report: &ActivityReport) -> Vec<(String, &crate::activity::GroupActivity)> {
    let mut shown: Vec<(String, &crate::activity::GroupActivity)> = Vec::new();
    for g in &report.groups {
        let duplicate = shown.iter().any(|(_, s)| g.same_as.contains(&s.group));
        if duplicate {
            continue;
        }
        let mut name = g.group.clone();
        for other in &g.same_as {
            name.push_str(&format!(" = {other}"));
        }
        shown.push((name, g));
    }
    shown
}

fn activity_charts(report: &ActivityReport) -> Vec<Bars> {
    let mut charts = Vec::new();
    let mut bonds: Vec<&crate::activity::BondActivity> = report.bonds.iter().collect();
    bonds.sort_by_key(|b| b.rank);
    charts.push(Bars {
        title: format!(
            "activity of the {} most active bonds, t in [{}, {}]",
            bonds.len().min(TOP_BONDS),
            short(report.t_from),
            short(report.t_to)
        ),
        axis: "activity: integral of |e f| dt".to_string(),
        bars: bonds
            .iter()
            .take(TOP_BONDS)
            .map(|b| (b.name.clone(), b.activity))
            .collect(),
        threshold: None,
        at_least_one: false,
    });
    for (name, g) in distinct_groups(report) {
        let verdict = match g.below_threshold {
            Some(true) => "negligible",
            Some(false) => "not negligible",
            None => "no boundary bond measured",
        };
        charts.push(Bars {
            title: format!("group `{name}`: RA of its boundary bonds ({verdict})"),
            axis: format!("relative activity (threshold {})", report.threshold),
            bars: g
                .boundary
                .iter()
                .map(|end| (format!("{} at {}", end.bond, end.junction), end.ra))
                .collect(),
            threshold: Some(report.threshold),
            at_least_one: true,
        });
    }
    charts
}

/// Pixels per bar, and around a chart.
const BAR_ROW: u32 = 24;
const CHART_FRAME: u32 = 110;

fn chart_height(b: &Bars) -> u32 {
    CHART_FRAME + BAR_ROW * b.bars.len().max(1) as u32
}

/// The bar charts of one activity report, stacked under its title.
struct ActivityPlot<'a> {
    model: &'a str,
    charts: Vec<Bars>,
}

impl Figure for ActivityPlot<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 50 + self.charts.iter().map(chart_height).sum::<u32>())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), Box<dyn Error>>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let mut rest = root.titled(
            &safe_text(&format!("{}: bond activity", self.model)),
            ("sans-serif", 20),
        )?;
        for chart in &self.charts {
            let (area, below) = rest.split_vertically(chart_height(chart));
            draw_bars(&area, chart)?;
            rest = below;
        }
        Ok(())
    }
}

fn draw_bars<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &Bars,
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let n = chart.bars.len();
    let max = chart
        .bars
        .iter()
        .map(|b| b.1)
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    let mut top = if max > 0.0 { max * 1.15 } else { 1.0 };
    if chart.at_least_one {
        top = top.max(1.0);
    }
    let labels: Vec<String> = chart.bars.iter().map(|b| safe_text(&b.0)).collect();
    let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(4);
    let label_width = (longest as u32 * 7 + 16).clamp(60, 380);
    let mut c = ChartBuilder::on(area)
        .caption(safe_text(&chart.title), ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(label_width)
        .build_cartesian_2d(0.0..top, -0.5..(n.max(1) as f64 - 0.5))?;
    let label_of = |v: &f64| {
        let i = v.round();
        if (v - i).abs() > 1e-6 || i < 0.0 || i as usize >= n {
            return String::new();
        }
        // Bar 0 at the top.
        labels[n - 1 - i as usize].clone()
    };
    c.configure_mesh()
        .disable_y_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .x_desc(safe_text(&chart.axis))
        .y_labels(n.max(1) + 1)
        .y_label_formatter(&label_of)
        .x_label_formatter(&|v| short(*v))
        .draw()?;
    let fill = colour(0);
    for (k, (_, v)) in chart.bars.iter().enumerate() {
        let y = (n - 1 - k) as f64;
        let value = if v.is_finite() { v.max(0.0) } else { 0.0 };
        let above = chart.threshold.is_some_and(|t| *v >= t);
        let style = if above { colour(1) } else { fill };
        c.draw_series(std::iter::once(Rectangle::new(
            [(0.0, y - 0.35), (value, y + 0.35)],
            style.filled(),
        )))?;
        c.draw_series(std::iter::once(Text::new(
            short(*v),
            (value, y - 0.2),
            ("sans-serif", 12).into_font(),
        )))?;
    }
    if let Some(t) = chart.threshold {
        c.draw_series(std::iter::once(PathElement::new(
            vec![(t, -0.5), (t, n.max(1) as f64 - 0.5)],
            BLACK.stroke_width(2),
        )))?
        .label(format!("threshold {t}"))
        .legend(|(x, y)| PathElement::new(vec![(x, y - 6), (x, y + 6)], BLACK.stroke_width(2)));
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()?;
    }
    Ok(())
}

/// A value for a label: at most 4 significant digits, in the shorter of fixed and
/// exponent form.
pub fn short(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let fixed = format!("{v:.4}");
    let fixed = if fixed.contains('.') {
        fixed
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        fixed
    };
    let rounded: f64 = format!("{v:.3e}").parse().unwrap_or(v);
    let exp = format!("{rounded:e}");
    let fixed_exact = fixed.parse::<f64>().is_ok_and(|f| f == rounded);
    if fixed_exact && fixed.len() <= exp.len() + 1 {
        fixed
    } else if rounded.abs() >= 1e-3 && rounded.abs() < 1e5 {
        rounded.to_string()
    } else {
        exp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_come_from_a_bracket_at_the_end_of_a_header() {
        assert_eq!(
            split_unit("x_body [m]"),
            ("x_body".into(), Some("m".into()))
        );
        assert_eq!(split_unit("a[1]"), ("a[1]".into(), None));
        assert_eq!(split_unit("v"), ("v".into(), None));
        assert_eq!(axis_label("time", Some("s")), "time [s]");
        assert_eq!(axis_label("time", None), "time");
    }

    #[test]
    fn control_and_bidi_characters_are_written_as_escapes() {
        assert_eq!(safe_text("a\u{202e}b\u{7}c"), "a\\u{202e}b\\u{0007}c");
        assert_eq!(safe_text("mass.p"), "mass.p");
    }

    #[test]
    fn labels_are_short() {
        assert_eq!(short(3.1111111), "3.111");
        assert_eq!(short(100.0), "100");
        assert_eq!(short(0.001), "0.001");
        assert_eq!(short(2.5e-7), "2.5e-7");
        assert_eq!(short(123456789.0), "1.235e8");
        assert_eq!(short(-0.5), "-0.5");
    }

    #[test]
    fn series_are_grouped_by_unit_in_order() {
        let s = |name: &str, unit: Option<&str>, top: f64| Series {
            name: name.into(),
            unit: unit.map(String::from),
            values: vec![0.0, top],
        };
        let all = [
            s("a", Some("m"), 1.0),
            s("b", Some("N"), 3000.0),
            s("c", Some("m"), 1e4),
            s("d", None, 0.2),
            s("e", None, 3000.0),
            s("f", None, -0.5),
        ];
        let p = panels(&all);
        assert_eq!(
            p,
            vec![
                (Some("m"), vec![0, 2]),
                (Some("N"), vec![1]),
                (None, vec![3, 5]),
                (None, vec![4])
            ]
        );
    }

    #[test]
    fn the_format_comes_from_the_extension() {
        assert_eq!(check_plot_path(Path::new("a/run.svg")), Ok(PlotFormat::Svg));
        assert_eq!(check_plot_path(Path::new("RUN.SVG")), Ok(PlotFormat::Svg));
        assert_eq!(check_plot_path(Path::new("run.png")), Ok(PlotFormat::Png));
        assert_eq!(check_plot_path(Path::new("run.Png")), Ok(PlotFormat::Png));
        for refused in ["run.pdf", "run", "run.png.txt", ".png"] {
            let e = check_plot_path(Path::new(refused)).unwrap_err();
            assert!(
                e.starts_with(refused) && e.contains(".svg") && e.contains(".png"),
                "{e}"
            );
        }
    }

    /// The plot of `series` against `time`, titled `title`.
    fn time_plot<'a>(title: &'a str, time: &'a Series, series: &'a [Series]) -> TimePlot<'a> {
        TimePlot {
            title,
            time,
            series,
            groups: panels(series),
        }
    }

    fn ramp(name: &str, unit: Option<&str>) -> Series {
        Series {
            name: name.into(),
            unit: unit.map(String::from),
            values: (0..50).map(|i| (i as f64 * 0.2).sin()).collect(),
        }
    }

    /// The pixels of `rgb` (`width` wide) in the rectangle `x0..x1` × `y0..y1` that are
    /// dark (text and axes are black; the background is white).
    fn dark_pixels(rgb: &[u8], width: u32, (x0, x1): (u32, u32), (y0, y1): (u32, u32)) -> usize {
        let mut n = 0;
        for y in y0..y1 {
            for x in x0..x1 {
                let i = 3 * (y * width + x) as usize;
                if rgb[i..i + 3].iter().map(|&c| c as u32).sum::<u32>() < 300 {
                    n += 1;
                }
            }
        }
        n
    }

    #[test]
    fn png_text_is_drawn_with_the_built_in_font() {
        let time = ramp("time", Some("s"));
        let series = [ramp("x_body", Some("m"))];
        let titled = bitmap(&time_plot("quarter car", &time, &series)).unwrap();
        let untitled = bitmap(&time_plot("", &time, &series)).unwrap();
        let (width, height) = time_plot("", &time, &series).size();
        assert_eq!(titled.len(), 3 * (width * height) as usize);
        // The title is text in the top rows, and nothing else is drawn there.
        assert!(dark_pixels(&titled, width, (0, width), (0, 28)) > 100);
        assert_eq!(dark_pixels(&untitled, width, (0, width), (0, 28)), 0);
        // The y axis's name, `x_body [m]` turned upright, is the only ink in the strip
        // left of the tick labels; another name draws other pixels there.
        let strip = (12, 34);
        let rows = (60, height - 60);
        assert!(dark_pixels(&titled, width, strip, rows) > 50);
        let renamed = [ramp("y", Some("m"))];
        let other = bitmap(&time_plot("quarter car", &time, &renamed)).unwrap();
        assert!(dark_pixels(&other, width, strip, rows) < dark_pixels(&titled, width, strip, rows));
        // The time axis's name and the tick numbers below the plot.
        assert!(dark_pixels(&titled, width, (100, width), (height - 45, height)) > 100);
    }

    #[test]
    fn png_files_decode_to_the_drawn_pixels() {
        let time = ramp("time", Some("s"));
        let series = [ramp("x", Some("m")), ramp("F", Some("N"))];
        let plot = time_plot("two panels", &time, &series);
        let rgb = bitmap(&plot).unwrap();
        let path = std::env::temp_dir().join(format!("bgc-plot-unit-{}.png", std::process::id()));
        write_png(&path, plot.size(), &rgb).unwrap();
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
        let frame = reader.next_frame(&mut pixels).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!((frame.width, frame.height), (900, 120 + 2 * 320));
        assert_eq!(frame.color_type, png::ColorType::Rgb);
        assert_eq!(frame.bit_depth, png::BitDepth::Eight);
        assert_eq!(&pixels[..frame.buffer_size()], &rgb[..]);
        // Both series are drawn in their palette colours.
        for c in [colour(0), colour(1)] {
            assert!(rgb.chunks(3).filter(|p| *p == [c.0, c.1, c.2]).count() > 200);
        }
    }

    #[test]
    fn non_finite_values_break_the_line() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let v = [1.0, f64::NAN, 2.0, 3.0, f64::INFINITY];
        assert_eq!(
            segments(&t, &v),
            vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]
        );
        assert_eq!(range([5.0, 5.0].into_iter()), (4.5, 5.5));
        assert_eq!(range([f64::NAN].into_iter()), (-1.0, 1.0));
    }
}
