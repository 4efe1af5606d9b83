//! Code generation, item emitters: the `eval` function (split into parts of bounded
//! size for large models), `prepare`, initial state, energies, tables and the dense
//! solve.

use super::*;
use bgc_lang::equations::ir::VarId;

impl Gen<'_> {
    pub(super) fn tables_code(&self) -> TokenStream {
        let mut out = TokenStream::new();
        for (t, (xs_id, ys_id)) in self.s.tables.iter().zip(&self.tables) {
            let n = usize_lit(t.xs.len());
            let xs = t.xs.iter().map(|v| lit(*v).ts);
            let ys = t.ys.iter().map(|v| lit(*v).ts);
            let doc = format!(" Table `{}`: abscissae.", t.name);
            let doc_y = format!(" Table `{}`: values.", t.name);
            out.extend(quote! {
                #[doc = #doc]
                #[allow(clippy::all)]
                static #xs_id: [f64; #n] = [#(#xs),*];
                #[doc = #doc_y]
                #[allow(clippy::all)]
                static #ys_id: [f64; #n] = [#(#ys),*];
            });
        }
        out
    }

    /// The names `eval` and its split parts use: parameters, constants, states and
    /// every variable, in one namespace, generic over `T`.
    fn eval_scope(&self) -> Scope {
        let mut names = Names::new();
        let (params, consts) = self.param_names(&mut names);
        let states = self.state_names(&mut names);
        let vars: Vec<Option<Ident>> = self
            .s
            .vars
            .iter()
            .map(|v| Some(names.fresh(&v.name)))
            .collect();
        Scope {
            time: Some(format_ident!("t")),
            params,
            consts,
            states,
            vars,
            generic: true,
        }
    }

    pub(super) fn eval_fn(&self) -> TokenStream {
        if let Some(split) = self.split_eval_fn() {
            return split;
        }
        let scope = self.eval_scope();
        let (params, consts, states, vars) =
            (&scope.params, &scope.consts, &scope.states, &scope.vars);
        let mut used = HashSet::new();
        let mut collect = |e: &IrExpr| {
            e.for_each_leaf(&mut |l| {
                used.insert(*l);
            })
        };
        for step in self.steps.iter().chain(&self.output_steps) {
            match step {
                Step::Assign { expr, .. } => collect(expr),
                Step::Linear { matrix, rhs, .. } => {
                    matrix.iter().flatten().for_each(&mut collect);
                    rhs.iter().for_each(&mut collect);
                }
            }
        }
        let n = usize_lit(self.n_states());
        let nk = usize_lit(self.n_k());
        let read_k = self.read_k(params, consts, &used);
        let mut read_x = TokenStream::new();
        for (i, s) in states.iter().enumerate() {
            if let (Some(s), true) = (s, used.contains(&Leaf::State(StateId(i)))) {
                let i = usize_lit(i);
                read_x.extend(quote!(let #s = x[#i];));
            }
        }
        let body = self.steps_code(&scope, &self.steps);
        let out_body = self.steps_code(&scope, &self.output_steps);
        let var_ts = |v: usize| match vars.get(v).and_then(|x| x.as_ref()) {
            Some(id) => quote!(#id),
            None => quote!(T::from(f64::NAN)),
        };
        let mut write_dx = TokenStream::new();
        for (i, st) in self.s.states.iter().enumerate() {
            let v = var_ts(st.derivative.0);
            let i = usize_lit(i);
            write_dx.extend(quote!(dx[#i] = #v;));
        }
        let mut write_bonds = TokenStream::new();
        for (b, bv) in self.s.bonds.iter().enumerate() {
            let (e, f) = (var_ts(bv.effort.0), var_ts(bv.flow.0));
            let b = usize_lit(b);
            write_bonds.extend(quote!(effort[#b] = #e.value(); flow[#b] = #f.value();));
        }
        let mut write_y = TokenStream::new();
        for (i, &v) in self.s.outputs.iter().enumerate() {
            let v = var_ts(v.0);
            let i = usize_lit(i);
            write_y.extend(quote!(y[#i] = #v.value();));
        }
        let nb = usize_lit(self.s.bonds.len());
        let ny = usize_lit(self.s.outputs.len());
        quote! {
            /// The causal equations, in order, over values (`f64`) or dual numbers.
            /// `INSTRUMENT` also writes every bond's effort and flow; `OUTPUTS` also
            /// evaluates the outputs.
            #[inline(always)]
            #[allow(unused_variables, unused_imports, non_snake_case, clippy::all)]
            fn eval<T: ::bgc_runtime::Scalar, const INSTRUMENT: bool, const OUTPUTS: bool>(
                t: T,
                x: &[T],
                k: &[f64],
                dx: &mut [T],
                effort: &mut [f64],
                flow: &mut [f64],
                y: &mut [f64],
            ) {
                use ::bgc_runtime::Scalar;
                let x: &[T; #n] = x[..#n].try_into().unwrap();
                let k: &[f64; #nk] = k[..#nk].try_into().unwrap();
                let dx: &mut [T; #n] = (&mut dx[..#n]).try_into().unwrap();
                #read_k
                #read_x
                #body
                #write_dx
                if INSTRUMENT {
                    let effort: &mut [f64; #nb] = (&mut effort[..#nb]).try_into().unwrap();
                    let flow: &mut [f64; #nb] = (&mut flow[..#nb]).try_into().unwrap();
                    #write_bonds
                }
                if OUTPUTS {
                    let y: &mut [f64; #ny] = (&mut y[..#ny]).try_into().unwrap();
                    #out_body
                    #write_y
                }
            }
        }
    }

    pub(super) fn steps_code(&self, scope: &Scope, steps: &[Step]) -> TokenStream {
        let mut out = TokenStream::new();
        for step in steps {
            match step {
                Step::Assign { var, expr, .. } => {
                    let code = scope.expr(expr, &self.tables).as_t().ts;
                    match scope.vars.get(var.0).and_then(|v| v.as_ref()) {
                        Some(id) => out.extend(quote!(let #id: T = #code;)),
                        None => out.extend(quote!(let _: T = #code;)),
                    }
                }
                Step::Linear {
                    unknowns,
                    matrix,
                    rhs,
                    ..
                } => {
                    let n = usize_lit(unknowns.len());
                    let rows = matrix.iter().map(|row| {
                        let cells = row.iter().map(|e| scope.expr(e, &self.tables).as_t().ts);
                        quote!([#(#cells),*])
                    });
                    let rhs = rhs.iter().map(|e| scope.expr(e, &self.tables).as_t().ts);
                    let ids: Vec<TokenStream> = unknowns
                        .iter()
                        .map(|u| match scope.vars.get(u.0).and_then(|v| v.as_ref()) {
                            Some(id) => quote!(#id),
                            None => quote!(_),
                        })
                        .collect();
                    out.extend(quote! {
                        let [#(#ids),*]: [T; #n] = {
                            let mut a: [[T; #n]; #n] = [#(#rows),*];
                            let mut b: [T; #n] = [#(#rhs),*];
                            Self::solve_linear(&mut a, &mut b);
                            b
                        };
                    });
                }
            }
        }
        out
    }

    /// A scope for the `f64`-only functions (prepare, initial state, energy).
    pub(super) fn f64_scope(
        &self,
        params: Vec<Ident>,
        consts: Vec<Ident>,
        states: Vec<Option<Ident>>,
    ) -> Scope {
        Scope {
            time: None,
            params,
            consts,
            states,
            vars: vec![],
            generic: false,
        }
    }

    /// `prepare`: the parameters in order (overrides first), then the constants. A
    /// model with more than [`SPLIT_ABOVE`] of them gets it in parts of at most
    /// [`PART_STEPS`] (`prepare_part_N`), in the same order, each reading what earlier
    /// parts computed from `k` and writing its own values there. Returns the trait
    /// method and the inherent parts.
    pub(super) fn prepare_fn(&self) -> (TokenStream, TokenStream) {
        let mut names = Names::new();
        let (params, consts) = self.param_names(&mut names);
        let scope = self.f64_scope(params.clone(), consts.clone(), vec![]);
        let np = self.s.params.len();
        // One `let` per entry of `k`, with the leaves its value reads.
        let mut entries: Vec<(TokenStream, HashSet<Leaf>)> = Vec::new();
        for (i, (p, def)) in params.iter().zip(&self.s.params).enumerate() {
            let default = fold(&def.default);
            let d = scope.expr(&default, &self.tables).ts;
            let i = usize_lit(i);
            entries.push((
                quote! {
                    let #p = match overrides.get(#i) {
                        Some(Some(v)) => *v,
                        _ => #d,
                    };
                },
                leaves_of(&default),
            ));
        }
        for (c, def) in consts.iter().zip(&self.s.constants) {
            let value = fold(&def.expr);
            let e = scope.expr(&value, &self.tables).ts;
            entries.push((quote!(let #c = #e;), leaves_of(&value)));
        }
        let all: Vec<&Ident> = params.iter().chain(&consts).collect();
        if entries.len() <= SPLIT_ABOVE {
            let body = entries.into_iter().map(|(ts, _)| ts);
            let method = quote! {
                #[allow(unused_variables, unused_imports, non_snake_case, clippy::all)]
                fn prepare(&self, overrides: &[Option<f64>]) -> Vec<f64> {
                    use ::bgc_runtime::Scalar;
                    #(#body)*
                    vec![#(#all),*]
                }
            };
            return (method, TokenStream::new());
        }
        let leaf_of = |i: usize| {
            if i < np {
                Leaf::Param(ParamId(i))
            } else {
                Leaf::Const(ConstId(i - np))
            }
        };
        let mut parts = TokenStream::new();
        let mut calls = TokenStream::new();
        for (n, start) in (0..entries.len()).step_by(PART_STEPS).enumerate() {
            let range = start..(start + PART_STEPS).min(entries.len());
            let own: HashSet<Leaf> = range.clone().map(leaf_of).collect();
            let mut reads: HashSet<Leaf> = HashSet::new();
            for (_, leaves) in &entries[range.clone()] {
                reads.extend(leaves.iter().filter(|l| !own.contains(l)).copied());
            }
            let read_k = self.read_k(&params, &consts, &reads);
            let body = entries[range.clone()].iter().map(|(ts, _)| ts);
            let writes = range.map(|i| {
                let id = all[i];
                let i = usize_lit(i);
                quote!(k[#i] = #id;)
            });
            let name = format_ident!("prepare_part_{}", n);
            let doc = format!(" Parameters and constants, part {} of `prepare`.", n + 1);
            parts.extend(quote! {
                #[doc = #doc]
                #[inline(never)]
                #[allow(unused_variables, unused_imports, non_snake_case, clippy::all)]
                fn #name(overrides: &[Option<f64>], k: &mut [f64]) {
                    use ::bgc_runtime::Scalar;
                    #read_k
                    #(#body)*
                    #(#writes)*
                }
            });
            calls.extend(quote!(Self::#name(overrides, &mut k);));
        }
        let nk = usize_lit(self.n_k());
        let method = quote! {
            fn prepare(&self, overrides: &[Option<f64>]) -> Vec<f64> {
                // Every entry is written by the part that computes it, before any later
                // part reads it.
                let mut k = vec![f64::NAN; #nk];
                #calls
                k
            }
        };
        (method, parts)
    }

    /// `initial_state`: one value per state, from the parameters and constants; in
    /// parts of at most [`PART_STEPS`] states (`initial_state_part_N`) above
    /// [`SPLIT_ABOVE`] states. Returns the trait method and the inherent parts.
    pub(super) fn initial_fn(&self) -> (TokenStream, TokenStream) {
        let mut names = Names::new();
        let (params, consts) = self.param_names(&mut names);
        let inits: Vec<IrExpr> = self.s.states.iter().map(|s| fold(&s.initial)).collect();
        let scope = self.f64_scope(params.clone(), consts.clone(), vec![]);
        let body_of = |range: std::ops::Range<usize>| {
            let mut used = HashSet::new();
            let mut body = TokenStream::new();
            for (i, init) in inits.iter().enumerate().take(range.end).skip(range.start) {
                used.extend(leaves_of(init));
                let c = scope.expr(init, &self.tables).ts;
                let i = usize_lit(i);
                body.extend(quote!(x0[#i] = #c;));
            }
            let read_k = self.read_k(&params, &consts, &used);
            quote!(#read_k #body)
        };
        split_method(
            "initial_state",
            "Initial values",
            quote!(k: &[f64], x0: &mut [f64]),
            quote!(k, x0),
            inits.len(),
            body_of,
        )
    }

    /// `stored_energy`: one closed-form energy per state (NaN where there is none); in
    /// parts of at most [`PART_STEPS`] states (`stored_energy_part_N`) above
    /// [`SPLIT_ABOVE`] states. Returns the trait method and the inherent parts.
    pub(super) fn energy_fn(&self) -> (TokenStream, TokenStream) {
        let mut names = Names::new();
        let (params, consts) = self.param_names(&mut names);
        let states = self.state_names(&mut names);
        let exprs: Vec<Option<IrExpr>> = self
            .s
            .states
            .iter()
            .map(|s| s.energy.as_ref().map(fold))
            .collect();
        let scope = self.f64_scope(params.clone(), consts.clone(), states.clone());
        let body_of = |range: std::ops::Range<usize>| {
            let mut used = HashSet::new();
            let mut body = TokenStream::new();
            for (i, energy) in exprs.iter().enumerate().take(range.end).skip(range.start) {
                let c = match energy {
                    Some(e) => {
                        used.extend(leaves_of(e));
                        scope.expr(e, &self.tables).ts
                    }
                    None => quote!(f64::NAN),
                };
                let i = usize_lit(i);
                body.extend(quote!(energy[#i] = #c;));
            }
            let read_k = self.read_k(&params, &consts, &used);
            let mut read_x = TokenStream::new();
            for (i, s) in states.iter().enumerate() {
                if let (Some(s), true) = (s, used.contains(&Leaf::State(StateId(i)))) {
                    let i = usize_lit(i);
                    read_x.extend(quote!(let #s = x[#i];));
                }
            }
            quote!(#read_k #read_x #body)
        };
        split_method(
            "stored_energy",
            "Stored energies",
            quote!(x: &[f64], k: &[f64], energy: &mut [f64]),
            quote!(x, k, energy),
            exprs.len(),
            body_of,
        )
    }
}

/// A `Model` method `name(&self, signature)` over `len` entries whose straight-line body
/// `body_of` writes for a range of them: the body itself up to [`SPLIT_ABOVE`] entries,
/// above that calls, in order, to inherent functions `name_part_N(signature)` of at most
/// [`PART_STEPS`] entries each, documented as "`what`, part N of `name`". Returns the
/// trait method and the inherent parts.
fn split_method(
    name: &str,
    what: &str,
    signature: TokenStream,
    arguments: TokenStream,
    len: usize,
    body_of: impl Fn(std::ops::Range<usize>) -> TokenStream,
) -> (TokenStream, TokenStream) {
    let method_name = format_ident!("{}", name);
    if len <= SPLIT_ABOVE {
        let body = body_of(0..len);
        let method = quote! {
            #[allow(unused_variables, unused_imports, non_snake_case, clippy::all)]
            fn #method_name(&self, #signature) {
                use ::bgc_runtime::Scalar;
                #body
            }
        };
        return (method, TokenStream::new());
    }
    let mut parts = TokenStream::new();
    let mut calls = TokenStream::new();
    for (n, start) in (0..len).step_by(PART_STEPS).enumerate() {
        let body = body_of(start..(start + PART_STEPS).min(len));
        let part = format_ident!("{}_part_{}", name, n);
        let doc = format!(" {what}, part {} of `{name}`.", n + 1);
        parts.extend(quote! {
            #[doc = #doc]
            #[inline(never)]
            #[allow(unused_variables, unused_imports, non_snake_case, clippy::all)]
            fn #part(#signature) {
                use ::bgc_runtime::Scalar;
                #body
            }
        });
        calls.extend(quote!(Self::#part(#arguments);));
    }
    let method = quote! {
        fn #method_name(&self, #signature) {
            #calls
        }
    };
    (method, parts)
}

/// The parameters, constants, states and variables an expression reads.
fn leaves_of(e: &IrExpr) -> HashSet<Leaf> {
    let mut leaves = HashSet::new();
    e.for_each_leaf(&mut |l| {
        leaves.insert(*l);
    });
    leaves
}

/// The dense solve of algebraic loops: the interpreter's `solve_dense`, over
/// fixed-size arrays.
pub(super) fn solve_fn() -> TokenStream {
    quote! {
        /// Solves `a u = b` in place (solution in `b`): Gaussian elimination with
        /// partial pivoting on the values, as the interpreter does.
        #[inline(always)]
        #[allow(clippy::all)]
        fn solve_linear<T: ::bgc_runtime::Scalar, const N: usize>(a: &mut [[T; N]; N], b: &mut [T; N]) {
            for col in 0..N {
                let mut piv = col;
                for r in col + 1..N {
                    if a[r][col].value().abs() > a[piv][col].value().abs() {
                        piv = r;
                    }
                }
                if piv != col {
                    a.swap(col, piv);
                    b.swap(col, piv);
                }
                let d = a[col][col];
                for r in col + 1..N {
                    let factor = a[r][col] / d;
                    if factor.value() == 0.0 && factor == T::from(0.0) {
                        continue;
                    }
                    for j in col..N {
                        let v = a[r][j] - factor * a[col][j];
                        a[r][j] = v;
                    }
                    let v = b[r] - factor * b[col];
                    b[r] = v;
                }
            }
            for col in (0..N).rev() {
                let mut s = b[col];
                for j in col + 1..N {
                    s = s - a[col][j] * b[j];
                }
                b[col] = s / a[col][col];
            }
        }
    }
}

/// Causal steps per function when a large model's `eval` is split into parts: small
/// enough that rustc and LLVM work in time linear in the model (their cost grows
/// faster than linearly in the size of one function), large enough that the calls
/// between parts cost nothing measurable.
pub(super) const PART_STEPS: usize = 256;

/// Models with more steps (state and output steps together) than this get a split
/// `eval`; every smaller model keeps the single straight-line function, so its code
/// and speed are unchanged.
pub(super) const SPLIT_ABOVE: usize = 512;

/// One function of a split `eval`.
struct Part<'s> {
    steps: &'s [Step],
    /// Part of the output evaluation (runs only with `OUTPUTS`).
    output: bool,
    /// Leaves the part reads (its steps, and the results it writes out).
    reads: HashSet<Leaf>,
}

/// The variables a step assigns.
fn step_defines(step: &Step) -> Vec<VarId> {
    match step {
        Step::Assign { var, .. } => vec![*var],
        Step::Linear { unknowns, .. } => unknowns.clone(),
    }
}

fn step_leaves(step: &Step, leaves: &mut HashSet<Leaf>) {
    let mut collect = |e: &IrExpr| {
        e.for_each_leaf(&mut |l| {
            leaves.insert(*l);
        })
    };
    match step {
        Step::Assign { expr, .. } => collect(expr),
        Step::Linear { matrix, rhs, .. } => {
            matrix.iter().flatten().for_each(&mut collect);
            rhs.iter().for_each(&mut collect);
        }
    }
}

impl Gen<'_> {
    /// `eval` of a model above [`SPLIT_ABOVE`] steps: the same steps in the same order,
    /// cut into functions of at most [`PART_STEPS`] steps (`eval_part_N`, then
    /// `eval_outputs_part_N`), never inlined into each other. A variable computed in
    /// one part and read in a later one travels through one slot of a stack array
    /// `__carried` (written once, after its step; read at the start of the reading part);
    /// each state's derivative, each bond's effort and flow and each output is
    /// written by the part that computes it (outputs by the last output part), so
    /// the values and their order of evaluation are those of the single function.
    pub(super) fn split_eval_fn(&self) -> Option<TokenStream> {
        if self.steps.len() + self.output_steps.len() <= SPLIT_ABOVE {
            return None;
        }
        let scope = self.eval_scope();
        let (params, consts, states, vars) =
            (&scope.params, &scope.consts, &scope.states, &scope.vars);

        let mut parts: Vec<Part> = Vec::new();
        let state_chunks: Vec<&[Step]> = if self.steps.is_empty() {
            vec![&[]]
        } else {
            self.steps.chunks(PART_STEPS).collect()
        };
        let output_chunks: Vec<&[Step]> = if self.output_steps.is_empty() {
            vec![&[]]
        } else {
            self.output_steps.chunks(PART_STEPS).collect()
        };
        for (chunks, output) in [(state_chunks, false), (output_chunks, true)] {
            for steps in chunks {
                let mut reads = HashSet::new();
                for step in steps {
                    step_leaves(step, &mut reads);
                }
                parts.push(Part {
                    steps,
                    output,
                    reads,
                });
            }
        }
        let n_vars = self.s.vars.len();
        let mut defined_in: Vec<Option<usize>> = vec![None; n_vars];
        for (p, part) in parts.iter().enumerate() {
            for step in part.steps {
                for v in step_defines(step) {
                    if let Some(d) = defined_in.get_mut(v.0) {
                        *d = Some(p);
                    }
                }
            }
        }
        let last_state_part = parts.iter().filter(|p| !p.output).count() - 1;
        let last_part = parts.len() - 1;
        // Who writes each result: the state part that computes it (the last state part
        // for one computed by no state step, outputs by the last part), which then
        // reads it like any other leaf.
        let state_writer = |v: VarId| match defined_in.get(v.0).copied().flatten() {
            Some(p) if p <= last_state_part => p,
            _ => last_state_part,
        };
        let derivative_writer: Vec<usize> = self
            .s
            .states
            .iter()
            .map(|st| state_writer(st.derivative))
            .collect();
        let bond_writer: Vec<(usize, usize)> = self
            .s
            .bonds
            .iter()
            .map(|b| (state_writer(b.effort), state_writer(b.flow)))
            .collect();
        for (st, &p) in self.s.states.iter().zip(&derivative_writer) {
            parts[p].reads.insert(Leaf::Var(st.derivative));
        }
        for (b, &(pe, pf)) in self.s.bonds.iter().zip(&bond_writer) {
            parts[pe].reads.insert(Leaf::Var(b.effort));
            parts[pf].reads.insert(Leaf::Var(b.flow));
        }
        for &v in &self.s.outputs {
            parts[last_part].reads.insert(Leaf::Var(v));
        }
        // One slot per variable read by a part other than the one computing it.
        let mut slot: Vec<Option<usize>> = vec![None; n_vars];
        let mut n_slots = 0usize;
        for (p, part) in parts.iter().enumerate() {
            let mut crossing: Vec<VarId> = part
                .reads
                .iter()
                .filter_map(|l| match l {
                    Leaf::Var(v) => Some(*v),
                    _ => None,
                })
                .filter(|&v| matches!(defined_in.get(v.0).copied().flatten(), Some(d) if d != p))
                .collect();
            crossing.sort_unstable();
            for v in crossing {
                if slot[v.0].is_none() {
                    slot[v.0] = Some(n_slots);
                    n_slots += 1;
                }
            }
        }

        let n = usize_lit(self.n_states());
        let nk = usize_lit(self.n_k());
        let nb = usize_lit(self.s.bonds.len());
        let ny = usize_lit(self.s.outputs.len());
        let nv = usize_lit(n_slots);
        let var_ts = |v: VarId| match vars.get(v.0).and_then(|x| x.as_ref()) {
            Some(id) => quote!(#id),
            None => quote!(T::from(f64::NAN)),
        };
        let mut items = TokenStream::new();
        let mut state_calls = TokenStream::new();
        let mut output_calls = TokenStream::new();
        let (mut n_state_parts, mut n_output_parts) = (0usize, 0usize);
        for (p, part) in parts.iter().enumerate() {
            let read_k = self.read_k(params, consts, &part.reads);
            let mut prologue = TokenStream::new();
            for (i, s) in states.iter().enumerate() {
                if let (Some(s), true) = (s, part.reads.contains(&Leaf::State(StateId(i)))) {
                    let i = usize_lit(i);
                    prologue.extend(quote!(let #s = x[#i];));
                }
            }
            let mut imported: Vec<VarId> = part
                .reads
                .iter()
                .filter_map(|l| match l {
                    Leaf::Var(v) => Some(*v),
                    _ => None,
                })
                .filter(|&v| matches!(defined_in.get(v.0).copied().flatten(), Some(d) if d != p))
                .collect();
            imported.sort_unstable();
            for v in imported {
                if let (Some(id), Some(s)) = (vars.get(v.0).and_then(|x| x.as_ref()), slot[v.0]) {
                    let s = usize_lit(s);
                    prologue.extend(quote!(let #id: T = __carried[#s];));
                }
            }
            let body = self.steps_code(&scope, part.steps);
            let mut epilogue = TokenStream::new();
            for step in part.steps {
                for var in step_defines(step) {
                    if let (Some(id), Some(Some(s))) =
                        (vars.get(var.0).and_then(|x| x.as_ref()), slot.get(var.0))
                    {
                        let s = usize_lit(*s);
                        epilogue.extend(quote!(__carried[#s] = #id;));
                    }
                }
            }
            let doc;
            if part.output {
                let mut write_y = TokenStream::new();
                if p == last_part {
                    for (i, &v) in self.s.outputs.iter().enumerate() {
                        let v = var_ts(v);
                        let i = usize_lit(i);
                        write_y.extend(quote!(y[#i] = #v.value();));
                    }
                }
                let name = format_ident!("eval_outputs_part_{}", n_output_parts);
                n_output_parts += 1;
                doc = format!(" Output steps, part {n_output_parts} of `eval`.");
                items.extend(quote! {
                    #[doc = #doc]
                    #[inline(never)]
                    #[allow(unused_variables, unused_imports, unused_mut, non_snake_case, clippy::all)]
                    fn #name<T: ::bgc_runtime::Scalar>(
                        t: T,
                        x: &[T; #n],
                        k: &[f64; #nk],
                        __carried: &mut [T; #nv],
                        y: &mut [f64; #ny],
                    ) {
                        use ::bgc_runtime::Scalar;
                        #read_k
                        #prologue
                        #body
                        #epilogue
                        #write_y
                    }
                });
                output_calls.extend(quote!(Self::#name::<T>(t, x, k, &mut __carried, y);));
            } else {
                let mut write_dx = TokenStream::new();
                for (i, (st, &w)) in self.s.states.iter().zip(&derivative_writer).enumerate() {
                    if w == p {
                        let d = var_ts(st.derivative);
                        let i = usize_lit(i);
                        write_dx.extend(quote!(dx[#i] = #d;));
                    }
                }
                let mut write_bonds = TokenStream::new();
                for (b, (bv, &(we, wf))) in self.s.bonds.iter().zip(&bond_writer).enumerate() {
                    let b = usize_lit(b);
                    if we == p {
                        let e = var_ts(bv.effort);
                        write_bonds.extend(quote!(effort[#b] = #e.value();));
                    }
                    if wf == p {
                        let f = var_ts(bv.flow);
                        write_bonds.extend(quote!(flow[#b] = #f.value();));
                    }
                }
                let name = format_ident!("eval_part_{}", n_state_parts);
                n_state_parts += 1;
                doc = format!(" Causal steps, part {n_state_parts} of `eval`.");
                items.extend(quote! {
                    #[doc = #doc]
                    #[inline(never)]
                    #[allow(unused_variables, unused_imports, unused_mut, non_snake_case, clippy::all)]
                    fn #name<T: ::bgc_runtime::Scalar, const INSTRUMENT: bool>(
                        t: T,
                        x: &[T; #n],
                        k: &[f64; #nk],
                        __carried: &mut [T; #nv],
                        dx: &mut [T; #n],
                        effort: &mut [f64],
                        flow: &mut [f64],
                    ) {
                        use ::bgc_runtime::Scalar;
                        #read_k
                        #prologue
                        #body
                        #epilogue
                        #write_dx
                        if INSTRUMENT {
                            let effort: &mut [f64; #nb] = (&mut effort[..#nb]).try_into().unwrap();
                            let flow: &mut [f64; #nb] = (&mut flow[..#nb]).try_into().unwrap();
                            #write_bonds
                        }
                    }
                });
                state_calls.extend(quote!(Self::#name::<T, INSTRUMENT>(t, x, k, &mut __carried, dx, effort, flow);));
            }
        }
        Some(quote! {
            /// The causal equations, in order, over values (`f64`) or dual numbers,
            /// in parts of bounded size (the model is large). `INSTRUMENT` also
            /// writes every bond's effort and flow; `OUTPUTS` also evaluates the
            /// outputs.
            #[inline(always)]
            #[allow(unused_variables, unused_mut, clippy::all)]
            fn eval<T: ::bgc_runtime::Scalar, const INSTRUMENT: bool, const OUTPUTS: bool>(
                t: T,
                x: &[T],
                k: &[f64],
                dx: &mut [T],
                effort: &mut [f64],
                flow: &mut [f64],
                y: &mut [f64],
            ) {
                let x: &[T; #n] = x[..#n].try_into().unwrap();
                let k: &[f64; #nk] = k[..#nk].try_into().unwrap();
                let dx: &mut [T; #n] = (&mut dx[..#n]).try_into().unwrap();
                // Variables that cross from one part to a later one; every slot is
                // written before it is read. (No model name becomes an identifier
                // with two leading underscores: `sanitize` merges runs of them.)
                let mut __carried = [T::from(f64::NAN); #nv];
                #state_calls
                if OUTPUTS {
                    let y: &mut [f64; #ny] = (&mut y[..#ny]).try_into().unwrap();
                    #output_calls
                }
            }

            #items
        })
    }
}
