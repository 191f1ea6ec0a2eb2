//! Tidy output tables (one row per session and agent, per trial and agent,
//! per sample and agent) and their parquet files with provenance metadata.

pub mod columns;

use std::fs::File;
use std::path::Path;

use polars::prelude::*;

use crate::sim::fit::Fit;
use crate::sim::{
    AGENT_NAMES, AgentKind, AgentSignals, AgentStatus, COORDINATE_NAMES, CoupledState, DIMENSIONS,
    Kernels, Obstacle, SampleObserver, Scenario, SessionOutcome, Shape, StopReason, TrialRecord,
    Vector3, sample_share,
};
use columns::xyz;

/// Seconds per sample (200 Hz, paper Sec. 2.1).
pub const SAMPLE_SECONDS: f64 = 0.005;

/// Errors of the output layer.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// polars failed to build, write or read a table.
    #[error("{path}: {source}")]
    Polars {
        /// The file concerned.
        path: String,
        /// The polars error.
        source: PolarsError,
    },
    /// The file holds a column type idmp does not read (or that polars
    /// cannot decode).
    #[error(
        "{path}: {reason}; restore the file (a run folder's table: rebuild it with --resume or --force)"
    )]
    Unsupported {
        /// The file concerned.
        path: String,
        /// Which column, and why.
        reason: String,
    },
    /// The file could not be opened or created.
    #[error("{path}: {source}; {}", crate::folder::advice(.source))]
    Io {
        /// The file concerned.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

fn polars_error(path: &Path) -> impl FnOnce(PolarsError) -> TableError + '_ {
    move |source| TableError::Polars {
        path: path.display().to_string(),
        source,
    }
}

fn vector_columns(prefix: &str, values: &[Vec<f64>; DIMENSIONS]) -> Vec<Column> {
    xyz(prefix)
        .into_iter()
        .zip(values)
        .map(|(name, v)| Column::new(name.into(), v))
        .collect()
}

fn optional_vector_columns(prefix: &str, values: &[Vec<Option<f64>>; DIMENSIONS]) -> Vec<Column> {
    xyz(prefix)
        .into_iter()
        .zip(values)
        .map(|(name, v)| Column::new(name.into(), v))
        .collect()
}

fn push_vector(into: &mut [Vec<f64>; DIMENSIONS], value: &Vector3) {
    for (column, v) in into.iter_mut().zip(value) {
        column.push(*v);
    }
}

/// Rows of `sessions.parquet`: one per (session, agent).
#[derive(Clone, Debug, Default)]
pub struct SessionRows {
    session: Vec<i64>,
    agent: Vec<&'static str>,
    kind: Vec<&'static str>,
    status: Vec<&'static str>,
    trials_to_learn: Vec<Option<i64>>,
    censored_at: Vec<Option<i64>>,
    trials_run: Vec<i64>,
    weights_changed: Vec<bool>,
    rho: [Vec<Option<f64>>; DIMENSIONS],
    peak_force_control: Vec<Option<f64>>,
    peak_force_final: Vec<Option<f64>>,
    peak_force_change: Vec<Option<f64>>,
    touch_samples_control: Vec<Option<i64>>,
    touch_samples_final: Vec<Option<i64>>,
    touch_change: Vec<Option<i64>>,
    min_obstacle_distance_control: Vec<Option<f64>>,
    min_obstacle_distance_final: Vec<Option<f64>>,
    inhibited_share_control: Vec<Option<f64>>,
    inhibited_share_learning: Vec<Option<f64>>,
    displacement_share_control: Vec<Option<f64>>,
    displacement_share_learning: Vec<Option<f64>>,
    max_abs_displacement_learning: Vec<Option<f64>>,
    diverged_trial: Vec<Option<i64>>,
    diverged_sample: Vec<Option<i64>>,
}

/// The minimum obstacle distance of a trial as a table holds it: null
/// without obstacles (∞).
fn finite_distance(distance: f64) -> Option<f64> {
    distance.is_finite().then_some(distance)
}

impl SessionRows {
    /// Appends both agents of one session of `scenario`. Final figures are
    /// null for a diverged session; trials-to-learn is null unless
    /// converged (and for `not_learning` agents); the changes are final −
    /// control of the same session.
    pub fn push(&mut self, session: u64, scenario: &Scenario, outcome: &SessionOutcome) {
        let control = outcome.control();
        let last = outcome.final_trial();
        let divergence = match outcome.stop {
            StopReason::Diverged(d) => Some(d),
            _ => None,
        };
        let samples = scenario.parameters.trial_samples;
        for (j, name) in AGENT_NAMES.iter().enumerate() {
            let of = |t: Option<&TrialRecord>| t.map(|t| t.agents[j]);
            let (control, last) = (of(control), of(last));
            self.session.push(session as i64);
            self.agent.push(name);
            self.kind.push(match scenario.agents[j].kind {
                AgentKind::Dmp => "dmp",
                AgentKind::Rigid => "rigid",
                AgentKind::Replay { .. } => "replay",
            });
            let status = outcome.status(j);
            self.status.push(status.as_str());
            self.trials_to_learn
                .push(outcome.reported_trials_to_learn(j).map(|t| t as i64));
            // Right-censored (docs/model.md §12): the count is larger than
            // the last trial at which the criterion could still have been met.
            self.censored_at.push(match status {
                AgentStatus::NotConverged | AgentStatus::Diverged => {
                    Some(outcome.learning_trials_run() as i64 - scenario.convergence_window as i64)
                }
                AgentStatus::Converged | AgentStatus::NotLearning => None,
            });
            self.trials_run.push(outcome.learning_trials_run() as i64);
            self.weights_changed.push(outcome.weights_changed(j));
            for i in 0..DIMENSIONS {
                self.rho[i].push(last.map(|t| t.interaction_weight[i]));
            }
            let force = (control.map(|t| t.peak_force), last.map(|t| t.peak_force));
            self.peak_force_control.push(force.0);
            self.peak_force_final.push(force.1);
            self.peak_force_change
                .push(force.0.zip(force.1).map(|(c, f)| f - c));
            let touches = (
                control.map(|t| i64::from(t.touch_samples)),
                last.map(|t| i64::from(t.touch_samples)),
            );
            self.touch_samples_control.push(touches.0);
            self.touch_samples_final.push(touches.1);
            self.touch_change
                .push(touches.0.zip(touches.1).map(|(c, f)| f - c));
            self.min_obstacle_distance_control
                .push(control.and_then(|t| finite_distance(t.min_obstacle_distance)));
            self.min_obstacle_distance_final
                .push(last.and_then(|t| finite_distance(t.min_obstacle_distance)));
            let learning = || outcome.trials.iter().skip(1).map(|t| &t.agents[j]);
            let control_only = || outcome.trials.iter().take(1).map(|t| &t.agents[j]);
            self.inhibited_share_control
                .push(sample_share(control_only(), samples, |t| {
                    t.inhibited_samples
                }));
            self.inhibited_share_learning
                .push(sample_share(learning(), samples, |t| t.inhibited_samples));
            self.displacement_share_control
                .push(sample_share(control_only(), samples, |t| {
                    t.displacement_samples
                }));
            self.displacement_share_learning
                .push(sample_share(learning(), samples, |t| {
                    t.displacement_samples
                }));
            self.max_abs_displacement_learning
                .push(learning().map(|t| t.max_abs_displacement).reduce(f64::max));
            self.diverged_trial.push(divergence.map(|d| d.trial as i64));
            self.diverged_sample
                .push(divergence.map(|d| d.sample as i64));
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.session.len()
    }

    /// True when no session was pushed.
    pub fn is_empty(&self) -> bool {
        self.session.is_empty()
    }

    /// The table as a DataFrame.
    pub fn to_frame(&self) -> PolarsResult<DataFrame> {
        let mut columns = vec![
            Column::new(columns::SESSION.into(), &self.session),
            Column::new(columns::AGENT.into(), &self.agent),
            Column::new(columns::KIND.into(), &self.kind),
            Column::new(columns::STATUS.into(), &self.status),
            Column::new(columns::TRIALS_TO_LEARN.into(), &self.trials_to_learn),
            Column::new(columns::CENSORED_AT.into(), &self.censored_at),
            Column::new(columns::TRIALS_RUN.into(), &self.trials_run),
            Column::new(columns::WEIGHTS_CHANGED.into(), &self.weights_changed),
        ];
        columns.extend(optional_vector_columns(columns::RHO, &self.rho));
        for (name, values) in [
            (columns::PEAK_FORCE_CONTROL, &self.peak_force_control),
            (columns::PEAK_FORCE_FINAL, &self.peak_force_final),
            (columns::PEAK_FORCE_CHANGE, &self.peak_force_change),
        ] {
            columns.push(Column::new(name.into(), values));
        }
        for (name, values) in [
            (columns::TOUCH_SAMPLES_CONTROL, &self.touch_samples_control),
            (columns::TOUCH_SAMPLES_FINAL, &self.touch_samples_final),
            (columns::TOUCH_CHANGE, &self.touch_change),
        ] {
            columns.push(Column::new(name.into(), values));
        }
        for (name, values) in [
            (
                columns::MIN_OBSTACLE_DISTANCE_CONTROL,
                &self.min_obstacle_distance_control,
            ),
            (
                columns::MIN_OBSTACLE_DISTANCE_FINAL,
                &self.min_obstacle_distance_final,
            ),
            (
                columns::INHIBITED_SHARE_CONTROL,
                &self.inhibited_share_control,
            ),
            (
                columns::INHIBITED_SHARE_LEARNING,
                &self.inhibited_share_learning,
            ),
            (
                columns::DISPLACEMENT_SHARE_CONTROL,
                &self.displacement_share_control,
            ),
            (
                columns::DISPLACEMENT_SHARE_LEARNING,
                &self.displacement_share_learning,
            ),
            (
                columns::MAX_ABS_DISPLACEMENT_LEARNING,
                &self.max_abs_displacement_learning,
            ),
        ] {
            columns.push(Column::new(name.into(), values));
        }
        columns.extend([
            Column::new(columns::DIVERGED_TRIAL.into(), &self.diverged_trial),
            Column::new(columns::DIVERGED_SAMPLE.into(), &self.diverged_sample),
        ]);
        DataFrame::new(self.len(), columns)
    }
}

/// Rows of `trials.parquet`: one per (session, trial, agent).
#[derive(Clone, Debug, Default)]
pub struct TrialRows {
    session: Vec<i64>,
    trial: Vec<i64>,
    agent: Vec<&'static str>,
    weights_changed: Vec<bool>,
    peak_force: Vec<f64>,
    touch_samples: Vec<i64>,
    min_obstacle_distance: Vec<Option<f64>>,
    max_abs_displacement: Vec<f64>,
    inhibited_samples: Vec<i64>,
    displacement_samples: Vec<i64>,
    rho: [Vec<f64>; DIMENSIONS],
}

impl TrialRows {
    /// Appends every completed trial of one session. The minimum obstacle
    /// distance is null when there are no obstacles.
    pub fn push(&mut self, session: u64, outcome: &SessionOutcome) {
        for record in &outcome.trials {
            for (j, a) in record.agents.iter().enumerate() {
                self.session.push(session as i64);
                self.trial.push(record.trial as i64);
                self.agent.push(AGENT_NAMES[j]);
                self.weights_changed.push(a.weights_changed);
                self.peak_force.push(a.peak_force);
                self.touch_samples.push(i64::from(a.touch_samples));
                self.min_obstacle_distance
                    .push(finite_distance(a.min_obstacle_distance));
                self.max_abs_displacement.push(a.max_abs_displacement);
                self.inhibited_samples.push(i64::from(a.inhibited_samples));
                self.displacement_samples
                    .push(i64::from(a.displacement_samples));
                push_vector(&mut self.rho, &a.interaction_weight);
            }
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.session.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.session.is_empty()
    }

    /// The table as a DataFrame.
    pub fn to_frame(&self) -> PolarsResult<DataFrame> {
        let mut columns = vec![
            Column::new(columns::SESSION.into(), &self.session),
            Column::new(columns::TRIAL.into(), &self.trial),
            Column::new(columns::AGENT.into(), &self.agent),
            Column::new(columns::WEIGHTS_CHANGED.into(), &self.weights_changed),
            Column::new(columns::PEAK_FORCE.into(), &self.peak_force),
            Column::new(columns::TOUCH_SAMPLES.into(), &self.touch_samples),
            Column::new(
                columns::MIN_OBSTACLE_DISTANCE.into(),
                &self.min_obstacle_distance,
            ),
            Column::new(
                columns::MAX_ABS_DISPLACEMENT.into(),
                &self.max_abs_displacement,
            ),
            Column::new(columns::INHIBITED_SAMPLES.into(), &self.inhibited_samples),
            Column::new(
                columns::DISPLACEMENT_SAMPLES.into(),
                &self.displacement_samples,
            ),
        ];
        columns.extend(vector_columns(columns::RHO, &self.rho));
        DataFrame::new(self.len(), columns)
    }
}

/// Records `traces.parquet` of one session: one row per (trial, sample,
/// agent); the session index the observer is given is not recorded. Positions
/// are those the sensors saw (start of the sample); u^A, u^I and ρ are the
/// values after the sample's update.
#[derive(Clone, Debug, Default)]
pub struct TraceRecorder {
    trial: Vec<i64>,
    sample: Vec<i64>,
    agent: Vec<&'static str>,
    time: Vec<f64>,
    position: [Vec<f64>; DIMENSIONS],
    planned: [Vec<f64>; DIMENSIONS],
    spring_force: [Vec<f64>; DIMENSIONS],
    displacement: [Vec<f64>; DIMENSIONS],
    force: [Vec<f64>; DIMENSIONS],
    avoidance: [Vec<f64>; DIMENSIONS],
    interaction: [Vec<f64>; DIMENSIONS],
    rho: [Vec<f64>; DIMENSIONS],
    touch: Vec<bool>,
    eta: Vec<f64>,
}

impl SampleObserver for TraceRecorder {
    fn observe(
        &mut self,
        _session: usize,
        trial: usize,
        sample: usize,
        before: &CoupledState,
        after: &CoupledState,
        signals: &[AgentSignals; 2],
    ) {
        for j in 0..2 {
            let (b, a, s) = (&before.agents[j], &after.agents[j], &signals[j]);
            self.trial.push(trial as i64);
            self.sample.push(sample as i64);
            self.agent.push(AGENT_NAMES[j]);
            self.time.push(sample as f64 * SAMPLE_SECONDS);
            push_vector(&mut self.position, &b.position);
            push_vector(&mut self.planned, &b.planned_position);
            push_vector(&mut self.spring_force, &s.spring_force);
            push_vector(&mut self.displacement, &s.displacement);
            push_vector(&mut self.force, &s.force);
            push_vector(&mut self.avoidance, &a.avoidance);
            push_vector(&mut self.interaction, &a.interaction);
            push_vector(&mut self.rho, &a.interaction_weight);
            self.touch.push(s.touch);
            self.eta.push(s.eta);
        }
    }
}

impl TraceRecorder {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.trial.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.trial.is_empty()
    }

    /// The table as a DataFrame.
    pub fn to_frame(&self) -> PolarsResult<DataFrame> {
        let mut columns = vec![
            Column::new(columns::TRIAL.into(), &self.trial),
            Column::new(columns::SAMPLE.into(), &self.sample),
            Column::new(columns::AGENT.into(), &self.agent),
            Column::new(columns::TIME_S.into(), &self.time),
        ];
        for (prefix, values) in [
            (columns::POSITION, &self.position),
            (columns::PLANNED, &self.planned),
            (columns::SPRING_FORCE, &self.spring_force),
            (columns::DISPLACEMENT, &self.displacement),
            (columns::FORCE, &self.force),
            (columns::AVOIDANCE, &self.avoidance),
            (columns::INTERACTION, &self.interaction),
            (columns::RHO, &self.rho),
        ] {
            columns.extend(vector_columns(prefix, values));
        }
        columns.push(Column::new(columns::TOUCH.into(), &self.touch));
        columns.push(Column::new(columns::ETA.into(), &self.eta));
        DataFrame::new(self.len(), columns)
    }
}

/// `obstacles.parquet`: one row per obstacle (index, centre x, y, z in cm,
/// shape and its sizes, null where a size does not apply), so plots can be
/// drawn from tables alone.
pub fn obstacle_frame(obstacles: &[Obstacle]) -> PolarsResult<DataFrame> {
    let mut centre: [Vec<f64>; DIMENSIONS] = Default::default();
    let mut shape = Vec::new();
    let mut radius = Vec::new();
    let mut half_sizes: [Vec<Option<f64>>; DIMENSIONS] = Default::default();
    let mut half_height = Vec::new();
    for o in obstacles {
        push_vector(&mut centre, &o.centre);
        let (name, r, h, hh) = match o.shape {
            Shape::Point => ("point", None, None, None),
            Shape::Sphere { radius } => ("sphere", Some(radius), None, None),
            Shape::Cuboid { half_sizes } => ("box", None, Some(half_sizes), None),
            Shape::Cylinder {
                radius,
                half_height,
            } => ("cylinder", Some(radius), None, Some(half_height)),
        };
        shape.push(name);
        radius.push(r);
        for (i, column) in half_sizes.iter_mut().enumerate() {
            column.push(h.map(|h| h[i]));
        }
        half_height.push(hh);
    }
    let index: Vec<i64> = (0..obstacles.len() as i64).collect();
    let mut columns = vec![Column::new(columns::OBSTACLE.into(), index)];
    columns.extend(
        columns::OBSTACLE_COORDINATES
            .into_iter()
            .zip(&centre)
            .map(|(n, v)| Column::new(n.into(), v)),
    );
    columns.push(Column::new(columns::SHAPE.into(), shape));
    columns.push(Column::new(columns::RADIUS.into(), radius));
    columns.extend(
        columns::HALF_SIZES
            .into_iter()
            .zip(&half_sizes)
            .map(|(n, v)| Column::new(n.into(), v)),
    );
    columns.push(Column::new(columns::HALF_HEIGHT.into(), half_height));
    DataFrame::new(obstacles.len(), columns)
}

/// `weights.parquet`: one row per (agent, coordinate, kernel) of fitted
/// weights: centre, width, ω and their source (`demonstration`).
pub fn weights_frame(kernels: &Kernels, fits: &[(&str, &Fit)]) -> PolarsResult<DataFrame> {
    let (mut agent, mut coordinate, mut kernel) = (Vec::new(), Vec::new(), Vec::new());
    let (mut centre, mut width, mut omega) = (Vec::new(), Vec::new(), Vec::new());
    for (name, fit) in fits {
        for (i, c) in fit.coordinates.iter().enumerate() {
            for (k, w) in c.weights.iter().enumerate() {
                agent.push(name.to_string());
                coordinate.push(COORDINATE_NAMES[i]);
                kernel.push(k as i64);
                centre.push(kernels.centres[k]);
                width.push(kernels.widths[k]);
                omega.push(*w);
            }
        }
    }
    let rows = agent.len();
    let source = vec![columns::SOURCE_DEMONSTRATION; rows];
    DataFrame::new(
        rows,
        vec![
            Column::new(columns::AGENT.into(), agent),
            Column::new(columns::COORDINATE.into(), coordinate),
            Column::new(columns::KERNEL.into(), kernel),
            Column::new(columns::CENTRE.into(), centre),
            Column::new(columns::WIDTH.into(), width),
            Column::new(columns::OMEGA.into(), omega),
            Column::new(columns::SOURCE.into(), source),
        ],
    )
}

/// `fits.parquet`: one row per (agent, coordinate): RMS and max
/// |y_lone − y_d| in cm and the samples they are taken over.
pub fn fits_frame(fits: &[(&str, &Fit)]) -> PolarsResult<DataFrame> {
    let (mut agent, mut coordinate) = (Vec::new(), Vec::new());
    let (mut rms, mut max, mut samples) = (Vec::new(), Vec::new(), Vec::new());
    for (name, fit) in fits {
        for (i, c) in fit.coordinates.iter().enumerate() {
            agent.push(name.to_string());
            coordinate.push(COORDINATE_NAMES[i]);
            rms.push(c.rms);
            max.push(c.max);
            samples.push(c.samples as i64);
        }
    }
    DataFrame::new(
        agent.len(),
        vec![
            Column::new(columns::AGENT.into(), agent),
            Column::new(columns::COORDINATE.into(), coordinate),
            Column::new(columns::RMS_CM.into(), rms),
            Column::new(columns::MAX_CM.into(), max),
            Column::new(columns::SAMPLES.into(), samples),
        ],
    )
}

/// Writes `weights.parquet` and `fits.parquet` of `fits` into `dir`
/// (nothing when `fits` is empty). Returns the files written.
pub fn write_fit_tables(
    dir: &Path,
    kernels: &Kernels,
    fits: &[(&str, &Fit)],
    metadata: &[(String, String)],
) -> Result<Vec<std::path::PathBuf>, TableError> {
    if fits.is_empty() {
        return Ok(Vec::new());
    }
    let weights = dir.join("weights.parquet");
    write_parquet(
        &weights,
        &mut weights_frame(kernels, fits).map_err(polars_error(&weights))?,
        metadata,
    )?;
    let fits_path = dir.join("fits.parquet");
    write_parquet(
        &fits_path,
        &mut fits_frame(fits).map_err(polars_error(&fits_path))?,
        metadata,
    )?;
    Ok(vec![weights, fits_path])
}

/// Key of the sweep metadata naming each axis column's manifest field
/// (a JSON object, column → path).
pub const AXES_KEY: &str = "idmp.axes";
/// Key of the metadata giving each column's unit (a JSON object).
pub const UNITS_KEY: &str = "idmp.units";

/// `metadata` plus [`UNITS_KEY`]: the unit of every column of `names`, from
/// [`columns::unit`], or for an axis column named in `metadata`'s
/// [`AXES_KEY`] from [`columns::parameter_unit`] of its field.
pub fn with_units<'a>(
    metadata: &[(String, String)],
    names: impl IntoIterator<Item = &'a str>,
) -> Vec<(String, String)> {
    let axes: std::collections::BTreeMap<String, String> = metadata
        .iter()
        .find(|(key, _)| key == AXES_KEY)
        .and_then(|(_, value)| serde_json::from_str(value).ok())
        .unwrap_or_default();
    let units: serde_json::Map<String, serde_json::Value> = names
        .into_iter()
        .map(|name| {
            let unit = axes
                .get(name)
                .map(|path| columns::parameter_unit(path))
                .or_else(|| columns::unit(name))
                .unwrap_or("");
            (name.to_string(), unit.into())
        })
        .collect();
    let mut all = metadata.to_vec();
    all.retain(|(key, _)| key != UNITS_KEY);
    all.push((
        UNITS_KEY.into(),
        serde_json::Value::Object(units).to_string(),
    ));
    all
}

/// Writes `frame` to `path` (zstd) with `metadata` and the columns' units
/// ([`with_units`]) as key-value pairs,
/// atomically ([`crate::folder::write_atomic`]); returns its checksum.
pub fn write_parquet(
    path: &Path,
    frame: &mut DataFrame,
    metadata: &[(String, String)],
) -> Result<crate::folder::Checksum, TableError> {
    crate::folder::write_atomic(path, |writer| {
        ParquetWriter::new(writer)
            .with_compression(ParquetCompression::Zstd(None))
            .with_key_value_metadata(Some(KeyValueMetadata::from_static(with_units(
                metadata,
                frame.get_column_names().into_iter().map(|n| n.as_str()),
            ))))
            .finish(frame)
            .map(|_| ())
            .map_err(crate::folder::polars_io_error)
    })
    .map_err(|source| TableError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Reads a parquet file of a run folder into a DataFrame (a symbolic link
/// at `path` is refused, not followed).
pub fn read_parquet(path: &Path) -> Result<DataFrame, TableError> {
    parquet_from(path, crate::folder::open_read(path))
}

/// Reads the columns `names` of a run folder's parquet file that it has
/// (the others are not decoded: a large table is read in part).
pub fn read_parquet_columns(path: &Path, names: &[&str]) -> Result<DataFrame, TableError> {
    let file = crate::folder::open_read(path).map_err(|source| TableError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let mut reader = ParquetReader::new(file);
    let schema = guarded(|| reader.schema())
        .map_err(|reason| TableError::Unsupported {
            path: path.display().to_string(),
            reason,
        })?
        .map_err(polars_error(path))?;
    let present: Vec<String> = names
        .iter()
        .filter(|n| schema.get(n).is_some())
        .map(|n| n.to_string())
        .collect();
    decode_checked(path, reader.with_columns(Some(present)))
}

/// Reads a parquet file the user points to (links followed).
pub fn read_user_parquet(path: &Path) -> Result<DataFrame, TableError> {
    parquet_from(path, File::open(path))
}

fn parquet_from(path: &Path, file: std::io::Result<File>) -> Result<DataFrame, TableError> {
    let file = file.map_err(|source| TableError::Io {
        path: path.display().to_string(),
        source,
    })?;
    decode_checked(path, ParquetReader::new(file))
}

/// Reads parquet bytes (already read and verified) named `path` in errors.
pub fn parquet_from_bytes(path: &Path, bytes: Vec<u8>) -> Result<DataFrame, TableError> {
    decode_checked(path, ParquetReader::new(std::io::Cursor::new(bytes)))
}

/// The column types idmp writes and reads back (integers, floats, bools,
/// text, nulls).
pub const TABLE_TYPES: &str =
    "Int8..Int64, UInt8..UInt64, Float32, Float64, Boolean, String or Null";

/// A short name of a column type for messages ("decimal(10, 2)", "map").
pub fn type_name(dtype: &ArrowDataType) -> String {
    use ArrowDataType as A;
    match dtype {
        A::Decimal(p, s) | A::Decimal32(p, s) | A::Decimal64(p, s) | A::Decimal256(p, s) => {
            format!("decimal({p}, {s})")
        }
        A::Float16 => "float16".into(),
        A::Map(..) => "map".into(),
        // A parquet MAP is read as a list of {key, value} structs.
        A::List(inner) | A::LargeList(inner)
            if matches!(inner.dtype(), A::Struct(fields)
                if fields.len() == 2 && fields[0].name == "key" && fields[1].name == "value") =>
        {
            "map".into()
        }
        A::List(_) | A::LargeList(_) | A::FixedSizeList(..) => "list".into(),
        A::Struct(_) => "struct".into(),
        A::Dictionary(..) => "dictionary".into(),
        A::Binary | A::LargeBinary | A::BinaryView | A::FixedSizeBinary(_) => "binary".into(),
        A::Boolean => "bool".into(),
        A::Utf8 | A::LargeUtf8 | A::Utf8View => "text".into(),
        other => {
            let text = format!("{other:?}");
            match text.char_indices().nth(40) {
                Some((cut, _)) => format!("{}…", &text[..cut]),
                None => text,
            }
            .to_lowercase()
        }
    }
}

/// True for the column types of [`TABLE_TYPES`].
fn table_type(dtype: &ArrowDataType) -> bool {
    use ArrowDataType as A;
    matches!(
        dtype,
        A::Null
            | A::Boolean
            | A::Int8
            | A::Int16
            | A::Int32
            | A::Int64
            | A::UInt8
            | A::UInt16
            | A::UInt32
            | A::UInt64
            | A::Float32
            | A::Float64
            | A::Utf8
            | A::LargeUtf8
            | A::Utf8View
    )
}

/// A panic inside polars (some column types it cannot convert panic)
/// caught as an error message.
pub(crate) fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|panic| {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic".into());
        format!("polars cannot decode this file ({what})")
    })
}

/// The columns and their types of the parquet `bytes`, read from the
/// file's metadata only (named `path` in errors).
pub fn parquet_schema(path: &Path, bytes: &[u8]) -> Result<Vec<(String, ArrowDataType)>, String> {
    let mut reader = ParquetReader::new(std::io::Cursor::new(bytes));
    let schema = guarded(|| reader.schema())?.map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(schema
        .iter()
        .map(|(name, field)| (name.to_string(), field.dtype().clone()))
        .collect())
}

/// Decodes a parquet file after checking from its metadata that every
/// column has a type idmp reads ([`TABLE_TYPES`]): a table edited to hold
/// a decimal, float16 or map column is an error naming the column, never
/// a panic.
fn decode_checked<R: polars::io::mmap::MmapBytesReader>(
    path: &Path,
    mut reader: ParquetReader<R>,
) -> Result<DataFrame, TableError> {
    let unsupported = |reason: String| TableError::Unsupported {
        path: path.display().to_string(),
        reason,
    };
    let schema = guarded(|| reader.schema())
        .map_err(unsupported)?
        .map_err(polars_error(path))?;
    if let Some((name, field)) = schema.iter().find(|(_, f)| !table_type(f.dtype())) {
        return Err(unsupported(format!(
            "column `{name}` has the type {}, which idmp never writes (it writes {TABLE_TYPES})",
            type_name(field.dtype())
        )));
    }
    guarded(|| reader.finish())
        .map_err(unsupported)?
        .map_err(polars_error(path))
}

/// Checks from its metadata alone that every column of the parquet file
/// at `path` (in a run folder: a link is refused) has a type idmp reads
/// ([`TABLE_TYPES`]).
pub fn check_parquet_types(path: &Path) -> Result<(), TableError> {
    let file = crate::folder::open_read(path).map_err(|source| TableError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let unsupported = |reason: String| TableError::Unsupported {
        path: path.display().to_string(),
        reason,
    };
    let mut reader = ParquetReader::new(file);
    let schema = guarded(|| reader.schema())
        .map_err(unsupported)?
        .map_err(polars_error(path))?;
    match schema.iter().find(|(_, f)| !table_type(f.dtype())) {
        Some((name, field)) => Err(unsupported(format!(
            "column `{name}` has the type {}, which idmp never writes (it writes {TABLE_TYPES})",
            type_name(field.dtype())
        ))),
        None => Ok(()),
    }
}

/// The key-value metadata of a parquet file.
pub fn read_parquet_metadata(path: &Path) -> Result<Vec<(String, String)>, TableError> {
    let file = crate::folder::open_read(path).map_err(|source| TableError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let mut reader = ParquetReader::new(file);
    let metadata = reader.get_metadata().map_err(polars_error(path))?;
    Ok(metadata
        .key_value_metadata()
        .iter()
        .flatten()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect())
}

/// `demonstrations.parquet`: the recorded rows each fitted agent's weights
/// come from (agent, sample, x, y, z in cm), so plots can draw them.
pub fn demonstration_frame(fits: &[(&str, &[Vector3])]) -> PolarsResult<DataFrame> {
    let mut agent = Vec::new();
    let mut sample = Vec::new();
    let mut xyz: [Vec<f64>; DIMENSIONS] = Default::default();
    for (name, rows) in fits {
        for (n, row) in rows.iter().enumerate() {
            agent.push(*name);
            sample.push(n as i64);
            push_vector(&mut xyz, row);
        }
    }
    let mut columns = vec![
        Column::new(columns::AGENT.into(), agent),
        Column::new(columns::SAMPLE.into(), sample),
    ];
    columns.extend(
        columns::OBSTACLE_COORDINATES
            .into_iter()
            .zip(&xyz)
            .map(|(n, v)| Column::new(n.into(), v)),
    );
    DataFrame::new(xyz[0].len(), columns)
}
