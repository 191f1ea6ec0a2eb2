//! `idmp compare`: are two complete run folders' tables identical?

use std::path::Path;

use anyhow::Result;
use polars::prelude::*;

use super::{BadFlag, Different};

/// Refuses `dir` unless it is a complete run folder whose outputs match
/// their checksums in `run.json`.
fn complete(dir: &Path) -> Result<(std::path::PathBuf, Vec<String>)> {
    if !dir.is_dir() {
        return Err(BadFlag(format!(
            "{} is not a folder; give two run folders (the --out of `idmp run` or `idmp merge`)",
            dir.display()
        ))
        .into());
    }
    // A link the user names is followed, once (as plot and merge do).
    let dir = &std::fs::canonicalize(dir)?;
    if let Ok(Some(plan)) = idmp::sweep::read_folder_plan(dir)
        && let Some(shard) = plan.shard
    {
        return Err(BadFlag(format!(
            "{} holds shard {}/{} of a sweep, not a complete run; merge the shards first (idmp merge --out DIR SHARD_DIR...) and compare the merged folder",
            dir.display(),
            shard.index,
            shard.count
        ))
        .into());
    }
    let files = idmp::run_folder::verify_outputs(dir).map_err(|e| {
        BadFlag(format!(
            "{} is not a complete, verified run folder: {}; {}",
            dir.display(),
            e.reason,
            if e.recorded {
                "rebuild it (a sweep: idmp run MANIFEST --out DIR --resume; a single run or a merge: rerun it with --force), then compare"
            } else {
                "give the --out of a finished `idmp run` or `idmp merge` (finish an interrupted sweep with --resume first)"
            }
        ))
    })?;
    let tables: Vec<String> = files
        .iter()
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
        .filter(|n| n.ends_with(".parquet"))
        .collect();
    for table in &tables {
        idmp::tables::check_parquet_types(&dir.join(table))?;
    }
    Ok((dir.clone(), tables))
}

/// A value for a message, floats with every digit they hold (the shortest
/// text that reads back as the same number), so two values that differ
/// never print alike.
fn exact(value: Option<AnyValue<'_>>) -> String {
    match value {
        Some(AnyValue::Float64(v)) => format!("{v:?}"),
        Some(AnyValue::Float32(v)) => format!("{v:?}"),
        Some(AnyValue::Null) => "null".into(),
        Some(other) => other.to_string(),
        None => String::new(),
    }
}

/// Where `a` and `b` first differ: a column, then a row.
fn first_difference(a: &DataFrame, b: &DataFrame) -> Option<String> {
    if a.height() != b.height() {
        return Some(format!("{} rows vs {} rows", a.height(), b.height()));
    }
    for column in a.columns() {
        let name = column.name();
        let Ok(other) = b.column(name) else {
            return Some(format!("column `{name}` is only in the first"));
        };
        if column.equals_missing(other) {
            continue;
        }
        let row = (0..a.height()).find(|&r| {
            column.get(r).ok().map(|v| v.into_static())
                != other.get(r).ok().map(|v| v.into_static())
        });
        return Some(match row {
            Some(r) => format!(
                "column `{name}` first differs at row {r}: {} vs {}",
                exact(column.get(r).ok()),
                exact(other.get(r).ok())
            ),
            None => format!(
                "column `{name}` differs (types {} vs {})",
                column.dtype(),
                other.dtype()
            ),
        });
    }
    b.columns()
        .iter()
        .find(|c| a.column(c.name()).is_err())
        .map(|c| format!("column `{}` is only in the second", c.name()))
}

/// Compares the tables of complete run folders `a` and `b`.
pub fn run(a: &Path, b: &Path) -> Result<()> {
    let ((a_dir, tables_a), (b_dir, tables_b)) = (complete(a)?, complete(b)?);
    let mut differences = Vec::new();
    let mut tables: Vec<&String> = tables_a.iter().chain(&tables_b).collect();
    tables.sort();
    tables.dedup();
    for table in tables {
        if !tables_a.contains(table) || !tables_b.contains(table) {
            differences.push(format!(
                "{table} is only in {}",
                if tables_a.contains(table) { a } else { b }.display()
            ));
            continue;
        }
        let fa = idmp::tables::read_parquet(&a_dir.join(table))?;
        let fb = idmp::tables::read_parquet(&b_dir.join(table))?;
        match first_difference(&fa, &fb) {
            None => println!("{table}: identical ({} rows)", fa.height()),
            Some(what) => differences.push(format!("{table}: {what}")),
        }
    }
    if differences.is_empty() {
        Ok(())
    } else {
        Err(Different(format!(
            "{} and {} differ: {}",
            a.display(),
            b.display(),
            differences.join("; ")
        ))
        .into())
    }
}
