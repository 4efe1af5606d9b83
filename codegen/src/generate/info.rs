//! Code generation, the `ModelInfo` literal.

use super::items::{PART_STEPS, SPLIT_ABOVE};
use super::*;

impl Gen<'_> {
    pub(super) fn info_fn(&self) -> TokenStream {
        let info = &self.s.info;
        let name = str_lit(&info.name);
        let states = info.states.iter().map(|s| {
            let n = str_lit(&s.name);
            let kind = match s.kind {
                StateKind::Momentum => quote!(Momentum),
                StateKind::Displacement => quote!(Displacement),
                StateKind::Integral => quote!(Integral),
            };
            let el = match s.element {
                Some(e) => {
                    let e = usize_lit(e);
                    quote!(Some(#e))
                }
                None => quote!(None),
            };
            quote!((#n, StateKind::#kind, #el))
        });
        let params = info.parameters.iter().map(|p| {
            let n = str_lit(&p.name);
            let d = lit(p.default).ts;
            let u = optional_str(&p.unit);
            quote!((#n, #d, #u))
        });
        let elements = info.elements.iter().map(|e| {
            let n = str_lit(&e.name);
            let kind = format_ident!("{}", element_kind(e.kind));
            let bonds = e.bonds.iter().map(|b| usize_lit(*b));
            let mods = e.modulated_by.iter().map(|m| match m {
                SignalSource::State(i) => {
                    let i = usize_lit(*i);
                    quote!(SignalSource::State(#i))
                }
                SignalSource::Effort(i) => {
                    let i = usize_lit(*i);
                    quote!(SignalSource::Effort(#i))
                }
                SignalSource::Flow(i) => {
                    let i = usize_lit(*i);
                    quote!(SignalSource::Flow(#i))
                }
            });
            quote!((#n, ElementKind::#kind, &[#(#bonds),*], &[#(#mods),*]))
        });
        let bonds = info.bonds.iter().map(|b| {
            let n = str_lit(&b.name);
            let (f, t) = (usize_lit(b.from), usize_lit(b.to));
            quote!((#n, #f, #t))
        });
        let groups = info.groups.iter().map(|g| {
            let n = str_lit(&g.name);
            let els = g.elements.iter().map(|e| usize_lit(*e));
            quote!((#n, &[#(#els),*]))
        });
        let outputs = info.outputs.iter().map(|o| str_lit(o));
        let units =
            |us: &[Option<String>]| -> Vec<TokenStream> { us.iter().map(optional_str).collect() };
        let (state_units, output_units, param_units) = (
            units(&info.units.states),
            units(&info.units.outputs),
            units(&info.units.parameters),
        );
        let bond_units: Vec<TokenStream> = info
            .units
            .bonds
            .iter()
            .map(|b| {
                let (effort, flow) = (optional_str(&b.effort), optional_str(&b.flow));
                quote!((#effort, #flow))
            })
            .collect();
        let initial_condition = match info.initial_condition {
            bgc_runtime::InitialCondition::Given => quote!(Given),
            bgc_runtime::InitialCondition::Equilibrium => quote!(Equilibrium),
        };
        let states: Vec<TokenStream> = states.collect();
        let params: Vec<TokenStream> = params.collect();
        let elements: Vec<TokenStream> = elements.collect();
        let bonds: Vec<TokenStream> = bonds.collect();
        let groups: Vec<TokenStream> = groups.collect();
        let outputs: Vec<TokenStream> = outputs.map(|o| quote!(#o)).collect();
        // A large model's lists are cut into constants of bounded length, so that no
        // one item grows with the model; small models keep one literal per list.
        let split = [
            states.len(),
            params.len(),
            elements.len(),
            bonds.len(),
            groups.len(),
            outputs.len(),
        ]
        .into_iter()
        .any(|len| len > SPLIT_ABOVE);
        let mut parts = TokenStream::new();
        let mut list = |name: &str, ty: TokenStream, entries: Vec<TokenStream>| {
            static_list(&mut parts, name, &ty, entries, split)
        };
        let (states_ty, states) = list("STATES", quote!((&str, StateKind, Option<usize>)), states);
        let (params_ty, params) = list("PARAMETERS", quote!((&str, f64, Option<&str>)), params);
        let (elements_ty, elements) = list("ELEMENTS", quote!(Element), elements);
        let (bonds_ty, bonds) = list("BONDS", quote!((&str, usize, usize)), bonds);
        let (groups_ty, groups) = list("GROUPS", quote!((&str, &[usize])), groups);
        let (outputs_ty, outputs) = list("OUTPUTS", quote!(&str), outputs);
        let (units_ty, state_units) = list("STATE_UNITS", quote!(Option<&str>), state_units);
        let (_, output_units) = list("OUTPUT_UNITS", quote!(Option<&str>), output_units);
        let (_, param_units) = list("PARAMETER_UNITS", quote!(Option<&str>), param_units);
        let (bond_units_ty, bond_units) = list(
            "BOND_UNITS",
            quote!((Option<&str>, Option<&str>)),
            bond_units,
        );
        let iter = if split {
            quote!(.iter().flat_map(|part| part.iter()))
        } else {
            quote!(.iter())
        };
        quote! {
            #[allow(clippy::all)]
            fn info(&self) -> &::bgc_runtime::ModelInfo {
                use ::bgc_runtime::{
                    BondInfo, ElementInfo, ElementKind, GroupInfo, ModelInfo, ParameterInfo,
                    SignalSource, StateInfo, StateKind,
                };
                type Element = (&'static str, ElementKind, &'static [usize], &'static [SignalSource]);
                #parts
                static STATES: #states_ty = #states;
                static PARAMETERS: #params_ty = #params;
                static ELEMENTS: #elements_ty = #elements;
                static BONDS: #bonds_ty = #bonds;
                static GROUPS: #groups_ty = #groups;
                static OUTPUTS: #outputs_ty = #outputs;
                static UNITS: [#units_ty; 3] = [#state_units, #output_units, #param_units];
                static BOND_UNITS: #bond_units_ty = #bond_units;
                let units = |i: usize| UNITS[i] #iter .map(|u| u.map(str::to_string)).collect();
                static INFO: ::std::sync::OnceLock<ModelInfo> = ::std::sync::OnceLock::new();
                INFO.get_or_init(|| ModelInfo {
                    name: #name.to_string(),
                    states: STATES
                        #iter
                        .map(|&(name, kind, element)| StateInfo { name: name.to_string(), kind, element })
                        .collect(),
                    parameters: PARAMETERS
                        #iter
                        .map(|&(name, default, unit)| ParameterInfo {
                            name: name.to_string(),
                            default,
                            unit: unit.map(str::to_string),
                        })
                        .collect(),
                    elements: ELEMENTS
                        #iter
                        .map(|&(name, kind, bonds, modulated_by)| ElementInfo {
                            name: name.to_string(),
                            kind,
                            bonds: bonds.to_vec(),
                            modulated_by: modulated_by.to_vec(),
                        })
                        .collect(),
                    bonds: BONDS
                        #iter
                        .map(|&(name, from, to)| BondInfo { name: name.to_string(), from, to })
                        .collect(),
                    groups: GROUPS
                        #iter
                        .map(|&(name, elements)| GroupInfo {
                            name: name.to_string(),
                            elements: elements.to_vec(),
                        })
                        .collect(),
                    outputs: OUTPUTS #iter .map(|o| o.to_string()).collect(),
                    initial_condition: ::bgc_runtime::InitialCondition::#initial_condition,
                    units: ::bgc_runtime::QuantityUnits {
                        states: units(0),
                        outputs: units(1),
                        parameters: units(2),
                        bonds: BOND_UNITS
                            #iter
                            .map(|&(effort, flow)| ::bgc_runtime::BondUnits {
                                effort: effort.map(str::to_string),
                                flow: flow.map(str::to_string),
                            })
                            .collect(),
                    },
                })
            }
        }
    }
}

/// `Some("...")` or `None`, as a literal of type `Option<&str>`.
fn optional_str(text: &Option<String>) -> TokenStream {
    match text {
        Some(t) => {
            let t = str_lit(t);
            quote!(Some(#t))
        }
        None => quote!(None),
    }
}

/// The type and value of one metadata list: `&[T]` and its literal, or, `split`, `&[&[T]]`
/// and the list of constants `NAME_PART_N` of at most [`PART_STEPS`] entries each, whose
/// declarations go to `parts`.
fn static_list(
    parts: &mut TokenStream,
    name: &str,
    ty: &TokenStream,
    entries: Vec<TokenStream>,
    split: bool,
) -> (TokenStream, TokenStream) {
    if !split {
        return (quote!(&[#ty]), quote!(&[#(#entries),*]));
    }
    let mut names = Vec::new();
    for (n, chunk) in entries.chunks(PART_STEPS).enumerate() {
        let id = format_ident!("{}_PART_{}", name, n);
        parts.extend(quote!(const #id: &[#ty] = &[#(#chunk),*];));
        names.push(id);
    }
    (quote!(&[&[#ty]]), quote!(&[#(#names),*]))
}

/// The variant name of an element kind in generated code: its `Debug` name, which
/// is the Rust variant's, so there is no second table to keep in step.
pub(super) fn element_kind(k: ElementKind) -> String {
    format!("{k:?}")
}
