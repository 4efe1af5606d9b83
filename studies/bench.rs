//! Sweep benchmarks (BENCHMARKS.md, "Sweeps"): wall times and ratios measured in one
//! run, so that a busy machine moves the numbers together.
//!
//!   cargo run --release --example sweep-bench [-- --quick]
//!
//! In-process sweeps of the generated models (`bgc-codegen-example`, the code `bgc
//! build` generates) through the simulator's own `sweep` command line:
//! - the beam's Fig. 6.6 map (660 points, 20 s each) with all cores and with one, so
//!   the parallel efficiency is points/s over cores x the one-core rate;
//! - the same map with every method, verdicts compared with the default's;
//! - the truck's Table 5.2 grid (combination 1, 160 points of 60 s);
//! - one beam point in-process against one `bgc activity` call of the cached compiled
//!   simulator (`target/release/bgc`, when it exists).
//!
//! `--quick` runs a tenth of each grid, to check that the bench works.

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

use bgc_codegen_example::registry::ENTRIES;
use bgc_runtime::Model;

fn model(module: &str) -> &'static dyn Model {
    ENTRIES
        .iter()
        .find(|e| e.module == module)
        .and_then(|e| e.model.ok())
        .expect("the model is in the registry")
}

/// Runs a sweep in this process; returns the wall time and the `points.csv` rows.
fn sweep(model: &dyn Model, args: &[&str]) -> (f64, Vec<csv::StringRecord>, Vec<String>) {
    let dir: PathBuf = std::env::temp_dir().join(format!(
        "bgc-sweep-bench-{}-{}",
        std::process::id(),
        args.join("_").replace(['/', ' ', ','], "")
    ));
    let _ = std::fs::remove_dir_all(&dir);
    let mut words = vec!["sim", "sweep", "--quiet", "-o", dir.to_str().unwrap()];
    words.extend_from_slice(args);
    let start = Instant::now();
    // The pivot tables go to standard output; the bench prints its own.
    let _code = bgc_runtime::cli::main_with_args(model, words);
    let wall = start.elapsed().as_secs_f64();
    let mut reader = csv::Reader::from_path(dir.join("points.csv")).expect("points.csv");
    let header = reader.headers().unwrap().iter().map(String::from).collect();
    let rows = reader.records().map(|r| r.unwrap()).collect();
    let _ = std::fs::remove_dir_all(&dir);
    (wall, rows, header)
}

fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).expect(name)
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let beam = model("file_beam");
    let truck = model("file_truck");
    let (m_grid, w_grid) = if quick {
        ("m_L=0.1:300:6", "omega=1:12:11")
    } else {
        ("m_L=0.1:300:30", "omega=1:12:22")
    };
    let beam_args = ["--grid", m_grid, "--grid", w_grid];

    let jobs = cores.to_string();
    let mut all = beam_args.to_vec();
    all.extend(["--jobs", &jobs]);
    let (t_all, rows, header) = sweep(beam, &all);
    let mut one = beam_args.to_vec();
    one.extend(["--jobs", "1"]);
    let (t_one, rows_one, _) = sweep(beam, &one);
    assert_eq!(rows, rows_one, "the same rows whatever --jobs is");
    let n = rows.len() as f64;
    println!(
        "beam Fig. 6.6 map, {} points, bdf, default tolerances:",
        rows.len()
    );
    println!(
        "  {cores} cores: {t_all:.2} s wall, {:.1} points/s; 1 core: {t_one:.2} s, {:.1} points/s; \
         parallel efficiency {:.2}",
        n / t_all,
        n / t_one,
        (n / t_all) / (cores as f64 * n / t_one)
    );
    let valid = column(&header, "flexible.valid");
    let verdicts: Vec<String> = rows.iter().map(|r| r[valid].to_string()).collect();
    println!(
        "  valid points: {} of {}",
        verdicts.iter().filter(|v| *v == "true").count(),
        rows.len()
    );
    for method in ["tsit45", "esdirk", "tr-bdf2"] {
        let mut a = all.clone();
        a.extend(["--method", method]);
        let (t, r, h) = sweep(beam, &a);
        let v = column(&h, "flexible.valid");
        let ra = column(&h, "flexible.max_ra");
        let differ = r
            .iter()
            .zip(&verdicts)
            .filter(|(row, bdf)| &row[v] != bdf.as_str())
            .count();
        let worst = r
            .iter()
            .zip(&rows)
            .map(|(a, b)| {
                let (x, y): (f64, f64) = (
                    a[ra].parse().unwrap_or(f64::NAN),
                    b[ra].parse().unwrap_or(f64::NAN),
                );
                (x - y).abs()
            })
            .fold(0.0, f64::max);
        println!(
            "  {method}: {t:.2} s ({:.2} x bdf), verdicts differing from bdf: {differ}, max |max_ra - bdf| {worst:.1e}",
            t / t_all
        );
    }

    // One point: in-process against a `bgc activity` call.
    let point = ["--grid", "m_L=100", "--grid", "omega=6", "--jobs", "1"];
    let best_of = |f: &dyn Fn() -> f64| (0..5).map(|_| f()).fold(f64::INFINITY, f64::min);
    let t_point = best_of(&|| sweep(beam, &point).0);
    let bgc = concat!(env!("CARGO_MANIFEST_DIR"), "/target/release/bgc");
    if std::path::Path::new(bgc).is_file() {
        let call = || {
            let start = Instant::now();
            let out = Command::new(bgc)
                .args([
                    "activity",
                    "models/beam.bg",
                    "--set",
                    "m_L=100",
                    "--set",
                    "omega=6",
                    "--json",
                ])
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .output()
                .expect("bgc runs");
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            start.elapsed().as_secs_f64()
        };
        call(); // builds the simulator if it is not cached
        let t_call = best_of(&call);
        println!(
            "  one point: in-process sweep {:.1} ms, `bgc activity` call {:.1} ms ({:.1} x)",
            t_point * 1e3,
            t_call * 1e3,
            t_call / t_point
        );
    } else {
        println!(
            "  one point: in-process sweep {:.1} ms (no target/release/bgc to compare)",
            t_point * 1e3
        );
    }

    // Truck, Table 5.2 (combination 1).
    let loads = if quick {
        "m_L=10,500,1000,1500"
    } else {
        "m_L=10,100,200,300,400,500,600,700,800,900,1000,1100,1200,1300,1400,1500"
    };
    let lambdas = if quick {
        "lambda=1:20:4"
    } else {
        "lambda=1:20:10"
    };
    let ta = vec![
        "--set", "A=0.05", "--grid", lambdas, "--grid", loads, "--jobs", &jobs,
    ];
    let (t, r, h) = sweep(truck, &ta);
    let status = column(&h, "status");
    let failed = r.iter().filter(|row| &row[status] != "ok").count();
    let v = column(&h, "flexible.valid");
    println!(
        "truck Table 5.2 (combination 1), {} points of 60 s: {t:.2} s wall, {:.2} points/s, {} valid, {failed} failed",
        r.len(),
        r.len() as f64 / t,
        r.iter().filter(|row| &row[v] == "true").count()
    );
}
