//! One session of a sweep re-run on its own (`idmp run SWEEP --session N`):
//! the session's spec from the plan (grid cell, random draws, session
//! shift) and its per-trial jitter (master seed, stream N), run on one lane
//! with traces, written as a single-run folder whose `sessions.parquet` and
//! `trials.parquet` rows equal the sweep's rows of that session.

use std::path::Path;

use super::frames::{chunk_frames, sweep_metadata};
use super::plan::{Plan, SessionSpec};
use super::run_specs::PlannedSessions;
use crate::run::{RunError, RunFolder, RunSummary, write_run_folder};
use crate::run_folder::{Provenance, RunKind, prepare_out_dir, resolve_out, write_intent};
use crate::runner::Runner;
use crate::sim::SessionOutcome;
use crate::tables::{TableError, TraceRecorder};

/// Session `index` of `plan`, run alone with every sample recorded: the
/// spec [`Plan::session`] gives the sweep and the same shift source (per-
/// trial jitter from the master seed on stream `index`, plus the session
/// shift), on the one session loop, so its outcome equals the sweep's.
/// Pure in (plan, index).
pub fn simulate_session(
    plan: &Plan,
    index: u64,
) -> Result<(SessionSpec, SessionOutcome, TraceRecorder), RunError> {
    if index >= plan.sessions() {
        return Err(RunError::NoSession {
            index,
            sessions: plan.sessions(),
        });
    }
    let spec = plan.session(index)?;
    let mut traces = TraceRecorder::default();
    let outcome = Runner::single()
        .run_observed(
            &PlannedSessions {
                specs: std::slice::from_ref(&spec),
                master_seed: plan.seed,
            },
            &mut traces,
        )
        .pop()
        .expect("one session");
    Ok((spec, outcome, traces))
}

/// Re-runs session `index` of `plan` into `out_dir` as a single-run folder
/// (tables, traces, obstacles, `manifest.json` = the sweep manifest,
/// `run.json` recording the session, and every single-run plot). Its
/// `sessions.parquet` and `trials.parquet` are the sweep's rows of that
/// session, swept columns included; the tables' metadata is the sweep's
/// plus `idmp.session`. Refuses a folder holding results unless `force`.
pub fn rerun_session(
    plan: &Plan,
    index: u64,
    out_dir: &Path,
    force: bool,
) -> Result<RunSummary, RunError> {
    if index >= plan.sessions() {
        return Err(RunError::NoSession {
            index,
            sessions: plan.sessions(),
        });
    }
    let out_dir = &resolve_out(out_dir)?;
    let _lock = prepare_out_dir(out_dir, force, RunKind::Single)?;
    let provenance = Provenance::of_session(&plan.manifest_text, index)
        .recording(plan.inputs.records(), RunKind::Single);
    let metadata = sweep_metadata(plan, &provenance);
    let name = format!("{}-session-{index}", plan.name);
    write_intent(out_dir, &plan.file, &plan.manifest_text, &name, &provenance)?;
    let (spec, outcome, traces) = simulate_session(plan, index)?;
    let results = [(spec, outcome)];
    let (sessions, trials) = chunk_frames(plan, &results).map_err(|source| TableError::Polars {
        path: out_dir.join("sessions.parquet").display().to_string(),
        source,
    })?;
    let [(spec, outcome)] = results;
    let files = write_run_folder(
        out_dir,
        RunFolder {
            experiment: &spec.experiment,
            name: &name,
            sessions,
            trials,
            traces: Some(&traces),
            manifest_file: &plan.file,
            manifest_text: &plan.manifest_text,
            provenance: &provenance,
            metadata: &metadata,
        },
    )?;
    Ok(RunSummary {
        outcome,
        out_dir: out_dir.to_path_buf(),
        files,
    })
}
