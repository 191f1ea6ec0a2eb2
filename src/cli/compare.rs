//! `idmp compare`: are two run folders' tables identical?

use std::path::Path;

use anyhow::Result;

use super::Different;

/// Compares the tables of run folders `a` and `b`.
pub fn run(a: &Path, b: &Path) -> Result<()> {
    let mut differences = Vec::new();
    for table in ["sessions.parquet", "trials.parquet", "summary.parquet"] {
        let (pa, pb) = (a.join(table), b.join(table));
        if !pa.exists() && !pb.exists() {
            continue;
        }
        let fa = idmp::tables::read_parquet(&pa)?;
        let fb = idmp::tables::read_parquet(&pb)?;
        if fa.equals_missing(&fb) {
            println!("{table}: identical ({} rows)", fa.height());
        } else {
            differences.push(format!(
                "{table}: {} rows vs {} rows, values differ",
                fa.height(),
                fb.height()
            ));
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
