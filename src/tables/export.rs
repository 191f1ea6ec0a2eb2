//! A run folder's tables in other formats (`idmp export`): CSV for
//! spreadsheets and R, Arrow IPC (Feather v2) for Arrow-based tools. The
//! values are those of the parquet tables (CSV floats in their shortest
//! exact form, so they read back equal); the units, which parquet keeps
//! in its metadata, go to a `units.csv` beside them.

use std::path::{Path, PathBuf};

use polars::prelude::{CsvWriter, DataFrame, IpcWriter, SerWriter};

use super::{TableError, UNITS_KEY, polars_io_error};

/// An export format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    /// Comma-separated text with a header row; null is an empty field.
    Csv,
    /// Arrow IPC file (Feather v2).
    Arrow,
}

impl ExportFormat {
    /// Every format.
    pub const ALL: [Self; 2] = [Self::Csv, Self::Arrow];

    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Csv => "csv",
            Self::Arrow => "arrow",
        }
    }

    /// The file extension of a table in this format.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Csv => "csv",
            Self::Arrow => "arrow",
        }
    }

    /// The format named `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }
}

/// The file name units are written to, beside the exported tables.
pub const UNITS_FILE: &str = "units.csv";

/// Writes `frame` (the table `name`, e.g. `sessions`) into `dir` as
/// `<name>.<extension>`, atomically; returns the file.
pub fn export_table(
    frame: &mut DataFrame,
    name: &str,
    format: ExportFormat,
    dir: &Path,
) -> Result<PathBuf, TableError> {
    let path = dir.join(format!("{name}.{}", format.extension()));
    crate::folder::write_atomic(&path, |writer| {
        match format {
            ExportFormat::Csv => CsvWriter::new(writer).include_header(true).finish(frame),
            ExportFormat::Arrow => IpcWriter::new(writer).finish(frame),
        }
        .map_err(polars_io_error)
    })
    .map_err(|source| TableError::Io {
        path: path.display().to_string(),
        source,
    })?;
    Ok(path)
}

/// The rows of `units.csv` for table `name` from its parquet metadata
/// ([`UNITS_KEY`]): (table, column, unit), in the table's column order.
pub fn unit_rows(name: &str, frame: &DataFrame, metadata: &[(String, String)]) -> Vec<[String; 3]> {
    let units: serde_json::Map<String, serde_json::Value> = metadata
        .iter()
        .find(|(key, _)| key == UNITS_KEY)
        .and_then(|(_, value)| serde_json::from_str(value).ok())
        .unwrap_or_default();
    frame
        .get_column_names()
        .into_iter()
        .map(|column| {
            let unit = units
                .get(column.as_str())
                .and_then(|u| u.as_str())
                .unwrap_or("");
            [name.to_string(), column.to_string(), unit.to_string()]
        })
        .collect()
}

/// Writes `units.csv` (table, column, unit) into `dir`.
pub fn write_units(dir: &Path, rows: &[[String; 3]]) -> Result<PathBuf, TableError> {
    let quote = |field: &str| {
        if field.contains([',', '"', '\n']) {
            format!("\"{}\"", field.replace('"', "\"\""))
        } else {
            field.to_string()
        }
    };
    let mut text = String::from("table,column,unit\n");
    for row in rows {
        text.push_str(&row.iter().map(|f| quote(f)).collect::<Vec<_>>().join(","));
        text.push('\n');
    }
    let path = dir.join(UNITS_FILE);
    crate::folder::write_bytes_atomic(&path, text.as_bytes()).map_err(|source| TableError::Io {
        path: path.display().to_string(),
        source,
    })?;
    Ok(path)
}
