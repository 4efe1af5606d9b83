//! Elaboration phase, connect: bond ends resolved to elements, bonds attached, 2-port bonds in port order.

use super::*;

impl El<'_> {
    pub(super) fn resolve_end(
        &mut self,
        path: &ast::Path,
        scope: ScopeId,
    ) -> Option<(ElementId, Option<u32>)> {
        let (ent, used) = self.walk(path, scope, true)?;
        let Entity::Element(el) = ent else {
            let mut d = Diagnostic::error(
                format!("a bond must join elements, but this is {}", ent.what()),
                path.span,
                "not an element",
            );
            if let Entity::Scope(s) = ent {
                let owner = self.scopes[s].prefix.clone();
                if let ScopeKind::Instance { ports, .. } = &self.scopes[s].kind {
                    let ports: Vec<String> = ports
                        .iter()
                        .map(|p| format!("`{owner}{}`", p.name))
                        .collect();
                    d = d.with_note(format!("bond to one of its ports: {}", ports.join(", ")));
                } else {
                    d = d.with_note(format!("bond to one of its junctions, e.g. `{owner}heave`"));
                }
            }
            self.error(d);
            return None;
        };
        match path.segments.get(used..).unwrap_or(&[]) {
            [] => Some((el, None)),
            [Segment::Port(n, sp)] => {
                if !self.elements[el].kind.is_two_port() {
                    self.error(Diagnostic::error(
                        format!(
                            "`{}` is {} {} and has no numbered ports",
                            self.elements[el].name,
                            article(self.elements[el].kind),
                            self.elements[el].kind.keyword()
                        ),
                        *sp,
                        "only TF, MTF, GY and MGY have ports 1 and 2",
                    ));
                    return None;
                }
                if *n != 1 && *n != 2 {
                    self.error(Diagnostic::error(
                        format!("a 2-port has ports 1 and 2, not {n}"),
                        *sp,
                        "no such port",
                    ));
                    return None;
                }
                Some((el, Some(*n)))
            }
            [s, ..] => {
                self.error(Diagnostic::error(
                    format!(
                        "`{}` is an element; a bond end is an element or a port `.1`/`.2`",
                        self.elements[el].name
                    ),
                    s.span(),
                    "unexpected",
                ));
                None
            }
        }
    }

    pub(super) fn connect(&mut self) {
        let pending = std::mem::take(&mut self.pending_bonds);
        for pb in &pending {
            let mut written = pb.name.as_ref();
            if written.is_some() && pb.chain.len() > 2 {
                self.error(Diagnostic::error(
                    "a named bond joins exactly two elements",
                    pb.span,
                    "this chain makes several bonds",
                ));
                // Make the bonds anyway (unnamed), so that their ends do not also
                // report missing bonds.
                written = None;
            }
            let ends: Vec<Option<(ElementId, Option<u32>)>> = pb
                .chain
                .iter()
                .map(|p| self.resolve_end(p, pb.scope))
                .collect();
            for (i, w) in ends.windows(2).enumerate() {
                let (Some((a, ap)), Some((b, bp))) = (w[0], w[1]) else {
                    continue;
                };
                let span = pb.chain[i].span.to(pb.chain[i + 1].span);
                if a == b {
                    self.error(Diagnostic::error(
                        format!("bond from `{}` to itself", self.elements[a].name),
                        span,
                        "both ends are the same element",
                    ));
                    continue;
                }
                let id = BondId(self.bonds.len());
                let name = written.map(|n| format!("{}{}", self.prefix_of(pb.scope), n.name));
                if let Some(n) = written {
                    if self
                        .declare(pb.scope, &n.name, Entity::Bond(id), n.span)
                        .is_none()
                    {
                        continue;
                    }
                }
                self.bonds.push(PBond {
                    name,
                    from: a,
                    to: b,
                    from_port: ap,
                    to_port: bp,
                    span,
                });
            }
        }
        self.attach_bonds();
    }

    /// Attaches bonds to elements, puts 2-port bonds in port order, checks counts.
    pub fn attach_bonds(&mut self) {
        for (id, b) in self.bonds.iter().enumerate() {
            let id = BondId(id);
            self.elements[b.from].attached.push((id, b.from_port));
            self.elements[b.to].attached.push((id, b.to_port));
        }
        for e in ElementId::all(self.elements.len()) {
            let el = &self.elements[e];
            let kind = el.kind;
            let n = el.attached.len();
            let bonds: Vec<BondId> = el.attached.iter().map(|(b, _)| *b).collect();
            let attached = el.attached.clone();
            let el_name = el.name.clone();
            let el_span = el.span;
            if kind.is_junction() {
                self.elements[e].bonds = bonds;
                if n < 2 {
                    let d = Diagnostic::warning(
                        format!(
                            "{}-junction `{}` has {} bond{}",
                            kind.keyword(),
                            el_name,
                            n,
                            if n == 1 { "" } else { "s" }
                        ),
                        el_span,
                        "fewer than two bonds",
                    )
                    .with_note("a junction with fewer than two bonds does nothing; remove it or connect it");
                    let sp = el_span;
                    self.once(sp, "junction", d);
                }
                continue;
            }
            let want = if kind.is_two_port() { 2 } else { 1 };
            if n != want {
                let mut d = Diagnostic::error(
                    format!(
                        "{} `{}` has {} bond{}, but {} {} has {}",
                        kind.keyword(),
                        el_name,
                        n,
                        if n == 1 { "" } else { "s" },
                        article(kind),
                        kind.keyword(),
                        if want == 1 {
                            "exactly one"
                        } else {
                            "exactly two"
                        }
                    ),
                    el_span,
                    format!("{n} bond{}", if n == 1 { "" } else { "s" }),
                );
                for b in &bonds {
                    d = d.with_label(self.bonds[*b].span, "bond");
                }
                if n > want && !kind.is_two_port() {
                    d = d.with_note(format!(
                        "to connect `{}` to several places, bond it to a junction and bond the junction to them",
                        el_name
                    ));
                }
                let sp = el_span;
                self.once(sp, "count", d);
                self.elements[e].bonds = bonds;
                continue;
            }
            if !kind.is_two_port() {
                self.elements[e].bonds = bonds;
                continue;
            }
            // Port order of a 2-port.
            let (b0, p0) = attached[0];
            let (b1, p1) = attached[1];
            let into = |b: BondId| self.bonds[b].to == e;
            let order = match (p0, p1) {
                (Some(x), Some(y)) if x == y => None,
                (Some(1), _) | (_, Some(2)) => Some([b0, b1]),
                (Some(_), _) | (_, Some(_)) => Some([b1, b0]),
                (None, None) => match (into(b0), into(b1)) {
                    (true, false) => Some([b0, b1]),
                    (false, true) => Some([b1, b0]),
                    _ => None,
                },
            };
            match order {
                Some(o) => self.elements[e].bonds = o.to_vec(),
                None => {
                    let both_in = into(b0);
                    let msg = if p0.is_some() && p0 == p1 {
                        format!(
                            "both bonds of `{}` are on port {}",
                            el_name,
                            p0.unwrap_or(0)
                        )
                    } else {
                        format!(
                            "cannot tell port 1 from port 2 of `{}`: both bonds point {} it",
                            el_name,
                            if both_in { "into" } else { "out of" }
                        )
                    };
                    let d = Diagnostic::error(msg, el_span, "ambiguous ports")
                        .with_label(self.bonds[b0].span, "bond")
                        .with_label(self.bonds[b1].span, "bond")
                        .with_note(format!(
                            "write the port at a bond end: `{0}.1` and `{0}.2` (port 1 is normally the bond pointing into the 2-port)",
                            el_name.rsplit('.').next().unwrap_or(&el_name)
                        ));
                    let sp = el_span;
                    self.once(sp, "ports", d);
                    self.elements[e].bonds = vec![b0, b1];
                }
            }
        }
    }
}
