//! Per (grid cell, agent) statistics of a sweep, accumulated from the rows
//! of `sessions.parquet` and written to `summary.parquet` (docs/model.md
//! §11 defines each, with the sessions it describes and its measured
//! coverage). Memory is O(cells × distinct counts), whatever the number of
//! sessions: counts are kept as histograms, other values as moments.

use polars::prelude::*;
use rayon::prelude::*;
use serde_json::Value;

use super::adaptive::{Adaptive, CellStop, Precision};
use crate::jitter::stream_rng;
use crate::sim::{AGENT_NAMES, AgentStatus};
use crate::stats::survival::{KaplanMeier, Observation};
use crate::stats::{Counts, Interval, MeanEstimate, Moments, Sample, clopper_pearson, sidak_level};
use crate::tables::columns;

/// Confidence level of every interval (the simultaneous ones: jointly).
pub const LEVEL: f64 = 0.95;
/// Purpose tag of the bootstrap streams (ASCII "boots"): stream 2c + j is
/// the bootstrap of (cell c, agent j), apart from every session's draws.
pub const BOOTSTRAP_PURPOSE: u64 = 0x0062_6f6f_7473;
/// The Monte Carlo standard deviation, in trials, that the bootstrap-t
/// bounds are computed to (printed to 0.1 trial, so the printed digit is
/// not noise; a test measures it over seeds).
pub const BOOTSTRAP_PRECISION: f64 = 0.02;
/// Fewest bootstrap resamples.
pub const BOOTSTRAP_MIN_RESAMPLES: usize = 2000;
/// Most draws (resamples × n) one group's bootstrap may take; beyond, it is
/// left out (null, with a note): the t interval is as good at such n.
pub const BOOTSTRAP_MAX_DRAWS: u64 = 200_000_000;
/// The Monte Carlo standard deviation of a bootstrap-t bound is about
/// `BOOTSTRAP_SPREAD`·se/√resamples (measured: 2.7 for normal data, more
/// for skewed; 4 is conservative).
const BOOTSTRAP_SPREAD: f64 = 4.0;

/// Resamples for a bootstrap-t interval of a mean with standard error
/// `standard_error` over `n` values: enough that each bound's Monte Carlo
/// standard deviation is within [`BOOTSTRAP_PRECISION`]; None beyond
/// [`BOOTSTRAP_MAX_DRAWS`].
pub fn bootstrap_resamples(standard_error: f64, n: usize) -> Option<usize> {
    let wanted = (BOOTSTRAP_SPREAD * standard_error / BOOTSTRAP_PRECISION).powi(2);
    let resamples = (wanted.ceil().min(1e12) as usize).max(BOOTSTRAP_MIN_RESAMPLES);
    ((resamples as u64).saturating_mul(n as u64) <= BOOTSTRAP_MAX_DRAWS).then_some(resamples)
}

/// One (session, agent) row of `sessions.parquet`, as the summary reads it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SessionRow {
    /// Its status.
    pub status: AgentStatus,
    /// Trials-to-learn (converged rows).
    pub trials_to_learn: Option<i64>,
    /// Where it is censored (not_converged and diverged rows).
    pub censored_at: Option<i64>,
    /// Some learning trial changed ρ.
    pub weights_changed: bool,
    /// Share of the learning trials' samples with η = 0.
    pub inhibited_share_learning: Option<f64>,
    /// Share of the learning trials' samples with D ≠ 0.
    pub displacement_share_learning: Option<f64>,
    /// Peak force of the control trial.
    pub peak_force_control: Option<f64>,
    /// Peak force of the final trial.
    pub peak_force_final: Option<f64>,
    /// Touch samples of the control trial.
    pub touch_samples_control: Option<i64>,
    /// Touch samples of the final trial.
    pub touch_samples_final: Option<i64>,
}

impl SessionRow {
    /// The row's censored time (None for a not_learning row).
    pub fn observation(&self) -> Option<Observation> {
        match self.status {
            AgentStatus::Converged => Some(Observation {
                time: self.trials_to_learn?,
                event: true,
            }),
            AgentStatus::NotConverged | AgentStatus::Diverged => Some(Observation {
                time: self.censored_at?,
                event: false,
            }),
            AgentStatus::NotLearning => None,
        }
    }
}

/// What is kept of the sessions of one (cell, agent) group.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GroupSummary {
    /// Sessions in the group.
    pub n: u64,
    /// Sessions that did not converge within the cap.
    pub not_converged: u64,
    /// Sessions that diverged.
    pub diverged: u64,
    /// Sessions in which the agent cannot learn.
    pub not_learning: u64,
    /// Trials-to-learn of the converged sessions.
    pub converged: Counts,
    /// Censoring times of the learning sessions that did not converge.
    pub censored: Counts,
    /// Learning sessions whose ρ never moved.
    pub weights_unchanged: u64,
    /// Inhibited share of the learning trials, per learning session.
    pub inhibited_share_learning: Moments,
    /// D ≠ 0 share of the learning trials, per learning session.
    pub displacement_share_learning: Moments,
    /// Peak force before, after, and after − before, over the sessions
    /// with both trials (did not diverge).
    pub peak_force: [Moments; 3],
    /// Touch samples before, after, and after − before, likewise.
    pub touch_samples: [Moments; 3],
    /// Sessions (with both trials) that touched in the control trial.
    pub touched_control: u64,
    /// … of which touched no more in the final trial.
    pub touches_cleared: u64,
}

impl GroupSummary {
    /// Adds one row. Cost: O(log distinct counts).
    pub fn add(&mut self, row: &SessionRow) {
        self.n += 1;
        match row.status {
            AgentStatus::Converged => self.converged.push(row.trials_to_learn.unwrap_or_default()),
            AgentStatus::NotConverged => self.not_converged += 1,
            AgentStatus::Diverged => self.diverged += 1,
            AgentStatus::NotLearning => self.not_learning += 1,
        }
        if !matches!(
            row.status,
            AgentStatus::Converged | AgentStatus::NotLearning
        ) && let Some(time) = row.censored_at
        {
            self.censored.push(time);
        }
        if row.status != AgentStatus::NotLearning {
            self.weights_unchanged += u64::from(!row.weights_changed);
            if let Some(share) = row.inhibited_share_learning {
                self.inhibited_share_learning.push(share);
            }
            if let Some(share) = row.displacement_share_learning {
                self.displacement_share_learning.push(share);
            }
        }
        // Before and after of the same sessions (a diverged one has no final trial).
        if let (Some(control), Some(last)) = (row.peak_force_control, row.peak_force_final) {
            for (m, v) in self
                .peak_force
                .iter_mut()
                .zip([control, last, last - control])
            {
                m.push(v);
            }
        }
        if let (Some(control), Some(last)) = (row.touch_samples_control, row.touch_samples_final) {
            let values = [control, last, last - control].map(|v| v as f64);
            for (m, v) in self.touch_samples.iter_mut().zip(values) {
                m.push(v);
            }
            if control > 0 {
                self.touched_control += 1;
                self.touches_cleared += u64::from(last == 0);
            }
        }
    }

    /// Sessions in which the agent can learn.
    pub fn learning(&self) -> u64 {
        self.n - self.not_learning
    }

    /// The censored times of the learning sessions.
    pub fn observations(&self) -> Vec<Observation> {
        let mut all = Vec::with_capacity((self.converged.len() + self.censored.len()) as usize);
        for (counts, event) in [(&self.converged, true), (&self.censored, false)] {
            for (time, count) in counts.iter() {
                all.extend(std::iter::repeat_n(
                    Observation { time, event },
                    count as usize,
                ));
            }
        }
        all
    }
}

/// What the statistics of a cell need besides its sessions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellContext {
    /// τ: the trial cap minus the convergence window.
    pub horizon: i64,
}

/// Accumulates [`GroupSummary`]s for every cell and agent.
#[derive(Clone, Debug)]
pub struct SummaryAccumulator {
    groups: Vec<[GroupSummary; 2]>,
}

/// One row of `summary.parquet` before it becomes columns.
#[derive(Clone, Debug, Default)]
struct Row {
    agent: &'static str,
    n: i64,
    n_converged: i64,
    n_not_converged: i64,
    n_diverged: i64,
    n_not_learning: i64,
    converged_fraction: [Option<f64>; 3],
    restricted_to: Option<i64>,
    km_median: [Option<f64>; 3],
    restricted_mean: [Option<f64>; 3],
    restricted_mean_half_width: Option<f64>,
    restricted_mean_method: Option<&'static str>,
    restricted_mean_estimate: Option<MeanEstimate>,
    restricted_mean_simultaneous: [Option<f64>; 2],
    converged_mean: Option<f64>,
    converged_sd: Option<f64>,
    converged_ci: [Option<f64>; 2],
    converged_ci_method: Option<&'static str>,
    converged_estimate: Option<MeanEstimate>,
    converged_ci_simultaneous: [Option<f64>; 2],
    converged_bootstrap: [Option<f64>; 2],
    converged_bootstrap_resamples: Option<i64>,
    converged_spread: [Option<f64>; 5],
    all_equal: Option<bool>,
    mode: Option<i64>,
    mode_share: [Option<f64>; 3],
    adaptive: [Option<f64>; 2],
    adaptive_half_width: Option<f64>,
    target_half_width: Option<f64>,
    target_met: Option<bool>,
    adaptive_stop: Option<&'static str>,
    n_weights_unchanged: Option<i64>,
    mean_inhibited_share_learning: Option<f64>,
    mean_displacement_share_learning: Option<f64>,
    n_paired: i64,
    peak_force: [[Option<f64>; 3]; 3],
    touch_samples: [[Option<f64>; 3]; 3],
    n_touched_control: i64,
    touches_cleared: [Option<f64>; 3],
    notes: Vec<String>,
}

/// (mean, low, high) of `moments` at [`LEVEL`] (null interval when it
/// cannot be given: see [`Moments::estimate`]).
fn mean_with_interval(
    moments: &Moments,
    range: Option<(f64, f64)>,
    deterministic: bool,
) -> [Option<f64>; 3] {
    let interval = moments
        .estimate(range, deterministic)
        .map(|e| e.interval(LEVEL));
    [
        moments.mean(),
        interval.map(|i| i.low),
        interval.map(|i| i.high),
    ]
}

/// (share, low, high) with the Clopper–Pearson interval at [`LEVEL`].
fn share_with_interval(successes: u64, trials: u64) -> [Option<f64>; 3] {
    if trials == 0 {
        return [None; 3];
    }
    let (low, high) = clopper_pearson(successes, trials, LEVEL);
    [
        Some(successes as f64 / trials as f64),
        Some(low),
        Some(high),
    ]
}

impl SummaryAccumulator {
    /// Empty groups for `cells` cells.
    pub fn new(cells: usize) -> Self {
        Self {
            groups: vec![Default::default(); cells],
        }
    }

    /// Adds one (session, agent) row. Cost: O(log distinct counts).
    pub fn add_row(&mut self, cell: usize, agent: usize, row: &SessionRow) {
        self.groups[cell][agent].add(row);
    }

    /// The groups, per cell and agent.
    pub fn groups(&self) -> &[[GroupSummary; 2]] {
        &self.groups
    }

    /// The statistics of one group (all but the simultaneous intervals).
    fn row(
        group: &GroupSummary,
        j: usize,
        cell: usize,
        context: CellContext,
        deterministic: bool,
        master_seed: u64,
    ) -> Row {
        let horizon = context.horizon;
        let mut row = Row {
            agent: AGENT_NAMES[j],
            n: group.n as i64,
            n_converged: group.converged.len() as i64,
            n_not_converged: group.not_converged as i64,
            n_diverged: group.diverged as i64,
            n_not_learning: group.not_learning as i64,
            ..Row::default()
        };
        if deterministic {
            row.notes.push(
                "no random input: every session of the cell is the same computation, so each mean is exact"
                    .into(),
            );
        }
        // Outcomes over the paired sessions (any agent: the pair's force,
        // this agent's touches). All equal: no interval (the bound over a
        // count's whole range would say little), and a note instead.
        row.n_paired = group.peak_force[0].count() as i64;
        let outcomes = [
            ("peak force", &group.peak_force, &mut row.peak_force),
            (
                "touch samples",
                &group.touch_samples,
                &mut row.touch_samples,
            ),
        ];
        for (what, moments, out) in outcomes {
            for (k, (m, phase)) in moments
                .iter()
                .zip(["before learning", "after learning", "change"])
                .enumerate()
            {
                out[k] = mean_with_interval(m, None, deterministic);
                if !deterministic && m.count() >= 2 && m.all_equal() == Some(true) {
                    let other = 1.0 - (1.0 - LEVEL).powf(1.0 / m.count() as f64);
                    row.notes.push(format!(
                        "{what} {phase}: every paired session has {}, so no interval (the share of sessions with another value is at most {:.1} %, {:.0} %)",
                        m.mean().map_or("-".into(), |v| format!("{v}")),
                        other * 100.0,
                        LEVEL * 100.0
                    ));
                }
            }
        }
        row.n_touched_control = group.touched_control as i64;
        row.touches_cleared = share_with_interval(group.touches_cleared, group.touched_control);
        if group.learning() == 0 {
            row.notes.push(format!(
                "{} cannot learn here (rigid, replay, mu = 0 or no learned coordinate): it is left out of every trials-to-learn statistic",
                AGENT_NAMES[j]
            ));
            return row;
        }
        if group.not_learning > 0 {
            row.notes.push(format!(
                "{} of {} sessions not_learning, left out of the trials-to-learn statistics",
                group.not_learning, group.n
            ));
        }
        // Censoring-aware statistics over the learning sessions.
        row.converged_fraction = share_with_interval(group.converged.len(), group.learning());
        row.restricted_to = Some(horizon);
        let km = KaplanMeier::new(&group.observations());
        let (low, high) = km.median_interval(LEVEL);
        row.km_median = [km.median(), low, high].map(|v| v.map(|t| t as f64));
        if row.km_median[0].is_none() {
            row.notes.push(
                "more than half of the learning sessions had not converged where they were censored: no median"
                    .into(),
            );
        } else if row.km_median[2].is_none() {
            row.notes.push(
                "too few converged sessions for the upper end of the median's interval".into(),
            );
        }
        let restricted = km.restricted_mean_estimate(horizon, deterministic);
        if let Some(estimate) = restricted {
            let interval = estimate.interval(LEVEL);
            row.restricted_mean = [
                Some(estimate.mean()),
                Some(interval.low),
                Some(interval.high),
            ];
            row.restricted_mean_half_width = Some(interval.half_width());
            row.restricted_mean_method = Some(interval.method.as_str());
        } else if km.at_risk_at_start() > 0 {
            row.restricted_mean[0] = Some(km.restricted_mean(horizon).0);
        }
        row.restricted_mean_estimate = restricted;
        // Given convergence (a biased view when sessions are censored).
        let converged = &group.converged;
        row.converged_mean = converged.mean();
        row.converged_sd = converged.standard_deviation();
        row.all_equal = (converged.len() >= 2)
            .then(|| converged.all_equal())
            .flatten();
        row.converged_estimate = row.converged_mean.and_then(|mean| {
            MeanEstimate::of_values(
                converged.len() as usize,
                mean,
                row.converged_sd.unwrap_or(0.0),
                converged.all_equal() == Some(true),
                Some((0.0, horizon.max(0) as f64)),
                deterministic,
            )
        });
        if let Some(interval) = row.converged_estimate.map(|e| e.interval(LEVEL)) {
            row.converged_ci = [Some(interval.low), Some(interval.high)];
            row.converged_ci_method = Some(interval.method.as_str());
            if interval.method == crate::stats::IntervalMethod::AllEqualBound {
                row.notes.push(format!(
                    "every converged session learned in {} trials: the interval of the mean is the bound from the share of other counts over 0..{horizon}",
                    converged.mode().map_or(0, |m| m.0)
                ));
            }
        }
        for (slot, p) in row
            .converged_spread
            .iter_mut()
            .zip([0.0, 0.25, 0.5, 0.75, 1.0])
        {
            *slot = converged.quantile(p);
        }
        if let Some((value, count)) = converged.mode() {
            row.mode = Some(value);
            row.mode_share = share_with_interval(count, converged.len());
        }
        // Bootstrap-t of the converged mean, with enough resamples.
        if let (Some(sample), Some(MeanEstimate::StudentT { standard_error, .. })) = (
            Sample::new(converged.sorted_values()),
            row.converged_estimate,
        ) {
            match bootstrap_resamples(standard_error, sample.len()) {
                Some(resamples) => {
                    let mut rng = stream_rng(master_seed, BOOTSTRAP_PURPOSE, (cell * 2 + j) as u64);
                    row.converged_bootstrap_resamples = Some(resamples as i64);
                    match sample.bootstrap_t_interval(LEVEL, resamples, &mut rng) {
                        Some((low, high)) => row.converged_bootstrap = [Some(low), Some(high)],
                        None => row.notes.push(
                            "bootstrap-t undefined (too many resamples without spread)".into(),
                        ),
                    }
                }
                None => row.notes.push(format!(
                    "bootstrap-t left out: {} converged sessions (the t interval is as good here)",
                    sample.len()
                )),
            }
        }
        // Why learning could not happen, where it could not.
        row.n_weights_unchanged = Some(group.weights_unchanged as i64);
        row.mean_inhibited_share_learning = group.inhibited_share_learning.mean();
        row.mean_displacement_share_learning = group.displacement_share_learning.mean();
        row
    }

    /// The adaptive columns of the two rows of `cell`, from the verdict of
    /// `rule` over every session the cell used.
    fn adaptive_columns(
        pair: &[GroupSummary; 2],
        rows: &mut [Row],
        rule: &Adaptive,
        context: CellContext,
        deterministic: bool,
    ) {
        let observations: [Option<Vec<Observation>>; 2] =
            std::array::from_fn(|j| (pair[j].learning() > 0).then(|| pair[j].observations()));
        let precision: [Option<Precision>; 2] = std::array::from_fn(|j| {
            observations[j]
                .as_ref()
                .map(|o| rule.precision(o, context.horizon, deterministic))
        });
        let stop = rule
            .verdict(
                [observations[0].as_deref(), observations[1].as_deref()],
                pair[0].n,
                context.horizon,
                deterministic,
            )
            .unwrap_or(CellStop::Max);
        for (row, p) in rows.iter_mut().zip(precision) {
            row.target_met = Some(stop == CellStop::Target);
            row.adaptive_stop = Some(stop.as_str());
            if let Some(p) = p {
                row.adaptive = [p.interval.map(|i| i.0), p.interval.map(|i| i.1)];
                row.adaptive_half_width = p.half_width();
                row.target_half_width = p.allowed;
            }
        }
    }

    /// `summary.parquet`: one row per (cell, agent) with the grid values
    /// (`grid_columns`) and the statistics of [`columns::population`] (the
    /// column list of docs/model.md §11). `contexts[c]` is cell c's τ and
    /// trial length; `deterministic` says that the plan draws nothing.
    /// Cost: O(cells · (distinct counts + τ)) plus the bootstraps, each
    /// within [`BOOTSTRAP_MAX_DRAWS`] draws.
    pub fn to_frame(
        &self,
        grid_columns: &[(String, bool, Vec<&Value>)],
        contexts: &[CellContext],
        deterministic: bool,
        master_seed: u64,
        adaptive: Option<&Adaptive>,
    ) -> PolarsResult<DataFrame> {
        let mut rows: Vec<Row> = self
            .groups
            .par_iter()
            .enumerate()
            .flat_map_iter(|(cell, pair)| {
                let context = contexts[cell];
                let mut rows: Vec<Row> = (0..2)
                    .map(|j| Self::row(&pair[j], j, cell, context, deterministic, master_seed))
                    .collect();
                if let Some(rule) = adaptive {
                    Self::adaptive_columns(pair, &mut rows, rule, context, deterministic);
                }
                rows
            })
            .collect();
        // Šidák: each interval at the level that makes the family of every
        // such interval of the table hold jointly at LEVEL.
        let family = |estimate: fn(&Row) -> Option<MeanEstimate>, rows: &[Row]| {
            sidak_level(LEVEL, rows.iter().filter(|r| estimate(r).is_some()).count())
        };
        let restricted_level = family(|r| r.restricted_mean_estimate, &rows);
        let converged_level = family(|r| r.converged_estimate, &rows);
        for row in &mut rows {
            let at = |e: Option<MeanEstimate>, level: f64| {
                let i: Option<Interval> = e.map(|e| e.interval(level));
                [i.map(|i| i.low), i.map(|i| i.high)]
            };
            row.restricted_mean_simultaneous = at(row.restricted_mean_estimate, restricted_level);
            row.converged_ci_simultaneous = at(row.converged_estimate, converged_level);
        }
        let mut out: Vec<Column> = grid_columns
            .iter()
            .map(|(name, numeric, values)| {
                let doubled: Vec<&Value> = values.iter().flat_map(|v| [*v, *v]).collect();
                value_column(name, *numeric, &doubled)
            })
            .collect();
        let text = |name: &str, f: &dyn Fn(&Row) -> Option<&'static str>| {
            Column::new(name.into(), rows.iter().map(f).collect::<Vec<_>>())
        };
        let int = |name: &str, f: &dyn Fn(&Row) -> Option<i64>| {
            Column::new(name.into(), rows.iter().map(f).collect::<Vec<_>>())
        };
        let float = |name: &str, f: &dyn Fn(&Row) -> Option<f64>| {
            Column::new(name.into(), rows.iter().map(f).collect::<Vec<_>>())
        };
        let flag = |name: &str, f: &dyn Fn(&Row) -> Option<bool>| {
            Column::new(name.into(), rows.iter().map(f).collect::<Vec<_>>())
        };
        use columns as c;
        out.extend([
            text(c::AGENT, &|r| Some(r.agent)),
            int(c::N, &|r| Some(r.n)),
            int(c::N_CONVERGED, &|r| Some(r.n_converged)),
            int(c::N_NOT_CONVERGED, &|r| Some(r.n_not_converged)),
            int(c::N_DIVERGED, &|r| Some(r.n_diverged)),
            int(c::N_NOT_LEARNING, &|r| Some(r.n_not_learning)),
            float(c::CONVERGED_FRACTION, &|r| r.converged_fraction[0]),
            float(c::CONVERGED_FRACTION_LOW, &|r| r.converged_fraction[1]),
            float(c::CONVERGED_FRACTION_HIGH, &|r| r.converged_fraction[2]),
            int(c::RESTRICTED_TO, &|r| r.restricted_to),
            float(c::KM_MEDIAN, &|r| r.km_median[0]),
            float(c::KM_MEDIAN_LOW, &|r| r.km_median[1]),
            float(c::KM_MEDIAN_HIGH, &|r| r.km_median[2]),
            float(c::RESTRICTED_MEAN, &|r| r.restricted_mean[0]),
            float(c::RESTRICTED_MEAN_LOW, &|r| r.restricted_mean[1]),
            float(c::RESTRICTED_MEAN_HIGH, &|r| r.restricted_mean[2]),
            float(c::RESTRICTED_MEAN_HALF_WIDTH, &|r| {
                r.restricted_mean_half_width
            }),
            text(c::RESTRICTED_MEAN_METHOD, &|r| r.restricted_mean_method),
            float(c::RESTRICTED_MEAN_SIMULTANEOUS_LOW, &|r| {
                r.restricted_mean_simultaneous[0]
            }),
            float(c::RESTRICTED_MEAN_SIMULTANEOUS_HIGH, &|r| {
                r.restricted_mean_simultaneous[1]
            }),
            float(c::CONVERGED_MEAN, &|r| r.converged_mean),
            float(c::CONVERGED_SD, &|r| r.converged_sd),
            float(c::CONVERGED_CI_LOW, &|r| r.converged_ci[0]),
            float(c::CONVERGED_CI_HIGH, &|r| r.converged_ci[1]),
            text(c::CONVERGED_CI_METHOD, &|r| r.converged_ci_method),
            float(c::CONVERGED_CI_SIMULTANEOUS_LOW, &|r| {
                r.converged_ci_simultaneous[0]
            }),
            float(c::CONVERGED_CI_SIMULTANEOUS_HIGH, &|r| {
                r.converged_ci_simultaneous[1]
            }),
            float(c::CONVERGED_BOOTSTRAP_LOW, &|r| r.converged_bootstrap[0]),
            float(c::CONVERGED_BOOTSTRAP_HIGH, &|r| r.converged_bootstrap[1]),
            int(c::CONVERGED_BOOTSTRAP_RESAMPLES, &|r| {
                r.converged_bootstrap_resamples
            }),
            float(c::CONVERGED_MIN, &|r| r.converged_spread[0]),
            float(c::CONVERGED_Q1, &|r| r.converged_spread[1]),
            float(c::CONVERGED_MEDIAN, &|r| r.converged_spread[2]),
            float(c::CONVERGED_Q3, &|r| r.converged_spread[3]),
            float(c::CONVERGED_MAX, &|r| r.converged_spread[4]),
            flag(c::ALL_EQUAL, &|r| r.all_equal),
            int(c::MODE, &|r| r.mode),
            float(c::MODE_SHARE, &|r| r.mode_share[0]),
            float(c::MODE_SHARE_LOW, &|r| r.mode_share[1]),
            float(c::MODE_SHARE_HIGH, &|r| r.mode_share[2]),
            float(c::ADAPTIVE_LOW, &|r| r.adaptive[0]),
            float(c::ADAPTIVE_HIGH, &|r| r.adaptive[1]),
            float(c::ADAPTIVE_HALF_WIDTH, &|r| r.adaptive_half_width),
            float(c::TARGET_HALF_WIDTH, &|r| r.target_half_width),
            flag(c::TARGET_MET, &|r| r.target_met),
            text(c::ADAPTIVE_STOP, &|r| r.adaptive_stop),
            int(c::N_WEIGHTS_UNCHANGED, &|r| r.n_weights_unchanged),
            float(c::MEAN_INHIBITED_SHARE_LEARNING, &|r| {
                r.mean_inhibited_share_learning
            }),
            float(c::MEAN_DISPLACEMENT_SHARE_LEARNING, &|r| {
                r.mean_displacement_share_learning
            }),
            int(c::N_PAIRED, &|r| Some(r.n_paired)),
        ]);
        for (names, values) in [
            (c::PEAK_FORCE_MEANS, 0usize),
            (c::TOUCH_SAMPLES_MEANS, 1usize),
        ] {
            for (k, [mean, low, high]) in names.iter().enumerate() {
                let pick = move |r: &Row, e: usize| match values {
                    0 => r.peak_force[k][e],
                    _ => r.touch_samples[k][e],
                };
                out.push(float(mean, &|r| pick(r, 0)));
                out.push(float(low, &|r| pick(r, 1)));
                out.push(float(high, &|r| pick(r, 2)));
            }
        }
        out.extend([
            int(c::N_TOUCHED_CONTROL, &|r| Some(r.n_touched_control)),
            float(c::TOUCHES_CLEARED_SHARE, &|r| r.touches_cleared[0]),
            float(c::TOUCHES_CLEARED_LOW, &|r| r.touches_cleared[1]),
            float(c::TOUCHES_CLEARED_HIGH, &|r| r.touches_cleared[2]),
        ]);
        let notes: Vec<Option<String>> = rows
            .iter()
            .map(|r| (!r.notes.is_empty()).then(|| r.notes.join("; ")))
            .collect();
        out.push(Column::new(c::NOTE.into(), notes));
        DataFrame::new(rows.len(), out)
    }
}

impl SummaryAccumulator {
    /// `survival.parquet`: per learning (cell, agent) group the Kaplan–Meier
    /// estimate of the share still learning, one row per trial at which
    /// some session converged or was censored: `cell`, the grid values,
    /// `agent`, `trial`, `at_risk`, `converged`, `censored`,
    /// `still_learning` and its pointwise 95 % interval.
    pub fn survival_frame(
        &self,
        grid_columns: &[(String, bool, Vec<&Value>)],
    ) -> PolarsResult<DataFrame> {
        let (mut cell, mut agent, mut trial) = (Vec::new(), Vec::new(), Vec::new());
        let (mut at_risk, mut events, mut censored) = (Vec::new(), Vec::new(), Vec::new());
        let (mut still, mut low, mut high) = (Vec::new(), Vec::new(), Vec::new());
        for (c, pair) in self.groups.iter().enumerate() {
            for (j, group) in pair.iter().enumerate() {
                if group.learning() == 0 {
                    continue;
                }
                let km = KaplanMeier::new(&group.observations());
                for (k, step) in km.steps.iter().enumerate() {
                    let band = km.band(k, LEVEL);
                    cell.push(c as i64);
                    agent.push(AGENT_NAMES[j]);
                    trial.push(step.time);
                    at_risk.push(step.at_risk as i64);
                    events.push(step.events as i64);
                    censored.push(step.censored as i64);
                    still.push(step.survival);
                    low.push(band.0);
                    high.push(band.1);
                }
            }
        }
        let mut out = vec![Column::new(columns::CELL.into(), &cell)];
        for (name, numeric, values) in grid_columns {
            let per_row: Vec<&Value> = cell.iter().map(|&c| values[c as usize]).collect();
            out.push(value_column(name, *numeric, &per_row));
        }
        out.extend([
            Column::new(columns::AGENT.into(), agent),
            Column::new(columns::TRIAL.into(), trial),
            Column::new(columns::AT_RISK.into(), at_risk),
            Column::new(columns::CONVERGED_HERE.into(), events),
            Column::new(columns::CENSORED.into(), censored),
            Column::new(columns::STILL_LEARNING.into(), still),
            Column::new(columns::STILL_LEARNING_LOW.into(), low),
            Column::new(columns::STILL_LEARNING_HIGH.into(), high),
        ]);
        DataFrame::new(cell.len(), out)
    }
}

/// Reads the rows of a sessions table into `summary` (cell = session /
/// `replicates`).
pub(super) fn add_to_summary(
    summary: &mut SummaryAccumulator,
    frame: &DataFrame,
    replicates: u64,
) -> PolarsResult<()> {
    let ints =
        |name: &str| -> PolarsResult<Int64Chunked> { Ok(frame.column(name)?.i64()?.clone()) };
    let floats =
        |name: &str| -> PolarsResult<Float64Chunked> { Ok(frame.column(name)?.f64()?.clone()) };
    let session = ints(columns::SESSION)?;
    let agent = frame.column(columns::AGENT)?.str()?.clone();
    let status = frame.column(columns::STATUS)?.str()?.clone();
    let trials_to_learn = ints(columns::TRIALS_TO_LEARN)?;
    let censored_at = ints(columns::CENSORED_AT)?;
    let weights_changed = frame.column(columns::WEIGHTS_CHANGED)?.bool()?.clone();
    let inhibited = floats(columns::INHIBITED_SHARE_LEARNING)?;
    let displaced = floats(columns::DISPLACEMENT_SHARE_LEARNING)?;
    let control = floats(columns::PEAK_FORCE_CONTROL)?;
    let last = floats(columns::PEAK_FORCE_FINAL)?;
    let touch_control = ints(columns::TOUCH_SAMPLES_CONTROL)?;
    let touch_final = ints(columns::TOUCH_SAMPLES_FINAL)?;
    for r in 0..frame.height() {
        let cell = (session.get(r).unwrap_or(0).max(0) as u64 / replicates) as usize;
        let j = usize::from(agent.get(r) == Some("Q"));
        let Some(status) = status.get(r).and_then(AgentStatus::parse) else {
            return Err(PolarsError::ComputeError(
                format!("row {r}: unknown status {:?}", status.get(r)).into(),
            ));
        };
        summary.add_row(
            cell,
            j,
            &SessionRow {
                status,
                trials_to_learn: trials_to_learn.get(r),
                censored_at: censored_at.get(r),
                weights_changed: weights_changed.get(r).unwrap_or(false),
                inhibited_share_learning: inhibited.get(r),
                displacement_share_learning: displaced.get(r),
                peak_force_control: control.get(r),
                peak_force_final: last.get(r),
                touch_samples_control: touch_control.get(r),
                touch_samples_final: touch_final.get(r),
            },
        );
    }
    Ok(())
}

/// A column of swept values: Float64 for a numeric axis, else the values'
/// JSON text.
pub fn value_column(name: &str, numeric: bool, values: &[&Value]) -> Column {
    if numeric {
        Column::new(
            name.into(),
            values
                .iter()
                .map(|v| v.as_f64().unwrap_or(f64::NAN))
                .collect::<Vec<_>>(),
        )
    } else {
        Column::new(
            name.into(),
            values.iter().map(|v| v.to_string()).collect::<Vec<_>>(),
        )
    }
}

/// The evidence of each agent of each cell (cell, evidence), read from a
/// `summary.parquet` frame (rows in cell order), for
/// [`crate::diagnostics::diagnose`]; `describe(cell)` names the cell.
pub fn evidence(
    summary: &DataFrame,
    describe: impl Fn(usize) -> String,
) -> PolarsResult<Vec<(usize, crate::diagnostics::AgentEvidence)>> {
    let ints = |name: &str| -> PolarsResult<Vec<Option<i64>>> {
        Ok(summary.column(name)?.i64()?.iter().collect())
    };
    let floats = |name: &str| -> PolarsResult<Vec<Option<f64>>> {
        Ok(summary.column(name)?.f64()?.iter().collect())
    };
    let agent: Vec<Option<&str>> = summary.column(columns::AGENT)?.str()?.iter().collect();
    let (n, not_learning, converged, unchanged) = (
        ints(columns::N)?,
        ints(columns::N_NOT_LEARNING)?,
        ints(columns::N_CONVERGED)?,
        ints(columns::N_WEIGHTS_UNCHANGED)?,
    );
    let (inhibited, displaced) = (
        floats(columns::MEAN_INHIBITED_SHARE_LEARNING)?,
        floats(columns::MEAN_DISPLACEMENT_SHARE_LEARNING)?,
    );
    let (touch_before, touch_after) = (
        floats(columns::MEAN_TOUCH_SAMPLES_CONTROL)?,
        floats(columns::MEAN_TOUCH_SAMPLES_FINAL)?,
    );
    let (force_before, force_after) = (
        floats(columns::MEAN_PEAK_FORCE_CONTROL)?,
        floats(columns::MEAN_PEAK_FORCE_FINAL)?,
    );
    let mut out = Vec::new();
    let mut cell = 0;
    for r in 0..summary.height() {
        let j = AGENT_NAMES
            .iter()
            .position(|a| Some(*a) == agent[r])
            .unwrap_or(0);
        if r > 0 && j == 0 {
            cell += 1;
        }
        out.push((
            cell,
            crate::diagnostics::AgentEvidence {
                agent: j,
                cell: describe(cell),
                learning_sessions: (n[r].unwrap_or(0) - not_learning[r].unwrap_or(0)).max(0) as u64,
                converged: converged[r].unwrap_or(0).max(0) as u64,
                weights_unchanged: unchanged[r].unwrap_or(0).max(0) as u64,
                inhibited_share: inhibited[r],
                displacement_share: displaced[r],
                touches: touch_before[r].zip(touch_after[r]),
                peak_force: force_before[r].zip(force_after[r]),
            },
        ));
    }
    Ok(out)
}
