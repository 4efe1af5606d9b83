//! The guarantees of a [`Graph`] (listed in [`super::graph`]), checked: elaboration
//! calls [`Graph::validate`] in debug builds, and the tests call it on every corpus
//! graph. A failure is a bug of the elaborator, never of the model.

use super::graph::{ElementId, Graph, Law, Quantity};
use std::collections::HashSet;

impl Graph {
    /// Every broken guarantee, one message each; `Ok` when there is none.
    pub fn validate(&self) -> Result<(), Vec<String>> {
        let g = self;
        let mut errs = Vec::new();
        let mut check = |ok: bool, msg: &dyn Fn() -> String| {
            if !ok {
                errs.push(msg());
            }
        };
        let mut names = HashSet::new();
        for (idx, e) in g.elements.iter().enumerate() {
            let idx = ElementId(idx);
            check(names.insert(&e.name), &|| {
                format!("element name {} twice", e.name)
            });
            // Junctions have no law; every other element has one.
            check(e.kind.is_junction() == (e.law == Law::None), &|| {
                format!("law of {}", e.name)
            });
            if e.kind.is_two_port() {
                check(e.bonds.len() == 2, &|| format!("bonds of {}", e.name));
            } else if !e.kind.is_junction() {
                check(e.bonds.len() == 1, &|| format!("bonds of {}", e.name));
            }
            for b in &e.bonds {
                let own = g
                    .bonds
                    .get(b.0)
                    .is_some_and(|bd| bd.from == idx || bd.to == idx);
                check(own, &|| format!("{} lists a bond not its own", e.name));
            }
            // Every bond of the graph at this element is listed exactly once.
            let attached = g
                .bonds
                .iter()
                .filter(|b| b.from == idx || b.to == idx)
                .count();
            check(attached == e.bonds.len(), &|| {
                format!("bonds of {}", e.name)
            });
        }
        let mut bond_names = HashSet::new();
        for b in &g.bonds {
            check(bond_names.insert(&b.name), &|| {
                format!("bond name {} twice", b.name)
            });
            check(
                b.from.0 < g.elements.len() && b.to.0 < g.elements.len() && b.from != b.to,
                &|| format!("ends of bond {}", b.name),
            );
        }
        for (i, par) in g.params.iter().enumerate() {
            par.default.for_each_leaf(&mut |q| {
                check(matches!(q, Quantity::Param(j) if j.0 < i), &|| {
                    format!("default of {} reads {q:?}", par.name)
                });
            });
        }
        for (i, s) in g.signals.iter().enumerate() {
            s.expr.for_each_leaf(&mut |q| {
                if let Quantity::Signal(j) = q {
                    check(j.0 < i, &|| {
                        format!("signal {} reads a later signal", s.name)
                    });
                }
                check(
                    !matches!(
                        q,
                        Quantity::OwnEffort(_) | Quantity::OwnFlow(_) | Quantity::OwnState
                    ),
                    &|| format!("signal {} reads an element's own variable", s.name),
                );
            });
        }
        for t in &g.tables {
            check(!t.xs.is_empty() && t.xs.len() == t.ys.len(), &|| {
                format!("table {}: lengths", t.name)
            });
            check(t.xs.windows(2).all(|w| w[0] < w[1]), &|| {
                format!("table {}: not increasing", t.name)
            });
        }
        for gr in &g.groups {
            check(gr.elements.iter().all(|e| e.0 < g.elements.len()), &|| {
                format!("group {}: element out of range", gr.name)
            });
        }
        if errs.is_empty() {
            Ok(())
        } else {
            Err(errs)
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::diagnostic::Sources;
    use crate::elaborate::elaborate_source;

    fn graph() -> crate::elaborate::Graph {
        let mut sources = Sources::default();
        let text = "model m { Se s = 1; 1 j; I m = 2; s -> j; j -> m; }".to_string();
        let id = sources.add("m.bg", text);
        let (g, diags) = elaborate_source(&mut sources, id, &[]);
        g.unwrap_or_else(|| panic!("{diags:?}"))
    }

    #[test]
    fn an_elaborated_graph_is_valid() {
        assert_eq!(graph().validate(), Ok(()));
    }

    #[test]
    fn broken_guarantees_are_each_reported() {
        let mut g = graph();
        g.elements[2].name = g.elements[0].name.clone();
        g.elements[1].bonds.pop();
        let broken = g.validate().unwrap_err();
        assert!(broken.iter().any(|m| m.contains("twice")), "{broken:?}");
        assert!(
            broken.iter().any(|m| m.starts_with("bonds of")),
            "{broken:?}"
        );
    }
}
