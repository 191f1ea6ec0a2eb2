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
        let half = self.t_half_width(level);
        let m = self.mean();
        (m - half, m + half)
    }

    /// Half width of [`Sample::t_interval`]: t_{(1+level)/2, n−1}·sd/√n.
    /// Cost: O(n).
    pub fn t_half_width(&self, level: f64) -> f64 {
        let n = self.values.len() as f64;
        let t = StudentsT::new(0.0, 1.0, n - 1.0)
            .map(|d| d.inverse_cdf((1.0 + level) / 2.0))
            .unwrap_or(f64::NAN);
        t * self.standard_deviation() / n.sqrt()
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

/// The most frequent of `values` (the smallest of equally frequent ones)
/// and how often it occurs; None when empty. Cost: O(n log n).
pub fn mode(values: &[f64]) -> Option<(f64, u64)> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut best: Option<(f64, u64)> = None;
    for run in sorted.chunk_by(|a, b| a == b) {
        if best.is_none_or(|(_, count)| run.len() as u64 > count) {
            best = Some((run[0], run.len() as u64));
        }
    }
    best
}

/// Clopper–Pearson ("exact") two-sided interval at `level` of a binomial
/// share, `successes` of `trials` (≥ 1): the shares p for which neither
/// tail of Binomial(trials, p) at `successes` falls below (1 − level)/2.
/// With every trial a success it is [((1 − level)/2)^(1/trials), 1]: 100
/// equal values out of 100 bound the share of other values by 3.6 %.
pub fn clopper_pearson(successes: u64, trials: u64, level: f64) -> (f64, f64) {
    use statrs::function::beta::inv_beta_reg;
    let tail = (1.0 - level) / 2.0;
    let (x, n) = (successes as f64, trials as f64);
    let low = if successes == 0 {
        0.0
    } else {
        inv_beta_reg(x, n - x + 1.0, tail)
    };
    let high = if successes >= trials {
        1.0
    } else {
        inv_beta_reg(x + 1.0, n - x, 1.0 - tail)
    };
    (low, high)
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

    /// P(X ≥ x) or P(X ≤ x) for X ~ Binomial(n, p), summed term by term.
    fn binomial_tail(n: u64, p: f64, x: u64, upper: bool) -> f64 {
        let mut total = 0.0;
        for k in 0..=n {
            if (upper && k >= x) || (!upper && k <= x) {
                let ln_choose: f64 = (1..=k).map(|i| ((n - k + i) as f64 / i as f64).ln()).sum();
                total += (ln_choose + k as f64 * p.ln() + (n - k) as f64 * (1.0 - p).ln()).exp();
            }
        }
        total
    }

    #[test]
    fn clopper_pearson_ends_leave_each_tail_its_share() {
        for (x, n) in [(1, 10), (7, 10), (37, 50), (99, 100), (3, 4)] {
            let (low, high) = clopper_pearson(x, n, 0.95);
            let share = x as f64 / n as f64;
            assert!(low < share && share < high);
            assert!(
                (binomial_tail(n, low, x, true) - 0.025).abs() < 1e-9,
                "{x}/{n}"
            );
            assert!(
                (binomial_tail(n, high, x, false) - 0.025).abs() < 1e-9,
                "{x}/{n}"
            );
        }
        // All equal: the closed form (1 − level)/2 to the power 1/n.
        for n in [2, 20, 100, 2000] {
            let (low, high) = clopper_pearson(n, n, 0.95);
            assert!((low - 0.025f64.powf(1.0 / n as f64)).abs() < 1e-12, "{n}");
            assert_eq!(high, 1.0);
        }
        assert_eq!(clopper_pearson(0, 5, 0.95).0, 0.0);
    }

    #[test]
    fn mode_is_the_most_frequent_value_and_the_smaller_of_a_tie() {
        assert_eq!(mode(&[3.0, 1.0, 3.0, 2.0]), Some((3.0, 2)));
        assert_eq!(mode(&[2.0, 1.0, 1.0, 2.0]), Some((1.0, 2)));
        assert_eq!(mode(&[5.0; 4]), Some((5.0, 4)));
        assert_eq!(mode(&[]), None);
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
