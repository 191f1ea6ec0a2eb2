//! Plans: a manifest (with or without a `sweep` section) validated into its
//! grid cells and sessions before anything runs. A session's parameters
//! and random numbers are a pure function of (manifest, session index).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand_distr::{Normal, Uniform};
use rayon::prelude::*;
use serde_json::Value;

use super::adaptive::{Adaptive, Target};
use super::draws::{Draw, RandomAxis, SessionShift, session_draws};
use super::path::Axis;
use crate::manifest::sweep::RawRange;
use crate::manifest::{Checker, Experiment, ManifestError, RawExperiment, parse_json};
use crate::sim::{ForcingTable, TrialShift};

/// Largest number of sessions a plan accepts.
pub const MAX_SESSIONS: u64 = crate::manifest::sweep::MAX_REPLICATES as u64;
/// Largest number of grid cells (each keeps a validated experiment and its
/// forcing table in memory); sample densely with random axes instead.
pub const MAX_CELLS: u64 = 10_000;
/// Largest memory the plan's forcing tables may take, bytes.
pub const MAX_TABLE_BYTES: u64 = 2 << 30;
/// Largest memory the forcing tables of sessions in flight may take, bytes
/// (random axes give every session its own table; sessions then run in
/// batches that fit).
pub const MAX_FLIGHT_BYTES: u64 = 256 << 20;
/// Bytes of a forcing table per sample (2 agents x 3 coordinates x f64).
const TABLE_BYTES_PER_SAMPLE: u64 = 48;

/// A grid axis with its values.
#[derive(Clone, Debug, PartialEq)]
pub struct GridAxis {
    /// The field.
    pub axis: Axis,
    /// Its values.
    pub values: Vec<Value>,
}

impl GridAxis {
    /// True when every value is a number (a Float64 column).
    pub fn is_numeric(&self) -> bool {
        self.values.iter().all(Value::is_number)
    }
}

/// A validated sweep: every session's parameters are known (and were
/// checked) before any runs.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The manifest file.
    pub file: PathBuf,
    /// Its text, as given.
    pub manifest_text: String,
    /// Output folder name.
    pub name: String,
    /// Grid axes (first slowest).
    pub grid: Vec<GridAxis>,
    /// Random axes.
    pub random: Vec<RandomAxis>,
    /// Sessions per cell (with adaptive replicates, the most a cell may
    /// use: session k of cell c is session c·replicates + k).
    pub replicates: usize,
    /// Adaptive replicates: rounds per cell until the target is met.
    pub adaptive: Option<Adaptive>,
    /// Master seed.
    pub seed: u64,
    /// Per-session shift.
    pub session_shift: Option<SessionShift>,
    /// Log-scale x in the summary plot.
    pub log_x: bool,
    /// `sweep.stability`: what an unstable cell does.
    pub stability_policy: crate::manifest::sweep::StabilityPolicy,
    /// The base manifest validated on its own (its demonstration fits go
    /// to the run folder's weights.parquet and fits.parquet).
    pub base_experiment: Arc<Experiment>,
    base: Value,
    cells: Vec<(Arc<Experiment>, Arc<ForcingTable>)>,
    largest_trial: u64,
    /// The files the manifest refers to (every cell's and session's),
    /// read once and hashed.
    pub inputs: crate::inputs::Inputs,
}

/// One session of a plan, ready to run.
#[derive(Clone, Debug)]
pub struct SessionSpec {
    /// Session index in the plan.
    pub index: u64,
    /// Grid cell.
    pub cell: usize,
    /// The experiment (shared by the cell unless random axes apply).
    pub experiment: Arc<Experiment>,
    /// Its forcing table f (Eq. 5), shared likewise.
    pub forcing: Arc<ForcingTable>,
    /// Values drawn for the random axes, in order.
    pub random_values: Vec<Value>,
    /// Per-session shift added to every trial.
    pub session_shift: TrialShift,
}

/// `v` rounded to 15 significant decimal digits (the shortest decimal a
/// user would write for a range's inner value).
fn round_to_15_digits(v: f64) -> f64 {
    format!("{v:.14e}").parse().unwrap_or(v)
}

fn range_values(
    check: &Checker<'_>,
    field: &str,
    range: &RawRange,
) -> Result<Vec<Value>, ManifestError> {
    check.finite(&format!("{field}.start"), range.start)?;
    check.finite(&format!("{field}.stop"), range.stop)?;
    check.count(
        &format!("{field}.steps"),
        range.steps,
        1,
        crate::manifest::sweep::MAX_RANGE_STEPS,
    )?;
    if range.log && (range.start <= 0.0 || range.stop <= 0.0) {
        return Err(check.error(
            format!("{field}.log"),
            "a log range needs start and stop > 0",
        ));
    }
    let last = (range.steps - 1).max(1) as f64;
    Ok((0..range.steps)
        .map(|i| {
            let t = i as f64 / last;
            let v = if range.log {
                (range.start.ln() + t * (range.stop.ln() - range.start.ln())).exp()
            } else {
                range.start + t * (range.stop - range.start)
            };
            // Exact ends, whatever the rounding; inner values rounded to 15
            // significant digits, so 0.3 + 0.2·3 is stored as 0.9 (every
            // decimal of at most 15 digits is one f64 exactly).
            let v = if i == 0 {
                range.start
            } else if i == range.steps - 1 {
                range.stop
            } else {
                round_to_15_digits(v)
            };
            Value::from(v)
        })
        .collect())
}

/// `sweep.replicates`: a count, or an adaptive rule (then the count is
/// its `max`).
fn replicates(
    check: &Checker<'_>,
    raw: &crate::manifest::sweep::RawReplicates,
) -> Result<(usize, Option<Adaptive>), ManifestError> {
    use crate::manifest::sweep::{MAX_REPLICATES, RawReplicates};
    let rule = match raw {
        RawReplicates::Count(n) => {
            return Ok((
                check.count("sweep.replicates", *n, 1, MAX_REPLICATES)?,
                None,
            ));
        }
        RawReplicates::Adaptive(rule) => rule,
        RawReplicates::Invalid(value) => {
            // Parsed again to name the key inside the rule.
            let error = crate::manifest::from_value::<crate::manifest::sweep::RawAdaptive>(
                check.file,
                value.clone(),
            )
            .err()
            .unwrap_or_else(|| check.error("(root)", "is not a valid adaptive rule"));
            let field = match error.field.as_str() {
                "(root)" | "" => "sweep.replicates".to_string(),
                inner => format!("sweep.replicates.{inner}"),
            };
            return Err(check.error(
                field,
                format!(
                    "{}; an adaptive rule is {{\"min\": 20, \"max\": 2000, \"ci_half_width\": 0.5}} (or \"ci_relative\" instead of \"ci_half_width\")",
                    error.reason
                ),
            ));
        }
    };
    let field = "sweep.replicates";
    let target = match (rule.ci_half_width, rule.ci_relative) {
        (Some(h), None) => Target::HalfWidth(check.positive(&format!("{field}.ci_half_width"), h)?),
        (None, Some(r)) => Target::Relative(check.positive(&format!("{field}.ci_relative"), r)?),
        (Some(_), Some(_)) => {
            return Err(check.error(
                field,
                "give one target, `ci_half_width` (trials) or `ci_relative` (a fraction of the mean), not both",
            ));
        }
        (None, None) => {
            return Err(check.error(
                field,
                "an object here is an adaptive rule and needs a target: `ci_half_width` (trials) or `ci_relative` (a fraction of the mean); for a fixed number of sessions per cell give a number",
            ));
        }
    };
    let bound = |name: &str, value: Option<usize>, what: &str| {
        let name = format!("{field}.{name}");
        match value {
            Some(v) => check.count(&name, v, 2, MAX_REPLICATES),
            None => Err(check.error(name, format!("missing: give {what}"))),
        }
    };
    let min = bound("min", rule.min, "the sessions every cell runs (>= 2)")?;
    let max = bound("max", rule.max, "the most sessions a cell may use")?;
    if min > max {
        return Err(check.error(
            field,
            format!("`min` is {min}, more than `max` ({max}); lower min or raise max"),
        ));
    }
    let futility = match rule.futility {
        None => super::adaptive::DEFAULT_FUTILITY,
        Some(f) => {
            let name = format!("{field}.futility");
            let f = check.finite(&name, f)?;
            if !(0.0..=1.0).contains(&f) {
                return Err(check.error(
                    name,
                    format!("must be a share in [0, 1], got {f}; 0 never stops a cell as futile"),
                ));
            }
            f
        }
    };
    Ok((
        max,
        Some(Adaptive {
            min: min as u64,
            max: max as u64,
            target,
            futility,
        }),
    ))
}

/// Reads and validates a manifest into a plan. A manifest without a
/// `sweep` section is a plan of one session.
pub fn load_plan(file: &Path) -> Result<Plan, ManifestError> {
    let text = crate::manifest::read_text(file)?;
    plan_from_text(file, &text)
}

/// Validates manifest text (named `file` in errors) into a plan; every
/// session is validated here, before any work. Cost: one validation per
/// grid cell, plus one per session when random axes are present
/// ([`Plan::validate_sessions`]).
pub fn plan_from_text(file: &Path, text: &str) -> Result<Plan, ManifestError> {
    let plan = plan_unvalidated(file, text)?;
    match plan.validate_sessions(&super::Cancel::new()) {
        Ok(()) => Ok(plan),
        Err(super::SweepError::Manifest(e)) => Err(e),
        Err(other) => Err(ManifestError {
            file: file.to_path_buf(),
            field: "sweep".into(),
            reason: other.to_string(),
        }),
    }
}

/// Like [`plan_from_text`], but the sessions of random axes are not yet
/// validated one by one: `idmp run` does that once the run folder is
/// locked, and skips it when resuming a folder that records it was done
/// for this manifest (each session is validated again when it runs, so
/// skipping it only moves when an error is seen).
pub fn plan_unvalidated(file: &Path, text: &str) -> Result<Plan, ManifestError> {
    let inputs = crate::inputs::Inputs::for_manifest(file);
    let check = Checker {
        file,
        inputs: &inputs,
    };
    let mut value: Value = parse_json(file, text)?;
    let raw: RawExperiment = crate::manifest::from_value(file, value.clone())?;
    let sweep = raw.sweep.clone().unwrap_or_default();
    if let Some(object) = value.as_object_mut() {
        object.remove("sweep");
    }
    // The base must be valid on its own.
    let base_experiment = validate_value(file, &inputs, &value)?;
    if raw.traces && raw.sweep.is_some() {
        return Err(check.error(
            "traces",
            "traces are recorded for single experiments only; leave `traces` out and re-run one session with its traces: idmp run MANIFEST --session N",
        ));
    }
    let mut grid = Vec::new();
    for (i, g) in sweep.grid.iter().enumerate() {
        let field = format!("sweep.grid[{i}]");
        let axis = Axis::new(&check, field.clone(), &g.parameter, &g.name, g.add)?;
        let values = match (&g.values, &g.range) {
            (Some(values), None) => values.clone(),
            (None, Some(range)) => range_values(&check, &format!("{field}.range"), range)?,
            _ => return Err(check.error(field, "give exactly one of `values` or `range`")),
        };
        if values.is_empty() {
            return Err(check.error(format!("{field}.values"), "must not be empty"));
        }
        grid.push(GridAxis { axis, values });
    }
    let mut random = Vec::new();
    for (i, r) in sweep.random.iter().enumerate() {
        let field = format!("sweep.random[{i}]");
        let axis = Axis::new(&check, field.clone(), &r.parameter, &r.name, r.add)?;
        let draw = match (&r.uniform, &r.normal, &r.choice) {
            (Some([low, high]), None, None) => {
                check.finite(&format!("{field}.uniform[0]"), *low)?;
                check.finite(&format!("{field}.uniform[1]"), *high)?;
                let uniform = Uniform::new_inclusive(*low, *high).map_err(|_| {
                    check.error(
                        format!("{field}.uniform"),
                        format!("needs low <= high, got [{low}, {high}]"),
                    )
                })?;
                Draw::Uniform(uniform, [*low, *high])
            }
            (None, Some(n), None) => {
                check.finite(&format!("{field}.normal.mean"), n.mean)?;
                check.non_negative(&format!("{field}.normal.sd"), n.sd)?;
                Draw::Normal(
                    Normal::new(n.mean, n.sd)
                        .map_err(|e| check.error(format!("{field}.normal"), e.to_string()))?,
                )
            }
            (None, None, Some(values)) if !values.is_empty() => Draw::Choice(values.clone()),
            (None, None, Some(_)) => {
                return Err(check.error(format!("{field}.choice"), "must not be empty"));
            }
            _ => {
                return Err(
                    check.error(field, "give exactly one of `uniform`, `normal` or `choice`")
                );
            }
        };
        random.push(RandomAxis { axis, draw });
    }
    let mut names: Vec<&str> = grid
        .iter()
        .map(|g| g.axis.name.as_str())
        .chain(random.iter().map(|r| r.axis.name.as_str()))
        .collect();
    names.sort_unstable();
    if let Some(pair) = names.windows(2).find(|w| w[0] == w[1]) {
        return Err(check.error(
            "sweep",
            format!(
                "two axes share the column name `{}`; give one a `name`",
                pair[0]
            ),
        ));
    }
    for (name, value) in [
        ("ci_half_width", &sweep.ci_half_width),
        ("ci_relative", &sweep.ci_relative),
    ] {
        if let Some(value) = value {
            return Err(check.error(
                format!("sweep.{name}"),
                format!(
                    "a target sizes the replicates and belongs inside `replicates`: \"replicates\": {{\"min\": 20, \"max\": 2000, \"{name}\": {value}}}"
                ),
            ));
        }
    }
    let (replicates, adaptive) = replicates(&check, &sweep.replicates)?;
    let session_shift = match sweep.session_shift {
        Some(s) => Some(SessionShift {
            start: check.shift("sweep.session_shift.start", s.start)?,
            goal: check.shift("sweep.session_shift.goal", s.goal)?,
            per_agent: s.per_agent,
        }),
        None => None,
    };
    let cell_count = grid
        .iter()
        .try_fold(1u64, |n, g| n.checked_mul(g.values.len() as u64));
    let sessions = cell_count.and_then(|c| c.checked_mul(replicates as u64));
    match sessions {
        Some(n) if n <= MAX_SESSIONS => {}
        _ => {
            return Err(check.error(
                "sweep",
                format!(
                    "the plan has {} sessions ({} grid cells × {replicates} replicates{}), more than the limit of {MAX_SESSIONS}",
                    sessions.map(|n| n.to_string()).unwrap_or_else(|| "more than 2^64".into()),
                    cell_count.map(|n| n.to_string()).unwrap_or_else(|| "more than 2^64".into()),
                    if adaptive.is_some() {
                        " at most: lower `sweep.replicates.max`"
                    } else {
                        ""
                    },
                ),
            ));
        }
    }
    let cells = cell_count.unwrap_or(u64::MAX);
    if cells > MAX_CELLS {
        return Err(check.error(
            "sweep.grid",
            format!("the grid has {cells} cells, more than {MAX_CELLS}; sample dense spaces with `random` axes instead"),
        ));
    }
    check_column_names(&check, &grid, &random, session_shift.is_some())?;
    // Forcing tables: one per cell, kept for the run, plus, with random
    // axes, those of the sessions in flight (batched to MAX_FLIGHT_BYTES).
    let largest_trial = largest_trial(&base_experiment, &grid, &random);
    let table = largest_trial.saturating_mul(TABLE_BYTES_PER_SAMPLE);
    let flight = if random.is_empty() {
        0
    } else {
        table.max(MAX_FLIGHT_BYTES.min(table.saturating_mul(MAX_SESSIONS)))
    };
    let bytes = cells.saturating_mul(table).saturating_add(flight);
    if bytes > MAX_TABLE_BYTES {
        return Err(check.error(
            "sweep",
            format!(
                "the plan needs about {:.1} GiB of forcing tables ({cells} cells x {largest_trial} samples x {TABLE_BYTES_PER_SAMPLE} bytes{}), more than {} GiB; use fewer cells or shorter trials",
                bytes as f64 / (1u64 << 30) as f64,
                if random.is_empty() {
                    String::new()
                } else {
                    format!(", plus {:.2} GiB for the sessions of random axes in flight", flight as f64 / (1u64 << 30) as f64)
                },
                MAX_TABLE_BYTES >> 30
            ),
        ));
    }
    let name = base_experiment.name.clone();
    let mut plan = Plan {
        file: file.to_path_buf(),
        manifest_text: text.to_string(),
        name,
        grid,
        random,
        replicates,
        adaptive,
        // A single experiment plans as its one session, with its own seed.
        seed: match (&raw.sweep, &raw.jitter) {
            (None, Some(jitter)) => jitter.seed,
            _ => sweep.seed,
        },
        session_shift,
        log_x: sweep.plot.log_x,
        stability_policy: sweep.stability,
        base_experiment: Arc::new(base_experiment),
        base: value,
        cells: Vec::new(),
        largest_trial,
        inputs: inputs.clone(),
    };
    let cells = plan.cell_count();
    plan.cells = (0..cells)
        .into_par_iter()
        .map(|cell| {
            plan.cell_experiment(cell).map(|e| {
                let s = &e.scenario;
                let forcing = Arc::new(ForcingTable::new(&s.parameters, &s.kernels, &s.agents));
                (Arc::new(e), forcing)
            })
        })
        .collect::<Result<_, _>>()?;
    if plan.stability_policy == crate::manifest::sweep::StabilityPolicy::Refuse {
        // Planning has no cancel token: a caller stops it by stopping the
        // process (the command line quits at once outside a sweep).
        let checks = plan.stability(&super::Cancel::new())?;
        let unstable: Vec<_> = checks.iter().filter(|c| c.unstable()).collect();
        if let Some(first) = unstable.first() {
            return Err(check.error(
                "sweep.stability",
                format!(
                    "is \"refuse\", and {} of {} checked cells are unstable, first {} ({}): keep α·β + 2k/m below 2(2 − α) (lower k, raise m; docs/model.md §1) and learning from raising the force (lower μ or k), or set \"stability\": \"warn\" to run them anyway",
                    unstable.len(),
                    checks.len(),
                    first.description,
                    first.reason()
                ),
            ));
        }
    }
    Ok(plan)
}

impl Plan {
    /// Validates every drawn session of the random axes (not its forcing
    /// table, which is built when it runs); with adaptive replicates, those
    /// of every cell's first round (the rest are validated as they run).
    /// `cancel` stops it ([`super::SweepError::PlanningInterrupted`]).
    /// Cost: one validation per session; none without random axes.
    pub fn validate_sessions(&self, cancel: &super::Cancel) -> Result<(), super::SweepError> {
        if self.random.is_empty() {
            return Ok(());
        }
        let sessions = self.upfront_sessions();
        sessions.into_par_iter().try_for_each(|i| {
            if cancel.is_cancelled() {
                return Err(super::SweepError::PlanningInterrupted);
            }
            self.session_experiment(i)
                .map(|_| ())
                .map_err(super::SweepError::from)
        })
    }

    /// The sessions of the random axes that [`Plan::validate_sessions`]
    /// checks before anything runs: every one that is sure to run (with
    /// adaptive replicates, each cell's first round), or, past
    /// [`MAX_UPFRONT_SESSIONS`], that many spread evenly over them (the
    /// first and last of each run of them included); the others are
    /// validated as they run.
    pub fn upfront_sessions(&self) -> Vec<u64> {
        if self.random.is_empty() {
            return Vec::new();
        }
        let first_round = self.adaptive.as_ref().map_or(u64::MAX, |a| a.min);
        let replicates = self.replicates as u64;
        let per_cell = first_round.min(replicates);
        let total = self.cell_count() as u64 * per_cell;
        let nth = |k: u64| (k / per_cell) * replicates + k % per_cell;
        if total <= MAX_UPFRONT_SESSIONS {
            return (0..total).map(nth).collect();
        }
        let step = total as f64 / MAX_UPFRONT_SESSIONS as f64;
        let mut picked: Vec<u64> = (0..MAX_UPFRONT_SESSIONS)
            .map(|j| nth(((j as f64 * step) as u64).min(total - 1)))
            .chain(std::iter::once(nth(total - 1)))
            .collect();
        picked.dedup();
        picked
    }

    /// Sessions of the random axes sure to run (with adaptive replicates,
    /// each cell's first round).
    pub fn sure_sessions(&self) -> u64 {
        if self.random.is_empty() {
            return 0;
        }
        let first_round = self.adaptive.as_ref().map_or(u64::MAX, |a| a.min);
        self.cell_count() as u64 * first_round.min(self.replicates as u64)
    }
}

/// Most sessions of random axes validated before a sweep runs (about a
/// second on two cores); a larger plan validates a sample of that many
/// spread over it, and every session again when it runs.
pub const MAX_UPFRONT_SESSIONS: u64 = 20_000;

/// The longest trial any session may have: the base's, a grid value or
/// the upper end of a random axis on `trial_samples`.
fn largest_trial(base: &Experiment, grid: &[GridAxis], random: &[RandomAxis]) -> u64 {
    let on_trial = |parameter: &str| parameter.ends_with("trial_samples");
    let from_grid = grid
        .iter()
        .filter(|g| on_trial(&g.axis.parameter))
        .flat_map(|g| g.values.iter().filter_map(Value::as_f64))
        .fold(0.0f64, f64::max);
    let from_random = random
        .iter()
        .filter(|r| on_trial(&r.axis.parameter))
        .map(|r| match &r.draw {
            Draw::Uniform(_, [_, high]) => *high,
            Draw::Normal(n) => n.mean() + 6.0 * n.std_dev(),
            Draw::Choice(values) => values.iter().filter_map(Value::as_f64).fold(0.0, f64::max),
        })
        .fold(0.0f64, f64::max);
    let extra = from_grid.max(from_random);
    let extra = if extra.is_finite() {
        extra.ceil() as u64
    } else {
        u64::MAX
    };
    (base.scenario.parameters.trial_samples as u64).max(extra)
}

/// Every column the tables of a sweep write, besides the axes'.
fn result_columns(shift: bool) -> Vec<(String, &'static str)> {
    let mut names = Vec::new();
    let mut add = |frame: PolarsResultFrame, table: &'static str| {
        if let Ok(frame) = frame {
            for name in frame.get_column_names() {
                names.push((name.to_string(), table));
            }
        }
    };
    add(
        crate::tables::SessionRows::default().to_frame(),
        "sessions.parquet",
    );
    add(
        crate::tables::TrialRows::default().to_frame(),
        "trials.parquet",
    );
    add(
        super::summary::SummaryAccumulator::new(0).to_frame(&[], &[], false, 0, None),
        "summary.parquet",
    );
    add(crate::tables::obstacle_frame(&[]), "obstacles.parquet");
    names.push((
        crate::tables::columns::CELL.to_string(),
        "obstacles.parquet",
    ));
    if shift {
        for prefix in [
            crate::tables::columns::SESSION_START_SHIFT,
            crate::tables::columns::SESSION_GOAL_SHIFT,
        ] {
            for c in crate::sim::COORDINATE_NAMES {
                names.push((format!("{prefix}_{c}"), "sessions.parquet"));
            }
        }
    }
    names
}

type PolarsResultFrame = polars::prelude::PolarsResult<polars::prelude::DataFrame>;

/// Axis column names must be new: not a result column, not another axis.
fn check_column_names(
    check: &Checker<'_>,
    grid: &[GridAxis],
    random: &[RandomAxis],
    shift: bool,
) -> Result<(), ManifestError> {
    let results = result_columns(shift);
    let axes = grid
        .iter()
        .map(|g| &g.axis)
        .chain(random.iter().map(|r| &r.axis));
    for axis in axes {
        if let Some((_, table)) = results.iter().find(|(name, _)| *name == axis.name) {
            return Err(check.error(
                format!("{}.name", axis.field),
                format!(
                    "the column name `{}` is already a result column of {table}; give the axis another `name`",
                    axis.name
                ),
            ));
        }
    }
    Ok(())
}

fn validate_value(
    file: &Path,
    inputs: &crate::inputs::Inputs,
    value: &Value,
) -> Result<Experiment, ManifestError> {
    let raw: RawExperiment = crate::manifest::from_value(file, value.clone())?;
    raw.validate_with(file, inputs)
}

impl Plan {
    /// Provenance of a run of this plan now, recording its inputs and the
    /// files a folder of `kind` holds.
    pub fn provenance(&self, kind: crate::run_folder::RunKind) -> crate::run_folder::Provenance {
        crate::run_folder::Provenance::new(&self.manifest_text)
            .recording(self.inputs.records(), kind)
    }

    /// Number of grid cells.
    pub fn cell_count(&self) -> usize {
        self.grid.iter().map(|g| g.values.len()).product()
    }

    /// Number of sessions (cells × replicates).
    pub fn sessions(&self) -> u64 {
        self.cell_count() as u64 * self.replicates as u64
    }

    /// The grid values of `cell`, one per grid axis (first axis slowest).
    pub fn cell_values(&self, cell: usize) -> Vec<&Value> {
        let mut rest = cell;
        let mut values = vec![&Value::Null; self.grid.len()];
        for (slot, axis) in values.iter_mut().zip(&self.grid).rev() {
            *slot = &axis.values[rest % axis.values.len()];
            rest /= axis.values.len();
        }
        values
    }

    pub(super) fn apply(
        &self,
        target: &mut Value,
        axis: &Axis,
        value: &Value,
        what: &str,
    ) -> Result<(), ManifestError> {
        axis.set(target, value)
            .map(|_| ())
            .map_err(|reason| ManifestError {
                file: self.file.clone(),
                field: format!("{}.parameter", axis.field),
                reason: format!("{reason} ({what} {value})"),
            })
    }

    pub(super) fn validate_with(
        &self,
        value: &Value,
        what: impl Fn() -> String,
    ) -> Result<Experiment, ManifestError> {
        validate_value(&self.file, &self.inputs, value).map_err(|mut e| {
            e.reason = format!("{} (set by {})", e.reason, what());
            e
        })
    }

    pub(super) fn cell_value(&self, cell: usize) -> Result<Value, ManifestError> {
        let mut value = self.base.clone();
        for (axis, v) in self.grid.iter().zip(self.cell_values(cell)) {
            self.apply(&mut value, &axis.axis, v, "value")?;
        }
        Ok(value)
    }

    /// The cell's grid values as `name = value, …` with the axes' column
    /// names (`mu = 0.05`), for people; empty without a grid.
    pub fn cell_label(&self, cell: usize) -> String {
        self.grid
            .iter()
            .zip(self.cell_values(cell))
            .map(|(g, v)| format!("{} = {v}", g.axis.name))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The cell's grid values as `field = value, …` (empty without a grid).
    pub fn describe_cell(&self, cell: usize) -> String {
        self.grid
            .iter()
            .zip(self.cell_values(cell))
            .map(|(g, v)| format!("{} = {v}", g.axis.field))
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn cell_experiment(&self, cell: usize) -> Result<Experiment, ManifestError> {
        let value = self.cell_value(cell)?;
        self.validate_with(&value, || self.describe_cell(cell))
    }

    /// Sessions that run together so that the forcing tables in flight
    /// stay within [`MAX_FLIGHT_BYTES`] (without random axes every session
    /// shares its cell's table: no limit).
    pub fn sessions_per_batch(&self) -> usize {
        if self.random.is_empty() {
            return usize::MAX;
        }
        let table = self
            .largest_trial
            .saturating_mul(TABLE_BYTES_PER_SAMPLE)
            .max(1);
        (MAX_FLIGHT_BYTES / table).max(1) as usize
    }

    /// Session `index`'s validated experiment and draws, without its
    /// forcing table (a random-axis session's is built by [`Plan::session`]).
    fn session_experiment(
        &self,
        index: u64,
    ) -> Result<(usize, Arc<Experiment>, Vec<Value>, TrialShift), ManifestError> {
        let cell = (index / self.replicates as u64) as usize;
        let (random_values, session_shift) =
            session_draws(self.seed, index, &self.random, self.session_shift);
        let experiment = if self.random.is_empty() {
            Arc::clone(&self.cells[cell].0)
        } else {
            let mut value = self.cell_value(cell)?;
            for (axis, v) in self.random.iter().zip(&random_values) {
                self.apply(&mut value, &axis.axis, v, "draw")?;
            }
            let experiment = self.validate_with(&value, || {
                let draws: Vec<String> = self
                    .random
                    .iter()
                    .zip(&random_values)
                    .map(|(r, v)| format!("{} = {v}", r.axis.field))
                    .collect();
                format!(
                    "session {index}: {}{}{}",
                    self.describe_cell(cell),
                    if self.grid.is_empty() { "" } else { "; " },
                    draws.join(", ")
                )
            })?;
            Arc::new(experiment)
        };
        Ok((cell, experiment, random_values, session_shift))
    }

    /// Session `index`: its cell, its random draws (from the session's own
    /// stream of the master seed), its experiment and its forcing table.
    /// Pure in (plan, index).
    pub fn session(&self, index: u64) -> Result<SessionSpec, ManifestError> {
        let (cell, experiment, random_values, session_shift) = self.session_experiment(index)?;
        let forcing = if self.random.is_empty() {
            Arc::clone(&self.cells[cell].1)
        } else {
            let s = &experiment.scenario;
            Arc::new(ForcingTable::new(&s.parameters, &s.kernels, &s.agents))
        };
        Ok(SessionSpec {
            index,
            cell,
            experiment,
            forcing,
            random_values,
            session_shift,
        })
    }

    /// The validated experiment of grid cell `cell` (before any random
    /// axis is drawn).
    pub fn cell(&self, cell: usize) -> &Experiment {
        &self.cells[cell].0
    }

    /// Column names of the grid axes.
    pub fn grid_names(&self) -> Vec<String> {
        self.grid.iter().map(|g| g.axis.name.clone()).collect()
    }

    /// τ of `cell`: its trial cap minus its convergence window, the last
    /// trial at which every session's count is known (docs/model.md §12).
    pub fn horizon(&self, cell: usize) -> i64 {
        let s = &self.cell(cell).scenario;
        s.max_learning_trials as i64 - s.convergence_window as i64
    }

    /// Whether the plan draws nothing: no random axis, no session shift and
    /// no per-trial jitter in any cell. Then every session of a cell is the
    /// same computation and its statistics are exact.
    pub fn deterministic(&self) -> bool {
        self.random.is_empty()
            && self
                .session_shift
                .as_ref()
                .is_none_or(|s| s.start == 0.0 && s.goal == 0.0)
            && (0..self.cell_count()).all(|c| {
                self.cell(c)
                    .jitter
                    .as_ref()
                    .is_none_or(|j| j.start == 0.0 && j.goal == 0.0)
            })
    }

    /// What the summary needs of each cell: its τ.
    pub fn cell_contexts(&self) -> Vec<super::summary::CellContext> {
        (0..self.cell_count())
            .map(|c| super::summary::CellContext {
                horizon: self.horizon(c),
            })
            .collect()
    }

    /// An empty record of the cells' adaptive results.
    pub fn cell_results(&self) -> super::adaptive::CellResults {
        super::adaptive::CellResults::new(
            self.replicates as u64,
            (0..self.cell_count()).map(|c| self.horizon(c)).collect(),
            self.deterministic(),
        )
    }
}
