//! Elaboration phase, compile-time evaluation: `const` expressions, folded with the meaning of every
//! operator in `crate::expr::semantics`.

use super::*;

impl El<'_> {
    pub(in crate::elaborate) fn const_eval(
        &mut self,
        e: &ast::Expr,
        scope: ScopeId,
    ) -> Option<f64> {
        use ast::ExprKind as K;
        match &e.kind {
            K::Num(v) => Some(*v),
            K::Neg(a) => Some(-self.const_eval(a, scope)?),
            K::Not(a) => Some(semantics::apply_not(self.const_eval(a, scope)?)),
            K::Bin(op, a, b) => {
                let x = self.const_eval(a, scope);
                let y = self.const_eval(b, scope);
                Some(semantics::apply_bin_known(*op, x?, y?))
            }
            K::Call(f, args) => {
                let vals: Vec<Option<f64>> =
                    args.iter().map(|a| self.const_eval(a, scope)).collect();
                if f.name == "if" && args.len() == 3 {
                    let v: Option<Vec<f64>> = vals.into_iter().collect();
                    let v = v?;
                    return Some(semantics::select(v[0], || v[1], || v[2]));
                }
                let Some(func) = Func::from_name(&f.name) else {
                    self.error(Diagnostic::error(
                        format!("`{}` cannot be evaluated at compile time", f.name),
                        f.span,
                        "not a compile-time function",
                    ));
                    return None;
                };
                if func.arity() != args.len() {
                    self.arity_error(func, f.span, args.len());
                    return None;
                }
                let v: Option<Vec<f64>> = vals.into_iter().collect();
                Some(semantics::apply_func(func, &v?))
            }
            K::Path(p) => {
                let (ent, used) = self.walk(p, scope, false)?;
                if used < p.segments.len() {
                    self.error(Diagnostic::error(
                        "a compile-time value must be a number, a `const` or a loop variable",
                        p.span,
                        "not a constant",
                    ));
                    return None;
                }
                match ent {
                    Entity::Const(v) => Some(v),
                    other => {
                        self.error(
                            Diagnostic::error(
                                format!("this must be known at compile time, but it is {}", other.what()),
                                p.span,
                                "not a `const`",
                            )
                            .with_note("loop bounds, indices, beam `modes` and inline tables need `const`s"),
                        );
                        None
                    }
                }
            }
        }
    }

    pub(super) fn arity_error(&mut self, func: Func, span: Span, found: usize) {
        let n = func.arity();
        self.once(
            span,
            "arity",
            Diagnostic::error(
                format!(
                    "`{}` takes {n} argument{}, found {found}",
                    func.name(),
                    if n == 1 { "" } else { "s" }
                ),
                span,
                format!("called with {found}"),
            ),
        );
    }
}
