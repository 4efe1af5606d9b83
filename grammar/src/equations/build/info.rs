//! Equation building, metadata: what the `ModelInfo` records about the graph beyond names (which
//! states and bonds modulate an element).

use super::*;

/// own bonds and state (what any law reads) are not modulation.
pub(super) fn modulating_sources(b: &Builder, el: ElementId) -> Vec<SignalSource> {
    let g = b.g;
    let law = &g.elements[el].law;
    let mut out: Vec<SignalSource> = Vec::new();
    let mut seen_signals = HashSet::new();
    let mut stack: Vec<&GExpr> = match law {
        Law::Linear(e) => vec![e],
        Law::Equation { expr, .. } => vec![expr],
        Law::None => vec![],
    };
    while let Some(e) = stack.pop() {
        e.for_each_leaf(&mut |q| {
            let s = match *q {
                Quantity::Signal(s) => {
                    if seen_signals.insert(s) {
                        stack.push(&g.signals[s].expr);
                    }
                    None
                }
                Quantity::Effort(bd) => Some(SignalSource::Effort(bd.0)),
                Quantity::Flow(bd) => Some(SignalSource::Flow(bd.0)),
                Quantity::State(el) => b.state_of[el].map(|st| SignalSource::State(st.0)),
                Quantity::Integral(i) => Some(SignalSource::State(b.integral_state(i).0)),
                _ => None,
            };
            let own = match s {
                Some(SignalSource::Effort(bd) | SignalSource::Flow(bd)) => {
                    g.elements[el].bonds.contains(&BondId(bd))
                }
                Some(SignalSource::State(st)) => b.state_of[el] == Some(StateId(st)),
                None => true,
            };
            if let (Some(s), false) = (s, own) {
                if !out.contains(&s) {
                    out.push(s);
                }
            }
        });
    }
    // Through integrators too: an integrator's state is what is read, not its rate.
    out.sort_by_key(|s| match *s {
        SignalSource::State(i) => (0, i, 0),
        SignalSource::Effort(i) => (1, i, 0),
        SignalSource::Flow(i) => (1, i, 1),
    });
    out
}
