//! Code generation, item emitters: the `eval` function, `prepare`, initial state, energies, tables
//! and the dense solve.

use super::*;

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

    pub(super) fn eval_fn(&self) -> TokenStream {
        let mut names = Names::new();
        let (params, consts) = self.param_names(&mut names);
        let states = self.state_names(&mut names);
        let vars: Vec<Option<Ident>> = self
            .s
            .vars
            .iter()
            .map(|v| Some(names.fresh(&v.name)))
            .collect();
        let scope = Scope {
            time: Some(format_ident!("t")),
            params: params.clone(),
            consts: consts.clone(),
            states: states.clone(),
            vars: vars.clone(),
            generic: true,
        };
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
        let read_k = self.read_k(&params, &consts, &used);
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

    pub(super) fn prepare_fn(&self) -> TokenStream {
        let mut names = Names::new();
        let (params, consts) = self.param_names(&mut names);
        let scope = self.f64_scope(params.clone(), consts.clone(), vec![]);
        let mut body = TokenStream::new();
        for (i, (p, def)) in params.iter().zip(&self.s.params).enumerate() {
            let d = scope.expr(&fold(&def.default), &self.tables).ts;
            let i = usize_lit(i);
            body.extend(quote! {
                let #p = match overrides.get(#i) {
                    Some(Some(v)) => *v,
                    _ => #d,
                };
            });
        }
        for (c, def) in consts.iter().zip(&self.s.constants) {
            let e = scope.expr(&fold(&def.expr), &self.tables).ts;
            body.extend(quote!(let #c = #e;));
        }
        let all = params.iter().chain(&consts);
        quote! {
            #[allow(unused_variables, unused_imports, non_snake_case, clippy::all)]
            fn prepare(&self, overrides: &[Option<f64>]) -> Vec<f64> {
                use ::bgc_runtime::Scalar;
                #body
                vec![#(#all),*]
            }
        }
    }

    pub(super) fn initial_fn(&self) -> TokenStream {
        let mut names = Names::new();
        let (params, consts) = self.param_names(&mut names);
        let mut used = HashSet::new();
        let inits: Vec<IrExpr> = self.s.states.iter().map(|s| fold(&s.initial)).collect();
        for e in &inits {
            e.for_each_leaf(&mut |l| {
                used.insert(*l);
            });
        }
        let read_k = self.read_k(&params, &consts, &used);
        let scope = self.f64_scope(params, consts, vec![]);
        let mut body = TokenStream::new();
        for (i, e) in inits.iter().enumerate() {
            let c = scope.expr(e, &self.tables).ts;
            let i = usize_lit(i);
            body.extend(quote!(x0[#i] = #c;));
        }
        quote! {
            #[allow(unused_variables, unused_imports, non_snake_case, clippy::all)]
            fn initial_state(&self, k: &[f64], x0: &mut [f64]) {
                use ::bgc_runtime::Scalar;
                #read_k
                #body
            }
        }
    }

    pub(super) fn energy_fn(&self) -> TokenStream {
        let mut names = Names::new();
        let (params, consts) = self.param_names(&mut names);
        let states = self.state_names(&mut names);
        let mut used = HashSet::new();
        let exprs: Vec<Option<IrExpr>> = self
            .s
            .states
            .iter()
            .map(|s| s.energy.as_ref().map(fold))
            .collect();
        for e in exprs.iter().flatten() {
            e.for_each_leaf(&mut |l| {
                used.insert(*l);
            });
        }
        let read_k = self.read_k(&params, &consts, &used);
        let mut read_x = TokenStream::new();
        for (i, s) in states.iter().enumerate() {
            if let (Some(s), true) = (s, used.contains(&Leaf::State(StateId(i)))) {
                let i = usize_lit(i);
                read_x.extend(quote!(let #s = x[#i];));
            }
        }
        let scope = self.f64_scope(params, consts, states);
        let mut body = TokenStream::new();
        for (i, e) in exprs.iter().enumerate() {
            let c = match e {
                Some(e) => scope.expr(e, &self.tables).ts,
                None => quote!(f64::NAN),
            };
            let i = usize_lit(i);
            body.extend(quote!(energy[#i] = #c;));
        }
        quote! {
            #[allow(unused_variables, unused_imports, non_snake_case, clippy::all)]
            fn stored_energy(&self, x: &[f64], k: &[f64], energy: &mut [f64]) {
                use ::bgc_runtime::Scalar;
                #read_k
                #read_x
                #body
            }
        }
    }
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
