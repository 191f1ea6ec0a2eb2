//! `fit.png` of `idmp fit`: the demonstration against the lone DMP with the
//! fitted weights, x, y and z over time. Drawn from the two paths the fit
//! command has in hand (it writes no trajectory table).

use std::path::{Path, PathBuf};

use super::PlotError;
use super::chart::{Axis, Dash, Figure, PALETTE, Panel, Series, render};
use crate::sim::{COORDINATE_NAMES, Vector3};
use crate::tables::SAMPLE_SECONDS;

/// Draws `path` (a PNG): one panel per coordinate, the demonstration `demo`
/// solid and the lone DMP `lone` dashed, both one row per 5 ms sample.
pub fn plot_fit(
    path: &Path,
    title: &str,
    demo: &[Vector3],
    lone: &[Vector3],
) -> Result<PathBuf, PlotError> {
    let series = |rows: &[Vector3], i: usize| -> Vec<(f64, f64)> {
        rows.iter()
            .enumerate()
            .map(|(n, r)| (n as f64 * SAMPLE_SECONDS, r[i]))
            .collect()
    };
    let panels = COORDINATE_NAMES
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let lines = vec![
                Series::line(
                    "demonstration",
                    PALETTE[2 + i],
                    Dash::Solid,
                    series(demo, i),
                ),
                Series::line(
                    "lone DMP, fitted weights",
                    (0, 0, 0),
                    Dash::Dashed,
                    series(lone, i),
                ),
            ];
            Panel {
                title: format!("{name}: demonstration and lone DMP"),
                x: Axis::fit(
                    "time [s]",
                    lines.iter().flat_map(|l| l.points.iter().map(|p| p.0)),
                    1.0,
                ),
                y: Axis::fit(
                    format!("{name} [cm]"),
                    lines.iter().flat_map(|l| l.points.iter().map(|p| p.1)),
                    1.0,
                ),
                series: lines,
                markings: Vec::new(),
                note: String::new(),
            }
        })
        .collect();
    render(
        &Figure {
            title: title.to_string(),
            size: (1300, 1100),
            grid: (COORDINATE_NAMES.len(), 1),
            panels,
        },
        path,
    )
}
