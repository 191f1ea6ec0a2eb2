//! criterion benchmarks at four levels: one coupled sample (fig3: 3D, two
//! obstacles), one 1000-sample trial, one fig3 learning session, and the
//! fig3d sweep on all cores. Throughputs are set so that criterion reports
//! samples/s, trials/s and sessions/s next to the times (ns per sample,
//! µs per trial, ms per session).
//!
//! `cargo bench --bench simulation`; `idmp bench` prints the same figures
//! with FLOP/s, the 1 → all cores speed-up and peak memory.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};

use idmp::manifest::{Experiment, load_experiment};
use idmp::sim::lanes::{LaneJob, lane_count, run_sessions_fast, run_trials_in_lanes};
use idmp::sim::{
    AgentState, CoupledState, ForcingTable, TrialContext, TrialShift, coupled_step, run_session,
    run_trial,
};
use idmp::sweep::{load_plan, run_specs_shared};

fn manifest(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("experiments")
        .join(name)
}

fn fig3() -> Experiment {
    load_experiment(&manifest("fig3.json")).expect("fig3 manifest")
}

fn coupled_sample(c: &mut Criterion) {
    let experiment = fig3();
    let s = &experiment.scenario;
    let forcing = ForcingTable::new(&s.parameters, &s.kernels, &s.agents);
    let context = TrialContext {
        parameters: &s.parameters,
        agents: &s.agents,
        obstacles: &s.obstacles,
        forcing: &forcing,
        learning_rate: [s.agents[0].learning_rate, s.agents[1].learning_rate],
        start: [s.agents[0].start, s.agents[1].start],
        goal: [s.agents[0].goal, s.agents[1].goal],
    };
    let mut state = CoupledState {
        agents: [0, 1].map(|j| AgentState::at_rest(s.agents[j].start, [0.0; 3])),
    };
    for n in 0..400 {
        state = coupled_step(state, &context, n).0;
    }
    let mut group = c.benchmark_group("coupled_sample");
    group.throughput(Throughput::Elements(1));
    group.bench_function("reference (ns per sample)", |b| {
        b.iter(|| coupled_step(black_box(state), &context, 400))
    });
    let lanes = lane_count();
    let samples = s.parameters.trial_samples as u64 * lanes as u64;
    group.throughput(Throughput::Elements(samples));
    group.bench_function(
        format!("{lanes} lanes, one trial each (time / {samples} = ns per sample)"),
        |b| b.iter(|| run_trials_in_lanes(s, &forcing, lanes, 1)),
    );
    group.finish();
}

fn trial(c: &mut Criterion) {
    let experiment = fig3();
    let s = &experiment.scenario;
    let forcing = ForcingTable::new(&s.parameters, &s.kernels, &s.agents);
    let mut group = c.benchmark_group("trial");
    group.throughput(Throughput::Elements(1));
    group.bench_function("reference (us per 1000-sample trial)", |b| {
        b.iter(|| {
            run_trial(
                s,
                &forcing,
                [[0.1; 3]; 2],
                &TrialShift::default(),
                1,
                true,
                &mut (),
            )
        })
    });
    let lanes = lane_count();
    group.throughput(Throughput::Elements(lanes as u64));
    group.bench_function(
        format!("{lanes} lanes (time / {lanes} = us per trial)"),
        |b| b.iter(|| run_trials_in_lanes(s, &forcing, lanes, 1)),
    );
    group.finish();
}

fn session(c: &mut Criterion) {
    let experiment = fig3();
    let s = &experiment.scenario;
    let forcing = ForcingTable::new(&s.parameters, &s.kernels, &s.agents);
    let mut group = c.benchmark_group("fig3_session");
    group.throughput(Throughput::Elements(1));
    group.bench_function("reference (ms per session)", |b| {
        b.iter(|| run_session(s, |_| TrialShift::default(), &mut ()))
    });
    let lanes = lane_count();
    group.throughput(Throughput::Elements(lanes as u64));
    group.bench_function(format!("{lanes} sessions in lanes (sessions/s)"), |b| {
        b.iter(|| {
            let jobs = (0..lanes)
                .map(|_| LaneJob {
                    scenario: s,
                    forcing: &forcing,
                    shifts: |_: usize| TrialShift::default(),
                })
                .collect();
            run_sessions_fast(jobs)
        })
    });
    group.finish();
}

fn sweep(c: &mut Criterion) {
    let plan = load_plan(&manifest("fig3d.json")).expect("fig3d manifest");
    let specs: Vec<_> = (0..plan.sessions())
        .map(|i| plan.session(i).expect("valid"))
        .collect();
    let lanes = lane_count();
    let threads = rayon::current_num_threads();
    let mut group = c.benchmark_group("fig3d_sweep");
    group.sample_size(10);
    group.throughput(Throughput::Elements(specs.len() as u64));
    group.bench_function(
        format!("{} sessions, all cores (sessions/s)", specs.len()),
        |b| b.iter(|| run_specs_shared(&specs, plan.seed, lanes, threads).len()),
    );
    group.finish();
}

criterion_group!(benches, coupled_sample, trial, session, sweep);
criterion_main!(benches);
