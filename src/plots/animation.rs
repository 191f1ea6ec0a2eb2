//! `animation.gif`: the coupled movement of a single run with traces (the
//! paper's supplementary video): both agents and the carried object in
//! the x–y plane, their trails, the obstacles with their touch radius, and
//! a trial and sample counter. A fixed palette of the figures' colours;
//! each frame stores only the pixels that changed (the rest transparent),
//! so that a run of six trials stays within a few MB.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::style::{self, AGENT_COLOUR, NEUTRAL, Rgb, tint};
use super::trajectories::{Scene, phase_of, silhouette};
use super::{FAMILY, PlotError, RunInfo, Traces, draw_error, register_font};
use crate::sim::AGENT_NAMES;
use crate::tables::{SAMPLE_SECONDS, columns};

/// Frames per second of playback.
pub const FRAMES_PER_SECOND: u16 = 20;
/// Frames per trial (2.5 s of playback for a 5 s trial).
pub const FRAMES_PER_TRIAL: usize = 50;
/// Most trials animated: the control trial, the first learning trials and
/// the last two.
pub const MAX_TRIALS: usize = 6;
/// Width of the animation, pixels.
pub const WIDTH: u32 = 720;

/// What the animation draws: one frame per (trial, sample) step, and its
/// size.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AnimationPlan {
    /// (trial, sample) of each frame, in order.
    pub steps: Vec<(usize, usize)>,
    /// Width and height, pixels.
    pub size: (u32, u32),
}

/// The trials animated of a run of `trials`.
pub fn animated_trials(trials: usize) -> Vec<usize> {
    if trials <= MAX_TRIALS {
        (0..trials).collect()
    } else {
        vec![0, 1, 2, 3, trials - 2, trials - 1]
    }
}

/// The x and y ranges of the view.
type Ranges = ((f64, f64), (f64, f64));

/// The data ranges of the x–y view (paths and obstacles with Θ_T), with
/// a margin.
fn ranges(traces: &Traces, scene: &Scene) -> Result<Ranges, PlotError> {
    let position = traces.xyz(columns::POSITION)?;
    let planned = traces.xyz(columns::PLANNED)?;
    let (mut x, mut y) = (
        (f64::INFINITY, f64::NEG_INFINITY),
        (f64::INFINITY, f64::NEG_INFINITY),
    );
    let mut grow = |px: f64, py: f64| {
        if px.is_finite() && py.is_finite() {
            x = (x.0.min(px), x.1.max(px));
            y = (y.0.min(py), y.1.max(py));
        }
    };
    for j in 0..2 {
        for t in 0..traces.trials() {
            for &r in traces.rows(j, t) {
                grow(position[0][r], position[1][r]);
                grow(planned[0][r], planned[1][r]);
            }
        }
    }
    for &(c, shape) in &scene.obstacles {
        let theta = scene.touch_threshold.unwrap_or(0.0);
        for p in silhouette(c, shape, (0, 1), theta).unwrap_or_else(|| vec![(c[0], c[1])]) {
            grow(p.0, p.1);
        }
    }
    if !x.0.is_finite() {
        return Ok(((0.0, 1.0), (0.0, 1.0)));
    }
    let margin = 0.04 * (x.1 - x.0).max(y.1 - y.0).max(1.0);
    Ok(((x.0 - margin, x.1 + margin), (y.0 - margin, y.1 + margin)))
}

/// Pixel room around the map: left, right, top (counter), bottom.
const ROOM: (u32, u32, u32, u32) = (50, 16, 40, 36);

/// The plan of `traces`' animation: [`FRAMES_PER_TRIAL`] steps per
/// animated trial, the map at true aspect [`WIDTH`] pixels wide (its
/// height between 240 and 720 pixels).
pub fn animation_plan(traces: &Traces, scene: &Scene) -> Result<AnimationPlan, PlotError> {
    let ((x0, x1), (y0, y1)) = ranges(traces, scene)?;
    let map_width = (WIDTH - ROOM.0 - ROOM.1) as f64;
    let map_height = (map_width * (y1 - y0) / (x1 - x0)).clamp(160.0, 640.0);
    let height = map_height.round() as u32 + ROOM.2 + ROOM.3;
    let samples = traces.samples.max(1);
    let mut steps = Vec::new();
    for t in animated_trials(traces.trials()) {
        for k in 0..FRAMES_PER_TRIAL {
            steps.push((
                t,
                ((k + 1) * samples / FRAMES_PER_TRIAL).clamp(1, samples) - 1,
            ));
        }
    }
    Ok(AnimationPlan {
        steps,
        size: (WIDTH, height),
    })
}

/// The palette: white, greys, the agents' colours and their tints, the
/// scene's greys; index 0 is the transparent "unchanged" entry.
fn palette() -> Vec<Rgb> {
    let mut colours: Vec<Rgb> = vec![(255, 0, 255), (255, 255, 255), (0, 0, 0)];
    for k in 1..24 {
        let v = (k * 255 / 24) as u8;
        colours.push((v, v, v));
    }
    for c in AGENT_COLOUR {
        for k in 0..12 {
            colours.push(tint(c, k as f64 / 12.0));
        }
    }
    colours.extend([NEUTRAL, style::OBSTACLE_FILL, style::GRID, style::NOTE]);
    colours
}

/// Maps RGB pixels to palette indices (the nearest colour), remembered
/// per colour.
struct Quantiser {
    palette: Vec<Rgb>,
    cache: HashMap<Rgb, u8>,
}

impl Quantiser {
    fn index(&mut self, c: Rgb) -> u8 {
        if let Some(&i) = self.cache.get(&c) {
            return i;
        }
        let distance = |p: &Rgb| {
            let d = |a: u8, b: u8| (a as i32 - b as i32).pow(2);
            d(p.0, c.0) * 3 + d(p.1, c.1) * 4 + d(p.2, c.2) * 2
        };
        // Index 0 is the transparent entry, never a drawn colour.
        let (i, _) = self
            .palette
            .iter()
            .enumerate()
            .skip(1)
            .min_by_key(|(_, p)| distance(p))
            .unwrap_or((1, &(255, 255, 255)));
        self.cache.insert(c, i as u8);
        i as u8
    }

    /// The palette indices of the RGB `pixels` of a frame drawn over the
    /// RGB `base` whose indices are `base_indices`: a pixel the frame left
    /// as the base has the base's index ([`Quantiser::index`] is a function
    /// of the colour alone), so only the pixels the frame drew are looked up.
    fn index_over(&mut self, pixels: &[u8], base: &[u8], base_indices: &[u8]) -> Vec<u8> {
        // Whole pixels as arrays: compared inline (a slice's == calls memcmp).
        let (pixels, base) = (pixels.as_chunks::<3>().0, base.as_chunks::<3>().0);
        pixels
            .iter()
            .zip(base)
            .zip(base_indices)
            .map(|((p, b), &i)| {
                if p == b {
                    i
                } else {
                    self.index((p[0], p[1], p[2]))
                }
            })
            .collect()
    }
}

/// The map's chart.
type Chart<'a> = ChartContext<
    'a,
    BitMapBackend<'a>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The map's chart on `root`, over `ranges`, with room for its labels.
fn chart<'a>(
    root: &DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>,
    ranges: Ranges,
) -> Result<Chart<'a>, String> {
    ChartBuilder::on(root)
        .margin_top(ROOM.2)
        .margin_right(ROOM.1)
        .x_label_area_size(ROOM.3)
        .y_label_area_size(ROOM.0)
        .build_cartesian_2d(ranges.0.0..ranges.0.1, ranges.1.0..ranges.1.1)
        .map_err(|e| e.to_string())
}

/// The plotters colour of `c`.
fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Writes `animation.gif` of `run_dir` ([`animation_plan`]); returns its path.
pub fn write(
    run_dir: &Path,
    traces: &Traces,
    scene: &Scene,
    info: &RunInfo,
) -> Result<PathBuf, PlotError> {
    register_font()?;
    let path = run_dir.join(super::ANIMATION);
    let plan = animation_plan(traces, scene)?;
    let ranges = ranges(traces, scene)?;
    let position = traces.xyz(columns::POSITION)?;
    let planned = traces.xyz(columns::PLANNED)?;
    let touch = traces.column(columns::TOUCH)?;
    let (w, h) = plan.size;
    let err = draw_error(&path);
    let n = traces.trials();
    // The background: axes, obstacles with Θ_T, the planned paths.
    let base = background(traces, scene, info, &planned, ranges, (w, h)).map_err(&err)?;
    let mut quantiser = Quantiser {
        palette: palette(),
        cache: HashMap::new(),
    };
    let flat: Vec<u8> = quantiser
        .palette
        .iter()
        .flat_map(|c| [c.0, c.1, c.2])
        .collect();
    let base_indices: Vec<u8> = base
        .chunks(3)
        .map(|p| quantiser.index((p[0], p[1], p[2])))
        .collect();
    let mut previous = base_indices.clone();
    let file = crate::folder::write_atomic(&path, |writer| {
        let io = |e: gif::EncodingError| std::io::Error::other(e.to_string());
        let mut encoder = gif::Encoder::new(writer, w as u16, h as u16, &flat).map_err(io)?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(io)?;
        // The first frame: the whole background.
        encoder
            .write_frame(&gif::Frame {
                width: w as u16,
                height: h as u16,
                buffer: std::borrow::Cow::Borrowed(&previous),
                delay: 1,
                ..gif::Frame::default()
            })
            .map_err(io)?;
        let mut pixels = base.clone();
        for (k, &(t, sample)) in plan.steps.iter().enumerate() {
            pixels.copy_from_slice(&base);
            draw_frame(
                &mut pixels,
                (w, h),
                ranges,
                traces,
                &position,
                &touch,
                t,
                sample,
                n,
            )
            .map_err(std::io::Error::other)?;
            let indexed = quantiser.index_over(&pixels, &base, &base_indices);
            let mut frame = changed(&indexed, &previous, (w, h));
            let end_of_trial = plan.steps.get(k + 1).is_none_or(|next| next.0 != t);
            frame.delay = if end_of_trial {
                80
            } else {
                100 / FRAMES_PER_SECOND
            };
            encoder.write_frame(&frame).map_err(io)?;
            previous = indexed;
        }
        Ok(())
    });
    file.map_err(|e| err(format!("{e}; {}", crate::folder::advice(&e))))?;
    drop(err);
    Ok(path)
}

/// The background of every frame: the axes, the obstacles with Θ_T, the
/// planned paths and the legend line, as RGB pixels of `(w, h)`.
fn background(
    traces: &Traces,
    scene: &Scene,
    info: &RunInfo,
    planned: &[Vec<f64>; 3],
    ranges: Ranges,
    (w, h): (u32, u32),
) -> Result<Vec<u8>, String> {
    let font = |px: f64| (FAMILY, px).into_font();
    let mut base = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut base, (w, h)).into_drawing_area();
        let mut c = chart(&root, ranges)?;
        c.configure_mesh()
            .disable_mesh()
            .x_labels(6)
            .y_labels(5)
            .x_desc("x [cm]")
            .y_desc("y [cm]")
            .label_style(font(13.0))
            .axis_desc_style(font(14.0))
            .draw()
            .map_err(|e| e.to_string())?;
        for &(centre, shape) in &scene.obstacles {
            if let Some(points) = silhouette(centre, shape, (0, 1), 0.0) {
                c.draw_series([Polygon::new(
                    points.clone(),
                    rgb(style::OBSTACLE_FILL).filled(),
                )])
                .map_err(|e| e.to_string())?;
                c.draw_series([PathElement::new(points, rgb(NEUTRAL).stroke_width(1))])
                    .map_err(|e| e.to_string())?;
            } else {
                c.draw_series([Cross::new(
                    (centre[0], centre[1]),
                    5,
                    rgb(NEUTRAL).stroke_width(2),
                )])
                .map_err(|e| e.to_string())?;
            }
            if let Some(theta) = scene.touch_threshold
                && let Some(points) = silhouette(centre, shape, (0, 1), theta)
            {
                c.draw_series([PathElement::new(points, rgb(NEUTRAL).stroke_width(1))])
                    .map_err(|e| e.to_string())?;
            }
        }
        for (j, colour) in AGENT_COLOUR.iter().enumerate() {
            let points: Vec<(f64, f64)> = traces
                .rows(j, 0)
                .iter()
                .map(|&r| (planned[0][r], planned[1][r]))
                .collect();
            c.draw_series(
                points
                    .chunks(2)
                    .step_by(3)
                    .map(|p| PathElement::new(p.to_vec(), rgb(tint(*colour, 0.5)).stroke_width(1))),
            )
            .map_err(|e| e.to_string())?;
        }
        root.draw(&Text::new(
            format!(
                "{} · {} blue, {} vermillion, grey: the object; ring: touching",
                info.name, AGENT_NAMES[0], AGENT_NAMES[1]
            ),
            (ROOM.0 as i32, 22),
            font(13.0)
                .color(&rgb(style::NOTE))
                .pos(Pos::new(HPos::Left, VPos::Top)),
        ))
        .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(base)
}

/// The frame of what changed from `previous` to `indexed` (palette
/// indices of a `(w, h)` image): its bounding box, unchanged pixels
/// transparent (index 0), kept under the next.
fn changed(indexed: &[u8], previous: &[u8], (w, h): (u32, u32)) -> gif::Frame<'static> {
    // Only what changed: its bounding box, unchanged pixels transparent.
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    for (i, (a, b)) in indexed.iter().zip(previous).enumerate() {
        if a != b {
            let (x, y) = (i as u32 % w, i as u32 / w);
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
    }
    if x0 > x1 {
        (x0, y0, x1, y1) = (0, 0, 0, 0);
    }
    let (bw, bh) = (x1 - x0 + 1, y1 - y0 + 1);
    let mut buffer = Vec::with_capacity((bw * bh) as usize);
    for y in y0..=y1 {
        for x in x0..=x1 {
            let i = (y * w + x) as usize;
            buffer.push(if indexed[i] == previous[i] {
                0
            } else {
                indexed[i]
            });
        }
    }
    gif::Frame {
        left: x0 as u16,
        top: y0 as u16,
        width: bw as u16,
        height: bh as u16,
        buffer: std::borrow::Cow::Owned(buffer),
        transparent: Some(0),
        dispose: gif::DisposalMethod::Keep,
        ..gif::Frame::default()
    }
}

/// Draws the moving parts of step (trial `t`, `sample`) on `pixels`: the
/// earlier animated trials' paths faint, this trial's trail, the object
/// between the agents, the agents (a ring when touching) and the counter.
#[allow(clippy::too_many_arguments)]
fn draw_frame(
    pixels: &mut [u8],
    size: (u32, u32),
    ranges: Ranges,
    traces: &Traces,
    position: &[Vec<f64>; 3],
    touch: &[f64],
    t: usize,
    sample: usize,
    n: usize,
) -> Result<(), String> {
    let root = BitMapBackend::with_buffer(pixels, size).into_drawing_area();
    let c = chart(&root, ranges)?;
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    let area = c.plotting_area();
    let mut ends = [(0.0, 0.0); 2];
    for j in 0..2 {
        let rows = traces.rows(j, t);
        let upto = (sample + 1).min(rows.len());
        let trail: Vec<(f64, f64)> = rows[..upto]
            .iter()
            .map(|&r| (position[0][r], position[1][r]))
            .collect();
        let colour = rgb(AGENT_COLOUR[j]);
        area.draw(&PathElement::new(trail.clone(), colour.stroke_width(2)))
            .map_err(e)?;
        if let Some(&last) = trail.last() {
            ends[j] = last;
        }
    }
    area.draw(&PathElement::new(
        ends.to_vec(),
        rgb(NEUTRAL).stroke_width(3),
    ))
    .map_err(e)?;
    for j in 0..2 {
        let rows = traces.rows(j, t);
        let touching = rows.get(sample).is_some_and(|&r| touch[r] > 0.5);
        area.draw(&Circle::new(ends[j], 6, rgb(AGENT_COLOUR[j]).filled()))
            .map_err(e)?;
        if touching {
            area.draw(&Circle::new(ends[j], 11, BLACK.stroke_width(2)))
                .map_err(e)?;
        }
    }
    let phase = match phase_of(t, n) {
        super::style::Phase::Control => "control",
        super::style::Phase::Learning => "learning",
        super::style::Phase::After => "after learning",
        super::style::Phase::Planned => "planned",
    };
    root.draw(&Text::new(
        format!(
            "trial {t} of {} ({phase}) · sample {} of {} · t = {:.2} s",
            n.saturating_sub(1),
            sample + 1,
            traces.samples,
            (sample + 1) as f64 * SAMPLE_SECONDS,
        ),
        (ROOM.0 as i32, 4),
        (FAMILY, 14.0)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Top)),
    ))
    .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: every pixel of every frame was looked up in the colour
    /// cache (two thirds of a single run's CPU time); only the pixels a
    /// frame drew over its background are now, with the same indices.
    #[test]
    fn regression_frame_indices_equal_looking_up_every_pixel() {
        let (w, h) = (40usize, 30usize);
        // A background of three of the palette's colours and shades
        // between them, and a frame that draws over a third of it.
        let palette = palette();
        let base: Vec<u8> = (0..w * h)
            .flat_map(|k| {
                let c = palette[1 + k % (palette.len() - 1)];
                let shade = (k % 7) as u8;
                [c.0.saturating_sub(shade), c.1, c.2.saturating_add(shade)]
            })
            .collect();
        let mut frame = base.clone();
        for k in (0..w * h).filter(|k| k % 3 == 0) {
            frame[3 * k..3 * k + 3].copy_from_slice(&[(k % 251) as u8, (k % 13) as u8 * 19, 200]);
        }
        let every = |pixels: &[u8]| -> Vec<u8> {
            let mut q = Quantiser {
                palette: palette.clone(),
                cache: HashMap::new(),
            };
            pixels
                .chunks(3)
                .map(|p| q.index((p[0], p[1], p[2])))
                .collect()
        };
        let mut q = Quantiser {
            palette: palette.clone(),
            cache: HashMap::new(),
        };
        let base_indices = every(&base);
        assert_eq!(q.index_over(&frame, &base, &base_indices), every(&frame));
        assert_eq!(q.index_over(&base, &base, &base_indices), base_indices);
    }
}
