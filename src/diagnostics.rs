//! Why learning could not happen, said where a person looks (docs/model.md
//! §12): findings about a learning agent's sessions (it never could
//! learn, or it converged without fewer touches or less force) and about
//! a scenario's geometry (thresholds comparable to the movement, an
//! obstacle in sight from the start). Pure: typed evidence in, typed
//! findings out; the command line prints them.

use crate::sim::{
    AGENT_NAMES, AgentKind, AgentStatus, DIMENSIONS, Scenario, SessionOutcome, Vector3, lone_path,
};

/// Share of inhibited samples from which an agent is said to be unable to
/// learn (η = 0 in at least 95 % of its learning samples).
pub const INHIBITED_LIMIT: f64 = 0.95;
/// A peak force that fell by less than this share did not fall.
pub const FORCE_FALL: f64 = 0.05;
/// A threshold at least this share of the movement's extent is comparable
/// to it.
pub const COMPARABLE_SHARE: f64 = 0.25;

/// What one agent's learning sessions (of a run, or of one grid cell)
/// showed. Means are over those sessions.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AgentEvidence {
    /// 0 = P, 1 = Q.
    pub agent: usize,
    /// The grid cell, described (empty for a single run).
    pub cell: String,
    /// Sessions in which the agent could learn.
    pub learning_sessions: u64,
    /// … of which converged.
    pub converged: u64,
    /// … of which never changed ρ.
    pub weights_unchanged: u64,
    /// Mean share of its learning trials' samples with η = 0.
    pub inhibited_share: Option<f64>,
    /// Mean share of its learning trials' samples with D ≠ 0.
    pub displacement_share: Option<f64>,
    /// Mean touch samples before and after learning (paired sessions).
    pub touches: Option<(f64, f64)>,
    /// Mean peak force before and after learning (paired sessions), N.
    pub peak_force: Option<(f64, f64)>,
}

impl AgentEvidence {
    /// The evidence of agent `j` in one session of `scenario`.
    pub fn of_session(j: usize, scenario: &Scenario, outcome: &SessionOutcome) -> Self {
        let samples = scenario.parameters.trial_samples as f64;
        let learning: Vec<_> = outcome.trials.iter().skip(1).map(|t| t.agents[j]).collect();
        let share = |count: &dyn Fn(&crate::sim::AgentTrialSummary) -> u32| {
            (!learning.is_empty()).then(|| {
                learning.iter().map(|t| f64::from(count(t))).sum::<f64>()
                    / (learning.len() as f64 * samples)
            })
        };
        let paired = outcome.control().zip(outcome.final_trial());
        let status = outcome.status(j);
        let can = status != AgentStatus::NotLearning;
        Self {
            agent: j,
            cell: String::new(),
            learning_sessions: u64::from(can),
            converged: u64::from(status == AgentStatus::Converged),
            weights_unchanged: u64::from(can && !outcome.weights_changed(j)),
            inhibited_share: share(&|t| t.inhibited_samples),
            displacement_share: share(&|t| t.displacement_samples),
            touches: paired.map(|(c, f)| {
                (
                    f64::from(c.agents[j].touch_samples),
                    f64::from(f.agents[j].touch_samples),
                )
            }),
            peak_force: paired.map(|(c, f)| (c.agents[j].peak_force, f.agents[j].peak_force)),
        }
    }
}

/// Why an agent that should learn did not, or did to no effect.
#[derive(Clone, Debug, PartialEq)]
pub enum Cause {
    /// η = 0 (its own avoidance keeps ‖u^A‖ ≥ ε) in this share of its
    /// learning samples: neither F nor D reaches the Hebbian rule.
    Inhibited(f64),
    /// D (Eq. 15) was never nonzero: |y − y_p| never exceeded Θ_D while
    /// the agent was not inhibited.
    NoDisplacement,
    /// ρ never moved, for another reason (μ·D·F stayed 0).
    WeightsNeverChanged,
    /// It converged (its weights stopped changing), but its touches did
    /// not fall (before, after).
    TouchesDidNotFall(f64, f64),
    /// It converged, but the peak force did not fall (before, after; N).
    ForceDidNotFall(f64, f64),
}

/// One finding, with the parameter to change.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    /// 0 = P, 1 = Q.
    pub agent: usize,
    /// The grid cell, described (empty for a single run).
    pub cell: String,
    /// The cause.
    pub cause: Cause,
    /// What to change.
    pub advice: String,
}

impl Finding {
    /// One line for a person.
    pub fn message(&self) -> String {
        let who = AGENT_NAMES[self.agent];
        let place = if self.cell.is_empty() {
            String::new()
        } else {
            format!(" at {}", self.cell)
        };
        let what = match &self.cause {
            Cause::Inhibited(share) => format!(
                "{who} could not learn{place}: it is inhibited (eta = 0) in {:.0} % of its learning samples, so neither its force sensor nor its displacement reaches the Hebbian rule",
                share * 100.0
            ),
            Cause::NoDisplacement => format!(
                "{who} could not learn{place}: its displacement D was never nonzero (|y - y_p| never exceeded the displacement threshold while it was not inhibited)"
            ),
            Cause::WeightsNeverChanged => format!(
                "{who} could not learn{place}: its interaction weights never changed (mu * D * F stayed 0)"
            ),
            Cause::TouchesDidNotFall(before, after) => format!(
                "{who} converged{place} but its touches did not fall ({before:.1} -> {after:.1} touch samples per session)"
            ),
            Cause::ForceDidNotFall(before, after) => format!(
                "{who} converged{place} but the peak force did not fall ({before:.3} -> {after:.3} N)"
            ),
        };
        format!("{what}; {}", self.advice)
    }
}

/// The findings about one agent's evidence; `scenario` gives the names
/// and values of the parameters to change.
pub fn diagnose(evidence: &AgentEvidence, scenario: &Scenario) -> Vec<Finding> {
    let p = &scenario.parameters;
    let who = AGENT_NAMES[evidence.agent];
    let finding = |cause: Cause, advice: String| Finding {
        agent: evidence.agent,
        cell: evidence.cell.clone(),
        cause,
        advice,
    };
    let mut findings = Vec::new();
    if evidence.learning_sessions == 0 {
        return findings;
    }
    let never = evidence.weights_unchanged == evidence.learning_sessions;
    let inhibited = evidence.inhibited_share.filter(|s| *s >= INHIBITED_LIMIT);
    if let Some(share) = inhibited {
        findings.push(finding(
            Cause::Inhibited(share),
            format!(
                "an obstacle stays within its vision threshold (parameters.vision_threshold = {} cm) or its avoidance filter stays above parameters.inhibition_epsilon = {:e}: lower the vision threshold to a fraction of the movement (docs/model.md, scaling to a human-scale movement), move the obstacle, or lower agents.{who}.gamma_vision",
                p.vision_threshold, p.inhibition_epsilon
            ),
        ));
    } else if evidence.displacement_share == Some(0.0) {
        findings.push(finding(
            Cause::NoDisplacement,
            format!(
                "lower parameters.displacement_threshold (now {} cm) below the displacement the spring causes, or check agents.{who}.learns",
                p.displacement_threshold
            ),
        ));
    } else if never {
        findings.push(finding(
            Cause::WeightsNeverChanged,
            format!("raise agents.{who}.learning_rate, or check that the spring is stretched"),
        ));
    }
    if !never && evidence.converged > 0 && inhibited.is_none() {
        if let Some((before, after)) = evidence.touches
            && before > 0.0
            && after >= before
        {
            findings.push(finding(
                Cause::TouchesDidNotFall(before, after),
                format!(
                    "learning did not take it off the obstacle: check agents.{who}.gamma_touch and gamma_vision against the obstacle's size, and parameters.touch_threshold (now {} cm)",
                    p.touch_threshold
                ),
            ));
        }
        if let Some((before, after)) = evidence.peak_force
            && before > 0.0
            && after > before * (1.0 - FORCE_FALL)
        {
            findings.push(finding(
                Cause::ForceDidNotFall(before, after),
                format!(
                    "the partner's push was not learned: raise agents.{who}.learning_rate, or lower parameters.displacement_threshold (now {} cm)",
                    p.displacement_threshold
                ),
            ));
        }
    }
    findings
}

/// What a scenario's geometry makes likely, before anything runs.
#[derive(Clone, Debug, PartialEq)]
pub enum GeometryWarning {
    /// A sensor threshold is at least [`COMPARABLE_SHARE`] of an agent's
    /// movement (its largest distance from its start).
    ThresholdComparable {
        /// 0 = P, 1 = Q.
        agent: usize,
        /// `vision_threshold` or `touch_threshold`.
        parameter: &'static str,
        /// Its value, cm.
        threshold: f64,
        /// The movement's extent, cm.
        extent: f64,
    },
    /// An obstacle is within the vision threshold of an agent's start, so
    /// its avoidance acts (and inhibits learning) from the first sample.
    ObstacleInSightAtStart {
        /// 0 = P, 1 = Q.
        agent: usize,
        /// The obstacle's index.
        obstacle: usize,
        /// Its distance from the agent's start, cm.
        distance: f64,
        /// Θ_V, cm.
        vision_threshold: f64,
    },
}

impl GeometryWarning {
    /// One line for a person, with the parameter to change.
    pub fn message(&self) -> String {
        match *self {
            Self::ThresholdComparable {
                agent,
                parameter,
                threshold,
                extent,
            } => format!(
                "parameters.{parameter} = {threshold} cm is {:.0} % of {}'s movement ({extent:.1} cm): the paper's constants are for a 200-400 cm movement; scale the thresholds to yours (docs/model.md, scaling to a human-scale movement)",
                100.0 * threshold / extent.max(f64::MIN_POSITIVE),
                AGENT_NAMES[agent]
            ),
            Self::ObstacleInSightAtStart {
                agent,
                obstacle,
                distance,
                vision_threshold,
            } => format!(
                "obstacles[{obstacle}] is {distance:.1} cm from {}'s start, within parameters.vision_threshold = {vision_threshold} cm: its avoidance acts from the first sample and inhibits its learning; lower the threshold or move the obstacle",
                AGENT_NAMES[agent]
            ),
        }
    }
}

/// The largest distance of `path` from its first point.
fn extent(path: &[Vector3]) -> f64 {
    let Some(first) = path.first() else {
        return 0.0;
    };
    path.iter()
        .map(|p| {
            (0..DIMENSIONS)
                .map(|i| (p[i] - first[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max)
}

/// The geometry warnings of `scenario` (its unshifted starts): for each
/// agent that can learn, thresholds comparable to its movement (its uncoupled planned
/// path, or its recording) and obstacles in sight at its start. Cost: one
/// lone DMP path per agent.
pub fn geometry_warnings(scenario: &Scenario) -> Vec<GeometryWarning> {
    let p = &scenario.parameters;
    let mut warnings = Vec::new();
    // Only an agent that can learn is kept from it by its own sensors.
    for (j, agent) in scenario.agents.iter().enumerate() {
        if !agent.can_learn() {
            continue;
        }
        let movement = match &agent.kind {
            AgentKind::Replay { path } => extent(path),
            AgentKind::Dmp | AgentKind::Rigid => extent(&lone_path(
                p,
                &scenario.kernels,
                agent.start,
                agent.goal,
                &agent.weights,
                p.trial_samples,
            )),
        };
        if movement > 0.0 {
            for (parameter, threshold) in [
                ("vision_threshold", p.vision_threshold),
                ("touch_threshold", p.touch_threshold),
            ] {
                if !scenario.obstacles.is_empty() && threshold >= COMPARABLE_SHARE * movement {
                    warnings.push(GeometryWarning::ThresholdComparable {
                        agent: j,
                        parameter,
                        threshold,
                        extent: movement,
                    });
                }
            }
        }
        for (k, obstacle) in scenario.obstacles.iter().enumerate() {
            let distance = obstacle.distance(agent.start);
            if distance < p.vision_threshold {
                warnings.push(GeometryWarning::ObstacleInSightAtStart {
                    agent: j,
                    obstacle: k,
                    distance,
                    vision_threshold: p.vision_threshold,
                });
            }
        }
    }
    warnings
}
