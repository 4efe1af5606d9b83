//! Hand-written models with closed-form solutions, for the solver and equilibrium tests.
//!
//! Each model is a small bond graph written out by hand: the state equations, the effort
//! and flow of every bond, the exact Jacobian and the stored energies.
#![allow(dead_code)]

use bgc_runtime::{
    BondInfo, ElementInfo, ElementKind, Model, ModelInfo, ParameterInfo, StateInfo, StateKind,
};

type Eval = fn(f64, &[f64], &[f64], &mut [f64], &mut [f64], &mut [f64]);
type Jac = fn(f64, &[f64], &[f64], &mut [f64]);
type Init = fn(&[f64], &mut [f64]);
type Energy = fn(&[f64], &[f64], &mut [f64]);

pub struct TestModel {
    pub info: ModelInfo,
    pub eval: Eval,
    pub jac: Jac,
    pub init: Init,
    pub energy: Energy,
}

const MAX_BONDS: usize = 16;

impl Model for TestModel {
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
        (self.init)(k, x0)
    }
    fn derivatives(&self, t: f64, x: &[f64], k: &[f64], dx: &mut [f64]) {
        let nb = self.info.bonds.len();
        let mut e = [0.0; MAX_BONDS];
        let mut f = [0.0; MAX_BONDS];
        (self.eval)(t, x, k, dx, &mut e[..nb], &mut f[..nb])
    }
    fn instrumented(
        &self,
        t: f64,
        x: &[f64],
        k: &[f64],
        dx: &mut [f64],
        effort: &mut [f64],
        flow: &mut [f64],
    ) {
        (self.eval)(t, x, k, dx, effort, flow)
    }
    fn outputs(&self, _t: f64, x: &[f64], _k: &[f64], y: &mut [f64]) {
        // Every test model outputs the sum of its states (a check that outputs are
        // evaluated at the sample's own state).
        if let Some(y0) = y.first_mut() {
            *y0 = x.iter().sum();
        }
    }
    fn jacobian(&self, t: f64, x: &[f64], k: &[f64], jac: &mut [f64]) {
        (self.jac)(t, x, k, jac)
    }
    fn stored_energy(&self, x: &[f64], k: &[f64], energy: &mut [f64]) {
        (self.energy)(x, k, energy)
    }
}

pub struct Spec<'a> {
    pub name: &'a str,
    pub states: &'a [(&'a str, StateKind, Option<usize>)],
    pub parameters: &'a [(&'a str, f64)],
    pub elements: &'a [(&'a str, ElementKind)],
    pub bonds: &'a [(&'a str, usize, usize)],
}

pub fn info(s: Spec) -> ModelInfo {
    let mut elements: Vec<ElementInfo> = s
        .elements
        .iter()
        .map(|(name, kind)| ElementInfo {
            name: name.to_string(),
            kind: *kind,
            bonds: vec![],
            modulated_by: vec![],
        })
        .collect();
    for (b, (_, from, to)) in s.bonds.iter().enumerate() {
        elements[*from].bonds.push(b);
        elements[*to].bonds.push(b);
    }
    ModelInfo {
        name: s.name.into(),
        initial_condition: bgc_runtime::InitialCondition::Given,
        units: Default::default(),
        states: s
            .states
            .iter()
            .map(|(name, kind, element)| StateInfo {
                name: name.to_string(),
                kind: *kind,
                element: *element,
            })
            .collect(),
        parameters: s
            .parameters
            .iter()
            .map(|(name, default)| ParameterInfo {
                name: name.to_string(),
                default: *default,
                unit: None,
            })
            .collect(),
        elements,
        bonds: s
            .bonds
            .iter()
            .map(|(name, from, to)| BondInfo {
                name: name.to_string(),
                from: *from,
                to: *to,
            })
            .collect(),
        groups: vec![],
        outputs: vec!["sum".into()],
    }
}

fn no_energy(_x: &[f64], _k: &[f64], e: &mut [f64]) {
    e.fill(f64::NAN);
}

/// Mass `m` and spring `C` on a 1-junction, released from `q = Q` at rest (parameters
/// `m, C, Q`). States `mass.p`, `spring.q`. Bonds `j->mass`, `j->spring`.
/// `q = Q cos(w t)`, `p = -m w Q sin(w t)`, `w = 1/sqrt(m C)`.
pub fn oscillator(m: f64, c: f64, q: f64) -> TestModel {
    TestModel {
        info: info(Spec {
            name: "oscillator",
            states: &[
                ("mass.p", StateKind::Momentum, Some(1)),
                ("spring.q", StateKind::Displacement, Some(2)),
            ],
            parameters: &[("m", m), ("C", c), ("Q", q)],
            elements: &[
                ("j", ElementKind::One),
                ("mass", ElementKind::I),
                ("spring", ElementKind::C),
            ],
            bonds: &[("j->mass", 0, 1), ("j->spring", 0, 2)],
        }),
        eval: |_t, x, k, dx, e, f| {
            let v = x[0] / k[0];
            let es = x[1] / k[1];
            e[0] = -es;
            f[0] = v;
            e[1] = es;
            f[1] = v;
            dx[0] = -es;
            dx[1] = v;
        },
        jac: |_t, _x, k, j| {
            j.copy_from_slice(&[0.0, -1.0 / k[1], 1.0 / k[0], 0.0]);
        },
        init: |k, x0| {
            x0[0] = 0.0;
            x0[1] = k[2];
        },
        energy: |x, k, en| {
            en[0] = x[0] * x[0] / (2.0 * k[0]);
            en[1] = x[1] * x[1] / (2.0 * k[1]);
        },
    }
}

/// The oscillator with a damper `r` on the same junction (parameters `m, C, r, Q`);
/// bond `j->damper` is the third.
pub fn damped(m: f64, c: f64, r: f64, q: f64) -> TestModel {
    TestModel {
        info: info(Spec {
            name: "damped",
            states: &[
                ("mass.p", StateKind::Momentum, Some(1)),
                ("spring.q", StateKind::Displacement, Some(2)),
            ],
            parameters: &[("m", m), ("C", c), ("r", r), ("Q", q)],
            elements: &[
                ("j", ElementKind::One),
                ("mass", ElementKind::I),
                ("spring", ElementKind::C),
                ("damper", ElementKind::R),
            ],
            bonds: &[("j->mass", 0, 1), ("j->spring", 0, 2), ("j->damper", 0, 3)],
        }),
        eval: |_t, x, k, dx, e, f| {
            let v = x[0] / k[0];
            let es = x[1] / k[1];
            let ed = k[2] * v;
            e[0] = -es - ed;
            e[1] = es;
            e[2] = ed;
            f[..3].fill(v);
            dx[0] = -es - ed;
            dx[1] = v;
        },
        jac: |_t, _x, k, j| {
            j.copy_from_slice(&[-k[2] / k[0], -1.0 / k[1], 1.0 / k[0], 0.0]);
        },
        init: |k, x0| {
            x0[0] = 0.0;
            x0[1] = k[3];
        },
        energy: |x, k, en| {
            en[0] = x[0] * x[0] / (2.0 * k[0]);
            en[1] = x[1] * x[1] / (2.0 * k[1]);
        },
    }
}

/// Mass and spring driven from rest by `Se force = F0 sin(W t)` (parameters
/// `m, C, F0, W`): lossless, so the source's work is the change of stored energy.
/// Bonds `force->j`, `j->mass`, `j->spring`.
pub fn driven(m: f64, c: f64, f0: f64, w: f64) -> TestModel {
    TestModel {
        info: info(Spec {
            name: "driven",
            states: &[
                ("mass.p", StateKind::Momentum, Some(2)),
                ("spring.q", StateKind::Displacement, Some(3)),
            ],
            parameters: &[("m", m), ("C", c), ("F0", f0), ("W", w)],
            elements: &[
                ("force", ElementKind::Se),
                ("j", ElementKind::One),
                ("mass", ElementKind::I),
                ("spring", ElementKind::C),
            ],
            bonds: &[("force->j", 0, 1), ("j->mass", 1, 2), ("j->spring", 1, 3)],
        }),
        eval: |t, x, k, dx, e, f| {
            let v = x[0] / k[0];
            let es = x[1] / k[1];
            let force = k[2] * (k[3] * t).sin();
            e[0] = force;
            e[1] = force - es;
            e[2] = es;
            f[..3].fill(v);
            dx[0] = force - es;
            dx[1] = v;
        },
        jac: |_t, _x, k, j| {
            j.copy_from_slice(&[0.0, -1.0 / k[1], 1.0 / k[0], 0.0]);
        },
        init: |_k, x0| x0.fill(0.0),
        energy: |x, k, en| {
            en[0] = x[0] * x[0] / (2.0 * k[0]);
            en[1] = x[1] * x[1] / (2.0 * k[1]);
        },
    }
}

/// `x' = A x` with `A = S diag(-1, -L) S^-1`, `S = [[1, 1], [1, -1]]` (parameter `L`),
/// from `x = (1, 0)`: `x = (e^-t + e^-Lt, e^-t - e^-Lt) / 2`. No bonds.
pub fn stiff(lambda: f64) -> TestModel {
    TestModel {
        info: info(Spec {
            name: "stiff",
            states: &[
                ("a", StateKind::Integral, None),
                ("b", StateKind::Integral, None),
            ],
            parameters: &[("L", lambda)],
            elements: &[],
            bonds: &[],
        }),
        eval: |_t, x, k, dx, _e, _f| {
            let (s, d) = (-1.0 - k[0], -1.0 + k[0]);
            dx[0] = 0.5 * (s * x[0] + d * x[1]);
            dx[1] = 0.5 * (d * x[0] + s * x[1]);
        },
        jac: |_t, _x, k, j| {
            let (s, d) = (-1.0 - k[0], -1.0 + k[0]);
            j.copy_from_slice(&[0.5 * s, 0.5 * d, 0.5 * d, 0.5 * s]);
        },
        init: |_k, x0| {
            x0[0] = 1.0;
            x0[1] = 0.0;
        },
        energy: no_energy,
    }
}

/// `calm' = -calm` and `x' = x^2`, both from 1: `x = 1 / (1 - t)` is infinite at
/// `t = 1` while `calm = e^-t` is harmless. No bonds.
pub fn blowup() -> TestModel {
    TestModel {
        info: info(Spec {
            name: "blowup",
            states: &[
                ("calm", StateKind::Integral, None),
                ("x", StateKind::Integral, None),
            ],
            parameters: &[],
            elements: &[],
            bonds: &[],
        }),
        eval: |_t, x, _k, dx, _e, _f| {
            dx[0] = -x[0];
            dx[1] = x[1] * x[1];
        },
        jac: |_t, x, _k, j| j.copy_from_slice(&[-1.0, 0.0, 0.0, 2.0 * x[1]]),
        init: |_k, x0| x0.fill(1.0),
        energy: no_energy,
    }
}

/// Mass `m` hanging on a spring `C` under `Se weight = m g` (parameters `m, C, g`):
/// at rest `q = m g C`. Bonds `weight->j`, `j->mass`, `j->spring`.
pub fn hanging(m: f64, c: f64, g: f64) -> TestModel {
    TestModel {
        info: info(Spec {
            name: "hanging",
            states: &[
                ("mass.p", StateKind::Momentum, Some(2)),
                ("spring.q", StateKind::Displacement, Some(3)),
            ],
            parameters: &[("m", m), ("C", c), ("g", g)],
            elements: &[
                ("weight", ElementKind::Se),
                ("j", ElementKind::One),
                ("mass", ElementKind::I),
                ("spring", ElementKind::C),
            ],
            bonds: &[("weight->j", 0, 1), ("j->mass", 1, 2), ("j->spring", 1, 3)],
        }),
        eval: |_t, x, k, dx, e, f| {
            let v = x[0] / k[0];
            let es = x[1] / k[1];
            let w = k[0] * k[2];
            e[0] = w;
            e[1] = w - es;
            e[2] = es;
            f[..3].fill(v);
            dx[0] = w - es;
            dx[1] = v;
        },
        jac: |_t, _x, k, j| {
            j.copy_from_slice(&[0.0, -1.0 / k[1], 1.0 / k[0], 0.0]);
        },
        init: |_k, x0| x0.fill(0.0),
        energy: |x, k, en| {
            en[0] = x[0] * x[0] / (2.0 * k[0]);
            en[1] = x[1] * x[1] / (2.0 * k[1]);
        },
    }
}

/// Two masses in series under gravity: ceiling - spring1 - mass1 - spring2 - mass2
/// (parameters `m1, m2, C1, C2, g`). States `mass1.p, mass2.p, spring1.q, spring2.q`;
/// at rest `q1 = (m1 + m2) g C1`, `q2 = m2 g C2`. Four derivatives, two unknowns.
pub fn chain(m1: f64, m2: f64, c1: f64, c2: f64, g: f64) -> TestModel {
    TestModel {
        info: info(Spec {
            name: "chain",
            states: &[
                ("mass1.p", StateKind::Momentum, Some(3)),
                ("mass2.p", StateKind::Momentum, Some(4)),
                ("spring1.q", StateKind::Displacement, Some(5)),
                ("spring2.q", StateKind::Displacement, Some(6)),
            ],
            parameters: &[("m1", m1), ("m2", m2), ("C1", c1), ("C2", c2), ("g", g)],
            elements: &[
                ("v1", ElementKind::One),
                ("v2", ElementKind::One),
                ("rel", ElementKind::One),
                ("mass1", ElementKind::I),
                ("mass2", ElementKind::I),
                ("spring1", ElementKind::C),
                ("spring2", ElementKind::C),
            ],
            bonds: &[
                ("v1->mass1", 0, 3),
                ("v2->mass2", 1, 4),
                ("v1->spring1", 0, 5),
                ("rel->spring2", 2, 6),
            ],
        }),
        eval: |_t, x, k, dx, e, f| {
            let (v1, v2) = (x[0] / k[0], x[1] / k[1]);
            let (e1, e2) = (x[2] / k[2], x[3] / k[3]);
            dx[0] = k[0] * k[4] - e1 + e2;
            dx[1] = k[1] * k[4] - e2;
            dx[2] = v1;
            dx[3] = v2 - v1;
            e.copy_from_slice(&[dx[0], dx[1], e1, e2]);
            f.copy_from_slice(&[v1, v2, v1, v2 - v1]);
        },
        jac: |_t, _x, k, j| {
            let (a, b, c, d) = (1.0 / k[0], 1.0 / k[1], 1.0 / k[2], 1.0 / k[3]);
            #[rustfmt::skip]
            j.copy_from_slice(&[
                0.0, 0.0, -c, d,
                0.0, 0.0, 0.0, -d,
                a, 0.0, 0.0, 0.0,
                -a, b, 0.0, 0.0,
            ]);
        },
        init: |_k, x0| x0.fill(0.0),
        energy: |x, k, en| {
            en[0] = x[0] * x[0] / (2.0 * k[0]);
            en[1] = x[1] * x[1] / (2.0 * k[1]);
            en[2] = x[2] * x[2] / (2.0 * k[2]);
            en[3] = x[3] * x[3] / (2.0 * k[3]);
        },
    }
}

/// A mass on a spring whose force saturates: `e = Fmax tanh(q / q0)` (parameters
/// `m, Fmax, q0, g`). With `m g > Fmax` the spring cannot carry the weight: no
/// equilibrium exists.
pub fn saturating(m: f64, fmax: f64, q0: f64, g: f64) -> TestModel {
    TestModel {
        info: info(Spec {
            name: "saturating",
            states: &[
                ("mass.p", StateKind::Momentum, Some(2)),
                ("spring.q", StateKind::Displacement, Some(3)),
            ],
            parameters: &[("m", m), ("Fmax", fmax), ("q0", q0), ("g", g)],
            elements: &[
                ("weight", ElementKind::Se),
                ("j", ElementKind::One),
                ("mass", ElementKind::I),
                ("spring", ElementKind::C),
            ],
            bonds: &[("weight->j", 0, 1), ("j->mass", 1, 2), ("j->spring", 1, 3)],
        }),
        eval: |_t, x, k, dx, e, f| {
            let v = x[0] / k[0];
            let es = k[1] * (x[1] / k[2]).tanh();
            let w = k[0] * k[3];
            e[0] = w;
            e[1] = w - es;
            e[2] = es;
            f[..3].fill(v);
            dx[0] = w - es;
            dx[1] = v;
        },
        jac: |_t, x, k, j| {
            let th = (x[1] / k[2]).tanh();
            j.copy_from_slice(&[0.0, -k[1] * (1.0 - th * th) / k[2], 1.0 / k[0], 0.0]);
        },
        init: |_k, x0| x0.fill(0.0),
        energy: no_energy,
    }
}

/// A mass resting on a one-sided contact spring, `e = max(0, q / C) * (q > 0)`, under
/// `m g` (parameters `m, C, g`): at `q = 0` the law has a kink and a zero derivative; at
/// rest `q = m g C`.
pub fn contact(m: f64, c: f64, g: f64) -> TestModel {
    TestModel {
        info: info(Spec {
            name: "contact",
            states: &[
                ("mass.p", StateKind::Momentum, Some(2)),
                ("tyre.q", StateKind::Displacement, Some(3)),
            ],
            parameters: &[("m", m), ("C", c), ("g", g)],
            elements: &[
                ("weight", ElementKind::Se),
                ("j", ElementKind::One),
                ("mass", ElementKind::I),
                ("tyre", ElementKind::C),
            ],
            bonds: &[("weight->j", 0, 1), ("j->mass", 1, 2), ("j->tyre", 1, 3)],
        }),
        eval: |_t, x, k, dx, e, f| {
            let v = x[0] / k[0];
            let es = if x[1] > 0.0 { x[1] / k[1] } else { 0.0 };
            let w = k[0] * k[2];
            e[0] = w;
            e[1] = w - es;
            e[2] = es;
            f[..3].fill(v);
            dx[0] = w - es;
            dx[1] = v;
        },
        jac: |_t, x, k, j| {
            let d = if x[1] > 0.0 { -1.0 / k[1] } else { 0.0 };
            j.copy_from_slice(&[0.0, d, 1.0 / k[0], 0.0]);
        },
        init: |_k, x0| x0.fill(0.0),
        energy: no_energy,
    }
}

/// Checks a model's hand-written Jacobian against central differences at `x`.
pub fn check_jacobian(model: &dyn Model, k: &[f64], t: f64, x: &[f64]) {
    let n = x.len();
    let mut jac = vec![0.0; n * n];
    model.jacobian(t, x, k, &mut jac);
    for j in 0..n {
        let h = 1e-6 * x[j].abs().max(1e-3);
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += h;
        xm[j] -= h;
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        model.derivatives(t, &xp, k, &mut fp);
        model.derivatives(t, &xm, k, &mut fm);
        for i in 0..n {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let exact = jac[i * n + j];
            assert!(
                (fd - exact).abs() <= 1e-5 * exact.abs().max(1.0),
                "{}: d f{i} / d x{j}: exact {exact}, differences {fd}",
                model.info().name
            );
        }
    }
}

/// `x' = -x + pulse(t)`, the pulse 1 on `[5.0, 5.1)` and 0 elsewhere, from `x = 0`:
/// at rest until the pulse, then `x(t) = e^-(t - 5.1) (1 - e^-0.1)` after it. An
/// implicit method that is not limited in step steps over the pulse entirely. No bonds.
pub fn pulse() -> TestModel {
    TestModel {
        info: info(Spec {
            name: "pulse",
            states: &[("x", StateKind::Integral, None)],
            parameters: &[],
            elements: &[],
            bonds: &[],
        }),
        eval: |t, x, _k, dx, _e, _f| {
            let on = if (5.0..5.1).contains(&t) { 1.0 } else { 0.0 };
            dx[0] = -x[0] + on;
        },
        jac: |_t, _x, _k, j| j[0] = -1.0,
        init: |_k, x0| x0.fill(0.0),
        energy: no_energy,
    }
}
