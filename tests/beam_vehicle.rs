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
    // Run-time overrides of beam parameters too: the TF moduli (mode shapes at the
    // points), modal springs and dampers and s_E = L / 2 must follow without recompiling.
    let set = [
        ("m_L", 37.0),
        ("omega", 8.5),
        ("zeta_flex", 0.02),
        ("s_L", 3.1),
        ("L", 5.6),
        ("EI", 9.0e5),
        ("rhoA", 240.0),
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
    // Measured: 0.0216 on frame.load->frame.load_mode[1]: below the 0.05 threshold, so
    // the rigid model is valid at this point (the boundary is near 9.5 rad/s, below).
    assert!(max_ra > 0.0 && max_ra < 0.05, "{max_ra}");
    assert_eq!(group.below_threshold, Some(true));
}

#[test]
fn rigid_model_validity_boundary_is_near_9_5_rad_s() {
    // models.md chose EI so that maxRA_flex = 0.05 lies near omega = 9.5 rad/s across
    // the payload range. Measured with this model: at omega = 9 / 9.5 / 10, maxRA_flex
    // is 0.035 / 0.049 / 0.064 (m_L = 0.1), 0.031 / 0.048 / 0.063 (100), 0.029 / 0.048 /
    // 0.064 (300), the maximum always on the payload point's first-mode bond.
    let bgc = bgc_beam();
    let bi = bgc.info();
    for m_l in [0.1, 100.0, 300.0] {
        let ra = |omega: f64| {
            let k = bgc.prepare(&overrides(bi, &[("m_L", m_l), ("omega", omega)]));
            max_ra_flex(bi, &run(&bgc, &k, 20.0, 1e-8).measurement.activity)
        };
        let (below, _) = ra(9.0);
        let (above, bond) = ra(10.0);
        assert!(
            below < 0.05 && above > 0.05,
            "m_L = {m_l}: maxRA_flex {below} at 9 rad/s, {above} at 10 rad/s"
        );
        assert_eq!(bond, "frame.load->frame.load_mode[1]");
    }
}

/// Solves the complex system `(a_re + i a_im) z = b_re + i b_im` (n x n, row-major) by
/// Gaussian elimination with partial pivoting on its real 2n x 2n form.
fn solve_complex(
    n: usize,
    a_re: &[f64],
    a_im: &[f64],
    b_re: &[f64],
    b_im: &[f64],
) -> Vec<(f64, f64)> {
    let m = 2 * n;
    let mut a = vec![0.0; m * (m + 1)];
    let w = m + 1;
    for i in 0..n {
        for j in 0..n {
            a[i * w + j] = a_re[i * n + j];
            a[i * w + n + j] = -a_im[i * n + j];
            a[(n + i) * w + j] = a_im[i * n + j];
            a[(n + i) * w + n + j] = a_re[i * n + j];
        }
        a[i * w + m] = b_re[i];
        a[(n + i) * w + m] = b_im[i];
    }
    for c in 0..m {
        let p = (c..m)
            .max_by(|&x, &y| a[x * w + c].abs().total_cmp(&a[y * w + c].abs()))
            .unwrap();
        for j in 0..w {
            a.swap(c * w + j, p * w + j);
        }
        let d = a[c * w + c];
        assert!(d != 0.0, "singular");
        for r in 0..m {
            if r != c {
                let f = a[r * w + c] / d;
                if f != 0.0 {
                    for j in c..w {
                        a[r * w + j] -= f * a[c * w + j];
                    }
                }
            }
        }
    }
    (0..n)
        .map(|i| {
            (
                a[i * w + m] / a[i * w + i],
                a[(n + i) * w + m] / a[(n + i) * w + n + i],
            )
        })
        .collect()
}

/// Steady-state complex amplitudes of (rear, front, payload spring compression, payload
/// momentum) for a road of unit displacement amplitude at `omega`, from the modal
/// reference model's state-space form `x' = J x + B_r v_r + B_f v_f`.
fn modal_response(model: &BeamVehicle, set: &[(&str, f64)]) -> [(f64, f64); 4] {
    use bgc_reference_models::beam_vehicle::idx;
    let info = model.info();
    let k = model.prepare(&overrides(info, set));
    let k_at = |name: &str| k[info.parameter_index(name).unwrap()];
    let (omega, amplitude) = (k_at("omega"), k_at("A"));
    let delay = (k_at("s_G") - k_at("s_F")) / k_at("U");
    let n = info.states.len();
    let mut jac = vec![0.0; n * n];
    model.jacobian(1.0, &vec![0.0; n], &k, &mut jac);
    // B columns from dx(t, 0) = B_r v_r(t) + B_f v_f(t) at two times.
    let (t1, t2) = (delay + 0.1, delay + 0.35);
    let v = |tau: f64| amplitude * omega * (omega * tau).sin();
    let (mut d1, mut d2) = (vec![0.0; n], vec![0.0; n]);
    model.derivatives(t1, &vec![0.0; n], &k, &mut d1);
    model.derivatives(t2, &vec![0.0; n], &k, &mut d2);
    let (a11, a12, a21, a22) = (v(t1 - delay), v(t1), v(t2 - delay), v(t2));
    let det = a11 * a22 - a12 * a21;
    let b_r: Vec<f64> = (0..n).map(|i| (d1[i] * a22 - d2[i] * a12) / det).collect();
    let b_f: Vec<f64> = (0..n).map(|i| (a11 * d2[i] - a21 * d1[i]) / det).collect();
    // Road velocity amplitudes i omega y: front y_f = 1, rear y_r = e^(-i omega delay).
    let (cr, sr) = ((omega * delay).cos(), -(omega * delay).sin());
    let mut a_re = vec![0.0; n * n];
    let mut a_im = vec![0.0; n * n];
    let (mut rhs_re, mut rhs_im) = (vec![0.0; n], vec![0.0; n]);
    for i in 0..n {
        for j in 0..n {
            a_re[i * n + j] = -jac[i * n + j];
        }
        a_im[i * n + i] = omega;
        // i omega (b_r y_r + b_f): y_r = cr + i sr.
        rhs_re[i] = -omega * b_r[i] * sr;
        rhs_im[i] = omega * (b_r[i] * cr + b_f[i]);
    }
    let z = solve_complex(n, &a_re, &a_im, &rhs_re, &rhs_im);
    [
        z[idx::Q_REAR],
        z[idx::Q_FRONT],
        z[idx::Q_LOAD],
        z[idx::P_PAYLOAD],
    ]
}

/// The same amplitudes from a finite-element beam (all its modes) with the
/// suspensions and the payload attached at the points by Hermite interpolation.
fn fe_response(elements: usize, set: &[(&str, f64)]) -> [(f64, f64); 4] {
    let get = |name: &str| {
        set.iter()
            .find(|p| p.0 == name)
            .map(|p| p.1)
            .unwrap_or_else(|| PARAMETERS.iter().find(|p| p.0 == name).unwrap().1)
    };
    let (length, rho_a, ei) = (get("L"), get("rhoA"), get("EI"));
    let omega = get("omega");
    let delay = (get("s_G") - get("s_F")) / get("U");
    let (kb, mb) = bgc_runtime::beam::fe::assemble(elements, length, rho_a, ei);
    let nb = kb.nrows();
    let n = nb + 1; // + payload displacement
    let h = length / elements as f64;
    let shape = |s: f64| {
        let e = ((s / h).floor() as usize).min(elements - 1);
        let xi = (s - e as f64 * h) / h;
        let mut v = vec![0.0; n];
        v[2 * e] = 1.0 - 3.0 * xi * xi + 2.0 * xi.powi(3);
        v[2 * e + 1] = h * (xi - 2.0 * xi * xi + xi.powi(3));
        v[2 * e + 2] = 3.0 * xi * xi - 2.0 * xi.powi(3);
        v[2 * e + 3] = h * (xi.powi(3) - xi * xi);
        v
    };
    let (nf, ng) = (shape(get("s_F")), shape(get("s_G")));
    // Payload spring compression z_m - w_L.
    let mut rel_l: Vec<f64> = shape(get("s_L")).iter().map(|x| -x).collect();
    rel_l[nb] = 1.0;
    let (mut k, mut m, mut c) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]);
    for i in 0..nb {
        for j in 0..nb {
            k[i * n + j] = kb[(i, j)];
            m[i * n + j] = mb[(i, j)];
        }
    }
    m[nb * n + nb] = get("m_L");
    let mut add = |vec: &[f64], kk: f64, cc: f64| {
        for i in 0..n {
            for j in 0..n {
                k[i * n + j] += kk * vec[i] * vec[j];
                c[i * n + j] += cc * vec[i] * vec[j];
            }
        }
    };
    add(&nf, get("k_sr"), get("c_sr"));
    add(&ng, get("k_sf"), get("c_sf"));
    add(&rel_l, get("k_L"), get("c_L"));
    // Road forces (k + i omega c) y N, y_f = 1, y_r = e^(-i omega delay).
    let (cr, sr) = ((omega * delay).cos(), -(omega * delay).sin());
    let (kr, crr) = (get("k_sr"), omega * get("c_sr"));
    let (kf, cf) = (get("k_sf"), omega * get("c_sf"));
    // (kr + i crr)(cr + i sr) and (kf + i cf).
    let (fr_re, fr_im) = (kr * cr - crr * sr, kr * sr + crr * cr);
    let rhs_re: Vec<f64> = (0..n).map(|i| fr_re * nf[i] + kf * ng[i]).collect();
    let rhs_im: Vec<f64> = (0..n).map(|i| fr_im * nf[i] + cf * ng[i]).collect();
    let a_re: Vec<f64> = (0..n * n).map(|i| k[i] - omega * omega * m[i]).collect();
    let a_im: Vec<f64> = (0..n * n).map(|i| omega * c[i]).collect();
    let u = solve_complex(n, &a_re, &a_im, &rhs_re, &rhs_im);
    let dot = |v: &[f64]| {
        v.iter()
            .zip(&u)
            .fold((0.0, 0.0), |acc, (a, z)| (acc.0 + a * z.0, acc.1 + a * z.1))
    };
    let (wf, wg) = (dot(&nf), dot(&ng));
    let q_l = dot(&rel_l);
    let z_m = u[nb];
    [
        (cr - wf.0, sr - wf.1),
        (1.0 - wg.0, -wg.1),
        q_l,
        // p = m_L i omega z
        (-get("m_L") * omega * z_m.1, get("m_L") * omega * z_m.0),
    ]
}

#[test]
fn modal_model_converges_to_a_finite_element_vehicle() {
    // An independent check of the modal equations themselves: the steady-state response
    // to the sinusoidal road of a finite-element beam (120 Hermite elements, i.e. all
    // its modes) carrying the same suspensions and payload. The modal model differs only
    // by truncation, which must shrink as modes are added. Measured worst relative
    // error over the four amplitudes, 1 / 3 / 6 modes: 2.2e-3 / 1.1e-3 / 1.1e-4 at
    // omega = 6; 1.4e-2 / 4.2e-3 / 4.8e-4 at 12; 3.5e-2 / 1.5e-2 / 2.1e-3 at 40 rad/s
    // (near the undamped first mode, 37.3 rad/s).
    let names = [
        "rear compression",
        "front compression",
        "payload compression",
        "payload momentum",
    ];
    for omega in [6.0, 12.0, 40.0] {
        let set = [("omega", omega), ("A", 1.0), ("U", 10.0), ("m_L", 100.0)];
        let fe = fe_response(120, &set);
        let mut previous = f64::INFINITY;
        for modes in [1usize, 3, 6] {
            let modal = modal_response(&BeamVehicle::new(modes), &set);
            let mut worst: f64 = 0.0;
            for i in 0..4 {
                let (a, b) = (modal[i], fe[i]);
                let err = ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
                    / (b.0 * b.0 + b.1 * b.1).sqrt();
                eprintln!(
                    "omega {omega}, {modes} modes, {}: rel. error {err:.2e}",
                    names[i]
                );
                worst = worst.max(err);
            }
            assert!(
                worst < previous,
                "omega {omega}: {modes} modes no better ({worst})"
            );
            previous = worst;
            if modes == 3 {
                assert!(worst < 0.02, "omega {omega}: 3 modes off by {worst}");
            }
        }
        assert!(previous < 3e-3, "omega {omega}: 6 modes off by {previous}");
    }
}

#[test]
fn bgc_beam_command_reports_the_model_one_rail() {
    let bgc = env!("CARGO_BIN_EXE_bgc");
    let out = std::process::Command::new(bgc)
        .args([
            "beam", "--length", "5.283", "--rhoA", "255.516", "--EI", "5.519e5",
        ])
        .args([
            "--modes",
            "3",
            "--elements",
            "40",
            "--points",
            "1.0265,4.7565",
            "--json",
        ])
        .output()
        .expect("bgc runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 5);
    for (m, hz) in modes[2..].iter().zip([5.93, 16.34, 32.04]) {
        assert!((m["analytic"]["hz"].as_f64().unwrap() - hz).abs() < 0.005);
        assert!((m["fe"]["hz"].as_f64().unwrap() - hz).abs() < 0.005);
    }
    // The mode-shape values the beam construct uses as TF moduli at the mounts.
    for (p, s) in [(0, 1.0265), (1, 4.7565)] {
        for n in 0..3 {
            let y = v["points"][p]["analytic"][n].as_f64().unwrap();
            assert_eq!(y, bgc_runtime::beam::mode_shape(n + 1, s, 5.283));
            let fe = v["points"][p]["fe"][n].as_f64().unwrap();
            assert!((fe - y).abs() < 1e-4, "Y_{} at {s}: FE {fe} vs {y}", n + 1);
        }
    }
    // Usage errors exit 2 with a message.
    for args in [
        vec!["beam", "--length", "5"],
        vec![
            "beam", "--length", "5", "--rhoA", "1", "--E", "2e11", "--box", "0.1,0.2",
        ],
        vec![
            "beam",
            "--length",
            "5",
            "--rhoA",
            "1",
            "--EI",
            "1",
            "--density",
            "7830",
        ],
    ] {
        let out = std::process::Command::new(bgc)
            .args(&args)
            .output()
            .expect("bgc runs");
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("error: bgc beam:"));
    }
}
