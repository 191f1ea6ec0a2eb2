//! Plans: a manifest (with or without a `sweep` section) validated into its
//! grid cells and sessions before anything runs. A session's parameters
//! and random numbers are a pure function of (manifest, session index).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand_distr::{Normal, Uniform};
use rayon::prelude::*;
use serde_json::Value;

use super::draws::{Draw, RandomAxis, SessionShift, session_draws};
use super::path::Axis;
use crate::manifest::sweep::RawRange;
use crate::manifest::{Checker, Experiment, ManifestError, RawExperiment, parse_json};
use crate::sim::{ForcingTable, TrialShift};

/// Largest number of sessions a plan accepts.
pub const MAX_SESSIONS: u64 = 10_000_000;
/// Largest number of grid cells (each keeps a validated experiment and its
/// forcing table in memory); sample densely with random axes instead.
pub const MAX_CELLS: u64 = 10_000;
/// Largest memory the plan's forcing tables may take, bytes.
pub const MAX_TABLE_BYTES: u64 = 2 << 30;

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
    /// Sessions per cell.
    pub replicates: usize,
    /// Master seed.
    pub seed: u64,
    /// Per-session shift.
    pub session_shift: Option<SessionShift>,
    /// Log-scale x in the summary plot.
    pub log_x: bool,
    /// The base manifest validated on its own (its demonstration fits go
    /// to the run folder's weights.parquet and fits.parquet).
    pub base_experiment: Arc<Experiment>,
    base: Value,
    cells: Vec<(Arc<Experiment>, Arc<ForcingTable>)>,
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

fn range_values(
    check: &Checker<'_>,
    field: &str,
    range: &RawRange,
) -> Result<Vec<Value>, ManifestError> {
    check.finite(&format!("{field}.start"), range.start)?;
    check.finite(&format!("{field}.stop"), range.stop)?;
    check.count(&format!("{field}.steps"), range.steps, 1, 1_000_000)?;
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
            // Exact ends, whatever the rounding.
            let v = if i == 0 {
                range.start
            } else if i == range.steps - 1 {
                range.stop
            } else {
                v
            };
            Value::from(v)
        })
        .collect())
}

/// Reads and validates a manifest into a plan. A manifest without a
/// `sweep` section is a plan of one session.
pub fn load_plan(file: &Path) -> Result<Plan, ManifestError> {
    let text = crate::manifest::read_text(file)?;
    plan_from_text(file, &text)
}

/// Validates manifest text (named `file` in errors) into a plan; every
/// session is validated here, before any work. Cost: one validation per
/// grid cell, plus one per session when random axes are present.
pub fn plan_from_text(file: &Path, text: &str) -> Result<Plan, ManifestError> {
    let check = Checker { file };
    let mut value: Value = parse_json(file, text)?;
    let raw: RawExperiment = crate::manifest::from_value(file, value.clone())?;
    let sweep = raw.sweep.clone().unwrap_or_default();
    if let Some(object) = value.as_object_mut() {
        object.remove("sweep");
    }
    // The base must be valid on its own.
    let base_experiment = validate_value(file, &value)?;
    if raw.traces && raw.sweep.is_some() {
        return Err(check.error(
            "traces",
            "traces are recorded for single experiments only; run one cell of the sweep as a single experiment",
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
    let replicates = check.count(
        "sweep.replicates",
        sweep.replicates,
        1,
        MAX_SESSIONS as usize,
    )?;
    let session_shift = match sweep.session_shift {
        Some(s) => Some(SessionShift {
            start: check.non_negative("sweep.session_shift.start", s.start)?,
            goal: check.non_negative("sweep.session_shift.goal", s.goal)?,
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
                    "the plan has {} sessions ({} grid cells × {replicates} replicates), more than the limit of {MAX_SESSIONS}",
                    sessions.map(|n| n.to_string()).unwrap_or_else(|| "more than 2^64".into()),
                    cell_count.map(|n| n.to_string()).unwrap_or_else(|| "more than 2^64".into()),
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
    // Forcing tables: one per cell (or per session with random axes), 48 bytes a sample.
    let tables = if random.is_empty() { cells } else { cells + 1 };
    let largest_trial = (base_experiment.scenario.parameters.trial_samples as u64).max(
        grid.iter()
            .filter(|g| g.axis.parameter.ends_with("trial_samples"))
            .flat_map(|g| g.values.iter().filter_map(Value::as_u64))
            .max()
            .unwrap_or(0),
    );
    let bytes = tables.saturating_mul(largest_trial).saturating_mul(48);
    if bytes > MAX_TABLE_BYTES {
        return Err(check.error(
            "sweep",
            format!(
                "the plan needs about {:.1} GiB of forcing tables ({tables} cells x {largest_trial} samples x 48 bytes), more than {} GiB; use fewer cells or shorter trials",
                bytes as f64 / (1u64 << 30) as f64,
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
        seed: sweep.seed,
        session_shift,
        log_x: sweep.plot.log_x,
        base_experiment: Arc::new(base_experiment),
        base: value,
        cells: Vec::new(),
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
    if !plan.random.is_empty() {
        (0..plan.sessions())
            .into_par_iter()
            .try_for_each(|i| plan.session(i).map(|_| ()))?;
    }
    Ok(plan)
}

fn validate_value(file: &Path, value: &Value) -> Result<Experiment, ManifestError> {
    let raw: RawExperiment = crate::manifest::from_value(file, value.clone())?;
    raw.validate(file)
}

impl Plan {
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

    fn apply(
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

    fn validate_with(
        &self,
        value: &Value,
        what: impl Fn() -> String,
    ) -> Result<Experiment, ManifestError> {
        validate_value(&self.file, value).map_err(|mut e| {
            e.reason = format!("{} (set by {})", e.reason, what());
            e
        })
    }

    fn cell_value(&self, cell: usize) -> Result<Value, ManifestError> {
        let mut value = self.base.clone();
        for (axis, v) in self.grid.iter().zip(self.cell_values(cell)) {
            self.apply(&mut value, &axis.axis, v, "value")?;
        }
        Ok(value)
    }

    fn describe_cell(&self, cell: usize) -> String {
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

    /// Session `index`: its cell, its random draws (from the session's own
    /// stream of the master seed) and its experiment. Pure in (plan, index).
    pub fn session(&self, index: u64) -> Result<SessionSpec, ManifestError> {
        let cell = (index / self.replicates as u64) as usize;
        let (random_values, session_shift) =
            session_draws(self.seed, index, &self.random, self.session_shift);
        let (experiment, forcing) = if self.random.is_empty() {
            let (e, f) = &self.cells[cell];
            (Arc::clone(e), Arc::clone(f))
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
                    "session {index}: {}; {}",
                    self.describe_cell(cell),
                    draws.join(", ")
                )
            })?;
            let s = &experiment.scenario;
            let forcing = Arc::new(ForcingTable::new(&s.parameters, &s.kernels, &s.agents));
            (Arc::new(experiment), forcing)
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

    /// Column names of the grid axes.
    pub fn grid_names(&self) -> Vec<String> {
        self.grid.iter().map(|g| g.axis.name.clone()).collect()
    }
}
