//! The PNG file: RGB pixels averaged down from the supersampled drawing,
//! written with their resolution (300 dpi in the pHYs chunk).

use std::path::Path;
use std::sync::{Mutex, PoisonError};

use rayon::prelude::*;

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

/// Pixel buffers handed from figure to figure. A supersampled canvas is
/// 26–51 MB, and fresh memory costs a page fault and the kernel's zeroing
/// per 4 KiB page: 42,000 faults for a sweep's four figures when each
/// canvas was new (docs/performance.md). The figures drawn together share
/// this pool, so only as many canvases are fresh as are drawn at once.
#[derive(Debug, Default)]
pub struct Canvases(Mutex<Vec<Vec<u8>>>);

impl Canvases {
    /// A buffer of `len` bytes, its contents unspecified (every drawing
    /// fills its whole canvas first, every downsampling writes each byte):
    /// the smallest pooled buffer that holds `len`, else the largest grown,
    /// else a fresh one.
    pub fn take(&self, len: usize) -> Vec<u8> {
        let mut pool = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        let fits = (0..pool.len())
            .filter(|&i| pool[i].capacity() >= len)
            .min_by_key(|&i| pool[i].capacity());
        let chosen = fits.or_else(|| (0..pool.len()).max_by_key(|&i| pool[i].capacity()));
        match chosen.map(|i| pool.swap_remove(i)) {
            Some(mut buffer) => {
                drop(pool);
                buffer.resize(len, 0);
                buffer
            }
            // Zeroed by calloc: fresh pages, no pass over them.
            None => vec![0u8; len],
        }
    }

    /// Buffers in the pool.
    #[cfg(test)]
    pub(crate) fn pooled(&self) -> usize {
        self.0.lock().unwrap_or_else(PoisonError::into_inner).len()
    }

    /// Returns `buffer` to the pool.
    pub fn give(&self, buffer: Vec<u8>) {
        let mut pool = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        pool.push(buffer);
    }
}

/// Averages `scale` × `scale` blocks of RGB `pixels` (rounded half up),
/// by 2 into a buffer from `canvases`.
pub fn downsample(pixels: &[u8], size: (u32, u32), scale: u32, canvases: &Canvases) -> Vec<u8> {
    match scale {
        // The figures' supersampling.
        2 => downsample_by_two(pixels, size, canvases),
        _ => downsample_any(pixels, size, scale as usize),
    }
}

/// [`downsample`] by 2: each pair of rows summed into u16 (contiguous,
/// vectorised), then each pair of neighbouring pixels of the sums, four
/// output pixels at a time (a fixed-size block the compiler vectorises:
/// two thirds of the time of one pixel at a time, in a stand-alone loop);
/// the same numbers as [`downsample_any`].
fn downsample_by_two(pixels: &[u8], (width, height): (u32, u32), canvases: &Canvases) -> Vec<u8> {
    let w = width as usize / 2;
    if w == 0 {
        return Vec::new();
    }
    let row = width as usize * 3;
    // Every byte is written below.
    let mut out = canvases.take(w * (height as usize / 2) * 3);
    // Rows in parallel (on the rayon pool the figures are drawn on).
    out.par_chunks_exact_mut(w * 3)
        .zip(pixels.par_chunks_exact(2 * row))
        .for_each_init(
            || vec![0u16; w * 6],
            |sums, (out_row, rows)| {
                let (upper, lower) = rows.split_at(row);
                for (sum, (a, b)) in sums.iter_mut().zip(upper.iter().zip(lower)) {
                    *sum = u16::from(*a) + u16::from(*b);
                }
                let blocks = w / BLOCK_PIXELS * BLOCK_PIXELS;
                let (block_out, rest_out) = out_row.split_at_mut(blocks * 3);
                let (block_sums, rest_sums) = sums.split_at(blocks * 6);
                for (o, s) in block_out
                    .as_chunks_mut::<{ BLOCK_PIXELS * 3 }>()
                    .0
                    .iter_mut()
                    .zip(block_sums.as_chunks::<{ BLOCK_PIXELS * 6 }>().0)
                {
                    for p in 0..BLOCK_PIXELS {
                        for c in 0..3 {
                            o[3 * p + c] = ((s[6 * p + c] + s[6 * p + 3 + c] + 2) / 4) as u8;
                        }
                    }
                }
                for (o, pair) in rest_out.chunks_exact_mut(3).zip(rest_sums.chunks_exact(6)) {
                    for c in 0..3 {
                        o[c] = ((pair[c] + pair[3 + c] + 2) / 4) as u8;
                    }
                }
            },
        );
    out
}

/// Output pixels [`downsample_by_two`] averages together in one block.
const BLOCK_PIXELS: usize = 4;

/// [`downsample`] by any block size.
fn downsample_any(pixels: &[u8], (width, height): (u32, u32), s: usize) -> Vec<u8> {
    let (w, h) = ((width as usize / s), (height as usize / s));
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
        assert_eq!(
            downsample(&pixels, (2, 2), 2, &Canvases::default()),
            vec![128, 128, 128]
        );
    }

    /// The block size known to the compiler gives the numbers of the
    /// general loop, on every pixel of odd- and even-sized images of every
    /// value: whole blocks of output pixels, a rest, only a rest.
    #[test]
    fn downsampling_by_two_equals_the_general_loop() {
        for (width, height) in [(37u32, 23u32), (16, 4), (7, 5), (2, 2), (1, 3)] {
            let pixels: Vec<u8> = (0..width * height * 3)
                .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
                .collect();
            assert_eq!(
                downsample(&pixels, (width, height), 2, &Canvases::default()),
                downsample_any(&pixels, (width, height), 2),
                "{width} x {height}"
            );
        }
    }
}
