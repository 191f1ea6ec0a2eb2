//! What a coupled sample shows: the signals of every lane, the observers
//! that watch them (`()` costs nothing), and the per-trial summary.

#![allow(clippy::needless_range_loop)]

use super::*;

/// What every lane sensed in one sample; filled only for an active
/// observer.
#[derive(Clone, Copy)]
// Aligned to a 64-byte cache line, the size of one lane array at L = 8.
#[repr(align(64))]
pub struct LaneSignals<const L: usize> {
    /// F^S on P (Q's is its negative).
    pub(super) spring_force: [Lanes<L>; DIMENSIONS],
    pub(super) obstacle_distance: PerAgent<Lanes<L>>,
    pub(super) touch: PerAgent<Lanes<L>>,
    pub(super) vision: PerAgent<Lanes<L>>,
    pub(super) eta: PerAgent<Lanes<L>>,
    pub(super) raw_displacement: LaneVectors<L>,
    pub(super) displacement: LaneVectors<L>,
    pub(super) force: LaneVectors<L>,
    pub(super) weights_changed: PerAgent<[bool; L]>,
}

impl<const L: usize> LaneSignals<L> {
    pub(super) fn new() -> Self {
        let zero = [[[0.0; L]; DIMENSIONS]; AGENTS];
        Self {
            spring_force: [[0.0; L]; DIMENSIONS],
            obstacle_distance: [[f64::INFINITY; L]; AGENTS],
            touch: [[0.0; L]; AGENTS],
            vision: [[0.0; L]; AGENTS],
            eta: [[0.0; L]; AGENTS],
            raw_displacement: zero,
            displacement: zero,
            force: zero,
            weights_changed: [[false; L]; AGENTS],
        }
    }

    /// Lane `l`'s signals, P then Q.
    pub fn lane(&self, l: usize) -> PerAgent<AgentSignals> {
        std::array::from_fn(|j| {
            let sign = if j == 0 { 1.0 } else { -1.0 };
            AgentSignals {
                spring_force: std::array::from_fn(|i| sign * self.spring_force[i][l]),
                obstacle_distance: self.obstacle_distance[j][l],
                touch: self.touch[j][l] != 0.0,
                vision: self.vision[j][l],
                eta: self.eta[j][l],
                raw_displacement: std::array::from_fn(|i| self.raw_displacement[j][i][l]),
                displacement: std::array::from_fn(|i| self.displacement[j][i][l]),
                force: std::array::from_fn(|i| self.force[j][i][l]),
                weights_changed: self.weights_changed[j][l],
            }
        })
    }
}

/// Receives every sample of every lane. With `ACTIVE = false` (the `()`
/// observer) the kernel computes no signals and makes no call: it costs
/// nothing.
pub trait LaneObserver<const L: usize> {
    /// Whether the kernel fills signals and calls [`LaneObserver::sample`].
    const ACTIVE: bool;
    /// Called after sample `sample` with the state before and after it.
    fn sample(
        &mut self,
        sample: usize,
        before: &LaneState<L>,
        after: &LaneState<L>,
        signals: &LaneSignals<L>,
    );
}

impl<const L: usize> LaneObserver<L> for () {
    const ACTIVE: bool = false;
    fn sample(&mut self, _: usize, _: &LaneState<L>, _: &LaneState<L>, _: &LaneSignals<L>) {}
}

/// Per-trial figures, per agent and lane; extremes kept squared.
#[derive(Clone, Copy)]
// Aligned to a 64-byte cache line, the size of one lane array at L = 8.
#[repr(align(64))]
pub struct LaneSummary<const L: usize> {
    pub(super) peak_force_squared: Lanes<L>,
    pub(super) touch_samples: PerAgent<Lanes<L>>,
    /// δ², or δ itself when `distance_squared` is false.
    pub(super) min_obstacle_distance_squared: PerAgent<Lanes<L>>,
    /// Whether the trial ran with point obstacles only (distances squared).
    pub(super) distance_squared: bool,
    pub(super) max_abs_displacement: PerAgent<Lanes<L>>,
    /// 1 once some ρ update was nonzero.
    pub(super) weights_changed: PerAgent<Lanes<L>>,
    /// Samples with η = 0 (Eq. 15: the agent is inhibited).
    pub(super) inhibited_samples: PerAgent<Lanes<L>>,
    /// Samples with D ≠ 0 in some coordinate (Eq. 15).
    pub(super) displacement_samples: PerAgent<Lanes<L>>,
}

impl<const L: usize> LaneSummary<L> {
    pub(super) fn new() -> Self {
        Self {
            peak_force_squared: [0.0; L],
            touch_samples: [[0.0; L]; AGENTS],
            min_obstacle_distance_squared: [[f64::INFINITY; L]; AGENTS],
            distance_squared: true,
            max_abs_displacement: [[0.0; L]; AGENTS],
            weights_changed: [[0.0; L]; AGENTS],
            inhibited_samples: [[0.0; L]; AGENTS],
            displacement_samples: [[0.0; L]; AGENTS],
        }
    }

    /// Largest ‖F^S‖ of lane `l` over the trial, N.
    pub fn peak_force(&self, l: usize) -> f64 {
        self.peak_force_squared[l].sqrt()
    }

    /// Samples with A_T = 1 of agent `j` in lane `l`.
    pub fn touch_samples(&self, j: usize, l: usize) -> u32 {
        self.touch_samples[j][l] as u32
    }

    /// Smallest δ of agent `j` in lane `l` (∞ without obstacles).
    pub fn min_obstacle_distance(&self, j: usize, l: usize) -> f64 {
        let extreme = self.min_obstacle_distance_squared[j][l];
        if self.distance_squared {
            extreme.sqrt()
        } else {
            extreme
        }
    }

    /// Largest |Δ_i| of agent `j` in lane `l`.
    pub fn max_abs_displacement(&self, j: usize, l: usize) -> f64 {
        self.max_abs_displacement[j][l]
    }

    /// Whether some ρ update of agent `j` in lane `l` was nonzero.
    pub fn weights_changed(&self, j: usize, l: usize) -> bool {
        self.weights_changed[j][l] != 0.0
    }

    /// Samples in which agent `j` of lane `l` was inhibited (η = 0, Eq. 15).
    pub fn inhibited_samples(&self, j: usize, l: usize) -> u32 {
        self.inhibited_samples[j][l] as u32
    }

    /// Samples in which some coordinate of agent `j`'s D (Eq. 15) in lane
    /// `l` was nonzero.
    pub fn displacement_samples(&self, j: usize, l: usize) -> u32 {
        self.displacement_samples[j][l] as u32
    }
}
