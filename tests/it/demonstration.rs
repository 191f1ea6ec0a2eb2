//! Weights from a demonstration (docs/model.md, "Weights from a
//! demonstration"): the fit recovers known weights, improves with more
//! kernels, resamples time stamps by linear interpolation, refuses bad files
//! naming file and line, and feeds run folders end to end. Expected values
//! come from the equations, never from the program's output.
use super::common::{repo, run as idmp};
use idmp::demonstration::read_demonstration;
use idmp::manifest::load_experiment;
use idmp::sim::fit::{fit_demonstration, fit_kernels, lone_path};
use idmp::sim::{Bump, Kernels, Parameters, Vector3, weights_from_bumps};
use idmp::tables::read_parquet;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Runs `idmp run manifest --out out` (it must succeed) and returns the
/// omega column of the folder's weights.parquet.
fn run_and_read_omega(manifest: &Path, out: &Path) -> Vec<f64> {
    let output = idmp(&[
        "run",
        manifest.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let weights = read_parquet(&out.join("weights.parquet")).unwrap();
    weights
        .column("omega")
        .unwrap()
        .f64()
        .unwrap()
        .into_no_null_iter()
        .collect()
}

/// The shipped demonstration `experiments/demos/reach.csv`, as its README
/// gives it: τ = min(n/800, 1), n = 0..999 (5 ms rows);
/// x = 200·(10τ³ − 15τ⁴ + 6τ⁵), y = 25 + 4·sin(2πτ), z = 12·sin²(πτ).
fn reach_csv() -> String {
    let mut text = String::from("x,y,z\n");
    for n in 0..1000 {
        let tau = (n as f64 / 800.0).min(1.0);
        let x = 200.0 * (10.0 * tau.powi(3) - 15.0 * tau.powi(4) + 6.0 * tau.powi(5));
        let y = 25.0 + 4.0 * (2.0 * PI * tau).sin();
        let z = 12.0 * (PI * tau).sin().powi(2);
        text.push_str(&format!("{x:.6},{y:.6},{z:.6}\n"));
    }
    text
}

/// The shipped file is what its generator writes (IDMP_WRITE_DEMOS=1
/// rewrites it).
#[test]
fn shipped_demonstration_matches_its_generator() {
    let path = repo("experiments/demos/reach.csv");
    if std::env::var("IDMP_WRITE_DEMOS").is_ok_and(|v| v == "1") {
        std::fs::write(&path, reach_csv()).unwrap();
    }
    assert_eq!(std::fs::read_to_string(&path).unwrap(), reach_csv());
    let experiment = load_experiment(&repo("experiments/demo_fit.json")).unwrap();
    assert_eq!(experiment.fits.len(), 1);
    assert_eq!(experiment.fits[0].agent, "P");
}

#[test]
fn round_trip_recovers_known_weights() {
    let parameters = Parameters::default();
    let kernels = Kernels::default();
    let bump = |h, c, w| Bump {
        height: h,
        centre: c,
        width: w,
    };
    let known: [Vec<f64>; 3] = [
        weights_from_bumps(&parameters, &kernels, &[bump(15.0, 0.5, 0.2)]),
        vec![0.4, -1.3, 2.2, 0.0, -0.7, 1.9, -2.5, 0.3, 1.1, -0.2],
        weights_from_bumps(&parameters, &kernels, &[bump(-12.0, 0.6, 0.12)]),
    ];
    let (start, goal) = ([0.0, 25.0, 0.0], [200.0, 20.0, 5.0]);
    let path = lone_path(&parameters, &kernels, start, goal, &known, 1000);
    let fit = fit_demonstration(&parameters, &kernels, &path, start, goal, 0.0).unwrap();
    for (i, c) in fit.coordinates.iter().enumerate() {
        for (w, w0) in c.weights.iter().zip(&known[i]) {
            assert!((w - w0).abs() < 1e-12, "coordinate {i}: {w} vs {w0}");
        }
        assert!(c.max < 1e-8, "coordinate {i}: max error {}", c.max);
        assert_eq!(c.samples, 1000);
    }
    // Fitted with g = the last row, the lone DMP's ~1e-7 cm shortfall (ξ
    // ends near −2e-7, not 0) shows: close, but no longer to rounding.
    let last = path[path.len() - 1];
    let near = fit_demonstration(&parameters, &kernels, &path, start, last, 0.0).unwrap();
    let error = near.coordinates[0]
        .weights
        .iter()
        .zip(&known[0])
        .map(|(w, w0)| (w - w0).abs())
        .fold(0.0, f64::max);
    assert!(error > 1e-12 && error < 1e-6, "{error}");
    // Fitted with the wrong goal, the weights are not recovered.
    let shifted = [goal[0] + 1.0, goal[1], goal[2]];
    let wrong = fit_demonstration(&parameters, &kernels, &path, start, shifted, 0.0).unwrap();
    let worst = wrong.coordinates[0]
        .weights
        .iter()
        .zip(&known[0])
        .map(|(w, w0)| (w - w0).abs())
        .fold(0.0, f64::max);
    assert!(
        worst > 1e-3,
        "a wrong goal still gave the weights ({worst})"
    );
}

/// A path the DMP cannot represent exactly: the RMS error falls as kernels
/// (of width 1/count) are added.
#[test]
fn fit_error_falls_with_more_kernels() {
    let parameters = Parameters::default();
    let rows: Vec<Vector3> = (0..1000)
        .map(|n| {
            let tau = (n as f64 / 800.0).min(1.0);
            let y = 30.0 * tau + 10.0 * (3.0 * PI * tau).sin() + 4.0 * (7.0 * PI * tau).sin();
            [y, -y / 2.0, 3.0 * (5.0 * PI * tau).sin()]
        })
        .collect();
    let (start, goal) = (rows[0], rows[999]);
    let mut previous = [f64::INFINITY; 3];
    let mut first = [0.0; 3];
    for count in [5, 10, 20, 40] {
        let kernels = fit_kernels(count, None);
        assert_eq!(kernels.widths[0], 1.0 / count as f64);
        let fit = fit_demonstration(&parameters, &kernels, &rows, start, goal, 0.0).unwrap();
        for i in 0..3 {
            let rms = fit.coordinates[i].rms;
            assert!(
                rms < previous[i],
                "{count} kernels, coordinate {i}: rms {rms} did not fall below {}",
                previous[i]
            );
            if count == 5 {
                first[i] = rms;
            }
            previous[i] = rms;
        }
    }
    for i in 0..3 {
        assert!(
            previous[i] < 0.2 * first[i],
            "coordinate {i}: {previous:?} vs {first:?}"
        );
    }
}

#[test]
fn time_stamps_are_resampled_by_linear_interpolation() {
    let dir = tempfile::tempdir().unwrap();
    let stamps: Vec<f64> = (0..300)
        .map(|k| 0.3 + 0.0073 * k as f64 + 0.001 * (k as f64).sin())
        .collect();
    let value = |t: f64| [10.0 * t * t, (3.0 * t).sin(), -2.0 * t + 1.0];
    let mut text = String::from("time_s,z,x,y\n");
    for &t in &stamps {
        let v = value(t);
        text.push_str(&format!("{t},{},{},{}\n", v[2], v[0], v[1]));
    }
    let path = dir.path().join("stamped.csv");
    std::fs::write(&path, text).unwrap();
    let demo = read_demonstration(&path).unwrap();
    assert!(demo.resampled);
    // Independently: every grid point t0 + n·0.005 ≤ the last stamp,
    // interpolated on the bracketing pair of stamps.
    let (t0, last) = (stamps[0], stamps[stamps.len() - 1]);
    let mut expected = Vec::new();
    let mut n = 0;
    while t0 + n as f64 * 0.005 <= last {
        let t = t0 + n as f64 * 0.005;
        let k = (0..stamps.len() - 1)
            .rev()
            .find(|&k| stamps[k] <= t)
            .unwrap();
        let u = (t - stamps[k]) / (stamps[k + 1] - stamps[k]);
        let (a, b) = (value(stamps[k]), value(stamps[k + 1]));
        expected.push([0, 1, 2].map(|i| a[i] + u * (b[i] - a[i])));
        n += 1;
    }
    assert_eq!(demo.rows.len(), expected.len());
    assert!(expected.len() > 400);
    for (got, want) in demo.rows.iter().zip(&expected) {
        for i in 0..3 {
            assert!((got[i] - want[i]).abs() < 1e-9, "{got:?} vs {want:?}");
        }
    }
    // The same recording as parquet reads the same.
    let column = |name: &str, i: Option<usize>| {
        let values: Vec<f64> = stamps
            .iter()
            .map(|&t| i.map_or(t, |i| value(t)[i]))
            .collect();
        polars::prelude::Column::new(name.into(), values)
    };
    let mut frame = polars::prelude::DataFrame::new(
        stamps.len(),
        vec![
            column("x", Some(0)),
            column("y", Some(1)),
            column("z", Some(2)),
            column("time_s", None),
        ],
    )
    .unwrap();
    let parquet = dir.path().join("stamped.parquet");
    idmp::tables::write_parquet(&parquet, &mut frame, &[]).unwrap();
    let from_parquet = read_demonstration(&parquet).unwrap();
    assert_eq!(from_parquet.rows, demo.rows);
    let mut frame = frame.drop("time_s").unwrap();
    frame.rename("z", "w".into()).unwrap();
    idmp::tables::write_parquet(&parquet, &mut frame, &[]).unwrap();
    let refused = read_demonstration(&parquet).unwrap_err();
    assert_eq!(refused.line, Some(1));
    assert!(refused.reason.contains("columns"), "{refused}");
    // Without time_s the rows are taken as they are.
    let plain = dir.path().join("plain.csv");
    std::fs::write(&plain, "y,x,z\n1,2,3\n4.5,-5,6e1\n").unwrap();
    let demo = read_demonstration(&plain).unwrap();
    assert!(!demo.resampled);
    assert_eq!(demo.rows, vec![[2.0, 1.0, 3.0], [-5.0, 4.5, 60.0]]);
}

fn rows_csv(header: &str, count: usize) -> String {
    let mut text = format!("{header}\n");
    for n in 0..count {
        text.push_str(&format!("{n},{},0\n", n as f64 * 0.5));
    }
    text
}

fn assert_refused(path: &Path, line: Option<usize>, reason: &str) {
    let output = idmp(&["fit", path.to_str().unwrap(), "--out", "/nonexistent/never"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(
        output.status.code(),
        Some(2),
        "{}: {stderr}",
        path.display()
    );
    assert!(stderr.contains(path.to_str().unwrap()), "{stderr}");
    if let Some(line) = line {
        assert!(stderr.contains(&format!("line {line}:")), "{stderr}");
    }
    assert!(stderr.contains(reason), "wanted {reason:?} in {stderr}");
}

#[test]
fn bad_demonstrations_exit_2_naming_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    assert_refused(&dir.path().join("missing.csv"), None, "cannot read");
    assert_refused(&write("empty.csv", ""), Some(1), "empty");
    assert_refused(&write("header.csv", "x,y,z\n"), Some(1), "no data rows");
    assert_refused(
        &write("columns.csv", &rows_csv("x,y,w", 900)),
        Some(1),
        "columns",
    );
    let mut text = rows_csv("x,y,z", 900);
    text = text.replacen("2,1,0\n", "2,abc,0\n", 1);
    assert_refused(&write("word.csv", &text), Some(4), "not a number");
    let text = rows_csv("x,y,z", 900).replacen("3,1.5,0\n", "3,NaN,0\n", 1);
    assert_refused(&write("nan.csv", &text), Some(5), "finite");
    let text = rows_csv("x,y,z", 900).replacen("4,2,0\n", "4,2,inf\n", 1);
    assert_refused(&write("inf.csv", &text), Some(6), "finite");
    let text = rows_csv("x,y,z", 900).replacen("5,2.5,0\n", "5,2.5\n", 1);
    assert_refused(&write("fields.csv", &text), Some(7), "fields");
    let mut stamped = String::from("x,y,z,time_s\n");
    for n in 0..900 {
        let t = if n == 6 { 0.0 } else { n as f64 * 0.005 };
        stamped.push_str(&format!("{n},0,0,{t}\n"));
    }
    assert_refused(&write("time.csv", &stamped), Some(8), "does not increase");
    // T + 2 = 802 rows are needed; 801 data rows end on line 802.
    assert_refused(
        &write("short.csv", &rows_csv("x,y,z", 801)),
        Some(802),
        "T + 2",
    );
    let output = idmp(&[
        "fit",
        write("ok.csv", &rows_csv("x,y,z", 802)).to_str().unwrap(),
        "--out",
        dir.path().join("ok").to_str().unwrap(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    for file in ["weights.parquet", "fits.parquet", "fit.png"] {
        assert!(dir.path().join("ok").join(file).exists(), "{file}");
    }
}

fn demo_manifest(dir: &Path, agent_p: &str, sweep: &str) -> PathBuf {
    let path = dir.join("manifest.json");
    let text = format!(
        r#"{{
  "name": "demo",
  "agents": {{
    "P": {agent_p},
    "Q": {{ "start": [0, -25, 0], "goal": [200, -25, 0], "learning_rate": 0.2, "learns": ["y", "z"] }}
  }},
  "max_learning_trials": 20{sweep}
}}"#
    );
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_manifest_with_a_demonstration_runs_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("demos")).unwrap();
    std::fs::write(dir.path().join("demos/p.csv"), reach_csv()).unwrap();
    let p = r#"{ "demonstration": { "file": "demos/p.csv" } }"#;
    let manifest = demo_manifest(dir.path(), p, "");
    let experiment = load_experiment(&manifest).unwrap();
    let fit = &experiment.fits[0].fit;
    assert_eq!(experiment.scenario.agents[0].start, [0.0, 25.0, 0.0]);
    assert_eq!(experiment.scenario.agents[0].weights, fit.weights());
    let out = dir.path().join("run");
    let omega = run_and_read_omega(&manifest, &out);
    let expected: Vec<f64> = fit
        .coordinates
        .iter()
        .flat_map(|c| c.weights.clone())
        .collect();
    assert_eq!(omega, expected);
    let fits = read_parquet(&out.join("fits.parquet")).unwrap();
    let rms: Vec<f64> = fits
        .column("rms_cm")
        .unwrap()
        .f64()
        .unwrap()
        .into_no_null_iter()
        .collect();
    assert_eq!(
        rms,
        fit.coordinates.iter().map(|c| c.rms).collect::<Vec<_>>()
    );

    // Both weights and a demonstration: exit 2 naming the field.
    let both = r#"{ "demonstration": { "file": "demos/p.csv" }, "weights": { "y": { "values": [0,0,0,0,0,0,0,0,0,0] } } }"#;
    let manifest = demo_manifest(dir.path(), both, "");
    let output = idmp(&["plan", manifest.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("agents.P.weights"));

    // A sweep reads the file at plan time, relative to the manifest's folder.
    let sweep = r#", "sweep": { "grid": [ { "parameter": "agents.Q.learning_rate", "values": [0.1, 0.2] } ] }"#;
    let missing = r#"{ "demonstration": { "file": "demos/missing.csv" } }"#;
    let manifest = demo_manifest(dir.path(), missing, sweep);
    let out = dir.path().join("sweep-missing");
    let output = idmp(&[
        "run",
        manifest.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("agents.P.demonstration.file") && stderr.contains("missing.csv"));
    assert!(!out.join("sessions.parquet").exists());
    let manifest = demo_manifest(dir.path(), p, sweep);
    let out = dir.path().join("sweep");
    let omega = run_and_read_omega(&manifest, &out);
    assert_eq!(omega, expected);
}

/// A replay agent may take its recording from a demonstration file: in
/// sample n it is at the file's row min(n, N − 1), translated to its start.
#[test]
fn a_replay_agent_replays_its_demonstration_file() {
    use idmp::runner::run_session;
    use idmp::sim::{AgentSignals, CoupledState, SampleObserver, TrialShift};
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("demos")).unwrap();
    std::fs::copy(
        repo("experiments/demos/reach.csv"),
        dir.path().join("demos/reach.csv"),
    )
    .unwrap();
    let manifest = dir.path().join("replay.json");
    std::fs::write(
        &manifest,
        r#"{ "agents": {
            "P": { "kind": "replay", "start": [0, 30, 0], "demonstration": { "file": "demos/reach.csv" } },
            "Q": { "start": [0, -20, 0], "goal": [200, -20, 0], "learning_rate": 0.2, "learns": ["y"] } },
            "max_learning_trials": 6 }"#,
    )
    .unwrap();
    let experiment = idmp::manifest::load_experiment(&manifest).unwrap();
    let rows: Vec<[f64; 3]> = std::fs::read_to_string(repo("experiments/demos/reach.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    struct Positions(Vec<(usize, [f64; 3])>);
    impl SampleObserver for Positions {
        fn observe(
            &mut self,
            _: usize,
            _: usize,
            n: usize,
            before: &CoupledState,
            _: &CoupledState,
            _: &[AgentSignals; 2],
        ) {
            self.0.push((n, before.agents[0].position));
        }
    }
    let mut seen = Positions(Vec::new());
    run_session(&experiment.scenario, |_| TrialShift::default(), &mut seen);
    assert!(!seen.0.is_empty());
    let start = [0.0, 30.0, 0.0];
    for (n, position) in seen.0 {
        let row = rows[n.min(rows.len() - 1)];
        for i in 0..3 {
            assert_eq!(position[i], start[i] + (row[i] - rows[0][i]), "sample {n}");
        }
    }
}

/// The shipped Fig. 5 demonstrations `experiments/demos/fig5_{p,q}.csv`, as
/// their README gives them: τ = min(n/800, 1), n = 0..999;
/// x = 200·sin²(πτ), y = y0 + 20·sin(2πτ), z = 6·sin²(πτ), y0 = ±25.
fn fig5_csv(y0: f64) -> String {
    let mut text = String::from("x,y,z\n");
    for n in 0..1000 {
        let tau = (n as f64 / 800.0).min(1.0);
        let x = 200.0 * (PI * tau).sin().powi(2);
        let y = y0 + 20.0 * (2.0 * PI * tau).sin();
        let z = 6.0 * (PI * tau).sin().powi(2);
        text.push_str(&format!("{x:.6},{y:.6},{z:.6}\n"));
    }
    text
}

#[test]
fn shipped_fig5_demonstrations_match_their_generator() {
    for (name, y0) in [("fig5_p", 25.0), ("fig5_q", -25.0)] {
        let path = repo(&format!("experiments/demos/{name}.csv"));
        if std::env::var("IDMP_WRITE_DEMOS").is_ok_and(|v| v == "1") {
            std::fs::write(&path, fig5_csv(y0)).unwrap();
        }
        let shipped = std::fs::read_to_string(&path).unwrap();
        // Python wrote them with the same formula; compare the numbers.
        for (a, b) in shipped.lines().zip(fig5_csv(y0).lines()).skip(1) {
            let parse =
                |l: &str| -> Vec<f64> { l.split(',').map(|v| v.parse().unwrap()).collect() };
            for (x, y) in parse(a).iter().zip(parse(b)) {
                assert!((x - y).abs() <= 1e-6, "{name}: {a} vs {b}");
            }
        }
    }
}

/// Fig. 5 in simulation (experiments/fig5_robot_robot.json): closed paths
/// fitted from the shipped demonstrations; alone (no spring) each robot's
/// avoidance clears its obstacle; coupled, both touch before learning and
/// not after, the peak force falls and both converge.
#[test]
fn fig5_the_pair_hits_the_obstacles_before_learning_and_not_after() {
    use idmp::runner::run_session;
    use idmp::sim::TrialShift;
    let fig5 = load_experiment(&repo("experiments/fig5_robot_robot.json")).unwrap();
    assert_eq!(fig5.fits.len(), 2);
    for agent in &fig5.scenario.agents {
        assert_eq!(agent.start, agent.goal, "closed paths");
    }
    let mut alone = fig5.scenario.clone();
    alone.parameters.spring_constant = 1e-12;
    let uncoupled = run_session(&alone, |_| TrialShift::default(), &mut ());
    for record in &uncoupled.trials {
        assert_eq!(
            record.agents.map(|a| a.touch_samples),
            [0, 0],
            "alone, trial {}",
            record.trial
        );
    }
    let outcome = run_session(&fig5.scenario, |_| TrialShift::default(), &mut ());
    let control = outcome.control().unwrap();
    let last = outcome.final_trial().unwrap();
    for j in 0..2 {
        assert!(
            control.agents[j].touch_samples > 0,
            "agent {j} touches before learning"
        );
        assert_eq!(
            last.agents[j].touch_samples, 0,
            "agent {j} touches after learning"
        );
        assert!(outcome.trials_to_learn[j].is_some(), "agent {j} converges");
    }
    assert!(last.agents[0].peak_force < 0.5 * control.agents[0].peak_force);
}

/// A run folder whose manifest fits a demonstration carries the recorded
/// rows in demonstrations.parquet, exactly as the file holds them.
#[test]
fn run_folders_carry_the_demonstration_rows() {
    let manifest = repo("experiments/demo_fit.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let experiment = load_experiment(&manifest).unwrap();
    let dir = tempfile::tempdir().unwrap();
    idmp::run::run_experiment(&experiment, &manifest, &text, dir.path(), false).unwrap();
    let frame = read_parquet(&dir.path().join("demonstrations.parquet")).unwrap();
    let csv = read_demonstration(&repo("experiments/demos/reach.csv")).unwrap();
    assert_eq!(frame.height(), csv.rows.len());
    for (i, name) in ["x", "y", "z"].into_iter().enumerate() {
        let column: Vec<f64> = frame
            .column(name)
            .unwrap()
            .f64()
            .unwrap()
            .into_no_null_iter()
            .collect();
        for (value, row) in column.iter().zip(&csv.rows) {
            assert_eq!(*value, row[i]);
        }
    }
}

/// `"replay": { "file": … }` plays a recording back; the run folder's
/// sessions.parquet says which kind each agent was.
#[test]
fn a_replay_file_runs_end_to_end_and_sessions_name_the_kinds() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        repo("experiments/demos/reach.csv"),
        dir.path().join("human.csv"),
    )
    .unwrap();
    let manifest = dir.path().join("replay.json");
    let text = r#"{ "agents": {
        "P": { "kind": "replay", "replay": { "file": "human.csv" } },
        "Q": { "start": [0, -25, 0], "goal": [200, -25, 0], "learning_rate": 0.04, "learns": ["y"] } },
        "traces": false }"#;
    std::fs::write(&manifest, text).unwrap();
    let experiment = load_experiment(&manifest).unwrap();
    let rows = read_demonstration(&dir.path().join("human.csv"))
        .unwrap()
        .rows;
    assert_eq!(experiment.scenario.agents[0].start, rows[0]);
    let out = dir.path().join("out");
    idmp::run::run_experiment(&experiment, &manifest, text, &out, false).unwrap();
    let sessions = read_parquet(&out.join("sessions.parquet")).unwrap();
    let kinds: Vec<Option<&str>> = sessions
        .column("kind")
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .collect();
    assert_eq!(kinds, [Some("replay"), Some("dmp")]);
    // A replay file on a DMP agent is refused, naming the field.
    std::fs::write(&manifest, text.replace(r#""kind": "replay", "#, "")).unwrap();
    let error = load_experiment(&manifest).unwrap_err();
    assert_eq!(error.field, "agents.P.replay.file", "{error}");
}
