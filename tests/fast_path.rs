//! The SIMD-lane fast path against the scalar reference path: identical
//! status, trials-to-learn, ρ and forces for every session of fig3d, for
//! every lane count, and for a sweep that diverges and varies trial lengths.

use std::path::{Path, PathBuf};

use idmp::sim::SessionOutcome;
use idmp::sweep::{Plan, load_plan, plan_from_text, run_specs_fast};

fn assert_same(fast: &SessionOutcome, reference: &SessionOutcome, what: &str) {
    assert_eq!(fast.stop, reference.stop, "{what}: stop");
    assert_eq!(
        fast.trials_to_learn, reference.trials_to_learn,
        "{what}: trials to learn"
    );
    assert_eq!(fast.trials.len(), reference.trials.len(), "{what}: trials");
    let close = |a: f64, b: f64| a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
    for (f, r) in fast.trials.iter().zip(&reference.trials) {
        for (a, b) in f.agents.iter().zip(&r.agents) {
            assert_eq!(a.weights_changed, b.weights_changed, "{what}");
            assert_eq!(a.touch_samples, b.touch_samples, "{what}");
            assert!(
                close(a.peak_force, b.peak_force),
                "{what}: {} vs {}",
                a.peak_force,
                b.peak_force
            );
            assert!(
                close(a.max_abs_displacement, b.max_abs_displacement),
                "{what}"
            );
            assert!(
                a.min_obstacle_distance == b.min_obstacle_distance
                    || close(a.min_obstacle_distance, b.min_obstacle_distance)
            );
            for (x, y) in a.interaction_weight.iter().zip(&b.interaction_weight) {
                assert!(close(*x, *y), "{what}: ρ {x} vs {y}");
            }
        }
    }
}

fn check_plan(plan: &Plan, lanes: &[usize]) {
    let specs: Vec<_> = (0..plan.sessions())
        .map(|i| plan.session(i).unwrap())
        .collect();
    let reference: Vec<SessionOutcome> = specs.iter().map(|s| s.run(plan.seed)).collect();
    for &lane_count in lanes {
        let fast = run_specs_fast(&specs, plan.seed, lane_count);
        assert_eq!(fast.len(), reference.len());
        for (k, (f, r)) in fast.iter().zip(&reference).enumerate() {
            assert_same(f, r, &format!("session {k}, {lane_count} lanes"));
        }
    }
}

#[test]
fn every_fig3d_session_matches_the_reference() {
    let plan = load_plan(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("experiments/fig3d.json"))
        .unwrap();
    check_plan(&plan, &[idmp::sim::lanes::lane_count()]);
}

#[test]
fn every_lane_count_diverging_sessions_and_mixed_trial_lengths_match() {
    let manifest = r#"{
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
    let plan = plan_from_text(Path::new("mixed.json"), manifest).unwrap();
    check_plan(&plan, &[1, 4, 8, 16]);
}
