//! The `.bg` files: the textbook cases under `tests/textbook/` derive the same state
//! equations as the graphs built directly (compared numerically, by state and
//! parameter name, at random points), the failing ones give the rendered diagnostics
//! snapshotted here, and every model in `models/` derives a system whose junctions
//! and 2-ports conserve power; all listings are snapshotted.

mod equations_support;

use bgc_lang::elaborate::Graph;
use bgc_lang::equations::{derive, System};
use equations_support::textbook;
use equations_support::*;

fn valid(relative: &str) -> System {
    let (s, text, _, diags) = derive_file(relative);
    assert!(diags.is_empty(), "{relative}:\n{text}");
    let s = s.unwrap_or_else(|| panic!("{relative}: no system"));
    check_ir(&s);
    s
}

/// Same states and parameters by name, and the same derivatives at random points.
fn same_dynamics(from_file: &System, built: &Graph) {
    let (b, d) = derive(built);
    assert!(d.is_empty());
    let b = b.unwrap();
    let mut names: Vec<&str> = from_file
        .info
        .states
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    let mut names_b: Vec<&str> = b.info.states.iter().map(|s| s.name.as_str()).collect();
    names.sort_unstable();
    names_b.sort_unstable();
    assert_eq!(names, names_b);
    let params: Vec<&str> = from_file
        .info
        .parameters
        .iter()
        .map(|p| p.name.as_str())
        .collect();
    let params_b: Vec<&str> = b.info.parameters.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(params, params_b);
    for (p, q) in from_file.info.parameters.iter().zip(&b.info.parameters) {
        assert_eq!(p.default, q.default, "{}", p.name);
    }
    let mut rng = Rng::new(3);
    for _ in 0..30 {
        let t = rng.uniform(0.0, 3.0);
        let p: Vec<f64> = b
            .info
            .parameters
            .iter()
            .map(|q| q.default * rng.uniform(0.5, 2.0))
            .collect();
        let xb: Vec<f64> = (0..names_b.len()).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let xf: Vec<f64> = from_file
            .info
            .states
            .iter()
            .map(|s| xb[b.info.state_index(&s.name).unwrap()])
            .collect();
        let db = derivatives(&b, t, &xb, &p);
        let df = derivatives(from_file, t, &xf, &p);
        for (i, s) in from_file.info.states.iter().enumerate() {
            let j = b.info.state_index(&s.name).unwrap();
            assert!(
                (df[i] - db[j]).abs() <= 1e-12 * db[j].abs().max(1.0),
                "{}: {} vs {}",
                s.name,
                df[i],
                db[j]
            );
        }
    }
}

macro_rules! textbook_case {
    ($test:ident, $file:literal, $graph:expr) => {
        #[test]
        fn $test() {
            let s = valid(concat!("tests/textbook/", $file, ".bg"));
            same_dynamics(&s, &$graph);
            insta::assert_snapshot!(concat!("textbook_", $file), s.display());
        }
    };
}

textbook_case!(rlc_file, "rlc", textbook::rlc());
textbook_case!(
    mass_spring_damper_file,
    "mass_spring_damper",
    textbook::mass_spring_damper()
);
textbook_case!(lever_file, "lever", textbook::lever());
textbook_case!(dc_motor_file, "dc_motor", textbook::dc_motor());
textbook_case!(network_file, "network", textbook::network());
textbook_case!(quarter_car_file, "quarter_car", textbook::quarter_car());
textbook_case!(rr_loop_file, "rr_loop", textbook::rr_loop());

macro_rules! failing_case {
    ($test:ident, $file:literal, $expect:literal) => {
        #[test]
        fn $test() {
            let (s, text, graph, diags) = derive_file(concat!("tests/textbook/", $file, ".bg"));
            assert!(graph.is_some(), "{text}");
            assert!(s.is_none());
            assert_eq!(diags.len(), 1, "{text}");
            assert!(diags[0].message.contains($expect), "{text}");
            insta::assert_snapshot!(concat!("textbook_", $file), text);
        }
    };
}

failing_case!(rigid_lever_file, "rigid_lever", "derivative causality");
failing_case!(
    two_efforts_file,
    "two_efforts",
    "two efforts imposed on 0-junction `node`"
);
failing_case!(
    inverted_law_file,
    "inverted_law",
    "would have to be inverted"
);
failing_case!(
    nonlinear_loop_file,
    "nonlinear_loop",
    "algebraic loop that is not linear"
);

fn model_case(name: &str) {
    let s = valid(&format!("models/{name}.bg"));
    for seed in 0..3 {
        check_power_structure(&s, &[], seed);
    }
    insta::assert_snapshot!(format!("model_{name}"), s.display());
}

#[test]
fn model_rlc() {
    model_case("rlc");
}

#[test]
fn model_msd() {
    model_case("msd");
}

#[test]
fn model_quarter_car() {
    model_case("quarter_car");
}

#[test]
fn model_beam() {
    model_case("beam");
}

#[test]
fn model_truck() {
    model_case("truck");
}
