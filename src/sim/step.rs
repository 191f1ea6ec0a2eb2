//! One coupled sample of both agents (SPEC.md §3): spring (Eq. 8),
//! avoidance (Eqs. 12–14), inhibition, force and displacement sensors
//! (Eqs. 15–17), Hebbian learning (Eq. 18) and the actual and planned paths
//! (Eqs. 9–11), integrated by semi-implicit Euler with dt = 1 sample.

use super::dmp::{ForcingTable, goal_ramp};
use super::params::{AgentSpec, DIMENSIONS, Parameters, Vector3};

/// The integrated state of one agent. The caller owns it; a step takes it by
/// value and returns the next one.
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
            velocity: [0.0; DIMENSIONS],
            planned_position: start,
            planned_velocity: [0.0; DIMENSIONS],
            avoidance: [0.0; DIMENSIONS],
            interaction: [0.0; DIMENSIONS],
            interaction_weight,
        }
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        [
            self.position,
            self.velocity,
            self.planned_position,
            self.planned_velocity,
            self.avoidance,
            self.interaction,
            self.interaction_weight,
        ]
        .iter()
        .flatten()
        .all(|v| v.is_finite())
    }
}

/// Both agents, P then Q.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CoupledState {
    /// P (index 0) and Q (index 1).
    pub agents: [AgentState; 2],
}

/// What one agent sensed in one sample (values of steps 2–7 of SPEC.md §3).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AgentSignals {
    /// F^S of Eq. (8) acting on this agent, N.
    pub spring_force: Vector3,
    /// δ of Eqs. (12)–(13): distance to the nearest obstacle, cm (∞ without obstacles).
    pub obstacle_distance: f64,
    /// A_T of Eq. (12).
    pub touch: bool,
    /// A_V of Eq. (13), SPEC reading `1 − δ/Θ_V` inside the visual field.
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

/// Everything that stays fixed during one trial.
#[derive(Clone, Copy, Debug)]
pub struct TrialContext<'a> {
    /// Global constants.
    pub parameters: &'a Parameters,
    /// Agents' masses, Γ and learning masks.
    pub agents: &'a [AgentSpec; 2],
    /// Point obstacles.
    pub obstacles: &'a [Vector3],
    /// Forcing term f per sample (Eq. 5).
    pub forcing: &'a ForcingTable,
    /// μ per agent and coordinate for this trial (0 in the control trial).
    pub learning_rate: [Vector3; 2],
    /// This trial's (shifted) starts s.
    pub start: [Vector3; 2],
    /// This trial's (shifted) goals g.
    pub goal: [Vector3; 2],
}

/// Eq. (8): spring force on P, `F^S_P = k·(diff/L)·(d − L)` with
/// diff = y_P − y_Q, L = |diff|; the force on Q is its negative. At L = 0 the
/// direction is undefined and the result is NaN (caught as divergence).
#[inline]
pub fn spring_force(parameters: &Parameters, p: &Vector3, q: &Vector3) -> Vector3 {
    let diff: Vector3 = std::array::from_fn(|i| p[i] - q[i]);
    let length = (diff[0] * diff[0] + diff[1] * diff[1] + diff[2] * diff[2]).sqrt();
    let scale = parameters.spring_constant * (parameters.rest_length - length) / length;
    std::array::from_fn(|i| diff[i] * scale)
}

/// δ of Eqs. (12)–(13): Euclidean distance from `position` to the nearest of
/// `obstacles`; ∞ when there are none.
#[inline]
pub fn nearest_obstacle_distance(position: &Vector3, obstacles: &[Vector3]) -> f64 {
    obstacles
        .iter()
        .map(|o| {
            let d: Vector3 = std::array::from_fn(|i| position[i] - o[i]);
            d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        })
        .fold(f64::INFINITY, f64::min)
        .sqrt()
}

/// One coupled sample `n` of both agents, in the order of SPEC.md §3:
/// r (Eq. 3), spring force from the current positions (Eq. 8), avoidance
/// sensors and filter (Eqs. 12–14), inhibition η from ‖u^A‖, force sensor and
/// u^I with the previous ρ (Eqs. 16–17), dead-zone displacement (Eq. 15),
/// Hebbian update (Eq. 18, no dt factor), then the actual path with F^S/m and
/// the planned path without it (Eqs. 9–11), both with this sample's u^A, u^I.
pub fn coupled_step(
    state: CoupledState,
    context: &TrialContext<'_>,
    sample: usize,
) -> (CoupledState, [AgentSignals; 2]) {
    let parameters = context.parameters;
    let filter = parameters.filter;
    let positions = [state.agents[0].position, state.agents[1].position];
    let force_p = spring_force(parameters, &positions[0], &positions[1]);
    let forces = [force_p, force_p.map(|v| -v)];
    let forcing = &context.forcing.values[sample];

    let mut next = state;
    let mut signals = [AgentSignals::default(); 2];
    for j in 0..2 {
        let spec = &context.agents[j];
        let agent = &mut next.agents[j];
        let out = &mut signals[j];
        out.spring_force = forces[j];

        // Eqs. (12)–(14): touch, vision (SPEC: 1 − δ/Θ_V) and the filter.
        let distance = nearest_obstacle_distance(&agent.position, context.obstacles);
        let touch = distance < parameters.touch_threshold;
        let vision = if distance < parameters.vision_threshold {
            1.0 - distance / parameters.vision_threshold
        } else {
            0.0
        };
        let touch_value = if touch { 1.0 } else { 0.0 };
        for i in 0..DIMENSIONS {
            agent.avoidance[i] = filter * agent.avoidance[i]
                + (1.0 - filter)
                    * (spec.gamma_touch[i] * touch_value + spec.gamma_vision[i] * vision);
        }
        out.obstacle_distance = distance;
        out.touch = touch;
        out.vision = vision;

        // Inhibition (SPEC §3.4): one η per agent from the magnitude of u^A.
        let avoidance_norm = agent.avoidance.iter().map(|v| v * v).sum::<f64>().sqrt();
        let eta = if avoidance_norm < parameters.inhibition_epsilon {
            1.0
        } else {
            0.0
        };
        out.eta = eta;

        for i in 0..DIMENSIONS {
            // Eqs. (16)–(17) with ρ from before this sample's update.
            let force = eta * forces[j][i];
            agent.interaction[i] = filter * agent.interaction[i]
                + (1.0 - filter) * agent.interaction_weight[i] * force;
            // Eq. (15), dead zone per coordinate (SPEC §3.6).
            let raw = agent.position[i] - agent.planned_position[i];
            let displacement = if spec.learns[i] && raw.abs() > parameters.displacement_threshold {
                eta * raw
            } else {
                0.0
            };
            // Eq. (18), per sample, no dt factor.
            let change = context.learning_rate[j][i] * displacement * force;
            agent.interaction_weight[i] += change;
            out.weights_changed |= change != 0.0;
            out.raw_displacement[i] = raw;
            out.displacement[i] = displacement;
            out.force[i] = force;

            // Eqs. (9)–(11): actual path with F^S/m, planned path without it.
            let r = goal_ramp(
                context.start[j][i],
                context.goal[j][i],
                sample,
                parameters.ramp_samples,
            );
            // Summed left to right in the order SPEC.md §3.8 writes them.
            let (f, u_a, u_i) = (forcing[j][i], agent.avoidance[i], agent.interaction[i]);
            let acceleration = parameters.alpha
                * (parameters.beta * (r - agent.position[i]) - agent.velocity[i])
                + f
                + u_a
                + u_i
                + forces[j][i] / spec.mass;
            agent.velocity[i] += acceleration;
            agent.position[i] += agent.velocity[i];
            let planned_acceleration = parameters.alpha
                * (parameters.beta * (r - agent.planned_position[i]) - agent.planned_velocity[i])
                + f
                + u_a
                + u_i;
            agent.planned_velocity[i] += planned_acceleration;
            agent.planned_position[i] += agent.planned_velocity[i];
        }
    }
    (next, signals)
}
