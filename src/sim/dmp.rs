//! The modified DMP of Eqs. (1)–(6): goal ramp, canonical system, kernels
//! and the forcing term f, precomputed per session.

use super::equations::{dmp_acceleration, goal_ramp, integrate, ramp_progress};
use super::params::{AgentSpec, DIMENSIONS, Kernels, Parameters, PerAgent, Vector3};

/// σ(x)(1 − σ(x)) for the logistic σ, computed without overflow for any x
/// (it equals `e^{−|x|}/(1 + e^{−|x|})²`, symmetric in x).
#[inline]
fn logistic_slope(x: f64) -> f64 {
    let e = (-x.abs()).exp();
    e / ((1.0 + e) * (1.0 + e))
}

/// Eq. (4) Euler-integrated per sample (docs/model.md §2): ξ(0) = 1,
/// `ξ(n+1) = ξ(n) − α_ξ·σ(n)(1 − σ(n))` with σ(n) = logistic(α_ξ(T − n)).
/// Returns ξ(0..samples).
pub fn canonical_phase(parameters: &Parameters, samples: usize) -> Vec<f64> {
    let ramp = parameters.ramp_samples as f64;
    let mut xi = Vec::with_capacity(samples);
    let mut value = 1.0;
    for n in 0..samples {
        xi.push(value);
        value -= parameters.alpha_xi * logistic_slope(parameters.alpha_xi * (ramp - n as f64));
    }
    xi
}

/// Eq. (6): kernel activations ψ_i(n) = exp(−(n/T − c_i)²/(2σ_i²)).
pub fn kernel_activations(kernels: &Kernels, sample: usize, ramp_samples: usize) -> Vec<f64> {
    let t = sample as f64 / ramp_samples as f64;
    kernels
        .centres
        .iter()
        .zip(&kernels.widths)
        .map(|(&c, &w)| {
            let u = t - c;
            (-(u * u) / (2.0 * w * w)).exp()
        })
        .collect()
}

/// Eq. (5): `f = α_w·Σψ_i ω_i ξ / Σψ_i` for one coordinate at one sample.
/// Returns 0 when there are no kernels or all activations underflow.
pub fn forcing_at(parameters: &Parameters, activations: &[f64], weights: &[f64], xi: f64) -> f64 {
    let total: f64 = activations.iter().sum();
    if total == 0.0 {
        return 0.0;
    }
    let weighted: f64 = activations
        .iter()
        .zip(weights)
        .map(|(p, w)| p * w * xi)
        .sum();
    parameters.alpha_w * weighted / total
}

/// Forcing term f of Eq. (5) for both agents, every coordinate and every
/// sample of a trial: `table[n][agent][coordinate]`. f depends only on n and
/// the weights, so it is computed once per session. Cost: O(samples·kernels).
#[derive(Clone, Debug, PartialEq)]
pub struct ForcingTable {
    /// f per sample, agent and coordinate.
    pub values: Vec<PerAgent<Vector3>>,
}

impl ForcingTable {
    /// Builds the table for `agents` over `parameters.trial_samples` samples.
    pub fn new(parameters: &Parameters, kernels: &Kernels, agents: &PerAgent<AgentSpec>) -> Self {
        let samples = parameters.trial_samples;
        let xi = canonical_phase(parameters, samples);
        let values = (0..samples)
            .map(|n| {
                let activations = kernel_activations(kernels, n, parameters.ramp_samples);
                std::array::from_fn(|j| {
                    std::array::from_fn(|i| {
                        forcing_at(parameters, &activations, &agents[j].weights[i], xi[n])
                    })
                })
            })
            .collect();
        Self { values }
    }
}

/// Position of one agent on its *uncoupled planned path* after `samples`
/// integration steps from its start (docs/model.md §5): only its DMP
/// (Eqs. 1–6, semi-implicit Euler, dt = 1 sample), no spring, no sensors,
/// no learning; [`lone_path`]'s row `samples`. Cost: O(samples·kernels).
pub fn uncoupled_path_position(
    parameters: &Parameters,
    kernels: &Kernels,
    agent: &AgentSpec,
    samples: usize,
) -> Vector3 {
    let path = lone_path(
        parameters,
        kernels,
        agent.start,
        agent.goal,
        &agent.weights,
        samples + 1,
    );
    path[samples]
}

/// The lone DMP (Eqs. 1–6, semi-implicit Euler, no spring, sensors or
/// learning) from `start` to `goal` with `weights`: y(n) for n = 0..samples−1,
/// y(0) = start. The whole path in one pass, O(samples·kernels).
pub fn lone_path(
    parameters: &Parameters,
    kernels: &Kernels,
    start: Vector3,
    goal: Vector3,
    weights: &[Vec<f64>; DIMENSIONS],
    samples: usize,
) -> Vec<Vector3> {
    let xi = canonical_phase(parameters, samples);
    let mut position = start;
    let mut velocity = [0.0; DIMENSIONS];
    let mut path = Vec::with_capacity(samples);
    for (n, &phase) in xi.iter().enumerate() {
        path.push(position);
        let activations = kernel_activations(kernels, n, parameters.ramp_samples);
        let progress = ramp_progress(n, parameters.ramp_samples);
        for i in 0..DIMENSIONS {
            let r = goal_ramp(start[i], goal[i], progress);
            let f = forcing_at(parameters, &activations, &weights[i], phase);
            let acceleration = dmp_acceleration(
                parameters.alpha,
                parameters.beta,
                r,
                position[i],
                velocity[i],
                f,
            );
            (position[i], velocity[i]) = integrate(position[i], velocity[i], acceleration);
        }
    }
    path
}
