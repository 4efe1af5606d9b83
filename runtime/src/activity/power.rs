//! The power balance over the measurement window, from the bonds' work integrals
//! `W_b = integral e_b f_b dt` (positive along the half arrow).
//!
//! - A source delivers `sum W_b` over its bonds leaving it minus over its bonds
//!   entering it; an I, C or R receives the opposite.
//! - Stored-energy change: per I/C element the closed form (the sum of
//!   `stored_energy_change` over its states) where every one is known, else the work
//!   it received. The difference closed form - received work is the integration error.
//! - `residual = sources - work into storage - dissipated` uses work integrals only: it
//!   vanishes, up to integration tolerance, whenever the junction structure conserves
//!   power. `residual_closed_form` uses the closed-form storage change where known.

use super::graph::Graph;
use super::report::{ElementWork, PowerBalance, StorageWork};
use crate::model::ElementKind;

pub(super) fn balance(g: &Graph) -> PowerBalance {
    let info = g.info;
    // Work received by element e through its bonds (delivered when `out`). Sums fold
    // from +0 so that an empty or zero sum reports 0, not -0.
    let through = |e: usize, out: bool| -> f64 {
        g.incidence[e]
            .iter()
            .map(|&b| {
                if (info.bonds[b].to == e) != out {
                    g.work[b]
                } else {
                    -g.work[b]
                }
            })
            .fold(0.0, |a, b| a + b)
    };
    let received = |e: usize| through(e, false);
    let mut sources = Vec::new();
    let mut storage = Vec::new();
    let mut dissipators = Vec::new();
    for (e, el) in info.elements.iter().enumerate() {
        let name = el.name.clone();
        let kind = el.kind;
        if kind.is_source() {
            sources.push(ElementWork {
                element: name,
                kind,
                work: through(e, true),
            });
        } else if kind.is_storage() {
            let work_in = received(e);
            let mut owned = info
                .states
                .iter()
                .enumerate()
                .filter(|(_, s)| s.element == Some(e))
                .map(|(i, _)| g.energy_change[i])
                .peekable();
            let closed = if owned.peek().is_some() {
                let v = owned.fold(0.0, |a, b| a + b);
                v.is_finite().then_some(v)
            } else {
                None
            };
            storage.push(StorageWork {
                element: name,
                kind,
                work_in,
                closed_form_change: closed,
                change: closed.unwrap_or(work_in),
                integration_error: closed.map(|c| c - work_in),
            });
        } else if kind == ElementKind::R {
            dissipators.push(ElementWork {
                element: name,
                kind,
                work: received(e),
            });
        }
    }
    let source_work = sources.iter().map(|s| s.work).fold(0.0, |a, b| a + b);
    let stored_change = storage.iter().map(|s| s.change).fold(0.0, |a, b| a + b);
    let stored_work = storage.iter().map(|s| s.work_in).fold(0.0, |a, b| a + b);
    let dissipated = dissipators.iter().map(|d| d.work).fold(0.0, |a, b| a + b);
    let residual = source_work - stored_work - dissipated;
    let scale: f64 = sources.iter().map(|s| s.work.abs()).fold(0.0, |a, b| a + b)
        + storage
            .iter()
            .map(|s| s.work_in.abs())
            .fold(0.0, |a, b| a + b)
        + dissipators
            .iter()
            .map(|d| d.work.abs())
            .fold(0.0, |a, b| a + b);
    PowerBalance {
        sources,
        source_work,
        storage,
        stored_change,
        stored_work,
        dissipators,
        dissipated,
        residual,
        residual_closed_form: source_work - stored_change - dissipated,
        scale,
        relative_residual: if scale > 0.0 { residual / scale } else { 0.0 },
    }
}
