//! The `beam` construct: a free-free Euler-Bernoulli beam as modal bond graph (rigid
//! heave and pitch, `modes` flexible modes, a 0-junction per point with one TF per
//! mode). Names and structure are fixed by the team brief; moduli are expressions of
//! run-time parameters (`beam_root`, `beam_shape`), so a parameter sweep needs no
//! recompilation.

use super::elab::{
    El, Entity, LawSrc, Member, PBond, PElement, PGroup, PParam, ScopeId, ScopeKind, Src,
};
use super::graph::*;
use crate::diagnostic::{Diagnostic, Span};
use crate::expr::{BinOp, Expr, Func};
use crate::parse::ast;
use bgc_runtime::suggest::did_you_mean;

const ARGS: [&str; 8] = ["L", "rhoA", "EI", "modes", "zeta", "s_ref", "M", "J"];

fn p(id: ParamId) -> GExpr {
    Expr::Leaf(Quantity::Param(id))
}
fn mul(a: GExpr, b: GExpr) -> GExpr {
    Expr::bin(BinOp::Mul, a, b)
}
fn div(a: GExpr, b: GExpr) -> GExpr {
    Expr::bin(BinOp::Div, a, b)
}
fn pow(a: GExpr, n: f64) -> GExpr {
    Expr::bin(BinOp::Pow, a, Expr::Num(n))
}

impl El<'_> {
    fn beam_param(
        &mut self,
        scope: ScopeId,
        name: &str,
        src: Src<GExpr>,
        span: Span,
    ) -> Option<ParamId> {
        let id = ParamId(self.params.len());
        let full = self.declare(scope, name, Entity::Param(id), span)?;
        self.params.push(PParam {
            name: full,
            src,
            default: Expr::Num(0.0),
            unit: None,
            span,
            // Generated parameters are read by generated laws (or are there to be set).
            used: true,
            // The beam statement's comment describes the beam, not each of these.
            description: None,
        });
        Some(id)
    }

    fn beam_element(
        &mut self,
        scope: ScopeId,
        name: &str,
        kind: ElementKind,
        law: Law,
        span: Span,
    ) -> Option<ElementId> {
        let id = ElementId(self.elements.len());
        let full = self.declare(scope, name, Entity::Element(id), span)?;
        self.elements.push(PElement {
            name: full,
            kind,
            src: LawSrc::Built(law),
            law: Law::None,
            attached: Vec::new(),
            bonds: Vec::new(),
            initial: None,
            initial_span: None,
            span,
            law_span: span,
            description: None,
        });
        Some(id)
    }

    fn beam_bond(&mut self, from: ElementId, to: ElementId, span: Span) {
        self.bonds.push(PBond {
            name: None,
            from,
            to,
            from_port: None,
            to_port: None,
            span,
        });
    }

    pub(super) fn expand_beam(
        &mut self,
        name: &str,
        name_span: Span,
        args: &[ast::Arg],
        points: &[ast::Point],
        span: Span,
        outer: ScopeId,
    ) {
        let mut given: std::collections::HashMap<&str, &ast::Arg> =
            std::collections::HashMap::new();
        for a in args {
            if !ARGS.contains(&a.name.name.as_str()) {
                let mut d = Diagnostic::error(
                    format!("a beam has no argument `{}`", a.name.name),
                    a.name.span,
                    "unknown argument",
                )
                .with_note(format!("beam arguments: {}", ARGS.join(", ")));
                if let Some(s) = did_you_mean(&a.name.name, ARGS) {
                    d = d.with_note(s);
                }
                self.error(d);
                continue;
            }
            if let Some(prev) = given.insert(&a.name.name, a) {
                self.error(
                    Diagnostic::error(
                        format!("`{}` is given twice", a.name.name),
                        a.name.span,
                        "again",
                    )
                    .with_label(prev.name.span, "first here"),
                );
            }
        }
        let mut missing = false;
        for req in ["L", "rhoA", "EI", "modes"] {
            if !given.contains_key(req) {
                self.error(Diagnostic::error(
                    format!("beam `{name}` needs `{req} = ...`"),
                    span,
                    "missing argument",
                ));
                missing = true;
            }
        }
        if missing {
            return;
        }
        let Some(modes) = self.const_eval(&given["modes"].value, outer) else {
            return;
        };
        if !(modes >= 0.0 && modes == modes.trunc() && modes <= 1000.0) {
            self.error(Diagnostic::error(
                format!("`modes` must be a whole number from 0 to 1000, found {modes}"),
                given["modes"].value.span,
                "not a mode count",
            ));
            return;
        }
        let modes = modes as usize;
        let prefix = format!(
            "{}{}.",
            self.scopes[self.scopes[outer].declare_into].prefix, name
        );
        let bs = self.new_scope(prefix, Some(0), ScopeKind::Beam);
        if self
            .declare(outer, name, Entity::Scope(bs), name_span)
            .is_none()
        {
            return;
        }
        let arg = |n: &str| given.get(n).map(|a| (a.value.clone(), a.span));
        let ast_src = |e: ast::Expr| Src::Ast(e, outer);
        let (le, ls) = arg("L").expect("checked");
        let Some(l) = self.beam_param(bs, "L", ast_src(le), ls) else {
            return;
        };
        let (re, rs) = arg("rhoA").expect("checked");
        let Some(rho) = self.beam_param(bs, "rhoA", ast_src(re), rs) else {
            return;
        };
        let (ee, es) = arg("EI").expect("checked");
        let Some(ei) = self.beam_param(bs, "EI", ast_src(ee), es) else {
            return;
        };
        let s_ref_src = match arg("s_ref") {
            Some((e, _)) => ast_src(e),
            None => Src::Built(div(p(l), Expr::Num(2.0))),
        };
        let Some(s_ref) =
            self.beam_param(bs, "s_ref", s_ref_src, arg("s_ref").map_or(span, |a| a.1))
        else {
            return;
        };
        let m_src = match arg("M") {
            Some((e, _)) => ast_src(e),
            None => Src::Built(mul(p(rho), p(l))),
        };
        let Some(m) = self.beam_param(bs, "M", m_src, arg("M").map_or(span, |a| a.1)) else {
            return;
        };
        let j_src = match arg("J") {
            Some((e, _)) => ast_src(e),
            None => Src::Built(div(mul(p(rho), pow(p(l), 3.0)), Expr::Num(12.0))),
        };
        let Some(j) = self.beam_param(bs, "J", j_src, arg("J").map_or(span, |a| a.1)) else {
            return;
        };
        let zeta = match arg("zeta") {
            Some((e, s)) => self.beam_param(bs, "zeta", ast_src(e), s),
            None => None,
        };

        // Rigid modes.
        let one = ElementKind::One;
        let (Some(heave), Some(pitch)) = (
            self.beam_element(bs, "heave", one, Law::None, span),
            self.beam_element(bs, "pitch", one, Law::None, span),
        ) else {
            return;
        };
        if let Some(hm) =
            self.beam_element(bs, "heave_mass", ElementKind::I, Law::Linear(p(m)), span)
        {
            self.beam_bond(heave, hm, span);
        }
        if let Some(pi) =
            self.beam_element(bs, "pitch_inertia", ElementKind::I, Law::Linear(p(j)), span)
        {
            self.beam_bond(pitch, pi, span);
        }
        // Flexible modes.
        let mut flexible: Vec<(Member, Span)> = Vec::new();
        let mut mode_j = Vec::new();
        let modal_mass = || mul(p(rho), p(l));
        for n in 1..=modes {
            // omega_n = beam_root(n)^2 * sqrt(EI / (rhoA * L^4))
            let omega = mul(
                pow(Expr::Call(Func::BeamRoot, vec![Expr::Num(n as f64)]), 2.0),
                Expr::Call(Func::Sqrt, vec![div(p(ei), mul(p(rho), pow(p(l), 4.0)))]),
            );
            let Some(mj) = self.beam_element(bs, &format!("mode[{n}]"), one, Law::None, span)
            else {
                return;
            };
            mode_j.push(mj);
            flexible.push((Member::Element(mj), span));
            if let Some(mm) = self.beam_element(
                bs,
                &format!("mode_mass[{n}]"),
                ElementKind::I,
                Law::Linear(modal_mass()),
                span,
            ) {
                self.beam_bond(mj, mm, span);
                flexible.push((Member::Element(mm), span));
            }
            let compliance = div(Expr::Num(1.0), mul(modal_mass(), pow(omega.clone(), 2.0)));
            if let Some(ms) = self.beam_element(
                bs,
                &format!("mode_spring[{n}]"),
                ElementKind::C,
                Law::Linear(compliance),
                span,
            ) {
                self.beam_bond(mj, ms, span);
                flexible.push((Member::Element(ms), span));
            }
            if let Some(z) = zeta {
                let c = mul(mul(Expr::Num(2.0), p(z)), mul(modal_mass(), omega));
                if let Some(md) = self.beam_element(
                    bs,
                    &format!("mode_damper[{n}]"),
                    ElementKind::R,
                    Law::Linear(c),
                    span,
                ) {
                    self.beam_bond(mj, md, span);
                    flexible.push((Member::Element(md), span));
                }
            }
        }
        // Points.
        for pt in points {
            let pn = &pt.name.name;
            let Some(s_p) = self.beam_param(
                bs,
                &format!("s_{pn}"),
                Src::Ast(pt.at.clone(), outer),
                pt.span,
            ) else {
                continue;
            };
            let Some(pj) = self.beam_element(bs, pn, ElementKind::Zero, Law::None, pt.name.span)
            else {
                continue;
            };
            let tf = ElementKind::TF;
            if let Some(t) = self.beam_element(
                bs,
                &format!("{pn}_heave"),
                tf,
                Law::Linear(Expr::Num(1.0)),
                pt.span,
            ) {
                self.beam_bond(pj, t, pt.span);
                self.beam_bond(t, heave, pt.span);
            }
            let arm = Expr::bin(BinOp::Sub, p(s_p), p(s_ref));
            if let Some(t) =
                self.beam_element(bs, &format!("{pn}_pitch"), tf, Law::Linear(arm), pt.span)
            {
                self.beam_bond(pj, t, pt.span);
                self.beam_bond(t, pitch, pt.span);
            }
            for (k, &mj) in mode_j.iter().enumerate() {
                let n = k + 1;
                let shape = Expr::Call(Func::BeamShape, vec![Expr::Num(n as f64), p(s_p), p(l)]);
                if let Some(t) = self.beam_element(
                    bs,
                    &format!("{pn}_mode[{n}]"),
                    tf,
                    Law::Linear(shape),
                    pt.span,
                ) {
                    self.beam_bond(pj, t, pt.span);
                    self.beam_bond(t, mj, pt.span);
                    flexible.push((Member::Element(t), pt.span));
                }
            }
        }
        let gid = self.groups.len();
        if let Some(full) = self.declare(bs, "flexible", Entity::Group(gid), span) {
            self.groups.push(PGroup {
                name: full,
                members: flexible,
                pending: Vec::new(),
                span,
            });
        }
    }
}
