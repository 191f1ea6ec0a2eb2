//! Statistics of trials-to-learn: a [`Sample`] of at least two finite
//! values, its mean, standard deviation, Student-t and bootstrap intervals.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Uniform};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// At least two finite values; checked once on construction.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    values: Vec<f64>,
}

impl Sample {
    /// `None` unless there are ≥ 2 values, all finite. Cost: O(n).
    pub fn new(values: Vec<f64>) -> Option<Self> {
        (values.len() >= 2 && values.iter().all(|v| v.is_finite())).then_some(Self { values })
    }

    /// The values.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Never true (a sample has ≥ 2 values); present for API symmetry.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Arithmetic mean. Cost: O(n).
    pub fn mean(&self) -> f64 {
        mean(&self.values)
    }

    /// Sample standard deviation (n − 1 in the denominator). Cost: O(n).
    pub fn standard_deviation(&self) -> f64 {
        let m = self.mean();
        let squares: f64 = self.values.iter().map(|v| (v - m) * (v - m)).sum();
        (squares / (self.values.len() - 1) as f64).sqrt()
    }

    /// Two-sided Student-t confidence interval of the mean at `level`
    /// (e.g. 0.95): mean ± t_{(1+level)/2, n−1}·sd/√n. Cost: O(n).
    pub fn t_interval(&self, level: f64) -> (f64, f64) {
        let n = self.values.len() as f64;
        let t = StudentsT::new(0.0, 1.0, n - 1.0)
            .map(|d| d.inverse_cdf((1.0 + level) / 2.0))
            .unwrap_or(f64::NAN);
        let half = t * self.standard_deviation() / n.sqrt();
        let m = self.mean();
        (m - half, m + half)
    }

    /// Percentile bootstrap interval of the mean at `level` from
    /// `resamples` resamples drawn by ChaCha8 seeded with `seed`, so it is
    /// reproducible. Cost: O(resamples · n) time, O(resamples) memory.
    pub fn bootstrap_interval(&self, level: f64, resamples: usize, seed: u64) -> (f64, f64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let pick = Uniform::new(0, self.values.len()).expect("a sample is not empty");
        let mut means: Vec<f64> = (0..resamples.max(1))
            .map(|_| {
                let total: f64 = (0..self.values.len())
                    .map(|_| self.values[pick.sample(&mut rng)])
                    .sum();
                total / self.values.len() as f64
            })
            .collect();
        means.sort_by(f64::total_cmp);
        let tail = (1.0 - level) / 2.0;
        (quantile(&means, tail), quantile(&means, 1.0 - tail))
    }
}

/// Mean of `values` (NaN when empty). Cost: O(n).
pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// Linear-interpolation quantile (type 7) of sorted `values`. Cost: O(1).
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let position = p.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let low = position.floor() as usize;
    let high = position.ceil() as usize;
    sorted[low] + (sorted[high] - sorted[low]) * (position - low as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_needs_two_finite_values() {
        assert!(Sample::new(vec![1.0]).is_none());
        assert!(Sample::new(vec![1.0, f64::NAN]).is_none());
        assert!(Sample::new(vec![1.0, 2.0]).is_some());
    }

    #[test]
    fn t_interval_of_two_values_uses_t_one_degree() {
        // n = 2: sd = |a − b|/√2, t_{0.975,1} = tan(π·0.475) = 12.7062…
        let s = Sample::new(vec![1.0, 3.0]).unwrap();
        let t = (std::f64::consts::PI * 0.475).tan();
        let half = t * 2f64.sqrt() / 2f64.sqrt();
        let (low, high) = s.t_interval(0.95);
        assert!((low - (2.0 - half)).abs() < 1e-9 && (high - (2.0 + half)).abs() < 1e-9);
    }

    #[test]
    fn bootstrap_of_a_constant_is_that_constant() {
        let s = Sample::new(vec![4.0; 10]).unwrap();
        assert_eq!(s.bootstrap_interval(0.95, 500, 1), (4.0, 4.0));
        let varied = Sample::new((0..50).map(f64::from).collect()).unwrap();
        let (low, high) = varied.bootstrap_interval(0.95, 2000, 7);
        assert!(low < varied.mean() && varied.mean() < high);
        assert_eq!(
            (low, high),
            varied.bootstrap_interval(0.95, 2000, 7),
            "seeded"
        );
    }
}
