//! The evaluation functions of generated models do not allocate (the `Model`
//! contract), and neither does the interpreter once its per-thread scratch space exists.
//! Counted with a global allocator wrapper, for every model of the registry. This file
//! holds a single test so that no other test thread allocates while it counts.

use bgc_codegen_example::{registry::ENTRIES, Source};
use bgc_runtime::Model;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by one round of every evaluation function.
fn allocations_of_one_round(
    model: &dyn Model,
    x: &[f64],
    k: &[f64],
    buffers: &mut Buffers,
) -> usize {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    model.derivatives(0.3, x, k, &mut buffers.dx);
    model.instrumented(0.3, x, k, &mut buffers.dx, &mut buffers.e, &mut buffers.f);
    model.outputs(0.3, x, k, &mut buffers.y);
    model.jacobian(0.3, x, k, &mut buffers.jac);
    model.stored_energy(x, k, &mut buffers.energy);
    ALLOCATIONS.load(Ordering::Relaxed) - before
}

struct Buffers {
    dx: Vec<f64>,
    e: Vec<f64>,
    f: Vec<f64>,
    y: Vec<f64>,
    jac: Vec<f64>,
    energy: Vec<f64>,
}

fn check(label: &str, model: &dyn Model) {
    let info = model.info();
    let (n, nb, ny) = (info.states.len(), info.bonds.len(), info.outputs.len());
    let k = model.prepare(&[]);
    let mut x = vec![0.0; n];
    model.initial_state(&k, &mut x);
    let mut buffers = Buffers {
        dx: vec![0.0; n],
        e: vec![0.0; nb],
        f: vec![0.0; nb],
        y: vec![0.0; ny],
        jac: vec![0.0; n * n],
        energy: vec![0.0; n],
    };
    // The first round may set up per-thread scratch space (the interpreter).
    allocations_of_one_round(model, &x, &k, &mut buffers);
    let count = allocations_of_one_round(model, &x, &k, &mut buffers);
    assert_eq!(
        count, 0,
        "{label}: {count} allocations in one round of evaluations"
    );
}

#[test]
fn evaluations_do_not_allocate() {
    let mut checked = 0;
    for entry in ENTRIES {
        let Ok(model) = entry.model else { continue };
        check(entry.module, model);
        let system = match entry.source {
            Source::Sample(name) => bgc_codegen::samples::all()
                .into_iter()
                .find(|s| s.info.name == name)
                .unwrap(),
            Source::File(p) | Source::Random { path: p, .. } => {
                bgc_codegen::compile_file(p.as_ref(), &[]).unwrap()
            }
        };
        let interp = bgc_lang::interpret::Interpreter::new(system);
        check(&format!("interpreter of {}", entry.module), &interp);
        checked += 1;
    }
    assert!(checked > 20);
}
