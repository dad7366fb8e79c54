//! Lists a track's corners by lap fraction, the unit of the paper's progress metric, so that an
//! evaluation's crash positions (`eval.jsonl`'s per-episode `progress`) can be read as places.
//!
//! ```sh
//! cargo run --release -p racing-track --example corners -- austria [RADIUS_M]
//! ```
//!
//! A corner is a stretch of centreline whose radius stays below `RADIUS_M` (default 8 m); each row
//! gives where it starts and ends as a fraction of the lap from the start line, its tightest radius
//! (of the mid-line over 1 m, as `cargo xtask tracks` measures it),
//! its direction and the narrowest wall-to-wall width in it.

use racing_track::Track;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().ok_or("usage: corners TRACK [RADIUS_M]")?;
    let max_radius: f32 = match args.next() {
        Some(r) => r.parse().map_err(|e| format!("RADIUS_M {r:?}: {e}"))?,
        None => 8.0,
    };
    let track = Track::load(&name)?;
    let c = &track.centreline;
    let tight = |k: usize| c.curvature[k].abs() * max_radius >= 1.0;
    // Start the scan on a straight sample so that no corner is split across the wrap.
    let Some(first_straight) = (0..c.len()).find(|&k| !tight(k)) else {
        return Err(format!("{name}: the whole centreline is tighter than {max_radius} m").into());
    };
    println!(
        "{name}: centreline {:.1} m; corners with radius < {max_radius} m",
        c.length
    );
    println!("  lap fraction     tightest radius   turn    min width");
    let n = c.len();
    let mut k = 0;
    while k < n {
        let i = (first_straight + k) % n;
        if !tight(i) {
            k += 1;
            continue;
        }
        let (start, mut apex, mut width) = (i, i, f32::INFINITY);
        let mut end = i;
        while k < n && tight((first_straight + k) % n) {
            end = (first_straight + k) % n;
            if c.curvature[end].abs() > c.curvature[apex].abs() {
                apex = end;
            }
            width = width.min(c.width_left[end] + c.width_right[end]);
            k += 1;
        }
        println!(
            "  {:.3} – {:.3}    {:>6.2} m          {:<5}   {:.2} m",
            c.s[start] / c.length,
            c.s[end] / c.length,
            1.0 / c.curvature[apex].abs(),
            if c.curvature[apex] > 0.0 {
                "left"
            } else {
                "right"
            },
            width
        );
    }
    Ok(())
}
