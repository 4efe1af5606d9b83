//! A minimal SVG map: evaluated points over two factors, coloured by class, and
//! boundary polylines. Hand-written so the runtime needs no plotting dependency.
//!
//! Guarantees: the output is one well-formed SVG document; every text from outside
//! (factor names, the title) is XML-escaped; points outside the axes' ranges are
//! clipped by the plot area, not dropped from the file's meaning (the ranges grow to
//! hold every point and line).

use std::fmt::Write;

/// How a point is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    Inside,
    Outside,
    Failed,
}

/// What to draw.
pub struct Map<'a> {
    pub title: &'a str,
    pub x_name: &'a str,
    pub y_name: &'a str,
    /// Axis ranges (they grow to hold every point and line).
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub points: &'a [([f64; 2], Mark)],
    pub lines: &'a [Vec<[f64; 2]>],
}

pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

const WIDTH: f64 = 720.0;
const HEIGHT: f64 = 540.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 30.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 60.0;

/// The SVG document.
pub fn render(map: &Map) -> String {
    let (mut x0, mut x1) = map.x_range;
    let (mut y0, mut y1) = map.y_range;
    let all = map
        .points
        .iter()
        .map(|(p, _)| *p)
        .chain(map.lines.iter().flatten().copied())
        .filter(|p| p[0].is_finite() && p[1].is_finite());
    for p in all {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    if x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
        x1 = x0 + 1.0;
    }
    if y1.partial_cmp(&y0) != Some(std::cmp::Ordering::Greater) {
        y1 = y0 + 1.0;
    }
    let pw = WIDTH - LEFT - RIGHT;
    let ph = HEIGHT - TOP - BOTTOM;
    let sx = |x: f64| LEFT + (x - x0) / (x1 - x0) * pw;
    let sy = |y: f64| TOP + ph - (y - y0) / (y1 - y0) * ph;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="24" text-anchor="middle" font-size="14">{}</text>"#,
        WIDTH / 2.0,
        escape(map.title)
    );
    let _ = writeln!(
        s,
        r#"<rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
    );
    for i in 0..=5 {
        let t = i as f64 / 5.0;
        let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
        let _ = writeln!(
            s,
            r#"<line x1="{0:.2}" y1="{1}" x2="{0:.2}" y2="{2}" stroke="black"/><text x="{0:.2}" y="{3}" text-anchor="middle">{4}</text>"#,
            sx(x),
            TOP + ph,
            TOP + ph + 5.0,
            TOP + ph + 18.0,
            tick(x)
        );
        let _ = writeln!(
            s,
            r#"<line x1="{0}" y1="{1:.2}" x2="{2}" y2="{1:.2}" stroke="black"/><text x="{3}" y="{4:.2}" text-anchor="end">{5}</text>"#,
            LEFT - 5.0,
            sy(y),
            LEFT,
            LEFT - 8.0,
            sy(y) + 4.0,
            tick(y)
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        LEFT + pw / 2.0,
        HEIGHT - 15.0,
        escape(map.x_name)
    );
    let _ = writeln!(
        s,
        r#"<text x="20" y="{0}" text-anchor="middle" transform="rotate(-90 20 {0})">{1}</text>"#,
        TOP + ph / 2.0,
        escape(map.y_name)
    );
    let _ = writeln!(
        s,
        r#"<clipPath id="plot"><rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}"/></clipPath><g clip-path="url(#plot)">"#
    );
    for line in map.lines {
        let pts: Vec<String> = line
            .iter()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .map(|p| format!("{:.2},{:.2}", sx(p[0]), sy(p[1])))
            .collect();
        let _ = writeln!(
            s,
            r##"<polyline points="{}" fill="none" stroke="#1f4fd1" stroke-width="2"/>"##,
            pts.join(" ")
        );
    }
    for (p, mark) in map.points {
        if !(p[0].is_finite() && p[1].is_finite()) {
            continue;
        }
        let (x, y) = (sx(p[0]), sy(p[1]));
        let _ = match mark {
            Mark::Inside => writeln!(
                s,
                r##"<circle cx="{x:.2}" cy="{y:.2}" r="3" fill="#1a9641"/>"##
            ),
            Mark::Outside => writeln!(
                s,
                r##"<circle cx="{x:.2}" cy="{y:.2}" r="3" fill="none" stroke="#d7191c"/>"##
            ),
            Mark::Failed => writeln!(
                s,
                r##"<path d="M{:.2},{:.2}l6,6m0,-6l-6,6" stroke="#777777"/>"##,
                x - 3.0,
                y - 3.0
            ),
        };
    }
    let _ = writeln!(s, "</g>");
    let _ = writeln!(
        s,
        r##"<g transform="translate({} {})"><circle r="3" fill="#1a9641"/><text x="8" y="4">inside</text><circle cy="16" r="3" fill="none" stroke="#d7191c"/><text x="8" y="20">outside</text><line x1="-6" y1="32" x2="6" y2="32" stroke="#1f4fd1" stroke-width="2"/><text x="8" y="36">boundary</text></g>"##,
        WIDTH - RIGHT - 90.0,
        TOP + 14.0
    );
    let _ = writeln!(s, "</svg>");
    s
}

fn tick(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.2e}")
    } else {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".into()
        } else {
            s.into()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_map_draws_every_point_and_line_and_escapes_names() {
        let points = [
            ([0.0, 0.0], Mark::Inside),
            ([1.0, 1.0], Mark::Outside),
            ([0.5, 0.2], Mark::Failed),
        ];
        let lines = [vec![[0.0, 1.0], [1.0, 0.0]]];
        let svg = render(&Map {
            title: "zone <flexible> & co",
            x_name: "m_L",
            y_name: "omega",
            x_range: (0.0, 1.0),
            y_range: (0.0, 1.0),
            points: &points,
            lines: &lines,
        });
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("zone &lt;flexible&gt; &amp; co"));
        assert_eq!(svg.matches("<circle cx").count(), 2);
        assert_eq!(svg.matches("<polyline").count(), 1);
        // Corners of the plot: (0, 0) at the lower left, (1, 1) at the upper right.
        assert!(svg.contains(&format!(r#"cx="{LEFT:.2}" cy="{:.2}""#, HEIGHT - BOTTOM)));
        assert!(svg.contains(&format!(r#"cx="{:.2}" cy="{TOP:.2}""#, WIDTH - RIGHT)));
        assert_eq!(tick(0.1), "0.1");
        assert_eq!(tick(300.0), "300");
        assert_eq!(tick(2.5e-5), "2.50e-5");
    }
}
