//! The mass-spring-damper of `models/msd.bg`, written by hand from its textbook state
//! equations (not from the bond graph):
//!
//! ```text
//! m x'' + c x' + k x = F,   p = m x',  q = x:
//! dp/dt = F - k q - c p / m,   dq/dt = p / m
//! ```
//!
//! Parameters `m = 1 kg`, `k = 100 N/m`, `c = 2 N s/m`, `F = 1 N`; states `mass.p`,
//! `spring.q` (initially 0); outputs `x = q`, `velocity = p / m`, `spring_force = k q`.
//! Bonds, in the order of the model file: `force->v`, `v->mass`, `v->spring`,
//! `v->damper`, all with the common velocity `p / m` as flow. It is also the baseline
//! of the code-generation benchmark (`BENCHMARKS.md`).

use bgc_runtime::{
    BondInfo, ElementInfo, ElementKind, Model, ModelInfo, ParameterInfo, StateInfo, StateKind,
};
use std::sync::OnceLock;

/// The hand-written mass-spring-damper.
#[derive(Clone, Copy, Debug, Default)]
pub struct Msd;

pub static MODEL: Msd = Msd;

const DEFAULTS: [f64; 4] = [1.0, 100.0, 2.0, 1.0];

impl Model for Msd {
    fn info(&self) -> &ModelInfo {
        static INFO: OnceLock<ModelInfo> = OnceLock::new();
        INFO.get_or_init(|| {
            let element = |name: &str, kind, bonds: Vec<usize>| ElementInfo {
                name: name.into(),
                kind,
                bonds,
                modulated_by: vec![],
            };
            let param = |name: &str, default, unit: &str| ParameterInfo {
                name: name.into(),
                default,
                unit: Some(unit.into()),
            };
            let bond = |name: &str, from, to| BondInfo {
                name: name.into(),
                from,
                to,
            };
            ModelInfo {
                name: "msd".into(),
                initial_condition: bgc_runtime::InitialCondition::Given,
                units: Default::default(),
                states: vec![
                    StateInfo {
                        name: "mass.p".into(),
                        kind: StateKind::Momentum,
                        element: Some(2),
                    },
                    StateInfo {
                        name: "spring.q".into(),
                        kind: StateKind::Displacement,
                        element: Some(3),
                    },
                ],
                parameters: vec![
                    param("m", DEFAULTS[0], "kg"),
                    param("k", DEFAULTS[1], "N/m"),
                    param("c", DEFAULTS[2], "N*s/m"),
                    param("F", DEFAULTS[3], "N"),
                ],
                elements: vec![
                    element("force", ElementKind::Se, vec![0]),
                    element("v", ElementKind::One, vec![0, 1, 2, 3]),
                    element("mass", ElementKind::I, vec![1]),
                    element("spring", ElementKind::C, vec![2]),
                    element("damper", ElementKind::R, vec![3]),
                ],
                bonds: vec![
                    bond("force->v", 0, 1),
                    bond("v->mass", 1, 2),
                    bond("v->spring", 1, 3),
                    bond("v->damper", 1, 4),
                ],
                groups: vec![],
                outputs: vec!["x".into(), "velocity".into(), "spring_force".into()],
            }
        })
    }

    fn prepare(&self, overrides: &[Option<f64>]) -> Vec<f64> {
        DEFAULTS
            .iter()
            .enumerate()
            .map(|(i, d)| overrides.get(i).copied().flatten().unwrap_or(*d))
            .collect()
    }

    fn initial_state(&self, _k: &[f64], x0: &mut [f64]) {
        x0[0] = 0.0;
        x0[1] = 0.0;
    }

    #[inline]
    fn derivatives(&self, _t: f64, x: &[f64], k: &[f64], dx: &mut [f64]) {
        let (m, ks, c, f) = (k[0], k[1], k[2], k[3]);
        let v = x[0] / m;
        dx[0] = f - ks * x[1] - c * v;
        dx[1] = v;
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
        self.derivatives(t, x, k, dx);
        let (m, ks, c, f) = (k[0], k[1], k[2], k[3]);
        let v = x[0] / m;
        let (spring, damper) = (ks * x[1], c * v);
        effort[..4].copy_from_slice(&[f, f - spring - damper, spring, damper]);
        flow[..4].copy_from_slice(&[v; 4]);
    }

    fn outputs(&self, _t: f64, x: &[f64], k: &[f64], y: &mut [f64]) {
        y[0] = x[1];
        y[1] = x[0] / k[0];
        y[2] = k[1] * x[1];
    }

    fn jacobian(&self, _t: f64, _x: &[f64], k: &[f64], jac: &mut [f64]) {
        let (m, ks, c) = (k[0], k[1], k[2]);
        jac[..4].copy_from_slice(&[-c / m, -ks, 1.0 / m, 0.0]);
    }

    fn stored_energy(&self, x: &[f64], k: &[f64], energy: &mut [f64]) {
        energy[0] = x[0] * x[0] / (2.0 * k[0]);
        energy[1] = 0.5 * k[1] * x[1] * x[1];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Underdamped free response from `x(0) = x0`, `v(0) = 0` with `F = 0`, against
    /// the closed form, by a fine RK4 integration of `derivatives`.
    #[test]
    fn free_response_matches_the_closed_form() {
        let k = MODEL.prepare(&[None, None, None, Some(0.0)]);
        let (m, ks, c) = (k[0], k[1], k[2]);
        let (wn, zeta) = ((ks / m).sqrt(), c / (2.0 * (ks * m).sqrt()));
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let mut x = [0.0, 0.1];
        let dt = 1e-4;
        let f = |x: &[f64; 2]| {
            let mut d = [0.0; 2];
            MODEL.derivatives(0.0, x, &k, &mut d);
            d
        };
        for _ in 0..10_000 {
            let k1 = f(&x);
            let k2 = f(&[x[0] + 0.5 * dt * k1[0], x[1] + 0.5 * dt * k1[1]]);
            let k3 = f(&[x[0] + 0.5 * dt * k2[0], x[1] + 0.5 * dt * k2[1]]);
            let k4 = f(&[x[0] + dt * k3[0], x[1] + dt * k3[1]]);
            for i in 0..2 {
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        let t = 1.0;
        let exact =
            0.1 * (-zeta * wn * t).exp() * ((wd * t).cos() + zeta * wn / wd * (wd * t).sin());
        assert!((x[1] - exact).abs() < 1e-10, "{} vs {exact}", x[1]);
    }

    #[test]
    fn instrumented_bonds_balance_power_at_the_junction() {
        let k = MODEL.prepare(&[]);
        let x = [0.3, -0.02];
        let (mut dx, mut e, mut f) = ([0.0; 2], [0.0; 4], [0.0; 4]);
        MODEL.instrumented(0.0, &x, &k, &mut dx, &mut e, &mut f);
        let p: Vec<f64> = e.iter().zip(&f).map(|(a, b)| a * b).collect();
        assert!((p[0] - p[1] - p[2] - p[3]).abs() < 1e-15);
        assert_eq!(dx[0], e[1]);
    }
}
