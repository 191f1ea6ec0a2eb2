//! Single-experiment manifests: raw JSON structs close to the input
//! (`deny_unknown_fields`), validated into an [`Experiment`]. Every error
//! names the file, the field and the reason. The raw `sweep` section of a
//! sweep manifest is in [`sweep`]; `crate::sweep` validates it into a plan.

use std::path::{Path, PathBuf};

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::sim::fit::{Fit, fit_demonstration, minimum_rows};
use crate::sim::{
    AGENT_NAMES, AgentKind, AgentSpec, Bump, COORDINATE_NAMES, DIMENSIONS, Kernels, Obstacle,
    Parameters, Scenario, Shape, Vector3, uncoupled_path_position, weights_from_bumps,
};

pub mod sweep;

/// A manifest that could not be read or is not valid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: field `{field}`: {reason}", file.display())]
pub struct ManifestError {
    /// The manifest file.
    pub file: PathBuf,
    /// Dotted path of the offending field (`agents.P.mass`), or `(root)`.
    pub field: String,
    /// What is wrong, and what is expected.
    pub reason: String,
}

pub use crate::sim::MAX_TRIAL_SAMPLES;
/// Largest `traces.parquet` a single experiment may request, in rows
/// (about 30 columns of 8 bytes each: some 10 GB uncompressed).
pub const MAX_TRACE_ROWS: u64 = 40_000_000;
/// Largest cap on learning trials accepted.
pub const MAX_LEARNING_TRIALS: usize = 100_000;
/// Largest number of kernels accepted.
pub const MAX_KERNELS: usize = 1_000;
/// Largest start or goal shift half width (jitter, session shift), cm.
pub const MAX_SHIFT_CM: f64 = 1e6;
/// Most obstacles a manifest may place (each costs a distance per sample
/// and agent).
pub const MAX_OBSTACLES: usize = 1_000;
/// Longest `description`, in characters (it becomes the plots' titles).
pub const MAX_DESCRIPTION_CHARS: usize = 4_096;
/// Longest `name`, in bytes (it names folders; with `-session-N` or
/// `-shard-I-of-N` appended the name stays within a file name's 255).
pub const MAX_NAME_BYTES: usize = 200;

/// Global constants as written in a manifest; absent fields take the
/// paper's values, and an absent β is α/4 (critical damping, Sec. 4.1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawParameters {
    /// α of Eq. (1) (> 0).
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub alpha: Option<f64>,
    /// β of Eq. (1) (> 0); default α/4.
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub beta: Option<f64>,
    /// α_ξ of Eq. (4) (> 0).
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub alpha_xi: Option<f64>,
    /// α_w of Eq. (5).
    pub alpha_w: Option<f64>,
    /// T of Eq. (3), samples.
    #[schemars(range(min = 1, max = MAX_TRIAL_SAMPLES))]
    pub ramp_samples: Option<usize>,
    /// Samples per trial.
    #[schemars(range(min = 1, max = MAX_TRIAL_SAMPLES))]
    pub trial_samples: Option<usize>,
    /// k of Eq. (8), N/cm (≥ 0).
    #[schemars(range(min = 0))]
    pub spring_constant: Option<f64>,
    /// d of Eq. (8), cm (≥ 0).
    #[schemars(range(min = 0))]
    pub rest_length: Option<f64>,
    /// a of Eqs. (14), (17), in [0, 1).
    #[schemars(range(min = 0), extend("exclusiveMaximum" = 1))]
    pub filter: Option<f64>,
    /// Θ_T of Eq. (12), cm (≥ 0).
    #[schemars(range(min = 0))]
    pub touch_threshold: Option<f64>,
    /// Θ_V of Eq. (13), cm (> 0).
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub vision_threshold: Option<f64>,
    /// Θ_D of Eq. (15), cm (≥ 0).
    #[schemars(range(min = 0))]
    pub displacement_threshold: Option<f64>,
    /// ε of Eq. (15) (> 0).
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub inhibition_epsilon: Option<f64>,
}

/// Kernels of Eq. (6): `count` evenly spaced on [0, 1] of one `width`, or
/// explicit `centres` and `widths`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawKernels {
    /// Number of evenly spaced kernels (default 10).
    #[schemars(range(min = 1, max = MAX_KERNELS))]
    pub count: Option<usize>,
    /// Width σ of every kernel (default 0.1, or 1/count when an agent fits a
    /// demonstration).
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub width: Option<f64>,
    /// Explicit centres (with `widths`, instead of count/width).
    #[schemars(length(min = 1, max = MAX_KERNELS))]
    pub centres: Option<Vec<f64>>,
    /// Explicit widths, one per centre (each > 0).
    #[schemars(length(min = 1, max = MAX_KERNELS), extend("items" = {"type": "number", "exclusiveMinimum": 0}))]
    pub widths: Option<Vec<f64>>,
}

/// A number for all three coordinates, or one per coordinate `[x, y, z]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum PerCoordinate {
    /// The same value on x, y and z.
    All(f64),
    /// One value per coordinate.
    Each(Vector3),
}

impl PerCoordinate {
    /// The value per coordinate.
    pub fn values(self) -> Vector3 {
        match self {
            Self::All(v) => [v; DIMENSIONS],
            Self::Each(v) => v,
        }
    }
}

impl Default for PerCoordinate {
    fn default() -> Self {
        Self::All(0.0)
    }
}

/// A coordinate name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Coordinate {
    /// x, index 0.
    X,
    /// y, index 1.
    Y,
    /// z, index 2.
    Z,
}

/// DMP weights of one coordinate: the ω_i directly (`values`, one per
/// kernel) or a sum of offset bumps (`bumps`, docs/model.md §2).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawWeights {
    /// ω_i, one per kernel.
    pub values: Option<Vec<f64>>,
    /// Offset bumps whose sum shifts the path; ω_i = αβ·Σp(c_i).
    pub bumps: Option<Vec<RawBump>>,
}

/// An offset bump `p(c) = h·exp(−(c − c0)²/(2w²))` (docs/model.md §2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawBump {
    /// h, cm.
    pub height: f64,
    /// c0, normalised time.
    pub centre: f64,
    /// w, normalised time (> 0).
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub width: f64,
}

/// Weights per coordinate; an absent coordinate has zero weights.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawAgentWeights {
    /// x weights.
    pub x: Option<RawWeights>,
    /// y weights.
    pub y: Option<RawWeights>,
    /// z weights.
    pub z: Option<RawWeights>,
}

fn one() -> f64 {
    1.0
}

/// What drives an agent (docs/model.md §10).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum RawAgentKind {
    /// A DMP that the spring pushes (the default).
    #[default]
    Dmp,
    /// A DMP that the spring does not move; it never learns.
    Rigid,
    /// A recorded path (`path`), replayed from the agent's start.
    Replay,
}

/// Weights fitted to a recorded path (docs/model.md, "Weights from a
/// demonstration").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawDemonstration {
    /// CSV or parquet file with columns x, y, z (cm) and optionally time_s,
    /// relative to the manifest's folder.
    pub file: PathBuf,
    /// Ridge λ of the least-squares fit (default 0, ≥ 0).
    #[serde(default)]
    #[schemars(range(min = 0))]
    pub lambda: Option<f64>,
}

/// The recording a replay agent plays back.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawReplay {
    /// CSV or parquet file with columns x, y, z (cm) and optionally time_s.
    pub file: PathBuf,
}

/// One agent as written in a manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawAgent {
    /// "dmp" (default), "rigid" or "replay".
    #[serde(default)]
    pub kind: RawAgentKind,
    /// Start s, cm (default: a demonstration's or a replay's first row).
    #[serde(default)]
    pub start: Option<Vector3>,
    /// Goal g, cm (default: a demonstration's last row; a replay has none).
    #[serde(default)]
    pub goal: Option<Vector3>,
    /// A replay's recorded rows, cm, one per 5 ms sample (at least 2).
    #[schemars(length(min = 2))]
    pub path: Option<Vec<Vector3>>,
    /// DMP weights (Eq. 5).
    #[serde(default)]
    pub weights: RawAgentWeights,
    /// Fit every coordinate's weights to a recorded path instead of `weights`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub demonstration: Option<RawDemonstration>,
    /// A replay agent's recorded path as a file (CSV or parquet, like a
    /// demonstration), relative to the manifest's folder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay: Option<RawReplay>,
    /// Mass m (default 1, > 0).
    #[serde(default = "one")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub mass: f64,
    /// Γ_T of Eq. (14).
    #[serde(default)]
    pub gamma_touch: PerCoordinate,
    /// Γ_V of Eq. (14).
    #[serde(default)]
    pub gamma_vision: PerCoordinate,
    /// μ of Eq. (18) (≥ 0, for all coordinates or each).
    #[serde(default)]
    #[schemars(extend("minimum" = 0, "items" = {"type": "number", "minimum": 0}))]
    pub learning_rate: PerCoordinate,
    /// Coordinates that learn, e.g. `["y"]`.
    #[serde(default)]
    pub learns: Vec<Coordinate>,
}

/// Agents P and Q.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawAgents {
    /// Agent P.
    #[serde(rename = "P")]
    pub p: RawAgent,
    /// Agent Q.
    #[serde(rename = "Q")]
    pub q: RawAgent,
}

/// "On the uncoupled planned path of `agent` at sample round(fraction·T)".
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OnPlannedPath {
    /// "P" or "Q".
    #[schemars(extend("enum" = ["P", "Q"]))]
    pub agent: String,
    /// f, in units of the ramp length T (≥ 0).
    #[schemars(range(min = 0))]
    pub fraction: f64,
}

/// The kind of an obstacle's shape (docs/model.md §9).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum RawShapeKind {
    /// A point (the default).
    #[default]
    Point,
    /// A ball: give `radius`.
    Sphere,
    /// An axis-aligned box: give `half_sizes`.
    Box,
    /// An upright cylinder (axis along z): give `radius` and `half_height`.
    Cylinder,
}

/// An obstacle: its placement (`at`, or `on_planned_path` plus an optional
/// `offset`) and its shape (a point unless `shape` says otherwise; δ is the
/// distance to the surface, docs/model.md §9).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawObstacle {
    /// Coordinates of its centre, cm.
    pub at: Option<Vector3>,
    /// Centre placed on an agent's uncoupled planned path (docs/model.md §5).
    pub on_planned_path: Option<OnPlannedPath>,
    /// Added to the `on_planned_path` position, cm.
    pub offset: Option<Vector3>,
    /// "point" (default), "sphere", "box" or "cylinder".
    #[serde(default)]
    pub shape: RawShapeKind,
    /// R of a sphere or cylinder, cm (≥ 0).
    #[schemars(range(min = 0))]
    pub radius: Option<f64>,
    /// Half sizes of a box per coordinate, cm (≥ 0).
    #[schemars(extend("items" = {"type": "number", "minimum": 0}))]
    pub half_sizes: Option<Vector3>,
    /// Half height H of a cylinder, cm (≥ 0).
    #[schemars(range(min = 0))]
    pub half_height: Option<f64>,
}

impl RawObstacle {
    /// The shape, with every size given exactly when the shape needs it.
    fn shape(&self, check: &Checker<'_>, field: &str) -> Result<Shape, ManifestError> {
        let size = |name: &str, value: Option<f64>| -> Result<f64, ManifestError> {
            let value = value.ok_or_else(|| {
                check.error(
                    format!("{field}.{name}"),
                    format!("a {:?} obstacle needs `{name}`", self.shape).to_lowercase(),
                )
            })?;
            check.non_negative(&format!("{field}.{name}"), value)
        };
        let extra = |name: &str, given: bool| -> Result<(), ManifestError> {
            if given {
                Err(check.error(
                    format!("{field}.{name}"),
                    format!(
                        "does not apply to a {} obstacle; remove it or change `shape`",
                        format!("{:?}", self.shape).to_lowercase()
                    ),
                ))
            } else {
                Ok(())
            }
        };
        Ok(match self.shape {
            RawShapeKind::Point => {
                extra("radius", self.radius.is_some())?;
                extra("half_sizes", self.half_sizes.is_some())?;
                extra("half_height", self.half_height.is_some())?;
                Shape::Point
            }
            RawShapeKind::Sphere => {
                extra("half_sizes", self.half_sizes.is_some())?;
                extra("half_height", self.half_height.is_some())?;
                Shape::Sphere {
                    radius: size("radius", self.radius)?,
                }
            }
            RawShapeKind::Box => {
                extra("radius", self.radius.is_some())?;
                extra("half_height", self.half_height.is_some())?;
                let half = self.half_sizes.ok_or_else(|| {
                    check.error(
                        format!("{field}.half_sizes"),
                        "a box obstacle needs `half_sizes` [hx, hy, hz]",
                    )
                })?;
                let mut half_sizes = [0.0; 3];
                for (i, (h, name)) in half.iter().zip(COORDINATE_NAMES).enumerate() {
                    half_sizes[i] =
                        check.non_negative(&format!("{field}.half_sizes.{name}"), *h)?;
                }
                Shape::Cuboid { half_sizes }
            }
            RawShapeKind::Cylinder => {
                extra("half_sizes", self.half_sizes.is_some())?;
                Shape::Cylinder {
                    radius: size("radius", self.radius)?,
                    half_height: size("half_height", self.half_height)?,
                }
            }
        })
    }
}

/// Per-trial jitter of start and goal: each shift drawn U[−half_width,
/// half_width] cm per coordinate before every trial (the control trial too).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawJitter {
    /// Half width of the start shift, cm.
    #[schemars(range(min = 0, max = MAX_SHIFT_CM))]
    pub start: f64,
    /// Half width of the goal shift, cm.
    #[schemars(range(min = 0, max = MAX_SHIFT_CM))]
    pub goal: f64,
    /// Independent shifts per agent instead of one shared by both (docs/model.md §5 warns).
    #[serde(default)]
    pub per_agent: bool,
    /// Seed of the random stream (single experiments; a sweep uses its master seed).
    #[serde(default)]
    pub seed: u64,
}

fn default_cap() -> usize {
    100
}

fn default_window() -> usize {
    5
}

/// A manifest as written: a single experiment, or a sweep when `sweep` is present.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawExperiment {
    /// Short name, used for the output folder (a plain folder name).
    #[serde(default)]
    #[schemars(length(min = 1), pattern(r"^[^./\\][^/\\]*$"))]
    pub name: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// Global constants.
    #[serde(default)]
    pub parameters: RawParameters,
    /// Kernels of Eq. (6).
    #[serde(default)]
    pub kernels: RawKernels,
    /// P and Q.
    pub agents: RawAgents,
    /// Point obstacles.
    #[serde(default)]
    pub obstacles: Vec<RawObstacle>,
    /// Cap on learning trials (default 100).
    #[serde(default = "default_cap")]
    #[schemars(range(min = 1, max = MAX_LEARNING_TRIALS))]
    pub max_learning_trials: usize,
    /// Unchanged trials in a row that mean convergence (default 5; at most
    /// `max_learning_trials`).
    #[serde(default = "default_window")]
    #[schemars(range(min = 1, max = MAX_LEARNING_TRIALS))]
    pub convergence_window: usize,
    /// Record per-sample traces (traces.parquet).
    #[serde(default)]
    pub traces: bool,
    /// Per-trial jitter of start and goal.
    #[serde(default)]
    pub jitter: Option<RawJitter>,
    /// Present in sweep manifests: the axes to vary (see [`crate::sweep`]).
    #[serde(default)]
    pub sweep: Option<sweep::RawSweep>,
}

/// Per-trial jitter, validated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jitter {
    /// Half width of the start shift, cm.
    pub start: f64,
    /// Half width of the goal shift, cm.
    pub goal: f64,
    /// Independent shifts per agent.
    pub per_agent: bool,
    /// Seed.
    pub seed: u64,
}

/// An agent whose weights were fitted to a demonstration.
#[derive(Clone, Debug, PartialEq)]
pub struct AgentFit {
    /// "P" or "Q".
    pub agent: String,
    /// The demonstration file, resolved against the manifest's folder.
    pub file: PathBuf,
    /// Ridge λ used.
    pub lambda: f64,
    /// Weights and fit error per coordinate.
    pub fit: Fit,
    /// The demonstration's rows as fitted (after any resampling), cm.
    pub rows: std::sync::Arc<[Vector3]>,
}

/// A validated single experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// Name for the output folder.
    pub name: String,
    /// The model.
    pub scenario: Scenario,
    /// Record per-sample traces.
    pub traces: bool,
    /// Per-trial jitter, if any.
    pub jitter: Option<Jitter>,
    /// Agents whose weights were fitted to a demonstration, P before Q.
    pub fits: Vec<AgentFit>,
    /// The files the manifest refers to, read and hashed (shared by every
    /// cell and session of a sweep).
    pub inputs: crate::inputs::Inputs,
}

/// Collects the file name for error messages, and reads the files the
/// manifest refers to.
pub(crate) struct Checker<'a> {
    pub file: &'a Path,
    pub inputs: &'a crate::inputs::Inputs,
}

impl Checker<'_> {
    pub(crate) fn error(
        &self,
        field: impl Into<String>,
        reason: impl Into<String>,
    ) -> ManifestError {
        ManifestError {
            file: self.file.to_path_buf(),
            field: field.into(),
            reason: reason.into(),
        }
    }

    pub(crate) fn finite(&self, field: &str, value: f64) -> Result<f64, ManifestError> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(self.error(field, format!("must be a finite number, got {value}")))
        }
    }

    pub(crate) fn positive(&self, field: &str, value: f64) -> Result<f64, ManifestError> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(self.error(field, format!("must be a finite number > 0, got {value}")))
        }
    }

    pub(crate) fn non_negative(&self, field: &str, value: f64) -> Result<f64, ManifestError> {
        if value.is_finite() && value >= 0.0 {
            Ok(value)
        } else {
            Err(self.error(field, format!("must be a finite number >= 0, got {value}")))
        }
    }

    /// A shift half width in cm: finite, >= 0 and at most [`MAX_SHIFT_CM`].
    pub(crate) fn shift(&self, field: &str, value: f64) -> Result<f64, ManifestError> {
        if value.is_finite() && (0.0..=MAX_SHIFT_CM).contains(&value) {
            Ok(value)
        } else {
            Err(self.error(
                field,
                format!("must be a number of cm between 0 and {MAX_SHIFT_CM:e}, got {value}"),
            ))
        }
    }

    pub(crate) fn vector(&self, field: &str, value: Vector3) -> Result<Vector3, ManifestError> {
        for (i, v) in value.iter().enumerate() {
            self.finite(&format!("{field}[{i}]"), *v)?;
        }
        Ok(value)
    }

    pub(crate) fn count(
        &self,
        field: &str,
        value: usize,
        low: usize,
        high: usize,
    ) -> Result<usize, ManifestError> {
        if (low..=high).contains(&value) {
            Ok(value)
        } else {
            Err(self.error(
                field,
                format!("must be between {low} and {high}, got {value}"),
            ))
        }
    }
}

/// Parses JSON text into `T`, naming the failing field (via
/// `serde_path_to_error`) or the line and column of broken JSON.
pub fn parse_json<T: serde::de::DeserializeOwned>(
    file: &Path,
    text: &str,
) -> Result<T, ManifestError> {
    check_strict_json(file, text)?;
    let deserializer = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let field = if path == "." || path.is_empty() {
            "(root)".to_string()
        } else {
            path
        };
        ManifestError {
            file: file.to_path_buf(),
            field,
            reason: inner.to_string(),
        }
    })
}

/// A JSON walk that refuses a key repeated in one object (serde_json
/// would keep the last silently), naming its path.
struct NoDuplicates(String);

impl NoDuplicates {
    fn child(&self, key: &str) -> String {
        if self.0.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.0)
        }
    }
}

impl<'de> serde::de::DeserializeSeed<'de> for NoDuplicates {
    type Value = ();
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> serde::de::Visitor<'de> for NoDuplicates {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("JSON")
    }
    fn visit_bool<E>(self, _: bool) -> Result<(), E> {
        Ok(())
    }
    fn visit_i64<E>(self, _: i64) -> Result<(), E> {
        Ok(())
    }
    fn visit_u64<E>(self, _: u64) -> Result<(), E> {
        Ok(())
    }
    fn visit_f64<E>(self, _: f64) -> Result<(), E> {
        Ok(())
    }
    fn visit_str<E>(self, _: &str) -> Result<(), E> {
        Ok(())
    }
    fn visit_unit<E>(self) -> Result<(), E> {
        Ok(())
    }
    fn visit_none<E>(self) -> Result<(), E> {
        Ok(())
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let mut i = 0;
        while seq
            .next_element_seed(NoDuplicates(format!("{}[{i}]", self.0)))?
            .is_some()
        {
            i += 1;
        }
        Ok(())
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let mut seen = std::collections::HashSet::new();
        while let Some(key) = map.next_key::<String>()? {
            let path = self.child(&key);
            if !seen.insert(key) {
                return Err(serde::de::Error::custom(format!(
                    "duplicate key `{path}` (JSON would keep only the last); give each key once"
                )));
            }
            map.next_value_seed(NoDuplicates(path))?;
        }
        Ok(())
    }
}

/// Refuses JSON text with a key repeated in one object or anything after
/// its value, naming the key's path or the line and column.
pub fn check_strict_json(file: &Path, text: &str) -> Result<(), ManifestError> {
    use serde::de::DeserializeSeed;
    let mut deserializer = serde_json::Deserializer::from_str(text);
    let result = NoDuplicates(String::new())
        .deserialize(&mut deserializer)
        .and_then(|()| deserializer.end());
    result.map_err(|e| {
        let mut reason = e.to_string();
        // "… at line L column C" moved next to the key it locates.
        if let Some(at) = reason.rfind(" at line ")
            && let Some(rest) = reason.strip_prefix("duplicate key `")
            && let Some(end) = rest.find('`')
        {
            let position = reason[at..].to_string();
            let key_end = "duplicate key `".len() + end + 1;
            reason = format!(
                "{}{position}{}",
                &reason[..key_end],
                &reason[key_end..at]
            );
        }
        let field = reason
            .strip_prefix("duplicate key `")
            .and_then(|r| r.split('`').next())
            .map(str::to_string)
            .unwrap_or_else(|| "(root)".into());
        ManifestError {
            file: file.to_path_buf(),
            field,
            reason: if reason.starts_with("trailing characters") {
                format!(
                    "{reason}: there is text after the manifest's JSON object; remove it (one object per file)"
                )
            } else {
                reason
            },
        }
    })
}

/// Deserializes an already parsed JSON value into `T`, naming the failing field.
pub fn from_value<T: serde::de::DeserializeOwned>(
    file: &Path,
    value: serde_json::Value,
) -> Result<T, ManifestError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        ManifestError {
            file: file.to_path_buf(),
            field: if path == "." || path.is_empty() {
                "(root)".to_string()
            } else {
                path
            },
            reason: e.into_inner().to_string(),
        }
    })
}

/// The JSON Schema (2020-12) of manifests, with every limit the validator
/// enforces on a single field (`idmp schema` prints it).
pub fn schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(RawExperiment)).unwrap_or_default()
}

/// Reads a file's text, turning I/O errors into a [`ManifestError`].
pub fn read_text(file: &Path) -> Result<String, ManifestError> {
    let error = |reason: String| ManifestError {
        file: file.to_path_buf(),
        field: "(file)".into(),
        reason,
    };
    let bytes =
        crate::folder::read_user_file(file, crate::folder::MAX_MANIFEST_BYTES, "a manifest")
            .map_err(|e| {
                error(if crate::folder::is_bad_file(&e) {
                    format!("{e}; give the path of a JSON manifest")
                } else {
                    format!("cannot read the manifest: {e}; check the path")
                })
            })?;
    String::from_utf8(bytes).map_err(|e| {
        error(format!(
            "is not UTF-8 text (byte {}); a manifest is a JSON file",
            e.utf8_error().valid_up_to()
        ))
    })
}

/// Reads and validates a single-experiment manifest.
pub fn load_experiment(file: &Path) -> Result<Experiment, ManifestError> {
    experiment_from_text(file, &read_text(file)?)
}

/// Validates the text of a single-experiment manifest read from `file`.
pub fn experiment_from_text(file: &Path, text: &str) -> Result<Experiment, ManifestError> {
    let raw: RawExperiment = parse_json(file, text)?;
    raw.validate_with(file, &crate::inputs::Inputs::for_manifest(file))
}

impl RawParameters {
    /// Validates and fills defaults (β = α/4 unless given).
    pub(crate) fn validate(&self, check: &Checker<'_>) -> Result<Parameters, ManifestError> {
        let d = Parameters::default();
        let alpha = check.positive("parameters.alpha", self.alpha.unwrap_or(d.alpha))?;
        let beta = check.positive("parameters.beta", self.beta.unwrap_or(alpha / 4.0))?;
        let ramp_samples = check.count(
            "parameters.ramp_samples",
            self.ramp_samples.unwrap_or(d.ramp_samples),
            1,
            MAX_TRIAL_SAMPLES,
        )?;
        let trial_samples = check.count(
            "parameters.trial_samples",
            self.trial_samples.unwrap_or(d.trial_samples),
            1,
            MAX_TRIAL_SAMPLES,
        )?;
        let filter = check.non_negative("parameters.filter", self.filter.unwrap_or(d.filter))?;
        if filter >= 1.0 {
            return Err(check.error(
                "parameters.filter",
                format!("must be in [0, 1), got {filter}"),
            ));
        }
        Ok(Parameters {
            alpha,
            beta,
            alpha_xi: check.positive("parameters.alpha_xi", self.alpha_xi.unwrap_or(d.alpha_xi))?,
            alpha_w: check.finite("parameters.alpha_w", self.alpha_w.unwrap_or(d.alpha_w))?,
            ramp_samples,
            trial_samples,
            spring_constant: check.non_negative(
                "parameters.spring_constant",
                self.spring_constant.unwrap_or(d.spring_constant),
            )?,
            rest_length: check.non_negative(
                "parameters.rest_length",
                self.rest_length.unwrap_or(d.rest_length),
            )?,
            filter,
            touch_threshold: check.non_negative(
                "parameters.touch_threshold",
                self.touch_threshold.unwrap_or(d.touch_threshold),
            )?,
            vision_threshold: check.positive(
                "parameters.vision_threshold",
                self.vision_threshold.unwrap_or(d.vision_threshold),
            )?,
            displacement_threshold: check.non_negative(
                "parameters.displacement_threshold",
                self.displacement_threshold
                    .unwrap_or(d.displacement_threshold),
            )?,
            inhibition_epsilon: check.positive(
                "parameters.inhibition_epsilon",
                self.inhibition_epsilon.unwrap_or(d.inhibition_epsilon),
            )?,
        })
    }
}

impl RawKernels {
    pub(crate) fn validate(&self, check: &Checker<'_>) -> Result<Kernels, ManifestError> {
        match (&self.centres, &self.widths) {
            (None, None) => {
                let count =
                    check.count("kernels.count", self.count.unwrap_or(10), 1, MAX_KERNELS)?;
                let width = check.positive("kernels.width", self.width.unwrap_or(0.1))?;
                Ok(Kernels::evenly_spaced(count, width))
            }
            (Some(centres), Some(widths)) => {
                if self.count.is_some() || self.width.is_some() {
                    return Err(check.error(
                        "kernels",
                        "give either count/width or centres/widths, not both",
                    ));
                }
                check.count("kernels.centres", centres.len(), 1, MAX_KERNELS)?;
                if widths.len() != centres.len() {
                    return Err(check.error(
                        "kernels.widths",
                        format!(
                            "needs one width per centre ({}), got {}",
                            centres.len(),
                            widths.len()
                        ),
                    ));
                }
                for (i, c) in centres.iter().enumerate() {
                    check.finite(&format!("kernels.centres[{i}]"), *c)?;
                }
                for (i, w) in widths.iter().enumerate() {
                    check.positive(&format!("kernels.widths[{i}]"), *w)?;
                }
                Ok(Kernels {
                    centres: centres.clone(),
                    widths: widths.clone(),
                })
            }
            (Some(_), None) => {
                Err(check.error("kernels.widths", "is required with kernels.centres"))
            }
            (None, Some(_)) => {
                Err(check.error("kernels.centres", "is required with kernels.widths"))
            }
        }
    }
}

impl RawWeights {
    fn validate(
        &self,
        check: &Checker<'_>,
        field: &str,
        parameters: &Parameters,
        kernels: &Kernels,
    ) -> Result<Vec<f64>, ManifestError> {
        match (&self.values, &self.bumps) {
            (Some(values), None) => {
                if values.len() != kernels.len() {
                    return Err(check.error(
                        format!("{field}.values"),
                        format!(
                            "needs one weight per kernel ({}), got {}",
                            kernels.len(),
                            values.len()
                        ),
                    ));
                }
                for (i, v) in values.iter().enumerate() {
                    check.finite(&format!("{field}.values[{i}]"), *v)?;
                }
                Ok(values.clone())
            }
            (None, Some(bumps)) => {
                for (i, b) in bumps.iter().enumerate() {
                    check.finite(&format!("{field}.bumps[{i}].height"), b.height)?;
                    check.finite(&format!("{field}.bumps[{i}].centre"), b.centre)?;
                    check.positive(&format!("{field}.bumps[{i}].width"), b.width)?;
                }
                let bumps: Vec<Bump> = bumps
                    .iter()
                    .map(|b| Bump {
                        height: b.height,
                        centre: b.centre,
                        width: b.width,
                    })
                    .collect();
                Ok(weights_from_bumps(parameters, kernels, &bumps))
            }
            _ => Err(check.error(field, "give exactly one of `values` or `bumps`")),
        }
    }
}

impl RawAgent {
    /// The agent's kind; a rigid agent or a replay never learns, and a
    /// replay has a recorded path and no DMP of its own.
    fn kind(
        &self,
        check: &Checker<'_>,
        field: &str,
        learning_rate: &Vector3,
        learns: &[bool; DIMENSIONS],
        recorded: Option<Vec<Vector3>>,
    ) -> Result<AgentKind, ManifestError> {
        let never_learns = |what: &str| -> Result<(), ManifestError> {
            if learning_rate.iter().any(|mu| *mu != 0.0) {
                return Err(check.error(
                    format!("{field}.learning_rate"),
                    format!("a {what} agent never learns: remove `learning_rate` or make it a DMP"),
                ));
            }
            if learns.iter().any(|l| *l) {
                return Err(check.error(
                    format!("{field}.learns"),
                    format!("a {what} agent never learns: remove `learns` or make it a DMP"),
                ));
            }
            Ok(())
        };
        let not_for_replay = |name: &str, given: bool| -> Result<(), ManifestError> {
            if given {
                Err(check.error(
                    format!("{field}.{name}"),
                    "a replay agent has no DMP: remove it, or make the agent a \"dmp\"",
                ))
            } else {
                Ok(())
            }
        };
        if self.path.is_some() && self.kind != RawAgentKind::Replay {
            return Err(check.error(
                format!("{field}.path"),
                "only a replay agent has a recorded path: add \"kind\": \"replay\"",
            ));
        }
        Ok(match self.kind {
            RawAgentKind::Dmp => AgentKind::Dmp,
            RawAgentKind::Rigid => {
                never_learns("rigid")?;
                AgentKind::Rigid
            }
            RawAgentKind::Replay => {
                never_learns("replay")?;
                not_for_replay("goal", self.goal.is_some())?;
                not_for_replay("weights", self.weights != RawAgentWeights::default())?;
                let zero = |v: &PerCoordinate| v.values().iter().all(|x| *x == 0.0);
                not_for_replay("gamma_touch", !zero(&self.gamma_touch))?;
                not_for_replay("gamma_vision", !zero(&self.gamma_vision))?;
                if self.path.is_some() && recorded.is_some() {
                    return Err(check.error(
                        format!("{field}.path"),
                        "give the recording once: `path` rows or a `demonstration` file",
                    ));
                }
                if let Some(rows) = recorded {
                    return Ok(AgentKind::Replay { path: rows.into() });
                }
                let path = self.path.as_ref().ok_or_else(|| {
                    check.error(
                        format!("{field}.path"),
                        "a replay agent needs its recording: `path` rows [[x, y, z], ...] (5 ms apart) or a `demonstration` file",
                    )
                })?;
                if path.len() < 2 {
                    return Err(check.error(
                        format!("{field}.path"),
                        format!("needs at least 2 rows, got {}", path.len()),
                    ));
                }
                let rows = path
                    .iter()
                    .enumerate()
                    .map(|(n, row)| check.vector(&format!("{field}.path[{n}]"), *row))
                    .collect::<Result<Vec<_>, _>>()?;
                AgentKind::Replay { path: rows.into() }
            }
        })
    }

    pub(crate) fn validate(
        &self,
        check: &Checker<'_>,
        field: &str,
        parameters: &Parameters,
        kernels: &Kernels,
    ) -> Result<(AgentSpec, Option<AgentFit>), ManifestError> {
        let weights = [&self.weights.x, &self.weights.y, &self.weights.z];
        let mut resolved: [Vec<f64>; DIMENSIONS] = Default::default();
        for i in 0..DIMENSIONS {
            resolved[i] = match weights[i] {
                Some(w) => w.validate(
                    check,
                    &format!("{field}.weights.{}", COORDINATE_NAMES[i]),
                    parameters,
                    kernels,
                )?,
                None => vec![0.0; kernels.len()],
            };
        }
        let mut learns = [false; DIMENSIONS];
        for c in &self.learns {
            learns[*c as usize] = true;
        }
        let learning_rate = check.vector(
            &format!("{field}.learning_rate"),
            self.learning_rate.values(),
        )?;
        for (i, mu) in learning_rate.iter().enumerate() {
            check.non_negative(&format!("{field}.learning_rate[{i}]"), *mu)?;
        }
        let demonstration = match &self.demonstration {
            Some(d) => {
                if weights.iter().any(|w| w.is_some()) {
                    return Err(check.error(
                        format!("{field}.weights"),
                        "is fitted from `demonstration`; give either `weights` or `demonstration`, not both",
                    ));
                }
                let demo_field = format!("{field}.demonstration.file");
                let demo = check
                    .inputs
                    .recording(&d.file)
                    .map_err(|e| check.error(&demo_field, e.to_string()))?;
                let path = demo.file.clone();
                // A replay needs 2 rows; a fit needs T + 2 (docs/model.md).
                let rows = if self.kind == RawAgentKind::Replay {
                    2
                } else {
                    minimum_rows(parameters)
                };
                demo.require_rows(rows)
                    .map_err(|e| check.error(&demo_field, e.to_string()))?;
                let lambda = check.non_negative(
                    &format!("{field}.demonstration.lambda"),
                    d.lambda.unwrap_or(0.0),
                )?;
                Some((path, demo, lambda))
            }
            None => None,
        };
        let replayed = match &self.replay {
            Some(r) => {
                let replay_field = format!("{field}.replay.file");
                if self.kind != RawAgentKind::Replay || self.demonstration.is_some() {
                    return Err(check.error(
                        replay_field,
                        "is the recording of a replay agent: add \"kind\": \"replay\" and give no `demonstration`",
                    ));
                }
                let demo = check
                    .inputs
                    .recording(&r.file)
                    .map_err(|e| check.error(&replay_field, e.to_string()))?;
                demo.require_rows(2)
                    .map_err(|e| check.error(&replay_field, e.to_string()))?;
                Some(demo.rows.clone())
            }
            None => None,
        };
        let recorded = demonstration
            .as_ref()
            .map(|(_, d, _)| d.rows.clone())
            .or(replayed);
        let kind = self.kind(check, field, &learning_rate, &learns, recorded)?;
        let first = demonstration.as_ref().map(|(_, d, _)| d.rows[0]);
        let last = demonstration
            .as_ref()
            .and_then(|(_, d, _)| d.rows.last().copied());
        let required = |name: &str| {
            check.error(
                format!("{field}.{name}"),
                "is required (it defaults to the demonstration's first or last row only with a `demonstration`)",
            )
        };
        let start = match (self.start, &kind) {
            (Some(start), _) => check.vector(&format!("{field}.start"), start)?,
            (None, AgentKind::Replay { path }) => path[0],
            (None, _) => check.vector(
                &format!("{field}.start"),
                first.ok_or_else(|| required("start"))?,
            )?,
        };
        let goal = match (self.goal, &kind) {
            (Some(goal), _) => check.vector(&format!("{field}.goal"), goal)?,
            // A replay has no DMP: its ramp stays at its start.
            (None, AgentKind::Replay { .. }) => start,
            (None, _) => check.vector(
                &format!("{field}.goal"),
                last.ok_or_else(|| required("goal"))?,
            )?,
        };
        let fit = match demonstration.filter(|_| !matches!(kind, AgentKind::Replay { .. })) {
            Some((path, demo, lambda)) => {
                let fit = fit_demonstration(parameters, kernels, &demo.rows, start, goal, lambda)
                    .map_err(|e| {
                    check.error(
                        format!("{field}.demonstration"),
                        format!("{}: {e}", path.display()),
                    )
                })?;
                resolved = fit.weights();
                Some(AgentFit {
                    agent: field.rsplit('.').next().unwrap_or(field).to_string(),
                    file: path,
                    lambda,
                    fit,
                    rows: demo.rows.clone().into(),
                })
            }
            None => None,
        };
        let spec = AgentSpec {
            kind,
            start,
            goal,
            weights: resolved,
            mass: check.positive(&format!("{field}.mass"), self.mass)?,
            gamma_touch: check
                .vector(&format!("{field}.gamma_touch"), self.gamma_touch.values())?,
            gamma_vision: check
                .vector(&format!("{field}.gamma_vision"), self.gamma_vision.values())?,
            learning_rate,
            learns,
        };
        Ok((spec, fit))
    }
}

/// Resolves obstacles, placing `on_planned_path` ones on the agent's
/// uncoupled planned path at sample round(fraction·T) (docs/model.md §5).
pub(crate) fn resolve_obstacles(
    check: &Checker<'_>,
    raw: &[RawObstacle],
    parameters: &Parameters,
    kernels: &Kernels,
    agents: &[AgentSpec; 2],
) -> Result<Vec<Obstacle>, ManifestError> {
    raw.iter()
        .enumerate()
        .map(|(i, o)| {
            let field = format!("obstacles[{i}]");
            let shape = o.shape(check, &field)?;
            let centre = match (&o.at, &o.on_planned_path) {
                (Some(_), Some(_)) | (None, None) => {
                    return Err(check.error(field, "give exactly one of `at` or `on_planned_path`"));
                }
                (Some(_), None) if o.offset.is_some() => {
                    return Err(check.error(
                        format!("{field}.offset"),
                        "applies to `on_planned_path` only; add it to `at` instead",
                    ));
                }
                (Some(at), None) => check.vector(&format!("{field}.at"), *at)?,
                (None, Some(path)) => {
                    let agent = AGENT_NAMES
                        .iter()
                        .position(|n| *n == path.agent)
                        .ok_or_else(|| {
                            check.error(
                                format!("{field}.on_planned_path.agent"),
                                format!("must be \"P\" or \"Q\", got {:?}", path.agent),
                            )
                        })?;
                    let fraction = check.non_negative(
                        &format!("{field}.on_planned_path.fraction"),
                        path.fraction,
                    )?;
                    let sample = (fraction * parameters.ramp_samples as f64).round();
                    if sample > MAX_TRIAL_SAMPLES as f64 {
                        return Err(check.error(
                            format!("{field}.on_planned_path.fraction"),
                            format!(
                                "places the obstacle at sample {sample}, beyond {MAX_TRIAL_SAMPLES}"
                            ),
                        ));
                    }
                    // A replay's planned path is its recording.
                    let spec = &agents[agent];
                    let on_path = match spec.kind.replay_offset(sample as usize) {
                        Some(offset) => std::array::from_fn(|i| spec.start[i] + offset[i]),
                        None => uncoupled_path_position(parameters, kernels, spec, sample as usize),
                    };
                    match o.offset {
                        Some(offset) => {
                            let offset = check.vector(&format!("{field}.offset"), offset)?;
                            std::array::from_fn(|i| on_path[i] + offset[i])
                        }
                        None => on_path,
                    }
                }
            };
            Ok(Obstacle { centre, shape })
        })
        .collect()
}

impl RawJitter {
    pub(crate) fn validate(&self, check: &Checker<'_>) -> Result<Jitter, ManifestError> {
        Ok(Jitter {
            start: check.shift("jitter.start", self.start)?,
            goal: check.shift("jitter.goal", self.goal)?,
            per_agent: self.per_agent,
            seed: self.seed,
        })
    }
}

impl RawExperiment {
    /// Validates every field, resolving bumps and on-path obstacles (the
    /// files it refers to are read relative to `file`'s folder).
    pub fn validate(&self, file: &Path) -> Result<Experiment, ManifestError> {
        self.validate_with(file, &crate::inputs::Inputs::for_manifest(file))
    }

    /// [`RawExperiment::validate`], reading the files it refers to through
    /// `inputs` (once per file, shared by every cell of a sweep).
    pub fn validate_with(
        &self,
        file: &Path,
        inputs: &crate::inputs::Inputs,
    ) -> Result<Experiment, ManifestError> {
        let check = Checker { file, inputs };
        if let Some(description) = &self.description {
            let chars = description.chars().count();
            if chars > MAX_DESCRIPTION_CHARS {
                return Err(check.error(
                    "description",
                    format!(
                        "has {chars} characters, more than {MAX_DESCRIPTION_CHARS} (it titles the plots); shorten it and keep longer notes in a file beside the manifest"
                    ),
                ));
            }
        }
        if self.obstacles.len() > MAX_OBSTACLES {
            return Err(check.error(
                "obstacles",
                format!(
                    "has {} obstacles, more than {MAX_OBSTACLES} (each costs a distance per sample and agent); merge nearby points into shapes (a box, a cylinder)",
                    self.obstacles.len()
                ),
            ));
        }
        let parameters = self.parameters.validate(&check)?;
        let mut kernels = self.kernels.validate(&check)?;
        let fits_any =
            self.agents.p.demonstration.is_some() || self.agents.q.demonstration.is_some();
        if fits_any && self.kernels.width.is_none() && self.kernels.centres.is_none() {
            // A fit's default width is 1/count (docs/model.md).
            kernels = crate::sim::fit::fit_kernels(kernels.len(), None);
        }
        let (p, p_fit) = self
            .agents
            .p
            .validate(&check, "agents.P", &parameters, &kernels)?;
        let (q, q_fit) = self
            .agents
            .q
            .validate(&check, "agents.Q", &parameters, &kernels)?;
        let agents = [p, q];
        let fits: Vec<AgentFit> = p_fit.into_iter().chain(q_fit).collect();
        let obstacles = resolve_obstacles(&check, &self.obstacles, &parameters, &kernels, &agents)?;
        let max_learning_trials = check.count(
            "max_learning_trials",
            self.max_learning_trials,
            1,
            MAX_LEARNING_TRIALS,
        )?;
        let convergence_window = check.count(
            "convergence_window",
            self.convergence_window,
            1,
            max_learning_trials,
        )?;
        if self.traces {
            let rows = (max_learning_trials as u64 + 1) * parameters.trial_samples as u64 * 2;
            if rows > MAX_TRACE_ROWS {
                return Err(check.error(
                    "traces",
                    format!(
                        "up to {rows} trace rows ({} learning trials + control x {} samples x 2 agents, about {:.0} GB) exceed the limit of {MAX_TRACE_ROWS}; lower max_learning_trials or trial_samples, or turn traces off",
                        max_learning_trials,
                        parameters.trial_samples,
                        rows as f64 * 30.0 * 8.0 / 1e9
                    ),
                ));
            }
        }
        let name = self.name.clone().unwrap_or_else(|| {
            file.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "experiment".into())
        });
        let shown = if name.len() > 40 {
            let cut = (0..=40)
                .rev()
                .find(|&i| name.is_char_boundary(i))
                .unwrap_or(0);
            format!("{:?}… ({} bytes)", &name[..cut], name.len())
        } else {
            format!("{name:?}")
        };
        if name.len() > MAX_NAME_BYTES {
            return Err(check.error(
                "name",
                format!(
                    "is {} bytes, more than {MAX_NAME_BYTES} (it names the run folder); give a shorter name (it starts {shown})",
                    name.len()
                ),
            ));
        }
        if name.is_empty()
            || name.contains(['/', '\\'])
            || name.starts_with('.')
            || name.chars().any(char::is_control)
        {
            return Err(check.error(
                "name",
                format!(
                    "must be a plain folder name (no /, \\, control characters or NUL, not starting with a dot), got {shown}"
                ),
            ));
        }
        Ok(Experiment {
            name,
            scenario: Scenario {
                parameters,
                kernels,
                agents,
                obstacles,
                max_learning_trials,
                convergence_window,
            },
            traces: self.traces,
            jitter: self.jitter.map(|j| j.validate(&check)).transpose()?,
            fits,
            inputs: inputs.clone(),
        })
    }
}
