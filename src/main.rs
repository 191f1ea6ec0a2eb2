//! `idmp`: the command-line front end (a thin layer over the library).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use idmp::manifest::load_experiment;
use idmp::run::run_experiment;
use idmp::sim::{AGENT_NAMES, SessionOutcome, StopReason};
use idmp::stability::{
    StabilityInput, StabilityReport, eigenvalue_mismatch, fixed_point_state, numerical_eigenvalues,
};
use idmp::sweep::{Plan, Shard, SweepOptions, load_plan, run_sweep};

/// Batch experiments with interactive dynamic movement primitives
/// (Kulvicius et al. 2013).
#[derive(Parser, Debug)]
#[command(name = "idmp", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a manifest (a single experiment or a sweep) and write its tables and plots.
    Run {
        /// The JSON manifest.
        manifest: PathBuf,
        /// Run folder (default: results/<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite a run folder that already holds results.
        #[arg(long)]
        force: bool,
        /// Worker threads for a sweep (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
        /// Continue an interrupted sweep in --out, recomputing only uncommitted chunks.
        #[arg(long)]
        resume: bool,
        /// Run only shard I of N (chunks k with k mod N = I). Also read from
        /// SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT or
        /// JOB_COMPLETION_INDEX/IDMP_SHARD_COUNT when not given.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Sessions per committed chunk (the unit of resume and sharding).
        #[arg(long, default_value_t = 1024)]
        chunk_size: usize,
    },
    /// Merge shard folders of one sweep into the tables and plots of an unsharded run.
    Merge {
        /// Shard folders (written by `idmp run --shard`).
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Output run folder.
        #[arg(long)]
        out: PathBuf,
        /// Overwrite an output folder that already holds results.
        #[arg(long)]
        force: bool,
    },
    /// Compare the tables of two run folders; exit 0 if identical, 1 if not.
    Compare {
        /// First run folder.
        a: PathBuf,
        /// Second run folder.
        b: PathBuf,
    },
    /// Validate a manifest and print its plan: sessions, grid, estimated run time.
    Plan {
        /// The JSON manifest.
        manifest: PathBuf,
        /// Threads the estimate assumes (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Print the JSON Schema of manifests.
    Schema,
    /// Measure ns per coupled sample, FLOP/s against the CPU's peak, the
    /// 1 → all cores speed-up on the fig3d sweep and peak memory.
    Bench {
        /// Single-experiment manifest for the per-sample figures (3D, two obstacles).
        #[arg(long, default_value = "experiments/fig3.json")]
        experiment: PathBuf,
        /// Sweep manifest for the throughput figures.
        #[arg(long, default_value = "experiments/fig3d.json")]
        sweep: PathBuf,
        /// Repeats per measurement (the median is reported).
        #[arg(long, default_value_t = 7)]
        repeats: usize,
    },
    /// Redraw every plot of a run folder from its tables.
    Plot {
        /// The run folder.
        run_dir: PathBuf,
    },
    /// Appendix A: fixed points, (A.5) oscillators and critical damping,
    /// checked against a numerically linearised 12×12 system.
    Stability {
        /// α of Eq. (1).
        #[arg(long, default_value_t = 0.75)]
        alpha: f64,
        /// β of Eq. (1) (default α/4).
        #[arg(long)]
        beta: Option<f64>,
        /// Spring constant k, N/cm.
        #[arg(long, default_value_t = 0.95)]
        k: f64,
        /// Spring rest length d, cm.
        #[arg(long, default_value_t = 50.0)]
        d: f64,
        /// Goal separation a along y, cm.
        #[arg(long, default_value_t = 30.0)]
        a: f64,
        /// Mass m of both agents.
        #[arg(long, default_value_t = 1.0)]
        m: f64,
    },
}

/// Exit code for bad input: a manifest, a flag, a folder that does not fit.
const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for a run that failed (I/O, a write error, a plot).
const EXIT_RUN_FAILED: u8 = 3;
/// Exit code for a run stopped by Ctrl-C or SIGTERM (resumable).
const EXIT_INTERRUPTED: u8 = 4;
/// Exit code of `compare` when the tables differ.
const EXIT_DIFFERENT: u8 = 1;

/// A comparison that found differences (exit code 1).
#[derive(Debug)]
struct Different(String);

impl std::fmt::Display for Different {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Different {}

fn exit_code(error: &anyhow::Error) -> u8 {
    use idmp::run::RunError;
    if error.downcast_ref::<Different>().is_some() {
        return EXIT_DIFFERENT;
    }
    if error
        .downcast_ref::<idmp::manifest::ManifestError>()
        .is_some()
    {
        return EXIT_BAD_INPUT;
    }
    match error.downcast_ref::<RunError>() {
        Some(RunError::Interrupted { .. }) => EXIT_INTERRUPTED,
        Some(RunError::Manifest(_) | RunError::Exists(_) | RunError::Folder(_)) => EXIT_BAD_INPUT,
        Some(_) => EXIT_RUN_FAILED,
        None => EXIT_RUN_FAILED,
    }
}

fn main() -> ExitCode {
    // Ctrl-C and SIGTERM (Slurm preemption) stop a sweep after its chunks in flight are committed.
    let _ = ctrlc::set_handler(|| {
        if idmp::sweep::INTERRUPTED.swap(true, std::sync::atomic::Ordering::SeqCst) {
            std::process::exit(i32::from(EXIT_INTERRUPTED));
        }
        eprintln!(
            "\n[idmp] interrupted: committing finished chunks (press Ctrl-C again to quit at once)"
        );
    });
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::from(exit_code(&error))
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run {
            manifest,
            out,
            force,
            threads,
            resume,
            shard,
            chunk_size,
        } => {
            if is_sweep(&manifest)? {
                let shard = shard_from(shard.as_deref())?;
                let options = SweepOptions {
                    threads,
                    force,
                    resume,
                    block_size: chunk_size.max(1),
                    shard,
                    ..SweepOptions::default()
                };
                run_sweep_manifest(&manifest, out, options)
            } else {
                anyhow::ensure!(
                    !resume && shard.is_none(),
                    idmp::run::RunError::Folder(format!(
                        "{}: --resume and --shard apply to sweep manifests (with a `sweep` section); a single experiment runs in well under a second",
                        manifest.display()
                    ))
                );
                run_manifest(&manifest, out, force)
            }
        }
        Command::Merge { shards, out, force } => {
            let result = idmp::sweep::merge_shards(&shards, &out, force)?;
            let plan = load_plan(&out.join("manifest.json"))?;
            print_sweep_summary(&plan, &result.summary)?;
            println!(
                "merged {} shard folders ({} sessions) into {}",
                shards.len(),
                result.sessions,
                out.display()
            );
            Ok(())
        }
        Command::Compare { a, b } => compare_runs(&a, &b),
        Command::Plan { manifest, threads } => print_plan(&manifest, threads),
        Command::Bench {
            experiment,
            sweep,
            repeats,
        } => print_bench(&experiment, &sweep, repeats),
        Command::Schema => {
            let schema = schemars::schema_for!(idmp::manifest::RawExperiment);
            println!("{}", serde_json::to_string_pretty(&schema)?);
            Ok(())
        }
        Command::Plot { run_dir } => {
            let title = run_dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            for file in idmp::plots::plot_run(&run_dir, &title)? {
                println!("wrote {}", file.display());
            }
            Ok(())
        }
        Command::Stability {
            alpha,
            beta,
            k,
            d,
            a,
            m,
        } => {
            let input = StabilityInput {
                alpha,
                beta: beta.unwrap_or(alpha / 4.0),
                spring_constant: k,
                rest_length: d,
                goal_separation: a,
                mass: m,
            };
            print_stability(&input)
        }
    }
}

fn run_manifest(manifest: &Path, out: Option<PathBuf>, force: bool) -> Result<()> {
    let experiment = load_experiment(manifest)?;
    let text = std::fs::read_to_string(manifest)
        .with_context(|| format!("reading {}", manifest.display()))?;
    let out_dir = out.unwrap_or_else(|| PathBuf::from("results").join(&experiment.name));
    let summary = run_experiment(&experiment, manifest, &text, &out_dir, force)?;
    print_summary(&experiment.name, &summary.outcome);
    println!(
        "wrote {} files to {}",
        summary.files.len(),
        summary.out_dir.display()
    );
    Ok(())
}

/// True when the manifest has a top-level `sweep` section.
fn is_sweep(manifest: &Path) -> Result<bool> {
    let text = idmp::manifest::read_text(manifest)?;
    let value: serde_json::Value = idmp::manifest::parse_json(manifest, &text)?;
    Ok(value.get("sweep").is_some())
}

/// The shard from --shard, else from Slurm job arrays or Kubernetes Indexed Jobs.
fn shard_from(flag: Option<&str>) -> Result<Option<Shard>> {
    let bad = |source: &str, reason: String| {
        idmp::run::RunError::Folder(format!(
            "{source}: {reason}; give --shard I/N with 0 <= I < N"
        ))
    };
    if let Some(text) = flag {
        return Ok(Some(Shard::parse(text).map_err(|r| bad("--shard", r))?));
    }
    let var = |name: &str| std::env::var(name).ok().filter(|v| !v.is_empty());
    let pairs = [
        ("SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT"),
        ("JOB_COMPLETION_INDEX", "IDMP_SHARD_COUNT"),
    ];
    for (index, count) in pairs {
        match (var(index), var(count)) {
            (Some(i), Some(n)) => {
                let shard = Shard::parse(&format!("{i}/{n}"))
                    .map_err(|r| bad(&format!("{index}/{count}"), r))?;
                return Ok(Some(shard));
            }
            (Some(_), None) if index == "JOB_COMPLETION_INDEX" => {
                return Err(bad(
                    index,
                    "is set but IDMP_SHARD_COUNT (the number of completions) is not".into(),
                )
                .into());
            }
            _ => {}
        }
    }
    Ok(None)
}

fn compare_runs(a: &Path, b: &Path) -> Result<()> {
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

fn run_sweep_manifest(manifest: &Path, out: Option<PathBuf>, options: SweepOptions) -> Result<()> {
    let plan = load_plan(manifest)?;
    let out_dir = out.unwrap_or_else(|| {
        let name = match options.shard {
            Some(s) => format!("{}-shard-{}-of-{}", plan.name, s.index, s.count),
            None => plan.name.clone(),
        };
        PathBuf::from("results").join(name)
    });
    eprintln!(
        "[idmp] {}: {} sessions ({} grid cells x {} replicates) into {}",
        plan.name,
        plan.sessions(),
        plan.cell_count(),
        plan.replicates,
        out_dir.display()
    );
    let result = run_sweep(&plan, &out_dir, &options).map_err(|e| {
        let hint = match &e {
            idmp::run::RunError::Interrupted { .. } | idmp::run::RunError::Commit { .. } => {
                let shard = options
                    .shard
                    .map(|s| format!(" --shard {}/{}", s.index, s.count))
                    .unwrap_or_default();
                format!(
                    "resume with: idmp run {} --out {}{shard} --resume",
                    manifest.display(),
                    out_dir.display()
                )
            }
            _ => String::new(),
        };
        let error = anyhow::Error::from(e);
        if hint.is_empty() {
            error
        } else {
            error.context(hint)
        }
    })?;
    if !result.complete {
        println!(
            "shard done: {} sessions computed here; all chunks of this shard are committed in {}; merge the shards with: idmp merge --out DIR SHARD_DIR...",
            result.computed,
            result.out_dir.display()
        );
        return Ok(());
    }
    print_sweep_summary(&plan, &result.summary)?;
    println!(
        "{} sessions in {:.2} s; wrote {} files to {}",
        result.sessions,
        result.seconds,
        result.files.len(),
        result.out_dir.display()
    );
    Ok(())
}

/// Prints summary.parquet as a table: grid values, agent, n, converged, mean and CIs.
fn print_sweep_summary(plan: &Plan, summary: &polars::prelude::DataFrame) -> Result<()> {
    use idmp::tables::columns;
    use polars::prelude::DataType;
    let names = plan.grid_names();
    let text = |name: &str| -> Result<Vec<String>> {
        let column = summary.column(name)?;
        Ok(match column.dtype() {
            DataType::String => column
                .str()?
                .iter()
                .map(|v| v.unwrap_or("").to_string())
                .collect(),
            _ => column
                .cast(&DataType::Float64)?
                .f64()?
                .iter()
                .map(|v| v.map(|v| format!("{v}")).unwrap_or_else(|| "-".into()))
                .collect(),
        })
    };
    let float = |name: &str| -> Result<Vec<String>> {
        Ok(summary
            .column(name)?
            .cast(&DataType::Float64)?
            .f64()?
            .iter()
            .map(|v| v.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into()))
            .collect())
    };
    let mut header: Vec<String> = names.clone();
    header.extend(
        [
            "agent",
            "n",
            "converged",
            "mean",
            "ci_low",
            "ci_high",
            "boot_low",
            "boot_high",
        ]
        .map(String::from),
    );
    let mut columns: Vec<Vec<String>> = names.iter().map(|n| text(n)).collect::<Result<_>>()?;
    columns.push(text(columns::AGENT)?);
    columns.push(text(columns::N)?);
    columns.push(text(columns::N_CONVERGED)?);
    for name in [
        columns::MEAN,
        columns::CI_LOW,
        columns::CI_HIGH,
        columns::BOOTSTRAP_LOW,
        columns::BOOTSTRAP_HIGH,
    ] {
        columns.push(float(name)?);
    }
    let widths: Vec<usize> = header
        .iter()
        .zip(&columns)
        .map(|(h, c)| {
            c.iter()
                .map(String::len)
                .chain([h.len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: Vec<&str>| -> String {
        cells
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!("{c:>w$}"))
            .collect::<Vec<_>>()
            .join("  ")
    };
    println!("{}", line(header.iter().map(String::as_str).collect()));
    for r in 0..summary.height() {
        println!("{}", line(columns.iter().map(|c| c[r].as_str()).collect()));
    }
    Ok(())
}

fn print_bench(experiment: &Path, sweep: &Path, repeats: usize) -> Result<()> {
    use idmp::bench::*;
    let experiment = load_experiment(experiment)?;
    let plan = load_plan(sweep)?;
    let obstacles = experiment.scenario.obstacles.len();
    println!(
        "CPU: {} ({} cores, {} build)",
        cpu_model(),
        rayon::current_num_threads(),
        if cfg!(debug_assertions) {
            "dev"
        } else {
            "release"
        }
    );
    let reference = ns_per_sample(&experiment, idmp::sim::LaneWidth::One, repeats);
    let width = idmp::sim::LaneWidth::detect();
    let fast = ns_per_sample(&experiment, width, repeats);
    let lanes = width.lanes();
    let flops = flops_per_sample(obstacles);
    println!(
        "coupled sample ({}, 3D, {obstacles} obstacles), one core, median of {repeats}:",
        experiment.name
    );
    println!(
        "  one lane (L = 1):      {reference:8.2} ns per coupled sample, {:8.2} us per 1000-sample trial",
        reference,
    );
    println!(
        "  SIMD lanes (L = {lanes}):   {fast:8.2} ns per coupled sample, {:8.2} us per 1000-sample trial ({:.1}x faster)",
        fast,
        reference / fast
    );
    let achieved = flops as f64 / fast;
    match cpu_ghz() {
        Some(ghz) => {
            let peak = ghz * peak_flops_per_cycle();
            println!(
                "  {flops} FLOP per coupled sample -> {achieved:.2} GFLOP/s per core; peak {peak:.1} GFLOP/s per core ({ghz:.2} GHz x {} FLOP/cycle) = {:.1} % of peak",
                peak_flops_per_cycle(),
                100.0 * achieved / peak
            );
        }
        None => println!(
            "  {flops} FLOP per coupled sample -> {achieved:.2} GFLOP/s per core (clock unknown)"
        ),
    }
    let threads = rayon::current_num_threads();
    let one = sweep_seconds(&plan, 1, repeats.min(3));
    let all = sweep_seconds(&plan, threads, repeats.min(3));
    let sessions = plan.sessions() as f64;
    println!(
        "sweep {} ({} sessions, simulation only):",
        plan.name,
        plan.sessions()
    );
    println!("  1 thread:  {one:.3} s, {:.0} sessions/s", sessions / one);
    println!(
        "  {threads} threads: {all:.3} s, {:.0} sessions/s, speed-up {:.2}x",
        sessions / all,
        one / all
    );
    if let Some(mib) = peak_memory_mib() {
        println!("peak memory of this process: {mib:.1} MiB");
    }
    Ok(())
}

fn print_plan(manifest: &Path, threads: Option<usize>) -> Result<()> {
    let plan = load_plan(manifest)?;
    println!(
        "{}: {} sessions = {} grid cells x {} replicates, master seed {}",
        plan.name,
        plan.sessions(),
        plan.cell_count(),
        plan.replicates,
        plan.seed
    );
    for g in &plan.grid {
        let values: Vec<String> = g.values.iter().map(|v| v.to_string()).collect();
        println!(
            "  grid   {} ({}): {} values: {}",
            g.axis.name,
            g.axis.parameter,
            g.values.len(),
            values.join(", ")
        );
    }
    for r in &plan.random {
        println!(
            "  random {} ({}): {}",
            r.axis.name, r.axis.parameter, r.draw
        );
    }
    if let Some(s) = plan.session_shift {
        println!(
            "  session shift: start ±{} cm, goal ±{} cm, per agent: {}",
            s.start, s.goal, s.per_agent
        );
    }
    // Estimate from one lane-full of sessions spread over the plan, run here
    // on the fast path on one thread (as a sweep runs them).
    let runner = idmp::sim::Runner::widest(1);
    let lanes = runner.width.lanes() as u64;
    let probes: Vec<u64> = (0..lanes)
        .map(|k| k * plan.sessions() / lanes)
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let specs = probes
        .iter()
        .map(|&i| plan.session(i))
        .collect::<Result<Vec<_>, _>>()?;
    let started = std::time::Instant::now();
    let outcomes = idmp::sweep::run_specs(&specs, plan.seed, &runner);
    let trials: usize = outcomes.iter().map(|o| o.trials.len()).sum();
    let per_session = started.elapsed().as_secs_f64() / probes.len() as f64;
    let threads = threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let estimate = per_session * plan.sessions() as f64 / threads as f64;
    println!(
        "estimate: {:.2} ms per session ({:.1} trials on average in {} probe sessions), about {:.1} s on {} threads (this build: {})",
        per_session * 1e3,
        trials as f64 / probes.len() as f64,
        probes.len(),
        estimate,
        threads,
        if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        }
    );
    Ok(())
}

fn print_summary(name: &str, outcome: &SessionOutcome) {
    let stop = match outcome.stop {
        StopReason::Converged => "both agents converged".to_string(),
        StopReason::MaxTrials => "trial cap reached".to_string(),
        StopReason::Diverged(d) => format!("DIVERGED in trial {} at sample {}", d.trial, d.sample),
    };
    println!(
        "{name}: {} learning trials run, {stop}",
        outcome.learning_trials_run()
    );
    println!(
        "{:<6} {:<14} {:>15} {:>18} {:>16} {:>14} {:>12}",
        "agent",
        "status",
        "trials_to_learn",
        "peak_force_control",
        "peak_force_final",
        "touch_control",
        "touch_final"
    );
    let control = outcome.control();
    let last = outcome.final_trial();
    let number = |v: Option<f64>| v.map(|v| format!("{v:.4}")).unwrap_or_else(|| "-".into());
    let count = |v: Option<u32>| v.map(|v| v.to_string()).unwrap_or_else(|| "-".into());
    for (j, agent) in AGENT_NAMES.iter().enumerate() {
        println!(
            "{:<6} {:<14} {:>15} {:>18} {:>16} {:>14} {:>12}",
            agent,
            outcome.status(j).as_str(),
            match outcome.status(j) {
                idmp::sim::AgentStatus::Converged =>
                    count(outcome.trials_to_learn[j].map(|t| t as u32)),
                _ => "-".into(),
            },
            number(control.map(|t| t.agents[j].peak_force)),
            number(last.map(|t| t.agents[j].peak_force)),
            count(control.map(|t| t.agents[j].touch_samples)),
            count(last.map(|t| t.agents[j].touch_samples)),
        );
    }
}

fn print_stability(input: &StabilityInput) -> Result<()> {
    let report = StabilityReport::new(*input);
    println!(
        "Appendix A for alpha = {}, beta = {}, k = {}, d = {}, a = {}, m = {}",
        input.alpha,
        input.beta,
        input.spring_constant,
        input.rest_length,
        input.goal_separation,
        input.mass
    );
    println!(
        "FP1 (A.3): r_y* = {:.12} (stable; agents at y = ±{:.6} cm)",
        report.fp1, report.fp1
    );
    match report.fp2 {
        Some(fp2) => println!("FP2 (A.4): r_y* = {fp2:.12} (unstable)"),
        None => println!("FP2 (A.4): none (a·m·α·β >= 2dk)"),
    }
    println!("(A.5) linearised at FP1, q'' = -w2 q - c q':");
    for o in &report.oscillators {
        let [l1, l2] = o.eigenvalues();
        println!(
            "  {:<4} w2 = {:<14.10} c = {:<6} eigenvalues {:+.6}{:+.6}i, {:+.6}{:+.6}i",
            o.name, o.stiffness, o.damping, l1.re, l1.im, l2.re, l2.im
        );
    }
    println!(
        "critical damping: beta_c^R = {:.10}",
        report.beta_critical_centre
    );
    println!(
        "                  beta_c^y = {:.10} (needs alpha > sqrt(8k/m) = {:.6})",
        report.beta_critical_y, report.alpha_minimum
    );
    println!(
        "                  beta_c^xz = {:.10}",
        report.beta_critical_xz
    );
    let numerical = numerical_eigenvalues(input, &fixed_point_state(report.fp1));
    let mismatch = eigenvalue_mismatch(&report.eigenvalues(), &numerical);
    println!("numerical 12x12 linearisation at FP1: largest eigenvalue mismatch {mismatch:.3e}");
    if let Some(fp2) = report.fp2 {
        let growth = numerical_eigenvalues(input, &fixed_point_state(fp2))
            .iter()
            .map(|l| l.re)
            .fold(f64::NEG_INFINITY, f64::max);
        println!("numerical linearisation at FP2: largest real part {growth:+.6} (> 0: unstable)");
    }
    // Central differences err by ~1e-10; at a double (critically damped) root
    // that becomes ~1e-5 in the eigenvalues.
    anyhow::ensure!(
        mismatch < 1e-4,
        "closed forms and numerical linearisation disagree by {mismatch:.3e}"
    );
    Ok(())
}
