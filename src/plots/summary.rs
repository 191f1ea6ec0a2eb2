//! `summary.png` of a sweep: trials to learn with confidence intervals,
//! converged fraction and peak force against the grid.

use std::path::{Path, PathBuf};

use super::chart::{Axis, Dash, Figure, Marker, PALETTE, Panel, Series, render};
use super::learning::AGENT_DASH;
use super::{PlotError, Table};
use crate::sim::AGENT_NAMES;
use crate::tables::columns;

/// The rows of one (agent, value of the second grid axis) line.
struct Line {
    agent: usize,
    family: usize,
    rows: Vec<usize>,
}

/// The figure `summary.png` shows, from `summary.parquet` alone (its
/// metadata names the grid axes and the log-x option), against the first
/// grid axis, one line per learning agent and value of a second axis:
/// - trials to learn, censoring-aware: the restricted mean E[min(T, τ)]
///   with its 95 % interval (sessions that did not converge count τ); a
///   filled dot where at least half the sessions converged (the median is
///   known), an open ring where fewer did, a cross where none did (then the
///   mean is τ itself); agents that cannot learn are left out and named;
/// - the converged share with its Clopper–Pearson 95 % interval;
/// - the peak spring force before (control trial) and after learning, mean
///   and 95 % interval over the same sessions; the pair's force, so P = Q
///   is drawn once;
/// - touch samples per session before and after learning, per agent;
/// - with adaptive replicates, the sessions each cell used.
///
/// The x axis ticks at the grid values, logarithmic on every panel when the
/// manifest asks (`sweep.plot.log_x`).
pub fn summary_figure(run_dir: &Path, title: &str) -> Result<Figure, PlotError> {
    let sweep = SweepTable::read(run_dir)?;
    let table = &sweep.table;
    let get = |name: &str| table.floats(name);
    let (n, converged, not_learning) = (
        get(columns::N)?,
        get(columns::N_CONVERGED)?,
        get(columns::N_NOT_LEARNING)?,
    );
    let restricted = [
        get(columns::RESTRICTED_MEAN)?,
        get(columns::RESTRICTED_MEAN_LOW)?,
        get(columns::RESTRICTED_MEAN_HIGH)?,
    ];
    let median = get(columns::KM_MEDIAN)?;
    let share = [
        get(columns::CONVERGED_FRACTION)?,
        get(columns::CONVERGED_FRACTION_LOW)?,
        get(columns::CONVERGED_FRACTION_HIGH)?,
    ];
    let horizon = get(columns::RESTRICTED_TO)?;
    let learns = |r: usize| n[r] > not_learning[r];
    let x = &sweep.x;
    let mut trials = Vec::new();
    let mut fraction_series = Vec::new();
    let (mut rings, mut crosses) = (Vec::new(), Vec::new());
    let mut idle: Vec<String> = Vec::new();
    let mut unestimated: Vec<String> = Vec::new();
    for line in &sweep.lines {
        let rows: Vec<usize> = line.rows.iter().copied().filter(|&r| learns(r)).collect();
        if rows.is_empty() {
            idle.push(sweep.label(line));
            continue;
        }
        let mut mean = Series::line(
            sweep.label(line),
            sweep.colour(line),
            AGENT_DASH[line.agent],
            Vec::new(),
        );
        mean.marker = Marker::Dot;
        let mut part = Series::line("", sweep.colour(line), Dash::None, Vec::new());
        part.marker = Marker::Ring;
        for &r in &rows {
            // A mean is drawn with its interval or not at all.
            if !(restricted[1][r].is_finite() && restricted[2][r].is_finite()) {
                unestimated.push(format!("{} at {}", sweep.label(line), sweep.x_text(r)));
                mean.points.push((x[r], f64::NAN));
                continue;
            }
            mean.points.push((x[r], restricted[0][r]));
            mean.error_bars
                .push((x[r], restricted[1][r], restricted[2][r]));
            if converged[r] == 0.0 {
                crosses.push((x[r], restricted[0][r]));
            } else if median[r].is_nan() {
                part.points.push((x[r], restricted[0][r]));
            }
        }
        rings.push(part);
        trials.push(mean);
        let mut s = Series::line(
            sweep.label(line),
            sweep.colour(line),
            AGENT_DASH[line.agent],
            rows.iter().map(|&r| (x[r], share[0][r])).collect(),
        );
        s.marker = Marker::Dot;
        s.error_bars = rows
            .iter()
            .map(|&r| (x[r], share[1][r], share[2][r]))
            .filter(|e| e.1.is_finite() && e.2.is_finite())
            .collect();
        fraction_series.push(s);
    }
    let any_ring = rings.iter().any(|s| !s.points.is_empty());
    trials.extend(rings.into_iter().filter(|s| !s.points.is_empty()));
    if any_ring {
        let mut ring = Series::line(
            "fewer than half converged",
            (80, 80, 80),
            Dash::None,
            Vec::new(),
        );
        ring.marker = Marker::Ring;
        trials.push(ring);
    }
    if !crosses.is_empty() {
        let mut cross = Series::line("none converged (= τ)", (80, 80, 80), Dash::None, crosses);
        cross.marker = Marker::Cross;
        trials.push(cross);
    }
    let tau = horizon.iter().copied().find(|t| t.is_finite());
    let trial_values = trials.iter().flat_map(|s| {
        s.points
            .iter()
            .map(|p| p.1)
            .chain(s.error_bars.iter().flat_map(|e| [e.1, e.2]))
    });
    let mut note = format!(
        "sessions that did not converge\ncount τ = {} (cap − window)",
        tau.map_or("-".into(), super::chart::short_number)
    );
    if !idle.is_empty() {
        note.push_str(&format!("\nnot learning, not shown:\n{}", idle.join(", ")));
    }
    if !unestimated.is_empty() {
        let shown: Vec<String> = unestimated.iter().take(4).cloned().collect();
        note.push_str(&format!(
            "\nno estimate (fewer than 2\nsessions at risk): {}{}",
            shown.join(", "),
            if unestimated.len() > 4 { ", …" } else { "" }
        ));
    }
    let force = sweep.before_after(
        [columns::PEAK_FORCE_MEANS[0], columns::PEAK_FORCE_MEANS[1]],
        true,
    )?;
    let touches = sweep.before_after(
        [
            columns::TOUCH_SAMPLES_MEANS[0],
            columns::TOUCH_SAMPLES_MEANS[1],
        ],
        false,
    )?;
    let values = |series: &[Series]| -> Vec<f64> {
        series
            .iter()
            .flat_map(|s| {
                s.points
                    .iter()
                    .map(|p| p.1)
                    .chain(s.error_bars.iter().flat_map(|e| [e.1, e.2]))
                    .collect::<Vec<_>>()
            })
            .chain([0.0])
            .collect()
    };
    let adaptive = adaptive_panel(
        table,
        &sweep.lines,
        x,
        &|| sweep.x_axis(),
        &|l| sweep.colour(l),
        &sweep.families,
    )?;
    let mut panels = vec![
        Panel {
            title: "Trials to learn (censoring-aware): restricted mean to τ, 95 % CI".into(),
            x: sweep.x_axis(),
            y: Axis::fit("learning trials", trial_values.chain([0.0]), 1.0),
            series: trials,
            markings: Vec::new(),
            note,
        },
        Panel {
            title: "Converged share of the learning sessions, 95 % CI (Clopper–Pearson)".into(),
            x: sweep.x_axis(),
            y: Axis::fraction("converged / learning sessions"),
            series: fraction_series,
            markings: Vec::new(),
            note: String::new(),
        },
        Panel {
            title: "Peak spring force before and after learning: mean, 95 % CI".into(),
            x: sweep.x_axis(),
            y: Axis::fit("max ‖F^S‖ [N]", values(&force).into_iter(), 0.05),
            series: force,
            markings: Vec::new(),
            note: "the same sessions before and after\n(those that did not diverge);\nthe spring acts on P and Q alike".into(),
        },
        Panel {
            title: "Touch samples per session before and after learning: mean, 95 % CI".into(),
            x: sweep.x_axis(),
            y: Axis::fit("samples with A_T = 1", values(&touches).into_iter(), 1.0),
            series: touches,
            markings: Vec::new(),
            note: "the same sessions before and after".into(),
        },
    ];
    panels.extend(adaptive);
    let rows = panels.len();
    Ok(Figure {
        title: title.to_string(),
        size: (1500, 420 * rows as u32),
        grid: (rows, 1),
        panels,
    }
    .tidy())
}

/// A series' points, (x, y).
type Points = Vec<(f64, f64)>;
/// A series' error bars, (x, low, high).
type ErrorBars = Vec<(f64, f64, f64)>;

/// A sweep's `summary.parquet` read for plotting: the rows grouped into
/// lines (agent × value of the second grid axis), the x of each row and
/// how to label and colour a line.
struct SweepTable {
    table: Table,
    /// x of each row: the first axis's value, or the cell's position.
    x: Vec<f64>,
    /// The first axis's values as text, when they are not numbers.
    x_labels: Option<Vec<String>>,
    x_name: String,
    log_x: bool,
    /// The values of the second axis ("k = 0.5"), one per family.
    families: Vec<String>,
    lines: Vec<Line>,
}

impl SweepTable {
    fn read(run_dir: &Path) -> Result<Self, PlotError> {
        let summary_path = run_dir.join("summary.parquet");
        let table = Table::read(&summary_path)?;
        let metadata = crate::tables::read_parquet_metadata(&summary_path)
            .map_err(|e| PlotError::Table(e.to_string()))?;
        let meta = |key: &str| {
            metadata
                .iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.clone())
        };
        let axes: Vec<String> = meta("idmp.grid_axes")
            .and_then(|v| serde_json::from_str(&v).ok())
            .unwrap_or_default();
        let log_x = meta("idmp.log_x").is_some_and(|v| v == "true");
        let rows = table.height();
        let agent: Vec<usize> = table
            .strings(columns::AGENT)?
            .iter()
            .map(|a| usize::from(a == "Q"))
            .collect();
        let (x, x_labels): (Vec<f64>, Option<Vec<String>>) = match axes.first() {
            Some(name) => match table.floats(name) {
                Ok(v) => (v, None),
                Err(_) => {
                    let text = table.strings(name)?;
                    let mut distinct: Vec<String> = Vec::new();
                    let x = text
                        .iter()
                        .map(|t| match distinct.iter().position(|d| d == t) {
                            Some(k) => k as f64,
                            None => {
                                distinct.push(t.clone());
                                (distinct.len() - 1) as f64
                            }
                        })
                        .collect();
                    (x, Some(distinct))
                }
            },
            None => (vec![0.0; rows], None),
        };
        let family_text: Vec<String> = match axes.get(1) {
            Some(name) => match table.floats(name) {
                Ok(v) => v
                    .iter()
                    .map(|f| format!("{name} = {}", super::chart::short_number(*f)))
                    .collect(),
                Err(_) => table
                    .strings(name)?
                    .iter()
                    .map(|s| format!("{name} = {s}"))
                    .collect(),
            },
            None => vec![String::new(); rows],
        };
        let mut families: Vec<String> = Vec::new();
        let mut lines: Vec<Line> = Vec::new();
        for r in 0..rows {
            let family = match families.iter().position(|f| *f == family_text[r]) {
                Some(k) => k,
                None => {
                    families.push(family_text[r].clone());
                    families.len() - 1
                }
            };
            match lines
                .iter_mut()
                .find(|l| l.agent == agent[r] && l.family == family)
            {
                Some(line) => line.rows.push(r),
                None => lines.push(Line {
                    agent: agent[r],
                    family,
                    rows: vec![r],
                }),
            }
        }
        let units: std::collections::BTreeMap<String, String> = meta(crate::tables::UNITS_KEY)
            .and_then(|v| serde_json::from_str(&v).ok())
            .unwrap_or_default();
        let x_name = match axes.first() {
            Some(name) => axis_label(name, units.get(name).map(String::as_str).unwrap_or("")),
            None => "(no grid axis)".into(),
        };
        Ok(Self {
            table,
            x,
            x_labels,
            x_name,
            log_x,
            families,
            lines,
        })
    }

    fn x_axis(&self) -> Axis {
        let mut axis = Axis::at_values(self.x_name.clone(), &self.x, self.log_x);
        if let Some(text) = &self.x_labels {
            for (k, t) in axis.ticks.iter_mut().enumerate() {
                t.1 = text.get(k).map(|s| abbreviate(s)).unwrap_or_default();
            }
        }
        axis
    }

    /// Row `r`'s x as text (its grid value).
    fn x_text(&self, r: usize) -> String {
        match &self.x_labels {
            Some(text) => abbreviate(&text[self.x[r] as usize]),
            None => super::chart::short_number(self.x[r]),
        }
    }

    fn colour(&self, line: &Line) -> (u8, u8, u8) {
        if self.families.len() > 1 {
            PALETTE[line.family % PALETTE.len()]
        } else {
            PALETTE[line.agent]
        }
    }

    fn label(&self, line: &Line) -> String {
        if self.families[line.family].is_empty() {
            AGENT_NAMES[line.agent].to_string()
        } else {
            format!(
                "{}, {}",
                AGENT_NAMES[line.agent], self.families[line.family]
            )
        }
    }

    /// Before (dotted, rings) and after (solid, dots) series of a paired
    /// mean with its interval, `names` = [[control mean, low, high], [final
    /// …]], per line; with `pair`, P's and Q's equal lines (the pair's
    /// spring force) are drawn once as "P = Q".
    fn before_after(&self, names: [[&str; 3]; 2], pair: bool) -> Result<Vec<Series>, PlotError> {
        let read = |[m, l, h]: [&str; 3]| -> Result<[Vec<f64>; 3], PlotError> {
            Ok([
                self.table.floats(m)?,
                self.table.floats(l)?,
                self.table.floats(h)?,
            ])
        };
        let phases = [read(names[0])?, read(names[1])?];
        let x = &self.x;
        let mut series = Vec::new();
        for (family, name) in self.families.iter().enumerate() {
            let of = |j: usize, values: &[Vec<f64>; 3]| -> (Points, ErrorBars) {
                let rows: Vec<usize> = self
                    .lines
                    .iter()
                    .filter(|l| l.family == family && l.agent == j)
                    .flat_map(|l| l.rows.iter().copied())
                    .collect();
                (
                    rows.iter().map(|&r| (x[r], values[0][r])).collect(),
                    rows.iter()
                        .map(|&r| (x[r], values[1][r], values[2][r]))
                        .filter(|e| e.1.is_finite() && e.2.is_finite())
                        .collect(),
                )
            };
            let equal = |a: &[(f64, f64)], b: &[(f64, f64)]| {
                a.len() == b.len()
                    && a.iter()
                        .zip(b)
                        .all(|(p, q)| p.0 == q.0 && (p.1 == q.1 || p.1.is_nan() && q.1.is_nan()))
            };
            let same = pair
                && phases
                    .iter()
                    .all(|values| equal(&of(0, values).0, &of(1, values).0));
            let agents: Vec<usize> = if same { vec![0] } else { vec![0, 1] };
            for j in agents {
                let who = if same {
                    "P = Q".to_string()
                } else {
                    AGENT_NAMES[j].to_string()
                };
                let suffix = if name.is_empty() {
                    String::new()
                } else {
                    format!(", {name}")
                };
                let colour = if self.families.len() > 1 {
                    PALETTE[family % PALETTE.len()]
                } else {
                    PALETTE[j]
                };
                for (phase, values) in phases.iter().enumerate() {
                    let (points, bars) = of(j, values);
                    let (text, dash, marker) = if phase == 0 {
                        ("control", Dash::Dotted, Marker::Ring)
                    } else {
                        ("after learning", Dash::Solid, Marker::Dot)
                    };
                    let mut s = Series::line(format!("{who} {text}{suffix}"), colour, dash, points);
                    s.marker = marker;
                    s.error_bars = bars;
                    series.push(s);
                }
            }
        }
        Ok(series)
    }
}

/// With adaptive replicates (`adaptive_stop` not null): the sessions each
/// cell used, with a cross where the cell stopped at `max` without the
/// target and a ring where it stopped as futile. The count is the cell's,
/// so one line per value of the second axis (P's rows).
fn adaptive_panel(
    table: &Table,
    lines: &[Line],
    x: &[f64],
    x_axis: &dyn Fn() -> Axis,
    colour: &dyn Fn(&Line) -> (u8, u8, u8),
    families: &[String],
) -> Result<Option<Panel>, PlotError> {
    let stop = table.optional_strings(columns::ADAPTIVE_STOP)?;
    if stop.iter().all(Option::is_none) {
        return Ok(None);
    }
    let n = table.floats(columns::N)?;
    let (half, target) = (
        table.floats(columns::ADAPTIVE_HALF_WIDTH)?,
        table.floats(columns::TARGET_HALF_WIDTH)?,
    );
    let mut series = Vec::new();
    let (mut at_max, mut futile) = (Vec::new(), Vec::new());
    for line in lines.iter().filter(|l| l.agent == 0) {
        let name = if families.len() > 1 {
            families[line.family].clone()
        } else {
            "sessions used".to_string()
        };
        let mut used = Series::line(
            name,
            colour(line),
            Dash::Solid,
            line.rows.iter().map(|&r| (x[r], n[r])).collect(),
        );
        used.marker = Marker::Dot;
        series.push(used);
        for &r in &line.rows {
            match stop[r].as_deref() {
                Some("max") => at_max.push((x[r], n[r])),
                Some("futile") => futile.push((x[r], n[r])),
                _ => {}
            }
        }
    }
    for (points, label, marker) in [
        (at_max, "at max, target not met", Marker::Cross),
        (futile, "futile: hardly any converge", Marker::Ring),
    ] {
        if !points.is_empty() {
            let mut s = Series::line(label, (80, 80, 80), Dash::None, points);
            s.marker = marker;
            series.push(s);
        }
    }
    let widest = half
        .iter()
        .zip(&target)
        .filter(|(h, t)| h.is_finite() && t.is_finite())
        .map(|(h, t)| h / t)
        .fold(f64::NAN, f64::max);
    let most = n.iter().copied().fold(1.0, f64::max);
    let mut note = format!(
        "dot: every learning agent's\n{:.0} % half width within the target",
        crate::stats::ADAPTIVE_LEVEL * 100.0
    );
    if widest.is_finite() {
        note.push_str(&format!("\nwidest achieved / target: {widest:.2}"));
    }
    Ok(Some(Panel {
        title: "Adaptive replicates: sessions each cell used".into(),
        x: x_axis(),
        y: Axis::counts("sessions", most),
        series,
        markings: Vec::new(),
        note,
    }))
}

/// An axis column as a label: its symbol where the column is named after
/// one (`mu` → μ), and its unit unless dimensionless.
fn axis_label(name: &str, unit: &str) -> String {
    let symbol = match name {
        "mu" => "μ",
        "k" => "k",
        "alpha" => "α",
        "beta" => "β",
        "rho" => "ρ",
        other => other,
    };
    match unit {
        "" | "1" => symbol.to_string(),
        unit => format!("{symbol} [{unit}]"),
    }
}

/// A grid value's label, cut to 16 characters.
fn abbreviate(text: &str) -> String {
    match text.char_indices().nth(16) {
        Some((cut, _)) => format!("{}…", &text[..cut]),
        None => text.to_string(),
    }
}

/// `summary.png` from `summary.parquet` ([`summary_figure`]).
pub fn plot_sweep(run_dir: &Path, title: &str) -> Result<Vec<PathBuf>, PlotError> {
    let title = super::manifest_title(run_dir).unwrap_or_else(|| title.to_string());
    Ok(vec![
        render(
            &summary_figure(run_dir, &title)?,
            &run_dir.join("summary.png"),
        )?,
        render(
            &distributions_figure(run_dir, &title)?,
            &run_dir.join("distributions.png"),
        )?,
        render(
            &super::survival_figure(run_dir, &title)?,
            &run_dir.join("survival.png"),
        )?,
    ])
}

/// The figure `distributions.png` shows, from `summary.parquet`: per grid
/// cell (x, labelled with its values) and agent (P left, Q right) a box of
/// the converged sessions' trials-to-learn (q1 to q3, the median across it,
/// whiskers to min and max), and below, on the same x, the share of the
/// cell's sessions that did not converge (capped or diverged), so a box over
/// few survivors is seen as such.
pub fn distributions_figure(run_dir: &Path, title: &str) -> Result<Figure, PlotError> {
    let summary_path = run_dir.join("summary.parquet");
    let table = Table::read(&summary_path)?;
    let metadata = crate::tables::read_parquet_metadata(&summary_path)
        .map_err(|e| PlotError::Table(e.to_string()))?;
    let axes: Vec<String> = metadata
        .iter()
        .find(|(k, _)| k == "idmp.grid_axes")
        .and_then(|(_, v)| serde_json::from_str(v).ok())
        .unwrap_or_default();
    let rows = table.height();
    let agent: Vec<usize> = table
        .strings(columns::AGENT)?
        .iter()
        .map(|a| usize::from(a == "Q"))
        .collect();
    let get = |name: &str| table.floats(name);
    let (min, q1, median, q3, max) = (
        get(columns::CONVERGED_MIN)?,
        get(columns::CONVERGED_Q1)?,
        get(columns::CONVERGED_MEDIAN)?,
        get(columns::CONVERGED_Q3)?,
        get(columns::CONVERGED_MAX)?,
    );
    let (n, converged, not_learning) = (
        get(columns::N)?,
        get(columns::N_CONVERGED)?,
        get(columns::N_NOT_LEARNING)?,
    );
    // The cell's label: its grid values.
    let values: Vec<Vec<String>> = axes
        .iter()
        .map(|name| {
            table
                .floats(name)
                .map(|v| v.iter().map(|f| super::chart::short_number(*f)).collect())
                .or_else(|_| {
                    table
                        .strings(name)
                        .map(|s| s.iter().map(|t| abbreviate(t)).collect())
                })
        })
        .collect::<Result<_, _>>()?;
    let cells = rows / 2;
    let every = cells.div_ceil(16).max(1);
    let ticks: Vec<(f64, String)> = (0..cells)
        .step_by(every)
        .map(|k| {
            (
                k as f64,
                values
                    .iter()
                    .map(|v| v[2 * k].clone())
                    .collect::<Vec<_>>()
                    .join(", "),
            )
        })
        .collect();
    let x_label = if axes.is_empty() {
        "(no grid axis)".to_string()
    } else {
        format!("grid cell: {}", axes.join(", "))
    };
    let x_axis = || Axis {
        ticks: ticks.clone(),
        ..Axis::linear(x_label.clone(), -0.6..(cells as f64 - 0.4))
    };
    let half = 0.13;
    let mut boxes = Vec::new();
    let mut lost = Vec::new();
    let idle: Vec<&str> = AGENT_NAMES
        .iter()
        .enumerate()
        .filter(|(j, _)| (0..rows).all(|r| agent[r] != *j || n[r] <= not_learning[r]))
        .map(|(_, name)| *name)
        .collect();
    for j in 0..2 {
        let mut outline = Series::line(AGENT_NAMES[j], PALETTE[j], Dash::Solid, Vec::new());
        let mut middle = Series::line("", PALETTE[j], Dash::Solid, Vec::new());
        middle.width = 3;
        let mut share = Series::line(AGENT_NAMES[j], PALETTE[j], Dash::None, Vec::new());
        share.marker = if j == 0 { Marker::Dot } else { Marker::Ring };
        for r in (0..rows).filter(|&r| agent[r] == j && n[r] > not_learning[r]) {
            let x = (r / 2) as f64 + if j == 0 { -0.2 } else { 0.2 };
            share
                .points
                .push((x, 1.0 - converged[r] / (n[r] - not_learning[r])));
            if !median[r].is_finite() {
                continue;
            }
            let gap = (f64::NAN, f64::NAN);
            outline.points.extend([
                (x - half, q1[r]),
                (x + half, q1[r]),
                (x + half, q3[r]),
                (x - half, q3[r]),
                (x - half, q1[r]),
                gap,
                (x, min[r]),
                (x, q1[r]),
                gap,
                (x, q3[r]),
                (x, max[r]),
                gap,
                (x - half * 0.5, min[r]),
                (x + half * 0.5, min[r]),
                gap,
                (x - half * 0.5, max[r]),
                (x + half * 0.5, max[r]),
                gap,
            ]);
            middle
                .points
                .extend([(x - half, median[r]), (x + half, median[r]), gap]);
        }
        boxes.extend([outline, middle]);
        lost.push(share);
    }
    let y_values: Vec<f64> = boxes
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .chain([0.0])
        .collect();
    let panels = vec![
        Panel {
            title: "Trials to learn given convergence: quartiles, median, min and max".into(),
            x: x_axis(),
            y: Axis::fit("learning trials", y_values.into_iter(), 1.0),
            series: boxes,
            markings: Vec::new(),
            note: format!(
                "converged sessions only: biased\nlow where sessions are censored\n(see the share below);\nbox: q1 to q3, bar: median,\nwhiskers: min and max{}",
                if idle.is_empty() {
                    String::new()
                } else {
                    format!("\nnot learning, not shown: {}", idle.join(", "))
                }
            ),
        },
        Panel {
            title: "Share of the learning sessions that did not converge (capped or diverged)"
                .into(),
            x: x_axis(),
            y: Axis::fraction("not converged / sessions"),
            series: lost,
            markings: Vec::new(),
            note: String::new(),
        },
    ];
    Ok(Figure {
        title: title.to_string(),
        size: (1500, 1050),
        grid: (2, 1),
        panels,
    }
    .tidy())
}
