//! Lines and markers as drawn: a polyline cut where it turns back, its
//! dashes, and the marker at a point (shared by charts and legends).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::super::figure::{Dash, Marker};
use super::super::style::{self, Rgb};
use super::{Result, Scale, rgb};

/// The pieces a polyline is drawn in (pixel coordinates): points closer
/// than `min_step` to the last kept one are dropped (the last point is
/// kept), and the line is cut wherever it turns by more than 90°, so that
/// a thick line's joins (which plotters mitres) stay within 1.42 line widths
/// of the data. NaN points break the line.
pub fn line_pieces(points: &[(f64, f64)], min_step: f64) -> Vec<Vec<(i32, i32)>> {
    let mut pieces: Vec<Vec<(i32, i32)>> = Vec::new();
    let mut current: Vec<(i32, i32)> = Vec::new();
    let flush = |current: &mut Vec<(i32, i32)>, pieces: &mut Vec<Vec<(i32, i32)>>| {
        if current.len() >= 2 {
            pieces.push(std::mem::take(current));
        } else {
            current.clear();
        }
    };
    for (k, &p) in points.iter().enumerate() {
        if !(p.0.is_finite() && p.1.is_finite()) {
            flush(&mut current, &mut pieces);
            continue;
        }
        // Whole pixels first, so that the turns tested are the drawn ones.
        let p = (p.0.round() as i32, p.1.round() as i32);
        let last_point = k + 1 == points.len() || !points[k + 1].0.is_finite();
        match current.last() {
            None => current.push(p),
            Some(&q) => {
                let step = (((p.0 - q.0).pow(2) + (p.1 - q.1).pow(2)) as f64).sqrt();
                if step == 0.0 || (step < min_step && !last_point) {
                    continue;
                }
                if current.len() >= 2 {
                    let o = current[current.len() - 2];
                    let dot = (q.0 - o.0) * (p.0 - q.0) + (q.1 - o.1) * (p.1 - q.1);
                    if dot < 0 {
                        flush(&mut current, &mut pieces);
                        current.push(q);
                    }
                }
                current.push(p);
            }
        }
    }
    flush(&mut current, &mut pieces);
    pieces
}

/// A 2-D chart over `f64` axes.
pub(super) type Chart2d<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A line of `colour`, `width` points wide.
pub(super) fn style_of(colour: Rgb, width: f64, s: Scale) -> ShapeStyle {
    rgb(colour).stroke_width(s.px(width))
}

/// The on and off lengths of a dashed or dotted line, pixels.
pub(super) fn dash_lengths(dash: Dash, s: Scale) -> (f64, f64) {
    if dash == Dash::Dashed {
        (s.pt(3.2), s.pt(1.8))
    } else {
        (s.pt(1.0), s.pt(1.4))
    }
}

/// Draws `pixels` as a polyline in [`line_pieces`], dashed as `dash`.
pub(super) fn draw_polyline<DB: DrawingBackend>(
    chart: &Chart2d<'_, DB>,
    pixels: &[(f64, f64)],
    dash: Dash,
    style: ShapeStyle,
    s: Scale,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let area = chart.plotting_area().strip_coord_spec();
    let base = area.get_base_pixel();
    for piece in line_pieces(pixels, s.0 * 0.75) {
        let local: Vec<(i32, i32)> = piece.iter().map(|p| (p.0 - base.0, p.1 - base.1)).collect();
        match dash {
            Dash::Solid => area.draw(&PathElement::new(local, style)).map_err(err)?,
            Dash::Dashed | Dash::Dotted => {
                let (on, off) = dash_lengths(dash, s);
                for dash_piece in dashes(&local, on, off) {
                    area.draw(&PathElement::new(dash_piece, style))
                        .map_err(err)?;
                }
            }
            Dash::None => {}
        }
    }
    Ok(())
}

/// The "on" stretches of a dashed polyline: alternating `on` and `off`
/// pixels along its length.
pub(super) fn dashes(points: &[(i32, i32)], on: f64, off: f64) -> Vec<Vec<(i32, i32)>> {
    let mut out = Vec::new();
    let mut current: Vec<(i32, i32)> = Vec::new();
    let (mut drawing, mut left) = (true, on);
    for w in points.windows(2) {
        let (a, b) = (
            (w[0].0 as f64, w[0].1 as f64),
            (w[1].0 as f64, w[1].1 as f64),
        );
        let length = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let mut done = 0.0;
        while done < length {
            let step = left.min(length - done);
            let t0 = done / length;
            let t1 = (done + step) / length;
            let p0 = (a.0 + (b.0 - a.0) * t0, a.1 + (b.1 - a.1) * t0);
            let p1 = (a.0 + (b.0 - a.0) * t1, a.1 + (b.1 - a.1) * t1);
            if drawing {
                if current.is_empty() {
                    current.push((p0.0.round() as i32, p0.1.round() as i32));
                }
                current.push((p1.0.round() as i32, p1.1.round() as i32));
            }
            done += step;
            left -= step;
            if left <= 1e-9 {
                if drawing && current.len() >= 2 {
                    out.push(std::mem::take(&mut current));
                }
                current.clear();
                drawing = !drawing;
                left = if drawing { on } else { off };
            }
        }
    }
    if drawing && current.len() >= 2 {
        out.push(current);
    }
    out
}

/// Draws `marker` centred on `centre` (pixels of `area`).
pub(super) fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    marker: Marker,
    centre: (i32, i32),
    colour: Rgb,
    s: Scale,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let radius = s.pt(style::MARKER_PT) as i32;
    let colour = rgb(colour);
    let stroke = s.px(style::LINE_PT);
    match marker {
        Marker::Dot => area.draw(&Circle::new(centre, radius, colour.filled())),
        Marker::Ring => {
            area.draw(&Circle::new(centre, radius, WHITE.filled()))
                .map_err(err)?;
            area.draw(&Circle::new(centre, radius, colour.stroke_width(stroke)))
        }
        Marker::Cross => area.draw(&Cross::new(centre, radius, colour.stroke_width(stroke))),
        Marker::Square => area.draw(&Rectangle::new(
            [
                (centre.0 - radius, centre.1 - radius),
                (centre.0 + radius, centre.1 + radius),
            ],
            colour.filled(),
        )),
        Marker::Tick => area.draw(&PathElement::new(
            vec![(centre.0, centre.1 - radius), (centre.0, centre.1 + radius)],
            colour.stroke_width(stroke),
        )),
        Marker::None => Ok(()),
    }
    .map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_is_cut_where_it_turns_back_so_no_join_reaches_past_the_data() {
        // A flat line with a one-sample spike of 0.5 px and a reversal.
        let points: Vec<(f64, f64)> = (0..200)
            .map(|k| (k as f64 * 0.4, if k == 100 { 0.5 } else { 0.0 }))
            .chain((0..50).map(|k| (80.0 - k as f64, 10.0)))
            .collect();
        for piece in line_pieces(&points, 1.5) {
            for w in piece.windows(3) {
                let (a, b, c) = (w[0], w[1], w[2]);
                let dot = (b.0 - a.0) * (c.0 - b.0) + (b.1 - a.1) * (c.1 - b.1);
                assert!(dot >= 0, "a join turning back at {b:?}");
            }
            // Every drawn point is a data point (rounded).
            for p in piece {
                assert!(
                    points
                        .iter()
                        .any(|q| (q.0.round() as i32, q.1.round() as i32) == p)
                );
            }
        }
    }

    #[test]
    fn dashes_alternate_on_and_off() {
        let d = dashes(&[(0, 0), (100, 0)], 10.0, 5.0);
        assert_eq!(d.len(), 7);
        assert_eq!(d[0], vec![(0, 0), (10, 0)]);
        assert_eq!(d[1], vec![(15, 0), (25, 0)]);
    }
}
