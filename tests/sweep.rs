//! Parameter sweeps (`sweep` of the simulator command line, `bgc sweep`): points
//! against the hand-written beam vehicle, reproducibility across `--jobs`, shards and a
//! real `kill -9` with `--resume`, failed points, and the usage errors.
//!
//! In-process sweeps run the generated beam model of `bgc-codegen-example` through
//! `bgc_runtime::cli::main_with_args` (the simulator's own command line); the kill test
//! runs the `bgc` binary with `--interpret` (one process to kill), and one test builds
//! and runs the compiled simulator as a user does.

mod common;
use common::{bgc, text};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use bgc_codegen_example::registry::ENTRIES;
use bgc_reference_models::beam_vehicle::BeamVehicle;
use bgc_runtime::solve::{simulate, Method, Output as Samples, SolveOptions};
use bgc_runtime::{Model, ModelInfo};

fn generated(module: &str) -> &'static dyn Model {
    ENTRIES
        .iter()
        .find(|e| e.module == module)
        .and_then(|e| e.model.ok())
        .unwrap_or_else(|| panic!("{module} is in the registry"))
}

/// A folder that does not exist yet (unlike `common::temp_dir`): the sweep must create
/// its own output folder.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bgc-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Runs `sweep ARGS -o DIR` on `model` in this process.
fn sweep(model: &dyn Model, args: &[&str], dir: &Path) -> ExitCode {
    let mut words = vec!["sim", "sweep", "--quiet", "-o", dir.to_str().unwrap()];
    words.extend_from_slice(args);
    bgc_runtime::cli::main_with_args(model, words)
}

fn read(path: impl AsRef<Path>) -> String {
    std::fs::read_to_string(path.as_ref())
        .unwrap_or_else(|e| panic!("{}: {e}", path.as_ref().display()))
}

/// The rows of a `points.csv` as maps from column to field.
fn rows(dir: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_path(dir.join("points.csv")).unwrap();
    let header = r.headers().unwrap().clone();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            header
                .iter()
                .zip(rec.iter())
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

/// `maxRA_flex` by the spec's definition (models.md), from the bond activities of a
/// run: at each point 0-junction, the activity of each bond to a flexible-mode TF over
/// the largest activity at that junction; the maximum over points and modes.
fn max_ra_flex(info: &ModelInfo, activity: &[f64]) -> f64 {
    let mut best: f64 = 0.0;
    for p in ["frame.F", "frame.G", "frame.load"] {
        let j = info.element_index(p).expect(p);
        let bonds = &info.elements[j].bonds;
        let a_max = bonds.iter().map(|&b| activity[b]).fold(0.0, f64::max);
        for &b in bonds {
            let bond = &info.bonds[b];
            let other = if bond.from == j { bond.to } else { bond.from };
            if info.elements[other].name.starts_with(&format!("{p}_mode[")) {
                best = best.max(activity[b] / a_max);
            }
        }
    }
    best
}

#[test]
fn beam_sweep_points_agree_with_the_hand_written_model() {
    // Two payloads by two road frequencies that straddle the validity boundary (near
    // 9.5 rad/s), over the spec's 20 s.
    let args = [
        "--grid",
        "m_L=20,250",
        "--grid",
        "omega=5,11",
        "--t-end",
        "20",
        "--rtol",
        "1e-8",
        "--atol",
        "1e-11",
    ];
    let bgc_dir = temp_dir("reference-bgc");
    let ref_dir = temp_dir("reference-hand");
    let reference = BeamVehicle::default();
    assert_eq!(
        sweep(generated("file_beam"), &args, &bgc_dir),
        ExitCode::SUCCESS
    );
    assert_eq!(sweep(&reference, &args, &ref_dir), ExitCode::SUCCESS);
    let (b, r) = (rows(&bgc_dir), rows(&ref_dir));
    assert_eq!(b.len(), 4);
    let mut verdicts = Vec::new();
    for (pb, pr) in b.iter().zip(&r) {
        assert_eq!((&pb["m_L"], &pb["omega"]), (&pr["m_L"], &pr["omega"]));
        let (rb, rr): (f64, f64) = (
            pb["flexible.max_ra"].parse().unwrap(),
            pr["flexible.max_ra"].parse().unwrap(),
        );
        assert!(
            (rb - rr).abs() <= 1e-5 * rr,
            "m_L {} omega {}: bgc {rb} vs hand-written {rr}",
            pb["m_L"],
            pb["omega"]
        );
        assert_eq!(pb["flexible.valid"], pr["flexible.valid"]);
        assert_eq!(pb["flexible.valid"], (rb < 0.05).to_string());
        verdicts.push(pb["flexible.valid"].clone());
        // The sweep's point is the run of the hand-written model with those
        // parameters, measured by the spec's definition directly.
        let info = reference.info();
        let mut o = vec![None; info.parameters.len()];
        o[info.parameter_index("m_L").unwrap()] = Some(pr["m_L"].parse().unwrap());
        o[info.parameter_index("omega").unwrap()] = Some(pr["omega"].parse().unwrap());
        let k = reference.prepare(&o);
        let sim = simulate(
            &reference,
            &k,
            &SolveOptions {
                method: Method::Bdf,
                rtol: 1e-8,
                atol: 1e-11,
                t_end: 20.0,
                output: Samples::Grid(0.02),
                max_step: Some(0.02),
                ..SolveOptions::default()
            },
        )
        .unwrap();
        let direct = max_ra_flex(info, &sim.measurement.activity);
        assert!((direct - rr).abs() <= 1e-9 * rr, "{direct} vs {rr}");
    }
    // Valid at 5 rad/s, not at 11 rad/s, for both payloads: the parameters reached the
    // runs.
    assert_eq!(verdicts, ["true", "false", "true", "false"]);
}

#[test]
fn points_csv_is_the_same_with_one_or_two_threads_and_sharded() {
    let model = generated("file_beam");
    let args = [
        "--grid",
        "m_L=log:1:300:3",
        "--grid",
        "omega=4:12:4",
        "--set",
        "t_end=3",
        "--metric",
        "max_abs:a_payload",
        "--metric",
        "final:F_front",
    ];
    let one = temp_dir("jobs1");
    let two = temp_dir("jobs2");
    let mut a1 = args.to_vec();
    a1.extend(["--jobs", "1"]);
    let mut a2 = args.to_vec();
    a2.extend(["--jobs", "2"]);
    assert_eq!(sweep(model, &a1, &one), ExitCode::SUCCESS);
    assert_eq!(sweep(model, &a2, &two), ExitCode::SUCCESS);
    let p1 = read(one.join("points.csv"));
    assert_eq!(p1, read(two.join("points.csv")));
    assert_eq!(p1.lines().count(), 1 + 12);
    assert!(p1.lines().next().unwrap().contains("max_abs:a_payload"));
    // The metrics are those of the point's own run.
    let info = model.info();
    for row in rows(&one).iter().step_by(5) {
        let mut o = vec![None; info.parameters.len()];
        for p in ["m_L", "omega"] {
            o[info.parameter_index(p).unwrap()] = Some(row[p].parse().unwrap());
        }
        o[info.parameter_index("t_end").unwrap()] = Some(3.0);
        let k = model.prepare(&o);
        let options = SolveOptions {
            t_end: 3.0,
            output: Samples::Grid(0.003),
            max_step: Some(0.003),
            ..SolveOptions::default()
        };
        let sim = simulate(model, &k, &options).unwrap();
        let a = info.output_index("a_payload").unwrap();
        let f = info.output_index("F_front").unwrap();
        let max_abs = sim.outputs.iter().map(|y| y[a].abs()).fold(0.0, f64::max);
        let last = sim.outputs.last().unwrap()[f];
        assert_eq!(row["max_abs:a_payload"], max_abs.to_string());
        assert_eq!(row["final:F_front"], last.to_string());
    }

    // Three shards, merged, give the unsharded files.
    let mut shard_dirs = Vec::new();
    for i in 1..=3 {
        let d = temp_dir(&format!("shard{i}"));
        let mut a = args.to_vec();
        let s = format!("{i}/3");
        a.extend(["--shard", &s]);
        assert_eq!(sweep(model, &a, &d), ExitCode::SUCCESS);
        assert_eq!(read(d.join("points.csv")).lines().count(), 1 + 4);
        shard_dirs.push(d);
    }
    let merged = temp_dir("merged");
    let dirs: Vec<PathBuf> = shard_dirs.clone();
    assert_eq!(
        bgc_runtime::sweep::run_merge(&dirs, &merged),
        ExitCode::SUCCESS
    );
    assert_eq!(read(merged.join("points.csv")), p1);
    for map in ["map_flexible.svg", "map_frame.flexible.svg"] {
        assert_eq!(read(merged.join(map)), read(one.join(map)), "{map}");
    }
    let summary = |d: &Path| {
        let v: serde_json::Value = serde_json::from_str(&read(d.join("sweep.json"))).unwrap();
        (v["summary"].clone(), v["complete"].clone())
    };
    assert_eq!(summary(&merged), summary(&one));
    assert_eq!(summary(&one).1, true);
    assert_eq!(read(merged.join("timing.csv")).lines().count(), 13);

    // A missing shard is refused by name.
    let two_of_three = &shard_dirs[..2];
    let out = bgc(&[
        "sweep",
        "merge",
        two_of_three[0].to_str().unwrap(),
        two_of_three[1].to_str().unwrap(),
        "-o",
        temp_dir("merged-missing").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("3/3 missing"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn a_failed_point_is_recorded_and_the_sweep_goes_on() {
    // A payload of zero mass makes the velocity p / m_L infinite at once.
    let dir = temp_dir("failed");
    let code = sweep(
        generated("file_beam"),
        &["--grid", "m_L=0,100", "--set", "t_end=1"],
        &dir,
    );
    assert_eq!(code, ExitCode::from(1), "some points failed");
    let r = rows(&dir);
    assert_eq!(r.len(), 2);
    assert_eq!(r[0]["status"], "failed");
    assert!(!r[0]["error"].is_empty());
    assert_eq!(r[0]["flexible.max_ra"], "");
    assert_eq!(r[1]["status"], "ok");
    assert!(r[1]["flexible.max_ra"].parse::<f64>().unwrap() > 0.0);
    let v: serde_json::Value = serde_json::from_str(&read(dir.join("sweep.json"))).unwrap();
    assert_eq!(v["summary"]["failed"], 1);
    assert_eq!(v["summary"]["ok"], 1);
}

/// Waits until `path` has at least `n` complete lines.
fn wait_for_lines(path: &Path, n: usize, child: &mut std::process::Child) {
    let start = Instant::now();
    loop {
        let lines = std::fs::read_to_string(path)
            .map(|t| t.matches('\n').count())
            .unwrap_or(0);
        if lines >= n {
            return;
        }
        if let Ok(Some(status)) = child.try_wait() {
            panic!("the sweep ended ({status}) before it wrote {n} lines");
        }
        assert!(start.elapsed() < Duration::from_secs(300), "no progress");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_sweep_killed_with_sigkill_and_resumed_equals_an_uninterrupted_one() {
    let full = temp_dir("uninterrupted");
    let killed = temp_dir("killed");
    let args = |dir: &Path| -> Vec<String> {
        [
            "sweep",
            "models/beam.bg",
            "--interpret",
            "--quiet",
            "--grid",
            "m_L=10:300:4",
            "--grid",
            "omega=2:12:6",
            "--set",
            "t_end=2",
            "--jobs",
            "2",
            "-o",
            dir.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec()
    };
    let run = |words: &[String]| {
        Command::new(env!("CARGO_BIN_EXE_bgc"))
            .args(words)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let out = run(&args(&full)).wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let expected = read(full.join("points.csv"));
    assert_eq!(expected.lines().count(), 25);

    // A real SIGKILL once a few rows are written.
    let mut child = run(&args(&killed));
    wait_for_lines(&killed.join("points.csv"), 4, &mut child);
    child.kill().unwrap(); // SIGKILL on Unix
    let _ = child.wait();
    let partial = read(killed.join("points.csv"));
    assert!(
        partial.lines().count() < 25,
        "killed before the end ({} lines)",
        partial.lines().count()
    );
    // As if the kill had cut a row in half.
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(killed.join("points.csv"))
        .unwrap();
    std::io::Write::write_all(&mut f, b"23,300,9.99,0.1").unwrap();
    drop(f);

    // The same command again without --resume is refused; with it, it finishes.
    let again = run(&args(&killed)).wait_with_output().unwrap();
    assert_eq!(again.status.code(), Some(2));
    assert!(
        text(&again.stderr).contains("--resume"),
        "{}",
        text(&again.stderr)
    );
    let mut resume = args(&killed);
    resume.push("--resume".into());
    let out = run(&resume).wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_eq!(read(killed.join("points.csv")), expected);
    assert_eq!(read(killed.join("timing.csv")).lines().count(), 25);
    assert_eq!(
        read(killed.join("map_flexible.svg")),
        read(full.join("map_flexible.svg"))
    );

    // A resume with another threshold is refused, naming it.
    let mut other = resume.clone();
    other.extend(["--threshold".into(), "0.1".into()]);
    let out = run(&other).wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("description.threshold: 0.05 before, 0.1 now"),
        "{err}"
    );
}

/// Runs `bgc sweep models/beam.bg --interpret ARGS -o <tmp>` and returns exit code and
/// standard error.
fn sweep_error(args: &[&str]) -> (Option<i32>, String) {
    let dir = temp_dir("usage");
    let mut words = vec!["sweep", "models/beam.bg", "--interpret", "-o"];
    let d = dir.to_str().unwrap().to_string();
    words.push(&d);
    words.extend_from_slice(args);
    let out = bgc(&words);
    assert!(
        !dir.join("points.csv").exists(),
        "{args:?}: nothing runs on a usage error"
    );
    (out.status.code(), text(&out.stderr))
}

#[test]
fn bad_sweeps_are_usage_errors_that_say_what_to_do() {
    let points = temp_dir("points-files");
    std::fs::create_dir_all(&points).unwrap();
    let unknown_column = points.join("unknown.csv");
    std::fs::write(&unknown_column, "m_L,omegaa\n1,2\n").unwrap();
    let missing_column = points.join("missing.csv");
    std::fs::write(&missing_column, "m_L,omega\n1,2\n3\n").unwrap();
    let unnamed_column = points.join("unnamed.csv");
    std::fs::write(&unnamed_column, "m_L,,omega\n1,2,3\n").unwrap();
    let cases: Vec<(Vec<&str>, &[&str])> = vec![
        (vec!["--grid", "omega=1:12:0"], &["COUNT is 0"]),
        (
            vec!["--grid", "omega=12:1:5"],
            &["START 12 is greater than STOP 1"],
        ),
        (
            vec!["--grid", "m_l=1:2:3"],
            &["unknown parameter `m_l`", "did you mean `m_L`?"],
        ),
        (
            vec!["--grid", "n_flex=1,2,3"],
            &["`n_flex` is a const", "--const n_flex=VALUE"],
        ),
        (
            vec!["--grid", "omega=1:NaN:3"],
            &["`NaN` is not a finite number"],
        ),
        (
            vec!["--grid", "omega=1,inf"],
            &["`inf` is not a finite number"],
        ),
        (
            vec!["--points", unknown_column.to_str().unwrap()],
            &["unknown parameter `omegaa`", "did you mean `omega`?"],
        ),
        (
            vec!["--points", missing_column.to_str().unwrap()],
            &["line 3", "no value for column `omega`"],
        ),
        (
            vec!["--points", unnamed_column.to_str().unwrap()],
            &["column 2", "has no name"],
        ),
        (
            vec![
                "--grid",
                "m_L=0.1:300:30",
                "--grid",
                "omega=1:12:22",
                "--max-points",
                "500",
            ],
            &["30 x 22 = 660 points", "maximum of 500", "--max-points"],
        ),
        (
            vec!["--grid", "omega=1:2:2", "--set", "omega=3"],
            &["also given by --set"],
        ),
        (
            vec!["--grid", "omega=1:2:2", "--metric", "max_abs:nothing"],
            &["unknown output `nothing`"],
        ),
        (
            vec!["--grid", "omega=1:2:2", "--shard", "4/3"],
            &["--shard 4/3"],
        ),
    ];
    for (args, expected) in cases {
        let (code, err) = sweep_error(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        for e in expected {
            assert!(err.contains(e), "{args:?}: `{e}` not in: {err}");
        }
    }
}

/// `--resume` of a finished sweep by the compiled simulator (built outside this test
/// build, without its dev-dependencies' features) accepts its own grid: values such as
/// the Fig. 6.6 loads (0.1 to 300 in 30) read back from `sweep.json` to the last bit.
#[test]
fn the_compiled_simulator_resumes_its_own_grids() {
    for (i, grid) in ["k=0.1:300:30", "k=1:12:22", "k=log:1e-3:7.7e5:31"]
        .iter()
        .enumerate()
    {
        let dir = temp_dir(&format!("resume-grid-{i}"));
        let d = dir.to_str().unwrap();
        let args = [
            "sweep",
            "models/msd.bg",
            "--grid",
            grid,
            "--t-end",
            "0.1",
            "--quiet",
            "-o",
            d,
        ];
        let first = bgc(&args);
        assert_eq!(first.status.code(), Some(0), "{}", text(&first.stderr));
        let before = read(dir.join("points.csv"));
        let mut again = args.to_vec();
        again.push("--resume");
        let resumed = bgc(&again);
        assert_eq!(
            resumed.status.code(),
            Some(0),
            "{grid}: {}",
            text(&resumed.stderr)
        );
        assert_eq!(read(dir.join("points.csv")), before);
    }
}

#[test]
fn bgc_sweep_runs_the_compiled_simulator() {
    // The path a user takes: bgc builds (or reuses) the simulator and hands it the
    // sweep; its numbers are the interpreter's (codegen and interpreter agree to 1e-12
    // on the equations).
    let compiled = temp_dir("compiled");
    let interpreted = temp_dir("interpreted");
    let common = [
        "--grid",
        "m_L=50,200",
        "--grid",
        "omega=6,11",
        "--set",
        "t_end=3",
        "--quiet",
    ];
    let run = |extra: &[&str], dir: &Path| {
        let mut w = vec!["sweep", "models/beam.bg"];
        w.extend_from_slice(extra);
        w.extend_from_slice(&common);
        let d = dir.to_str().unwrap().to_string();
        w.extend(["-o", &d]);
        bgc(&w)
    };
    let out = run(&[], &compiled);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let table = text(&out.stdout);
    assert!(table.contains("group `flexible`"), "{table}");
    assert!(table.contains("m_L \\ omega"), "{table}");
    let out = run(&["--interpret"], &interpreted);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let (c, i) = (rows(&compiled), rows(&interpreted));
    assert_eq!(c.len(), 4);
    for (a, b) in c.iter().zip(&i) {
        let (x, y): (f64, f64) = (
            a["flexible.max_ra"].parse().unwrap(),
            b["flexible.max_ra"].parse().unwrap(),
        );
        assert!((x - y).abs() <= 1e-8 * y, "{x} vs {y}");
        assert_eq!(a["flexible.bond"], b["flexible.bond"]);
    }
    let record: serde_json::Value =
        serde_json::from_str(&read(compiled.join("sweep.json"))).unwrap();
    assert_eq!(record["description"]["model"]["file"], "models/beam.bg");
    assert_eq!(record["command"][1], "sweep");
    let svg = read(compiled.join("map_flexible.svg"));
    assert!(svg.starts_with("<svg") && svg.contains("m_L [kg]") && svg.contains("omega [rad/s]"));
}

/// `studies/slurm/sweep.sh` through a real Slurm (a job array of shards, a merge job
/// that depends on it) gives the unsharded `points.csv`. Runs where Slurm answers
/// (`studies/slurm/local-cluster.sh` starts a single-node one); elsewhere it says so
/// and checks nothing, the shard and merge logic being tested directly above, unless
/// `BGC_REQUIRE_SLURM` is set (`.ci/run` sets it once it has started the node).
#[test]
fn the_slurm_script_gives_the_unsharded_files() {
    let up = Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .map(|o| o.status.success() && text(&o.stdout).contains("idle"))
        .unwrap_or(false);
    if !up {
        assert!(
            std::env::var_os("BGC_REQUIRE_SLURM").is_none(),
            "BGC_REQUIRE_SLURM is set but no Slurm node is idle (sinfo)"
        );
        eprintln!("no idle Slurm node here (studies/slurm/local-cluster.sh starts one): not run");
        return;
    }
    let grid = [
        "--grid",
        "m_L=20,120,250",
        "--grid",
        "omega=5,11",
        "--set",
        "t_end=2",
    ];
    let plain = temp_dir("slurm-plain");
    let mut w = vec!["sweep", "models/beam.bg", "--quiet", "-o"];
    let p = plain.to_str().unwrap().to_string();
    w.push(&p);
    w.extend_from_slice(&grid);
    let out = bgc(&w);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));

    let slurm = temp_dir("slurm");
    let out = Command::new("studies/slurm/sweep.sh")
        .arg("4")
        .arg(&slurm)
        .arg("models/beam.bg")
        .args(grid)
        .env("BGC", env!("CARGO_BIN_EXE_bgc"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let start = Instant::now();
    loop {
        let done = std::fs::read_to_string(slurm.join("sweep.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .is_some_and(|v| v["complete"] == true && v["summary"].is_object());
        if done {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(600),
            "the Slurm jobs did not finish; logs in {}",
            slurm.display()
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    assert_eq!(
        read(slurm.join("points.csv")),
        read(plain.join("points.csv"))
    );
    for i in 1..=4 {
        assert!(slurm.join(format!("shard-{i}/points.csv")).is_file());
    }
}

/// An oscillator whose output `y` is its position plus the const `c`: a variant with
/// `--reference-const c=V` differs from it by exactly `V` in `y` and not at all in
/// `velocity`.
const SHIFTED_OSCILLATOR: &str = "const c = 0;
model oscillator {
    param m = 1 [kg];
    param k = 100 [N/m];
    param F = 1 [N];
    Se force = F * sin(7 * t);
    1 v;
    I mass = m;
    C spring = 1 / k;
    R damper = 2;
    force -> v;
    v -> mass;
    v -> spring;
    v -> damper;
    output y = spring.q + c;
    output velocity = mass.f;
}
";

fn field(row: &std::collections::HashMap<String, String>, column: &str) -> f64 {
    row.get(column)
        .unwrap_or_else(|| panic!("no column `{column}` in {row:?}"))
        .parse()
        .unwrap_or_else(|e| panic!("{column}: {e}"))
}

/// Residual sums with known answers: a model against itself is 0 at every point
/// (the same file as `--reference`); an output shifted by the constant 0.125 is 0.125
/// times the run's length, whatever the swept force, and the unshifted output is 0.
#[test]
fn residual_sums_in_a_sweep_have_their_known_answers() {
    let dir = temp_dir("rs-known");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("oscillator.bg");
    std::fs::write(&file, SHIFTED_OSCILLATOR).unwrap();
    let file = file.to_str().unwrap();
    let run = |reference: &[&str], out: &Path| {
        let mut w = vec!["sweep", file, "--interpret", "--quiet"];
        w.extend_from_slice(reference);
        w.extend([
            "--grid",
            "F=0.5,1,2",
            "--metric",
            "rs:y",
            "--metric",
            "rs:velocity",
            "--t-end",
            "2.5",
        ]);
        let d = out.to_str().unwrap().to_string();
        w.extend(["-o", &d]);
        let o = bgc(&w);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
        rows(out)
    };
    let itself = run(&["--reference", file], &dir.join("itself"));
    assert_eq!(itself.len(), 3);
    for r in &itself {
        for c in [
            "rs:y",
            "rs_normalised:y",
            "rs:velocity",
            "rs_normalised:velocity",
        ] {
            assert_eq!(field(r, c), 0.0, "{c}: {r:?}");
        }
    }
    let shifted = run(&["--reference-const", "c=0.125"], &dir.join("shifted"));
    for r in &shifted {
        let rs = field(r, "rs:y");
        assert!((rs - 0.125 * 2.5).abs() < 1e-12, "{rs}: {r:?}");
        assert_eq!(field(r, "rs:velocity"), 0.0);
        assert!(field(r, "rs_normalised:y") > 0.0);
    }
    let record: serde_json::Value =
        serde_json::from_str(&read(dir.join("shifted").join("sweep.json"))).unwrap();
    let reference = &record["description"]["reference"];
    assert_eq!(reference["consts"][0], "c=0.125", "{record}");
    assert_eq!(reference["name"], "oscillator");
    // No reference for an rs metric, a reference no metric uses, a swept parameter the
    // reference lacks: usage errors that say what to do.
    let (code, err) = sweep_error(&["--grid", "m_L=50,100", "--metric", "rs:v_F"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("needs a reference model"), "{err}");
    assert!(err.contains("--reference-const"), "{err}");
    let (code, err) = sweep_error(&["--grid", "m_L=50,100", "--reference-const", "n_flex=1"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("no metric uses the reference"), "{err}");
    let bare = dir.join("bare.bg");
    std::fs::write(
        &bare,
        SHIFTED_OSCILLATOR
            .replace("    param F = 1 [N];\n", "    param amplitude = 1 [N];\n")
            .replace("F *", "amplitude *"),
    )
    .unwrap();
    let o = bgc(&[
        "sweep",
        file,
        "--interpret",
        "--reference",
        bare.to_str().unwrap(),
        "--grid",
        "F=1,2",
        "--metric",
        "rs:y",
        "-o",
        dir.join("bare-out").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("the reference model `oscillator` has no parameter `F`"),
        "{}",
        text(&o.stderr)
    );
}

/// `bgc sweep --reference-const n_flex=0 --metric rs:...` on the compiled backend (the
/// simulator that holds both trucks) gives at every point the residual sums `bgc
/// compare` gives at that point.
#[test]
fn residual_sums_in_a_sweep_equal_bgc_compare_at_the_same_points() {
    let dir = temp_dir("rs-truck");
    let d = dir.to_str().unwrap().to_string();
    let common = [
        "--t-end",
        "4",
        "--rtol",
        "1e-7",
        "--set",
        "A=0.05",
        "--set",
        "lambda=4.5",
    ];
    let mut words = vec![
        "sweep",
        "models/truck.bg",
        "--quiet",
        "--reference-const",
        "n_flex=0",
        "--grid",
        "m_L=650,1450",
        "--metric",
        "rs:pitch",
        "--metric",
        "rs:v_x",
        "-o",
        &d,
    ];
    words.extend_from_slice(&common);
    let out = bgc(&words);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let points = rows(&dir);
    assert_eq!(points.len(), 2);
    for p in &points {
        let m_l = p["m_L"].clone();
        let set_m = format!("m_L={m_l}");
        let mut w = vec![
            "compare",
            "models/truck.bg",
            "models/truck.bg",
            "--const-b",
            "n_flex=0",
            "--outputs",
            "pitch,v_x",
            "--set",
            &set_m,
            "--json",
        ];
        w.extend_from_slice(&common);
        let c = bgc(&w);
        assert_eq!(c.status.code(), Some(0), "{}", text(&c.stderr));
        let c: Vec<serde_json::Value> = serde_json::from_slice(&c.stdout).unwrap();
        for o in &c {
            let name = o["output"].as_str().unwrap();
            for (kind, key) in [("rs", "rs"), ("rs_normalised", "rs_normalised")] {
                let swept = field(p, &format!("{kind}:{name}"));
                let compared = o[key].as_f64().unwrap();
                assert!(compared > 0.0, "{o}");
                assert!(
                    (swept - compared).abs() <= 1e-12 * compared,
                    "{kind}:{name} at m_L = {m_l}: sweep {swept} vs compare {compared}"
                );
            }
        }
        assert!(p["flexible.max_ra"].parse::<f64>().unwrap() > 0.0);
    }
}
