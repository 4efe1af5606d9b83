//! Maps of a two-parameter sweep: the threshold line (marching squares, the `contour`
//! crate), the `map_<group>.svg` heat map (plotters) and the pivot table printed on
//! standard output (thesis Tables 5.2-5.4).
//!
//! The grid is drawn in index space, one cell per point (so list and log grids get
//! cells of equal size), with the axis ticks labelled by the parameter values. The
//! first grid is the x axis and the table's rows, the second the y axis and the table's
//! columns. Failed or unmeasured points have no value: the threshold line treats them as
//! below the threshold, and the map draws them grey with a cross.

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;

use super::grid::Axis;

/// A group's max RA over the grid: `values[i][j]` at the `i`-th value of the first
/// grid and the `j`-th of the second; `None` where the point failed or has no value.
pub struct Field<'a> {
    pub group: &'a str,
    pub x: &'a Axis,
    pub y: &'a Axis,
    pub values: Vec<Vec<Option<f64>>>,
    pub threshold: f64,
}

impl Field<'_> {
    /// Polylines of `max_ra = threshold` in index coordinates (`x` = index in the
    /// first grid, `y` = in the second), without the segments along the grid's edge
    /// that only close the contour's rings.
    pub fn threshold_line_indices(&self) -> Vec<Vec<[f64; 2]>> {
        let (nx, ny) = (self.x.values.len(), self.y.values.len());
        if nx < 2 || ny < 2 {
            return Vec::new();
        }
        // The contour crate takes rows of constant y.
        let mut grid = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                grid.push(self.values[i][j].unwrap_or(f64::NEG_INFINITY).max(-1.0));
            }
        }
        // Its values sit at the centres of unit pixels: shift them onto the indices.
        let builder = contour::ContourBuilder::new(nx, ny, true)
            .x_origin(-0.5)
            .y_origin(-0.5);
        let Ok(lines) = builder.lines(&grid, &[self.threshold]) else {
            return Vec::new();
        };
        let (xmax, ymax) = ((nx - 1) as f64, (ny - 1) as f64);
        // Strictly outside the points' index range: the padding the crate adds around
        // the grid to close its rings.
        let eps = 1e-9;
        let outside =
            |p: &[f64; 2]| p[0] < -eps || p[0] > xmax + eps || p[1] < -eps || p[1] > ymax + eps;
        let mut out = Vec::new();
        for line in lines {
            for ring in line.geometry().0.iter() {
                let mut current: Vec<[f64; 2]> = Vec::new();
                let pts: Vec<[f64; 2]> = ring.0.iter().map(|c| [c.x, c.y]).collect();
                for w in pts.windows(2) {
                    // A segment with an end outside the points' range runs through the
                    // padding around the grid: it closes the ring, it is no threshold.
                    if outside(&w[0]) || outside(&w[1]) {
                        if current.len() >= 2 {
                            out.push(std::mem::take(&mut current));
                        }
                        current.clear();
                        continue;
                    }
                    if current.is_empty() {
                        current.push(w[0]);
                    }
                    current.push(w[1]);
                }
                if current.len() >= 2 {
                    out.push(current);
                }
            }
        }
        out
    }

    /// The threshold line in parameter values (interpolated linearly between grid
    /// values).
    pub fn threshold_line(&self) -> Vec<Vec<[f64; 2]>> {
        self.threshold_line_indices()
            .into_iter()
            .map(|l| {
                l.into_iter()
                    .map(|[i, j]| [at(&self.x.values, i), at(&self.y.values, j)])
                    .collect()
            })
            .collect()
    }

    /// The pivot table: rows the first grid, columns the second, each cell the max RA
    /// with `*` where it is at or above the threshold.
    pub fn pivot(&self) -> String {
        let mut table: Vec<Vec<String>> = Vec::new();
        let mut head = vec![format!("{} \\ {}", self.x.name, self.y.name)];
        head.extend(self.y.values.iter().map(|v| short(*v)));
        table.push(head);
        for (i, x) in self.x.values.iter().enumerate() {
            let mut row = vec![short(*x)];
            for j in 0..self.y.values.len() {
                row.push(match self.values[i][j] {
                    None => "-".into(),
                    Some(r) if r >= self.threshold => format!("{r:.3}*"),
                    Some(r) => format!("{r:.3} "),
                });
            }
            table.push(row);
        }
        let cols = table[0].len();
        let width: Vec<usize> = (0..cols)
            .map(|c| {
                table
                    .iter()
                    .map(|r| r[c].chars().count())
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let mut s = format!(
            "group `{}`: max RA (* at or above the threshold {}, - no value)\n",
            self.group, self.threshold
        );
        for row in &table {
            let mut line = String::new();
            for (c, cell) in row.iter().enumerate() {
                let _ = write!(line, "{cell:>w$}  ", w = width[c]);
            }
            s.push_str(line.trim_end());
            s.push('\n');
        }
        s
    }

    /// Writes the heat map with the threshold line to `path` (SVG).
    pub fn write_svg(&self, path: &Path, model: &str) -> Result<(), String> {
        self.draw(path, model)
            .map_err(|e| format!("{}: cannot draw the map: {e}", path.display()))
    }

    fn draw(&self, path: &Path, model: &str) -> Result<(), Box<dyn std::error::Error>> {
        crate::plot::register_fonts()?;
        let (nx, ny) = (self.x.values.len(), self.y.values.len());
        let root = SVGBackend::new(path, (900, 640)).into_drawing_area();
        root.fill(&WHITE)?;
        let (plot, legend) = root.split_horizontally(760);
        let mut chart = ChartBuilder::on(&plot)
            .caption(
                format!("{model}: max RA of group `{}`", self.group),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(-0.5f64..(nx as f64 - 0.5), -0.5f64..(ny as f64 - 0.5))?;
        let label = |a: &Axis| match &a.unit {
            Some(u) => format!("{} [{u}]", a.name),
            None => a.name.clone(),
        };
        let xs = &self.x.values;
        let ys = &self.y.values;
        let x_fmt = |v: &f64| tick(xs, *v);
        let y_fmt = |v: &f64| tick(ys, *v);
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(label(self.x))
            .y_desc(label(self.y))
            .x_labels(nx.min(12) + 1)
            .y_labels(ny.min(12) + 1)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .draw()?;
        for i in 0..nx {
            for j in 0..ny {
                let (x, y) = (i as f64, j as f64);
                let cell = [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)];
                match self.values[i][j] {
                    Some(r) => {
                        chart.draw_series(std::iter::once(Rectangle::new(
                            cell,
                            colour(r).filled(),
                        )))?;
                        if r < self.threshold {
                            // The valid side: a ring in every cell where the group
                            // may be removed.
                            chart.draw_series(std::iter::once(Circle::new(
                                (x, y),
                                3,
                                BLACK.stroke_width(1),
                            )))?;
                        }
                    }
                    None => {
                        chart.draw_series(std::iter::once(Rectangle::new(
                            cell,
                            RGBColor(190, 190, 190).filled(),
                        )))?;
                        chart.draw_series([
                            PathElement::new(vec![cell[0], cell[1]], BLACK),
                            PathElement::new(
                                vec![(cell[0].0, cell[1].1), (cell[1].0, cell[0].1)],
                                BLACK,
                            ),
                        ])?;
                    }
                }
            }
        }
        for line in self.threshold_line_indices() {
            let points: Vec<(f64, f64)> = line.iter().map(|p| (p[0], p[1])).collect();
            chart.draw_series(std::iter::once(PathElement::new(
                points,
                BLUE.stroke_width(3),
            )))?;
        }

        // Legend: the colour scale (logarithmic), the line and the valid marker.
        let legend = legend.margin(60, 60, 5, 5);
        let (w, h) = legend.dim_in_pixel();
        let bar_h = h as i32 - 140;
        let steps = 60;
        for s in 0..steps {
            let lo = -3.0 + 3.0 * s as f64 / steps as f64;
            let y0 = bar_h - (bar_h as f64 * (s + 1) as f64 / steps as f64) as i32;
            let y1 = bar_h - (bar_h as f64 * s as f64 / steps as f64) as i32;
            legend.draw(&Rectangle::new(
                [(0, y0), (22, y1)],
                colour(10f64.powf(lo + 1.5 / steps as f64)).filled(),
            ))?;
        }
        let font = ("sans-serif", 13).into_font();
        for (e, text) in [(0, "1"), (-1, "0.1"), (-2, "0.01"), (-3, "0.001")] {
            let y = bar_h - (bar_h as f64 * (e as f64 + 3.0) / 3.0) as i32;
            legend.draw(&Text::new(text, (28, y - 6), font.clone()))?;
        }
        let t = self.threshold;
        if t > 0.0 {
            let y = bar_h - (bar_h as f64 * ((t.log10() + 3.0) / 3.0).clamp(0.0, 1.0)) as i32;
            legend.draw(&PathElement::new(
                vec![(0, y), (22, y)],
                BLUE.stroke_width(3),
            ))?;
        }
        let _ = w;
        let notes = [
            "max RA".to_string(),
            format!("blue: {}", self.threshold),
            "o: valid".to_string(),
            "x: failed".to_string(),
        ];
        for (n, text) in notes.iter().enumerate() {
            legend.draw(&Text::new(
                text.clone(),
                (0, bar_h + 20 + 18 * n as i32),
                font.clone(),
            ))?;
        }
        root.present()?;
        Ok(())
    }
}

/// Linear interpolation in `values` at fractional index `f`.
fn at(values: &[f64], f: f64) -> f64 {
    let n = values.len();
    if n == 1 {
        return values[0];
    }
    let f = f.clamp(0.0, (n - 1) as f64);
    let i = (f.floor() as usize).min(n - 2);
    let s = f - i as f64;
    values[i] + (values[i + 1] - values[i]) * s
}

/// A tick label: the grid value at an integer index, nothing between.
fn tick(values: &[f64], v: f64) -> String {
    let i = v.round();
    if (v - i).abs() > 1e-6 || i < 0.0 || i as usize >= values.len() {
        return String::new();
    }
    short(values[i as usize])
}

/// A value for a label: at most 4 significant digits.
fn short(v: f64) -> String {
    let s = format!("{v:.4}");
    let p: f64 = format!("{:.3e}", v).parse().unwrap_or(v);
    let t = p.to_string();
    if t.len() < s.len() {
        t
    } else {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Light yellow (RA 0.001 and below) to dark red (RA 1), logarithmic.
fn colour(ra: f64) -> RGBColor {
    let s = ((ra.max(1e-3).log10() + 3.0) / 3.0).clamp(0.0, 1.0);
    let stops = [
        (255.0, 255.0, 204.0),
        (253.0, 141.0, 60.0),
        (128.0, 0.0, 38.0),
    ];
    let (a, b, f) = if s < 0.5 {
        (stops[0], stops[1], s * 2.0)
    } else {
        (stops[1], stops[2], (s - 0.5) * 2.0)
    };
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::grid::Spacing;

    fn axis(name: &str, values: Vec<f64>) -> Axis {
        Axis {
            name: name.into(),
            parameter: 0,
            unit: None,
            spec: String::new(),
            spacing: Spacing::List,
            values,
        }
    }

    #[test]
    fn the_threshold_line_crosses_where_linear_interpolation_says() {
        // max RA = x / 10 on x = 0..4 (any y): the line is x = 0.5 / 0.1 = ... at RA
        // 0.25 it is at x = 2.5, between the 3rd and 4th values (indices 2 and 3).
        let x = axis("x", vec![0.0, 1.0, 2.0, 3.0, 4.0]);
        let y = axis("y", vec![10.0, 20.0, 30.0]);
        let values = (0..5)
            .map(|i| (0..3).map(|_| Some(i as f64 / 10.0)).collect())
            .collect();
        let f = Field {
            group: "g",
            x: &x,
            y: &y,
            values,
            threshold: 0.25,
        };
        let lines = f.threshold_line();
        assert!(!lines.is_empty());
        let mut ys = Vec::new();
        for l in &lines {
            for p in l {
                assert!((p[0] - 2.5).abs() < 1e-9, "{lines:?}");
                ys.push(p[1]);
            }
        }
        // It runs across the whole grid, from the first y value to the last.
        let lo = ys.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        assert!(
            (lo - 10.0).abs() < 1e-9 && (hi - 30.0).abs() < 1e-9,
            "{lines:?}"
        );
        let pivot = f.pivot();
        assert!(pivot.contains("0.300*"), "{pivot}");
        assert!(pivot.contains("0.200 "), "{pivot}");
    }

    #[test]
    fn labels_are_short() {
        assert_eq!(short(3.1111111), "3.111");
        assert_eq!(short(100.0), "100");
        assert_eq!(short(0.001), "0.001");
        assert_eq!(tick(&[1.0, 2.0], 0.5), "");
        assert_eq!(tick(&[1.0, 2.0], 1.0), "2");
    }
}
