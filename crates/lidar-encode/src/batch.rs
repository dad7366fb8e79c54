//! Encoding many frames at once into one contiguous caller-provided buffer.
//!
//! Frames are stored back to back: frame `i` of a batch occupies
//! `out[i * frame_len..(i + 1) * frame_len]`, and scan `i` occupies
//! `scans[i * n_rays..(i + 1) * n_rays]`. With [`Par::Auto`] large batches are split over the
//! rayon thread pool; results do not depend on the choice.

use rayon::prelude::*;

use crate::error::{check_len, EncodeError};
use crate::geometry::ScanStats;
use crate::lidar_image::LidarImage;
use crate::map::{MapView, Pose};
use crate::occupancy::OccupancyGrid;
use crate::pixel::Pixel;
use crate::polar_bar_chart::PolarBarChart;
use crate::vector::ScanVector;

/// Smallest batch that [`Par::Auto`] splits over threads.
pub const AUTO_PAR_MIN_FRAMES: usize = 64;

/// Frames a rayon task encodes at least, so that task overhead stays small against the work.
const MIN_FRAMES_PER_TASK: usize = 16;

/// Whether a batch call may use the rayon thread pool.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Par {
    /// On the calling thread (e.g. when the caller is already parallel).
    Seq,
    /// On the rayon pool.
    Rayon,
    /// On the rayon pool when the batch has at least [`AUTO_PAR_MIN_FRAMES`] frames. Default.
    #[default]
    Auto,
}

impl Par {
    fn parallel(self, n_frames: usize) -> bool {
        match self {
            Self::Seq => false,
            Self::Rayon => true,
            Self::Auto => n_frames >= AUTO_PAR_MIN_FRAMES && rayon::current_num_threads() > 1,
        }
    }
}

/// An encoder of one scan into one fixed-size frame of `T`; what [`encode_scans`] batches.
pub trait ScanEncoder<T>: Sync {
    /// Rays a scan must have.
    fn n_rays(&self) -> usize;
    /// Elements of one encoded frame.
    fn frame_len(&self) -> usize;
    /// Encodes one scan into `out` (`frame_len` elements).
    fn encode_frame(&self, scan: &[f32], out: &mut [T]) -> Result<ScanStats, EncodeError>;
}

impl<T: Pixel> ScanEncoder<T> for PolarBarChart {
    fn n_rays(&self) -> usize {
        self.geometry().n_rays
    }
    fn frame_len(&self) -> usize {
        PolarBarChart::frame_len(self)
    }
    fn encode_frame(&self, scan: &[f32], out: &mut [T]) -> Result<ScanStats, EncodeError> {
        self.encode(scan, out)
    }
}

impl<T: Pixel> ScanEncoder<T> for LidarImage {
    fn n_rays(&self) -> usize {
        self.geometry().n_rays
    }
    fn frame_len(&self) -> usize {
        LidarImage::frame_len(self)
    }
    fn encode_frame(&self, scan: &[f32], out: &mut [T]) -> Result<ScanStats, EncodeError> {
        self.encode(scan, out)
    }
}

impl ScanEncoder<f32> for ScanVector {
    fn n_rays(&self) -> usize {
        self.geometry().n_rays
    }
    fn frame_len(&self) -> usize {
        ScanVector::frame_len(self)
    }
    fn encode_frame(&self, scan: &[f32], out: &mut [f32]) -> Result<ScanStats, EncodeError> {
        self.encode(scan, out)
    }
}

/// Encodes `scans.len() / n_rays` scans into `out`, one frame after the other, and returns
/// the summed [`ScanStats`].
///
/// # Errors
/// [`EncodeError::ZeroSize`] for an encoder of zero rays; [`EncodeError::BufferLength`] when
/// `scans` is not a whole number of scans or `out` does not hold exactly one frame per scan;
/// [`EncodeError::InFrame`] with the failing frame's index otherwise (the first one with
/// [`Par::Seq`]; with [`Par::Rayon`], the first one found).
pub fn encode_scans<T, E>(
    encoder: &E,
    scans: &[f32],
    out: &mut [T],
    par: Par,
) -> Result<ScanStats, EncodeError>
where
    T: Send,
    E: ScanEncoder<T> + ?Sized,
{
    let (n_rays, frame_len) = (encoder.n_rays(), encoder.frame_len());
    crate::error::check_nonzero("number of rays", n_rays)?;
    let n_frames = scans.len() / n_rays;
    check_len("scan batch", n_frames * n_rays, scans.len())?;
    check_len("encoded batch", n_frames * frame_len, out.len())?;
    if n_frames == 0 {
        return Ok(ScanStats::default());
    }
    let one = |(frame, (scan, out)): (usize, (&[f32], &mut [T]))| {
        encoder
            .encode_frame(scan, out)
            .map_err(|error| EncodeError::InFrame {
                frame,
                error: Box::new(error),
            })
    };
    if par.parallel(n_frames) {
        scans
            .par_chunks_exact(n_rays)
            .zip(out.par_chunks_exact_mut(frame_len))
            .with_min_len(MIN_FRAMES_PER_TASK)
            .enumerate()
            .map(one)
            .try_reduce(ScanStats::default, |a, b| Ok(a + b))
    } else {
        scans
            .chunks_exact(n_rays)
            .zip(out.chunks_exact_mut(frame_len))
            .enumerate()
            .map(one)
            .try_fold(ScanStats::default(), |acc, s| Ok(acc + s?))
    }
}

/// Encodes one occupancy crop per pose into `out`, one frame after the other.
///
/// # Errors
/// [`EncodeError::BufferLength`] when `out` does not hold `poses.len()` frames;
/// [`EncodeError::InFrame`] for a failing pose.
pub fn encode_occupancy_batch<T: Pixel>(
    grid: &OccupancyGrid,
    map: &MapView<'_>,
    poses: &[Pose],
    out: &mut [T],
    par: Par,
) -> Result<(), EncodeError> {
    let frame_len = grid.frame_len();
    check_len("occupancy batch", poses.len() * frame_len, out.len())?;
    let one = |(frame, (&pose, out)): (usize, (&Pose, &mut [T]))| {
        grid.encode(map, pose, out)
            .map_err(|error| EncodeError::InFrame {
                frame,
                error: Box::new(error),
            })
    };
    if par.parallel(poses.len()) {
        poses
            .par_iter()
            .zip(out.par_chunks_exact_mut(frame_len))
            .with_min_len(MIN_FRAMES_PER_TASK)
            .enumerate()
            .try_for_each(one)
    } else {
        poses
            .iter()
            .zip(out.chunks_exact_mut(frame_len))
            .enumerate()
            .try_for_each(one)
    }
}

/// Decodes polar bar chart images (`frame_len` elements each) into per-column ranges
/// (`width` elements each); see [`PolarBarChart::decode`].
///
/// # Errors
/// [`EncodeError::BufferLength`] when `images` is not a whole number of frames or `out` does
/// not hold `width` ranges per frame.
pub fn decode_polar_batch<T: Pixel>(
    chart: &PolarBarChart,
    images: &[T],
    out: &mut [f32],
    par: Par,
) -> Result<(), EncodeError> {
    let (frame_len, width) = (chart.frame_len(), chart.params().width);
    let n_frames = images.len() / frame_len;
    check_len("polar bar chart batch", n_frames * frame_len, images.len())?;
    check_len("column range batch", n_frames * width, out.len())?;
    if n_frames == 0 {
        return Ok(());
    }
    let one = |(image, out): (&[T], &mut [f32])| chart.decode(image, out);
    if par.parallel(n_frames) {
        images
            .par_chunks_exact(frame_len)
            .zip(out.par_chunks_exact_mut(width))
            .with_min_len(MIN_FRAMES_PER_TASK)
            .try_for_each(one)
    } else {
        images
            .chunks_exact(frame_len)
            .zip(out.chunks_exact_mut(width))
            .try_for_each(one)
    }
}
