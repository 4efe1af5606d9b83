//! Subgraphs, signals and partitions of the conditioned model (thesis ch. 4.3).
//!
//! - A *subgraph* is a connected component of the conditioned power graph: the kept
//!   bonds, each new source joined to the element it feeds, and the 2-ports a source
//!   absorbed counted with the source. Removed 2-ports belong to no subgraph.
//! - *Signals*: every new source is modulated by its junction's variable (from the
//!   junction's subgraph to the source's); every `ElementInfo::modulated_by` entry is a
//!   signal from the subgraph of the state's element (for a state) or from the
//!   subgraph that computes the bond variable in the conditioned model (for `b.e` /
//!   `b.f`: `Conditioning::var_home`, one signal per computing subgraph) to the
//!   modulated element's subgraph. Integrator states and removed bond variables that
//!   no end imposes are in no subgraph: such signals are listed with no origin and do
//!   not affect roles. Signals inside one subgraph are not listed.
//! - A *partition* is a strongly connected set of subgraphs under the signals: two
//!   subgraphs that signal each other (directly or round a cycle) cannot be separated,
//!   so they form one partition. Between partitions signals then run one way, and the
//!   role follows: only sending = driving, only receiving = driven, both = driving and
//!   driven, neither = isolated. A partition of several subgraphs lists the signals
//!   that close the cycles joining them (`merge_signals`).
//! - *Removable together*: a driving-and-driven partition with every partition it
//!   alone drives (all of whose drivers are in the set), repeated to a fixed point; the
//!   set can be removed as a whole when no signal leaves it. A model group is
//!   removable as a whole when the same closure, seeded with the partitions holding
//!   its elements, is driven from outside and drives nothing outside.

use std::collections::BTreeSet;

use super::condition::{BondFate, Conditioning};
use super::graph::Graph;
use super::report::{GroupActivity, Partition, RemovableSet, Role, Signal, SignalKind, Subgraph};
use crate::model::SignalSource;

pub(super) struct Partitioning {
    pub subgraphs: Vec<Subgraph>,
    pub signals: Vec<Signal>,
    pub partitions: Vec<Partition>,
    pub removable_sets: Vec<RemovableSet>,
    /// Per model element, its partition (`None` for a removed element).
    pub element_partition: Vec<Option<usize>>,
}

struct UnionFind(Vec<usize>);

impl UnionFind {
    fn find(&mut self, mut a: usize) -> usize {
        while self.0[a] != a {
            self.0[a] = self.0[self.0[a]];
            a = self.0[a];
        }
        a
    }
    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            // The smaller root wins, so roots are stable and ordered.
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            self.0[hi] = lo;
        }
    }
}

pub(super) fn partition(g: &Graph, c: &Conditioning, warnings: &mut Vec<String>) -> Partitioning {
    let ne = g.info.elements.len();
    let ns = c.new_sources.len();
    let mut uf = UnionFind((0..ne + ns).collect());
    for (b, bond) in g.info.bonds.iter().enumerate() {
        if !g.valid[b] {
            continue;
        }
        match c.fate[b] {
            BondFate::Kept => uf.union(bond.from, bond.to),
            BondFate::SourceBond { source } => {
                uf.union(ne + source, c.new_sources[source].attached_to)
            }
            BondFate::Removed | BondFate::Absorbed => {}
        }
    }
    for (s, src) in c.new_sources.iter().enumerate() {
        for &tp in &src.absorbed {
            uf.union(ne + s, tp);
        }
    }

    // Subgraph ids in order of their first element.
    let mut sub_of = vec![usize::MAX; ne + ns];
    let mut subgraphs: Vec<Subgraph> = Vec::new();
    let mut root_id: Vec<Option<usize>> = vec![None; ne + ns];
    for (e, el) in g.info.elements.iter().enumerate() {
        if c.removed[e] {
            continue;
        }
        let r = uf.find(e);
        let id = *root_id[r].get_or_insert_with(|| {
            subgraphs.push(Subgraph {
                id: subgraphs.len(),
                elements: vec![],
                new_sources: vec![],
            });
            subgraphs.len() - 1
        });
        sub_of[e] = id;
        subgraphs[id].elements.push(el.name.clone());
    }
    for (s, src) in c.new_sources.iter().enumerate() {
        let id = sub_of[src.attached_to];
        sub_of[ne + s] = id;
        subgraphs[id].new_sources.push(src.name.clone());
    }

    let mut signals: Vec<Signal> = Vec::new();
    let mut push = |s: Signal| {
        if s.from_subgraph != Some(s.to_subgraph) && !signals.contains(&s) {
            signals.push(s);
        }
    };
    for (s, src) in c.new_sources.iter().enumerate() {
        push(Signal {
            kind: SignalKind::Conditioning,
            carries: src.carries.clone(),
            from_element: Some(g.name(src.junction).to_string()),
            to_element: src.name.clone(),
            from_subgraph: Some(sub_of[src.junction]),
            to_subgraph: sub_of[ne + s],
            from_partition: None,
            to_partition: 0,
        });
    }
    for (e, el) in g.info.elements.iter().enumerate() {
        if c.removed[e] {
            continue;
        }
        for m in &el.modulated_by {
            let (carries, origins): (String, Vec<usize>) = match *m {
                SignalSource::State(i) => match g.info.states.get(i) {
                    Some(st) => (
                        format!("state {}", st.name),
                        st.element.filter(|&x| x < ne).into_iter().collect(),
                    ),
                    None => {
                        warnings.push(format!(
                            "{} is modulated by state {i}, which does not exist; ignored",
                            el.name
                        ));
                        continue;
                    }
                },
                SignalSource::Effort(b) | SignalSource::Flow(b) => {
                    let (var, which) = match *m {
                        SignalSource::Effort(_) => ("e", 0),
                        _ => ("f", 1),
                    };
                    match g.info.bonds.get(b) {
                        // Where the conditioned model computes that variable.
                        Some(bond) => (
                            format!("bond {}.{var}", bond.name),
                            c.var_home[b][which].clone(),
                        ),
                        None => {
                            warnings.push(format!(
                                "{} is modulated by bond {b}, which does not exist; ignored",
                                el.name
                            ));
                            continue;
                        }
                    }
                }
            };
            let origins: Vec<Option<usize>> = {
                let kept: Vec<Option<usize>> = origins
                    .into_iter()
                    .filter(|&o| !c.removed[o])
                    .map(Some)
                    .collect();
                if kept.is_empty() {
                    vec![None]
                } else {
                    kept
                }
            };
            for origin in origins {
                push(Signal {
                    kind: SignalKind::Modulation,
                    carries: carries.clone(),
                    from_element: origin.map(|o| g.name(o).to_string()),
                    to_element: el.name.clone(),
                    from_subgraph: origin.map(|o| sub_of[o]),
                    to_subgraph: sub_of[e],
                    from_partition: None,
                    to_partition: 0,
                });
            }
        }
    }

    // Partitions: strongly connected components of the subgraph signal graph.
    let n = subgraphs.len();
    let mut adj = vec![Vec::new(); n];
    for s in &signals {
        if let Some(f) = s.from_subgraph {
            adj[f].push(s.to_subgraph);
        }
    }
    let reach: Vec<Vec<bool>> = (0..n)
        .map(|start| {
            let mut seen = vec![false; n];
            let mut stack = vec![start];
            seen[start] = true;
            while let Some(v) = stack.pop() {
                for &w in &adj[v] {
                    if !seen[w] {
                        seen[w] = true;
                        stack.push(w);
                    }
                }
            }
            seen
        })
        .collect();
    let mut part_of = vec![usize::MAX; n];
    let mut partitions: Vec<Partition> = Vec::new();
    for i in 0..n {
        if part_of[i] != usize::MAX {
            continue;
        }
        let id = partitions.len();
        let members: Vec<usize> = (i..n).filter(|&j| reach[i][j] && reach[j][i]).collect();
        for &j in &members {
            part_of[j] = id;
        }
        partitions.push(Partition {
            id,
            subgraphs: members,
            elements: vec![],
            new_sources: vec![],
            role: Role::Isolated,
            drives: vec![],
            driven_by: vec![],
            incoming: vec![],
            outgoing: vec![],
            merge_signals: vec![],
        });
    }
    // Elements in element order across the partition's subgraphs.
    for e in 0..ne {
        if !c.removed[e] {
            partitions[part_of[sub_of[e]]]
                .elements
                .push(g.name(e).to_string());
        }
    }
    for (s, src) in c.new_sources.iter().enumerate() {
        partitions[part_of[sub_of[ne + s]]]
            .new_sources
            .push(src.name.clone());
    }
    for s in &mut signals {
        s.from_partition = s.from_subgraph.map(|f| part_of[f]);
        s.to_partition = part_of[s.to_subgraph];
    }
    for s in &signals {
        if s.from_partition == Some(s.to_partition) {
            continue;
        }
        partitions[s.to_partition].incoming.push(s.clone());
        if let Some(f) = s.from_partition {
            partitions[f].outgoing.push(s.clone());
        }
    }
    for p in &mut partitions {
        p.merge_signals = merge_cycles(&p.subgraphs, &signals);
    }
    for p in &mut partitions {
        let drives: BTreeSet<usize> = p.outgoing.iter().map(|s| s.to_partition).collect();
        let driven_by: BTreeSet<usize> =
            p.incoming.iter().filter_map(|s| s.from_partition).collect();
        p.role = match (drives.is_empty(), driven_by.is_empty()) {
            (false, true) => Role::Driving,
            (true, false) => Role::Driven,
            (false, false) => Role::DrivingAndDriven,
            (true, true) => Role::Isolated,
        };
        p.drives = drives.into_iter().collect();
        p.driven_by = driven_by.into_iter().collect();
    }

    let removable_sets = removable_sets(&partitions);
    let element_partition = (0..ne)
        .map(|e| (!c.removed[e]).then(|| part_of[sub_of[e]]))
        .collect();
    Partitioning {
        subgraphs,
        signals,
        partitions,
        removable_sets,
        element_partition,
    }
}

/// The signals that make `members` (subgraphs) one partition: for each member after
/// the first that no earlier cycle went through, a shortest signal path from the first
/// member to it and one back. Every signal listed runs between two members.
fn merge_cycles(members: &[usize], signals: &[Signal]) -> Vec<Signal> {
    let Some(&first) = members.first() else {
        return vec![];
    };
    let inside: Vec<&Signal> = signals
        .iter()
        .filter(|s| {
            s.from_subgraph.is_some_and(|f| members.contains(&f))
                && members.contains(&s.to_subgraph)
        })
        .collect();
    // Shortest path from `a` to `b` over `inside`, as signal indices.
    let path = |a: usize, b: usize| -> Vec<usize> {
        let mut via: std::collections::BTreeMap<usize, usize> = Default::default();
        let mut queue = std::collections::VecDeque::from([a]);
        let mut seen = BTreeSet::from([a]);
        while let Some(v) = queue.pop_front() {
            if v == b {
                break;
            }
            for (i, s) in inside.iter().enumerate() {
                if s.from_subgraph == Some(v) && seen.insert(s.to_subgraph) {
                    via.insert(s.to_subgraph, i);
                    queue.push_back(s.to_subgraph);
                }
            }
        }
        let mut out = Vec::new();
        let mut v = b;
        while v != a {
            let Some(&i) = via.get(&v) else { break };
            out.push(i);
            v = inside[i].from_subgraph.unwrap_or(a);
        }
        out.reverse();
        out
    };
    let mut covered = BTreeSet::from([first]);
    let mut used: Vec<usize> = Vec::new();
    for &m in &members[1..] {
        if covered.contains(&m) {
            continue;
        }
        for i in path(first, m).into_iter().chain(path(m, first)) {
            covered.insert(inside[i].to_subgraph);
            if !used.contains(&i) {
                used.push(i);
            }
        }
    }
    used.into_iter().map(|i| inside[i].clone()).collect()
}

/// For every partition that is driving and driven: it together with every partition
/// that it alone drives, directly or through others of the set (a partition joins when
/// all its drivers are in the set already). The set can be removed as a whole when no
/// signal leaves it.
fn removable_sets(partitions: &[Partition]) -> Vec<RemovableSet> {
    partitions
        .iter()
        .filter(|p| p.role == Role::DrivingAndDriven)
        .map(|head| {
            let c = Closure::of(partitions, [head.id]);
            RemovableSet {
                partition: head.id,
                partitions: c.set.iter().copied().collect(),
                elements: c
                    .set
                    .iter()
                    .flat_map(|&i| partitions[i].elements.iter().cloned())
                    .collect(),
                removable: c.drives.is_empty(),
                drives: c.drives,
                driven_by: c.driven_by,
            }
        })
        .collect()
}

/// A set of partitions grown by everything it alone drives, with its signals across
/// its border.
pub(super) struct Closure {
    pub set: BTreeSet<usize>,
    /// Partitions outside the set that it sends signals to.
    pub drives: Vec<usize>,
    /// Partitions outside the set that send it signals.
    pub driven_by: Vec<usize>,
}

impl Closure {
    pub fn of(partitions: &[Partition], seed: impl IntoIterator<Item = usize>) -> Closure {
        let mut set: BTreeSet<usize> = seed.into_iter().collect();
        loop {
            let joining: Vec<usize> = partitions
                .iter()
                .filter(|q| {
                    !set.contains(&q.id)
                        && !q.driven_by.is_empty()
                        && q.driven_by.iter().all(|d| set.contains(d))
                })
                .map(|q| q.id)
                .collect();
            if joining.is_empty() {
                break;
            }
            set.extend(joining);
        }
        let outside = |ids: &mut dyn Iterator<Item = usize>| -> Vec<usize> {
            ids.filter(|i| !set.contains(i))
                .collect::<BTreeSet<usize>>()
                .into_iter()
                .collect()
        };
        let drives = outside(&mut set.iter().flat_map(|&i| partitions[i].drives.clone()));
        let driven_by = outside(&mut set.iter().flat_map(|&i| partitions[i].driven_by.clone()));
        Closure {
            set,
            drives,
            driven_by,
        }
    }
}

/// Whether each model group can be removed as a whole: the partitions holding its
/// elements, with everything they alone drive, are driven from outside and drive
/// nothing outside.
pub(super) fn group_removal(
    g: &Graph,
    c: &Conditioning,
    parts: &Partitioning,
    groups: &mut [GroupActivity],
) {
    for (group, info) in groups.iter_mut().zip(&g.info.groups) {
        let seed: BTreeSet<usize> = info
            .elements
            .iter()
            .filter(|&&e| e < c.removed.len() && !c.removed[e])
            .filter_map(|&e| parts.element_partition[e])
            .collect();
        if seed.is_empty() {
            continue;
        }
        let member: BTreeSet<&str> = info
            .elements
            .iter()
            .filter_map(|&e| g.info.elements.get(e).map(|el| el.name.as_str()))
            .collect();
        let closure = Closure::of(&parts.partitions, seed);
        group.removable = Some(closure.drives.is_empty() && !closure.driven_by.is_empty());
        group.removed_with = closure
            .set
            .iter()
            .flat_map(|&i| parts.partitions[i].elements.iter())
            .filter(|e| !member.contains(e.as_str()))
            .cloned()
            .collect();
        group.partitions = closure.set.into_iter().collect();
        group.drives = closure.drives;
        group.driven_by = closure.driven_by;
    }
}
