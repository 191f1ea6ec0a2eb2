//! Trials and learning sessions (paper Sec. 4.4, SPEC.md §4): a control
//! trial, learning trials, the convergence criterion and the stop reason.

use super::dmp::ForcingTable;
use super::params::{DIMENSIONS, Scenario, Vector3};
use super::step::{AgentSignals, AgentState, CoupledState, TrialContext, coupled_step};

/// Shifts of start and goal applied to one trial, per agent (cm). The core
/// draws nothing: the caller supplies them (SPEC.md §5 fig3d jitter).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrialShift {
    /// Added to each agent's start s.
    pub start: [Vector3; 2],
    /// Added to each agent's goal g.
    pub goal: [Vector3; 2],
}

/// Per-trial figures of one agent, taken at steps 2–3 of each sample
/// (before integration, SPEC.md §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentTrialSummary {
    /// Some ρ update of Eq. (18) in this trial was nonzero.
    pub weights_changed: bool,
    /// Largest Euclidean norm of F^S (Eq. 8) over the samples, N.
    pub peak_force: f64,
    /// Number of samples with A_T = 1 (Eq. 12).
    pub touch_samples: u32,
    /// Smallest δ over the samples, cm (∞ without obstacles).
    pub min_obstacle_distance: f64,
    /// Largest |y_i − y_p,i| over samples and coordinates (raw Δ, before the
    /// dead zone and η), cm.
    pub max_abs_displacement: f64,
    /// ρ after the trial.
    pub interaction_weight: Vector3,
}

/// One finished trial.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialRecord {
    /// 0 is the control trial; 1, 2, … learn.
    pub trial: usize,
    /// P and Q.
    pub agents: [AgentTrialSummary; 2],
}

/// Where a trial's state first went non-finite.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Divergence {
    /// Trial index (0 = control).
    pub trial: usize,
    /// Sample index within the trial.
    pub sample: usize,
}

/// Receives every sample of every trial (for traces). `before` holds the
/// positions the sensors saw; `after` the filters and ρ after the update.
pub trait SampleObserver {
    /// Called once per sample, after the step.
    fn observe(
        &mut self,
        trial: usize,
        sample: usize,
        before: &CoupledState,
        after: &CoupledState,
        signals: &[AgentSignals; 2],
    );
}

/// Observes nothing.
impl SampleObserver for () {
    fn observe(
        &mut self,
        _: usize,
        _: usize,
        _: &CoupledState,
        _: &CoupledState,
        _: &[AgentSignals; 2],
    ) {
    }
}

/// Runs one trial of `scenario.parameters.trial_samples` samples from rest
/// at the shifted starts, with ρ starting at `interaction_weight`. `learning`
/// false is the control trial (μ = 0). Stops at the first sample whose
/// state is not finite. Cost: O(samples · obstacles).
pub fn run_trial(
    scenario: &Scenario,
    forcing: &ForcingTable,
    interaction_weight: [Vector3; 2],
    shift: &TrialShift,
    trial: usize,
    learning: bool,
    observer: &mut impl SampleObserver,
) -> Result<TrialRecord, Divergence> {
    let shifted =
        |base: Vector3, by: Vector3| -> Vector3 { std::array::from_fn(|i| base[i] + by[i]) };
    let start = [0, 1].map(|j| shifted(scenario.agents[j].start, shift.start[j]));
    let goal = [0, 1].map(|j| shifted(scenario.agents[j].goal, shift.goal[j]));
    let learning_rate = [0, 1].map(|j| {
        if learning {
            scenario.agents[j].learning_rate
        } else {
            [0.0; DIMENSIONS]
        }
    });
    let context = TrialContext {
        parameters: &scenario.parameters,
        agents: &scenario.agents,
        obstacles: &scenario.obstacles,
        forcing,
        learning_rate,
        start,
        goal,
    };
    let mut state = CoupledState {
        agents: [0, 1].map(|j| AgentState::at_rest(start[j], interaction_weight[j])),
    };
    let mut summary = [AgentTrialSummary {
        weights_changed: false,
        peak_force: 0.0,
        touch_samples: 0,
        min_obstacle_distance: f64::INFINITY,
        max_abs_displacement: 0.0,
        interaction_weight: [0.0; DIMENSIONS],
    }; 2];
    for sample in 0..scenario.parameters.trial_samples {
        let (next, signals) = coupled_step(state, &context, sample);
        if !(next.agents[0].is_finite() && next.agents[1].is_finite()) {
            return Err(Divergence { trial, sample });
        }
        observer.observe(trial, sample, &state, &next, &signals);
        for (out, s) in summary.iter_mut().zip(&signals) {
            let force = s.spring_force.iter().map(|v| v * v).sum::<f64>().sqrt();
            out.peak_force = out.peak_force.max(force);
            out.touch_samples += u32::from(s.touch);
            out.min_obstacle_distance = out.min_obstacle_distance.min(s.obstacle_distance);
            let displacement = s
                .raw_displacement
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            out.max_abs_displacement = out.max_abs_displacement.max(displacement);
            out.weights_changed |= s.weights_changed;
        }
        state = next;
    }
    for (out, agent) in summary.iter_mut().zip(&state.agents) {
        out.interaction_weight = agent.interaction_weight;
    }
    Ok(TrialRecord {
        trial,
        agents: summary,
    })
}

/// Why a session stopped (an outcome, not an error).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// Both agents met the convergence criterion.
    Converged,
    /// The cap on learning trials was reached first.
    MaxTrials,
    /// The state went non-finite.
    Diverged(Divergence),
}

/// The convergence criterion of Sec. 4.4 for one agent (SPEC.md §4): it has
/// converged once `window` consecutive learning trials leave its weights
/// unchanged; trials-to-learn is the last learning trial before that run in
/// which they changed (0 if never). Once set, the count is fixed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConvergenceTracker {
    window: usize,
    unchanged_run: usize,
    last_changed: usize,
    trials_to_learn: Option<usize>,
}

impl ConvergenceTracker {
    /// A tracker needing `window` unchanged trials in a row.
    pub fn new(window: usize) -> Self {
        Self {
            window,
            unchanged_run: 0,
            last_changed: 0,
            trials_to_learn: None,
        }
    }

    /// Records learning trial `trial` (≥ 1); the control trial is never passed in.
    pub fn record(&mut self, trial: usize, weights_changed: bool) {
        if self.trials_to_learn.is_some() {
            return;
        }
        if weights_changed {
            self.last_changed = trial;
            self.unchanged_run = 0;
        } else {
            self.unchanged_run += 1;
            if self.unchanged_run >= self.window {
                self.trials_to_learn = Some(self.last_changed);
            }
        }
    }

    /// Trials-to-learn, once converged.
    pub fn trials_to_learn(&self) -> Option<usize> {
        self.trials_to_learn
    }
}

/// Final status of one agent in a session.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AgentStatus {
    /// Met the convergence criterion.
    Converged,
    /// Did not converge within the trial cap.
    NotConverged,
    /// The session diverged.
    Diverged,
}

impl AgentStatus {
    /// The name written to tables: "converged", "not_converged", "diverged".
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Converged => "converged",
            Self::NotConverged => "not_converged",
            Self::Diverged => "diverged",
        }
    }
}

/// Result of one learning session.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionOutcome {
    /// Why it stopped.
    pub stop: StopReason,
    /// Every completed trial, the control trial first.
    pub trials: Vec<TrialRecord>,
    /// Trials-to-learn per agent (None unless converged).
    pub trials_to_learn: [Option<usize>; 2],
}

impl SessionOutcome {
    /// Number of learning trials completed (the control trial not counted).
    pub fn learning_trials_run(&self) -> usize {
        self.trials.len().saturating_sub(1)
    }

    /// Status of agent `j`.
    pub fn status(&self, j: usize) -> AgentStatus {
        match (self.stop, self.trials_to_learn[j]) {
            (StopReason::Diverged(_), _) => AgentStatus::Diverged,
            (_, Some(_)) => AgentStatus::Converged,
            (_, None) => AgentStatus::NotConverged,
        }
    }

    /// The control trial, if it completed.
    pub fn control(&self) -> Option<&TrialRecord> {
        self.trials.first()
    }

    /// The last completed trial, unless the session diverged.
    pub fn final_trial(&self) -> Option<&TrialRecord> {
        match self.stop {
            StopReason::Diverged(_) => None,
            _ => self.trials.last(),
        }
    }
}

/// Runs a learning session (SPEC.md §4): control trial 0, then learning
/// trials until both agents have converged or `max_learning_trials` is
/// reached. `shift_for(trial)` is called once before every trial, the
/// control trial too. ρ starts at 0 and carries over between trials.
/// Cost: O(trials · samples · obstacles) time, O(trials) memory.
pub fn run_session(
    scenario: &Scenario,
    mut shift_for: impl FnMut(usize) -> TrialShift,
    observer: &mut impl SampleObserver,
) -> SessionOutcome {
    let forcing = ForcingTable::new(&scenario.parameters, &scenario.kernels, &scenario.agents);
    let mut trackers = [ConvergenceTracker::new(scenario.convergence_window); 2];
    let mut weights = [[0.0; DIMENSIONS]; 2];
    let mut trials = Vec::new();
    let mut trial = 0;
    let stop = loop {
        let shift = shift_for(trial);
        let record = match run_trial(
            scenario,
            &forcing,
            weights,
            &shift,
            trial,
            trial > 0,
            observer,
        ) {
            Ok(record) => record,
            Err(divergence) => break StopReason::Diverged(divergence),
        };
        weights = record.agents.map(|a| a.interaction_weight);
        if trial > 0 {
            for (tracker, agent) in trackers.iter_mut().zip(&record.agents) {
                tracker.record(trial, agent.weights_changed);
            }
        }
        trials.push(record);
        if trackers.iter().all(|t| t.trials_to_learn().is_some()) {
            break StopReason::Converged;
        }
        if trial >= scenario.max_learning_trials {
            break StopReason::MaxTrials;
        }
        trial += 1;
    };
    SessionOutcome {
        stop,
        trials,
        trials_to_learn: trackers.map(|t| t.trials_to_learn()),
    }
}

#[cfg(test)]
mod tests {
    use super::ConvergenceTracker;

    fn trials_to_learn(changes: &[bool]) -> Option<usize> {
        let mut tracker = ConvergenceTracker::new(5);
        for (i, changed) in changes.iter().enumerate() {
            tracker.record(i + 1, *changed);
        }
        tracker.trials_to_learn()
    }

    #[test]
    fn converges_after_five_unchanged_trials() {
        let t = true;
        let f = false;
        assert_eq!(trials_to_learn(&[t, t, f, f, f, f]), None);
        assert_eq!(trials_to_learn(&[t, t, f, f, f, f, f]), Some(2));
        assert_eq!(trials_to_learn(&[t, f, f, t, f, f, f, f, f]), Some(4));
        assert_eq!(trials_to_learn(&[f, f, f, f, f]), Some(0), "never changed");
        // Fixed once set, even if the weights change again later.
        assert_eq!(trials_to_learn(&[t, f, f, f, f, f, t, t]), Some(1));
    }
}
