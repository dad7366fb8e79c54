//! Mesh walls: racecar_gym's `Walls.obj` against the raster walls on the shipped tracks, the
//! raster walls kept exactly, and user folders with a mesh.

use std::path::Path;

use racing_track::{tracks_dir, Track, TrackError, WallIndex, WallSource};
use rand::SeedableRng;

mod common;
use common::scratch;

const SHIPPED: [&str; 4] = ["austria", "columbia", "treitlstrasse", "treitlstrasse_v2"];

/// Distances from the mesh walls' vertices to the nearest raster wall, sorted.
fn mesh_to_raster(track: &Track) -> Vec<f32> {
    let raster = WallIndex::new(track.walls_for(WallSource::Raster));
    let mut d: Vec<f32> = track
        .walls_for(WallSource::Mesh)
        .iter()
        .flatten()
        .map(|&p| raster.distance(p))
        .collect();
    d.sort_by(f32::total_cmp);
    d
}

#[test]
fn shipped_tracks_use_their_wall_mesh() {
    for name in SHIPPED {
        let track = Track::load(name).unwrap();
        assert!(track.has_mesh_walls(), "{name}");
        assert_eq!(track.walls_for(WallSource::Mesh), &track.walls[..]);
        assert_ne!(track.walls_for(WallSource::Raster), &track.walls[..]);
        assert_eq!(track.walls.len(), 2, "{name}");
        assert_eq!(track.walls_for(WallSource::Raster).len(), 2, "{name}");
        assert_eq!(track.wall_index.n_segments(), track.n_wall_segments());
    }
}

#[test]
fn austria_mesh_walls_stand_inside_the_raster_edge() {
    // racecar_gym's Austria walls stand 7–10 cm inside the edge of its drivable raster, on the
    // track side of it: the track is ~8 % narrower than the raster says.
    let track = Track::load("austria").unwrap();
    let d = mesh_to_raster(&track);
    let median = d[d.len() / 2];
    assert!((0.05..=0.12).contains(&median), "median {median}");
    assert!(d[d.len() - 1] < 0.15, "max {}", d[d.len() - 1]);
    let mesh = track.walls_for(WallSource::Mesh);
    assert!(mesh
        .iter()
        .flatten()
        .all(|&p| track.drivable.is_drivable(p)));
    let stats = track.stats();
    assert!(
        (1.55..1.70).contains(&stats.min_width_m) && (1.62..1.78).contains(&stats.mean_width_m),
        "{stats:?}"
    );
}

#[test]
fn columbia_mesh_walls_match_the_raster_edge() {
    let d = mesh_to_raster(&Track::load("columbia").unwrap());
    assert!(d[d.len() / 2] < 0.03, "median {}", d[d.len() / 2]);
    assert!(d[d.len() - 1] < 0.06, "max {}", d[d.len() - 1]);
}

/// A copy of a shipped track folder without its mesh (and without the unused progress map).
fn copy_without_mesh(name: &str, tag: &str) -> std::path::PathBuf {
    let dir = scratch(tag).join(name);
    std::fs::create_dir_all(&dir).unwrap();
    let src = tracks_dir().join(name);
    for f in [&format!("{name}.yml"), "drivable_area.png", "starts.csv"] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    dir
}

#[test]
fn raster_walls_are_the_walls_of_the_track_without_its_mesh() {
    let with_mesh = Track::load("austria").unwrap();
    let without = Track::from_dir(copy_without_mesh("austria", "no-mesh")).unwrap();
    assert!(!without.has_mesh_walls());
    assert_eq!(with_mesh.walls_for(WallSource::Raster), &without.walls[..]);
    assert_eq!(without.walls_for(WallSource::Raster), &without.walls[..]);
    assert_eq!(without.walls_for(WallSource::Mesh), &without.walls[..]);
    assert_eq!(with_mesh.centreline.points, without.centreline.points);
    // Random starts against the raster walls are the draws of the track without a mesh.
    let draw = |t: &Track, source| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        (0..50)
            .map(|_| t.random_start_for(source, &mut rng))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        draw(&with_mesh, WallSource::Raster),
        draw(&without, WallSource::Mesh)
    );
    assert_ne!(
        draw(&with_mesh, WallSource::Mesh),
        draw(&without, WallSource::Mesh)
    );
}

#[test]
fn a_package_folder_reads_meshes_walls_obj() {
    let dir = copy_without_mesh("columbia", "package");
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    std::fs::copy(
        tracks_dir().join("columbia/walls.obj"),
        dir.join("meshes/Walls.obj"),
    )
    .unwrap();
    let track = Track::from_dir(&dir).unwrap();
    assert!(track.has_mesh_walls());
    assert_eq!(track.walls, Track::load("columbia").unwrap().walls);
}

#[test]
fn a_mesh_that_does_not_fit_the_raster_is_refused() {
    // Columbia's walls around Austria's raster: Austria's centreline leaves them.
    let dir = copy_without_mesh("austria", "mismatch");
    let obj = dir.join("walls.obj");
    std::fs::copy(tracks_dir().join("columbia/walls.obj"), &obj).unwrap();
    let err = Track::from_dir(&dir).unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(err, TrackError::MeshWalls { .. }) && msg.contains(&*obj.to_string_lossy()),
        "{msg}"
    );
    println!("{msg}");
    // A broken line names the file and the line.
    std::fs::write(&obj, "v 0 0 0\nf 1 2 3\n").unwrap();
    let msg = Track::from_dir(&dir).unwrap_err().to_string();
    assert!(
        msg.contains(&*obj.to_string_lossy()) && msg.contains("line 2"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(dir.parent().unwrap_or(Path::new("")));
}
