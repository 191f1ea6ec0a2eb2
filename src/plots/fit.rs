//! `fit.png` of `idmp fit`: the demonstration against the lone DMP with the
//! fitted weights, x, y and z over time. Drawn from the two paths the fit
//! command has in hand (it writes no trajectory table).

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::{COORDINATE_COLOURS, Line, PlotError, blank, canvas, draw_error, line_panel, save_png};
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
    let size = (1200, 1100);
    let mut pixels = blank(size);
    let root = canvas(&mut pixels, path, size, title)?;
    let panels = root.split_evenly((COORDINATE_NAMES.len(), 1));
    let series = |rows: &[Vector3], i: usize| -> Vec<(f64, f64)> {
        rows.iter()
            .enumerate()
            .map(|(n, r)| (n as f64 * SAMPLE_SECONDS, r[i]))
            .collect()
    };
    for (i, name) in COORDINATE_NAMES.iter().enumerate() {
        let lines = [
            Line {
                label: "demonstration".into(),
                colour: COORDINATE_COLOURS[i],
                points: series(demo, i),
                dashed: false,
                width: 2,
            },
            Line {
                label: "lone DMP, fitted weights".into(),
                colour: BLACK,
                points: series(lone, i),
                dashed: true,
                width: 1,
            },
        ];
        line_panel(
            &panels[i],
            path,
            (
                &format!("{name}: demonstration and lone DMP"),
                "time [s]",
                &format!("{name} [cm]"),
            ),
            &lines,
            &[],
            SeriesLabelPosition::UpperLeft,
        )?;
    }
    root.present()
        .map_err(|e| draw_error(path)(e.to_string()))?;
    drop(panels);
    drop(root);
    save_png(path, &pixels, size)?;
    Ok(path.to_path_buf())
}
