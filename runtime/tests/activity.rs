//! Activity analysis on hand-built models and measurements: conditioning per Tables
//! 4.1/4.2, partitions and their roles, group metric, power balance, report format.

use std::collections::BTreeSet;

use bgc_runtime::activity::{
    analyze, ActivityReport, AnalysisOptions, BondMeasurement, HalfArrow, Partition, Quantity,
    Replacement, Role, Scenario, Section, SignalKind, SourceKind,
};
use bgc_runtime::{
    BondInfo, ElementInfo, ElementKind, GroupInfo, ModelInfo, SignalSource, StateInfo, StateKind,
};
use ElementKind::*;

/// A model under construction with its measurement.
struct Net {
    info: ModelInfo,
    activity: Vec<f64>,
    work: Vec<f64>,
    energy: Vec<f64>,
}

impl Net {
    fn new(name: &str) -> Self {
        Net {
            info: ModelInfo {
                name: name.into(),
                ..Default::default()
            },
            activity: vec![],
            work: vec![],
            energy: vec![],
        }
    }
    fn el(&mut self, name: &str, kind: ElementKind) -> usize {
        self.info.elements.push(ElementInfo {
            name: name.into(),
            kind,
            bonds: vec![],
            modulated_by: vec![],
        });
        self.info.elements.len() - 1
    }
    /// Bond `from -> to` named `from->to`, with activity `a` and work 0.
    fn bond(&mut self, from: usize, to: usize, a: f64) -> usize {
        self.bond_w(from, to, a, 0.0)
    }
    fn bond_w(&mut self, from: usize, to: usize, a: f64, w: f64) -> usize {
        let b = self.info.bonds.len();
        let name = format!(
            "{}->{}",
            self.info.elements[from].name, self.info.elements[to].name
        );
        self.info.bonds.push(BondInfo { name, from, to });
        self.info.elements[from].bonds.push(b);
        self.info.elements[to].bonds.push(b);
        self.activity.push(a);
        self.work.push(w);
        b
    }
    fn state(&mut self, name: &str, kind: StateKind, element: Option<usize>, de: f64) -> usize {
        self.info.states.push(StateInfo {
            name: name.into(),
            kind,
            element,
        });
        self.energy.push(de);
        self.info.states.len() - 1
    }
    fn modulate(&mut self, e: usize, s: SignalSource) {
        self.info.elements[e].modulated_by.push(s);
    }
    fn group(&mut self, name: &str, members: &[usize]) {
        self.info.groups.push(GroupInfo {
            name: name.into(),
            elements: members.to_vec(),
        });
    }
    fn measurement(&self) -> BondMeasurement {
        BondMeasurement {
            t_from: 0.0,
            t_to: 1.0,
            activity: self.activity.clone(),
            work: self.work.clone(),
            stored_energy_change: self.energy.clone(),
        }
    }
    fn run(&self) -> ActivityReport {
        self.run_at(AnalysisOptions::default().threshold)
    }
    fn run_at(&self, threshold: f64) -> ActivityReport {
        let r = analyze(
            &self.info,
            &self.measurement(),
            &AnalysisOptions { threshold },
        );
        assert!(
            r.warnings.is_empty(),
            "unexpected warnings {:?}",
            r.warnings
        );
        r
    }
}

fn partition_of<'a>(r: &'a ActivityReport, element: &str) -> &'a Partition {
    r.partitions
        .iter()
        .find(|p| p.elements.iter().any(|e| e == element))
        .unwrap_or_else(|| panic!("{element} is in no partition"))
}

fn set(names: &[&str]) -> BTreeSet<String> {
    names.iter().map(|s| s.to_string()).collect()
}

fn elements(p: &Partition) -> BTreeSet<String> {
    p.elements.iter().cloned().collect()
}

/// The single modulated source of a report.
fn only_source(r: &ActivityReport) -> (&Scenario, &Replacement) {
    assert_eq!(r.conditioned.len(), 1, "{:#?}", r.conditioned);
    let c = &r.conditioned[0];
    (&c.scenario, &c.replacement)
}

#[allow(clippy::type_complexity)]
fn source_fields(
    rep: &Replacement,
) -> (
    SourceKind,
    &str,
    &str,
    Quantity,
    &[String],
    &str,
    &str,
    HalfArrow,
    Option<&str>,
) {
    match rep {
        Replacement::ModulatedSource {
            source,
            value,
            modulating_junction,
            quantity,
            absorbed,
            attached_to,
            bond,
            half_arrow,
            driven_element,
            ..
        } => (
            *source,
            value,
            modulating_junction,
            *quantity,
            absorbed,
            attached_to,
            bond,
            *half_arrow,
            driven_element.as_deref(),
        ),
        other => panic!("expected a modulated source, got {other:?}"),
    }
}

/// A large mass-spring system (`v1`, activities 100, 80, 60) and a tiny one (`v2`)
/// joined through a coupling spring junction `c`; `coupling` is the activity of the
/// bond `v1 -> c`, `reversed` writes that bond as `c -> v1`.
fn two_oscillators(coupling: f64, reversed: bool) -> Net {
    oscillators([coupling, 0.45, 0.05, 0.04, 0.03], reversed)
}

/// As [`two_oscillators`] with the activities of `v1->c, c->kc, c->v2, v2->m2, v2->k2`.
fn oscillators(acts: [f64; 5], reversed: bool) -> Net {
    let mut n = Net::new("two_oscillators");
    let f = n.el("F", Se);
    let v1 = n.el("v1", One);
    let m1 = n.el("m1", I);
    let k1 = n.el("k1", C);
    let c = n.el("c", Zero);
    let kc = n.el("kc", C);
    let v2 = n.el("v2", One);
    let m2 = n.el("m2", I);
    let k2 = n.el("k2", C);
    n.bond(f, v1, 100.0);
    n.bond(v1, m1, 80.0);
    n.bond(v1, k1, 60.0);
    if reversed {
        n.bond(c, v1, acts[0]);
    } else {
        n.bond(v1, c, acts[0]);
    }
    n.bond(c, kc, acts[1]);
    n.bond(c, v2, acts[2]);
    n.bond(v2, m2, acts[3]);
    n.bond(v2, k2, acts[4]);
    n
}

#[test]
fn weak_junction_bond_makes_the_big_system_drive_the_small_one() {
    for reversed in [false, true] {
        let r = two_oscillators(0.5, reversed).run();
        let name = if reversed { "c->v1" } else { "v1->c" };
        // RA at v1 = 0.5 / 100 (inactive), at c = 0.5 / 0.5 (active): case B of
        // Table 4.1 (i), an MSf modulated by v1's flow feeding c.
        let (scenario, rep) = only_source(&r);
        assert_eq!(*scenario, Scenario::InternalBond);
        let (kind, value, junction, q, absorbed, attached, bond, arrow, driven) =
            source_fields(rep);
        assert_eq!(kind, SourceKind::MSf);
        assert_eq!(value, "v1.f");
        assert_eq!(junction, "v1");
        assert_eq!(q, Quantity::Flow);
        assert!(absorbed.is_empty());
        assert_eq!(attached, "c");
        assert_eq!(bond, name);
        assert_eq!(
            arrow,
            if reversed {
                HalfArrow::ElementToSource
            } else {
                HalfArrow::SourceToElement
            }
        );
        assert_eq!(driven, None);
        assert_eq!(r.conditioned[0].ends.len(), 2);
        assert_eq!(r.conditioned[0].ends[0].junction, "v1");
        assert!((r.conditioned[0].ends[0].ra - 0.005).abs() < 1e-12);
        assert!(!r.conditioned[0].ends[1].inactive);

        assert_eq!(r.partitions.len(), 2);
        let big = partition_of(&r, "m1");
        let small = partition_of(&r, "m2");
        assert_eq!(elements(big), set(&["F", "v1", "m1", "k1"]));
        assert_eq!(elements(small), set(&["c", "kc", "v2", "m2", "k2"]));
        assert_eq!(big.role, Role::Driving);
        assert_eq!(small.role, Role::Driven);
        assert_eq!(big.drives, vec![small.id]);
        assert_eq!(small.driven_by, vec![big.id]);
        assert_eq!(small.new_sources, vec![format!("MSf[{name}]")]);
        assert_eq!(big.outgoing.len(), 1);
        let s = &big.outgoing[0];
        assert_eq!(s.kind, SignalKind::Conditioning);
        assert_eq!(s.carries, "v1.f");
        assert_eq!(s.from_element.as_deref(), Some("v1"));
        assert_eq!(s.to_element, format!("MSf[{name}]"));
        assert_eq!(small.incoming, big.outgoing);
        assert!(small.outgoing.is_empty() && big.incoming.is_empty());
    }
}

#[test]
fn strong_coupling_stays_one_partition() {
    // RA of v1 -> c at v1 is 0.5: nothing is inactive anywhere.
    let r = oscillators([50.0, 45.0, 5.0, 4.0, 3.0], false).run();
    assert!(r.conditioned.is_empty() && r.not_conditioned.is_empty());
    assert_eq!(r.subgraphs.len(), 1);
    assert_eq!(r.partitions.len(), 1);
    assert_eq!(r.partitions[0].role, Role::Isolated);
    assert_eq!(r.partitions[0].elements.len(), 9);
    assert!(r.signals.is_empty());
    // At the threshold exactly the bond is not inactive (strict comparison).
    let r = oscillators([5.0, 4.5, 0.5, 0.4, 0.3], false).run_at(0.05);
    assert_eq!(r.junctions[0].bonds[3].ra, 0.05);
    assert!(r.conditioned.is_empty());
    assert_eq!(r.partitions.len(), 1);
}

#[test]
fn relative_activity_is_activity_over_the_junction_maximum() {
    let r = two_oscillators(0.5, false).run();
    let c = r.junctions.iter().find(|j| j.junction == "c").unwrap();
    assert_eq!(c.max_activity, 0.5);
    let ras: Vec<(String, String, f64, bool)> = c
        .bonds
        .iter()
        .map(|b| (b.bond.clone(), b.other_end.clone(), b.ra, b.inactive))
        .collect();
    assert_eq!(
        ras,
        vec![
            ("v1->c".into(), "v1".into(), 1.0, false),
            ("c->kc".into(), "kc".into(), 0.45 / 0.5, false),
            ("c->v2".into(), "v2".into(), 0.05 / 0.5, false),
        ]
    );
    let v2 = r.junctions.iter().find(|j| j.junction == "v2").unwrap();
    assert_eq!(v2.bonds[0].ra, 1.0);
    assert_eq!(v2.bonds[2].ra, 0.03 / 0.05);
    // Ranking: largest first, shares sum to 1.
    let ranked: Vec<&str> = r.bonds.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(
        ranked,
        ["F->v1", "v1->m1", "v1->k1", "v1->c", "c->kc", "c->v2", "v2->m2", "v2->k2"]
    );
    assert_eq!(r.bonds[0].rank, 1);
    assert_eq!(
        (r.bonds[0].from.as_str(), r.bonds[0].to.as_str()),
        ("F", "v1")
    );
    let total = 100.0 + 80.0 + 60.0 + 0.5 + 0.45 + 0.05 + 0.04 + 0.03;
    assert!((r.total_activity - total).abs() < 1e-12);
    assert!((r.bonds[0].share - 100.0 / total).abs() < 1e-15);
    let sum: f64 = r.bonds.iter().map(|b| b.share).sum();
    assert!((sum - 1.0).abs() < 1e-12);
}

#[test]
fn idle_junction_judges_nothing_and_is_driven() {
    // A resting subsystem: every bond at j2 has zero activity.
    let mut n = Net::new("idle");
    let s = n.el("s", Se);
    let j1 = n.el("j1", One);
    let m1 = n.el("m1", I);
    let j2 = n.el("j2", Zero);
    let k2 = n.el("k2", C);
    n.bond(s, j1, 10.0);
    n.bond(j1, m1, 10.0);
    n.bond(j1, j2, 0.0);
    n.bond(j2, k2, 0.0);
    let r = n.run();
    let jj = r.junctions.iter().find(|j| j.junction == "j2").unwrap();
    assert!(jj.idle);
    assert!(jj.bonds.iter().all(|b| b.ra == 1.0 && !b.inactive));
    // Inactive at j1 only: one driven partition {j2, k2}.
    assert_eq!(r.conditioned.len(), 1);
    assert_eq!(partition_of(&r, "k2").role, Role::Driven);
    assert_eq!(partition_of(&r, "m1").role, Role::Driving);
}

/// `a` (0- or 1-junction, large, with a C/I and an Se) joined by a bond of activity 0.1
/// to `b` (the other kind, small). `b_big` makes `b` large too.
fn junction_pair(a_kind: ElementKind, b_kind: ElementKind, a_to_b: bool, b_big: bool) -> Net {
    let mut n = Net::new("pair");
    let s = n.el("s", Se);
    let a = n.el("a", a_kind);
    let za = n.el("za", C);
    let b = n.el("b", b_kind);
    let zb = n.el("zb", I);
    let rb = n.el("rb", R);
    n.bond(s, a, 10.0);
    n.bond(a, za, 8.0);
    if a_to_b {
        n.bond(a, b, 0.1);
    } else {
        n.bond(b, a, 0.1);
    }
    n.bond(b, zb, if b_big { 10.0 } else { 0.1 });
    n.bond(b, rb, if b_big { 9.0 } else { 0.09 });
    n
}

#[test]
fn table_4_1_scenario_i_case_a_mse_from_the_0_junction() {
    for a_to_b in [true, false] {
        let r = junction_pair(Zero, One, a_to_b, false).run();
        let (scenario, rep) = only_source(&r);
        assert_eq!(*scenario, Scenario::InternalBond);
        let (kind, value, junction, q, _, attached, _, arrow, driven) = source_fields(rep);
        assert_eq!(
            (kind, value, junction, q, attached),
            (SourceKind::MSe, "a.e", "a", Quantity::Effort, "b")
        );
        assert_eq!(driven, None);
        // 0 -> MSe -> 1: the source keeps the bond's half arrow relative to b.
        let want = if a_to_b {
            HalfArrow::SourceToElement
        } else {
            HalfArrow::ElementToSource
        };
        assert_eq!(arrow, want);
        assert_eq!(partition_of(&r, "za").role, Role::Driving);
        assert_eq!(partition_of(&r, "zb").role, Role::Driven);
        assert_eq!(partition_of(&r, "zb").incoming[0].carries, "a.e");
    }
}

#[test]
fn table_4_1_scenario_i_case_b_msf_from_the_1_junction() {
    let r = junction_pair(One, Zero, true, false).run();
    let (kind, value, junction, q, _, attached, _, arrow, _) = source_fields(only_source(&r).1);
    assert_eq!(
        (kind, value, junction, q, attached, arrow),
        (
            SourceKind::MSf,
            "a.f",
            "a",
            Quantity::Flow,
            "b",
            HalfArrow::SourceToElement
        )
    );
    assert_eq!(partition_of(&r, "zb").role, Role::Driven);
}

#[test]
fn table_4_1_scenario_i_inactive_at_both_ends_removes_the_bond() {
    let r = junction_pair(Zero, One, true, true).run();
    assert_eq!(r.conditioned.len(), 1);
    let c = &r.conditioned[0];
    assert_eq!(c.scenario, Scenario::InternalBond);
    assert_eq!(c.replacement, Replacement::Removed { elements: vec![] });
    assert!(c.ends.iter().all(|e| e.inactive));
    assert!(r.removed_elements.is_empty());
    assert_eq!(r.partitions.len(), 2);
    assert!(r.signals.is_empty());
    assert!(r.partitions.iter().all(|p| p.role == Role::Isolated));
}

#[test]
fn table_4_1_scenarios_ii_iii_external_elements_become_driven() {
    for (jk, zk, value, src) in [
        (Zero, C, "j.e", SourceKind::MSe),
        (Zero, R, "j.e", SourceKind::MSe),
        (One, I, "j.f", SourceKind::MSf),
        (One, R, "j.f", SourceKind::MSf),
    ] {
        let mut n = Net::new("external");
        let s = n.el("s", Se);
        let j = n.el("j", jk);
        let big = n.el("big", if zk == I { C } else { I });
        let z = n.el("z", zk);
        n.bond(s, j, 10.0);
        n.bond(j, big, 9.0);
        n.bond(j, z, 0.2);
        let r = n.run();
        let (scenario, rep) = only_source(&r);
        assert_eq!(*scenario, Scenario::ExternalElement);
        let (kind, v, junction, _, _, attached, _, arrow, driven) = source_fields(rep);
        assert_eq!((kind, v, junction, attached), (src, value, "j", "z"));
        assert_eq!(arrow, HalfArrow::SourceToElement);
        assert_eq!(driven, Some("z"));
        let pz = partition_of(&r, "z");
        assert_eq!(elements(pz), set(&["z"]));
        assert_eq!(pz.role, Role::Driven);
        assert_eq!(partition_of(&r, "big").role, Role::Driving);
    }
}

/// `j1 -a- tp -b- j2` with `a` on port 1; `j1` and `j2` each with a storage element.
/// `inactive_side` 1 makes `a` inactive at `j1`, 2 makes `b` inactive at `j2`, 3 both.
fn two_port(tp_kind: ElementKind, k1: ElementKind, k2: ElementKind, inactive_side: u8) -> Net {
    let mut n = Net::new("two_port");
    let s1 = n.el("s1", Se);
    let j1 = n.el("j1", k1);
    let z1 = n.el("z1", C);
    let tp = n.el("t", tp_kind);
    let j2 = n.el("j2", k2);
    let z2 = n.el("z2", I);
    n.bond(s1, j1, 10.0);
    n.bond(j1, z1, 10.0);
    // Port 1 first.
    n.bond(j1, tp, 0.2);
    n.bond(tp, j2, 0.2);
    n.bond(j2, z2, if inactive_side >= 2 { 10.0 } else { 0.2 });
    if inactive_side == 2 {
        // Make j1 small so that `a` is active there.
        n.activity[0] = 0.2;
        n.activity[1] = 0.2;
    }
    n
}

#[test]
fn table_4_2_transformers_and_gyrators_are_absorbed_into_the_source() {
    // (2-port, j1 kind, j2 kind, inactive side, source, value, attached, arrow)
    let cases = [
        (TF, Zero, One, 1, SourceKind::MSe, "t.n * j1.e", "j2"),
        (TF, One, Zero, 1, SourceKind::MSf, "j1.f / t.n", "j2"),
        (MTF, Zero, One, 1, SourceKind::MSe, "t.n * j1.e", "j2"),
        (TF, Zero, One, 2, SourceKind::MSf, "t.n * j2.f", "j1"),
        (TF, One, Zero, 2, SourceKind::MSe, "j2.e / t.n", "j1"),
        (GY, One, One, 1, SourceKind::MSe, "t.r * j1.f", "j2"),
        (GY, Zero, Zero, 1, SourceKind::MSf, "j1.e / t.r", "j2"),
        (MGY, One, One, 2, SourceKind::MSe, "t.r * j2.f", "j1"),
        (GY, Zero, Zero, 2, SourceKind::MSf, "j2.e / t.r", "j1"),
    ];
    for (tk, k1, k2, side, src, value, attached) in cases {
        let r = two_port(tk, k1, k2, side).run();
        let what = format!("{tk:?} {k1:?} {k2:?} side {side}");
        let (scenario, rep) = only_source(&r);
        assert_eq!(*scenario, Scenario::TwoPort, "{what}");
        let (kind, v, junction, q, absorbed, att, bond, arrow, driven) = source_fields(rep);
        assert_eq!((kind, v, att), (src, value, attached), "{what}");
        let (j, near, far) = if side == 1 {
            ("j1", "j1->t", "t->j2")
        } else {
            ("j2", "t->j2", "j1->t")
        };
        assert_eq!(junction, j, "{what}");
        assert_eq!(
            q,
            if (if side == 1 { k1 } else { k2 }) == Zero {
                Quantity::Effort
            } else {
                Quantity::Flow
            }
        );
        assert_eq!(absorbed, ["t".to_string()], "{what}");
        assert_eq!(bond, far, "{what}");
        assert_eq!(r.conditioned[0].bonds, vec![near, far], "{what}");
        // The kept bond's direction: t -> j2 points into j2, j1 -> t points away from j1.
        let want = if side == 1 {
            HalfArrow::SourceToElement
        } else {
            HalfArrow::ElementToSource
        };
        assert_eq!(arrow, want, "{what}");
        assert_eq!(driven, None);
        // The 2-port goes with the source into the driven partition.
        let (driving, driven_z) = if side == 1 {
            ("z1", "z2")
        } else {
            ("z2", "z1")
        };
        assert_eq!(partition_of(&r, driving).role, Role::Driving, "{what}");
        let dp = partition_of(&r, driven_z);
        assert_eq!(dp.role, Role::Driven, "{what}");
        assert!(dp.elements.contains(&"t".to_string()), "{what}");
        assert!(r.removed_elements.is_empty());
    }
}

#[test]
fn table_4_2_both_bonds_inactive_removes_the_two_port() {
    let r = two_port(TF, Zero, One, 3).run();
    assert_eq!(r.conditioned.len(), 1);
    assert_eq!(r.conditioned[0].scenario, Scenario::TwoPort);
    assert_eq!(
        r.conditioned[0].replacement,
        Replacement::Removed {
            elements: vec!["t".into()]
        }
    );
    assert_eq!(r.removed_elements, vec!["t".to_string()]);
    assert!(r
        .partitions
        .iter()
        .all(|p| !p.elements.contains(&"t".into())));
    assert_eq!(r.partitions.len(), 2);
    assert!(r.signals.is_empty());
}

#[test]
fn chains_of_two_ports_compose() {
    // j1 (1, inactive) -> g (GY) -> t (TF) -> j2: f -> r f (effort) -> n r f.
    let mut n = Net::new("chain");
    let s = n.el("s", Sf);
    let j1 = n.el("j1", One);
    let m = n.el("m", I);
    let g = n.el("g", GY);
    let t = n.el("t", TF);
    let j2 = n.el("j2", Zero);
    let k = n.el("k", C);
    n.bond(s, j1, 10.0);
    n.bond(j1, m, 10.0);
    n.bond(j1, g, 0.1);
    n.bond(g, t, 0.1);
    n.bond(t, j2, 0.1);
    n.bond(j2, k, 0.1);
    let r = n.run();
    let (kind, value, _, _, absorbed, attached, bond, _, _) = source_fields(only_source(&r).1);
    assert_eq!(kind, SourceKind::MSe);
    assert_eq!(value, "g.r * t.n * j1.f");
    assert_eq!(absorbed, ["g".to_string(), "t".to_string()]);
    assert_eq!((attached, bond), ("j2", "t->j2"));
    assert_eq!(r.conditioned[0].bonds, vec!["j1->g", "g->t", "t->j2"]);
    assert_eq!(elements(partition_of(&r, "k")), set(&["g", "t", "j2", "k"]));
}

#[test]
fn two_ports_to_elements_and_sources() {
    // j (0, inactive) -> t -> m (I): MSe = t.n * j.e drives m, a trivial driven
    // partition that absorbed t.
    let mut n = Net::new("tf_to_element");
    let s = n.el("s", Sf);
    let j = n.el("j", Zero);
    let k = n.el("k", C);
    let t = n.el("t", TF);
    let m = n.el("m", I);
    n.bond(s, j, 10.0);
    n.bond(j, k, 10.0);
    n.bond(j, t, 0.1);
    n.bond(t, m, 0.1);
    let r = n.run();
    let (scenario, rep) = only_source(&r);
    assert_eq!(*scenario, Scenario::TwoPort);
    let (kind, value, _, _, absorbed, attached, _, _, driven) = source_fields(rep);
    assert_eq!((kind, value, attached), (SourceKind::MSe, "t.n * j.e", "m"));
    assert_eq!((absorbed, driven), (&["t".to_string()][..], Some("m")));
    assert_eq!(elements(partition_of(&r, "m")), set(&["t", "m"]));
    assert_eq!(partition_of(&r, "m").role, Role::Driven);

    // e (Se) -> t -> j (0, inactive there): carried back through t, the new source
    // would be an MSe onto the Se that sets j's effort: kept.
    let mut n = Net::new("se_through_tf");
    let e = n.el("e", Se);
    let t = n.el("t", TF);
    let j = n.el("j", Zero);
    let k = n.el("k", C);
    let sf = n.el("sf", Sf);
    n.bond(e, t, 0.1);
    n.bond(t, j, 0.1);
    n.bond(j, k, 10.0);
    n.bond(sf, j, 10.0);
    let r = n.run();
    assert!(r.conditioned.is_empty());
    assert_eq!(r.not_conditioned.len(), 1);
    assert_eq!(r.not_conditioned[0].bond, "t->j");
    assert!(r.not_conditioned[0].reason.contains("Se e"));
    assert_eq!(r.partitions.len(), 1);

    // A ring of 2-ports has no junction end: never judged, and no panic.
    let mut n = Net::new("ring");
    let a = n.el("a", TF);
    let b = n.el("b", GY);
    n.bond(a, b, 1.0);
    n.bond(b, a, 0.0);
    let r = n.run();
    assert!(r.conditioned.is_empty());
    assert_eq!(r.partitions.len(), 1);
}

#[test]
fn modulated_two_port_signals_count_in_the_subgraph_that_absorbs_it() {
    // The MTF reads a state of the driven side: once absorbed it is inside that side,
    // so no signal goes back and the partitions stay driving / driven.
    let mut n = two_port(MTF, Zero, One, 1);
    let z2 = n.info.element_index("z2").unwrap();
    let t = n.info.element_index("t").unwrap();
    let st = n.state("z2.p", StateKind::Momentum, Some(z2), f64::NAN);
    n.modulate(t, SignalSource::State(st));
    let r = n.run();
    assert_eq!(r.signals.len(), 1);
    assert_eq!(partition_of(&r, "z1").role, Role::Driving);
    assert_eq!(partition_of(&r, "z2").role, Role::Driven);

    // Read a state of the driving side instead: a second signal, same direction.
    let mut n = two_port(MTF, Zero, One, 1);
    let z1 = n.info.element_index("z1").unwrap();
    let st = n.state("z1.q", StateKind::Displacement, Some(z1), f64::NAN);
    n.modulate(t, SignalSource::State(st));
    let r = n.run();
    let driven = partition_of(&r, "z2");
    assert_eq!(driven.role, Role::Driven);
    let carried: BTreeSet<&str> = driven.incoming.iter().map(|s| s.carries.as_str()).collect();
    assert_eq!(carried, BTreeSet::from(["j1.e", "state z1.q"]));
    assert_eq!(
        driven
            .incoming
            .iter()
            .find(|s| s.kind == SignalKind::Modulation)
            .unwrap()
            .to_element,
        "t"
    );
}

#[test]
fn sources_on_low_ra_bonds() {
    // (source, junction, kept?): a source that imposes the junction's common variable
    // is kept; one whose variable is a negligible term becomes a driven partition.
    for (sk, jk, kept) in [
        (Se, Zero, true),
        (MSe, Zero, true),
        (Sf, One, true),
        (MSf, One, true),
        (Sf, Zero, false),
        (Se, One, false),
    ] {
        let mut n = Net::new("sources");
        let main = n.el("main", if jk == Zero { Sf } else { Se });
        let j = n.el("j", jk);
        let z = n.el("z", if jk == Zero { C } else { I });
        let small = n.el("small", sk);
        n.bond(main, j, 10.0);
        n.bond(j, z, 9.0);
        n.bond(small, j, 0.1);
        let r = n.run();
        let what = format!("{sk:?} at {jk:?}");
        if kept {
            assert!(r.conditioned.is_empty(), "{what}");
            assert_eq!(r.not_conditioned.len(), 1, "{what}");
            assert_eq!(r.not_conditioned[0].bond, "small->j");
            assert_eq!(r.not_conditioned[0].junction, "j");
            assert!((r.not_conditioned[0].ra - 0.01).abs() < 1e-12);
            assert_eq!(r.partitions.len(), 1, "{what}");
        } else {
            assert!(r.not_conditioned.is_empty(), "{what}");
            let (scenario, rep) = only_source(&r);
            assert_eq!(*scenario, Scenario::SourceBond, "{what}");
            let (_, _, _, _, _, attached, _, arrow, driven) = source_fields(rep);
            assert_eq!((attached, driven), ("small", Some("small")), "{what}");
            assert_eq!(arrow, HalfArrow::ElementToSource, "{what}");
            assert_eq!(partition_of(&r, "small").role, Role::Driven, "{what}");
            assert_eq!(partition_of(&r, "z").role, Role::Driving, "{what}");
        }
    }
}

#[test]
fn one_way_modulation_between_separate_power_graphs() {
    // Subsystem A (F -> a: ma) drives B (u -> b: mb) through u's modulation by ma.p.
    let mut n = Net::new("signals");
    let f = n.el("F", Se);
    let a = n.el("a", One);
    let ma = n.el("ma", I);
    let u = n.el("u", MSe);
    let b = n.el("b", One);
    let mb = n.el("mb", I);
    n.bond(f, a, 1.0);
    n.bond(a, ma, 1.0);
    n.bond(u, b, 1.0);
    n.bond(b, mb, 1.0);
    let pa = n.state("ma.p", StateKind::Momentum, Some(ma), 0.0);
    let pb = n.state("mb.p", StateKind::Momentum, Some(mb), 0.0);
    let theta = n.state("theta", StateKind::Integral, None, f64::NAN);
    n.modulate(u, SignalSource::State(pa));
    n.modulate(u, SignalSource::Flow(1)); // a->ma, in A as well
    let r = n.run();
    assert!(r.conditioned.is_empty());
    assert_eq!(r.partitions.len(), 2);
    let pa_ = partition_of(&r, "ma");
    let pb_ = partition_of(&r, "mb");
    assert_eq!(pa_.role, Role::Driving);
    assert_eq!(pb_.role, Role::Driven);
    let carried: Vec<&str> = pb_.incoming.iter().map(|s| s.carries.as_str()).collect();
    assert_eq!(carried, ["state ma.p", "bond a->ma.f"]);
    assert!(pb_.incoming.iter().all(|s| s.kind == SignalKind::Modulation
        && s.to_element == "u"
        && s.from_partition == Some(pa_.id)));

    // An integrator state is in no subgraph: listed, no effect on roles.
    let mut n2 = n;
    n2.modulate(f, SignalSource::State(theta));
    let r = n2.run();
    let pa_ = partition_of(&r, "ma");
    assert_eq!(pa_.role, Role::Driving);
    assert_eq!(pa_.incoming.len(), 1);
    assert_eq!(pa_.incoming[0].from_subgraph, None);
    assert_eq!(pa_.incoming[0].carries, "state theta");

    // Signals both ways make the two subgraphs one partition.
    let mut n3 = n2;
    n3.modulate(f, SignalSource::State(pb));
    let r = n3.run();
    assert_eq!(r.subgraphs.len(), 2);
    assert_eq!(r.partitions.len(), 1);
    assert_eq!(r.partitions[0].subgraphs, vec![0, 1]);
    assert_eq!(r.partitions[0].role, Role::Isolated);
}

#[test]
fn intermediate_partition_is_driving_and_driven() {
    // A drives B through a weak junction bond, B drives C through a modulation.
    let mut n = two_oscillators(0.5, false);
    let m2 = n.info.element_index("m2").unwrap();
    let p2 = n.state("m2.p", StateKind::Momentum, Some(m2), 0.0);
    let u = n.el("u", MSf);
    let w = n.el("w", Zero);
    let kw = n.el("kw", C);
    n.bond(u, w, 1.0);
    n.bond(w, kw, 1.0);
    n.modulate(u, SignalSource::State(p2));
    let r = n.run();
    assert_eq!(r.partitions.len(), 3);
    let a = partition_of(&r, "m1");
    let b = partition_of(&r, "m2");
    let c = partition_of(&r, "kw");
    assert_eq!(a.role, Role::Driving);
    assert_eq!(b.role, Role::DrivingAndDriven);
    assert_eq!(c.role, Role::Driven);
    assert_eq!(b.drives, vec![c.id]);
    assert_eq!(b.driven_by, vec![a.id]);
}

/// The thesis's beam arrangement: point 0-junctions P, Q with heave TFs to a rigid
/// 1-junction and mode TFs to a flexible mode junction; the group is the mode junction,
/// its I and C, and the mode TFs.
fn beam(p_mode: f64, q_mode: f64) -> Net {
    let mut n = Net::new("beam");
    let fp = n.el("fP", Se);
    let fq = n.el("fQ", Se);
    let p = n.el("P", Zero);
    let q = n.el("Q", Zero);
    let heave = n.el("heave", One);
    let hm = n.el("heave_mass", I);
    let ph = n.el("P_heave", TF);
    let qh = n.el("Q_heave", TF);
    let mode = n.el("mode[1]", One);
    let mm = n.el("mode_mass[1]", I);
    let mc = n.el("mode_spring[1]", C);
    let pm = n.el("P_mode[1]", TF);
    let qm = n.el("Q_mode[1]", TF);
    n.bond(fp, p, 100.0);
    n.bond(fq, q, 50.0);
    n.bond(p, ph, 99.0);
    n.bond(ph, heave, 99.0);
    n.bond(q, qh, 48.0);
    n.bond(qh, heave, 48.0);
    n.bond(heave, hm, 147.0);
    n.bond(p, pm, p_mode);
    n.bond(pm, mode, p_mode);
    n.bond(q, qm, q_mode);
    n.bond(qm, mode, q_mode);
    n.bond(mode, mm, 2.5);
    n.bond(mode, mc, 2.5);
    n.group("flexible", &[mode, mm, mc, pm, qm]);
    n
}

#[test]
fn an_empty_group_says_so_rather_than_reporting_a_boundary() {
    // The rigid variant of a model keeps the group's name but none of its elements.
    let mut n = beam(1.0, 2.0);
    n.group("flexible_in_rigid_variant", &[]);
    let r = n.run();
    let empty = &r.groups[1];
    assert_eq!(empty.members, 0);
    assert_eq!(empty.max_ra, None);
    assert_eq!(r.groups[0].members, 5);
    assert!(r.render_text().contains(
        "flexible_in_rigid_variant: empty (this variant of the model has no elements in it)"
    ));
}

#[test]
fn group_max_ra_is_measured_at_the_point_junctions_outside_the_group() {
    let r = beam(1.0, 2.0).run();
    let g = &r.groups[0];
    assert_eq!(g.group, "flexible");
    // RA at P = 1/100, at Q = 2/50; inside, at mode[1], they would be 0.4 and 0.8.
    assert!((g.max_ra.unwrap() - 0.04).abs() < 1e-12);
    assert_eq!(g.bond.as_deref(), Some("Q->Q_mode[1]"));
    assert_eq!(g.junction.as_deref(), Some("Q"));
    assert_eq!(g.below_threshold, Some(true));
    assert_eq!(g.boundary.len(), 2);
    assert_eq!(g.boundary[0].junction, "P");
    assert!((g.boundary[0].ra - 0.01).abs() < 1e-12);
    assert!(g.unmeasured.is_empty());

    // The rigid part drives the flexible mode, which absorbs its mode TFs.
    assert_eq!(r.conditioned.len(), 2);
    for c in &r.conditioned {
        let (kind, value, _, _, absorbed, attached, _, _, _) = source_fields(&c.replacement);
        assert_eq!(kind, SourceKind::MSe);
        assert_eq!(attached, "mode[1]");
        assert_eq!(absorbed.len(), 1);
        assert_eq!(
            value,
            format!("{}.n * {}.e", absorbed[0], c.ends[0].junction)
        );
    }
    assert_eq!(r.partitions.len(), 2);
    let flex = partition_of(&r, "mode[1]");
    assert_eq!(flex.role, Role::Driven);
    assert_eq!(
        elements(flex),
        set(&[
            "mode[1]",
            "mode_mass[1]",
            "mode_spring[1]",
            "P_mode[1]",
            "Q_mode[1]"
        ])
    );
    assert_eq!(partition_of(&r, "heave").role, Role::Driving);

    // Above the threshold at Q: not negligible, and the verdict flips.
    let r = beam(1.0, 2.0).run_at(0.03);
    assert_eq!(r.groups[0].below_threshold, Some(false));
    // Active at Q: the mode stays power-bonded to the rigid part, one partition.
    let r = beam(1.0, 5.0).run();
    assert!((r.groups[0].max_ra.unwrap() - 0.1).abs() < 1e-12);
    assert_eq!(r.groups[0].below_threshold, Some(false));
    assert_eq!(r.conditioned.len(), 1);
    assert_eq!(r.partitions.len(), 1);
    assert!(r.signals.is_empty());
}

#[test]
fn group_boundary_between_junctions_uses_the_outside_end() {
    // a (outside) -> b (inside): RA 0.03 at a, 0.857 at b; c (outside) -> b: RA 0.045
    // at c, 1 at b. The maximum outside is 0.045 at c.
    let mut n = Net::new("groups");
    let s = n.el("s", Se);
    let a = n.el("a", One);
    let ma = n.el("ma", I);
    let sc = n.el("sc", Sf);
    let c = n.el("c", Zero);
    let kc = n.el("kc", C);
    let b = n.el("b", Zero);
    let kb = n.el("kb", C);
    let lone = n.el("lone", I);
    n.bond(s, a, 100.0);
    n.bond(a, ma, 100.0);
    n.bond(a, b, 3.0);
    n.bond(sc, c, 100.0);
    n.bond(c, kc, 100.0);
    n.bond(c, b, 4.5);
    n.bond(b, kb, 3.5);
    n.bond(s, lone, 1.0);
    n.group("sub", &[b, kb]);
    n.group("lone", &[lone]);
    n.group("empty", &[]);
    let r = n.run();
    let g = &r.groups[0];
    assert!((g.max_ra.unwrap() - 0.045).abs() < 1e-12);
    assert_eq!(g.bond.as_deref(), Some("c->b"));
    assert_eq!(g.junction.as_deref(), Some("c"));
    assert_eq!(g.below_threshold, Some(true));
    // `lone`'s only boundary bond ends on a source: no RA there.
    let g = &r.groups[1];
    assert_eq!(g.unmeasured, vec!["s->lone".to_string()]);
    assert_eq!((g.max_ra, g.below_threshold), (None, None));
    assert!(r.groups[2].boundary.is_empty() && r.groups[2].max_ra.is_none());
}

#[test]
fn power_balance_arithmetic() {
    let mut n = Net::new("balance");
    let s = n.el("s", Se);
    let j = n.el("j", One);
    let m = n.el("m", I);
    let c = n.el("c", C);
    let r_ = n.el("r", R);
    let sf = n.el("sf", MSf);
    n.bond_w(s, j, 12.0, 10.0);
    n.bond_w(j, m, 3.0, 3.0);
    n.bond_w(c, j, 4.0, -2.0); // into c: +2
    n.bond_w(j, r_, 4.5, 4.5);
    n.bond_w(j, sf, 1.0, 1.5); // sf absorbs 1.5: delivers -1.5
    n.state("m.p", StateKind::Momentum, Some(m), 3.1);
    n.state("c.q", StateKind::Displacement, Some(c), f64::NAN);
    n.state("theta", StateKind::Integral, None, f64::NAN);
    let p = n.run().power;
    let src: Vec<(&str, f64)> = p
        .sources
        .iter()
        .map(|s| (s.element.as_str(), s.work))
        .collect();
    assert_eq!(src, [("s", 10.0), ("sf", -1.5)]);
    assert_eq!(p.source_work, 8.5);
    assert_eq!(p.storage.len(), 2);
    let (sm, sc) = (&p.storage[0], &p.storage[1]);
    assert_eq!((sm.element.as_str(), sm.work_in), ("m", 3.0));
    assert_eq!(sm.closed_form_change, Some(3.1));
    assert_eq!(sm.change, 3.1);
    assert!((sm.integration_error.unwrap() - 0.1).abs() < 1e-12);
    assert_eq!((sc.element.as_str(), sc.work_in), ("c", 2.0));
    assert_eq!((sc.closed_form_change, sc.integration_error), (None, None));
    assert_eq!(sc.change, 2.0);
    assert_eq!(p.stored_work, 5.0);
    assert!((p.stored_change - 5.1).abs() < 1e-12);
    assert_eq!(p.dissipators[0].work, 4.5);
    assert_eq!(p.dissipated, 4.5);
    // 8.5 - 5 - 4.5 = -1 by work; 8.5 - 5.1 - 4.5 = -1.1 with the closed form.
    assert!((p.residual + 1.0).abs() < 1e-12);
    assert!((p.residual_closed_form + 1.1).abs() < 1e-12);
    assert_eq!(p.scale, 10.0 + 1.5 + 3.0 + 2.0 + 4.5);
    assert!((p.relative_residual + 1.0 / 21.0).abs() < 1e-12);
}

#[test]
fn a_conservative_balance_closes() {
    // Work consistent with the junction: Se delivers 7 = 3 into I + 4 into C.
    let mut n = Net::new("lossless");
    let s = n.el("s", Se);
    let j = n.el("j", Zero);
    let m = n.el("m", I);
    let c = n.el("c", C);
    n.bond_w(s, j, 9.0, 7.0);
    n.bond_w(j, m, 5.0, 3.0);
    n.bond_w(j, c, 6.0, 4.0);
    n.state("m.p", StateKind::Momentum, Some(m), 3.0);
    n.state("c.q", StateKind::Displacement, Some(c), 4.0);
    let p = n.run().power;
    assert_eq!(p.residual, 0.0);
    assert_eq!(p.residual_closed_form, 0.0);
    assert_eq!(p.relative_residual, 0.0);
}

#[test]
fn inconsistent_input_is_reported_not_panicked_on() {
    let mut n = two_oscillators(0.5, false);
    n.activity[2] = f64::NAN;
    n.activity.pop();
    n.work.clear();
    n.energy.push(1.0);
    n.info.bonds.push(BondInfo {
        name: "dangling".into(),
        from: 0,
        to: 99,
    });
    n.info.groups.push(GroupInfo {
        name: "g".into(),
        elements: vec![42],
    });
    n.info.elements[0]
        .modulated_by
        .extend([SignalSource::State(7), SignalSource::Effort(70)]);
    let r = analyze(
        &n.info,
        &n.measurement(),
        &AnalysisOptions {
            threshold: f64::NAN,
        },
    );
    assert!(r.warnings.len() >= 7, "{:#?}", r.warnings);
    let json = serde_json::to_string(&r).unwrap();
    let back: ActivityReport = serde_json::from_str(&json).unwrap();
    assert_eq!(back, r);
    assert!(r.render_text().contains("== Warnings =="));
}

/// Every field path (`a.b`, `a[].b`) of a JSON value.
fn paths(v: &serde_json::Value, prefix: &str, out: &mut BTreeSet<String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, v) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                out.insert(p.clone());
                paths(v, &p, out);
            }
        }
        serde_json::Value::Array(a) => {
            for v in a {
                paths(v, &format!("{prefix}[]"), out);
            }
        }
        _ => {}
    }
}

/// A model exercising every part of the report: removed 2-port, modulated sources,
/// kept source bond, groups with and without a measurement, modulation signals, an
/// input warning.
fn everything() -> (Net, ActivityReport) {
    let mut n = beam(1.0, 2.0);
    let p = n.info.element_index("P").unwrap();
    let ms = n.el("trim", MSe);
    n.bond(ms, p, 0.1); // kept: it sets P's effort
    let t = n.el("spare", TF);
    let heave = n.info.element_index("heave").unwrap();
    let q = n.info.element_index("Q").unwrap();
    n.bond(q, t, 0.1);
    n.bond(t, heave, 0.1); // removed with `spare`
    let hm = n.info.element_index("heave_mass").unwrap();
    let st = n.state("heave_mass.p", StateKind::Momentum, Some(hm), 0.0);
    n.modulate(ms, SignalSource::State(st));
    let mode = n.info.element_index("mode[1]").unwrap();
    let damper = n.el("mode_damper[1]", R);
    n.bond_w(mode, damper, 1.0, 0.7);
    n.info.groups[0].elements.push(damper);
    let lone = n.el("lone", I);
    let fp = n.info.element_index("fP").unwrap();
    n.bond(fp, lone, 0.0);
    n.group("lone", &[lone]);
    // Two power graphs that modulate each other (one partition, with its merge
    // signals), driving a third that drives a fourth (a removable set).
    let tank = |n: &mut Net, name: &str| {
        let u = n.el(&format!("u_{name}"), MSe);
        let j = n.el(&format!("j_{name}"), One);
        let m = n.el(&format!("m_{name}"), I);
        n.bond(u, j, 1.0);
        n.bond(j, m, 1.0);
        let s = n.state(&format!("m_{name}.p"), StateKind::Momentum, Some(m), 0.0);
        (u, s)
    };
    let (ux, sx) = tank(&mut n, "x");
    let (uy, sy) = tank(&mut n, "y");
    let (uz, sz) = tank(&mut n, "z");
    let (uw, _) = tank(&mut n, "w");
    n.modulate(ux, SignalSource::State(sy));
    n.modulate(uy, SignalSource::State(sx));
    n.modulate(uz, SignalSource::Flow(1));
    n.modulate(uw, SignalSource::State(sz));
    let mut m = n.measurement();
    m.stored_energy_change.push(0.0); // one entry too many: a warning
    let r = analyze(&n.info, &m, &AnalysisOptions::default());
    (n, r)
}

#[test]
fn json_round_trips_and_every_field_is_documented() {
    let (_, r) = everything();
    assert!(!r.removed_elements.is_empty());
    assert!(!r.not_conditioned.is_empty());
    assert!(!r.warnings.is_empty());
    let json = serde_json::to_string_pretty(&r).unwrap();
    let back: ActivityReport = serde_json::from_str(&json).unwrap();
    assert_eq!(back, r);

    let value: serde_json::Value = serde_json::from_str(&json).unwrap();
    let mut found = BTreeSet::new();
    paths(&value, "", &mut found);
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/ACTIVITY_SCHEMA.md"))
        .unwrap();
    // Documented paths: the first cell of table rows, in backticks.
    let documented: BTreeSet<String> = doc
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .map(str::to_string)
        .collect();
    let undocumented: Vec<&String> = found.difference(&documented).collect();
    assert!(undocumented.is_empty(), "undocumented: {undocumented:?}");
    let stale: Vec<&String> = documented.difference(&found).collect();
    assert!(stale.is_empty(), "documented but absent: {stale:?}");
}

#[test]
fn snapshot_of_a_small_report() {
    let mut n = two_oscillators(0.5, false);
    // Work consistent at every junction: v1 2 = 0.8 + 1.1 + 0.1, c 0.1 = 0.06 + 0.04,
    // v2 0.04 = 0.01 + 0.03.
    n.work = vec![2.0, 0.8, 1.1, 0.1, 0.06, 0.04, 0.01, 0.03];
    let m1 = n.info.element_index("m1").unwrap();
    n.state("m1.p", StateKind::Momentum, Some(m1), 0.8 + 2e-7);
    let r = n.run();
    insta::assert_snapshot!("two_oscillators_text", r.render_text());
    insta::assert_json_snapshot!("two_oscillators_json", r);
}

#[test]
fn snapshot_of_the_full_report() {
    let (_, r) = everything();
    insta::assert_snapshot!("everything_text", r.render_text());
}

/// A separate power graph `u -> w: mw` whose source `u` reads `reads`, to see where
/// a bond variable's signal starts.
fn reader(n: &mut Net, reads: SignalSource) -> usize {
    let u = n.el("u", MSe);
    let w = n.el("w", One);
    let mw = n.el("mw", I);
    n.bond(u, w, 1.0);
    n.bond(w, mw, 1.0);
    n.modulate(u, reads);
    u
}

/// The origins (`from_element`) of the signals that reach `to`.
fn origins(r: &ActivityReport, to: &str) -> Vec<Option<String>> {
    r.signals
        .iter()
        .filter(|s| s.to_element == to)
        .map(|s| s.from_element.clone())
        .collect()
}

#[test]
fn a_bond_variable_is_read_where_the_conditioned_model_computes_it() {
    // v1->c (bond 3) is inactive at the 1-junction v1 only: c gets MSf = v1.f. The
    // bond's flow stays v1's; its effort is now c's (the far side). In both half-arrow
    // directions.
    for reversed in [false, true] {
        for (read, from) in [
            (SignalSource::Flow(3), "v1"),
            (SignalSource::Effort(3), "c"),
        ] {
            let mut n = two_oscillators(0.5, reversed);
            reader(&mut n, read);
            let r = n.run();
            assert_eq!(
                origins(&r, "u"),
                [Some(from.to_string())],
                "{read:?}, reversed {reversed}"
            );
            let from_partition = partition_of(&r, from).id;
            assert_eq!(partition_of(&r, "mw").driven_by, vec![from_partition]);
        }
    }
}

#[test]
fn a_gyrator_on_a_conditioned_chain_swaps_which_variable_stays_with_the_junction() {
    // v1 (1) -b1-> GY g -b2-> c (0), inactive at v1 only: v1 imposes b1's flow, the GY
    // turns it into b2's effort (the new source is an MSe = g.r * v1.f on c). So b1.f
    // and b2.e come from v1, b1.e and b2.f from c.
    let build = || {
        let mut n = Net::new("gyrator_chain");
        let f = n.el("F", Se);
        let v1 = n.el("v1", One);
        let m1 = n.el("m1", I);
        let g = n.el("g", GY);
        let c = n.el("c", Zero);
        let kc = n.el("kc", C);
        n.bond(f, v1, 100.0);
        n.bond(v1, m1, 100.0);
        n.bond(v1, g, 0.5); // 2
        n.bond(g, c, 0.5); // 3
        n.bond(c, kc, 0.5);
        n
    };
    for (read, from) in [
        (SignalSource::Flow(2), "v1"),
        (SignalSource::Effort(3), "v1"),
        (SignalSource::Effort(2), "c"),
        (SignalSource::Flow(3), "c"),
    ] {
        let mut n = build();
        reader(&mut n, read);
        let r = n.run();
        let (_, rep) = only_source(&r);
        let Replacement::ModulatedSource { source, value, .. } = rep else {
            panic!("{rep:?}")
        };
        assert_eq!((*source, value.as_str()), (SourceKind::MSe, "g.r * v1.f"));
        assert_eq!(origins(&r, "u"), [Some(from.to_string())], "{read:?}");
    }
}

#[test]
fn a_removed_bond_variable_comes_from_the_ends_that_impose_it() {
    // a (1) -- b (1), inactive at both ends: removed. Its flow was both junctions'
    // common flow: a signal from each side. Its effort is imposed by neither end:
    // nothing computes it any more, the signal has no origin.
    let build = || {
        let mut n = Net::new("removed_bond");
        let fa = n.el("Fa", Se);
        let a = n.el("a", One);
        let ma = n.el("ma", I);
        let fb = n.el("Fb", Se);
        let b = n.el("b", One);
        let mb = n.el("mb", I);
        n.bond(fa, a, 10.0);
        n.bond(a, ma, 10.0);
        n.bond(fb, b, 10.0);
        n.bond(b, mb, 10.0);
        n.bond(a, b, 0.01); // 4
        n
    };
    let mut n = build();
    reader(&mut n, SignalSource::Flow(4));
    let r = n.run();
    assert!(matches!(
        r.conditioned[0].replacement,
        Replacement::Removed { .. }
    ));
    assert_eq!(
        origins(&r, "u"),
        [Some("a".to_string()), Some("b".to_string())]
    );
    let driven = partition_of(&r, "mw");
    assert_eq!(driven.role, Role::Driven);
    assert_eq!(driven.driven_by.len(), 2);

    let mut n = build();
    reader(&mut n, SignalSource::Effort(4));
    let r = n.run();
    assert_eq!(origins(&r, "u"), [None]);
    assert_eq!(partition_of(&r, "mw").role, Role::Isolated);
}

#[test]
fn a_merged_partition_lists_the_signal_cycle_that_joins_it() {
    // A (F -> a: ma) and B (u -> b: mb): u reads ma.p, F reads mb.p.
    let mut n = Net::new("cycle");
    let f = n.el("F", Se);
    let a = n.el("a", One);
    let ma = n.el("ma", I);
    let u = n.el("u", MSe);
    let b = n.el("b", One);
    let mb = n.el("mb", I);
    n.bond(f, a, 1.0);
    n.bond(a, ma, 1.0);
    n.bond(u, b, 1.0);
    n.bond(b, mb, 1.0);
    let pa = n.state("ma.p", StateKind::Momentum, Some(ma), 0.0);
    let pb = n.state("mb.p", StateKind::Momentum, Some(mb), 0.0);
    n.modulate(u, SignalSource::State(pa));
    n.modulate(f, SignalSource::State(pb));
    let r = n.run();
    assert_eq!(r.partitions.len(), 1);
    let cycle: Vec<(Option<usize>, usize, &str, &str)> = r.partitions[0]
        .merge_signals
        .iter()
        .map(|s| {
            (
                s.from_subgraph,
                s.to_subgraph,
                s.carries.as_str(),
                s.to_element.as_str(),
            )
        })
        .collect();
    assert_eq!(
        cycle,
        [
            (Some(0), 1, "state ma.p", "u"),
            (Some(1), 0, "state mb.p", "F")
        ]
    );
    assert!(r.render_text().contains(
        "one partition because signals run both ways: S0 -> S1 by state ma.p to u; S1 -> S0 by state mb.p to F"
    ));
    // A partition of one subgraph has no merge to explain.
    let r = two_oscillators(0.5, false).run();
    assert!(r.partitions.iter().all(|p| p.merge_signals.is_empty()));
}

#[test]
fn removable_together_sets_take_what_a_partition_alone_drives() {
    // A drives B (weak junction bond), B drives C (modulation by m2.p): B with C is
    // removable as a whole. When A drives C as well, C still has all its drivers in
    // {A, B} only from B's point of view if A is in the set: it is not, so B's set is
    // {B} and it drives C, which A also drives: not removable.
    let build = |a_drives_c: bool| {
        let mut n = two_oscillators(0.5, false);
        let m1 = n.info.element_index("m1").unwrap();
        let m2 = n.info.element_index("m2").unwrap();
        let p1 = n.state("m1.p", StateKind::Momentum, Some(m1), 0.0);
        let p2 = n.state("m2.p", StateKind::Momentum, Some(m2), 0.0);
        let u = n.el("u", MSf);
        let w = n.el("w", Zero);
        let kw = n.el("kw", C);
        n.bond(u, w, 1.0);
        n.bond(w, kw, 1.0);
        n.modulate(u, SignalSource::State(p2));
        if a_drives_c {
            n.modulate(u, SignalSource::State(p1));
        }
        n.group("small", &[m2]);
        n.run()
    };
    let r = build(false);
    let (a, b, c) = (
        partition_of(&r, "m1").id,
        partition_of(&r, "m2").id,
        partition_of(&r, "kw").id,
    );
    assert_eq!(r.removable_sets.len(), 1);
    let set = &r.removable_sets[0];
    assert_eq!(set.partition, b);
    assert_eq!(set.partitions, vec![b, c]);
    assert_eq!(set.driven_by, vec![a]);
    assert!(set.drives.is_empty() && set.removable);
    let g = &r.groups[0];
    assert_eq!(g.removable, Some(true));
    assert_eq!(g.partitions, vec![b, c]);
    assert!(g.removed_with.contains(&"kw".to_string()), "{g:?}");
    let text = r.render_text();
    assert!(
        text.contains(&format!(
            "P{b} with what it alone drives [P{b}, P{c}]: removable as a whole (driven by P{a}, drives nothing outside)"
        )),
        "{text}"
    );

    let r = build(true);
    let (b, c) = (partition_of(&r, "m2").id, partition_of(&r, "kw").id);
    let set = &r.removable_sets[0];
    assert_eq!(set.partitions, vec![b]);
    assert_eq!(set.drives, vec![c]);
    assert!(!set.removable);
    assert_eq!(r.groups[0].removable, Some(false));
    assert!(r
        .render_text()
        .contains(&format!("not removable as a whole: it also drives P{c}")));
}

#[test]
fn small_relative_activities_print_with_significant_digits() {
    let mut n = Net::new("small");
    let f = n.el("F", Se);
    let v = n.el("v", One);
    let m = n.el("m", I);
    let r1 = n.el("r1", R);
    let r2 = n.el("r2", R);
    n.bond(f, v, 1.0);
    n.bond(v, m, 1.0);
    n.bond(v, r1, 2.5e-5);
    n.bond(v, r2, 4.9e-3);
    let text = n.run().render_text();
    assert!(text.contains("RA 2.50e-5  inactive"), "{text}");
    assert!(text.contains("RA 0.00490  inactive"), "{text}");
    assert!(text.contains("(RA 2.50e-5)"), "{text}");
    assert!(!text.contains("RA 0.0000"), "{text}");
}

#[test]
fn causality_of_the_conditioned_model_finds_conflicts_and_algebraic_loops() {
    use bgc_runtime::activity::CausalityIssueKind;
    // Two flow sources on one 1-junction: over-determined whatever the split.
    let mut n = Net::new("two_flows");
    let s1 = n.el("S1", Sf);
    let s2 = n.el("S2", Sf);
    let v = n.el("v", One);
    let m = n.el("m", I);
    n.bond(s1, v, 1.0);
    n.bond(s2, v, 1.0);
    n.bond(v, m, 1.0);
    let r = n.run();
    let kinds: Vec<(CausalityIssueKind, &str)> = r
        .causality
        .issues
        .iter()
        .map(|i| (i.kind, i.element.as_str()))
        .collect();
    // The I takes the flow the first imposes (derivative); the second source is
    // forced against its causality.
    assert_eq!(
        kinds,
        [
            (CausalityIssueKind::Derivative, "m"),
            (CausalityIssueKind::Conflict, "S2")
        ]
    );
    assert_eq!(r.causality.issues[1].bonds, ["S2->v"]);
    assert!(!r.causality.integral && !r.causality.integral_after_removal);

    // Se -> 1 a (R1) -> 0 b (R2, R3): no storage, R1's causality is chosen, R2 and R3
    // follow: one algebraic loop, through R1.
    let mut n = Net::new("resistive");
    let se = n.el("E", Se);
    let a = n.el("a", One);
    let ra = n.el("R1", R);
    let b = n.el("b", Zero);
    let rb = n.el("R2", R);
    let rc = n.el("R3", R);
    n.bond(se, a, 1.0);
    n.bond(a, ra, 1.0);
    n.bond(a, b, 1.0);
    n.bond(b, rb, 1.0);
    n.bond(b, rc, 1.0);
    let r = n.run();
    let kinds: Vec<(CausalityIssueKind, &str)> = r
        .causality
        .issues
        .iter()
        .map(|i| (i.kind, i.element.as_str()))
        .collect();
    assert_eq!(kinds, [(CausalityIssueKind::AlgebraicLoop, "R1")]);
    assert!(r.causality.integral);

    // Integral throughout: nothing reported.
    let r = two_oscillators(0.5, false).run();
    assert!(r.causality.issues.is_empty(), "{:?}", r.causality.issues);
    assert!(r.causality.integral);
}

#[test]
fn a_nested_alias_group_is_shown_once_with_its_nesting() {
    // `flexible = [frame.flexible]`: two names for the same elements, inside a larger
    // `frame` group.
    let mut n = beam(1.0, 2.0);
    let members: Vec<usize> = [
        "mode[1]",
        "mode_mass[1]",
        "mode_spring[1]",
        "P_mode[1]",
        "Q_mode[1]",
    ]
    .iter()
    .map(|e| n.info.element_index(e).unwrap())
    .collect();
    n.group("frame.flexible", &members);
    let mut frame = members.clone();
    frame.push(n.info.element_index("heave_mass").unwrap());
    n.group("frame", &frame);
    let r = n.run();
    assert_eq!(r.groups[0].same_as, vec!["frame.flexible".to_string()]);
    assert_eq!(r.groups[1].same_as, vec!["flexible".to_string()]);
    assert_eq!(r.groups[0].inside, vec!["frame".to_string()]);
    assert!(r.groups[2].same_as.is_empty() && r.groups[2].inside.is_empty());
    let summary = r.render_summary();
    let section = r.render_sections(&[Section::Groups])[summary.len()..].to_string();
    for text in [summary, section] {
        let verdicts: Vec<&str> = text.lines().filter(|l| l.contains("max RA")).collect();
        // flexible (with its alias) and frame: two lines, not three.
        assert_eq!(verdicts.len(), 2, "{text}");
        assert!(
            verdicts[0].contains("flexible (= frame.flexible) (inside frame)"),
            "{text}"
        );
    }
}

#[test]
fn the_summary_leads_and_sections_follow_only_when_asked() {
    let (_, r) = everything();
    let summary = r.render_summary();
    assert!(summary.lines().count() <= 25, "{summary}");
    assert!(summary.starts_with(&format!("Activity report: {}", r.model)));
    assert!(summary.contains("most active bonds:"));
    assert!(summary.contains("power balance residual"));
    // The five most active bonds, in rank order, and no more.
    for b in &r.bonds {
        let line = format!("{:>2}. {}:", b.rank, b.name);
        assert_eq!(summary.contains(&line), b.rank <= 5, "{line}\n{summary}");
    }
    assert!(!summary.contains("== "));
    let groups = r.render_sections(&[Section::Groups]);
    assert!(groups.starts_with(&summary));
    assert!(groups.contains("== Groups =="));
    assert!(!groups.contains("== Partitions =="));
    let full = r.render_text();
    for section in Section::ALL {
        if section == Section::Warnings && r.warnings.is_empty() {
            continue;
        }
        let alone = r.render_sections(&[section]);
        assert!(alone.len() > summary.len(), "{}", section.name());
        assert!(full.contains(&alone[summary.len()..]), "{}", section.name());
    }
}
