//! The [`Engine`]: kernel instances of L lanes, each lane a session, run
//! trial by trial; and one coupled sample on its own ([`coupled_step`]).

#![allow(clippy::needless_range_loop)]

use super::obstacles::POINT;
use super::*;

/// The lane engine: per-lane constants, state and per-sample tables of L
/// sessions that share a trial length and an obstacle count.
pub struct Engine<const L: usize> {
    pub(super) constants: Constants<L>,
    pub(super) state: LaneState<L>,
    /// f of Eq. (5) per sample.
    pub(super) forcing: Vec<LaneVectors<L>>,
    /// min(n/T, 1) per sample.
    pub(super) progress: Vec<Lanes<L>>,
    /// Replayed positions relative to the start per sample (row
    /// min(n, N − 1) minus row 0); empty until some lane replays.
    pub(super) replay: Vec<LaneVectors<L>>,
    pub(super) samples: usize,
    /// The last sample's signals, written only for an active observer.
    pub(super) signals: Box<LaneSignals<L>>,
    /// Per lane, the forcing table (by address) and T its tables hold.
    pub(super) loaded: [Option<(usize, usize)>; L],
}

pub(super) fn set_vector<const L: usize>(
    target: &mut LaneVectors<L>,
    l: usize,
    values: PerAgent<Vector3>,
) {
    for j in 0..AGENTS {
        for i in 0..DIMENSIONS {
            target[j][i][l] = values[j][i];
        }
    }
}

impl<const L: usize> Engine<L> {
    /// An engine for trials of `samples` samples with up to `obstacles`
    /// obstacles; every lane parked.
    pub fn new(samples: usize, obstacles: usize) -> Self {
        let zero = [[[0.0; L]; DIMENSIONS]; AGENTS];
        let ones = [1.0; L];
        let mut engine = Self {
            constants: Constants {
                alpha: ones,
                beta: ones,
                spring_constant: ones,
                rest_length: ones,
                filter: ones,
                one_minus_filter: [0.0; L],
                quiet_drive: zero,
                touch_threshold: ones,
                vision_threshold: ones,
                displacement_threshold: ones,
                inhibition_epsilon: ones,
                epsilon_squared_low: ones,
                epsilon_squared_high: ones,
                sensing_range_squared: ones,
                sensing_range: ones,
                mass: [ones; AGENTS],
                replays: [[false; L]; AGENTS],
                gamma_touch: zero,
                gamma_vision: zero,
                learns: zero,
                learning_rate: zero,
                start: zero,
                goal: zero,
                obstacles: vec![LaneObstacle::far_away(); obstacles],
            },
            state: LaneState {
                position: zero,
                velocity: zero,
                planned_position: zero,
                planned_velocity: zero,
                avoidance: zero,
                interaction: zero,
                interaction_weight: zero,
            },
            forcing: vec![zero; samples],
            replay: Vec::new(),
            progress: vec![[0.0; L]; samples],
            samples,
            signals: Box::new(LaneSignals::new()),
            loaded: [None; L],
        };
        for l in 0..L {
            engine.park(l);
        }
        engine
    }

    /// Loads `scenario`'s constants and `forcing` into lane `l`. The
    /// scenario must have this engine's trial length and at most its
    /// obstacle count.
    pub fn load(&mut self, l: usize, scenario: &Scenario, forcing: &ForcingTable) {
        debug_assert_eq!(scenario.parameters.trial_samples, self.samples);
        debug_assert!(scenario.obstacles.len() <= self.constants.obstacles.len());
        self.load_parameters(l, &scenario.parameters);
        let c = &mut self.constants;
        let agents = &scenario.agents;
        for j in 0..AGENTS {
            c.mass[j][l] = match agents[j].kind {
                AgentKind::Rigid => f64::INFINITY,
                _ => agents[j].mass,
            };
            c.replays[j][l] = matches!(agents[j].kind, AgentKind::Replay { .. });
            for i in 0..DIMENSIONS {
                c.learns[j][i][l] = if agents[j].learns[i] { 1.0 } else { 0.0 };
                c.gamma_touch[j][i][l] = agents[j].gamma_touch[i];
                c.gamma_vision[j][i][l] = agents[j].gamma_vision[i];
                c.quiet_drive[j][i][l] = c.one_minus_filter[l]
                    * avoidance_drive(
                        agents[j].gamma_touch[i],
                        0.0,
                        agents[j].gamma_vision[i],
                        0.0,
                    );
            }
        }
        let far = Obstacle::point([FAR_AWAY; DIMENSIONS]);
        for (k, obstacle) in c.obstacles.iter_mut().enumerate() {
            obstacle.set(l, scenario.obstacles.get(k).unwrap_or(&far));
        }
        if agents.iter().any(|a| a.kind.replay_offset(0).is_some()) {
            let zero = [[[0.0; L]; DIMENSIONS]; AGENTS];
            self.replay.resize(self.samples, zero);
            for (n, row) in self.replay.iter_mut().enumerate() {
                let offsets = agents
                    .each_ref()
                    .map(|a| a.kind.replay_offset(n).unwrap_or_default());
                set_vector(row, l, offsets);
            }
        }
        let ramp = scenario.parameters.ramp_samples;
        // Sessions of one sweep cell share their forcing table: a lane that
        // holds it already skips the strided copy.
        let key = (std::ptr::from_ref(forcing) as usize, ramp);
        if self.loaded[l] == Some(key) {
            return;
        }
        self.loaded[l] = Some(key);
        let tables = self.forcing.iter_mut().zip(&mut self.progress);
        for (n, ((f, progress), values)) in tables.zip(&forcing.values).enumerate() {
            set_vector(f, l, *values);
            progress[l] = ramp_progress(n, ramp);
        }
    }

    pub(super) fn load_parameters(&mut self, l: usize, p: &Parameters) {
        let c = &mut self.constants;
        c.alpha[l] = p.alpha;
        c.beta[l] = p.beta;
        c.spring_constant[l] = p.spring_constant;
        c.rest_length[l] = p.rest_length;
        c.filter[l] = p.filter;
        c.one_minus_filter[l] = 1.0 - p.filter;
        c.touch_threshold[l] = p.touch_threshold;
        c.vision_threshold[l] = p.vision_threshold;
        c.displacement_threshold[l] = p.displacement_threshold;
        c.inhibition_epsilon[l] = p.inhibition_epsilon;
        let epsilon_squared = p.inhibition_epsilon * p.inhibition_epsilon;
        c.epsilon_squared_low[l] = epsilon_squared * (1.0 - MARGIN);
        c.epsilon_squared_high[l] = epsilon_squared * (1.0 + MARGIN);
        let range = p.touch_threshold.max(p.vision_threshold);
        c.sensing_range_squared[l] = range * range * (1.0 + MARGIN);
        c.sensing_range[l] = range;
    }

    /// Puts lane `l` at rest at the trial's starts, filters empty, ρ set
    /// to `interaction_weight`.
    pub fn begin_trial(
        &mut self,
        l: usize,
        setup: &TrialSetup,
        interaction_weight: PerAgent<Vector3>,
    ) {
        let c = &mut self.constants;
        set_vector(&mut c.start, l, setup.start);
        set_vector(&mut c.goal, l, setup.goal);
        set_vector(&mut c.learning_rate, l, setup.learning_rate);
        let state = CoupledState {
            agents: std::array::from_fn(|j| {
                AgentState::at_rest(setup.start[j], interaction_weight[j])
            }),
        };
        self.state.set_lane(l, &state);
    }

    /// Writes `state` into lane `l` (for stepping from a chosen state).
    pub fn set_state(&mut self, l: usize, state: &CoupledState) {
        self.state.set_lane(l, state);
    }

    /// The current state, every lane.
    pub fn state(&self) -> &LaneState<L> {
        &self.state
    }

    /// Parks an idle lane in a benign state: the default (stable)
    /// parameters, unit mass, its agents at rest the rest length apart, no
    /// obstacles, nothing learning. Its last session's f keeps driving it, a bounded
    /// input to a stable system, so it neither diverges nor decays into
    /// subnormal numbers while the other lanes finish. (Zeroing f would
    /// cost a strided pass over the whole forcing table.)
    pub fn park(&mut self, l: usize) {
        self.load_parameters(l, &Parameters::default());
        let half = self.constants.rest_length[l] / 2.0;
        let rest = [[0.0, half, 0.0], [0.0, -half, 0.0]];
        let setup = TrialSetup {
            start: rest,
            goal: rest,
            learning_rate: [[0.0; DIMENSIONS]; AGENTS],
        };
        self.begin_trial(l, &setup, [[0.0; DIMENSIONS]; AGENTS]);
        for (mass, replays) in self
            .constants
            .mass
            .iter_mut()
            .zip(&mut self.constants.replays)
        {
            mass[l] = 1.0;
            replays[l] = false;
        }
        // Far from its last session's obstacles, it keeps no lane on the
        // sensing path.
        let far = Obstacle::point([FAR_AWAY; DIMENSIONS]);
        for obstacle in &mut self.constants.obstacles {
            obstacle.set(l, &far);
        }
    }

    /// Runs samples `range` of the current trial of every lane and returns
    /// their figures. Cost: O(samples · obstacles · L).
    #[inline(always)]
    pub fn run<O: LaneObserver<L>>(
        &mut self,
        range: std::ops::Range<usize>,
        observer: &mut O,
    ) -> LaneSummary<L> {
        let mut summary = LaneSummary::new();
        let unit_mass = self.constants.mass.iter().flatten().all(|m| *m == 1.0);
        let points = self.constants.obstacles.iter().all(|o| o.kinds == POINT);
        summary.distance_squared = points;
        let replays = self.constants.replays.iter().flatten().any(|r| *r);
        let last = self.samples.saturating_sub(1);
        for n in range {
            let forcing = &self.forcing[n];
            let progress = &self.progress[n];
            let replay_next = replays.then(|| &self.replay[(n + 1).min(last)]);
            let (c, s, signals) = (&self.constants, &mut self.state, &mut *self.signals);
            match (unit_mass, points) {
                (true, true) => step::<L, true, true, O>(
                    c,
                    s,
                    &mut summary,
                    forcing,
                    progress,
                    n,
                    replay_next,
                    signals,
                    observer,
                ),
                (true, false) => step::<L, true, false, O>(
                    c,
                    s,
                    &mut summary,
                    forcing,
                    progress,
                    n,
                    replay_next,
                    signals,
                    observer,
                ),
                (false, true) => step::<L, false, true, O>(
                    c,
                    s,
                    &mut summary,
                    forcing,
                    progress,
                    n,
                    replay_next,
                    signals,
                    observer,
                ),
                (false, false) => step::<L, false, false, O>(
                    c,
                    s,
                    &mut summary,
                    forcing,
                    progress,
                    n,
                    replay_next,
                    signals,
                    observer,
                ),
            }
        }
        summary
    }
}

/// One coupled sample `sample` of a single pair from `state` (L = 1), with
/// the trial's `setup`: state in, state out, and what each agent sensed.
/// Cost: O(trial_samples) to load the forcing table, then one sample.
pub fn coupled_step(
    scenario: &Scenario,
    forcing: &ForcingTable,
    setup: &TrialSetup,
    state: CoupledState,
    sample: usize,
) -> (CoupledState, [AgentSignals; AGENTS]) {
    struct Last(Option<(CoupledState, PerAgent<AgentSignals>)>);
    impl LaneObserver<1> for Last {
        const ACTIVE: bool = true;
        fn sample(&mut self, _: usize, _: &LaneState<1>, after: &LaneState<1>, s: &LaneSignals<1>) {
            self.0 = Some((after.lane(0), s.lane(0)));
        }
    }
    let mut engine = Engine::<1>::new(scenario.parameters.trial_samples, scenario.obstacles.len());
    engine.load(0, scenario, forcing);
    engine.begin_trial(0, setup, [[0.0; DIMENSIONS]; AGENTS]);
    engine.set_state(0, &state);
    let mut last = Last(None);
    engine.run(sample..sample + 1, &mut last);
    last.0.expect("one sample observed")
}
