//! Text measured and wrapped in the font it is drawn in.

use plotters::coord::Shift;
use plotters::prelude::*;

/// Pixel width of `text` in `font`.
pub(super) fn text_width<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    font: &FontDesc,
) -> u32 {
    area.estimate_text_size(text, &TextStyle::from(font.clone()))
        .map_or(0, |(w, _)| w)
}

/// `text` in lines of at most `width` pixels, broken at spaces.
pub(super) fn wrap<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    font: &FontDesc,
    width: u32,
) -> Vec<String> {
    let mut lines = Vec::new();
    for paragraph in text.lines() {
        let mut line = String::new();
        for word in paragraph.split(' ') {
            let candidate = if line.is_empty() {
                word.to_string()
            } else {
                format!("{line} {word}")
            };
            if !line.is_empty() && text_width(area, &candidate, font) > width {
                lines.push(std::mem::take(&mut line));
                line = word.to_string();
            } else {
                line = candidate;
            }
        }
        lines.push(line);
    }
    lines
}
