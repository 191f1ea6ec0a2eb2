//! Invariance of the one kernel: a session's outcome (and its traces) is
//! identical, with `==`, for every lane width L, every lane position, every
//! thread count and every order of the queue — with mixed trial lengths,
//! mixed obstacle counts and diverging lanes in the same engine.

use std::path::{Path, PathBuf};

use idmp::manifest::load_experiment;
use idmp::run::run_experiment;
use idmp::runner::{LaneWidth, Runner};
use idmp::sim::{AgentSignals, CoupledState, SampleObserver, SessionOutcome, StopReason};
use idmp::sweep::{
    Plan, PlannedSessions, SessionSpec, SweepOptions, load_plan, plan_from_text, run_sweep,
};
use idmp::tables::read_parquet;

fn specs(plan: &Plan) -> Vec<SessionSpec> {
    (0..plan.sessions())
        .map(|i| plan.session(i).unwrap())
        .collect()
}

fn run(specs: &[SessionSpec], seed: u64, runner: Runner) -> Vec<SessionOutcome> {
    runner.run(&PlannedSessions {
        specs,
        master_seed: seed,
    })
}

/// Every width this CPU runs, narrowest first.
fn widths() -> Vec<LaneWidth> {
    let mut widths: Vec<LaneWidth> = [1, 4, 8, 16].map(LaneWidth::at_most).to_vec();
    widths.dedup();
    widths
}

fn assert_identical(actual: &[SessionOutcome], expected: &[SessionOutcome], what: &str) {
    assert_eq!(actual.len(), expected.len(), "{what}");
    for (k, (a, e)) in actual.iter().zip(expected).enumerate() {
        assert!(a == e, "{what}: session {k} differs\n{a:?}\nvs\n{e:?}");
    }
}

/// fig3 with sessions that vary the spring (k = 5 diverges), the trial
/// length and the obstacles (none, or two), with per-trial jitter.
const MIXED: &str = r#"{
  "agents": {
    "P": { "start": [0, 25, 0], "goal": [200, 25, 0], "gamma_touch": [0, 0, 2], "gamma_vision": [0, 0, 2.5],
           "weights": { "x": { "bumps": [{ "height": 15, "centre": 0.5, "width": 0.2 }] } },
           "learning_rate": 0.2, "learns": ["x", "y", "z"] },
    "Q": { "start": [0, -25, 0], "goal": [200, -25, 0], "gamma_touch": [0, -2, 0], "gamma_vision": [0, -2.5, 0],
           "learning_rate": 0.2, "learns": ["x", "y", "z"], "mass": 1.5 }
  },
  "obstacles": [{ "on_planned_path": { "agent": "P", "fraction": 0.12 } }],
  "max_learning_trials": 12,
  "jitter": { "start": 5, "goal": 5 },
  "sweep": {
    "grid": [
      { "parameter": "parameters.spring_constant", "values": [0.95, 5.0] },
      { "parameter": "parameters.trial_samples", "values": [1000, 700] },
      { "parameter": "obstacles", "values": [[], [{ "at": [30, 25, 2] }, { "at": [170, -25, 0] }]] }
    ],
    "replicates": 3,
    "seed": 5
  }
}"#;

fn mixed() -> Plan {
    plan_from_text(Path::new("mixed.json"), MIXED).unwrap()
}

#[test]
fn the_mixed_plan_mixes_what_it_claims() {
    let plan = mixed();
    let outcomes = run(&specs(&plan), plan.seed, Runner::single());
    let diverged = outcomes
        .iter()
        .filter(|o| matches!(o.stop, StopReason::Diverged(_)))
        .count();
    assert!(diverged > 0 && diverged < outcomes.len(), "{diverged}");
    let lengths: std::collections::BTreeSet<usize> = specs(&plan)
        .iter()
        .map(|s| s.experiment.scenario.parameters.trial_samples)
        .collect();
    assert_eq!(lengths.len(), 2);
    let obstacles: std::collections::BTreeSet<usize> = specs(&plan)
        .iter()
        .map(|s| s.experiment.scenario.obstacles.len())
        .collect();
    assert_eq!(obstacles.len(), 2);
}

#[test]
fn every_width_thread_count_and_lane_position_gives_identical_outcomes() {
    let plan = mixed();
    let specs = specs(&plan);
    let expected = run(&specs, plan.seed, Runner::single());
    for width in widths() {
        for threads in [1, 2] {
            let actual = run(&specs, plan.seed, Runner { width, threads });
            assert_identical(&actual, &expected, &format!("{width:?}, {threads} threads"));
        }
        // Rotating the queue puts each session into each lane position.
        for shift in 0..width.lanes() {
            let mut rotated = specs.clone();
            rotated.rotate_left(shift);
            let mut actual = run(&rotated, plan.seed, Runner { width, threads: 1 });
            actual.rotate_right(shift);
            assert_identical(&actual, &expected, &format!("{width:?}, rotated {shift}"));
        }
    }
}

#[test]
fn every_fig3d_session_is_identical_at_every_width() {
    let plan = load_plan(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/fig3d.json"))
        .unwrap();
    let specs = specs(&plan);
    let expected = run(&specs, plan.seed, Runner::single());
    for width in widths().into_iter().skip(1) {
        let actual = run(&specs, plan.seed, Runner { width, threads: 2 });
        assert_identical(&actual, &expected, &format!("{width:?}"));
    }
}

/// Every sample of every session, as the observer saw it.
#[derive(Default)]
struct Samples(
    Vec<(
        usize,
        usize,
        usize,
        CoupledState,
        CoupledState,
        [AgentSignals; 2],
    )>,
);

impl SampleObserver for Samples {
    fn observe(
        &mut self,
        session: usize,
        trial: usize,
        sample: usize,
        before: &CoupledState,
        after: &CoupledState,
        signals: &[AgentSignals; 2],
    ) {
        self.0
            .push((session, trial, sample, *before, *after, *signals));
    }
}

#[test]
fn traces_are_identical_at_every_width_and_observing_changes_no_outcome() {
    let plan = mixed();
    let specs = specs(&plan);
    let source = PlannedSessions {
        specs: &specs,
        master_seed: plan.seed,
    };
    let unobserved = Runner::single().run(&source);
    let mut expected = Samples::default();
    let observed = Runner::single().run_observed(&source, &mut expected);
    assert_identical(&observed, &unobserved, "observed at L = 1");
    expected.0.sort_by_key(|s| (s.0, s.1, s.2));
    for width in widths().into_iter().skip(1) {
        let mut samples = Samples::default();
        let outcomes = Runner { width, threads: 1 }.run_observed(&source, &mut samples);
        assert_identical(&outcomes, &unobserved, &format!("observed at {width:?}"));
        samples.0.sort_by_key(|s| (s.0, s.1, s.2));
        assert_eq!(samples.0.len(), expected.0.len(), "{width:?}");
        assert!(samples.0 == expected.0, "traces differ at {width:?}");
    }
    // A diverged trial is observed up to the sample before its divergence.
    for (k, outcome) in unobserved.iter().enumerate() {
        if let StopReason::Diverged(d) = outcome.stop {
            let last = expected
                .0
                .iter()
                .filter(|s| s.0 == k && s.1 == d.trial)
                .map(|s| s.2)
                .max();
            assert_eq!(last, d.sample.checked_sub(1), "session {k}");
        }
    }
}

// Regression: the committed tables under results/reference/ were written
// before the kernel was unified (scalar reference path for single
// experiments, the old lane path for fig3d); the one kernel reproduces them
// exactly.

fn repository(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn assert_same_table(expected: &Path, actual: &Path) {
    let (e, a) = (
        read_parquet(expected).unwrap(),
        read_parquet(actual).unwrap(),
    );
    assert!(
        e.equals_missing(&a),
        "{} differs from {}",
        actual.display(),
        expected.display()
    );
}

#[test]
fn single_experiment_tables_equal_the_committed_references() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["fig1", "fig2", "fig2_master_slave", "fig3"] {
        let manifest = repository(&format!("experiments/{name}.json"));
        let text = std::fs::read_to_string(&manifest).unwrap();
        let experiment = load_experiment(&manifest).unwrap();
        let out = dir.path().join(name);
        run_experiment(&experiment, &manifest, &text, &out, false).unwrap();
        for table in ["sessions", "trials", "traces"] {
            let file = format!("{table}.parquet");
            assert_same_table(
                &repository(&format!("results/reference/{name}/{file}")),
                &out.join(&file),
            );
        }
    }
}

#[test]
fn fig3d_summary_equals_the_committed_reference() {
    let plan = load_plan(&repository("experiments/fig3d.json")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let options = SweepOptions {
        progress: false,
        ..SweepOptions::default()
    };
    run_sweep(&plan, dir.path(), &options).unwrap();
    assert_same_table(
        &repository("results/reference/fig3d/summary.parquet"),
        &dir.path().join("summary.parquet"),
    );
}
