//! Obstacles validated: each shape with exactly the sizes it needs, placed
//! `at` a point or `on_planned_path` of an agent (docs/model.md §5, §9).

use super::check::Checker;
use super::raw::{RawObstacle, RawShapeKind};
use super::{MAX_TRIAL_SAMPLES, ManifestError};
use crate::sim::{
    AGENT_NAMES, AgentSpec, COORDINATE_NAMES, Kernels, Obstacle, Parameters, PerAgent, Shape,
    uncoupled_path_position,
};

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
                        self.shape.kind().name()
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

/// Resolves obstacles, placing `on_planned_path` ones on the agent's
/// uncoupled planned path at sample round(fraction·T) (docs/model.md §5).
pub(crate) fn resolve_obstacles(
    check: &Checker<'_>,
    raw: &[RawObstacle],
    parameters: &Parameters,
    kernels: &Kernels,
    agents: &PerAgent<AgentSpec>,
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
