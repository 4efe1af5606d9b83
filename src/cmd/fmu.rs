//! `bgc fmu FILE [--const N=V] [--kind me|cs|both] [--activity] -o MODEL.fmu`: exports a
//! model as an FMI 2.0 Functional Mock-up Unit.
//!
//! Guarantees:
//! - The archive holds `modelDescription.xml` and `binaries/linux64/<model>.so`, a
//!   `cdylib` built from the generated model and `bgc_runtime::export_fmi2!` the way
//!   `bgc build` builds a simulator (one crate compiled; the model's path enters the
//!   manifest only as an escaped TOML string). The variables are numbered by
//!   `bgc_runtime::fmi::Layout`, which the library uses too.
//! - Parameters are tunable `parameter` variables with their defaults as start values
//!   and their units (`UnitDefinitions`); states, their derivatives (`derivative=`),
//!   outputs and, with `--activity`, each bond's `activity.<bond>` and `work.<bond>`
//!   (states integrated by the environment in Model Exchange, by the step in
//!   Co-Simulation, and outputs).
//! - Units: the checked ones of states and outputs, a derivative's its state's over s,
//!   and J for activity and work (W their derivatives) when the model's units check
//!   (`units::Dimensions::consistent`); every unit used is declared.
//! - Descriptions: a parameter's, an output's and a storage element's state's come
//!   from the model's comments (`bgc_lang::parse::comments`), with control and
//!   bidirectional characters as visible escapes (`bgc_runtime::text`) and the markup
//!   escaped by quick-xml; a declaration without a comment has no description.
//! - FMU states can be got, set and serialized in both interfaces
//!   (`canGetAndSetFMUstate`, `canSerializeFMUstate`; the format in
//!   `bgc_runtime::fmi`).
//! - `ModelStructure` lists the dependencies of every derivative and output on the
//!   states, read from the equations (structural: a state an expression reads, through
//!   any chain of assignments and linear loops).
//! - The GUID is a hash of the generated code and the options, so a description never
//!   pairs with a binary of another export (the library refuses a foreign GUID).
//! - What FMI 2.0 cannot express is an error naming it (two variables of one name; a
//!   co-simulation of a model without states; a platform other than linux64).
//! - Exit codes: 0 written, 1 the model has errors or cannot be exported or the build
//!   failed, 2 usage errors.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use bgc_lang::driver::Compiled;
use bgc_lang::equations::ir::{Leaf, Step, System};
use bgc_lang::units::{parse_unit, Dim};
use bgc_runtime::fmi::Layout;
use bgc_runtime::text::escape_controls;
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};

use super::build;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Kind {
    /// Model Exchange: the environment integrates the states.
    Me,
    /// Co-Simulation: `fmi2DoStep` integrates with bgc's solver.
    Cs,
    /// Both interfaces in one unit.
    Both,
}

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// Override a compile-time `const`, e.g. `--const n_flex=0` (repeatable).
    #[arg(long = "const", value_name = "NAME=VALUE")]
    pub consts: Vec<String>,
    /// Which FMI interfaces the unit offers.
    #[arg(long, value_enum, default_value_t = Kind::Both)]
    pub kind: Kind,
    /// Add every bond's activity (integral of |e f|) and work (integral of e f) as
    /// outputs.
    #[arg(long)]
    pub activity: bool,
    /// The FMU to write.
    #[arg(short = 'o', long = "output", value_name = "MODEL.fmu")]
    pub output: PathBuf,
}

pub fn run(args: Args) -> ExitCode {
    let consts = match build::parse_consts(&args.consts) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let compiled = match bgc_lang::driver::compile_file_with_graph(&args.file, &consts) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(1);
        }
    };
    eprint!("{}", compiled.warnings);
    match export(&compiled, &args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(1)
        }
    }
}

fn export(compiled: &Compiled, args: &Args) -> Result<(), String> {
    let system = &compiled.system;
    if !(cfg!(target_os = "linux") && cfg!(target_arch = "x86_64")) {
        return Err(
            "error: bgc fmu builds linux64 binaries only (FMI 2.0 platform `linux64`), \
                    and this bgc does not run on x86_64 Linux"
                .into(),
        );
    }
    let file = &args.file;
    let layout = Layout::of_info(&system.info, args.activity);
    let variables = variables(compiled, &layout);
    check_expressible(system, &variables, args.kind, file)?;
    let code = bgc_codegen::generate(system);
    let identifier = bgc_codegen::sanitize(&system.info.name).to_lowercase();
    let guid = guid(&format!(
        "{}\n{code}\nactivity={}\nkind={:?}",
        env!("CARGO_PKG_VERSION"),
        args.activity,
        args.kind
    ));
    let library = shared_library(system, file, &code, &identifier, &guid, args.activity)?;
    let xml = model_description(system, &variables, args.kind, &guid, &identifier);
    let binary = std::fs::read(&library)
        .map_err(|e| format!("error: cannot read `{}`: {e}", library.display()))?;
    write_archive(&args.output, &xml, &identifier, &binary)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    Parameter,
    State,
    Derivative,
    Output,
}

/// One `ScalarVariable`, in value-reference order (its index in the list is its
/// value reference, and its 1-based position the `index` ModelStructure uses).
struct Variable {
    name: String,
    role: Role,
    description: Option<String>,
    start: Option<f64>,
    unit: Option<String>,
    /// A state that is also an output (activity and work).
    output: bool,
    /// For a derivative: the index (into the FMU's states) it is the derivative of.
    derivative_of: Option<usize>,
    /// The FMU states it depends on (derivatives and outputs).
    depends_on: BTreeSet<usize>,
}

/// Every variable of the unit, numbered as [`Layout`] numbers them.
fn variables(compiled: &Compiled, layout: &Layout) -> Vec<Variable> {
    let (system, graph) = (&compiled.system, &compiled.graph);
    let info = &system.info;
    let deps = structural_dependencies(system);
    let var_deps = |v: usize| deps.get(&v).cloned().unwrap_or_default();
    let n = layout.model_states;
    // (name, description, unit) of every state of the unit.
    let mut states: Vec<(String, Option<String>, Option<String>)> = info
        .states
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let what = match s.kind {
                bgc_runtime::StateKind::Momentum => "momentum of",
                bgc_runtime::StateKind::Displacement => "displacement of",
                bgc_runtime::StateKind::Integral => "the integral",
            };
            let owner = match s.element {
                Some(e) => {
                    let name = &info.elements[e].name;
                    // The element's comment says what it is (elements are numbered
                    // alike in the graph and the metadata).
                    match &graph.elements[e].description {
                        Some(d) => format!("{what} {name}: {}", described(d)),
                        None => format!("{what} {name}"),
                    }
                }
                None => format!("{what} `{}`", s.name),
            };
            let unit = info.units.states.get(i).cloned().flatten();
            (s.name.clone(), Some(owner), unit)
        })
        .collect();
    // Work and activity are energies when every bond's effort times flow is a power.
    let energy = compiled.dimensions.consistent.then(|| "J".to_string());
    let mut derivative_deps: Vec<BTreeSet<usize>> = system
        .states
        .iter()
        .map(|s| var_deps(s.derivative.0))
        .collect();
    if layout.activity {
        let bond_deps: Vec<BTreeSet<usize>> = system
            .bonds
            .iter()
            .map(|b| {
                let mut d = var_deps(b.effort.0);
                d.extend(var_deps(b.flow.0));
                d
            })
            .collect();
        for (prefix, what) in [
            ("activity", "integral of |e f| (activity) of bond"),
            ("work", "integral of e f (work) of bond"),
        ] {
            for (b, bond) in info.bonds.iter().enumerate() {
                states.push((
                    format!("{prefix}.{}", bond.name),
                    Some(format!("{what} {}", bond.name)),
                    energy.clone(),
                ));
                derivative_deps.push(bond_deps[b].clone());
            }
        }
    }
    let mut out = Vec::with_capacity(layout.count());
    // Parameters are numbered alike in the graph and the metadata.
    for (p, declared) in info.parameters.iter().zip(&graph.params) {
        out.push(Variable {
            name: p.name.clone(),
            role: Role::Parameter,
            description: declared.description.as_deref().map(described),
            start: Some(p.default),
            unit: p.unit.clone(),
            output: false,
            derivative_of: None,
            depends_on: BTreeSet::new(),
        });
    }
    for (i, (name, description, unit)) in states.iter().enumerate() {
        out.push(Variable {
            name: name.clone(),
            role: Role::State,
            description: description.clone(),
            start: None,
            // The model's own states carry their checked units; the activity and work
            // states J only when the units check (a model checked with `--unit-check
            // warn` may not make every bond's e f a power).
            unit: unit.clone().filter(|u| u != "1"),
            output: i >= n,
            derivative_of: None,
            depends_on: BTreeSet::from([i]),
        });
    }
    for (i, (name, _, unit)) in states.iter().enumerate() {
        out.push(Variable {
            name: format!("der({name})"),
            role: Role::Derivative,
            description: None,
            start: None,
            unit: unit.as_deref().and_then(per_second),
            output: false,
            derivative_of: Some(i),
            depends_on: derivative_deps[i].clone(),
        });
    }
    for (j, name) in info.outputs.iter().enumerate() {
        let declared = graph.outputs.iter().find(|o| &o.name == name);
        out.push(Variable {
            name: name.clone(),
            role: Role::Output,
            description: declared
                .and_then(|o| o.description.as_deref())
                .map(described),
            start: None,
            unit: checked_unit(&info.units.outputs, j),
            output: true,
            derivative_of: None,
            depends_on: var_deps(system.outputs[j].0),
        });
    }
    debug_assert_eq!(out.len(), layout.count());
    out
}

/// A description from the model's comments, as the XML may hold it: control and
/// bidirectional formatting characters (which XML refuses, or which reorder what a
/// reader sees) written as visible escapes; the XML writer escapes the markup.
fn described(comment: &str) -> String {
    escape_controls(comment)
}

/// The unit of the time derivative of a quantity in `unit` (a checked unit, which
/// parses back): `m` gives `m/s`, `N·s` gives `N`, `1` gives `1/s`.
fn per_second(unit: &str) -> Option<String> {
    let dim = parse_unit(unit).ok()?.dim / Dim::time();
    Some(dim.to_string()).filter(|u| u != "1")
}

/// The unit the dimension checker gave quantity `i`, if it gave one with a dimension
/// (a pure number has no unit to declare).
fn checked_unit(units: &[Option<String>], i: usize) -> Option<String> {
    units
        .get(i)
        .cloned()
        .flatten()
        .filter(|u| u.as_str() != "1")
}

/// For every variable of the system (by number), the states it reads, directly or
/// through earlier assignments: the structural dependencies of the equations.
fn structural_dependencies(system: &System) -> BTreeMap<usize, BTreeSet<usize>> {
    let mut deps: BTreeMap<usize, BTreeSet<usize>> = BTreeMap::new();
    let reads = |e: &bgc_lang::equations::ir::IrExpr,
                 deps: &BTreeMap<usize, BTreeSet<usize>>,
                 into: &mut BTreeSet<usize>| {
        e.for_each_leaf(&mut |leaf| match leaf {
            Leaf::State(s) => {
                into.insert(s.0);
            }
            Leaf::Var(v) => {
                if let Some(d) = deps.get(&v.0) {
                    into.extend(d.iter().copied());
                }
            }
            Leaf::Time | Leaf::Param(_) | Leaf::Const(_) => {}
        });
    };
    for step in system.steps.iter().chain(&system.output_steps) {
        match step {
            Step::Assign { var, expr, .. } => {
                let mut d = BTreeSet::new();
                reads(expr, &deps, &mut d);
                deps.insert(var.0, d);
            }
            Step::Linear {
                unknowns,
                matrix,
                rhs,
                ..
            } => {
                // Every unknown of a loop may depend on everything the loop reads.
                let mut d = BTreeSet::new();
                for e in matrix.iter().flatten().chain(rhs) {
                    reads(e, &deps, &mut d);
                }
                for u in unknowns {
                    deps.insert(u.0, d.clone());
                }
            }
        }
    }
    deps
}

/// The model features FMI 2.0 has no way to express, each named.
fn check_expressible(
    system: &System,
    variables: &[Variable],
    kind: Kind,
    file: &Path,
) -> Result<(), String> {
    let mut problems = Vec::new();
    let mut seen: BTreeMap<&str, Role> = BTreeMap::new();
    let role_name = |r: Role| match r {
        Role::Parameter => "a parameter",
        Role::State => "a state",
        Role::Derivative => "a state's derivative",
        Role::Output => "an output",
    };
    for v in variables {
        if let Some(first) = seen.insert(&v.name, v.role) {
            problems.push(format!(
                "error: `{}` names both {} and {}, and FMI 2.0 needs every variable's name \
                 to be unique: rename one of them in `{}`",
                v.name,
                role_name(first),
                role_name(v.role),
                file.display()
            ));
        }
    }
    if system.info.states.is_empty() && kind != Kind::Me {
        problems.push(format!(
            "error: `{}` has no states, so there is nothing for fmi2DoStep to integrate: \
             export it with --kind me",
            file.display()
        ));
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems.join("\n"))
    }
}

/// An FMI GUID (`{8-4-4-4-12}` hex) from two content hashes of `text`.
fn guid(text: &str) -> String {
    let a = build::content_hash(text);
    let b = build::content_hash(&format!("{text}\nsecond half"));
    let hex = format!("{a:016x}{b:016x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

/// Writes and builds the `cdylib` crate of the model; returns the library's path.
fn shared_library(
    system: &System,
    file: &Path,
    code: &str,
    identifier: &str,
    guid: &str,
    activity: bool,
) -> Result<PathBuf, String> {
    let layout = build::source::Layout::find()?;
    let hash = build::content_hash(&format!(
        "{}\n{}\n{guid}\n{code}",
        env!("CARGO_PKG_VERSION"),
        build::source::fingerprint(&layout)
    ));
    let lib_name = format!("bgc_fmu_{identifier}_{hash:016x}");
    let dir = layout
        .target
        .join("bgc-models")
        .join("crates")
        .join(&lib_name);
    let manifest = build::manifest(
        &format!("fmu-{identifier}"),
        &build::CrateTarget::SharedLibrary(&lib_name),
        file,
        &layout.mirrored_dependencies,
        &build::source::workspace_tables(&layout),
        super::generated_statements(system),
    );
    // The model name is an identifier and the GUID hex; both are escaped all the same.
    let lib = format!(
        "// @generated by bgc {}: the FMI 2.0 library of model `{}`.\n\nmod model;\n\n\
         bgc_runtime::export_fmi2!(crate::model::MODEL, {activity}, {guid:?});\n",
        env!("CARGO_PKG_VERSION"),
        system.info.name.escape_default(),
    );
    build::write_and_build(
        &layout,
        &dir,
        &manifest,
        &[("lib.rs", lib), ("model.rs", code.to_string())],
        false,
        &format!("the FMU library of `{}`", system.info.name),
    )?;
    let so = layout
        .target
        .join("release")
        .join(format!("lib{lib_name}.so"));
    if !so.is_file() {
        return Err(format!(
            "error: cargo finished but `{}` is missing",
            so.display()
        ));
    }
    Ok(so)
}

fn number(v: f64) -> String {
    format!("{v:?}")
}

/// The 1-based indices, space-separated, that ModelStructure speaks in.
fn indices(items: impl IntoIterator<Item = usize>) -> String {
    items
        .into_iter()
        .map(|i| (i + 1).to_string())
        .collect::<Vec<_>>()
        .join(" ")
}

/// `modelDescription.xml`.
fn model_description(
    system: &System,
    variables: &[Variable],
    kind: Kind,
    guid: &str,
    identifier: &str,
) -> Vec<u8> {
    let info = &system.info;
    let mut w = quick_xml::Writer::new_with_indent(Vec::new(), b' ', 2);
    let start = |name: &str, attrs: &[(&str, String)]| {
        let mut e = BytesStart::new(name.to_string());
        for (k, v) in attrs {
            e.push_attribute((*k, v.as_str()));
        }
        e
    };
    // Writing into a Vec cannot fail.
    let put = |w: &mut quick_xml::Writer<Vec<u8>>, e: Event| {
        w.write_event(e).expect("writing XML into memory");
    };
    put(
        &mut w,
        Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)),
    );
    let state_count = variables.iter().filter(|v| v.role == Role::State).count();
    put(
        &mut w,
        Event::Start(start(
            "fmiModelDescription",
            &[
                ("fmiVersion", "2.0".into()),
                ("modelName", info.name.clone()),
                ("guid", guid.into()),
                (
                    "description",
                    format!("Bond-graph model `{}`, exported by bgc", info.name),
                ),
                (
                    "generationTool",
                    format!("bgc {}", env!("CARGO_PKG_VERSION")),
                ),
                ("variableNamingConvention", "flat".into()),
                ("numberOfEventIndicators", "0".into()),
            ],
        )),
    );
    let common = [
        ("modelIdentifier", identifier.to_string()),
        ("canNotUseMemoryManagementFunctions", "true".into()),
        ("canGetAndSetFMUstate", "true".into()),
        ("canSerializeFMUstate", "true".into()),
        ("providesDirectionalDerivative", "true".into()),
    ];
    if kind != Kind::Cs {
        put(&mut w, Event::Empty(start("ModelExchange", &common)));
    }
    if kind != Kind::Me {
        let mut attrs = common.to_vec();
        attrs.push(("canHandleVariableCommunicationStepSize", "true".into()));
        put(&mut w, Event::Empty(start("CoSimulation", &attrs)));
    }
    let units: BTreeSet<&str> = variables.iter().filter_map(|v| v.unit.as_deref()).collect();
    if !units.is_empty() {
        put(&mut w, Event::Start(start("UnitDefinitions", &[])));
        for u in units {
            put(
                &mut w,
                Event::Empty(start("Unit", &[("name", u.to_string())])),
            );
        }
        put(&mut w, Event::End(BytesEnd::new("UnitDefinitions")));
    }
    put(
        &mut w,
        Event::Empty(start("DefaultExperiment", &[("startTime", "0.0".into())])),
    );
    put(&mut w, Event::Start(start("ModelVariables", &[])));
    let parameters = info.parameters.len();
    for (vr, v) in variables.iter().enumerate() {
        let mut attrs = vec![("name", v.name.clone()), ("valueReference", vr.to_string())];
        if let Some(d) = &v.description {
            attrs.push(("description", d.clone()));
        }
        let (causality, variability, initial) = match v.role {
            Role::Parameter => ("parameter", "tunable", "exact"),
            _ if v.output => ("output", "continuous", "calculated"),
            _ => ("local", "continuous", "calculated"),
        };
        attrs.push(("causality", causality.into()));
        attrs.push(("variability", variability.into()));
        attrs.push(("initial", initial.into()));
        put(&mut w, Event::Start(start("ScalarVariable", &attrs)));
        let mut real = Vec::new();
        if let Some(s) = v.start {
            real.push(("start", number(s)));
        }
        if let Some(u) = &v.unit {
            real.push(("unit", u.clone()));
        }
        if let Some(i) = v.derivative_of {
            // The 1-based index of the state variable.
            real.push(("derivative", (parameters + i + 1).to_string()));
        }
        put(&mut w, Event::Empty(start("Real", &real)));
        put(&mut w, Event::End(BytesEnd::new("ScalarVariable")));
    }
    put(&mut w, Event::End(BytesEnd::new("ModelVariables")));
    put(&mut w, Event::Start(start("ModelStructure", &[])));
    let state_index = |s: usize| parameters + s;
    let unknown =
        |w: &mut quick_xml::Writer<Vec<u8>>, vr: usize, deps: Option<&BTreeSet<usize>>| {
            let mut attrs = vec![("index", (vr + 1).to_string())];
            if let Some(d) = deps {
                attrs.push(("dependencies", indices(d.iter().map(|s| state_index(*s)))));
            }
            w.write_event(Event::Empty(start("Unknown", &attrs)))
                .expect("writing XML into memory");
        };
    let outputs: Vec<usize> = (0..variables.len())
        .filter(|&i| variables[i].output)
        .collect();
    if !outputs.is_empty() {
        put(&mut w, Event::Start(start("Outputs", &[])));
        for &i in &outputs {
            unknown(&mut w, i, Some(&variables[i].depends_on));
        }
        put(&mut w, Event::End(BytesEnd::new("Outputs")));
    }
    if state_count > 0 {
        put(&mut w, Event::Start(start("Derivatives", &[])));
        for (i, v) in variables.iter().enumerate() {
            if v.role == Role::Derivative {
                unknown(&mut w, i, Some(&v.depends_on));
            }
        }
        put(&mut w, Event::End(BytesEnd::new("Derivatives")));
    }
    // Everything computed at initialisation (states, derivatives, outputs), depending on
    // all the parameters (no `dependencies` attribute).
    let initial: Vec<usize> = (0..variables.len())
        .filter(|&i| variables[i].role != Role::Parameter)
        .collect();
    if !initial.is_empty() {
        put(&mut w, Event::Start(start("InitialUnknowns", &[])));
        for i in initial {
            unknown(&mut w, i, None);
        }
        put(&mut w, Event::End(BytesEnd::new("InitialUnknowns")));
    }
    put(&mut w, Event::End(BytesEnd::new("ModelStructure")));
    put(&mut w, Event::End(BytesEnd::new("fmiModelDescription")));
    let mut xml = w.into_inner();
    xml.push(b'\n');
    xml
}

/// The FMU: a zip archive of the description and the binary, written beside the
/// destination and renamed into place (never a half-written unit at `path`).
fn write_archive(path: &Path, xml: &[u8], identifier: &str, binary: &[u8]) -> Result<(), String> {
    let cannot =
        |e: &dyn std::fmt::Display| format!("error: cannot write `{}`: {e}", path.display());
    let partial = {
        let mut name = path.as_os_str().to_owned();
        name.push(format!(".partial-{}", std::process::id()));
        PathBuf::from(name)
    };
    let file = std::fs::File::create(&partial).map_err(|e| cannot(&e))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let result = (|| -> Result<(), String> {
        zip.start_file("modelDescription.xml", options)
            .map_err(|e| cannot(&e))?;
        zip.write_all(xml).map_err(|e| cannot(&e))?;
        zip.add_directory("binaries/linux64/", options)
            .map_err(|e| cannot(&e))?;
        zip.start_file(format!("binaries/linux64/{identifier}.so"), options)
            .map_err(|e| cannot(&e))?;
        zip.write_all(binary).map_err(|e| cannot(&e))?;
        zip.finish().map_err(|e| cannot(&e))?;
        Ok(())
    })();
    match result.and_then(|()| std::fs::rename(&partial, path).map_err(|e| cannot(&e))) {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&partial);
            Err(e)
        }
    }
}
