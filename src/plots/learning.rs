//! `learning.png`: per-trial peak force, ρ and touch samples.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::{
    AGENT_COLOURS, COORDINATE_COLOURS, Line, PlotError, Table, blank, canvas, draw_error,
    line_panel, save_png,
};
use crate::sim::COORDINATE_NAMES;
use crate::tables::columns;

fn rows_where<'a>(mask: &'a [bool]) -> impl Iterator<Item = usize> + 'a {
    mask.iter().enumerate().filter(|(_, m)| **m).map(|(i, _)| i)
}
/// `learning.png` from `trials.parquet`: peak force, ρ and touch samples
/// per trial and agent (session 0).
pub fn plot_learning(run_dir: &Path, title: &str) -> Result<PathBuf, PlotError> {
    let table = Table::read(&run_dir.join("trials.parquet"))?;
    let session = table.floats(columns::SESSION)?;
    let trial = table.floats(columns::TRIAL)?;
    let agent = table.strings(columns::AGENT)?;
    let peak = table.floats(columns::PEAK_FORCE)?;
    let touch = table.floats(columns::TOUCH_SAMPLES)?;
    let rho = table.float_columns(columns::xyz(columns::RHO))?;
    let path = run_dir.join("learning.png");
    let size = (1500, 500);
    let mut pixels = blank(size);
    let root = canvas(&mut pixels, &path, size, title)?;
    let panels = root.split_evenly((1, 3));
    let mut force_lines = Vec::new();
    let mut rho_lines = Vec::new();
    let mut touch_lines = Vec::new();
    for (j, name) in ["P", "Q"].iter().enumerate() {
        let mask: Vec<bool> = (0..table.height())
            .map(|r| session[r] == session[0] && agent[r] == *name)
            .collect();
        let series = |values: &[f64]| -> Vec<(f64, f64)> {
            rows_where(&mask).map(|r| (trial[r], values[r])).collect()
        };
        force_lines.push(Line {
            label: format!("agent {name}"),
            colour: AGENT_COLOURS[j],
            points: series(&peak),
            dashed: false,
            width: 2,
        });
        touch_lines.push(Line {
            label: format!("agent {name}"),
            colour: AGENT_COLOURS[j],
            points: series(&touch),
            dashed: j == 1,
            width: 2,
        });
        for (i, coordinate) in COORDINATE_NAMES.iter().enumerate() {
            let points = series(&rho[i]);
            if points.iter().any(|p| p.1 != 0.0) {
                rho_lines.push(Line {
                    label: format!("{name}: ρ_{coordinate}"),
                    colour: COORDINATE_COLOURS[i],
                    points,
                    dashed: j == 1,
                    width: 2,
                });
            }
        }
    }
    line_panel(
        &panels[0],
        &path,
        (
            "Peak spring force |F^S| per trial",
            "trial (0 = control)",
            "peak force [N]",
        ),
        &force_lines,
        &[],
        SeriesLabelPosition::UpperRight,
    )?;
    line_panel(
        &panels[1],
        &path,
        (
            "Interaction weight ρ after each trial",
            "trial (0 = control)",
            "ρ",
        ),
        &rho_lines,
        &[],
        SeriesLabelPosition::LowerRight,
    )?;
    line_panel(
        &panels[2],
        &path,
        (
            "Samples touching an obstacle (A_T = 1)",
            "trial (0 = control)",
            "touch samples",
        ),
        &touch_lines,
        &[],
        SeriesLabelPosition::UpperRight,
    )?;
    root.present()
        .map_err(|e| draw_error(&path)(e.to_string()))?;
    drop(panels);
    drop(root);
    save_png(&path, &pixels, size)?;
    Ok(path)
}
