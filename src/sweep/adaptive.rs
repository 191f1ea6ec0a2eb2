//! Adaptive replicates: each grid cell runs rounds of sessions until the
//! Student-t 95 % interval of the mean trials-to-learn of both agents is
//! within the target, or the cell reaches `max` sessions.
//!
//! Session k of cell c is always session c·max + k of the plan (the same
//! session whatever the round, thread count, shard or machine), and round
//! r of a cell always holds its sessions `ends[r-1]..ends[r]` (a fixed
//! schedule: `min`, then ×1.5 a round, up to `max`). Whether a cell gets
//! round r + 1 depends only on its own sessions `0..ends[r]`, so the set
//! of sessions a cell uses, and every table, depends only on the manifest.
//! No I/O here: the executor feeds the results in.

use polars::prelude::*;

use crate::stats::Sample;
use crate::tables::columns;

/// The schedule's growth: a round takes a cell's total from n to ⌈1.5 n⌉.
pub const ROUND_GROWTH: f64 = 1.5;

/// The precision a cell must reach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    /// Half width of the 95 % interval, trials.
    HalfWidth(f64),
    /// Half width as a fraction of |mean|.
    Relative(f64),
}

/// A validated adaptive rule (`sweep.replicates` as an object).
#[derive(Clone, Debug, PartialEq)]
pub struct Adaptive {
    /// Sessions every cell runs (≥ 2).
    pub min: u64,
    /// Most sessions a cell may use (≥ min).
    pub max: u64,
    /// The target of both agents' intervals.
    pub target: Target,
}

/// One agent's precision over some sessions of a cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Precision {
    /// Half width of the Student-t 95 % interval of the mean over the
    /// converged sessions (None with fewer than two).
    pub half_width: Option<f64>,
    /// The half width the target allows: `ci_half_width`, or `ci_relative`
    /// times |mean| (None without a converged session).
    pub allowed: Option<f64>,
    /// `half_width <= allowed`.
    pub met: bool,
}

/// Where a cell stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellState {
    /// Round `round` is not complete yet (some of its sessions are missing).
    Running {
        /// The round whose sessions are needed.
        round: usize,
    },
    /// The cell stopped after round `round`: the target was met there, or
    /// the round reached `max`.
    Done {
        /// Its last round.
        round: usize,
        /// Whether both agents met the target at its last round.
        met: bool,
    },
}

impl Adaptive {
    /// The cumulative session counts at the end of each round: `min`, then
    /// max(n + 1, ⌈1.5 n⌉) up to `max` (so the last is `max`).
    pub fn round_ends(&self) -> Vec<u64> {
        let mut ends = vec![self.min.min(self.max)];
        while let Some(&last) = ends.last()
            && last < self.max
        {
            let next = ((last as f64 * ROUND_GROWTH).ceil() as u64).max(last + 1);
            ends.push(next.min(self.max));
        }
        ends
    }

    /// The precision of one agent from its converged sessions' counts (in
    /// session order). The target is met only with ≥ 2 converged sessions.
    pub fn precision(&self, converged: &[f64]) -> Precision {
        let sample = Sample::new(converged.to_vec());
        let half_width = sample
            .as_ref()
            .map(|s| s.t_half_width(super::summary::LEVEL));
        let allowed = match self.target {
            Target::HalfWidth(h) => Some(h),
            Target::Relative(r) => {
                (!converged.is_empty()).then(|| r * crate::stats::mean(converged).abs())
            }
        };
        let met = matches!((half_width, allowed), (Some(h), Some(a)) if h <= a);
        Precision {
            half_width,
            allowed,
            met,
        }
    }
}

/// The trials-to-learn of each agent of each cell's sessions seen so far,
/// indexed by the session's place in its cell (None: not run yet; an inner
/// None: that agent did not converge).
#[derive(Clone, Debug)]
pub struct CellResults {
    per_cell: u64,
    cells: Vec<Vec<Option<[Option<f64>; 2]>>>,
}

impl CellResults {
    /// No results for `cells` cells of `per_cell` (= max) session slots.
    pub fn new(cells: usize, per_cell: u64) -> Self {
        Self {
            per_cell: per_cell.max(1),
            cells: vec![Vec::new(); cells],
        }
    }

    /// Records the rows of a sessions table (`session`, `agent`, `status`,
    /// `trials_to_learn`).
    pub fn record(&mut self, frame: &DataFrame) -> PolarsResult<()> {
        let session = frame.column(columns::SESSION)?.u32()?.clone();
        let agent = frame.column(columns::AGENT)?.str()?.clone();
        let status = frame.column(columns::STATUS)?.str()?.clone();
        let trials = frame.column(columns::TRIALS_TO_LEARN)?.u32()?.clone();
        for r in 0..frame.height() {
            let index = session.get(r).unwrap_or(0) as u64;
            let (cell, k) = (
                (index / self.per_cell) as usize,
                (index % self.per_cell) as usize,
            );
            let Some(slots) = self.cells.get_mut(cell) else {
                continue;
            };
            if slots.len() <= k {
                slots.resize(k + 1, None);
            }
            let slot = slots[k].get_or_insert([None, None]);
            let j = usize::from(agent.get(r) == Some("Q"));
            slot[j] = (status.get(r) == Some("converged"))
                .then(|| trials.get(r).unwrap_or_default() as f64);
        }
        Ok(())
    }

    /// Where `cell` stands under `rule`: the first round whose sessions are
    /// not all in, or the round it stopped at.
    pub fn state(&self, rule: &Adaptive, cell: usize) -> CellState {
        let slots = &self.cells[cell];
        for (round, &end) in rule.round_ends().iter().enumerate() {
            let end = end as usize;
            if slots.len() < end || slots[..end].iter().any(Option::is_none) {
                return CellState::Running { round };
            }
            let met = (0..2).all(|j| {
                let converged: Vec<f64> = slots[..end]
                    .iter()
                    .filter_map(|s| s.and_then(|s| s[j]))
                    .collect();
                rule.precision(&converged).met
            });
            if met || end as u64 >= rule.max {
                return CellState::Done { round, met };
            }
        }
        // round_ends ends at max, where every cell stops.
        CellState::Done {
            round: rule.round_ends().len() - 1,
            met: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rule(min: u64, max: u64) -> Adaptive {
        Adaptive {
            min,
            max,
            target: Target::HalfWidth(0.5),
        }
    }

    #[test]
    fn rounds_grow_by_half_and_end_at_max() {
        assert_eq!(
            rule(20, 200).round_ends(),
            vec![20, 30, 45, 68, 102, 153, 200]
        );
        assert_eq!(rule(2, 5).round_ends(), vec![2, 3, 5]);
        assert_eq!(rule(7, 7).round_ends(), vec![7]);
    }

    #[test]
    fn precision_is_the_t_intervals_half_width_against_the_target() {
        // 1, 2, 3: mean 2, sd 1, t(0.975, 2) = 4.302653, half = t/√3.
        let half = 4.302_652_729_911_275 / 3f64.sqrt();
        let p = rule(2, 9).precision(&[1.0, 2.0, 3.0]);
        assert!((p.half_width.unwrap() - half).abs() < 1e-9);
        assert!(!p.met);
        let relative = Adaptive {
            target: Target::Relative(half / 2.0 + 1e-9),
            ..rule(2, 9)
        };
        assert!(relative.precision(&[1.0, 2.0, 3.0]).met);
        // Fewer than two converged sessions are never precise.
        assert!(!rule(2, 9).precision(&[4.0]).met);
        // All equal: width 0 meets any target.
        assert!(rule(2, 9).precision(&[4.0, 4.0]).met);
    }
}
