//! Summary figures of a track, comparable with the paper's Table 4.
//!
//! The paper's track lengths are racecar_gym's progress normaliser: the largest *chessboard*
//! (8-neighbour, diagonal step = 1 px) wavefront distance from the start line. That metric
//! undercounts diagonal travel by up to 29 % and follows the inside of every corner, so it is
//! 15–21 % shorter than the centreline. [`TrackStats`] reports both: `progress_length_m`
//! reproduces Table 4 within 0.5 %, `length_m` is the length a car following the mid-line drives.

use serde::Serialize;

use super::wavefront::{wavefront, STEP};
use super::Track;

/// One row of the paper's Table 4, as printed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperTrackRow {
    /// Track name (the shipped directory name).
    pub track: &'static str,
    /// "Length" (m): racecar_gym's progress normaliser, compare with
    /// [`TrackStats::progress_length_m`].
    pub length_m: f32,
    /// "Min width" (m).
    pub min_width_m: f32,
    /// "Min radius" (m).
    pub min_radius_m: f32,
}

/// The paper's Table 4: the three evaluation tracks.
pub const PAPER_TABLE4: [PaperTrackRow; 3] = [
    PaperTrackRow {
        track: "austria",
        length_m: 79.45,
        min_width_m: 1.86,
        min_radius_m: 2.78,
    },
    PaperTrackRow {
        track: "columbia",
        length_m: 61.20,
        min_width_m: 3.53,
        min_radius_m: 7.68,
    },
    PaperTrackRow {
        track: "treitlstrasse",
        length_m: 51.65,
        min_width_m: 0.89,
        min_radius_m: 3.55,
    },
];

/// Length, widths and tightest radius of a track.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct TrackStats {
    /// Centreline (mid-line) length (m): the arc length progress is measured along.
    pub length_m: f32,
    /// racecar_gym's progress normaliser (m): the largest chessboard wavefront distance from the
    /// start line, the quantity the paper's Table 4 lists as track length.
    pub progress_length_m: f32,
    /// Smallest wall-to-wall width across the centreline (m): min of `width_left + width_right`,
    /// against [`Track::walls`] (the mesh walls on the shipped tracks).
    ///
    /// Against the raster walls it is within 0.1 m (two pixels) of Table 4 on the three tracks,
    /// but not with one sign: 0.09 m below on Austria, 0.08 m below on Columbia, 0.10 m above on
    /// Treitlstrasse (those walls run along pixel edges and the widths are perpendicular to the
    /// smoothed mid-line; the paper's exact definition is not known). Between the mesh walls
    /// Austria is 0.23 m below Table 4 (1.63 m): racecar_gym's walls stand 7–10 cm inside the edge
    /// of its drivable raster there; Columbia (3.45 m) and Treitlstrasse (0.96 m) barely change.
    pub min_width_m: f32,
    /// Radius of the tightest centreline curve (m): `1 / max |curvature|`, with curvature taken
    /// over [`super::CURVATURE_WINDOW_M`].
    ///
    /// Table 4's radii are 2.6–5.2 times larger than this on the shipped tracks, and still about
    /// twice as large as the tightest curve over a 6 m window, so the paper measured something
    /// else (perhaps a whole corner's radius). The mid-line's tightest curves are where it rounds
    /// a sharp inner wall corner, as on Austria's V-shaped hairpin.
    pub min_radius_m: f32,
    /// Mean wall-to-wall width along the centreline (m).
    pub mean_width_m: f32,
}

impl Track {
    /// Length, min/mean width and min radius of the centreline, plus racecar_gym's progress
    /// normaliser (which runs one more wavefront over the raster: a few tens of milliseconds).
    pub fn stats(&self) -> TrackStats {
        let c = &self.centreline;
        let widths = c.width_left.iter().zip(&c.width_right).map(|(l, r)| l + r);
        let min_width_m = widths.clone().fold(f32::INFINITY, f32::min);
        let mean_width_m = widths.sum::<f32>() / c.len().max(1) as f32;
        let max_k = c.curvature.iter().fold(0.0f32, |a, k| a.max(k.abs()));
        let (dist, _) = wavefront(&self.drivable.crop_to_drivable(2), self.start, STEP);
        let progress_length_m = dist
            .iter()
            .filter(|d| d.is_finite())
            .fold(0.0f32, |a, &b| a.max(b));
        TrackStats {
            length_m: c.length,
            progress_length_m,
            min_width_m,
            min_radius_m: 1.0 / max_k,
            mean_width_m,
        }
    }
}
