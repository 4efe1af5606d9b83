//! Partitions, removable sets and the causality of the conditioned model, end to end
//! through `bgc activity --interpret --json` (parse, elaborate, causality, equations,
//! interpreter, solver, activity analysis).
//!
//! The small models in `tests/partition_models/` carry their expected conditioning,
//! partitions, roles and causality in their header comments, worked out by hand; the
//! assertions below are those expectations. Each construction comes with its mirror
//! image (0 and 1, effort and flow, I and C swapped, dual parameters), which must give
//! the same relative activities: an independent check of the runs themselves.

use std::collections::BTreeSet;
use std::process::Command;

use bgc_runtime::activity::{ActivityReport, CausalityIssueKind, Partition, Role};

fn activity(args: &[&str]) -> ActivityReport {
    let out = Command::new(env!("CARGO_BIN_EXE_bgc"))
        .arg("activity")
        .args(args)
        .args(["--interpret", "--json"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the bgc binary runs");
    assert!(
        out.status.success(),
        "bgc activity {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the JSON report parses")
}

fn model(name: &str) -> String {
    format!("tests/partition_models/{name}.bg")
}

fn partition_of<'a>(r: &'a ActivityReport, element: &str) -> &'a Partition {
    r.partitions
        .iter()
        .find(|p| p.elements.iter().any(|e| e == element))
        .unwrap_or_else(|| panic!("{element} is in no partition"))
}

fn names(v: &[String]) -> BTreeSet<&str> {
    v.iter().map(String::as_str).collect()
}

/// RA of `bond` at `junction`.
fn ra(r: &ActivityReport, junction: &str, bond: &str) -> f64 {
    r.junctions
        .iter()
        .find(|j| j.junction == junction)
        .and_then(|j| j.bonds.iter().find(|b| b.bond == bond))
        .unwrap_or_else(|| panic!("no bond {bond} at {junction}"))
        .ra
}

/// Every RA of `a`, in junction and bond order, next to the same of its mirror `b`
/// (junction and element names differ, the order is the same).
fn same_ras(a: &ActivityReport, b: &ActivityReport) {
    let flat = |r: &ActivityReport| -> Vec<f64> {
        r.junctions
            .iter()
            .flat_map(|j| j.bonds.iter().map(|b| b.ra))
            .collect()
    };
    let (fa, fb) = (flat(a), flat(b));
    assert_eq!(fa.len(), fb.len());
    for (x, y) in fa.iter().zip(&fb) {
        assert!(
            (x - y).abs() <= 1e-4 * x.abs().max(1e-3),
            "{fa:?} vs {fb:?}"
        );
    }
}

/// The unsafe construction: `fb` reads the effort (flow) of a bond conditioned at
/// the heavy 1-junction (0-junction). Expected: one isolated partition, merged by the
/// conditioning signal and the modulation.
fn unsafe_case(file: &str, heavy: &str, light: &str, source: &str, carried: [&str; 2]) {
    let r = activity(&[&model(file)]);
    // The hand estimates: nb inactive at the heavy junction (RA ~ 0.01), fb active
    // there (RA ~ 0.3, exactly G = 30 times nb's), nb's far bond active at the light one.
    let ra_nb = ra(&r, heavy, "nb");
    let ra_fb = ra(&r, heavy, &format!("fb->{heavy}"));
    assert!(ra_nb > 0.001 && ra_nb < 0.05, "RA(nb) {ra_nb}");
    assert!(ra_fb > 0.05, "RA(fb) {ra_fb}");
    assert!((ra_fb / ra_nb - 30.0).abs() < 0.3, "{ra_fb} / {ra_nb}");
    assert!(ra(&r, light, "b2") > 0.05);
    assert_eq!(r.conditioned.len(), 1, "{:#?}", r.conditioned);
    assert_eq!(r.subgraphs.len(), 2);
    assert_eq!(r.partitions.len(), 1, "the light side must not split off");
    let p = &r.partitions[0];
    assert_eq!(p.role, Role::Isolated);
    assert_eq!(p.subgraphs, vec![0, 1]);
    assert_eq!(p.new_sources, vec![source.to_string()]);
    let merge: Vec<(Option<usize>, usize, &str, &str)> = p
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
        merge,
        [
            (Some(0), 1, carried[0], source),
            (Some(1), 0, carried[1], "fb")
        ]
    );
    assert!(r.removable_sets.is_empty());
    assert!(r.causality.issues.is_empty(), "{:#?}", r.causality.issues);
    assert!(r.causality.integral);
}

#[test]
fn a_signal_reading_the_far_side_effort_keeps_the_light_side_at_a_1_junction() {
    unsafe_case(
        "lever_effort_one",
        "v1",
        "n12",
        "MSf[nb]",
        ["v1.f", "bond nb.e"],
    );
}

#[test]
fn a_signal_reading_the_far_side_flow_keeps_the_light_side_at_a_0_junction() {
    unsafe_case(
        "lever_flow_zero",
        "n1",
        "v12",
        "MSe[nb]",
        ["n1.e", "bond nb.f"],
    );
    same_ras(
        &activity(&[&model("lever_effort_one")]),
        &activity(&[&model("lever_flow_zero")]),
    );
}

/// The over-cautious construction: `fb` reads the variable the heavy junction
/// imposes on the conditioned bond. Expected: heavy side driving, light side driven.
fn valid_split(file: &str, heavy: &str, light: &str, source: &str, heavy_side: [&str; 4]) {
    let r = activity(&[&model(file)]);
    let ra_b = ra(&r, heavy, "b");
    assert!(ra_b > 0.001 && ra_b < 0.05, "RA(b) {ra_b}");
    assert!(ra(&r, heavy, &format!("fb->{heavy}")) > 0.05);
    assert_eq!(r.partitions.len(), 2, "{:#?}", r.partitions);
    let driving = partition_of(&r, heavy);
    let driven = partition_of(&r, light);
    assert_eq!(driving.role, Role::Driving);
    assert_eq!(driven.role, Role::Driven);
    assert_eq!(names(&driving.elements), heavy_side.into_iter().collect());
    assert_eq!(driven.new_sources, vec![source.to_string()]);
    assert_eq!(driven.elements.len(), 4);
    assert!(r.partitions.iter().all(|p| p.merge_signals.is_empty()));
    // The only signal between partitions is the conditioning one.
    assert_eq!(driving.outgoing.len(), 1);
    assert_eq!(driving.outgoing[0].to_element, source);
    assert!(r.causality.issues.is_empty(), "{:#?}", r.causality.issues);
}

#[test]
fn a_signal_reading_the_junction_flow_does_not_merge_at_a_1_junction() {
    valid_split(
        "direct_flow_one",
        "v1",
        "n12",
        "MSf[b]",
        ["v1", "m1", "k1", "fb"],
    );
}

#[test]
fn a_signal_reading_the_junction_effort_does_not_merge_at_a_0_junction() {
    valid_split(
        "direct_effort_zero",
        "n1",
        "v12",
        "MSe[b]",
        ["n1", "c1", "i1", "fb"],
    );
    same_ras(
        &activity(&[&model("direct_flow_one")]),
        &activity(&[&model("direct_effort_zero")]),
    );
}

#[test]
fn removing_the_driven_part_leaves_a_capacitor_facing_only_an_effort_source() {
    let r = activity(&[&model("loses_causality")]);
    assert!(ra(&r, "v", "b") < 0.05);
    let driving = partition_of(&r, "cap");
    let driven = partition_of(&r, "coil");
    assert_eq!(names(&driving.elements), ["supply", "v", "cap"].into());
    assert_eq!(driving.role, Role::Driving);
    assert_eq!(driven.role, Role::Driven);
    let issues: Vec<(CausalityIssueKind, &str, Option<usize>, bool)> = r
        .causality
        .issues
        .iter()
        .map(|i| (i.kind, i.element.as_str(), i.partition, i.removed_by_split))
        .collect();
    assert_eq!(
        issues,
        [(
            CausalityIssueKind::Derivative,
            "cap",
            Some(driving.id),
            false
        )]
    );
    assert!(!r.causality.integral && !r.causality.integral_after_removal);
    assert_eq!(r.causality.issues[0].bonds, ["v->cap"]);
}

#[test]
fn beam_at_omega_3_ties_the_frame_to_the_road() {
    // At 3 rad/s the suspensions' spring-damper sides are driven (the bonds into them
    // are inactive at the relative-velocity 0-junctions), so in the conditioned model
    // the road's two flow sources impose the velocities of frame.F and frame.G: heave
    // and pitch are fixed kinematically, their inertias dependent, and the payload
    // mass, now rigidly on frame.load, too. The partitions that the split removes
    // (the modes, the trivial mass and damper partitions, the load spring) lose
    // integral causality as well; the kept one is P0.
    let r = activity(&["models/beam.bg", "--set", "omega=3"]);
    let rigid = partition_of(&r, "frame.heave_mass");
    assert_eq!(rigid.role, Role::Driving);
    for s in ["rear_s", "front_s"] {
        assert_eq!(partition_of(&r, s).role, Role::Driven, "{s}");
    }
    let kept: BTreeSet<&str> = r
        .causality
        .issues
        .iter()
        .filter(|i| i.kind == CausalityIssueKind::Derivative && !i.removed_by_split)
        .map(|i| {
            assert_eq!(i.partition, Some(rigid.id), "{i:?}");
            i.element.as_str()
        })
        .collect();
    assert_eq!(
        kept,
        ["frame.heave_mass", "frame.pitch_inertia", "payload_mass"].into()
    );
    assert!(!r.causality.integral_after_removal);
    // No conflict: the two road inputs constrain two rigid-body freedoms exactly.
    assert!(r
        .causality
        .issues
        .iter()
        .all(|i| i.kind != CausalityIssueKind::Conflict));
    // At the default 6 rad/s the suspensions stay with the frame, which keeps its
    // heave and pitch; only the stiff payload spring is driven off (inactive at
    // load_rel), so the payload rides rigidly on frame.load and its mass, a third
    // inertia on the frame's two rigid freedoms, is the one dependent state kept.
    let r = activity(&["models/beam.bg"]);
    let rigid = partition_of(&r, "frame.heave_mass");
    assert_eq!(partition_of(&r, "rear_s").id, rigid.id);
    let kept: Vec<&str> = r
        .causality
        .issues
        .iter()
        .filter(|i| !i.removed_by_split)
        .map(|i| i.element.as_str())
        .collect();
    assert_eq!(kept, ["payload_mass"], "{:#?}", r.causality.issues);
    assert_eq!(partition_of(&r, "load_s").role, Role::DrivingAndDriven);
}

/// The group `flexible`: its max RA, whether it is removable as a whole, and the
/// removable sets that hold its mode junctions.
fn flexible(r: &ActivityReport) -> (f64, Option<bool>) {
    let g = r
        .groups
        .iter()
        .find(|g| g.group == "flexible")
        .expect("group flexible");
    if g.removable == Some(true) {
        // Every partition of the group is driven by the rigid partition only, and each
        // mode junction heads a removable set.
        assert!(g.drives.is_empty(), "{g:?}");
        for p in &g.partitions {
            let part = &r.partitions[*p];
            assert!(
                matches!(part.role, Role::Driven | Role::DrivingAndDriven),
                "{part:?}"
            );
            if part.role == Role::DrivingAndDriven {
                assert!(r
                    .removable_sets
                    .iter()
                    .any(|s| s.partition == *p && s.removable));
            }
        }
    }
    (g.max_ra.expect("measured"), g.removable)
}

#[test]
fn beam_flexible_group_is_removable_as_a_whole_only_below_the_threshold() {
    // Default point (m_L = 100, omega = 6): max RA 0.0216 < 0.05, every mode's partition
    // is driven by the rigid one and drives only its own mass and damper partitions.
    let r = activity(&["models/beam.bg"]);
    let (max_ra, removable) = flexible(&r);
    assert!(max_ra < 0.05, "{max_ra}");
    assert_eq!(removable, Some(true));
    let text = r.render_text();
    assert!(text.contains("removable as a whole (driven by P0, drives nothing outside)"));
    // 12 rad/s is above the validity boundary (near 9.5 rad/s): the first mode stays
    // bound to the rigid body and the group cannot be removed.
    let r = activity(&["models/beam.bg", "--set", "omega=12"]);
    let (max_ra, removable) = flexible(&r);
    assert!(max_ra > 0.05, "{max_ra}");
    assert_eq!(removable, Some(false));
}

#[test]
fn truck_flexible_group_is_removable_as_a_whole_on_a_long_bump_only() {
    // Default point (lambda = 10 m): max RA 0.072 >= 0.05, the first mode is in the
    // rigid partition: not removable.
    let r = activity(&["models/truck.bg"]);
    let (max_ra, removable) = flexible(&r);
    assert!(max_ra > 0.05, "{max_ra}");
    assert_eq!(removable, Some(false));
    // A bump 40 m long excites the frame less: max RA 0.013, and the modes with their
    // trivial partitions come off as a whole.
    let r = activity(&["models/truck.bg", "--set", "lambda=40"]);
    let (max_ra, removable) = flexible(&r);
    assert!(max_ra < 0.05, "{max_ra}");
    assert_eq!(removable, Some(true));
}
