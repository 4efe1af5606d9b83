//! Where a response is below a threshold (the validity zone: `max RA < threshold`),
//! found with few evaluations.
//!
//! Both strategies work on a lattice over the box of the factors' ranges: every point
//! they evaluate is a lattice node, kept in one cache, so a point shared by two
//! cells or two sub-regions is evaluated once and the run count is the number of
//! distinct points. Points are handed to the evaluator in batches (one per stage), so
//! a parallel evaluator can run a whole batch at once.
//!
//! - [`Strategy::Rsm`], the thesis's algorithm (Fig. 6.5): fit a quadratic surface to
//!   a design over the whole box (the 17-point design in 2-D, a face-centred central
//!   composite design in other dimensions); split every region into `2^k`
//!   sub-regions and fit each; keep a sub-region's surface when its classification
//!   agrees with its parent's on a check lattice (to [`RsmOptions::agreement`]),
//!   otherwise split it again, down to [`RsmOptions::max_depth`]. Then, when the zone
//!   reaches a face of the explored box and [`RsmOptions::bounds`] leaves room,
//!   probe the adjacent box of the same size with a sparse design (the `3^k`
//!   points of levels -1, 0, +1) and explore it the same way when a probe is below the
//!   threshold. A point is inside when the surface of the leaf region holding it is
//!   below the threshold.
//! - [`Strategy::Adaptive`], the project's own: a coarse grid of
//!   [`AdaptiveOptions::cells`] cells per factor, then every cell whose evaluated
//!   nodes (its corners and any node a finer neighbour put on its faces) disagree
//!   about the threshold is split into `2^k` children, until
//!   [`AdaptiveOptions::depth`] levels; a cell whose corners disagree is not split
//!   further once its parent's multilinear interpolant classified its corners rightly
//!   and predicted them to within [`AdaptiveOptions::tolerance`] of their spread (the
//!   boundary is resolved there). Runs concentrate along the boundary: their
//!   number grows with the boundary's size (a curve in 2-D, a surface in 3-D), not
//!   with the box's volume. A point is classified by the leaf cell holding it: by its
//!   corners when they agree, else (a finest cell the boundary crosses) by the
//!   multilinear interpolation of the corner values. Its known limit: a zone, or a
//!   bay of one, smaller than a coarse cell with all corners on one side is missed;
//!   the coarse grid is the resolution of what can be found.
//!
//! Failed evaluations are kept with their message and count as outside (the model's
//! validity there is unknown); the result lists them in [`Zone::warnings`].

use std::collections::{HashMap, HashSet};

use super::contour;
use super::design;
use super::fit::{self, Fit, SurfaceModel};
use super::Factor;

/// The evaluator: responses at a batch of points in natural units, one result per
/// point, in order.
pub type Evaluator<'a> = dyn FnMut(&[Vec<f64>]) -> Vec<Result<f64, String>> + 'a;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    Rsm,
    Adaptive,
}

impl Strategy {
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Rsm => "rsm",
            Strategy::Adaptive => "adaptive",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct AdaptiveOptions {
    /// Cells per factor of the coarse grid.
    pub cells: usize,
    /// Levels of refinement below the coarse grid.
    pub depth: u32,
    /// A cell the boundary crosses is not split further when its parent's
    /// interpolant predicted its corners to within this share of their spread.
    pub tolerance: f64,
}

impl Default for AdaptiveOptions {
    fn default() -> Self {
        AdaptiveOptions {
            cells: 4,
            depth: 3,
            tolerance: 0.2,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct RsmOptions {
    /// Deepest subdivision (sub-regions of `1 / 2^max_depth` of the box per factor).
    pub max_depth: u32,
    /// Share of the check lattice on which a sub-region's surface and its parent's
    /// must classify alike for the sub-region to be kept.
    pub agreement: f64,
    /// Where the search may expand beyond the box (natural units, one per factor);
    /// `None`: it stays in the box.
    pub bounds: Option<Vec<Factor>>,
}

impl Default for RsmOptions {
    fn default() -> Self {
        RsmOptions {
            max_depth: 3,
            agreement: 0.98,
            bounds: None,
        }
    }
}

/// One evaluated point.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Natural units, one value per factor.
    pub point: Vec<f64>,
    pub value: Result<f64, String>,
}

impl Evaluation {
    pub fn inside(&self, threshold: f64) -> bool {
        matches!(self.value, Ok(v) if v < threshold)
    }
}

/// The search's result: every evaluation and what it found.
#[derive(Clone, Debug)]
pub struct Zone {
    pub factors: Vec<Factor>,
    pub threshold: f64,
    pub strategy: Strategy,
    /// Every point evaluated, in the order evaluated; `runs()` of them.
    pub evaluations: Vec<Evaluation>,
    /// Calls of the evaluator.
    pub batches: usize,
    pub warnings: Vec<String>,
    classifier: Classifier,
}

#[derive(Clone, Debug)]
enum Classifier {
    Lattice(LatticeZone),
    Surfaces(SurfaceZone),
}

impl Zone {
    pub fn runs(&self) -> usize {
        self.evaluations.len()
    }

    /// Whether the search puts `x` (natural units) in the zone.
    pub fn inside(&self, x: &[f64]) -> bool {
        match &self.classifier {
            Classifier::Lattice(z) => {
                z.inside(&self.lattice_coordinates(z.lattice, x), self.threshold)
            }
            Classifier::Surfaces(z) => z.inside(x, self.threshold),
        }
    }

    fn lattice_coordinates(&self, lattice: Lattice, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(&self.factors)
            .map(|(v, f)| (v - f.low) / (f.high - f.low) * lattice.n as f64)
            .collect()
    }

    /// The boundary as polylines in natural units (two factors only; empty
    /// otherwise).
    pub fn boundary_polylines(&self) -> Vec<Vec<[f64; 2]>> {
        if self.factors.len() != 2 {
            return Vec::new();
        }
        match &self.classifier {
            Classifier::Lattice(z) => {
                let all = z.lattice.n <= 2048;
                let cells: Vec<(i64, i64)> =
                    z.finest_cells(all).iter().map(|c| (c[0], c[1])).collect();
                let lines =
                    contour::level_lines(&cells, |i, j| z.node_value(&[i, j]), self.threshold);
                lines
                    .into_iter()
                    .map(|l| l.into_iter().map(|p| self.natural2(z.lattice, p)).collect())
                    .collect()
            }
            Classifier::Surfaces(z) => {
                let (grid, to_natural) = z.sample_grid(&self.factors, 2, 201);
                let values: Vec<Vec<f64>> = (0..201)
                    .map(|i| (0..201).map(|j| grid[&vec![i, j]]).collect())
                    .collect();
                contour::grid_level_lines(&values, self.threshold)
                    .into_iter()
                    .map(|l| {
                        l.into_iter()
                            .map(|p| {
                                let x = to_natural(&[p[0], p[1]]);
                                [x[0], x[1]]
                            })
                            .collect()
                    })
                    .collect()
            }
        }
    }

    fn natural2(&self, lattice: Lattice, p: [f64; 2]) -> [f64; 2] {
        let x = lattice.natural_f(&self.factors, &p);
        [x[0], x[1]]
    }

    /// Points on the boundary in natural units, in any dimension: where it crosses
    /// the edges of the finest cells (adaptive) or of a sampling lattice (rsm).
    pub fn boundary_points(&self) -> Vec<Vec<f64>> {
        match &self.classifier {
            Classifier::Lattice(z) => {
                let mut nodes = HashMap::new();
                for c in z.finest_cells(false) {
                    for corner in corners(&c, 1) {
                        let v = z.node_value(&corner);
                        nodes.insert(corner, v);
                    }
                }
                contour::edge_crossings(&nodes, self.threshold)
                    .iter()
                    .map(|p| z.lattice.natural_f(&self.factors, p))
                    .collect()
            }
            Classifier::Surfaces(z) => {
                let k = self.factors.len();
                let per = match k {
                    1 => 201,
                    2 => 101,
                    3 => 21,
                    _ => 9,
                };
                let (grid, to_natural) = z.sample_grid(&self.factors, k, per);
                contour::edge_crossings(&grid, self.threshold)
                    .iter()
                    .map(|p| to_natural(p))
                    .collect()
            }
        }
    }
}

/// A lattice of `n` steps per factor over the factors' box (nodes `0..=n`; nodes
/// outside are beyond the box, for the rsm expansion).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Lattice {
    n: i64,
}

impl Lattice {
    fn natural_f(&self, factors: &[Factor], node: &[f64]) -> Vec<f64> {
        node.iter()
            .zip(factors)
            .map(|(&i, f)| {
                let t = i / self.n as f64;
                (1.0 - t) * f.low + t * f.high
            })
            .collect()
    }

    fn natural(&self, factors: &[Factor], node: &[i64]) -> Vec<f64> {
        let f: Vec<f64> = node.iter().map(|&i| i as f64).collect();
        self.natural_f(factors, &f)
    }
}

/// Evaluated lattice nodes: the cache every strategy goes through.
#[derive(Clone, Debug, Default)]
struct Nodes {
    values: HashMap<Vec<i64>, f64>,
}

impl Nodes {
    /// The response at a node; failures and unknown nodes are `+inf` (outside).
    fn value(&self, node: &[i64]) -> f64 {
        self.values.get(node).copied().unwrap_or(f64::INFINITY)
    }
}

struct Search<'e, 'a> {
    factors: Vec<Factor>,
    lattice: Lattice,
    threshold: f64,
    nodes: Nodes,
    evaluations: Vec<Evaluation>,
    batches: usize,
    failures: usize,
    evaluate: &'e mut Evaluator<'a>,
}

impl<'e, 'a> Search<'e, 'a> {
    /// A search over `lattice` with nothing evaluated yet.
    fn new(
        factors: &[Factor],
        lattice: Lattice,
        threshold: f64,
        evaluate: &'e mut Evaluator<'a>,
    ) -> Self {
        Search {
            factors: factors.to_vec(),
            lattice,
            threshold,
            nodes: Nodes::default(),
            evaluations: Vec::new(),
            batches: 0,
            failures: 0,
            evaluate,
        }
    }

    /// Evaluates the nodes not yet known, in one batch.
    fn ensure(&mut self, wanted: impl IntoIterator<Item = Vec<i64>>) -> Result<(), String> {
        let mut seen = HashSet::new();
        let mut new: Vec<Vec<i64>> = wanted
            .into_iter()
            .filter(|n| !self.nodes.values.contains_key(n) && seen.insert(n.clone()))
            .collect();
        // In lattice order, whatever order the caller's sets gave: the evaluated
        // points, and so the written files, are the same from run to run.
        new.sort_unstable();
        if new.is_empty() {
            return Ok(());
        }
        let points: Vec<Vec<f64>> = new
            .iter()
            .map(|n| self.lattice.natural(&self.factors, n))
            .collect();
        let results = (self.evaluate)(&points);
        self.batches += 1;
        if results.len() != points.len() {
            return Err(format!(
                "the evaluator returned {} results for {} points",
                results.len(),
                points.len()
            ));
        }
        for ((node, point), value) in new.into_iter().zip(points).zip(results) {
            let v = match &value {
                Ok(v) if !v.is_nan() => *v,
                Ok(_) => {
                    self.failures += 1;
                    f64::INFINITY
                }
                Err(_) => {
                    self.failures += 1;
                    f64::INFINITY
                }
            };
            self.nodes.values.insert(node, v);
            self.evaluations.push(Evaluation { point, value });
        }
        Ok(())
    }

    fn finish(self, strategy: Strategy, classifier: Classifier, mut warnings: Vec<String>) -> Zone {
        if self.failures > 0 {
            warnings.insert(
                0,
                format!(
                    "{} of {} evaluations failed or gave no number; they count as outside",
                    self.failures,
                    self.evaluations.len()
                ),
            );
        }
        Zone {
            factors: self.factors,
            threshold: self.threshold,
            strategy,
            evaluations: self.evaluations,
            batches: self.batches,
            warnings,
            classifier,
        }
    }
}

fn check_inputs(factors: &[Factor], threshold: f64) -> Result<(), String> {
    if factors.is_empty() {
        return Err("a zone search needs at least one range, e.g. --range omega=1:12".into());
    }
    for f in factors {
        Factor::new(&f.name, f.low, f.high)?;
    }
    super::check_distinct(factors)?;
    if !threshold.is_finite() {
        return Err(format!(
            "the threshold must be a finite number, got {threshold}"
        ));
    }
    Ok(())
}

/// The `2^k` corners of the cell at `origin` with side `size`.
fn corners(origin: &[i64], size: i64) -> Vec<Vec<i64>> {
    let k = origin.len();
    (0..1usize << k)
        .map(|b| {
            (0..k)
                .map(|j| origin[j] + if b >> j & 1 == 1 { size } else { 0 })
                .collect()
        })
        .collect()
}

/// Every lattice node in the closed cell.
fn closure(origin: &[i64], size: i64) -> Vec<Vec<i64>> {
    let k = origin.len();
    let per = (size + 1) as usize;
    (0..per.pow(k as u32))
        .map(|mut r| {
            (0..k)
                .map(|j| {
                    let d = (r % per) as i64;
                    r /= per;
                    origin[j] + d
                })
                .collect()
        })
        .collect()
}

// ---------------------------------------------------------------- adaptive

/// The adaptive search; see the module documentation.
pub fn adaptive(
    factors: &[Factor],
    threshold: f64,
    options: &AdaptiveOptions,
    evaluate: &mut Evaluator<'_>,
) -> Result<Zone, String> {
    check_inputs(factors, threshold)?;
    let k = factors.len();
    if !(options.tolerance.is_finite() && options.tolerance >= 0.0) {
        return Err(format!(
            "the tolerance must be a number >= 0, got {}",
            options.tolerance
        ));
    }
    if options.cells == 0 {
        return Err("the coarse grid needs at least one cell per factor".into());
    }
    if options.depth > 12 {
        return Err(format!(
            "refinement depth {} is too deep; at most 12",
            options.depth
        ));
    }
    let coarse = 1i64 << options.depth;
    let cells = options.cells as i64;
    let budget = (cells as f64 + 1.0).powi(k as i32);
    if budget > 1e6 {
        return Err(format!(
            "a coarse grid of {cells} cells per factor in {k} factors needs {budget:.0} runs; use fewer cells"
        ));
    }
    let lattice = Lattice { n: cells * coarse };
    let mut search = Search::new(factors, lattice, threshold, evaluate);
    let mut leaves: HashSet<(Vec<i64>, i64)> = closure(&vec![0; k], cells - 1)
        .into_iter()
        .map(|c| (c.iter().map(|i| i * coarse).collect(), coarse))
        .collect();
    let mut refined = HashSet::new();
    search.ensure(leaves.iter().flat_map(|(o, s)| corners(o, *s)))?;
    loop {
        let mut split: Vec<(Vec<i64>, i64)> = leaves
            .iter()
            .filter(|(o, s)| {
                *s > 1 && needs_split(&search.nodes, o, *s, coarse, threshold, options.tolerance)
            })
            .cloned()
            .collect();
        if split.is_empty() {
            break;
        }
        split.sort();
        let mut children = Vec::new();
        for cell in split {
            leaves.remove(&cell);
            let (o, s) = &cell;
            let half = s / 2;
            for c in corners(o, half) {
                children.push((c, half));
            }
            refined.insert(cell);
        }
        search.ensure(children.iter().flat_map(|(o, s)| corners(o, *s)))?;
        leaves.extend(children);
    }
    let zone = LatticeZone {
        lattice,
        nodes: search.nodes.clone(),
        coarse,
        cells_per_factor: cells,
        refined,
        threshold,
    };
    Ok(search.finish(Strategy::Adaptive, Classifier::Lattice(zone), Vec::new()))
}

/// Whether a leaf cell is split: when its evaluated nodes (corners, and nodes a finer
/// neighbour put on its faces) fall on both sides of the threshold, unless its own
/// corners disagree and the multilinear interpolant of its parent cell already
/// classified every one of them rightly and to within `tolerance` times the spread of
/// their values: then the boundary is resolved there, and the leaf is classified by
/// interpolating its corners.
fn needs_split(
    nodes: &Nodes,
    origin: &[i64],
    size: i64,
    coarse: i64,
    threshold: f64,
    tolerance: f64,
) -> bool {
    let (mut inside, mut outside) = (false, false);
    for n in closure(origin, size) {
        if let Some(v) = nodes.values.get(&n) {
            if *v < threshold {
                inside = true;
            } else {
                outside = true;
            }
        }
    }
    if !(inside && outside) {
        return false;
    }
    if size == coarse {
        return true;
    }
    let own: Vec<Vec<i64>> = corners(origin, size);
    let classes: Vec<bool> = own.iter().map(|c| nodes.value(c) < threshold).collect();
    let corners_disagree = classes.iter().any(|b| *b) && !classes.iter().all(|b| *b);
    if !corners_disagree {
        // The boundary crosses a face between corners that agree: refine.
        return true;
    }
    let parent_size = 2 * size;
    let parent: Vec<i64> = origin
        .iter()
        .map(|o| o - o.rem_euclid(parent_size))
        .collect();
    let values: Vec<f64> = own.iter().map(|c| nodes.value(c)).collect();
    let spread = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - values.iter().cloned().fold(f64::INFINITY, f64::min);
    own.iter()
        .zip(&classes)
        .zip(&values)
        .any(|((c, class), actual)| {
            let u: Vec<f64> = c.iter().map(|&i| i as f64).collect();
            match interpolate(nodes, &parent, parent_size, &u) {
                Some(v) => (v < threshold) != *class || (v - actual).abs() > tolerance * spread,
                None => true,
            }
        })
}

/// The multilinear interpolant of a cell's corner values at lattice coordinates
/// `u`; `None` when a corner is unknown or failed.
fn interpolate(nodes: &Nodes, origin: &[i64], size: i64, u: &[f64]) -> Option<f64> {
    let t: Vec<f64> = u
        .iter()
        .zip(origin)
        .map(|(x, o)| ((x - *o as f64) / size as f64).clamp(0.0, 1.0))
        .collect();
    let mut sum = 0.0;
    for (b, c) in corners(origin, size).iter().enumerate() {
        let v = nodes.value(c);
        if !v.is_finite() {
            return None;
        }
        let w: f64 = t
            .iter()
            .enumerate()
            .map(|(j, tj)| if b >> j & 1 == 1 { *tj } else { 1.0 - tj })
            .product();
        sum += w * v;
    }
    Some(sum)
}

#[derive(Clone, Debug)]
struct LatticeZone {
    lattice: Lattice,
    nodes: Nodes,
    /// Side of a coarse cell in lattice steps (`2^depth`).
    coarse: i64,
    cells_per_factor: i64,
    /// Cells that were split: (origin, side).
    refined: HashSet<(Vec<i64>, i64)>,
    threshold: f64,
}

impl LatticeZone {
    /// The leaf cell holding lattice coordinates `u`.
    fn leaf(&self, u: &[f64]) -> (Vec<i64>, i64) {
        let mut size = self.coarse;
        let mut origin: Vec<i64> = u
            .iter()
            .map(|&x| ((x / size as f64).floor() as i64).clamp(0, self.cells_per_factor - 1) * size)
            .collect();
        while self.refined.contains(&(origin.clone(), size)) {
            let half = size / 2;
            origin = origin
                .iter()
                .zip(u)
                .map(|(&o, &x)| if x >= (o + half) as f64 { o + half } else { o })
                .collect();
            size = half;
        }
        (origin, size)
    }

    fn inside(&self, u: &[f64], threshold: f64) -> bool {
        let (origin, size) = self.leaf(u);
        let values: Vec<f64> = corners(&origin, size)
            .iter()
            .map(|c| self.nodes.value(c))
            .collect();
        let ins: Vec<bool> = values.iter().map(|v| *v < threshold).collect();
        if ins.iter().all(|b| *b) {
            return true;
        }
        if ins.iter().all(|b| !*b) {
            return false;
        }
        // A cell the boundary crosses: multilinear interpolation of the corner
        // values; with a failed corner (+inf), the nearest corner decides.
        match interpolate(&self.nodes, &origin, size, u) {
            Some(v) => v < threshold,
            None => {
                let b: usize = u
                    .iter()
                    .zip(&origin)
                    .enumerate()
                    .map(|(j, (x, o))| usize::from(x - *o as f64 >= 0.5 * size as f64) << j)
                    .sum();
                ins[b]
            }
        }
    }

    /// The value at a finest-lattice node: evaluated, else interpolated in the leaf
    /// holding it.
    fn node_value(&self, node: &[i64]) -> f64 {
        if let Some(v) = self.nodes.values.get(node) {
            return *v;
        }
        let u: Vec<f64> = node.iter().map(|&i| i as f64).collect();
        let (origin, size) = self.leaf(&u);
        interpolate(&self.nodes, &origin, size, &u).unwrap_or(f64::INFINITY)
    }

    /// The finest cells (side 1) near the boundary: those inside leaves whose corners
    /// disagree, and (in 2-D, where lines must join) every cell of the lattice.
    fn finest_cells(&self, all: bool) -> Vec<Vec<i64>> {
        let k = self.nodes.values.keys().next().map_or(0, Vec::len);
        if all {
            return closure(&vec![0; k], self.lattice.n - 1);
        }
        let mut cells: Vec<Vec<i64>> = self
            .mixed_leaves()
            .iter()
            .flat_map(|(o, s)| closure(o, s - 1))
            .collect();
        cells.sort();
        cells.dedup();
        cells
    }

    fn mixed_leaves(&self) -> Vec<(Vec<i64>, i64)> {
        let k = self.nodes.values.keys().next().map_or(0, Vec::len);
        let mut out = Vec::new();
        let mut stack: Vec<(Vec<i64>, i64)> = closure(&vec![0; k], self.cells_per_factor - 1)
            .into_iter()
            .map(|c| (c.iter().map(|i| i * self.coarse).collect(), self.coarse))
            .collect();
        while let Some(cell) = stack.pop() {
            if self.refined.contains(&cell) {
                let half = cell.1 / 2;
                stack.extend(corners(&cell.0, half).into_iter().map(|o| (o, half)));
                continue;
            }
            let ins: Vec<bool> = corners(&cell.0, cell.1)
                .iter()
                .map(|n| self.nodes.value(n) < self.threshold)
                .collect();
            if ins.iter().any(|b| *b) && !ins.iter().all(|b| *b) {
                out.push(cell);
            }
        }
        out
    }
}

// ---------------------------------------------------------------- rsm

/// A region's accepted surface: the box in natural units and its fit (`None` when
/// its design could not be fitted: counted outside).
#[derive(Clone, Debug)]
struct Leaf {
    low: Vec<f64>,
    high: Vec<f64>,
    fit: Option<Fit>,
}

#[derive(Clone, Debug)]
struct SurfaceZone {
    leaves: Vec<Leaf>,
}

impl SurfaceZone {
    fn value(&self, x: &[f64]) -> f64 {
        let holds = |l: &Leaf| {
            x.iter()
                .zip(l.low.iter().zip(&l.high))
                .all(|(v, (lo, hi))| *v >= *lo - 1e-12 * (hi - lo) && *v <= *hi + 1e-12 * (hi - lo))
        };
        match self.leaves.iter().find(|l| holds(l)) {
            Some(Leaf { fit: Some(f), .. }) => f.predict(x),
            _ => f64::INFINITY,
        }
    }

    fn inside(&self, x: &[f64], threshold: f64) -> bool {
        self.value(x) < threshold
    }

    /// The piecewise surface sampled on `per` nodes per factor over the leaves'
    /// bounding box, and the map from lattice coordinates to natural units.
    #[allow(clippy::type_complexity)]
    fn sample_grid(
        &self,
        factors: &[Factor],
        k: usize,
        per: usize,
    ) -> (HashMap<Vec<i64>, f64>, Box<dyn Fn(&[f64]) -> Vec<f64>>) {
        let mut low: Vec<f64> = factors.iter().map(|f| f.low).collect();
        let mut high: Vec<f64> = factors.iter().map(|f| f.high).collect();
        for l in &self.leaves {
            for j in 0..k {
                low[j] = low[j].min(l.low[j]);
                high[j] = high[j].max(l.high[j]);
            }
        }
        let steps = (per - 1) as f64;
        let to_natural = move |p: &[f64]| -> Vec<f64> {
            p.iter()
                .enumerate()
                .map(|(j, &i)| {
                    let t = i / steps;
                    (1.0 - t) * low[j] + t * high[j]
                })
                .collect()
        };
        let grid = closure(&vec![0; k], per as i64 - 1)
            .into_iter()
            .map(|n| {
                let f: Vec<f64> = n.iter().map(|&i| i as f64).collect();
                let v = self.value(&to_natural(&f));
                (n, v)
            })
            .collect();
        (grid, Box::new(to_natural))
    }
}

/// The design of one region in coded units: the 17-point design for two factors,
/// five levels for one, a face-centred central composite design with one centre
/// point for three or more.
fn region_design(k: usize) -> Vec<Vec<f64>> {
    match k {
        1 => [-1.0, -0.5, 0.0, 0.5, 1.0]
            .iter()
            .map(|c| vec![*c])
            .collect(),
        2 => design::thesis17().coded,
        _ => {
            design::central_composite(k, design::Alpha::FaceCentred, 1)
                .expect("k >= 3 is a valid CCD")
                .coded
        }
    }
}

/// A cubic region of the lattice.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct Region {
    origin: Vec<i64>,
    size: i64,
}

impl Region {
    fn node(&self, coded: &[f64]) -> Vec<i64> {
        self.origin
            .iter()
            .zip(coded)
            .map(|(o, c)| o + ((c + 1.0) * 0.5 * self.size as f64).round() as i64)
            .collect()
    }

    fn children(&self) -> Vec<Region> {
        let half = self.size / 2;
        corners(&self.origin, half)
            .into_iter()
            .map(|origin| Region { origin, size: half })
            .collect()
    }

    fn factors(&self, lattice: Lattice, factors: &[Factor]) -> Vec<Factor> {
        let lo = lattice.natural(factors, &self.origin);
        let far: Vec<i64> = self.origin.iter().map(|o| o + self.size).collect();
        let hi = lattice.natural(factors, &far);
        factors
            .iter()
            .zip(lo.iter().zip(hi))
            .map(|(f, (l, h))| Factor {
                name: f.name.clone(),
                low: *l,
                high: h,
            })
            .collect()
    }
}

/// Nodes per factor of the lattice on which a region's surface is compared with its
/// parent's.
fn check_nodes(k: usize) -> usize {
    match k {
        1 => 41,
        2 => 11,
        3 => 6,
        _ => 4,
    }
}

fn check_points(region_factors: &[Factor]) -> Vec<Vec<f64>> {
    let k = region_factors.len();
    let per = check_nodes(k);
    closure(&vec![0; k], per as i64 - 1)
        .into_iter()
        .map(|n| {
            n.iter()
                .zip(region_factors)
                .map(|(&i, f)| f.natural(2.0 * i as f64 / (per - 1) as f64 - 1.0))
                .collect()
        })
        .collect()
}

/// The thesis's response-surface search; see the module documentation.
pub fn rsm(
    factors: &[Factor],
    threshold: f64,
    options: &RsmOptions,
    evaluate: &mut Evaluator<'_>,
) -> Result<Zone, String> {
    check_inputs(factors, threshold)?;
    let k = factors.len();
    if options.max_depth > 8 {
        return Err(format!(
            "subdivision depth {} is too deep; at most 8",
            options.max_depth
        ));
    }
    if !(0.0..=1.0).contains(&options.agreement) {
        return Err(format!(
            "agreement must lie in [0, 1], got {}",
            options.agreement
        ));
    }
    if k > 6 {
        return Err(format!(
            "the response-surface search handles up to 6 factors, got {k}"
        ));
    }
    if let Some(b) = &options.bounds {
        if b.len() != k {
            return Err(format!("{} bounds for {k} factors", b.len()));
        }
        for (f, g) in factors.iter().zip(b) {
            if g.low > f.low || g.high < f.high {
                return Err(format!(
                    "the bounds of `{}` ({}:{}) must contain its range ({}:{})",
                    f.name, g.low, g.high, f.low, f.high
                ));
            }
        }
    }
    let size = 4i64 << options.max_depth;
    let lattice = Lattice { n: size };
    let mut search = Search::new(factors, lattice, threshold, evaluate);
    let design = region_design(k);
    let mut warnings = Vec::new();
    let mut leaves: Vec<Leaf> = Vec::new();
    let mut visited: HashSet<Vec<i64>> = HashSet::new();
    let mut roots = vec![Region {
        origin: vec![0; k],
        size,
    }];
    visited.insert(vec![0; k]);
    while let Some(root) = roots.pop() {
        let first_leaf = leaves.len();
        explore(
            &mut search,
            &root,
            &design,
            options,
            &mut leaves,
            &mut warnings,
        )?;
        let Some(bounds) = &options.bounds else {
            continue;
        };
        // Expansion: faces of this root region that the zone reaches.
        let root_leaves = SurfaceZone {
            leaves: leaves[first_leaf..].to_vec(),
        };
        let root_factors = root.factors(lattice, factors);
        let mut probes = Vec::new();
        for j in 0..k {
            for side in [-1.0, 1.0] {
                let mut origin = root.origin.clone();
                origin[j] += if side > 0.0 { size } else { -size };
                if visited.contains(&origin) {
                    continue;
                }
                let reaches = check_points(&root_factors)
                    .into_iter()
                    .filter(|p| (root_factors[j].coded(p[j]) - side).abs() < 1e-9)
                    .any(|p| root_leaves.inside(&p, threshold));
                if !reaches {
                    continue;
                }
                let candidate = Region {
                    origin: origin.clone(),
                    size,
                };
                let fits = candidate
                    .factors(lattice, factors)
                    .iter()
                    .zip(bounds)
                    .all(|(f, b)| {
                        f.low >= b.low - 1e-12 * (b.high - b.low)
                            && f.high <= b.high + 1e-12 * (b.high - b.low)
                    });
                if !fits {
                    warnings.push(format!(
                        "the zone reaches the {} face of `{}` but the bounds leave no room for an adjacent region of the same size",
                        if side > 0.0 { "upper" } else { "lower" },
                        factors[j].name
                    ));
                    continue;
                }
                visited.insert(origin);
                probes.push(candidate);
            }
        }
        // Sparse probe of each adjacent region: the 3^k design of levels -1, 0, +1
        // (the points on the shared face are known already).
        let sparse: Vec<Vec<f64>> = closure(&vec![-1; k], 2)
            .into_iter()
            .map(|c| c.iter().map(|&v| v as f64).collect())
            .collect();
        search.ensure(probes.iter().flat_map(|r| sparse.iter().map(|c| r.node(c))))?;
        for r in probes {
            if sparse
                .iter()
                .any(|c| search.nodes.value(&r.node(c)) < threshold)
            {
                roots.push(r);
            } else {
                let f = r.factors(lattice, factors);
                leaves.push(Leaf {
                    low: f.iter().map(|f| f.low).collect(),
                    high: f.iter().map(|f| f.high).collect(),
                    fit: None,
                });
            }
        }
    }
    Ok(search.finish(
        Strategy::Rsm,
        Classifier::Surfaces(SurfaceZone { leaves }),
        warnings,
    ))
}

/// Fits the root region, then splits breadth first: one batch of designs per level.
fn explore(
    search: &mut Search<'_, '_>,
    root: &Region,
    design: &[Vec<f64>],
    options: &RsmOptions,
    leaves: &mut Vec<Leaf>,
    warnings: &mut Vec<String>,
) -> Result<(), String> {
    // (region, parent surface, depth)
    let mut level: Vec<(Region, Option<Fit>, u32)> = vec![(root.clone(), None, 0)];
    while !level.is_empty() {
        search.ensure(
            level
                .iter()
                .flat_map(|(r, _, _)| design.iter().map(|c| r.node(c))),
        )?;
        let mut next = Vec::new();
        for (region, parent, depth) in level {
            let region_factors = region.factors(search.lattice, &search.factors);
            let nodes: Vec<Vec<i64>> = design.iter().map(|c| region.node(c)).collect();
            let (points, values): (Vec<Vec<f64>>, Vec<f64>) = nodes
                .iter()
                .map(|n| {
                    (
                        search.lattice.natural(&search.factors, n),
                        search.nodes.value(n),
                    )
                })
                .filter(|(_, v)| v.is_finite())
                .unzip();
            let surface = match fit::fit(&region_factors, &points, &values, SurfaceModel::Quadratic)
            {
                Ok(f) => Some(f),
                Err(e) => {
                    warnings.push(format!(
                        "region {}: no surface ({e}); counted outside",
                        describe(&region_factors)
                    ));
                    None
                }
            };
            let agrees = match (&parent, &surface) {
                (Some(p), Some(s)) => {
                    let checks = check_points(&region_factors);
                    let same = checks
                        .iter()
                        .filter(|x| {
                            (p.predict(x) < search.threshold) == (s.predict(x) < search.threshold)
                        })
                        .count();
                    same as f64 >= options.agreement * checks.len() as f64
                }
                // The root region is always split (Fig. 6.5: divide into smaller
                // zones); a region without a surface cannot be judged.
                _ => false,
            };
            if agrees || depth >= options.max_depth || surface.is_none() && depth > 0 {
                leaves.push(Leaf {
                    low: region_factors.iter().map(|f| f.low).collect(),
                    high: region_factors.iter().map(|f| f.high).collect(),
                    fit: surface,
                });
            } else {
                for child in region.children() {
                    next.push((child, surface.clone(), depth + 1));
                }
            }
        }
        level = next;
    }
    Ok(())
}

fn describe(factors: &[Factor]) -> String {
    factors
        .iter()
        .map(|f| format!("{}={}:{}", f.name, f.low, f.high))
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(k: usize) -> Vec<Factor> {
        ["x", "y", "z", "w"][..k]
            .iter()
            .map(|n| Factor::new(n, -1.0, 1.0).unwrap())
            .collect()
    }

    /// A counting evaluator of `f` that also checks no point is evaluated twice.
    struct Counter {
        seen: Vec<Vec<f64>>,
    }

    impl Counter {
        fn run<'a>(
            &'a mut self,
            f: &'a dyn Fn(&[f64]) -> f64,
        ) -> impl FnMut(&[Vec<f64>]) -> Vec<Result<f64, String>> + 'a {
            move |pts: &[Vec<f64>]| {
                pts.iter()
                    .map(|p| {
                        assert!(!self.seen.contains(p), "{p:?} evaluated twice");
                        self.seen.push(p.clone());
                        Ok(f(p))
                    })
                    .collect()
            }
        }
    }

    fn distance(c: &[f64]) -> impl Fn(&[f64]) -> f64 + '_ {
        move |p: &[f64]| {
            p.iter()
                .zip(c)
                .map(|(x, c)| (x - c).powi(2))
                .sum::<f64>()
                .sqrt()
        }
    }

    /// Share of an `n^k` grid over the box where `zone` and `truth` differ.
    fn misclassified(zone: &Zone, truth: &dyn Fn(&[f64]) -> bool, n: usize) -> f64 {
        let k = zone.factors.len();
        let nodes = closure(&vec![0; k], n as i64 - 1);
        let wrong = nodes
            .iter()
            .filter(|node| {
                let x: Vec<f64> = node
                    .iter()
                    .map(|&i| -1.0 + 2.0 * i as f64 / (n - 1) as f64)
                    .collect();
                zone.inside(&x) != truth(&x)
            })
            .count();
        wrong as f64 / nodes.len() as f64
    }

    #[test]
    fn adaptive_finds_a_disc_with_few_runs() {
        let centre = [0.2, -0.1];
        let r = 0.55;
        let f = distance(&centre);
        let mut counter = Counter { seen: Vec::new() };
        let mut eval = counter.run(&f);
        let zone = adaptive(&square(2), r, &AdaptiveOptions::default(), &mut eval).unwrap();
        drop(eval);
        assert_eq!(zone.runs(), counter.seen.len());
        // The finest lattice is 33 x 33 = 1089 nodes: the search evaluates less
        // than a fifth of them (97 runs when written) and misclassifies less than 1%
        // of a 61 x 61 map (0.54%).
        let truth = |x: &[f64]| f(x) < r;
        let wrong = misclassified(&zone, &truth, 61);
        eprintln!(
            "adaptive disc: {} runs, {wrong:.5} misclassified",
            zone.runs()
        );
        assert!(zone.runs() <= 1089 / 5, "{} runs", zone.runs());
        assert!(wrong < 0.01, "{:.4} misclassified", wrong);
        assert!(zone.inside(&[0.2, -0.1]) && !zone.inside(&[-0.9, 0.9]));
        // One closed boundary line, on the circle to within the interpolation.
        let lines = zone.boundary_polylines();
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert_eq!(lines[0].first(), lines[0].last());
        assert!(lines[0].len() > 40);
        // On the circle to within 1% of the box's width.
        for p in &lines[0] {
            assert!((f(p) - r).abs() < 0.02, "{p:?} at {}", f(p));
        }
        assert!(!zone.boundary_points().is_empty());
        assert!(zone.warnings.is_empty());
    }

    #[test]
    fn adaptive_finds_a_ball_in_three_dimensions() {
        let centre = [0.1, 0.0, -0.15];
        let r = 0.6;
        let f = distance(&centre);
        let mut counter = Counter { seen: Vec::new() };
        let mut eval = counter.run(&f);
        let options = AdaptiveOptions {
            cells: 4,
            depth: 2,
            ..AdaptiveOptions::default()
        };
        let zone = adaptive(&square(3), r, &options, &mut eval).unwrap();
        drop(eval);
        assert_eq!(zone.runs(), counter.seen.len());
        // Finest lattice 17^3 = 4913 nodes; the boundary is a surface, so a larger
        // share of them is needed than in 2-D (1340 when written).
        let wrong = misclassified(&zone, &|x| f(x) < r, 25);
        eprintln!(
            "adaptive ball: {} runs, {wrong:.5} misclassified",
            zone.runs()
        );
        assert!(zone.runs() <= 4913 / 3, "{} runs", zone.runs());
        assert!(wrong < 0.01, "{:.4} misclassified", wrong);
        let points = zone.boundary_points();
        assert!(points.len() > 100);
        for p in &points {
            assert!((f(p) - r).abs() < 0.02, "{p:?} at {}", f(p));
        }
    }

    #[test]
    fn rsm_finds_a_disc_of_a_non_quadratic_response() {
        // Exponential in the distance: no quadratic is exact, so regions must split.
        let centre = [0.2, -0.1];
        let g = |p: &[f64]| 0.05 * (3.0 * (distance(&centre)(p) - 0.55)).exp();
        let mut counter = Counter { seen: Vec::new() };
        let mut eval = counter.run(&g);
        let zone = rsm(&square(2), 0.05, &RsmOptions::default(), &mut eval).unwrap();
        drop(eval);
        assert_eq!(zone.runs(), counter.seen.len());
        let wrong = misclassified(&zone, &|x| g(x) < 0.05, 61);
        eprintln!("rsm disc: {} runs, {wrong:.5} misclassified", zone.runs());
        assert!(
            wrong < 0.01,
            "{wrong:.4} misclassified with {} runs",
            zone.runs()
        );
        // A saving of the thesis's kind against the 61 x 61 map it is scored on
        // (589 runs when written, 16%), far fewer than 17 per finest region.
        assert!(zone.runs() < 61 * 61 / 3, "{} runs", zone.runs());
        assert!(zone.runs() < 17 * 64, "{} runs", zone.runs());
        assert!(!zone.boundary_polylines().is_empty());
    }

    #[test]
    fn rsm_with_a_quadratic_response_keeps_the_first_split() {
        // An exact quadratic: every sub-surface equals the parent, so the search
        // stops after one split (17 + 4 x 17 design points, shared ones once).
        let f = |p: &[f64]| (p[0] - 0.2).powi(2) + (p[1] + 0.1).powi(2);
        let mut counter = Counter { seen: Vec::new() };
        let mut eval = counter.run(&f);
        let zone = rsm(&square(2), 0.3, &RsmOptions::default(), &mut eval).unwrap();
        drop(eval);
        // Parent: 17 points on the 0, +-1/2, +-1 levels; the children's designs
        // (levels in quarters) add 4 x 17 - 17 shared... count exactly: the union
        // of the 5 designs' nodes.
        let mut nodes: HashSet<Vec<i64>> = HashSet::new();
        let root = Region {
            origin: vec![0, 0],
            size: 32,
        };
        for r in std::iter::once(root.clone()).chain(root.children()) {
            for c in design::thesis17().coded {
                nodes.insert(r.node(&c));
            }
        }
        assert_eq!(zone.runs(), nodes.len());
        assert_eq!(misclassified(&zone, &|x| f(x) < 0.3, 61), 0.0);
    }

    #[test]
    fn rsm_expands_into_adjacent_regions_within_the_bounds() {
        // A disc mostly beyond the upper x face of [-1, 1]^2.
        let centre = [1.2, 0.0];
        let f = distance(&centre);
        let options = RsmOptions {
            bounds: Some(vec![
                Factor::new("x", -1.0, 3.0).unwrap(),
                Factor::new("y", -1.0, 1.0).unwrap(),
            ]),
            max_depth: 2,
            ..RsmOptions::default()
        };
        let mut eval = |pts: &[Vec<f64>]| pts.iter().map(|p| Ok(f(p))).collect::<Vec<_>>();
        let zone = rsm(&square(2), 0.5, &options, &mut eval).unwrap();
        assert!(zone.inside(&[1.3, 0.0]), "expanded into x > 1");
        assert!(zone.inside(&[1.2, 0.4]));
        assert!(!zone.inside(&[2.0, 0.0]));
        assert!(zone.evaluations.iter().any(|e| e.point[0] > 1.0));
        // Without bounds, it stays in the box and says nothing beyond.
        let mut eval = |pts: &[Vec<f64>]| pts.iter().map(|p| Ok(f(p))).collect::<Vec<_>>();
        let stay = rsm(
            &square(2),
            0.5,
            &RsmOptions {
                max_depth: 2,
                ..RsmOptions::default()
            },
            &mut eval,
        )
        .unwrap();
        assert!(stay.evaluations.iter().all(|e| e.point[0] <= 1.0));
        assert!(!stay.inside(&[1.3, 0.0]));
        assert!(stay.inside(&[0.9, 0.0]));
    }

    #[test]
    fn rsm_works_in_three_dimensions() {
        let centre = [0.1, 0.0, -0.15];
        let f = distance(&centre);
        let mut eval = |pts: &[Vec<f64>]| pts.iter().map(|p| Ok(f(p))).collect::<Vec<_>>();
        let zone = rsm(
            &square(3),
            0.6,
            &RsmOptions {
                max_depth: 2,
                ..RsmOptions::default()
            },
            &mut eval,
        )
        .unwrap();
        let wrong = misclassified(&zone, &|x| f(x) < 0.6, 21);
        eprintln!("rsm ball: {} runs, {wrong:.5} misclassified", zone.runs());
        assert!(
            wrong < 0.02,
            "{wrong:.4} misclassified with {} runs",
            zone.runs()
        );
        assert!(!zone.boundary_points().is_empty());
    }

    #[test]
    fn failures_count_as_outside_and_are_reported() {
        let f = distance(&[0.0, 0.0]);
        let mut eval = |pts: &[Vec<f64>]| {
            pts.iter()
                .map(|p| {
                    if p[0] > 0.99 {
                        Err("solver failed".to_string())
                    } else {
                        Ok(f(p))
                    }
                })
                .collect::<Vec<_>>()
        };
        let zone = adaptive(&square(2), 0.5, &AdaptiveOptions::default(), &mut eval).unwrap();
        assert!(zone.warnings[0].contains("failed"), "{:?}", zone.warnings);
        assert!(zone
            .evaluations
            .iter()
            .any(|e| e.value.is_err() && !e.inside(0.5)));
        assert!(zone.inside(&[0.0, 0.0]));
    }

    #[test]
    fn bad_inputs_are_refused() {
        let mut eval = |pts: &[Vec<f64>]| pts.iter().map(|_| Ok(0.0)).collect::<Vec<_>>();
        let e = adaptive(&[], 0.05, &AdaptiveOptions::default(), &mut eval).unwrap_err();
        assert!(e.contains("at least one range"), "{e}");
        let e = adaptive(&square(2), f64::NAN, &AdaptiveOptions::default(), &mut eval).unwrap_err();
        assert!(e.contains("threshold"), "{e}");
        let flat = [Factor {
            name: "x".into(),
            low: 1.0,
            high: 1.0,
        }];
        let e = rsm(&flat, 0.05, &RsmOptions::default(), &mut eval).unwrap_err();
        assert!(e.contains("no width"), "{e}");
        let mut short = |_: &[Vec<f64>]| vec![Ok(0.0)];
        let e = adaptive(&square(2), 0.05, &AdaptiveOptions::default(), &mut short).unwrap_err();
        assert!(e.contains("returned 1 results"), "{e}");
    }
}
