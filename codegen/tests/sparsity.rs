//! The Jacobian's structural pattern and its column groups on the chain of masses
//! (`models/chain.bg`): a banded system, whose group count must not grow with the
//! chain, and whose groups must be structurally orthogonal. (That the pattern misses
//! no entry of the Jacobian, and that the compressed Jacobian equals the dense one,
//! is checked on every registry model by the differential tests.)

use bgc_lang::equations::sparsity::jacobian_pattern;
use bgc_runtime::sparsity::ColumnGroups;
use std::path::Path;

fn chain(n: usize) -> bgc_lang::equations::System {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/chain.bg");
    bgc_codegen::compile_file(&path, &[("n".to_string(), n as f64)]).unwrap()
}

#[test]
fn the_chain_needs_a_few_groups_at_any_length() {
    let mut counts = Vec::new();
    for n in [10, 100, 1000] {
        let system = chain(n);
        let states = system.states.len();
        let p = jacobian_pattern(&system, &system.steps).expect("a pattern");
        let p = p.as_ref();
        assert!(p.is_valid(states), "n = {n}");
        // Banded: each derivative reads a few neighbouring states.
        assert!(p.nnz() <= 5 * states, "n = {n}: {} nonzeros", p.nnz());
        let groups = ColumnGroups::colour(p);
        assert!(groups.is_orthogonal(p), "n = {n}");
        // No two columns of one group share a row, checked directly.
        for i in 0..states {
            let mut seen: Vec<usize> = p.row(i).iter().map(|&j| groups.colour[j]).collect();
            seen.sort_unstable();
            let before = seen.len();
            seen.dedup();
            assert_eq!(seen.len(), before, "n = {n}: row {i} meets a group twice");
        }
        counts.push(groups.count);
    }
    assert!(counts[0] <= 6, "{counts:?}");
    assert!(counts.iter().all(|&c| c == counts[0]), "{counts:?}");
}

#[test]
fn a_derivative_depends_on_the_states_its_equations_read() {
    // Mass 1 of the chain: its momentum's rate is the force minus the first link's
    // effort, so it reads the first spring's displacement and both masses' momenta.
    let system = chain(3);
    let p = jacobian_pattern(&system, &system.steps).unwrap();
    let name = |j: usize| system.info.states[j].name.as_str();
    let row0: Vec<&str> = p.as_ref().row(0).iter().map(|&j| name(j)).collect();
    assert_eq!(system.info.states[0].name, "mass[1].p");
    assert!(row0.contains(&"spring[2].q"), "{row0:?}");
    assert!(!row0.contains(&"wall.q"), "{row0:?}");
}
