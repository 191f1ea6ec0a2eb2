//! Recorded paths (demonstrations) read from CSV or parquet: columns `x`,
//! `y`, `z` in cm, one row per 5 ms sample, or with a `time_s` column
//! resampled by linear interpolation onto t_0 + n·0.005 s (docs/model.md,
//! "Weights from a demonstration"). Every refusal names the file, the line
//! (1-based, the header is line 1) and what to do.

use std::path::{Path, PathBuf};

use polars::prelude::{DataFrame, DataType};

use crate::sim::{COORDINATE_NAMES, DIMENSIONS, Vector3};
use crate::tables::SAMPLE_SECONDS;
use crate::tables::columns::TIME_S;

/// A demonstration that cannot be used.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{}{}: {reason}", file.display(), line.map(|l| format!(": line {l}")).unwrap_or_default())]
pub struct DemonstrationError {
    /// The file.
    pub file: PathBuf,
    /// 1-based line (the header is line 1; for parquet, data row r is line r + 1).
    pub line: Option<usize>,
    /// What is wrong and what to do.
    pub reason: String,
}

/// A demonstration as read: one row per 5 ms sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Demonstration {
    /// The file it came from.
    pub file: PathBuf,
    /// y_d(n), cm.
    pub rows: Vec<Vector3>,
    /// True when a `time_s` column was resampled.
    pub resampled: bool,
    /// The 1-based line of the file's last data row (for messages).
    pub last_line: usize,
}

impl Demonstration {
    /// Refuses a demonstration with fewer than `needed` rows (T + 2);
    /// the error advises lowering `ramp_knob` (the manifest's
    /// `parameters.ramp_samples`, or `idmp fit --ramp-samples`).
    pub fn require_rows(&self, needed: usize, ramp_knob: &str) -> Result<(), DemonstrationError> {
        if self.rows.len() >= needed {
            return Ok(());
        }
        Err(DemonstrationError {
            file: self.file.clone(),
            line: Some(self.last_line),
            reason: format!(
                "the recording ends here with {} samples of 5 ms{}, fewer than T + 2 = {needed}; record a longer movement (at least {:.3} s) or lower {ramp_knob} (now T = {}; at most {} for this recording)",
                self.rows.len(),
                if self.resampled {
                    " after resampling time_s"
                } else {
                    ""
                },
                (needed - 1) as f64 * SAMPLE_SECONDS,
                needed - 2,
                self.rows.len().saturating_sub(2),
            ),
        })
    }
}

const COLUMN_HELP: &str = "a demonstration needs exactly the columns x, y, z (cm) and optionally time_s (seconds), any order";

/// Most data rows a recording may have (a 1 kHz recording of 83 min).
pub const MAX_RECORDING_ROWS: usize = 5_000_000;
/// Most samples of 5 ms a recording may resample to: the longest trial
/// (`crate::sim::MAX_TRIAL_SAMPLES`) and two more, as no fit or replay
/// uses more.
pub const MAX_RESAMPLED_ROWS: usize = crate::sim::MAX_TRIAL_SAMPLES + 2;
/// Largest |coordinate| a recording may hold, cm (10 km).
pub const MAX_RECORDED_CM: f64 = 1e6;

/// Linear interpolation of `(times, rows)` onto t_0 + n·0.005 s, n = 0, 1, …,
/// up to the last grid point ≤ the last stamp. `times` must be strictly
/// increasing and as long as `rows`. The output is at most
/// [`MAX_RESAMPLED_ROWS`] long (a reader refuses a longer span first,
/// naming its rows: [`resampled_len`]).
pub fn resample(times: &[f64], rows: &[Vector3]) -> Vec<Vector3> {
    let Some((&t0, &last)) = times.first().zip(times.last()) else {
        return Vec::new();
    };
    let mut out = Vec::with_capacity(resampled_len(t0, last).unwrap_or(0));
    let mut k = 0;
    for n in 0..MAX_RESAMPLED_ROWS {
        let t = t0 + n as f64 * SAMPLE_SECONDS;
        if t > last {
            break;
        }
        while k + 2 < times.len() && times[k + 1] <= t {
            k += 1;
        }
        let (ta, tb) = (times[k], times[(k + 1).min(times.len() - 1)]);
        let u = if tb > ta {
            ((t - ta) / (tb - ta)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (a, b) = (rows[k], rows[(k + 1).min(rows.len() - 1)]);
        out.push(std::array::from_fn(|i| a[i] + (b[i] - a[i]) * u));
    }
    out
}

/// The number of 5 ms samples from `t0` to `last` (seconds), if it is at
/// most [`MAX_RESAMPLED_ROWS`].
pub fn resampled_len(t0: f64, last: f64) -> Option<usize> {
    let n = ((last - t0) / SAMPLE_SECONDS).floor() + 1.0;
    (n.is_finite() && n >= 0.0 && n <= MAX_RESAMPLED_ROWS as f64).then_some(n as usize)
}

/// Reads `path` (`.parquet` by extension, anything else as CSV): a regular
/// file of at most [`crate::folder::MAX_RECORDING_BYTES`] (a link is
/// followed: the user named it).
pub fn read_demonstration(path: &Path) -> Result<Demonstration, DemonstrationError> {
    let bytes = read_recording_bytes(path)?;
    parse_demonstration(path, &bytes)
}

/// The bytes of the recording at `path`, bounded and typed (a regular file
/// of at most [`crate::folder::MAX_RECORDING_BYTES`]).
pub fn read_recording_bytes(path: &Path) -> Result<Vec<u8>, DemonstrationError> {
    crate::folder::read_user_file(path, crate::folder::MAX_RECORDING_BYTES, "a recording").map_err(
        |e| DemonstrationError {
            file: path.to_path_buf(),
            line: None,
            reason: if crate::folder::is_bad_file(&e) {
                format!(
                    "{e}; give a CSV or parquet recording (columns x, y, z and optionally time_s) as a file"
                )
            } else {
                format!(
                    "cannot read the demonstration: {e}; check the path (a manifest's `demonstration.file` is relative to the manifest's folder)"
                )
            },
        },
    )
}

/// Parses the recording `bytes` (named `path` in messages; `.parquet` by
/// extension, anything else as CSV).
pub fn parse_demonstration(path: &Path, bytes: &[u8]) -> Result<Demonstration, DemonstrationError> {
    let error = |line: Option<usize>, reason: String| DemonstrationError {
        file: path.to_path_buf(),
        line,
        reason,
    };
    if bytes.is_empty() {
        return Err(error(
            Some(1),
            format!("the file is empty; {COLUMN_HELP}, then one row per sample"),
        ));
    }
    let is_parquet = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("parquet"));
    let (columns, values) = if is_parquet {
        read_parquet_columns(path, bytes)?
    } else {
        read_csv_columns(path, bytes)?
    };
    from_columns(path, &columns, values)
}

/// Column names and, per data row, (line, values in column order).
type Columns = (Vec<String>, Vec<(usize, Vec<f64>)>);

/// The first blank line (1-based) that data rows follow, if any: the csv
/// reader would skip it silently, hiding a gap in the recording.
fn blank_line_inside(bytes: &[u8]) -> Option<usize> {
    let mut blank = None;
    for (i, line) in bytes.split(|&b| b == b'\n').enumerate() {
        let is_blank = line.iter().all(|b| b.is_ascii_whitespace());
        match (is_blank, blank) {
            (true, None) => blank = Some(i + 1),
            (false, Some(at)) => return Some(at),
            _ => {}
        }
    }
    None
}

fn read_csv_columns(path: &Path, bytes: &[u8]) -> Result<Columns, DemonstrationError> {
    let error = |line: Option<usize>, reason: String| DemonstrationError {
        file: path.to_path_buf(),
        line,
        reason,
    };
    if let Some(line) = blank_line_inside(bytes) {
        return Err(error(
            Some(line),
            "is blank, and rows follow it; remove the blank line (or fill the gap it marks in the recording)"
                .into(),
        ));
    }
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let header = reader
        .headers()
        .map_err(|e| error(Some(1), format!("cannot read the header: {e}")))?
        .clone();
    let columns: Vec<String> = header.iter().map(str::to_string).collect();
    check_columns(path, &columns)?;
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map(|p| p.line() as usize);
            let reason = match e.kind() {
                csv::ErrorKind::UnequalLengths {
                    expected_len, len, ..
                } => format!(
                    "has {len} fields, the header has {expected_len}; give every row one value per column"
                ),
                _ => format!("cannot read this row: {e}"),
            };
            error(line, reason)
        })?;
        let line = record
            .position()
            .map_or(rows.len() + 2, |p| p.line() as usize);
        if rows.len() >= MAX_RECORDING_ROWS {
            return Err(error(
                Some(line),
                format!(
                    "the recording has more than {MAX_RECORDING_ROWS} rows; cut it, or record at a lower rate"
                ),
            ));
        }
        let values = record
            .iter()
            .zip(&columns)
            .map(|(text, name)| {
                text.parse::<f64>().map_err(|_| {
                    error(
                        Some(line),
                        format!(
                            "column `{name}`: {:?} is not a number; write plain decimal numbers (cm, seconds)",
                            abbreviated(text)
                        ),
                    )
                })
            })
            .collect::<Result<Vec<f64>, _>>()?;
        rows.push((line, values));
    }
    Ok((columns, rows))
}

/// `text` cut to 40 characters for a message.
fn abbreviated(text: &str) -> String {
    match text.char_indices().nth(40) {
        Some((cut, _)) => format!("{}…", &text[..cut]),
        None => text.to_string(),
    }
}

/// The column types a recording's parquet columns may have.
pub const ACCEPTED_TYPES: &str = "Float64, Float32, Int8..Int64 or UInt8..UInt64";

/// Why a parquet column of type `dtype` cannot hold coordinates, if it cannot.
fn refused_type(dtype: &polars::prelude::ArrowDataType) -> Option<String> {
    use polars::prelude::ArrowDataType as A;
    match dtype {
        A::Float64
        | A::Float32
        | A::Int8
        | A::Int16
        | A::Int32
        | A::Int64
        | A::UInt8
        | A::UInt16
        | A::UInt32
        | A::UInt64 => None,
        A::Boolean => Some("bool (true/false is not a coordinate)".into()),
        A::Utf8 | A::LargeUtf8 | A::Utf8View => {
            Some("text (store numbers, not strings of digits)".into())
        }
        other => Some(crate::tables::type_name(other)),
    }
}

fn read_parquet_columns(path: &Path, bytes: &[u8]) -> Result<Columns, DemonstrationError> {
    let error = |line: Option<usize>, reason: String| DemonstrationError {
        file: path.to_path_buf(),
        line,
        reason,
    };
    // The schema first, from the file's metadata: a column type polars
    // cannot convert (decimal, float16, map, ...) is refused by name before
    // any data is decoded.
    let schema = crate::tables::parquet_schema(path, bytes)
        .map_err(|e| error(None, format!("cannot read the parquet file: {e}")))?;
    let names: Vec<String> = schema.iter().map(|(n, _)| n.clone()).collect();
    check_columns(path, &names)?;
    for (name, dtype) in &schema {
        if let Some(kind) = refused_type(dtype) {
            return Err(error(
                Some(1),
                format!(
                    "column `{name}` has the type {kind}, which idmp does not read as a coordinate; store {ACCEPTED_TYPES}"
                ),
            ));
        }
    }
    let frame: DataFrame = crate::tables::parquet_from_bytes(path, bytes.to_vec())
        .map_err(|e| error(None, format!("cannot read the parquet file: {e}")))?;
    let columns: Vec<String> = frame
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    check_columns(path, &columns)?;
    if frame.height() > MAX_RECORDING_ROWS {
        return Err(error(
            Some(MAX_RECORDING_ROWS + 2),
            format!(
                "the recording has {} rows, more than {MAX_RECORDING_ROWS}; cut it, or record at a lower rate",
                frame.height()
            ),
        ));
    }
    let mut data = Vec::new();
    for name in &columns {
        let column = frame
            .column(name)
            .and_then(|c| c.cast(&DataType::Float64))
            .map_err(|e| {
                error(
                    Some(1),
                    format!("column `{name}` is not numeric ({e}); store {ACCEPTED_TYPES}"),
                )
            })?;
        let values = column.f64().map_err(|e| error(Some(1), e.to_string()))?;
        let values: Vec<Option<f64>> = values.iter().collect();
        data.push(values);
    }
    let mut rows = Vec::with_capacity(frame.height());
    for r in 0..frame.height() {
        let line = r + 2;
        let values = data
            .iter()
            .zip(&columns)
            .map(|(column, name)| {
                column[r].ok_or_else(|| {
                    error(
                        Some(line),
                        format!(
                            "column `{name}` is null; every row needs a number in every column"
                        ),
                    )
                })
            })
            .collect::<Result<Vec<f64>, _>>()?;
        rows.push((line, values));
    }
    Ok((columns, rows))
}

fn check_columns(path: &Path, columns: &[String]) -> Result<(), DemonstrationError> {
    let mut sorted: Vec<&str> = columns.iter().map(String::as_str).collect();
    sorted.sort_unstable();
    let ok = sorted == ["x", "y", "z"] || sorted == ["time_s", "x", "y", "z"];
    if ok {
        return Ok(());
    }
    Err(DemonstrationError {
        file: path.to_path_buf(),
        line: Some(1),
        reason: format!("the header has the columns {columns:?}; {COLUMN_HELP}"),
    })
}

fn from_columns(
    path: &Path,
    columns: &[String],
    data: Vec<(usize, Vec<f64>)>,
) -> Result<Demonstration, DemonstrationError> {
    let error = |line: usize, reason: String| DemonstrationError {
        file: path.to_path_buf(),
        line: Some(line),
        reason,
    };
    if data.is_empty() {
        return Err(error(
            1,
            "the header is followed by no data rows; give one row per sample".into(),
        ));
    }
    let index = |name: &str| columns.iter().position(|c| c == name);
    let coordinates: [usize; DIMENSIONS] =
        std::array::from_fn(|i| index(COORDINATE_NAMES[i]).unwrap_or(i));
    let time = index(TIME_S);
    let mut rows = Vec::with_capacity(data.len());
    let mut times = Vec::new();
    for (line, values) in &data {
        if let Some((name, v)) = columns.iter().zip(values).find(|(_, v)| !v.is_finite()) {
            return Err(error(
                *line,
                format!(
                    "column `{name}` is {v}; every value must be a finite number (fill or cut the gap in the recording)"
                ),
            ));
        }
        if let Some((name, v)) = columns
            .iter()
            .zip(values)
            .find(|(name, v)| name.as_str() != TIME_S && v.abs() > MAX_RECORDED_CM)
        {
            return Err(error(
                *line,
                format!(
                    "column `{name}` is {v:e} cm, beyond ±{MAX_RECORDED_CM:e} cm (10 km); coordinates are in cm: check the units or fix the row"
                ),
            ));
        }
        if let Some(t) = time {
            let stamp = values[t];
            let previous = times.last().copied().unwrap_or(f64::NEG_INFINITY);
            if stamp <= previous {
                return Err(error(
                    *line,
                    format!(
                        "time_s {stamp} does not increase (the row before has {previous}); sort the rows by time and drop repeated stamps"
                    ),
                ));
            }
            times.push(stamp);
        }
        rows.push(coordinates.map(|i| values[i]));
    }
    let last_line = data.last().map_or(1, |(l, _)| *l);
    if let (Some(&t0), Some(&last)) = (times.first(), times.last())
        && resampled_len(t0, last).is_none()
    {
        return Err(error(
            last_line,
            format!(
                "time_s spans {:e} s from the first row (line {}) to this one: more than {MAX_RESAMPLED_ROWS} samples of 5 ms (83 min), the longest a recording may resample to; time_s is in seconds (divide milliseconds by 1e3, microseconds by 1e6)",
                last - t0,
                data.first().map_or(2, |(l, _)| *l)
            ),
        ));
    }
    let resampled = time.is_some();
    if resampled {
        rows = resample(&times, &rows);
    }
    Ok(Demonstration {
        file: path.to_path_buf(),
        rows,
        resampled,
        last_line,
    })
}
