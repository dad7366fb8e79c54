//! Compares a track's mesh walls (racecar_gym's `Walls.obj` cut at 0.25 m) with its raster walls
//! (the contour of `drivable_area.png`): loops and segments of each, how far the mesh lies from
//! the raster edge, and the widths across the centreline against each.
//!
//! ```sh
//! cargo run --release -p racing-track --example mesh_walls -- [TRACK ...]
//! ```
//!
//! Without arguments it measures every shipped track. "inside" is the share of mesh vertices on
//! drivable raster pixels, i.e. on the track side of the raster edge.

use racing_track::{Centreline, Track, WallIndex, WallSource};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut names: Vec<String> = std::env::args().skip(1).collect();
    if names.is_empty() {
        names = Track::names();
    }
    println!(
        "| track | mesh loops / segments | raster loops / segments | mesh→raster median / p95 / max | inside | min / mean width mesh | raster |"
    );
    println!("|---|---|---|---|---|---|---|");
    for name in names {
        let track = Track::load(&name)?;
        let mesh = track.walls_for(WallSource::Mesh);
        let raster = track.walls_for(WallSource::Raster);
        let count = |w: &[Vec<_>]| w.iter().map(Vec::len).sum::<usize>();
        let raster_index = WallIndex::new(raster);
        let mut d: Vec<f32> = mesh
            .iter()
            .flatten()
            .map(|&p| raster_index.distance(p))
            .collect();
        d.sort_by(f32::total_cmp);
        let at = |q: f64| d[((d.len() - 1) as f64 * q).round() as usize];
        let inside = mesh
            .iter()
            .flatten()
            .filter(|&&p| track.drivable.is_drivable(p))
            .count() as f64
            / d.len() as f64;
        let widths = |c: &Centreline| {
            let w: Vec<f32> = c
                .width_left
                .iter()
                .zip(&c.width_right)
                .map(|(l, r)| l + r)
                .collect();
            let min = w.iter().copied().fold(f32::INFINITY, f32::min);
            (min, w.iter().sum::<f32>() / w.len() as f32)
        };
        let (mesh_min, mesh_mean) = widths(&track.centreline);
        let raster_line = Centreline::new(track.centreline.points.clone(), &raster_index);
        let (raster_min, raster_mean) = widths(&raster_line);
        println!(
            "| `{name}` | {} / {} | {} / {} | {:.3} / {:.3} / {:.3} m | {:.1} % | {mesh_min:.2} / {mesh_mean:.2} m | {raster_min:.2} / {raster_mean:.2} m |",
            mesh.len(),
            count(mesh),
            raster.len(),
            count(raster),
            at(0.5),
            at(0.95),
            at(1.0),
            100.0 * inside,
        );
        for (k, l) in mesh.iter().enumerate() {
            let mut dl: Vec<f32> = l.iter().map(|&p| raster_index.distance(p)).collect();
            dl.sort_by(f32::total_cmp);
            println!(
                "    loop {k}: {} segments, median {:.3} m, max {:.3} m from the raster walls",
                l.len(),
                dl[dl.len() / 2],
                dl[dl.len() - 1]
            );
        }
    }
    Ok(())
}
