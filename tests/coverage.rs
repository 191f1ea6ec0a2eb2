//! Coverage of every interval the summary reports, measured by simulation
//! against known distributions (never against idmp's own output): draws
//! from a negative binomial shaped like fig3d's trials-to-learn (mean 25.7,
//! sd 14.6, skew 1.07, as P's at μ = 0.05), whose mean, median and
//! restricted mean are known in closed form, and from a near-constant
//! count like Q's.
//!
//! The CI tests use a few thousand repetitions and check each measured
//! coverage against what docs/model.md §12 states (within three Monte Carlo
//! standard errors); `cargo test --test coverage -- --ignored --nocapture`
//! measures with 20,000 repetitions and prints the table docs/model.md
//! gives.

use idmp::stats::survival::{KaplanMeier, Observation};
use idmp::stats::{MeanEstimate, Sample, clopper_pearson, sidak_level};
use idmp::sweep::{ADAPTIVE_LEVEL, Adaptive, CellStop, Target};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Gamma, Poisson};
use statrs::distribution::{Discrete, DiscreteCDF, NegativeBinomial};

/// Trials-to-learn drawn as a negative binomial: the failures before `r`
/// successes of probability `p`, as a gamma–Poisson mixture.
#[derive(Clone, Copy)]
struct Counts {
    r: f64,
    p: f64,
}

/// Shaped like fig3d's P at μ = 0.05 (docs/model.md §12 gives its moments).
const P_LIKE: Counts = Counts { r: 3.5, p: 0.12 };

impl Counts {
    fn draw(&self, rng: &mut ChaCha8Rng) -> i64 {
        let lambda = Gamma::new(self.r, (1.0 - self.p) / self.p)
            .unwrap()
            .sample(rng);
        if lambda <= 0.0 {
            return 0;
        }
        Poisson::new(lambda).unwrap().sample(rng) as i64
    }

    fn law(&self) -> NegativeBinomial {
        NegativeBinomial::new(self.r, self.p).unwrap()
    }

    fn mean(&self) -> f64 {
        self.r * (1.0 - self.p) / self.p
    }

    /// The smallest t with P(T > t) ≤ 1/2 (the Kaplan–Meier median's
    /// definition).
    fn median(&self) -> i64 {
        (0..)
            .find(|&t| 1.0 - self.law().cdf(t as u64) <= 0.5)
            .unwrap()
    }

    /// E[min(T, τ)] = Σ_{t<τ} P(T > t).
    fn restricted_mean(&self, tau: i64) -> f64 {
        (0..tau).map(|t| 1.0 - self.law().cdf(t as u64)).sum()
    }

    /// E[T | T ≤ τ]: the mean given convergence under a cap.
    fn mean_below(&self, tau: i64) -> f64 {
        let law = self.law();
        let (mut mass, mut moment) = (0.0, 0.0);
        for t in 0..=tau {
            let p = law.pmf(t as u64);
            mass += p;
            moment += t as f64 * p;
        }
        moment / mass
    }
}

/// Sessions censored at `tau` (the cap minus the window): converged at
/// their count if it is at most τ, else censored there.
fn censored_at(counts: &[i64], tau: i64) -> Vec<Observation> {
    counts
        .iter()
        .map(|&t| Observation {
            time: t.min(tau),
            event: t <= tau,
        })
        .collect()
}

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// The share of `repetitions` in which `covers(rng)` holds, and its Monte
/// Carlo standard error.
fn coverage(
    repetitions: usize,
    seed: u64,
    mut covers: impl FnMut(&mut ChaCha8Rng) -> bool,
) -> (f64, f64) {
    let mut r = rng(seed);
    let hits = (0..repetitions).filter(|_| covers(&mut r)).count();
    let share = hits as f64 / repetitions as f64;
    (share, (share * (1.0 - share) / repetitions as f64).sqrt())
}

fn sample(counts: Counts, n: usize, r: &mut ChaCha8Rng) -> Vec<i64> {
    (0..n).map(|_| counts.draw(r)).collect()
}

/// Each interval type's coverage at `repetitions`: (name, measured, its
/// standard error, the range docs/model.md states).
fn measure(repetitions: usize) -> Vec<(String, f64, f64, (f64, f64))> {
    let mut out = Vec::new();
    let truth = P_LIKE.mean();
    let mut push = |name: &str, (c, se): (f64, f64), stated: (f64, f64)| {
        out.push((name.to_string(), c, se, stated));
    };
    for n in [20, 100] {
        push(
            &format!("student-t of the mean, n = {n}"),
            coverage(repetitions, 1 + n as u64, |r| {
                let s =
                    Sample::new(sample(P_LIKE, n, r).iter().map(|&v| v as f64).collect()).unwrap();
                let (low, high) = s.t_interval(0.95);
                low <= truth && truth <= high
            }),
            if n == 20 { (0.93, 0.95) } else { (0.94, 0.955) },
        );
        push(
            &format!("bootstrap-t of the mean, n = {n} (2000 resamples)"),
            coverage(repetitions / 4, 3 + n as u64, |r| {
                let s =
                    Sample::new(sample(P_LIKE, n, r).iter().map(|&v| v as f64).collect()).unwrap();
                let mut boot = rng(r.random());
                s.bootstrap_t_interval(0.95, 2000, &mut boot)
                    .is_some_and(|(low, high)| low <= truth && truth <= high)
            }),
            (0.94, 0.96),
        );
    }
    // Censored at τ = 25 (a 30-trial cap, window 5): about 44 % censored.
    let tau = 25;
    let median = P_LIKE.median();
    let restricted = P_LIKE.restricted_mean(tau);
    for n in [20, 100] {
        push(
            &format!("Brookmeyer-Crowley of the KM median, n = {n}, censored at 25"),
            coverage(repetitions, 5 + n as u64, |r| {
                let km = KaplanMeier::new(&censored_at(&sample(P_LIKE, n, r), tau));
                match km.median_interval(0.95) {
                    (Some(low), high) => low <= median && high.is_none_or(|high| median <= high),
                    (None, _) => false,
                }
            }),
            (0.96, 0.99),
        );
        push(
            &format!("restricted mean to 25, n = {n}"),
            coverage(repetitions, 7 + n as u64, |r| {
                let km = KaplanMeier::new(&censored_at(&sample(P_LIKE, n, r), tau));
                let i = km
                    .restricted_mean_estimate(tau, false)
                    .unwrap()
                    .interval(0.95);
                i.low <= restricted && restricted <= i.high
            }),
            if n == 20 {
                (0.925, 0.95)
            } else {
                (0.94, 0.955)
            },
        );
    }
    // The converged share: Clopper–Pearson of P(T ≤ 25).
    let share = P_LIKE.law().cdf(tau as u64);
    push(
        "clopper-pearson of the converged share, n = 100",
        coverage(repetitions, 11, |r| {
            let converged = sample(P_LIKE, 100, r).iter().filter(|&&t| t <= tau).count();
            let (low, high) = clopper_pearson(converged as u64, 100, 0.95);
            low <= share && share <= high
        }),
        (0.95, 0.975),
    );
    // Given convergence under the cap, the t interval covers E[T | T ≤ τ],
    // not E[T]: how often it covers the true mean says why it is biased.
    let below = P_LIKE.mean_below(tau);
    push(
        "student-t given convergence covers E[T | T <= 25], n = 100",
        coverage(repetitions, 13, |r| {
            let values: Vec<f64> = sample(P_LIKE, 100, r)
                .into_iter()
                .filter(|&t| t <= tau)
                .map(|t| t as f64)
                .collect();
            let (low, high) = Sample::new(values).unwrap().t_interval(0.95);
            low <= below && below <= high
        }),
        (0.94, 0.96),
    );
    push(
        "student-t given convergence covers E[T] (censored at 25), n = 100",
        coverage(repetitions, 17, |r| {
            let values: Vec<f64> = sample(P_LIKE, 100, r)
                .into_iter()
                .filter(|&t| t <= tau)
                .map(|t| t as f64)
                .collect();
            let (low, high) = Sample::new(values).unwrap().t_interval(0.95);
            low <= truth && truth <= high
        }),
        (0.0, 0.001),
    );
    // Nearly constant, like Q at μ = 0.8 (6 of 50,000 sessions differ):
    // the all-equal bound over 0..95, or the t interval when some differ.
    let one_in = 8000.0;
    let q_mean = 1.0 + 2.0 / one_in;
    push(
        "all-equal bound (or t) of a nearly constant count, n = 100",
        coverage(repetitions, 19, |r| {
            let values: Vec<f64> = (0..100)
                .map(|_| {
                    if r.random::<f64>() < 1.0 / one_in {
                        3.0
                    } else {
                        1.0
                    }
                })
                .collect();
            let s = Sample::new(values).unwrap();
            let e = MeanEstimate::of_values(
                100,
                s.mean(),
                s.standard_deviation(),
                s.all_equal(),
                Some((0.0, 95.0)),
                false,
            )
            .unwrap();
            let i = e.interval(0.95);
            i.low <= q_mean && q_mean <= i.high
        }),
        (0.95, 1.0),
    );
    // Five cells at once (fig3d's five P intervals): each at 95 %, and each
    // at the Šidák level of a family of five.
    for (name, level, stated) in [
        ("five 95 % t intervals jointly, n = 100", 0.95, (0.74, 0.79)),
        (
            "five sidak t intervals jointly, n = 100",
            sidak_level(0.95, 5),
            (0.93, 0.95),
        ),
    ] {
        push(
            name,
            coverage(repetitions / 2, 23, |r| {
                (0..5).all(|_| {
                    let s = Sample::new(sample(P_LIKE, 100, r).iter().map(|&v| v as f64).collect())
                        .unwrap();
                    let (low, high) = s.t_interval(level);
                    low <= truth && truth <= high
                })
            }),
            stated,
        );
    }
    // Adaptive replicates: min 20, max 2000, ±0.5 trials, the rule's own
    // interval of the restricted mean to τ = 95 (the default cap), read when
    // the cell stops.
    let rule = Adaptive {
        min: 20,
        max: 2000,
        target: Target::HalfWidth(0.5),
        futility: 0.1,
    };
    let tau = 95;
    let restricted = P_LIKE.restricted_mean(tau);
    push(
        &format!(
            "adaptive final interval at {} % (min 20, max 2000, +-0.5)",
            ADAPTIVE_LEVEL * 100.0
        ),
        coverage(repetitions / 4, 29, |r| {
            let counts = sample(P_LIKE, 2000, r);
            let observations = censored_at(&counts, tau);
            let end = rule
                .round_ends()
                .into_iter()
                .find(|&end| {
                    rule.verdict([Some(&observations[..end as usize]), None], end, tau, false)
                        .is_some()
                })
                .unwrap();
            assert_ne!(
                rule.verdict([Some(&observations[..end as usize]), None], end, tau, false),
                Some(CellStop::Futile)
            );
            let p = rule.precision(&observations[..end as usize], tau, false);
            let (low, high) = p.interval.unwrap();
            low <= restricted && restricted <= high
        }),
        (0.95, 0.975),
    );
    out
}

fn check(repetitions: usize) {
    let mut failures = Vec::new();
    for (name, measured, se, (low, high)) in measure(repetitions) {
        let ok = measured >= low - 3.0 * se && measured <= high + 3.0 * se;
        if !ok {
            failures.push(format!(
                "{name}: measured {measured:.4} ± {se:.4}, docs/model.md states {low}–{high}"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_interval_delivers_the_coverage_the_docs_state() {
    check(4000);
}

#[test]
fn the_known_distribution_is_shaped_like_fig3ds_p_at_the_smallest_mu() {
    // The moments docs/model.md gives for P at μ = 0.05 (mean 26.7, sd 14.3,
    // skew about 1.1) against this negative binomial's closed forms.
    let (r, p) = (P_LIKE.r, P_LIKE.p);
    let sd = (r * (1.0 - p)).sqrt() / p;
    let skew = (2.0 - p) / (r * (1.0 - p)).sqrt();
    assert!((P_LIKE.mean() - 25.67).abs() < 0.01);
    assert!((sd - 14.6).abs() < 0.05);
    assert!((skew - 1.07).abs() < 0.01);
    // And the sampler draws it.
    let mut r = rng(31);
    let draws = sample(P_LIKE, 200_000, &mut r);
    let mean = draws.iter().sum::<i64>() as f64 / draws.len() as f64;
    assert!((mean - P_LIKE.mean()).abs() < 0.15, "{mean}");
}

/// The table of docs/model.md §12: `cargo test --test coverage --
/// --ignored --nocapture`.
#[test]
#[ignore]
fn measure_coverage_for_the_docs() {
    for (name, measured, se, stated) in measure(20_000) {
        println!("| {name} | {measured:.4} ± {se:.4} | stated {stated:?} |");
    }
}

/// fig3d's five P cells (docs/model.md §12: mean and sd from 50,000
/// sessions per μ) as negative binomials with those moments.
fn fig3d_cells() -> Vec<(f64, Counts)> {
    [
        (0.05, 26.681, 14.27),
        (0.1, 18.927, 12.23),
        (0.2, 13.718, 9.95),
        (0.4, 10.156, 7.59),
        (0.8, 7.095, 5.47),
    ]
    .into_iter()
    .map(|(mu, mean, sd): (f64, f64, f64)| {
        let p = mean / (sd * sd);
        (
            mu,
            Counts {
                r: mean * p / (1.0 - p),
                p,
            },
        )
    })
    .collect()
}

/// The coverage of the restricted mean's interval at `level` read when a
/// cell of `counts` stops under the adaptive schedule (min 20, max 2000,
/// ±0.5 trials judged at `level`), emulated here from the interval's
/// definition.
fn adaptive_coverage(counts: Counts, level: f64, repetitions: usize, seed: u64) -> (f64, f64) {
    let rule = Adaptive {
        min: 20,
        max: 2000,
        target: Target::HalfWidth(0.5),
        futility: 0.0,
    };
    let tau = 95;
    let truth = counts.restricted_mean(tau);
    coverage(repetitions, seed, |r| {
        let observations = censored_at(&sample(counts, 2000, r), tau);
        let interval = |end: u64| {
            KaplanMeier::new(&observations[..end as usize])
                .restricted_mean_estimate(tau, false)
                .unwrap()
                .interval(level)
        };
        let end = rule
            .round_ends()
            .into_iter()
            .find(|&end| end == 2000 || interval(end).half_width() <= 0.5)
            .unwrap();
        let i = interval(end);
        i.low <= truth && truth <= i.high
    })
}

/// How ADAPTIVE_LEVEL was chosen: `cargo test --test coverage --
/// --ignored --nocapture measure_adaptive_levels`.
#[test]
#[ignore]
fn measure_adaptive_levels() {
    for level in [0.95, 0.96, 0.97] {
        for (k, (mu, counts)) in fig3d_cells().into_iter().enumerate() {
            let (c, se) = adaptive_coverage(counts, level, 4000, 100 + k as u64);
            println!("| {level} | mu = {mu} | {c:.4} ± {se:.4} |");
        }
    }
}

#[test]
fn the_adaptive_rules_interval_covers_at_least_95_percent_in_every_fig3d_cell() {
    let mut failures = Vec::new();
    for (k, (mu, counts)) in fig3d_cells().into_iter().enumerate() {
        let (c, se) = adaptive_coverage(counts, ADAPTIVE_LEVEL, 600, 200 + k as u64);
        // docs/model.md §12: measured ≥ 0.95 at 4000 runs; here 600 runs.
        if c < 0.95 - 3.0 * se {
            failures.push(format!("mu = {mu}: {c:.4} ± {se:.4}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn bootstrap_bounds_are_computed_to_below_the_printed_digit() {
    // One P-like sample of 100; its bootstrap-t bounds over 24 seeds with
    // the resamples the summary takes (idmp::sweep::bootstrap_resamples):
    // their standard deviation must be within BOOTSTRAP_PRECISION (0.02
    // trials; printed to 0.1), measured, with room for the estimate's own
    // error (a sd from 24 values is within ±30 % with 95 %).
    let mut r = rng(41);
    let s = Sample::new(
        sample(P_LIKE, 100, &mut r)
            .iter()
            .map(|&v| v as f64)
            .collect(),
    )
    .unwrap();
    let se = s.standard_deviation() / 10.0;
    let resamples = idmp::sweep::bootstrap_resamples(se, 100).unwrap();
    let spread = |resamples: usize| {
        let bounds: Vec<(f64, f64)> = (0..24)
            .map(|seed| {
                s.bootstrap_t_interval(0.95, resamples, &mut rng(1000 + seed))
                    .unwrap()
            })
            .collect();
        let sd = |v: Vec<f64>| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
        };
        (
            sd(bounds.iter().map(|b| b.0).collect()),
            sd(bounds.iter().map(|b| b.1).collect()),
        )
    };
    let (low, high) = spread(resamples);
    let limit = idmp::sweep::BOOTSTRAP_PRECISION * 1.3;
    assert!(
        low <= limit && high <= limit,
        "{resamples} resamples: Monte Carlo sd of the bounds {low:.4}, {high:.4} (limit {limit})"
    );
    // 2000 resamples (0.2.0's count) leave noise in the printed digit.
    let (low, high) = spread(2000);
    assert!(low.max(high) > 0.05, "at 2000: {low:.4}, {high:.4}");
}
