//! Plots as a user draws them (`bgc simulate --plot`, `bgc plot`, `bgc activity
//! --plot`), checked by parsing the SVG: the elements it must hold, the axis labels,
//! the number of series, and that the drawn points are the data (an affine image of
//! the CSV's numbers). The PNG of the same plot is decoded and checked against its SVG:
//! the same size, the same series' colours, bars of the same area, text in the places
//! of the labels.

mod common;
use common::{bgc, text, usage_error};
use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("plot", name)
}

/// One SVG element: its tag, its attributes and the text directly inside it.
#[derive(Debug)]
struct Element {
    tag: String,
    attrs: Vec<(String, String)>,
    text: String,
}

impl Element {
    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&amp;", "&")
}

/// A small XML reader, enough for what plotters writes: elements with quoted
/// attributes, text, no CDATA or comments. Panics on anything malformed, so a broken
/// file fails the test.
fn parse_svg(svg: &str) -> Vec<Element> {
    let mut out = Vec::new();
    let mut rest = svg;
    let mut open: Vec<usize> = Vec::new();
    while let Some(start) = rest.find('<') {
        let before = &rest[..start];
        if let Some(&i) = open.last() {
            let e: &mut Element = &mut out[i];
            e.text.push_str(&unescape(before.trim()));
        } else {
            assert!(
                before.trim().is_empty(),
                "text outside the root: {before:?}"
            );
        }
        let end = rest[start..].find('>').expect("an unclosed tag") + start;
        let tag = &rest[start + 1..end];
        rest = &rest[end + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            let i = open.pop().expect("a closing tag without an opening one");
            assert_eq!(out[i].tag, name.trim(), "mismatched closing tag");
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let (name, mut attrs_text) = tag.split_once(char::is_whitespace).unwrap_or((tag, ""));
        let mut attrs = Vec::new();
        loop {
            attrs_text = attrs_text.trim_start();
            if attrs_text.is_empty() {
                break;
            }
            let eq = attrs_text.find('=').expect("an attribute without a value");
            let key = attrs_text[..eq].trim().to_string();
            let after = &attrs_text[eq + 1..];
            assert!(after.starts_with('"'), "an unquoted attribute: {after}");
            let close = after[1..].find('"').expect("an unterminated attribute") + 1;
            attrs.push((key, unescape(&after[1..close])));
            attrs_text = &after[close + 1..];
        }
        out.push(Element {
            tag: name.to_string(),
            attrs,
            text: String::new(),
        });
        if !self_closing {
            open.push(out.len() - 1);
        }
    }
    assert!(open.is_empty(), "unclosed elements");
    out
}

fn read_svg(path: &Path) -> Vec<Element> {
    let svg = std::fs::read_to_string(path).unwrap();
    assert!(svg.contains("<svg"), "not an SVG");
    parse_svg(&svg)
}

fn texts(elements: &[Element]) -> Vec<String> {
    elements
        .iter()
        .filter(|e| e.tag == "text")
        .map(|e| e.text.clone())
        .collect()
}

fn points(e: &Element) -> Vec<(f64, f64)> {
    e.attr("points")
        .unwrap_or("")
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect()
}

/// The curves: polylines of more than a few points (legend samples and axis marks
/// are two-point paths).
fn curves(elements: &[Element]) -> Vec<Vec<(f64, f64)>> {
    elements
        .iter()
        .filter(|e| e.tag == "polyline")
        .map(points)
        .filter(|p| p.len() > 10)
        .collect()
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// The curve's pixels are `a + b * value` on each axis, to within a pixel: the plot
/// draws these numbers and not others.
fn assert_draws(curve: &[(f64, f64)], xs: &[f64], ys: &[f64]) {
    assert_eq!(curve.len(), xs.len(), "one point per sample");
    let affine = |px: Vec<f64>, v: &[f64], what: &str| {
        let (lo, hi) = (0..v.len()).fold((0, 0), |(lo, hi), i| {
            (
                if v[i] < v[lo] { i } else { lo },
                if v[i] > v[hi] { i } else { hi },
            )
        });
        assert!(v[hi] > v[lo], "{what}: a constant series");
        let b = (px[hi] - px[lo]) / (v[hi] - v[lo]);
        for i in 0..v.len() {
            let expected = px[lo] + b * (v[i] - v[lo]);
            assert!(
                (px[i] - expected).abs() <= 1.5,
                "{what}: point {i} at {} px, the data puts it at {expected}",
                px[i]
            );
        }
        b
    };
    let bx = affine(curve.iter().map(|p| p.0).collect(), xs, "time");
    let by = affine(curve.iter().map(|p| p.1).collect(), ys, "value");
    assert!(bx > 0.0, "time runs to the right");
    assert!(by < 0.0, "values grow upwards");
}

#[test]
fn simulate_plot_draws_the_chosen_columns_against_time_with_a_legend() {
    let dir = temp_dir("simulate");
    let (csv, svg) = (dir.join("run.csv"), dir.join("run.svg"));
    let out = bgc(&[
        "simulate",
        "models/quarter_car.bg",
        "--interpret",
        "--t-end",
        "2",
        "--dt",
        "0.01",
        "--columns",
        "body.p,wheel.p",
        "-o",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let elements = read_svg(&svg);
    let labels = texts(&elements);
    // The title, the axis names, the legend: one entry per series.
    for expected in [
        "quarter_car",
        "time",
        // The axis carries the unit the model's dimensions give the two momenta.
        "body.p, wheel.p [N·s]",
        "body.p",
        "wheel.p",
    ] {
        assert!(
            labels.iter().any(|t| t == expected),
            "no `{expected}` in {labels:?}"
        );
    }
    let (header, rows) = read_csv(&csv);
    // The header carries the checked units (the bare names chose the columns).
    assert_eq!(header, ["time [s]", "body.p [N·s]", "wheel.p [N·s]"]);
    let column = |c: usize| rows.iter().map(|r| r[c]).collect::<Vec<f64>>();
    let drawn = curves(&elements);
    assert_eq!(drawn.len(), 2, "two series");
    assert_draws(&drawn[0], &column(0), &column(1));
    assert_draws(&drawn[1], &column(0), &column(2));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `DIR/result.csv`: `x [m]`, `F [N]` and `y [m]` over 5 s, two units and magnitudes
/// a thousand apart.
fn three_series_csv(dir: &Path) -> PathBuf {
    let csv = dir.join("result.csv");
    let mut body = String::from("time [s],x [m],F [N],y [m]\n");
    for i in 0..50 {
        let t = i as f64 * 0.1;
        body.push_str(&format!("{t},{},{},{}\n", t.sin(), 1000.0 * t.cos(), t * t));
    }
    std::fs::write(&csv, body).unwrap();
    csv
}

#[test]
fn plot_draws_a_csv_with_stacked_panels_for_different_units() {
    let dir = temp_dir("csv");
    let csv = three_series_csv(&dir);
    let svg = dir.join("result.svg");
    let out = bgc(&[
        "plot",
        csv.to_str().unwrap(),
        "--columns",
        "x,F,y [m]",
        "-o",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let elements = read_svg(&svg);
    let labels = texts(&elements);
    // Two panels (m and N), each with the time axis.
    assert_eq!(
        labels.iter().filter(|t| *t == "time [s]").count(),
        2,
        "{labels:?}"
    );
    assert!(labels.iter().any(|t| t == "x, y [m]"), "{labels:?}");
    assert!(labels.iter().any(|t| t == "F [N]"), "{labels:?}");
    assert!(labels.iter().any(|t| t == "result.csv"), "{labels:?}");
    let drawn = curves(&elements);
    assert_eq!(drawn.len(), 3);
    let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
    // Panels in the order their units appear: x and y (m), then F (N).
    assert_draws(
        &drawn[0],
        &t,
        &t.iter().map(|t| t.sin()).collect::<Vec<_>>(),
    );
    assert_draws(&drawn[1], &t, &t.iter().map(|t| t * t).collect::<Vec<_>>());
    assert_draws(
        &drawn[2],
        &t,
        &t.iter().map(|t| 1000.0 * t.cos()).collect::<Vec<_>>(),
    );
    // The N panel lies below the m panel.
    assert!(drawn[2][0].1 > drawn[0].iter().map(|p| p.1).fold(0.0, f64::max));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plot_refuses_bad_input_with_the_place_and_the_fix() {
    let dir = temp_dir("bad");
    let csv = dir.join("r.csv");
    std::fs::write(&csv, "time,body.p\n0,1\n0.1,oops\n").unwrap();
    let svg = dir.join("r.svg");
    let (csv_s, svg_s) = (csv.to_str().unwrap(), svg.to_str().unwrap());
    let out = bgc(&["plot", csv_s, "-o", svg_s]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(
        err.contains("r.csv:3") && err.contains("`oops` is not a number"),
        "{err}"
    );
    let out = bgc(&["plot", csv_s, "--columns", "body.q", "-o", svg_s]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("did you mean `body.p`?"), "{err}");
    let pdf = dir.join("r.pdf");
    usage_error(
        &["plot", csv_s, "-o", pdf.to_str().unwrap()],
        &["r.pdf: plots are written as SVG or PNG", ".svg or .png"],
    );
    assert!(!svg.exists() && !pdf.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn simulate_and_activity_refuse_a_plot_that_is_neither_svg_nor_png() {
    let dir = temp_dir("bad-extension");
    for (command, file) in [("simulate", "run.jpg"), ("activity", "activity.pdf")] {
        let plot = dir.join(file);
        usage_error(
            &[
                command,
                "models/msd.bg",
                "--interpret",
                "--plot",
                plot.to_str().unwrap(),
            ],
            &[file, "plots are written as SVG or PNG", ".svg or .png"],
        );
        assert!(!plot.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A decoded PNG: 8-bit RGB, row by row from the top (anything else fails the test).
struct Image {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

fn read_png(path: &Path) -> Image {
    let bytes = std::fs::read(path).unwrap();
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .unwrap();
    let mut rgb = vec![0; reader.output_buffer_size().unwrap()];
    let frame = reader.next_frame(&mut rgb).unwrap();
    assert_eq!(frame.color_type, png::ColorType::Rgb);
    assert_eq!(frame.bit_depth, png::BitDepth::Eight);
    rgb.truncate(frame.buffer_size());
    Image {
        width: frame.width,
        height: frame.height,
        rgb,
    }
}

impl Image {
    /// How many pixels in `x0..x1` × `y0..y1` satisfy `pick`.
    fn count(
        &self,
        (x0, x1): (u32, u32),
        (y0, y1): (u32, u32),
        pick: impl Fn([u8; 3]) -> bool,
    ) -> usize {
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let i = 3 * (y * self.width + x) as usize;
                pick([self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]])
            })
            .count()
    }

    /// Pixels of exactly the colour `#RRGGBB`, anywhere.
    fn of_colour(&self, hex: &str) -> usize {
        let c = u32::from_str_radix(hex.trim_start_matches('#'), 16).unwrap();
        let rgb = [(c >> 16) as u8, (c >> 8) as u8, c as u8];
        self.count((0, self.width), (0, self.height), |p| p == rgb)
    }

    /// Pixels of ink, darker than mid-grey (text, axes; small antialiased text is
    /// mostly grey), in a rectangle.
    fn dark(&self, xs: (u32, u32), ys: (u32, u32)) -> usize {
        self.count(xs, ys, |p| p.iter().map(|&c| c as u32).sum::<u32>() < 600)
    }
}

/// The SVG's width and height in pixels.
fn svg_size(elements: &[Element]) -> (u32, u32) {
    let root = elements
        .iter()
        .find(|e| e.tag == "svg")
        .expect("an <svg> root");
    let px = |a: &str| {
        root.attr(a)
            .unwrap()
            .trim_end_matches("px")
            .parse()
            .unwrap()
    };
    (px("width"), px("height"))
}

/// The palette's colours (the series' strokes are drawn in them, in order).
const PALETTE: [&str; 7] = [
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000",
];

#[test]
fn plot_png_is_the_svg_figure_as_pixels() {
    let dir = temp_dir("png");
    let csv = three_series_csv(&dir);
    let draw = |file: &str| {
        let path = dir.join(file);
        let out = bgc(&["plot", csv.to_str().unwrap(), "-o", path.to_str().unwrap()]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        path
    };
    let (svg, png) = (draw("result.svg"), draw("result.png"));
    let elements = read_svg(&svg);
    let image = read_png(&png);
    assert_eq!((image.width, image.height), svg_size(&elements));
    assert_eq!(
        (image.width, image.height),
        (900, 120 + 2 * 320),
        "two panels"
    );
    // The series the SVG draws, by their stroke colours, are the ones the PNG draws.
    // (A series' colour is its column's place, x, F, y; the panels draw x, y, then F.)
    let strokes: Vec<String> = elements
        .iter()
        .filter(|e| e.tag == "polyline" && points(e).len() > 10)
        .map(|e| e.attr("stroke").unwrap().to_uppercase())
        .collect();
    assert_eq!(strokes, [PALETTE[0], PALETTE[2], PALETTE[1]]);
    for colour in &PALETTE[..6] {
        let drawn = image.of_colour(colour);
        if strokes.iter().any(|s| s == colour) {
            assert!(drawn > 300, "no {colour} curve in the PNG");
        } else {
            assert_eq!(drawn, 0, "{colour} is no series of the SVG");
        }
    }
    // Text: the title across the top, each panel's upright y-axis name in the strip
    // left of its tick numbers (nothing else is drawn there), its time axis's name.
    assert!(image.dark((0, 900), (0, 30)) > 100, "no title");
    for panel in 0..2 {
        let top = 40 + panel * 360;
        assert!(
            image.dark((4, 34), (top + 60, top + 260)) > 50,
            "no y name in panel {panel}"
        );
        assert!(
            image.dark((300, 600), (top + 330, top + 360)) > 50,
            "no time name in panel {panel}"
        );
    }
    let sizes = [
        std::fs::metadata(&svg).unwrap().len(),
        std::fs::metadata(&png).unwrap().len(),
    ];
    eprintln!(
        "result.svg {} bytes, result.png {} bytes",
        sizes[0], sizes[1]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn hostile_names_become_escaped_text() {
    let dir = temp_dir("hostile");
    let csv = dir.join("h.csv");
    std::fs::write(
        &csv,
        "time,\"<script>&x\u{202e}\",y\n0,1,2\n1,2,3\n2,0,1\n3,1,1\n4,5,5\n5,1,1\n6,2,2\n7,3,3\n8,4,4\n9,5,5\n10,6,6\n11,7,7\n",
    )
    .unwrap();
    let svg = dir.join("h.svg");
    let out = bgc(&["plot", csv.to_str().unwrap(), "-o", svg.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let raw = std::fs::read_to_string(&svg).unwrap();
    assert!(!raw.contains("<script") && !raw.contains('\u{202e}'));
    let labels = texts(&parse_svg(&raw));
    assert!(
        labels.iter().any(|t| t == "<script>&x\\u{202e}"),
        "{labels:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn activity_plot_has_a_bar_per_top_bond_and_per_boundary_bond() {
    let dir = temp_dir("activity");
    let (json, svg) = (dir.join("report.json"), dir.join("activity.svg"));
    let out = bgc(&[
        "activity",
        "models/quarter_car.bg",
        "--interpret",
        "--json",
        "-o",
        json.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let bonds = report["bonds"].as_array().unwrap();
    let groups = report["groups"].as_array().unwrap();
    let boundary: usize = groups
        .iter()
        .map(|g| g["boundary"].as_array().unwrap().len())
        .sum();
    let top = bonds.len().min(15);
    let elements = read_svg(&svg);
    let num = |e: &Element, a: &str| e.attr(a).unwrap().parse::<f64>().unwrap();
    // The bars: rectangles filled blue (below the threshold, and every activity bar)
    // or orange (an RA at or above it), in drawing order.
    let bars: Vec<&Element> = elements
        .iter()
        .filter(|e| e.tag == "rect" && matches!(e.attr("fill"), Some("#0072B2" | "#D55E00")))
        .collect();
    assert_eq!(
        bars.len(),
        top + boundary,
        "one bar per top bond and boundary bond"
    );
    let labels = texts(&elements);
    // Each bar sits beside its name, and its length is proportional to its value.
    let beside = |bar: &Element, label: &str| {
        let (y, h) = (num(bar, "y"), num(bar, "height"));
        elements
            .iter()
            .any(|e| e.tag == "text" && e.text == label && (num(e, "y") - (y + h / 2.0)).abs() <= h)
    };
    let mut expected = Vec::new();
    for b in bonds.iter().take(top) {
        expected.push((
            b["name"].as_str().unwrap().to_string(),
            b["activity"].as_f64().unwrap(),
        ));
    }
    for g in groups {
        let name = g["group"].as_str().unwrap();
        assert!(
            labels
                .iter()
                .any(|t| t.starts_with(&format!("group `{name}`"))),
            "{labels:?}"
        );
        for end in g["boundary"].as_array().unwrap() {
            let label = format!(
                "{} at {}",
                end["bond"].as_str().unwrap(),
                end["junction"].as_str().unwrap()
            );
            expected.push((label, end["ra"].as_f64().unwrap()));
        }
    }
    for (bar, (label, _)) in bars.iter().zip(&expected) {
        assert!(beside(bar, label), "no `{label}` beside its bar");
    }
    let scale = num(bars[0], "width") / expected[0].1;
    for (bar, (label, value)) in bars.iter().zip(&expected).take(top) {
        assert!(
            (num(bar, "width") - value * scale).abs() <= 1.5,
            "{label}: {value}"
        );
    }
    // An RA at or above the threshold is orange.
    for (bar, (label, value)) in bars.iter().zip(&expected).skip(top) {
        let orange = bar.attr("fill") == Some("#D55E00");
        assert_eq!(orange, *value >= 0.05, "{label}: RA {value}");
    }
    assert!(labels.iter().any(|t| t == "threshold 0.05"), "{labels:?}");
    assert!(
        labels.iter().any(|t| t.starts_with("relative activity")),
        "{labels:?}"
    );

    // The same report as PNG: the same size, and in each bar colour the area of the
    // SVG's bars of that colour (each bar's pixels, give or take its outline).
    let png = dir.join("activity.png");
    let out = bgc(&[
        "activity",
        "models/quarter_car.bg",
        "--interpret",
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let image = read_png(&png);
    assert_eq!((image.width, image.height), svg_size(&elements));
    for colour in ["#0072B2", "#D55E00"] {
        let of_colour: Vec<&&Element> = bars
            .iter()
            .filter(|b| b.attr("fill") == Some(colour))
            .collect();
        let area: f64 = of_colour
            .iter()
            .map(|b| num(b, "width") * num(b, "height"))
            .sum();
        let outline: f64 = of_colour
            .iter()
            .map(|b| 2.0 * (num(b, "width") + num(b, "height")) + 4.0)
            .sum();
        let pixels = image.of_colour(colour) as f64;
        assert!(
            (pixels - area).abs() <= outline,
            "{colour}: {pixels} pixels, the SVG's bars cover {area}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_compiled_simulator_draws_the_plot_too() {
    let dir = temp_dir("compiled");
    let svg = dir.join("msd.svg");
    let out = bgc(&[
        "simulate",
        "models/msd.bg",
        "--plot",
        svg.to_str().unwrap(),
        "-o",
        dir.join("msd.csv").to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let (header, rows) = read_csv(&dir.join("msd.csv"));
    // The compiled simulator writes the units as the interpreter does.
    assert_eq!(header[0], "time [s]");
    assert!(header.iter().any(|h| h == "x [m]"), "{header:?}");
    let elements = read_svg(&svg);
    let drawn = curves(&elements);
    assert_eq!(
        drawn.len(),
        header.len() - 1,
        "one curve per column but time"
    );
    let column = |c: usize| rows.iter().map(|r| r[c]).collect::<Vec<f64>>();
    assert_draws(&drawn[0], &column(0), &column(1));
    // The same simulator writes PNG, with the text in its built-in font.
    let png = dir.join("msd.png");
    let out = bgc(&["simulate", "models/msd.bg", "--plot", png.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let image = read_png(&png);
    assert_eq!((image.width, image.height), svg_size(&elements));
    assert!(image.dark((0, image.width), (0, 30)) > 100, "no title");
    assert!(image.of_colour(PALETTE[0]) > 300, "no first curve");
    std::fs::remove_dir_all(&dir).unwrap();
}
