//! `idmp export`: a finished run folder's tables as CSV or Arrow IPC
//! files, with their units in `units.csv`, into a folder of their own.

use std::path::{Path, PathBuf};

use anyhow::Result;

use idmp::tables::export::{ExportFormat, UNITS_FILE, export_table, unit_rows, write_units};

use super::BadFlag;

/// Exports every table of the run folder `run_dir` (its tables verified
/// against run.json first) into `out` as `format`: `<table>.<ext>` and
/// `units.csv`. Files of those names already in `out` are replaced only
/// with `force`; nothing else there is touched, and nothing in `run_dir`.
pub fn run(run_dir: &Path, format: ExportFormat, out: Option<&Path>, force: bool) -> Result<()> {
    if !run_dir.is_dir() {
        return Err(BadFlag(format!(
            "{} is not a folder; give a run folder (the --out of `idmp run`)",
            run_dir.display()
        ))
        .into());
    }
    // A link the user names is followed, once (as compare, plot and merge
    // do); the default --out is beside the folder it names.
    let named = run_dir;
    let run_dir = &std::fs::canonicalize(run_dir)?;
    let files = idmp::run_folder::verify_outputs_but(run_dir, idmp::plots::is_figure_file)
        .map_err(|incomplete| {
            BadFlag(format!(
                "{} is not a complete run folder ({}); finish it first (idmp run MANIFEST --out DIR --resume), then export",
                run_dir.display(),
                incomplete.reason
            ))
        })?;
    let out = match out {
        Some(out) => out.to_path_buf(),
        None => sibling(named, format),
    };
    let run_abs = std::fs::canonicalize(run_dir)?;
    if absolute(&out)?.starts_with(&run_abs) {
        return Err(BadFlag(format!(
            "--out {}: inside the run folder {}, which holds only idmp's own files; give a folder outside it (default: {})",
            out.display(),
            run_dir.display(),
            sibling(run_dir, format).display()
        ))
        .into());
    }
    let mut tables: Vec<PathBuf> = files
        .into_iter()
        .filter(|f| f.parent() == Some(run_dir) || f.parent() == Some(&run_abs))
        .filter(|f| f.extension().is_some_and(|e| e == "parquet"))
        .collect();
    tables.sort();
    let names: Vec<String> = tables
        .iter()
        .filter_map(|t| t.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    if !force {
        let existing: Vec<String> = names
            .iter()
            .map(|n| format!("{n}.{}", format.extension()))
            .chain([UNITS_FILE.to_string()])
            .filter(|n| std::fs::symlink_metadata(out.join(n)).is_ok())
            .collect();
        if !existing.is_empty() {
            return Err(BadFlag(format!(
                "--out {}: already holds {}; pass --force to replace them, or give another --out",
                out.display(),
                existing.join(", ")
            ))
            .into());
        }
    }
    std::fs::create_dir_all(&out)
        .map_err(|e| BadFlag(format!("--out {}: cannot create it: {e}", out.display())))?;
    let mut units = Vec::new();
    let mut written = Vec::new();
    for (table, name) in tables.iter().zip(&names) {
        let mut frame = idmp::tables::read_parquet(table)?;
        let metadata = idmp::tables::read_parquet_metadata(table)?;
        units.extend(unit_rows(name, &frame, &metadata));
        written.push(export_table(&mut frame, name, format, &out)?);
    }
    written.push(write_units(&out, &units)?);
    say!(
        "wrote {} files to {} ({} tables as {}, units in {UNITS_FILE})",
        written.len(),
        out.display(),
        names.len(),
        format.name()
    );
    Ok(())
}

/// The default output folder: `<run folder>-<format>` beside it.
fn sibling(run_dir: &Path, format: ExportFormat) -> PathBuf {
    let mut name = run_dir
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_else(|| "run".into());
    name.push(format!("-{}", format.name()));
    run_dir.with_file_name(name)
}

/// `path` made absolute through its nearest existing ancestor.
fn absolute(path: &Path) -> Result<PathBuf> {
    let path = std::path::absolute(path)?;
    let mut existing = path.as_path();
    let mut rest = Vec::new();
    while !existing.exists() {
        match (existing.parent(), existing.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                existing = parent;
            }
            _ => break,
        }
    }
    let mut resolved = std::fs::canonicalize(existing).unwrap_or_else(|_| existing.to_path_buf());
    for name in rest.into_iter().rev() {
        resolved.push(name);
    }
    Ok(resolved)
}
