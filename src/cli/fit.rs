//! `idmp fit`: weights from a demonstration (docs/model.md, "Weights from a
//! demonstration"), printed and written as tables and a plot.

use std::path::Path;

use anyhow::Result;

use idmp::demonstration::Demonstration;
use idmp::run_folder::{FolderError, Provenance, RunKind};
use idmp::sim::fit::{fit_demonstration, lone_path};
use idmp::sim::{COORDINATE_NAMES, Kernels, Parameters};
use idmp::tables::{ParquetSink, TableSink, write_fit_tables};

use super::BadFlag;

/// What `idmp fit` fits: the recording, the parameters (T), start and
/// goal (default its first and last rows), the kernels and λ.
pub struct FitJob<'a> {
    /// The recording.
    pub demonstration: &'a Demonstration,
    /// Parameters of the fit (T of Eq. 3 from `--ramp-samples`).
    pub parameters: &'a Parameters,
    /// Start s, cm.
    pub start: Option<[f64; 3]>,
    /// Goal g, cm.
    pub goal: Option<[f64; 3]>,
    /// Kernels of Eq. (6).
    pub kernels: &'a Kernels,
    /// Ridge λ.
    pub lambda: f64,
}

/// Fits the job's demonstration from its start to its goal, prints the
/// weights and the fit error, and writes `weights.parquet`,
/// `fits.parquet`, `fit.*`, a copy of the recording (`inputs/`) and
/// `run.json` (what it wrote, with checksums) into `out`, by the rules of
/// every run folder: locked, foreign files refused without `force`, an
/// earlier run replaced only with it, every file atomic.
pub fn run(job: &FitJob<'_>, inputs: &idmp::inputs::Inputs, out: &Path, force: bool) -> Result<()> {
    let FitJob {
        demonstration,
        parameters,
        kernels,
        lambda,
        ..
    } = *job;
    let rows = &demonstration.rows;
    let start = job.start.unwrap_or(rows[0]);
    let goal = job.goal.unwrap_or(rows[rows.len() - 1]);
    let fit = fit_demonstration(parameters, kernels, rows, start, goal, lambda)
        .map_err(|e| BadFlag(format!("{}: {e}", demonstration.file.display())))?;
    say!(
        "{}: {} samples of 5 ms{}, {} kernels (width {}), lambda {lambda}",
        demonstration.file.display(),
        rows.len(),
        if demonstration.resampled {
            " (resampled from time_s)"
        } else {
            ""
        },
        kernels.len(),
        kernels.widths.first().copied().unwrap_or(0.0),
    );
    say!(
        "start {start:?} cm, goal {goal:?} cm, T = {} samples",
        parameters.ramp_samples
    );
    for (name, c) in COORDINATE_NAMES.iter().zip(&fit.coordinates) {
        let weights: Vec<String> = c.weights.iter().map(|w| format!("{w:.6}")).collect();
        say!(
            "{name}: rms {:.4} cm, max {:.4} cm over {} samples; weights [{}]",
            c.rms,
            c.max,
            c.samples,
            weights.join(", ")
        );
    }
    let out = &idmp::run_folder::resolve_out(out)?;
    let _lock = idmp::run_folder::prepare_out_dir(out, force, RunKind::Fit)?;
    let description = serde_json::json!({
        "fit": demonstration.file.display().to_string(),
        "kernels": kernels.len(),
        "width": kernels.widths.first(),
        "lambda": lambda,
        "ramp_samples": parameters.ramp_samples,
        "start": start,
        "goal": goal,
    })
    .to_string();
    let provenance = Provenance::new(&description).recording(inputs.records(), RunKind::Fit);
    let metadata = provenance.key_values();
    // The folder's name (the default `results/fit-<stem>` already says fit).
    let folder = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = if folder.starts_with("fit-") {
        folder
    } else {
        format!("fit-{folder}")
    };
    idmp::run_folder::write_intent(out, &demonstration.file, &description, &name, &provenance)?;
    let mut files = inputs
        .write_copies(out)
        .map_err(FolderError::io(out.join(idmp::run_folder::INPUTS_DIR)))?;
    let mut sink = ParquetSink::new(out);
    write_fit_tables(&mut sink, kernels, &[("P", &fit)], &metadata)?;
    files.extend(sink.files());
    let samples = fit.coordinates[0].samples;
    let lone = lone_path(parameters, kernels, start, goal, &fit.weights(), samples);
    let title = format!("idmp fit {}", demonstration.file.display());
    files.extend(idmp::plots::plot_fit(
        &out.join("fit.png"),
        &title,
        &rows[..samples],
        &lone,
    )?);
    files.push(idmp::run_folder::finish_folder(
        out,
        &files,
        &demonstration.file,
        &description,
        &name,
        &provenance,
    )?);
    say!("wrote {} files to {}", files.len(), out.display());
    Ok(())
}
