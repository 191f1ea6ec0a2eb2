//! `idmp bench`: the figures of the performance issue, measured here:
//! ns per coupled sample on one core (reference and SIMD-lane paths),
//! floating-point operations per sample (counted in [`crate::sim::lanes`]),
//! GFLOP/s against the CPU's peak, the 1 → all cores speed-up on the fig3d
//! sweep, and peak memory. Medians of repeated runs.

use std::time::Instant;

use crate::manifest::Experiment;
use crate::sim::lanes::{
    FLOPS_PER_OBSTACLE, FLOPS_PER_SAMPLE_BASE, lane_count, run_trials_in_lanes, simd_width,
};
use crate::sim::{ForcingTable, TrialShift, run_trial};
use crate::sweep::{Plan, run_specs_shared};

/// Median of `values` (sorted in place). Cost: O(n log n).
pub fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    crate::stats::quantile(values, 0.5)
}

/// Seconds of the median of `repeats` runs of `work`.
pub fn time_median(repeats: usize, mut work: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..repeats.max(1))
        .map(|_| {
            let start = Instant::now();
            work();
            start.elapsed().as_secs_f64()
        })
        .collect();
    median(&mut times)
}

/// ns per coupled sample of the scalar reference path on one core.
pub fn reference_ns_per_sample(experiment: &Experiment, repeats: usize) -> f64 {
    let s = &experiment.scenario;
    let forcing = ForcingTable::new(&s.parameters, &s.kernels, &s.agents);
    let trials = 20;
    let seconds = time_median(repeats, || {
        for t in 0..trials {
            let record = run_trial(
                s,
                &forcing,
                [[0.1; 3]; 2],
                &TrialShift::default(),
                t,
                true,
                &mut (),
            );
            std::hint::black_box(record.ok());
        }
    });
    seconds * 1e9 / (trials * s.parameters.trial_samples) as f64
}

/// ns per coupled sample of the lane path on one core, and the lane count.
pub fn lanes_ns_per_sample(experiment: &Experiment, repeats: usize) -> (f64, usize) {
    let s = &experiment.scenario;
    let forcing = ForcingTable::new(&s.parameters, &s.kernels, &s.agents);
    let trials = 20;
    let mut lanes = lane_count();
    let seconds = time_median(repeats, || {
        let (checksum, used) = run_trials_in_lanes(s, &forcing, lane_count(), trials);
        lanes = used;
        std::hint::black_box(checksum);
    });
    (
        seconds * 1e9 / (trials * s.parameters.trial_samples * lanes) as f64,
        lanes,
    )
}

/// Floating-point operations per coupled sample with `obstacles` obstacles.
pub fn flops_per_sample(obstacles: usize) -> u64 {
    FLOPS_PER_SAMPLE_BASE + FLOPS_PER_OBSTACLE * obstacles as u64
}

/// This CPU's nominal clock in GHz (from /proc/cpuinfo; None if unknown).
pub fn cpu_ghz() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("cpu MHz"))?;
    line.split(':')
        .nth(1)?
        .trim()
        .parse::<f64>()
        .ok()
        .map(|mhz| mhz / 1000.0)
}

/// This CPU's model name (from /proc/cpuinfo).
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// Peak double-precision FLOP per cycle per core: two FMA units × the
/// SIMD width × 2 (a fused multiply-add counts as two).
pub fn peak_flops_per_cycle() -> f64 {
    2.0 * simd_width() as f64 * 2.0
}

/// Wall seconds to simulate every session of `plan` (no I/O) on `threads`
/// threads with the lane path, median of `repeats`.
pub fn sweep_seconds(plan: &Plan, threads: usize, repeats: usize) -> f64 {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    let specs: Vec<_> = (0..plan.sessions())
        .map(|i| plan.session(i).expect("validated plan"))
        .collect();
    let lanes = lane_count();
    time_median(repeats, || {
        pool.install(|| std::hint::black_box(run_specs_shared(&specs, plan.seed, lanes, threads)));
    })
}

/// Peak resident memory of this process in MiB (VmHWM), if known.
pub fn peak_memory_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}
