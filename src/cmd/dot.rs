//! `bgc dot FILE [--const NAME=VALUE]...`: writes the bond graph as Graphviz DOT, with
//! half arrows (power direction) and causal strokes, so that `bgc dot m.bg | dot -Tsvg
//! > m.svg` draws the model.
//!
//! Drawing: one node per element (`I:mass`, junctions `0`/`1` with their name below),
//! elements of a submodel instance or beam in a cluster named after it. A bond is an
//! edge from its `from` to its `to` element: a half arrow (`lvee`) at `to`, and a
//! perpendicular causal stroke (`tee`) at the end whose element receives the effort.
//! A 2-port (TF, GY, MTF, MGY) shows its modulus under its name (`n = 2`, `r = k_m`)
//! and the port number of each of its bonds at its end (`1`, `2`), so the port order
//! the laws `e2 = n e1`, `f1 = n f2` (TF) and `e2 = r f1`, `e1 = r f2` (GY) refer to can
//! be read off the drawing.
//! When causality has conflicts the graph is still written (with the strokes SCAP
//! gave, and the bonds at the offending elements in red) and the exit code is 1.

use super::check::parse_const;
use bgc_lang::causality::{assign, Causality, End};
use bgc_lang::diagnostic::{has_errors, Sources};
use bgc_lang::elaborate::{
    elaborate_file, BondId, ElementId, ElementKind, GExpr, Graph, Law, Quantity,
};
use bgc_lang::expr::print::{print, Names};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// Override a `const` of the model (compile-time number), e.g. `--const n_flex=0`.
    #[arg(long = "const", value_name = "NAME=VALUE", value_parser = parse_const)]
    pub consts: Vec<(String, f64)>,
}

pub fn run(args: Args) -> ExitCode {
    let mut sources = Sources::default();
    let (graph, mut diags) = elaborate_file(&mut sources, &args.file, &args.consts);
    let Some(graph) = graph.filter(|_| !has_errors(&diags)) else {
        eprint!("{}", bgc_lang::render_diagnostics(&sources, &diags));
        eprintln!("{}: the model has errors", args.file.display());
        return ExitCode::from(1);
    };
    let (causality, more) = assign(&graph);
    diags.extend(more);
    // Bonds of the elements that diagnostics point at are drawn red.
    let flagged: Vec<BondId> = graph
        .elements
        .iter()
        .enumerate()
        .filter(|(_, e)| {
            diags
                .iter()
                .any(|d| d.is_error() && d.primary.span == e.span)
        })
        .flat_map(|(_, e)| e.bonds.clone())
        .collect();
    if !diags.is_empty() {
        eprint!("{}", bgc_lang::render_diagnostics(&sources, &diags));
    }
    let done = if has_errors(&diags) {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    };
    super::print_stdout(&to_dot(&graph, &causality, &flagged), done)
}

fn quote(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}

fn html(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// An expression of the graph in the modeller's names (a law's modulus).
fn show_expr(g: &Graph, e: &GExpr) -> String {
    let leaf = |q: &Quantity| match *q {
        Quantity::Time => "t".to_string(),
        Quantity::Param(p) => g.params[p].name.clone(),
        Quantity::Signal(s) => g.signals[s].name.clone(),
        Quantity::Effort(b) => format!("{}.e", g.bonds[b].name),
        Quantity::Flow(b) => format!("{}.f", g.bonds[b].name),
        Quantity::State(el) => {
            let s = if g.elements[el].kind == ElementKind::I {
                "p"
            } else {
                "q"
            };
            format!("{}.{s}", g.elements[el].name)
        }
        Quantity::Integral(i) => g.integrators[i].name.clone(),
        Quantity::OwnEffort(p) => format!("e{}", p + 1),
        Quantity::OwnFlow(p) => format!("f{}", p + 1),
        Quantity::OwnState => "x".to_string(),
    };
    let table = |t: usize| g.tables[t].name.clone();
    print(
        e,
        &Names {
            leaf: &leaf,
            table: &table,
        },
    )
}

/// The modulus line of a 2-port's label: `n = ...` (TF, MTF) or `r = ...` (GY, MGY).
fn modulus(g: &Graph, kind: ElementKind, law: &Law) -> Option<String> {
    let symbol = match kind {
        ElementKind::TF | ElementKind::MTF => "n",
        ElementKind::GY | ElementKind::MGY => "r",
        _ => return None,
    };
    match law {
        Law::Linear(e) => Some(format!("{symbol} = {}", show_expr(g, e))),
        _ => None,
    }
}

/// The port number of bond `b` at element `el` when `el` is a 2-port.
fn port_at(g: &Graph, el: ElementId, b: BondId) -> Option<usize> {
    let e = &g.elements[el];
    if !matches!(
        e.kind,
        ElementKind::TF | ElementKind::MTF | ElementKind::GY | ElementKind::MGY
    ) {
        return None;
    }
    e.bonds.iter().position(|&x| x == b).map(|p| p + 1)
}

/// The DOT text of a graph with its causal strokes; `flagged` bonds are drawn red.
pub fn to_dot(g: &Graph, c: &Causality, flagged: &[BondId]) -> String {
    let mut out = String::new();
    out.push_str(&format!("digraph {} {{\n", quote(&g.name)));
    out.push_str("  rankdir=LR;\n  node [shape=plaintext, fontname=\"Helvetica\"];\n");
    out.push_str("  edge [dir=both, arrowsize=0.9];\n");
    // Clusters by instance prefix (`front.spring` in `front`).
    let mut clusters: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (i, e) in g.elements.iter().enumerate() {
        let prefix = e
            .name
            .rsplit_once('.')
            .map_or(String::new(), |(p, _)| p.to_string());
        clusters.entry(prefix).or_default().push(i);
    }
    for (k, (prefix, members)) in clusters.iter().enumerate() {
        let indent = if prefix.is_empty() { "  " } else { "    " };
        if !prefix.is_empty() {
            out.push_str(&format!(
                "  subgraph cluster_{k} {{\n    label={};\n    style=rounded;\n    color=gray;\n",
                quote(prefix)
            ));
        }
        for &i in members {
            let e = &g.elements[i];
            let short = e.name.rsplit_once('.').map_or(e.name.as_str(), |(_, s)| s);
            let label = match e.kind {
                ElementKind::Zero | ElementKind::One => format!(
                    "<{}<BR/><FONT POINT-SIZE=\"9\">{}</FONT>>",
                    e.kind.keyword(),
                    html(short)
                ),
                k => match modulus(g, k, &e.law) {
                    Some(m) => format!(
                        "<{}:{}<BR/><FONT POINT-SIZE=\"9\">{}</FONT>>",
                        k.keyword(),
                        html(short),
                        html(&m)
                    ),
                    None => format!("<{}:{}>", k.keyword(), html(short)),
                },
            };
            out.push_str(&format!(
                "{indent}n{i} [label={label}, tooltip={}];\n",
                quote(&format!("{} {}", e.kind.keyword(), e.name))
            ));
        }
        if !prefix.is_empty() {
            out.push_str("  }\n");
        }
    }
    for (b, bond) in BondId::all(g.bonds.len()).zip(&g.bonds) {
        // The stroke is at the end that receives the effort.
        let (head, tail) = match c.stroke_end(b) {
            End::To => ("teelvee", "none"),
            End::From => ("lvee", "tee"),
        };
        let color = if flagged.contains(&b) {
            ", color=red"
        } else {
            ""
        };
        // Port numbers at the 2-port ends of the bond.
        let mut ports = String::new();
        if let Some(p) = port_at(g, bond.from, b) {
            ports.push_str(&format!(", taillabel=\"{p}\""));
        }
        if let Some(p) = port_at(g, bond.to, b) {
            ports.push_str(&format!(", headlabel=\"{p}\""));
        }
        if !ports.is_empty() {
            ports.push_str(", labelfontsize=9, labeldistance=1.6");
        }
        out.push_str(&format!(
            "  n{} -> n{} [arrowhead={head}, arrowtail={tail}, tooltip={}{ports}{color}];\n",
            bond.from,
            bond.to,
            quote(&bond.name)
        ));
    }
    out.push_str("}\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use std::process::{Command, Stdio};

    fn textbook(name: &str) -> (Graph, Causality) {
        let mut sources = Sources::default();
        let path = PathBuf::from(format!("tests/textbook/{name}.bg"));
        let (g, d) = elaborate_file(&mut sources, &path, &[]);
        assert!(
            !has_errors(&d),
            "{}",
            bgc_lang::render_diagnostics(&sources, &d)
        );
        let g = g.unwrap();
        let (c, _) = assign(&g);
        (g, c)
    }

    #[test]
    fn strokes_sit_at_the_effort_receiving_end() {
        let (g, c) = textbook("quarter_car");
        let dot = to_dot(&g, &c, &[]);
        let edge = |from: &str, to: &str| {
            let f = g.elements.iter().position(|e| e.name == from).unwrap();
            let t = g.elements.iter().position(|e| e.name == to).unwrap();
            let prefix = format!("  n{f} -> n{t} [");
            dot.lines()
                .find(|l| l.starts_with(&prefix))
                .unwrap_or_else(|| panic!("no edge {from}->{to} in\n{dot}"))
                .to_string()
        };
        // The road (a flow source) receives the effort: stroke at its own end.
        assert!(edge("road", "contact").contains("arrowhead=lvee, arrowtail=tee"));
        // The tyre (C, integral) sets the effort: the junction receives it.
        assert!(edge("contact", "tyre").contains("arrowhead=lvee, arrowtail=tee"));
        // The inertia (I, integral) receives the effort.
        assert!(edge("wheel", "unsprung").contains("arrowhead=teelvee, arrowtail=none"));
        assert_eq!(dot.matches(" -> ").count(), g.bonds.len());
    }

    #[test]
    fn two_ports_show_their_modulus_and_port_numbers() {
        let (g, c) = textbook("lever");
        let dot = to_dot(&g, &c, &[]);
        let id = |name: &str| g.elements.iter().position(|e| e.name == name).unwrap();
        let lever = id("lever");
        let node = dot
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("n{lever} [")))
            .unwrap();
        assert!(
            node.contains("TF:lever") && node.contains("n = n"),
            "{node}"
        );
        // v1 -> lever is port 1 (the bond into the TF), lever -> link port 2.
        let edge = |from: usize, to: usize| {
            let prefix = format!("  n{from} -> n{to} [");
            dot.lines()
                .find(|l| l.starts_with(&prefix))
                .unwrap()
                .to_string()
        };
        let into = edge(id("v1"), lever);
        assert!(
            into.contains("headlabel=\"1\"") && !into.contains("taillabel"),
            "{into}"
        );
        let out = edge(lever, id("link"));
        assert!(
            out.contains("taillabel=\"2\"") && !out.contains("headlabel"),
            "{out}"
        );
        // Bonds that touch no 2-port carry no port labels.
        assert_eq!(dot.matches("label=\"").count(), 2, "{dot}");
        // The port numbers are those of the graph's port order.
        assert_eq!(g.bonds[g.elements[lever].bonds[0]].to, ElementId(lever));
        assert_eq!(g.bonds[g.elements[lever].bonds[1]].from, ElementId(lever));
    }

    #[test]
    fn a_gyrator_shows_its_modulus_expression() {
        let (g, c) = textbook("dc_motor");
        let dot = to_dot(&g, &c, &[]);
        let gy = g
            .elements
            .iter()
            .position(|e| matches!(e.kind, ElementKind::GY | ElementKind::MGY))
            .expect("the DC motor has a gyrator");
        let node = dot
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("n{gy} [")))
            .unwrap();
        assert!(node.contains("r = "), "{node}");
        assert_eq!(
            dot.matches("headlabel=").count() + dot.matches("taillabel=").count(),
            2
        );
    }

    #[test]
    fn graphviz_renders_every_textbook_graph() {
        for name in [
            "rlc",
            "lever",
            "dc_motor",
            "network",
            "quarter_car",
            "rr_loop",
            "two_efforts",
        ] {
            let (g, c) = textbook(name);
            let dot = to_dot(&g, &c, &[BondId(0)]);
            let child = Command::new("dot")
                .arg("-Tsvg")
                .stdin(Stdio::piped())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn();
            let Ok(mut child) = child else {
                eprintln!("Graphviz `dot` is not installed: rendering not checked");
                return;
            };
            child
                .stdin
                .take()
                .unwrap()
                .write_all(dot.as_bytes())
                .unwrap();
            let out = child.wait_with_output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "{name}: {err}\n{dot}");
            assert!(err.trim().is_empty(), "{name}: Graphviz warned: {err}");
            assert!(String::from_utf8_lossy(&out.stdout).contains("<svg"));
        }
    }
}
