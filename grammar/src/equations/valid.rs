//! The guarantees of a [`System`] (listed in [`super::ir`] and [`super`]), checked:
//! [`super::derive_with`] calls [`System::validate`] in debug builds, and the tests
//! call it on every derived system. A failure is a bug of the equation builder, never
//! of the model.
//!
//! Checked: every index in range; every bond effort and flow and every derivative
//! assigned exactly once in `steps`, no variable assigned twice; every step reading
//! only what earlier steps assigned (a linear block not reading its own unknowns in
//! its coefficients); outputs assigned by `output_steps`; no sub-expression of a step
//! that depends on parameters alone (those are constants); parameter defaults reading
//! only earlier parameters, constants only parameters and earlier constants, initial
//! states only parameters and constants, energies also states; `info` aligned with
//! the parameters, states, bonds and outputs.

use super::ir::{IrExpr, Leaf, Step, System, VarId};
use crate::expr::Expr;

/// What an expression may read.
#[derive(Clone, Copy)]
struct Allowed {
    params: usize,
    constants: usize,
    states: bool,
    /// Variables and time (the steps); otherwise neither.
    dynamic: bool,
}

impl System {
    /// Every broken guarantee, one message each; `Ok` when there is none.
    pub fn validate(&self) -> Result<(), Vec<String>> {
        let mut errs = Vec::new();
        let s = self;
        let nv = s.vars.len();
        let label = |v: VarId| {
            if v.0 < nv {
                s.var_label(v)
            } else {
                format!("variable {v} (of {nv})")
            }
        };
        let mut assigned = vec![0usize; nv];
        let dynamic = Allowed {
            params: s.params.len(),
            constants: s.constants.len(),
            states: true,
            dynamic: true,
        };
        let check_steps = |steps: &[Step], assigned: &mut Vec<usize>, errs: &mut Vec<_>| {
            for step in steps {
                match step {
                    Step::Assign { var, expr, origin } => {
                        s.check_reads(expr, dynamic, assigned, &origin.what, errs);
                        if let Some(e) = fixed_subexpression(expr) {
                            errs.push(format!("{}: `{e:?}` is not hoisted", origin.what));
                        }
                        match assigned.get_mut(var.0) {
                            Some(n) => *n += 1,
                            None => errs.push(format!("{}: assigns {}", origin.what, label(*var))),
                        }
                    }
                    Step::Linear {
                        unknowns,
                        matrix,
                        rhs,
                        origin,
                    } => {
                        let n = unknowns.len();
                        if matrix.len() != n
                            || rhs.len() != n
                            || matrix.iter().any(|r| r.len() != n)
                        {
                            errs.push(format!("{}: the linear block is not {n}x{n}", origin.what));
                        }
                        for e in matrix.iter().flatten().chain(rhs) {
                            s.check_reads(e, dynamic, assigned, &origin.what, errs);
                            if let Some(e) = fixed_subexpression(e) {
                                errs.push(format!("{}: `{e:?}` is not hoisted", origin.what));
                            }
                        }
                        for &u in unknowns {
                            match assigned.get_mut(u.0) {
                                Some(n) => *n += 1,
                                None => {
                                    errs.push(format!("{}: solves for {}", origin.what, label(u)))
                                }
                            }
                        }
                    }
                }
            }
        };
        check_steps(&s.steps, &mut assigned, &mut errs);
        let once = |v: VarId, what: &str, assigned: &[usize], errs: &mut Vec<String>| match assigned
            .get(v.0)
        {
            Some(1) => {}
            Some(n) => errs.push(format!("{what} ({}) assigned {n} times", label(v))),
            None => errs.push(format!("{what} is {}", label(v))),
        };
        if s.bonds.len() != s.info.bonds.len() {
            errs.push(format!(
                "{} bonds' variables for {} bonds",
                s.bonds.len(),
                s.info.bonds.len()
            ));
        }
        for (b, bv) in s.bonds.iter().enumerate() {
            once(
                bv.effort,
                &format!("the effort of bond {b}"),
                &assigned,
                &mut errs,
            );
            once(
                bv.flow,
                &format!("the flow of bond {b}"),
                &assigned,
                &mut errs,
            );
        }
        for st in &s.states {
            once(st.derivative, &st.origin.what, &assigned, &mut errs);
        }
        check_steps(&s.output_steps, &mut assigned, &mut errs);
        for (v, &n) in assigned.iter().enumerate() {
            if n > 1 {
                errs.push(format!("{} assigned {n} times", label(VarId(v))));
            }
        }
        if s.outputs.len() != s.info.outputs.len() {
            errs.push(format!(
                "{} output variables for {} outputs",
                s.outputs.len(),
                s.info.outputs.len()
            ));
        }
        for (i, &o) in s.outputs.iter().enumerate() {
            once(o, &format!("output {i}"), &assigned, &mut errs);
        }
        let fixed = |params, constants, states| Allowed {
            params,
            constants,
            states,
            dynamic: false,
        };
        for (i, p) in s.params.iter().enumerate() {
            let what = format!("the default of parameter {i}");
            s.check_reads(&p.default, fixed(i, 0, false), &assigned, &what, &mut errs);
        }
        for (i, c) in s.constants.iter().enumerate() {
            let allowed = fixed(s.params.len(), i, false);
            s.check_reads(&c.expr, allowed, &assigned, &c.name, &mut errs);
        }
        for st in &s.states {
            let what = format!("the initial value of {}", st.origin.what);
            let allowed = fixed(s.params.len(), s.constants.len(), false);
            s.check_reads(&st.initial, allowed, &assigned, &what, &mut errs);
            if let Some(e) = &st.energy {
                let what = format!("the energy of {}", st.origin.what);
                let allowed = fixed(s.params.len(), s.constants.len(), true);
                s.check_reads(e, allowed, &assigned, &what, &mut errs);
            }
        }
        if s.info.states.len() != s.states.len() {
            errs.push(format!(
                "{} states described for {} states",
                s.info.states.len(),
                s.states.len()
            ));
        }
        if s.info.parameters.len() != s.params.len() {
            errs.push(format!(
                "{} parameters described for {} parameters",
                s.info.parameters.len(),
                s.params.len()
            ));
        }
        if errs.is_empty() {
            Ok(())
        } else {
            Err(errs)
        }
    }

    /// Reports every leaf (and table) of `e` that `allowed` and the variables
    /// `assigned` so far do not permit.
    fn check_reads(
        &self,
        e: &IrExpr,
        allowed: Allowed,
        assigned: &[usize],
        what: &str,
        errs: &mut Vec<String>,
    ) {
        e.for_each_leaf(&mut |l| match *l {
            Leaf::Var(v) if !allowed.dynamic => errs.push(format!("{what} reads variable {v}")),
            Leaf::Var(v) => {
                if assigned.get(v.0).copied().unwrap_or(0) == 0 {
                    let name = if v.0 < self.vars.len() {
                        self.var_label(v)
                    } else {
                        format!("variable {v} (of {})", self.vars.len())
                    };
                    errs.push(format!("{what} reads `{name}` before it is assigned"));
                }
            }
            Leaf::Time if !allowed.dynamic => errs.push(format!("{what} reads time")),
            Leaf::Time => {}
            Leaf::Param(i) if i.0 >= allowed.params => errs.push(format!(
                "{what} reads parameter {i} (allowed: {})",
                allowed.params
            )),
            Leaf::Const(i) if i.0 >= allowed.constants => errs.push(format!(
                "{what} reads constant {i} (allowed: {})",
                allowed.constants
            )),
            Leaf::State(i) if !allowed.states || i.0 >= self.states.len() => {
                errs.push(format!("{what} reads state {i}"))
            }
            Leaf::Param(_) | Leaf::Const(_) | Leaf::State(_) => {}
        });
        let mut tables = Vec::new();
        collect_tables(e, &mut tables);
        for t in tables {
            if t >= self.tables.len() {
                errs.push(format!("{what} reads table {t} (of {})", self.tables.len()));
            }
        }
    }
}

fn collect_tables(e: &IrExpr, out: &mut Vec<usize>) {
    match e {
        Expr::Num(_) | Expr::Leaf(_) => {}
        Expr::Table(t, a) => {
            out.push(*t);
            collect_tables(a, out);
        }
        Expr::Neg(a) | Expr::Not(a) => collect_tables(a, out),
        Expr::Bin(_, a, b) => {
            collect_tables(a, out);
            collect_tables(b, out);
        }
        Expr::Call(_, args) => args.iter().for_each(|a| collect_tables(a, out)),
        Expr::If(c, a, b) => {
            collect_tables(c, out);
            collect_tables(a, out);
            collect_tables(b, out);
        }
    }
}

/// A non-leaf sub-expression that reads parameters or constants and nothing else
/// (it should have been hoisted into a constant), if there is one.
fn fixed_subexpression(e: &IrExpr) -> Option<&IrExpr> {
    let mut fixed = false;
    let mut other = false;
    e.for_each_leaf(&mut |l| match l {
        Leaf::Param(_) | Leaf::Const(_) => fixed = true,
        _ => other = true,
    });
    if fixed && !other && !matches!(e, Expr::Leaf(_) | Expr::Num(_)) {
        return Some(e);
    }
    match e {
        Expr::Num(_) | Expr::Leaf(_) => None,
        Expr::Neg(a) | Expr::Not(a) | Expr::Table(_, a) => fixed_subexpression(a),
        Expr::Bin(_, a, b) => fixed_subexpression(a).or_else(|| fixed_subexpression(b)),
        Expr::Call(_, args) => args.iter().find_map(fixed_subexpression),
        Expr::If(c, a, b) => fixed_subexpression(c)
            .or_else(|| fixed_subexpression(a))
            .or_else(|| fixed_subexpression(b)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::equations::ir::ParamId;
    use crate::equations::samples;
    use crate::expr::BinOp;

    fn broken(change: impl FnMut(&mut System), expected: &str) {
        broken_in(samples::all(), change, expected);
    }

    fn broken_in(systems: Vec<System>, mut change: impl FnMut(&mut System), expected: &str) {
        for mut s in systems {
            assert_eq!(s.validate(), Ok(()), "{}: valid before", s.info.name);
            change(&mut s);
            let errs = s.validate().expect_err("broken");
            assert!(
                errs.iter().any(|e| e.contains(expected)),
                "{}: expected `{expected}` in {errs:?}",
                s.info.name
            );
        }
    }

    #[test]
    fn the_samples_are_valid() {
        for s in samples::all() {
            assert_eq!(s.validate(), Ok(()), "{}", s.info.name);
        }
    }

    #[test]
    fn a_missing_step_is_reported() {
        broken(|s| drop(s.steps.remove(0)), "");
        // The last step assigns something that must be assigned once.
        broken(
            |s| {
                s.steps.pop();
            },
            "assigned 0 times",
        );
    }

    #[test]
    fn a_step_assigned_twice_is_reported() {
        broken(
            |s| {
                let last = s.steps.last().unwrap().clone();
                s.steps.push(last);
            },
            "times",
        );
    }

    #[test]
    fn a_step_reading_a_later_one_is_reported() {
        broken(|s| s.steps.reverse(), "before it is assigned");
    }

    #[test]
    fn an_unhoisted_parameter_expression_is_reported() {
        broken_in(
            vec![samples::msd()],
            |s| {
                let p = Expr::bin(
                    BinOp::Mul,
                    Expr::leaf(Leaf::Param(ParamId(0))),
                    Expr::num(2.0),
                );
                if let Some(Step::Assign { expr, .. }) = s.steps.first_mut() {
                    *expr = Expr::bin(BinOp::Add, expr.clone(), p);
                }
            },
            "not hoisted",
        );
    }

    #[test]
    fn out_of_range_indices_are_reported_not_a_panic() {
        broken_in(
            vec![samples::msd()],
            |s| s.params[0].default = Expr::leaf(Leaf::Param(ParamId(99))),
            "reads parameter 99",
        );
        broken_in(
            vec![samples::msd()],
            |s| s.bonds[0].effort = VarId(10_000),
            "variable 10000",
        );
        broken_in(
            vec![samples::msd()],
            |s| s.info.parameters.clear(),
            "parameters described",
        );
    }
}
