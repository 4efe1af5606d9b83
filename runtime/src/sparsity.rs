//! Sparse Jacobians: the structural pattern of `d dx_i / d x_j`, structurally
//! orthogonal column groups (a greedy colouring), and the compressed evaluation that
//! takes one forward-mode pass per group instead of one per state.
//!
//! Guarantees:
//! - A [`Pattern`] lists, for every row, the columns that may be nonzero, sorted and
//!   without repeats; a model's pattern is structural (what its equations read), so
//!   every entry the dense [`Model::jacobian`] can make nonzero is in it.
//! - [`ColumnGroups::colour`] never gives two columns that share a row the same
//!   group, so in the directional derivative `J v` with `v` the indicator of one
//!   group, each row holds exactly one entry of that group: the compressed Jacobian
//!   equals the dense one (up to the sums of exact zeros a forward pass adds).
//! - [`CompressedJacobian::evaluate`] allocates nothing.

use crate::model::Model;

/// Row-compressed sparsity pattern of an `n x n` Jacobian, borrowed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PatternRef<'a> {
    /// Row `i`'s columns are `columns[row_starts[i]..row_starts[i + 1]]`; `n + 1`
    /// entries.
    pub row_starts: &'a [usize],
    pub columns: &'a [usize],
}

/// Row-compressed sparsity pattern, owned.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Pattern {
    pub row_starts: Vec<usize>,
    pub columns: Vec<usize>,
}

impl Pattern {
    /// The pattern of the rows given as column lists (each sorted and unique).
    pub fn from_rows<R: AsRef<[usize]>>(rows: &[R]) -> Pattern {
        let mut row_starts = Vec::with_capacity(rows.len() + 1);
        let mut columns = Vec::new();
        row_starts.push(0);
        for r in rows {
            columns.extend_from_slice(r.as_ref());
            row_starts.push(columns.len());
        }
        Pattern {
            row_starts,
            columns,
        }
    }

    pub fn as_ref(&self) -> PatternRef<'_> {
        PatternRef {
            row_starts: &self.row_starts,
            columns: &self.columns,
        }
    }
}

impl<'a> PatternRef<'a> {
    /// Number of rows (and columns: the Jacobian is square).
    pub fn n(&self) -> usize {
        self.row_starts.len().saturating_sub(1)
    }

    /// Number of structural nonzeros.
    pub fn nnz(&self) -> usize {
        self.columns.len()
    }

    /// The columns of row `i`.
    pub fn row(&self, i: usize) -> &'a [usize] {
        &self.columns[self.row_starts[i]..self.row_starts[i + 1]]
    }

    /// Whether the pattern is well formed for an `n x n` matrix: `n + 1` monotone row
    /// starts ending at the column count, every row sorted, unique and below `n`.
    pub fn is_valid(&self, n: usize) -> bool {
        self.row_starts.len() == n + 1
            && self.row_starts.first() == Some(&0)
            && self.row_starts.last() == Some(&self.columns.len())
            && self.row_starts.windows(2).all(|w| w[0] <= w[1])
            && (0..n).all(|i| {
                let r = self.row(i);
                r.windows(2).all(|w| w[0] < w[1]) && r.iter().all(|&j| j < n)
            })
    }
}

/// Structurally orthogonal column groups: columns of one group share no row.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ColumnGroups {
    /// The group of each column.
    pub colour: Vec<usize>,
    /// Number of groups.
    pub count: usize,
}

impl ColumnGroups {
    /// Greedy distance-2 colouring of the columns in their natural order: each column
    /// takes the smallest group that no column sharing a row with it already has.
    /// For a banded matrix the count is at most the band's width, whatever `n`.
    pub fn colour(p: PatternRef<'_>) -> ColumnGroups {
        let n = p.n();
        // The rows of each column (the transposed pattern).
        let mut col_starts = vec![0usize; n + 1];
        for &j in p.columns {
            col_starts[j + 1] += 1;
        }
        for j in 0..n {
            col_starts[j + 1] += col_starts[j];
        }
        let mut fill = col_starts.clone();
        let mut rows = vec![0usize; p.nnz()];
        for i in 0..n {
            for &j in p.row(i) {
                rows[fill[j]] = i;
                fill[j] += 1;
            }
        }
        const NONE: usize = usize::MAX;
        let mut colour = vec![NONE; n];
        // `forbidden[c] == j` marks group `c` as taken for column `j`.
        let mut forbidden: Vec<usize> = Vec::new();
        let mut count = 0;
        for j in 0..n {
            for &i in &rows[col_starts[j]..col_starts[j + 1]] {
                for &other in p.row(i) {
                    let c = colour[other];
                    if c != NONE {
                        forbidden[c] = j;
                    }
                }
            }
            let c = (0..count).find(|&c| forbidden[c] != j).unwrap_or(count);
            if c == count {
                count += 1;
                forbidden.push(NONE);
            }
            colour[j] = c;
        }
        ColumnGroups { colour, count }
    }

    /// Whether no two columns of one group share a row of `p`.
    pub fn is_orthogonal(&self, p: PatternRef<'_>) -> bool {
        let mut seen = vec![usize::MAX; self.count];
        (0..p.n()).all(|i| {
            p.row(i).iter().all(|&j| {
                let c = self.colour[j];
                let fresh = seen[c] != i;
                seen[c] = i;
                fresh
            })
        })
    }
}

/// The Jacobian of a model with a sparsity pattern, evaluated by one
/// [`Model::jacobian_times`] per column group.
#[derive(Clone, Debug)]
pub struct CompressedJacobian {
    pub pattern: Pattern,
    pub groups: ColumnGroups,
    /// The entries, aligned with `pattern.columns`.
    pub values: Vec<f64>,
    seed: Vec<f64>,
    /// `J v` of each group, group after group (`groups.count * n`).
    products: Vec<f64>,
}

impl CompressedJacobian {
    /// The compressed Jacobian of `model`, or `None` when it has no pattern.
    pub fn for_model(model: &dyn Model) -> Option<CompressedJacobian> {
        let p = model.jacobian_pattern()?;
        let n = model.info().states.len();
        if !p.is_valid(n) {
            return None;
        }
        let groups = ColumnGroups::colour(p);
        Some(CompressedJacobian {
            pattern: Pattern {
                row_starts: p.row_starts.to_vec(),
                columns: p.columns.to_vec(),
            },
            values: vec![0.0; p.nnz()],
            seed: vec![0.0; n],
            products: vec![0.0; groups.count * n],
            groups,
        })
    }

    pub fn n(&self) -> usize {
        self.seed.len()
    }

    /// Fills [`CompressedJacobian::values`] at `(t, x)`.
    pub fn evaluate(&mut self, model: &dyn Model, t: f64, x: &[f64], k: &[f64]) {
        let n = self.n();
        for (c, jv) in self.products.chunks_mut(n.max(1)).enumerate() {
            for (s, &g) in self.seed.iter_mut().zip(&self.groups.colour) {
                *s = if g == c { 1.0 } else { 0.0 };
            }
            model.jacobian_times(t, x, k, &self.seed, jv);
        }
        let p = self.pattern.as_ref();
        for i in 0..n {
            for idx in p.row_starts[i]..p.row_starts[i + 1] {
                let c = self.groups.colour[p.columns[idx]];
                self.values[idx] = self.products[c * n + i];
            }
        }
    }

    /// The entries as a dense row-major matrix (`jac[i * n + j]`), zeros elsewhere.
    pub fn write_dense(&self, jac: &mut [f64]) {
        let n = self.n();
        jac[..n * n].fill(0.0);
        let p = self.pattern.as_ref();
        for i in 0..n {
            for idx in p.row_starts[i]..p.row_starts[i + 1] {
                jac[i * n + p.columns[idx]] = self.values[idx];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tridiagonal pattern of size `n`.
    fn tridiagonal(n: usize) -> Pattern {
        let rows: Vec<Vec<usize>> = (0..n)
            .map(|i| (i.saturating_sub(1)..(i + 2).min(n)).collect())
            .collect();
        Pattern::from_rows(&rows)
    }

    #[test]
    fn tridiagonal_takes_three_groups_at_any_size() {
        for n in [3, 10, 1000] {
            let p = tridiagonal(n);
            assert!(p.as_ref().is_valid(n));
            let g = ColumnGroups::colour(p.as_ref());
            assert_eq!(g.count, 3, "n = {n}");
            assert!(g.is_orthogonal(p.as_ref()));
        }
    }

    #[test]
    fn a_dense_row_forces_one_group_per_column() {
        let rows = vec![vec![0, 1, 2, 3], vec![1], vec![2], vec![3]];
        let p = Pattern::from_rows(&rows);
        let g = ColumnGroups::colour(p.as_ref());
        assert_eq!(g.count, 4);
        assert!(g.is_orthogonal(p.as_ref()));
    }

    #[test]
    fn the_orthogonality_check_catches_a_shared_row() {
        let p = tridiagonal(4);
        let wrong = ColumnGroups {
            colour: vec![0, 1, 0, 1],
            count: 2,
        };
        assert!(!wrong.is_orthogonal(p.as_ref()));
    }

    #[test]
    fn malformed_patterns_are_refused() {
        let unsorted = Pattern::from_rows(&[vec![1, 0], vec![1]]);
        assert!(!unsorted.as_ref().is_valid(2));
        let out_of_range = Pattern::from_rows(&[vec![0, 2], vec![1]]);
        assert!(!out_of_range.as_ref().is_valid(2));
        assert!(!tridiagonal(3).as_ref().is_valid(4));
    }
}
