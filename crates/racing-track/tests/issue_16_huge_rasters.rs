//! Issue 16: sizes read from a user's file reached an allocation or an integer product
//! unchecked. A centreline CSV with huge coordinates (or a tiny raster resolution) asked
//! `GridMap::new` for petabytes and aborted the process; a PNG whose header claims
//! 100 x 4294967295 pixels had its output buffer allocated before any pixel was read; a PGM
//! header whose width times height overflows `usize` panicked on the product. Each is now
//! refused with an error naming the file, before anything is allocated.

use racing_track::{Pose, Track, TrackError};

mod common;
use common::{fix_png_crcs, gray_png, scratch, scratch_file};

fn square_csv(half: f32) -> String {
    let mut s = String::new();
    for (x, y) in [(-half, -half), (half, -half), (half, half), (-half, half)] {
        s += &format!("{x},{y},1.0,1.0\n");
    }
    s
}

#[test]
fn centreline_with_huge_coordinates_is_refused_not_an_out_of_memory_abort() {
    let path = scratch_file("csv", "huge.csv", square_csv(1e30));
    let e = Track::from_centreline_csv(&path, 0.1).unwrap_err();
    assert!(matches!(e, TrackError::Invalid { .. }), "{e}");
    assert!(
        e.to_string().contains("huge.csv") && e.to_string().contains("pixels"),
        "{e}"
    );
    // A sane track at a resolution far too fine for it.
    std::fs::write(&path, square_csv(50.0)).unwrap();
    let e = Track::from_centreline_csv(&path, 1e-6).unwrap_err();
    assert!(e.to_string().contains("coarser resolution"), "{e}");
}

/// Loads a ROS map in a fresh scratch directory `tag` whose YAML names the image `image`,
/// written with `bytes`: the error, which must be an image error.
fn ros_map_error(tag: &str, image: &str, bytes: &[u8]) -> TrackError {
    let dir = scratch(tag);
    std::fs::write(dir.join(image), bytes).unwrap();
    let yaml = format!("image: {image}\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n");
    std::fs::write(dir.join("map.yaml"), yaml).unwrap();
    let e = Track::from_ros_map(dir.join("map.yaml"), Pose::new(0.1, 0.1, 0.0)).unwrap_err();
    assert!(matches!(e, TrackError::Image { .. }), "{e}");
    e
}

#[test]
fn png_header_of_huge_size_is_refused_before_allocating() {
    let mut png = gray_png(4, 4, &[255; 16]);
    // The IHDR height (after the signature, the chunk's length and type, and the width), with
    // the CRCs repaired so that the decoder reads the header.
    png[20..24].copy_from_slice(&u32::MAX.to_be_bytes());
    let e = ros_map_error("png", "map.png", &fix_png_crcs(png));
    assert!(
        e.to_string().contains("map.png") && e.to_string().contains("4294967295"),
        "{e}"
    );
}

#[test]
fn pgm_header_whose_size_overflows_is_refused() {
    let mut pgm = b"P5\n9223372036854775807 100\n255\n".to_vec();
    pgm.extend_from_slice(&[254; 64]);
    let e = ros_map_error("pgm", "map.pgm", &pgm);
    assert!(e.to_string().contains("map.pgm"), "{e}");
}
