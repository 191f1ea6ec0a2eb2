//! `summary.*` and `distributions.*` of a sweep, from `summary.parquet`
//! alone (its metadata names the grid axes, their units and the log-x
//! option). A two-axis grid is drawn as heat maps; any other as lines
//! against the first axis, one per learning agent and combination of the
//! other axes, error bars dodged, cells where none converged or sessions
//! diverged marked above the data (never at a value they do not have).

use std::path::Path;

use super::figure::{
    Axis, CellMark, Dash, Figure, Flag, FlagKind, HeatMap, Marker, Panel, Role, Row, Series, Shape,
    short_number,
};
use super::style::{self, AGENT_COLOUR, NEUTRAL, Phase, PrintWidth, Rgb, axis_symbol};
use super::{PlotError, RunInfo, Table};
use crate::sim::AGENT_NAMES;
use crate::tables::columns;

/// Most cells a panel of `distributions.*` draws side by side.
const MAX_BOX_CELLS: usize = 24;

/// Spacing of dodged series, share of the x axis.
pub const DODGE: f64 = 0.012;

/// The rows of one (agent, family) line: a family is one combination of
/// the values of the grid axes after the first.
struct Line {
    agent: usize,
    family: usize,
    rows: Vec<usize>,
}

/// A sweep's `summary.parquet` read for plotting.
pub(super) struct SweepTable {
    pub(super) table: Table,
    /// The grid axes' column names.
    pub(super) axes: Vec<String>,
    /// Units of the axes.
    units: std::collections::BTreeMap<String, String>,
    /// x of each row: the first axis's value, or its position among the
    /// first axis's text values.
    x: Vec<f64>,
    /// The first axis's values as text, when they are not numbers.
    x_labels: Option<Vec<String>>,
    log_x: bool,
    /// The families' labels ("k = 0.5"), in order of first appearance.
    families: Vec<String>,
    /// Agent index of each row.
    pub(super) agent: Vec<usize>,
    lines: Vec<Line>,
}

impl SweepTable {
    pub(super) fn read(run_dir: &Path) -> Result<Self, PlotError> {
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
        let units = meta(crate::tables::UNITS_KEY)
            .and_then(|v| serde_json::from_str(&v).ok())
            .unwrap_or_default();
        let rows = table.height();
        let agent = table.agents()?;
        let (x, x_labels) = match axes.first() {
            Some(name) => match table.floats(name) {
                Ok(v) => (v, None),
                Err(_) => {
                    let (index, distinct) = distinct(&table.strings(name)?);
                    (index.iter().map(|k| *k as f64).collect(), Some(distinct))
                }
            },
            None => (vec![0.0; rows], None),
        };
        let other: Vec<Vec<String>> = axes
            .iter()
            .skip(1)
            .map(|name| table.texts(name))
            .collect::<Result<_, _>>()?;
        let family_text: Vec<String> = (0..rows)
            .map(|r| {
                axes.iter()
                    .skip(1)
                    .zip(&other)
                    .map(|(name, v)| format!("{} = {}", axis_symbol(name), abbreviate(&v[r])))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .collect();
        let (family, families) = distinct(&family_text);
        let mut lines: Vec<Line> = Vec::new();
        for r in 0..rows {
            match lines
                .iter_mut()
                .find(|l| l.agent == agent[r] && l.family == family[r])
            {
                Some(line) => line.rows.push(r),
                None => lines.push(Line {
                    agent: agent[r],
                    family: family[r],
                    rows: vec![r],
                }),
            }
        }
        Ok(Self {
            table,
            axes,
            units,
            x,
            x_labels,
            log_x,
            families,
            agent,
            lines,
        })
    }

    /// Axis `name`'s label: its symbol and unit.
    pub(super) fn axis_label(&self, name: &str) -> String {
        let symbol = axis_symbol(name);
        match self.units.get(name).map(String::as_str).unwrap_or("") {
            "" | "1" => symbol.to_string(),
            unit => format!("{symbol} [{unit}]"),
        }
    }

    fn x_axis(&self) -> Axis {
        let name = match self.axes.first() {
            Some(name) => self.axis_label(name),
            None => "(no grid axis)".into(),
        };
        let mut axis = Axis::at_values(name, &self.x, self.log_x && self.x_labels.is_none());
        if let Some(text) = &self.x_labels {
            for t in axis.ticks.iter_mut() {
                t.1 = text
                    .get(t.0 as usize)
                    .map(|s| abbreviate(s))
                    .unwrap_or_default();
            }
        }
        axis
    }

    /// Colour of a line: its agent's when there is one family, else its
    /// family's (the agent then told by the marker).
    fn colour(&self, agent: usize, family: usize) -> Rgb {
        if self.families.len() > 1 {
            style::family_colour(family)
        } else {
            AGENT_COLOUR[agent]
        }
    }

    fn marker(agent: usize) -> Marker {
        [Marker::Dot, Marker::Square][agent.min(1)]
    }

    fn label(&self, agent: usize, family: usize) -> String {
        let f = &self.families[family];
        if f.is_empty() {
            AGENT_NAMES[agent].to_string()
        } else {
            format!("{}, {f}", AGENT_NAMES[agent])
        }
    }
}

/// Index of each value among the distinct values (in first-seen order),
/// and the distinct values.
fn distinct(values: &[String]) -> (Vec<usize>, Vec<String>) {
    let mut seen: Vec<String> = Vec::new();
    let index = values
        .iter()
        .map(|v| match seen.iter().position(|d| d == v) {
            Some(k) => k,
            None => {
                seen.push(v.clone());
                seen.len() - 1
            }
        })
        .collect();
    (index, seen)
}

/// A grid value's label, cut to 16 characters.
fn abbreviate(text: &str) -> String {
    match text.char_indices().nth(16) {
        Some((cut, _)) => format!("{}…", &text[..cut]),
        None => text.to_string(),
    }
}

/// Columns of a mean with its interval.
type Triple<'a> = [&'a str; 3];

/// The summary's numbers a panel needs, read once.
struct Columns {
    n: Vec<f64>,
    converged: Vec<f64>,
    diverged: Vec<f64>,
    not_learning: Vec<f64>,
}

impl Columns {
    fn read(table: &Table) -> Result<Self, PlotError> {
        Ok(Self {
            n: table.floats(columns::N)?,
            converged: table.floats(columns::N_CONVERGED)?,
            diverged: table.floats(columns::N_DIVERGED)?,
            not_learning: table.floats(columns::N_NOT_LEARNING)?,
        })
    }

    /// Whether row `r`'s agent learns in some session.
    fn learns(&self, r: usize) -> bool {
        self.n[r] > self.not_learning[r]
    }
}

/// Gives the series with error bars distinct dodges, centred on the x.
fn dodge(series: &mut [Series]) {
    let with: Vec<usize> = (0..series.len())
        .filter(|&k| !series[k].error_bars.is_empty())
        .collect();
    let n = with.len() as f64;
    for (k, &s) in with.iter().enumerate() {
        series[s].dodge = (k as f64 - (n - 1.0) / 2.0) * DODGE;
    }
}

/// Whether every finite y of the series is the same value (a panel that
/// would say nothing).
fn constant(series: &[Series]) -> Option<f64> {
    let values: Vec<f64> = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .filter(|v| v.is_finite())
        .collect();
    let first = *values.first()?;
    values
        .iter()
        .all(|v| (v - first).abs() <= 1e-12 * first.abs().max(1.0))
        .then_some(first)
}

/// One series per learning line of the mean `names` with its interval;
/// cells where none converged (when `needs_convergence`) are left out of
/// the line and flagged above it, cells with diverged sessions flagged.
fn mean_series(
    sweep: &SweepTable,
    c: &Columns,
    names: Triple,
    needs_convergence: bool,
    flags: &mut Vec<Flag>,
) -> Result<Vec<Series>, PlotError> {
    let [m, l, h] = names.map(|n| sweep.table.floats(n));
    let (m, l, h) = (m?, l?, h?);
    let mut out = Vec::new();
    for line in &sweep.lines {
        let rows: Vec<usize> = line.rows.iter().copied().filter(|&r| c.learns(r)).collect();
        if rows.is_empty() {
            continue;
        }
        let colour = sweep.colour(line.agent, line.family);
        let mut series = Series::line(
            sweep.label(line.agent, line.family),
            colour,
            Dash::Solid,
            Vec::new(),
        )
        .marker(SweepTable::marker(line.agent));
        for &r in &rows {
            let x = sweep.x[r];
            if needs_convergence && c.converged[r] == 0.0 {
                flags.push(Flag {
                    x,
                    kind: FlagKind::NoneConverged,
                    colour,
                });
                series.points.push((x, f64::NAN));
                continue;
            }
            if c.diverged[r] > 0.0 {
                flags.push(Flag {
                    x,
                    kind: FlagKind::Diverged,
                    colour,
                });
            }
            // A mean is drawn with its interval or not at all.
            if l[r].is_finite() && h[r].is_finite() {
                series.points.push((x, m[r]));
                series.error_bars.push((x, l[r], h[r]));
            } else {
                series.points.push((x, f64::NAN));
            }
        }
        out.push(series);
    }
    Ok(out)
}

/// The pair's quantity (the spring force: equal rows for P and Q) as one
/// series per family, else one per agent and family; with `phases`, one
/// per phase (control dashed with rings, after learning solid with dots).
fn pair_series(
    sweep: &SweepTable,
    c: &Columns,
    phases: &[(Phase, Triple)],
    pair: bool,
) -> Result<Vec<Series>, PlotError> {
    let mut out = Vec::new();
    for &(phase, names) in phases {
        let [m, l, h] = names.map(|n| sweep.table.floats(n));
        let (m, l, h) = (m?, l?, h?);
        for family in 0..sweep.families.len() {
            let of = |j: usize| -> Vec<usize> {
                sweep
                    .lines
                    .iter()
                    .filter(|line| line.family == family && line.agent == j)
                    .flat_map(|line| line.rows.iter().copied())
                    .collect()
            };
            let (p, q) = (of(0), of(1));
            let same = pair
                && p.len() == q.len()
                && p.iter().zip(&q).all(|(&a, &b)| {
                    sweep.x[a] == sweep.x[b] && (m[a] == m[b] || m[a].is_nan() && m[b].is_nan())
                });
            let agents: Vec<(Option<usize>, Vec<usize>)> = if same {
                vec![(None, p)]
            } else {
                vec![(Some(0), p), (Some(1), q)]
            };
            for (agent, rows) in agents {
                let rows: Vec<usize> = rows.into_iter().filter(|&r| c.n[r] > 0.0).collect();
                if rows.is_empty() {
                    continue;
                }
                let who = match agent {
                    Some(j) => sweep.label(j, family),
                    None => {
                        let f = &sweep.families[family];
                        if f.is_empty() {
                            "pair".to_string()
                        } else {
                            format!("pair, {f}")
                        }
                    }
                };
                let colour = match agent {
                    Some(j) => sweep.colour(j, family),
                    None if sweep.families.len() > 1 => style::family_colour(family),
                    None => NEUTRAL,
                };
                let label = if phases.len() > 1 {
                    format!("{who}, {}", phase.name())
                } else {
                    who
                };
                let marker = if phase == Phase::Control {
                    Marker::Ring
                } else {
                    Marker::Dot
                };
                let series = Series::line(
                    label,
                    colour,
                    if phases.len() > 1 {
                        phase.dash()
                    } else {
                        Dash::Solid
                    },
                    // A mean without an interval (every session equal:
                    // the interval is null, see the `note` column) is
                    // still drawn, without a bar.
                    rows.iter().map(|&r| (sweep.x[r], m[r])).collect(),
                )
                .width(if phases.len() > 1 {
                    phase.width()
                } else {
                    style::LINE_PT
                })
                .marker(marker)
                .bars(
                    rows.iter()
                        .map(|&r| (sweep.x[r], l[r], h[r]))
                        .filter(|e| e.1.is_finite() && e.2.is_finite())
                        .collect(),
                );
                out.push(series);
            }
        }
    }
    Ok(out)
}

/// A line panel with a fitted y axis (from 0 when `from_zero`).
fn line_panel(
    title: &str,
    sweep: &SweepTable,
    y_label: &str,
    mut series: Vec<Series>,
    flags: Vec<Flag>,
    min_span: f64,
    from_zero: bool,
) -> Panel {
    dodge(&mut series);
    let values: Vec<f64> = series
        .iter()
        .flat_map(|s| s.values(1))
        .chain(from_zero.then_some(0.0))
        .collect();
    let mut panel = Panel::chart(
        title,
        sweep.x_axis(),
        Axis::fit(y_label, values.into_iter(), min_span),
        series,
    );
    panel.flags = flags;
    panel
}

/// A horizontal reference line at `y` across the panel.
fn reference(panel: &mut Panel, y: f64) {
    let r = panel.x.range.clone();
    panel.shapes.push(Shape::Outline {
        role: Role::Reference,
        points: vec![(r.start, y), (r.end, y)],
        colour: NEUTRAL,
        dash: Dash::Solid,
        width: style::THIN_PT,
        fill: None,
    });
}

/// The figure `summary.*` shows. Line panels (a grid of one axis, or of
/// three or more): A trials to learn, censoring-aware (restricted mean to
/// τ with its 95 % interval); B the converged share (Clopper–Pearson);
/// C the paired change of the peak force, after − before, with 0 drawn;
/// D the peak force before and after; E touch samples before and after;
/// F with adaptive replicates, the sessions each cell used. A panel whose
/// every value is one number is left out and said in the caption. A
/// two-axis grid: heat maps of the same quantities ([`heat_maps`]).
pub(super) fn summary_figure_of(run_dir: &Path, info: &RunInfo) -> Result<Figure, PlotError> {
    let sweep = SweepTable::read(run_dir)?;
    let c = Columns::read(&sweep.table)?;
    let tau = sweep
        .table
        .floats(columns::RESTRICTED_TO)?
        .into_iter()
        .find(|t| t.is_finite());
    let idle: Vec<String> = sweep
        .lines
        .iter()
        .filter(|l| l.rows.iter().all(|&r| !c.learns(r)))
        .map(|l| sweep.label(l.agent, l.family))
        .collect();
    let mut caption = format!(
        "{}\n\nPer grid cell, over its learning sessions (status other than not_learning). Trials to learn is right-censored: sessions that did not converge count τ = {} (the cap minus the window), so the restricted mean E[min(T, τ)] is drawn with its 95 % interval. ∅ above a panel: no session of the cell converged (no value drawn); ÷: sessions of the cell diverged. An outcome mean without a bar: every session of the cell had the same value, so no interval is given (see the `note` column of summary.parquet).",
        info.caption(),
        tau.map_or("–".into(), short_number),
    );
    if !idle.is_empty() {
        caption.push_str(&format!(" Not learning, not drawn: {}.", idle.join(", ")));
    }
    let (rows, left_out) = if sweep.axes.len() == 2 {
        heat_maps(&sweep, &c)?
    } else {
        line_panels(&sweep, &c)?
    };
    if !left_out.is_empty() {
        caption.push_str(&format!(" Left out as constant: {}.", left_out.join("; ")));
    }
    Ok(Figure {
        name: super::SUMMARY.into(),
        title: format!(
            "{} · {} cells, {} sessions",
            info.name,
            cells(&sweep),
            sessions(&c)
        ),
        caption,
        width: PrintWidth::TwoColumns,
        rows,
    }
    .tidy())
}

/// Sessions of the sweep (each cell's n, counted once per cell).
fn sessions(c: &Columns) -> String {
    let total: f64 = c.n.iter().step_by(2).sum();
    short_number(total)
}

fn cells(sweep: &SweepTable) -> usize {
    sweep.table.height().div_ceil(2)
}

/// The panels of [`summary_figure`] against the first axis, and what was
/// left out as constant.
fn line_panels(sweep: &SweepTable, c: &Columns) -> Result<(Vec<Row>, Vec<String>), PlotError> {
    let mut panels = Vec::new();
    let mut left_out = Vec::new();
    let mut flags = Vec::new();
    let trials = mean_series(
        sweep,
        c,
        [
            columns::RESTRICTED_MEAN,
            columns::RESTRICTED_MEAN_LOW,
            columns::RESTRICTED_MEAN_HIGH,
        ],
        true,
        &mut flags,
    )?;
    let a = line_panel(
        "Trials to learn: restricted mean to τ, 95 % CI",
        sweep,
        "learning trials",
        trials,
        flags,
        1.0,
        true,
    );
    panels.push(a);
    let mut flags = Vec::new();
    let share = mean_series(
        sweep,
        c,
        [
            columns::CONVERGED_FRACTION,
            columns::CONVERGED_FRACTION_LOW,
            columns::CONVERGED_FRACTION_HIGH,
        ],
        false,
        &mut flags,
    )?;
    match constant(&share) {
        Some(v) => {
            let lowest = share
                .iter()
                .flat_map(|s| s.error_bars.iter().map(|e| e.1))
                .fold(f64::INFINITY, f64::min);
            left_out.push(format!(
                "converged share = {} in every cell (lowest 95 % bound {})",
                short_number(v),
                if lowest.is_finite() {
                    format!("{lowest:.3}")
                } else {
                    "–".into()
                }
            ))
        }
        None => {
            let mut b = line_panel(
                "Converged share, 95 % CI (Clopper–Pearson)",
                sweep,
                "converged / learning sessions",
                share,
                flags,
                0.1,
                true,
            );
            b.y = Axis::fraction(b.y.label.clone());
            panels.push(b);
        }
    }
    let change = pair_series(
        sweep,
        c,
        &[(Phase::After, columns::PEAK_FORCE_MEANS[2])],
        true,
    )?;
    match constant(&change) {
        Some(v) => left_out.push(format!(
            "peak force change = {} N in every cell",
            short_number(v)
        )),
        None => {
            let mut panel = line_panel(
                "Peak spring force, after − before (paired), 95 % CI",
                sweep,
                "Δ max ‖Fˢ‖ [N]",
                change,
                Vec::new(),
                0.05,
                true,
            );
            reference(&mut panel, 0.0);
            panels.push(panel);
        }
    }
    let force = pair_series(
        sweep,
        c,
        &[
            (Phase::Control, columns::PEAK_FORCE_MEANS[0]),
            (Phase::After, columns::PEAK_FORCE_MEANS[1]),
        ],
        true,
    )?;
    panels.push(line_panel(
        "Peak spring force before and after learning, 95 % CI",
        sweep,
        "max ‖Fˢ‖ [N]",
        force,
        Vec::new(),
        0.05,
        true,
    ));
    let touches = pair_series(
        sweep,
        c,
        &[
            (Phase::Control, columns::TOUCH_SAMPLES_MEANS[0]),
            (Phase::After, columns::TOUCH_SAMPLES_MEANS[1]),
        ],
        false,
    )?;
    match constant(&touches) {
        Some(v) => left_out.push(format!(
            "touch samples = {} before and after in every cell",
            short_number(v)
        )),
        None => panels.push(line_panel(
            "Touch samples before and after learning, 95 % CI",
            sweep,
            "samples with Aₜ = 1",
            touches,
            Vec::new(),
            1.0,
            true,
        )),
    }
    if let Some(panel) = adaptive_panel(sweep, c)? {
        panels.push(panel);
    }
    let letters = ["A", "B", "C", "D", "E", "F"];
    let mut rows = Vec::new();
    let mut panels = panels
        .into_iter()
        .enumerate()
        .map(|(k, p)| p.letter(letters[k]))
        .peekable();
    while panels.peek().is_some() {
        rows.push(Row::of(5.2, panels.by_ref().take(2).collect()));
    }
    Ok((rows, left_out))
}

/// With adaptive replicates (`adaptive_stop` not null): the sessions each
/// cell used, a cross where it stopped at `max` without the target and a
/// ring where it stopped as futile. The count is the cell's: one line per
/// family (P's rows).
fn adaptive_panel(sweep: &SweepTable, c: &Columns) -> Result<Option<Panel>, PlotError> {
    let stop = sweep.table.optional_strings(columns::ADAPTIVE_STOP)?;
    if stop.iter().all(Option::is_none) {
        return Ok(None);
    }
    let (half, target) = (
        sweep.table.floats(columns::ADAPTIVE_HALF_WIDTH)?,
        sweep.table.floats(columns::TARGET_HALF_WIDTH)?,
    );
    let mut series = Vec::new();
    let (mut at_max, mut futile) = (Vec::new(), Vec::new());
    for line in sweep.lines.iter().filter(|l| l.agent == 0) {
        let label = if sweep.families.len() > 1 {
            sweep.families[line.family].clone()
        } else {
            "sessions used".to_string()
        };
        let colour = if sweep.families.len() > 1 {
            sweep.colour(0, line.family)
        } else {
            NEUTRAL
        };
        series.push(
            Series::line(
                label,
                colour,
                Dash::Solid,
                line.rows.iter().map(|&r| (sweep.x[r], c.n[r])).collect(),
            )
            .marker(Marker::Dot),
        );
        for &r in &line.rows {
            match stop[r].as_deref() {
                Some("max") => at_max.push((sweep.x[r], c.n[r])),
                Some("futile") => futile.push((sweep.x[r], c.n[r])),
                _ => {}
            }
        }
    }
    for (points, label, marker) in [
        (at_max, "at max, target not met", Marker::Cross),
        (futile, "futile: hardly any converge", Marker::Ring),
    ] {
        if !points.is_empty() {
            series.push(Series::markers(label, NEUTRAL, marker, points));
        }
    }
    let widest = half
        .iter()
        .zip(&target)
        .filter(|(h, t)| h.is_finite() && t.is_finite())
        .map(|(h, t)| h / t)
        .fold(f64::NAN, f64::max);
    let most = c.n.iter().copied().fold(1.0, f64::max);
    let mut panel = Panel::chart(
        "Adaptive replicates: sessions each cell used",
        sweep.x_axis(),
        Axis::counts("sessions", most),
        series,
    );
    panel.note = format!(
        "dot: every learning agent's {:.0} % half width within the target",
        crate::stats::ADAPTIVE_LEVEL * 100.0
    );
    if widest.is_finite() {
        panel
            .note
            .push_str(&format!("; widest achieved / target: {widest:.2}"));
    }
    Ok(Some(panel))
}

/// One heat map over a two-axis grid of `values` (row → value, None for
/// no value) with `marks` for the cells without one.
pub(super) fn heat_map(
    sweep: &SweepTable,
    rows: &[usize],
    value: &dyn Fn(usize) -> Option<f64>,
    mark: &dyn Fn(usize) -> Option<CellMark>,
    scale_label: &str,
    digits: usize,
) -> Result<HeatMap, PlotError> {
    let first = sweep.table.texts(&sweep.axes[0])?;
    let second = sweep.table.texts(&sweep.axes[1])?;
    let (xi, x_labels) = distinct(&rows.iter().map(|&r| first[r].clone()).collect::<Vec<_>>());
    let (yi, y_labels) = distinct(&rows.iter().map(|&r| second[r].clone()).collect::<Vec<_>>());
    let mut values = vec![vec![None; x_labels.len()]; y_labels.len()];
    let mut text = vec![vec![String::new(); x_labels.len()]; y_labels.len()];
    let mut marks = vec![vec![None; x_labels.len()]; y_labels.len()];
    for (k, &r) in rows.iter().enumerate() {
        let (x, y) = (xi[k], yi[k]);
        match (value(r), mark(r)) {
            (Some(v), _) if v.is_finite() => {
                values[y][x] = Some(v);
                text[y][x] = format!("{v:.digits$}").replace('-', "−");
            }
            (_, m) => {
                marks[y][x] = m;
                text[y][x] = match m {
                    Some(CellMark::NoneConverged) => FlagKind::NoneConverged.symbol().into(),
                    Some(CellMark::Diverged) => FlagKind::Diverged.symbol().into(),
                    None => "–".into(),
                };
            }
        }
    }
    let finite: Vec<f64> = values.iter().flatten().flatten().copied().collect();
    let low = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let high = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let scale = if low.is_finite() {
        if high > low {
            low..high
        } else {
            low..(low + 1.0)
        }
    } else {
        0.0..1.0
    };
    Ok(HeatMap {
        x_labels: x_labels.iter().map(|s| abbreviate(s)).collect(),
        y_labels: y_labels.iter().map(|s| abbreviate(s)).collect(),
        values,
        text,
        marks,
        scale,
        scale_label: scale_label.to_string(),
        digits,
    })
}

/// Heat maps of a two-axis grid: per learning agent the restricted mean
/// of trials to learn and the converged share; the pair's peak force
/// change once.
fn heat_maps(sweep: &SweepTable, c: &Columns) -> Result<(Vec<Row>, Vec<String>), PlotError> {
    let restricted = sweep.table.floats(columns::RESTRICTED_MEAN)?;
    let share = sweep.table.floats(columns::CONVERGED_FRACTION)?;
    let change = sweep.table.floats(columns::MEAN_PEAK_FORCE_CHANGE)?;
    let (x_name, y_name) = (
        sweep.axis_label(&sweep.axes[0]),
        sweep.axis_label(&sweep.axes[1]),
    );
    let mark = |r: usize| {
        if c.diverged[r] > 0.0 && c.diverged[r] >= c.n[r] - c.not_learning[r] {
            Some(CellMark::Diverged)
        } else if c.converged[r] == 0.0 {
            Some(CellMark::NoneConverged)
        } else {
            None
        }
    };
    let mut panels = Vec::new();
    let mut left_out = Vec::new();
    for (j, name) in AGENT_NAMES.iter().enumerate() {
        let rows: Vec<usize> = (0..sweep.table.height())
            .filter(|&r| sweep.agent[r] == j)
            .collect();
        if !rows.iter().any(|&r| c.learns(r)) {
            continue;
        }
        let trials = heat_map(
            sweep,
            &rows,
            &|r| (c.learns(r) && c.converged[r] > 0.0).then_some(restricted[r]),
            &mark,
            "restricted mean of trials to learn (to τ)",
            1,
        )?;
        panels.push(Panel::heat(
            format!("{name}: trials to learn, restricted mean"),
            x_name.clone(),
            y_name.clone(),
            trials,
        ));
        let values: Vec<f64> = rows
            .iter()
            .map(|&r| share[r])
            .filter(|v| v.is_finite())
            .collect();
        if values.iter().all(|v| *v == values[0]) && !values.is_empty() {
            left_out.push(format!(
                "{name}: converged share = {} in every cell",
                short_number(values[0])
            ));
        } else {
            let map = heat_map(
                sweep,
                &rows,
                &|r| c.learns(r).then_some(share[r]),
                &|_| None,
                "converged share",
                2,
            )?;
            panels.push(Panel::heat(
                format!("{name}: converged share"),
                x_name.clone(),
                y_name.clone(),
                map,
            ));
        }
    }
    let p_rows: Vec<usize> = (0..sweep.table.height())
        .filter(|&r| sweep.agent[r] == 0)
        .collect();
    let map = heat_map(
        sweep,
        &p_rows,
        &|r| Some(change[r]),
        &mark,
        "Δ max ‖Fˢ‖ [N], after − before",
        3,
    )?;
    panels.push(Panel::heat(
        "Peak spring force change (pair)",
        x_name,
        y_name,
        map,
    ));
    let letters = ["A", "B", "C", "D", "E"];
    let mut rows = Vec::new();
    let mut panels = panels
        .into_iter()
        .enumerate()
        .map(|(k, p)| p.letter(letters[k.min(4)]))
        .peekable();
    while panels.peek().is_some() {
        let mut row: Vec<Panel> = panels.by_ref().take(2).collect();
        if row.len() < 2 {
            // Cells of one size in every map.
            row.push(super::signals::text_panel(""));
        }
        rows.push(Row::of(5.6, row));
    }
    Ok((rows, left_out))
}

/// The figure `distributions.*` shows, from `summary.parquet`: per grid
/// cell (x, labelled with its values) and agent (P left, Q right) a box of
/// the converged sessions' trials to learn (q1 to q3, the median across
/// it, whiskers to min and max), and below, on the same x, the share of
/// the cell's learning sessions that did not converge, so that a box over
/// few survivors is seen as such. At most 24 cells side by side.
pub(super) fn distributions_figure_of(run_dir: &Path, info: &RunInfo) -> Result<Figure, PlotError> {
    let sweep = SweepTable::read(run_dir)?;
    let table = &sweep.table;
    let c = Columns::read(table)?;
    let get = |name: &str| table.floats(name);
    let (min, q1, median, q3, max) = (
        get(columns::CONVERGED_MIN)?,
        get(columns::CONVERGED_Q1)?,
        get(columns::CONVERGED_MEDIAN)?,
        get(columns::CONVERGED_Q3)?,
        get(columns::CONVERGED_MAX)?,
    );
    let rows = table.height();
    // A cell is a pair of rows (P, Q) with the same grid values.
    let values: Vec<Vec<String>> = sweep
        .axes
        .iter()
        .map(|a| table.texts(a))
        .collect::<Result<_, _>>()?;
    let key: Vec<String> = (0..rows)
        .map(|r| {
            values
                .iter()
                .map(|v| abbreviate(&v[r]))
                .collect::<Vec<_>>()
                .join(", ")
        })
        .collect();
    let (cell, cell_labels) = distinct(&key);
    let shown = cell_labels.len().min(MAX_BOX_CELLS);
    let ticks: Vec<(f64, String)> = (0..shown)
        .step_by(shown.div_ceil(12).max(1))
        .map(|k| (k as f64, cell_labels[k].clone()))
        .collect();
    let x_label = if sweep.axes.is_empty() {
        "(no grid axis)".to_string()
    } else {
        format!(
            "grid cell: {}",
            sweep
                .axes
                .iter()
                .map(|a| axis_symbol(a))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let x_axis = || Axis {
        ticks: ticks.clone(),
        ..Axis::linear(x_label.clone(), -0.6..(shown as f64 - 0.4))
    };
    let half = 0.13;
    let mut boxes = Vec::new();
    let mut lost = Vec::new();
    for j in 0..2 {
        let colour = AGENT_COLOUR[j];
        let mut outline = Series::line(AGENT_NAMES[j], colour, Dash::Solid, Vec::new());
        let mut middle = Series::line("", colour, Dash::Solid, Vec::new()).width(style::THICK_PT);
        let mut share = Series::markers(AGENT_NAMES[j], colour, SweepTable::marker(j), Vec::new());
        for r in (0..rows).filter(|&r| sweep.agent[r] == j && c.learns(r) && cell[r] < shown) {
            let x = cell[r] as f64 + if j == 0 { -0.2 } else { 0.2 };
            share
                .points
                .push((x, 1.0 - c.converged[r] / (c.n[r] - c.not_learning[r])));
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
        if !share.points.is_empty() {
            boxes.extend([outline, middle]);
            lost.push(share);
        }
    }
    let y_values: Vec<f64> = boxes
        .iter()
        .flat_map(|s| s.values(1))
        .chain([0.0])
        .collect();
    let mut caption = format!(
        "{}\n\nA: trials to learn of the converged sessions only, per cell and agent (P left, Q right): box q1 to q3, bar the median, whiskers min and max. Biased low where sessions are censored: B gives the share of the cell's learning sessions that did not converge (capped or diverged); summary.* has the censoring-aware estimates.",
        info.caption()
    );
    if cell_labels.len() > shown {
        caption.push_str(&format!(
            " The first {shown} of {} cells are drawn.",
            cell_labels.len()
        ));
    }
    let a = Panel::chart(
        "Trials to learn given convergence",
        x_axis(),
        Axis::fit("learning trials", y_values.into_iter(), 1.0),
        boxes,
    )
    .letter("A");
    let b = Panel::chart(
        "Share of the learning sessions that did not converge",
        x_axis(),
        Axis::fraction("not converged / learning sessions"),
        lost,
    )
    .letter("B");
    Ok(Figure {
        name: super::DISTRIBUTIONS.into(),
        title: format!("{} · {} cells", info.name, cell_labels.len()),
        caption,
        width: PrintWidth::TwoColumns,
        rows: vec![Row::of(6.0, vec![a]), Row::of(4.5, vec![b])],
    }
    .tidy())
}

/// The figure `summary.*` shows of the folder `run_dir` (`title` names it when its manifest
/// does not).
pub fn summary_figure(run_dir: &Path, title: &str) -> Result<Figure, PlotError> {
    summary_figure_of(run_dir, &RunInfo::read(run_dir, title))
}

/// The figure `distributions.*` shows of the folder `run_dir` (`title` names it when its manifest
/// does not).
pub fn distributions_figure(run_dir: &Path, title: &str) -> Result<Figure, PlotError> {
    distributions_figure_of(run_dir, &RunInfo::read(run_dir, title))
}
