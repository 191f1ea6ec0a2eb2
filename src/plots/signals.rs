//! `signals.*`: D, F, uᴵ and ρ (rows) of each agent over selected trials
//! laid end to end, trial boundaries at whole trials with a break mark
//! where trials are left out, and the touch signal Aₜ as a strip; and the
//! signal panels the paper layouts reuse.

use std::path::Path;

use super::figure::{Axis, Dash, Figure, Marking, Panel, PanelKind, Row, Series};
use super::style::{self, AGENT_COLOUR, COORDINATE_COLOUR, PrintWidth, symbol, tint};
use super::{PlotError, RunInfo, Traces};
use crate::sim::{AGENT_NAMES, COORDINATE_NAMES};
use crate::tables::{SAMPLE_SECONDS, columns};

/// Which trials `signals.*` shows: a list of ranges, `last` for the final
/// trial (e.g. `0-4,last`, or `0,10-12`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TrialSelection(Vec<(Bound, Bound)>);

/// One end of a range of trials.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Bound {
    Trial(usize),
    /// The final trial, or `last-k`.
    FromLast(usize),
}

impl TrialSelection {
    /// Parses `0-4,last`, `0,3,last-1-last`; an error names the bad part.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bound = |s: &str| -> Result<Bound, String> {
            let s = s.trim();
            if s == "last" {
                return Ok(Bound::FromLast(0));
            }
            if let Some(k) = s.strip_prefix("last-") {
                return k
                    .parse()
                    .map(Bound::FromLast)
                    .map_err(|_| format!("`{s}` is not last-<number>"));
            }
            s.parse()
                .map(Bound::Trial)
                .map_err(|_| format!("`{s}` is not a trial number or `last`"))
        };
        let mut ranges = Vec::new();
        for part in text.split(',').filter(|p| !p.trim().is_empty()) {
            // `a-b`, where a or b may be last or last-k.
            let pieces: Vec<&str> = part.split('-').collect();
            let (a, b) = match pieces.as_slice() {
                [one] => (bound(one)?, bound(one)?),
                ["last", k] if k.parse::<usize>().is_ok() => {
                    let b = bound(part)?;
                    (b, b)
                }
                [a, b] => (bound(a)?, bound(b)?),
                [a, "last", k] => (bound(a)?, bound(&format!("last-{k}"))?),
                ["last", k, b] => (bound(&format!("last-{k}"))?, bound(b)?),
                ["last", k, "last", l] => {
                    (bound(&format!("last-{k}"))?, bound(&format!("last-{l}"))?)
                }
                _ => return Err(format!("`{part}` is not a trial range such as 0-4 or last")),
            };
            ranges.push((a, b));
        }
        if ranges.is_empty() {
            return Err("name at least one trial, e.g. 0-4,last".into());
        }
        Ok(Self(ranges))
    }

    /// The default: every trial up to 8, else the control trial, the first
    /// four learning trials and the last two.
    pub fn default_for(trials: usize) -> Vec<usize> {
        if trials <= 8 {
            (0..trials).collect()
        } else {
            let mut chosen: Vec<usize> = (0..5).chain([trials - 2, trials - 1]).collect();
            chosen.dedup();
            chosen
        }
    }

    /// The parts of the selection a run with `trials` trials does not
    /// have (`12` of a run of 10 trials, `last-20`), as written.
    pub fn outside(&self, trials: usize) -> Vec<String> {
        let resolve = |b: Bound| match b {
            Bound::Trial(t) => t as i64,
            Bound::FromLast(k) => trials as i64 - 1 - k as i64,
        };
        let text = |b: Bound| match b {
            Bound::Trial(t) => t.to_string(),
            Bound::FromLast(0) => "last".into(),
            Bound::FromLast(k) => format!("last-{k}"),
        };
        let mut outside: Vec<String> = Vec::new();
        for b in self.0.iter().flat_map(|(a, b)| [*a, *b]) {
            if !(0..trials as i64).contains(&resolve(b)) && !outside.contains(&text(b)) {
                outside.push(text(b));
            }
        }
        // A range that runs backwards once `last` is resolved (`last-5-2`
        // of a run of 6 trials is 0 to 2; of 13, 7 to 2) selects nothing.
        for (a, b) in &self.0 {
            if outside.is_empty() && resolve(*a) > resolve(*b) {
                outside.push(format!(
                    "{}-{} (here trials {} to {}: backwards)",
                    text(*a),
                    text(*b),
                    resolve(*a),
                    resolve(*b)
                ));
            }
        }
        outside
    }

    /// The selected trials of a run with `trials` trials, in order, each
    /// once (ranges beyond the run are cut off).
    pub fn trials(&self, trials: usize) -> Vec<usize> {
        let resolve = |b: Bound| match b {
            Bound::Trial(t) => t as i64,
            Bound::FromLast(k) => trials as i64 - 1 - k as i64,
        };
        let mut chosen: Vec<usize> = self
            .0
            .iter()
            .flat_map(|(a, b)| resolve(*a)..=resolve(*b))
            .filter(|t| *t >= 0 && (*t as usize) < trials)
            .map(|t| t as usize)
            .collect();
        chosen.sort_unstable();
        chosen.dedup();
        chosen
    }
}

/// A signal of the traces, with its equation and unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    /// Displacement D, Eq. (15).
    Displacement,
    /// Force sensor F, Eq. (16).
    Force,
    /// Interaction output uᴵ, Eq. (17).
    Interaction,
    /// Interaction weight ρ, Eq. (18).
    Weight,
}

impl Signal {
    /// Every signal in the order of the generic figure.
    pub const ALL: [Signal; 4] = [
        Signal::Displacement,
        Signal::Force,
        Signal::Interaction,
        Signal::Weight,
    ];

    fn column(self) -> &'static str {
        match self {
            Self::Displacement => columns::DISPLACEMENT,
            Self::Force => columns::FORCE,
            Self::Interaction => columns::INTERACTION,
            Self::Weight => columns::RHO,
        }
    }

    /// Symbol as in the paper.
    pub fn symbol(self) -> &'static str {
        match self {
            Self::Displacement => symbol::D,
            Self::Force => symbol::F,
            Self::Interaction => symbol::U_I,
            Self::Weight => symbol::RHO,
        }
    }

    /// Panel title: name and equation.
    pub fn title(self) -> &'static str {
        match self {
            Self::Displacement => "Displacement D (Eq. 15)",
            Self::Force => "Force sensor F (Eq. 16)",
            Self::Interaction => "Interaction output uᴵ (Eq. 17)",
            Self::Weight => "Interaction weight ρ (Eq. 18)",
        }
    }

    fn unit(self) -> &'static str {
        match self {
            Self::Displacement => "cm",
            Self::Force => "N",
            Self::Interaction => "cm/sample²",
            Self::Weight => "cm/(sample²·N)",
        }
    }

    /// Smallest y span drawn (a change in the last digits is not a signal).
    fn min_span(self) -> f64 {
        match self {
            Self::Displacement => 0.5,
            Self::Force => 0.05,
            Self::Interaction | Self::Weight => 1e-3,
        }
    }
}

/// Largest |value| that counts as a signal staying 0.
pub const ZERO: f64 = 1e-9;

/// The trials shown and where each starts on the time axis.
pub struct Timeline {
    /// The trials, in order.
    pub trials: Vec<usize>,
    /// Seconds per trial.
    pub trial_seconds: f64,
}

impl Timeline {
    /// `chosen` trials of `traces`.
    pub fn new(traces: &Traces, chosen: Vec<usize>) -> Self {
        Self {
            trials: chosen,
            trial_seconds: traces.samples as f64 * SAMPLE_SECONDS,
        }
    }

    /// The time axis: ticks at whole trials (every k-th when many).
    pub fn axis(&self, label: &str) -> Axis {
        let total = self.trials.len() as f64 * self.trial_seconds;
        let every = self.trials.len().div_ceil(8).max(1);
        let mut axis = Axis::linear(label, 0.0..total);
        axis.ticks = (0..=self.trials.len())
            .step_by(every)
            .map(|k| {
                let t = k as f64 * self.trial_seconds;
                (t, super::figure::short_number(t))
            })
            .collect();
        axis
    }

    /// Boundary lines, "T0" for the control trial, break marks where
    /// trials are left out.
    pub fn markings(&self) -> Vec<Marking> {
        self.trials
            .iter()
            .enumerate()
            .map(|(k, &t)| Marking {
                x: k as f64 * self.trial_seconds,
                text: format!("T{t}"),
                gap: k > 0 && self.trials[k - 1] + 1 != t,
            })
            .collect()
    }

    /// The x label.
    pub fn label(&self) -> String {
        if self.trials.windows(2).any(|w| w[1] != w[0] + 1) {
            "time over the trials shown [s]".into()
        } else {
            "time [s]".into()
        }
    }

    /// (time, value) of agent `j`'s `values` over the trials, NaN between
    /// trials.
    fn points(&self, traces: &Traces, j: usize, values: &[f64]) -> Vec<(f64, f64)> {
        let mut points = Vec::new();
        for (k, &t) in self.trials.iter().enumerate() {
            if k > 0 {
                points.push((f64::NAN, f64::NAN));
            }
            let start = k as f64 * self.trial_seconds;
            for (n, &r) in traces.rows(j, t).iter().enumerate() {
                points.push((start + n as f64 * SAMPLE_SECONDS, values[r]));
            }
        }
        points
    }
}

/// The coordinates of `signal` of agent `j` that leave 0 over the trials.
pub fn active_coordinates(
    traces: &Traces,
    timeline: &Timeline,
    j: usize,
    signal: Signal,
) -> Result<Vec<usize>, PlotError> {
    let values = traces.xyz(signal.column())?;
    Ok((0..3)
        .filter(|&i| {
            timeline
                .trials
                .iter()
                .flat_map(|&t| traces.rows(j, t))
                .any(|&r| values[i][r].abs() > ZERO)
        })
        .collect())
}

/// A panel of `signal` for `agents` over the timeline, or None when the
/// signal stays 0 for all of them. One agent: its colour for one
/// coordinate, the coordinate colours for several. Several agents: each
/// its colour, a further coordinate a lighter shade of it.
pub fn signal_panel(
    traces: &Traces,
    timeline: &Timeline,
    agents: &[usize],
    signal: Signal,
    x_label: &str,
) -> Result<Option<Panel>, PlotError> {
    let values = traces.xyz(signal.column())?;
    let mut series = Vec::new();
    let mut zero = Vec::new();
    for &j in agents {
        let active = active_coordinates(traces, timeline, j, signal)?;
        for i in 0..3 {
            if !active.contains(&i) {
                zero.push(COORDINATE_NAMES[i].to_string());
                continue;
            }
            let (colour, label) = if agents.len() == 1 {
                let colour = if active.len() == 1 {
                    AGENT_COLOUR[j]
                } else {
                    COORDINATE_COLOUR[i]
                };
                (colour, COORDINATE_NAMES[i].to_string())
            } else {
                let k = active.iter().position(|a| *a == i).unwrap_or(0);
                (
                    tint(AGENT_COLOUR[j], [0.0, 0.4, 0.65][k]),
                    format!("{}, {}", AGENT_NAMES[j], COORDINATE_NAMES[i]),
                )
            };
            series.push(Series::line(
                label,
                colour,
                Dash::Solid,
                timeline.points(traces, j, &values[i]),
            ));
        }
    }
    if series.is_empty() {
        return Ok(None);
    }
    let names: Vec<&str> = agents.iter().map(|&j| AGENT_NAMES[j]).collect();
    let y = Axis::fit(
        format!("{} [{}]", signal.symbol(), signal.unit()),
        series.iter().flat_map(|s| s.values(1)).chain([0.0]),
        signal.min_span(),
    );
    let mut panel = Panel::chart(
        format!("{}: {}", names.join(" and "), signal.title()),
        timeline.axis(x_label),
        y,
        series,
    );
    panel.markings = timeline.markings();
    if agents.len() == 1 && !zero.is_empty() {
        zero.dedup();
        panel.note = format!(
            "{} stay{} 0",
            zero.join(", "),
            if zero.len() == 1 { "s" } else { "" }
        );
    }
    Ok(Some(panel))
}

/// The touch signal Aₜ (Eq. 12) of `agents` as a strip: a bar at the
/// agent's row wherever it touches; None when no agent touches.
pub fn touch_strip(
    traces: &Traces,
    timeline: &Timeline,
    agents: &[usize],
    x_label: &str,
) -> Result<Option<Panel>, PlotError> {
    let touch = traces.column(columns::TOUCH)?;
    Ok(strip(
        traces,
        timeline,
        agents,
        x_label,
        &touch,
        |v| v > 0.5,
        format!("Touch {} = 1 (Eq. 12)", symbol::A_T),
    ))
}

/// The inhibition of `agents` as a strip (Eq. 15): a bar wherever η = 0,
/// the samples in which neither F nor D reaches the Hebbian rule (why
/// learning stops near an obstacle); None when no agent is ever inhibited.
pub fn inhibition_strip(
    traces: &Traces,
    timeline: &Timeline,
    agents: &[usize],
    x_label: &str,
) -> Result<Option<Panel>, PlotError> {
    let eta = traces.column(columns::ETA)?;
    Ok(strip(
        traces,
        timeline,
        agents,
        x_label,
        &eta,
        |v| v < 0.5,
        format!("Inhibited: {} = 0 (Eq. 15)", symbol::ETA),
    ))
}

/// A two-valued signal of `agents` as a strip: a bar at the agent's row
/// wherever `on` holds; None when it holds for no agent.
fn strip(
    traces: &Traces,
    timeline: &Timeline,
    agents: &[usize],
    x_label: &str,
    values: &[f64],
    on: impl Fn(f64) -> bool,
    title: String,
) -> Option<Panel> {
    let mut series = Vec::new();
    for (level, &j) in agents.iter().enumerate() {
        let points: Vec<(f64, f64)> = timeline
            .points(traces, j, values)
            .into_iter()
            .map(|(t, v)| {
                if on(v) {
                    (t, level as f64)
                } else {
                    (f64::NAN, f64::NAN)
                }
            })
            .collect();
        if points.iter().any(|p| p.1.is_finite()) {
            series.push(
                Series::line(AGENT_NAMES[j], AGENT_COLOUR[j], Dash::Solid, points)
                    .width(style::THICK_PT * 2.0),
            );
        }
    }
    if series.is_empty() {
        return None;
    }
    let mut y = Axis::linear("", -0.6..(agents.len() as f64 - 0.4));
    y.ticks = agents
        .iter()
        .enumerate()
        .map(|(k, &j)| (k as f64, AGENT_NAMES[j].to_string()))
        .collect();
    let mut panel = Panel::chart(title, timeline.axis(x_label), y, series);
    panel.markings = timeline.markings();
    Some(panel)
}

/// A panel holding only text (where a signal stays 0, say so in its place).
pub fn text_panel(text: impl Into<String>) -> Panel {
    let mut panel = Panel::chart(
        "",
        Axis::linear("", 0.0..1.0),
        Axis::linear("", 0.0..1.0),
        Vec::new(),
    );
    panel.kind = PanelKind::Text;
    panel.note = text.into();
    panel
}

/// The figure `signals.*` shows: D, F, uᴵ, ρ (rows) of P and Q (columns)
/// over the chosen trials laid end to end, and Aₜ of both below. A
/// signal that stays 0 is said in its place; an agent whose every signal
/// stays 0 (a rigid or replayed partner) gets no column.
pub fn figure(
    traces: &Traces,
    info: &RunInfo,
    selection: Option<&TrialSelection>,
) -> Result<Figure, PlotError> {
    let trials = traces.trials();
    let chosen = match selection {
        Some(s) => s.trials(trials),
        None => TrialSelection::default_for(trials),
    };
    if chosen.is_empty() {
        return Err(PlotError::Table(format!(
            "the selected trials are not in this run (it has trials 0 to {})",
            trials as i64 - 1
        )));
    }
    let timeline = Timeline::new(traces, chosen);
    let label = timeline.label();
    let mut grid: Vec<Vec<Option<Panel>>> = Vec::new();
    for (k, signal) in Signal::ALL.iter().enumerate() {
        let x_label = if k + 1 == Signal::ALL.len() {
            label.as_str()
        } else {
            ""
        };
        let mut row = Vec::new();
        for j in 0..2 {
            row.push(signal_panel(traces, &timeline, &[j], *signal, x_label)?);
        }
        grid.push(row);
    }
    let shown: Vec<usize> = (0..2)
        .filter(|&j| grid.iter().any(|row| row[j].is_some()))
        .collect();
    let mut rows = Vec::new();
    for (k, row) in grid.into_iter().enumerate() {
        if row.iter().all(Option::is_none) {
            continue;
        }
        let panels = shown
            .iter()
            .map(|&j| {
                row[j].clone().unwrap_or_else(|| {
                    text_panel(format!(
                        "{}: {} stays 0 over these trials",
                        AGENT_NAMES[j],
                        Signal::ALL[k].symbol()
                    ))
                })
            })
            .collect();
        rows.push(Row::of(3.6, panels));
    }
    if let Some(strip) = touch_strip(traces, &timeline, &[0, 1], &label)? {
        rows.push(Row::of(2.7, vec![strip]));
    }
    if let Some(strip) = inhibition_strip(traces, &timeline, &[0, 1], &label)? {
        rows.push(Row::of(2.7, vec![strip]));
    }
    let idle: Vec<&str> = (0..2)
        .filter(|j| !shown.contains(j))
        .map(|j| AGENT_NAMES[j])
        .collect();
    let mut caption = format!(
        "{}\n\nSignals of trials {} laid end to end (T0: the control trial), {} s each; a break mark (two strokes) on the time axis: trials left out there. Colour: the agent (P blue, Q vermillion) where a panel shows one coordinate; x bluish green, y reddish purple, z black where it shows several.",
        info.caption(),
        timeline
            .trials
            .iter()
            .map(|t| t.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        super::figure::short_number(timeline.trial_seconds),
    );
    if !idle.is_empty() {
        caption.push_str(&format!(
            " Not shown: {} (every signal stays 0: a rigid or replayed partner, or an agent that does not learn).",
            idle.join(", ")
        ));
    }
    let rows = if rows.is_empty() {
        vec![Row::of(
            2.0,
            vec![text_panel("every signal stays 0 for both agents")],
        )]
    } else {
        rows
    };
    Ok(Figure {
        name: super::SIGNALS.into(),
        title: info.title(),
        caption,
        width: if shown.len() == 2 {
            PrintWidth::TwoColumns
        } else {
            PrintWidth::OneColumn
        },
        rows,
    }
    .tidy())
}

/// [`figure`] of a run folder.
pub fn signals_figure(
    run_dir: &Path,
    title: &str,
    selection: Option<&TrialSelection>,
) -> Result<Figure, PlotError> {
    figure(
        &Traces::read(run_dir)?,
        &RunInfo::read(run_dir, title),
        selection,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trial_selections_parse_and_resolve() {
        let s = TrialSelection::parse("0-4,last").unwrap();
        assert_eq!(s.trials(20), vec![0, 1, 2, 3, 4, 19]);
        assert_eq!(s.trials(3), vec![0, 1, 2]);
        let s = TrialSelection::parse("0,last-2-last").unwrap();
        assert_eq!(s.trials(10), vec![0, 7, 8, 9]);
        assert!(TrialSelection::parse("a-3").unwrap_err().contains("`a`"));
        assert!(TrialSelection::parse("").is_err());
        assert_eq!(
            TrialSelection::default_for(100),
            vec![0, 1, 2, 3, 4, 98, 99]
        );
        assert_eq!(TrialSelection::default_for(6), vec![0, 1, 2, 3, 4, 5]);
    }
}
