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

use super::dmp::ForcingTable;
use super::equations::{
    avoidance_drive, dead_zone_displacement, dmp_acceleration, goal_ramp, hebbian_change,
    hebbian_update, inhibition, integrate, interaction_filter, low_pass, ramp_progress,
    spring_scale, squared_norm, touch, vision,
};
use super::equations::{box_distance, cylinder_distance, sphere_distance};
use super::params::{AgentKind, DIMENSIONS, Obstacle, Parameters, Scenario, Shape, Vector3};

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
pub type LaneVectors<const L: usize> = [[Lanes<L>; DIMENSIONS]; 2];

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
    pub agents: [AgentState; 2],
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
    pub start: [Vector3; 2],
    /// This trial's (shifted) goals g.
    pub goal: [Vector3; 2],
    /// μ per agent and coordinate (0 in the control trial).
    pub learning_rate: [Vector3; 2],
}

/// Per-lane constants of the sessions in the lanes.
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
    mass: [Lanes<L>; 2],
    /// Whether the agent replays a recording.
    replays: [[bool; L]; 2],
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

/// Shape kinds, as bits of [`LaneObstacle::kinds`].
const POINT: u8 = 1;
const SPHERE: u8 = 2;
const CUBOID: u8 = 4;
const CYLINDER: u8 = 8;

/// One obstacle slot, per lane (docs/model.md §9).
#[derive(Clone)]
struct LaneObstacle<const L: usize> {
    centre: [Lanes<L>; DIMENSIONS],
    /// The shape kind of each lane.
    kind: [u8; L],
    /// R of a sphere or cylinder (0 for a point).
    radius: Lanes<L>,
    /// h of a box.
    half_sizes: [Lanes<L>; DIMENSIONS],
    /// H of a cylinder.
    half_height: Lanes<L>,
    /// The kinds present among the lanes (OR of `kind`), so the kernel
    /// takes one shape's loop when the lanes agree.
    kinds: u8,
}

impl<const L: usize> LaneObstacle<L> {
    fn far_away() -> Self {
        Self {
            centre: [[FAR_AWAY; L]; DIMENSIONS],
            kind: [POINT; L],
            radius: [0.0; L],
            half_sizes: [[0.0; L]; DIMENSIONS],
            half_height: [0.0; L],
            kinds: POINT,
        }
    }

    /// Puts `obstacle` into lane `l`.
    fn set(&mut self, l: usize, obstacle: &Obstacle) {
        let (kind, radius, half_sizes, half_height) = match obstacle.shape {
            Shape::Point => (POINT, 0.0, [0.0; DIMENSIONS], 0.0),
            Shape::Sphere { radius } => (SPHERE, radius, [0.0; DIMENSIONS], 0.0),
            Shape::Cuboid { half_sizes } => (CUBOID, 0.0, half_sizes, 0.0),
            Shape::Cylinder {
                radius,
                half_height,
            } => (CYLINDER, radius, [0.0; DIMENSIONS], half_height),
        };
        for i in 0..DIMENSIONS {
            self.centre[i][l] = obstacle.centre[i];
            self.half_sizes[i][l] = half_sizes[i];
        }
        self.kind[l] = kind;
        self.radius[l] = radius;
        self.half_height[l] = half_height;
        self.kinds = self.kind.iter().fold(0, |k, &x| k | x);
    }

    /// Folds this obstacle's δ (docs/model.md §9) from the positions `p`
    /// into `nearest`, lane by lane: one shape's loop when the lanes agree
    /// (a point is a sphere of radius 0, exactly), else a per-lane choice.
    #[inline(always)]
    fn fold_distance(&self, nearest: &mut Lanes<L>, p: &[Lanes<L>; DIMENSIONS]) {
        let round = self.kinds & !(POINT | SPHERE) == 0;
        #[inline(always)]
        fn fold<const L: usize>(
            nearest: &mut Lanes<L>,
            p: &[Lanes<L>; DIMENSIONS],
            centre: &[Lanes<L>; DIMENSIONS],
            distance: impl Fn(usize, [f64; 3]) -> f64,
        ) {
            for l in 0..L {
                let d = [
                    p[0][l] - centre[0][l],
                    p[1][l] - centre[1][l],
                    p[2][l] - centre[2][l],
                ];
                nearest[l] = nearest[l].min(distance(l, d));
            }
        }
        let sphere = |l: usize, d| sphere_distance(d, self.radius[l]);
        let cuboid = |l: usize, d| {
            let h = [
                self.half_sizes[0][l],
                self.half_sizes[1][l],
                self.half_sizes[2][l],
            ];
            box_distance(d, h)
        };
        let cylinder = |l: usize, d| cylinder_distance(d, self.radius[l], self.half_height[l]);
        let c = &self.centre;
        match self.kinds {
            _ if round => fold(nearest, p, c, sphere),
            CUBOID => fold(nearest, p, c, cuboid),
            CYLINDER => fold(nearest, p, c, cylinder),
            _ => fold(nearest, p, c, |l, d| match self.kind[l] {
                CUBOID => cuboid(l, d),
                CYLINDER => cylinder(l, d),
                _ => sphere(l, d),
            }),
        }
    }
}

/// The integrated state, per agent, coordinate and lane.
#[derive(Clone, Copy)]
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

/// What every lane sensed in one sample; filled only for an active
/// observer.
#[derive(Clone, Copy)]
pub struct LaneSignals<const L: usize> {
    /// F^S on P (Q's is its negative).
    spring_force: [Lanes<L>; DIMENSIONS],
    obstacle_distance: [Lanes<L>; 2],
    touch: [Lanes<L>; 2],
    vision: [Lanes<L>; 2],
    eta: [Lanes<L>; 2],
    raw_displacement: LaneVectors<L>,
    displacement: LaneVectors<L>,
    force: LaneVectors<L>,
    weights_changed: [[bool; L]; 2],
}

impl<const L: usize> LaneSignals<L> {
    fn new() -> Self {
        let zero = [[[0.0; L]; DIMENSIONS]; 2];
        Self {
            spring_force: [[0.0; L]; DIMENSIONS],
            obstacle_distance: [[f64::INFINITY; L]; 2],
            touch: [[0.0; L]; 2],
            vision: [[0.0; L]; 2],
            eta: [[0.0; L]; 2],
            raw_displacement: zero,
            displacement: zero,
            force: zero,
            weights_changed: [[false; L]; 2],
        }
    }

    /// Lane `l`'s signals, P then Q.
    pub fn lane(&self, l: usize) -> [AgentSignals; 2] {
        std::array::from_fn(|j| {
            let sign = if j == 0 { 1.0 } else { -1.0 };
            AgentSignals {
                spring_force: std::array::from_fn(|i| sign * self.spring_force[i][l]),
                obstacle_distance: self.obstacle_distance[j][l],
                touch: self.touch[j][l] != 0.0,
                vision: self.vision[j][l],
                eta: self.eta[j][l],
                raw_displacement: std::array::from_fn(|i| self.raw_displacement[j][i][l]),
                displacement: std::array::from_fn(|i| self.displacement[j][i][l]),
                force: std::array::from_fn(|i| self.force[j][i][l]),
                weights_changed: self.weights_changed[j][l],
            }
        })
    }
}

/// Receives every sample of every lane. With `ACTIVE = false` (the `()`
/// observer) the kernel computes no signals and makes no call: it costs
/// nothing.
pub trait LaneObserver<const L: usize> {
    /// Whether the kernel fills signals and calls [`LaneObserver::sample`].
    const ACTIVE: bool;
    /// Called after sample `sample` with the state before and after it.
    fn sample(
        &mut self,
        sample: usize,
        before: &LaneState<L>,
        after: &LaneState<L>,
        signals: &LaneSignals<L>,
    );
}

impl<const L: usize> LaneObserver<L> for () {
    const ACTIVE: bool = false;
    fn sample(&mut self, _: usize, _: &LaneState<L>, _: &LaneState<L>, _: &LaneSignals<L>) {}
}

/// Per-trial figures, per agent and lane; extremes kept squared.
#[derive(Clone, Copy)]
pub struct LaneSummary<const L: usize> {
    peak_force_squared: Lanes<L>,
    touch_samples: [Lanes<L>; 2],
    /// δ², or δ itself when `distance_squared` is false.
    min_obstacle_distance_squared: [Lanes<L>; 2],
    /// Whether the trial ran with point obstacles only (distances squared).
    distance_squared: bool,
    max_abs_displacement: [Lanes<L>; 2],
    /// 1 once some ρ update was nonzero.
    weights_changed: [Lanes<L>; 2],
    /// Samples with η = 0 (Eq. 15: the agent is inhibited).
    inhibited_samples: [Lanes<L>; 2],
    /// Samples with D ≠ 0 in some coordinate (Eq. 15).
    displacement_samples: [Lanes<L>; 2],
}

impl<const L: usize> LaneSummary<L> {
    fn new() -> Self {
        Self {
            peak_force_squared: [0.0; L],
            touch_samples: [[0.0; L]; 2],
            min_obstacle_distance_squared: [[f64::INFINITY; L]; 2],
            distance_squared: true,
            max_abs_displacement: [[0.0; L]; 2],
            weights_changed: [[0.0; L]; 2],
            inhibited_samples: [[0.0; L]; 2],
            displacement_samples: [[0.0; L]; 2],
        }
    }

    /// Largest ‖F^S‖ of lane `l` over the trial, N.
    pub fn peak_force(&self, l: usize) -> f64 {
        self.peak_force_squared[l].sqrt()
    }

    /// Samples with A_T = 1 of agent `j` in lane `l`.
    pub fn touch_samples(&self, j: usize, l: usize) -> u32 {
        self.touch_samples[j][l] as u32
    }

    /// Smallest δ of agent `j` in lane `l` (∞ without obstacles).
    pub fn min_obstacle_distance(&self, j: usize, l: usize) -> f64 {
        let extreme = self.min_obstacle_distance_squared[j][l];
        if self.distance_squared {
            extreme.sqrt()
        } else {
            extreme
        }
    }

    /// Largest |Δ_i| of agent `j` in lane `l`.
    pub fn max_abs_displacement(&self, j: usize, l: usize) -> f64 {
        self.max_abs_displacement[j][l]
    }

    /// Whether some ρ update of agent `j` in lane `l` was nonzero.
    pub fn weights_changed(&self, j: usize, l: usize) -> bool {
        self.weights_changed[j][l] != 0.0
    }

    /// Samples in which agent `j` of lane `l` was inhibited (η = 0, Eq. 15).
    pub fn inhibited_samples(&self, j: usize, l: usize) -> u32 {
        self.inhibited_samples[j][l] as u32
    }

    /// Samples in which some coordinate of agent `j`'s D (Eq. 15) in lane
    /// `l` was nonzero.
    pub fn displacement_samples(&self, j: usize, l: usize) -> u32 {
        self.displacement_samples[j][l] as u32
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
    for j in 0..2 {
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
                sum.weights_changed[j][l] = if change != 0.0 {
                    1.0
                } else {
                    sum.weights_changed[j][l]
                };
                sum.max_abs_displacement[j][l] = sum.max_abs_displacement[j][l].max(raw.abs());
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

/// The lane engine: per-lane constants, state and per-sample tables of L
/// sessions that share a trial length and an obstacle count.
pub struct Engine<const L: usize> {
    constants: Constants<L>,
    state: LaneState<L>,
    /// f of Eq. (5) per sample.
    forcing: Vec<LaneVectors<L>>,
    /// min(n/T, 1) per sample.
    progress: Vec<Lanes<L>>,
    /// Replayed positions relative to the start per sample (row
    /// min(n, N − 1) minus row 0); empty until some lane replays.
    replay: Vec<LaneVectors<L>>,
    samples: usize,
    /// The last sample's signals, written only for an active observer.
    signals: Box<LaneSignals<L>>,
    /// Per lane, the forcing table (by address) and T its tables hold.
    loaded: [Option<(usize, usize)>; L],
}

fn set_vector<const L: usize>(target: &mut LaneVectors<L>, l: usize, values: [Vector3; 2]) {
    for j in 0..2 {
        for i in 0..DIMENSIONS {
            target[j][i][l] = values[j][i];
        }
    }
}

impl<const L: usize> Engine<L> {
    /// An engine for trials of `samples` samples with up to `obstacles`
    /// obstacles; every lane parked.
    pub fn new(samples: usize, obstacles: usize) -> Self {
        let zero = [[[0.0; L]; DIMENSIONS]; 2];
        let ones = [1.0; L];
        let mut engine = Self {
            constants: Constants {
                alpha: ones,
                beta: ones,
                spring_constant: ones,
                rest_length: ones,
                filter: ones,
                one_minus_filter: [0.0; L],
                quiet_drive: zero,
                touch_threshold: ones,
                vision_threshold: ones,
                displacement_threshold: ones,
                inhibition_epsilon: ones,
                epsilon_squared_low: ones,
                epsilon_squared_high: ones,
                sensing_range_squared: ones,
                sensing_range: ones,
                mass: [ones; 2],
                replays: [[false; L]; 2],
                gamma_touch: zero,
                gamma_vision: zero,
                learns: zero,
                learning_rate: zero,
                start: zero,
                goal: zero,
                obstacles: vec![LaneObstacle::far_away(); obstacles],
            },
            state: LaneState {
                position: zero,
                velocity: zero,
                planned_position: zero,
                planned_velocity: zero,
                avoidance: zero,
                interaction: zero,
                interaction_weight: zero,
            },
            forcing: vec![zero; samples],
            replay: Vec::new(),
            progress: vec![[0.0; L]; samples],
            samples,
            signals: Box::new(LaneSignals::new()),
            loaded: [None; L],
        };
        for l in 0..L {
            engine.park(l);
        }
        engine
    }

    /// Loads `scenario`'s constants and `forcing` into lane `l`. The
    /// scenario must have this engine's trial length and at most its
    /// obstacle count.
    pub fn load(&mut self, l: usize, scenario: &Scenario, forcing: &ForcingTable) {
        debug_assert_eq!(scenario.parameters.trial_samples, self.samples);
        debug_assert!(scenario.obstacles.len() <= self.constants.obstacles.len());
        self.load_parameters(l, &scenario.parameters);
        let c = &mut self.constants;
        let agents = &scenario.agents;
        for j in 0..2 {
            c.mass[j][l] = match agents[j].kind {
                AgentKind::Rigid => f64::INFINITY,
                _ => agents[j].mass,
            };
            c.replays[j][l] = matches!(agents[j].kind, AgentKind::Replay { .. });
            for i in 0..DIMENSIONS {
                c.learns[j][i][l] = if agents[j].learns[i] { 1.0 } else { 0.0 };
                c.gamma_touch[j][i][l] = agents[j].gamma_touch[i];
                c.gamma_vision[j][i][l] = agents[j].gamma_vision[i];
                c.quiet_drive[j][i][l] = c.one_minus_filter[l]
                    * avoidance_drive(
                        agents[j].gamma_touch[i],
                        0.0,
                        agents[j].gamma_vision[i],
                        0.0,
                    );
            }
        }
        let far = Obstacle::point([FAR_AWAY; DIMENSIONS]);
        for (k, obstacle) in c.obstacles.iter_mut().enumerate() {
            obstacle.set(l, scenario.obstacles.get(k).unwrap_or(&far));
        }
        if agents.iter().any(|a| a.kind.replay_offset(0).is_some()) {
            let zero = [[[0.0; L]; DIMENSIONS]; 2];
            self.replay.resize(self.samples, zero);
            for (n, row) in self.replay.iter_mut().enumerate() {
                let offsets = agents
                    .each_ref()
                    .map(|a| a.kind.replay_offset(n).unwrap_or_default());
                set_vector(row, l, offsets);
            }
        }
        let ramp = scenario.parameters.ramp_samples;
        // Sessions of one sweep cell share their forcing table: a lane that
        // holds it already skips the strided copy.
        let key = (std::ptr::from_ref(forcing) as usize, ramp);
        if self.loaded[l] == Some(key) {
            return;
        }
        self.loaded[l] = Some(key);
        let tables = self.forcing.iter_mut().zip(&mut self.progress);
        for (n, ((f, progress), values)) in tables.zip(&forcing.values).enumerate() {
            set_vector(f, l, *values);
            progress[l] = ramp_progress(n, ramp);
        }
    }

    fn load_parameters(&mut self, l: usize, p: &Parameters) {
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
        c.epsilon_squared_low[l] = epsilon_squared * (1.0 - MARGIN);
        c.epsilon_squared_high[l] = epsilon_squared * (1.0 + MARGIN);
        let range = p.touch_threshold.max(p.vision_threshold);
        c.sensing_range_squared[l] = range * range * (1.0 + MARGIN);
        c.sensing_range[l] = range;
    }

    /// Puts lane `l` at rest at the trial's starts, filters empty, ρ set
    /// to `interaction_weight`.
    pub fn begin_trial(&mut self, l: usize, setup: &TrialSetup, interaction_weight: [Vector3; 2]) {
        let c = &mut self.constants;
        set_vector(&mut c.start, l, setup.start);
        set_vector(&mut c.goal, l, setup.goal);
        set_vector(&mut c.learning_rate, l, setup.learning_rate);
        let state = CoupledState {
            agents: std::array::from_fn(|j| {
                AgentState::at_rest(setup.start[j], interaction_weight[j])
            }),
        };
        self.state.set_lane(l, &state);
    }

    /// Writes `state` into lane `l` (for stepping from a chosen state).
    pub fn set_state(&mut self, l: usize, state: &CoupledState) {
        self.state.set_lane(l, state);
    }

    /// The current state, every lane.
    pub fn state(&self) -> &LaneState<L> {
        &self.state
    }

    /// Parks an idle lane in a benign state: the default (stable)
    /// parameters, unit mass, its agents at rest the rest length apart, no
    /// obstacles, nothing learning. Its last session's f keeps driving it, a bounded
    /// input to a stable system, so it neither diverges nor decays into
    /// subnormal numbers while the other lanes finish. (Zeroing f would
    /// cost a strided pass over the whole forcing table.)
    pub fn park(&mut self, l: usize) {
        self.load_parameters(l, &Parameters::default());
        let half = self.constants.rest_length[l] / 2.0;
        let rest = [[0.0, half, 0.0], [0.0, -half, 0.0]];
        let setup = TrialSetup {
            start: rest,
            goal: rest,
            learning_rate: [[0.0; DIMENSIONS]; 2],
        };
        self.begin_trial(l, &setup, [[0.0; DIMENSIONS]; 2]);
        for (mass, replays) in self
            .constants
            .mass
            .iter_mut()
            .zip(&mut self.constants.replays)
        {
            mass[l] = 1.0;
            replays[l] = false;
        }
        // Far from its last session's obstacles, it keeps no lane on the
        // sensing path.
        let far = Obstacle::point([FAR_AWAY; DIMENSIONS]);
        for obstacle in &mut self.constants.obstacles {
            obstacle.set(l, &far);
        }
    }

    /// Runs samples `range` of the current trial of every lane and returns
    /// their figures. Cost: O(samples · obstacles · L).
    #[inline(always)]
    pub fn run<O: LaneObserver<L>>(
        &mut self,
        range: std::ops::Range<usize>,
        observer: &mut O,
    ) -> LaneSummary<L> {
        let mut summary = LaneSummary::new();
        let unit_mass = self.constants.mass.iter().flatten().all(|m| *m == 1.0);
        let points = self.constants.obstacles.iter().all(|o| o.kinds == POINT);
        summary.distance_squared = points;
        let replays = self.constants.replays.iter().flatten().any(|r| *r);
        let last = self.samples.saturating_sub(1);
        for n in range {
            let forcing = &self.forcing[n];
            let progress = &self.progress[n];
            let replay_next = replays.then(|| &self.replay[(n + 1).min(last)]);
            let (c, s, signals) = (&self.constants, &mut self.state, &mut *self.signals);
            match (unit_mass, points) {
                (true, true) => step::<L, true, true, O>(
                    c,
                    s,
                    &mut summary,
                    forcing,
                    progress,
                    n,
                    replay_next,
                    signals,
                    observer,
                ),
                (true, false) => step::<L, true, false, O>(
                    c,
                    s,
                    &mut summary,
                    forcing,
                    progress,
                    n,
                    replay_next,
                    signals,
                    observer,
                ),
                (false, true) => step::<L, false, true, O>(
                    c,
                    s,
                    &mut summary,
                    forcing,
                    progress,
                    n,
                    replay_next,
                    signals,
                    observer,
                ),
                (false, false) => step::<L, false, false, O>(
                    c,
                    s,
                    &mut summary,
                    forcing,
                    progress,
                    n,
                    replay_next,
                    signals,
                    observer,
                ),
            }
        }
        summary
    }
}

/// One coupled sample `sample` of a single pair from `state` (L = 1), with
/// the trial's `setup`: state in, state out, and what each agent sensed.
/// Cost: O(trial_samples) to load the forcing table, then one sample.
pub fn coupled_step(
    scenario: &Scenario,
    forcing: &ForcingTable,
    setup: &TrialSetup,
    state: CoupledState,
    sample: usize,
) -> (CoupledState, [AgentSignals; 2]) {
    struct Last(Option<(CoupledState, [AgentSignals; 2])>);
    impl LaneObserver<1> for Last {
        const ACTIVE: bool = true;
        fn sample(&mut self, _: usize, _: &LaneState<1>, after: &LaneState<1>, s: &LaneSignals<1>) {
            self.0 = Some((after.lane(0), s.lane(0)));
        }
    }
    let mut engine = Engine::<1>::new(scenario.parameters.trial_samples, scenario.obstacles.len());
    engine.load(0, scenario, forcing);
    engine.begin_trial(0, setup, [[0.0; DIMENSIONS]; 2]);
    engine.set_state(0, &state);
    let mut last = Last(None);
    engine.run(sample..sample + 1, &mut last);
    last.0.expect("one sample observed")
}
