//! Seeded draws of a sweep: random axes and per-session shifts, drawn from
//! each session's own stream of the master seed ([`stream_rng`]), so a
//! session's draws are a pure function of (seed, session index).

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Uniform};
use serde_json::Value;

use super::path::Axis;
use crate::jitter::{DRAW_PURPOSE, stream_rng};
use crate::sim::{DIMENSIONS, TrialShift, Vector3};

/// How a random axis draws.
#[derive(Clone, Debug, PartialEq)]
pub enum Draw {
    /// U[low, high].
    Uniform(Uniform<f64>, [f64; 2]),
    /// N(mean, sd²).
    Normal(Normal<f64>),
    /// One of the values.
    Choice(Vec<Value>),
}

impl std::fmt::Display for Draw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Uniform(_, [low, high]) => write!(f, "uniform on [{low}, {high}]"),
            Self::Normal(n) => write!(f, "normal, mean {}, sd {}", n.mean(), n.std_dev()),
            Self::Choice(values) => {
                let values: Vec<String> = values.iter().map(Value::to_string).collect();
                write!(f, "one of {}", values.join(", "))
            }
        }
    }
}

/// A random axis.
#[derive(Clone, Debug, PartialEq)]
pub struct RandomAxis {
    /// The field.
    pub axis: Axis,
    /// Its distribution.
    pub draw: Draw,
}

impl RandomAxis {
    /// True when every draw is a number (a Float64 column).
    pub fn is_numeric(&self) -> bool {
        match &self.draw {
            Draw::Choice(values) => values.iter().all(Value::is_number),
            _ => true,
        }
    }
}

/// The per-session shift, validated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SessionShift {
    /// Half width of the start shift, cm.
    pub start: f64,
    /// Half width of the goal shift, cm.
    pub goal: f64,
    /// Per agent instead of shared.
    pub per_agent: bool,
}

/// The draws of session `index`: one value per random axis, in order, then
/// the session shift, all from the session's own stream of `seed`.
pub(super) fn session_draws(
    seed: u64,
    index: u64,
    random: &[RandomAxis],
    session_shift: Option<SessionShift>,
) -> (Vec<Value>, TrialShift) {
    let mut rng = stream_rng(seed, DRAW_PURPOSE, index);
    let random_values: Vec<Value> = random.iter().map(|r| draw(&r.draw, &mut rng)).collect();
    let session_shift = session_shift
        .map(|s| draw_shift(&s, &mut rng))
        .unwrap_or_default();
    (random_values, session_shift)
}

fn draw(draw: &Draw, rng: &mut ChaCha8Rng) -> Value {
    match draw {
        Draw::Uniform(u, _) => Value::from(u.sample(rng)),
        Draw::Normal(n) => Value::from(n.sample(rng)),
        Draw::Choice(values) => {
            let pick = Uniform::new(0, values.len()).expect("validated: not empty");
            values[pick.sample(rng)].clone()
        }
    }
}

fn draw_shift(shift: &SessionShift, rng: &mut ChaCha8Rng) -> TrialShift {
    let mut vector = |w: f64| -> Vector3 {
        match Uniform::new_inclusive(-w, w) {
            Ok(u) if w > 0.0 => std::array::from_fn(|_| u.sample(rng)),
            _ => [0.0; DIMENSIONS],
        }
    };
    if shift.per_agent {
        let (ps, pg) = (vector(shift.start), vector(shift.goal));
        let (qs, qg) = (vector(shift.start), vector(shift.goal));
        TrialShift {
            start: [ps, qs],
            goal: [pg, qg],
        }
    } else {
        let (s, g) = (vector(shift.start), vector(shift.goal));
        TrialShift {
            start: [s, s],
            goal: [g, g],
        }
    }
}
