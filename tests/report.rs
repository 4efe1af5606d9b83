//! Output built for scripts and snapshot tests: `bgc equations --json` positions that
//! do not move with the layout, hidden characters escaped, and `bgc equilibrium`.

mod common;
use common::{bgc, text};
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("report", name)
}

fn equations_json(path: &std::path::Path, extra: &[&str]) -> String {
    let mut args = vec!["equations", path.to_str().unwrap(), "--json"];
    args.extend_from_slice(extra);
    let out = bgc(&args);
    assert!(out.status.success(), "{}", text(&out.stderr));
    text(&out.stdout)
}

/// Lines of `b` not in `a` at the same place (a line-by-line diff of equal-length
/// texts; texts of different lengths count every line).
fn changed_lines(a: &str, b: &str) -> usize {
    let (a, b): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
    if a.len() != b.len() {
        return a.len().max(b.len());
    }
    a.iter().zip(&b).filter(|(x, y)| x != y).count()
}

#[test]
fn json_spans_are_file_line_column_and_follow_only_the_lines_they_name() {
    let dir = temp_dir("spans");
    let model =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/models/msd.bg")).unwrap();
    let path = dir.join("msd.bg");
    std::fs::write(&path, &model).unwrap();
    let base = equations_json(&path, &[]);
    serde_json::from_str::<serde_json::Value>(&base).unwrap();
    // Every span names the file, a line and a column where the construct starts.
    let spans: Vec<&str> = base
        .lines()
        .filter_map(|l| l.trim().strip_prefix("\"span\": \""))
        .map(|l| l.trim_end_matches(',').trim_end_matches('"'))
        .collect();
    assert!(!spans.is_empty());
    let lines: Vec<&str> = model.lines().collect();
    for s in &spans {
        let mut parts = s.rsplitn(3, ':');
        let column: usize = parts.next().unwrap().parse().unwrap();
        let line: usize = parts.next().unwrap().parse().unwrap();
        assert!(parts.next().unwrap().ends_with("msd.bg"), "{s}");
        let source_line = lines[line - 1];
        assert!(column <= source_line.chars().count(), "{s}: {source_line}");
    }
    // `I mass = m;` is an origin: its span starts at the element's name.
    let mass_line = lines.iter().position(|l| l.contains("I mass = m")).unwrap() + 1;
    let column = lines[mass_line - 1].find("mass").unwrap() + 1;
    assert!(
        spans
            .iter()
            .any(|s| s.ends_with(&format!(":{mass_line}:{column}"))),
        "{spans:?}"
    );

    // A comment at the end of a line changes nothing.
    let commented = model.replace("R damper = c;", "R damper = c; // a comment: more bytes");
    std::fs::write(&path, &commented).unwrap();
    assert_eq!(equations_json(&path, &[]), base);

    // A comment line changes at most the spans below it, one JSON line each.
    let damper_line = lines.iter().position(|l| l.contains("R damper")).unwrap();
    let mut inserted: Vec<&str> = lines.clone();
    inserted.insert(damper_line, "    // a new comment line");
    std::fs::write(&path, inserted.join("\n")).unwrap();
    let moved = equations_json(&path, &[]);
    let below = spans
        .iter()
        .filter(|s| s.rsplit(':').nth(1).unwrap().parse::<usize>().unwrap() > damper_line)
        .count();
    let changed = changed_lines(&base, &moved);
    assert!(
        changed > 0 && changed <= below,
        "{changed} lines changed, {below} spans below"
    );

    // Without spans, the layout does not show at all.
    let a = equations_json(&path, &["--no-spans"]);
    std::fs::write(&path, format!("// a header comment\n\n{model}")).unwrap();
    assert_eq!(equations_json(&path, &["--no-spans"]), a);
    assert!(a.contains("\"span\": null") && !a.contains("msd.bg:"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn equations_escape_control_and_bidirectional_characters() {
    let dir = temp_dir("bidi");
    let path = dir.join("m.bg");
    std::fs::write(
        &path,
        "model m {\n    param k = 2 [N/\u{202e}m\u{7}];\n    I mass = 1;\n    C spring = 1 / k;\n    \
         1 j;\n    j -> mass;\n    j -> spring;\n}\n",
    )
    .unwrap();
    // Such a unit is no unit: refused, and the message shows the characters escaped.
    let refused = bgc(&["equations", path.to_str().unwrap()]);
    assert_eq!(refused.status.code(), Some(1));
    let err = text(&refused.stderr);
    assert!(err.contains("found `\\u{202e}`"), "{err}");
    assert!(!err.contains('\u{202e}') && !err.contains('\u{7}'), "{err}");
    // A model under construction (unit contradictions as warnings) still lists it,
    // escaped.
    let out = bgc(&["--unit-check", "warn", "equations", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(!text(&out.stderr).contains('\u{202e}'));
    let listing = text(&out.stdout);
    assert!(
        listing.contains("k = 2 [N/\\u{202e}m\\u{0007}]"),
        "{listing}"
    );
    assert!(!listing.contains('\u{202e}') && !listing.contains('\u{7}'));
    let json = equations_json(&path, &["--unit-check", "warn"]);
    assert!(json.is_ascii(), "raw characters in the JSON");
    let value: serde_json::Value = serde_json::from_str(&json).unwrap();
    let unit = value["info"]["parameters"][0]["unit"].as_str().unwrap();
    assert_eq!(
        unit, "N/\u{202e}m\u{7}",
        "the JSON's value is the unit as written"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

fn equilibrium_json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["equilibrium"];
    all.extend_from_slice(args);
    all.push("--json");
    let out = bgc(&all);
    assert!(out.status.success(), "{}", text(&out.stderr));
    serde_json::from_str(&text(&out.stdout)).unwrap()
}

fn named(report: &serde_json::Value, section: &str, name: &str) -> f64 {
    report[section]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["name"] == name)
        .unwrap_or_else(|| panic!("no `{name}` in {section}"))["value"]
        .as_f64()
        .unwrap()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

#[test]
fn a_hanging_mass_deflects_its_spring_by_m_g_over_k() {
    let dir = temp_dir("hanging");
    let path = dir.join("hanging.bg");
    std::fs::write(
        &path,
        "model hanging {\n    param m = 2 [kg];\n    param k = 400 [N/m];\n    param g = 9.81 [m/s^2];\n    \
         Se weight = m * g;\n    1 v;\n    I mass = m;\n    C spring = 1 / k;\n    R damper = 3;\n    \
         weight -> v;\n    v -> mass;\n    v -> spring;\n    v -> damper;\n}\n",
    )
    .unwrap();
    let p = path.to_str().unwrap();
    for (m, k) in [(2.0, 400.0), (7.5, 1.2e5)] {
        let (sm, sk) = (format!("m={m}"), format!("k={k}"));
        let r = equilibrium_json(&[p, "--set", &sm, "--set", &sk]);
        assert_eq!(r["kind"], "static");
        // By hand: the spring carries the weight, k x = m g.
        assert!(
            close(named(&r, "states", "spring.q"), m * 9.81 / k, 1e-12),
            "{r}"
        );
        assert!(
            close(named(&r, "forces", "spring.e"), m * 9.81, 1e-12),
            "{r}"
        );
        assert_eq!(named(&r, "states", "mass.p"), 0.0);
        assert!(r["scaled_residual"].as_f64().unwrap() <= r["tolerance"].as_f64().unwrap());
    }
    // The text report names the same numbers.
    let out = bgc(&["equilibrium", p]);
    let report = text(&out.stdout);
    assert!(report.contains("spring.q  0.04905"), "{report}");
    assert!(report.contains("residual: |dx/dt| = "), "{report}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_trucks_tyre_loads_carry_its_whole_weight() {
    for n_flex in ["2", "0"] {
        let c = format!("n_flex={n_flex}");
        let r = equilibrium_json(&["models/truck.bg", "--const", &c]);
        let g = named(&r, "parameters", "g");
        let mass: f64 = ["M_F", "M_E", "m_L", "m_uf", "m_ur"]
            .iter()
            .map(|m| named(&r, "parameters", m))
            .sum();
        let front = named(&r, "outputs", "Fz_front");
        let rear = named(&r, "outputs", "Fz_rear");
        assert!(front > 0.0 && rear > 0.0);
        assert!(
            close(front + rear, mass * g, 1e-9),
            "{front} + {rear} vs {}",
            mass * g
        );
        // The tyre springs' forces are the loads.
        assert!(close(
            named(&r, "forces", "front.tyre.tyre.e"),
            front,
            1e-12
        ));
    }
}

#[test]
fn a_dc_motor_at_speed_is_a_steady_state_not_a_static_one() {
    // At rest the supply voltage drives the coil's current up: refused, saying why.
    let out = bgc(&["equilibrium", "tests/textbook/dc_motor.bg"]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("coil.p") && err.contains("--steady"), "{err}");
    // Steady: V = Ra i + Km w and Km i = b w, by hand.
    let r = equilibrium_json(&["tests/textbook/dc_motor.bg", "--steady"]);
    assert_eq!(r["kind"], "steady");
    let (v, ra, km, b, la, j) = (24.0, 1.5, 0.1, 1e-3, 0.02, 0.01);
    let current = v * b / (ra * b + km * km);
    let speed = km * v / (ra * b + km * km);
    assert!(close(named(&r, "flows", "coil.f"), current, 1e-10), "{r}");
    assert!(close(named(&r, "flows", "rotor.f"), speed, 1e-10), "{r}");
    assert!(close(named(&r, "states", "coil.p"), la * current, 1e-10));
    assert!(close(named(&r, "states", "rotor.p"), j * speed, 1e-10));
    assert!(close(named(&r, "outputs", "speed"), speed, 1e-10));
}

#[test]
fn no_steady_state_under_a_net_force_on_a_free_mass() {
    let dir = temp_dir("free");
    let path = dir.join("free.bg");
    std::fs::write(
        &path,
        "model free {\n    Se push = 2;\n    1 v;\n    I mass = 1;\n    push -> v;\n    v -> mass;\n}\n",
    )
    .unwrap();
    let out = bgc(&["equilibrium", path.to_str().unwrap(), "--steady"]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(
        err.contains("mass.p") && err.contains("no steady state"),
        "{err}"
    );
    let out = bgc(&["equilibrium", path.to_str().unwrap(), "--set", "nope=1"]);
    assert_eq!(out.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_subcommand_help_has_an_example_of_itself() {
    let out = bgc(&["--help"]);
    let help = text(&out.stdout);
    let commands: Vec<&str> = help
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .collect();
    assert!(commands.len() >= 16, "{commands:?}");
    for c in commands {
        let out = bgc(&[c, "--help"]);
        assert!(out.status.success(), "{c}");
        let help = text(&out.stdout);
        assert!(
            help.contains("Example"),
            "`bgc {c} --help` has no example:\n{help}"
        );
        let prefix = format!("  bgc {c} ");
        assert!(
            help.lines().any(|l| l.starts_with(&prefix)),
            "`bgc {c} --help`: no example of `bgc {c}`:\n{help}"
        );
    }
}
