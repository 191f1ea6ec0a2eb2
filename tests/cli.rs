//! The `idmp` binary end to end: run folders, refusal to overwrite, and the
//! stability command's numbers against the closed forms.

use std::path::{Path, PathBuf};
use std::process::Command;

use idmp::manifest::load_experiment;
use idmp::run::simulate;
use idmp::tables::{read_parquet, read_parquet_metadata};

fn idmp(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_idmp"))
        .args(args)
        .output()
        .expect("run idmp")
}

fn manifest(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("experiments")
        .join(format!("{name}.json"))
}

#[test]
fn run_writes_tables_and_plots_that_match_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fig2");
    let out_str = out.to_str().unwrap();
    let manifest = manifest("fig2");
    let output = idmp(&["run", manifest.to_str().unwrap(), "--out", out_str]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    for file in [
        "sessions.parquet",
        "trials.parquet",
        "traces.parquet",
        "obstacles.parquet",
        "manifest.json",
        "run.json",
    ] {
        assert!(out.join(file).exists(), "{file}");
    }
    for png in ["learning.png", "trajectories.png", "signals.png"] {
        let bytes = std::fs::read(out.join(png)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{png}");
        assert!(bytes.len() > 20_000, "{png} has content");
    }
    let (outcome, traces) = simulate(&load_experiment(&manifest).unwrap());
    let sessions = read_parquet(&out.join("sessions.parquet")).unwrap();
    assert_eq!(sessions.height(), 2);
    let ttl: Vec<Option<u32>> = sessions
        .column("trials_to_learn")
        .unwrap()
        .u32()
        .unwrap()
        .iter()
        .collect();
    assert_eq!(
        ttl,
        outcome
            .trials_to_learn
            .map(|t| t.map(|v| v as u32))
            .to_vec()
    );
    let trials = read_parquet(&out.join("trials.parquet")).unwrap();
    assert_eq!(trials.height(), 2 * outcome.trials.len());
    let peak: Vec<f64> = trials
        .column("peak_force")
        .unwrap()
        .f64()
        .unwrap()
        .no_null_iter()
        .collect();
    let expected: Vec<f64> = outcome
        .trials
        .iter()
        .flat_map(|t| t.agents.map(|a| a.peak_force))
        .collect();
    assert_eq!(peak, expected);
    let trace_rows = read_parquet(&out.join("traces.parquet")).unwrap().height();
    assert_eq!(trace_rows, traces.unwrap().len());
    let metadata = read_parquet_metadata(&out.join("sessions.parquet")).unwrap();
    assert!(
        metadata
            .iter()
            .any(|(k, v)| k == "idmp.manifest_hash" && v.len() == 16)
    );
    // A second run into the same folder is refused without --force.
    let again = idmp(&["run", manifest.to_str().unwrap(), "--out", out_str]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    // And the plots can be redrawn from the tables alone.
    std::fs::remove_file(out.join("signals.png")).unwrap();
    let plot = idmp(&["plot", out_str]);
    assert!(
        plot.status.success(),
        "{}",
        String::from_utf8_lossy(&plot.stderr)
    );
    assert!(out.join("signals.png").exists());
}

#[test]
fn a_bad_manifest_fails_with_its_field_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    let text = std::fs::read_to_string(manifest("fig1"))
        .unwrap()
        .replace("\"traces\": true", "\"traces\": true, \"trace\": 1");
    std::fs::write(&bad, text).unwrap();
    let out = dir.path().join("out");
    let output = idmp(&["run", bad.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("bad.json") && stderr.contains("`trace`"),
        "{stderr}"
    );
    assert!(!Path::new(&out).exists());
}

fn value_after(text: &str, prefix: &str) -> f64 {
    let line = text
        .lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("{prefix} in {text}"));
    line[prefix.len()..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn stability_prints_the_closed_forms() {
    let (alpha, k, d, a, m) = (0.75f64, 0.95, 50.0, 30.0, 1.0);
    let beta = alpha / 4.0;
    let output = idmp(&["stability", "--a", "30"]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let text = String::from_utf8(output.stdout).unwrap();
    let fp1 = (a * m * alpha * beta + 2.0 * d * k) / (2.0 * m * alpha * beta + 4.0 * k);
    let fp2 = (a * m * alpha * beta - 2.0 * d * k) / (2.0 * m * alpha * beta + 4.0 * k);
    assert!((value_after(&text, "FP1 (A.3): r_y* = ") - fp1).abs() < 1e-11);
    assert!((value_after(&text, "FP2 (A.4): r_y* = ") - fp2).abs() < 1e-11);
    let beta_y = (m * alpha * alpha - 8.0 * k) / (4.0 * m * alpha);
    assert!((value_after(&text, "                  beta_c^y = ") - beta_y).abs() < 1e-9);
    let root = ((a * m * m * alpha.powi(4) - 16.0 * a * k * m * alpha.powi(2)
        + 32.0 * d * k * m * alpha.powi(2)
        + 64.0 * a * k * k)
        / (a * m * m * alpha.powi(2)))
    .sqrt();
    assert!(
        (value_after(&text, "                  beta_c^xz = ") - (beta_y / 2.0 + root / 8.0)).abs()
            < 1e-9
    );
    let r_y_stiffness = (m * alpha * beta + 2.0 * k) / m;
    assert!((value_after(&text, "  r_y  w2 = ") - r_y_stiffness).abs() < 1e-9);
    let r_x_stiffness =
        alpha * beta * a * (m * alpha * beta + 2.0 * k) / (a * m * alpha * beta + 2.0 * d * k);
    assert!((value_after(&text, "  r_x  w2 = ") - r_x_stiffness).abs() < 1e-9);
    assert!(text.contains("largest real part +"), "FP2 unstable: {text}");
}

/// `--chunk-size 0` used to become 1 silently (40× slower); zero threads,
/// chunks or repeats are refused at validation, with exit 2, naming the
/// flag, before any output folder is made.
#[test]
fn chunk_size_threads_and_repeats_of_zero_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let fig3d = manifest("fig3d");
    let cases: [(&[&str], &str); 4] = [
        (&["run", "--chunk-size", "0"], "--chunk-size"),
        (&["run", "--threads", "0"], "--threads"),
        (&["plan", "--threads", "0"], "--threads"),
        (&["bench", "--repeats", "0"], "--repeats"),
    ];
    for (args, flag) in cases {
        let mut all: Vec<&str> = args.to_vec();
        if args[0] != "bench" {
            all.insert(1, fig3d.to_str().unwrap());
        }
        if args[0] == "run" {
            all.extend(["--out", out.to_str().unwrap()]);
        }
        let output = idmp(&all);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{all:?}: {stderr}");
        assert!(stderr.contains(flag), "{all:?}: {stderr}");
        assert!(!out.exists(), "{all:?} made the output folder");
    }
}
