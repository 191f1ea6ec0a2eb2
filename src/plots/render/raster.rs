//! The PNG file: RGB pixels averaged down from the supersampled drawing,
//! written with their resolution (300 dpi in the pHYs chunk).

use std::path::Path;

use super::super::{PlotError, draw_error};

/// Pixels per metre at 300 dpi (the PNG pHYs chunk).
pub const PIXELS_PER_METRE: u32 = 11_811;

/// Writes RGB `pixels` of `size` to `path` as a PNG with its resolution
/// (300 dpi in pHYs), atomically.
pub fn save_png(
    path: &Path,
    pixels: &[u8],
    size: (u32, u32),
) -> std::result::Result<(), PlotError> {
    crate::folder::write_atomic(path, |writer| {
        let mut encoder = png::Encoder::new(writer, size.0, size.1);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_pixel_dims(Some(png::PixelDimensions {
            xppu: PIXELS_PER_METRE,
            yppu: PIXELS_PER_METRE,
            unit: png::Unit::Meter,
        }));
        let mut png = encoder.write_header().map_err(std::io::Error::other)?;
        png.write_image_data(pixels)
            .map_err(std::io::Error::other)?;
        png.finish().map_err(std::io::Error::other)
    })
    .map(|_| ())
    .map_err(|e| draw_error(path)(format!("{e}; {}", crate::folder::advice(&e))))
}

/// Averages `scale` × `scale` blocks of RGB `pixels`.
pub fn downsample(pixels: &[u8], (width, height): (u32, u32), scale: u32) -> Vec<u8> {
    let (w, h) = ((width / scale) as usize, (height / scale) as usize);
    let s = scale as usize;
    let row = width as usize * 3;
    let mut out = vec![0u8; w * h * 3];
    let area = (s * s) as u32;
    for y in 0..h {
        for x in 0..w {
            for c in 0..3 {
                let mut total = 0u32;
                for dy in 0..s {
                    let base = (y * s + dy) * row + (x * s) * 3 + c;
                    for dx in 0..s {
                        total += pixels[base + dx * 3] as u32;
                    }
                }
                out[(y * w + x) * 3 + c] = ((total + area / 2) / area) as u8;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn downsampling_averages_blocks() {
        let pixels = [0u8, 0, 0, 255, 255, 255, 255, 255, 255, 0, 0, 0];
        assert_eq!(downsample(&pixels, (2, 2), 2), vec![128, 128, 128]);
    }
}
