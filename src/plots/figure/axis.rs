//! An axis: its label, range (linear or logarithmic) and round ticks whose
//! labels never repeat.

use std::ops::Range;

/// An axis: label, range and ticks.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Label with symbol and unit, e.g. "μ" or "‖Fˢ‖ [N]".
    pub label: String,
    /// Shown range (in data units, before any log).
    pub range: Range<f64>,
    /// Logarithmic scale (range and data > 0).
    pub log: bool,
    /// Tick positions and labels.
    pub ticks: Vec<(f64, String)>,
}

impl Axis {
    /// A linear axis fitted to `values` (5 % margin), with about five round
    /// ticks whose labels never repeat. A span below `min_span` is widened
    /// to it around the middle, so that a change in the last digits is not
    /// drawn as a fall (e.g. a force constant to 2e-6 N).
    pub fn fit(label: impl Into<String>, values: impl Iterator<Item = f64>, min_span: f64) -> Self {
        let (low, high) = values
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(v), h.max(v))
            });
        let (low, high) = if low.is_finite() {
            (low, high)
        } else {
            (0.0, 1.0)
        };
        let middle = 0.5 * (low + high);
        let span = (high - low)
            .max(min_span)
            .max(1e-12 * middle.abs())
            .max(1e-300);
        let (low, high) = if high - low < span {
            (middle - 0.5 * span, middle + 0.5 * span)
        } else {
            (low, high)
        };
        let margin = 0.05 * (high - low);
        Self::linear(label, (low - margin)..(high + margin))
    }

    /// A linear axis over `range` with round ticks.
    pub fn linear(label: impl Into<String>, range: Range<f64>) -> Self {
        let ticks = nice_ticks(&range);
        Self {
            label: label.into(),
            range,
            log: false,
            ticks,
        }
    }

    /// An axis for a share of sessions: [0, 1] with ticks at quarters.
    pub fn fraction(label: impl Into<String>) -> Self {
        Self {
            ticks: [0.0, 0.25, 0.5, 0.75, 1.0]
                .iter()
                .map(|v| (*v, short_number(*v)))
                .collect(),
            ..Self::linear(label, -0.04..1.06)
        }
    }

    /// An axis from 0 for counts up to `max` (at least 1), with integer ticks.
    pub fn counts(label: impl Into<String>, max: f64) -> Self {
        let mut axis = Self::linear(label, -0.03 * max.max(1.0)..(max.max(1.0) * 1.08));
        axis.ticks.retain(|(v, _)| v.fract() == 0.0);
        for t in &mut axis.ticks {
            t.1 = format!("{}", t.0);
        }
        axis
    }

    /// An axis with ticks at `values` (a sweep's grid values), logarithmic
    /// or not, its range padded around them.
    pub fn at_values(label: impl Into<String>, values: &[f64], log: bool) -> Self {
        let finite: Vec<f64> = values
            .iter()
            .copied()
            .filter(|v| v.is_finite() && (!log || *v > 0.0))
            .collect();
        let (low, high) = finite
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(*v), h.max(*v))
            });
        let (low, high) = if low.is_finite() {
            (low, high)
        } else {
            (1.0, 10.0)
        };
        let range = if log {
            let (a, b) = (low.log10(), high.log10());
            let pad = 0.08 * (b - a).max(0.3);
            10f64.powf(a - pad)..10f64.powf(b + pad)
        } else {
            let pad = 0.08 * (high - low).max(1e-9 * high.abs().max(1.0));
            (low - pad)..(high + pad)
        };
        let mut sorted = finite.clone();
        sorted.sort_by(f64::total_cmp);
        sorted.dedup();
        let ticks = sorted.iter().map(|v| (*v, short_number(*v))).collect();
        Self {
            label: label.into(),
            range,
            log,
            ticks,
        }
    }

    /// True when `value` is inside the shown range.
    pub fn contains(&self, value: f64) -> bool {
        self.range.start <= value && value <= self.range.end
    }

    /// `value` on the drawn scale (its log10 on a log axis).
    pub fn map(&self, value: f64) -> f64 {
        if self.log { value.log10() } else { value }
    }

    /// The drawn range.
    pub fn mapped_range(&self) -> Range<f64> {
        self.map(self.range.start)..self.map(self.range.end)
    }

    /// A value `fraction` of the way along the drawn range (for offsets that
    /// look the same on linear and log axes).
    pub fn at_fraction(&self, fraction: f64) -> f64 {
        let r = self.mapped_range();
        let v = r.start + fraction * (r.end - r.start);
        if self.log { 10f64.powf(v) } else { v }
    }
}

/// About five round tick values inside `range`, labelled with just enough
/// decimals that no two labels are equal.
pub fn nice_ticks(range: &Range<f64>) -> Vec<(f64, String)> {
    let span = range.end - range.start;
    if !(span.is_finite() && span > 0.0) {
        return vec![(range.start, short_number(range.start))];
    }
    let raw = span / 5.0;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * magnitude);
    // Just enough decimals to write the step exactly (25 → 0, 2.5 → 1).
    let decimals = (0..12)
        .find(|d| {
            let scaled = step * 10f64.powi(*d as i32);
            scaled.round() >= 1.0 && (scaled - scaled.round()).abs() < 1e-6 * scaled.abs()
        })
        .unwrap_or(12);
    let first = (range.start / step).ceil() as i64;
    let last = (range.end / step).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
            (v, format!("{v:.decimals$}").replace('-', "−"))
        })
        .collect()
}

/// A number as a short label: 0.05, 0.1, 1, 1e-05 → 1e-5; a minus sign,
/// not a hyphen.
pub fn short_number(value: f64) -> String {
    let rounded = format!("{:.6}", value);
    let trimmed = rounded.trim_end_matches('0').trim_end_matches('.');
    let text = if trimmed == "0" && value != 0.0 || trimmed.len() > 10 {
        format!("{value:e}")
    } else if trimmed == "-0" {
        "0".into()
    } else {
        trimmed.to_string()
    };
    text.replace('-', "−")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_never_repeat_and_lie_inside_the_range() {
        for range in [
            0.959914..0.959916,
            0.0..1.0,
            -0.05..0.05,
            3.0..250.0,
            1e-7..3e-7,
            0.95..1.05,
        ] {
            let ticks = nice_ticks(&range);
            assert!(ticks.len() >= 2, "{range:?}: {ticks:?}");
            let mut labels: Vec<&String> = ticks.iter().map(|t| &t.1).collect();
            labels.dedup();
            assert_eq!(labels.len(), ticks.len(), "{range:?}: {ticks:?}");
            assert!(
                ticks.iter().all(|t| range.start <= t.0 && t.0 <= range.end),
                "{range:?}: {ticks:?}"
            );
        }
    }

    #[test]
    fn a_nearly_constant_series_is_not_drawn_as_a_fall() {
        // 2e-6 N of change on 0.96 N: the axis spans at least min_span.
        let axis = Axis::fit("F", [0.959917, 0.959915].into_iter(), 0.05);
        assert!(axis.range.end - axis.range.start >= 0.05);
        assert!(axis.contains(0.959917) && axis.contains(0.959915));
    }

    #[test]
    fn log_axes_tick_at_the_grid_values() {
        let axis = Axis::at_values("μ", &[0.05, 0.1, 0.2, 0.4, 0.8], true);
        let labels: Vec<&str> = axis.ticks.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["0.05", "0.1", "0.2", "0.4", "0.8"]);
        assert!(axis.contains(0.05) && axis.contains(0.8) && axis.range.start > 0.0);
    }
}
