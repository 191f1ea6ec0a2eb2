//! The command line: [`args`] turns raw arguments into a validated
//! [`Task`] once; [`dispatch`] hands it to the module of its command.

pub mod args;
mod bench;
mod compare;
mod fit;
mod merge;
mod plan;
mod plot;
mod report;
mod run;
mod schema;
mod stability;

use std::path::PathBuf;

use anyhow::Result;

use idmp::manifest::Experiment;
use idmp::stability::StabilityInput;
use idmp::sweep::{Plan, SweepOptions};

use args::ManifestFile;

/// Exit code for bad input: a manifest, a flag, a folder that does not fit.
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for a run that failed (I/O, a write error, a plot).
pub const EXIT_RUN_FAILED: u8 = 3;
/// Exit code for a run stopped by Ctrl-C or SIGTERM (resumable).
pub const EXIT_INTERRUPTED: u8 = 4;
/// Exit code of `compare` when the tables differ.
pub const EXIT_DIFFERENT: u8 = 1;

/// A validated command, ready to run.
pub enum Task {
    /// `run` of a single-experiment manifest.
    Experiment {
        /// The manifest as read.
        file: ManifestFile,
        /// Its experiment.
        experiment: Box<Experiment>,
        /// Run folder.
        out: PathBuf,
        /// Overwrite a run folder that holds results.
        force: bool,
    },
    /// `run` of a sweep manifest.
    Sweep {
        /// The manifest as read.
        file: ManifestFile,
        /// Its plan.
        plan: Box<Plan>,
        /// Run folder.
        out: PathBuf,
        /// Threads, chunks, resume, shard.
        options: SweepOptions,
    },
    /// `run SWEEP --session N`: one session of a sweep on its own, with traces.
    Session {
        /// The sweep's plan.
        plan: Box<Plan>,
        /// The session.
        index: u64,
        /// Run folder.
        out: PathBuf,
        /// Overwrite a run folder that holds results.
        force: bool,
    },
    /// `merge` shard folders into `out`.
    Merge {
        /// Shard folders.
        shards: Vec<PathBuf>,
        /// Output folder.
        out: PathBuf,
        /// Overwrite it.
        force: bool,
    },
    /// `compare` two run folders.
    Compare {
        /// First folder.
        a: PathBuf,
        /// Second folder.
        b: PathBuf,
    },
    /// `plan`: print a sweep's plan and an estimate for `threads`.
    Plan {
        /// The plan.
        plan: Plan,
        /// Threads the estimate assumes.
        threads: usize,
    },
    /// `schema`.
    Schema,
    /// `bench`.
    Bench {
        /// For the per-sample figures.
        experiment: Box<Experiment>,
        /// For the throughput figures.
        plan: Plan,
        /// Repeats per measurement.
        repeats: usize,
    },
    /// `plot`: redraw a run folder's plots.
    Plot {
        /// The run folder.
        run_dir: PathBuf,
        /// Trials for signals.* (None: the default selection).
        trials: Option<idmp::plots::TrialSelection>,
        /// Leave out animation.gif.
        no_animation: bool,
    },
    /// `fit`: weights from a demonstration.
    Fit {
        /// The demonstration, read and resampled.
        demonstration: Box<idmp::demonstration::Demonstration>,
        /// Kernels of the fit.
        kernels: idmp::sim::Kernels,
        /// The recording as read and hashed (recorded in the folder).
        inputs: idmp::inputs::Inputs,
        /// Ridge λ.
        lambda: f64,
        /// Output folder.
        out: PathBuf,
        /// Replace an earlier fit in `out`.
        force: bool,
    },
    /// `stability`: Appendix A.
    Stability {
        /// α, β, k, d, a, m.
        input: StabilityInput,
    },
}

/// Runs `task` in the module of its command.
pub fn dispatch(task: Task) -> Result<()> {
    match task {
        Task::Experiment {
            file,
            experiment,
            out,
            force,
        } => run::experiment(&file, &experiment, &out, force),
        Task::Sweep {
            file,
            plan,
            out,
            options,
        } => run::sweep(&file, &plan, &out, &options),
        Task::Session {
            plan,
            index,
            out,
            force,
        } => run::session(&plan, index, &out, force),
        Task::Merge { shards, out, force } => merge::run(&shards, &out, force),
        Task::Compare { a, b } => compare::run(&a, &b),
        Task::Plan { plan, threads } => plan::run(&plan, threads),
        Task::Schema => schema::run(),
        Task::Bench {
            experiment,
            plan,
            repeats,
        } => bench::run(&experiment, &plan, repeats),
        Task::Plot {
            run_dir,
            trials,
            no_animation,
        } => plot::run(
            &run_dir,
            &idmp::plots::PlotOptions {
                trials,
                no_animation,
            },
        ),
        Task::Stability { input } => stability::run(&input),
        Task::Fit {
            demonstration,
            inputs,
            kernels,
            lambda,
            out,
            force,
        } => fit::run(&demonstration, &inputs, &kernels, lambda, &out, force),
    }
}

/// What build this is, for timings: the simulation's opt-level and
/// whether debug assertions are on (the dev profile optimises idmp fully).
pub fn build_description() -> String {
    format!(
        "opt-level {}, debug assertions {}",
        env!("IDMP_OPT_LEVEL"),
        if cfg!(debug_assertions) { "on" } else { "off" }
    )
}

/// A flag that does not fit (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadFlag(pub String);

/// A comparison that found differences (exit code 1).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Different(pub String);

/// The process exit code for `error`.
pub fn exit_code(error: &anyhow::Error) -> u8 {
    use idmp::folder::LockError;
    use idmp::run::RunError;
    if idmp::sweep::INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) {
        return EXIT_INTERRUPTED;
    }
    if error.downcast_ref::<Different>().is_some() {
        return EXIT_DIFFERENT;
    }
    if error.downcast_ref::<BadFlag>().is_some()
        || error
            .downcast_ref::<idmp::demonstration::DemonstrationError>()
            .is_some()
        || error
            .downcast_ref::<idmp::manifest::ManifestError>()
            .is_some()
    {
        return EXIT_BAD_INPUT;
    }
    // A file that is not a regular file, too large, or a table with a
    // column type idmp does not read: bad input wherever it is met.
    let bad_file = |e: &(dyn std::error::Error + 'static)| {
        e.downcast_ref::<std::io::Error>()
            .is_some_and(idmp::folder::is_bad_file)
            || matches!(
                e.downcast_ref::<idmp::tables::TableError>(),
                Some(idmp::tables::TableError::Unsupported { .. })
            )
            || matches!(
                e.downcast_ref::<RunError>(),
                Some(RunError::Table(
                    idmp::tables::TableError::Unsupported { .. }
                ))
            )
    };
    let mut source: Option<&(dyn std::error::Error + 'static)> = Some(error.as_ref());
    while let Some(e) = source {
        if bad_file(e) {
            return EXIT_BAD_INPUT;
        }
        source = e.source();
    }
    match error.downcast_ref::<RunError>() {
        Some(RunError::Interrupted { .. }) => EXIT_INTERRUPTED,
        Some(
            RunError::Manifest(_)
            | RunError::NoSession { .. }
            | RunError::Exists(_)
            | RunError::Folder(_)
            | RunError::Foreign { .. }
            | RunError::Lock(LockError::Busy { .. } | LockError::Io { .. }),
        ) => EXIT_BAD_INPUT,
        Some(_) => EXIT_RUN_FAILED,
        None => EXIT_RUN_FAILED,
    }
}

/// Ctrl-C and SIGTERM (Slurm preemption) stop a sweep after its chunks in
/// flight are committed; a second Ctrl-C quits at once.
pub fn install_interrupt_handler() {
    let _ = ctrlc::set_handler(|| {
        // Only a sweep (and its planning) stops gracefully; anything else
        // (a single run writes atomically) stops at once.
        let graceful = idmp::sweep::GRACEFUL.load(std::sync::atomic::Ordering::SeqCst);
        if idmp::sweep::INTERRUPTED.swap(true, std::sync::atomic::Ordering::SeqCst) || !graceful {
            eprintln!("\n[idmp] interrupted");
            std::process::exit(i32::from(EXIT_INTERRUPTED));
        }
        eprintln!(
            "\n[idmp] interrupted: stopping after what is in flight (press Ctrl-C again to quit at once)"
        );
    });
}
