//! `fit.*` of `idmp fit`: the demonstration against the lone DMP with the
//! fitted weights, per coordinate over time, and the residual with its
//! error numbers. Drawn from the rows the fit has in hand (it writes no
//! trajectory table).

use std::path::{Path, PathBuf};

use super::PlotError;
use super::figure::{Axis, Dash, Figure, Panel, Role, Row, Series, Shape};
use super::style::{self, COORDINATE_COLOUR, NEUTRAL, Phase, PrintWidth};
use crate::sim::{COORDINATE_NAMES, Vector3};
use crate::tables::SAMPLE_SECONDS;

/// RMS and largest |lone − demonstration| of coordinate `i`, cm.
pub fn residual_error(demo: &[Vector3], lone: &[Vector3], i: usize) -> (f64, f64) {
    let n = demo.len().min(lone.len());
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let d: Vec<f64> = (0..n).map(|k| lone[k][i] - demo[k][i]).collect();
    let rms = (d.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    (rms, d.iter().fold(0.0, |m, v| m.max(v.abs())))
}

/// The figure `fit.*` shows: per coordinate that moves, the demonstration
/// (dotted) and the lone DMP with the fitted weights (solid), and the
/// residual lone − demonstration of every coordinate with its RMS and
/// largest error.
pub fn fit_figure(title: &str, demo: &[Vector3], lone: &[Vector3]) -> Figure {
    let series = |rows: &[Vector3], i: usize| -> Vec<(f64, f64)> {
        rows.iter()
            .enumerate()
            .map(|(n, r)| (n as f64 * SAMPLE_SECONDS, r[i]))
            .collect()
    };
    let moves = |i: usize| {
        let values: Vec<f64> = demo.iter().chain(lone).map(|r| r[i]).collect();
        let first = values.first().copied().unwrap_or(0.0);
        values.iter().any(|v| (v - first).abs() > 1e-9)
    };
    let time =
        |lines: &[Series]| Axis::fit("time [s]", lines.iter().flat_map(|l| l.values(0)), 1.0);
    let mut panels = Vec::new();
    let mut still = Vec::new();
    let letters = ["A", "B", "C"];
    for (i, name) in COORDINATE_NAMES.iter().enumerate() {
        if !moves(i) {
            still.push(*name);
            continue;
        }
        let lines = vec![
            Series::line(
                "demonstration",
                COORDINATE_COLOUR[i],
                Phase::Planned.dash(),
                series(demo, i),
            )
            .width(style::THICK_PT),
            Series::line(
                "lone DMP, fitted",
                COORDINATE_COLOUR[i],
                Dash::Solid,
                series(lone, i),
            ),
        ];
        panels.push(
            Panel::chart(
                format!("{name}: demonstration and lone DMP"),
                time(&lines),
                Axis::fit(
                    format!("{name} [cm]"),
                    lines.iter().flat_map(|l| l.values(1)),
                    1.0,
                ),
                lines,
            )
            .letter(letters[panels.len()]),
        );
    }
    let n = demo.len().min(lone.len());
    let mut residuals = Vec::new();
    let mut numbers = Vec::new();
    for (i, name) in COORDINATE_NAMES.iter().enumerate() {
        let (rms, max) = residual_error(demo, lone, i);
        numbers.push(format!("{name}: RMS {rms:.3} cm, max {max:.3} cm"));
        residuals.push(Series::line(
            *name,
            COORDINATE_COLOUR[i],
            Dash::Solid,
            (0..n)
                .map(|k| (k as f64 * SAMPLE_SECONDS, lone[k][i] - demo[k][i]))
                .collect(),
        ));
    }
    let mut residual = Panel::chart(
        "Residual: lone DMP − demonstration",
        time(&residuals),
        Axis::fit(
            "residual [cm]",
            residuals.iter().flat_map(|s| s.values(1)).chain([0.0]),
            0.1,
        ),
        residuals,
    )
    .letter(["A", "B", "C", "D"][panels.len()])
    .note(numbers.join("\n"));
    let ends = residual.x.range.clone();
    residual.shapes.push(Shape::Outline {
        role: Role::Reference,
        points: vec![(ends.start, 0.0), (ends.end, 0.0)],
        colour: NEUTRAL,
        dash: Dash::Solid,
        width: style::THIN_PT,
        fill: None,
    });
    panels.push(residual);
    let mut rows = Vec::new();
    let mut it = panels.into_iter().peekable();
    while it.peek().is_some() {
        rows.push(Row::of(4.8, it.by_ref().take(2).collect()));
    }
    let mut caption = format!(
        "{title}\n\nThe demonstration (dotted) and the lone DMP with the fitted weights (solid, no partner, no obstacles) per coordinate, x bluish green, y reddish purple, z black; the last panel: the residual lone − demonstration with its RMS and largest error ({}).",
        numbers.join("; ")
    );
    if !still.is_empty() {
        caption.push_str(&format!(
            " Not drawn: {} (constant in both).",
            still.join(", ")
        ));
    }
    Figure {
        name: super::FIT.into(),
        title: format!("fit · {}", numbers.join(" · ")),
        caption,
        width: PrintWidth::TwoColumns,
        rows,
    }
    .tidy()
}

/// Draws [`fit_figure`] into the folder of `path` (its stem names the
/// figure's files, e.g. `fit.png`, `fit.svg`, `fit.caption.txt`); returns
/// the files written.
pub fn plot_fit(
    path: &Path,
    title: &str,
    demo: &[Vector3],
    lone: &[Vector3],
) -> Result<Vec<PathBuf>, PlotError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut figure = fit_figure(title, demo, lone);
    if let Some(stem) = path.file_stem() {
        figure.name = stem.to_string_lossy().into_owned();
    }
    super::render::write_figure(&figure, dir, &super::render::Canvases::default())
}
