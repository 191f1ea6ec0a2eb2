//! A 3-D view: plotters' projected axes (x, vertical, depth), the series'
//! 3-D points as lines and markers.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::super::figure::{Axis, Dash, Marker, Panel, short_number};
use super::super::style;
use super::lines::style_of;
use super::{Result, Scale, rgb};

/// Draws the 3-D view of `panel` (its z axis `z`) on `area`.
pub(super) fn draw_chart3d<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    z: &Axis,
    s: Scale,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut chart = ChartBuilder::on(area)
        .margin(s.px(4.0))
        .build_cartesian_3d(
            panel.x.range.clone(),
            z.range.clone(),
            panel.y.range.clone(),
        )
        .map_err(err)?;
    chart.with_projection(|mut p| {
        p.yaw = 0.7;
        p.pitch = 0.35;
        p.scale = 0.75;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style(s.font(style::TEXT_PT))
        .bold_grid_style(rgb(style::GRID).stroke_width(s.px(style::THIN_PT)))
        .light_grid_style(WHITE.stroke_width(0))
        .axis_panel_style(WHITE.mix(0.0))
        .x_labels(4)
        .y_labels(3)
        .z_labels(4)
        .x_formatter(&|v| short_number(*v))
        .y_formatter(&|v| short_number(*v))
        .z_formatter(&|v| short_number(*v))
        .draw()
        .map_err(err)?;
    for series in &panel.series {
        if series.points3.len() >= 2 && series.dash != Dash::None {
            // Plotters' 3-D axes: (x, vertical, depth); the figure's y is depth.
            let points = series.points3.iter().map(|p| (p[0], p[2], p[1]));
            chart
                .draw_series(LineSeries::new(
                    points,
                    style_of(series.colour, series.width, s),
                ))
                .map_err(err)?;
        }
        let colour = rgb(series.colour);
        let radius = s.pt(style::MARKER_PT) as i32;
        for p in series
            .points3
            .iter()
            .take(if series.marker == Marker::None {
                0
            } else {
                usize::MAX
            })
        {
            let point = (p[0], p[2], p[1]);
            let element = match series.marker {
                Marker::Ring => {
                    Circle::new(point, radius, colour.stroke_width(s.px(style::LINE_PT)))
                }
                _ => Circle::new(point, radius, colour.filled()),
            };
            chart.draw_series([element]).map_err(err)?;
        }
    }
    Ok(())
}
