//! Random valid bond graphs as `.bg` source, deterministic in a seed.
//!
//! Shared by `build.rs` (which compiles a fixed set of seeds) and the tests (which
//! also draw fresh ones for the interpreter). No dependencies, so the build script can
//! include it with `#[path]`.
//!
//! Guarantees of [`graph`]: the graph is a tree of 0- and 1-junctions joined by bonds,
//! TFs, MTFs and MGYs (modulated by time or a state) and GYs, whose causality is
//! integral and has no algebraic loop by construction: every 1-junction has exactly
//! one I (which sets its flow) and every 0-junction exactly one C (which sets its
//! effort); a plain bond or (M)TF joins junctions of opposite kinds and a (M)GY
//! junctions of the same kind; Se and linear or flow-driven R sit on 1-junctions, Sf
//! and effort-driven R on 0-junctions. All I and C are linear (closed-form stored
//! energy). [`Spec::lossy`] and [`Spec::sourced`] say
//! whether the graph has R elements and sources; bond directions are random.

/// What [`graph`] produced.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    pub source: String,
    /// Has R elements.
    pub lossy: bool,
    /// Has sources.
    pub sourced: bool,
}

/// splitmix64: small, fast and good enough to pick structures.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)`.
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    /// A value in `[lo, hi)`, rounded to 3 significant digits for readable sources.
    fn value(&mut self, lo: f64, hi: f64) -> f64 {
        let v = lo + (hi - lo) * self.unit();
        let digits = 2 - v.abs().log10().floor() as i32;
        let scale = 10f64.powi(digits);
        (v * scale).round() / scale
    }
}

/// A bond between `a` and `b`, in a random direction.
fn bond(rng: &mut Rng, out: &mut String, a: &str, b: &str) {
    if rng.chance(0.5) {
        out.push_str(&format!("    {a} -> {b};\n"));
    } else {
        out.push_str(&format!("    {b} -> {a};\n"));
    }
}

/// The random bond graph of `seed`.
pub fn graph(seed: u64) -> Spec {
    let mut rng = Rng(seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ 0x0005_DEEC_E66D);
    let lossy = !rng.chance(1.0 / 3.0);
    let sourced = !rng.chance(1.0 / 3.0);
    let n = 1 + rng.below(5);
    // is_one[i]: junction i is a 1-junction.
    let mut is_one = vec![rng.chance(0.5)];
    let mut decls = String::new();
    let mut bonds = String::new();
    let mut params = String::new();
    let mut extras = String::new();
    let mut any_source = false;
    let mut any_r = false;
    for i in 1..n {
        let parent = rng.below(i);
        let link = rng.below(5);
        let child_one = match link {
            // (M)GY keeps the junction kind, a bond or (M)TF flips it.
            3 | 4 => is_one[parent],
            _ => !is_one[parent],
        };
        is_one.push(child_one);
        let (p, c) = (format!("j{parent}"), format!("j{i}"));
        // The state that fixes the parent junction's common variable: what modulated
        // 2-ports read (a state-modulated 2-port still conserves power).
        let parent_state = if is_one[parent] {
            format!("m{parent}.p")
        } else {
            format!("s{parent}.q")
        };
        if link == 0 {
            bond(&mut rng, &mut bonds, &p, &c);
        } else {
            let tp = format!("tp{i}");
            let modulus = rng.value(0.3, 3.0);
            let wobble = rng.value(0.05, 0.2);
            let w = rng.value(0.5, 4.0);
            match link {
                1 => decls.push_str(&format!("    TF {tp} = {modulus};\n")),
                2 if rng.chance(0.5) => decls.push_str(&format!(
                    "    MTF {tp} = {modulus} + {wobble} * sin({w} * t);\n"
                )),
                2 => decls.push_str(&format!(
                    "    MTF {tp} = {modulus} + {wobble} * cos({parent_state});\n"
                )),
                3 => decls.push_str(&format!("    GY {tp} = {modulus};\n")),
                _ => decls.push_str(&format!(
                    "    MGY {tp} = {modulus} + {wobble} * sin({parent_state} + {w} * t);\n"
                )),
            }
            // Port 1 is the bond into the 2-port; either side may be port 1.
            let (a, b) = if rng.chance(0.5) { (&p, &c) } else { (&c, &p) };
            bonds.push_str(&format!("    {a} -> {tp};\n    {tp} -> {b};\n"));
        }
    }
    for (i, &one) in is_one.iter().enumerate() {
        let j = format!("j{i}");
        decls.push_str(&format!("    {} {j};\n", if one { "1" } else { "0" }));
        // The element that sets the junction's common variable, then the others.
        let (main, main_kind, other_kind) = if one {
            (format!("m{i}"), "I", "C")
        } else {
            (format!("s{i}"), "C", "I")
        };
        let main_value = if main_kind == "I" {
            rng.value(0.5, 3.0)
        } else {
            rng.value(0.02, 0.5)
        };
        if rng.chance(0.5) {
            params.push_str(&format!("    param {main}_v = {main_value};\n"));
            decls.push_str(&format!("    {main_kind} {main} = {main}_v;\n"));
        } else {
            decls.push_str(&format!("    {main_kind} {main} = {main_value};\n"));
        }
        bond(&mut rng, &mut bonds, &j, &main);
        let state = if main_kind == "I" { "p" } else { "q" };
        extras.push_str(&format!(
            "    init {main}.{state} = {};\n",
            rng.value(-1.0, 1.0)
        ));
        if rng.chance(0.4) {
            let o = format!("o{i}");
            let v = if other_kind == "I" {
                rng.value(0.5, 3.0)
            } else {
                rng.value(0.02, 0.5)
            };
            decls.push_str(&format!("    {other_kind} {o} = {v};\n"));
            bond(&mut rng, &mut bonds, &j, &o);
        }
        if lossy && rng.chance(0.6) {
            any_r = true;
            let r = format!("r{i}");
            let c = rng.value(0.05, 2.0);
            match (rng.below(2), one) {
                (0, _) => decls.push_str(&format!("    R {r} = {c};\n")),
                // Nonlinear laws in the causal form the junction imposes.
                (_, true) => {
                    decls.push_str(&format!("    R {r}: e = {c} * abs(f) * f + {c} * f;\n"))
                }
                (_, false) => {
                    decls.push_str(&format!("    R {r}: f = {c} * e + 0.1 * e * e * e;\n"))
                }
            }
            bond(&mut rng, &mut bonds, &j, &r);
        }
        let want_source = sourced && (rng.chance(0.4) || (!any_source && i + 1 == n));
        if want_source {
            any_source = true;
            let s = format!("src{i}");
            let a = rng.value(0.2, 2.0);
            let w = rng.value(0.5, 5.0);
            match (one, rng.below(2)) {
                (true, 0) => decls.push_str(&format!("    Se {s} = {a};\n")),
                (true, _) => decls.push_str(&format!("    MSe {s} = {a} * sin({w} * t);\n")),
                (false, 0) => decls.push_str(&format!("    Sf {s} = {a};\n")),
                (false, _) => decls.push_str(&format!("    MSf {s} = {a} * cos({w} * t);\n")),
            }
            // Sources point into the graph: their power is `e f` on this bond.
            bonds.push_str(&format!("    {s} -> {j};\n"));
        }
    }
    let first_state = if is_one[0] { "m0.p" } else { "s0.q" };
    extras.push_str(&format!("    output first = {first_state};\n"));
    extras.push_str(&format!(
        "    output j0_{} = j0.{};\n",
        if is_one[0] { "f" } else { "e" },
        if is_one[0] { "f" } else { "e" }
    ));
    let source = format!(
        "// Random bond graph, seed {seed} (bgc-codegen-example random_graph).\nmodel random_{seed} {{\n    // Random laws mix dimensions: contradictions are warnings.\n    units warn;\n{params}{decls}{bonds}{extras}}}\n"
    );
    Spec {
        source,
        lossy: any_r,
        sourced: any_source,
    }
}
