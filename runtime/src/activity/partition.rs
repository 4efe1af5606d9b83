//! Subgraphs, signals and partitions of the conditioned model (thesis ch. 4.3).
//!
//! - A *subgraph* is a connected component of the conditioned power graph: the kept
//!   bonds, each new source joined to the element it feeds, and the 2-ports a source
//!   absorbed counted with the source. Removed 2-ports belong to no subgraph.
//! - *Signals*: every new source is modulated by its junction's variable (from the
//!   junction's subgraph to the source's); every `ElementInfo::modulated_by` entry is a
//!   signal from the subgraph of the state's element (for a state) or of the bond's
//!   home (for a bond: its ends' subgraph; a bond folded into a source counts with the
//!   source, except the conditioned bond adjacent to the inactive junction, which
//!   counts with that junction) to the modulated element's subgraph. Integrator states
//!   and removed bonds are in no subgraph: such signals are listed with no origin and
//!   do not affect roles. Signals inside one subgraph are not listed.
//! - A *partition* is a strongly connected set of subgraphs under the signals: two
//!   subgraphs that signal each other (directly or round a cycle) cannot be separated,
//!   so they form one partition. Between partitions signals then run one way, and the
//!   role follows: only sending = driving, only receiving = driven, both = driving and
//!   driven, neither = isolated.

use std::collections::BTreeSet;

use super::condition::{BondFate, Conditioning};
use super::graph::Graph;
use super::report::{Partition, Role, Signal, SignalKind, Subgraph};
use crate::model::SignalSource;

pub(super) struct Partitioning {
    pub subgraphs: Vec<Subgraph>,
    pub signals: Vec<Signal>,
    pub partitions: Vec<Partition>,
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
            BondFate::Removed | BondFate::Absorbed { .. } => {}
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

    let bond_home = |b: usize| -> Option<usize> {
        match c.fate[b] {
            _ if !g.valid[b] => None,
            BondFate::Kept => Some(g.info.bonds[b].from),
            BondFate::SourceBond { source } => Some(c.new_sources[source].attached_to),
            BondFate::Absorbed { home } => Some(home),
            BondFate::Removed => None,
        }
    };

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
            let (carries, origin) = match *m {
                SignalSource::State(i) => match g.info.states.get(i) {
                    Some(st) => (format!("state {}", st.name), st.element.filter(|&x| x < ne)),
                    None => {
                        warnings.push(format!(
                            "{} is modulated by state {i}, which does not exist; ignored",
                            el.name
                        ));
                        continue;
                    }
                },
                SignalSource::Bond(b) => match g.info.bonds.get(b) {
                    Some(bond) => (format!("bond {}", bond.name), bond_home(b)),
                    None => {
                        warnings.push(format!(
                            "{} is modulated by bond {b}, which does not exist; ignored",
                            el.name
                        ));
                        continue;
                    }
                },
            };
            let origin = origin.filter(|&o| !c.removed[o]);
            push(Signal {
                kind: SignalKind::Modulation,
                carries,
                from_element: origin.map(|o| g.name(o).to_string()),
                to_element: el.name.clone(),
                from_subgraph: origin.map(|o| sub_of[o]),
                to_subgraph: sub_of[e],
                from_partition: None,
                to_partition: 0,
            });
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

    Partitioning {
        subgraphs,
        signals,
        partitions,
    }
}
