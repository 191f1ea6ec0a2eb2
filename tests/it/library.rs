//! The engine as a library: a sweep run without a folder gives the rows a
//! run folder holds; the cancel token stops a sweep; the observer hears of
//! it; library code prints nothing.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use idmp::sweep::{Cancel, SweepError, SweepEvents, SweepOptions, load_plan, run_sweep_to};
use idmp::tables::{MemorySink, Table, read_parquet};
use idmp::{Study, Tables};

use super::common::{repo, sweep_into};

/// A small fig3d: 2 cells × `replicates`.
fn small_plan(dir: &std::path::Path, replicates: u64) -> idmp::sweep::Plan {
    let mut m = super::common::shipped("fig3d");
    m["sweep"]["replicates"] = replicates.into();
    m["sweep"]["grid"][0]["values"] = serde_json::json!([0.1, 0.4]);
    let path = dir.join("small.json");
    std::fs::write(&path, m.to_string()).unwrap();
    load_plan(&path).unwrap()
}

#[test]
fn a_sweep_in_memory_has_the_rows_of_its_run_folder() {
    let dir = tempfile::tempdir().unwrap();
    let plan = small_plan(dir.path(), 6);
    let options = SweepOptions {
        chunk_size: 4,
        ..SweepOptions::default()
    };
    let out = sweep_into(&plan, &dir.path().join("run"), &options);
    let mut sink = MemorySink::new();
    let tables = run_sweep_to(&plan, &mut sink, &options).unwrap();
    assert_eq!(tables.sessions, plan.sessions());
    for table in [
        Table::Sessions,
        Table::Trials,
        Table::Summary,
        Table::Survival,
        Table::Obstacles,
    ] {
        let file = read_parquet(&out.join(format!("{}.parquet", table.name()))).unwrap();
        let memory = sink.table(table).expect("written");
        assert!(
            memory.equals_missing(&file),
            "{} differs:\n{memory}\n{file}",
            table.name()
        );
    }
}

#[test]
fn a_study_runs_in_memory_as_a_single_experiment_too() {
    let study = Study::load(repo("experiments/fig2.json")).unwrap();
    let tables: Tables = study.run_in_memory(&SweepOptions::default()).unwrap();
    let sessions = tables.get(Table::Sessions).unwrap();
    assert_eq!(sessions.height(), idmp::sim::AGENTS);
    assert!(tables.get(Table::Trials).unwrap().height() > 0);
    assert!(tables.get(Table::Summary).is_none());
}

#[derive(Default)]
struct Counting {
    sessions: AtomicU64,
    waves: AtomicU64,
    messages: std::sync::Mutex<Vec<String>>,
    cancel_after: Option<(u64, Cancel)>,
}

impl SweepEvents for Counting {
    fn wave_started(&self, _sessions: u64, _round: bool) {
        self.waves.fetch_add(1, Ordering::SeqCst);
    }
    fn session_finished(&self, _outcome: &idmp::sim::SessionOutcome) {
        let done = self.sessions.fetch_add(1, Ordering::SeqCst) + 1;
        if let Some((after, cancel)) = &self.cancel_after
            && done >= *after
        {
            cancel.cancel();
        }
    }
    fn message(&self, text: &str) {
        self.messages.lock().unwrap().push(text.to_string());
    }
}

#[test]
fn the_observer_hears_every_session_and_the_token_stops_the_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let plan = small_plan(dir.path(), 20);
    let events = Arc::new(Counting::default());
    let options = SweepOptions {
        chunk_size: 5,
        events: events.clone(),
        ..SweepOptions::default()
    };
    sweep_into(&plan, &dir.path().join("all"), &options);
    assert_eq!(events.sessions.load(Ordering::SeqCst), plan.sessions());
    assert_eq!(events.waves.load(Ordering::SeqCst), 1);
    // Cancelled after the first chunk: it stops, committed chunks kept,
    // and a later sweep in the same process with a new token is not
    // stopped (no process-global flag).
    let cancel = Cancel::new();
    let stopping = Arc::new(Counting {
        cancel_after: Some((5, cancel.clone())),
        ..Counting::default()
    });
    let options = SweepOptions {
        chunk_size: 5,
        threads: Some(1),
        cancel,
        events: stopping.clone(),
        ..SweepOptions::default()
    };
    let out = dir.path().join("stopped");
    match idmp::sweep::run_sweep(&plan, &out, &options) {
        Err(SweepError::Interrupted { committed, .. }) => {
            assert!(committed >= 5 && committed < plan.sessions(), "{committed}")
        }
        other => panic!("expected Interrupted, got {other:?}"),
    }
    let resumed = SweepOptions {
        chunk_size: 5,
        resume: true,
        ..SweepOptions::default()
    };
    sweep_into(&plan, &out, &resumed);
    super::common::assert_same_tables(&out, &dir.path().join("all"));
}

/// A sink that notes, at each append, how many sessions the sweep had
/// finished by then.
struct Watching {
    inner: MemorySink,
    events: Arc<Counting>,
    appends: Vec<(Table, u64)>,
}

impl idmp::tables::TableSink for Watching {
    fn begin(
        &mut self,
        table: Table,
        metadata: &idmp::tables::Metadata,
    ) -> Result<(), idmp::tables::TableError> {
        self.inner.begin(table, metadata)
    }
    fn append(
        &mut self,
        table: Table,
        rows: &mut polars::prelude::DataFrame,
    ) -> Result<(), idmp::tables::TableError> {
        self.appends
            .push((table, self.events.sessions.load(Ordering::SeqCst)));
        self.inner.append(table, rows)
    }
    fn close(&mut self, table: Table) -> Result<(), idmp::tables::TableError> {
        self.inner.close(table)
    }
    fn write_part(
        &mut self,
        table: Table,
        chunk: u64,
        frame: &mut polars::prelude::DataFrame,
        metadata: &idmp::tables::Metadata,
    ) -> Result<Option<idmp::folder::Checksum>, idmp::tables::TableError> {
        self.inner.write_part(table, chunk, frame, metadata)
    }
}

#[test]
fn regression_a_fixed_sweeps_tables_are_written_while_it_runs() {
    // 0.3.0 appended the first row only after the last session: the
    // writer waited for the whole simulation. Now each chunk is appended
    // as it finishes. When the writer appends chunk k, the simulation can
    // have finished at most k + 1 (waiting in the channel) and k + 2
    // (finished, waiting to hand it over): three chunks in all.
    let dir = tempfile::tempdir().unwrap();
    let plan = small_plan(dir.path(), 20);
    let chunk = 5;
    let events = Arc::new(Counting::default());
    let options = SweepOptions {
        chunk_size: chunk,
        threads: Some(1),
        events: events.clone(),
        ..SweepOptions::default()
    };
    let mut sink = Watching {
        inner: MemorySink::new(),
        events: events.clone(),
        appends: Vec::new(),
    };
    run_sweep_to(&plan, &mut sink, &options).unwrap();
    for table in [Table::Sessions, Table::Trials] {
        let seen: Vec<u64> = sink
            .appends
            .iter()
            .filter(|(t, _)| *t == table)
            .map(|(_, finished)| *finished)
            .collect();
        assert_eq!(
            seen.len() as u64,
            plan.sessions() / chunk as u64,
            "{table:?}: {seen:?}"
        );
        assert!(
            seen[0] <= 3 * chunk as u64 && seen[0] < plan.sessions(),
            "{table:?}: the first rows were appended after {} of {} sessions",
            seen[0],
            plan.sessions()
        );
    }
    // The rows are those of a run folder.
    let out = sweep_into(&plan, &dir.path().join("run"), &options);
    for table in [Table::Sessions, Table::Trials, Table::Summary] {
        let file = read_parquet(&out.join(format!("{}.parquet", table.name()))).unwrap();
        assert!(
            sink.inner.table(table).unwrap().equals_missing(&file),
            "{table:?}"
        );
    }
}

#[test]
fn the_measured_fma_peak_is_above_what_the_kernel_reaches() {
    // The kernel's arithmetic is multiplies, adds and fused multiply-adds
    // on the same registers: it cannot run faster than the core's FMA
    // peak. (A first version kept the chains on the stack and measured
    // 3.4 GFLOP/s, below the kernel's 4.7.)
    use idmp::bench::{flops_per_sample, measured_fma_gflops, ns_per_sample};
    let Some(peak) = measured_fma_gflops(3) else {
        return; // No hardware FMA: nothing to measure.
    };
    let experiment = idmp::manifest::load_experiment(&repo("experiments/fig3.json")).unwrap();
    let width = idmp::runner::LaneWidth::detect();
    let achieved = flops_per_sample(experiment.scenario.obstacles.len()) as f64
        / ns_per_sample(&experiment, width, 1);
    assert!(
        peak.is_finite() && peak > achieved,
        "measured peak {peak:.2} GFLOP/s, kernel {achieved:.2} GFLOP/s"
    );
}
