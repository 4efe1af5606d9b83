//! The beam vehicle of `models/beam.bg` (Model 1 of the spec) through bgc's pipeline
//! (elaborate, causality, equations, interpreter, runtime solver), checked against the
//! hand-written modal equations of motion in `bgc-reference-models::beam_vehicle`
//! (written from the spec, not from a bond graph).
//!
//! - States are matched by name: the reference names its states after the elements of
//!   `models/beam.bg` with the same sign conventions (momenta, spring compressions).
//! - Bonds are matched by the names of the two elements they join; a bond drawn the
//!   other way round has its power's sign flipped.
//! - Parameters are matched by their spec names.

use bgc_lang::diagnostic::{has_errors, Sources};
use bgc_lang::elaborate::elaborate_file;
use bgc_lang::equations::derive;
use bgc_lang::interpret::Interpreter;
use bgc_reference_models::beam_vehicle::{BeamVehicle, PARAMETERS};
use bgc_runtime::activity::{analyze, AnalysisOptions};
use bgc_runtime::solve::{simulate, Method, Output, Simulation, SolveOptions};
use bgc_runtime::{ElementKind, Model, ModelInfo};
use std::collections::HashMap;
use std::path::Path;

fn bgc_beam() -> Interpreter {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/beam.bg");
    let mut sources = Sources::default();
    let (graph, mut diags) = elaborate_file(&mut sources, &path, &[]);
    let system = match graph {
        Some(g) if !has_errors(&diags) => {
            let (s, more) = derive(&g);
            diags.extend(more);
            s
        }
        _ => None,
    };
    match system {
        Some(s) if !has_errors(&diags) => Interpreter::new(s),
        _ => panic!(
            "models/beam.bg does not compile:\n{}",
            bgc_lang::render_diagnostics(&sources, &diags)
        ),
    }
}

/// The override vector of `info` that sets the named parameters.
fn overrides(info: &ModelInfo, set: &[(&str, f64)]) -> Vec<Option<f64>> {
    let mut o = vec![None; info.parameters.len()];
    for &(name, v) in set {
        let i = info
            .parameter_index(name)
            .unwrap_or_else(|| panic!("{}: no parameter {name}", info.name));
        o[i] = Some(v);
    }
    o
}

/// For every reference state, the bgc state of the same name.
fn state_map(reference: &ModelInfo, bgc: &ModelInfo) -> Vec<usize> {
    reference
        .states
        .iter()
        .map(|s| {
            bgc.state_index(&s.name).unwrap_or_else(|| {
                panic!(
                    "bgc has no state {}; it has {:?}",
                    s.name,
                    bgc.states.iter().map(|s| &s.name).collect::<Vec<_>>()
                )
            })
        })
        .collect()
}

/// For every reference bond, the bgc bond joining the same two elements and `1.0` when
/// it points the same way, `-1.0` when it points the other way.
fn bond_map(reference: &ModelInfo, bgc: &ModelInfo) -> Vec<(usize, f64)> {
    let mut by_ends: HashMap<(&str, &str), usize> = HashMap::new();
    for (b, bond) in bgc.bonds.iter().enumerate() {
        let ends = (
            bgc.elements[bond.from].name.as_str(),
            bgc.elements[bond.to].name.as_str(),
        );
        assert!(by_ends.insert(ends, b).is_none(), "two bgc bonds {ends:?}");
    }
    reference
        .bonds
        .iter()
        .map(|bond| {
            let from = reference.elements[bond.from].name.as_str();
            let to = reference.elements[bond.to].name.as_str();
            if let Some(&b) = by_ends.get(&(from, to)) {
                (b, 1.0)
            } else if let Some(&b) = by_ends.get(&(to, from)) {
                (b, -1.0)
            } else {
                panic!("bgc has no bond between {from} and {to}")
            }
        })
        .collect()
}

fn run(model: &dyn Model, k: &[f64], t_end: f64, rtol: f64) -> Simulation {
    let options = SolveOptions {
        method: Method::Bdf,
        rtol,
        atol: rtol * 1e-3,
        t_end,
        output: Output::Grid(0.01),
        ..SolveOptions::default()
    };
    let sim = simulate(model, k, &options).expect("valid options");
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    sim
}

#[test]
fn structure_and_parameters_match_the_spec() {
    let bgc = bgc_beam();
    let reference = BeamVehicle::default();
    let (bi, ri) = (bgc.info(), reference.info());
    for &(name, default, _) in PARAMETERS {
        let p = &bi.parameters[bi.parameter_index(name).expect(name)];
        assert!(
            (p.default - default).abs() <= 1e-12 * default.abs(),
            "{name}: {} vs {default}",
            p.default
        );
    }
    assert_eq!(bi.states.len(), ri.states.len());
    assert_eq!(bi.bonds.len(), ri.bonds.len(), "bond count");
    state_map(ri, bi);
    bond_map(ri, bi);
    // Every element of the reference exists in bgc with the same kind (a source may be
    // Sf or MSf).
    for e in &ri.elements {
        let b = &bi.elements[bi.element_index(&e.name).expect(&e.name)];
        let same = b.kind == e.kind
            || matches!(
                (b.kind, e.kind),
                (ElementKind::Sf, ElementKind::MSf) | (ElementKind::MSf, ElementKind::Sf)
            );
        assert!(same, "{}: {:?} vs {:?}", e.name, b.kind, e.kind);
    }
    // The group `flexible` holds exactly the flexible-mode elements.
    let names = |info: &ModelInfo, g: &str| {
        let group = info.groups.iter().find(|x| x.name == g).expect(g);
        let mut v: Vec<String> = group
            .elements
            .iter()
            .map(|&e| info.elements[e].name.clone())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(bi, "flexible"), names(ri, "flexible"));
}

#[test]
fn bond_efforts_and_flows_agree_at_the_same_state() {
    // Any state, any time: both models must compute the same effort and flow on every
    // bond. This checks every equation, independent of the integrator.
    let bgc = bgc_beam();
    let reference = BeamVehicle::default();
    let (bi, ri) = (bgc.info(), reference.info());
    let smap = state_map(ri, bi);
    let bmap = bond_map(ri, bi);
    let set = [
        ("m_L", 37.0),
        ("omega", 8.5),
        ("zeta_flex", 0.02),
        ("s_L", 3.1),
    ];
    let kb = bgc.prepare(&overrides(bi, &set));
    let kr = reference.prepare(&overrides(ri, &set));
    let n = ri.states.len();
    let mut seed = 12345u64;
    for t in [0.1, 0.5, 2.0, 7.3] {
        let xr: Vec<f64> = (0..n)
            .map(|_| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.01
            })
            .collect();
        let mut xb = vec![0.0; n];
        for (i, &j) in smap.iter().enumerate() {
            xb[j] = xr[i];
        }
        let (mut dr, mut db) = (vec![0.0; n], vec![0.0; n]);
        let nb = ri.bonds.len();
        let (mut er, mut fr) = (vec![0.0; nb], vec![0.0; nb]);
        let (mut eb, mut fb) = (vec![0.0; nb], vec![0.0; nb]);
        reference.instrumented(t, &xr, &kr, &mut dr, &mut er, &mut fr);
        bgc.instrumented(t, &xb, &kb, &mut db, &mut eb, &mut fb);
        for (i, &j) in smap.iter().enumerate() {
            assert!(
                (dr[i] - db[j]).abs() <= 1e-9 * dr[i].abs().max(1.0),
                "t = {t}: d({})/dt {} vs {}",
                ri.states[i].name,
                dr[i],
                db[j]
            );
        }
        for (b, &(j, sign)) in bmap.iter().enumerate() {
            let (pr, pb) = (er[b] * fr[b], sign * eb[j] * fb[j]);
            let name = &ri.bonds[b].name;
            assert!(
                (pr - pb).abs() <= 1e-9 * pr.abs().max(1.0),
                "t = {t}: power on {name}: {pr} vs {pb}"
            );
            // Effort and flow separately (a reversed bond flips one of them; which
            // one depends on the convention, so compare magnitudes).
            assert!(
                (er[b].abs() - eb[j].abs()).abs() <= 1e-9 * er[b].abs().max(1.0),
                "effort on {name}"
            );
            assert!(
                (fr[b].abs() - fb[j].abs()).abs() <= 1e-9 * fr[b].abs().max(1.0),
                "flow on {name}"
            );
        }
    }
}

#[test]
fn trajectories_and_bond_activities_agree() {
    let bgc = bgc_beam();
    let reference = BeamVehicle::default();
    let (bi, ri) = (bgc.info(), reference.info());
    let smap = state_map(ri, bi);
    let bmap = bond_map(ri, bi);
    let set = [("m_L", 100.0), ("omega", 6.0)];
    let kb = bgc.prepare(&overrides(bi, &set));
    let kr = reference.prepare(&overrides(ri, &set));
    let t_end = 5.0;
    let sr = run(&reference, &kr, t_end, 1e-10);
    let sb = run(&bgc, &kb, t_end, 1e-10);
    assert_eq!(sr.times.len(), sb.times.len());
    for (i, &j) in smap.iter().enumerate() {
        let amplitude = sr.states.iter().map(|x| x[i].abs()).fold(0.0, f64::max);
        assert!(amplitude > 0.0, "{} never moves", ri.states[i].name);
        let worst = sr
            .states
            .iter()
            .zip(&sb.states)
            .map(|(a, b)| (a[i] - b[j]).abs())
            .fold(0.0, f64::max);
        assert!(
            worst <= 1e-6 * amplitude,
            "{}: max difference {worst:e}, amplitude {amplitude:e}",
            ri.states[i].name
        );
    }
    let total: f64 = sr.measurement.activity.iter().sum();
    for (b, &(j, sign)) in bmap.iter().enumerate() {
        let (ar, ab) = (sr.measurement.activity[b], sb.measurement.activity[j]);
        let (wr, wb) = (sr.measurement.work[b], sign * sb.measurement.work[j]);
        let name = &ri.bonds[b].name;
        assert!(
            (ar - ab).abs() <= 1e-6 * total,
            "activity on {name}: {ar} vs {ab}"
        );
        assert!(
            (wr - wb).abs() <= 1e-6 * total,
            "work on {name}: {wr} vs {wb}"
        );
    }
}

/// `maxRA_flex` by the spec's definition, from bond activities: at each point
/// 0-junction, the RA of every bond to a flexible-mode TF relative to the largest
/// activity among that junction's bonds; the maximum over points and modes.
fn max_ra_flex(info: &ModelInfo, activity: &[f64]) -> (f64, String) {
    let mut best = (0.0, String::new());
    for p in ["frame.F", "frame.G", "frame.load"] {
        let j = info.element_index(p).expect(p);
        let bonds = &info.elements[j].bonds;
        let a_max = bonds.iter().map(|&b| activity[b]).fold(0.0, f64::max);
        for &b in bonds {
            let other = if info.bonds[b].from == j {
                info.bonds[b].to
            } else {
                info.bonds[b].from
            };
            if info.elements[other].name.starts_with(&format!("{p}_mode[")) {
                let ra = activity[b] / a_max;
                if ra > best.0 {
                    best = (ra, info.bonds[b].name.clone());
                }
            }
        }
    }
    best
}

#[test]
fn flexible_group_activity_at_m_l_100_omega_6() {
    let bgc = bgc_beam();
    let reference = BeamVehicle::default();
    let (bi, ri) = (bgc.info(), reference.info());
    let set = [("m_L", 100.0), ("omega", 6.0)];
    let kb = bgc.prepare(&overrides(bi, &set));
    let kr = reference.prepare(&overrides(ri, &set));
    // The spec's run: 20 s, activity over [0, 20].
    let sb = run(&bgc, &kb, 20.0, 1e-8);
    let sr = run(&reference, &kr, 20.0, 1e-8);
    let report = analyze(bi, &sb.measurement, &AnalysisOptions::default());
    let group = report
        .groups
        .iter()
        .find(|g| g.group == "flexible")
        .expect("group flexible in the report");
    let max_ra = group.max_ra.expect("the flexible group is measured");
    let (direct, bond) = max_ra_flex(bi, &sb.measurement.activity);
    let (from_reference, _) = max_ra_flex(ri, &sr.measurement.activity);
    eprintln!(
        "maxRA_flex at m_L = 100, omega = 6: {max_ra:.6} on {:?} at {:?} (direct {direct:.6} on {bond}, \
         reference model {from_reference:.6})",
        group.bond, group.junction
    );
    // The report's group metric is the spec's metric...
    assert!((max_ra - direct).abs() <= 1e-12, "{max_ra} vs {direct}");
    let junction = group.junction.as_deref().unwrap_or("");
    assert!(
        ["frame.F", "frame.G", "frame.load"].contains(&junction),
        "measured at {junction}"
    );
    // ... and the bond graph agrees with the hand-written equations.
    assert!(
        (max_ra - from_reference).abs() <= 1e-5 * from_reference,
        "{max_ra} vs reference {from_reference}"
    );
    assert!(max_ra > 0.0 && max_ra <= 1.0);
}
