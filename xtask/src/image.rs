//! PNG output for the figures.

use std::path::Path;

use anyhow::Context;

/// Writes an 8-bit greyscale image.
pub fn write_gray(path: &Path, width: usize, height: usize, data: &[u8]) -> anyhow::Result<()> {
    write(path, width, height, png::ColorType::Grayscale, data)
}

/// Writes an 8-bit RGB image.
pub fn write_rgb(path: &Path, width: usize, height: usize, data: &[u8]) -> anyhow::Result<()> {
    write(path, width, height, png::ColorType::Rgb, data)
}

fn write(
    path: &Path,
    width: usize,
    height: usize,
    colour: png::ColorType,
    data: &[u8],
) -> anyhow::Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width as u32, height as u32);
    encoder.set_color(colour);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(data)?;
    writer.finish()?;
    Ok(())
}

/// Nearest-neighbour upscaling of a greyscale image by an integer factor.
pub fn upscale(data: &[u8], width: usize, height: usize, factor: usize) -> Vec<u8> {
    let mut out = vec![0u8; width * height * factor * factor];
    let out_width = width * factor;
    for y in 0..height * factor {
        for x in 0..out_width {
            out[y * out_width + x] = data[(y / factor) * width + x / factor];
        }
    }
    out
}
