//! Activity analysis: relative activity, conditioning, partitions, groups, power
//! balance (the method's sections 2 and 3).
//!
//! Input is a [`BondMeasurement`], integrated by [`crate::solve`]; this module does no
//! integration of its own.

use serde::{Deserialize, Serialize};

/// What a run measured on every bond over the window `[t_from, t_to]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BondMeasurement {
    pub t_from: f64,
    pub t_to: f64,
    /// `A_b = integral |e_b f_b| dt`, aligned with `ModelInfo::bonds`.
    pub activity: Vec<f64>,
    /// `W_b = integral e_b f_b dt` (signed, positive along the half arrow).
    pub work: Vec<f64>,
    /// Stored energy of each state's element at `t_to` minus at `t_from`, aligned with
    /// `ModelInfo::states`; `NaN` where the model has no closed form.
    pub stored_energy_change: Vec<f64>,
}
