//! `bgc reduce`: the written model compiles, loses what the activity analysis says is
//! inactive, and reducing it again changes nothing.

mod common;
use common::bgc;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bgc-reduce-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The model text without the header comments (which name the input file).
fn body(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

fn reduce(input: &Path, output: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "reduce",
        input.to_str().unwrap(),
        "-o",
        output.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let out = bgc(&args);
    // Messages (stderr) then the validation table (stdout).
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(out.status.success(), "bgc reduce failed:\n{text}");
    text
}

#[test]
fn weakly_coupled_oscillators_reduce_to_the_driving_one() {
    let input = root().join("tests/reduce/two_oscillators.bg");
    let out = tmp("two.bg");
    let stderr = reduce(&input, &out, &[]);
    let text = std::fs::read_to_string(&out).unwrap();
    // The coupling bond is inactive at v1 only: it becomes a flow source feeding
    // `link`, whose partition (the second oscillator) is driven and removed.
    assert!(
        text.contains("conditioned v1->link: RA 0.0050 at v1"),
        "{text}"
    );
    assert!(
        text.contains("MSf[v1->link] -> link with f = v1.f"),
        "{text}"
    );
    assert!(text.contains(
        "removed partition 1 (driven by [0]): link, coupling, v2, mass2, spring2, damper2"
    ));
    assert!(text.contains("output `x2` dropped"));
    for gone in ["I mass2", "C coupling", "0 link", "output x2"] {
        assert!(
            !text.contains(&format!("    {gone}")),
            "{gone} kept:\n{text}"
        );
    }
    for kept in [
        "I mass1 = m1;",
        "C spring1 = 1 / k1;",
        "R damper1 = c1;",
        "output x1 = spring1.q;",
    ] {
        assert!(text.contains(kept), "{kept} missing:\n{text}");
    }
    assert!(stderr.contains("states 5 -> 2"), "{stderr}");
    // The validation compared the common output x1: the second oscillator's load on
    // the first is small but not zero, so the residual sum is positive.
    let rs_line = stderr
        .lines()
        .find(|l| l.starts_with("x1 "))
        .unwrap_or_else(|| panic!("no x1 row:\n{stderr}"));
    let rel: f64 = rs_line.split_whitespace().nth(2).unwrap().parse().unwrap();
    assert!(rel > 0.0 && rel < 0.1, "{rs_line}");
}

#[test]
fn reducing_a_reduced_model_changes_nothing() {
    let input = root().join("tests/reduce/two_oscillators.bg");
    let once = tmp("once.bg");
    let twice = tmp("twice.bg");
    reduce(&input, &once, &["--no-validate"]);
    reduce(&once, &twice, &["--no-validate"]);
    assert_eq!(body(&once), body(&twice));
}

#[test]
fn bundled_small_models_reduce_to_models_that_compile_and_run() {
    for m in ["rlc", "msd", "quarter_car"] {
        let input = root().join(format!("models/{m}.bg"));
        let out = tmp(&format!("{m}.bg"));
        // Validation runs both models: the reduced one simulates.
        let stderr = reduce(&input, &out, &[]);
        assert!(stderr.contains("one run:"), "{m}: {stderr}");
        let check = bgc(&["check", out.to_str().unwrap()]);
        assert!(
            check.status.success(),
            "{m}: {}",
            String::from_utf8_lossy(&check.stderr)
        );
    }
}

#[test]
fn quarter_car_loses_its_tyre_damper() {
    let out = tmp("qc.bg");
    reduce(
        &root().join("models/quarter_car.bg"),
        &out,
        &["--no-validate"],
    );
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.contains("removed partition 1 (driven by [0]): tyre.damper"),
        "{text}"
    );
    assert!(!text.contains("R tyre__damper"), "{text}");
    assert!(text.contains("tyre__spring"), "{text}");
}

/// The emitted model with the input's path in the first header line replaced by its
/// file name, so that the snapshot does not depend on where the tree is.
fn emitted(case: &str, extra: &[&str]) -> String {
    let input = root().join(format!("tests/reduce/{case}.bg"));
    let out = tmp(&format!("table_{case}.bg"));
    reduce(&input, &out, extra);
    std::fs::read_to_string(&out)
        .unwrap()
        .replace(input.to_str().unwrap(), &format!("{case}.bg"))
}

/// One hand-made model per case of Tables 4.1 and 4.2 (the header comment of each
/// says what the analysis must find); the snapshot is the whole emitted `.bg`: the
/// conditioned bonds with their RAs, the replacement, what was removed, and the kept
/// model.
#[test]
fn each_table_4_1_and_4_2_case_gives_its_reduced_graph() {
    for case in [
        // Table 4.1 i, case B: inactive at a 1-junction, far side a 0-junction -> MSf.
        "two_oscillators",
        // Table 4.1 i, case A: inactive at a 0-junction, far side a 1-junction -> MSe.
        "effort_at_0_junction",
        // Table 4.1 i: inactive at both ends -> the bond is removed.
        "inactive_both_ends",
        // Table 4.1 ii/iii: far side an element -> a trivial driven partition, removed.
        "small_damper",
        // Table 4.2: far side a 2-port chain, flow carried -> MSf through the TF.
        "flow_through_lever",
        // Table 4.2: far side a 2-port chain, effort carried -> MSe through the TF.
        "effort_through_lever",
    ] {
        let text = emitted(case, &["--no-validate"]);
        insta::assert_snapshot!(format!("table_case_{case}"), text);
    }
}

/// The RA lines of a reduced model's header, the element names made neutral so that a
/// model and its dual image can be compared.
fn conditioned_ra(text: &str) -> Vec<String> {
    text.lines()
        .filter(|l| l.starts_with("// conditioned "))
        .map(|l| {
            l.split(": ")
                .nth(1)
                .unwrap()
                .split(", ")
                .map(|part| part.split(" at ").next().unwrap().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        })
        .collect()
}

/// Independent check of the runs behind the snapshots: each effort case is the exact
/// dual (0/1, e/f, I/C swapped, dual parameters) of a flow case, so every bond carries
/// the power of its image and the conditioned RAs must agree.
#[test]
fn dual_table_cases_have_the_same_relative_activities() {
    for (flow_case, effort_case) in [
        ("two_oscillators", "effort_at_0_junction"),
        ("flow_through_lever", "effort_through_lever"),
    ] {
        let a = conditioned_ra(&emitted(flow_case, &["--no-validate"]));
        let b = conditioned_ra(&emitted(effort_case, &["--no-validate"]));
        assert!(!a.is_empty(), "{flow_case}: nothing conditioned");
        assert_eq!(a, b, "{flow_case} vs {effort_case}");
    }
}

/// Bond name -> activity, and the largest RA of a conditioned bond end, from
/// `bgc activity --interpret --json`.
fn bond_activities(model: &Path) -> (std::collections::BTreeMap<String, f64>, f64) {
    let out = bgc(&["activity", model.to_str().unwrap(), "--interpret", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let largest_inactive_ra = report["conditioned"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|c| c["ends"].as_array().unwrap())
        .filter(|end| end["inactive"].as_bool().unwrap())
        .map(|end| end["ra"].as_f64().unwrap())
        .fold(0.0, f64::max);
    let activities = report["bonds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| {
            (
                b["name"].as_str().unwrap().to_string(),
                b["activity"].as_f64().unwrap(),
            )
        })
        .collect();
    (activities, largest_inactive_ra)
}

/// The largest relative residual sum (RS / integral |y_full|) of the validation table.
fn largest_relative_residual(validation: &str) -> f64 {
    let mut rows = validation
        .lines()
        .skip_while(|l| !l.starts_with("output "))
        .skip(1)
        .take_while(|l| l.split_whitespace().count() == 5)
        .map(|l| l.split_whitespace().nth(2).unwrap().parse::<f64>().unwrap())
        .peekable();
    assert!(rows.peek().is_some(), "no validation rows:\n{validation}");
    rows.fold(0.0, f64::max)
}

/// The reduced model's kept bonds carry the full model's activities, within the
/// residual sums: a bond's activity integrates |e f|, whose relative change is at most
/// the sum of the relative changes of its effort and its flow, each of the order of the
/// outputs' relative residual sums, plus the terms the reduction dropped from the
/// junction sums (each at most the largest RA of a conditioned bond end, relative to
/// the junction's largest activity). The bound is 3 times the largest relative residual
/// (outputs may be displacements while the bonds carry velocities) plus that RA. A
/// reduction that dropped an active part would move the kept activities by far more.
#[test]
fn kept_bonds_keep_the_full_models_activities_within_the_residual_sums() {
    for model in [
        "tests/reduce/two_oscillators.bg",
        "tests/reduce/flow_through_lever.bg",
        "tests/reduce/small_damper.bg",
        "tests/reduce/effort_at_0_junction.bg",
        "models/quarter_car.bg",
    ] {
        let input = root().join(model);
        let out = tmp(&format!(
            "kept_{}",
            input.file_name().unwrap().to_str().unwrap()
        ));
        let validation = reduce(&input, &out, &[]);
        let (full, largest_inactive_ra) = bond_activities(&input);
        let (reduced, _) = bond_activities(&out);
        let bound = 3.0 * largest_relative_residual(&validation) + largest_inactive_ra;
        assert!(!reduced.is_empty(), "{model}: no bonds kept");
        for (name, a_reduced) in &reduced {
            // The emitted model writes hierarchical names as identifiers.
            let full_name = name.replace("__", ".");
            let a_full = full
                .get(&full_name)
                .unwrap_or_else(|| panic!("{model}: kept bond {name} not in the full model"));
            let change = (a_reduced - a_full).abs() / a_full;
            assert!(
                change <= bound,
                "{model}: bond {name}: activity {a_full} -> {a_reduced} (relative change {change:.3e} > {bound:.3e})"
            );
        }
    }
}

/// Truck, default point: the flexible group's largest RA (about 0.07, on the first
/// mode's coupling at the load point) is above the threshold, so the first mode stays
/// with its mass, spring and couplings, and the group survives; only the second mode,
/// inactive at every junction it touches (RA <= 0.008), goes. At the inactive point of
/// issue 15 (flexible max RA about 0.02) both modes and the group go.
#[test]
fn truck_keeps_its_first_flexible_mode_at_the_default_point_only() {
    let input = root().join("models/truck.bg");
    let default = tmp("truck_default.bg");
    reduce(&input, &default, &["--no-validate"]);
    let text = std::fs::read_to_string(&default).unwrap();
    for kept in [
        "I frame__mode_mass_1 =",
        "C frame__mode_spring_1 =",
        "output mode_1 = frame__mode_spring_1.q;",
        "    group flexible = [frame__mode_1, frame__mode_mass_1, frame__mode_spring_1,",
    ] {
        assert!(text.contains(kept), "{kept} missing:\n{text}");
    }
    assert!(text.contains("// removed set of partitions [2, 3, 4] (driven by [0], drives nothing else): frame.mode[2],"), "{text}");
    assert!(!text.contains("frame__mode_mass_2"), "{text}");

    let inactive = tmp("truck_inactive.bg");
    reduce(
        &input,
        &inactive,
        &[
            "--no-validate",
            "--set",
            "A=0.05",
            "--set",
            "lambda=18",
            "--set",
            "m_L=650",
        ],
    );
    let text = std::fs::read_to_string(&inactive).unwrap();
    for gone in [
        "frame__mode_mass_1",
        "frame__mode_spring_1",
        "frame__mode_mass_2",
    ] {
        assert!(!text.contains(gone), "{gone} kept:\n{text}");
    }
    assert!(
        text.contains("// group `flexible` dropped: all its elements were removed"),
        "{text}"
    );
}

/// `bgc sweep FILE --interpret ARGS -o DIR` (a fresh folder), the folder.
fn sweep(input: &Path, name: &str, args: &[&str]) -> PathBuf {
    let dir = tmp(name);
    let _ = std::fs::remove_dir_all(&dir);
    let mut all = vec![
        "sweep",
        input.to_str().unwrap(),
        "--interpret",
        "--quiet",
        "-o",
        dir.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    let out = bgc(&all);
    assert!(
        out.status.success(),
        "bgc sweep failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir
}

/// The header line of a conditioned chain, e.g. `// conditioned v1->link: RA 0.0050 at v1`.
fn conditioned_line<'t>(text: &'t str, bonds: &str) -> Option<&'t str> {
    text.lines()
        .find(|l| l.starts_with(&format!("// conditioned {bonds}:")))
}

/// Over a region, a bond is conditioned only if it is at every point: with the
/// coupling stiff at one point (kc = 50, the second oscillator loads the first), the
/// coupling is kept; over the soft points only, it is conditioned, with the largest RA
/// of those points, which is the RA a reduction at the softest-but-one point (kc = 1,
/// the worst) finds on its own.
#[test]
fn over_a_region_a_bond_goes_only_if_inactive_at_every_point() {
    let input = root().join("tests/reduce/two_oscillators.bg");
    let dir = sweep(&input, "two_sweep", &["--grid", "kc=0.5,1,50"]);
    let dir_s = dir.to_str().unwrap();

    let all = tmp("two_all.bg");
    let text = reduce(&input, &all, &["--over", dir_s]);
    let body_all = std::fs::read_to_string(&all).unwrap();
    assert!(text.contains("region: 3 of the 3 points"), "{text}");
    assert!(
        body_all.contains("// kept v1->link although inactive")
            && body_all.contains("it is not conditioned the same way at every point of the region"),
        "{body_all}"
    );
    assert!(body_all.contains("I mass2 = m2;"), "{body_all}");

    let soft = tmp("two_soft.bg");
    let text = reduce(&input, &soft, &["--over", dir_s, "--where", "kc < 10"]);
    assert!(text.contains("region: 2 of the 3 points"), "{text}");
    assert!(text.contains("1 outside --where"), "{text}");
    let body_soft = std::fs::read_to_string(&soft).unwrap();
    assert!(!body_soft.contains("I mass2"), "{body_soft}");
    assert!(body_soft.contains("param kc = 1 [N/m];"), "{body_soft}");
    assert!(
        body_soft.contains("// Valid over a region: 2 points of sweep")
            && body_soft.contains("kc in [0.5, 1]"),
        "{body_soft}"
    );
    // The region's RA is its worst point's: a reduction at kc = 1 alone gives it, and
    // it is larger than the one at kc = 0.5.
    let at_1 = tmp("two_at_1.bg");
    reduce(&input, &at_1, &["--no-validate", "--set", "kc=1"]);
    let at_05 = tmp("two_at_05.bg");
    reduce(&input, &at_05, &["--no-validate", "--set", "kc=0.5"]);
    let ra = |path: &Path| {
        let text = std::fs::read_to_string(path).unwrap();
        let line = conditioned_line(&text, "v1->link")
            .unwrap_or_else(|| panic!("{text}"))
            .to_string();
        line
    };
    assert_eq!(ra(&soft), ra(&at_1));
    assert_ne!(ra(&at_1), ra(&at_05));
    // Everything below the header is the single-point reduction at the worst point.
    assert_eq!(body(&soft), body(&at_1));
}

/// A region refuses what it cannot be: another model's sweep, other consts, an unknown
/// column (with a suggestion), an empty region; a failed point is never in it.
#[test]
fn a_region_refuses_other_models_unknown_columns_and_empty_regions() {
    let input = root().join("tests/reduce/two_oscillators.bg");
    let dir = sweep(&input, "two_sweep_refusals", &["--grid", "kc=0.5,1"]);
    let dir_s = dir.to_str().unwrap();
    let out = tmp("refused.bg");
    let out_s = out.to_str().unwrap();
    // `reduce FILE -o OUT --over DIR EXTRA...` must be a usage error naming `expected`.
    let refused = |file: &Path, extra: &[&str], expected: &[&str]| {
        let mut args = vec![
            "reduce",
            file.to_str().unwrap(),
            "-o",
            out_s,
            "--over",
            dir_s,
        ];
        args.extend_from_slice(extra);
        common::usage_error(&args, expected);
    };
    let other = root().join("tests/reduce/small_damper.bg");
    refused(&other, &[], &["is a sweep of another model"]);
    refused(
        &input,
        &["--where", "kc_ < 1"],
        &["no column `kc_`", "did you mean `kc`?"],
    );
    refused(
        &input,
        &["--where", "kc > 100"],
        &["the region is empty: 0 of the 2 points"],
    );
    refused(
        &input,
        &["--set", "kc=2"],
        &["--set: the parameters of every point come from the sweep"],
    );
    refused(
        &input,
        &["--threshold", "0.2"],
        &["--threshold 0.2: the sweep used 0.05"],
    );

    // A failed point is never in the region, whatever --where says.
    let points = dir.join("points.csv");
    let csv = std::fs::read_to_string(&points).unwrap();
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    lines[2] = lines[2].replace(",ok,", ",failed,");
    std::fs::write(&points, lines.join("\n") + "\n").unwrap();
    let text = reduce(&input, &out, &["--over", dir_s, "--no-validate"]);
    assert!(
        text.contains("region: 1 of the 2 points") && text.contains("(1 failed"),
        "{text}"
    );

    // Consts: a file with a const, swept with one value, reduced with another.
    let with_const = tmp("with_const.bg");
    let source = std::fs::read_to_string(&input).unwrap().replace(
        "param kc = 0.5 [N/m];",
        "const soft = 1;\n    param kc = 0.5 * soft [N/m];",
    );
    std::fs::write(&with_const, source).unwrap();
    let dir2 = sweep(
        &with_const,
        "const_sweep",
        &["--const", "soft=1", "--grid", "kc=0.5,1"],
    );
    common::usage_error(
        &[
            "reduce",
            with_const.to_str().unwrap(),
            "-o",
            out_s,
            "--over",
            dir2.to_str().unwrap(),
            "--const",
            "soft=2",
        ],
        &["--const soft: the sweep used 1, given here 2"],
    );
    common::usage_error(
        &[
            "reduce",
            with_const.to_str().unwrap(),
            "-o",
            out_s,
            "--over",
            dir2.to_str().unwrap(),
        ],
        &["--const soft: the sweep used 1, given here not given"],
    );
}

/// The rows of `DIR/points.csv` as column -> cell maps.
fn sweep_rows(dir: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let mut reader = csv::Reader::from_path(dir.join("points.csv")).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    reader
        .records()
        .map(|r| {
            header
                .iter()
                .cloned()
                .zip(r.unwrap().iter().map(String::from))
                .collect()
        })
        .collect()
}

/// Truck, region: a 2 x 2 sweep of the road (A in {0.04, 0.06}, lambda in {16, 20}) at
/// m_L = 650 around the inactive point, reduced over it, then checked against
/// the full model at two points inside the region that were not swept, (0.05, 18) and
/// (0.045, 19), by the compare machinery (a paired sweep: the full model and a
/// reference at every point, residual sums of v_x, pitch and payload_acc).
///
/// The bound: at each of those points, the reduced model's residual sum is at most 4
/// times the hand-built rigid variant's (`--const n_flex=0`), the model the thesis
/// accepts where the flexible group is inactive. The reduction removes the flexible
/// modes as the rigid variant does, and also bonds inactive at both ends over the
/// whole region: the suspension arms (the longitudinal tyre force's lever on pitch)
/// and the tyres' tangential force along the axle's vertical (`rot_yt`). Their RA is
/// below 0.01, but the arms' small steady torque shifts the pitch and with it the tyre
/// loads and the rolling resistance, and the residual sums integrate that drift over
/// the 60 s window, so they add residual of the modes' order: that is why the bound is
/// a factor and not 1. 4 is the largest ratio of the single-point reduction at
/// (0.05, 18) (v_x 3.9, pitch 2.5, payload_acc 1.4; keeping the arms and the `rot_yt`
/// couplings with `--keep` brings v_x and pitch to the rigid variant's, see
/// `src/cmd/reduce.rs`). A reduction that dropped an active part (a
/// suspension, a mass) would be off by far more. The points are inside the region in
/// its own sense too: their flexible max RA, measured by the paired sweep, is below
/// the threshold.
#[test]
fn truck_reduced_over_a_region_holds_at_points_inside_it_not_swept() {
    let truck = root().join("models/truck.bg");
    let dir = sweep(
        &truck,
        "truck_region",
        &[
            "--set",
            "m_L=650",
            "--grid",
            "A=0.04,0.06",
            "--grid",
            "lambda=16,20",
        ],
    );
    let reduced = tmp("truck_region.bg");
    reduce(
        &truck,
        &reduced,
        &["--over", dir.to_str().unwrap(), "--no-validate"],
    );
    let text = std::fs::read_to_string(&reduced).unwrap();
    assert!(
        text.contains("// Valid over a region: 4 points of sweep")
            && text.contains("A in [0.04, 0.06], lambda in [16, 20], m_L = 650"),
        "{text}"
    );
    assert!(text.contains("// group `flexible` dropped"), "{text}");
    assert!(!text.contains("frame__mode_mass_1"), "{text}");

    let interior = tmp("truck_interior.csv");
    std::fs::write(&interior, "A,lambda\n0.05,18\n0.045,19\n").unwrap();
    let metrics = [
        "--set",
        "m_L=650",
        "--points",
        interior.to_str().unwrap(),
        "--metric",
        "rs:v_x",
        "--metric",
        "rs:pitch",
        "--metric",
        "rs:payload_acc",
    ];
    let mut with_reduced = metrics.to_vec();
    with_reduced.extend(["--reference", reduced.to_str().unwrap()]);
    let against_reduced = sweep_rows(&sweep(&truck, "truck_vs_reduced", &with_reduced));
    let mut with_rigid = metrics.to_vec();
    with_rigid.extend(["--reference-const", "n_flex=0"]);
    let against_rigid = sweep_rows(&sweep(&truck, "truck_vs_rigid", &with_rigid));
    assert_eq!(against_reduced.len(), 2);
    for (r, rigid) in against_reduced.iter().zip(&against_rigid) {
        let at = format!("A = {}, lambda = {}", r["A"], r["lambda"]);
        assert_eq!(r["status"], "ok", "{at}: {r:?}");
        let max_ra: f64 = r["flexible.max_ra"].parse().unwrap();
        assert!(
            max_ra < 0.05,
            "{at}: flexible max RA {max_ra}: not inside the region"
        );
        for output in ["v_x", "pitch", "payload_acc"] {
            let column = format!("rs:{output}");
            let rs: f64 = r[&column].parse().unwrap();
            let rs_rigid: f64 = rigid[&column].parse().unwrap();
            assert!(
                rs > 0.0 && rs <= 4.0 * rs_rigid,
                "{at}: {output}: reduced RS {rs:.4e} > 4 x rigid RS {rs_rigid:.4e}"
            );
        }
    }
}

/// `--keep BOND` keeps a conditioned bond (the second oscillator stays, driven through
/// the kept coupling); a bond the model does not have is a usage error with a
/// suggestion.
#[test]
fn keep_holds_a_conditioned_bond_and_refuses_unknown_ones() {
    let input = root().join("tests/reduce/two_oscillators.bg");
    let out = tmp("kept_coupling.bg");
    reduce(&input, &out, &["--no-validate", "--keep", "v1->link"]);
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.contains("// kept v1->link although inactive (RA 0.0050 at v1, RA 1.0000 at link): asked for with --keep"),
        "{text}"
    );
    assert!(text.contains("I mass2 = m2;"), "{text}");
    assert!(!text.contains("MSf"), "{text}");

    common::usage_error(
        &[
            "reduce",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--keep",
            "v1->lnk",
        ],
        &["--keep v1->lnk: no bond of that name; did you mean `v1->link`?"],
    );
}
