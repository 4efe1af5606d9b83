//! Elaboration phase, names: looking names up through the scopes (hierarchical paths, ports).

use super::*;

impl El<'_> {
    /// Looks a single name up through the scope chain.
    pub(super) fn lookup(&self, scope: ScopeId, name: &str) -> Option<Decl> {
        let mut s = Some(scope);
        while let Some(id) = s {
            if let Some(d) = self.scopes[id].names.get(name) {
                return Some(d.clone());
            }
            s = self.scopes[id].parent;
        }
        None
    }

    /// Every name visible from `scope` (for "did you mean").
    pub(super) fn visible(&self, scope: ScopeId) -> Vec<String> {
        let mut out = Vec::new();
        let mut s = Some(scope);
        while let Some(id) = s {
            out.extend(self.scopes[id].names.keys().cloned());
            s = self.scopes[id].parent;
        }
        out
    }

    pub(super) fn unknown(
        &mut self,
        name: &str,
        span: Span,
        candidates: Vec<String>,
        context: &str,
    ) {
        let mut d = Diagnostic::error(
            format!("unknown name `{name}`{context}"),
            span,
            "not declared",
        );
        if let Some(s) = did_you_mean(name, candidates.iter().map(String::as_str)) {
            d = d.with_note(s);
        }
        if self
            .outputs
            .iter()
            .any(|o| o.name.rsplit('.').next() == Some(name))
        {
            d = d.with_note(format!(
                "`{name}` is an output; outputs cannot be read, declare a `signal` and output it"
            ));
        }
        self.once(span, "unknown", d);
    }

    /// Follows a dotted path as far as it names declared things. Returns the entity
    /// reached and how many segments that took. `for_bond`: members of an instance
    /// must be its ports.
    pub(super) fn walk(
        &mut self,
        path: &ast::Path,
        scope: ScopeId,
        for_bond: bool,
    ) -> Option<(Entity, usize)> {
        let Some(Segment::Name(first)) = path.segments.first() else {
            self.error(Diagnostic::error(
                "a name cannot start with a number",
                path.span,
                "here",
            ));
            return None;
        };
        let name = self.decl_name(first, scope)?;
        let Some(decl) = self.lookup(scope, &name) else {
            let cands = self.visible(scope);
            self.unknown(&name, first.span, cands, "");
            return None;
        };
        let mut entity = decl.entity;
        let mut used = 1;
        while let (Entity::Scope(s), Some(seg)) = (entity, path.segments.get(used)) {
            let Segment::Name(n) = seg else { break };
            let key = self.decl_name(n, scope)?;
            let Some(d) = self.scopes[s].names.get(&key).cloned() else {
                let cands: Vec<String> = self.scopes[s].names.keys().cloned().collect();
                let owner = self.scopes[s].prefix.trim_end_matches('.').to_string();
                self.unknown(&key, n.span, cands, &format!(" in `{owner}`"));
                return None;
            };
            if for_bond {
                if let Entity::Element(e) = d.entity {
                    let (is_port, ports) = match &self.scopes[s].kind {
                        ScopeKind::Instance { ports, .. } => (
                            ports.iter().any(|p| p.name == key),
                            ports.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
                        ),
                        ScopeKind::Beam => (self.elements[e].kind.is_junction(), Vec::new()),
                        _ => (true, Vec::new()),
                    };
                    if !is_port {
                        let owner = self.scopes[s].prefix.trim_end_matches('.').to_string();
                        let mut d = Diagnostic::error(
                            format!("`{key}` is not a port of `{owner}`"),
                            n.span,
                            "not a port",
                        );
                        d = if ports.is_empty() {
                            d.with_note(
                                "a beam is bonded at its junctions (points, heave, pitch, modes)",
                            )
                        } else {
                            d.with_note(format!("its ports are: {}", ports.join(", ")))
                        };
                        self.error(d);
                        return None;
                    }
                }
            }
            entity = d.entity;
            used += 1;
        }
        Some((entity, used))
    }
}
