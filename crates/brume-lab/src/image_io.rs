//! RGB float images: EXR in and out (channels R, G, B, linear f32), PNG out for viewing.
use crate::{LabError, Result};
use std::path::Path;

/// A linear RGB float image, row-major, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width × height` pixels.
    pub pixels: Vec<[f32; 3]>,
}

impl RgbImage {
    /// The pixel at (x, y).
    pub fn at(&self, x: u32, y: u32) -> [f32; 3] {
        self.pixels[(y * self.width + x) as usize]
    }
}

fn io(path: &Path, e: impl std::fmt::Display) -> LabError {
    LabError::Io { path: path.display().to_string(), problem: e.to_string() }
}

/// Writes an EXR with f32 channels R, G, B.
pub fn write_exr(path: &Path, image: &RgbImage) -> Result<()> {
    let w = image.width as usize;
    exr::prelude::write_rgb_file(path, w, image.height as usize, |x, y| {
        let p = image.pixels[y * w + x];
        (p[0], p[1], p[2])
    })
    .map_err(|e| io(path, e))
}

/// Reads the R, G, B channels of an EXR file.
pub fn read_exr(path: &Path) -> Result<RgbImage> {
    use exr::prelude::*;
    let image = read_first_rgba_layer_from_file(
        path,
        |resolution, _| (resolution.width(), vec![[0.0f32; 3]; resolution.width() * resolution.height()]),
        |(w, pixels), pos, (r, g, b, _a): (f32, f32, f32, f32)| pixels[pos.y() * *w + pos.x()] = [r, g, b],
    )
    .map_err(|e| io(path, e))?;
    let size = image.layer_data.size;
    let (_, pixels) = image.layer_data.channel_data.pixels;
    Ok(RgbImage { width: size.width() as u32, height: size.height() as u32, pixels })
}

/// sRGB encoding of a linear value in [0, 1].
fn srgb(v: f32) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let s = if v <= 0.003_130_8 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

/// Writes 8-bit RGB PNG bytes after `map` (e.g. a tone map) of each linear pixel.
pub fn write_png(path: &Path, image: &RgbImage, map: impl Fn([f32; 3]) -> [f32; 3]) -> Result<()> {
    let file = std::fs::File::create(path).map_err(|e| io(path, e))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), image.width, image.height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| io(path, e))?;
    let data: Vec<u8> = image.pixels.iter().flat_map(|&p| map(p).map(srgb)).collect();
    writer.write_image_data(&data).map_err(|e| io(path, e))
}

/// Writes 8-bit RGB that is already display-encoded (a swapchain image read back).
pub fn write_png_rgb8(path: &Path, width: u32, height: u32, data: &[u8]) -> Result<()> {
    let file = std::fs::File::create(path).map_err(|e| io(path, e))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| io(path, e))?;
    writer.write_image_data(data).map_err(|e| io(path, e))
}

/// Reinhard on each channel: what final.png shows.
pub fn tonemap(p: [f32; 3]) -> [f32; 3] {
    p.map(|v| if v.is_finite() { v.max(0.0) / (1.0 + v.max(0.0)) } else { 1.0 })
}
