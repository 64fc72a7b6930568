//! PLY meshes and point clouds (ascii, binary little- and big-endian) through
//! `ply-rs-bw`, and a binary little-endian point-cloud writer for inspection.
//!
//! Vertices come from the `vertex` element's `x`, `y`, `z` properties (any
//! numeric type); faces from the `face` element's `vertex_indices` (or
//! `vertex_index`) list, polygons split into fans.

use crate::geometry::TriMesh;
use crate::{Error, Result};
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};
use std::path::Path;

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v as f64,
        Property::UChar(v) => v as f64,
        Property::Short(v) => v as f64,
        Property::UShort(v) => v as f64,
        Property::Int(v) => v as f64,
        Property::UInt(v) => v as f64,
        Property::Float(v) => v as f64,
        Property::Double(v) => v,
        _ => return None,
    })
}

fn index_list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUChar(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUShort(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListInt(v) => v.iter().map(|&x| x as i64).collect(),
        Property::ListUInt(v) => v.iter().map(|&x| x as i64).collect(),
        _ => return None,
    })
}

struct Parsed {
    vertices: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
}

fn parse(path: &Path, bytes: &[u8], want_faces: bool) -> Result<Parsed> {
    let parser = Parser::<DefaultElement>::new();
    let mut src = bytes;
    let ply = parser.read_ply(&mut src).map_err(|e| Error::format(path, format!("invalid or truncated PLY: {e}")))?;
    let verts = ply.payload.get("vertex").ok_or_else(|| Error::format(path, "PLY has no `vertex` element"))?;
    let mut vertices = Vec::with_capacity(verts.len());
    for (i, v) in verts.iter().enumerate() {
        let mut p = [0.0; 3];
        for (k, name) in ["x", "y", "z"].iter().enumerate() {
            p[k] = v
                .get(*name)
                .and_then(scalar)
                .ok_or_else(|| Error::format(path, format!("vertex {i}: missing or non-numeric property `{name}`")))?;
        }
        vertices.push(p);
    }
    let mut faces = Vec::new();
    if want_faces
        && let Some(fs) = ply.payload.get("face") {
            for (fi, f) in fs.iter().enumerate() {
                let idx = f
                    .get("vertex_indices")
                    .or_else(|| f.get("vertex_index"))
                    .and_then(index_list)
                    .ok_or_else(|| Error::format(path, format!("face {fi}: missing list property `vertex_indices`")))?;
                if idx.len() < 3 {
                    return Err(Error::format(path, format!("face {fi} has {} vertices", idx.len())));
                }
                if let Some(&bad) = idx.iter().find(|&&i| i < 0 || i as usize >= vertices.len()) {
                    return Err(Error::format(path, format!("face {fi} references vertex {bad} of {}", vertices.len())));
                }
                for k in 1..idx.len() - 1 {
                    faces.push([idx[0] as u32, idx[k] as u32, idx[k + 1] as u32]);
                }
            }
        }
    Ok(Parsed { vertices, faces })
}

/// Reads a triangle mesh; a PLY without faces is an error.
pub fn read_mesh(path: &Path) -> Result<TriMesh> {
    parse_mesh(path, &crate::error::read_file(path)?)
}

/// Parses the bytes of a PLY triangle mesh (`path` names it in errors); a
/// PLY without faces is an error.
pub fn parse_mesh(path: &Path, bytes: &[u8]) -> Result<TriMesh> {
    let p = parse(path, bytes, true)?;
    if p.faces.is_empty() {
        return Err(Error::format(path, format!("PLY has no faces ({} vertices)", p.vertices.len())));
    }
    Ok(TriMesh { vertices: p.vertices, faces: p.faces })
}

/// Reads a PLY file as it is: its vertices and its faces (none for a point
/// cloud).
pub fn read_any(path: &Path) -> Result<TriMesh> {
    let bytes = crate::error::read_file(path)?;
    let p = parse(path, &bytes, true)?;
    Ok(TriMesh { vertices: p.vertices, faces: p.faces })
}

/// Reads the vertices of a PLY file as a point cloud (faces are ignored).
pub fn read_points(path: &Path) -> Result<Vec<[f64; 3]>> {
    let bytes = crate::error::read_file(path)?;
    Ok(parse(path, &bytes, false)?.vertices)
}

/// The bytes of a binary little-endian PLY point cloud, with an optional
/// RGB colour per point.
pub fn points_to_ply(points: &[[f32; 3]], colors: Option<&[[u8; 3]]>) -> Vec<u8> {
    let mut out = Vec::with_capacity(200 + points.len() * 15);
    let mut header = format!("ply\nformat binary_little_endian 1.0\ncomment written by hortbench\nelement vertex {}\n", points.len());
    header.push_str("property float x\nproperty float y\nproperty float z\n");
    if colors.is_some() {
        header.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    header.push_str("end_header\n");
    out.extend_from_slice(header.as_bytes());
    for (i, p) in points.iter().enumerate() {
        for x in p {
            out.extend_from_slice(&x.to_le_bytes());
        }
        if let Some(c) = colors {
            out.extend_from_slice(&c[i]);
        }
    }
    out
}

/// Writes a point cloud as binary little-endian PLY (atomically).
pub fn write_points(path: &Path, points: &[[f32; 3]], colors: Option<&[[u8; 3]]>) -> Result<()> {
    crate::error::write_file_atomic(path, &points_to_ply(points, colors))
}

/// The bytes of a binary little-endian PLY triangle mesh (double
/// coordinates, so metres round-trip exactly).
pub fn mesh_to_ply(mesh: &TriMesh) -> Vec<u8> {
    let mut out = Vec::with_capacity(300 + mesh.vertices.len() * 24 + mesh.faces.len() * 13);
    let header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment written by hortbench\nelement vertex {}\n\
         property double x\nproperty double y\nproperty double z\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        mesh.vertices.len(),
        mesh.faces.len()
    );
    out.extend_from_slice(header.as_bytes());
    for v in &mesh.vertices {
        for x in v {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    for f in &mesh.faces {
        out.push(3);
        for i in f {
            out.extend_from_slice(&i.to_le_bytes());
        }
    }
    out
}

/// Writes a triangle mesh as binary little-endian PLY (atomically).
pub fn write_mesh(path: &Path, mesh: &TriMesh) -> Result<()> {
    crate::error::write_file_atomic(path, &mesh_to_ply(mesh))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binary_mesh_round_trips() {
        let m = TriMesh { vertices: vec![[0.1, 0.2, 0.3], [1.0 / 3.0, 0.0, 0.5], [0.0, 0.01, 0.5]], faces: vec![[0, 1, 2], [2, 1, 0]] };
        let p = parse(Path::new("m.ply"), &mesh_to_ply(&m), true).unwrap();
        assert_eq!((p.vertices, p.faces), (m.vertices, m.faces));
    }

    const ASCII_QUAD: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";

    #[test]
    fn ascii_quad_is_split_into_two_triangles() {
        let p = parse(Path::new("q.ply"), ASCII_QUAD.as_bytes(), true).unwrap();
        assert_eq!(p.vertices.len(), 4);
        assert_eq!(p.faces, vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn binary_cloud_round_trips() {
        let pts = vec![[0.5f32, -1.0, 2.25], [3.0, 4.0, 5.0]];
        let bytes = points_to_ply(&pts, None);
        let p = parse(Path::new("c.ply"), &bytes, false).unwrap();
        assert_eq!(p.vertices, vec![[0.5, -1.0, 2.25], [3.0, 4.0, 5.0]]);
    }

    #[test]
    fn binary_little_endian_mesh() {
        let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\n\
element face 1\nproperty list uchar uint vertex_indices\nend_header\n"
            .to_vec();
        for v in [[0.0f64, 0.0, 0.5], [0.01, 0.0, 0.5], [0.0, 0.01, 0.5]] {
            for x in v {
                bytes.extend_from_slice(&x.to_le_bytes());
            }
        }
        bytes.push(3);
        for i in [0u32, 1, 2] {
            bytes.extend_from_slice(&i.to_le_bytes());
        }
        let p = parse(Path::new("m.ply"), &bytes, true).unwrap();
        assert_eq!(p.vertices[1], [0.01, 0.0, 0.5]);
        assert_eq!(p.faces, vec![[0, 1, 2]]);
        // Cut inside the face list: an error, not a partial mesh.
        assert!(parse(Path::new("m.ply"), &bytes[..bytes.len() - 2], true).is_err());
    }

    #[test]
    fn truncated_binary_is_an_error() {
        let pts = vec![[0.5f32, -1.0, 2.25]; 10];
        let bytes = points_to_ply(&pts, None);
        let e = parse(Path::new("t.ply"), &bytes[..bytes.len() - 7], false).err().unwrap();
        assert!(e.to_string().contains("t.ply"), "{e}");
    }

    #[test]
    fn face_index_out_of_range() {
        let bad = ASCII_QUAD.replace("4 0 1 2 3", "3 0 1 7");
        let e = parse(Path::new("b.ply"), bad.as_bytes(), true).err().unwrap();
        assert!(e.to_string().contains("face 0 references vertex 7"), "{e}");
    }
}
