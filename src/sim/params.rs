//! Model parameters (paper Sec. 2 and 3, docs/model.md §1) and the per-agent
//! description of a scenario.

/// Number of spatial coordinates (x, y, z).
pub const DIMENSIONS: usize = 3;

/// Number of agents: the paper's two, P and Q.
pub const AGENTS: usize = 2;

/// Largest trial length accepted, in samples (about 83 min at 200 Hz).
pub const MAX_TRIAL_SAMPLES: usize = 1_000_000;

/// One value per agent, P (index 0) then Q (index 1).
pub type PerAgent<T> = [T; AGENTS];

/// The two agents of the paper, P (index 0) and Q (index 1).
pub const AGENT_NAMES: PerAgent<&str> = ["P", "Q"];

/// The index of the agent named `name` (P or Q).
pub fn agent_index(name: &str) -> Option<usize> {
    AGENT_NAMES.iter().position(|a| *a == name)
}

/// Names of the coordinates, in index order.
pub const COORDINATE_NAMES: [&str; DIMENSIONS] = ["x", "y", "z"];

/// A point or vector in task space, in cm.
pub type Vector3 = [f64; DIMENSIONS];

/// Global model constants. All rates are **per sample** (5 ms, docs/model.md §1);
/// the integration step is one sample. Defaults are the paper's values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Parameters {
    /// α of Eq. (1), per sample. Paper: 0.75.
    pub alpha: f64,
    /// β of Eq. (1). Paper: α/4 = 0.1875.
    pub beta: f64,
    /// α_ξ of Eq. (4), steepness of the canonical sigmoid. Paper: 1.
    pub alpha_xi: f64,
    /// α_w of Eq. (5), scaling of all DMP weights. Paper: 1.
    pub alpha_w: f64,
    /// T of Eq. (3): duration of the goal ramp, in samples. docs/model.md: 800.
    pub ramp_samples: usize,
    /// Length of one trial, in samples. docs/model.md: 1000 (5 s at 200 Hz).
    pub trial_samples: usize,
    /// k of Eq. (8), spring constant in N/cm. Paper: 0.95.
    pub spring_constant: f64,
    /// d of Eq. (8), spring rest length in cm. Paper: 50.
    pub rest_length: f64,
    /// a of Eqs. (14) and (17), filter constant. Paper: 0.98.
    pub filter: f64,
    /// Θ_T of Eq. (12), touch threshold in cm. Paper: 5.
    pub touch_threshold: f64,
    /// Θ_V of Eq. (13), radius of the visual field in cm. Paper: 20.
    pub vision_threshold: f64,
    /// Θ_D of Eq. (15), dead zone of the displacement sensor in cm. Paper: 1.
    pub displacement_threshold: f64,
    /// ε of Eq. (15): an agent is inhibited (η = 0) unless ‖u^A‖ < ε. Paper: 1e-4.
    pub inhibition_epsilon: f64,
}

impl Default for Parameters {
    fn default() -> Self {
        Self {
            alpha: 0.75,
            beta: 0.75 / 4.0,
            alpha_xi: 1.0,
            alpha_w: 1.0,
            ramp_samples: 800,
            trial_samples: 1000,
            spring_constant: 0.95,
            rest_length: 50.0,
            filter: 0.98,
            touch_threshold: 5.0,
            vision_threshold: 20.0,
            displacement_threshold: 1.0,
            inhibition_epsilon: 1e-4,
        }
    }
}

/// Gaussian kernels of Eq. (6), shared by every agent and coordinate.
#[derive(Clone, Debug, PartialEq)]
pub struct Kernels {
    /// Centres c_i in normalised time t/T.
    pub centres: Vec<f64>,
    /// Widths σ_i in normalised time.
    pub widths: Vec<f64>,
}

impl Kernels {
    /// `count` centres evenly spaced on [0, 1], both ends included, all of
    /// width `width` (docs/model.md §2: 10 kernels, σ = 0.1). One kernel sits at 0.
    pub fn evenly_spaced(count: usize, width: f64) -> Self {
        let centres = (0..count)
            .map(|i| {
                if count > 1 {
                    i as f64 / (count - 1) as f64
                } else {
                    0.0
                }
            })
            .collect();
        Self {
            centres,
            widths: vec![width; count],
        }
    }

    /// Number of kernels.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// True when there are no kernels (then f ≡ 0).
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }
}

impl Default for Kernels {
    fn default() -> Self {
        Self::evenly_spaced(10, 0.1)
    }
}

/// What drives an agent (docs/model.md §10).
#[derive(Clone, Debug, Default, PartialEq)]
pub enum AgentKind {
    /// A DMP that the spring pushes (§§2–3).
    #[default]
    Dmp,
    /// A DMP that the spring does not move: its actual path drops F^S/m
    /// (m → ∞), so y = y_p, D ≡ 0 and it never learns (Fig. 4's human).
    Rigid,
    /// A recorded path: in sample n the agent is at row min(n, N − 1),
    /// translated so that row 0 is at the trial's start. No DMP, no
    /// learning, no sensors that act.
    Replay {
        /// The recorded rows, cm, 5 ms apart (at least 2).
        path: std::sync::Arc<[Vector3]>,
    },
}

impl AgentKind {
    /// The replayed position in sample `n`, relative to the start: row
    /// min(n, N − 1) minus row 0. None unless a replay.
    pub fn replay_offset(&self, n: usize) -> Option<Vector3> {
        match self {
            Self::Replay { path } => {
                let row = path[n.min(path.len() - 1)];
                Some(std::array::from_fn(|i| row[i] - path[0][i]))
            }
            _ => None,
        }
    }
}

/// One agent: its kind, its DMP (Eqs. 1–6), avoidance weights Γ (Eq. 14),
/// learning rate μ (Eq. 18) and which coordinates learn.
#[derive(Clone, Debug, PartialEq)]
pub struct AgentSpec {
    /// A DMP, a rigid DMP or a replayed recording.
    pub kind: AgentKind,
    /// Start s of Eq. (3), cm.
    pub start: Vector3,
    /// Goal g of Eq. (3), cm.
    pub goal: Vector3,
    /// DMP weights ω_i of Eq. (5), one list per coordinate, one entry per kernel.
    pub weights: [Vec<f64>; DIMENSIONS],
    /// Mass m of Eq. (7). Paper: 1.
    pub mass: f64,
    /// Γ_T of Eq. (14), per coordinate.
    pub gamma_touch: Vector3,
    /// Γ_V of Eq. (14), per coordinate.
    pub gamma_vision: Vector3,
    /// μ of Eq. (18), per coordinate (0 never learns: a master, Fig. 2C).
    pub learning_rate: Vector3,
    /// Coordinates whose interaction weight ρ learns; D is 0 on the others.
    pub learns: [bool; DIMENSIONS],
}

impl AgentSpec {
    /// Whether the agent can learn at all by construction: a DMP (not rigid,
    /// not a replay) with some coordinate that learns (`learns`) at μ > 0
    /// (Eq. 18). Otherwise ρ can never move: the agent is `not_learning`
    /// (docs/model.md §4), whatever happens in its trials.
    pub fn can_learn(&self) -> bool {
        matches!(self.kind, AgentKind::Dmp)
            && (0..DIMENSIONS).any(|i| self.learns[i] && self.learning_rate[i] != 0.0)
    }

    /// An agent moving from `start` to `goal` with zero weights, no avoidance
    /// and no learning, on the given number of kernels.
    pub fn straight(start: Vector3, goal: Vector3, kernel_count: usize) -> Self {
        Self {
            kind: AgentKind::Dmp,
            start,
            goal,
            weights: std::array::from_fn(|_| vec![0.0; kernel_count]),
            mass: 1.0,
            gamma_touch: [0.0; DIMENSIONS],
            gamma_vision: [0.0; DIMENSIONS],
            learning_rate: [0.0; DIMENSIONS],
            learns: [false; DIMENSIONS],
        }
    }
}

/// The shape of an obstacle (docs/model.md §9). Its δ in Eqs. (12)–(13)
/// is the distance from the agent to the surface, 0 inside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A point: δ = |p − c|.
    Point,
    /// A ball of `radius` R: δ = max(|p − c| − R, 0). R = 0 is a point,
    /// exactly.
    Sphere {
        /// R, cm (≥ 0).
        radius: f64,
    },
    /// An axis-aligned box with half sizes h: δ = |max(|p − c| − h, 0)|
    /// (component-wise max, then the Euclidean norm).
    Cuboid {
        /// h per coordinate, cm (≥ 0).
        half_sizes: Vector3,
    },
    /// An upright cylinder (axis along z through c, c at mid-axis):
    /// δ = √(max(ρ_xy − R, 0)² + max(|p_z − c_z| − H, 0)²), ρ_xy the
    /// distance from p to the axis in the x–y plane.
    Cylinder {
        /// R, cm (≥ 0).
        radius: f64,
        /// H, cm (≥ 0).
        half_height: f64,
    },
}

/// Which shape an obstacle has, without its sizes: the one place a shape's
/// name is kept (manifests, `obstacles.parquet`, plots).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShapeKind {
    /// [`Shape::Point`].
    Point,
    /// [`Shape::Sphere`].
    Sphere,
    /// [`Shape::Cuboid`].
    Cuboid,
    /// [`Shape::Cylinder`].
    Cylinder,
}

impl ShapeKind {
    /// Every kind.
    pub const ALL: [Self; 4] = [Self::Point, Self::Sphere, Self::Cuboid, Self::Cylinder];

    /// Its name in manifests and tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Point => "point",
            Self::Sphere => "sphere",
            Self::Cuboid => "box",
            Self::Cylinder => "cylinder",
        }
    }

    /// The kind named `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

impl Shape {
    /// Its kind.
    pub fn kind(&self) -> ShapeKind {
        match self {
            Self::Point => ShapeKind::Point,
            Self::Sphere { .. } => ShapeKind::Sphere,
            Self::Cuboid { .. } => ShapeKind::Cuboid,
            Self::Cylinder { .. } => ShapeKind::Cylinder,
        }
    }

    /// Its name in manifests and tables ("point", "sphere", "box",
    /// "cylinder").
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }
}

/// An obstacle: where it is and its shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle {
    /// Its centre c, cm.
    pub centre: Vector3,
    /// Its shape.
    pub shape: Shape,
}

impl Obstacle {
    /// A point at `centre`.
    pub fn point(centre: Vector3) -> Self {
        Self {
            centre,
            shape: Shape::Point,
        }
    }

    /// A ball of `radius` around `centre`.
    pub fn sphere(centre: Vector3, radius: f64) -> Self {
        Self {
            centre,
            shape: Shape::Sphere { radius },
        }
    }

    /// An axis-aligned box around `centre` with `half_sizes`.
    pub fn cuboid(centre: Vector3, half_sizes: Vector3) -> Self {
        Self {
            centre,
            shape: Shape::Cuboid { half_sizes },
        }
    }

    /// An upright cylinder with mid-axis point `centre`.
    pub fn cylinder(centre: Vector3, radius: f64, half_height: f64) -> Self {
        Self {
            centre,
            shape: Shape::Cylinder {
                radius,
                half_height,
            },
        }
    }

    /// δ from `p` to the surface, cm (the kernel evaluates the same
    /// equations, [`super::equations`], lane by lane).
    pub fn distance(&self, p: Vector3) -> f64 {
        use super::equations::{box_distance, cylinder_distance, sphere_distance};
        let d: Vector3 = std::array::from_fn(|i| p[i] - self.centre[i]);
        match self.shape {
            Shape::Point => sphere_distance(d, 0.0),
            Shape::Sphere { radius } => sphere_distance(d, radius),
            Shape::Cuboid { half_sizes } => box_distance(d, half_sizes),
            Shape::Cylinder {
                radius,
                half_height,
            } => cylinder_distance(d, radius, half_height),
        }
    }
}

/// A complete single experiment: two agents, obstacles and the
/// session's stopping rule (docs/model.md §4).
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Global constants.
    pub parameters: Parameters,
    /// Kernels of Eq. (6).
    pub kernels: Kernels,
    /// Agents P and Q.
    pub agents: PerAgent<AgentSpec>,
    /// Obstacles. Every agent senses every obstacle; the nearest counts.
    pub obstacles: Vec<Obstacle>,
    /// Cap on the number of learning trials (the control trial not counted). docs/model.md: 100.
    pub max_learning_trials: usize,
    /// Consecutive unchanged learning trials that mean convergence. docs/model.md: 5.
    pub convergence_window: usize,
}

/// Offset bump `p(c) = h·exp(−(c − c0)²/(2w²))` (docs/model.md §2) used to
/// hand-set a path shift of height `height` cm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bump {
    /// h, cm.
    pub height: f64,
    /// c0, normalised time.
    pub centre: f64,
    /// w, normalised time.
    pub width: f64,
}

impl Bump {
    /// The offset p(c) at normalised time `c`.
    pub fn offset(&self, c: f64) -> f64 {
        let u = c - self.centre;
        self.height * (-(u * u) / (2.0 * self.width * self.width)).exp()
    }
}

/// DMP weights that shift a path by the sum of `bumps` (docs/model.md §2):
/// `ω_i = α·β·p(c_i)`, since quasi-statically the DMP sits at r + f/(αβ).
pub fn weights_from_bumps(parameters: &Parameters, kernels: &Kernels, bumps: &[Bump]) -> Vec<f64> {
    kernels
        .centres
        .iter()
        .map(|&c| {
            let offset: f64 = bumps.iter().map(|b| b.offset(c)).sum();
            parameters.alpha * parameters.beta * offset
        })
        .collect()
}
