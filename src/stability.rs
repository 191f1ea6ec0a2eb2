//! Appendix A: fixed points, linearised oscillators (A.5) and critical
//! damping of the coupled pair, with the misprints corrected as in docs/model.md §6,
//! and a numerical 12×12 linearisation to check them against.

use nalgebra::{Complex, DMatrix};

use crate::sim::equations::{dmp_acceleration, spring_force};
use crate::sim::{AGENTS, PerAgent, Vector3};

/// The parameters of Appendix A: equal masses m, f = 0, r = g, goals on the
/// y axis at ±a/2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabilityInput {
    /// α of Eq. (1).
    pub alpha: f64,
    /// β of Eq. (1).
    pub beta: f64,
    /// k of Eq. (8), N/cm.
    pub spring_constant: f64,
    /// d of Eq. (8), cm.
    pub rest_length: f64,
    /// a: separation of the two goals along y, cm.
    pub goal_separation: f64,
    /// m of Eq. (7), both agents.
    pub mass: f64,
}

/// One damped oscillator `q̈ = −ω² q − c q̇` of (A.5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Oscillator {
    /// Name of the coordinate: R_x, R_y, R_z, r_x, r_y or r_z.
    pub name: &'static str,
    /// ω², per sample².
    pub stiffness: f64,
    /// c, per sample (always α here).
    pub damping: f64,
}

impl Oscillator {
    /// Roots of λ² + cλ + ω² = 0, the oscillator's two eigenvalues.
    pub fn eigenvalues(&self) -> [Complex<f64>; 2] {
        let discriminant =
            Complex::new(self.damping * self.damping - 4.0 * self.stiffness, 0.0).sqrt();
        let half = Complex::new(-self.damping / 2.0, 0.0);
        [half + discriminant / 2.0, half - discriminant / 2.0]
    }
}

/// Closed forms of Appendix A (docs/model.md §6).
#[derive(Clone, Debug, PartialEq)]
pub struct StabilityReport {
    /// The input.
    pub input: StabilityInput,
    /// (A.3) FP1: `r_y* = (a·m·α·β + 2dk)/(2mαβ + 4k)`, always stable.
    pub fp1: f64,
    /// (A.4) FP2: `r_y* = (a·m·α·β − 2dk)/(2mαβ + 4k)`, present iff a·m·α·β < 2dk; unstable.
    pub fp2: Option<f64>,
    /// (A.5), corrected: R_x, R_y, R_z, r_x, r_y, r_z.
    pub oscillators: [Oscillator; 6],
    /// β_c for R: α/4.
    pub beta_critical_centre: f64,
    /// β_c^y = (mα² − 8k)/(4mα); positive only if α > √(8k/m).
    pub beta_critical_y: f64,
    /// β_c^{x,z} = β_c^y/2 + (1/8)√(…) (docs/model.md: the printed β_c^y is a misprint).
    pub beta_critical_xz: f64,
    /// √(8k/m): the smallest α with a positive β_c^y.
    pub alpha_minimum: f64,
}

impl StabilityReport {
    /// Evaluates every closed form. Cost: O(1).
    pub fn new(input: StabilityInput) -> Self {
        let StabilityInput {
            alpha,
            beta,
            spring_constant: k,
            rest_length: d,
            goal_separation: a,
            mass: m,
        } = input;
        let pull = a * m * alpha * beta;
        let denominator = 2.0 * m * alpha * beta + 4.0 * k;
        let fp1 = (pull + 2.0 * d * k) / denominator;
        let fp2 = (pull < 2.0 * d * k).then(|| (pull - 2.0 * d * k) / denominator);
        let centre = alpha * beta;
        let along = (m * alpha * beta + 2.0 * k) / m;
        let across = alpha * beta * a * (m * alpha * beta + 2.0 * k) / (pull + 2.0 * d * k);
        let oscillator = |name, stiffness| Oscillator {
            name,
            stiffness,
            damping: alpha,
        };
        let beta_critical_y = (m * alpha * alpha - 8.0 * k) / (4.0 * m * alpha);
        let a2 = alpha * alpha;
        let root = ((a * m * m * a2 * a2 - 16.0 * a * k * m * a2
            + 32.0 * d * k * m * a2
            + 64.0 * a * k * k)
            / (a * m * m * a2))
            .sqrt();
        Self {
            input,
            fp1,
            fp2,
            oscillators: [
                oscillator("R_x", centre),
                oscillator("R_y", centre),
                oscillator("R_z", centre),
                oscillator("r_x", across),
                oscillator("r_y", along),
                oscillator("r_z", across),
            ],
            beta_critical_centre: alpha / 4.0,
            beta_critical_y,
            beta_critical_xz: beta_critical_y / 2.0 + root / 8.0,
            alpha_minimum: (8.0 * k / m).sqrt(),
        }
    }

    /// All twelve closed-form eigenvalues.
    pub fn eigenvalues(&self) -> Vec<Complex<f64>> {
        self.oscillators
            .iter()
            .flat_map(|o| o.eigenvalues())
            .collect()
    }
}

/// Continuous-time vector field of the coupled pair of Appendix A with the
/// simulation's own spring (Eq. 8): state `[y_P, z_P, y_Q, z_Q]` (12 values),
/// f = 0, r = g, no sensors.
pub fn vector_field(input: &StabilityInput, state: &[f64]) -> Vec<f64> {
    let goals = goals(input);
    let position = |j: usize| -> Vector3 { std::array::from_fn(|i| state[6 * j + i]) };
    let force_p = spring_force(
        input.spring_constant,
        input.rest_length,
        position(0),
        position(1),
    );
    let mut rate = vec![0.0; 12];
    for j in 0..AGENTS {
        let sign = if j == 0 { 1.0 } else { -1.0 };
        for i in 0..3 {
            let y = state[6 * j + i];
            let z = state[6 * j + 3 + i];
            rate[6 * j + i] = z;
            rate[6 * j + 3 + i] = dmp_acceleration(input.alpha, input.beta, goals[j][i], y, z, 0.0)
                + sign * force_p[i] / input.mass;
        }
    }
    rate
}

fn goals(input: &StabilityInput) -> PerAgent<Vector3> {
    let half = input.goal_separation / 2.0;
    [[0.0, half, 0.0], [0.0, -half, 0.0]]
}

/// The 12-dimensional state at a fixed point with relative coordinate
/// r_y* (agents at ±r_y* on the y axis, at rest).
pub fn fixed_point_state(relative_y: f64) -> Vec<f64> {
    let mut state = vec![0.0; 12];
    state[1] = relative_y;
    state[7] = -relative_y;
    state
}

/// Central-difference Jacobian of [`vector_field`] at `state` (step 1e-6).
/// Cost: 24 field evaluations.
pub fn numerical_jacobian(input: &StabilityInput, state: &[f64]) -> DMatrix<f64> {
    central_jacobian(|x| vector_field(input, x), state)
}

/// Central-difference Jacobian (step 1e-6) of `map` at `state`.
fn central_jacobian(map: impl Fn(&[f64]) -> Vec<f64>, state: &[f64]) -> DMatrix<f64> {
    let step = 1e-6;
    let n = state.len();
    let mut jacobian = DMatrix::zeros(n, n);
    for column in 0..n {
        let mut plus = state.to_vec();
        let mut minus = state.to_vec();
        plus[column] += step;
        minus[column] -= step;
        let (fp, fm) = (map(&plus), map(&minus));
        for row in 0..n {
            jacobian[(row, column)] = (fp[row] - fm[row]) / (2.0 * step);
        }
    }
    jacobian
}

/// Eigenvalues of the numerically linearised system at `state`
/// (nalgebra's real Schur decomposition). Cost: O(12³).
pub fn numerical_eigenvalues(input: &StabilityInput, state: &[f64]) -> Vec<Complex<f64>> {
    eigenvalues(numerical_jacobian(input, state))
}

/// Iterations of one Schur decomposition before the tolerance is loosened:
/// a 12×12 matrix converges in a few dozen; the repeated eigenvalues of a
/// critically damped DMP (β = α/4) may never meet f64::EPSILON, and 100,000
/// iterations at each tolerance made the stability pre-check 70 % of a large
/// grid's `plan`.
const MAX_SCHUR_ITERATIONS: usize = 1_000;

/// Eigenvalues of `matrix` by a real Schur decomposition with a bounded
/// number of iterations (nalgebra's unbounded one can loop forever on
/// some matrices), loosening the tolerance if it does not converge; NaN
/// if it never does.
pub fn eigenvalues(matrix: DMatrix<f64>) -> Vec<Complex<f64>> {
    let n = matrix.nrows();
    for eps in [f64::EPSILON, 1e-14, 1e-12, 1e-10] {
        if let Some(schur) =
            nalgebra::linalg::Schur::try_new(matrix.clone(), eps, MAX_SCHUR_ITERATIONS)
        {
            return schur.complex_eigenvalues().iter().copied().collect();
        }
    }
    vec![Complex::new(f64::NAN, f64::NAN); n]
}

/// One sample of the simulation's integration of [`vector_field`]: the
/// semi-implicit Euler step with dt = 1 sample (velocity first, then
/// position with the new velocity; Eq. 1 as in the kernel).
pub fn sampled_step(input: &StabilityInput, state: &[f64]) -> Vec<f64> {
    let rate = vector_field(input, state);
    let mut next = state.to_vec();
    for j in 0..AGENTS {
        for i in 0..3 {
            let (y, z) = crate::sim::equations::integrate(
                state[6 * j + i],
                state[6 * j + 3 + i],
                rate[6 * j + 3 + i],
            );
            next[6 * j + i] = y;
            next[6 * j + 3 + i] = z;
        }
    }
    next
}

/// Eigenvalues of the one-sample update linearised at `state` (central
/// differences of [`sampled_step`], nalgebra's Schur decomposition): the
/// sampled system is stable there when all lie inside the unit circle.
pub fn sampled_eigenvalues(input: &StabilityInput, state: &[f64]) -> Vec<Complex<f64>> {
    eigenvalues(central_jacobian(|x| sampled_step(input, x), state))
}

/// Largest real part of `eigenvalues` (continuous time: < 0 is stable).
pub fn largest_real_part(eigenvalues: &[Complex<f64>]) -> f64 {
    eigenvalues
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Largest modulus of `eigenvalues` (sampled: < 1 is stable).
pub fn spectral_radius(eigenvalues: &[Complex<f64>]) -> f64 {
    eigenvalues.iter().map(|l| l.norm()).fold(0.0, f64::max)
}

/// Why `input` is not a system Appendix A describes, if it is not: every
/// value finite, α, β, k, d, m > 0 and a ≥ 0; the flag named.
pub fn check_input(input: &StabilityInput) -> Result<(), String> {
    let fields = [
        ("--alpha", input.alpha, true),
        ("--beta", input.beta, true),
        ("--k", input.spring_constant, true),
        ("--d", input.rest_length, true),
        ("--a", input.goal_separation, false),
        ("--m", input.mass, true),
    ];
    for (flag, value, positive) in fields {
        let ok = value.is_finite() && if positive { value > 0.0 } else { value >= 0.0 };
        if !ok {
            return Err(format!(
                "{flag} must be a finite number {} 0, got {value}",
                if positive { ">" } else { ">=" }
            ));
        }
    }
    Ok(())
}

/// Largest distance between each closed-form eigenvalue and its nearest
/// unused numerical one (greedy matching). Cost: O(n²).
pub fn eigenvalue_mismatch(closed_form: &[Complex<f64>], numerical: &[Complex<f64>]) -> f64 {
    let mut unused: Vec<Complex<f64>> = numerical.to_vec();
    let mut worst: f64 = 0.0;
    for expected in closed_form {
        let Some((index, distance)) = unused
            .iter()
            .enumerate()
            .map(|(i, v)| (i, (v - expected).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
        else {
            return f64::INFINITY;
        };
        worst = worst.max(distance);
        unused.swap_remove(index);
    }
    worst
}
