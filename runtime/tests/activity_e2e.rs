//! End to end: a hand-written model of two oscillators coupled by a spring, simulated
//! by `bgc_runtime::solve`, analysed by `bgc_runtime::activity`.
//!
//! ```text
//!            m1          c: kc          m2
//!   k1 -- 1 v1 --> 0 c --> 1 v2 -- k2
//!                  |
//!                  kc
//! ```
//! Big system `v1` (mass `M`, spring `K1`), small system `v2` (mass `m`, spring `K2`),
//! coupled by the spring `kc` on the 0-junction `c`. Released from `q1 = 1` with the
//! small system in static equilibrium for that position.

use bgc_runtime::activity::{analyze, AnalysisOptions, Replacement, Role, SourceKind};
use bgc_runtime::solve::{simulate, Method, Output, SolveOptions};
use bgc_runtime::{
    BondInfo, ElementInfo, ElementKind, Model, ModelInfo, ParameterInfo, StateInfo, StateKind,
};

struct Coupled {
    info: ModelInfo,
}

// Parameter order in `k`.
const M: usize = 0;
const K1: usize = 1;
const KC: usize = 2;
const MS: usize = 3;
const K2: usize = 4;

impl Coupled {
    fn new(m: f64, k1: f64, kc: f64, ms: f64, k2: f64) -> Self {
        use ElementKind::*;
        let elements = [
            ("v1", One),
            ("m1", I),
            ("k1", C),
            ("c", Zero),
            ("kc", C),
            ("v2", One),
            ("m2", I),
            ("k2", C),
        ];
        let bonds = [
            ("v1->m1", 0, 1),
            ("v1->k1", 0, 2),
            ("v1->c", 0, 3),
            ("c->kc", 3, 4),
            ("c->v2", 3, 5),
            ("v2->m2", 5, 6),
            ("v2->k2", 5, 7),
        ];
        let mut els: Vec<ElementInfo> = elements
            .iter()
            .map(|&(name, kind)| ElementInfo {
                name: name.into(),
                kind,
                bonds: vec![],
                modulated_by: vec![],
            })
            .collect();
        for (b, &(_, from, to)) in bonds.iter().enumerate() {
            els[from].bonds.push(b);
            els[to].bonds.push(b);
        }
        let states = [
            ("m1.p", StateKind::Momentum, 1),
            ("k1.q", StateKind::Displacement, 2),
            ("kc.q", StateKind::Displacement, 4),
            ("m2.p", StateKind::Momentum, 6),
            ("k2.q", StateKind::Displacement, 7),
        ];
        let params = [("M", m), ("K1", k1), ("Kc", kc), ("m", ms), ("K2", k2)];
        Coupled {
            info: ModelInfo {
                name: "coupled".into(),
                initial_condition: bgc_runtime::InitialCondition::Given,
                units: Default::default(),
                states: states
                    .iter()
                    .map(|&(name, kind, e)| StateInfo {
                        name: name.into(),
                        kind,
                        element: Some(e),
                    })
                    .collect(),
                parameters: params
                    .iter()
                    .map(|&(name, default)| ParameterInfo {
                        name: name.into(),
                        default,
                        unit: None,
                    })
                    .collect(),
                elements: els,
                bonds: bonds
                    .iter()
                    .map(|&(name, from, to)| BondInfo {
                        name: name.into(),
                        from,
                        to,
                    })
                    .collect(),
                groups: vec![],
                outputs: vec![],
            },
        }
    }
}

impl Model for Coupled {
    fn info(&self) -> &ModelInfo {
        &self.info
    }
    fn prepare(&self, overrides: &[Option<f64>]) -> Vec<f64> {
        self.info
            .parameters
            .iter()
            .enumerate()
            .map(|(i, p)| overrides.get(i).copied().flatten().unwrap_or(p.default))
            .collect()
    }
    fn initial_state(&self, k: &[f64], x0: &mut [f64]) {
        // q1 = 1; the small system at rest in equilibrium: kc.q = K2/(Kc+K2),
        // k2.q = Kc/(Kc+K2), so that Kc kc.q = K2 k2.q and x2 = k2.q.
        let s = k[KC] + k[K2];
        x0.copy_from_slice(&[0.0, 1.0, k[K2] / s, 0.0, k[KC] / s]);
    }
    fn derivatives(&self, t: f64, x: &[f64], k: &[f64], dx: &mut [f64]) {
        let (mut e, mut f) = ([0.0; 7], [0.0; 7]);
        self.instrumented(t, x, k, dx, &mut e, &mut f);
    }
    fn instrumented(
        &self,
        _t: f64,
        x: &[f64],
        k: &[f64],
        dx: &mut [f64],
        effort: &mut [f64],
        flow: &mut [f64],
    ) {
        let v1 = x[0] / k[M];
        let v2 = x[3] / k[MS];
        let e1 = k[K1] * x[1];
        let ec = k[KC] * x[2];
        let e2 = k[K2] * x[4];
        // 1-junction v1: every bond leaves it, e_m1 + e_k1 + e_c = 0. 0-junction c:
        // v1 = f_kc + v2. 1-junction v2: e_c = e_m2 + e_k2.
        let dp1 = -e1 - ec;
        let dp2 = ec - e2;
        dx.copy_from_slice(&[dp1, v1, v1 - v2, dp2, v2]);
        effort.copy_from_slice(&[dp1, e1, ec, ec, ec, dp2, e2]);
        flow.copy_from_slice(&[v1, v1, v1, v1 - v2, v2, v2, v2]);
    }
    fn outputs(&self, _t: f64, _x: &[f64], _k: &[f64], _y: &mut [f64]) {}
    fn jacobian(&self, _t: f64, _x: &[f64], k: &[f64], jac: &mut [f64]) {
        let (im, ims) = (1.0 / k[M], 1.0 / k[MS]);
        #[rustfmt::skip]
        let j = [
            0.0, -k[K1], -k[KC], 0.0, 0.0,
            im,  0.0,    0.0,    0.0, 0.0,
            im,  0.0,    0.0,   -ims, 0.0,
            0.0, 0.0,    k[KC],  0.0, -k[K2],
            0.0, 0.0,    0.0,    ims, 0.0,
        ];
        jac.copy_from_slice(&j);
    }
    fn stored_energy(&self, x: &[f64], k: &[f64], energy: &mut [f64]) {
        energy.copy_from_slice(&[
            x[0] * x[0] / (2.0 * k[M]),
            k[K1] * x[1] * x[1] / 2.0,
            k[KC] * x[2] * x[2] / 2.0,
            x[3] * x[3] / (2.0 * k[MS]),
            k[K2] * x[4] * x[4] / 2.0,
        ]);
    }
}

fn analyse(model: &Coupled) -> bgc_runtime::activity::ActivityReport {
    let k = model.prepare(&[]);
    let options = SolveOptions {
        method: Method::Tsit45,
        rtol: 1e-9,
        atol: 1e-12,
        t_end: 20.0,
        output: Output::Grid(0.5),
        ..SolveOptions::default()
    };
    let sim = simulate(model, &k, &options).expect("valid options");
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    let r = analyze(&model.info, &sim.measurement, &AnalysisOptions::default());
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    r
}

/// Power balance of a lossless, source-free model: every work integral agrees with the
/// closed-form energy change of its element, and the balance closes.
fn assert_lossless_balance(r: &bgc_runtime::activity::ActivityReport) {
    let p = &r.power;
    assert!(p.sources.is_empty() && p.dissipators.is_empty());
    let energy_scale = p
        .storage
        .iter()
        .map(|s| s.work_in.abs())
        .fold(0.0, f64::max);
    assert!(energy_scale > 0.1, "{p:?}");
    for s in &p.storage {
        let err = s.integration_error.expect("closed forms are known");
        assert!(err.abs() < 1e-6 * energy_scale, "{}: {err:e}", s.element);
    }
    assert!(p.relative_residual.abs() < 1e-7, "{p:?}");
    assert!(p.residual_closed_form.abs() < 1e-6 * energy_scale, "{p:?}");
}

#[test]
fn weakly_coupled_big_oscillator_drives_the_small_one() {
    // Coupling force ~ Kc K2/(Kc+K2) x1 = 0.5 x1 against the big spring's 100 x1: the
    // bond v1 -> c has RA ~ 0.5/100.5 at v1. At c its three bonds carry comparable
    // power; at v2 the small mass (natural frequency sqrt(10) against the forcing ~1)
    // carries ~1/10 of the spring's.
    let (m, k1, kc, ms, k2) = (100.0, 100.0, 1.0, 0.2, 1.0);
    let model = Coupled::new(m, k1, kc, ms, k2);
    let r = analyse(&model);
    // Closed form: the big mass oscillates at w^2 = (K1 + k)/M, loaded by the small
    // system's dynamic stiffness k = Kc (K2 - m w^2) / (Kc + K2 - m w^2). The coupling
    // force is then k x1, the big spring's K1 x1 and the mass's (K1 + k) x1, all in
    // phase with the same velocity, so RA(v1->c) = k / (K1 + k) and RA(v1->k1) =
    // K1 / (K1 + k) at v1. (The small system's free oscillation, excited because it
    // starts in static rather than dynamic equilibrium, perturbs this by about 1%.)
    let mut k = kc * k2 / (kc + k2);
    for _ in 0..50 {
        let w2 = (k1 + k) / m;
        k = kc * (k2 - ms * w2) / (kc + k2 - ms * w2);
    }
    let v1 = r.junctions.iter().find(|j| j.junction == "v1").unwrap();
    let ra = |bond: &str| v1.bonds.iter().find(|b| b.bond == bond).unwrap().ra;
    let want = k / (k1 + k);
    assert!(
        (ra("v1->c") / want - 1.0).abs() < 0.03,
        "RA of v1->c at v1: {} against {want}",
        ra("v1->c")
    );
    assert!((ra("v1->k1") - k1 / (k1 + k)).abs() < 1e-3);

    assert_eq!(r.conditioned.len(), 1, "{:#?}", r.conditioned);
    let c = &r.conditioned[0];
    assert_eq!(c.bonds, vec!["v1->c"]);
    match &c.replacement {
        Replacement::ModulatedSource {
            source,
            value,
            attached_to,
            ..
        } => {
            assert_eq!(*source, SourceKind::MSf);
            assert_eq!(value, "v1.f");
            assert_eq!(attached_to, "c");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(r.partitions.len(), 2);
    let big = r
        .partitions
        .iter()
        .find(|p| p.elements.contains(&"m1".into()))
        .unwrap();
    let small = r
        .partitions
        .iter()
        .find(|p| p.elements.contains(&"m2".into()))
        .unwrap();
    assert_eq!(big.elements, vec!["v1", "m1", "k1"]);
    assert_eq!(big.role, Role::Driving);
    assert_eq!(small.role, Role::Driven);
    assert_eq!(small.incoming.len(), 1);
    assert_eq!(small.incoming[0].carries, "v1.f");
    assert_lossless_balance(&r);
}

#[test]
fn strongly_coupled_oscillators_stay_one_partition() {
    // Equal masses and springs: energy beats between the two, every bond is active.
    let model = Coupled::new(1.0, 1.0, 1.0, 1.0, 1.0);
    let r = analyse(&model);
    assert!(r.conditioned.is_empty(), "{:#?}", r.conditioned);
    assert_eq!(r.partitions.len(), 1);
    assert_eq!(r.partitions[0].role, Role::Isolated);
    assert_lossless_balance(&r);
}
