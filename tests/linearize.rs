//! `bgc linearize` and `bgc_runtime::linearize` against independent answers: textbook
//! models whose A matrix is derived by hand here (eigenvalues computed in the test by
//! nalgebra without the runtime's balancing), the beam vehicle against the
//! hand-written reference model's Jacobian, the free-free beam construct against
//! `bgc beam`, and the errors of bad operating points.

mod common;
use common::text;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use bgc_lang::interpret::Interpreter;
use bgc_reference_models::beam_vehicle::BeamVehicle;
use bgc_runtime::linearize::{jacobian_matrix, modes, ModeKind};
use bgc_runtime::Model;
use nalgebra::DMatrix;
use serde_json::Value;

// `bgc` runs `compare` and `linearize` on the interpreter: the checks of the numbers,
// which do not depend on the backend, need no compiled simulator per model.
// `bgc_compiled` runs the default backend (the compiled simulator, built on first use
// into the shared target directory, then cached).
use common::{bgc as bgc_compiled, bgc_interpreted as bgc};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("linearize", name)
}

fn interpreted(path: &str, consts: &[(&str, f64)]) -> Interpreter {
    let consts: Vec<(String, f64)> = consts.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    Interpreter::new(bgc_codegen::compile_file(&path, &consts).unwrap_or_else(|e| panic!("{e}")))
}

/// The parameter defaults of a model by name.
fn params(model: &dyn Model) -> HashMap<String, f64> {
    model
        .info()
        .parameters
        .iter()
        .map(|p| (p.name.clone(), p.default))
        .collect()
}

/// `bgc linearize ARGS --json --matrices DIR`: the modes and the A matrix by state
/// names (`A[(d state/dt, state)]`).
fn linearize_cli(args: &[&str], name: &str) -> (Vec<Value>, HashMap<(String, String), f64>) {
    let dir = temp_dir(name);
    let dir_s = dir.to_str().unwrap();
    let mut all = vec!["linearize"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--json", "--matrices", dir_s]);
    let out = bgc(&all);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let modes: Vec<Value> = serde_json::from_slice(&out.stdout).unwrap();
    let mut reader = csv::Reader::from_path(dir.join("A.csv")).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header[0], "A");
    let mut a = HashMap::new();
    for row in reader.records() {
        let row = row.unwrap();
        let name = row[0]
            .strip_prefix('d')
            .unwrap()
            .strip_suffix("/dt")
            .unwrap()
            .to_string();
        for (j, v) in row.iter().enumerate().skip(1) {
            a.insert((name.clone(), header[j].clone()), v.parse::<f64>().unwrap());
        }
    }
    (modes, a)
}

/// The hand-derived matrix (rows and columns in `states` order) against bgc's A, and
/// its eigenvalues against bgc's modes.
fn check_against_hand_matrix(
    states: &[&str],
    hand: &[f64],
    modes: &[Value],
    a: &HashMap<(String, String), f64>,
) {
    let n = states.len();
    assert_eq!(a.len(), n * n, "bgc's A has other states than {states:?}");
    let scale = hand.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for (i, si) in states.iter().enumerate() {
        for (j, sj) in states.iter().enumerate() {
            let got = a[&(si.to_string(), sj.to_string())];
            let want = hand[i * n + j];
            assert!(
                (got - want).abs() <= 1e-12 * scale,
                "A[d{si}/dt, {sj}] = {got}, hand-derived {want}"
            );
        }
    }
    let m = DMatrix::from_row_slice(n, n, hand);
    let mut eig: Vec<(f64, f64)> = m
        .complex_eigenvalues()
        .iter()
        .filter(|l| l.im >= 0.0)
        .map(|l| (l.re, l.im))
        .collect();
    eig.sort_by(|x, y| x.0.hypot(x.1).total_cmp(&y.0.hypot(y.1)));
    assert_eq!(eig.len(), modes.len(), "{eig:?} vs {modes:?}");
    for ((re, im), mode) in eig.iter().zip(modes) {
        let omega = re.hypot(*im);
        let got = mode["natural_frequency_rad_s"].as_f64().unwrap();
        let tol = 1e-9 * omega.max(1e-6 * scale.sqrt());
        assert!((got - omega).abs() <= tol, "|lambda| {got} vs {omega}");
        let ev = &mode["eigenvalue"];
        assert!((ev["re"].as_f64().unwrap() - re).abs() <= tol, "{mode}");
        assert!((ev["im"].as_f64().unwrap() - im).abs() <= tol, "{mode}");
        if omega > tol {
            let zeta = mode["damping_ratio"].as_f64().unwrap();
            assert!((zeta + re / omega).abs() < 1e-9, "{mode}");
            let hz = mode["frequency_hz"].as_f64().unwrap();
            assert!((hz - omega / (2.0 * std::f64::consts::PI)).abs() <= tol);
        }
    }
}

#[test]
fn quarter_car_about_its_static_equilibrium() {
    let model = interpreted("tests/textbook/quarter_car.bg", &[]);
    let p = params(&model);
    let (m_s, m_u, k_s, c_s, k_t, c_t) =
        (p["m_s"], p["m_u"], p["k_s"], p["c_s"], p["k_t"], p["c_t"]);
    // Tyre compression q_t (compressed at rest under gravity, so on its linear
    // branch), wheel momentum, suspension compression, body momentum, body height.
    let states = ["tyre.q", "unsprung.p", "spring.q", "sprung.p", "height"];
    #[rustfmt::skip]
    let hand = [
        0.0, -1.0 / m_u, 0.0, 0.0, 0.0,
        k_t, -(c_t + c_s) / m_u, -k_s, c_s / m_s, 0.0,
        0.0, 1.0 / m_u, 0.0, -1.0 / m_s, 0.0,
        0.0, c_s / m_u, k_s, -c_s / m_s, 0.0,
        0.0, 0.0, 0.0, 1.0 / m_s, 0.0,
    ];
    let (modes, a) = linearize_cli(&["tests/textbook/quarter_car.bg"], "quarter");
    check_against_hand_matrix(&states, &hand, &modes, &a);
    // The height integrates the body's velocity and feeds nothing back: a zero mode
    // that names it.
    assert_eq!(modes[0]["kind"], "zero");
    assert_eq!(modes[0]["dominant_states"][0], "height");
    // Body bounce is dominated by the body and its spring, wheel hop by the wheel and
    // its tyre.
    let dominant = |m: &Value| -> Vec<String> {
        m["dominant_states"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_str().unwrap().to_string())
            .collect()
    };
    assert!(
        dominant(&modes[1]).contains(&"sprung.p".to_string()),
        "{}",
        modes[1]
    );
    assert!(
        dominant(&modes[2]).contains(&"unsprung.p".to_string()),
        "{}",
        modes[2]
    );
    assert!(
        dominant(&modes[2]).contains(&"tyre.q".to_string()),
        "{}",
        modes[2]
    );
}

#[test]
fn lever_about_a_running_state() {
    let model = interpreted("tests/textbook/lever.bg", &[]);
    let p = params(&model);
    let (m1, m2, n, k_c, c2) = (p["m1"], p["m2"], p["n"], p["k_c"], p["c2"]);
    // v1 = n v2 through the TF: the spring stretches at p1/(n m1) - p2/m2, its force
    // reaches mass 1 divided by n.
    let states = ["mass1.p", "spring.q", "mass2.p"];
    #[rustfmt::skip]
    let hand = [
        0.0, -k_c / n, 0.0,
        1.0 / (n * m1), 0.0, -1.0 / m2,
        0.0, k_c, -c2 / m2,
    ];
    // A constant force on a free system: no static equilibrium, so about a time.
    let (modes, a) = linearize_cli(&["tests/textbook/lever.bg", "--at-time", "0.5"], "lever");
    check_against_hand_matrix(&states, &hand, &modes, &a);
}

#[test]
fn dc_motor_about_a_running_state() {
    let model = interpreted("tests/textbook/dc_motor.bg", &[]);
    let p = params(&model);
    let (ra, la, km, j, b) = (p["Ra"], p["La"], p["Km"], p["J"], p["b"]);
    let states = ["coil.p", "rotor.p"];
    #[rustfmt::skip]
    let hand = [
        -ra / la, -km / j,
        km / la, -b / j,
    ];
    let (modes, a) = linearize_cli(&["tests/textbook/dc_motor.bg", "--at-time", "0.3"], "motor");
    check_against_hand_matrix(&states, &hand, &modes, &a);
    // A motor with no displacement has no static equilibrium under its supply: the
    // equilibrium is an error with exit 1 that says so.
    let out = bgc(&["linearize", "tests/textbook/dc_motor.bg"]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(
        err.contains("cannot linearise about the equilibrium"),
        "{err}"
    );
    assert!(err.contains("static equilibrium not found"), "{err}");
}

#[test]
fn beam_vehicle_jacobian_and_modes_match_the_hand_written_model() {
    let bgc_model = interpreted("models/beam.bg", &[]);
    let reference = BeamVehicle::default();
    let (bi, ri) = (bgc_model.info(), reference.info());
    let kb = bgc_model.prepare(&vec![None; bi.parameters.len()]);
    let kr = reference.prepare(&vec![None; ri.parameters.len()]);
    let map: Vec<usize> = ri
        .states
        .iter()
        .map(|s| {
            bi.state_index(&s.name)
                .unwrap_or_else(|| panic!("no state {}", s.name))
        })
        .collect();
    assert_eq!(map.len(), bi.states.len());
    // Linear model: the Jacobian is the same anywhere; take a point off zero.
    let xr: Vec<f64> = (0..map.len()).map(|i| 1e-3 * (i as f64 + 1.0)).collect();
    let mut xb = vec![0.0; map.len()];
    for (r, &b) in map.iter().enumerate() {
        xb[b] = xr[r];
    }
    let ab = jacobian_matrix(&bgc_model, &kb, 1.0, &xb).unwrap();
    let ar = jacobian_matrix(&reference, &kr, 1.0, &xr).unwrap();
    let scale = ar.amax();
    for (r1, &b1) in map.iter().enumerate() {
        for (r2, &b2) in map.iter().enumerate() {
            assert!(
                (ab[(b1, b2)] - ar[(r1, r2)]).abs() <= 1e-10 * scale,
                "d{}/d{}: bgc {} reference {}",
                ri.states[r1].name,
                ri.states[r2].name,
                ab[(b1, b2)],
                ar[(r1, r2)]
            );
        }
    }
    let (mb, mr) = (modes(bi, &ab).unwrap(), modes(ri, &ar).unwrap());
    assert_eq!(mb.len(), mr.len());
    assert_eq!(
        mb.len(),
        6,
        "6 damped pairs: heave, pitch, 3 flexible, payload"
    );
    for (b, r) in mb.iter().zip(&mr) {
        assert_eq!(b.kind, ModeKind::Oscillatory);
        let w = r.natural_frequency_rad_s;
        assert!(
            (b.natural_frequency_rad_s - w).abs() < 1e-9 * w,
            "{b:?} vs {r:?}"
        );
        assert!((b.damping_ratio - r.damping_ratio).abs() < 1e-9);
        assert_eq!(b.dominant_states, r.dominant_states);
    }
}

#[test]
fn free_free_beam_modes_match_bgc_beam() {
    let dir = temp_dir("beam");
    let file = dir.join("free_beam.bg");
    std::fs::write(
        &file,
        "model free_beam {
    param L = 5.283 [m];
    param rhoA = 255.516 [kg/m];
    param EI = 5.519e5 [N*m^2];
    beam frame(L = L, rhoA = rhoA, EI = EI, modes = 4, zeta = 0, s_ref = L / 2,
               M = rhoA * L, J = rhoA * L^3 / 12) {
    }
}
",
    )
    .unwrap();
    let out = bgc(&["linearize", file.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let modes: Vec<Value> = serde_json::from_slice(&out.stdout).unwrap();
    let beam = bgc(&[
        "beam", "--length", "5.283", "--rhoA", "255.516", "--EI", "5.519e5", "--modes", "4",
        "--json",
    ]);
    assert_eq!(beam.status.code(), Some(0), "{}", text(&beam.stderr));
    let beam: Value = serde_json::from_slice(&beam.stdout).unwrap();
    let analytic: Vec<f64> = beam["modes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["kind"] != "rigid")
        .map(|m| m["analytic"]["rad_s"].as_f64().unwrap())
        .collect();
    assert_eq!(analytic.len(), 4);
    // Heave and pitch are free: two rigid-body modes; then the four bending modes,
    // undamped.
    assert_eq!(modes.len(), 6, "{modes:?}");
    for m in &modes[..2] {
        assert_eq!(m["kind"], "rigid-body", "{m}");
        assert_eq!(m["natural_frequency_rad_s"], 0.0);
    }
    for (m, w) in modes[2..].iter().zip(&analytic) {
        assert_eq!(m["kind"], "oscillatory");
        let got = m["natural_frequency_rad_s"].as_f64().unwrap();
        assert!((got - w).abs() < 1e-9 * w, "{got} vs bgc beam {w}");
        assert!(m["damping_ratio"].as_f64().unwrap().abs() < 1e-12);
    }
}

#[test]
fn rigid_and_flexible_truck_side_by_side() {
    let out = bgc(&[
        "linearize",
        "models/truck.bg",
        "--vs-const",
        "n_flex=0",
        "--set",
        "m_L=1450",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let pairs: Vec<Value> = serde_json::from_slice(&out.stdout).unwrap();
    // Both flexible modes have no rigid partner; every mode of the rigid truck has a
    // flexible partner.
    let flexible_only: Vec<&Value> = pairs.iter().filter(|p| p["b"].is_null()).collect();
    assert_eq!(flexible_only.len(), 2, "{pairs:?}");
    for p in &flexible_only {
        let names = p["a"]["dominant_states"].to_string();
        assert!(names.contains("frame.mode_"), "{names}");
    }
    assert!(pairs.iter().all(|p| !p["a"].is_null()));
    // The payload on its stiff spring is one matched pair, dominated by the payload.
    let payload: Vec<&Value> = pairs
        .iter()
        .filter(|p| {
            p["b"]["dominant_states"]
                .to_string()
                .contains("payload.mount.spring.q")
        })
        .collect();
    assert_eq!(payload.len(), 1, "{pairs:?}");
    let wa = payload[0]["a"]["natural_frequency_rad_s"].as_f64().unwrap();
    let wb = payload[0]["b"]["natural_frequency_rad_s"].as_f64().unwrap();
    // sqrt(k_L / m_L) = 26.3 rad/s, shifted by the frame's compliance.
    assert!(
        wa > 20.0 && wa < 35.0 && wb > 20.0 && wb < 35.0,
        "{wa} {wb}"
    );
}

#[test]
fn bad_operating_points_are_clear_errors() {
    // A time that cannot be reached: the run fails (a derivative blows up).
    let dir = temp_dir("bad");
    let blow_up = dir.join("blow_up.bg");
    std::fs::write(
        &blow_up,
        "model blow_up {
    signal x = integral(x * x, 1);
    output x = x;
}
",
    )
    .unwrap();
    let out = bgc(&["linearize", blow_up.to_str().unwrap(), "--at-time", "2"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("the time 2 cannot be reached"),
        "{}",
        text(&out.stderr)
    );
    // A negative time is a usage error.
    let out = bgc(&["linearize", "tests/textbook/lever.bg", "--at-time=-1"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("--at-time must be a time >= 0"));
    // A Jacobian that is not finite at the operating point names the entry.
    let sqrt = dir.join("sqrt.bg");
    std::fs::write(
        &sqrt,
        "model root {
    signal x = integral(-sqrt(x), 0);
    output x = x;
}
",
    )
    .unwrap();
    let out = bgc(&["linearize", sqrt.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("the Jacobian is not finite"),
        "{}",
        text(&out.stderr)
    );
    // An unknown parameter is a usage error with a suggestion.
    let out = bgc(&["linearize", "tests/textbook/lever.bg", "--set", "k=1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("unknown parameter `k`"),
        "{}",
        text(&out.stderr)
    );
    // A singular Jacobian is not an error: its zero modes are labelled.
    let out = bgc(&["linearize", "tests/textbook/quarter_car.bg"]);
    assert_eq!(out.status.code(), Some(0));
    assert!(text(&out.stdout).contains("the Jacobian is singular: 1 zero mode"));
}

/// The eigenvalues of every mode, in the order printed.
fn eigenvalues(modes: &[Value]) -> Vec<(f64, f64)> {
    modes
        .iter()
        .map(|m| {
            (
                m["eigenvalue"]["re"].as_f64().unwrap(),
                m["eigenvalue"]["im"].as_f64().unwrap(),
            )
        })
        .collect()
}

fn assert_same_eigenvalues(compiled: &[(f64, f64)], interpreted: &[(f64, f64)]) {
    assert_eq!(compiled.len(), interpreted.len());
    for (c, i) in compiled.iter().zip(interpreted) {
        let size = (i.0 * i.0 + i.1 * i.1).sqrt().max(1e-9);
        let d = ((c.0 - i.0).powi(2) + (c.1 - i.1).powi(2)).sqrt();
        assert!(d <= 1e-9 * size, "compiled {c:?} vs interpreted {i:?}");
    }
}

/// The default backend: the compiled simulator linearises with the generated exact
/// Jacobian, and gives the interpreter's eigenvalues (the two Jacobians agree to
/// rounding). One model (the beam vehicle), and two variants in one simulator (the
/// flexible and the rigid truck, `--vs-const`).
#[test]
fn compiled_and_interpreted_give_the_same_eigenvalues() {
    let beam = ["linearize", "models/beam.bg", "--json"];
    let compiled: Vec<Value> = common::json_of(&bgc_compiled(&beam));
    let interpreted: Vec<Value> = common::json_of(&bgc(&beam));
    assert!(compiled.len() >= 4, "{compiled:?}");
    assert_same_eigenvalues(&eigenvalues(&compiled), &eigenvalues(&interpreted));

    let trucks = [
        "linearize",
        "models/truck.bg",
        "--vs-const",
        "n_flex=0",
        "--set",
        "m_L=1450",
        "--json",
    ];
    let compiled: Vec<Value> = common::json_of(&bgc_compiled(&trucks));
    let interpreted: Vec<Value> = common::json_of(&bgc(&trucks));
    assert_eq!(compiled.len(), interpreted.len());
    for side in ["a", "b"] {
        let pick = |pairs: &[Value]| -> Vec<Value> {
            pairs
                .iter()
                .filter(|p| !p[side].is_null())
                .map(|p| p[side].clone())
                .collect()
        };
        assert_same_eigenvalues(
            &eigenvalues(&pick(&compiled)),
            &eigenvalues(&pick(&interpreted)),
        );
    }
    // The side-by-side table names the variant.
    let out = bgc_compiled(&trucks[..6]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(
        stdout.starts_with("models/truck.bg: A = as written, B = with n_flex=0"),
        "{stdout}"
    );
}
