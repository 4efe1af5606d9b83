//! Causality of the conditioned model: what the split implies for the equations.
//!
//! Conditioning replaces bonds by modulated sources and deletes others. The model that
//! results (every partition, with the new sources, without the removed and absorbed
//! parts) can lose its causality: a driven part removed can leave a C facing only an
//! Se, or two flow sources can tie a rigid body kinematically so that its inertias
//! become dependent. This module runs the sequential causality assignment procedure
//! (SCAP) on that conditioned bond graph, built from [`crate::model::ModelInfo`] alone
//! (the runtime does not depend on the compiler, whose own causality stage works on the
//! elaborated graph):
//!
//! 1. sources (Se, MSe set the effort; Sf, MSf the flow), new sources included;
//! 2. storage elements in integral causality, in element order;
//! 3. resistors still free, in resistance form (the R sets the effort);
//! 4. bonds still free (a junction structure no element decides);
//!
//! propagating through 0/1-junctions, TF/MTF and GY/MGY after every step.
//!
//! Findings ([`CausalityIssue`]): a storage element in derivative causality (its state
//! is fixed by others), a junction or 2-port whose constraints conflict (the model
//! would be over-determined, no causal form exists), a resistor whose causality no
//! source or storage fixes (an algebraic loop runs through it: solvable when its law
//! is linear, not when it is nonlinear; `ModelInfo` does not say which), and a bond
//! left free by everything (a junction-structure loop). Since subgraphs share no power
//! bond, the result is the same as assigning each partition on its own, so each
//! finding names its partition and says whether the split removes that partition.
//! A storage element (resistor, free bond) takes its preferred causality unless the
//! propagation would then violate a constraint; it takes the other one then. So a
//! conflict is reported only where the inputs themselves collide, and the storage
//! elements that a kinematic constraint makes dependent come out in derivative
//! causality. Choices follow element order: when several storage elements compete for
//! one constraint, the first in model order keeps integral causality.

use super::condition::{BondFate, Conditioning};
use super::graph::Graph;
use super::partition::Partitioning;
use super::report::{CausalityIssue, CausalityIssueKind, ConditionedCausality};
use crate::model::ElementKind;

/// A node of the conditioned graph: a model element or a new source.
#[derive(Clone, Copy, PartialEq)]
enum Node {
    Element(usize),
    Source(usize),
}

struct Net<'a> {
    g: &'a Graph<'a>,
    c: &'a Conditioning,
    /// Bonds as (from, to) nodes; `bond_of[i]` the model bond it stands for.
    ends: Vec<(Node, Node)>,
    bond_of: Vec<usize>,
    /// Per node (elements first, then new sources), its bonds.
    incidence: Vec<Vec<usize>>,
    /// Per bond: the node that sets the effort, once decided.
    effort_by: Vec<Option<Node>>,
    /// Nodes whose constraint is violated, with the bonds involved.
    conflicts: Vec<(Node, Vec<usize>)>,
}

impl<'a> Net<'a> {
    fn index(&self, n: Node) -> usize {
        match n {
            Node::Element(e) => e,
            Node::Source(s) => self.g.info.elements.len() + s,
        }
    }

    fn kind(&self, n: Node) -> ElementKind {
        match n {
            Node::Element(e) => self.g.kind(e),
            Node::Source(s) => {
                // A new source imposes what its bond carries to the element it feeds.
                if self.c.new_sources[s].imposes_effort {
                    ElementKind::MSe
                } else {
                    ElementKind::MSf
                }
            }
        }
    }

    fn other(&self, b: usize, n: Node) -> Node {
        let (f, t) = self.ends[b];
        if f == n {
            t
        } else {
            f
        }
    }

    /// Decides bond `b`: `setter` sets its effort. Returns false when it was decided
    /// the other way already.
    fn set(&mut self, b: usize, setter: Node) -> bool {
        match self.effort_by[b] {
            None => {
                self.effort_by[b] = Some(setter);
                true
            }
            Some(s) => s == setter,
        }
    }

    /// Applies every junction and 2-port rule until nothing changes.
    fn propagate(&mut self) {
        let n_nodes = self.incidence.len();
        loop {
            let mut changed = false;
            for i in 0..n_nodes {
                let node = if i < self.g.info.elements.len() {
                    Node::Element(i)
                } else {
                    Node::Source(i - self.g.info.elements.len())
                };
                changed |= self.rule(node);
            }
            if !changed {
                break;
            }
        }
    }

    /// One node's causal rule; true when it decided a bond.
    fn rule(&mut self, node: Node) -> bool {
        let bonds = self.incidence[self.index(node)].clone();
        let kind = self.kind(node);
        // "In" at a junction: the bond imposes the junction's common variable.
        let imposes_common = |net: &Net, b: usize| -> Option<bool> {
            let setter = net.effort_by[b]?;
            Some(match kind {
                ElementKind::Zero => setter != node,
                _ => setter == node,
            })
        };
        let mut changed = false;
        match kind {
            ElementKind::Zero | ElementKind::One => {
                let ins: Vec<usize> = bonds
                    .iter()
                    .copied()
                    .filter(|&b| imposes_common(self, b) == Some(true))
                    .collect();
                let free: Vec<usize> = bonds
                    .iter()
                    .copied()
                    .filter(|&b| self.effort_by[b].is_none())
                    .collect();
                if ins.len() >= 2 {
                    self.conflict(node, ins.clone());
                }
                // The junction's common variable is decided: every other bond receives it.
                let to_out = |net: &Net, b: usize| match kind {
                    ElementKind::Zero => node,
                    _ => net.other(b, node),
                };
                let to_in = |net: &Net, b: usize| match kind {
                    ElementKind::Zero => net.other(b, node),
                    _ => node,
                };
                if !ins.is_empty() {
                    for b in free {
                        let s = to_out(self, b);
                        changed |= self.set(b, s);
                    }
                } else if free.len() == 1 {
                    let s = to_in(self, free[0]);
                    changed |= self.set(free[0], s);
                }
            }
            ElementKind::TF | ElementKind::MTF | ElementKind::GY | ElementKind::MGY
                if bonds.len() == 2 =>
            {
                let gyrator = matches!(kind, ElementKind::GY | ElementKind::MGY);
                let sets = |net: &Net, b: usize| net.effort_by[b].map(|s| s == node);
                match (sets(self, bonds[0]), sets(self, bonds[1])) {
                    (Some(a), None) | (None, Some(a)) => {
                        let (free, setting) = if sets(self, bonds[0]).is_none() {
                            (bonds[0], a)
                        } else {
                            (bonds[1], a)
                        };
                        // TF: sets the effort on exactly one port; GY: on both or none.
                        let want = if gyrator { setting } else { !setting };
                        let s = if want { node } else { self.other(free, node) };
                        changed |= self.set(free, s);
                    }
                    (Some(a), Some(b)) if (a == b) != gyrator => {
                        self.conflict(node, bonds.clone());
                    }
                    _ => {}
                }
            }
            _ => {}
        }
        changed
    }

    /// Decides bond `b` as preferred (`setter` sets its effort) unless that leads to a
    /// conflict, in which case the other way; propagates. True when the preference held.
    fn prefer(&mut self, b: usize, setter: Node) -> bool {
        let saved = (self.effort_by.clone(), self.conflicts.len());
        self.set(b, setter);
        self.propagate();
        if self.conflicts.len() == saved.1 {
            return true;
        }
        self.effort_by = saved.0;
        self.conflicts.truncate(saved.1);
        let other = self.other(b, setter);
        self.set(b, other);
        self.propagate();
        false
    }

    fn conflict(&mut self, node: Node, bonds: Vec<usize>) {
        if !self.conflicts.iter().any(|(n, _)| *n == node) {
            self.conflicts.push((node, bonds));
        }
    }

    fn name(&self, n: Node) -> String {
        match n {
            Node::Element(e) => self.g.name(e).to_string(),
            Node::Source(s) => self.c.new_sources[s].name.clone(),
        }
    }
}

pub(super) fn check(g: &Graph, c: &Conditioning, parts: &Partitioning) -> ConditionedCausality {
    let ne = g.info.elements.len();
    let ns = c.new_sources.len();
    let mut absorbed = vec![false; ne];
    for s in &c.new_sources {
        for &tp in &s.absorbed {
            absorbed[tp] = true;
        }
    }
    let mut net = Net {
        g,
        c,
        ends: vec![],
        bond_of: vec![],
        incidence: vec![vec![]; ne + ns],
        effort_by: vec![],
        conflicts: vec![],
    };
    for (b, bond) in g.info.bonds.iter().enumerate() {
        if !g.valid[b] {
            continue;
        }
        let ends = match c.fate[b] {
            BondFate::Kept => (Node::Element(bond.from), Node::Element(bond.to)),
            BondFate::SourceBond { source } => {
                let x = Node::Element(c.new_sources[source].attached_to);
                if bond.to == c.new_sources[source].attached_to {
                    (Node::Source(source), x)
                } else {
                    (x, Node::Source(source))
                }
            }
            BondFate::Removed | BondFate::Absorbed => continue,
        };
        let i = net.ends.len();
        net.ends.push(ends);
        net.bond_of.push(b);
        net.effort_by.push(None);
        let (f, t) = ends;
        let (fi, ti) = (net.index(f), net.index(t));
        net.incidence[fi].push(i);
        net.incidence[ti].push(i);
    }
    let live = |e: usize| !c.removed[e] && !absorbed[e];
    let nodes: Vec<Node> = (0..ne)
        .filter(|&e| live(e))
        .map(Node::Element)
        .chain((0..ns).map(Node::Source))
        .collect();

    // A junction with a single bond is decided by it before anything else.
    net.propagate();
    // 1. Sources.
    let mut forced_sources: Vec<(Node, usize)> = vec![];
    for &n in &nodes {
        let kind = net.kind(n);
        if !kind.is_source() {
            continue;
        }
        let sets_effort = matches!(kind, ElementKind::Se | ElementKind::MSe);
        for b in net.incidence[net.index(n)].clone() {
            let setter = if sets_effort { n } else { net.other(b, n) };
            if !net.set(b, setter) {
                forced_sources.push((n, b));
            }
            net.propagate();
        }
    }
    // 2. Storage in integral causality: the I receives the effort, the C sets it.
    for &n in &nodes {
        let kind = net.kind(n);
        if !kind.is_storage() {
            continue;
        }
        for b in net.incidence[net.index(n)].clone() {
            if net.effort_by[b].is_none() {
                let setter = if kind == ElementKind::C {
                    n
                } else {
                    net.other(b, n)
                };
                net.prefer(b, setter);
            }
        }
    }
    // 3. Resistors still free: a causality chosen, not implied.
    let mut chosen_resistors: Vec<Node> = vec![];
    for &n in &nodes {
        if net.kind(n) != ElementKind::R {
            continue;
        }
        for b in net.incidence[net.index(n)].clone() {
            if net.effort_by[b].is_none() {
                if !chosen_resistors.contains(&n) {
                    chosen_resistors.push(n);
                }
                net.prefer(b, n);
            }
        }
    }
    // 4. Bonds nothing decides.
    let mut free_bonds: Vec<usize> = vec![];
    for b in 0..net.ends.len() {
        if net.effort_by[b].is_none() {
            free_bonds.push(b);
            let (f, _) = net.ends[b];
            net.prefer(b, f);
        }
    }

    // Findings.
    let partition_of = |n: Node| -> Option<usize> {
        let e = match n {
            Node::Element(e) => e,
            Node::Source(s) => c.new_sources[s].attached_to,
        };
        parts.element_partition.get(e).copied().flatten()
    };
    let removed_by_split = |p: Option<usize>| -> bool {
        p.is_some_and(|p| {
            parts.partitions[p].role == super::report::Role::Driven
                || parts
                    .removable_sets
                    .iter()
                    .any(|s| s.removable && s.partitions.contains(&p))
        })
    };
    let bond_names = |bs: &[usize]| -> Vec<String> {
        bs.iter()
            .map(|&b| g.bond_name(net.bond_of[b]).to_string())
            .collect()
    };
    let mut issues = Vec::new();
    let mut add = |kind: CausalityIssueKind, n: Node, bonds: Vec<String>, description: String| {
        let partition = partition_of(n);
        issues.push(CausalityIssue {
            kind,
            element: net.name(n),
            partition,
            removed_by_split: removed_by_split(partition),
            bonds,
            description,
        });
    };
    for &n in &nodes {
        let kind = net.kind(n);
        if !kind.is_storage() {
            continue;
        }
        let derivative: Vec<usize> = net.incidence[net.index(n)]
            .iter()
            .copied()
            .filter(|&b| {
                let sets = net.effort_by[b] == Some(n);
                if kind == ElementKind::C {
                    !sets
                } else {
                    sets
                }
            })
            .collect();
        if !derivative.is_empty() {
            let what = if kind == ElementKind::C {
                "its effort is imposed: its displacement is fixed by others"
            } else {
                "its flow is imposed: its momentum is fixed by others"
            };
            add(
                CausalityIssueKind::Derivative,
                n,
                bond_names(&derivative),
                format!(
                    "{} {} would be in derivative causality ({what})",
                    kind.keyword(),
                    net.name(n)
                ),
            );
        }
    }
    for (n, b) in forced_sources {
        let kind = net.kind(n);
        add(
            CausalityIssueKind::Conflict,
            n,
            bond_names(&[b]),
            format!(
                "{} {} would be forced against its causality on {}: two inputs impose the same variable",
                kind.keyword(),
                net.name(n),
                bond_names(&[b])[0]
            ),
        );
    }
    for (n, bonds) in net.conflicts.clone() {
        let kind = net.kind(n);
        let names = bond_names(&bonds);
        let what = match kind {
            ElementKind::Zero => "efforts",
            ElementKind::One => "flows",
            _ => "port variables",
        };
        let imposers: Vec<String> = bonds.iter().map(|&b| net.name(net.other(b, n))).collect();
        let label = if kind.is_junction() {
            format!("{}-junction {}", kind.keyword(), net.name(n))
        } else {
            format!("{} {}", kind.keyword(), net.name(n))
        };
        add(
            CausalityIssueKind::Conflict,
            n,
            names.clone(),
            format!(
                "{label}: {what} imposed by {} at once ({}): the conditioned model is over-determined, no causal form exists",
                imposers.join(" and "),
                names.join(", ")
            ),
        );
    }
    for n in chosen_resistors {
        let bonds = net.incidence[net.index(n)].clone();
        add(
            CausalityIssueKind::AlgebraicLoop,
            n,
            bond_names(&bonds),
            format!(
                "R {}: no source or storage fixes its causality, so an algebraic loop runs through it (solved when its law is linear, unsolvable when it is nonlinear)",
                net.name(n)
            ),
        );
    }
    for b in free_bonds {
        let (f, _) = net.ends[b];
        add(
            CausalityIssueKind::JunctionLoop,
            f,
            bond_names(&[b]),
            format!(
                "bond {}: no element decides its causality (a loop of the junction structure)",
                bond_names(&[b])[0]
            ),
        );
    }
    let valid = issues.iter().all(|i| {
        matches!(
            i.kind,
            CausalityIssueKind::AlgebraicLoop | CausalityIssueKind::JunctionLoop
        )
    });
    let valid_after_removal = issues.iter().all(|i| {
        i.removed_by_split
            || matches!(
                i.kind,
                CausalityIssueKind::AlgebraicLoop | CausalityIssueKind::JunctionLoop
            )
    });
    ConditionedCausality {
        integral: valid,
        integral_after_removal: valid_after_removal,
        issues,
    }
}
