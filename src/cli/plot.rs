//! `idmp plot`: redraw a run folder's plots from its tables.

use std::path::Path;

use anyhow::Result;

use super::BadFlag;

/// Redraws every plot of `run_dir` (locked while it does), and updates the
/// checksums `run.json` records for them if it records outputs.
pub fn run(run_dir: &Path) -> Result<()> {
    if !run_dir.is_dir() {
        return Err(BadFlag(format!(
            "{} is not a folder; give a run folder (the --out of `idmp run`)",
            run_dir.display()
        ))
        .into());
    }
    let run_dir = &std::fs::canonicalize(run_dir)?;
    let _lock = idmp::folder::FolderLock::acquire(run_dir).map_err(idmp::run::RunError::from)?;
    // A folder that records its outputs gets the new plots' checksums.
    let recorded = idmp::run::verify_outputs(run_dir).map_or_else(|e| e.recorded, |_| true);
    let title = run_dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let files = idmp::plots::plot_run(run_dir, &title)?;
    if recorded {
        idmp::run::refresh_outputs(run_dir, &files)?;
    }
    for file in &files {
        println!("wrote {}", file.display());
    }
    Ok(())
}
