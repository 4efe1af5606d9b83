//! The truck of `models/truck.bg` (Model 2 of the spec) through bgc's pipeline
//! (elaborate, causality, equations, interpreter, runtime solver), checked against the
//! hand-written implementation in `bgc-reference-models` (written from the spec's
//! equations, not from a bond graph) and against the physics the spec asks for.
//!
//! States are matched by meaning through [`STATE_MAP`]; parameters by their spec
//! names, which both models share.

use bgc_lang::diagnostic::{has_errors, Sources};
use bgc_lang::elaborate::elaborate_file;
use bgc_lang::equations::derive;
use bgc_lang::interpret::Interpreter;
use bgc_reference_models::truck::{idx, Truck, PARAMETERS};
use bgc_runtime::solve::{simulate, Initial, Method, Output, Simulation, SolveOptions};
use bgc_runtime::{ElementKind, Model};
use std::path::Path;

/// Reference state name -> bgc state name (same meaning, same sign convention:
/// momenta, extensions upper minus lower, tyre compressions, road positions).
const STATE_MAP: &[(&str, &str)] = &[
    ("body.p_x", "body_x.p"),
    ("frame.p_heave", "frame.heave_mass.p"),
    ("frame.p_pitch", "frame.pitch_inertia.p"),
    ("cab.p", "cab.mass.p"),
    ("payload.p", "payload.mass.p"),
    ("front.axle.p", "front.mass.p"),
    ("rear.axle.p", "rear.mass.p"),
    ("front.wheel.p", "front.tyre.wheel.p"),
    ("rear.wheel.p", "rear.tyre.wheel.p"),
    ("cab.mount.q", "cab.mount.spring.q"),
    ("payload.spring.q", "payload.mount.spring.q"),
    ("front.suspension.q", "front.susp.spring.q"),
    ("rear.suspension.q", "rear.susp.spring.q"),
    ("front.tyre.q", "front.tyre.tyre.q"),
    ("rear.tyre.q", "rear.tyre.tyre.q"),
    ("theta", "theta"),
    ("X_f", "front.tyre.X"),
    ("X_r", "rear.tyre.X"),
];

/// Reference output name -> bgc output name.
const OUTPUT_MAP: &[(&str, &str)] = &[
    ("v_x", "v_x"),
    ("theta", "pitch"),
    ("payload_acc", "payload_acc"),
    ("Fz_front", "Fz_front"),
    ("Fz_rear", "Fz_rear"),
    ("slip_front", "slip_front"),
    ("slip_rear", "slip_rear"),
];

fn model_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models/truck.bg")
}

/// `models/truck.bg` through the pipeline, with `n_flex` flexible modes.
fn bgc_truck(n_flex: usize) -> Interpreter {
    let mut sources = Sources::default();
    let consts = [("n_flex".to_string(), n_flex as f64)];
    let (graph, mut diags) = elaborate_file(&mut sources, &model_path(), &consts);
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
            "models/truck.bg does not compile:\n{}",
            bgc_lang::render_diagnostics(&sources, &diags)
        ),
    }
}

/// The pair of models with `n_flex` modes and the reference -> bgc state indices.
struct Pair {
    bgc: Interpreter,
    reference: Truck,
    states: Vec<usize>,
    outputs: Vec<(usize, usize)>,
}

fn pair(n_flex: usize) -> Pair {
    let bgc = bgc_truck(n_flex);
    let reference = Truck::with_modes(n_flex);
    let bi = bgc.info();
    let ri = reference.info();
    let find = |name: &str| {
        bi.state_index(name).unwrap_or_else(|| {
            let names: Vec<&str> = bi.states.iter().map(|s| s.name.as_str()).collect();
            panic!("bgc truck has no state `{name}`; it has {names:?}")
        })
    };
    let mut states = Vec::new();
    for s in &ri.states {
        let bgc_name = STATE_MAP
            .iter()
            .find(|(r, _)| *r == s.name)
            .map(|(_, b)| b.to_string())
            // Modal states have the beam construct's names in both.
            .unwrap_or_else(|| s.name.clone());
        states.push(find(&bgc_name));
    }
    assert_eq!(bi.states.len(), ri.states.len(), "same number of states");
    let mut outputs: Vec<(usize, usize)> = OUTPUT_MAP
        .iter()
        .map(|(r, b)| {
            (
                ri.output_index(r).unwrap(),
                bi.output_index(b)
                    .unwrap_or_else(|| panic!("bgc output `{b}`")),
            )
        })
        .collect();
    for n in 1..=n_flex {
        let name = format!("mode[{n}]");
        outputs.push((
            ri.output_index(&name).unwrap(),
            bi.output_index(&name).unwrap(),
        ));
    }
    Pair {
        bgc,
        reference,
        states,
        outputs,
    }
}

/// Parameter vectors of both models with the same spec-named overrides.
fn prepare(p: &Pair, sets: &[(&str, f64)]) -> (Vec<f64>, Vec<f64>) {
    let one = |m: &dyn Model| {
        let info = m.info();
        let mut o = vec![None; info.parameters.len()];
        for (name, v) in sets {
            let i = info
                .parameter_index(name)
                .unwrap_or_else(|| panic!("{} has no parameter `{name}`", info.name));
            o[i] = Some(*v);
        }
        m.prepare(&o)
    };
    (one(&p.bgc), one(&p.reference))
}

/// Reference state -> bgc state vector.
fn to_bgc(p: &Pair, x_ref: &[f64]) -> Vec<f64> {
    let mut x = vec![0.0; x_ref.len()];
    for (r, &b) in p.states.iter().enumerate() {
        x[b] = x_ref[r];
    }
    x
}

/// A small deterministic generator.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A moving state of the reference truck: speeds, deflections around equilibrium, on
/// the sinusoid, sometimes with a tyre in the air.
fn moving_state(truck: &Truck, k: &[f64], rng: &mut Lcg, airborne: bool) -> Vec<f64> {
    let mut x = truck.static_equilibrium(k).expect("equilibrium");
    let n = x.len();
    for (i, xi) in x.iter_mut().enumerate().take(n) {
        let kind = truck.info().states[i].kind;
        *xi = match kind {
            bgc_runtime::StateKind::Momentum => 500.0 * rng.next(),
            bgc_runtime::StateKind::Displacement => {
                *xi * (1.0 + 0.3 * rng.next()) + 1e-3 * rng.next()
            }
            bgc_runtime::StateKind::Integral => *xi,
        };
    }
    x[idx::P_X] = 9657.0 * (12.0 + 5.0 * rng.next());
    x[idx::P_WHEEL_F] = 30.0 * (24.0 + 3.0 * rng.next());
    x[idx::P_WHEEL_R] = 60.0 * (26.0 + 3.0 * rng.next());
    x[idx::THETA] = 0.03 * rng.next();
    x[idx::X_F] = 20.0 + 10.0 * rng.next();
    x[idx::X_R] = x[idx::X_F] - 3.73 + 0.01 * rng.next();
    if airborne {
        x[idx::D_TYRE_F] = -0.005;
    }
    x
}

/// Every derivative, output and Jacobian entry of the bgc truck equals the
/// hand-written one at states all over the state space.
#[test]
fn derivatives_outputs_and_jacobian_agree_with_the_hand_written_truck() {
    let cases: &[&[(&str, f64)]] = &[
        &[],
        &[("m_L", 10.0), ("A", 0.4), ("lambda", 1.0)],
        &[
            ("zeta_flex", 0.05),
            ("c1", 40.0),
            ("c3", 1e4),
            ("c4", 2e-3),
            ("EI", 3e6),
        ],
        &[
            ("M_F", 6000.0),
            ("x_Ld", 0.5),
            ("h_r", 0.5),
            ("kappa_max", 0.05),
        ],
    ];
    let mut rng = Lcg(3);
    for n_flex in [2, 0] {
        let p = pair(n_flex);
        let n = p.states.len();
        for sets in cases {
            let (kb, kr) = prepare(&p, sets);
            for case in 0..40 {
                let xr = moving_state(&p.reference, &kr, &mut rng, case % 4 == 0);
                let xb = to_bgc(&p, &xr);
                let t = 0.1 + 1.5 * case as f64;
                let (mut dr, mut db) = (vec![0.0; n], vec![0.0; n]);
                p.reference.derivatives(t, &xr, &kr, &mut dr);
                p.bgc.derivatives(t, &xb, &kb, &mut db);
                for (r, &b) in p.states.iter().enumerate() {
                    let scale = dr[r].abs().max(1e-6);
                    assert!(
                        (dr[r] - db[b]).abs() <= 1e-9 * scale,
                        "n_flex {n_flex}, {sets:?}, case {case}: d{}/dt: reference {} bgc {}",
                        p.reference.info().states[r].name,
                        dr[r],
                        db[b]
                    );
                }
                let mut yr = vec![0.0; p.reference.info().outputs.len()];
                let mut yb = vec![0.0; p.bgc.info().outputs.len()];
                p.reference.outputs(t, &xr, &kr, &mut yr);
                p.bgc.outputs(t, &xb, &kb, &mut yb);
                for &(r, b) in &p.outputs {
                    assert!(
                        (yr[r] - yb[b]).abs() <= 1e-9 * yr[r].abs().max(1e-6),
                        "output {}: reference {} bgc {}",
                        p.reference.info().outputs[r],
                        yr[r],
                        yb[b]
                    );
                }
                let (mut jr, mut jb) = (vec![0.0; n * n], vec![0.0; n * n]);
                p.reference.jacobian(t, &xr, &kr, &mut jr);
                p.bgc.jacobian(t, &xb, &kb, &mut jb);
                for (r, &b) in p.states.iter().enumerate() {
                    let row = (0..n).map(|c| jr[r * n + c].abs()).fold(0.0, f64::max);
                    for (c, &bc) in p.states.iter().enumerate() {
                        let (a, z) = (jr[r * n + c], jb[b * n + bc]);
                        assert!(
                            (a - z).abs() <= 1e-9 * row.max(1e-9),
                            "d(d{}/dt)/d{}: reference {a} bgc {z}",
                            p.reference.info().states[r].name,
                            p.reference.info().states[c].name
                        );
                    }
                }
            }
        }
    }
}

/// Every parameter of the spec's table is a top-level parameter of the bgc truck with
/// the spec's default.
#[test]
fn bgc_truck_has_the_spec_parameters() {
    let p = pair(2);
    let (kb, _) = prepare(&p, &[]);
    for (name, default, _) in PARAMETERS {
        let i = p
            .bgc
            .info()
            .parameter_index(name)
            .unwrap_or_else(|| panic!("no parameter `{name}`"));
        assert!(
            (kb[i] - default).abs() <= 1e-12 * default.abs(),
            "{name}: {} vs {default}",
            kb[i]
        );
    }
    // rhoA follows M_F unless overridden.
    let (kb, _) = prepare(&p, &[("M_F", 6000.0)]);
    let i = p.bgc.info().parameter_index("rhoA").unwrap();
    assert!((kb[i] - 6000.0 / 5.283).abs() < 1e-9);
    // The flexible group holds the modes; the rigid truck has none.
    let group = |m: &Interpreter| {
        m.info()
            .groups
            .iter()
            .find(|g| g.name == "flexible")
            .map(|g| g.elements.len())
            .expect("group flexible")
    };
    assert!(group(&p.bgc) > 0);
    let rigid = bgc_truck(0);
    assert_eq!(rigid.info().states.len(), idx::MODES);
    assert_eq!(group(&rigid), 0);
}

/// The runtime's static equilibrium of the bgc truck is the hand-written truck's own
/// (Newton on its equations), and the tyres carry the whole weight.
#[test]
fn runtime_equilibrium_matches_the_hand_written_one() {
    for n_flex in [2, 0] {
        let p = pair(n_flex);
        for m_l in [10.0, 1000.0, 1500.0] {
            let (kb, kr) = prepare(&p, &[("m_L", m_l)]);
            let xb = bgc_runtime::solve::initial_state(&p.bgc, &kb, &Initial::Equilibrium)
                .unwrap_or_else(|e| panic!("{e}"));
            let xr = p.reference.static_equilibrium(&kr).unwrap();
            for (r, &b) in p.states.iter().enumerate() {
                let scale = xr[r].abs().max(1e-9);
                assert!(
                    (xr[r] - xb[b]).abs() <= 1e-7 * scale,
                    "{}: reference {} bgc {}",
                    p.reference.info().states[r].name,
                    xr[r],
                    xb[b]
                );
            }
            let mut y = vec![0.0; p.bgc.info().outputs.len()];
            p.bgc.outputs(0.0, &xb, &kb, &mut y);
            let fz = y[p.bgc.info().output_index("Fz_front").unwrap()]
                + y[p.bgc.info().output_index("Fz_rear").unwrap()];
            let weight = (5080.0 + 2177.0 + m_l + 500.0 + 900.0) * 9.81;
            assert!((fz - weight).abs() < 1e-7 * weight, "{fz} vs {weight}");
        }
    }
}

fn options(t_end: f64, initial: Initial) -> SolveOptions {
    SolveOptions {
        method: Method::Tsit45,
        rtol: 1e-11,
        atol: 1e-11,
        t_end,
        output: Output::Grid(0.01),
        initial,
        ..SolveOptions::default()
    }
}

fn run(model: &dyn Model, k: &[f64], opts: &SolveOptions) -> Simulation {
    let sim = simulate(model, k, opts).unwrap_or_else(|e| panic!("{e}"));
    if let Some(f) = &sim.failure {
        panic!("{}: {f}", model.info().name);
    }
    sim
}

/// Sources' work minus stored-energy change minus dissipation, and the pieces, of a
/// bgc run. The tyre C is nonlinear (its energy has no closed form in the model); its
/// spring part `k_t max(q, 0)^2 / 2` is stored, the rest of its work is its damper's
/// dissipation.
fn bgc_energy(model: &Interpreter, k: &[f64], sim: &Simulation) -> (f64, f64, f64, f64) {
    let info = model.info();
    let m = &sim.measurement;
    let (mut sources, mut dissipated, mut tyre_work) = (0.0, 0.0, 0.0);
    for (b, bond) in info.bonds.iter().enumerate() {
        let from = &info.elements[bond.from];
        let to = &info.elements[bond.to];
        if from.kind.is_source() {
            sources += m.work[b];
        } else if to.kind == ElementKind::R {
            dissipated += m.work[b];
        } else if to.name.ends_with("tyre.tyre") {
            tyre_work += m.work[b];
        }
    }
    let mut stored: f64 = m
        .stored_energy_change
        .iter()
        .filter(|e| e.is_finite())
        .sum();
    let first = &sim.states[0];
    let last = sim.states.last().unwrap();
    let mut tyre_spring = 0.0;
    for axle in ["front", "rear"] {
        let q = info.state_index(&format!("{axle}.tyre.tyre.q")).unwrap();
        let kt = k[info.parameter_index(&format!("{axle}.tyre.k_t")).unwrap()];
        let e = |x: &[f64]| 0.5 * kt * x[q].max(0.0).powi(2);
        tyre_spring += e(last) - e(first);
    }
    stored += tyre_spring;
    let tyre_damping = tyre_work - tyre_spring;
    assert!(
        tyre_damping >= -1e-6 * tyre_work.abs().max(1.0),
        "tyre damping {tyre_damping}"
    );
    dissipated += tyre_damping;
    let drive = info
        .bonds
        .iter()
        .position(|b| info.elements[b.from].name == "rear.tyre.drive")
        .map(|b| m.work[b])
        .unwrap();
    (sources - stored - dissipated, drive, stored, dissipated)
}

/// Physical ports with the same meaning: (reference elements, bgc elements); the work
/// through each group must agree.
const PORT_MAP: &[(&[&str], &[&str])] = &[
    (&["drive"], &["rear.tyre.drive"]),
    (&["gravity.x"], &["gravity_x"]),
    (&["gravity.heave"], &["frame_gravity"]),
    (&["gravity.cab"], &["cab.gravity"]),
    (&["gravity.payload"], &["payload.gravity"]),
    (&["gravity.front_axle"], &["front.gravity"]),
    (&["gravity.rear_axle"], &["rear.gravity"]),
    (&["drag"], &["cab.drag"]),
    (&["front.slip"], &["front.tyre.slip"]),
    (&["rear.slip"], &["rear.tyre.slip"]),
    (&["front.rolling"], &["front.tyre.rolling"]),
    (&["rear.rolling"], &["rear.tyre.rolling"]),
    (&["cab.mount.damper"], &["cab.mount.damper"]),
    (&["payload.damper"], &["payload.mount.damper"]),
    (&["front.suspension.damper"], &["front.susp.damper"]),
    (&["rear.suspension.damper"], &["rear.susp.damper"]),
    (
        &["front.tyre.spring", "front.tyre.damper"],
        &["front.tyre.tyre"],
    ),
    (
        &["rear.tyre.spring", "rear.tyre.damper"],
        &["rear.tyre.tyre"],
    ),
    (&["cab.mount.spring"], &["cab.mount.spring"]),
    (&["payload.spring"], &["payload.mount.spring"]),
    (&["front.suspension.spring"], &["front.susp.spring"]),
    (&["rear.suspension.spring"], &["rear.susp.spring"]),
    (&["body.mass_x"], &["body_x"]),
    (&["frame.heave_mass"], &["frame.heave_mass"]),
    (&["frame.pitch_inertia"], &["frame.pitch_inertia"]),
    (&["front.wheel.inertia"], &["front.tyre.wheel"]),
    (&["rear.wheel.inertia"], &["rear.tyre.wheel"]),
];

/// The work through the bonds of the named (one-port) elements.
fn work_of(model: &dyn Model, sim: &Simulation, elements: &[&str]) -> f64 {
    let info = model.info();
    elements
        .iter()
        .map(|name| {
            let e = info
                .element_index(name)
                .unwrap_or_else(|| panic!("{} has no element `{name}`", info.name));
            info.elements[e]
                .bonds
                .iter()
                .map(|&b| sim.measurement.work[b])
                .sum::<f64>()
        })
        .sum()
}

fn value(model: &dyn Model, sim: &Simulation, output: &str, t: f64) -> f64 {
    let i = sim
        .times
        .iter()
        .position(|&s| (s - t).abs() < 1e-9)
        .unwrap();
    sim.outputs[i][model.info().output_index(output).unwrap()]
}

/// The whole 60 s default run: the bgc truck follows the hand-written one state by
/// state, and its energy account closes.
#[test]
fn sixty_second_run_agrees_with_the_hand_written_truck() {
    for n_flex in [2, 0] {
        let p = pair(n_flex);
        let (kb, kr) = prepare(&p, &[]);
        let x0 = p.reference.static_equilibrium(&kr).unwrap();
        let sim_r = run(
            &p.reference,
            &kr,
            &options(60.0, Initial::Given(x0.clone())),
        );
        let sim_b = run(&p.bgc, &kb, &options(60.0, Initial::Equilibrium));
        assert_eq!(sim_r.times.len(), sim_b.times.len());
        // Each state against its own range over the run.
        let mut worst = (0.0, 0, 0.0);
        for (r, &b) in p.states.iter().enumerate() {
            let range = sim_r.states.iter().map(|x| x[r].abs()).fold(0.0, f64::max);
            for (i, (xr, xb)) in sim_r.states.iter().zip(&sim_b.states).enumerate() {
                let err = (xr[r] - xb[b]).abs() / range.max(1e-12);
                if err > worst.0 {
                    worst = (err, r, sim_r.times[i]);
                }
            }
        }
        println!(
            "n_flex {n_flex}: largest state difference {:.2e} of its range ({} at t = {}); \
             reference {:?}, bgc {:?}",
            worst.0,
            p.reference.info().states[worst.1].name,
            worst.2,
            sim_r.stats,
            sim_b.stats
        );
        assert!(worst.0 < 1e-6, "states differ by {:.3e}", worst.0);
        // The energy through every physical port agrees.
        let drive = work_of(&p.reference, &sim_r, &["drive"]);
        for (r, b) in PORT_MAP {
            let (wr, wb) = (work_of(&p.reference, &sim_r, r), work_of(&p.bgc, &sim_b, b));
            assert!(
                (wr - wb).abs() < 1e-7 * drive,
                "work through {r:?}: reference {wr} J, bgc {b:?} {wb} J"
            );
        }
        let (residual, drive, stored, dissipated) = bgc_energy(&p.bgc, &kb, &sim_b);
        println!(
            "  bgc energy: drive {drive:.6e} J, stored {stored:.6e} J, dissipated \
             {dissipated:.6e} J, residual {residual:.3e} J; v(60) = {:.3} m/s",
            value(&p.bgc, &sim_b, "v_x", 60.0)
        );
        assert!(residual.abs() < 1e-6 * drive);
        // On the rough default road the open-loop drive ends slower than on the flat
        // (dampers and one-sided tyres take their share); pitch stays a few degrees.
        let v60 = value(&p.bgc, &sim_b, "v_x", 60.0);
        assert!(v60 > 15.0 && v60 < 27.0, "v(60) = {v60}");
        let pitch = p.bgc.info().output_index("pitch").unwrap();
        let theta_max = sim_b
            .outputs
            .iter()
            .map(|y| y[pitch].abs())
            .fold(0.0, f64::max);
        assert!(theta_max < 0.1, "max pitch {theta_max}");
    }
}

/// On a flat road the bgc truck reaches about 27.5 m/s near 40 s and holds it, squats
/// under traction, pitches little, and its energy account closes.
#[test]
fn flat_road_physics_of_the_bgc_truck() {
    let bgc = bgc_truck(2);
    let info = bgc.info().clone();
    let mut o = vec![None; info.parameters.len()];
    o[info.parameter_index("A").unwrap()] = Some(0.0);
    let k = bgc.prepare(&o);
    let sim = run(&bgc, &k, &options(60.0, Initial::Equilibrium));
    let v40 = value(&bgc, &sim, "v_x", 40.0);
    let v60 = value(&bgc, &sim, "v_x", 60.0);
    let theta_max = (0..sim.times.len())
        .map(|i| sim.outputs[i][info.output_index("pitch").unwrap()].abs())
        .fold(0.0, f64::max);
    println!("flat road: v(40) = {v40:.3} m/s, v(60) = {v60:.3} m/s, max |theta| = {theta_max:.5}");
    assert!((v40 - 27.5).abs() < 0.5);
    assert!((v60 - v40).abs() < 0.3);
    assert!(theta_max < 0.01);
    // Squat in first gear: rear suspension compressed beyond its static deflection,
    // front extended, nose up.
    let i2 = sim
        .times
        .iter()
        .position(|&t| (t - 2.0).abs() < 1e-9)
        .unwrap();
    let s = |name: &str| info.state_index(name).unwrap();
    let (x0, x2) = (&sim.states[0], &sim.states[i2]);
    assert!(x2[s("rear.susp.spring.q")] < x0[s("rear.susp.spring.q")] - 1e-3);
    assert!(x2[s("front.susp.spring.q")] > x0[s("front.susp.spring.q")] + 1e-3);
    assert!(x2[s("theta")] > 1e-3);
    let (residual, drive, _, _) = bgc_energy(&bgc, &k, &sim);
    assert!(
        residual.abs() < 1e-6 * drive,
        "energy residual {residual} of {drive}"
    );
}

/// The extreme corners of the thesis's sweeps are outside what the small-slope tyre
/// model means, but a run there must finish or stop with a message, never hang or
/// panic.
#[test]
fn extreme_sweep_corners_finish() {
    let bgc = bgc_truck(2);
    let info = bgc.info().clone();
    for (a, lambda) in [(0.4, 1.0), (0.4, 20.0), (0.001, 1.0)] {
        let mut o = vec![None; info.parameters.len()];
        o[info.parameter_index("A").unwrap()] = Some(a);
        o[info.parameter_index("lambda").unwrap()] = Some(lambda);
        let k = bgc.prepare(&o);
        let opts = SolveOptions {
            method: Method::Bdf,
            rtol: 1e-6,
            atol: 1e-8,
            t_end: 60.0,
            output: Output::Grid(0.01),
            initial: Initial::Equilibrium,
            ..SolveOptions::default()
        };
        let sim = simulate(&bgc, &k, &opts).unwrap_or_else(|e| panic!("{e}"));
        match &sim.failure {
            None => assert!((sim.times.last().unwrap() - 60.0).abs() < 1e-9),
            Some(f) => assert!(!f.message.is_empty() && f.time < 60.0),
        }
        let v = sim.outputs.last().unwrap()[info.output_index("v_x").unwrap()];
        println!(
            "A = {a}, lambda = {lambda}: {:?}, v_end {v:.3} m/s, {:?}",
            sim.failure, sim.stats
        );
    }
}
