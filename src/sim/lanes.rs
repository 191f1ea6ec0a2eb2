//! The fast path: several independent sessions advanced in lock-step, one
//! per SIMD lane (structure of arrays over sessions), with a lane refilled
//! as soon as its session ends. It performs exactly the arithmetic of
//! [`coupled_step`](super::step::coupled_step), in the same order and
//! without fused multiply-adds, so its results are bit-for-bit those of the
//! scalar reference path (tests check every fig3d session).
//!
//! The lane count is chosen at run time from the CPU: two registers' worth,
//! 16 with AVX-512F, 8 with AVX2, else 4 (SSE2); the default build needs no
//! `target-cpu`.
//!
//! Floating-point operations per coupled sample, counted from
//! [`step_lanes`] for its common case (no obstacle within sensing range,
//! which skips 2 sqrt, 2 divisions and 4 operations per agent; m = 1, which
//! skips 6 divisions), 3 coordinates; a sqrt or division counts as one, a
//! comparison, min/max, select or sign flip as none:
//! - spring (Eq. 8): 3 differences, 3 squares, 2 sums, sqrt, d − L, × k,
//!   ÷ L, 3 products = 15; squared force norm for the peak: 5;
//! - per agent: 8 per obstacle (3 differences, 3 squares, 2 sums); u^A
//!   filter a·u + quiet input, 2 per coordinate = 6; ‖u^A‖² 6 (2 per
//!   coordinate); then per coordinate: η·F 1, u^I 4, Δ 1, η·Δ 1, μ·D·F 2,
//!   ρ + change 1, r 3, actual path 10 (r − y, ×β, −z, ×α, +f, +u^A, +u^I,
//!   +F, z + acc, y + z), planned path 9: 32 per coordinate, 96 per agent.
//!
//! Total [`FLOPS_PER_SAMPLE_BASE`] + [`FLOPS_PER_OBSTACLE`] × obstacles.

// Lane loops index several arrays by the same lane, agent and coordinate,
// as the equations do; that is what lets them vectorise.
#![allow(clippy::needless_range_loop)]

use super::dmp::ForcingTable;
use super::params::{DIMENSIONS, Scenario, Vector3};
use super::session::{
    AgentTrialSummary, ConvergenceTracker, SessionOutcome, StopReason, TrialRecord, TrialShift,
    run_session,
};

/// Floating-point operations per coupled sample without obstacles
/// (see the module documentation): 15 + 5 + 2 × (6 + 6 + 96).
pub const FLOPS_PER_SAMPLE_BASE: u64 = 15 + 5 + 2 * (6 + 6 + 96);
/// Floating-point operations per coupled sample per obstacle (both agents).
pub const FLOPS_PER_OBSTACLE: u64 = 2 * 8;

/// Distance of the padding obstacles of lanes with fewer obstacles: their
/// squared distance (1e300) stays finite and never wins the minimum.
const FAR_AWAY: f64 = 1e150;

/// A session for the fast path: its scenario, its forcing table and its
/// source of per-trial shifts (called once before every trial).
pub struct LaneJob<'a, S: FnMut(usize) -> TrialShift + Clone> {
    /// The model.
    pub scenario: &'a Scenario,
    /// f of Eq. (5), computed once per scenario.
    pub forcing: &'a ForcingTable,
    /// Per-trial shifts.
    pub shifts: S,
}

type Lanes<const L: usize> = [f64; L];
type LaneVectors<const L: usize> = [[Lanes<L>; DIMENSIONS]; 2];

/// Per-lane constants of the sessions in the lanes.
struct Constants<const L: usize> {
    alpha: Lanes<L>,
    beta: Lanes<L>,
    spring_constant: Lanes<L>,
    rest_length: Lanes<L>,
    filter: Lanes<L>,
    /// 1 − a, the same value the reference computes each time.
    one_minus_filter: Lanes<L>,
    /// (1 − a)(Γ_T·0 + Γ_V·0): the reference's avoidance input with no
    /// sensor firing, exactly (its sign of zero included).
    quiet_drive: LaneVectors<L>,
    touch_threshold: Lanes<L>,
    vision_threshold: Lanes<L>,
    displacement_threshold: Lanes<L>,
    inhibition_epsilon: Lanes<L>,
    /// ε²(1 ∓ MARGIN): below the first η = 1 surely, above the second η = 0.
    epsilon_squared_band: [(f64, f64); L],
    /// (max(Θ_T, Θ_V))²(1 + MARGIN): farther than this, no sensor fires.
    sensing_range_squared: Lanes<L>,
    mass: [Lanes<L>; 2],
    gamma_touch: LaneVectors<L>,
    gamma_vision: LaneVectors<L>,
    learns: LaneVectors<L>,
    /// μ for the current trial (0 in the control trial).
    learning_rate: LaneVectors<L>,
    start: LaneVectors<L>,
    goal: LaneVectors<L>,
    /// Obstacles, padded to the largest count.
    obstacles: Vec<[Lanes<L>; DIMENSIONS]>,
}

/// The integrated state, per agent, coordinate and lane.
#[derive(Clone, Copy)]
struct State<const L: usize> {
    position: LaneVectors<L>,
    velocity: LaneVectors<L>,
    planned_position: LaneVectors<L>,
    planned_velocity: LaneVectors<L>,
    avoidance: LaneVectors<L>,
    interaction: LaneVectors<L>,
    interaction_weight: LaneVectors<L>,
}

/// Per-trial figures, per agent and lane.
#[derive(Clone, Copy)]
struct Summary<const L: usize> {
    peak_force: Lanes<L>,
    touch_samples: [Lanes<L>; 2],
    min_obstacle_distance: [Lanes<L>; 2],
    max_abs_displacement: [Lanes<L>; 2],
    weights_changed: [Lanes<L>; 2],
}

impl<const L: usize> Summary<L> {
    fn new() -> Self {
        Self {
            peak_force: [0.0; L],
            touch_samples: [[0.0; L]; 2],
            min_obstacle_distance: [[f64::INFINITY; L]; 2],
            max_abs_displacement: [[0.0; L]; 2],
            weights_changed: [[0.0; L]; 2],
        }
    }
}

/// Relative margin of the squared-distance and squared-norm shortcuts:
/// outside [x(1 − m), x(1 + m)] a squared comparison decides exactly what
/// the square root's comparison decides (sqrt is correctly rounded), so the
/// shortcut never changes a result; inside it the square root is taken.
const MARGIN: f64 = 1e-12;

/// One coupled sample of every lane: the arithmetic of `coupled_step`,
/// lane by lane, written branch-free so that it vectorises, with three
/// shortcuts that leave every result bit-for-bit unchanged:
/// - obstacle distances are compared squared; the square root (and the
///   division of Eq. 13) is taken only when some lane is inside the larger
///   of Θ_T and Θ_V;
/// - η compares ‖u^A‖² with ε², taking the square root only within a
///   relative 1e-12 of the threshold;
/// - peak force and minimum distance are tracked squared (sqrt is monotone,
///   so the square root of the extreme is the extreme of the square roots);
/// - with `UNIT_MASS` (every lane has m = 1) F^S/m is F^S exactly, so the
///   division is skipped.
#[inline(always)]
fn step_lanes<const L: usize, const UNIT_MASS: bool>(
    c: &Constants<L>,
    s: &mut State<L>,
    sum: &mut Summary<L>,
    forcing: &LaneVectors<L>,
    progress: &Lanes<L>,
) {
    // Eq. (8), from the positions at the start of the sample.
    let mut force = [[0.0; L]; DIMENSIONS];
    for l in 0..L {
        let dx = s.position[0][0][l] - s.position[1][0][l];
        let dy = s.position[0][1][l] - s.position[1][1][l];
        let dz = s.position[0][2][l] - s.position[1][2][l];
        let length = (dx * dx + dy * dy + dz * dz).sqrt();
        let scale = c.spring_constant[l] * (c.rest_length[l] - length) / length;
        force[0][l] = dx * scale;
        force[1][l] = dy * scale;
        force[2][l] = dz * scale;
        let squared =
            force[0][l] * force[0][l] + force[1][l] * force[1][l] + force[2][l] * force[2][l];
        sum.peak_force[l] = sum.peak_force[l].max(squared);
    }
    for j in 0..2 {
        let sign = if j == 0 { 1.0 } else { -1.0 };
        // Eqs. (12)–(14).
        let mut nearest = [f64::INFINITY; L];
        for obstacle in &c.obstacles {
            for l in 0..L {
                let dx = s.position[j][0][l] - obstacle[0][l];
                let dy = s.position[j][1][l] - obstacle[1][l];
                let dz = s.position[j][2][l] - obstacle[2][l];
                nearest[l] = nearest[l].min(dx * dx + dy * dy + dz * dz);
            }
        }
        let mut near = false;
        for l in 0..L {
            sum.min_obstacle_distance[j][l] = sum.min_obstacle_distance[j][l].min(nearest[l]);
            near |= nearest[l] < c.sensing_range_squared[l];
        }
        let mut squares = [0.0; L];
        if near {
            let mut touch = [0.0; L];
            let mut vision = [0.0; L];
            for l in 0..L {
                let distance = nearest[l].sqrt();
                touch[l] = if distance < c.touch_threshold[l] {
                    1.0
                } else {
                    0.0
                };
                vision[l] = if distance < c.vision_threshold[l] {
                    1.0 - distance / c.vision_threshold[l]
                } else {
                    0.0
                };
                sum.touch_samples[j][l] += touch[l];
            }
            for i in 0..DIMENSIONS {
                for l in 0..L {
                    let u = c.filter[l] * s.avoidance[j][i][l]
                        + c.one_minus_filter[l]
                            * (c.gamma_touch[j][i][l] * touch[l]
                                + c.gamma_vision[j][i][l] * vision[l]);
                    s.avoidance[j][i][l] = u;
                    squares[l] += u * u;
                }
            }
        } else {
            for i in 0..DIMENSIONS {
                for l in 0..L {
                    let u = c.filter[l] * s.avoidance[j][i][l] + c.quiet_drive[j][i][l];
                    s.avoidance[j][i][l] = u;
                    squares[l] += u * u;
                }
            }
        }
        let mut eta = [0.0; L];
        let mut undecided = false;
        for l in 0..L {
            let (low, high) = c.epsilon_squared_band[l];
            eta[l] = if squares[l] < low { 1.0 } else { 0.0 };
            undecided |= squares[l] >= low && squares[l] <= high;
        }
        if undecided {
            for l in 0..L {
                eta[l] = if squares[l].sqrt() < c.inhibition_epsilon[l] {
                    1.0
                } else {
                    0.0
                };
            }
        }
        for i in 0..DIMENSIONS {
            for l in 0..L {
                let a = c.filter[l];
                let spring = sign * force[i][l];
                let sensed = eta[l] * spring;
                let weight = s.interaction_weight[j][i][l];
                let u_i = a * s.interaction[j][i][l] + c.one_minus_filter[l] * weight * sensed;
                s.interaction[j][i][l] = u_i;
                let y = s.position[j][i][l];
                let y_p = s.planned_position[j][i][l];
                let raw = y - y_p;
                let learning = c.learns[j][i][l] != 0.0 && raw.abs() > c.displacement_threshold[l];
                let displacement = if learning { eta[l] * raw } else { 0.0 };
                let change = c.learning_rate[j][i][l] * displacement * sensed;
                s.interaction_weight[j][i][l] = weight + change;
                if change != 0.0 {
                    sum.weights_changed[j][l] = 1.0;
                }
                sum.max_abs_displacement[j][l] = sum.max_abs_displacement[j][l].max(raw.abs());
                let start = c.start[j][i][l];
                let r = start + (c.goal[j][i][l] - start) * progress[l];
                let (f, u_a) = (forcing[j][i][l], s.avoidance[j][i][l]);
                let (alpha, beta) = (c.alpha[l], c.beta[l]);
                let push = if UNIT_MASS {
                    spring
                } else {
                    spring / c.mass[j][l]
                };
                let acceleration =
                    alpha * (beta * (r - y) - s.velocity[j][i][l]) + f + u_a + u_i + push;
                let z = s.velocity[j][i][l] + acceleration;
                s.velocity[j][i][l] = z;
                s.position[j][i][l] = y + z;
                let planned_acceleration =
                    alpha * (beta * (r - y_p) - s.planned_velocity[j][i][l]) + f + u_a + u_i;
                let z_p = s.planned_velocity[j][i][l] + planned_acceleration;
                s.planned_velocity[j][i][l] = z_p;
                s.planned_position[j][i][l] = y_p + z_p;
            }
        }
    }
}

/// What a lane is running.
struct Slot<'a, S: FnMut(usize) -> TrialShift + Clone> {
    job: LaneJob<'a, S>,
    /// The shift source as it was before trial 0, for a replay.
    initial_shifts: S,
    index: usize,
    trial: usize,
    trackers: [ConvergenceTracker; 2],
    trials: Vec<TrialRecord>,
}

/// Copies per-lane values of one session into lane `l`.
fn set_vector<const L: usize>(target: &mut LaneVectors<L>, l: usize, values: [Vector3; 2]) {
    for j in 0..2 {
        for i in 0..DIMENSIONS {
            target[j][i][l] = values[j][i];
        }
    }
}

/// The lane engine: tables and constants of every lane.
struct Engine<const L: usize> {
    constants: Constants<L>,
    state: State<L>,
    forcing: Vec<LaneVectors<L>>,
    progress: Vec<Lanes<L>>,
    samples: usize,
}

impl<const L: usize> Engine<L> {
    fn new(samples: usize, obstacles: usize) -> Self {
        let zero = [[[0.0; L]; DIMENSIONS]; 2];
        let ones = [1.0; L];
        Self {
            constants: Constants {
                alpha: ones,
                beta: ones,
                spring_constant: ones,
                rest_length: ones,
                filter: [0.0; L],
                one_minus_filter: ones,
                quiet_drive: zero,
                touch_threshold: ones,
                vision_threshold: ones,
                displacement_threshold: ones,
                inhibition_epsilon: ones,
                epsilon_squared_band: [(1.0, 1.0); L],
                sensing_range_squared: ones,
                mass: [ones; 2],
                gamma_touch: zero,
                gamma_vision: zero,
                learns: zero,
                learning_rate: zero,
                start: zero,
                goal: zero,
                obstacles: vec![[[FAR_AWAY; L]; DIMENSIONS]; obstacles],
            },
            state: State {
                position: zero,
                velocity: zero,
                planned_position: zero,
                planned_velocity: zero,
                avoidance: zero,
                interaction: zero,
                interaction_weight: zero,
            },
            forcing: vec![zero; samples],
            progress: vec![[0.0; L]; samples],
            samples,
        }
    }

    /// Loads a new session's constants and tables into lane `l`.
    fn load(&mut self, l: usize, scenario: &Scenario, forcing: &ForcingTable) {
        let p = &scenario.parameters;
        let c = &mut self.constants;
        c.alpha[l] = p.alpha;
        c.beta[l] = p.beta;
        c.spring_constant[l] = p.spring_constant;
        c.rest_length[l] = p.rest_length;
        c.filter[l] = p.filter;
        c.one_minus_filter[l] = 1.0 - p.filter;
        c.touch_threshold[l] = p.touch_threshold;
        c.vision_threshold[l] = p.vision_threshold;
        c.displacement_threshold[l] = p.displacement_threshold;
        c.inhibition_epsilon[l] = p.inhibition_epsilon;
        let epsilon_squared = p.inhibition_epsilon * p.inhibition_epsilon;
        c.epsilon_squared_band[l] = (
            epsilon_squared * (1.0 - MARGIN),
            epsilon_squared * (1.0 + MARGIN),
        );
        let range = p.touch_threshold.max(p.vision_threshold);
        c.sensing_range_squared[l] = range * range * (1.0 + MARGIN);
        let agents = &scenario.agents;
        for j in 0..2 {
            c.mass[j][l] = agents[j].mass;
        }
        set_vector(
            &mut c.gamma_touch,
            l,
            [agents[0].gamma_touch, agents[1].gamma_touch],
        );
        set_vector(
            &mut c.gamma_vision,
            l,
            [agents[0].gamma_vision, agents[1].gamma_vision],
        );
        let learns = |j: usize| agents[j].learns.map(|b| if b { 1.0 } else { 0.0 });
        set_vector(&mut c.learns, l, [learns(0), learns(1)]);
        for (k, obstacle) in c.obstacles.iter_mut().enumerate() {
            let at = scenario
                .obstacles
                .get(k)
                .copied()
                .unwrap_or([FAR_AWAY; DIMENSIONS]);
            for i in 0..DIMENSIONS {
                obstacle[i][l] = at[i];
            }
        }
        for (n, (f, progress)) in self.forcing.iter_mut().zip(&mut self.progress).enumerate() {
            for j in 0..2 {
                for i in 0..DIMENSIONS {
                    f[j][i][l] = forcing.values[n][j][i];
                }
            }
            progress[l] = (n as f64 / p.ramp_samples as f64).min(1.0);
        }
    }

    /// Starts a trial in lane `l`: shifted start and goal, at rest, ρ kept.
    fn start_trial(&mut self, l: usize, scenario: &Scenario, shift: &TrialShift, learning: bool) {
        let shifted =
            |base: Vector3, by: Vector3| -> Vector3 { std::array::from_fn(|i| base[i] + by[i]) };
        let start = [0, 1].map(|j| shifted(scenario.agents[j].start, shift.start[j]));
        let goal = [0, 1].map(|j| shifted(scenario.agents[j].goal, shift.goal[j]));
        self.place(l, start, goal, learning.then_some(scenario));
    }

    /// Puts lane `l` at rest at `start` heading for `goal`, keeping ρ; μ
    /// from `learning` (none: μ = 0).
    fn place(
        &mut self,
        l: usize,
        start: [Vector3; 2],
        goal: [Vector3; 2],
        learning: Option<&Scenario>,
    ) {
        let rate = [0, 1].map(|j| {
            learning
                .map(|s| s.agents[j].learning_rate)
                .unwrap_or([0.0; DIMENSIONS])
        });
        set_vector(&mut self.constants.start, l, start);
        set_vector(&mut self.constants.goal, l, goal);
        set_vector(&mut self.constants.learning_rate, l, rate);
        let s = &mut self.state;
        set_vector(&mut s.position, l, start);
        set_vector(&mut s.planned_position, l, start);
        for field in [
            &mut s.velocity,
            &mut s.planned_velocity,
            &mut s.avoidance,
            &mut s.interaction,
        ] {
            set_vector(field, l, [[0.0; DIMENSIONS]; 2]);
        }
    }

    /// Parks an idle lane in a benign state (agents at rest at spring
    /// length, nothing learning) so it neither diverges nor decays into
    /// subnormal numbers while the other lanes finish.
    fn park(&mut self, l: usize) {
        let rest = [[0.0, 25.0, 0.0], [0.0, -25.0, 0.0]];
        set_vector(
            &mut self.state.interaction_weight,
            l,
            [[0.0; DIMENSIONS]; 2],
        );
        self.place(l, rest, rest, None);
        self.constants.rest_length[l] = 50.0;
        self.constants.mass[0][l] = 1.0;
        self.constants.mass[1][l] = 1.0;
    }

    fn weights(&self, l: usize) -> [Vector3; 2] {
        std::array::from_fn(|j| std::array::from_fn(|i| self.state.interaction_weight[j][i][l]))
    }

    fn lane_is_finite(&self, l: usize) -> bool {
        let s = &self.state;
        [
            &s.position,
            &s.velocity,
            &s.planned_position,
            &s.planned_velocity,
            &s.avoidance,
            &s.interaction,
            &s.interaction_weight,
        ]
        .iter()
        .all(|field| field.iter().flatten().all(|lanes| lanes[l].is_finite()))
    }

    /// Runs one trial of every lane.
    #[inline(always)]
    fn run_trial(&mut self) -> Summary<L> {
        let mut summary = Summary::new();
        let unit_mass = self.constants.mass.iter().flatten().all(|m| *m == 1.0);
        for n in 0..self.samples {
            let (c, s, f, p) = (
                &self.constants,
                &mut self.state,
                &self.forcing[n],
                &self.progress[n],
            );
            if unit_mass {
                step_lanes::<L, true>(c, s, &mut summary, f, p);
            } else {
                step_lanes::<L, false>(c, s, &mut summary, f, p);
            }
        }
        summary
    }
}

/// Takes the next job into lane `l`: loads it and starts its control trial.
fn fill<'a, const L: usize, S: FnMut(usize) -> TrialShift + Clone>(
    engine: &mut Engine<L>,
    queue: &mut impl Iterator<Item = (usize, LaneJob<'a, S>)>,
    l: usize,
) -> Option<Slot<'a, S>> {
    let Some((index, mut job)) = queue.next() else {
        engine.park(l);
        return None;
    };
    let initial_shifts = job.shifts.clone();
    engine.load(l, job.scenario, job.forcing);
    set_vector(
        &mut engine.state.interaction_weight,
        l,
        [[0.0; DIMENSIONS]; 2],
    );
    let shift = (job.shifts)(0);
    engine.start_trial(l, job.scenario, &shift, false);
    Some(Slot {
        trackers: [ConvergenceTracker::new(job.scenario.convergence_window); 2],
        job,
        initial_shifts,
        index,
        trial: 0,
        trials: Vec::with_capacity(32),
    })
}

/// Books the trial lane `l` just finished; returns the outcome if its
/// session is over, else starts the next trial.
fn finish_trial<const L: usize, S: FnMut(usize) -> TrialShift + Clone>(
    engine: &mut Engine<L>,
    summary: &Summary<L>,
    slot: &mut Slot<'_, S>,
    l: usize,
) -> Option<SessionOutcome> {
    let scenario = slot.job.scenario;
    if !engine.lane_is_finite(l) {
        // Rare: replay the session on the reference path, which stops at
        // the exact sample (the arithmetic is the same).
        return Some(run_session(scenario, slot.initial_shifts.clone(), &mut ()));
    }
    let weights = engine.weights(l);
    let record = TrialRecord {
        trial: slot.trial,
        agents: std::array::from_fn(|j| AgentTrialSummary {
            weights_changed: summary.weights_changed[j][l] != 0.0,
            peak_force: summary.peak_force[l].sqrt(),
            touch_samples: summary.touch_samples[j][l] as u32,
            min_obstacle_distance: if scenario.obstacles.is_empty() {
                f64::INFINITY
            } else {
                summary.min_obstacle_distance[j][l].sqrt()
            },
            max_abs_displacement: summary.max_abs_displacement[j][l],
            interaction_weight: weights[j],
        }),
    };
    if slot.trial > 0 {
        for (tracker, agent) in slot.trackers.iter_mut().zip(&record.agents) {
            tracker.record(slot.trial, agent.weights_changed);
        }
    }
    slot.trials.push(record);
    let stop = if slot.trackers.iter().all(|t| t.trials_to_learn().is_some()) {
        Some(StopReason::Converged)
    } else if slot.trial >= scenario.max_learning_trials {
        Some(StopReason::MaxTrials)
    } else {
        None
    };
    if let Some(stop) = stop {
        return Some(SessionOutcome {
            stop,
            trials: std::mem::take(&mut slot.trials),
            trials_to_learn: slot.trackers.map(|t| t.trials_to_learn()),
        });
    }
    slot.trial += 1;
    let shift = (slot.job.shifts)(slot.trial);
    engine.start_trial(l, scenario, &shift, true);
    None
}

/// Runs jobs pulled from `queue` (index, job) on `L` lanes until it is
/// empty; every job has `samples` samples per trial and at most
/// `obstacles` obstacles. Returns (index, outcome) in completion order,
/// each outcome identical to [`run_session`]'s.
#[inline(always)]
fn run_lanes<'a, const L: usize, S: FnMut(usize) -> TrialShift + Clone>(
    mut queue: impl Iterator<Item = (usize, LaneJob<'a, S>)>,
    samples: usize,
    obstacles: usize,
) -> Vec<(usize, SessionOutcome)> {
    let mut outcomes = Vec::new();
    let mut engine = Engine::<L>::new(samples, obstacles);
    let mut slots: Vec<Option<Slot<'a, S>>> =
        (0..L).map(|l| fill(&mut engine, &mut queue, l)).collect();
    while slots.iter().any(Option::is_some) {
        let summary = engine.run_trial();
        for (l, entry) in slots.iter_mut().enumerate() {
            let Some(slot) = entry else { continue };
            if let Some(outcome) = finish_trial(&mut engine, &summary, slot, l) {
                outcomes.push((slot.index, outcome));
                *entry = fill(&mut engine, &mut queue, l);
            }
        }
    }
    outcomes
}

/// [`run_lanes`] on the widest lanes this CPU (and `lanes`) allows.
fn dispatch<'a, S: FnMut(usize) -> TrialShift + Clone>(
    queue: impl Iterator<Item = (usize, LaneJob<'a, S>)>,
    lanes: usize,
    samples: usize,
    obstacles: usize,
) -> Vec<(usize, SessionOutcome)> {
    #[cfg(target_arch = "x86_64")]
    {
        if lanes >= 16 && std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked above).
            return unsafe { run_avx512(queue, samples, obstacles) };
        }
        if lanes >= 8 && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked above).
            return unsafe { run_avx2(queue, samples, obstacles) };
        }
    }
    run_lanes::<4, S>(queue, samples, obstacles)
}

/// Runs the jobs that `next` hands out — typically a queue shared by
/// several threads, each calling this with its own engine, so every lane
/// stays busy until the queue is empty — and returns (index, outcome) in
/// completion order. All jobs must have `samples` samples per trial and at
/// most `obstacles` obstacles.
pub fn run_pulled_with_lanes<'a, S: FnMut(usize) -> TrialShift + Clone>(
    next: impl FnMut() -> Option<(usize, LaneJob<'a, S>)>,
    lanes: usize,
    samples: usize,
    obstacles: usize,
) -> Vec<(usize, SessionOutcome)> {
    dispatch(std::iter::from_fn(next), lanes, samples, obstacles)
}

/// f64 values per SIMD register on this CPU: 8 (AVX-512F), 4 (AVX2) or 2 (SSE2).
pub fn simd_width() -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return 8;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return 4;
        }
    }
    2
}

/// Lanes the fast path uses on this CPU: two registers' worth (16, 8 or
/// 4), so two independent dependency chains hide the latency of sqrt and
/// division.
pub fn lane_count() -> usize {
    2 * simd_width()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn run_avx512<'a, S: FnMut(usize) -> TrialShift + Clone>(
    queue: impl Iterator<Item = (usize, LaneJob<'a, S>)>,
    samples: usize,
    obstacles: usize,
) -> Vec<(usize, SessionOutcome)> {
    run_lanes::<16, S>(queue, samples, obstacles)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_avx2<'a, S: FnMut(usize) -> TrialShift + Clone>(
    queue: impl Iterator<Item = (usize, LaneJob<'a, S>)>,
    samples: usize,
    obstacles: usize,
) -> Vec<(usize, SessionOutcome)> {
    run_lanes::<8, S>(queue, samples, obstacles)
}

/// Runs `jobs` on the fast path with `lanes` lanes (16 with AVX-512F, 8
/// with AVX2, else 4; a count the CPU lacks falls back to the next) and returns their outcomes in job order,
/// bit-for-bit those of [`run_session`]. Jobs may differ in every
/// parameter; those with other trial lengths than the first run in their
/// own pass. Cost: O(Σ trials · samples · obstacles / lanes).
pub fn run_sessions_with_lanes<S: FnMut(usize) -> TrialShift + Clone>(
    jobs: Vec<LaneJob<'_, S>>,
    lanes: usize,
) -> Vec<SessionOutcome> {
    let Some(first) = jobs.first() else {
        return Vec::new();
    };
    let samples = first.scenario.parameters.trial_samples;
    if jobs
        .iter()
        .any(|j| j.scenario.parameters.trial_samples != samples)
    {
        // Group by trial length, keeping job order in the result.
        let mut order: Vec<usize> = (0..jobs.len()).collect();
        order.sort_by_key(|&k| jobs[k].scenario.parameters.trial_samples);
        let mut slots: Vec<Option<LaneJob<'_, S>>> = jobs.into_iter().map(Some).collect();
        let mut results: Vec<Option<SessionOutcome>> = (0..slots.len()).map(|_| None).collect();
        let mut start = 0;
        while start < order.len() {
            let length = slots[order[start]]
                .as_ref()
                .map(|j| j.scenario.parameters.trial_samples);
            let end = order[start..]
                .iter()
                .position(|&k| {
                    slots[k]
                        .as_ref()
                        .map(|j| j.scenario.parameters.trial_samples)
                        != length
                })
                .map_or(order.len(), |p| start + p);
            let group: Vec<LaneJob<'_, S>> = order[start..end]
                .iter()
                .filter_map(|&k| slots[k].take())
                .collect();
            for (&k, outcome) in order[start..end]
                .iter()
                .zip(run_sessions_with_lanes(group, lanes))
            {
                results[k] = Some(outcome);
            }
            start = end;
        }
        return results.into_iter().flatten().collect();
    }
    let obstacles = jobs
        .iter()
        .map(|j| j.scenario.obstacles.len())
        .max()
        .unwrap_or(0);
    let count = jobs.len();
    let mut outcomes: Vec<Option<SessionOutcome>> = (0..count).map(|_| None).collect();
    for (index, outcome) in dispatch(jobs.into_iter().enumerate(), lanes, samples, obstacles) {
        outcomes[index] = Some(outcome);
    }
    outcomes.into_iter().flatten().collect()
}

/// [`run_sessions_with_lanes`] with this CPU's [`lane_count`].
pub fn run_sessions_fast<S: FnMut(usize) -> TrialShift + Clone>(
    jobs: Vec<LaneJob<'_, S>>,
) -> Vec<SessionOutcome> {
    run_sessions_with_lanes(jobs, lane_count())
}

#[inline(always)]
fn repeat_trials<const L: usize>(
    scenario: &Scenario,
    forcing: &ForcingTable,
    trials: usize,
) -> f64 {
    let mut engine = Engine::<L>::new(scenario.parameters.trial_samples, scenario.obstacles.len());
    for l in 0..L {
        engine.load(l, scenario, forcing);
    }
    let mut checksum = 0.0;
    for _ in 0..trials {
        for l in 0..L {
            engine.start_trial(l, scenario, &TrialShift::default(), true);
        }
        let summary = engine.run_trial();
        checksum += summary.peak_force.iter().sum::<f64>();
    }
    checksum
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn repeat_trials_avx512(scenario: &Scenario, forcing: &ForcingTable, trials: usize) -> f64 {
    repeat_trials::<16>(scenario, forcing, trials)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn repeat_trials_avx2(scenario: &Scenario, forcing: &ForcingTable, trials: usize) -> f64 {
    repeat_trials::<8>(scenario, forcing, trials)
}

/// For benchmarks: runs `trials` learning trials of `scenario` in every one
/// of `lanes` lanes (8, 4 or 2, as [`run_sessions_with_lanes`] chooses),
/// i.e. `trials · trial_samples · lanes` coupled samples, and returns a
/// checksum of the peak forces (so the work cannot be optimised away) and
/// the lane count used.
pub fn run_trials_in_lanes(
    scenario: &Scenario,
    forcing: &ForcingTable,
    lanes: usize,
    trials: usize,
) -> (f64, usize) {
    #[cfg(target_arch = "x86_64")]
    {
        if lanes >= 16 && std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked above).
            return (
                unsafe { repeat_trials_avx512(scenario, forcing, trials) },
                16,
            );
        }
        if lanes >= 8 && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked above).
            return (unsafe { repeat_trials_avx2(scenario, forcing, trials) }, 8);
        }
    }
    (repeat_trials::<4>(scenario, forcing, trials), 4)
}
