//! Activity analysis: relative activity, conditioning, partitions, groups, power
//! balance (the method's sections 2 and 3; thesis ch. 4.2-4.3, Tables 4.1 and 4.2).
//!
//! Input is a [`BondMeasurement`], integrated by [`crate::solve`]; this module does no
//! integration of its own. [`analyze`] turns it, with the model's [`ModelInfo`], into
//! an [`ActivityReport`]:
//!
//! 1. every bond ranked by activity, with its share of the total;
//! 2. the relative activity `RA = A / A_max` of every bond at every junction it
//!    touches (`A_max` over that junction's bonds; an idle junction, `A_max = 0`,
//!    reports RA 1 and judges nothing inactive);
//! 3. conditioning of the bonds with `RA < threshold` ([`condition`] documents the
//!    rules, including sources);
//! 4. subgraphs, signals and partitions with their roles, why merged partitions
//!    merged, and the sets of partitions removable together ([`partition`]);
//! 5. the causal assignment of the conditioned model: what would be in derivative
//!    causality, which constraint would conflict, where algebraic loops run
//!    (`causality`);
//! 6. each group's maximum boundary RA measured outside the group ([`groups`]), and
//!    whether the group can be removed as a whole;
//! 7. the power balance ([`power`]).
//!
//! Guarantees: `analyze` never panics on inconsistent input (wrong lengths, non-finite
//! numbers, dangling indices): it works around it and says so in
//! [`ActivityReport::warnings`]. Every `f64` in the report is finite (unknown values
//! are `None`), so its JSON form round-trips. The JSON schema is documented field by
//! field in `runtime/ACTIVITY_SCHEMA.md`.

use serde::{Deserialize, Serialize};

use crate::model::ModelInfo;

mod causality;
pub mod condition;
mod graph;
pub mod groups;
pub mod partition;
pub mod power;
mod render;
pub use render::Section;
mod report;

pub use report::*;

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

/// Settings of the analysis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnalysisOptions {
    /// A bond is inactive at a junction when its RA there is strictly below this.
    pub threshold: f64,
}

impl Default for AnalysisOptions {
    /// The thesis's threshold, 0.05.
    fn default() -> Self {
        AnalysisOptions { threshold: 0.05 }
    }
}

/// Analyses one measurement of a model; see the module documentation.
pub fn analyze(info: &ModelInfo, m: &BondMeasurement, o: &AnalysisOptions) -> ActivityReport {
    let g = graph::Graph::new(info, m, o.threshold);
    let mut warnings = g.warnings.clone();
    if !(m.t_from.is_finite() && m.t_to.is_finite()) {
        warnings.push(format!(
            "measurement window [{}, {}] is not finite; reported as [0, 0]",
            m.t_from, m.t_to
        ));
    }
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };

    // Summing from +0 so that an empty sum is not -0.
    let total_activity = g.activity.iter().fold(0.0, |a, b| a + b);
    let mut order: Vec<usize> = (0..info.bonds.len()).collect();
    // Stable: equal activities keep bond order.
    order.sort_by(|&a, &b| g.activity[b].total_cmp(&g.activity[a]));
    let bonds = order
        .iter()
        .enumerate()
        .map(|(rank, &b)| {
            let bond = &info.bonds[b];
            let end = |e: usize| {
                info.elements
                    .get(e)
                    .map_or_else(|| format!("<element {e}>"), |el| el.name.clone())
            };
            let work = g.work[b];
            let units = info.units.bonds.get(b);
            BondActivity {
                rank: rank + 1,
                index: b,
                name: bond.name.clone(),
                from: end(bond.from),
                to: end(bond.to),
                activity: g.activity[b],
                share: if total_activity > 0.0 {
                    g.activity[b] / total_activity
                } else {
                    0.0
                },
                work,
                net_flow: if work > 0.0 {
                    NetFlow::Forward
                } else if work < 0.0 {
                    NetFlow::Backward
                } else {
                    NetFlow::None
                },
                effort_unit: units.and_then(|u| u.effort.clone()),
                flow_unit: units.and_then(|u| u.flow.clone()),
            }
        })
        .collect();

    let junctions = (0..info.elements.len())
        .filter_map(|j| {
            let kind = g.junction_kind(j)?;
            Some(JunctionActivity {
                junction: g.name(j).to_string(),
                kind,
                max_activity: g.junction_max[j],
                idle: g.junction_max[j] <= 0.0,
                bonds: g.incidence[j]
                    .iter()
                    .map(|&b| JunctionBond {
                        bond: g.bond_name(b).to_string(),
                        other_end: g.name(g.other_end(b, j)).to_string(),
                        activity: g.activity[b],
                        ra: g.ra(j, b),
                        inactive: g.inactive(j, b),
                    })
                    .collect(),
            })
        })
        .collect();

    let c = condition::condition(&g);
    let parts = partition::partition(&g, &c, &mut warnings);
    let causality = causality::check(&g, &c, &parts);
    let mut groups = groups::groups(&g, &mut warnings);
    partition::group_removal(&g, &c, &parts, &mut groups);
    let power = power::balance(&g);
    let removed_elements = (0..info.elements.len())
        .filter(|&e| c.removed[e])
        .map(|e| g.name(e).to_string())
        .collect();

    ActivityReport {
        model: info.name.clone(),
        t_from: finite(m.t_from),
        t_to: finite(m.t_to),
        threshold: finite(o.threshold),
        total_activity,
        energy_unit: energy_unit(info),
        bonds,
        junctions,
        conditioned: c.conditioned,
        not_conditioned: c.kept,
        removed_elements,
        subgraphs: parts.subgraphs,
        signals: parts.signals,
        partitions: parts.partitions,
        removable_sets: parts.removable_sets,
        causality,
        groups,
        power,
        warnings,
    }
}

/// `J` when the compiler checked the model's units: every bond's effort times its flow
/// is then a power in W (the checker knows a bond by its effort, its flow being W over
/// it), so every activity and work is in J.
fn energy_unit(info: &ModelInfo) -> Option<String> {
    let checked = !info.units.bonds.is_empty() && info.units.bonds.len() == info.bonds.len();
    checked.then(|| "J".to_string())
}

impl ActivityReport {
    /// The readable report: ranking, per-junction RA, conditioned bonds, partitions
    /// with roles and signals, groups' maximum RA with verdict, power balance.
    /// The summary followed by every section (`--detail`).
    pub fn render_text(&self) -> String {
        render::render(self, &|_| true)
    }

    /// The summary alone (at most about 25 lines): what `bgc activity` prints by default.
    pub fn render_summary(&self) -> String {
        render::render(self, &|_| false)
    }

    /// The summary followed by the named sections, in the report's order.
    pub fn render_sections(&self, sections: &[Section]) -> String {
        render::render(self, &|s| sections.contains(&s))
    }
}
