//! Tests of the simulation core derived from the equations, Appendix A and
//! invariants (never from recorded output).
#![allow(clippy::needless_range_loop)] // index loops over coordinates read like the equations

use std::path::PathBuf;

use idmp::manifest::{Experiment, load_experiment};
use idmp::runner::run_session;
use idmp::sim::*;
use idmp::stability::*;
use nalgebra::Complex;

fn experiment(name: &str) -> Experiment {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("experiments")
        .join(format!("{name}.json"));
    load_experiment(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn logistic(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// A coupled pair with f = 0 and goals at (0, ±a/2, 0), as in Appendix A.
fn appendix_pair(parameters: Parameters, separation: f64, mass: f64) -> Scenario {
    let kernels = Kernels::default();
    let mut p = AgentSpec::straight(
        [1.0, separation / 2.0 + 3.0, -2.0],
        [0.0, separation / 2.0, 0.0],
        kernels.len(),
    );
    let mut q = AgentSpec::straight(
        [-1.0, -separation / 2.0, 1.0],
        [0.0, -separation / 2.0, 0.0],
        kernels.len(),
    );
    p.mass = mass;
    q.mass = mass;
    Scenario {
        parameters,
        kernels,
        agents: [p, q],
        obstacles: vec![],
        max_learning_trials: 10,
        convergence_window: 5,
    }
}

/// Runs one trial of `scenario` and returns the final state.
fn run_to_end(scenario: &Scenario) -> CoupledState {
    #[derive(Default)]
    struct Last(CoupledState);
    impl SampleObserver for Last {
        fn observe(
            &mut self,
            _: usize,
            trial: usize,
            _: usize,
            _: &CoupledState,
            after: &CoupledState,
            _: &[AgentSignals; 2],
        ) {
            if trial == 0 {
                self.0 = *after;
            }
        }
    }
    let mut last = Last::default();
    run_session(scenario, |_| TrialShift::default(), &mut last);
    last.0
}

fn input_for(parameters: &Parameters, separation: f64, mass: f64) -> StabilityInput {
    StabilityInput {
        alpha: parameters.alpha,
        beta: parameters.beta,
        spring_constant: parameters.spring_constant,
        rest_length: parameters.rest_length,
        goal_separation: separation,
        mass,
    }
}

#[test]
fn appendix_a_coupled_pair_comes_to_rest_at_fp1() {
    for (separation, mass, k) in [
        (30.0, 1.0, 0.95),
        (80.0, 1.0, 0.95),
        (30.0, 2.0, 0.5),
        (50.0, 1.0, 0.95),
    ] {
        let parameters = Parameters {
            spring_constant: k,
            trial_samples: 6000,
            ramp_samples: 1,
            ..Parameters::default()
        };
        let state = run_to_end(&appendix_pair(parameters, separation, mass));
        let (a, b, d) = (parameters.alpha, parameters.beta, parameters.rest_length);
        let fp1 = (separation * mass * a * b + 2.0 * d * k) / (2.0 * mass * a * b + 4.0 * k);
        let [p, q] = state.agents;
        for (value, expected) in [
            (p.position[1], fp1),
            (q.position[1], -fp1),
            (p.position[0], 0.0),
            (q.position[0], 0.0),
            (p.position[2], 0.0),
            (q.position[2], 0.0),
        ] {
            assert!(
                (value - expected).abs() < 1e-9,
                "a = {separation}, m = {mass}: {value} vs {expected}"
            );
        }
        assert!(p.velocity.iter().chain(&q.velocity).all(|v| v.abs() < 1e-9));
        // Where a = d both agents sit on their goals (Appendix A).
        if separation == d {
            assert!((fp1 - separation / 2.0).abs() < 1e-12);
        }
    }
}

#[test]
fn unequal_masses_rest_where_spring_and_dmps_balance() {
    // At rest each agent satisfies αβ(g − y) + F^S/m = 0 (Eqs. 9–10, f = 0).
    // With s = k(d − L) the tension: s = k(d − a)/(1 + k(1/m_P + 1/m_Q)/(αβ)).
    let parameters = Parameters {
        trial_samples: 8000,
        ramp_samples: 1,
        ..Parameters::default()
    };
    let (a, m_p, m_q) = (30.0, 1.0, 3.0);
    let mut scenario = appendix_pair(parameters, a, m_p);
    scenario.agents[1].mass = m_q;
    let state = run_to_end(&scenario);
    let ab = parameters.alpha * parameters.beta;
    let k = parameters.spring_constant;
    let tension = k * (parameters.rest_length - a) / (1.0 + k * (1.0 / m_p + 1.0 / m_q) / ab);
    let expected_p = a / 2.0 + tension / (m_p * ab);
    let expected_q = -a / 2.0 - tension / (m_q * ab);
    assert!((state.agents[0].position[1] - expected_p).abs() < 1e-9);
    assert!((state.agents[1].position[1] - expected_q).abs() < 1e-9);
    assert!(
        (expected_p + expected_q).abs() > 1.0,
        "the lighter agent moves further"
    );
}

#[test]
fn appendix_a_fp2_is_an_unstable_fixed_point() {
    let parameters = Parameters::default();
    let input = input_for(&parameters, 30.0, 1.0);
    let report = StabilityReport::new(input);
    let fp2 = report.fp2.expect("a·m·α·β = 4.2 < 2dk = 95: FP2 exists");
    assert!(fp2 < 0.0, "agents switched around");
    let state = fixed_point_state(fp2);
    assert!(vector_field(&input, &state).iter().all(|v| v.abs() < 1e-12));
    // One step of the simulation from FP2 (past the ramp, r = g, f = 0) moves neither agent.
    let scenario = appendix_pair(
        Parameters {
            ramp_samples: 1,
            trial_samples: 2,
            ..parameters
        },
        30.0,
        1.0,
    );
    let forcing = ForcingTable::new(&scenario.parameters, &scenario.kernels, &scenario.agents);
    let setup = TrialSetup {
        start: [scenario.agents[0].goal, scenario.agents[1].goal],
        goal: [scenario.agents[0].goal, scenario.agents[1].goal],
        learning_rate: [[0.0; 3]; 2],
    };
    let at_fp2 = CoupledState {
        agents: [
            AgentState::at_rest([0.0, fp2, 0.0], [0.0; 3]),
            AgentState::at_rest([0.0, -fp2, 0.0], [0.0; 3]),
        ],
    };
    let (after, _) = coupled_step(&scenario, &forcing, &setup, at_fp2, 1);
    assert!((after.agents[0].position[1] - fp2).abs() < 1e-12);
    assert!((after.agents[1].position[1] + fp2).abs() < 1e-12);
    let growth = numerical_eigenvalues(&input, &state)
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(growth > 1e-3, "largest real part {growth}");
    // FP2 disappears once the goal pull beats the spring: a·m·α·β > 2dk.
    let strong = StabilityReport::new(StabilityInput {
        goal_separation: 2.0 * 95.0 / 0.140625 + 1.0,
        ..input
    });
    assert!(strong.fp2.is_none());
}

#[test]
fn appendix_a_linearisation_matches_corrected_a5() {
    let cases = [
        (0.75, 0.1875, 0.95, 50.0, 30.0, 1.0),
        (0.75, 0.1875, 0.95, 50.0, 80.0, 1.0),
        (3.0, 0.5, 0.4, 40.0, 20.0, 2.0),
        (1.2, 0.3, 2.0, 10.0, 60.0, 0.5),
    ];
    for (alpha, beta, k, d, a, m) in cases {
        let input = StabilityInput {
            alpha,
            beta,
            spring_constant: k,
            rest_length: d,
            goal_separation: a,
            mass: m,
        };
        let report = StabilityReport::new(input);
        let state = fixed_point_state(report.fp1);
        assert!(
            vector_field(&input, &state).iter().all(|v| v.abs() < 1e-10),
            "FP1 is a fixed point"
        );
        let numerical = numerical_eigenvalues(&input, &state);
        let mismatch = eigenvalue_mismatch(&report.eigenvalues(), &numerical);
        // Central differences err by ~1e-10; a double (critically damped) root
        // turns that into ~1e-5, hence the tolerance.
        assert!(mismatch < 1e-4, "{input:?}: mismatch {mismatch}");
        assert!(numerical.iter().all(|l| l.re < 0.0), "FP1 is stable");
        // The printed (A.5) r_x, r_z stiffness, without the factor a, does not match.
        let printed =
            alpha * beta * (m * alpha * beta + 2.0 * k) / (a * m * alpha * beta + 2.0 * d * k);
        let mut wrong = report.eigenvalues();
        let roots = |w2: f64| {
            let disc = Complex::new(alpha * alpha - 4.0 * w2, 0.0).sqrt();
            [
                (Complex::new(-alpha, 0.0) + disc) / 2.0,
                (Complex::new(-alpha, 0.0) - disc) / 2.0,
            ]
        };
        let [r1, r2] = roots(printed);
        wrong[6] = r1;
        wrong[7] = r2;
        assert!(
            eigenvalue_mismatch(&wrong, &numerical) > 1e-2,
            "printed A.5 must not match for a = {a}"
        );
    }
    // docs/model.md §6: the paper's spring mode is −0.375 ± 1.378i per sample.
    let report = StabilityReport::new(input_for(&Parameters::default(), 30.0, 1.0));
    let spring = report.oscillators[4].eigenvalues();
    assert!(
        (spring[0].re + 0.375).abs() < 1e-12 && (spring[0].im.abs() - 1.9f64.sqrt()).abs() < 1e-12
    );
}

#[test]
fn appendix_a_critical_damping_zeroes_the_discriminant() {
    let (alpha, k, m, d) = (4.0, 0.95, 1.3, 50.0);
    for a in [20.0, 50.0, 90.0] {
        let base = StabilityInput {
            alpha,
            beta: alpha / 4.0,
            spring_constant: k,
            rest_length: d,
            goal_separation: a,
            mass: m,
        };
        let report = StabilityReport::new(base);
        // R: α² = 4αβ at β = α/4.
        assert!((alpha * alpha - 4.0 * alpha * report.beta_critical_centre).abs() < 1e-12);
        let at_y = StabilityReport::new(StabilityInput {
            beta: report.beta_critical_y,
            ..base
        });
        let w2 = at_y.oscillators[4].stiffness;
        assert!(
            (alpha * alpha - 4.0 * w2).abs() < 1e-10,
            "r_y critically damped"
        );
        let at_xz = StabilityReport::new(StabilityInput {
            beta: report.beta_critical_xz,
            ..base
        });
        let w2 = at_xz.oscillators[3].stiffness;
        assert!(
            (alpha * alpha - 4.0 * w2).abs() < 1e-10,
            "r_x critically damped at a = {a}"
        );
        if a == d {
            assert!(
                (report.beta_critical_xz - alpha / 4.0).abs() < 1e-12,
                "β_c^xz = α/4 at a = d"
            );
        }
        assert!(report.beta_critical_y < report.beta_critical_xz);
    }
    let paper = StabilityReport::new(input_for(&Parameters::default(), 30.0, 1.0));
    assert!((paper.alpha_minimum - (8.0f64 * 0.95).sqrt()).abs() < 1e-12);
    assert!(
        paper.beta_critical_y < 0.0,
        "α = 0.75 < √(8k/m): no positive β_c^y"
    );
}

#[test]
fn canonical_phase_decays_from_one_to_zero_around_t() {
    let parameters = Parameters::default();
    let xi = canonical_phase(&parameters, parameters.trial_samples);
    let t = parameters.ramp_samples;
    assert_eq!(xi[0], 1.0);
    assert!(xi.windows(2).all(|w| w[1] <= w[0]), "monotone");
    // Euler sums of σ(1 − σ) at integer points track the logistic shifted by half a sample.
    for (n, value) in xi.iter().enumerate() {
        let continuous = logistic(parameters.alpha_xi * (t as f64 - n as f64 + 0.5));
        assert!(
            (value - continuous).abs() < 0.01,
            "n = {n}: {value} vs {continuous}"
        );
    }
    assert!(xi[t - 20] > 0.999_99 && xi[t + 20] < 1e-6);
    assert!(xi.last().unwrap().abs() < 1e-5);
}

#[test]
fn lone_dmp_reaches_its_goal_and_follows_the_quasi_static_path() {
    let parameters = Parameters {
        ramp_samples: 8000,
        trial_samples: 10_000,
        ..Parameters::default()
    };
    let kernels = Kernels::default();
    let ab = parameters.alpha * parameters.beta;
    // Ramp only: mid-ramp the DMP lags r by exactly ṙ/β (steady state of Eq. 1).
    let ramp = AgentSpec::straight([0.0; 3], [400.0, -80.0, 40.0], kernels.len());
    let n = 4000;
    let position = uncoupled_path_position(&parameters, &kernels, &ramp, n);
    for i in 0..3 {
        let rate = (ramp.goal[i] - ramp.start[i]) / parameters.ramp_samples as f64;
        let expected = idmp::sim::equations::goal_ramp(
            ramp.start[i],
            ramp.goal[i],
            idmp::sim::equations::ramp_progress(n, parameters.ramp_samples),
        ) - rate / parameters.beta;
        assert!(
            (position[i] - expected).abs() < 1e-9,
            "{} vs {expected}",
            position[i]
        );
    }
    let end = uncoupled_path_position(
        &parameters,
        &kernels,
        &ramp,
        parameters.trial_samples + 2000,
    );
    assert!((0..3).all(|i| (end[i] - ramp.goal[i]).abs() < 1e-6));
    // A bump: the DMP sits at r + f/(αβ), f from Eq. (5).
    let bump = Bump {
        height: 10.0,
        centre: 0.5,
        width: 0.12,
    };
    let mut agent = AgentSpec::straight([0.0, 25.0, 0.0], [0.0, 25.0, 0.0], kernels.len());
    agent.weights[1] = weights_from_bumps(&parameters, &kernels, &[bump]);
    let forcing = ForcingTable::new(&parameters, &kernels, &[agent.clone(), agent.clone()]);
    for n in (500..7000).step_by(500) {
        let y = uncoupled_path_position(&parameters, &kernels, &agent, n)[1];
        let expected = 25.0 + forcing.values[n][0][1] / ab;
        assert!((y - expected).abs() < 0.05, "n = {n}: {y} vs {expected}");
    }
    // At the bump's centre f/(αβ) is the bump smoothed by the normalised
    // kernels: a Gaussian of width w convolved with one of width σ peaks at
    // h·w/√(w² + σ²).
    let peak = forcing.values[4000][0][1] / ab;
    let smoothed = 10.0 * 0.12 / (0.12f64.powi(2) + 0.1f64.powi(2)).sqrt();
    assert!((peak - smoothed).abs() < 0.05, "{peak} vs {smoothed}");
}

fn trace(experiment: &Experiment) -> (SessionOutcome, Recorder) {
    let mut recorder = Recorder::default();
    let outcome = run_session(
        &experiment.scenario,
        |_| TrialShift::default(),
        &mut recorder,
    );
    (outcome, recorder)
}

#[derive(Default)]
struct Recorder {
    samples: Vec<(CoupledState, [AgentSignals; 2])>,
}

impl SampleObserver for Recorder {
    fn observe(
        &mut self,
        _: usize,
        _: usize,
        _: usize,
        _: &CoupledState,
        after: &CoupledState,
        signals: &[AgentSignals; 2],
    ) {
        self.samples.push((*after, *signals));
    }
}

#[test]
fn fig1_is_mirror_symmetric() {
    let fig1 = experiment("fig1");
    let (outcome, recorder) = trace(&fig1);
    assert_eq!(outcome.stop, StopReason::Converged);
    assert!(!recorder.samples.is_empty());
    for (state, signals) in &recorder.samples {
        let [p, q] = state.agents;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + a.abs());
        assert!(close(p.position[1], -q.position[1]) && close(p.position[0], q.position[0]));
        assert!(close(p.interaction[1], -q.interaction[1]));
        assert!(
            close(p.interaction_weight[1], q.interaction_weight[1]),
            "ρ is equal: u^I = ρF flips with F"
        );
        assert!(close(
            signals[0].displacement[1],
            -signals[1].displacement[1]
        ));
        assert!(close(signals[0].force[1], -signals[1].force[1]));
    }
    assert_eq!(outcome.trials_to_learn[0], outcome.trials_to_learn[1]);
}

#[test]
fn fig1_peak_force_falls_to_the_dead_zone() {
    let fig1 = experiment("fig1");
    let (outcome, _) = trace(&fig1);
    let parameters = fig1.scenario.parameters;
    let dead_zone_force = parameters.alpha * parameters.beta * parameters.displacement_threshold;
    let control = outcome.control().unwrap();
    let last = outcome.final_trial().unwrap();
    for j in 0..2 {
        // Learning stopped, no obstacles (η = 1): the displacement stayed in the dead zone.
        assert!(last.agents[j].max_abs_displacement <= parameters.displacement_threshold);
        // Quasi-statically Δ = F^S/(mαβ), so the peak force is about αβ·Θ_D.
        let peak = last.agents[j].peak_force;
        assert!(
            (peak - dead_zone_force).abs() < 0.15 * dead_zone_force,
            "{peak} vs {dead_zone_force}"
        );
        assert!(
            control.agents[j].peak_force > 5.0 * peak,
            "far below the control trial"
        );
        // Sec. 4.2: forces already much lower in the first learning trial.
        assert!(outcome.trials[1].agents[j].peak_force < 0.7 * control.agents[j].peak_force);
    }
}

#[test]
fn fig2_touches_before_learning_and_not_after() {
    let (outcome, _) = trace(&experiment("fig2"));
    assert_eq!(outcome.stop, StopReason::Converged);
    let control = outcome.control().unwrap();
    let last = outcome.final_trial().unwrap();
    assert!(control.agents.iter().any(|a| a.touch_samples > 0));
    assert!(last.agents.iter().all(|a| a.touch_samples == 0));
}

#[test]
fn fig2_master_slave_slave_still_touches() {
    let (outcome, _) = trace(&experiment("fig2_master_slave"));
    let last = outcome.final_trial().unwrap();
    assert!(
        last.agents[1].touch_samples > 0,
        "Q keeps touching (Fig. 2C)"
    );
    assert_eq!(
        last.agents[0].interaction_weight, [0.0; 3],
        "the master never learns"
    );
    assert_eq!(outcome.trials_to_learn[0], Some(0));
}

#[test]
fn fig3_learns_and_lowers_the_force() {
    let fig3 = experiment("fig3");
    let (outcome, _) = trace(&fig3);
    assert_eq!(outcome.stop, StopReason::Converged);
    let control = outcome.control().unwrap();
    let last = outcome.final_trial().unwrap();
    for j in 0..2 {
        assert!(last.agents[j].peak_force < 0.5 * control.agents[j].peak_force);
        assert_eq!(last.agents[j].touch_samples, 0);
    }
}

#[test]
fn a_diverging_parameter_set_ends_as_diverged() {
    // Semi-implicit Euler is unstable for ω > 2: with k = 5 the spring mode
    // has ω² = αβ + 2k/m ≈ 10.1.
    let mut fig2 = experiment("fig2");
    fig2.scenario.parameters.spring_constant = 5.0;
    let (outcome, _) = trace(&fig2);
    match outcome.stop {
        StopReason::Diverged(d) => {
            assert_eq!(d.trial, 0);
            assert!(d.sample < fig2.scenario.parameters.trial_samples);
        }
        other => panic!("expected divergence, got {other:?}"),
    }
    assert_eq!(outcome.status(0), AgentStatus::Diverged);
    assert!(outcome.final_trial().is_none());
    // Agents on the same point: the spring direction is undefined at sample 0.
    let mut same = experiment("fig1");
    same.scenario.agents[1].start = same.scenario.agents[0].start;
    let (outcome, _) = trace(&same);
    assert_eq!(
        outcome.stop,
        StopReason::Diverged(Divergence {
            trial: 0,
            sample: 0
        })
    );
}

#[test]
fn jitter_shifts_every_trial_and_depends_only_on_seed_and_stream() {
    use idmp::jitter::ShiftGenerator;
    let draw = |seed, stream| {
        let mut g = ShiftGenerator::new(seed, stream, 5.0, 5.0, false);
        (0..50).map(|_| g.next_shift()).collect::<Vec<_>>()
    };
    let a = draw(7, 3);
    assert_eq!(a, draw(7, 3));
    assert_ne!(a, draw(7, 4));
    for s in &a {
        assert_eq!(s.start[0], s.start[1], "shared by both agents");
        assert!(
            s.start
                .iter()
                .chain(&s.goal)
                .flatten()
                .all(|v| v.abs() <= 5.0)
        );
    }
}

/// δ to a shape's surface (docs/model.md §9) against closed forms inside,
/// on faces, edges and corners. The sizes make the answers exact
/// (Pythagorean triples), so they are compared with `==`.
#[test]
fn shape_distances_match_closed_forms() {
    let c = [10.0, -4.0, 2.0];
    let at = |d: [f64; 3]| [c[0] + d[0], c[1] + d[1], c[2] + d[2]];
    let point = Obstacle::point(c);
    assert_eq!(point.distance(at([3.0, 4.0, 0.0])), 5.0);
    let ball = Obstacle::sphere(c, 1.0);
    assert_eq!(ball.distance(at([3.0, 4.0, 0.0])), 4.0);
    assert_eq!(ball.distance(at([0.5, 0.0, 0.0])), 0.0, "inside");
    assert_eq!(ball.distance(at([0.0, 0.0, -1.0])), 0.0, "on the surface");
    let cuboid = Obstacle::cuboid(c, [1.0, 2.0, 3.0]);
    for (d, expected) in [
        ([0.0, 0.0, 0.0], 0.0),    // centre
        ([0.9, -1.9, 2.9], 0.0),   // inside
        ([1.0, 0.0, 0.0], 0.0),    // on a face
        ([4.0, 0.0, 0.0], 3.0),    // off a face
        ([0.0, -6.0, 0.0], 4.0),   // off another face
        ([4.0, 6.0, 0.0], 5.0),    // off an edge: (3, 4, 0)
        ([-4.0, 6.0, 15.0], 13.0), // off a corner: (3, 4, 12)
        ([1.0, 2.0, 3.0], 0.0),    // on a corner
    ] {
        assert_eq!(cuboid.distance(at(d)), expected, "box at {d:?}");
    }
    let cylinder = Obstacle::cylinder(c, 2.0, 3.0);
    for (d, expected) in [
        ([0.0, 0.0, 0.0], 0.0),  // on the axis
        ([1.2, 1.6, -2.0], 0.0), // inside (ρ = 2)
        ([3.0, 4.0, 0.0], 3.0),  // off the side: ρ = 5
        ([0.0, 0.0, 7.0], 4.0),  // off the top
        ([0.0, 1.0, -7.0], 4.0), // off the bottom, inside the radius
        ([5.0, 0.0, 7.0], 5.0),  // off the rim: (3, 4)
        ([0.0, 2.0, 3.0], 0.0),  // on the rim
    ] {
        assert_eq!(cylinder.distance(at(d)), expected, "cylinder at {d:?}");
    }
}

/// Every sample of a session as (trial, sample, before, after).
#[derive(Default)]
struct States(Vec<(usize, usize, CoupledState, CoupledState)>);

impl SampleObserver for States {
    fn observe(
        &mut self,
        _: usize,
        trial: usize,
        sample: usize,
        before: &CoupledState,
        after: &CoupledState,
        _: &[AgentSignals; 2],
    ) {
        self.0.push((trial, sample, *before, *after));
    }
}

/// A rigid agent (docs/model.md §10): the spring does not move it, so its
/// actual path is its planned path in every sample, its ρ stays 0; the
/// stopping rule counts it as converged with 0 trials (Sec. 4.4), the
/// tables as `not_learning` without a count; its partner still feels it.
#[test]
fn a_rigid_agent_follows_its_planned_path_and_never_learns() {
    let mut fig2 = experiment("fig2");
    let scenario = &mut fig2.scenario;
    scenario.agents[0].kind = AgentKind::Rigid;
    scenario.agents[0].learning_rate = [0.0; 3];
    scenario.agents[0].learns = [false; 3];
    let mut states = States::default();
    let outcome = run_session(scenario, |_| TrialShift::default(), &mut states);
    assert!(!states.0.is_empty());
    for (_, _, _, after) in &states.0 {
        let p = after.agents[0];
        assert_eq!(p.position, p.planned_position);
        assert_eq!(p.interaction_weight, [0.0; 3]);
    }
    assert_eq!(outcome.trials_to_learn[0], Some(0));
    assert_eq!(outcome.status(0), AgentStatus::NotLearning);
    assert_eq!(outcome.reported_trials_to_learn(0), None);
    assert!(!outcome.weights_changed(0));
    // Q is pushed: its path leaves its own planned path.
    let q_pushed = states.0.iter().any(|(_, _, _, a)| {
        (a.agents[1].position[1] - a.agents[1].planned_position[1]).abs() > 1e-6
    });
    assert!(q_pushed);
}

/// A replay agent (docs/model.md §10) is, in sample n of every trial, at
/// row min(n, N − 1) of its recording translated so that row 0 sits at the
/// trial's (shifted) start; it holds its last row beyond the recording.
#[test]
fn a_replay_agent_is_where_its_recording_says() {
    let mut fig2 = experiment("fig2");
    let scenario = &mut fig2.scenario;
    let rows: Vec<Vector3> = (0..600)
        .map(|n| {
            let t = n as f64 / 599.0;
            [300.0 * t, 25.0 + 3.0 * (6.0 * t).sin(), -t]
        })
        .collect();
    scenario.agents[0].kind = AgentKind::Replay {
        path: rows.clone().into(),
    };
    scenario.agents[0].start = rows[0];
    scenario.agents[0].goal = rows[0];
    scenario.agents[0].learning_rate = [0.0; 3];
    scenario.agents[0].learns = [false; 3];
    scenario.agents[0].gamma_touch = [0.0; 3];
    scenario.agents[0].gamma_vision = [0.0; 3];
    scenario.max_learning_trials = 6;
    let shift = |trial: usize| TrialShift {
        start: [[trial as f64, -0.5, 0.25], [0.0; 3]],
        goal: [[0.0; 3]; 2],
    };
    let mut states = States::default();
    let outcome = run_session(scenario, shift, &mut states);
    assert_eq!(states.0.len(), outcome.trials.len() * 1000);
    for (trial, n, before, _) in &states.0 {
        let row = rows[(*n).min(rows.len() - 1)];
        let start = shift(*trial).start[0];
        for i in 0..3 {
            let expected = (rows[0][i] + start[i]) + (row[i] - rows[0][i]);
            assert_eq!(
                before.agents[0].position[i], expected,
                "trial {trial}, n {n}"
            );
        }
    }
    assert_eq!(outcome.trials_to_learn[0], Some(0));
}

/// Fig. 4 in simulation (experiments/fig4_human_robot.json): the rigid
/// human leads around the bar without touching it, the robot's peak force
/// falls from the control trial on, and its learning stops after a few
/// trials; the human never learns.
#[test]
fn fig4_the_robot_learns_to_follow_the_human_in_a_few_trials() {
    let fig4 = experiment("fig4_human_robot");
    assert_eq!(fig4.scenario.agents[0].kind, AgentKind::Rigid);
    let outcome = run_session(&fig4.scenario, |_| TrialShift::default(), &mut ());
    assert_eq!(outcome.stop, StopReason::Converged);
    assert_eq!(
        outcome.trials_to_learn[0],
        Some(0),
        "the human never learns"
    );
    let learned = outcome.trials_to_learn[1].expect("the robot converges");
    assert!(
        (1..=5).contains(&learned),
        "robot learned in {learned} trials"
    );
    let force = |t: usize| outcome.trials[t].agents[1].peak_force;
    assert!(force(1) < 0.5 * force(0), "{} vs {}", force(1), force(0));
    for t in 1..=learned {
        assert!(force(t) < force(t - 1), "trial {t}");
    }
    for record in &outcome.trials {
        assert_eq!(
            record.agents[0].touch_samples, 0,
            "the human clears the bar"
        );
    }
}
