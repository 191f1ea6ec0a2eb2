//! An agent validated: its kind (a DMP, rigid, or a replay of a
//! recording), start and goal, weights (given, from bumps, or fitted to a
//! demonstration), masses, gains and learning rates.

use super::check::Checker;
use super::raw::{PerCoordinate, RawAgent, RawAgentKind, RawAgentWeights, RawWeights};
use super::{AgentFit, ManifestError};
use crate::sim::fit::minimum_rows;
use crate::sim::{
    AgentKind, AgentSpec, Bump, COORDINATE_NAMES, DIMENSIONS, Kernels, Parameters, Vector3,
    weights_from_bumps,
};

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

    /// The demonstration the agent's weights are fitted to, read and
    /// checked (its path, rows and λ), if it has one.
    fn demonstration(
        &self,
        check: &Checker<'_>,
        field: &str,
        parameters: &Parameters,
        weights: &[&Option<RawWeights>; DIMENSIONS],
    ) -> Result<
        Option<(
            std::path::PathBuf,
            std::sync::Arc<crate::demonstration::Demonstration>,
            f64,
        )>,
        ManifestError,
    > {
        Ok(match &self.demonstration {
            Some(d) => {
                if weights.iter().any(|w| w.is_some()) {
                    return Err(check.error(
                        format!("{field}.weights"),
                        "is fitted from `demonstration`; give either `weights` or `demonstration`, not both",
                    ));
                }
                let demo_field = format!("{field}.demonstration.file");
                let demo = check
                    .recordings
                    .recording(&d.file)
                    .map_err(|e| check.error(&demo_field, e.to_string()))?;
                let path = demo.file.clone();
                // A replay needs 2 rows; a fit needs T + 2 (docs/model.md).
                let rows = if self.kind == RawAgentKind::Replay {
                    2
                } else {
                    minimum_rows(parameters)
                };
                demo.require_rows(rows, "parameters.ramp_samples")
                    .map_err(|e| check.error(&demo_field, e.to_string()))?;
                let lambda = check.non_negative(
                    &format!("{field}.demonstration.lambda"),
                    d.lambda.unwrap_or(0.0),
                )?;
                Some((path, demo, lambda))
            }
            None => None,
        })
    }

    /// The recording a replay agent replays from its `replay` file, if it
    /// names one.
    fn replayed(
        &self,
        check: &Checker<'_>,
        field: &str,
    ) -> Result<Option<Vec<Vector3>>, ManifestError> {
        Ok(match &self.replay {
            Some(r) => {
                let replay_field = format!("{field}.replay.file");
                if self.kind != RawAgentKind::Replay || self.demonstration.is_some() {
                    return Err(check.error(
                        replay_field,
                        "is the recording of a replay agent: add \"kind\": \"replay\" and give no `demonstration`",
                    ));
                }
                let demo = check
                    .recordings
                    .recording(&r.file)
                    .map_err(|e| check.error(&replay_field, e.to_string()))?;
                demo.require_rows(2, "parameters.ramp_samples")
                    .map_err(|e| check.error(&replay_field, e.to_string()))?;
                Some(demo.rows.clone())
            }
            None => None,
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
        let demonstration = self.demonstration(check, field, parameters, &weights)?;
        let replayed = self.replayed(check, field)?;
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
                let fit = check
                    .recordings
                    .fit(&path, parameters, kernels, &demo.rows, start, goal, lambda)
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
