//! A reader for the part of Wavefront OBJ that wall meshes use: vertex positions and faces.
//!
//! racecar_gym's `meshes/Walls.obj` files are Blender exports: `v x y z` lines, `f` lines whose
//! entries are `v`, `v/vt`, `v//vn` or `v/vt/vn` (indices from 1, negative ones counting back from
//! the latest vertex), and lines this reader skips (`vt`, `vn`, `o`, `g`, `s`, `usemtl`, `mtllib`,
//! comments). Polygons are fan-triangulated, which is exact for the convex faces Blender writes.
//! Every problem is an error naming the file and line: a user's mesh must never panic the loader.

use std::path::Path;

use glam::DVec3;

use super::TrackError;

/// The triangles of an OBJ file.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct ObjMesh {
    /// Vertex positions, in file order.
    pub vertices: Vec<DVec3>,
    /// Triangles as indices into `vertices` (polygons fan-triangulated).
    pub triangles: Vec<[u32; 3]>,
}

/// Most vertices a mesh may have: indices are `u32`, and a wall mesh of a 1:10 track has
/// thousands, so anything near this is not a wall mesh.
const MAX_VERTICES: usize = 1 << 26;

/// Largest coordinate magnitude accepted (m): a 1000 km map is no track, and the bound keeps
/// every later product and difference of coordinates finite.
const MAX_COORDINATE_M: f64 = 1e6;

/// Parses OBJ text; `path` names the file in errors.
pub(crate) fn parse_obj(text: &str, path: &Path) -> Result<ObjMesh, TrackError> {
    let mut mesh = ObjMesh::default();
    for (k, raw) in text.lines().enumerate() {
        let bad = |message: String| TrackError::Obj {
            path: path.into(),
            line: k + 1,
            message,
        };
        let line = raw.split('#').next().unwrap_or("");
        let mut fields = line.split_whitespace();
        match fields.next() {
            Some("v") => {
                let xyz: Vec<&str> = fields.take(3).collect();
                let mut p = [0.0f64; 3];
                if xyz.len() < 3 {
                    return Err(bad(format!(
                        "a vertex needs three coordinates `v x y z`, found {}",
                        xyz.len()
                    )));
                }
                for (out, f) in p.iter_mut().zip(&xyz) {
                    *out = f
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| bad(format!("{f:?} is not a finite number")))?;
                    if out.abs() > MAX_COORDINATE_M {
                        return Err(bad(format!(
                            "coordinate {f} is beyond ±{MAX_COORDINATE_M} m"
                        )));
                    }
                }
                if mesh.vertices.len() >= MAX_VERTICES {
                    return Err(bad(format!("more than {MAX_VERTICES} vertices")));
                }
                mesh.vertices.push(DVec3::from_array(p));
            }
            Some("f") => {
                let mut corners = Vec::new();
                for entry in fields {
                    corners.push(vertex_index(entry, mesh.vertices.len()).map_err(&bad)?);
                }
                if corners.len() < 3 {
                    return Err(bad(format!(
                        "a face needs at least 3 vertices, found {}",
                        corners.len()
                    )));
                }
                for w in 1..corners.len() - 1 {
                    mesh.triangles
                        .push([corners[0], corners[w], corners[w + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(mesh)
}

/// The 0-based vertex index of a face entry `v`, `v/vt`, `v//vn` or `v/vt/vn`, given the number
/// of vertices defined so far (faces may only use those, as in Blender's exports).
fn vertex_index(entry: &str, defined: usize) -> Result<u32, String> {
    let first = entry.split('/').next().unwrap_or("");
    let i: i64 = first
        .parse()
        .map_err(|_| format!("face entry {entry:?}: {first:?} is not a vertex index"))?;
    let index = match i {
        0 => return Err(format!("face entry {entry:?}: vertex indices start at 1")),
        i if i > 0 => i - 1,
        i => defined as i64 + i,
    };
    if index < 0 || index >= defined as i64 {
        return Err(format!(
            "face entry {entry:?}: vertex {i} is not defined ({defined} vertices so far)"
        ));
    }
    Ok(index as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ObjMesh, TrackError> {
        parse_obj(text, Path::new("walls.obj"))
    }

    #[test]
    fn all_index_forms_and_polygons() {
        let text = "# Blender\no Walls\nv 0 0 0\nv 1 0 0\nv 1 1 0 # corner\nv 0 1 0\n\
                    vt 0 0\nvn 0 0 1\ns off\nf 1/1/1 2/1/1 3/1/1\nf 1//1 3//1 4//1\n\
                    f -4 -3 -2 -1\nf 1/1 2/1 3/1\n";
        let mesh = parse(text).unwrap();
        assert_eq!(mesh.vertices.len(), 4);
        assert_eq!(mesh.vertices[2], DVec3::new(1.0, 1.0, 0.0));
        assert_eq!(
            mesh.triangles,
            vec![[0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 2, 3], [0, 1, 2]]
        );
    }

    #[test]
    fn malformed_lines_are_errors_naming_file_and_line() {
        for (text, line, words) in [
            ("v 0 0\n", 1, "three coordinates"),
            ("v 0 0 0\nv 0 x 0\n", 2, "not a finite number"),
            ("v 0 0 nan\n", 1, "not a finite number"),
            ("v 0 2e6 0\n", 1, "beyond"),
            ("v 0 0 0\nv 1 0 0\nf 1 2\n", 3, "at least 3"),
            ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 4\n", 4, "not defined"),
            ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 0 1 2\n", 4, "start at 1"),
            ("v 0 0 0\nv 1 0 0\nv 1 1 0\nf -4 1 2\n", 4, "not defined"),
            (
                "v 0 0 0\nv 1 0 0\nv 1 1 0\nf a/1 1 2\n",
                4,
                "not a vertex index",
            ),
            ("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 1 1 0\n", 1, "not defined"),
        ] {
            let err = parse(text).unwrap_err();
            let msg = err.to_string();
            assert!(
                matches!(err, TrackError::Obj { line: l, .. } if l == line)
                    && msg.contains("walls.obj")
                    && msg.contains(words),
                "{text:?}: {msg}"
            );
        }
    }
}
