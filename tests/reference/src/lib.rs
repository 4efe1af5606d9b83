//! Hand-written implementations of the reference models, written from
//! `shared/docs/models.md` and textbook state equations, not from the bond graph.
//! They implement `bgc_runtime::Model`, so the same runtime integrates them and the
//! tests compare them with what bgc generates.

pub mod beam_vehicle;
pub mod msd;
pub mod truck;
