//! The checked view of a model and a measurement that every later step works on:
//! bond incidence (2-ports in port order), sanitised activities and works, and the
//! relative activity of every bond at every junction it touches.
//!
//! Guarantees: every bond in `incidence` has both ends in range and distinct ends;
//! every number in `activity` is finite and non-negative, every number in `work` is
//! finite; every input inconsistency is named in `warnings`.

use crate::model::{ElementKind, ModelInfo};

use super::report::JunctionKind;
use super::BondMeasurement;

pub(super) struct Graph<'a> {
    pub info: &'a ModelInfo,
    pub threshold: f64,
    /// Per bond; invalid bonds get 0.
    pub activity: Vec<f64>,
    pub work: Vec<f64>,
    /// Per state; `NaN` where unknown.
    pub energy_change: Vec<f64>,
    /// Whether the bond's ends are usable.
    pub valid: Vec<bool>,
    /// Bonds of each element; a 2-port's in port order.
    pub incidence: Vec<Vec<usize>>,
    /// Per element: `A_max` over its bonds when it is a junction.
    pub junction_max: Vec<f64>,
    pub warnings: Vec<String>,
}

impl<'a> Graph<'a> {
    pub fn new(info: &'a ModelInfo, m: &BondMeasurement, threshold: f64) -> Self {
        let nb = info.bonds.len();
        let ne = info.elements.len();
        let mut warnings = Vec::new();
        if !threshold.is_finite() || threshold < 0.0 {
            warnings.push(format!(
                "threshold {threshold} is not a finite non-negative number"
            ));
        }
        let activity = sanitise(&m.activity, nb, "activity", info, &mut warnings, true);
        let work = sanitise(&m.work, nb, "work", info, &mut warnings, false);
        let mut energy_change = m.stored_energy_change.clone();
        if energy_change.len() != info.states.len() {
            let what = if energy_change.len() > info.states.len() {
                "the extra ones are ignored"
            } else {
                "missing ones count as unknown"
            };
            warnings.push(format!(
                "stored_energy_change has {} entries for {} states; {what}",
                energy_change.len(),
                info.states.len()
            ));
            energy_change.resize(info.states.len(), f64::NAN);
        }
        for v in &mut energy_change {
            if v.is_infinite() {
                *v = f64::NAN;
            }
        }

        let mut valid = vec![true; nb];
        let mut incidence = vec![Vec::new(); ne];
        for (b, bond) in info.bonds.iter().enumerate() {
            if bond.from >= ne || bond.to >= ne {
                warnings.push(format!(
                    "bond {} refers to an element that does not exist; ignored",
                    bond.name
                ));
                valid[b] = false;
            } else if bond.from == bond.to {
                warnings.push(format!(
                    "bond {} joins {} to itself; ignored",
                    bond.name, info.elements[bond.from].name
                ));
                valid[b] = false;
            } else {
                incidence[bond.from].push(b);
                incidence[bond.to].push(b);
            }
        }
        // 2-ports: port order is the order of `ElementInfo::bonds` when it lists
        // exactly the bonds that touch the element.
        for (e, el) in info.elements.iter().enumerate() {
            if !el.kind.is_two_port() {
                continue;
            }
            let mut declared = el.bonds.clone();
            let mut actual = incidence[e].clone();
            declared.sort_unstable();
            actual.sort_unstable();
            if declared == actual {
                incidence[e] = el.bonds.clone();
            } else {
                warnings.push(format!(
                    "{} {}: its bond list does not match the bonds that touch it; using bond order as port order",
                    el.kind.keyword(),
                    el.name
                ));
            }
            if incidence[e].len() != 2 {
                warnings.push(format!(
                    "{} {} has {} bonds instead of 2; it is not conditioned through",
                    el.kind.keyword(),
                    el.name,
                    incidence[e].len()
                ));
            }
        }

        let junction_max = (0..ne)
            .map(|e| {
                incidence[e]
                    .iter()
                    .map(|&b| activity[b])
                    .fold(0.0, f64::max)
            })
            .collect();

        Graph {
            info,
            threshold,
            activity,
            work,
            energy_change,
            valid,
            incidence,
            junction_max,
            warnings,
        }
    }

    pub fn name(&self, e: usize) -> &str {
        &self.info.elements[e].name
    }

    pub fn bond_name(&self, b: usize) -> &str {
        &self.info.bonds[b].name
    }

    pub fn kind(&self, e: usize) -> ElementKind {
        self.info.elements[e].kind
    }

    pub fn junction_kind(&self, e: usize) -> Option<JunctionKind> {
        match self.kind(e) {
            ElementKind::Zero => Some(JunctionKind::Zero),
            ElementKind::One => Some(JunctionKind::One),
            _ => None,
        }
    }

    /// The other end of bond `b` seen from element `e`.
    pub fn other_end(&self, b: usize, e: usize) -> usize {
        let bond = &self.info.bonds[b];
        if bond.from == e {
            bond.to
        } else {
            bond.from
        }
    }

    /// Relative activity of bond `b` at junction `j`: `A_b / A_max`; 1 at an idle
    /// junction (`A_max = 0`), where nothing can be judged negligible.
    pub fn ra(&self, j: usize, b: usize) -> f64 {
        let max = self.junction_max[j];
        if max > 0.0 {
            self.activity[b] / max
        } else {
            1.0
        }
    }

    pub fn inactive(&self, j: usize, b: usize) -> bool {
        self.ra(j, b) < self.threshold
    }

    /// A 2-port that chains of bonds pass through: exactly two bonds.
    pub fn pass_through(&self, e: usize) -> bool {
        self.kind(e).is_two_port() && self.incidence[e].len() == 2
    }

    /// Port (1 or 2) of bond `b` at 2-port `e`.
    pub fn port(&self, e: usize, b: usize) -> u8 {
        if self.incidence[e].first() == Some(&b) {
            1
        } else {
            2
        }
    }
}

fn sanitise(
    values: &[f64],
    n: usize,
    what: &str,
    info: &ModelInfo,
    warnings: &mut Vec<String>,
    non_negative: bool,
) -> Vec<f64> {
    if values.len() != n {
        warnings.push(format!(
            "{what} has {} entries for {n} bonds; {}",
            values.len(),
            if values.len() > n {
                "the extra ones are ignored"
            } else {
                "missing ones count as 0"
            }
        ));
    }
    (0..n)
        .map(|b| {
            let v = values.get(b).copied().unwrap_or(0.0);
            if !v.is_finite() {
                warnings.push(format!(
                    "{what} of bond {} is {v}; counted as 0",
                    info.bonds[b].name
                ));
                0.0
            } else if non_negative && v < 0.0 {
                warnings.push(format!(
                    "{what} of bond {} is negative ({v:e}); counted as 0",
                    info.bonds[b].name
                ));
                0.0
            } else {
                v
            }
        })
        .collect()
}
