//! Progress of a sweep on stderr: an indicatif bar on a terminal, a log
//! line every few seconds elsewhere (batch jobs), and a final line.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

use crate::sim::{AgentStatus, SessionOutcome, StopReason};

/// Progress: a bar on a terminal, a log line every few seconds elsewhere.
pub(super) struct Progress {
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
    pub(super) fn new(total: u64, enabled: bool) -> Self {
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
    pub(super) fn round(total: u64, enabled: bool) -> Self {
        Self {
            final_line: false,
            ..Self::new(total, enabled)
        }
    }

    fn line(&self) -> String {
        let done = self.done.load(Ordering::Relaxed);
        let elapsed = self.start.elapsed().as_secs_f64().max(1e-9);
        let rate = done as f64 / elapsed;
        let eta = if done >= self.total {
            "done".to_string()
        } else if rate > 0.0 {
            format!("ETA {:.0} s", (self.total - done) as f64 / rate)
        } else {
            "ETA unknown".to_string()
        };
        format!(
            "{done}/{} sessions, {rate:.1} sessions/s, {eta}, {} not converged, {} diverged",
            self.total,
            self.not_converged.load(Ordering::Relaxed),
            self.diverged.load(Ordering::Relaxed)
        )
    }

    pub(super) fn record(&self, outcome: &SessionOutcome) {
        self.done.fetch_add(1, Ordering::Relaxed);
        let statuses = [outcome.status(0), outcome.status(1)];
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

    pub(super) fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        if self.final_line && (self.log.is_some() || self.bar.is_some()) {
            eprintln!("[idmp] done: {}", self.line());
        }
    }
}
