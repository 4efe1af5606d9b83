//! Elaboration phase, checks: what the whole model must satisfy once everything is resolved.

use super::*;

impl El<'_> {
    pub(super) fn check_ports(&mut self) {
        for s in 0..self.scopes.len() {
            let ScopeKind::Instance {
                ports,
                span,
                submodel,
                ..
            } = &self.scopes[s].kind
            else {
                continue;
            };
            let prefix = self.scopes[s].prefix.clone();
            let (ports, span, submodel) = (ports.clone(), *span, submodel.clone());
            for p in ports {
                let Some(Decl {
                    entity: Entity::Element(e),
                    ..
                }) = self.scopes[s].names.get(&p.name).cloned()
                else {
                    continue;
                };
                let outside = self.elements[e].attached.iter().any(|(b, _)| {
                    let b = &self.bonds[*b];
                    let other = if b.from == e { b.to } else { b.from };
                    !self.elements[other].name.starts_with(&prefix)
                });
                if !outside {
                    self.error(
                        Diagnostic::error(
                            format!(
                                "port `{}` of `{}` is not connected",
                                p.name,
                                prefix.trim_end_matches('.')
                            ),
                            span,
                            format!("no bond to `{}{}`", prefix, p.name),
                        )
                        .with_label(p.span, format!("port of submodel `{submodel}`"))
                        .with_note(format!("bond it, e.g. `x -> {}{};`", prefix, p.name)),
                    );
                }
            }
        }
    }
}
