//! A readable listing of a [`System`]: one assignment a line, in the modeller's names
//! (`spring.e = spring.q / c_spring_C`, `d(mass.p)/dt = mass.e`).

use super::ir::{IrExpr, Leaf, Step, System, VarId, VarKind};
use crate::expr::{BinOp, Expr, UNARY_PRECEDENCE};
use bgc_runtime::ModelInfo;

/// Prints an expression with the fewest parentheses that keep its meaning.
pub fn format_expr<L>(
    e: &Expr<L>,
    leaf: &dyn Fn(&L) -> String,
    table: &dyn Fn(usize) -> String,
) -> String {
    fmt(e, leaf, table, 0)
}

const UNARY: u8 = UNARY_PRECEDENCE;

fn number(v: f64) -> String {
    if v.is_finite() && v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v}")
    }
}

fn fmt<L>(
    e: &Expr<L>,
    leaf: &dyn Fn(&L) -> String,
    table: &dyn Fn(usize) -> String,
    ctx: u8,
) -> String {
    let wrap = |s: String, p: u8| if p < ctx { format!("({s})") } else { s };
    match e {
        Expr::Num(v) if *v < 0.0 => wrap(format!("-{}", number(-v)), UNARY),
        Expr::Num(v) => number(*v),
        Expr::Leaf(l) => leaf(l),
        Expr::Neg(a) => wrap(format!("-{}", fmt(a, leaf, table, UNARY + 1)), UNARY),
        Expr::Not(a) => wrap(format!("!{}", fmt(a, leaf, table, UNARY + 1)), UNARY),
        Expr::Bin(op, a, b) => {
            let p = op.precedence();
            // Left-associative, except `^`.
            let (pa, pb) = if *op == BinOp::Pow {
                (p + 1, p)
            } else {
                (p, p + 1)
            };
            wrap(
                format!(
                    "{} {} {}",
                    fmt(a, leaf, table, pa),
                    op.symbol(),
                    fmt(b, leaf, table, pb)
                ),
                p,
            )
        }
        Expr::Call(f, args) => {
            let args: Vec<String> = args.iter().map(|a| fmt(a, leaf, table, 0)).collect();
            format!("{}({})", f.name(), args.join(", "))
        }
        Expr::If(c, a, b) => format!(
            "if({}, {}, {})",
            fmt(c, leaf, table, 0),
            fmt(a, leaf, table, 0),
            fmt(b, leaf, table, 0)
        ),
        Expr::Table(t, a) => format!("{}({})", table(*t), fmt(a, leaf, table, 0)),
    }
}

/// The modeller's name of a bond variable: `mass.e` for the bond of a 1-port,
/// `lever.f2` for a port of a 2-port, `bond.e` otherwise.
pub fn bond_var_label(info: &ModelInfo, b: usize, effort: bool) -> String {
    let bond = &info.bonds[b];
    let var = if effort { "e" } else { "f" };
    let one_port = |el: usize| {
        let k = info.elements[el].kind;
        !k.is_junction() && !k.is_two_port()
    };
    for el in [bond.to, bond.from] {
        if one_port(el) {
            return format!("{}.{var}", info.elements[el].name);
        }
    }
    for el in [bond.to, bond.from] {
        let e = &info.elements[el];
        if e.kind.is_two_port() {
            let port = e.bonds.iter().position(|&x| x == b).unwrap_or(0) + 1;
            return format!("{}.{var}{port}", e.name);
        }
    }
    if bond.name.contains("->") {
        format!("({}).{var}", bond.name)
    } else {
        format!("{}.{var}", bond.name)
    }
}

impl System {
    /// The modeller's name of a variable.
    pub fn var_label(&self, v: VarId) -> String {
        let def = &self.vars[v];
        match def.kind {
            VarKind::Effort(b) => bond_var_label(&self.info, b, true),
            VarKind::Flow(b) => bond_var_label(&self.info, b, false),
            VarKind::Derivative(s) => format!("d({})/dt", self.info.states[s].name),
            VarKind::Output(o) => self.info.outputs[o].clone(),
            VarKind::Signal => def
                .name
                .strip_prefix("sig_")
                .unwrap_or(&def.name)
                .to_string(),
            VarKind::Temp => def
                .name
                .strip_prefix("tmp_")
                .unwrap_or(&def.name)
                .to_string(),
        }
    }

    /// Prints an expression of this system in the modeller's names.
    pub fn format(&self, e: &IrExpr) -> String {
        self.format_in(e, 0)
    }

    /// As [`System::format`], parenthesised for an operand of precedence `ctx`.
    fn format_in(&self, e: &IrExpr, ctx: u8) -> String {
        let leaf = |l: &Leaf| match *l {
            Leaf::Time => "t".to_string(),
            Leaf::Param(i) => self.info.parameters[i].name.clone(),
            Leaf::Const(i) => self.constants[i].name.clone(),
            Leaf::State(i) => self.info.states[i].name.clone(),
            Leaf::Var(v) => self.var_label(v),
        };
        let table = |t: usize| self.tables[t].name.clone();
        fmt(e, &leaf, &table, ctx)
    }

    fn format_step(&self, step: &Step, out: &mut String) {
        match step {
            Step::Assign { var, expr, .. } => {
                out.push_str(&format!(
                    "  {} = {}\n",
                    self.var_label(*var),
                    self.format(expr)
                ));
            }
            Step::Linear {
                unknowns,
                matrix,
                rhs,
                origin,
            } => {
                let names: Vec<String> = unknowns.iter().map(|&u| self.var_label(u)).collect();
                out.push_str(&format!(
                    "  solve for [{}] ({}):\n",
                    names.join(", "),
                    origin.what
                ));
                for (row, b) in matrix.iter().zip(rhs) {
                    let terms: Vec<String> = row
                        .iter()
                        .zip(&names)
                        .map(|(a, n)| format!("{} * {n}", self.format_in(a, 6)))
                        .collect();
                    out.push_str(&format!("    {} = {}\n", terms.join(" + "), self.format(b)));
                }
            }
        }
    }

    /// One assignment a line: parameters with their defaults, hoisted constants, states
    /// with their initial values, then the steps in order and the outputs.
    pub fn display(&self) -> String {
        let mut out = format!("model {}\n", self.info.name);
        if !self.params.is_empty() {
            out.push_str("parameters:\n");
            for (p, info) in self.params.iter().zip(&self.info.parameters) {
                let unit = info
                    .unit
                    .as_ref()
                    .map(|u| format!(" [{u}]"))
                    .unwrap_or_default();
                out.push_str(&format!(
                    "  {} = {}{unit}\n",
                    info.name,
                    self.format(&p.default)
                ));
            }
        }
        if !self.constants.is_empty() {
            out.push_str("constants:\n");
            for c in &self.constants {
                out.push_str(&format!("  {} = {}\n", c.name, self.format(&c.expr)));
            }
        }
        if !self.states.is_empty() {
            out.push_str("states:\n");
            for (s, info) in self.states.iter().zip(&self.info.states) {
                let energy = s
                    .energy
                    .as_ref()
                    .map(|e| format!(", energy {}", self.format(e)))
                    .unwrap_or_default();
                out.push_str(&format!(
                    "  {} ({:?}): initial {}{energy}\n",
                    info.name,
                    info.kind,
                    self.format(&s.initial)
                ));
            }
        }
        out.push_str("equations:\n");
        for step in &self.steps {
            self.format_step(step, &mut out);
        }
        if !self.output_steps.is_empty() {
            out.push_str("outputs:\n");
            for step in &self.output_steps {
                self.format_step(step, &mut out);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::format_expr;
    use crate::expr::{BinOp, Expr};

    fn print(e: &Expr<&str>) -> String {
        format_expr(e, &|l: &&str| l.to_string(), &|_| "table".into())
    }

    #[test]
    fn comparisons_share_one_level_as_in_the_grammar() {
        let (a, b, c) = (Expr::Leaf("a"), Expr::Leaf("b"), Expr::Leaf("c"));
        let right = Expr::bin(
            BinOp::Eq,
            a.clone(),
            Expr::bin(BinOp::Lt, b.clone(), c.clone()),
        );
        assert_eq!(print(&right), "a == (b < c)");
        let left = Expr::bin(BinOp::Lt, Expr::bin(BinOp::Eq, a, b), c);
        assert_eq!(print(&left), "a == b < c");
        let neg_pow = Expr::Neg(Box::new(Expr::bin(
            BinOp::Pow,
            Expr::Leaf("x"),
            Expr::Num(2.0),
        )));
        assert_eq!(print(&neg_pow), "-x ^ 2");
    }
}
