//! `idmp plot`: redraw a run folder's plots from its tables.

use std::path::Path;

use anyhow::Result;

/// Redraws every plot of `run_dir`.
pub fn run(run_dir: &Path) -> Result<()> {
    let title = run_dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    for file in idmp::plots::plot_run(run_dir, &title)? {
        println!("wrote {}", file.display());
    }
    Ok(())
}
