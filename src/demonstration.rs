//! Recorded paths (demonstrations) read from CSV or parquet: columns `x`,
//! `y`, `z` in cm, one row per 5 ms sample, or with a `time_s` column
//! resampled by linear interpolation onto t_0 + n·0.005 s (docs/model.md,
//! "Weights from a demonstration"). Every refusal names the file, the line
//! (1-based, the header is line 1) and what to do.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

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
    /// Refuses a demonstration with fewer than `needed` rows (T + 2).
    pub fn require_rows(&self, needed: usize) -> Result<(), DemonstrationError> {
        if self.rows.len() >= needed {
            return Ok(());
        }
        Err(DemonstrationError {
            file: self.file.clone(),
            line: Some(self.last_line),
            reason: format!(
                "the recording ends here with {} samples of 5 ms{}, fewer than T + 2 = {needed}; record a longer movement (at least {:.3} s) or lower parameters.ramp_samples",
                self.rows.len(),
                if self.resampled {
                    " after resampling time_s"
                } else {
                    ""
                },
                (needed - 1) as f64 * SAMPLE_SECONDS
            ),
        })
    }
}

const COLUMN_HELP: &str = "a demonstration needs exactly the columns x, y, z (cm) and optionally time_s (seconds), any order";

/// Linear interpolation of `(times, rows)` onto t_0 + n·0.005 s, n = 0, 1, …,
/// up to the last grid point ≤ the last stamp. `times` must be strictly
/// increasing and as long as `rows`.
pub fn resample(times: &[f64], rows: &[Vector3]) -> Vec<Vector3> {
    let Some((&t0, &last)) = times.first().zip(times.last()) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut k = 0;
    for n in 0.. {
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

/// Reads `path` (`.parquet` by extension, anything else as CSV).
pub fn read_demonstration(path: &Path) -> Result<Demonstration, DemonstrationError> {
    let error = |line: Option<usize>, reason: String| DemonstrationError {
        file: path.to_path_buf(),
        line,
        reason,
    };
    let metadata = std::fs::metadata(path).map_err(|e| {
        error(
            None,
            format!("cannot read the demonstration: {e}; check the path (a manifest's `demonstration.file` is relative to the manifest's folder)"),
        )
    })?;
    if metadata.len() == 0 {
        return Err(error(
            Some(1),
            format!("the file is empty; {COLUMN_HELP}, then one row per sample"),
        ));
    }
    let is_parquet = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("parquet"));
    let (columns, values) = if is_parquet {
        read_parquet_columns(path)?
    } else {
        read_csv_columns(path)?
    };
    from_columns(path, &columns, values)
}

/// Process-wide cache of [`read_demonstration`] keyed by path, so a sweep
/// that validates its manifest once per cell or session reads each file once.
pub fn read_demonstration_cached(path: &Path) -> Result<Arc<Demonstration>, DemonstrationError> {
    type Cache = Mutex<HashMap<PathBuf, Result<Arc<Demonstration>, DemonstrationError>>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    if let Some(hit) = cache.lock().ok().and_then(|c| c.get(path).cloned()) {
        return hit;
    }
    let result = read_demonstration(path).map(Arc::new);
    if let Ok(mut c) = cache.lock() {
        c.insert(path.to_path_buf(), result.clone());
    }
    result
}

/// Column names and, per data row, (line, values in column order).
type Columns = (Vec<String>, Vec<(usize, Vec<f64>)>);

fn read_csv_columns(path: &Path) -> Result<Columns, DemonstrationError> {
    let error = |line: Option<usize>, reason: String| DemonstrationError {
        file: path.to_path_buf(),
        line,
        reason,
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| error(None, format!("cannot read the demonstration: {e}")))?;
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
        let values = record
            .iter()
            .zip(&columns)
            .map(|(text, name)| {
                text.parse::<f64>().map_err(|_| {
                    error(
                        Some(line),
                        format!("column `{name}`: {text:?} is not a number; write plain decimal numbers (cm, seconds)"),
                    )
                })
            })
            .collect::<Result<Vec<f64>, _>>()?;
        rows.push((line, values));
    }
    Ok((columns, rows))
}

fn read_parquet_columns(path: &Path) -> Result<Columns, DemonstrationError> {
    let error = |line: Option<usize>, reason: String| DemonstrationError {
        file: path.to_path_buf(),
        line,
        reason,
    };
    let frame: DataFrame = crate::tables::read_user_parquet(path)
        .map_err(|e| error(None, format!("cannot read the parquet file: {e}")))?;
    let columns: Vec<String> = frame
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    check_columns(path, &columns)?;
    let mut data = Vec::new();
    for name in &columns {
        let column = frame
            .column(name)
            .and_then(|c| c.cast(&DataType::Float64))
            .map_err(|e| {
                error(
                    Some(1),
                    format!("column `{name}` is not numeric ({e}); store numbers"),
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
