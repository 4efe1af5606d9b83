//! Residual sums between two models on the same inputs: is the reduced model good
//! enough?
//!
//! For each compared output `y`, [`compare`] gives the residual sum
//! `RS = integral_0^T |y_A - y_B| dt`, the normalised `RS / integral_0^T |y_A| dt`, and
//! the largest sampled difference with its time.
//!
//! How: both models are integrated in **one** solve, as one [`PairModel`] whose state
//! is the concatenation `[x_A, x_B]`. The pair exposes each integrand as the power of a
//! measurement-only bond with unit flow (effort `y_A - y_B`, or `y_A`), so the solver's
//! own output integration ([`crate::solve`]), which integrates `|e f|` for activity,
//! integrates `|y_A - y_B|` and `|y_A|` under the same error control as the states.
//!
//! Guarantees:
//! - The integrals are never summed from samples: they are diffsol output integrals
//!   with relative tolerance `rtol` and absolute tolerance `atol` of the run, so their
//!   local error per step is bounded by `rtol |RS| + atol`; the global error is of the
//!   order of `rtol` times the integral (the tests check this against a run at a
//!   tolerance four orders tighter). An integrand that is constant is integrated
//!   exactly (to rounding): an output shifted by `c` gives `|c| T`.
//! - Both halves see the same time steps, so a model compared with itself (same
//!   parameters, same start) gives `RS = 0` exactly: the pair's Jacobian is block
//!   diagonal and every operation of the solver treats the halves alike.
//! - `max_abs_diff` and `t_max_diff` are the largest `|y_A - y_B|` over the output
//!   samples (the grid of the run), not between them.
//! - Each model starts from its own initial state ([`crate::solve::Initial`]: its
//!   defaults, its static equilibrium, or a given state), solved separately.
//! - A run that fails is reported like [`crate::solve::simulate`] reports it: the
//!   integrals up to the last good state and the [`crate::solve::Failure`].
//!
//! [`compare`] takes models that are already prepared, so a parameter sweep can call
//! it once per point.

use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use crate::model::{
    BondInfo, ElementInfo, ElementKind, InitialCondition, Model, ModelInfo, StateInfo,
};
use crate::solve::{
    initial_state, simulate, Failure, Initial, Simulation, SolveError, SolveOptions,
};
use crate::suggest::closest;

/// One model of a comparison: the model, its parameter vector from
/// [`Model::prepare`], and where it starts.
#[derive(Clone, Copy)]
pub struct Side<'m> {
    pub model: &'m dyn Model,
    pub k: &'m [f64],
    pub initial: &'m Initial,
}

/// The residual sum of one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputComparison {
    pub output: String,
    /// `integral_0^T |y_A - y_B| dt`.
    pub rs: f64,
    /// `rs / integral_0^T |y_A| dt` (`NaN` when `y_A` is identically zero).
    pub rs_normalised: f64,
    /// Largest `|y_A - y_B|` over the output samples.
    pub max_abs_diff: f64,
    /// The time of that sample.
    pub t_max_diff: f64,
    /// `integral_0^T |y_A| dt`, the normalisation.
    pub integral_abs_a: f64,
    /// `integral_0^T (y_A - y_B) dt`: the sign of a bias.
    pub integral_diff: f64,
}

/// The result of [`compare`].
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// One entry per compared output, in the order asked for.
    pub outputs: Vec<OutputComparison>,
    /// The end of the integrals: `T`, or the last good time after a failure.
    pub t_end: f64,
    /// The pair's run: `outputs[s]` holds `[y_A..., y_B...]` of the compared outputs.
    pub simulation: Simulation,
    pub failure: Option<Failure>,
}

/// Finds the outputs to compare: `(index in A, index in B)` per name. An empty list
/// means every output both models have, in A's order. Errors name every output that
/// one of the models lacks (with the closest name it has).
pub fn match_outputs(
    a: &ModelInfo,
    b: &ModelInfo,
    names: &[String],
) -> Result<Vec<(String, usize, usize)>, String> {
    if names.is_empty() {
        let common: Vec<(String, usize, usize)> = a
            .outputs
            .iter()
            .enumerate()
            .filter_map(|(ia, name)| b.output_index(name).map(|ib| (name.clone(), ia, ib)))
            .collect();
        if common.is_empty() {
            return Err(format!(
                "the models `{}` and `{}` have no outputs in common (A: {}; B: {})",
                a.name,
                b.name,
                list(&a.outputs),
                list(&b.outputs)
            ));
        }
        return Ok(common);
    }
    let mut errors = Vec::new();
    let mut found = Vec::new();
    for name in names.iter().map(|n| n.trim()).filter(|n| !n.is_empty()) {
        let ia = a.output_index(name);
        let ib = b.output_index(name);
        for (which, info, index) in [("A", a, ia), ("B", b, ib)] {
            if index.is_none() {
                let valid: Vec<&str> = info.outputs.iter().map(String::as_str).collect();
                let mut m = format!("model {which} (`{}`) has no output `{name}`", info.name);
                if let Some(s) = closest(name, valid.iter().copied()) {
                    m.push_str(&format!(" (did you mean `{s}`?)"));
                }
                m.push_str(&format!("; its outputs: {}", list(&info.outputs)));
                errors.push(m);
            }
        }
        if let (Some(ia), Some(ib)) = (ia, ib) {
            found.push((name.to_string(), ia, ib));
        }
    }
    if !errors.is_empty() {
        return Err(errors.join("\n"));
    }
    if found.is_empty() {
        return Err("no outputs to compare".into());
    }
    Ok(found)
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

/// Integrates both models in one solve and returns the residual sums of `outputs`
/// (`(name, index in A, index in B)`, e.g. from [`match_outputs`]). `options` are the
/// run's (`initial` is ignored: each [`Side`] has its own). See the module
/// documentation for the accuracy.
pub fn compare(
    a: Side<'_>,
    b: Side<'_>,
    outputs: &[(String, usize, usize)],
    options: &SolveOptions,
) -> Result<Comparison, SolveError> {
    for (name, ia, ib) in outputs {
        if *ia >= a.model.info().outputs.len() || *ib >= b.model.info().outputs.len() {
            return Err(SolveError::InvalidOptions(format!(
                "output `{name}` is out of range of one of the models"
            )));
        }
    }
    if outputs.is_empty() {
        return Err(SolveError::InvalidOptions("no outputs to compare".into()));
    }
    let xa = initial_state(a.model, a.k, a.initial)?;
    let xb = initial_state(b.model, b.k, b.initial)?;
    let pair = PairModel::new(a.model, a.k, b.model, b.k, outputs);
    let mut x0 = xa;
    x0.extend(xb);
    let options = SolveOptions {
        initial: Initial::Given(x0),
        window: None,
        ..options.clone()
    };
    let sim = simulate(&pair, &[], &options)?;
    let m = outputs.len();
    let mut result = Vec::with_capacity(m);
    for (j, (name, _, _)) in outputs.iter().enumerate() {
        let rs = sim.measurement.activity[j];
        let integral_abs_a = sim.measurement.activity[m + j];
        let (mut max_abs_diff, mut t_max_diff) = (0.0_f64, 0.0);
        for (t, y) in sim.times.iter().zip(&sim.outputs) {
            let d = (y[j] - y[m + j]).abs();
            // A NaN is taken too, so a broken output is not hidden.
            if d > max_abs_diff || (d.is_nan() && !max_abs_diff.is_nan()) {
                max_abs_diff = d;
                t_max_diff = *t;
            }
        }
        result.push(OutputComparison {
            output: name.clone(),
            rs,
            rs_normalised: if integral_abs_a > 0.0 {
                rs / integral_abs_a
            } else {
                f64::NAN
            },
            max_abs_diff,
            t_max_diff,
            integral_abs_a,
            integral_diff: sim.measurement.work[j],
        });
    }
    Ok(Comparison {
        outputs: result,
        t_end: sim.measurement.t_to,
        failure: sim.failure.clone(),
        simulation: sim,
    })
}

/// Two prepared models as one: state `[x_A, x_B]`, outputs `[y_A..., y_B...]` of the
/// compared outputs, and per compared output two measurement-only bonds with unit flow
/// whose efforts are `y_A - y_B` and `y_A` (their activity is the residual sum and its
/// normalisation). It has no parameters: [`Model::prepare`] returns an empty vector
/// and every method ignores `k`.
pub struct PairModel<'m> {
    a: &'m dyn Model,
    b: &'m dyn Model,
    ka: &'m [f64],
    kb: &'m [f64],
    /// `(index in A, index in B)` of each compared output.
    selected: Vec<(usize, usize)>,
    info: ModelInfo,
    /// Full output vectors of A and B (the trait's outputs write all of them).
    outputs_scratch: Mutex<(Vec<f64>, Vec<f64>)>,
}

impl<'m> PairModel<'m> {
    pub fn new(
        a: &'m dyn Model,
        ka: &'m [f64],
        b: &'m dyn Model,
        kb: &'m [f64],
        outputs: &[(String, usize, usize)],
    ) -> Self {
        let (ia, ib) = (a.info(), b.info());
        let mut states = Vec::with_capacity(ia.states.len() + ib.states.len());
        for (prefix, info) in [("A:", ia), ("B:", ib)] {
            states.extend(info.states.iter().map(|s| StateInfo {
                name: format!("{prefix}{}", s.name),
                kind: s.kind,
                element: None,
            }));
        }
        let m = outputs.len();
        let mut bonds = Vec::with_capacity(2 * m);
        for (name, _, _) in outputs {
            bonds.push(BondInfo {
                name: format!("|A.{name} - B.{name}|"),
                from: 0,
                to: 1,
            });
        }
        for (name, _, _) in outputs {
            bonds.push(BondInfo {
                name: format!("|A.{name}|"),
                from: 0,
                to: 1,
            });
        }
        let element = |name: &str| ElementInfo {
            name: name.to_string(),
            kind: ElementKind::One,
            bonds: (0..2 * m).collect(),
            modulated_by: vec![],
        };
        let info = ModelInfo {
            name: format!("{} vs {}", ia.name, ib.name),
            states,
            parameters: vec![],
            elements: vec![element(&ia.name), element(&ib.name)],
            bonds,
            groups: vec![],
            outputs: outputs
                .iter()
                .map(|(n, _, _)| format!("A:{n}"))
                .chain(outputs.iter().map(|(n, _, _)| format!("B:{n}")))
                .collect(),
            initial_condition: InitialCondition::Given,
            units: Default::default(),
        };
        PairModel {
            a,
            b,
            ka,
            kb,
            selected: outputs.iter().map(|(_, x, y)| (*x, *y)).collect(),
            info,
            outputs_scratch: Mutex::new((vec![0.0; ia.outputs.len()], vec![0.0; ib.outputs.len()])),
        }
    }

    fn na(&self) -> usize {
        self.a.info().states.len()
    }

    /// Evaluates both models' outputs and hands the selected pairs `(y_A, y_B)` to `f`.
    fn with_outputs(&self, t: f64, x: &[f64], mut f: impl FnMut(usize, f64, f64)) {
        let (xa, xb) = x.split_at(self.na());
        // A poisoned lock only means another thread panicked mid-evaluation; the
        // buffers are overwritten in full here, so their content does not matter.
        let mut guard = self
            .outputs_scratch
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        let (ya, yb) = &mut *guard;
        self.a.outputs(t, xa, self.ka, ya);
        self.b.outputs(t, xb, self.kb, yb);
        for (j, &(ia, ib)) in self.selected.iter().enumerate() {
            f(j, ya[ia], yb[ib]);
        }
    }
}

impl Model for PairModel<'_> {
    fn info(&self) -> &ModelInfo {
        &self.info
    }

    fn prepare(&self, _overrides: &[Option<f64>]) -> Vec<f64> {
        Vec::new()
    }

    fn initial_state(&self, _k: &[f64], x0: &mut [f64]) {
        let (xa, xb) = x0.split_at_mut(self.na());
        self.a.initial_state(self.ka, xa);
        self.b.initial_state(self.kb, xb);
    }

    fn derivatives(&self, t: f64, x: &[f64], _k: &[f64], dx: &mut [f64]) {
        let na = self.na();
        let (xa, xb) = x.split_at(na);
        let (da, db) = dx.split_at_mut(na);
        self.a.derivatives(t, xa, self.ka, da);
        self.b.derivatives(t, xb, self.kb, db);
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
        let m = self.selected.len();
        self.with_outputs(t, x, |j, ya, yb| {
            effort[j] = ya - yb;
            effort[m + j] = ya;
        });
        flow.fill(1.0);
    }

    fn outputs(&self, t: f64, x: &[f64], _k: &[f64], y: &mut [f64]) {
        let m = self.selected.len();
        self.with_outputs(t, x, |j, ya, yb| {
            y[j] = ya;
            y[m + j] = yb;
        });
    }

    fn jacobian(&self, t: f64, x: &[f64], _k: &[f64], jac: &mut [f64]) {
        let na = self.na();
        let n = x.len();
        let nb = n - na;
        let (xa, xb) = x.split_at(na);
        // Block diagonal, assembled in place without a buffer: B's block is written to
        // the tail and A's to the head, then their rows are moved to their places (A's
        // from the last row down, B's from the first row up, so that no row is
        // overwritten before it is moved; see the test).
        let tail = n * n - nb * nb;
        self.b.jacobian(t, xb, self.kb, &mut jac[tail..]);
        self.a.jacobian(t, xa, self.ka, &mut jac[..na * na]);
        for i in (0..na).rev() {
            jac.copy_within(i * na..(i + 1) * na, i * n);
            // Zero the rest of the row (B's columns), which may hold stale values.
            jac[i * n + na..(i + 1) * n].fill(0.0);
        }
        for i in 0..nb {
            let src = tail + i * nb;
            let row = (na + i) * n;
            jac.copy_within(src..src + nb, row + na);
            jac[row..row + na].fill(0.0);
        }
        // The gaps A's rows left behind (between its row ends and the next row) are the
        // B-columns of A's rows, zeroed above; B's rows were written in full.
    }

    fn stored_energy(&self, _x: &[f64], _k: &[f64], energy: &mut [f64]) {
        energy.fill(f64::NAN);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::Method;

    /// `m x'' + c x' + k x = F sin(w t)` as `x = [p, q]`, output `q + offset` and `p`.
    struct Oscillator {
        info: ModelInfo,
    }

    impl Oscillator {
        fn new() -> Self {
            let param = |name: &str, default| crate::ParameterInfo {
                name: name.into(),
                default,
                unit: None,
            };
            let state = |name: &str, kind| StateInfo {
                name: name.into(),
                kind,
                element: None,
            };
            Oscillator {
                info: ModelInfo {
                    name: "oscillator".into(),
                    states: vec![
                        state("p", crate::StateKind::Momentum),
                        state("q", crate::StateKind::Displacement),
                    ],
                    parameters: vec![
                        param("m", 2.0),
                        param("c", 0.3),
                        param("k", 50.0),
                        param("offset", 0.0),
                        param("F", 1.0),
                    ],
                    outputs: vec!["x".into(), "p".into()],
                    ..ModelInfo::default()
                },
            }
        }
    }

    impl Model for Oscillator {
        fn info(&self) -> &ModelInfo {
            &self.info
        }
        fn prepare(&self, overrides: &[Option<f64>]) -> Vec<f64> {
            self.info
                .parameters
                .iter()
                .zip(overrides)
                .map(|(p, o)| o.unwrap_or(p.default))
                .collect()
        }
        fn initial_state(&self, _k: &[f64], x0: &mut [f64]) {
            x0.copy_from_slice(&[0.1, 0.02]);
        }
        fn derivatives(&self, t: f64, x: &[f64], k: &[f64], dx: &mut [f64]) {
            dx[0] = -k[2] * x[1] - k[1] * x[0] / k[0] + k[4] * (3.0 * t).sin();
            dx[1] = x[0] / k[0];
        }
        fn instrumented(
            &self,
            t: f64,
            x: &[f64],
            k: &[f64],
            dx: &mut [f64],
            _e: &mut [f64],
            _f: &mut [f64],
        ) {
            self.derivatives(t, x, k, dx);
        }
        fn outputs(&self, _t: f64, x: &[f64], k: &[f64], y: &mut [f64]) {
            y[0] = x[1] + k[3];
            y[1] = x[0];
        }
        fn jacobian(&self, _t: f64, _x: &[f64], k: &[f64], jac: &mut [f64]) {
            jac.copy_from_slice(&[-k[1] / k[0], -k[2], 1.0 / k[0], 0.0]);
        }
        fn stored_energy(&self, _x: &[f64], _k: &[f64], e: &mut [f64]) {
            e.fill(f64::NAN);
        }
    }

    fn options(method: Method, rtol: f64) -> SolveOptions {
        SolveOptions {
            method,
            rtol,
            atol: rtol * 1e-3,
            t_end: 4.0,
            output: crate::solve::Output::Grid(0.01),
            max_step: Some(0.01),
            ..SolveOptions::default()
        }
    }

    fn run(
        ka: &[f64],
        kb: &[f64],
        method: Method,
        rtol: f64,
    ) -> (Comparison, Vec<(String, usize, usize)>) {
        let model = Oscillator::new();
        let names = match_outputs(model.info(), model.info(), &[]).unwrap();
        let c = compare(
            Side {
                model: &model,
                k: ka,
                initial: &Initial::Default,
            },
            Side {
                model: &model,
                k: kb,
                initial: &Initial::Default,
            },
            &names,
            &options(method, rtol),
        )
        .unwrap();
        (c, names)
    }

    #[test]
    fn a_model_against_itself_has_zero_residual_exactly() {
        let model = Oscillator::new();
        let k = model.prepare(&[None; 5]);
        for method in [
            Method::Tsit45,
            Method::Bdf,
            Method::Esdirk34,
            Method::TrBdf2,
        ] {
            let (c, _) = run(&k, &k, method, 1e-6);
            assert!(c.failure.is_none());
            for o in &c.outputs {
                assert_eq!(o.rs, 0.0, "{method:?} {}", o.output);
                assert_eq!(o.max_abs_diff, 0.0);
                assert!(o.integral_abs_a > 1e-3, "{o:?}");
            }
        }
    }

    #[test]
    fn a_constant_shift_gives_the_constant_times_the_run_length() {
        let model = Oscillator::new();
        let ka = model.prepare(&[None; 5]);
        let kb = model.prepare(&[None, None, None, Some(0.25), None]);
        let (c, _) = run(&ka, &kb, Method::Bdf, 1e-6);
        let x = &c.outputs[0];
        assert_eq!(x.output, "x");
        assert!((x.rs - 0.25 * 4.0).abs() < 1e-12, "{}", x.rs);
        assert!((x.integral_diff + 0.25 * 4.0).abs() < 1e-12);
        assert!((x.max_abs_diff - 0.25).abs() < 1e-15);
        // The other output is not shifted.
        assert_eq!(c.outputs[1].rs, 0.0);
    }

    /// The residual sum of two different oscillators against the same comparison at a
    /// tolerance four orders tighter: the error is well below rtol times the value.
    #[test]
    fn residual_sum_is_accurate_to_the_tolerance() {
        let model = Oscillator::new();
        let ka = model.prepare(&[None; 5]);
        let kb = model.prepare(&[None, None, Some(55.0), None, None]);
        let (exact, _) = run(&ka, &kb, Method::Tsit45, 1e-11);
        for method in [Method::Tsit45, Method::Bdf] {
            let (c, _) = run(&ka, &kb, method, 1e-6);
            for (o, e) in c.outputs.iter().zip(&exact.outputs) {
                let rel = (o.rs - e.rs).abs() / e.rs;
                assert!(
                    rel < 1e-4,
                    "{method:?} {}: {} vs {} ({rel:e})",
                    o.output,
                    o.rs,
                    e.rs
                );
                assert!(e.rs > 1e-3 * e.integral_abs_a, "the models must differ");
            }
        }
        // And against a fine trapezoid on an independent sampling (1e-4 s grid).
        let (fine, _) = {
            let model = Oscillator::new();
            let names = match_outputs(model.info(), model.info(), &[]).unwrap();
            let side_a = Side {
                model: &model,
                k: &ka,
                initial: &Initial::Default,
            };
            let side_b = Side {
                model: &model,
                k: &kb,
                initial: &Initial::Default,
            };
            let mut o = options(Method::Tsit45, 1e-11);
            o.output = crate::solve::Output::Grid(1e-4);
            o.max_step = None;
            (compare(side_a, side_b, &names, &o).unwrap(), names)
        };
        let s = &fine.simulation;
        let mut trapezoid = 0.0;
        for i in 1..s.times.len() {
            let d = |k: usize| (s.outputs[k][0] - s.outputs[k][2]).abs();
            trapezoid += 0.5 * (d(i) + d(i - 1)) * (s.times[i] - s.times[i - 1]);
        }
        let rel = (trapezoid - exact.outputs[0].rs).abs() / exact.outputs[0].rs;
        assert!(
            rel < 1e-5,
            "trapezoid {trapezoid} vs {} ({rel:e})",
            exact.outputs[0].rs
        );
    }

    #[test]
    fn the_pair_jacobian_is_block_diagonal() {
        // Models of different sizes, so the in-place assembly is tested off the square
        // case.
        let a = Oscillator::new();
        let b = PairModel::new(
            &a,
            &[2.0, 0.3, 50.0, 0.0, 1.0],
            &a,
            &[1.0, 0.1, 9.0, 0.0, 1.0],
            &[],
        );
        let kb = [1.0, 0.7, 20.0, 0.0, 1.0];
        let ka = [2.0, 0.3, 50.0, 0.0, 1.0];
        let pair = PairModel::new(&b, &[], &a, &kb, &[]);
        let pair2 = PairModel::new(&a, &ka, &b, &[], &[]);
        for (p, blocks) in [
            (&pair, [(&b as &dyn Model, &[][..]), (&a, &kb[..])]),
            (&pair2, [(&a as &dyn Model, &ka[..]), (&b, &[][..])]),
        ] {
            let n = p.info().states.len();
            let x: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 + 0.3).collect();
            let mut jac = vec![f64::NAN; n * n];
            p.jacobian(0.5, &x, &[], &mut jac);
            let mut expected = vec![0.0; n * n];
            let mut offset = 0;
            for (model, k) in blocks {
                let m = model.info().states.len();
                let mut j = vec![0.0; m * m];
                model.jacobian(0.5, &x[offset..offset + m], k, &mut j);
                for r in 0..m {
                    for c in 0..m {
                        expected[(offset + r) * n + offset + c] = j[r * m + c];
                    }
                }
                offset += m;
            }
            assert_eq!(jac, expected);
        }
    }

    #[test]
    fn missing_outputs_are_named() {
        let a = Oscillator::new();
        let mut b = Oscillator::new();
        b.info.outputs = vec!["p".into(), "y".into()];
        b.info.name = "other".into();
        let e = match_outputs(a.info(), b.info(), &["x".into(), "pp".into()]).unwrap_err();
        assert!(e.contains("model B (`other`) has no output `x`"), "{e}");
        assert!(
            e.contains("model A (`oscillator`) has no output `pp` (did you mean `p`?)"),
            "{e}"
        );
        assert!(
            e.contains("model B (`other`) has no output `pp` (did you mean `p`?)"),
            "{e}"
        );
        b.info.outputs = vec!["z".into()];
        let e = match_outputs(a.info(), b.info(), &[]).unwrap_err();
        assert!(e.contains("no outputs in common"), "{e}");
        let ok = match_outputs(a.info(), a.info(), &["p".into()]).unwrap();
        assert_eq!(ok, vec![("p".to_string(), 1, 1)]);
    }
}
