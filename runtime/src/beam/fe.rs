//! Finite-element modal analysis of a free-free Euler-Bernoulli beam, the independent
//! check of the analytic expansion in [`super`].
//!
//! Two-node Hermite (cubic) beam elements with the consistent mass matrix, assembled
//! free-free (no constraints), and the generalised symmetric eigenproblem
//! `K v = omega^2 M v` solved with nalgebra through the Cholesky factor of `M`
//! (`M = L L^T`, symmetric eigen of `L^-1 K L^-T`, `v = L^-T u`).
//!
//! Guarantees:
//! - Modes are sorted by `omega^2`; the first two are the rigid modes (heave and pitch,
//!   `omega^2` zero up to rounding, reported as `sign(omega^2) sqrt(|omega^2|)`).
//! - Every mode vector is mass-normalised like the analytic shapes,
//!   `v^T M v = rhoA L` (i.e. `integral Y^2 ds = L`), and flexible modes are sign-matched
//!   to the analytic ones: displacement at `s = 0` positive (`Y_n(0) = 2 > 0`).
//! - Displacements between nodes use the element's own Hermite interpolation, so the
//!   shape at any point is the FE solution's, not a re-interpolation.
//! - Frequencies converge to the analytic ones as `h^4` (measured in
//!   `runtime/tests/beam_fe.rs`).
//!
//! Also here: section properties (box, rectangle, given) and the material density in
//! either unit, because `bgc beam` accepts a physical description of the beam.

use nalgebra::{DMatrix, SymmetricEigen};

/// Standard gravity used to convert a weight density (N/m^3) to a mass density.
pub const G: f64 = 9.81;

/// A beam cross-section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Section {
    /// Rectangular hollow box: outer `width` (horizontal) and `height` (vertical), wall
    /// thickness `wall` on all four sides.
    Box { width: f64, height: f64, wall: f64 },
    /// Solid rectangle, `width` horizontal, `height` vertical.
    Rectangle { width: f64, height: f64 },
    /// Area and the second moment for vertical bending given directly.
    Given { area: f64, inertia: f64 },
}

/// Area and second moments of a section (m^2, m^4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionProperties {
    pub area: f64,
    /// About the horizontal axis: the one that resists vertical bending (what `EI`
    /// of the vehicle models uses).
    pub i_about_horizontal: f64,
    /// About the vertical axis (lateral bending); unknown for a given `A`, `I`.
    pub i_about_vertical: Option<f64>,
}

impl Section {
    /// The section's properties, or a message saying which dimension is inconsistent.
    pub fn properties(&self) -> Result<SectionProperties, String> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be a positive number, got {v}"))
            }
        };
        match *self {
            Section::Box {
                width,
                height,
                wall,
            } => {
                positive("box width", width)?;
                positive("box height", height)?;
                positive("box wall thickness", wall)?;
                if 2.0 * wall >= width.min(height) {
                    return Err(format!(
                        "box wall thickness {wall} must be less than half the smaller outer \
                         dimension ({}); use --rect for a solid section",
                        width.min(height)
                    ));
                }
                let (wi, hi) = (width - 2.0 * wall, height - 2.0 * wall);
                Ok(SectionProperties {
                    area: width * height - wi * hi,
                    i_about_horizontal: (width * height.powi(3) - wi * hi.powi(3)) / 12.0,
                    i_about_vertical: Some((height * width.powi(3) - hi * wi.powi(3)) / 12.0),
                })
            }
            Section::Rectangle { width, height } => {
                positive("rectangle width", width)?;
                positive("rectangle height", height)?;
                Ok(SectionProperties {
                    area: width * height,
                    i_about_horizontal: width * height.powi(3) / 12.0,
                    i_about_vertical: Some(height * width.powi(3) / 12.0),
                })
            }
            Section::Given { area, inertia } => {
                positive("area", area)?;
                positive("second moment of area", inertia)?;
                Ok(SectionProperties {
                    area,
                    i_about_horizontal: inertia,
                    i_about_vertical: None,
                })
            }
        }
    }
}

/// A material density with its unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Density {
    /// Mass density, kg/m^3.
    Mass(f64),
    /// Weight density, N/m^3 (divided by [`G`]).
    Weight(f64),
}

impl Density {
    /// Mass density in kg/m^3.
    pub fn mass_density(self) -> f64 {
        match self {
            Density::Mass(rho) => rho,
            Density::Weight(gamma) => gamma / G,
        }
    }
}

/// Stiffness and consistent mass matrices of one Hermite element of length `h`,
/// degrees of freedom `(w1, theta1, w2, theta2)`.
pub fn element_matrices(h: f64, rho_a: f64, ei: f64) -> ([[f64; 4]; 4], [[f64; 4]; 4]) {
    let k = ei / h.powi(3);
    let stiffness = [
        [12.0 * k, 6.0 * h * k, -12.0 * k, 6.0 * h * k],
        [6.0 * h * k, 4.0 * h * h * k, -6.0 * h * k, 2.0 * h * h * k],
        [-12.0 * k, -6.0 * h * k, 12.0 * k, -6.0 * h * k],
        [6.0 * h * k, 2.0 * h * h * k, -6.0 * h * k, 4.0 * h * h * k],
    ];
    let m = rho_a * h / 420.0;
    let mass = [
        [156.0 * m, 22.0 * h * m, 54.0 * m, -13.0 * h * m],
        [
            22.0 * h * m,
            4.0 * h * h * m,
            13.0 * h * m,
            -3.0 * h * h * m,
        ],
        [54.0 * m, 13.0 * h * m, 156.0 * m, -22.0 * h * m],
        [
            -13.0 * h * m,
            -3.0 * h * h * m,
            -22.0 * h * m,
            4.0 * h * h * m,
        ],
    ];
    (stiffness, mass)
}

/// Global free-free stiffness and mass matrices of `elements` equal elements; degree of
/// freedom `2 i` is the displacement and `2 i + 1` the rotation of node `i`.
pub fn assemble(elements: usize, length: f64, rho_a: f64, ei: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let dofs = 2 * (elements + 1);
    let h = length / elements as f64;
    let (ke, me) = element_matrices(h, rho_a, ei);
    let mut k = DMatrix::zeros(dofs, dofs);
    let mut m = DMatrix::zeros(dofs, dofs);
    for e in 0..elements {
        let base = 2 * e;
        for a in 0..4 {
            for b in 0..4 {
                k[(base + a, base + b)] += ke[a][b];
                m[(base + a, base + b)] += me[a][b];
            }
        }
    }
    (k, m)
}

/// The modes of a finite-element free-free beam.
#[derive(Clone, Debug)]
pub struct FeModes {
    pub length: f64,
    pub elements: usize,
    pub rho_a: f64,
    pub ei: f64,
    /// `omega^2` of every mode, ascending (rigid modes first).
    pub omega_squared: Vec<f64>,
    /// Mode vectors as columns, `v^T M v = rhoA L`, in the order of `omega_squared`.
    pub vectors: DMatrix<f64>,
}

/// Solves the free-free FE beam. Errors for non-positive or non-finite inputs, fewer
/// than 1 element, or a mass matrix that is not positive definite.
pub fn free_free_modes(
    length: f64,
    rho_a: f64,
    ei: f64,
    elements: usize,
) -> Result<FeModes, String> {
    for (name, v) in [("length", length), ("rhoA", rho_a), ("EI", ei)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(format!("{name} must be a positive number, got {v}"));
        }
    }
    if elements == 0 {
        return Err("the beam needs at least 1 element".to_string());
    }
    let (k, m) = assemble(elements, length, rho_a, ei);
    let chol = m
        .cholesky()
        .ok_or_else(|| "the FE mass matrix is not positive definite".to_string())?;
    let l = chol.l();
    // A = L^-1 K L^-T = L^-1 (L^-1 K)^T, K symmetric.
    let x = l
        .solve_lower_triangular(&k)
        .ok_or("the Cholesky factor of the mass matrix is singular")?;
    let mut a = l
        .solve_lower_triangular(&x.transpose())
        .ok_or("the Cholesky factor of the mass matrix is singular")?;
    // Remove the rounding asymmetry before the symmetric solver.
    a = (&a + a.transpose()) * 0.5;
    let eigen = SymmetricEigen::new(a);
    let mut order: Vec<usize> = (0..eigen.eigenvalues.len()).collect();
    order.sort_by(|&i, &j| eigen.eigenvalues[i].total_cmp(&eigen.eigenvalues[j]));
    let lt = l.transpose();
    let dofs = k.nrows();
    let mut vectors = DMatrix::zeros(dofs, dofs);
    let mut omega_squared = Vec::with_capacity(dofs);
    let scale = (rho_a * length).sqrt();
    for (col, &i) in order.iter().enumerate() {
        omega_squared.push(eigen.eigenvalues[i]);
        // u is unit, so v = L^-T u has v^T M v = 1.
        let u = eigen.eigenvectors.column(i).into_owned();
        let mut v = lt
            .solve_upper_triangular(&u)
            .ok_or("the Cholesky factor of the mass matrix is singular")?
            * scale;
        if col >= 2 && v[0] < 0.0 {
            v = -v;
        }
        vectors.set_column(col, &v);
    }
    Ok(FeModes {
        length,
        elements,
        rho_a,
        ei,
        omega_squared,
        vectors,
    })
}

impl FeModes {
    /// Number of modes (all degrees of freedom, rigid included).
    pub fn len(&self) -> usize {
        self.omega_squared.len()
    }
    pub fn is_empty(&self) -> bool {
        self.omega_squared.is_empty()
    }
    /// `sign(omega^2) sqrt(|omega^2|)` of mode `index` (0 and 1 rigid), rad/s.
    pub fn omega(&self, index: usize) -> f64 {
        let w2 = self.omega_squared[index];
        w2.signum() * w2.abs().sqrt()
    }
    /// `omega` of flexible mode `n >= 1` (index `n + 1`).
    pub fn flexible_omega(&self, n: usize) -> f64 {
        self.omega(n + 1)
    }
    /// The displacement of mode `index` at `s` in `[0, L]` (clamped), by the
    /// element's Hermite interpolation.
    pub fn displacement(&self, index: usize, s: f64) -> f64 {
        let h = self.length / self.elements as f64;
        let s = s.clamp(0.0, self.length);
        let e = ((s / h).floor() as usize).min(self.elements - 1);
        let xi = (s - e as f64 * h) / h;
        let v = self.vectors.column(index);
        let (w1, t1, w2, t2) = (v[2 * e], v[2 * e + 1], v[2 * e + 2], v[2 * e + 3]);
        let xi2 = xi * xi;
        let xi3 = xi2 * xi;
        w1 * (1.0 - 3.0 * xi2 + 2.0 * xi3)
            + t1 * h * (xi - 2.0 * xi2 + xi3)
            + w2 * (3.0 * xi2 - 2.0 * xi3)
            + t2 * h * (xi3 - xi2)
    }
    /// The shape of flexible mode `n >= 1` at `s`, comparable with
    /// [`super::mode_shape`].
    pub fn flexible_shape(&self, n: usize, s: f64) -> f64 {
        self.displacement(n + 1, s)
    }
}
