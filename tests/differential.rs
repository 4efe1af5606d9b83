//! Differential tests: generated code against the interpreter, the Jacobian against
//! central finite differences, and the power balance of random bond graphs.
//!
//! Every model compiled into `bgc-codegen-example` (the hand-built samples, every
//! `.bg` in `models/` and in `codegen/example/models/`, random bond graphs) is checked
//! at random states, times and parameters:
//! - generated `derivatives`, `instrumented` efforts and flows, `outputs`, `jacobian`,
//!   `stored_energy`, `prepare` and `initial_state` agree with the interpreter of the
//!   same system to 1e-12 relative;
//! - both give the same Jacobian pattern, and their compressed Jacobians (one
//!   `jacobian_times` pass per group of structurally orthogonal columns) equal the
//!   dense one to 1e-12;
//! - the exact Jacobian agrees with central differences of `derivatives` to 1e-6
//!   (relative to the row's largest entry);
//! - for random graphs (all I and C linear), `d/dt sum E = P_sources - P_R`, which is
//!   `0` for a graph without sources or resistors; fresh random graphs (proptest) go
//!   through the interpreter with the same checks;
//! - whole runs of the runtime's solver give the same trajectory and bond activity;
//! - the generated `models/msd.bg` agrees with the hand-written reference model;
//! - `bgc build` produces a simulator whose CSV equals `bgc simulate --interpret`'s.

use bgc_codegen_example::{random_graph, registry::ENTRIES, Entry, Source};
use bgc_lang::interpret::Interpreter;
use bgc_runtime::sparsity::CompressedJacobian;
use bgc_runtime::{ElementKind, Model};
use proptest::prelude::*;

/// splitmix64 for reproducible random points.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in `[lo, hi)`.
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn interpreter_for(entry: &Entry) -> Interpreter {
    let system = match entry.source {
        Source::Sample(name) => bgc_codegen::samples::all()
            .into_iter()
            .find(|s| s.info.name == name)
            .unwrap_or_else(|| panic!("no sample named {name}")),
        Source::File(path) | Source::Random { path, .. } => {
            bgc_codegen::compile_file(path.as_ref(), &[])
                .unwrap_or_else(|e| panic!("{}: {e}", entry.module))
        }
    };
    Interpreter::new(system)
}

/// Agreement to `rel` relative; NaN agrees only with NaN (both sides computed the
/// same undefined value).
fn close(a: f64, b: f64, rel: f64) -> bool {
    if a.is_nan() || b.is_nan() {
        return a.is_nan() && b.is_nan();
    }
    a == b || (a - b).abs() <= rel * a.abs().max(b.abs())
}

fn assert_all_close(what: &str, module: &str, a: &[f64], b: &[f64], rel: f64) {
    assert_eq!(a.len(), b.len(), "{module}: {what} lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            close(*x, *y, rel),
            "{module}: {what}[{i}]: generated {x} vs interpreter {y}"
        );
    }
}

/// A random point near the initial state: each state moved by up to `1 + |x0|`.
fn random_state(rng: &mut Rng, x0: &[f64]) -> Vec<f64> {
    x0.iter()
        .map(|&v| v + rng.range(-1.0, 1.0) * (1.0 + v.abs()) * 0.5)
        .collect()
}

/// Parameter overrides: about half the parameters scaled by a factor in [0.8, 1.25].
fn random_overrides(rng: &mut Rng, model: &dyn Model) -> Vec<Option<f64>> {
    model
        .info()
        .parameters
        .iter()
        .map(|p| (rng.next() < 0.5).then(|| p.default * rng.range(0.8, 1.25)))
        .collect()
}

fn compare(entry: &Entry, generated: &dyn Model, interp: &Interpreter, seed: u64) -> usize {
    let m = entry.module;
    assert_eq!(generated.info(), interp.info(), "{m}: metadata");
    let info = generated.info();
    let (n, nb, ny) = (info.states.len(), info.bonds.len(), info.outputs.len());
    let mut rng = Rng(seed);
    let mut fd_checked = 0;
    for round in 0..6 {
        let overrides = if round == 0 {
            vec![None; info.parameters.len()]
        } else {
            random_overrides(&mut rng, generated)
        };
        let k = generated.prepare(&overrides);
        assert_all_close("k", m, &k, &interp.prepare(&overrides), 1e-12);
        let (mut x0g, mut x0i) = (vec![0.0; n], vec![0.0; n]);
        generated.initial_state(&k, &mut x0g);
        interp.initial_state(&k, &mut x0i);
        assert_all_close("initial state", m, &x0g, &x0i, 1e-12);

        let x = if round == 0 {
            x0g.clone()
        } else {
            random_state(&mut rng, &x0g)
        };
        let t = if round == 0 {
            0.0
        } else {
            rng.range(0.0, 10.0)
        };

        let (mut dg, mut di) = (vec![0.0; n], vec![0.0; n]);
        generated.derivatives(t, &x, &k, &mut dg);
        interp.derivatives(t, &x, &k, &mut di);
        assert_all_close("derivatives", m, &dg, &di, 1e-12);

        let (mut eg, mut fg, mut ei, mut fi) =
            (vec![0.0; nb], vec![0.0; nb], vec![0.0; nb], vec![0.0; nb]);
        let mut dgi = vec![0.0; n];
        generated.instrumented(t, &x, &k, &mut dgi, &mut eg, &mut fg);
        interp.instrumented(t, &x, &k, &mut di, &mut ei, &mut fi);
        assert_all_close("instrumented derivatives", m, &dgi, &dg, 0.0);
        assert_all_close("efforts", m, &eg, &ei, 1e-12);
        assert_all_close("flows", m, &fg, &fi, 1e-12);

        let (mut yg, mut yi) = (vec![0.0; ny], vec![0.0; ny]);
        generated.outputs(t, &x, &k, &mut yg);
        interp.outputs(t, &x, &k, &mut yi);
        assert_all_close("outputs", m, &yg, &yi, 1e-12);

        let (mut jg, mut ji) = (vec![0.0; n * n], vec![0.0; n * n]);
        generated.jacobian(t, &x, &k, &mut jg);
        interp.jacobian(t, &x, &k, &mut ji);
        assert_all_close("jacobian", m, &jg, &ji, 1e-12);
        check_compressed(m, generated, interp, t, &x, &k, &jg, &mut rng);

        let (mut sg, mut si) = (vec![0.0; n], vec![0.0; n]);
        generated.stored_energy(&x, &k, &mut sg);
        interp.stored_energy(&x, &k, &mut si);
        assert_all_close("stored energy", m, &sg, &si, 1e-12);

        if dg.iter().chain(&jg).all(|v| v.is_finite()) {
            check_finite_differences(m, generated, t, &x, &k, &jg, &dg);
            fd_checked += 1;
        }
    }
    fd_checked
}

/// The sparse path against the dense Jacobian `dense` (the independent check): both
/// backends give the same structural pattern, `jacobian_times` equals the dense
/// product with a random vector, and the compressed Jacobian (one pass per group of
/// structurally orthogonal columns) equals the dense one, so the pattern misses no
/// entry and no group shares a row.
#[allow(clippy::too_many_arguments)]
fn check_compressed(
    m: &str,
    generated: &dyn Model,
    interp: &Interpreter,
    t: f64,
    x: &[f64],
    k: &[f64],
    dense: &[f64],
    rng: &mut Rng,
) {
    let n = x.len();
    let pg = generated.jacobian_pattern().expect("generated pattern");
    let pi = interp.jacobian_pattern().expect("interpreter pattern");
    assert_eq!(pg, pi, "{m}: jacobian pattern");
    assert!(pg.is_valid(n), "{m}: malformed pattern");
    let v: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
    let product: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|j| dense[i * n + j] * v[j]).sum())
        .collect();
    for (label, model) in [
        ("generated", generated),
        ("interpreter", interp as &dyn Model),
    ] {
        let mut jv = vec![0.0; n];
        model.jacobian_times(t, x, k, &v, &mut jv);
        for i in 0..n {
            let scale: f64 = (0..n).map(|j| (dense[i * n + j] * v[j]).abs()).sum();
            assert!(
                (jv[i] - product[i]).abs() <= 1e-12 * scale
                    || (jv[i].is_nan() && product[i].is_nan()),
                "{m}: {label} jacobian_times[{i}] {} vs dense {}",
                jv[i],
                product[i]
            );
        }
        let mut c = CompressedJacobian::for_model(model).expect("a pattern");
        assert!(c.groups.is_orthogonal(c.pattern.as_ref()), "{m}: groups");
        c.evaluate(model, t, x, k);
        let mut jc = vec![f64::NAN; n * n];
        c.write_dense(&mut jc);
        assert_all_close(
            &format!("{label} compressed jacobian"),
            m,
            &jc,
            dense,
            1e-12,
        );
    }
}

/// The Jacobian against central differences, entry by entry, to 1e-6 of the row's
/// scale (plus the round-off of the difference quotient). Where the forward and
/// backward differences disagree the point sits on a kink (`max`, `abs`, a contact
/// switching on): there the exact Jacobian must be one of the one-sided derivatives.
fn check_finite_differences(
    m: &str,
    model: &dyn Model,
    t: f64,
    x: &[f64],
    k: &[f64],
    jac: &[f64],
    f: &[f64],
) {
    let n = x.len();
    let (mut fwd, mut bwd) = (vec![0.0; n * n], vec![0.0; n * n]);
    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
    let mut hs = vec![0.0; n];
    for j in 0..n {
        let h = 1e-6 * x[j].abs().max(1e-2);
        hs[j] = h;
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += h;
        xm[j] -= h;
        model.derivatives(t, &xp, k, &mut fp);
        model.derivatives(t, &xm, k, &mut fm);
        for i in 0..n {
            fwd[i * n + j] = (fp[i] - f[i]) / h;
            bwd[i * n + j] = (f[i] - fm[i]) / h;
        }
    }
    for i in 0..n {
        // Compare in units of what one step changes, |J_ij| h_j, against the row's
        // largest such change.
        let scale = (0..n)
            .map(|j| jac[i * n + j].abs().max(fwd[i * n + j].abs()) * hs[j])
            .fold(0.0, f64::max);
        let roundoff = 1e-9 * f[i].abs().max(scale);
        for j in 0..n {
            let (exact, h) = (jac[i * n + j], hs[j]);
            let (a, b) = (fwd[i * n + j], bwd[i * n + j]);
            let central = 0.5 * (a + b);
            let kink = (a - b).abs() * h > 1e-3 * scale + roundoff;
            let ok = if kink {
                ((exact - a).abs() * h).min((exact - b).abs() * h) <= 1e-3 * scale + roundoff
            } else {
                (exact - central).abs() * h <= 1e-6 * scale + roundoff
            };
            assert!(
                ok,
                "{m}: d dx[{i}] / d x[{j}] at x = {x:?}: exact {exact} vs central difference \
                 {central} (forward {a}, backward {b}, row scale {scale:e})"
            );
        }
    }
}

/// `d/dt sum E` along the trajectory, the power from sources minus the power into
/// resistors, the largest bond power and the rounding error of the first, at one point.
fn power_balance(model: &dyn Model, t: f64, x: &[f64], k: &[f64]) -> (f64, f64, f64, f64) {
    let info = model.info();
    let (n, nb) = (info.states.len(), info.bonds.len());
    let (mut dx, mut e, mut f) = (vec![0.0; n], vec![0.0; nb], vec![0.0; nb]);
    model.instrumented(t, x, k, &mut dx, &mut e, &mut f);
    // Stored energy is quadratic in the state (linear I and C), so the central
    // difference along dx is exact up to rounding.
    let norm = dx.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-300);
    let h = 1e-3 / norm;
    let (mut ep, mut em) = (vec![0.0; n], vec![0.0; n]);
    let xp: Vec<f64> = x.iter().zip(&dx).map(|(a, d)| a + h * d).collect();
    let xm: Vec<f64> = x.iter().zip(&dx).map(|(a, d)| a - h * d).collect();
    model.stored_energy(&xp, k, &mut ep);
    model.stored_energy(&xm, k, &mut em);
    let de: f64 = ep.iter().zip(&em).map(|(a, b)| (a - b) / (2.0 * h)).sum();
    // The difference quotient's own rounding: a few ulp of the energies over 2h.
    let roundoff: f64 =
        ep.iter().chain(&em).map(|v| v.abs()).sum::<f64>() * 4.0 * f64::EPSILON / (2.0 * h);
    let (mut sources, mut dissipated, mut scale) = (0.0, 0.0, 0.0f64);
    for (b, bond) in info.bonds.iter().enumerate() {
        let p = e[b] * f[b];
        scale = scale.max(p.abs());
        let from = info.elements[bond.from].kind;
        let to = info.elements[bond.to].kind;
        if from.is_source() {
            sources += p;
        }
        if to.is_source() {
            sources -= p;
        }
        if to == ElementKind::R {
            dissipated += p;
        }
        if from == ElementKind::R {
            dissipated -= p;
        }
    }
    (de, sources - dissipated, scale, roundoff)
}

fn check_power_balance(label: &str, model: &dyn Model, spec: &random_graph::Spec, seed: u64) {
    let info = model.info();
    let n = info.states.len();
    let mut rng = Rng(seed ^ 0xABCD);
    for _ in 0..5 {
        let overrides = random_overrides(&mut rng, model);
        let k = model.prepare(&overrides);
        let mut x0 = vec![0.0; n];
        model.initial_state(&k, &mut x0);
        let x = random_state(&mut rng, &x0);
        let t = rng.range(0.0, 10.0);
        let (de, net, scale, roundoff) = power_balance(model, t, &x, &k);
        let tol = 1e-9 * scale + roundoff;
        assert!(
            (de - net).abs() <= tol,
            "{label}: d/dt E = {de} but sources - dissipation = {net} (bond power scale {scale})\n{}",
            spec.source
        );
        if !spec.lossy && !spec.sourced {
            assert!(
                de.abs() <= tol,
                "{label}: conservative graph gains energy {de}"
            );
        }
    }
}

#[test]
fn generated_code_agrees_with_the_interpreter() {
    assert!(ENTRIES.len() >= 3, "the registry lists every model");
    let mut failures = Vec::new();
    let mut fd_points = 0;
    for (i, entry) in ENTRIES.iter().enumerate() {
        match entry.model {
            Ok(model) => {
                let interp = interpreter_for(entry);
                fd_points += compare(entry, model, &interp, 1000 + i as u64);
            }
            Err(msg) => failures.push(format!("{}: {msg}", entry.module)),
        }
    }
    assert!(
        failures.is_empty(),
        "models the front end rejected:\n{}",
        failures.join("\n")
    );
    assert!(
        fd_points >= ENTRIES.len(),
        "finite-difference checks ran at {fd_points} points"
    );
}

#[test]
fn every_model_file_is_in_the_registry() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/models");
    let mut expected: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "bg"))
        .map(|p| p.canonicalize().unwrap().display().to_string())
        .collect();
    expected.sort();
    for path in expected {
        assert!(
            ENTRIES
                .iter()
                .any(|e| matches!(e.source, Source::File(p) if p == path)),
            "{path} is not compiled into the registry"
        );
    }
}

#[test]
fn compiled_random_graphs_balance_power() {
    let mut checked = 0;
    for entry in ENTRIES {
        if let (Source::Random { seed, .. }, Ok(model)) = (entry.source, entry.model) {
            let spec = random_graph::graph(seed);
            check_power_balance(entry.module, model, &spec, seed);
            checked += 1;
        }
    }
    assert!(checked >= 20, "only {checked} random graphs were compiled");
}

#[test]
fn hand_written_msd_sample_matches_closed_form() {
    // The sample's documented equations, independently of both evaluators.
    let entry = ENTRIES
        .iter()
        .find(|e| e.source == Source::Sample("msd"))
        .expect("msd sample");
    let model = entry.model.unwrap();
    let k = model.prepare(&[None, Some(40.0), None, None]);
    let (m, ks, c, f) = (2.0, 40.0, 0.3, 2.0 * 9.81);
    let x = [0.7, -0.2];
    let mut dx = [0.0; 2];
    model.derivatives(0.0, &x, &k, &mut dx);
    assert!((dx[0] - (f - ks * x[1] - c * x[0] / m)).abs() < 1e-12);
    assert!((dx[1] - x[0] / m).abs() < 1e-15);
    let mut jac = [0.0; 4];
    model.jacobian(0.0, &x, &k, &mut jac);
    let expect = [-c / m, -ks, 1.0 / m, 0.0];
    for (a, b) in jac.iter().zip(expect) {
        assert!((a - b).abs() < 1e-14, "{jac:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 48,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Fresh random graphs through the interpreter alone: the power balance, and the
    /// Jacobian against central differences.
    #[test]
    fn random_graphs_through_the_interpreter(seed in 1000u64..1_000_000) {
        let spec = random_graph::graph(seed);
        let dir = std::env::temp_dir().join(format!("bgc-differential-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("random_{seed}.bg"));
        std::fs::write(&path, &spec.source).unwrap();
        let system = bgc_codegen::compile_file(&path, &[]);
        let _ = std::fs::remove_file(&path);
        let system = system.map_err(|e| TestCaseError::fail(format!("{e}\n{}", spec.source)))?;
        let interp = Interpreter::new(system);
        check_power_balance(&format!("seed {seed}"), &interp, &spec, seed);
        let n = interp.info().states.len();
        let k = interp.prepare(&[]);
        let mut x = vec![0.0; n];
        interp.initial_state(&k, &mut x);
        let mut rng = Rng(seed);
        let x = random_state(&mut rng, &x);
        let (mut jac, mut f) = (vec![0.0; n * n], vec![0.0; n]);
        interp.jacobian(0.7, &x, &k, &mut jac);
        interp.derivatives(0.7, &x, &k, &mut f);
        check_finite_differences(&format!("seed {seed}"), &interp, 0.7, &x, &k, &jac, &f);
    }
}

/// The generated model of `models/msd.bg` against the hand-written one
/// (`bgc_reference_models::msd`), written from the textbook equations: same names,
/// same derivatives, bond values, outputs, Jacobian and energies.
#[test]
fn generated_msd_agrees_with_the_hand_written_one() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/models/msd.bg");
    let path = std::path::Path::new(path).canonicalize().unwrap();
    let path = path.display().to_string();
    let gen = ENTRIES
        .iter()
        .find_map(|e| match (e.source, e.model) {
            (Source::File(p), Ok(m)) if p == path => Some(m),
            _ => None,
        })
        .expect("models/msd.bg is compiled");
    let hand = &bgc_reference_models::msd::MODEL;
    let (gi, hi) = (gen.info(), hand.info());
    let names = |v: Vec<&str>| v.join(",");
    assert_eq!(
        names(gi.states.iter().map(|s| s.name.as_str()).collect()),
        names(hi.states.iter().map(|s| s.name.as_str()).collect())
    );
    assert_eq!(gi.parameters, hi.parameters);
    assert_eq!(gi.outputs, hi.outputs);
    assert_eq!(gi.bonds, hi.bonds);
    let mut rng = Rng(7);
    for _ in 0..20 {
        let overrides = random_overrides(&mut rng, hand);
        let (kg, kh) = (gen.prepare(&overrides), hand.prepare(&overrides));
        assert_eq!(kg[..4], kh[..4]);
        let x = [rng.range(-2.0, 2.0), rng.range(-0.1, 0.1)];
        let t = rng.range(0.0, 5.0);
        let (m, ks, c, f) = (kh[0], kh[1], kh[2], kh[3]);
        // What rounding may differ by: the size of the terms that are summed.
        let scale = f.abs() + (ks * x[1]).abs() + (c * x[0] / m).abs();
        let (mut dg, mut dh) = ([0.0; 2], [0.0; 2]);
        let (mut eg, mut fg, mut eh, mut fh) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
        gen.instrumented(t, &x, &kg, &mut dg, &mut eg, &mut fg);
        hand.instrumented(t, &x, &kh, &mut dh, &mut eh, &mut fh);
        for i in 0..2 {
            assert!(
                (dg[i] - dh[i]).abs() <= 1e-13 * scale,
                "dx[{i}]: {dg:?} vs {dh:?}"
            );
        }
        for b in 0..4 {
            assert!(
                (eg[b] - eh[b]).abs() <= 1e-13 * scale,
                "effort {b}: {eg:?} vs {eh:?}"
            );
            assert!((fg[b] - fh[b]).abs() <= 1e-13 * fh[b].abs(), "flow {b}");
        }
        let (mut yg, mut yh) = ([0.0; 3], [0.0; 3]);
        gen.outputs(t, &x, &kg, &mut yg);
        hand.outputs(t, &x, &kh, &mut yh);
        assert_all_close("outputs", "msd", &yg, &yh, 1e-13);
        let (mut jg, mut jh) = ([0.0; 4], [0.0; 4]);
        gen.jacobian(t, &x, &kg, &mut jg);
        hand.jacobian(t, &x, &kh, &mut jh);
        assert_all_close("jacobian", "msd", &jg, &jh, 1e-13);
        let (mut sg, mut sh) = ([0.0; 2], [0.0; 2]);
        gen.stored_energy(&x, &kg, &mut sg);
        hand.stored_energy(&x, &kh, &mut sh);
        assert_all_close("stored energy", "msd", &sg, &sh, 1e-13);
    }
}

/// `bgc build` makes a crate whose compiled simulator writes the same CSV as the
/// interpreter (`bgc simulate --interpret`), byte for byte.
#[test]
fn built_simulator_writes_what_the_interpreter_writes() {
    let bgc = env!("CARGO_BIN_EXE_bgc");
    let model = concat!(env!("CARGO_MANIFEST_DIR"), "/models/msd.bg");
    let dir = std::env::temp_dir().join(format!("bgc-build-test-{}", std::process::id()));
    let built = std::process::Command::new(bgc)
        .args(["build", model, "-o"])
        .arg(&dir)
        .output()
        .expect("bgc runs");
    assert!(
        built.status.success(),
        "bgc build failed:\n{}",
        String::from_utf8_lossy(&built.stderr)
    );
    let bin = String::from_utf8(built.stdout).unwrap().trim().to_string();
    assert!(std::path::Path::new(&bin).is_file(), "no binary at {bin}");
    for f in ["Cargo.toml", "src/main.rs", "src/model.rs"] {
        assert!(dir.join(f).is_file(), "{f} missing from the crate");
    }
    let flags = [
        "--t-end", "2", "--dt", "0.1", "--set", "k=150", "--rtol", "1e-8",
    ];
    let compiled = std::process::Command::new(&bin)
        .arg("simulate")
        .args(flags)
        .output()
        .unwrap();
    let interpreted = std::process::Command::new(bgc)
        .args(["simulate", model, "--interpret"])
        .args(flags)
        .output()
        .unwrap();
    assert!(compiled.status.success() && interpreted.status.success());
    let (a, b) = (
        String::from_utf8(compiled.stdout).unwrap(),
        String::from_utf8(interpreted.stdout).unwrap(),
    );
    assert_eq!(a.lines().count(), 22, "{a}");
    assert_eq!(a, b);
    // `bgc simulate` without --interpret reuses the cached simulator and agrees too.
    let cached = std::process::Command::new(bgc)
        .args(["simulate", model])
        .args(flags)
        .output()
        .unwrap();
    assert!(
        cached.status.success(),
        "{}",
        String::from_utf8_lossy(&cached.stderr)
    );
    assert_eq!(String::from_utf8(cached.stdout).unwrap(), a);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Whole runs: the runtime's BDF solver (which uses the Jacobian) integrates the
/// generated model and the interpreter to the same trajectory and the same bond
/// activity, for every model of the registry.
#[test]
fn generated_and_interpreted_runs_agree() {
    use bgc_runtime::solve::{simulate, Output, SolveOptions};
    let options = SolveOptions {
        t_end: 0.2,
        output: Output::Grid(0.02),
        ..SolveOptions::default()
    };
    let mut runs = 0;
    for entry in ENTRIES {
        let Ok(generated) = entry.model else { continue };
        if generated.info().states.is_empty() {
            continue;
        }
        let interp = interpreter_for(entry);
        let k = generated.prepare(&[]);
        let a = simulate(generated, &k, &options).expect("the run starts");
        let b = simulate(&interp, &k, &options).expect("the run starts");
        let m = entry.module;
        assert_eq!(a.times, b.times, "{m}: output times");
        assert_eq!(a.failure, b.failure, "{m}: failure");
        for (i, (xa, xb)) in a.states.iter().zip(&b.states).enumerate() {
            assert_all_close(&format!("states at sample {i}"), m, xa, xb, 1e-9);
        }
        for (ya, yb) in a.outputs.iter().zip(&b.outputs) {
            assert_all_close("outputs", m, ya, yb, 1e-9);
        }
        let (ma, mb) = (&a.measurement, &b.measurement);
        assert_all_close("activity", m, &ma.activity, &mb.activity, 1e-9);
        assert_all_close("work", m, &ma.work, &mb.work, 1e-9);
        assert_eq!(a.stats.steps, b.stats.steps, "{m}: accepted steps");
        runs += 1;
    }
    assert!(runs >= 20, "only {runs} models were run");
}

/// The implicit methods give the same run with dense and with sparse linear algebra
/// (the same Jacobian, a different LU: the trajectories agree to the Newton
/// tolerance, far inside the error control's).
#[test]
fn sparse_and_dense_linear_algebra_give_the_same_run() {
    use bgc_runtime::solve::{simulate_with, LinearAlgebra, Method, Output, SolveOptions};
    let mut runs = 0;
    for method in [Method::Bdf, Method::Esdirk34] {
        let options = SolveOptions {
            method,
            t_end: 0.2,
            output: Output::Grid(0.02),
            ..SolveOptions::default()
        };
        for entry in ENTRIES {
            let Ok(generated) = entry.model else { continue };
            if generated.info().states.is_empty() {
                continue;
            }
            let m = entry.module;
            let k = generated.prepare(&[]);
            let dense = simulate_with(generated, &k, &options, Some(LinearAlgebra::Dense))
                .expect("the run starts");
            let sparse = simulate_with(generated, &k, &options, Some(LinearAlgebra::Sparse))
                .expect("the run starts");
            assert_eq!(dense.times, sparse.times, "{m}: output times");
            assert_eq!(
                dense.failure.is_some(),
                sparse.failure.is_some(),
                "{m}: failure"
            );
            let n = generated.info().states.len();
            let scale: Vec<f64> = (0..n)
                .map(|i| dense.states.iter().map(|x| x[i].abs()).fold(1e-3, f64::max))
                .collect();
            for (xd, xs) in dense.states.iter().zip(&sparse.states) {
                for i in 0..n {
                    assert!(
                        (xd[i] - xs[i]).abs() <= 1e-4 * scale[i],
                        "{m} ({}): state {i}: dense {} vs sparse {}",
                        method.name(),
                        xd[i],
                        xs[i]
                    );
                }
            }
            runs += 1;
        }
    }
    assert!(runs >= 40, "only {runs} runs");
}
