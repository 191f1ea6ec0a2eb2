//! `signals.png`: D, F, u^I and ρ over selected trials laid end to end.

use std::path::{Path, PathBuf};

use super::chart::{Axis, Dash, Figure, Marking, PALETTE, Panel, Series, render};
use super::{PlotError, Table};
use crate::sim::{AGENT_NAMES, COORDINATE_NAMES};
use crate::tables::{SAMPLE_SECONDS, columns};

/// Line style of coordinates x, y, z (colour and dash both differ, so a
/// line under another still shows).
const COORDINATE_DASH: [Dash; 3] = [Dash::Solid, Dash::Dashed, Dash::Dotted];

/// Which trials `signals.png` shows: a list of ranges, `last` for the final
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

/// The figure `signals.png` shows, from `traces.parquet`: D, F, u^I and ρ
/// (rows) of P and Q (columns) over the chosen trials laid end to end, each
/// trial 5 s wide with a dashed boundary and its number; one line per
/// coordinate (x solid, y dashed, z dotted), coordinates that stay 0 named
/// in the panel's note.
pub fn signals_figure(
    run_dir: &Path,
    title: &str,
    selection: Option<&TrialSelection>,
) -> Result<Figure, PlotError> {
    let table = Table::read(&run_dir.join("traces.parquet"))?;
    let trial = table.floats(columns::TRIAL)?;
    let sample = table.floats(columns::SAMPLE)?;
    let agent = table.strings(columns::AGENT)?;
    let samples_per_trial = sample.iter().copied().fold(0.0, f64::max) + 1.0;
    let trials = trial.iter().copied().fold(-1.0, f64::max) as i64 + 1;
    let chosen = match selection {
        Some(s) => s.trials(trials.max(0) as usize),
        None => TrialSelection::default_for(trials.max(0) as usize),
    };
    if chosen.is_empty() {
        return Err(PlotError::Table(format!(
            "{}: the selected trials are not in this run (it has trials 0..{})",
            run_dir.display(),
            trials - 1
        )));
    }
    let slot = |t: f64| chosen.iter().position(|c| *c as f64 == t);
    let trial_seconds = samples_per_trial * SAMPLE_SECONDS;
    let time =
        |r: usize| slot(trial[r]).map(|k| k as f64 * trial_seconds + sample[r] * SAMPLE_SECONDS);
    let markings: Vec<Marking> = chosen
        .iter()
        .enumerate()
        .map(|(k, t)| Marking {
            x: k as f64 * trial_seconds,
            text: if *t == 0 {
                "control".into()
            } else {
                format!("trial {t}")
            },
        })
        .collect();
    let signals = [
        (
            columns::DISPLACEMENT,
            "Displacement D (Eq. 15)",
            "D [cm]",
            0.5,
        ),
        (columns::FORCE, "Force sensor F (Eq. 16)", "F [N]", 0.05),
        (
            columns::INTERACTION,
            "Interaction output uᴵ (Eq. 17)",
            "uᴵ [cm/sample²]",
            1e-3,
        ),
        (
            columns::RHO,
            "Interaction weight ρ (Eq. 18)",
            "ρ [cm/(sample²·N)]",
            1e-3,
        ),
    ];
    let total = chosen.len() as f64 * trial_seconds;
    let gaps = chosen.windows(2).any(|w| w[1] != w[0] + 1);
    let x_label = if gaps {
        "time within the trials shown [s]; trials left out between the dashed lines"
    } else {
        "time within the trials shown [s]"
    };
    let mut panels = Vec::new();
    for (row, (column, caption, unit, min_span)) in signals.iter().enumerate() {
        let values = table.float_columns(columns::xyz(column))?;
        for name in AGENT_NAMES.iter() {
            let rows: Vec<(usize, f64)> = (0..table.height())
                .filter(|&r| agent[r] == *name)
                .filter_map(|r| time(r).map(|t| (r, t)))
                .collect();
            let mut series = Vec::new();
            let mut zero = Vec::new();
            for (i, c) in COORDINATE_NAMES.iter().enumerate() {
                // A NaN at each trial's start breaks the line between trials.
                let mut points = Vec::with_capacity(rows.len() + chosen.len());
                for (k, &(r, t)) in rows.iter().enumerate() {
                    if k > 0 && trial[rows[k - 1].0] != trial[r] {
                        points.push((f64::NAN, f64::NAN));
                    }
                    points.push((t, values[i][r]));
                }
                if points.iter().all(|p| !p.1.is_finite() || p.1 == 0.0) {
                    zero.push(*c);
                } else {
                    let mut s = Series::line(*c, PALETTE[2 + i], COORDINATE_DASH[i], points);
                    s.width = 1 + u32::from(i == 0);
                    series.push(s);
                }
            }
            let y = Axis::fit(
                *unit,
                series
                    .iter()
                    .flat_map(|s| s.points.iter().map(|p| p.1))
                    .chain([0.0]),
                *min_span,
            );
            panels.push(Panel {
                title: format!("{name}: {caption}"),
                x: Axis::linear(
                    if row + 1 == signals.len() {
                        x_label
                    } else {
                        ""
                    },
                    0.0..total,
                ),
                y,
                series,
                markings: markings.clone(),
                note: match zero.len() {
                    0 => String::new(),
                    3 => "x, y and z stay 0".into(),
                    _ => format!(
                        "{} stay{} 0",
                        zero.join(", "),
                        if zero.len() == 1 { "s" } else { "" }
                    ),
                },
            });
        }
    }
    Ok(Figure {
        title: format!(
            "{title}: signals of trials {}",
            chosen
                .iter()
                .map(|t| t.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        size: (1800, 1300),
        grid: (signals.len(), 2),
        panels,
    }
    .tidy())
}

/// `signals.png` from `traces.parquet` ([`signals_figure`]).
pub fn plot_signals(
    run_dir: &Path,
    title: &str,
    selection: Option<&TrialSelection>,
) -> Result<PathBuf, PlotError> {
    render(
        &signals_figure(run_dir, title, selection)?,
        &run_dir.join("signals.png"),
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
