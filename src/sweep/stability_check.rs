//! The stability pre-check of a plan: every grid cell (and the extremes of
//! every random axis) through the same analysis `idmp stability` reports,
//! before anything runs: the sampled system (the simulation's one-sample
//! update, semi-implicit Euler with dt = 1, linearised at Appendix A's FP1,
//! eigenvalues by nalgebra) and FP1's own stability (Appendix A). The
//! linearisation leaves out learning, which feeds F back through ρ (u^I,
//! Eq. 17) and can destabilise a cell inside the bound; so each check also
//! runs a short learning probe (docs/model.md §13).

use rayon::prelude::*;
use serde_json::Value;

use super::Plan;
use super::draws::Draw;
use crate::manifest::{Experiment, ManifestError};
use crate::sim::AgentKind;
use crate::stability::{
    StabilityInput, StabilityReport, fixed_point_state, largest_real_part, numerical_eigenvalues,
    sampled_eigenvalues, spectral_radius,
};

/// What the pre-check found for one cell (at one combination of random-axis
/// extremes).
#[derive(Clone, Debug, PartialEq)]
pub struct CellStability {
    /// The grid cell.
    pub cell: usize,
    /// Its grid values and any random-axis extremes, as `field = value`.
    pub description: String,
    /// The analysis' input (m is the pair's effective mass, see [`stability_input`]).
    pub input: StabilityInput,
    /// Spectral radius of the sampled one-sample update at FP1 (≥ 1: the
    /// simulation oscillates with growing forces or diverges).
    pub spectral_radius: f64,
    /// Largest real part of the continuous system's eigenvalues at FP1
    /// (≥ 0: Appendix A's fixed point itself is not stable).
    pub fp1_growth: f64,
    /// What the learning probe found (None: not probed, beyond
    /// [`MAX_PROBES`]).
    pub probe: Option<Probe>,
}

/// The learning probe of one check: a session of the cell without any
/// shift, of at most [`PROBE_TRIALS`] learning trials.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Probe {
    /// Neither of the two below.
    Fine,
    /// The probe diverged (trial 0 = control).
    Diverged {
        /// The trial.
        trial: usize,
        /// Its sample.
        sample: usize,
    },
    /// The median peak force of its learning trials exceeds the control
    /// trial's by [`PROBE_GROWTH`]: learning makes the pair push harder
    /// instead of less.
    ForceGrew {
        /// Peak force of the control trial, N.
        control: f64,
        /// Median peak force of the learning trials, N.
        learning: f64,
        /// Learning trials run.
        trials: usize,
    },
}

/// Learning trials of a probe (at most the cell's cap).
pub const PROBE_TRIALS: usize = 10;
/// A probe's force grew when the median peak force of its learning trials
/// exceeds the control trial's by this factor (k = 1.15 at fig3d's α: 3.5;
/// a converging cell: at most about 1.01).
pub const PROBE_GROWTH: f64 = 1.25;
/// Most probes one pre-check runs (spread evenly over the checks; the
/// others have no probe, which `idmp plan` says).
pub const MAX_PROBES: usize = 256;

impl CellStability {
    /// True when the sampled system or FP1 is not stable (the linear test).
    pub fn linear_unstable(&self) -> bool {
        !(self.spectral_radius < 1.0 && self.fp1_growth < 0.0)
    }

    /// True when the learning probe diverged or its force grew.
    pub fn probe_flagged(&self) -> bool {
        matches!(
            self.probe,
            Some(Probe::Diverged { .. } | Probe::ForceGrew { .. })
        )
    }

    /// True when either test flags the cell.
    pub fn unstable(&self) -> bool {
        self.linear_unstable() || self.probe_flagged()
    }

    /// Which test flagged the cell, in words (empty when none did).
    pub fn reason(&self) -> String {
        let mut reasons = Vec::new();
        if self.linear_unstable() {
            reasons.push(format!(
                "linear test: spectral radius of the sampled one-sample update {:.4}, FP1 largest real part {:+.4}",
                self.spectral_radius, self.fp1_growth
            ));
        }
        match self.probe {
            Some(Probe::Diverged { trial, sample }) => reasons.push(format!(
                "learning probe: diverged in trial {trial} at sample {sample}"
            )),
            Some(Probe::ForceGrew {
                control,
                learning,
                trials,
            }) => reasons.push(format!(
                "learning probe: the peak force grew under learning ({control:.3} N in the control trial, median {learning:.3} N over {trials} learning trials)"
            )),
            Some(Probe::Fine) | None => {}
        }
        reasons.join("; ")
    }
}

/// The learning probe of `experiment` ([`Probe`]).
pub fn probe_experiment(experiment: &Experiment) -> Probe {
    let mut scenario = experiment.scenario.clone();
    scenario.max_learning_trials = scenario.max_learning_trials.min(PROBE_TRIALS);
    let outcome = crate::runner::run_session(&scenario, |_| Default::default(), &mut ());
    if let crate::sim::StopReason::Diverged(d) = outcome.stop {
        return Probe::Diverged {
            trial: d.trial,
            sample: d.sample,
        };
    }
    let Some(control) = outcome.control().map(|t| t.agents[0].peak_force) else {
        return Probe::Fine;
    };
    let mut learning: Vec<f64> = outcome
        .trials
        .iter()
        .skip(1)
        .map(|t| t.agents[0].peak_force)
        .collect();
    if learning.is_empty() {
        return Probe::Fine;
    }
    learning.sort_by(f64::total_cmp);
    let median = crate::stats::quantile(&learning, 0.5);
    if median > PROBE_GROWTH * control {
        Probe::ForceGrew {
            control,
            learning: median,
            trials: learning.len(),
        }
    } else {
        Probe::Fine
    }
}

/// The input of Appendix A's analysis for `experiment`: its α, β, k and d,
/// the goals' separation a = |g_P − g_Q|, and the pair's effective mass
/// m = 2/(1/m_P + 1/m_Q), which gives the relative mode of two unequal
/// masses the stiffness of equal ones (k/m_P + k/m_Q = 2k/m); a rigid or
/// replayed agent does not yield (1/m = 0).
pub fn stability_input(experiment: &Experiment) -> StabilityInput {
    let s = &experiment.scenario;
    let inverse = |j: usize| match s.agents[j].kind {
        AgentKind::Dmp => 1.0 / s.agents[j].mass,
        _ => 0.0,
    };
    let separation = (0..3)
        .map(|i| s.agents[0].goal[i] - s.agents[1].goal[i])
        .map(|d| d * d)
        .sum::<f64>()
        .sqrt();
    StabilityInput {
        alpha: s.parameters.alpha,
        beta: s.parameters.beta,
        spring_constant: s.parameters.spring_constant,
        rest_length: s.parameters.rest_length,
        goal_separation: separation,
        mass: 2.0 / (inverse(0) + inverse(1)).max(f64::MIN_POSITIVE),
    }
}

/// The pre-check of one experiment.
pub fn check_experiment(
    cell: usize,
    description: String,
    experiment: &Experiment,
) -> CellStability {
    let input = stability_input(experiment);
    let report = StabilityReport::new(input);
    let at_fp1 = fixed_point_state(report.fp1);
    CellStability {
        cell,
        description,
        input,
        spectral_radius: spectral_radius(&sampled_eigenvalues(&input, &at_fp1)),
        fp1_growth: largest_real_part(&numerical_eigenvalues(&input, &at_fp1)),
        probe: None,
    }
}

/// Most combinations of random-axis extremes checked per cell.
const MAX_COMBINATIONS: usize = 64;
/// Most checks of a plan in all (each validates an experiment and solves
/// two eigenvalue problems), so that `idmp plan` stays within seconds.
pub const MAX_CHECKS: usize = 10_000;

impl Plan {
    /// The pre-check of every grid cell, and, with random axes, of every
    /// combination of their extremes (a uniform's ends, a normal's mean ±
    /// 3 sd, each of a choice's values; at most 64 per cell, and at most
    /// [`MAX_CHECKS`] in all, spread over the combinations), each with its
    /// learning probe (at most [`MAX_PROBES`], spread evenly). Cost: one
    /// 12×12 and one 12×12 sampled eigenvalue problem per check, and up to
    /// [`PROBE_TRIALS`] + 1 trials per probe.
    /// `cancel` stops it.
    pub fn stability(&self, cancel: &super::Cancel) -> Result<Vec<CellStability>, ManifestError> {
        let extremes: Vec<Vec<Value>> = self
            .random
            .iter()
            .map(|r| match &r.draw {
                Draw::Uniform(_, [low, high]) => vec![Value::from(*low), Value::from(*high)],
                Draw::Normal(n) => vec![
                    Value::from(n.mean() - 3.0 * n.std_dev()),
                    Value::from(n.mean() + 3.0 * n.std_dev()),
                ],
                Draw::Choice(values) => values.clone(),
            })
            .collect();
        let mut combinations: Vec<Vec<&Value>> = vec![Vec::new()];
        for values in &extremes {
            combinations = combinations
                .iter()
                .flat_map(|c| {
                    values.iter().map(move |v| {
                        let mut next = c.clone();
                        next.push(v);
                        next
                    })
                })
                .take(MAX_COMBINATIONS)
                .collect();
        }
        // At most MAX_CHECKS in all: on a large grid, fewer combinations per
        // cell, spread evenly over them (the first and the last kept).
        let keep = (MAX_CHECKS / self.cell_count().max(1)).max(1);
        if combinations.len() > keep {
            let last = combinations.len() - 1;
            combinations = (0..keep)
                .map(|j| combinations[if keep == 1 { 0 } else { j * last / (keep - 1) }].clone())
                .collect();
        }
        // Probes spread evenly over at most MAX_PROBES checks.
        let checks = self.cell_count() * combinations.len().max(1);
        let stride = checks.div_ceil(MAX_PROBES).max(1);
        // Cells in parallel (a large grid is checked at every `idmp run`).
        let per_cell = (0..self.cell_count())
            .into_par_iter()
            .map(|cell| -> Result<Vec<CellStability>, ManifestError> {
                // The cancel token stops the pre-check too.
                if cancel.is_cancelled() {
                    return Err(ManifestError {
                        file: self.file.clone(),
                        field: "sweep".into(),
                        reason: "interrupted during the stability pre-check".into(),
                    });
                }
                let probed = |description: String, experiment: &Experiment, k: usize| {
                    let mut check = check_experiment(cell, description, experiment);
                    if k.is_multiple_of(stride) {
                        check.probe = Some(probe_experiment(experiment));
                    }
                    check
                };
                let first = cell * combinations.len().max(1);
                if self.random.is_empty() {
                    return Ok(vec![probed(self.cell_label(cell), self.cell(cell), cell)]);
                }
                let mut checks = Vec::new();
                for (k, combination) in combinations.iter().enumerate() {
                    let mut value = self.cell_value(cell)?;
                    for (axis, v) in self.random.iter().zip(combination) {
                        self.apply(&mut value, &axis.axis, v, "draw")?;
                    }
                    let mut description = self.cell_label(cell);
                    for (axis, v) in self.random.iter().zip(combination) {
                        if !description.is_empty() {
                            description.push_str(", ");
                        }
                        description.push_str(&format!("{} = {v}", axis.axis.name));
                    }
                    // A combination the validator refuses is not a session the
                    // sweep can draw into a valid experiment; it is skipped.
                    if let Ok(experiment) = self.validate_with(&value, || description.clone()) {
                        checks.push(probed(description, &experiment, first + k));
                    }
                }
                Ok(checks)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(per_cell.into_iter().flatten().collect())
    }
}
