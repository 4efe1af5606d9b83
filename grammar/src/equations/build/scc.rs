//! Equation building, strongly connected components of the definitions' dependencies.

use super::*;

/// Tarjan's strongly connected components over `nodes`, following `deps` (edges to
/// what a node reads) restricted to `nodes`. Components come out dependencies first.
pub(super) fn components(nodes: &[VarId], deps: &dyn Fn(VarId) -> Vec<VarId>) -> Vec<Vec<VarId>> {
    let set: HashSet<VarId> = nodes.iter().copied().collect();
    let mut index: HashMap<VarId, usize> = HashMap::new();
    let mut low: HashMap<VarId, usize> = HashMap::new();
    let mut on_stack = HashSet::new();
    let mut stack = Vec::new();
    let mut out = Vec::new();
    let mut counter = 0;
    // Iterative DFS: (node, its filtered deps, next dep position).
    for &root in nodes {
        if index.contains_key(&root) {
            continue;
        }
        let mut work: Vec<(VarId, Vec<VarId>, usize)> = Vec::new();
        let start = |v: VarId,
                     index: &mut HashMap<VarId, usize>,
                     low: &mut HashMap<VarId, usize>,
                     counter: &mut usize,
                     stack: &mut Vec<VarId>,
                     on_stack: &mut HashSet<VarId>| {
            index.insert(v, *counter);
            low.insert(v, *counter);
            *counter += 1;
            stack.push(v);
            on_stack.insert(v);
            let d: Vec<VarId> = deps(v).into_iter().filter(|u| set.contains(u)).collect();
            (v, d, 0)
        };
        work.push(start(
            root,
            &mut index,
            &mut low,
            &mut counter,
            &mut stack,
            &mut on_stack,
        ));
        while let Some(top) = work.last_mut() {
            let (v, ref d, ref mut pos) = *top;
            if *pos < d.len() {
                let u = d[*pos];
                *pos += 1;
                if !index.contains_key(&u) {
                    let frame = start(
                        u,
                        &mut index,
                        &mut low,
                        &mut counter,
                        &mut stack,
                        &mut on_stack,
                    );
                    work.push(frame);
                } else if on_stack.contains(&u) {
                    let l = low[&v].min(index[&u]);
                    low.insert(v, l);
                }
            } else {
                work.pop();
                if let Some(parent) = work.last() {
                    let p = parent.0;
                    let l = low[&p].min(low[&v]);
                    low.insert(p, l);
                }
                if low[&v] == index[&v] {
                    let mut comp = Vec::new();
                    loop {
                        let w = stack.pop().unwrap();
                        on_stack.remove(&w);
                        comp.push(w);
                        if w == v {
                            break;
                        }
                    }
                    comp.sort_unstable();
                    out.push(comp);
                }
            }
        }
    }
    out
}
