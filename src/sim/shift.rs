//! A trial's shifts of start and goal (docs/model.md §5: jitter and session
//! shifts), supplied by the caller: the core draws nothing.

use super::kernel::TrialSetup;
use super::params::{DIMENSIONS, PerAgent, Scenario, Vector3};

/// Shifts of start and goal applied to one trial, per agent (cm). The core
/// draws nothing: the caller supplies them (docs/model.md §5 fig3d jitter).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrialShift {
    /// Added to each agent's start s.
    pub start: PerAgent<Vector3>,
    /// Added to each agent's goal g.
    pub goal: PerAgent<Vector3>,
}

/// One session's start and goal shifts, trial by trial (called once before
/// every trial, the control trial too, in order). Any
/// `FnMut(trial) -> TrialShift` is one.
pub trait TrialShifts {
    /// The shift of `trial`.
    fn shift(&mut self, trial: usize) -> TrialShift;
}

impl<F: FnMut(usize) -> TrialShift> TrialShifts for F {
    fn shift(&mut self, trial: usize) -> TrialShift {
        self(trial)
    }
}

/// The trial a session runs next, from its scenario and the trial's shift:
/// shifted starts and goals, μ from the scenario when `learning` (0 in the
/// control trial).
pub fn trial_setup(scenario: &Scenario, shift: &TrialShift, learning: bool) -> TrialSetup {
    let shifted =
        |base: Vector3, by: Vector3| -> Vector3 { std::array::from_fn(|i| base[i] + by[i]) };
    TrialSetup {
        start: std::array::from_fn(|j| shifted(scenario.agents[j].start, shift.start[j])),
        goal: std::array::from_fn(|j| shifted(scenario.agents[j].goal, shift.goal[j])),
        learning_rate: std::array::from_fn(|j| {
            if learning {
                scenario.agents[j].learning_rate
            } else {
                [0.0; DIMENSIONS]
            }
        }),
    }
}
