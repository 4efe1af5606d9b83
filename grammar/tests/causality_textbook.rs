//! Causality (SCAP) on textbook graphs: the strokes that the procedure must give, and
//! the diagnostics of graphs that cannot be assigned, snapshotted and checked for
//! naming the elements and bonds involved.

mod equations_support;

use bgc_lang::causality::{assign, plain_text, Causality, StorageCausality};
use bgc_lang::elaborate::{ElementId, ElementKind, Graph};
use bgc_lang::equations::derive;
use equations_support::textbook::*;

fn el(g: &Graph, name: &str) -> ElementId {
    ElementId(g.elements.iter().position(|e| e.name == name).unwrap())
}

/// The constraint of every element, checked independently of the procedure.
fn assert_consistent(g: &Graph, c: &Causality) {
    for (i, e) in ElementId::all(g.elements.len()).zip(&g.elements) {
        let sets: Vec<bool> = e.bonds.iter().map(|&b| c.sets_effort(g, i, b)).collect();
        match e.kind {
            ElementKind::Zero => assert_eq!(sets.iter().filter(|s| !**s).count(), 1, "{}", e.name),
            ElementKind::One => assert_eq!(sets.iter().filter(|s| **s).count(), 1, "{}", e.name),
            ElementKind::TF | ElementKind::MTF => assert_ne!(sets[0], sets[1], "{}", e.name),
            ElementKind::GY | ElementKind::MGY => assert_eq!(sets[0], sets[1], "{}", e.name),
            ElementKind::Se | ElementKind::MSe => assert!(sets[0]),
            ElementKind::Sf | ElementKind::MSf => assert!(!sets[0]),
            ElementKind::I => assert!(!sets[0], "{} integral", e.name),
            ElementKind::C => assert!(sets[0], "{} integral", e.name),
            ElementKind::R => {}
        }
    }
}

#[test]
fn textbook_graphs_get_integral_causality() {
    for g in [
        rlc(),
        mass_spring_damper(),
        lever(),
        dc_motor(),
        network(),
        quarter_car(),
        rr_loop(),
    ] {
        let (c, d) = assign(&g);
        assert!(d.is_empty(), "{}: {}", g.name, plain_text(&d));
        assert!(c.is_valid());
        assert_consistent(&g, &c);
        assert!(c.derivative_elements().is_empty());
        for (i, e) in g.elements.iter().enumerate() {
            assert_eq!(c.storage[i].is_some(), e.kind.is_storage());
        }
    }
}

#[test]
fn resistors_follow_the_junction_structure() {
    // Network: the resistors on the 0-junctions take the effort (conductance form), the
    // one in series with the inductor takes the flow (resistance form).
    let g = network();
    let (c, _) = assign(&g);
    let r1 = el(&g, "res1");
    let r2 = el(&g, "res2");
    assert!(!c.sets_effort(&g, r1, g.elements[r1].bonds[0]));
    assert!(c.sets_effort(&g, r2, g.elements[r2].bonds[0]));
    // The R-R loop: r1 is free and takes resistance form, which closes the loop.
    let g = rr_loop();
    let (c, _) = assign(&g);
    let r1 = el(&g, "r1");
    let r2 = el(&g, "r2");
    assert!(c.sets_effort(&g, r1, g.elements[r1].bonds[0]));
    assert!(!c.sets_effort(&g, r2, g.elements[r2].bonds[0]));
}

#[test]
fn derivative_causality_is_reported() {
    let g = rigid_lever();
    let (c, d) = assign(&g);
    assert_eq!(
        c.storage[el(&g, "mass2")],
        Some(StorageCausality::Derivative)
    );
    assert_eq!(c.derivative_elements(), vec![el(&g, "mass2")]);
    assert_eq!(d.len(), 1, "{}", plain_text(&d));
    let d0 = &d[0];
    assert_eq!(d0.primary.span, g.elements[el(&g, "mass2")].span);
    assert!(d0.message.contains("mass2.p"));
    assert!(
        d0.primary.message.contains("mass1.p"),
        "names the state it depends on"
    );
    assert!(d0.notes[0].contains("parasitic"));
    let (s, d2) = derive(&g);
    assert!(s.is_none());
    assert_eq!(d2, d);
    insta::assert_snapshot!("rigid_lever", plain_text(&d));
}

#[test]
fn two_effort_sources_conflict() {
    let g = two_efforts();
    let (c, d) = assign(&g);
    assert!(!c.is_valid());
    assert_eq!(d.len(), 1, "{}", plain_text(&d));
    assert_eq!(d[0].primary.span, g.elements[el(&g, "battery2")].span);
    assert!(d[0]
        .message
        .contains("two efforts imposed on 0-junction `node`"));
    assert!(d[0].primary.message.contains("battery2"));
    assert_eq!(d[0].secondary[0].span, g.bonds[1].span);
    assert_eq!(d[0].secondary[1].span, g.bonds[0].span);
    assert!(d[0].secondary[1].message.contains("battery1"));
    assert!(derive(&g).0.is_none());
    insta::assert_snapshot!("two_efforts", plain_text(&d));
}

#[test]
fn two_flows_on_a_one_junction_conflict() {
    use bgc_lang::elaborate::ElementKind::*;
    use equations_support::{Builder, X};
    let mut b = Builder::new("two_flows");
    let s1 = b.lin(Sf, "pump1", X::num(1.0));
    let s2 = b.lin(Sf, "pump2", X::num(2.0));
    let j = b.junction(One, "pipe");
    let r = b.lin(R, "valve", X::num(3.0));
    b.bond(s1, j);
    b.bond(j, s2);
    b.bond(j, r);
    let (_, d) = assign(&b.g);
    assert_eq!(d.len(), 1);
    assert!(d[0]
        .message
        .contains("two flows imposed on 1-junction `pipe`"));
    assert!(d[0].primary.message.contains("pump2"));
    assert!(d[0].secondary[1].message.contains("pump1"));
    insta::assert_snapshot!("two_flows", plain_text(&d));
}

#[test]
fn junction_conflict_between_storage_and_source() {
    // Se and C on one 0-junction: the C is forced into derivative causality by the
    // source, which is its only dependency.
    use bgc_lang::elaborate::ElementKind::*;
    use equations_support::{Builder, X};
    let mut b = Builder::new("source_on_capacitor");
    let s = b.lin(Se, "battery", X::num(1.0));
    let j = b.junction(Zero, "node");
    let cap = b.lin(C, "cap", X::num(1e-3));
    b.bond(s, j);
    b.bond(j, cap);
    let (c, d) = assign(&b.g);
    assert_eq!(c.derivative_elements(), vec![cap]);
    assert!(
        d[0].primary.message.contains("Se `battery`"),
        "{}",
        plain_text(&d)
    );
    insta::assert_snapshot!("source_on_capacitor", plain_text(&d));
}

#[test]
fn inverted_nonlinear_law_is_reported() {
    let g = inverted_law();
    let (_, d) = assign(&g);
    assert_eq!(d.len(), 1, "{}", plain_text(&d));
    assert!(d[0].message.contains("f = g(e)"));
    assert!(d[0].primary.message.contains("e = f(f)"));
    assert_eq!(d[0].primary.span, g.elements[el(&g, "drag")].span);
    insta::assert_snapshot!("inverted_law", plain_text(&d));
}

#[test]
fn nonlinear_loop_is_reported_with_its_cycle() {
    let g = nonlinear_loop();
    let (c, d) = assign(&g);
    assert!(d.is_empty() && c.is_valid());
    let (s, d) = derive(&g);
    assert!(s.is_none());
    assert_eq!(d.len(), 1, "{}", plain_text(&d));
    let note = &d[0].notes[0];
    for name in ["r1", "r2", "branch", "a"] {
        assert!(note.contains(name), "cycle names {name}: {note}");
    }
    insta::assert_snapshot!("nonlinear_loop", plain_text(&d));
}

#[test]
fn two_flows_on_a_zero_junction_conflict() {
    // Two flow sources on one 0-junction and nothing to take the flow difference.
    use bgc_lang::elaborate::ElementKind::*;
    use equations_support::{Builder, X};
    let mut b = Builder::new("two_flows_on_a_node");
    let s1 = b.lin(Sf, "in", X::num(1.0));
    let s2 = b.lin(Sf, "out", X::num(2.0));
    let j = b.junction(Zero, "node");
    b.bond(s1, j);
    b.bond(j, s2);
    let (c, d) = assign(&b.g);
    assert!(!c.is_valid());
    assert_eq!(d.len(), 1, "{}", plain_text(&d));
    assert!(d[0].message.contains("`out`"));
    assert_eq!(d[0].primary.span, b.g.elements[s2].span);
    insta::assert_snapshot!("two_flows_on_a_node", plain_text(&d));
}

#[test]
fn sources_on_both_sides_of_a_transformer() {
    // Se -> TF -> Se: the TF passes the first effort through, so the second source
    // would have to take it.
    use bgc_lang::elaborate::ElementKind::*;
    use equations_support::{Builder, X};
    let mut b = Builder::new("se_tf_se");
    let s1 = b.lin(Se, "push", X::num(1.0));
    let tf = b.lin(TF, "gear", X::num(2.0));
    let s2 = b.lin(Se, "brake", X::num(3.0));
    b.bond(s1, tf);
    b.bond(tf, s2);
    let (c, d) = assign(&b.g);
    assert!(!c.is_valid());
    assert_eq!(d.len(), 1, "{}", plain_text(&d));
    assert!(d[0]
        .message
        .contains("Se `brake` is forced against its causality"));
    assert!(d[0].notes[0].contains("TF `gear`"));
    insta::assert_snapshot!("se_tf_se", plain_text(&d));
}
