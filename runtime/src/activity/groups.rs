//! The maximum relative activity of the bonds joining each group to the rest of the
//! graph, measured at the junction outside the group (the thesis's flexible-mode
//! metric: for the beam's `flexible` group the boundary bonds are the point-junction ->
//! mode-TF bonds, measured at the point 0-junctions).
//!
//! A boundary bond has exactly one end in the group. Its RA is taken at its outside
//! end; when that end is not a junction there is no RA to take and the bond is listed
//! as unmeasured. Ties keep the first bond in bond order.

use super::graph::Graph;
use super::report::{GroupActivity, JudgedEnd};

pub(super) fn groups(g: &Graph, warnings: &mut Vec<String>) -> Vec<GroupActivity> {
    let ne = g.info.elements.len();
    let sets: Vec<std::collections::BTreeSet<usize>> = g
        .info
        .groups
        .iter()
        .map(|group| group.elements.iter().copied().filter(|&e| e < ne).collect())
        .collect();
    let mut out: Vec<GroupActivity> = g
        .info
        .groups
        .iter()
        .map(|group| {
            let mut member = vec![false; ne];
            for &e in &group.elements {
                match member.get_mut(e) {
                    Some(m) => *m = true,
                    None => warnings.push(format!(
                        "group {} lists element {e}, which does not exist; ignored",
                        group.name
                    )),
                }
            }
            let mut boundary = Vec::new();
            let mut unmeasured = Vec::new();
            let mut best: Option<(f64, usize, usize)> = None;
            for (b, bond) in g.info.bonds.iter().enumerate() {
                if !g.valid[b] || member[bond.from] == member[bond.to] {
                    continue;
                }
                let outside = if member[bond.from] {
                    bond.to
                } else {
                    bond.from
                };
                if g.junction_kind(outside).is_none() {
                    unmeasured.push(bond.name.clone());
                    continue;
                }
                let ra = g.ra(outside, b);
                boundary.push(JudgedEnd {
                    junction: g.name(outside).to_string(),
                    bond: bond.name.clone(),
                    ra,
                    inactive: g.inactive(outside, b),
                });
                if best.is_none_or(|(r, _, _)| ra > r) {
                    best = Some((ra, b, outside));
                }
            }
            GroupActivity {
                group: group.name.clone(),
                members: member.iter().filter(|&&m| m).count(),
                max_ra: best.map(|(r, _, _)| r),
                bond: best.map(|(_, b, _)| g.bond_name(b).to_string()),
                junction: best.map(|(_, _, j)| g.name(j).to_string()),
                below_threshold: best.map(|(r, _, _)| r < g.threshold),
                boundary,
                unmeasured,
                // Filled in once the partitions are known.
                partitions: vec![],
                drives: vec![],
                driven_by: vec![],
                removable: None,
                removed_with: vec![],
                same_as: vec![],
                inside: vec![],
            }
        })
        .collect();
    for (i, gi) in out.iter_mut().enumerate() {
        for (j, other) in g.info.groups.iter().enumerate() {
            if i == j || sets[i].is_empty() {
                continue;
            }
            if sets[i] == sets[j] {
                gi.same_as.push(other.name.clone());
            } else if sets[i].is_subset(&sets[j]) {
                gi.inside.push(other.name.clone());
            }
        }
    }
    out
}
