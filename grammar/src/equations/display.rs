//! A readable listing of a [`System`]: one assignment a line, in the modeller's names
//! (`spring.e = spring.q / c_spring_C`, `d(mass.p)/dt = mass.e`).

use super::ir::{IrExpr, Leaf, Step, System, VarId, VarKind};
use crate::expr::print::{print_operand, Names};
use bgc_runtime::ModelInfo;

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
            VarKind::Effort(b) => bond_var_label(&self.info, b.0, true),
            VarKind::Flow(b) => bond_var_label(&self.info, b.0, false),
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
        print_operand(
            e,
            &Names {
                leaf: &leaf,
                table: &table,
            },
            ctx,
        )
    }

    fn format_step(&self, step: &Step, out: &mut String) {
        match step {
            Step::Assign { var, expr, .. } => {
                let unit = match self.vars[*var].kind {
                    VarKind::Output(o) => bracketed(self.info.units.outputs.get(o)),
                    _ => String::new(),
                };
                out.push_str(&format!(
                    "  {}{unit} = {}\n",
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

    /// One assignment a line (states and outputs with their checked unit, ` [m]`): parameters with their defaults, hoisted constants, states
    /// with their initial values, then the steps in order and the outputs.
    pub fn display(&self) -> String {
        let mut out = format!("model {}\n", self.info.name);
        if !self.params.is_empty() {
            out.push_str("parameters:\n");
            for (i, (p, info)) in self.params.iter().zip(&self.info.parameters).enumerate() {
                // As annotated, else as the dimension check inferred it.
                let unit = match &info.unit {
                    Some(u) => format!(" [{u}]"),
                    None => bracketed(self.info.units.parameters.get(i)),
                };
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
            for (i, (s, info)) in self.states.iter().zip(&self.info.states).enumerate() {
                let energy = s
                    .energy
                    .as_ref()
                    .map(|e| format!(", energy {}", self.format(e)))
                    .unwrap_or_default();
                let unit = bracketed(self.info.units.states.get(i));
                out.push_str(&format!(
                    "  {}{unit} ({:?}): initial {}{energy}\n",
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

/// ` [unit]` for a checked unit, else nothing.
fn bracketed(unit: Option<&Option<String>>) -> String {
    unit.cloned()
        .flatten()
        .map(|u| format!(" [{u}]"))
        .unwrap_or_default()
}
