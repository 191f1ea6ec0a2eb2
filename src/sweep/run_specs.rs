//! Running sessions: a session's trial shifts, the scalar reference path and
//! the SIMD-lane fast path (shared queue or fixed chunks) over many specs.

use rayon::prelude::*;

use super::plan::SessionSpec;
use crate::jitter::ShiftGenerator;
use crate::sim::lanes::{LaneJob, run_sessions_with_lanes};
use crate::sim::{SessionOutcome, TrialShift, Vector3, run_session};

/// The shifts of one session's trials: per-trial jitter plus the session shift.
#[derive(Clone, Debug)]
pub struct ShiftSource {
    jitter: Option<ShiftGenerator>,
    base: TrialShift,
}

impl ShiftSource {
    /// The next trial's shift.
    pub fn next_shift(&mut self) -> TrialShift {
        let trial = self
            .jitter
            .as_mut()
            .map(|g| g.next_shift())
            .unwrap_or_default();
        TrialShift {
            start: add_pairs(trial.start, self.base.start),
            goal: add_pairs(trial.goal, self.base.goal),
        }
    }
}

impl SessionSpec {
    /// The session's shift source: per-trial jitter from the master seed on
    /// this session's stream, plus the session shift.
    pub fn shifts(&self, master_seed: u64) -> ShiftSource {
        ShiftSource {
            jitter: self.experiment.jitter.map(|j| {
                ShiftGenerator::new(master_seed, self.index, j.start, j.goal, j.per_agent)
            }),
            base: self.session_shift,
        }
    }

    /// Runs the session on the scalar reference path. Pure in (plan, index).
    pub fn run(&self, master_seed: u64) -> SessionOutcome {
        let mut shifts = self.shifts(master_seed);
        run_session(&self.experiment.scenario, |_| shifts.next_shift(), &mut ())
    }
}

/// Runs `specs` on `threads` lane engines (one per rayon task) that pull
/// sessions from one shared queue, so every lane of every thread stays busy
/// until the queue is empty; returns outcomes in spec order, identical to
/// [`SessionSpec::run`]'s. Falls back to per-thread chunks when the specs
/// differ in trial length. Call inside the thread pool to use.
pub fn run_specs_shared(
    specs: &[SessionSpec],
    master_seed: u64,
    lanes: usize,
    threads: usize,
) -> Vec<SessionOutcome> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let Some(first) = specs.first() else {
        return Vec::new();
    };
    let samples = first.experiment.scenario.parameters.trial_samples;
    if specs
        .iter()
        .any(|s| s.experiment.scenario.parameters.trial_samples != samples)
    {
        let chunk = specs.len().div_ceil(threads.max(1)).max(1);
        return specs
            .par_chunks(chunk)
            .flat_map_iter(|c| run_specs_fast(c, master_seed, lanes))
            .collect();
    }
    let obstacles = specs
        .iter()
        .map(|s| s.experiment.scenario.obstacles.len())
        .max()
        .unwrap_or(0);
    let next = AtomicUsize::new(0);
    let parts: Vec<Vec<(usize, SessionOutcome)>> = (0..threads.max(1))
        .into_par_iter()
        .map(|_| {
            let pull = || {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let spec = specs.get(k)?;
                let mut shifts = spec.shifts(master_seed);
                Some((
                    k,
                    LaneJob {
                        scenario: &spec.experiment.scenario,
                        forcing: &spec.forcing,
                        shifts: move |_trial: usize| shifts.next_shift(),
                    },
                ))
            };
            crate::sim::lanes::run_pulled_with_lanes(pull, lanes, samples, obstacles)
        })
        .collect();
    let mut outcomes: Vec<Option<SessionOutcome>> = (0..specs.len()).map(|_| None).collect();
    for (k, outcome) in parts.into_iter().flatten() {
        outcomes[k] = Some(outcome);
    }
    outcomes.into_iter().flatten().collect()
}

/// Runs `specs` on the fast SIMD-lane path ([`crate::sim::lanes`]) and
/// returns their outcomes in order, identical to [`SessionSpec::run`]'s.
pub fn run_specs_fast(
    specs: &[SessionSpec],
    master_seed: u64,
    lanes: usize,
) -> Vec<SessionOutcome> {
    let jobs = specs
        .iter()
        .map(|spec| {
            let mut shifts = spec.shifts(master_seed);
            LaneJob {
                scenario: &spec.experiment.scenario,
                forcing: &spec.forcing,
                shifts: move |_trial: usize| shifts.next_shift(),
            }
        })
        .collect();
    run_sessions_with_lanes(jobs, lanes)
}

fn add_pairs(a: [Vector3; 2], b: [Vector3; 2]) -> [Vector3; 2] {
    std::array::from_fn(|j| std::array::from_fn(|i| a[j][i] + b[j][i]))
}
