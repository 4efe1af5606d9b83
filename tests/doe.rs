//! `bgc design`, `bgc fit` and `bgc zone` as a user runs them: CSV in and out, exit
//! codes and messages for bad input, a zone search reused and scored without new runs.

mod common;
use common::{bgc, text};

fn temp_dir(name: &str) -> std::path::PathBuf {
    common::temp_dir("doe", name)
}

fn rows(csv: &str) -> Vec<Vec<String>> {
    csv.lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

#[test]
fn design_writes_natural_and_coded_columns() {
    let out = bgc(&[
        "design",
        "ccd",
        "--range",
        "m_L=0.1:300",
        "--range",
        "omega=1:12",
        "--centre",
        "5",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let r = rows(&text(&out.stdout));
    assert_eq!(r[0], ["m_L", "omega", "m_L.coded", "omega.coded"]);
    assert_eq!(r.len(), 1 + 13);
    assert_eq!(r[1], ["0.1", "1", "-1", "-1"]);
    assert_eq!(r[4], ["300", "12", "1", "1"]);
    let alpha: f64 = r[6][2].parse().unwrap();
    assert!((alpha - 2f64.sqrt()).abs() < 1e-15);
    assert!(text(&out.stderr).contains("rotatable"));
}

#[test]
fn design_refuses_bad_input_with_a_clear_message() {
    let out = bgc(&["design", "factorial", "--range", "a=1:1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("no width"),
        "{}",
        text(&out.stderr)
    );
    let out = bgc(&["design", "thesis17", "--range", "a=0:1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("two factors"));
    let out = bgc(&[
        "design",
        "fractional",
        "--range",
        "a=0:1",
        "--range",
        "b=0:1",
        "--range",
        "c=0:1",
        "--generator",
        "C=AZ",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("not a base factor"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn fit_recovers_a_quadratic_from_a_design_and_explains_bad_input() {
    let dir = temp_dir("fit");
    let design = bgc(&[
        "design", "thesis17", "--range", "x=0:10", "--range", "y=-2:2",
    ]);
    assert_eq!(design.status.code(), Some(0));
    let mut csv = String::new();
    for (i, line) in text(&design.stdout).lines().enumerate() {
        if i == 0 {
            csv.push_str(&format!("{line},z\n"));
            continue;
        }
        let c: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        let z = 1.0 + 0.5 * c[0] - 2.0 * c[1] + 0.1 * c[0] * c[1] + 0.03 * c[0] * c[0];
        csv.push_str(&format!("{line},{z}\n"));
    }
    let path = dir.join("points.csv");
    std::fs::write(&path, &csv).unwrap();
    let p = path.to_str().unwrap();
    let out = bgc(&["fit", p, "--response", "z", "--threshold", "3"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let report = text(&out.stdout);
    let natural = |term: &str| -> f64 {
        let line = report
            .lines()
            .skip_while(|l| !l.starts_with("term"))
            .find(|l| l.split_whitespace().next() == Some(term))
            .unwrap_or_else(|| panic!("no term {term} in\n{report}"));
        line.split_whitespace().nth(2).unwrap().parse().unwrap()
    };
    for (term, value) in [
        ("1", 1.0),
        ("x", 0.5),
        ("y", -2.0),
        ("x*y", 0.1),
        ("x^2", 0.03),
        ("y^2", 0.0),
    ] {
        assert!(
            (natural(term) - value).abs() < 1e-7,
            "{term}: {}",
            natural(term)
        );
    }
    assert!(report.contains("R²            1.000000"), "{report}");
    assert!(report.contains("contour at 3: 1 polyline"), "{report}");

    let out = bgc(&["fit", p, "--response", "zz"]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("no response column `zz`") && err.contains("did you mean `z`?"),
        "{err}"
    );

    let few: String = csv.lines().take(5).map(|l| format!("{l}\n")).collect();
    let path = dir.join("few.csv");
    std::fs::write(&path, few).unwrap();
    let out = bgc(&["fit", path.to_str().unwrap(), "--response", "z"]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("4 points are fewer than the 6 coefficients"),
        "{err}"
    );
}

/// A small zone search of the quarter car (2 x 2 cells, one refinement), backend left
/// to the caller.
const QUARTER_CAR_ZONE: [&str; 14] = [
    "zone",
    "models/quarter_car.bg",
    "--range",
    "k_s=1e4:3e4",
    "--range",
    "c_s=500:3000",
    "--group",
    "unsprung",
    "--threshold",
    "0.5",
    "--cells",
    "2",
    "--depth",
    "1",
];

#[test]
fn zone_search_is_reused_and_scored_without_new_runs() {
    let dir = temp_dir("zone");
    let out_dir = dir.join("out");
    let mut base = QUARTER_CAR_ZONE.to_vec();
    base.push("--interpret");
    let mut args: Vec<&str> = base.clone();
    let od = out_dir.to_str().unwrap();
    args.extend(["-o", od]);
    let out = bgc(&args);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let summary = text(&out.stdout);
    assert!(summary.contains("runs: "), "{summary}");
    let points = std::fs::read_to_string(out_dir.join("points.csv")).unwrap();
    let r = rows(&points);
    assert_eq!(r[0], ["k_s", "c_s", "unsprung.max_ra", "inside", "error"]);
    assert!(r.len() > 9, "{points}");
    assert!(std::fs::read_to_string(out_dir.join("zone.svg"))
        .unwrap()
        .contains("<svg"));
    assert!(out_dir.join("boundary.csv").exists());

    // Reuse the points and classify the evaluated points themselves: no new run,
    // and every evaluated point is classified as its own value says.
    let pts = out_dir.join("points.csv");
    let pts = pts.to_str().unwrap();
    let mut again: Vec<&str> = base.clone();
    again.extend(["--reuse", pts, "--classify", pts]);
    let out = bgc(&again);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("0 new"), "{}", text(&out.stderr));
    let classified = rows(&text(&out.stdout));
    assert_eq!(classified[0].last().unwrap(), "inside");
    for row in &classified[1..] {
        // Columns: k_s, c_s, max_ra, inside (search), error, inside (classified).
        assert_eq!(row[3], row[5], "{row:?}");
    }
}

/// The zone's runs are sweep points: the compiled simulator (the default) and the
/// interpreter evaluate the same points to the same responses, and a point's
/// response is what `bgc activity` reports for it (a separate path: one run, the
/// JSON report).
#[test]
fn zone_compiled_and_interpreted_agree_with_activity() {
    let dir = temp_dir("zone-backends");
    let search = |interpret: bool, out: &std::path::Path| {
        let mut args = QUARTER_CAR_ZONE.to_vec();
        args.extend(["-o", out.to_str().unwrap()]);
        if interpret {
            args.push("--interpret");
        }
        let run = bgc(&args);
        assert_eq!(run.status.code(), Some(0), "{}", text(&run.stderr));
        // Batches are evaluated in lattice order whichever backend runs them, so the
        // two files list the same points in the same order.
        rows(&std::fs::read_to_string(out.join("points.csv")).unwrap())
    };
    let compiled = search(false, &dir.join("compiled"));
    let interpreted = search(true, &dir.join("interpreted"));
    assert_eq!(compiled.len(), interpreted.len());
    assert!(compiled.len() > 9, "{compiled:?}");
    let number = |s: &str| s.parse::<f64>().unwrap();
    for (c, i) in compiled.iter().zip(&interpreted).skip(1) {
        // Same point, same verdict, the same response to the agreement of the
        // compiled and interpreted models.
        assert_eq!(c[..2], i[..2]);
        assert_eq!(c[3], i[3], "{c:?} {i:?}");
        assert!((number(&c[2]) - number(&i[2])).abs() <= 1e-9 * number(&i[2]).abs());
    }
    for row in compiled.iter().skip(1).step_by(4) {
        let report = bgc(&[
            "activity",
            "models/quarter_car.bg",
            "--set",
            &format!("k_s={}", row[0]),
            "--set",
            &format!("c_s={}", row[1]),
            "--json",
        ]);
        assert_eq!(report.status.code(), Some(0), "{}", text(&report.stderr));
        let json: serde_json::Value = serde_json::from_str(&text(&report.stdout)).unwrap();
        let group = json["groups"]
            .as_array()
            .unwrap()
            .iter()
            .find(|g| g["group"] == "unsprung")
            .unwrap();
        let max_ra = group["max_ra"].as_f64().unwrap();
        assert!(
            (max_ra - number(&row[2])).abs() <= 1e-14 * max_ra,
            "{row:?}: {max_ra}"
        );
    }
}

#[test]
fn zone_refuses_unknown_names() {
    let out = bgc(&[
        "zone",
        "models/quarter_car.bg",
        "--interpret",
        "--range",
        "k_z=1:2",
        "--group",
        "unsprung",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("unknown parameter `k_z`"),
        "{}",
        text(&out.stderr)
    );
    let out = bgc(&[
        "zone",
        "models/quarter_car.bg",
        "--interpret",
        "--range",
        "k_s=1e4:3e4",
        "--group",
        "unsprang",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("did you mean `unsprung`?"),
        "{}",
        text(&out.stderr)
    );
    let out = bgc(&[
        "zone",
        "models/quarter_car.bg",
        "--range",
        "k_s=1e4:3e4",
        "--group",
        "unsprung",
        "--jobs",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("--jobs 0"),
        "{}",
        text(&out.stderr)
    );
}
