//! [`Figure::tidy`]: what a legend cannot show said in the panel's note,
//! and every legend column and row sized to fit its legend.

use super::super::style::{self, Dash};
use super::layout::{GLYPH_EM, LEGEND_SAMPLE_PT};
use super::{Figure, Panel, Series};

impl Figure {
    /// Says in each panel's note what its legend cannot show: a labelled
    /// series with no finite point is dropped ("no data"), and one whose
    /// points equal an earlier series' (it would lie hidden under it) is
    /// dropped and named beside that one.
    pub fn tidy(mut self) -> Self {
        for panel in self.rows.iter_mut().flat_map(|r| r.panels.iter_mut()) {
            note_hidden(panel);
        }
        self.fit_legends();
        self
    }

    /// Every legend column wide enough for its longest label (up to 45 %
    /// of the panel), and every row tall enough for its legends: a legend
    /// never runs past its panel.
    fn fit_legends(&mut self) {
        for r in 0..self.rows.len() {
            let widths = self.panel_widths(r);
            for (panel, w) in self.rows[r].panels.iter_mut().zip(&widths) {
                if panel.legend_share > 0.0 && panel.has_legend() {
                    let longest = panel
                        .labels()
                        .iter()
                        .map(|l| l.chars().count())
                        .max()
                        .unwrap_or(0) as f64;
                    let needed = longest * GLYPH_EM * style::TEXT_PT / 72.0 * 2.54
                        + (LEGEND_SAMPLE_PT + 9.0) / 72.0 * 2.54;
                    panel.legend_share = panel.legend_share.max((needed / w).min(0.45));
                }
            }
            let needed = self.rows[r]
                .panels
                .iter()
                .zip(widths)
                .map(|(p, w)| p.legend_height(w))
                .fold(0.0, f64::max);
            let row = &mut self.rows[r];
            row.height = row.height.max(needed);
        }
    }
}

/// Drops from `panel` the labelled series a legend cannot show (no finite
/// point; points equal to an earlier series') and says so in its note; a
/// series nearly equal to an earlier one is drawn thinner on top, and said.
fn note_hidden(panel: &mut Panel) {
    let mut notes: Vec<String> = Vec::new();
    let mut kept: Vec<Series> = Vec::new();
    let mut empty: Vec<String> = Vec::new();
    for series in panel.series.drain(..) {
        let finite = series
            .points
            .iter()
            .any(|p| p.0.is_finite() && p.1.is_finite())
            || !series.points3.is_empty();
        // A series without points is a legend key; one whose points
        // are all missing has no data.
        if !finite && !series.label.is_empty() && !series.points.is_empty() {
            empty.push(series.label);
            continue;
        }
        let same = |a: &[(f64, f64)], b: &[(f64, f64)]| {
            !a.is_empty()
                && a.len() == b.len()
                && a.iter().zip(b).all(|(p, q)| {
                    (p.0 == q.0 || p.0.is_nan() && q.0.is_nan())
                        && (p.1 == q.1 || p.1.is_nan() && q.1.is_nan())
                })
        };
        match kept.iter().find(|k| {
            !k.label.is_empty()
                && !series.label.is_empty()
                && k.marker == series.marker
                && same(&k.points, &series.points)
        }) {
            Some(under) => notes.push(format!("{} = {}", series.label, under.label)),
            None => {
                let mut series = series;
                // Nearly equal to one drawn before: drawn thinner on
                // top, so both colours show, and said.
                let span = panel.y.range.end - panel.y.range.start;
                if let Some(under) = kept.iter().find(|k| {
                    !k.label.is_empty()
                        && !series.label.is_empty()
                        && k.dash != Dash::None
                        && series.dash != Dash::None
                        && near(&k.points, &series.points, NEAR_SHARE * span)
                }) {
                    series.width = series.width.min(under.width) * 0.45;
                    notes.push(format!("{} ≈ {}", series.label, under.label));
                }
                kept.push(series);
            }
        }
    }
    panel.series = kept;
    if !empty.is_empty() {
        notes.push(format!("no data: {}", empty.join(", ")));
    }
    if !notes.is_empty() {
        let mut text = notes.into_iter().take(8).collect::<Vec<_>>().join("\n");
        if !panel.note.is_empty() {
            text = format!("{}\n{text}", panel.note);
        }
        panel.note = text;
    }
}

/// Share of the y axis within which two lines count as nearly equal.
pub const NEAR_SHARE: f64 = 0.004;

/// Whether `a` and `b` have the same x and y within `tolerance` at every
/// point (and at least one finite point).
fn near(a: &[(f64, f64)], b: &[(f64, f64)], tolerance: f64) -> bool {
    a.len() == b.len()
        && a.iter().any(|p| p.1.is_finite())
        && a.iter().zip(b).all(|(p, q)| {
            (p.0 == q.0 || p.0.is_nan() && q.0.is_nan())
                && ((p.1 - q.1).abs() <= tolerance || p.1.is_nan() && q.1.is_nan())
        })
}
