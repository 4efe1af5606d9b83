//! Causality assignment (SCAP).
