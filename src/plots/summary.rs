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
/// metadata names the grid axes and the log-x option):
/// - mean trials-to-learn against the first grid axis with 95 % Student-t
///   error bars (Fig. 3D), one line per agent (P solid, Q dashed) and per
///   value of a second grid axis (one colour each); a filled dot is a mean
///   over all sessions, an open ring one over fewer (the others did not
///   converge: survivor bias), a cross marks a cell where none converged;
/// - the converged fraction on the same x axis;
/// - the mean peak force before (dotted) and after (solid) learning, over
///   the same sessions; the pair's force, so P = Q is drawn once.
///
/// The x axis ticks at the grid values, logarithmic on every panel when the
/// manifest asks (`sweep.plot.log_x`).
pub fn summary_figure(run_dir: &Path, title: &str) -> Result<Figure, PlotError> {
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
    // x: the first axis's numbers, or the cell's position for other values.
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
    let get = |name: &str| table.floats(name);
    let (mean, low, high) = (
        get(columns::MEAN)?,
        get(columns::CI_LOW)?,
        get(columns::CI_HIGH)?,
    );
    let (n, converged) = (get(columns::N)?, get(columns::N_CONVERGED)?);
    let fraction = get(columns::CONVERGED_FRACTION)?;
    let (control, last) = (
        get(columns::MEAN_PEAK_FORCE_CONTROL)?,
        get(columns::MEAN_PEAK_FORCE_FINAL)?,
    );
    let colour = |line: &Line| {
        if families.len() > 1 {
            PALETTE[line.family % PALETTE.len()]
        } else {
            PALETTE[line.agent]
        }
    };
    let label = |line: &Line| {
        if families[line.family].is_empty() {
            AGENT_NAMES[line.agent].to_string()
        } else {
            format!("{}, {}", AGENT_NAMES[line.agent], families[line.family])
        }
    };
    let units: std::collections::BTreeMap<String, String> = meta(crate::tables::UNITS_KEY)
        .and_then(|v| serde_json::from_str(&v).ok())
        .unwrap_or_default();
    let x_name = match axes.first() {
        Some(name) => axis_label(name, units.get(name).map(String::as_str).unwrap_or("")),
        None => "(no grid axis)".into(),
    };
    let x_axis = || {
        let mut axis = Axis::at_values(x_name.clone(), &x, log_x);
        if let Some(text) = &x_labels {
            for (k, t) in axis.ticks.iter_mut().enumerate() {
                t.1 = text.get(k).map(|s| abbreviate(s)).unwrap_or_default();
            }
        }
        axis
    };
    let mut trials = Vec::new();
    let mut partial = Vec::new();
    let mut none = Vec::new();
    for line in &lines {
        let all_converged = |r: usize| converged[r] == n[r];
        let mut complete = Series::line(
            label(line),
            colour(line),
            AGENT_DASH[line.agent],
            Vec::new(),
        );
        complete.marker = Marker::Dot;
        for &r in &line.rows {
            complete.points.push((x[r], mean[r]));
            if all_converged(r) {
                complete.error_bars.push((x[r], low[r], high[r]));
            }
        }
        trials.push(complete);
        let mut fewer = Series::line("", colour(line), Dash::None, Vec::new());
        fewer.marker = Marker::Ring;
        let x_text = |r: usize| match &x_labels {
            Some(text) => abbreviate(&text[x[r] as usize]),
            None => super::chart::short_number(x[r]),
        };
        for &r in line
            .rows
            .iter()
            .filter(|&&r| !all_converged(r) && converged[r] > 0.0)
        {
            fewer.points.push((x[r], mean[r]));
            fewer.error_bars.push((x[r], low[r], high[r]));
            partial.push(format!(
                "{} at {}: {}/{}",
                label(line),
                x_text(r),
                converged[r],
                n[r]
            ));
        }
        if !fewer.points.is_empty() {
            trials.push(fewer);
        }
        let failed: Vec<usize> = line
            .rows
            .iter()
            .copied()
            .filter(|&r| converged[r] == 0.0)
            .collect();
        if failed.len() == line.rows.len() {
            partial.push(format!("{}: none converged", label(line)));
        } else {
            for &r in &failed {
                partial.push(format!("{} at {}: 0/{}", label(line), x_text(r), n[r]));
            }
        }
        none.extend(failed.iter().map(|&r| (x[r], 0.0)));
    }
    if trials.iter().any(|s| s.marker == Marker::Ring) {
        let mut ring = Series::line("over fewer sessions", (80, 80, 80), Dash::None, Vec::new());
        ring.marker = Marker::Ring;
        trials.push(ring);
    }
    if !none.is_empty() {
        let mut cross = Series::line("none converged", (80, 80, 80), Dash::None, none);
        cross.marker = Marker::Cross;
        trials.push(cross);
    }
    let trial_values = trials.iter().flat_map(|s| {
        s.points
            .iter()
            .map(|p| p.1)
            .chain(s.error_bars.iter().flat_map(|e| [e.1, e.2]))
    });
    let fraction_series: Vec<Series> = lines
        .iter()
        .map(|line| {
            let mut s = Series::line(
                label(line),
                colour(line),
                AGENT_DASH[line.agent],
                line.rows.iter().map(|&r| (x[r], fraction[r])).collect(),
            );
            s.marker = Marker::Dot;
            s
        })
        .collect();
    // Peak force: the pair's, so one line per family when P's equals Q's.
    let mut force_series = Vec::new();
    for (family, name) in families.iter().enumerate() {
        let of = |j: usize, values: &[f64]| -> Vec<(f64, f64)> {
            lines
                .iter()
                .filter(|l| l.family == family && l.agent == j)
                .flat_map(|l| l.rows.iter().map(|&r| (x[r], values[r])))
                .collect()
        };
        // Equal, counting two missing means (no session left) as equal.
        let equal = |a: Vec<(f64, f64)>, b: Vec<(f64, f64)>| {
            a.len() == b.len()
                && a.iter()
                    .zip(&b)
                    .all(|(p, q)| p.0 == q.0 && (p.1 == q.1 || p.1.is_nan() && q.1.is_nan()))
        };
        let same = equal(of(0, &control), of(1, &control)) && equal(of(0, &last), of(1, &last));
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
            let c = if families.len() > 1 {
                PALETTE[family % PALETTE.len()]
            } else {
                PALETTE[j]
            };
            let mut before = Series::line(
                format!("{who} control{suffix}"),
                c,
                Dash::Dotted,
                of(j, &control),
            );
            before.marker = Marker::Ring;
            let mut after = Series::line(
                format!("{who} after learning{suffix}"),
                c,
                Dash::Solid,
                of(j, &last),
            );
            after.marker = Marker::Dot;
            force_series.extend([before, after]);
        }
    }
    let force_values: Vec<f64> = force_series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .chain([0.0])
        .collect();
    let mut note = String::new();
    if !partial.is_empty() {
        note = format!(
            "converged of all sessions:\n{}",
            partial
                .iter()
                .take(6)
                .cloned()
                .collect::<Vec<_>>()
                .join("\n")
        );
        if partial.len() > 6 {
            note.push_str(&format!("\n… and {} more cells", partial.len() - 6));
        }
    }
    let adaptive = adaptive_panel(&table, &lines, &x, &x_axis, &colour, &families)?;
    let mut panels = vec![
        Panel {
            title: "Mean trials to learn with 95 % confidence interval".into(),
            x: x_axis(),
            y: Axis::fit("learning trials", trial_values.chain([0.0]), 1.0),
            series: trials,
            markings: Vec::new(),
            note,
        },
        Panel {
            title: "Converged fraction".into(),
            x: x_axis(),
            y: Axis::fraction("converged / sessions"),
            series: fraction_series,
            markings: Vec::new(),
            note: String::new(),
        },
        Panel {
            title: "Mean peak spring force, same sessions before and after".into(),
            x: x_axis(),
            y: Axis::fit("max ‖F^S‖ [N]", force_values.into_iter(), 0.05),
            series: force_series,
            markings: Vec::new(),
            note: "sessions that did not diverge;\nthe spring acts on P and Q alike".into(),
        },
    ];
    panels.extend(adaptive);
    let rows = panels.len();
    Ok(Figure {
        title: title.to_string(),
        size: (1500, 450 * rows as u32),
        grid: (rows, 1),
        panels,
    }
    .tidy())
}

/// With adaptive replicates (`target_met` not null): the sessions each
/// cell used, a dot where both agents met the target, a cross where the
/// cell stopped at `max` without it. The count is the cell's, so one line
/// per value of the second axis (P's rows).
fn adaptive_panel(
    table: &Table,
    lines: &[Line],
    x: &[f64],
    x_axis: &dyn Fn() -> Axis,
    colour: &dyn Fn(&Line) -> (u8, u8, u8),
    families: &[String],
) -> Result<Option<Panel>, PlotError> {
    let met = table.floats(columns::TARGET_MET)?;
    if met.iter().all(|m| m.is_nan()) {
        return Ok(None);
    }
    let n = table.floats(columns::N)?;
    let (half, target) = (
        table.floats(columns::CI_HALF_WIDTH)?,
        table.floats(columns::TARGET_HALF_WIDTH)?,
    );
    let mut series = Vec::new();
    let mut missed = Vec::new();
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
        missed.extend(
            line.rows
                .iter()
                .filter(|&&r| met[r] == 0.0)
                .map(|&r| (x[r], n[r])),
        );
    }
    if !missed.is_empty() {
        let mut cross = Series::line("at max, target not met", (80, 80, 80), Dash::None, missed);
        cross.marker = Marker::Cross;
        series.push(cross);
    }
    let widest = half
        .iter()
        .zip(&target)
        .filter(|(h, t)| h.is_finite() && t.is_finite())
        .map(|(h, t)| h / t)
        .fold(f64::NAN, f64::max);
    let most = n.iter().copied().fold(1.0, f64::max);
    Ok(Some(Panel {
        title: "Adaptive replicates: sessions each cell used".into(),
        x: x_axis(),
        y: Axis::counts("sessions", most),
        series,
        markings: Vec::new(),
        note: if widest.is_finite() {
            format!(
                "dot: both agents' 95 % half\nwidth within the target;\nwidest achieved / target: {widest:.2}"
            )
        } else {
            "dot: both agents' 95 % half\nwidth within the target".into()
        },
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
        get(columns::MIN)?,
        get(columns::Q1)?,
        get(columns::MEDIAN)?,
        get(columns::Q3)?,
        get(columns::MAX)?,
    );
    let (n, converged) = (get(columns::N)?, get(columns::N_CONVERGED)?);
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
    for j in 0..2 {
        let mut outline = Series::line(AGENT_NAMES[j], PALETTE[j], Dash::Solid, Vec::new());
        let mut middle = Series::line("", PALETTE[j], Dash::Solid, Vec::new());
        middle.width = 3;
        let mut share = Series::line(AGENT_NAMES[j], PALETTE[j], Dash::None, Vec::new());
        share.marker = if j == 0 { Marker::Dot } else { Marker::Ring };
        for r in (0..rows).filter(|&r| agent[r] == j) {
            let x = (r / 2) as f64 + if j == 0 { -0.2 } else { 0.2 };
            share.points.push((x, 1.0 - converged[r] / n[r]));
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
            title: "Trials to learn of the converged sessions: quartiles, median, min and max"
                .into(),
            x: x_axis(),
            y: Axis::fit("learning trials", y_values.into_iter(), 1.0),
            series: boxes,
            markings: Vec::new(),
            note: "box: q1 to q3, bar: median,\nwhiskers: min and max".into(),
        },
        Panel {
            title: "Share of the cell's sessions that did not converge (capped or diverged)".into(),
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
