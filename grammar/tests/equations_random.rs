//! Random bond graphs: trees of 0/1-junctions joined directly or through TF/GY, with
//! I, C, R and sources hung on them, every bond direction random (so the port
//! orientation rules are exercised). For each graph the stages must not panic, an
//! invalid causality must come with diagnostics, and a derived system must satisfy the
//! IR guarantees, conserve power at every junction and 2-port, conserve stored energy
//! exactly when there are only I, C and 2-ports, and dissipate it (`dE/dt <= 0`) when
//! resistors are added.

mod equations_support;

use bgc_lang::causality::assign;
use bgc_lang::elaborate::{ElementId, ElementKind, ElementKind::*, Graph};
use bgc_lang::equations::derive;
use bgc_runtime::Model;
use equations_support::*;

#[derive(Clone, Copy, PartialEq)]
enum Mix {
    /// I, C and 2-ports only: energy is conserved.
    Conservative,
    /// Plus resistors: energy decreases.
    Dissipative,
    /// Plus sources.
    General,
}

/// A random graph and, per storage element, its characteristic value.
fn random_graph(rng: &mut Rng, mix: Mix, id: usize) -> (Graph, Vec<(ElementId, f64)>) {
    let mut b = Builder::new(&format!("random{id}"));
    let pick = |rng: &mut Rng, n: usize| ((rng.uniform(0.0, 1.0) * n as f64) as usize).min(n - 1);
    let bond = |b: &mut Builder, rng: &mut Rng, x: ElementId, y: ElementId| {
        if rng.uniform(0.0, 1.0) < 0.5 {
            b.bond(x, y)
        } else {
            b.bond(y, x)
        }
    };
    let n = 2 + pick(rng, 4);
    let mut junctions = Vec::new();
    let mut storage = Vec::new();
    for j in 0..n {
        let kind = if rng.uniform(0.0, 1.0) < 0.5 {
            Zero
        } else {
            One
        };
        let jn = b.junction(kind, &format!("j{j}"));
        if j > 0 {
            let parent = junctions[pick(rng, j)];
            let r = rng.uniform(0.0, 1.0);
            if r < 0.5 {
                bond(&mut b, rng, parent, jn);
            } else {
                let kind = if r < 0.75 { TF } else { GY };
                let m = rng.uniform(0.3, 3.0)
                    * if rng.uniform(0.0, 1.0) < 0.3 {
                        -1.0
                    } else {
                        1.0
                    };
                let tp = b.lin(kind, &format!("t{j}"), X::num(m));
                // Port 1 first; each port bond in a random direction.
                bond(&mut b, rng, parent, tp);
                bond(&mut b, rng, tp, jn);
            }
        }
        junctions.push(jn);
    }
    let mut count = 0;
    for &jn in &junctions {
        for _ in 0..(1 + pick(rng, 3)) {
            let choices: &[ElementKind] = match mix {
                Mix::Conservative => &[I, C],
                Mix::Dissipative => &[I, C, R],
                Mix::General => &[I, C, R, Se, Sf, MSe],
            };
            let kind = choices[pick(rng, choices.len())];
            let v = rng.uniform(0.2, 5.0);
            let value = match kind {
                MSe => X::call(bgc_lang::expr::Func::Sin, vec![X::t()]) * v,
                _ => X::num(v),
            };
            let el = b.lin(
                kind,
                &format!("{}{count}", kind.keyword().to_lowercase()),
                value,
            );
            count += 1;
            bond(&mut b, rng, jn, el);
            if kind.is_storage() {
                storage.push((el, v));
            }
        }
    }
    (b.g, storage)
}

fn run(mix: Mix, seed: u64, n: usize) -> usize {
    let mut rng = Rng::new(seed);
    let mut valid = 0;
    for id in 0..n {
        let (g, storage) = random_graph(&mut rng, mix, id);
        let (c, cd) = assign(&g);
        let (s, d) = derive(&g);
        assert_eq!(c.is_valid(), cd.is_empty());
        let Some(s) = s else {
            assert!(!d.is_empty(), "{}: no system and no diagnostic", g.name);
            continue;
        };
        assert!(
            c.is_valid() && d.is_empty(),
            "{}",
            bgc_lang::causality::plain_text(&d)
        );
        valid += 1;
        check_ir(&s);
        check_power_structure(&s, &[], id as u64);
        // Stored energy rate: sum over states of dE/dx * dx/dt.
        let model = bgc_lang::interpret::Interpreter::new(s.clone());
        let k = model.prepare(&[]);
        for _ in 0..5 {
            let x: Vec<f64> = (0..s.states.len())
                .map(|_| rng.uniform(-2.0, 2.0))
                .collect();
            let mut dx = vec![0.0; x.len()];
            model.derivatives(rng.uniform(0.0, 3.0), &x, &k, &mut dx);
            let mut rate = 0.0;
            let mut scale = 0.0;
            for &(el, value) in &storage {
                let i = s
                    .info
                    .states
                    .iter()
                    .position(|st| st.element == Some(el.0))
                    .unwrap();
                let term = x[i] / value * dx[i];
                rate += term;
                scale += term.abs();
            }
            match mix {
                Mix::Conservative => assert!(
                    rate.abs() <= 1e-12 * scale.max(1.0),
                    "{}: energy rate {rate}\n{}",
                    g.name,
                    s.display()
                ),
                Mix::Dissipative => assert!(
                    rate <= 1e-12 * scale.max(1.0),
                    "{}: energy grows at {rate}\n{}",
                    g.name,
                    s.display()
                ),
                Mix::General => {}
            }
        }
    }
    valid
}

#[test]
fn conservative_graphs_conserve_energy() {
    let valid = run(Mix::Conservative, 1, 400);
    eprintln!("{valid} valid");
    assert!(valid >= 40, "only {valid} valid graphs");
}

#[test]
fn resistive_graphs_dissipate_energy() {
    let valid = run(Mix::Dissipative, 2, 400);
    eprintln!("{valid} valid");
    assert!(valid >= 40, "only {valid} valid graphs");
}

#[test]
fn general_graphs_keep_the_ir_guarantees() {
    let valid = run(Mix::General, 3, 400);
    eprintln!("{valid} valid");
    assert!(valid >= 40, "only {valid} valid graphs");
}
