//! The one kernel: a coupled sample (docs/model.md §3) of L independent sessions in
//! lock-step, one per lane (structure of arrays over sessions). L = 1 is
//! the single-experiment path; L = 4, 8 or 16 the sweep path. It is the same
//! source for every L, and each lane's arithmetic reads only that lane, so
//! a session's numbers do not depend on L or on its lane (tests check this
//! with `==`).
//!
//! Exact shortcuts (each leaves every result bit-for-bit unchanged):
//! - obstacle distances are compared squared; the square root (and the
//!   division of Eq. 13) is taken only when some lane is inside the larger
//!   of Θ_T and Θ_V;
//! - η compares ‖u^A‖² with ε², taking the square root only within a
//!   relative [`MARGIN`] of the threshold;
//! - peak force and minimum distance are tracked squared (sqrt is monotone
//!   and correctly rounded, so the square root of the extreme is the extreme
//!   of the square roots);
//! - with unit mass in every lane F^S/m is F^S exactly, so the division is
//!   skipped.
//!
//! Floating-point operations per coupled sample, counted for the common
//! case (no obstacle within sensing range, which skips 2 sqrt, 2 divisions
//! and 4 operations per agent; m = 1, which skips 6 divisions), 3
//! coordinates; a sqrt or division counts as one, a comparison, min/max,
//! select or sign flip as none:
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

mod engine;
mod observe;
mod obstacles;

pub use engine::{Engine, coupled_step};
pub use observe::{LaneObserver, LaneSignals, LaneSummary};
use obstacles::LaneObstacle;

use super::dmp::ForcingTable;
use super::equations::{
    avoidance_drive, dead_zone_displacement, dmp_acceleration, goal_ramp, hebbian_change,
    hebbian_update, inhibition, integrate, interaction_filter, low_pass, ramp_progress,
    spring_scale, squared_norm, touch, vision,
};
use super::equations::{box_distance, cylinder_distance, sphere_distance};
use super::params::{
    AGENTS, AgentKind, DIMENSIONS, Obstacle, Parameters, PerAgent, Scenario, Shape, ShapeKind,
    Vector3,
};

/// Floating-point operations per coupled sample without obstacles
/// (see the module documentation): 15 + 5 + 2 × (6 + 6 + 96).
pub const FLOPS_PER_SAMPLE_BASE: u64 = 15 + 5 + 2 * (6 + 6 + 96);

/// Floating-point operations per coupled sample per obstacle (both agents).
pub const FLOPS_PER_OBSTACLE: u64 = 2 * 8;

/// Relative margin of the squared-norm shortcuts: outside
/// [x(1 − m), x(1 + m)] a squared comparison decides exactly what the
/// square root's comparison decides (sqrt is correctly rounded), so the
/// shortcut never changes a result; inside it the square root is taken.
pub const MARGIN: f64 = 1e-12;

/// Coordinates of the padding obstacles of lanes with fewer obstacles than
/// the engine holds: their squared distance is ∞ (or NaN, which `min`
/// ignores), so they never change the minimum.
const FAR_AWAY: f64 = f64::INFINITY;

/// One value per lane.
pub type Lanes<const L: usize> = [f64; L];

/// Per agent, per coordinate, per lane.
pub type LaneVectors<const L: usize> = PerAgent<[Lanes<L>; DIMENSIONS]>;

/// The integrated state of one agent. A step takes it by value and
/// returns the next one.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AgentState {
    /// Actual position y (Eq. 11), cm.
    pub position: Vector3,
    /// Actual velocity z (Eq. 10), cm per sample.
    pub velocity: Vector3,
    /// Planned position y_p (Eq. 15): the same DMP without the spring force.
    pub planned_position: Vector3,
    /// Planned velocity z_p.
    pub planned_velocity: Vector3,
    /// Filtered avoidance signal u^A (Eq. 14).
    pub avoidance: Vector3,
    /// Filtered interaction signal u^I (Eq. 17).
    pub interaction: Vector3,
    /// Interaction weight ρ (Eq. 18); carries over from trial to trial.
    pub interaction_weight: Vector3,
}

impl AgentState {
    /// State at the start of a trial: at `start`, at rest, filters empty,
    /// keeping the learned `interaction_weight`.
    pub fn at_rest(start: Vector3, interaction_weight: Vector3) -> Self {
        Self {
            position: start,
            planned_position: start,
            interaction_weight,
            ..Self::default()
        }
    }
}

/// Both agents, P then Q.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CoupledState {
    /// P (index 0) and Q (index 1).
    pub agents: PerAgent<AgentState>,
}

/// What one agent sensed in one sample (values of steps 2–7 of docs/model.md §3).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AgentSignals {
    /// F^S of Eq. (8) acting on this agent, N.
    pub spring_force: Vector3,
    /// δ of Eqs. (12)–(13): distance to the nearest obstacle, cm (∞ without obstacles).
    pub obstacle_distance: f64,
    /// A_T of Eq. (12).
    pub touch: bool,
    /// A_V of Eq. (13), reading of docs/model.md `1 − δ/Θ_V` inside the visual field.
    pub vision: f64,
    /// η of Eq. (15): 1 unless ‖u^A‖ ≥ ε.
    pub eta: f64,
    /// Raw displacement Δ = y − y_p (before the dead zone), cm.
    pub raw_displacement: Vector3,
    /// D of Eq. (15): η·Δ where |Δ| > Θ_D on a learning coordinate, else 0.
    pub displacement: Vector3,
    /// F of Eq. (16): η·F^S.
    pub force: Vector3,
    /// True when some ρ update μ·D·F of Eq. (18) was nonzero in this sample.
    pub weights_changed: bool,
}

/// The start, goal and μ of one trial, per agent.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrialSetup {
    /// This trial's (shifted) starts s.
    pub start: PerAgent<Vector3>,
    /// This trial's (shifted) goals g.
    pub goal: PerAgent<Vector3>,
    /// μ per agent and coordinate (0 in the control trial).
    pub learning_rate: PerAgent<Vector3>,
}

/// Per-lane constants of the sessions in the lanes.
// Aligned to a 64-byte cache line, the size of one lane array at L = 8.
#[repr(align(64))]
struct Constants<const L: usize> {
    alpha: Lanes<L>,
    beta: Lanes<L>,
    spring_constant: Lanes<L>,
    rest_length: Lanes<L>,
    filter: Lanes<L>,
    /// 1 − a.
    one_minus_filter: Lanes<L>,
    /// (1 − a)·(Γ_T·0 + Γ_V·0): the avoidance input when no sensor fires,
    /// exactly (its sign of zero included).
    quiet_drive: LaneVectors<L>,
    touch_threshold: Lanes<L>,
    vision_threshold: Lanes<L>,
    displacement_threshold: Lanes<L>,
    inhibition_epsilon: Lanes<L>,
    /// ε²(1 − MARGIN): below it η = 1 surely.
    epsilon_squared_low: Lanes<L>,
    /// ε²(1 + MARGIN): above it η = 0 surely.
    epsilon_squared_high: Lanes<L>,
    /// (max(Θ_T, Θ_V))²(1 + MARGIN): farther than this, no sensor fires.
    sensing_range_squared: Lanes<L>,
    /// max(Θ_T, Θ_V): farther than this, no sensor fires.
    sensing_range: Lanes<L>,
    /// m per agent; ∞ for a rigid agent, so F^S/m is ±0 exactly.
    mass: PerAgent<Lanes<L>>,
    /// Whether the agent replays a recording.
    replays: PerAgent<[bool; L]>,
    gamma_touch: LaneVectors<L>,
    gamma_vision: LaneVectors<L>,
    /// 1 where the coordinate learns, else 0.
    learns: LaneVectors<L>,
    /// μ for the current trial.
    learning_rate: LaneVectors<L>,
    start: LaneVectors<L>,
    goal: LaneVectors<L>,
    /// Obstacles, padded to the engine's obstacle count with points at ∞.
    obstacles: Vec<LaneObstacle<L>>,
}

/// The integrated state, per agent, coordinate and lane.
#[derive(Clone, Copy)]
// Cache-line aligned: at L = 8 each of its lane arrays is one 64-byte line.
#[repr(align(64))]
pub struct LaneState<const L: usize> {
    position: LaneVectors<L>,
    velocity: LaneVectors<L>,
    planned_position: LaneVectors<L>,
    planned_velocity: LaneVectors<L>,
    avoidance: LaneVectors<L>,
    interaction: LaneVectors<L>,
    interaction_weight: LaneVectors<L>,
}

impl<const L: usize> LaneState<L> {
    fn fields(&self) -> [&LaneVectors<L>; 7] {
        [
            &self.position,
            &self.velocity,
            &self.planned_position,
            &self.planned_velocity,
            &self.avoidance,
            &self.interaction,
            &self.interaction_weight,
        ]
    }

    /// True when every value of lane `l` is finite.
    pub fn lane_is_finite(&self, l: usize) -> bool {
        self.fields()
            .iter()
            .all(|field| field.iter().flatten().all(|lanes| lanes[l].is_finite()))
    }

    /// Lane `l` as a [`CoupledState`].
    pub fn lane(&self, l: usize) -> CoupledState {
        let get = |field: &LaneVectors<L>, j: usize| -> Vector3 {
            std::array::from_fn(|i| field[j][i][l])
        };
        CoupledState {
            agents: std::array::from_fn(|j| AgentState {
                position: get(&self.position, j),
                velocity: get(&self.velocity, j),
                planned_position: get(&self.planned_position, j),
                planned_velocity: get(&self.planned_velocity, j),
                avoidance: get(&self.avoidance, j),
                interaction: get(&self.interaction, j),
                interaction_weight: get(&self.interaction_weight, j),
            }),
        }
    }

    /// Writes `state` into lane `l`.
    fn set_lane(&mut self, l: usize, state: &CoupledState) {
        for (j, a) in state.agents.iter().enumerate() {
            for i in 0..DIMENSIONS {
                self.position[j][i][l] = a.position[i];
                self.velocity[j][i][l] = a.velocity[i];
                self.planned_position[j][i][l] = a.planned_position[i];
                self.planned_velocity[j][i][l] = a.planned_velocity[i];
                self.avoidance[j][i][l] = a.avoidance[i];
                self.interaction[j][i][l] = a.interaction[i];
                self.interaction_weight[j][i][l] = a.interaction_weight[i];
            }
        }
    }
}

/// One coupled sample of every lane, in the order of docs/model.md §3: r (Eq. 3),
/// spring force from the current positions (Eq. 8), avoidance sensors and
/// filter (Eqs. 12–14), inhibition η from ‖u^A‖, force sensor and u^I with
/// the previous ρ (Eqs. 16–17), dead-zone displacement (Eq. 15), Hebbian
/// update (Eq. 18), then the actual path with F^S/m and the planned path
/// without it (Eqs. 9–11), both with this sample's u^A and u^I.
///
/// The per-sample tables come as separate reference arguments, not in a
/// struct: only a reference that is itself an argument carries LLVM's
/// `noalias`. Inside a struct they did not, the lane loops needed runtime
/// alias checks against the state ("runtime pointer checks needed"), which
/// the loop vectoriser does not add for a trip count as small as L = 8, and
/// the loop of Eqs. (15)–(18) and (9)–(11) stayed scalar (with non-point
/// obstacles). `forcing` is f of Eq. (5),
/// `progress` min(n/T, 1) of Eq. (3), `replay_next` the replayed positions
/// of sample n + 1 relative to the start, if any lane replays.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn step<const L: usize, const UNIT_MASS: bool, const POINTS: bool, O: LaneObserver<L>>(
    c: &Constants<L>,
    s: &mut LaneState<L>,
    sum: &mut LaneSummary<L>,
    forcing: &LaneVectors<L>,
    progress: &Lanes<L>,
    sample: usize,
    replay_next: Option<&LaneVectors<L>>,
    signals: &mut LaneSignals<L>,
    observer: &mut O,
) {
    let before = if O::ACTIVE { Some(*s) } else { None };
    // Eq. (8), from the positions at the start of the sample.
    let mut force = [[0.0; L]; DIMENSIONS];
    for l in 0..L {
        // Component by component (not as arrays), so that the loop
        // vectorises over lanes rather than over coordinates.
        let dx = s.position[0][0][l] - s.position[1][0][l];
        let dy = s.position[0][1][l] - s.position[1][1][l];
        let dz = s.position[0][2][l] - s.position[1][2][l];
        let length = squared_norm(dx, dy, dz).sqrt();
        let scale = spring_scale(c.spring_constant[l], c.rest_length[l], length);
        force[0][l] = dx * scale;
        force[1][l] = dy * scale;
        force[2][l] = dz * scale;
        let squared = squared_norm(force[0][l], force[1][l], force[2][l]);
        sum.peak_force_squared[l] = sum.peak_force_squared[l].max(squared);
    }
    if O::ACTIVE {
        signals.spring_force = force;
    }
    for j in 0..AGENTS {
        let sign = if j == 0 { 1.0 } else { -1.0 };
        // Eqs. (12)–(14).
        // With points only, `nearest` holds δ² (the square root of the
        // smallest is the smallest square root); otherwise δ.
        let mut nearest = [f64::INFINITY; L];
        for obstacle in &c.obstacles {
            if POINTS {
                for l in 0..L {
                    let dx = s.position[j][0][l] - obstacle.centre[0][l];
                    let dy = s.position[j][1][l] - obstacle.centre[1][l];
                    let dz = s.position[j][2][l] - obstacle.centre[2][l];
                    nearest[l] = nearest[l].min(squared_norm(dx, dy, dz));
                }
            } else {
                obstacle.fold_distance(&mut nearest, &s.position[j]);
            }
        }
        let mut near = false;
        for l in 0..L {
            sum.min_obstacle_distance_squared[j][l] =
                sum.min_obstacle_distance_squared[j][l].min(nearest[l]);
            // `<=`: with Θ² underflowing to 0 a touching lane (δ² = 0)
            // still takes the exact path.
            let range = if POINTS {
                c.sensing_range_squared[l]
            } else {
                c.sensing_range[l]
            };
            near |= nearest[l] <= range;
        }
        let mut squares = [0.0; L];
        if near || O::ACTIVE {
            let mut touched = [0.0; L];
            let mut seen = [0.0; L];
            for l in 0..L {
                let distance = if POINTS {
                    nearest[l].sqrt()
                } else {
                    nearest[l]
                };
                touched[l] = touch(distance, c.touch_threshold[l]);
                seen[l] = vision(distance, c.vision_threshold[l]);
                sum.touch_samples[j][l] += touched[l];
                if O::ACTIVE {
                    signals.obstacle_distance[j][l] = distance;
                    signals.touch[j][l] = touched[l];
                    signals.vision[j][l] = seen[l];
                }
            }
            for i in 0..DIMENSIONS {
                for l in 0..L {
                    let drive = avoidance_drive(
                        c.gamma_touch[j][i][l],
                        touched[l],
                        c.gamma_vision[j][i][l],
                        seen[l],
                    );
                    let u = low_pass(
                        c.filter[l],
                        c.one_minus_filter[l],
                        s.avoidance[j][i][l],
                        drive,
                    );
                    s.avoidance[j][i][l] = u;
                    squares[l] = u.mul_add(u, squares[l]);
                }
            }
        } else {
            for i in 0..DIMENSIONS {
                for l in 0..L {
                    // low_pass with the drive of no obstacle in sight.
                    let u = c.filter[l].mul_add(s.avoidance[j][i][l], c.quiet_drive[j][i][l]);
                    s.avoidance[j][i][l] = u;
                    squares[l] = u.mul_add(u, squares[l]);
                }
            }
        }
        // η (docs/model.md §3.4), decided on ‖u^A‖² away from the threshold.
        let mut eta = [0.0; L];
        let mut undecided = false;
        for l in 0..L {
            let (low, high) = (c.epsilon_squared_low[l], c.epsilon_squared_high[l]);
            eta[l] = if squares[l] < low { 1.0 } else { 0.0 };
            undecided |= squares[l] >= low && squares[l] <= high;
        }
        if undecided {
            for l in 0..L {
                eta[l] = inhibition(squares[l].sqrt(), c.inhibition_epsilon[l]);
            }
        }
        if O::ACTIVE {
            signals.eta[j] = eta;
            signals.weights_changed[j] = [false; L];
        }
        // 1 where some coordinate's D is nonzero this sample.
        let mut displaced = [0.0; L];
        // 1 where some coordinate's ρ update is nonzero this sample, and
        // the largest |Δ| of its coordinates: locals, folded into `sum`
        // after the loop. A select on `sum` itself, stored one coordinate
        // earlier, compiled to a masked load (docs/performance.md).
        let mut changed = [0.0; L];
        let mut largest = [0.0f64; L];
        for l in 0..L {
            sum.inhibited_samples[j][l] += 1.0 - eta[l];
        }
        for i in 0..DIMENSIONS {
            for l in 0..L {
                let (a, one_minus_a) = (c.filter[l], c.one_minus_filter[l]);
                let spring = sign * force[i][l];
                // Eqs. (16)–(17) with ρ from before this sample's update.
                let sensed = eta[l] * spring;
                let weight = s.interaction_weight[j][i][l];
                let u_i =
                    interaction_filter(a, one_minus_a, s.interaction[j][i][l], weight, sensed);
                s.interaction[j][i][l] = u_i;
                // Eq. (15) and Eq. (18).
                let (y, y_p) = (s.position[j][i][l], s.planned_position[j][i][l]);
                let raw = y - y_p;
                let displacement = dead_zone_displacement(
                    c.learns[j][i][l] != 0.0,
                    raw,
                    c.displacement_threshold[l],
                    eta[l],
                );
                let change = hebbian_change(c.learning_rate[j][i][l], displacement, sensed);
                s.interaction_weight[j][i][l] =
                    hebbian_update(weight, c.learning_rate[j][i][l], displacement, sensed);
                // A select, not a conditional store, so the loop vectorises.
                changed[l] = if change != 0.0 { 1.0 } else { changed[l] };
                largest[l] = largest[l].max(raw.abs());
                displaced[l] = if displacement != 0.0 {
                    1.0
                } else {
                    displaced[l]
                };
                if O::ACTIVE {
                    signals.raw_displacement[j][i][l] = raw;
                    signals.displacement[j][i][l] = displacement;
                    signals.force[j][i][l] = sensed;
                    signals.weights_changed[j][l] |= change != 0.0;
                }
                // Eqs. (9)–(11): actual path with F^S/m, planned path without.
                let r = goal_ramp(c.start[j][i][l], c.goal[j][i][l], progress[l]);
                let (f, u_a) = (forcing[j][i][l], s.avoidance[j][i][l]);
                let (alpha, beta) = (c.alpha[l], c.beta[l]);
                let push = if UNIT_MASS {
                    spring
                } else {
                    spring / c.mass[j][l]
                };
                let acceleration =
                    dmp_acceleration(alpha, beta, r, y, s.velocity[j][i][l], f) + u_a + u_i + push;
                (s.position[j][i][l], s.velocity[j][i][l]) =
                    integrate(y, s.velocity[j][i][l], acceleration);
                let planned_acceleration =
                    dmp_acceleration(alpha, beta, r, y_p, s.planned_velocity[j][i][l], f)
                        + u_a
                        + u_i;
                (s.planned_position[j][i][l], s.planned_velocity[j][i][l]) =
                    integrate(y_p, s.planned_velocity[j][i][l], planned_acceleration);
            }
        }
        for l in 0..L {
            sum.displacement_samples[j][l] += displaced[l];
            // |Δ| ≥ +0 and the extreme starts at +0: the same maximum as
            // folding each coordinate into `sum` (NaN ignored alike).
            sum.max_abs_displacement[j][l] = sum.max_abs_displacement[j][l].max(largest[l]);
            let before = sum.weights_changed[j][l];
            sum.weights_changed[j][l] = if changed[l] != 0.0 { 1.0 } else { before };
        }
        // A replayed agent (docs/model.md §10) is where its recording says
        // in the next sample, at rest on its planned (= recorded) path.
        if let Some(next) = replay_next {
            for i in 0..DIMENSIONS {
                for l in 0..L {
                    if c.replays[j][l] {
                        let y = c.start[j][i][l] + next[j][i][l];
                        s.position[j][i][l] = y;
                        s.planned_position[j][i][l] = y;
                        s.velocity[j][i][l] = 0.0;
                        s.planned_velocity[j][i][l] = 0.0;
                    }
                }
            }
        }
    }
    if let Some(before) = &before {
        observer.sample(sample, before, s, signals);
    }
}
