//! The drivable-area raster and the image readers (PNG, binary PGM) that fill it.

use std::io::BufReader;
use std::path::Path;

use glam::Vec2;

use super::TrackError;

/// The most pixels a map may have (8192 x 8192; racecar_gym's maps have 2000 x 2000). Larger
/// image headers and centreline extents are refused before anything is allocated: a corrupt
/// file must not ask for gigabytes.
pub(crate) const MAX_PIXELS: usize = 1 << 26;

/// An occupancy-style raster of the drivable area.
///
/// Row-major, `row 0` is the **top** of the image (largest y), as in PNG files and ROS maps.
/// `data[row * width + col]` is 1 where drivable, 0 elsewhere.
/// Pixel (row, col) has its centre at world
/// `x = origin.x + (col + 0.5) * resolution`, `y = origin.y + (height - row - 0.5) * resolution`.
///
/// For the racecar_gym maps (2000 x 2000, 0.05 m/px, origin (-50, -50)) this is the same frame as
/// racecar_gym's `col = int((x + 50) / 0.05)`, `row = int(2000 - (y + 50) / 0.05)`.
#[derive(Clone)]
pub struct GridMap {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Metres per pixel.
    pub resolution: f32,
    /// World position of the bottom-left corner of the bottom-left pixel (m).
    pub origin: Vec2,
    /// 1 = drivable, 0 = not drivable.
    pub data: Vec<u8>,
}

/// Summarises the raster instead of printing millions of pixels.
impl std::fmt::Debug for GridMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GridMap")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("resolution", &self.resolution)
            .field("origin", &self.origin)
            .field("drivable_pixels", &self.drivable_count())
            .finish()
    }
}

impl GridMap {
    /// A map of `width` x `height` pixels, all not drivable.
    pub fn new(width: usize, height: usize, resolution: f32, origin: Vec2) -> Self {
        GridMap {
            width,
            height,
            resolution,
            origin,
            data: vec![0; width * height],
        }
    }

    /// The pixel `(row, col)` containing world point `p`, or `None` outside the map.
    pub fn world_to_pixel(&self, p: Vec2) -> Option<(usize, usize)> {
        let q = (p - self.origin) / self.resolution;
        // Floor before the range check so that points just left of or below the map are rejected
        // rather than truncated onto column or row 0.
        let (cx, cy) = (q.x.floor(), q.y.floor());
        if !(cx >= 0.0 && cy >= 0.0 && cx < self.width as f32 && cy < self.height as f32) {
            return None;
        }
        let col = cx as usize;
        let row = self.height - 1 - cy as usize;
        Some((row, col))
    }

    /// Like [`GridMap::world_to_pixel`] but clamped onto the map.
    pub fn world_to_pixel_clamped(&self, p: Vec2) -> (usize, usize) {
        let q = (p - self.origin) / self.resolution;
        let col = q.x.floor().clamp(0.0, self.width as f32 - 1.0) as usize;
        let cy = q.y.floor().clamp(0.0, self.height as f32 - 1.0) as usize;
        (self.height - 1 - cy, col)
    }

    /// World position of the centre of pixel `(row, col)`.
    pub fn pixel_to_world(&self, row: usize, col: usize) -> Vec2 {
        self.origin
            + Vec2::new(col as f32 + 0.5, (self.height - row) as f32 - 0.5) * self.resolution
    }

    /// Whether pixel `(row, col)` is drivable; pixels outside the map are not.
    #[inline]
    pub fn get(&self, row: isize, col: isize) -> bool {
        row >= 0
            && col >= 0
            && (row as usize) < self.height
            && (col as usize) < self.width
            && self.data[row as usize * self.width + col as usize] != 0
    }

    /// Whether world point `p` lies on a drivable pixel (outside the map = false).
    pub fn is_drivable(&self, p: Vec2) -> bool {
        match self.world_to_pixel(p) {
            Some((row, col)) => self.data[row * self.width + col] != 0,
            None => false,
        }
    }

    /// Number of drivable pixels.
    pub fn drivable_count(&self) -> usize {
        self.data.iter().filter(|&&v| v != 0).count()
    }

    /// The smallest sub-map holding every drivable pixel, plus `margin` pixels where the map
    /// allows; the same world frame, so positions and walls computed on it are unchanged.
    ///
    /// The wavefront and distance transforms run on this crop: a racecar_gym map is 4 million
    /// pixels, of which the track's bounding box is about a tenth.
    pub fn crop_to_drivable(&self, margin: usize) -> GridMap {
        let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
        for r in 0..self.height {
            let line = &self.data[r * self.width..(r + 1) * self.width];
            if let (Some(a), Some(b)) = (
                line.iter().position(|&v| v != 0),
                line.iter().rposition(|&v| v != 0),
            ) {
                (r0, r1, c0, c1) = (r0.min(r), r, c0.min(a), c1.max(b));
            }
        }
        if r0 == usize::MAX {
            return self.clone();
        }
        let (r0, c0) = (r0.saturating_sub(margin), c0.saturating_sub(margin));
        let (r1, c1) = (
            (r1 + margin).min(self.height - 1),
            (c1 + margin).min(self.width - 1),
        );
        let (w, h) = (c1 - c0 + 1, r1 - r0 + 1);
        let origin =
            self.origin + Vec2::new(c0 as f32, (self.height - 1 - r1) as f32) * self.resolution;
        let mut out = GridMap::new(w, h, self.resolution, origin);
        for r in 0..h {
            out.data[r * w..(r + 1) * w]
                .copy_from_slice(&self.data[(r + r0) * self.width + c0..][..w]);
        }
        out
    }

    /// Keeps only the drivable pixels 4-connected to `(row, col)`; the rest become not drivable.
    ///
    /// A ROS map usually has free space outside the circuit too (the room around it); the flood
    /// fill from the start keeps the circuit alone, as racecar_gym's maps do.
    pub fn keep_component(&mut self, row: usize, col: usize) {
        let (w, h) = (self.width, self.height);
        let mut keep = vec![0u8; w * h];
        let mut stack = vec![(row, col)];
        if self.data[row * w + col] == 0 {
            self.data = keep;
            return;
        }
        keep[row * w + col] = 1;
        while let Some((r, c)) = stack.pop() {
            let mut visit = |r: usize, c: usize| {
                let i = r * w + c;
                if self.data[i] != 0 && keep[i] == 0 {
                    keep[i] = 1;
                    stack.push((r, c));
                }
            };
            if r > 0 {
                visit(r - 1, c);
            }
            if r + 1 < h {
                visit(r + 1, c);
            }
            if c > 0 {
                visit(r, c - 1);
            }
            if c + 1 < w {
                visit(r, c + 1);
            }
        }
        self.data = keep;
    }
}

/// A decoded grayscale image: `data[row * width + col]` in `0..=max`, row 0 at the top.
pub(crate) struct GrayImage {
    pub width: usize,
    pub height: usize,
    pub max: u16,
    pub data: Vec<u16>,
}

impl GrayImage {
    /// Reads a PNG or a binary PGM (P5) file, chosen by its magic bytes.
    pub fn read(path: &Path) -> Result<GrayImage, TrackError> {
        let bytes = std::fs::read(path).map_err(|e| TrackError::io(path, e))?;
        if bytes.starts_with(b"\x89PNG") {
            read_png(path, &bytes)
        } else if bytes.starts_with(b"P5") {
            read_pgm(path, &bytes)
        } else {
            Err(image_err(path, "neither a PNG nor a binary PGM (P5) file"))
        }
    }
}

impl GrayImage {
    /// Width and height of a PNG file, from its header alone.
    pub fn png_size(path: &Path) -> Result<(usize, usize), TrackError> {
        let file = std::fs::File::open(path).map_err(|e| TrackError::io(path, e))?;
        let reader = png::Decoder::new(BufReader::new(file))
            .read_info()
            .map_err(|e| image_err(path, e.to_string()))?;
        let info = reader.info();
        Ok((info.width as usize, info.height as usize))
    }
}

/// Refuses an image of more than [`MAX_PIXELS`] pixels.
fn check_pixels(path: &Path, width: usize, height: usize) -> Result<(), TrackError> {
    if width.checked_mul(height).is_none_or(|n| n > MAX_PIXELS) {
        return Err(image_err(
            path,
            format!("{width}x{height} pixels is more than the {MAX_PIXELS} a map may have"),
        ));
    }
    Ok(())
}

fn image_err(path: &Path, message: impl Into<String>) -> TrackError {
    TrackError::Image {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn read_png(path: &Path, bytes: &[u8]) -> Result<GrayImage, TrackError> {
    let mut decoder = png::Decoder::new(BufReader::new(std::io::Cursor::new(bytes)));
    // EXPAND turns palettes into RGB and sub-byte grayscale into 8-bit, so only 8/16-bit samples
    // of four colour layouts remain to be handled below.
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder
        .read_info()
        .map_err(|e| image_err(path, e.to_string()))?;
    let (w, h) = reader.info().size();
    check_pixels(path, w as usize, h as usize)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| image_err(path, "image too large"))?;
    let mut buf = vec![0u8; size];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| image_err(path, e.to_string()))?;
    let (width, height) = (info.width as usize, info.height as usize);
    let channels = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => return Err(image_err(path, "unexpanded palette")),
    };
    let sixteen = info.bit_depth == png::BitDepth::Sixteen;
    let sample_bytes = if sixteen { 2 } else { 1 };
    let mut data = Vec::with_capacity(width * height);
    for row in 0..height {
        let line = &buf[row * info.line_size..][..width * channels * sample_bytes];
        for px in line.chunks_exact(channels * sample_bytes) {
            let sample = |k: usize| -> u32 {
                if sixteen {
                    u16::from_be_bytes([px[2 * k], px[2 * k + 1]]) as u32
                } else {
                    px[k] as u32
                }
            };
            // Colour maps are reduced to the mean of R, G, B; alpha is ignored.
            let v = if channels >= 3 {
                (sample(0) + sample(1) + sample(2)) / 3
            } else {
                sample(0)
            };
            data.push(v as u16);
        }
    }
    Ok(GrayImage {
        width,
        height,
        max: if sixteen { u16::MAX } else { 255 },
        data,
    })
}

/// Reads a binary PGM ("P5"): the format ROS map_server saves.
fn read_pgm(path: &Path, bytes: &[u8]) -> Result<GrayImage, TrackError> {
    let mut pos = 2;
    let mut header = [0usize; 3];
    for (k, field) in header.iter_mut().enumerate() {
        // Skip whitespace and '#' comments between header fields.
        loop {
            match bytes.get(pos) {
                Some(b) if b.is_ascii_whitespace() => pos += 1,
                Some(b'#') => {
                    while bytes.get(pos).is_some_and(|&b| b != b'\n') {
                        pos += 1;
                    }
                }
                _ => break,
            }
        }
        let start = pos;
        while bytes.get(pos).is_some_and(|b| b.is_ascii_digit()) {
            pos += 1;
        }
        let name = ["width", "height", "maxval"][k];
        *field = std::str::from_utf8(&bytes[start..pos])
            .ok()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| image_err(path, format!("PGM header: bad {name}")))?;
    }
    let [width, height, max] = header;
    if width == 0 || height == 0 || max == 0 || max > 65535 {
        return Err(image_err(
            path,
            format!("PGM header: bad size {width}x{height} or maxval {max}"),
        ));
    }
    check_pixels(path, width, height)?;
    // Exactly one whitespace byte separates the header from the raster.
    pos += 1;
    let sample_bytes = if max < 256 { 1 } else { 2 };
    let raster = bytes.get(pos..).unwrap_or(&[]);
    if raster.len() < width * height * sample_bytes {
        return Err(image_err(
            path,
            format!(
                "PGM raster truncated: {} bytes, expected {}",
                raster.len(),
                width * height * sample_bytes
            ),
        ));
    }
    let data = if sample_bytes == 1 {
        raster[..width * height].iter().map(|&b| b as u16).collect()
    } else {
        raster
            .chunks_exact(2)
            .take(width * height)
            .map(|c| u16::from_be_bytes([c[0], c[1]]))
            .collect()
    };
    Ok(GrayImage {
        width,
        height,
        max: max as u16,
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_keeps_the_world_frame() {
        let mut map = GridMap::new(50, 40, 0.1, Vec2::new(-2.0, -1.0));
        for (r, c) in [(10, 20), (12, 31), (25, 22)] {
            map.data[r * 50 + c] = 1;
        }
        let crop = map.crop_to_drivable(1);
        assert_eq!((crop.width, crop.height), (14, 18));
        assert_eq!(crop.drivable_count(), 3);
        for (r, c) in [(10, 20), (12, 31), (25, 22)] {
            let p = map.pixel_to_world(r, c);
            assert!(crop.is_drivable(p), "{p}");
            assert!(!crop.is_drivable(p + Vec2::new(0.1, 0.0)));
        }
    }
}
