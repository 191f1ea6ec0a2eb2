//! Seeded per-trial shifts of start and goal (docs/model.md §5, fig3d). The
//! simulation core draws nothing; this module turns (seed, stream) into the
//! shifts the core is given.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Uniform};

use crate::sim::{DIMENSIONS, TrialShift, Vector3};

/// Draws one [`TrialShift`] per trial from ChaCha8 seeded with `seed` on
/// stream `stream` (a session's index), so a session's shifts depend on
/// (seed, stream) only. Per trial, in this order: the start shift (x, y, z)
/// then the goal shift (x, y, z), each U[−w, w]; shared by both agents, or,
/// with `per_agent`, P's start, P's goal, Q's start, Q's goal.
#[derive(Clone, Debug)]
pub struct ShiftGenerator {
    rng: ChaCha8Rng,
    start: Option<Uniform<f64>>,
    goal: Option<Uniform<f64>>,
    per_agent: bool,
}

impl ShiftGenerator {
    /// Half widths must be finite and ≥ 0 (0 draws nothing for that shift).
    pub fn new(
        seed: u64,
        stream: u64,
        start_half_width: f64,
        goal_half_width: f64,
        per_agent: bool,
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        let uniform = |w: f64| {
            (w > 0.0).then(|| Uniform::new_inclusive(-w, w).expect("validated half width"))
        };
        Self {
            rng,
            start: uniform(start_half_width),
            goal: uniform(goal_half_width),
            per_agent,
        }
    }

    fn draw(&mut self, which: Option<Uniform<f64>>) -> Vector3 {
        match which {
            Some(u) => std::array::from_fn(|_| u.sample(&mut self.rng)),
            None => [0.0; DIMENSIONS],
        }
    }

    /// The next trial's shift.
    pub fn next_shift(&mut self) -> TrialShift {
        if self.per_agent {
            let (ps, pg) = (self.draw(self.start), self.draw(self.goal));
            let (qs, qg) = (self.draw(self.start), self.draw(self.goal));
            TrialShift {
                start: [ps, qs],
                goal: [pg, qg],
            }
        } else {
            let (s, g) = (self.draw(self.start), self.draw(self.goal));
            TrialShift {
                start: [s, s],
                goal: [g, g],
            }
        }
    }
}

/// Purpose tag of the per-session sweep draws (random axes, session shifts).
pub const DRAW_PURPOSE: u64 = 0x0064_7261_7773;

/// A seed for one purpose derived from the master seed (SplitMix64 of
/// `master ^ purpose`), so different purposes never share a stream.
pub fn derive_seed(master: u64, purpose: u64) -> u64 {
    let mut z = (master ^ purpose).wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// ChaCha8 for `purpose`, seeded from `master`, on stream `stream` (a
/// session index): its numbers depend on these three values only.
pub fn stream_rng(master: u64, purpose: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(master, purpose));
    rng.set_stream(stream);
    rng
}
