//! Wavefront OBJ meshes: reading through `tobj` (positions and triangulated
//! faces of every object in the file, welded by position index) and a plain
//! `v`/`f` writer whose numbers round-trip exactly.

use crate::geometry::TriMesh;
use crate::{Error, Result};
use std::fmt::Write as _;
use std::path::Path;

/// Reads every object of an OBJ file into one mesh.
pub fn read_mesh(path: &Path) -> Result<TriMesh> {
    let bytes = crate::error::read_file(path)?;
    parse_mesh(&bytes).map_err(|m| Error::format(path, m))
}

/// Parses the bytes of an OBJ file into one mesh. Material libraries
/// (`mtllib`) are never opened: only geometry is read, so an OBJ cannot make
/// the reader open another file.
pub fn parse_mesh(bytes: &[u8]) -> std::result::Result<TriMesh, String> {
    check_records(bytes)?;
    let opts = tobj::LoadOptions { triangulate: true, single_index: false, ..Default::default() };
    let mut reader = std::io::BufReader::new(bytes);
    let (models, _materials) = tobj::load_obj_buf(&mut reader, &opts, |_| Ok(Default::default()))
        .map_err(|e| format!("invalid OBJ: {e}"))?;
    let mut mesh = TriMesh::default();
    for m in &models {
        let pos = &m.mesh.positions;
        if pos.len() % 3 != 0 {
            return Err(format!("object `{}` has a partial vertex", m.name));
        }
        let part = TriMesh {
            vertices: pos.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            faces: m.mesh.indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        };
        mesh.append(&part);
    }
    // tobj drops vertices that no face uses, so a face-less file reads as empty.
    if mesh.faces.is_empty() {
        return Err("OBJ has no faces".into());
    }
    Ok(mesh)
}

/// Checks every `v` and `f` record before tobj reads the file, so that a
/// truncated or corrupt file is an error naming its line instead of a mesh
/// with fewer faces: a `v` line needs three coordinates, an `f` line three
/// vertex references, each index an integer that refers to an existing
/// position (and texture coordinate / normal; negative indices count back
/// from the records read so far, as the format says). A file that ends
/// without a newline on a broken record says so (a cut download).
pub fn check_records(bytes: &[u8]) -> std::result::Result<(), String> {
    // One pass: negative indices are checked against the records seen so
    // far, the largest positive index of each kind against the file's total
    // at the end (a face may precede the vertices it uses).
    let mut seen = [0i64; 3];
    let mut largest: [(i64, usize, &[u8]); 3] = [(0, 0, &[]); 3];
    let n_lines = bytes.split(|&b| b == b'\n').count();
    let unterminated = !bytes.ends_with(b"\n");
    let message = |i: usize, line: &[u8], msg: String| {
        let cut = if unterminated && i + 1 == n_lines { "; the file ends on this line without a newline: truncated?" } else { "" };
        format!("line {}: {msg} (`{}`){cut}", i + 1, String::from_utf8_lossy(&line[..line.len().min(80)]))
    };
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = raw.trim_ascii();
        let mut tokens = line.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty());
        let Some(tag) = tokens.next() else { continue };
        let fail = |msg: String| Err(message(i, line, msg));
        match tag {
            b"v" | b"vt" | b"vn" => {
                let (k, need) = match tag {
                    b"v" => (0, 3),
                    b"vt" => (1, 1),
                    _ => (2, 3),
                };
                let n = tokens.count();
                if n < need {
                    return fail(format!("a `{}` record needs {need} numbers, found {n}", String::from_utf8_lossy(tag)));
                }
                seen[k] += 1;
            }
            b"f" => {
                let refs: Vec<&[u8]> = tokens.collect();
                if refs.len() < 3 {
                    return fail(format!("a face needs at least three vertex references, found {}", refs.len()));
                }
                for r in refs {
                    for (k, part) in r.split(|&b| b == b'/').enumerate() {
                        if k >= 3 {
                            return fail(format!("vertex reference `{}` has more than three parts", String::from_utf8_lossy(r)));
                        }
                        if part.is_empty() {
                            if k == 0 {
                                return fail(format!("vertex reference `{}` has no position index", String::from_utf8_lossy(r)));
                            }
                            continue;
                        }
                        let Some(idx) = std::str::from_utf8(part).ok().and_then(|t| t.parse::<i64>().ok()) else {
                            return fail(format!("`{}` is not an integer index", String::from_utf8_lossy(part)));
                        };
                        if idx > largest[k].0 {
                            largest[k] = (idx, i, line);
                        } else if idx == 0 || (idx < 0 && -idx > seen[k]) {
                            let what = KINDS[k];
                            return fail(format!("{what} index {idx} refers to no record ({} {what}s precede it)", seen[k]));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    for (k, &(idx, i, line)) in largest.iter().enumerate() {
        if idx > seen[k] {
            let what = KINDS[k];
            return Err(message(i, line, format!("{what} index {idx} refers to no record (the file has {} {what}s)", seen[k])));
        }
    }
    Ok(())
}

/// The index kinds of a face's vertex reference `p/t/n`, in order.
const KINDS: [&str; 3] = ["position", "texture coordinate", "normal"];

/// The OBJ text of a mesh (`v` lines with shortest round-trip numbers, 1-based `f` lines).
pub fn mesh_to_string(mesh: &TriMesh) -> String {
    let mut s = String::with_capacity(mesh.vertices.len() * 60 + mesh.faces.len() * 24);
    for v in &mesh.vertices {
        let _ = writeln!(s, "v {:?} {:?} {:?}", v[0], v[1], v[2]);
    }
    for f in &mesh.faces {
        let _ = writeln!(s, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    s
}

/// Writes a mesh as OBJ (atomically).
pub fn write_mesh(path: &Path, mesh: &TriMesh) -> Result<()> {
    crate::error::write_file_atomic(path, mesh_to_string(mesh).as_bytes())
}

/// The `v` lines of an OBJ file, in file order (every vertex, used by a face
/// or not, as neural_renderer's loader reads them).
pub fn read_vertex_lines(path: &Path) -> Result<Vec<[f64; 3]>> {
    let text = String::from_utf8_lossy(&crate::error::read_file(path)?).into_owned();
    let mut out = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        if it.next() != Some("v") {
            continue;
        }
        let mut v = [0.0; 3];
        for x in v.iter_mut() {
            *x = it
                .next()
                .and_then(|t| t.parse::<f64>().ok())
                .ok_or_else(|| Error::format(path, format!("line {}: a `v` line needs three numbers", ln + 1)))?;
        }
        out.push(v);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    /// Regression (found reviewing the fuzz targets): `mtllib` used to be
    /// opened by tobj, so `mtllib /dev/zero` could hang the reader.
    #[test]
    fn material_libraries_are_never_opened() {
        let text = b"mtllib /dev/zero\nmtllib ../../etc/passwd\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl x\nf 1 2 3\n";
        let m = super::parse_mesh(text).unwrap();
        assert_eq!((m.vertices.len(), m.faces.len()), (3, 1));
        assert!(super::parse_mesh(b"v 0 0 0\n").unwrap_err().contains("no faces"));
    }

    const TRI: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvn 0 0 1\n";

    /// Regression (issue 16, item 2): a file cut in the middle of its last
    /// face used to be read with the faces before it.
    #[test]
    fn a_truncated_file_is_an_error_naming_the_line() {
        let full = format!("{TRI}f 1 2 3\nf 1 2 4\n");
        assert_eq!(super::parse_mesh(full.as_bytes()).unwrap().faces.len(), 2);
        let cut = &full[..full.len() - 5]; // "…\nf 1 2 3\nf 1"
        let e = super::parse_mesh(cut.as_bytes()).unwrap_err();
        assert!(e.contains("line 8") && e.contains("three vertex references") && e.contains("truncated"), "{e}");
        let cut_vertex = "v 0 0 0\nv 1 0";
        let e = super::parse_mesh(cut_vertex.as_bytes()).unwrap_err();
        assert!(e.contains("line 2") && e.contains("needs 3 numbers"), "{e}");
    }

    #[test]
    fn indices_out_of_range_or_malformed_are_errors() {
        for (face, needle) in [
            ("f 1 2 5", "position index 5"),
            ("f 1 2 -5", "position index -5"),
            ("f 1 2 0", "position index 0"),
            ("f 1/2 2/1 3/1", "texture coordinate index 2"),
            ("f 1//9 2//1 3//1", "normal index 9"),
            ("f 1/1/8888888888888888880 2 3", "normal index 8888888888888888880"),
            ("f 1 2 3x", "not an integer"),
            ("f 1 2 99999999999999999999999", "not an integer"),
            ("f /1 2 3", "no position index"),
        ] {
            let e = super::parse_mesh(format!("{TRI}{face}\n").as_bytes()).unwrap_err();
            assert!(e.contains("line 7") && e.contains(needle), "{face}: {e}");
        }
        // Negative indices count back; a file without a final newline is fine when complete.
        let ok = format!("{TRI}f -4 -3 -2");
        assert_eq!(super::parse_mesh(ok.as_bytes()).unwrap().faces.len(), 1);
        let ok = format!("{TRI}f 1/1/1 2/1/1 3//1\n");
        assert_eq!(super::parse_mesh(ok.as_bytes()).unwrap().faces.len(), 1);
    }
}
