//! `bgc beam`: the modes of a free-free beam computed two ways, the analytic modal
//! expansion (`bgc_runtime::beam`) and a Hermite finite-element model
//! (`bgc_runtime::beam::fe`), printed side by side.
//!
//! Guarantees: every inconsistent or incomplete combination of inputs is a usage error
//! (exit 2) with a message naming the options involved, before anything is computed;
//! a failure of the computation itself is exit 1. `--json` prints one JSON object with
//! the same numbers as the text report.
//!
//! The beam is described either by `--rhoA` and `--EI` directly, or by a material
//! (`--E`, and `--density` in kg/m^3 or `--weight-density` in N/m^3) and a section
//! (`--box W,H,T`, `--rect W,H`, or `--area A --inertia I`); the two can be mixed
//! (e.g. `--rhoA` given, `EI` from `--E` and the section) but no quantity may be given
//! twice.

use bgc_lang::units::parse_unit;
use bgc_runtime::beam::fe::{free_free_modes, Density, FeModes, Section, SectionProperties, G};
use bgc_runtime::beam::{self, FreeFreeBeam};
use serde_json::{json, Value};
use std::f64::consts::PI;
use std::process::ExitCode;

#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// Beam length L (m; a unit may follow the number: `5283[mm]`).
    #[arg(long, value_parser = in_unit("m"))]
    pub length: Option<f64>,
    /// Mass per unit length rhoA (kg/m).
    #[arg(long = "rhoA", value_name = "KG_PER_M", value_parser = in_unit("kg/m"))]
    pub rho_a: Option<f64>,
    /// Bending stiffness EI (N m^2).
    #[arg(long = "EI", value_name = "N_M2", value_parser = in_unit("N*m^2"))]
    pub ei: Option<f64>,
    /// Young's modulus E (N/m^2 = Pa).
    #[arg(long = "E", value_name = "PA", value_parser = in_unit("Pa"))]
    pub e: Option<f64>,
    /// Mass density (kg/m^3). A weight density (`76812.3[N/m^3]`) is refused here:
    /// divide it by g, or give it as --weight-density.
    #[arg(long, value_name = "KG_PER_M3", value_parser = in_unit("kg/m^3"))]
    pub density: Option<f64>,
    /// Weight density (N/m^3); divided by g = 9.81 m/s^2.
    #[arg(long = "weight-density", value_name = "N_PER_M3", value_parser = in_unit("N/m^3"))]
    pub weight_density: Option<f64>,
    /// Box section: outer width, outer height, wall thickness (m).
    #[arg(
        long = "box",
        value_name = "W,H,T",
        value_delimiter = ',',
        num_args = 1,
        value_parser = in_unit("m")
    )]
    pub box_section: Option<Vec<f64>>,
    /// Solid rectangular section: width, height (m).
    #[arg(long = "rect", value_name = "W,H", value_delimiter = ',', num_args = 1, value_parser = in_unit("m"))]
    pub rect: Option<Vec<f64>>,
    /// Section area A (m^2), with --inertia.
    #[arg(long, value_parser = in_unit("m^2"))]
    pub area: Option<f64>,
    /// Second moment of area for vertical bending I (m^4), with --area.
    #[arg(long, value_parser = in_unit("m^4"))]
    pub inertia: Option<f64>,
    /// Number of flexible modes to report.
    #[arg(long, default_value_t = 3)]
    pub modes: usize,
    /// Number of finite elements.
    #[arg(long, default_value_t = 40)]
    pub elements: usize,
    /// Pitch reference point s_ref (m from the rear end); default L/2.
    #[arg(long = "s-ref", value_parser = in_unit("m"))]
    pub s_ref: Option<f64>,
    /// Points s (m from the rear end) at which to print mode-shape values.
    #[arg(long, value_delimiter = ',', num_args = 1, value_parser = in_unit("m"))]
    pub points: Vec<f64>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// A number with an optional unit after it (`76812.3[N/m^3]`, `5283 [mm]`, `0.162`),
/// in SI of `unit`'s dimension: a number without a unit is taken as in `unit`; a unit
/// of another dimension is refused, and a weight density where a mass density belongs
/// (or the reverse) is named as such, with the conversion by g.
fn in_unit(
    unit: &'static str,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |text: &str| {
        let text = text.trim();
        let (number, given) = match text.find('[') {
            Some(i) => {
                let Some(u) = text[i + 1..].strip_suffix(']') else {
                    return Err(format!("`{text}`: a unit is written in brackets after the number, e.g. `7830[kg/m^3]`"));
                };
                (text[..i].trim(), Some(u))
            }
            None => (text, None),
        };
        let value: f64 = number
            .parse()
            .map_err(|_| format!("`{number}` is not a number"))?;
        let expected = parse_unit(unit).map_err(|e| e.message)?;
        let Some(given) = given else {
            return Ok(value);
        };
        let u = parse_unit(given).map_err(|e| match e.note {
            Some(n) => format!("{} ({n})", e.message),
            None => e.message,
        })?;
        if u.dim == expected.dim {
            return Ok(value * u.scale / expected.scale);
        }
        let weight = parse_unit("N/m^3").map_err(|e| e.message)?.dim;
        let mass = parse_unit("kg/m^3").map_err(|e| e.message)?.dim;
        let si = value * u.scale;
        if u.dim == weight && expected.dim == mass {
            return Err(format!(
                "{value} [{given}] is a weight density (force per volume), but --density is a mass \
                 density (kg/m^3): divide by g = {G} m/s^2 ({si} N/m^3 / {G} m/s^2 = {} kg/m^3), \
                 or give it as --weight-density {value}[{given}]",
                si / G
            ));
        }
        if u.dim == mass && expected.dim == weight {
            return Err(format!(
                "{value} [{given}] is a mass density, but --weight-density is a weight density \
                 (N/m^3): multiply by g = {G} m/s^2 ({} N/m^3), or give it as --density {value}[{given}]",
                si * G
            ));
        }
        Err(format!(
            "[{given}] is {}, but this option is in {unit} ({})",
            u.dim, expected.dim
        ))
    }
}

/// The largest FE model `bgc beam` solves densely (2 (n + 1) degrees of freedom).
const MAX_ELEMENTS: usize = 1000;

/// A fully resolved beam description.
#[derive(Clone, Debug, PartialEq)]
struct Resolved {
    length: f64,
    rho_a: f64,
    ei: f64,
    s_ref: f64,
    /// Section name and properties, when a section was given.
    section: Option<(&'static str, Section, SectionProperties)>,
    /// Young's modulus, when given.
    e: Option<f64>,
    /// Density as given, when given.
    density: Option<Density>,
}

fn positive(name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{name} must be a positive number, got {v}"))
    }
}

/// Checks the inputs and derives `rhoA` and `EI`; every message is a usage error.
fn resolve(args: &Args) -> Result<Resolved, String> {
    let length = positive(
        "--length",
        args.length
            .ok_or("--length is required (the beam length in m)")?,
    )?;
    // The section, from exactly one of the three forms.
    let mut forms = Vec::new();
    if args.box_section.is_some() {
        forms.push("--box");
    }
    if args.rect.is_some() {
        forms.push("--rect");
    }
    if args.area.is_some() || args.inertia.is_some() {
        forms.push("--area/--inertia");
    }
    if forms.len() > 1 {
        return Err(format!("give one section, not {}", forms.join(" and ")));
    }
    let section = if let Some(v) = &args.box_section {
        if v.len() != 3 {
            return Err(format!(
                "--box takes three numbers W,H,T (outer width, outer height, wall thickness), got {}",
                v.len()
            ));
        }
        Some((
            "box",
            Section::Box {
                width: v[0],
                height: v[1],
                wall: v[2],
            },
        ))
    } else if let Some(v) = &args.rect {
        if v.len() != 2 {
            return Err(format!(
                "--rect takes two numbers W,H (width, height), got {}",
                v.len()
            ));
        }
        Some((
            "rectangle",
            Section::Rectangle {
                width: v[0],
                height: v[1],
            },
        ))
    } else {
        match (args.area, args.inertia) {
            (Some(area), Some(inertia)) => Some(("given", Section::Given { area, inertia })),
            (None, None) => None,
            (Some(_), None) => return Err("--area needs --inertia as well".into()),
            (None, Some(_)) => return Err("--inertia needs --area as well".into()),
        }
    };
    let section = match section {
        Some((name, s)) => Some((name, s, s.properties()?)),
        None => None,
    };
    let density = match (args.density, args.weight_density) {
        (Some(_), Some(_)) => {
            return Err("give --density (kg/m^3) or --weight-density (N/m^3), not both".into())
        }
        (Some(d), None) => Some(Density::Mass(positive("--density", d)?)),
        (None, Some(w)) => Some(Density::Weight(positive("--weight-density", w)?)),
        (None, None) => None,
    };
    let e = args.e.map(|e| positive("--E", e)).transpose()?;
    let rho_a = match (args.rho_a, density) {
        (Some(_), Some(_)) => {
            return Err(
                "rhoA is given twice: --rhoA and a density; give one of them".into(),
            )
        }
        (Some(r), None) => positive("--rhoA", r)?,
        (None, Some(d)) => {
            let (_, _, p) = section
                .as_ref()
                .ok_or("a density needs a section (--box, --rect or --area/--inertia) to give rhoA")?;
            d.mass_density() * p.area
        }
        (None, None) => {
            return Err(
                "the mass per length is missing: give --rhoA, or --density/--weight-density with a section"
                    .into(),
            )
        }
    };
    let ei = match (args.ei, e) {
        (Some(_), Some(_)) => {
            return Err("EI is given twice: --EI and --E; give one of them".into())
        }
        (Some(v), None) => positive("--EI", v)?,
        (None, Some(e)) => {
            let (_, _, p) = section
                .as_ref()
                .ok_or("--E needs a section (--box, --rect or --area/--inertia) to give EI")?;
            e * p.i_about_horizontal
        }
        (None, None) => {
            return Err("the bending stiffness is missing: give --EI, or --E with a section".into())
        }
    };
    if section.is_some() && args.rho_a.is_some() && args.ei.is_some() {
        return Err(
            "the section is not used: --rhoA and --EI are both given; drop the section or give a material"
                .into(),
        );
    }
    if args.modes == 0 {
        return Err("--modes must be at least 1".into());
    }
    if args.elements == 0 || args.elements > MAX_ELEMENTS {
        return Err(format!(
            "--elements must be between 1 and {MAX_ELEMENTS}, got {}",
            args.elements
        ));
    }
    // 2 (n + 1) degrees of freedom minus the two rigid modes.
    let fe_flexible = 2 * args.elements;
    if args.modes > fe_flexible {
        return Err(format!(
            "{} elements have only {fe_flexible} flexible modes; --modes {} needs --elements {} or more",
            args.elements,
            args.modes,
            args.modes.div_ceil(2)
        ));
    }
    let s_ref = match args.s_ref {
        Some(s) if !(s.is_finite() && (0.0..=length).contains(&s)) => {
            return Err(format!("--s-ref {s} is outside the beam [0, {length}]"))
        }
        Some(s) => s,
        None => length / 2.0,
    };
    for &s in &args.points {
        if !(s.is_finite() && (0.0..=length).contains(&s)) {
            return Err(format!("point {s} is outside the beam [0, {length}]"));
        }
    }
    Ok(Resolved {
        length,
        rho_a,
        ei,
        s_ref,
        section,
        e,
        density,
    })
}

fn frequency(omega: f64) -> Value {
    json!({ "rad_s": omega, "hz": omega / (2.0 * PI) })
}

/// The whole report as JSON (the text report prints from it too).
fn report(args: &Args, r: &Resolved) -> Result<Value, String> {
    let analytic = FreeFreeBeam::new(r.length, r.rho_a, r.ei);
    let fe: FeModes = free_free_modes(r.length, r.rho_a, r.ei, args.elements)?;
    let mut modes = vec![
        json!({
            "name": "heave", "kind": "rigid",
            "analytic": frequency(0.0), "fe": frequency(fe.omega(0)),
            "modal_mass": analytic.mass(),
        }),
        json!({
            "name": "pitch", "kind": "rigid",
            "analytic": frequency(0.0), "fe": frequency(fe.omega(1)),
            "modal_mass": analytic.pitch_inertia(r.s_ref),
        }),
    ];
    for n in 1..=args.modes {
        let w = analytic.omega(n);
        let w_fe = fe.flexible_omega(n);
        modes.push(json!({
            "name": format!("{n}"), "kind": "flexible", "n": n,
            "root": beam::free_free_root(n),
            "analytic": frequency(w), "fe": frequency(w_fe),
            "relative_difference": (w_fe - w) / w,
            "modal_mass": analytic.modal_mass(),
            "modal_stiffness": analytic.modal_stiffness(n),
        }));
    }
    let points: Vec<Value> = args
        .points
        .iter()
        .map(|&s| {
            let analytic: Vec<f64> = (1..=args.modes)
                .map(|n| beam::mode_shape(n, s, r.length))
                .collect();
            let fe: Vec<f64> = (1..=args.modes).map(|n| fe.flexible_shape(n, s)).collect();
            json!({
                "s": s, "heave": 1.0, "pitch": beam::pitch_shape(s, r.s_ref),
                "analytic": analytic, "fe": fe,
            })
        })
        .collect();
    let section = r.section.as_ref().map(|(name, s, p)| {
        let dims = match *s {
            Section::Box {
                width,
                height,
                wall,
            } => json!({"width": width, "height": height, "wall": wall}),
            Section::Rectangle { width, height } => json!({"width": width, "height": height}),
            Section::Given { .. } => json!({}),
        };
        json!({
            "kind": name, "dimensions": dims, "area": p.area,
            "i_about_horizontal": p.i_about_horizontal,
            "i_about_vertical": p.i_about_vertical,
        })
    });
    let material = json!({
        "E": r.e,
        "mass_density": r.density.map(|d| d.mass_density()),
        "density_given": r.density.map(|d| match d {
            Density::Mass(v) => json!({"value": v, "unit": "kg/m^3"}),
            Density::Weight(v) => json!({"value": v, "unit": "N/m^3", "g": G}),
        }),
    });
    Ok(json!({
        "length": r.length, "rhoA": r.rho_a, "EI": r.ei, "s_ref": r.s_ref,
        "mass": analytic.mass(), "pitch_inertia": analytic.pitch_inertia(r.s_ref),
        "section": section, "material": material,
        "elements": args.elements, "modes": modes, "points": points,
    }))
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn text(v: &Value) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "free-free beam: L = {} m, rhoA = {:.6} kg/m, EI = {:.6e} N m^2",
        num(&v["length"]),
        num(&v["rhoA"]),
        num(&v["EI"])
    );
    if let Some(s) = v["section"].as_object() {
        let iv = s["i_about_vertical"]
            .as_f64()
            .map(|x| format!("{x:.6e} m^4"))
            .unwrap_or_else(|| "not known".into());
        let _ = writeln!(
            out,
            "section ({}): A = {:.6e} m^2, I_about_horizontal = {:.6e} m^4, I_about_vertical = {iv}",
            s["kind"].as_str().unwrap_or(""),
            num(&s["area"]),
            num(&s["i_about_horizontal"])
        );
    }
    let m = &v["material"];
    if let Some(e) = m["E"].as_f64() {
        let _ = writeln!(out, "material: E = {e:.6e} Pa");
    }
    if let Some(d) = m["density_given"].as_object() {
        let given = format!("{} {}", num(&d["value"]), d["unit"].as_str().unwrap_or(""));
        let rho = num(&m["mass_density"]);
        if d.contains_key("g") {
            let _ = writeln!(
                out,
                "density: {rho:.6} kg/m^3 (weight density {given} / g = {G})"
            );
        } else {
            let _ = writeln!(out, "density: {given}");
        }
    }
    let _ = writeln!(
        out,
        "mass = {:.6} kg, pitch inertia about s_ref = {} m: {:.6} kg m^2",
        num(&v["mass"]),
        num(&v["s_ref"]),
        num(&v["pitch_inertia"])
    );
    let _ = writeln!(
        out,
        "finite elements: {} two-node Hermite elements, consistent mass\n",
        v["elements"]
    );
    let _ = writeln!(
        out,
        "{:<8} {:>14} {:>14} {:>14} {:>14} {:>11}",
        "mode", "analytic Hz", "analytic rad/s", "FE Hz", "FE rad/s", "rel. diff"
    );
    for mode in v["modes"].as_array().into_iter().flatten() {
        let diff = mode["relative_difference"]
            .as_f64()
            .map(|d| format!("{d:.3e}"))
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            out,
            "{:<8} {:>14.6} {:>14.6} {:>14.6} {:>14.6} {:>11}",
            mode["name"].as_str().unwrap_or(""),
            num(&mode["analytic"]["hz"]),
            num(&mode["analytic"]["rad_s"]),
            num(&mode["fe"]["hz"]),
            num(&mode["fe"]["rad_s"]),
            diff
        );
    }
    let _ = writeln!(
        out,
        "(rigid modes: FE omega^2 is zero up to rounding, shown as sign(omega^2) sqrt(|omega^2|); \
         rel. diff = (FE - analytic) / analytic)"
    );
    let points = v["points"].as_array().cloned().unwrap_or_default();
    if !points.is_empty() {
        let modes = points[0]["analytic"].as_array().map_or(0, |a| a.len());
        let _ = write!(out, "\nmode shapes (Y_n(0) = 2, integral Y_n^2 = L; pitch = s - s_ref)\n{:>10} {:>8} {:>10}", "s [m]", "heave", "pitch");
        for n in 1..=modes {
            let _ = write!(out, " {:>11} {:>11}", format!("Y_{n}"), format!("Y_{n} FE"));
        }
        out.push('\n');
        for p in &points {
            let _ = write!(
                out,
                "{:>10} {:>8} {:>10.6}",
                num(&p["s"]),
                num(&p["heave"]),
                num(&p["pitch"])
            );
            for n in 0..modes {
                let _ = write!(
                    out,
                    " {:>11.6} {:>11.6}",
                    num(&p["analytic"][n]),
                    num(&p["fe"][n])
                );
            }
            out.push('\n');
        }
    }
    out
}

pub fn run(args: Args) -> ExitCode {
    let resolved = match resolve(&args) {
        Ok(r) => r,
        Err(message) => {
            eprintln!("error: bgc beam: {message}");
            return ExitCode::from(2);
        }
    };
    match report(&args, &resolved) {
        Ok(value) => {
            if args.json {
                match serde_json::to_string_pretty(&value) {
                    Ok(s) => super::print_stdout(&format!("{s}\n"), ExitCode::SUCCESS),
                    Err(e) => {
                        eprintln!("error: bgc beam: {e}");
                        ExitCode::from(1)
                    }
                }
            } else {
                super::print_stdout(&text(&value), ExitCode::SUCCESS)
            }
        }
        Err(message) => {
            eprintln!("error: bgc beam: {message}");
            ExitCode::from(1)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Args {
        Args {
            length: Some(5.283),
            modes: 3,
            elements: 40,
            ..Args::default()
        }
    }

    #[test]
    fn direct_and_material_inputs_agree() {
        let direct = Args {
            rho_a: Some(255.516),
            ei: Some(5.519e5),
            ..base()
        };
        let r = resolve(&direct).unwrap();
        assert_eq!((r.rho_a, r.ei, r.s_ref), (255.516, 5.519e5, 5.283 / 2.0));
        // Weight density 76812.3 N/m^3 and the given area: rhoA = 7830 * 0.032633.
        let material = Args {
            weight_density: Some(76812.3),
            area: Some(0.032633),
            inertia: Some(2.18e-4),
            e: Some(200e9),
            ..base()
        };
        let r = resolve(&material).unwrap();
        assert!((r.rho_a - 255.516).abs() < 1e-3, "{}", r.rho_a);
        assert!((r.ei - 4.36e7).abs() < 1.0);
        // Box section: A and I from the dimensions.
        let boxed = Args {
            density: Some(7830.0),
            box_section: Some(vec![0.162, 0.2604, 0.0508]),
            e: Some(200e9),
            ..base()
        };
        let r = resolve(&boxed).unwrap();
        let (_, _, p) = r.section.unwrap();
        assert!((r.rho_a - 7830.0 * p.area).abs() < 1e-12);
        assert!((r.ei - 200e9 * p.i_about_horizontal).abs() < 1e-3);
    }

    #[test]
    fn inconsistent_inputs_are_usage_errors() {
        let cases = [
            (Args { ..base() }, "mass per length is missing"),
            (
                Args {
                    length: None,
                    rho_a: Some(1.0),
                    ei: Some(1.0),
                    ..base()
                },
                "--length is required",
            ),
            (
                Args {
                    rho_a: Some(1.0),
                    density: Some(7830.0),
                    ei: Some(1.0),
                    rect: Some(vec![0.1, 0.2]),
                    ..base()
                },
                "rhoA is given twice",
            ),
            (
                Args {
                    rho_a: Some(1.0),
                    ei: Some(1.0),
                    e: Some(2e11),
                    rect: Some(vec![0.1, 0.2]),
                    ..base()
                },
                "EI is given twice",
            ),
            (
                Args {
                    density: Some(1.0),
                    weight_density: Some(1.0),
                    ..base()
                },
                "not both",
            ),
            (
                Args {
                    density: Some(7830.0),
                    ei: Some(1.0),
                    ..base()
                },
                "needs a section",
            ),
            (
                Args {
                    rho_a: Some(1.0),
                    e: Some(2e11),
                    ..base()
                },
                "--E needs a section",
            ),
            (
                Args {
                    rho_a: Some(1.0),
                    ei: Some(1.0),
                    rect: Some(vec![0.1, 0.2]),
                    ..base()
                },
                "section is not used",
            ),
            (
                Args {
                    rho_a: Some(1.0),
                    e: Some(2e11),
                    rect: Some(vec![0.1, 0.2]),
                    area: Some(1.0),
                    ..base()
                },
                "give one section",
            ),
            (
                Args {
                    rho_a: Some(1.0),
                    e: Some(2e11),
                    rect: Some(vec![0.1]),
                    ..base()
                },
                "--rect takes two",
            ),
            (
                Args {
                    rho_a: Some(1.0),
                    e: Some(2e11),
                    box_section: Some(vec![0.1, 0.2, 0.06]),
                    ..base()
                },
                "wall thickness",
            ),
            (
                Args {
                    rho_a: Some(1.0),
                    e: Some(2e11),
                    area: Some(1.0),
                    ..base()
                },
                "--area needs --inertia",
            ),
            (
                Args {
                    rho_a: Some(-1.0),
                    ei: Some(1.0),
                    ..base()
                },
                "--rhoA must be a positive",
            ),
            (
                Args {
                    rho_a: Some(1.0),
                    ei: Some(1.0),
                    elements: 2,
                    modes: 5,
                    ..base()
                },
                "--elements 3 or more",
            ),
            (
                Args {
                    rho_a: Some(1.0),
                    ei: Some(1.0),
                    points: vec![6.0],
                    ..base()
                },
                "outside the beam",
            ),
        ];
        for (args, expected) in cases {
            let err = resolve(&args).expect_err(expected);
            assert!(err.contains(expected), "expected {expected:?} in {err:?}");
        }
    }

    #[test]
    fn report_lists_rigid_and_flexible_modes_and_points() {
        let args = Args {
            rho_a: Some(255.516),
            ei: Some(5.519e5),
            points: vec![0.0, 1.0265, 5.283],
            ..base()
        };
        let r = resolve(&args).unwrap();
        let v = report(&args, &r).unwrap();
        let modes = v["modes"].as_array().unwrap();
        assert_eq!(modes.len(), 5);
        assert!(num(&modes[0]["fe"]["hz"]).abs() < 1e-3);
        assert!(num(&modes[1]["fe"]["hz"]).abs() < 1e-3);
        // The spec's 5.93, 16.34, 32.04 Hz, and FE within 1e-5 at 40 elements.
        for (m, hz) in modes[2..].iter().zip([5.93, 16.34, 32.04]) {
            assert!((num(&m["analytic"]["hz"]) - hz).abs() < 0.005);
            let d = num(&m["relative_difference"]);
            assert!(d > 0.0 && d < 1e-5, "{d}");
        }
        let p = &v["points"][0];
        assert!((num(&p["analytic"][0]) - 2.0).abs() < 1e-12);
        assert!((num(&p["fe"][0]) - 2.0).abs() < 1e-5);
        assert!((num(&v["points"][2]["analytic"][1]) + 2.0).abs() < 1e-12);
        let t = text(&v);
        assert!(t.contains("heave") && t.contains("Y_3 FE") && t.contains("rel. diff"));
    }
}
