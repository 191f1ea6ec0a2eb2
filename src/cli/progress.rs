//! Progress of a sweep on stderr: an indicatif bar on a terminal, a log
//! line every few seconds elsewhere (batch jobs), and a final line; the
//! sweep's messages as `[idmp]` lines. The engine tells [`Events`] (its
//! [`SweepEvents`] observer); only the command line prints.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

use idmp::sim::{AgentStatus, SessionOutcome, StopReason};
use idmp::sweep::SweepEvents;

/// Progress: a bar on a terminal, a log line every few seconds elsewhere.
struct Progress {
    total: u64,
    done: AtomicU64,
    not_converged: AtomicU64,
    diverged: AtomicU64,
    bar: Option<ProgressBar>,
    log: Option<Mutex<Instant>>,
    start: Instant,
    final_line: bool,
}

impl Progress {
    fn new(total: u64, enabled: bool) -> Self {
        let terminal = enabled && std::io::stderr().is_terminal();
        let bar = terminal.then(|| {
            let bar = ProgressBar::new(total);
            if let Ok(style) = ProgressStyle::with_template(
                "{bar:40.cyan/blue} {pos}/{len} sessions  {per_sec}  ETA {eta}  {msg}",
            ) {
                bar.set_style(style);
            }
            bar
        });
        Self {
            total,
            done: AtomicU64::new(0),
            not_converged: AtomicU64::new(0),
            diverged: AtomicU64::new(0),
            bar,
            log: (enabled && !terminal).then(|| Mutex::new(Instant::now())),
            start: Instant::now(),
            final_line: true,
        }
    }

    /// Progress of one round of adaptive replicates: no final line (the
    /// executor says what each round did).
    fn round(total: u64, enabled: bool) -> Self {
        Self {
            final_line: false,
            ..Self::new(total, enabled)
        }
    }

    /// While running: done/total, rate, ETA, counts.
    fn line(&self) -> String {
        let done = self.done.load(Ordering::Relaxed);
        let rate = done as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
        let eta = if rate > 0.0 {
            format!("ETA {:.0} s", self.total.saturating_sub(done) as f64 / rate)
        } else {
            "ETA unknown".to_string()
        };
        format!(
            "{done}/{} sessions, {rate:.1} sessions/s, {eta}, {}",
            self.total,
            self.counts()
        )
    }

    /// At the end: every session ran (`done:`) or the sweep stopped first
    /// (`stopped:`), with the time taken and no estimate.
    fn final_line(&self) -> String {
        let done = self.done.load(Ordering::Relaxed);
        let elapsed = self.start.elapsed().as_secs_f64();
        format!(
            "{} {done}/{} sessions in {elapsed:.1} s ({:.1} sessions/s), {}",
            if done >= self.total {
                "done:"
            } else {
                "stopped:"
            },
            self.total,
            done as f64 / elapsed.max(1e-9),
            self.counts()
        )
    }

    fn counts(&self) -> String {
        format!(
            "{} not converged, {} diverged",
            self.not_converged.load(Ordering::Relaxed),
            self.diverged.load(Ordering::Relaxed)
        )
    }

    fn record(&self, outcome: &SessionOutcome) {
        self.done.fetch_add(1, Ordering::Relaxed);
        let statuses: [AgentStatus; idmp::sim::AGENTS] = std::array::from_fn(|a| outcome.status(a));
        if matches!(outcome.stop, StopReason::Diverged(_)) {
            self.diverged.fetch_add(1, Ordering::Relaxed);
        } else if statuses.contains(&AgentStatus::NotConverged) {
            self.not_converged.fetch_add(1, Ordering::Relaxed);
        }
        if let Some(bar) = &self.bar {
            bar.inc(1);
            bar.set_message(format!(
                "{} not converged, {} diverged",
                self.not_converged.load(Ordering::Relaxed),
                self.diverged.load(Ordering::Relaxed)
            ));
        }
        if let Some(log) = &self.log
            && let Ok(mut last) = log.try_lock()
            && last.elapsed() >= Duration::from_secs(5)
        {
            *last = Instant::now();
            eprintln!("[idmp] {}", self.line());
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        if self.final_line && (self.log.is_some() || self.bar.is_some()) {
            eprintln!("[idmp] {}", self.final_line());
        }
    }
}

/// The command line's observer of a sweep: a [`Progress`] per wave (a
/// round of adaptive replicates has no final line: the round's message
/// says what it did) and every message on stderr.
#[derive(Default)]
pub struct Events {
    wave: Mutex<Option<Progress>>,
}

impl SweepEvents for Events {
    fn wave_started(&self, sessions: u64, round: bool) {
        let enabled = super::output::verbosity() > super::output::Verbosity::Quiet;
        let progress = if round {
            Progress::round(sessions, enabled)
        } else {
            Progress::new(sessions, enabled)
        };
        if let Ok(mut wave) = self.wave.lock() {
            *wave = Some(progress);
        }
    }

    fn session_finished(&self, outcome: &SessionOutcome) {
        if let Ok(wave) = self.wave.lock()
            && let Some(progress) = wave.as_ref()
        {
            progress.record(outcome);
        }
    }

    fn wave_finished(&self) {
        if let Ok(mut wave) = self.wave.lock()
            && let Some(progress) = wave.take()
        {
            progress.finish();
        }
    }

    fn chunk_committed(&self, chunk: u64, sessions: u64) {
        detail!("[idmp] chunk {chunk} committed: {sessions} sessions");
    }

    fn message(&self, text: &str) {
        note!("[idmp] {text}");
    }
}
