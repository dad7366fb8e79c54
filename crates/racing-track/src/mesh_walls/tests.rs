//! The section, chaining, merging and orientation on small hand-written meshes.

use super::*;

/// A square ring, written as Blender would: a 1 m tall wall block between the squares of
/// half-size 5.5 m and 5 m about the origin (its outer face is the border of the slab, which the
/// car cannot reach), and an island block of half-size 3 m. Faces are quads in every index form;
/// one island face is written twice, the second time reversed (a double-sided wall, as in
/// Austria's mesh), and two caps lie flat at z = 1.
const SQUARE_RING: &str = "\
# Blender v2.91.0 OBJ File: 'ring.blend'
mtllib Walls.mtl
o Outer
v -5.5 -5.5 0
v 5.5 -5.5 0
v 5.5 5.5 0
v -5.5 5.5 0
v -5.5 -5.5 1
v 5.5 -5.5 1
v 5.5 5.5 1
v -5.5 5.5 1
v -5 -5 0
v 5 -5 0
v 5 5 0
v -5 5 0
v -5 -5 1
v 5 -5 1
v 5 5 1
v -5 5 1
vt 0 0
vn 0 -1 0
usemtl Wall
s off
f 1/1/1 2/1/1 6/1/1 5/1/1
f 2/1/1 3/1/1 7/1/1 6/1/1
f 3/1 4/1 8/1 7/1
f 4 1 5 8
f 9//1 10//1 14//1 13//1
f 10 11 15 14
f 11 12 16 15
f 12 9 13 16
f 5 6 14 13
o Island
v -3 -3 0
v 3 -3 0
v 3 3 0
v -3 3 0
v -3 -3 1
v 3 -3 1
v 3 3 1
v -3 3 1
f -8 -7 -3 -4
f -7 -6 -2 -3
f -6 -5 -1 -2
f -5 -8 -4 -1
f -4 -3 -2 -1
f -3 -4 -8 -7
";

fn walls_of(text: &str, start: Vec2) -> Result<MeshWalls, TrackError> {
    let path = Path::new("ring/walls.obj");
    let mesh = parse_obj(text, path)?;
    mesh_walls(&mesh, WALL_SECTION_HEIGHT_M as f64, start, path)
}

/// The loop rotated to start at its lexicographically smallest point, for exact comparisons.
fn normalised(l: &[Vec2]) -> Vec<[f32; 2]> {
    let k = (0..l.len())
        .min_by(|&a, &b| l[a].to_array().partial_cmp(&l[b].to_array()).unwrap())
        .unwrap();
    (0..l.len())
        .map(|i| l[(k + i) % l.len()].to_array())
        .collect()
}

#[test]
fn square_ring_gives_the_outer_wall_ccw_and_the_island_cw() {
    let path = Path::new("ring/walls.obj");
    let mesh = parse_obj(SQUARE_RING, path).unwrap();
    let all = section_outlines(&mesh, WALL_SECTION_HEIGHT_M as f64, path).unwrap();
    assert_eq!(all.len(), 3, "slab border, outer wall, island");
    let walls = walls_of(SQUARE_RING, Vec2::new(4.0, 0.0)).unwrap();
    assert_eq!(walls.loops.len(), 2);
    // Exactly the corners: the collinear points where the quads' diagonals cross the plane are
    // merged away, the slab's border is dropped.
    assert_eq!(
        normalised(&walls.loops[0]),
        vec![[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]]
    );
    assert_eq!(
        normalised(&walls.loops[1]),
        vec![[-3.0, -3.0], [-3.0, 3.0], [3.0, 3.0], [3.0, -3.0]]
    );
    assert_eq!(signed_area(&walls.loops[0]), 100.0);
    assert_eq!(signed_area(&walls.loops[1]), -36.0);
    for (p, inside) in [
        (Vec2::new(4.0, 0.0), true),
        (Vec2::new(0.0, -4.9), true),
        (Vec2::ZERO, false),
        (Vec2::new(5.2, 0.0), false),
        (Vec2::new(7.0, 0.0), false),
    ] {
        assert_eq!(walls.contains(p), inside, "{p}");
    }
}

#[test]
fn orientation_does_not_depend_on_the_face_order_or_winding() {
    // The same ring with every face written backwards.
    let reversed: String = SQUARE_RING
        .lines()
        .map(|l| match l.strip_prefix("f ") {
            Some(rest) => {
                let mut v: Vec<&str> = rest.split_whitespace().collect();
                v.reverse();
                format!("f {}\n", v.join(" "))
            }
            None => format!("{l}\n"),
        })
        .collect();
    let a = walls_of(SQUARE_RING, Vec2::new(0.0, 4.0)).unwrap();
    let b = walls_of(&reversed, Vec2::new(0.0, 4.0)).unwrap();
    for (x, y) in a.loops.iter().zip(&b.loops) {
        assert_eq!(normalised(x), normalised(y));
    }
}

#[test]
fn a_start_outside_every_outline_is_an_error() {
    let err = walls_of(SQUARE_RING, Vec2::new(8.0, 0.0)).unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(err, TrackError::MeshWalls { .. })
            && msg.contains("ring/walls.obj")
            && msg.contains("encloses the start line"),
        "{msg}"
    );
}

#[test]
fn an_open_section_is_an_error_naming_the_gap() {
    // Without one side face of the island its outline has two loose ends.
    let text = SQUARE_RING.replace("f -7 -6 -2 -3\n", "");
    let msg = walls_of(&text, Vec2::new(4.0, 0.0))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("ring/walls.obj") && msg.contains("not closed") && msg.contains("(3.0000,"),
        "{msg}"
    );
}

/// A 1 m tall prism over the polygon `corners`, with negative indices (self-contained).
fn prism(corners: &[(f64, f64)]) -> String {
    let n = corners.len() as i64;
    let mut s = String::new();
    for z in [0.0, 1.0] {
        for (x, y) in corners {
            s += &format!("v {x} {y} {z}\n");
        }
    }
    for k in 0..n {
        let (a, b) = (k, (k + 1) % n);
        let idx = |i: i64| i - 2 * n;
        s += &format!("f {} {} {} {}\n", idx(a), idx(b), idx(b + n), idx(a + n));
    }
    s
}

#[test]
fn touching_blocks_are_an_error_naming_the_branch() {
    let mut text = prism(&[(-9.0, -9.0), (9.0, -9.0), (9.0, 9.0), (-9.0, 9.0)]);
    text += &prism(&[(-3.0, -1.0), (-1.0, -1.0), (-1.0, 1.0), (-3.0, 1.0)]);
    text += &prism(&[(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]);
    let msg = walls_of(&text, Vec2::new(5.0, 0.0))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("branches at (-1.0000, "), "{msg}");
}

#[test]
fn a_cut_outside_the_mesh_is_an_error_naming_its_height() {
    let text = SQUARE_RING.replace(" 0\n", " 0.5\n");
    let msg = walls_of(&text, Vec2::new(4.0, 0.0))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("no wall face crosses the height z = 0.25 m")
            && msg.contains("z = 0.500 … 1.000 m"),
        "{msg}"
    );
}

#[test]
fn curved_walls_are_merged_within_the_tolerance() {
    // A round room of radius 6 m with 2000 sides (sagitta 5e-6 m each): runs of them merge,
    // and every section point stays within the tolerance of the merged wall.
    let n = 2000;
    let corners: Vec<(f64, f64)> = (0..n)
        .map(|k| {
            let a = k as f64 / n as f64 * std::f64::consts::TAU;
            (6.0 * a.cos(), 6.0 * a.sin())
        })
        .collect();
    let walls = walls_of(&prism(&corners), Vec2::ZERO).unwrap();
    let room = &walls.loops[0];
    assert!(room.len() < n / 4, "{} points", room.len());
    for (x, y) in &corners {
        let p = Vec2::new(*x as f32, *y as f32);
        let d = (0..room.len())
            .map(|k| {
                crate::boundary::point_segment_distance(p, room[k], room[(k + 1) % room.len()])
            })
            .fold(f32::INFINITY, f32::min);
        assert!(d <= MESH_WALL_TOLERANCE_M + 1e-5, "{p}: {d}");
    }
    assert!(signed_area(room) > 0.0);
}

#[test]
fn snapping_merges_points_closer_than_the_quantum() {
    let mut snap = Snap::default();
    let a = snap.id(DVec2::new(1.0, 2.0));
    // Across a cell border, within the quantum: the same point.
    assert_eq!(snap.id(DVec2::new(1.0 + 0.6e-4, 2.0 - 0.5e-4)), a);
    assert_ne!(snap.id(DVec2::new(1.0 + 3e-4, 2.0)), a);
}

#[test]
fn the_shipped_meshes_give_two_walls_each() {
    // Austria's mesh is the walls' surfaces alone (every face twice); the others are slabs with
    // the track cut out, whose border is a third outline the car cannot reach.
    for (name, outlines) in [
        ("austria", 2),
        ("columbia", 3),
        ("treitlstrasse", 3),
        ("treitlstrasse_v2", 3),
    ] {
        let path = crate::tracks_dir().join(name).join("walls.obj");
        let text = std::fs::read_to_string(&path).unwrap();
        let mesh = parse_obj(&text, &path).unwrap();
        let all = section_outlines(&mesh, WALL_SECTION_HEIGHT_M as f64, &path).unwrap();
        assert_eq!(all.len(), outlines, "{name}");
        let walls = load_mesh_walls(&path, Vec2::ZERO).unwrap();
        assert_eq!(walls.loops.len(), 2, "{name}");
        assert!(signed_area(&walls.loops[0]) > 0.0 && signed_area(&walls.loops[1]) < 0.0);
        let segments: Vec<usize> = walls.loops.iter().map(Vec::len).collect();
        println!("{name}: {outlines} outlines in the section, walls of {segments:?} segments");
    }
}
