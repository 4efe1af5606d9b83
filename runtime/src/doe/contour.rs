//! Level lines of values on a lattice: marching squares in 2-D, edge crossings in any
//! dimension.
//!
//! A lattice node is "inside" when its value is strictly below the level (the
//! convention of the validity zone: `max RA < threshold`). Where an edge joins an
//! inside and an outside node, the crossing lies where the linear interpolation of the
//! two values equals the level. Guarantees: every crossing lies on its edge; segments
//! of neighbouring cells that share an edge meet at the same point, so the polylines
//! returned are joined end to end (closed loops start and end at the same point);
//! saddle cells are resolved by the mean of their four corners; non-finite values
//! count as outside.

use std::collections::HashMap;

/// A point in lattice coordinates (node `(i, j)` is at `[i, j]`).
pub type LatticePoint = [f64; 2];

fn inside(v: f64, level: f64) -> bool {
    v < level
}

fn crossing(va: f64, vb: f64, level: f64) -> f64 {
    if !(va.is_finite() && vb.is_finite()) || va == vb {
        return 0.5;
    }
    ((level - va) / (vb - va)).clamp(0.0, 1.0)
}

/// An edge of the lattice: its lower node and its direction (0 along i, 1 along j).
type Edge = (i64, i64, u8);

/// An edge of a cell: its id, the values at its ends, its origin and direction.
type EdgeSpec = (Edge, f64, f64, [f64; 2], [f64; 2]);

/// The level lines through the given cells (cell `(i, j)` has corners `(i, j)`,
/// `(i+1, j)`, `(i, j+1)`, `(i+1, j+1)`), with node values from `value`. Returns
/// polylines in lattice coordinates, joined across cells.
pub fn level_lines(
    cells: &[(i64, i64)],
    value: impl Fn(i64, i64) -> f64,
    level: f64,
) -> Vec<Vec<LatticePoint>> {
    let mut segments: Vec<(Edge, Edge)> = Vec::new();
    let mut points: HashMap<Edge, LatticePoint> = HashMap::new();
    for &(i, j) in cells {
        let v00 = value(i, j);
        let v10 = value(i + 1, j);
        let v01 = value(i, j + 1);
        let v11 = value(i + 1, j + 1);
        // Edges counter-clockwise: bottom, right, top, left.
        let edges: [EdgeSpec; 4] = [
            ((i, j, 0), v00, v10, [i as f64, j as f64], [1.0, 0.0]),
            (
                (i + 1, j, 1),
                v10,
                v11,
                [(i + 1) as f64, j as f64],
                [0.0, 1.0],
            ),
            (
                (i, j + 1, 0),
                v01,
                v11,
                [i as f64, (j + 1) as f64],
                [1.0, 0.0],
            ),
            ((i, j, 1), v00, v01, [i as f64, j as f64], [0.0, 1.0]),
        ];
        let mut cut: Vec<usize> = Vec::new();
        for (k, (edge, va, vb, origin, dir)) in edges.iter().enumerate() {
            if inside(*va, level) != inside(*vb, level) {
                let t = crossing(*va, *vb, level);
                points
                    .entry(*edge)
                    .or_insert([origin[0] + t * dir[0], origin[1] + t * dir[1]]);
                cut.push(k);
            }
        }
        match cut.len() {
            2 => segments.push((edges[cut[0]].0, edges[cut[1]].0)),
            4 => {
                // Saddle: corners 00 and 11 agree, 10 and 01 agree. Whether the
                // centre joins the 00/11 pair decides the pairing.
                let centre = 0.25 * (v00 + v10 + v01 + v11);
                let joined = inside(centre, level) == inside(v00, level);
                let e = |k: usize| edges[k].0;
                if joined {
                    // 00 and 11 connected through the centre: cut off corners 10, 01.
                    segments.push((e(0), e(1)));
                    segments.push((e(2), e(3)));
                } else {
                    segments.push((e(3), e(0)));
                    segments.push((e(1), e(2)));
                }
            }
            _ => {}
        }
    }
    join(&segments, &points)
}

fn join(segments: &[(Edge, Edge)], points: &HashMap<Edge, LatticePoint>) -> Vec<Vec<LatticePoint>> {
    let mut at: HashMap<Edge, Vec<usize>> = HashMap::new();
    for (s, (a, b)) in segments.iter().enumerate() {
        at.entry(*a).or_default().push(s);
        at.entry(*b).or_default().push(s);
    }
    let mut used = vec![false; segments.len()];
    let mut lines = Vec::new();
    // Open lines first (from an edge point used once), then closed loops.
    let mut starts: Vec<(Edge, usize)> = Vec::new();
    for (s, (a, b)) in segments.iter().enumerate() {
        for e in [a, b] {
            if at[e].len() == 1 {
                starts.push((*e, s));
            }
        }
    }
    starts.sort();
    let loops: Vec<(Edge, usize)> = segments
        .iter()
        .enumerate()
        .map(|(s, (a, _))| (*a, s))
        .collect();
    for (start, first) in starts.into_iter().chain(loops) {
        if used[first] {
            continue;
        }
        let mut line = vec![points[&start]];
        let (mut here, mut seg) = (start, first);
        loop {
            used[seg] = true;
            let (a, b) = segments[seg];
            let next = if a == here { b } else { a };
            line.push(points[&next]);
            here = next;
            match at[&here].iter().find(|&&s| !used[s]) {
                Some(&s) => seg = s,
                None => break,
            }
        }
        lines.push(line);
    }
    lines
}

/// The level lines of a full `nx` x `ny` lattice of values (`values[i][j]`).
pub fn grid_level_lines(values: &[Vec<f64>], level: f64) -> Vec<Vec<LatticePoint>> {
    let nx = values.len();
    let ny = values.first().map_or(0, Vec::len);
    let cells: Vec<(i64, i64)> = (0..nx.saturating_sub(1) as i64)
        .flat_map(|i| (0..ny.saturating_sub(1) as i64).map(move |j| (i, j)))
        .collect();
    level_lines(&cells, |i, j| values[i as usize][j as usize], level)
}

/// Where the level crosses the edges between lattice neighbours, in any dimension:
/// `nodes` maps lattice coordinates to values; each pair of nodes one step apart
/// along an axis with one inside and one outside gives a crossing point (lattice
/// coordinates, interpolated linearly).
pub fn edge_crossings(nodes: &HashMap<Vec<i64>, f64>, level: f64) -> Vec<Vec<f64>> {
    let mut keys: Vec<&Vec<i64>> = nodes.keys().collect();
    keys.sort();
    let mut out = Vec::new();
    for a in keys {
        let va = nodes[a];
        for d in 0..a.len() {
            let mut b = a.clone();
            b[d] += 1;
            if let Some(&vb) = nodes.get(&b) {
                if inside(va, level) != inside(vb, level) {
                    let t = crossing(va, vb, level);
                    let mut p: Vec<f64> = a.iter().map(|&c| c as f64).collect();
                    p[d] += t;
                    out.push(p);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_disc_gives_one_closed_loop_on_the_circle() {
        // f = x^2 + y^2 on [-2, 2]^2, 41 x 41 nodes; level 1: the unit circle.
        let n = 41;
        let coord = |i: usize| -2.0 + 4.0 * i as f64 / (n - 1) as f64;
        let values: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| coord(i).powi(2) + coord(j).powi(2))
                    .collect()
            })
            .collect();
        let lines = grid_level_lines(&values, 1.0);
        assert_eq!(lines.len(), 1);
        let line = &lines[0];
        assert_eq!(line.first(), line.last(), "closed");
        let to_xy = |p: &LatticePoint| {
            let s = 4.0 / (n - 1) as f64;
            (-2.0 + s * p[0], -2.0 + s * p[1])
        };
        for p in line {
            let (x, y) = to_xy(p);
            let r = (x * x + y * y).sqrt();
            // Linear interpolation of r^2 over a step of 0.1: error below 0.01.
            assert!((r - 1.0).abs() < 0.01, "r = {r}");
        }
        // Enclosed area (shoelace) close to pi.
        let area: f64 = line
            .windows(2)
            .map(|w| {
                let (a, b) = (to_xy(&w[0]), to_xy(&w[1]));
                a.0 * b.1 - b.0 * a.1
            })
            .sum::<f64>()
            .abs()
            / 2.0;
        assert!((area - std::f64::consts::PI).abs() < 0.02, "area {area}");
    }

    #[test]
    fn a_straight_level_crosses_at_the_interpolated_place() {
        // f = i (values 0, 1, 2, 3 along i), level 1.25: the line i = 1.25.
        let values: Vec<Vec<f64>> = (0..4).map(|i| vec![i as f64; 3]).collect();
        let lines = grid_level_lines(&values, 1.25);
        assert_eq!(lines.len(), 1);
        assert_eq!(lines[0].len(), 3);
        assert!(lines[0].iter().all(|p| (p[0] - 1.25).abs() < 1e-15));
        let mut nodes = HashMap::new();
        for i in 0..4 {
            nodes.insert(vec![i], i as f64);
        }
        assert_eq!(edge_crossings(&nodes, 1.25), vec![vec![1.25]]);
    }

    #[test]
    fn saddles_follow_the_centre_value() {
        // Corners 00 and 11 inside (0), 10 and 01 outside (2), centre mean 1.
        let values = vec![vec![0.0, 2.0], vec![2.0, 0.0]];
        // Level 1.5: centre 1 is inside, so 00 and 11 join: the two cut-off corners
        // are 10 and 01, two separate lines.
        let lines = grid_level_lines(&values, 1.5);
        assert_eq!(lines.len(), 2);
        for l in &lines {
            let near_10 = l.iter().all(|p| p[0] >= 0.5 && p[1] <= 0.5);
            let near_01 = l.iter().all(|p| p[0] <= 0.5 && p[1] >= 0.5);
            assert!(near_10 || near_01, "{l:?}");
        }
        // Level 0.5: centre 1 is outside: lines cut off corners 00 and 11.
        let lines = grid_level_lines(&values, 0.5);
        assert_eq!(lines.len(), 2);
        for l in &lines {
            let near_00 = l.iter().all(|p| p[0] <= 0.5 && p[1] <= 0.5);
            let near_11 = l.iter().all(|p| p[0] >= 0.5 && p[1] >= 0.5);
            assert!(near_00 || near_11, "{l:?}");
        }
    }
}
