//! `signals.png`: D, F, u^I and ρ over the trials laid end to end.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::{
    COORDINATE_COLOURS, Line, PlotError, Table, blank, canvas, draw_error, line_panel, save_png,
};
use crate::sim::COORDINATE_NAMES;
use crate::tables::{SAMPLE_SECONDS, columns};

/// `signals.png` from `traces.parquet`: D, F, u^I and ρ over the trials
/// laid end to end (as in Figs. 1A, 2A, 3A), one column per agent, one line
/// per coordinate that is not identically zero.
pub fn plot_signals(run_dir: &Path, title: &str) -> Result<PathBuf, PlotError> {
    let table = Table::read(&run_dir.join("traces.parquet"))?;
    let trial = table.floats(columns::TRIAL)?;
    let sample = table.floats(columns::SAMPLE)?;
    let agent = table.strings(columns::AGENT)?;
    let samples_per_trial = sample.iter().copied().fold(0.0, f64::max) + 1.0;
    let time: Vec<f64> = (0..table.height())
        .map(|r| (trial[r] * samples_per_trial + sample[r]) * SAMPLE_SECONDS)
        .collect();
    let signals = [
        (columns::DISPLACEMENT, "Displacement D (Eq. 15)", "D [cm]"),
        (columns::FORCE, "Force sensor F (Eq. 16)", "F [N]"),
        (
            columns::INTERACTION,
            "Interaction output u^I (Eq. 17)",
            "u^I",
        ),
        (columns::RHO, "Interaction weight ρ (Eq. 18)", "ρ"),
    ];
    let path = run_dir.join("signals.png");
    let size = (1600, 1300);
    let mut pixels = blank(size);
    let root = canvas(&mut pixels, &path, size, title)?;
    let panels = root.split_evenly((signals.len(), 2));
    for (row, (column, caption, unit)) in signals.iter().enumerate() {
        let values = table.float_columns(columns::xyz(column))?;
        for (j, name) in ["P", "Q"].iter().enumerate() {
            let rows: Vec<usize> = (0..table.height()).filter(|&r| agent[r] == *name).collect();
            let mut lines = Vec::new();
            for (i, coordinate) in COORDINATE_NAMES.iter().enumerate() {
                let points: Vec<(f64, f64)> =
                    rows.iter().map(|&r| (time[r], values[i][r])).collect();
                if points.iter().any(|p| p.1 != 0.0) {
                    lines.push(Line {
                        label: coordinate.to_string(),
                        colour: COORDINATE_COLOURS[i],
                        points,
                        dashed: false,
                        width: 1,
                    });
                }
            }
            line_panel(
                &panels[row * 2 + j],
                &path,
                (
                    &format!("Agent {name}: {caption}"),
                    "time [s] (trials of 5 s end to end; 0–5 s control)",
                    unit,
                ),
                &lines,
                &[],
                SeriesLabelPosition::UpperRight,
            )?;
        }
    }
    root.present()
        .map_err(|e| draw_error(&path)(e.to_string()))?;
    drop(panels);
    drop(root);
    save_png(&path, &pixels, size)?;
    Ok(path)
}
