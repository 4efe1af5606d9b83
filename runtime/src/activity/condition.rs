//! Conditioning of locally inactive bonds (thesis ch. 4.3, Tables 4.1 and 4.2).
//!
//! The bonds are cut into *chains*: a chain is a maximal path of bonds through 2-ports
//! that have exactly two bonds (TF, GY, MTF, MGY). A bond between two other elements
//! is a chain of one bond. Only a chain's end elements can be junctions, so a chain is
//! judged at its (at most two) junction ends, each with the RA of the chain's bond
//! adjacent to that junction:
//!
//! - inactive at both ends: the chain (its bonds and its 2-ports) is removed; this is
//!   Table 4.1 (i) "both cases apply", and Table 4.2 "both bonds inactive";
//! - inactive at one junction `J`: `J` loses the term; the far end `X` receives a
//!   modulated source: MSe with `J.e` for a 0-junction, MSf with `J.f` for a
//!   1-junction, carried through the chain's 2-ports (`e2 = n e1`, `f1 = n f2`,
//!   `e2 = r f1`, `e1 = r f2`), which the source absorbs (Table 4.2). The source keeps
//!   the half arrow of the chain's bond adjacent to `X`. When `X` is a junction this is
//!   Table 4.1 (i) case A / B; when `X` is an I, C or R, `X` becomes a trivial driven
//!   partition (Table 4.1 ii, iii);
//! - `X` a source: if the new source would impose the same variable as `X` already
//!   does (MSe onto Se/MSe, MSf onto Sf/MSf) the source is what sets `J`'s common
//!   variable, and replacing the bond would remove a model input: the bond is kept and
//!   listed in `not_conditioned`. Otherwise the source's contribution to `J` is
//!   negligible and the source becomes a trivial driven partition (a removable input).
//!
//! Chains without a junction end (e.g. Se -> I, or a ring of 2-ports) are never judged.
//!
//! Conditioning also records where each bond's effort and flow are computed in the
//! conditioned model ([`Conditioning::var_home`]), so that a signal reading `b.e` or
//! `b.f` starts from the right side of a split. A junction end imposes its common
//! variable (a 0-junction the effort, a 1-junction the flow) on the chain's bond next
//! to it, and that variable is carried along the chain (a TF keeps effort as effort, a
//! GY turns it into flow). So, for a chain inactive at one junction `J`, the variable
//! `J` imposes stays `J`'s (it is what the new source carries) on every bond of the
//! chain, and the other one is computed on the far side, by `X` and the new source. For
//! a chain removed at both ends, each variable comes from the end that imposes it:
//! from both when both do (a 1-1 bond's flow), from neither when neither does (a 1-1
//! bond's effort: the bond is gone, nothing computes it). A kept bond's variables are
//! computed in its own subgraph.

use super::graph::Graph;
use super::report::{
    ConditionedBond, HalfArrow, JudgedEnd, JunctionKind, KeptBond, Quantity, Replacement, Scenario,
    SourceKind,
};
use crate::model::ElementKind;

/// A maximal path of bonds through pass-through 2-ports.
struct Chain {
    /// Bonds from `ends[0]` to `ends[1]`.
    bonds: Vec<usize>,
    /// The 2-ports between them, in the same order.
    two_ports: Vec<usize>,
    /// End elements (adjacent to the first and last bond); `None` for a ring.
    ends: Option<[usize; 2]>,
}

/// What happened to one bond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum BondFate {
    /// Still a power bond between its ends.
    Kept,
    /// Deleted with its chain.
    Removed,
    /// Folded into a new source (a chain bond between its 2-ports, or the conditioned
    /// bond next to the inactive junction).
    Absorbed,
    /// Now joins new source `source` to the element the source feeds.
    SourceBond { source: usize },
}

pub(super) struct NewSource {
    pub name: String,
    pub attached_to: usize,
    pub absorbed: Vec<usize>,
    /// The junction whose variable modulates the source.
    pub junction: usize,
    /// `J.e` or `J.f`.
    pub carries: String,
    /// MSe (true) or MSf.
    pub imposes_effort: bool,
}

pub(super) struct Conditioning {
    pub conditioned: Vec<ConditionedBond>,
    pub kept: Vec<KeptBond>,
    /// Per element.
    pub removed: Vec<bool>,
    pub new_sources: Vec<NewSource>,
    /// Per bond.
    pub fate: Vec<BondFate>,
    /// Per bond, `[effort, flow]`: the elements of the conditioned model whose
    /// subgraphs compute that variable (see the module documentation). Empty when no
    /// element does (a removed bond's variable that neither end imposes).
    pub var_home: Vec<[Vec<usize>; 2]>,
}

/// Index into [`Conditioning::var_home`]'s pair.
const EFFORT: usize = 0;
const FLOW: usize = 1;

/// Marks, along `order` (bonds from junction `j` outwards through the 2-ports `tps`),
/// the variable `j` imposes as computed by `j`, and when `far` is given the other
/// variable as computed by `far`.
fn carry_home(
    g: &Graph,
    var_home: &mut [[Vec<usize>; 2]],
    j: usize,
    order: &[usize],
    tps: &[usize],
    far: Option<usize>,
) {
    let mut imposed = match g.junction_kind(j) {
        Some(JunctionKind::Zero) => EFFORT,
        _ => FLOW,
    };
    for (i, &b) in order.iter().enumerate() {
        if !var_home[b][imposed].contains(&j) {
            var_home[b][imposed].push(j);
        }
        if let Some(x) = far {
            var_home[b][1 - imposed] = vec![x];
        }
        if let Some(&tp) = tps.get(i) {
            if matches!(g.kind(tp), ElementKind::GY | ElementKind::MGY) {
                imposed = 1 - imposed;
            }
        }
    }
}

fn chains(g: &Graph) -> Vec<Chain> {
    let nb = g.info.bonds.len();
    let mut seen = vec![false; nb];
    let mut out = Vec::new();
    for b0 in 0..nb {
        if !g.valid[b0] || seen[b0] {
            continue;
        }
        seen[b0] = true;
        // Walk from each side of b0 through pass-through 2-ports.
        let mut sides: [(Vec<usize>, Vec<usize>, Option<usize>); 2] =
            [(vec![], vec![], None), (vec![], vec![], None)];
        let mut ring = false;
        for (side, start) in [g.info.bonds[b0].from, g.info.bonds[b0].to]
            .into_iter()
            .enumerate()
        {
            let (bonds, tps, end) = &mut sides[side];
            let (mut cur_b, mut cur_e) = (b0, start);
            loop {
                if !g.pass_through(cur_e) {
                    *end = Some(cur_e);
                    break;
                }
                let next = g.incidence[cur_e]
                    .iter()
                    .copied()
                    .find(|&x| x != cur_b)
                    .unwrap_or(cur_b);
                if seen[next] {
                    ring = true;
                    break;
                }
                seen[next] = true;
                tps.push(cur_e);
                bonds.push(next);
                cur_e = g.other_end(next, cur_e);
                cur_b = next;
            }
            if ring {
                break;
            }
        }
        let [(lb, lt, le), (rb, rt, re)] = sides;
        let mut bonds: Vec<usize> = lb.into_iter().rev().collect();
        bonds.push(b0);
        bonds.extend(rb);
        let mut two_ports: Vec<usize> = lt.into_iter().rev().collect();
        two_ports.extend(rt);
        let ends = match (ring, le, re) {
            (false, Some(a), Some(b)) => Some([a, b]),
            _ => None,
        };
        out.push(Chain {
            bonds,
            two_ports,
            ends,
        });
    }
    out
}

/// A source value as a product: `num * base / den`.
struct Value {
    quantity: Quantity,
    base: String,
    num: Vec<String>,
    den: Vec<String>,
}

impl Value {
    fn text(&self) -> String {
        let mut s = String::new();
        for n in &self.num {
            s.push_str(n);
            s.push_str(" * ");
        }
        s.push_str(&self.base);
        for d in &self.den {
            s.push_str(" / ");
            s.push_str(d);
        }
        s
    }

    /// Carries the imposed variable through 2-port `tp`, entering at `port`.
    fn through(&mut self, g: &Graph, tp: usize, port: u8) {
        let name = g.name(tp);
        match g.kind(tp) {
            ElementKind::TF | ElementKind::MTF => {
                let n = format!("{name}.n");
                // e2 = n e1, f1 = n f2.
                match (self.quantity, port) {
                    (Quantity::Effort, 1) | (Quantity::Flow, 2) => self.num.push(n),
                    _ => self.den.push(n),
                }
            }
            _ => {
                let r = format!("{name}.r");
                // e2 = r f1, e1 = r f2 on either port: an imposed flow f gives the
                // effort r f on the other port, an imposed effort e the flow e / r.
                match self.quantity {
                    Quantity::Flow => {
                        self.num.push(r);
                        self.quantity = Quantity::Effort;
                    }
                    Quantity::Effort => {
                        self.den.push(r);
                        self.quantity = Quantity::Flow;
                    }
                }
            }
        }
    }
}

pub(super) fn condition(g: &Graph) -> Conditioning {
    let ne = g.info.elements.len();
    let nb = g.info.bonds.len();
    let mut c = Conditioning {
        conditioned: Vec::new(),
        kept: Vec::new(),
        removed: vec![false; ne],
        new_sources: Vec::new(),
        fate: vec![BondFate::Kept; nb],
        var_home: (0..nb)
            .map(|b| {
                let home = if g.valid[b] {
                    vec![g.info.bonds[b].from]
                } else {
                    vec![]
                };
                [home.clone(), home]
            })
            .collect(),
    };
    for chain in chains(g) {
        let Some(ends) = chain.ends else { continue };
        let first = chain.bonds[0];
        let last = *chain.bonds.last().expect("a chain has a bond");
        let judged: Vec<(usize, usize, usize)> = [(0, ends[0], first), (1, ends[1], last)]
            .into_iter()
            .filter(|&(_, e, _)| g.junction_kind(e).is_some())
            .collect();
        let judge = |&(_, j, b): &(usize, usize, usize)| JudgedEnd {
            junction: g.name(j).to_string(),
            bond: g.bond_name(b).to_string(),
            ra: g.ra(j, b),
            inactive: g.inactive(j, b),
        };
        let judged_ends: Vec<JudgedEnd> = judged.iter().map(judge).collect();
        let inactive: Vec<&(usize, usize, usize)> = judged
            .iter()
            .filter(|&&(_, j, b)| g.inactive(j, b))
            .collect();
        let bond_names = |order: &[usize]| -> Vec<String> {
            order.iter().map(|&b| g.bond_name(b).to_string()).collect()
        };
        let scenario_for = |x: usize| {
            if g.kind(x).is_source() {
                Scenario::SourceBond
            } else if !chain.two_ports.is_empty() {
                Scenario::TwoPort
            } else if g.junction_kind(x).is_some() {
                Scenario::InternalBond
            } else {
                Scenario::ExternalElement
            }
        };
        match inactive.len() {
            0 => {}
            2 => {
                for &b in &chain.bonds {
                    c.fate[b] = BondFate::Removed;
                }
                for &tp in &chain.two_ports {
                    c.removed[tp] = true;
                }
                for &b in &chain.bonds {
                    c.var_home[b] = [vec![], vec![]];
                }
                let reversed: Vec<usize> = chain.bonds.iter().rev().copied().collect();
                let reversed_tps: Vec<usize> = chain.two_ports.iter().rev().copied().collect();
                carry_home(
                    g,
                    &mut c.var_home,
                    ends[0],
                    &chain.bonds,
                    &chain.two_ports,
                    None,
                );
                carry_home(g, &mut c.var_home, ends[1], &reversed, &reversed_tps, None);
                let elements: Vec<String> = chain
                    .two_ports
                    .iter()
                    .map(|&tp| g.name(tp).to_string())
                    .collect();
                let scenario = if chain.two_ports.is_empty() {
                    Scenario::InternalBond
                } else {
                    Scenario::TwoPort
                };
                let what = if elements.is_empty() {
                    String::new()
                } else {
                    format!(" with {}", elements.join(", "))
                };
                let description = format!(
                    "{} inactive at {} (RA {}) and at {} (RA {}): removed{what}",
                    bond_names(&chain.bonds).join(", "),
                    junction_label(g, judged[0].1),
                    fmt_ra(judged_ends[0].ra),
                    junction_label(g, judged[1].1),
                    fmt_ra(judged_ends[1].ra),
                );
                c.conditioned.push(ConditionedBond {
                    bonds: bond_names(&chain.bonds),
                    scenario,
                    ends: judged_ends,
                    replacement: Replacement::Removed { elements },
                    description,
                });
            }
            _ => {
                let &(side, j, near_bond) = inactive[0];
                let x = ends[1 - side];
                // Bonds and 2-ports in order from J outwards.
                let (order, tps): (Vec<usize>, Vec<usize>) = if side == 0 {
                    (chain.bonds.clone(), chain.two_ports.clone())
                } else {
                    (
                        chain.bonds.iter().rev().copied().collect(),
                        chain.two_ports.iter().rev().copied().collect(),
                    )
                };
                let far_bond = *order.last().expect("a chain has a bond");
                let jk = g.junction_kind(j).expect("judged ends are junctions");
                let (quantity, var) = match jk {
                    JunctionKind::Zero => (Quantity::Effort, "e"),
                    JunctionKind::One => (Quantity::Flow, "f"),
                };
                let carries = format!("{}.{var}", g.name(j));
                let mut value = Value {
                    quantity,
                    base: carries.clone(),
                    num: vec![],
                    den: vec![],
                };
                for (i, &tp) in tps.iter().enumerate() {
                    value.through(g, tp, g.port(tp, order[i]));
                }
                let source = match value.quantity {
                    Quantity::Effort => SourceKind::MSe,
                    Quantity::Flow => SourceKind::MSf,
                };
                let ra = g.ra(j, near_bond);
                let x_kind = g.kind(x);
                if x_kind.is_source() {
                    let x_sets_effort = matches!(x_kind, ElementKind::Se | ElementKind::MSe);
                    if x_sets_effort == (source == SourceKind::MSe) {
                        let var = if x_sets_effort { "effort" } else { "flow" };
                        c.kept.push(KeptBond {
                            bond: g.bond_name(near_bond).to_string(),
                            junction: g.name(j).to_string(),
                            ra,
                            reason: format!(
                                "{} {} imposes the {var} this bond carries into {}; replacing the bond would remove a model input",
                                x_kind.keyword(),
                                g.name(x),
                                g.name(j)
                            ),
                        });
                        continue;
                    }
                }
                let src_index = c.new_sources.len();
                let name = format!("{source:?}[{}]", g.bond_name(near_bond));
                for &b in &order {
                    c.fate[b] = BondFate::Absorbed;
                }
                c.fate[far_bond] = BondFate::SourceBond { source: src_index };
                for &b in &order {
                    c.var_home[b] = [vec![], vec![]];
                }
                carry_home(g, &mut c.var_home, j, &order, &tps, Some(x));
                let half_arrow = if g.info.bonds[far_bond].to == x {
                    HalfArrow::SourceToElement
                } else {
                    HalfArrow::ElementToSource
                };
                let driven_element = (g.junction_kind(x).is_none()).then(|| g.name(x).to_string());
                let value_text = value.text();
                let arrow = match half_arrow {
                    HalfArrow::SourceToElement => format!("{name} -> {}", g.name(x)),
                    HalfArrow::ElementToSource => format!("{} -> {name}", g.name(x)),
                };
                let absorbed_names: Vec<String> =
                    tps.iter().map(|&tp| g.name(tp).to_string()).collect();
                let mut description = format!(
                    "{} inactive at {} (RA {}): {arrow} with {} = {value_text}",
                    bond_names(&order).join(", "),
                    junction_label(g, j),
                    fmt_ra(ra),
                    match source {
                        SourceKind::MSe => "e",
                        SourceKind::MSf => "f",
                    },
                );
                if !absorbed_names.is_empty() {
                    description.push_str(&format!(" (absorbs {})", absorbed_names.join(", ")));
                }
                if let Some(d) = &driven_element {
                    description.push_str(&format!(
                        "; {} {d} is a trivial driven partition, removable",
                        x_kind.keyword()
                    ));
                }
                c.new_sources.push(NewSource {
                    name: name.clone(),
                    attached_to: x,
                    absorbed: tps.clone(),
                    junction: j,
                    carries: carries.clone(),
                    imposes_effort: source == SourceKind::MSe,
                });
                c.conditioned.push(ConditionedBond {
                    bonds: bond_names(&order),
                    scenario: scenario_for(x),
                    ends: if side == 0 {
                        judged_ends
                    } else {
                        judged_ends.into_iter().rev().collect()
                    },
                    replacement: Replacement::ModulatedSource {
                        name,
                        source,
                        value: value_text,
                        modulating_junction: g.name(j).to_string(),
                        quantity,
                        absorbed: absorbed_names,
                        attached_to: g.name(x).to_string(),
                        bond: g.bond_name(far_bond).to_string(),
                        half_arrow,
                        driven_element,
                    },
                    description,
                });
            }
        }
    }
    c
}

/// `0-junction J` / `1-junction J`.
fn junction_label(g: &Graph, j: usize) -> String {
    let sym = g.junction_kind(j).map_or("?", |k| k.symbol());
    format!("{sym}-junction {}", g.name(j))
}

/// RA with enough digits to compare against a threshold and to tell small ones
/// apart: four decimals from 0.01 up, three significant digits below (`0.00490`,
/// `0.000250`), scientific below 1e-4 (`2.50e-5`), and `0` for zero.
pub(super) fn fmt_ra(ra: f64) -> String {
    let a = ra.abs();
    if a == 0.0 {
        "0".to_string()
    } else if a >= 0.01 || !a.is_finite() {
        format!("{ra:.4}")
    } else if a >= 1e-4 {
        // Three significant digits: 2 after the leading one.
        let decimals = (2.0 - a.log10().floor()) as usize;
        format!("{ra:.decimals$}")
    } else {
        format!("{ra:.2e}")
    }
}
