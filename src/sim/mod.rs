//! The pure simulation core: no I/O, no threads, no random numbers. State in,
//! state out. Equation numbers refer to Kulvicius et al. (2013); readings of
//! ambiguous equations follow `SPEC.md`.

pub mod dmp;
pub mod lanes;
pub mod params;
pub mod session;
pub mod step;

pub use dmp::{ForcingTable, canonical_phase, goal_ramp, uncoupled_path_position};
pub use params::{
    AGENT_NAMES, AgentSpec, Bump, COORDINATE_NAMES, DIMENSIONS, Kernels, Parameters, Scenario,
    Vector3, weights_from_bumps,
};
pub use session::{
    AgentStatus, AgentTrialSummary, ConvergenceTracker, Divergence, SampleObserver, SessionOutcome,
    StopReason, TrialRecord, TrialShift, run_session, run_trial,
};
pub use step::{AgentSignals, AgentState, CoupledState, TrialContext, coupled_step, spring_force};
