//! Sweeps: a single-experiment manifest plus a `sweep` section (grid axes,
//! random axes, replicates, master seed, per-session shifts), validated
//! into a [`Plan`] before anything runs. A session's parameters and random
//! numbers are a pure function of (manifest, session index).

mod execute;
mod summary;

pub use execute::{
    FolderPlan, INTERRUPTED, Shard, SweepOptions, SweepResult, committed_chunks, merge_shards,
    read_folder_plan, run_sweep,
};
pub use summary::{GroupSummary, SummaryAccumulator};

pub use crate::manifest::sweep::{
    RawGridAxis, RawNormal, RawPlotOptions, RawRandomAxis, RawRange, RawSessionShift, RawSweep,
};

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Uniform};
use rayon::prelude::*;
use serde_json::Value;

use crate::jitter::{DRAW_PURPOSE, ShiftGenerator, stream_rng};
use crate::manifest::{Checker, Experiment, ManifestError, RawExperiment, parse_json};
use crate::sim::lanes::{LaneJob, run_sessions_with_lanes};
use crate::sim::{DIMENSIONS, ForcingTable, SessionOutcome, TrialShift, Vector3, run_session};

/// Largest number of sessions a plan accepts.
pub const MAX_SESSIONS: u64 = 10_000_000;
/// Largest number of grid cells (each keeps a validated experiment and its
/// forcing table in memory); sample densely with random axes instead.
pub const MAX_CELLS: u64 = 10_000;
/// Largest memory the plan's forcing tables may take, bytes.
pub const MAX_TABLE_BYTES: u64 = 2 << 30;

/// One step of a field path.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Segment {
    Key(String),
    Index(usize),
    Every,
}

fn parse_path(text: &str) -> Result<Vec<Segment>, String> {
    let mut segments = Vec::new();
    for part in text.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        match key {
            "" if rest.is_empty() => return Err(format!("empty step in path {text:?}")),
            "" => {}
            "*" => segments.push(Segment::Every),
            k => segments.push(Segment::Key(k.to_string())),
        }
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .ok_or_else(|| format!("unclosed `[` in path {text:?}"))?;
            let inner = &rest[1..close];
            segments.push(if inner == "*" {
                Segment::Every
            } else {
                Segment::Index(
                    inner
                        .parse()
                        .map_err(|_| format!("bad index `{inner}` in path {text:?}"))?,
                )
            });
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(format!("unexpected `{rest}` in path {text:?}"));
            }
        }
    }
    if segments.is_empty() {
        return Err("empty path".into());
    }
    Ok(segments)
}

/// Sets (or, with `add`, adds to) every slot `path` matches; returns how many.
fn set_path(target: &mut Value, path: &[Segment], new: &Value, add: bool) -> Result<usize, String> {
    let Some((first, rest)) = path.split_first() else {
        if add {
            let old = target.as_f64().ok_or_else(|| {
                format!("`add` needs a number in the base manifest, found {target}")
            })?;
            let by = new
                .as_f64()
                .ok_or_else(|| format!("`add` needs a numeric value, got {new}"))?;
            *target = Value::from(old + by);
        } else {
            *target = new.clone();
        }
        return Ok(1);
    };
    match first {
        Segment::Key(key) => {
            if target.is_null() && !add {
                *target = Value::Object(Default::default());
            }
            let object = target
                .as_object_mut()
                .ok_or_else(|| format!("`{key}`: the field above it is not an object"))?;
            if add && !object.contains_key(key) {
                return Err(format!("`add`: `{key}` is not in the base manifest"));
            }
            set_path(
                object.entry(key.clone()).or_insert(Value::Null),
                rest,
                new,
                add,
            )
        }
        Segment::Index(index) => {
            let array = target
                .as_array_mut()
                .ok_or_else(|| format!("[{index}]: the field is not a list"))?;
            let length = array.len();
            let item = array.get_mut(*index).ok_or_else(|| {
                format!("index {index} is out of range (the list has {length} items)")
            })?;
            set_path(item, rest, new, add)
        }
        Segment::Every => {
            let mut count = 0;
            match target {
                Value::Object(map) => {
                    for item in map.values_mut() {
                        count += set_path(item, rest, new, add)?;
                    }
                }
                Value::Array(items) => {
                    for item in items {
                        count += set_path(item, rest, new, add)?;
                    }
                }
                other => return Err(format!("`*` needs an object or a list, found {other}")),
            }
            if count == 0 {
                return Err("`*` matches nothing".into());
            }
            Ok(count)
        }
    }
}

fn default_column_name(parameter: &str) -> String {
    parameter
        .split(|c: char| !c.is_ascii_alphanumeric() && c != '_')
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join("_")
}

/// A manifest field that a sweep sets.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Column name in the tables.
    pub name: String,
    /// The field path as written.
    pub parameter: String,
    path: Vec<Segment>,
    add: bool,
    field: String,
}

impl Axis {
    /// Parses and checks the axis at manifest field `field` (`sweep.grid[0]`).
    fn new(
        check: &Checker<'_>,
        field: String,
        parameter: &str,
        name: &Option<String>,
        add: bool,
    ) -> Result<Axis, ManifestError> {
        let path = parse_path(parameter)
            .map_err(|reason| check.error(format!("{field}.parameter"), reason))?;
        if matches!(path.first(), Some(Segment::Key(k)) if k == "sweep" || k == "name") {
            return Err(check.error(
                format!("{field}.parameter"),
                "cannot sweep the sweep section or the name",
            ));
        }
        let name = name
            .clone()
            .unwrap_or_else(|| default_column_name(parameter));
        if name.is_empty() {
            return Err(check.error(format!("{field}.name"), "must not be empty"));
        }
        Ok(Axis {
            name,
            parameter: parameter.to_string(),
            path,
            add,
            field,
        })
    }
}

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

/// The shifts of one session's trials: per-trial jitter plus the session shift.
#[derive(Clone, Debug)]
pub struct ShiftSource {
    jitter: Option<ShiftGenerator>,
    base: TrialShift,
}

impl ShiftSource {
    /// The next trial's shift.
    pub fn next_shift(&mut self) -> TrialShift {
        let trial = self
            .jitter
            .as_mut()
            .map(|g| g.next_shift())
            .unwrap_or_default();
        TrialShift {
            start: add_pairs(trial.start, self.base.start),
            goal: add_pairs(trial.goal, self.base.goal),
        }
    }
}

impl SessionSpec {
    /// The session's shift source: per-trial jitter from the master seed on
    /// this session's stream, plus the session shift.
    pub fn shifts(&self, master_seed: u64) -> ShiftSource {
        ShiftSource {
            jitter: self.experiment.jitter.map(|j| {
                ShiftGenerator::new(master_seed, self.index, j.start, j.goal, j.per_agent)
            }),
            base: self.session_shift,
        }
    }

    /// Runs the session on the scalar reference path. Pure in (plan, index).
    pub fn run(&self, master_seed: u64) -> SessionOutcome {
        let mut shifts = self.shifts(master_seed);
        run_session(&self.experiment.scenario, |_| shifts.next_shift(), &mut ())
    }
}

/// Runs `specs` on `threads` lane engines (one per rayon task) that pull
/// sessions from one shared queue, so every lane of every thread stays busy
/// until the queue is empty; returns outcomes in spec order, identical to
/// [`SessionSpec::run`]'s. Falls back to per-thread chunks when the specs
/// differ in trial length. Call inside the thread pool to use.
pub fn run_specs_shared(
    specs: &[SessionSpec],
    master_seed: u64,
    lanes: usize,
    threads: usize,
) -> Vec<SessionOutcome> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let Some(first) = specs.first() else {
        return Vec::new();
    };
    let samples = first.experiment.scenario.parameters.trial_samples;
    if specs
        .iter()
        .any(|s| s.experiment.scenario.parameters.trial_samples != samples)
    {
        let chunk = specs.len().div_ceil(threads.max(1)).max(1);
        return specs
            .par_chunks(chunk)
            .flat_map_iter(|c| run_specs_fast(c, master_seed, lanes))
            .collect();
    }
    let obstacles = specs
        .iter()
        .map(|s| s.experiment.scenario.obstacles.len())
        .max()
        .unwrap_or(0);
    let next = AtomicUsize::new(0);
    let parts: Vec<Vec<(usize, SessionOutcome)>> = (0..threads.max(1))
        .into_par_iter()
        .map(|_| {
            let pull = || {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let spec = specs.get(k)?;
                let mut shifts = spec.shifts(master_seed);
                Some((
                    k,
                    LaneJob {
                        scenario: &spec.experiment.scenario,
                        forcing: &spec.forcing,
                        shifts: move |_trial: usize| shifts.next_shift(),
                    },
                ))
            };
            crate::sim::lanes::run_pulled_with_lanes(pull, lanes, samples, obstacles)
        })
        .collect();
    let mut outcomes: Vec<Option<SessionOutcome>> = (0..specs.len()).map(|_| None).collect();
    for (k, outcome) in parts.into_iter().flatten() {
        outcomes[k] = Some(outcome);
    }
    outcomes.into_iter().flatten().collect()
}

/// Runs `specs` on the fast SIMD-lane path ([`crate::sim::lanes`]) and
/// returns their outcomes in order, identical to [`SessionSpec::run`]'s.
pub fn run_specs_fast(
    specs: &[SessionSpec],
    master_seed: u64,
    lanes: usize,
) -> Vec<SessionOutcome> {
    let jobs = specs
        .iter()
        .map(|spec| {
            let mut shifts = spec.shifts(master_seed);
            LaneJob {
                scenario: &spec.experiment.scenario,
                forcing: &spec.forcing,
                shifts: move |_trial: usize| shifts.next_shift(),
            }
        })
        .collect();
    run_sessions_with_lanes(jobs, lanes)
}

fn add_pairs(a: [Vector3; 2], b: [Vector3; 2]) -> [Vector3; 2] {
    std::array::from_fn(|j| std::array::from_fn(|i| a[j][i] + b[j][i]))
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
        set_path(target, &axis.path, value, axis.add)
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
        let mut rng = stream_rng(self.seed, DRAW_PURPOSE, index);
        let random_values: Vec<Value> = self
            .random
            .iter()
            .map(|r| draw(&r.draw, &mut rng))
            .collect();
        let session_shift = self
            .session_shift
            .map(|s| draw_shift(&s, &mut rng))
            .unwrap_or_default();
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_parse_and_set() {
        assert_eq!(
            parse_path("agents.*.start[1]").unwrap(),
            vec![
                Segment::Key("agents".into()),
                Segment::Every,
                Segment::Key("start".into()),
                Segment::Index(1)
            ]
        );
        assert!(parse_path("a..b").is_err());
        assert!(parse_path("a[x]").is_err());
        let mut v = serde_json::json!({"agents": {"P": {"start": [0, 25, 0]}, "Q": {"start": [0, -25, 0]}}});
        let n = set_path(
            &mut v,
            &parse_path("agents.*.start[1]").unwrap(),
            &Value::from(2.0),
            true,
        )
        .unwrap();
        assert_eq!(n, 2);
        assert_eq!(v["agents"]["P"]["start"][1], 27.0);
        assert_eq!(v["agents"]["Q"]["start"][1], -23.0);
        assert!(
            set_path(
                &mut v,
                &parse_path("agents.P.start[3]").unwrap(),
                &Value::from(1),
                false
            )
            .is_err()
        );
        set_path(
            &mut v,
            &parse_path("parameters.spring_constant").unwrap(),
            &Value::from(0.5),
            false,
        )
        .unwrap();
        assert_eq!(v["parameters"]["spring_constant"], 0.5);
        assert_eq!(
            default_column_name("agents.*.learning_rate"),
            "agents_learning_rate"
        );
    }
}
