//! Weights from a demonstration (docs/model.md, "Weights from a
//! demonstration"): the least-squares fit of the forcing term f of Eq. (5)
//! to a recorded path, read backwards through the semi-implicit Euler, and
//! the fit's error against the lone DMP it gives. Pure: rows in, weights out.

use nalgebra::{DMatrix, DVector};

use super::dmp::{canonical_phase, kernel_activations};
use super::equations::{dmp_acceleration, goal_ramp, ramp_progress};
use super::params::{DIMENSIONS, Kernels, Parameters, Vector3};

/// The kernels a fit uses: `count` evenly spaced centres of width `width`,
/// or 1/count when no width is given (a fixed 0.1 with many kernels makes
/// the regressors numerically rank-deficient).
pub fn fit_kernels(count: usize, width: Option<f64>) -> Kernels {
    Kernels::evenly_spaced(count, width.unwrap_or(1.0 / count.max(1) as f64))
}

/// Fewest rows a demonstration needs: T + 2 (the ramp and one more step).
pub fn minimum_rows(parameters: &Parameters) -> usize {
    parameters.ramp_samples + 2
}

/// The fit of one coordinate.
#[derive(Clone, Debug, PartialEq)]
pub struct CoordinateFit {
    /// ω_i, one per kernel.
    pub weights: Vec<f64>,
    /// RMS of |y_lone(n) − y_d(n)|, cm.
    pub rms: f64,
    /// Largest |y_lone(n) − y_d(n)|, cm.
    pub max: f64,
    /// Samples the error is taken over: min(N, trial length).
    pub samples: usize,
}

/// The fit of all three coordinates of one demonstration.
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    /// Start s used for the ramp and the lone DMP, cm.
    pub start: Vector3,
    /// Goal g used for the ramp and the lone DMP, cm.
    pub goal: Vector3,
    /// Per coordinate x, y, z.
    pub coordinates: [CoordinateFit; DIMENSIONS],
}

impl Fit {
    /// The fitted weights per coordinate, as an agent's weights.
    pub fn weights(&self) -> [Vec<f64>; DIMENSIONS] {
        std::array::from_fn(|i| self.coordinates[i].weights.clone())
    }
}

/// Why a fit cannot be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Fewer rows than T + 2.
    #[error(
        "has {rows} samples (5 ms each, after resampling), fewer than T + 2 = {needed}; record at least {needed} samples or lower parameters.ramp_samples"
    )]
    TooShort {
        /// Rows given.
        rows: usize,
        /// Rows needed.
        needed: usize,
    },
    /// No kernels.
    #[error("needs at least one kernel")]
    NoKernels,
    /// λ < 0 or not finite.
    #[error("lambda must be a finite number >= 0, got {0}")]
    Lambda(f64),
}

/// The targets f*(n), n = 0..M−1, M = min(N, trial length) − 1, of one
/// coordinate: the semi-implicit Euler read backwards,
/// `f*(n) = (z_d(n+1) − z_d(n)) − α(β(r(n) − y_d(n)) − z_d(n))` with
/// z_d(0) = 0 and z_d(n) = y_d(n) − y_d(n−1).
pub fn targets(parameters: &Parameters, path: &[f64], start: f64, goal: f64) -> Vec<f64> {
    let m = path.len().min(parameters.trial_samples).saturating_sub(1);
    let velocity = |n: usize| if n == 0 { 0.0 } else { path[n] - path[n - 1] };
    (0..m)
        .map(|n| {
            let r = goal_ramp(start, goal, ramp_progress(n, parameters.ramp_samples));
            let z = velocity(n);
            let acceleration = velocity(n + 1) - z;
            acceleration - dmp_acceleration(parameters.alpha, parameters.beta, r, path[n], z, 0.0)
        })
        .collect()
}

/// The regressors Φ(n, i) = α_w·ξ(n)·ψ_i(n)/Σ_k ψ_k(n) for n = 0..rows−1
/// (a row of zeros where every ψ underflows, as f = 0 there).
pub fn regressors(parameters: &Parameters, kernels: &Kernels, rows: usize) -> DMatrix<f64> {
    let xi = canonical_phase(parameters, rows);
    let mut phi = DMatrix::zeros(rows, kernels.len());
    for (n, &phase) in xi.iter().enumerate() {
        let activations = kernel_activations(kernels, n, parameters.ramp_samples);
        let total: f64 = activations.iter().sum();
        if total == 0.0 {
            continue;
        }
        for (i, psi) in activations.iter().enumerate() {
            phi[(n, i)] = parameters.alpha_w * phase * psi / total;
        }
    }
    phi
}

/// ω minimising ‖Φω − f*‖² + λ‖ω‖² (sums over samples), by SVD:
/// ω = V·diag(σ/(σ² + λ))·Uᵀf*. With λ = 0, singular values below
/// max(σ)·max(rows, kernels)·ε count as zero (the minimum-norm solution).
pub fn least_squares(phi: &DMatrix<f64>, targets: &[f64], lambda: f64) -> Vec<f64> {
    let svd = phi.clone().svd(true, true);
    let (Some(u), Some(v_t)) = (&svd.u, &svd.v_t) else {
        unreachable!("SVD asked for U and Vᵀ");
    };
    let b = DVector::from_column_slice(targets);
    let largest = svd.singular_values.iter().copied().fold(0.0, f64::max);
    let tolerance = largest * phi.nrows().max(phi.ncols()) as f64 * f64::EPSILON;
    let projected = u.transpose() * b;
    let scaled = DVector::from_iterator(
        svd.singular_values.len(),
        svd.singular_values
            .iter()
            .zip(projected.iter())
            .map(|(&s, &p)| {
                let factor = if lambda > 0.0 {
                    s / (s * s + lambda)
                } else if s > tolerance {
                    1.0 / s
                } else {
                    0.0
                };
                factor * p
            }),
    );
    (v_t.transpose() * scaled).iter().copied().collect()
}

pub use super::dmp::lone_path;

/// Fits every coordinate of `rows` (y_d, one row per 5 ms sample) from
/// `start` to `goal` with ridge `lambda` (0: plain least squares), and
/// measures RMS and max |y_lone(n) − y_d(n)| over n = 0..min(N, trial
/// length)−1. Cost: O(M·kernels²) for the SVD per coordinate.
pub fn fit_demonstration(
    parameters: &Parameters,
    kernels: &Kernels,
    rows: &[Vector3],
    start: Vector3,
    goal: Vector3,
    lambda: f64,
) -> Result<Fit, FitError> {
    let needed = minimum_rows(parameters);
    if rows.len() < needed {
        return Err(FitError::TooShort {
            rows: rows.len(),
            needed,
        });
    }
    if kernels.is_empty() {
        return Err(FitError::NoKernels);
    }
    if !(lambda.is_finite() && lambda >= 0.0) {
        return Err(FitError::Lambda(lambda));
    }
    let samples = rows.len().min(parameters.trial_samples);
    let phi = regressors(parameters, kernels, samples - 1);
    let weights: [Vec<f64>; DIMENSIONS] = std::array::from_fn(|i| {
        let path: Vec<f64> = rows.iter().map(|r| r[i]).collect();
        let f = targets(parameters, &path, start[i], goal[i]);
        least_squares(&phi, &f, lambda)
    });
    let lone = lone_path(parameters, kernels, start, goal, &weights, samples);
    let coordinates = std::array::from_fn(|i| {
        let mut squares = 0.0;
        let mut max: f64 = 0.0;
        for (y, d) in lone.iter().zip(rows) {
            let e = (y[i] - d[i]).abs();
            squares += e * e;
            max = max.max(e);
        }
        CoordinateFit {
            weights: weights[i].clone(),
            rms: (squares / samples as f64).sqrt(),
            max,
            samples,
        }
    });
    Ok(Fit {
        start,
        goal,
        coordinates,
    })
}
