//! Per (grid cell, agent) statistics of a sweep, accumulated from the rows
//! of `sessions.parquet` and written to `summary.parquet`.

use polars::prelude::*;
use serde_json::Value;

use super::adaptive::Adaptive;
use crate::jitter::{DRAW_PURPOSE, derive_seed};
use crate::sim::AGENT_NAMES;
use crate::stats::{Sample, mean};
use crate::tables::columns;

/// Confidence level of every interval.
pub const LEVEL: f64 = 0.95;
/// Bootstrap resamples per group.
pub const BOOTSTRAP_RESAMPLES: usize = 2000;

/// What is kept of the sessions of one (cell, agent) group: O(sessions) numbers.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GroupSummary {
    /// Sessions in the group.
    pub n: u32,
    /// Trials-to-learn of the converged ones.
    pub trials_to_learn: Vec<f64>,
    /// Sessions that did not converge within the cap.
    pub not_converged: u32,
    /// Sessions that diverged.
    pub diverged: u32,
    /// Peak force of the control trial, per session that finished both its
    /// control and its final trial (did not diverge), paired with …
    pub peak_force_control: Vec<f64>,
    /// … the peak force of the final trial of the same sessions.
    pub peak_force_final: Vec<f64>,
}

/// Accumulates [`GroupSummary`]s for every cell and agent.
#[derive(Clone, Debug)]
pub struct SummaryAccumulator {
    groups: Vec<[GroupSummary; 2]>,
}

impl SummaryAccumulator {
    /// Empty groups for `cells` cells.
    pub fn new(cells: usize) -> Self {
        Self {
            groups: vec![Default::default(); cells],
        }
    }

    /// Adds one (session, agent) row of `sessions.parquet`. Cost: O(1).
    pub fn add_row(
        &mut self,
        cell: usize,
        agent: usize,
        status: &str,
        trials_to_learn: Option<u32>,
        peak_force_control: Option<f64>,
        peak_force_final: Option<f64>,
    ) {
        let group = &mut self.groups[cell][agent];
        group.n += 1;
        match status {
            "converged" => group
                .trials_to_learn
                .push(trials_to_learn.unwrap_or_default() as f64),
            "diverged" => group.diverged += 1,
            _ => group.not_converged += 1,
        }
        // Before and after of the same sessions (a diverged one has no final trial).
        if let (Some(control), Some(last)) = (peak_force_control, peak_force_final) {
            group.peak_force_control.push(control);
            group.peak_force_final.push(last);
        }
    }

    /// The groups, per cell and agent.
    pub fn groups(&self) -> &[[GroupSummary; 2]] {
        &self.groups
    }

    /// `summary.parquet`: one row per (cell, agent) with the grid values
    /// (`grid_columns`), `agent, n, n_converged, n_not_converged, n_diverged,
    /// converged_fraction, mean, sd, ci_low, ci_high` (Student-t 95 % of the
    /// mean over converged sessions), `bootstrap_low, bootstrap_high`
    /// (percentile bootstrap, 2000 resamples, seeded from the master seed and
    /// the cell), `all_equal, mode, mode_share, mode_share_low,
    /// mode_share_high` (Clopper–Pearson 95 % of the modal count's share),
    /// `mean_peak_force_control, mean_peak_force_final` (paired: the sessions
    /// that did not diverge), `ci_half_width`, and with adaptive replicates
    /// `target_half_width, target_met` (null without). Each column's population is
    /// [`columns::population`]. Statistics that need two converged sessions
    /// are null with fewer.
    /// Cost: O(sessions · 2000) for the bootstrap.
    pub fn to_frame(
        &self,
        grid_columns: &[(String, bool, Vec<&Value>)],
        master_seed: u64,
        adaptive: Option<&Adaptive>,
    ) -> PolarsResult<DataFrame> {
        let rows = self.groups.len() * 2;
        let mut agent = Vec::with_capacity(rows);
        let mut n = Vec::with_capacity(rows);
        let mut converged = Vec::with_capacity(rows);
        let mut not_converged = Vec::with_capacity(rows);
        let mut diverged = Vec::with_capacity(rows);
        let mut fraction = Vec::with_capacity(rows);
        let mut means = Vec::with_capacity(rows);
        let mut sds = Vec::with_capacity(rows);
        let (mut ci_low, mut ci_high, mut boot_low, mut boot_high) =
            (vec![], vec![], vec![], vec![]);
        let (mut force_control, mut force_final) = (vec![], vec![]);
        let (mut all_equal, mut modes, mut mode_share, mut share_low, mut share_high) =
            (vec![], vec![], vec![], vec![], vec![]);
        let (mut half_width, mut target_half_width, mut target_met) = (vec![], vec![], vec![]);
        // min, q1, median, q3, max of the converged sessions' counts.
        let mut spread: [Vec<Option<f64>>; 5] = Default::default();
        for (cell, pair) in self.groups.iter().enumerate() {
            let precision =
                adaptive.map(|rule| pair.each_ref().map(|g| rule.precision(&g.trials_to_learn)));
            let met = precision.map(|p| p.iter().all(|p| p.met));
            for (j, group) in pair.iter().enumerate() {
                target_met.push(met);
                target_half_width.push(precision.and_then(|p| p[j].allowed));
                agent.push(AGENT_NAMES[j]);
                n.push(group.n);
                converged.push(group.trials_to_learn.len() as u32);
                not_converged.push(group.not_converged);
                diverged.push(group.diverged);
                fraction.push(group.trials_to_learn.len() as f64 / group.n.max(1) as f64);
                means.push(
                    (!group.trials_to_learn.is_empty()).then(|| mean(&group.trials_to_learn)),
                );
                let sample = Sample::new(group.trials_to_learn.clone());
                sds.push(sample.as_ref().map(Sample::standard_deviation));
                let t = sample.as_ref().map(|s| s.t_interval(LEVEL));
                ci_low.push(t.map(|t| t.0));
                ci_high.push(t.map(|t| t.1));
                half_width.push(sample.as_ref().map(|s| s.t_half_width(LEVEL)));
                let seed = derive_seed(master_seed ^ DRAW_PURPOSE, (cell * 2 + j) as u64);
                let b = sample
                    .as_ref()
                    .map(|s| s.bootstrap_interval(LEVEL, BOOTSTRAP_RESAMPLES, seed));
                boot_low.push(b.map(|b| b.0));
                boot_high.push(b.map(|b| b.1));
                all_equal.push(
                    sample
                        .as_ref()
                        .map(|s| s.values().iter().all(|v| *v == s.values()[0])),
                );
                let mut sorted = group.trials_to_learn.clone();
                sorted.sort_by(f64::total_cmp);
                for (column, p) in spread.iter_mut().zip([0.0, 0.25, 0.5, 0.75, 1.0]) {
                    column.push((!sorted.is_empty()).then(|| crate::stats::quantile(&sorted, p)));
                }
                let modal = crate::stats::mode(&group.trials_to_learn);
                modes.push(modal.map(|(value, _)| value as u32));
                let converged_n = group.trials_to_learn.len() as u64;
                mode_share.push(modal.map(|(_, count)| count as f64 / converged_n as f64));
                let interval = modal
                    .map(|(_, count)| crate::stats::clopper_pearson(count, converged_n, LEVEL));
                share_low.push(interval.map(|i| i.0));
                share_high.push(interval.map(|i| i.1));
                force_control.push(
                    (!group.peak_force_control.is_empty()).then(|| mean(&group.peak_force_control)),
                );
                force_final.push(
                    (!group.peak_force_final.is_empty()).then(|| mean(&group.peak_force_final)),
                );
            }
        }
        let mut columns: Vec<Column> = grid_columns
            .iter()
            .map(|(name, numeric, values)| {
                let doubled: Vec<&Value> = values.iter().flat_map(|v| [*v, *v]).collect();
                value_column(name, *numeric, &doubled)
            })
            .collect();
        columns.extend([
            Column::new(columns::AGENT.into(), agent),
            Column::new(columns::N.into(), n),
            Column::new(columns::N_CONVERGED.into(), converged),
            Column::new(columns::N_NOT_CONVERGED.into(), not_converged),
            Column::new(columns::N_DIVERGED.into(), diverged),
            Column::new(columns::CONVERGED_FRACTION.into(), fraction),
            Column::new(columns::MEAN.into(), means),
            Column::new(columns::SD.into(), sds),
            Column::new(columns::CI_LOW.into(), ci_low),
            Column::new(columns::CI_HIGH.into(), ci_high),
            Column::new(columns::CI_HALF_WIDTH.into(), half_width),
            Column::new(columns::TARGET_HALF_WIDTH.into(), target_half_width),
            Column::new(columns::TARGET_MET.into(), target_met),
            Column::new(columns::BOOTSTRAP_LOW.into(), boot_low),
            Column::new(columns::BOOTSTRAP_HIGH.into(), boot_high),
            Column::new(columns::MIN.into(), spread[0].clone()),
            Column::new(columns::Q1.into(), spread[1].clone()),
            Column::new(columns::MEDIAN.into(), spread[2].clone()),
            Column::new(columns::Q3.into(), spread[3].clone()),
            Column::new(columns::MAX.into(), spread[4].clone()),
            Column::new(columns::ALL_EQUAL.into(), all_equal),
            Column::new(columns::MODE.into(), modes),
            Column::new(columns::MODE_SHARE.into(), mode_share),
            Column::new(columns::MODE_SHARE_LOW.into(), share_low),
            Column::new(columns::MODE_SHARE_HIGH.into(), share_high),
            Column::new(columns::MEAN_PEAK_FORCE_CONTROL.into(), force_control),
            Column::new(columns::MEAN_PEAK_FORCE_FINAL.into(), force_final),
        ]);
        DataFrame::new(rows, columns)
    }
}

/// Adds the rows of a sessions table to the summary (cell = session / replicates).
pub(super) fn add_to_summary(
    summary: &mut SummaryAccumulator,
    frame: &DataFrame,
    replicates: u64,
) -> PolarsResult<()> {
    let session = frame.column(columns::SESSION)?.u32()?.clone();
    let agent = frame.column(columns::AGENT)?.str()?.clone();
    let status = frame.column(columns::STATUS)?.str()?.clone();
    let trials_to_learn = frame.column(columns::TRIALS_TO_LEARN)?.u32()?.clone();
    let control = frame.column(columns::PEAK_FORCE_CONTROL)?.f64()?.clone();
    let last = frame.column(columns::PEAK_FORCE_FINAL)?.f64()?.clone();
    for r in 0..frame.height() {
        let cell = (session.get(r).unwrap_or(0) as u64 / replicates) as usize;
        let j = usize::from(agent.get(r) == Some("Q"));
        summary.add_row(
            cell,
            j,
            status.get(r).unwrap_or(""),
            trials_to_learn.get(r),
            control.get(r),
            last.get(r),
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
