//! The vertex lists the official Python code sees when it loads an OBJ file,
//! for the places where it averages, bounds or measures a loaded mesh's
//! *vertices* rather than sampling its surface (the surface itself is the
//! same whichever way it is read, so sampling keeps using [`super::obj::read_mesh`]):
//!
//! - [`read_trimesh`] mirrors `trimesh.load(path, process=False,
//!   force='mesh')` (`cocoify_mow.py`'s normalisation and box,
//!   `cocoify_dexycb.py`'s corners and 5 mm rule): a vertex is a distinct
//!   face corner, not a `v` line (`../shared/spec/datasets.md` §0b).
//! - [`read_obman_first_object`] mirrors ObMan's toolkit
//!   `fast_load_obj(f)[0]` (obman `loadutils.py`, used by its
//!   `get_obj_verts_faces`): only the first `o` object that has faces.
//!
//! Both are written from those semantics, not from the Python code; their
//! rules are spelled out on each function. Indices must be positive and in
//! range, and a face needs three corners: both Python loaders would index
//! from the end of the array or misalign the face list instead, so such a
//! file is an error naming its line.

use crate::geometry::TriMesh;
use crate::geometry::vecmath::Vec3;
use crate::{Error, Result};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// One face corner: 0-based `v`, `vt`, `vn` indices as written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct Corner {
    v: usize,
    vt: Option<usize>,
    vn: Option<usize>,
}

/// One `f` line: its 1-based line number, its corners and its tokens.
struct Face {
    line: usize,
    corners: Vec<Corner>,
    tokens: Vec<String>,
}

/// The parts of an OBJ file both official loaders look at.
struct Parsed {
    /// `v` lines (first three numbers; a colour after them is ignored).
    v: Vec<Vec3>,
    /// Number of `vt` / `vn` lines.
    n_vt: usize,
    n_vn: usize,
    /// Faces with the `usemtl` material in force (None before the first).
    faces: Vec<(Option<String>, Face)>,
    /// Index into `faces` where each `o` object starts (ObMan semantics: an
    /// `o` line needs a name to count).
    object_starts: Vec<usize>,
}

fn parse_index(tok: &str, what: &str, count: usize, line: usize, path: &Path) -> Result<usize> {
    let i: i64 = tok
        .parse()
        .map_err(|_| Error::format(path, format!("line {line}: face corner index `{tok}` is not an integer")))?;
    if i <= 0 {
        return Err(Error::format(
            path,
            format!("line {line}: {what} index {i}: only positive (absolute, 1-based) OBJ indices are supported"),
        ));
    }
    let i = i as usize;
    if i > count {
        return Err(Error::format(path, format!("line {line}: {what} index {i} is out of range (the file has {count})")));
    }
    Ok(i - 1)
}

fn parse(path: &Path) -> Result<Parsed> {
    let bytes = crate::error::read_file(path)?;
    let text = std::str::from_utf8(&bytes).map_err(|e| Error::format(path, format!("OBJ file is not UTF-8 text: {e}")))?;
    // A backslash at the end of a line continues it on the next one.
    let text = text.replace("\r\n", "\n").replace("\\\n", "");
    let mut p = Parsed { v: Vec::new(), n_vt: 0, n_vn: 0, faces: Vec::new(), object_starts: Vec::new() };
    let mut raw_faces: Vec<(usize, Vec<String>)> = Vec::new();
    let mut material: Option<String> = None;
    let mut face_materials = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let mut xyz = [0.0; 3];
                for x in xyz.iter_mut() {
                    *x = it
                        .next()
                        .and_then(|t| t.parse::<f64>().ok())
                        .ok_or_else(|| Error::format(path, format!("line {ln}: a `v` line needs three numbers")))?;
                }
                p.v.push(xyz);
            }
            Some("vt") => p.n_vt += 1,
            Some("vn") => p.n_vn += 1,
            Some("f") => {
                raw_faces.push((ln, it.map(String::from).collect()));
                face_materials.push(material.clone());
            }
            Some("usemtl") => {
                let name = line.trim_start().strip_prefix("usemtl").unwrap_or("").trim();
                material = Some(name.to_string());
            }
            Some("o") if it.next().is_some() => p.object_starts.push(raw_faces.len()),
            _ => {}
        }
    }
    for ((ln, tokens), mat) in raw_faces.into_iter().zip(face_materials) {
        if tokens.len() < 3 {
            return Err(Error::format(path, format!("line {ln}: a face needs at least three corners, found {}", tokens.len())));
        }
        let mut corners = Vec::with_capacity(tokens.len());
        for t in &tokens {
            let mut parts = t.split('/');
            let v = parse_index(parts.next().unwrap_or(""), "vertex", p.v.len(), ln, path)?;
            let opt = |s: Option<&str>, what: &str, n: usize| -> Result<Option<usize>> {
                match s {
                    None | Some("") => Ok(None),
                    Some(s) => parse_index(s, what, n, ln, path).map(Some),
                }
            };
            let vt = opt(parts.next(), "texture", p.n_vt)?;
            let vn = opt(parts.next(), "normal", p.n_vn)?;
            corners.push(Corner { v, vt, vn });
        }
        p.faces.push((mat, Face { line: ln, corners, tokens }));
    }
    Ok(p)
}

/// The mesh `trimesh.load(path, process=False, force='mesh')` returns (trimesh
/// 5.2, `exchange/obj.py` `load_obj` with its defaults, then concatenated):
///
/// - faces are grouped by their `usemtl` material (`group_material=True`;
///   `o` and `g` lines do not split), and each group becomes its own mesh;
/// - within a group, a vertex is a distinct (`v`, `vt`, `vn`) corner when
///   every corner has a `vt` (the `vn` part only when every corner has one
///   too), a distinct (`v`, `vn`) corner when none has a `vt` but all have a
///   `vn` and the file has `vn` lines, else a distinct `v`: so a `v` line no
///   face uses is dropped, and a `v` used with two `vt` (a UV seam) or in
///   two material groups is two vertices (`unmerge_faces`);
/// - vertices are ordered by `v` index (ties: by corner), groups in order of
///   first appearance; polygons are fanned into triangles.
///
/// Only the first three numbers of a `v` line are the position (MeshLab
/// writes a colour after them).
pub fn read_trimesh(path: &Path) -> Result<TriMesh> {
    let p = parse(path)?;
    if p.faces.is_empty() {
        return Err(Error::format(path, "OBJ has no faces (trimesh would load a point cloud, not a mesh)"));
    }
    // Groups by material, in order of first appearance.
    let mut order: Vec<Option<String>> = Vec::new();
    let mut groups: HashMap<Option<String>, Vec<&Face>> = HashMap::new();
    for (m, f) in &p.faces {
        groups.entry(m.clone()).or_insert_with(|| {
            order.push(m.clone());
            Vec::new()
        });
        groups.get_mut(m).expect("inserted above").push(f);
    }
    let mut mesh = TriMesh::default();
    for m in &order {
        let faces = &groups[m];
        let all = |f: fn(&Corner) -> bool| faces.iter().all(|fc| fc.corners.iter().all(f));
        let (tex, norm) = (all(|c| c.vt.is_some()), all(|c| c.vn.is_some()));
        let key = |c: &Corner| -> Corner {
            match (tex, norm) {
                (true, true) => *c,
                (true, false) => Corner { vn: None, ..*c },
                (false, true) if p.n_vn > 0 => Corner { vt: None, ..*c },
                _ => Corner { v: c.v, vt: None, vn: None },
            }
        };
        // Distinct keys sorted by (v, vt, vn): the order trimesh keeps up to ties.
        let mut index: BTreeMap<Corner, u32> = faces.iter().flat_map(|f| f.corners.iter().map(key)).map(|k| (k, 0)).collect();
        let base = mesh.vertices.len() as u32;
        for (n, (k, slot)) in index.iter_mut().enumerate() {
            *slot = base + n as u32;
            mesh.vertices.push(p.v[k.v]);
        }
        for f in faces {
            let ids: Vec<u32> = f.corners.iter().map(|c| index[&key(c)]).collect();
            for i in 1..ids.len() - 1 {
                mesh.faces.push([ids[0], ids[i], ids[i + 1]]);
            }
        }
    }
    Ok(mesh)
}

/// The mesh ObMan's toolkit takes from a ShapeNet OBJ, `fast_load_obj(f)[0]`:
///
/// - an `o` line with a name starts a new object, and the result is the
///   first object with at least one face (faces before the first `o` line
///   form an object of their own);
/// - a vertex is a distinct corner *token* of that object (`3/1/3` and
///   `3/2/3` are two vertices), ordered by first use;
/// - triangles are kept, quads split into (0, 1, 2), (2, 3, 0). ObMan's
///   loader mis-reads longer polygons, so they are an error here.
///
/// This is the `--obman-objects first` rule of the raw ObMan loader.
pub fn read_obman_first_object(path: &Path) -> Result<TriMesh> {
    let p = parse(path)?;
    let mut starts = p.object_starts.clone();
    starts.push(p.faces.len());
    let mut lo = 0;
    let (lo, hi) = starts
        .iter()
        .map(|&s| {
            let r = (lo, s);
            lo = s;
            r
        })
        .find(|(a, b)| b > a)
        .ok_or_else(|| Error::format(path, "OBJ has no faces"))?;
    let mut mesh = TriMesh::default();
    let mut index: HashMap<&str, u32> = HashMap::new();
    for (_, f) in &p.faces[lo..hi] {
        if f.corners.len() > 4 {
            return Err(Error::format(
                path,
                format!("line {}: a face of {} corners: ObMan's loader reads triangles and quads only", f.line, f.corners.len()),
            ));
        }
        let mut ids = Vec::with_capacity(4);
        for (t, c) in f.tokens.iter().zip(&f.corners) {
            let next = mesh.vertices.len() as u32;
            let id = *index.entry(t.as_str()).or_insert_with(|| {
                mesh.vertices.push(p.v[c.v]);
                next
            });
            ids.push(id);
        }
        mesh.faces.push([ids[0], ids[1], ids[2]]);
        if ids.len() == 4 {
            mesh.faces.push([ids[2], ids[3], ids[0]]);
        }
    }
    Ok(mesh)
}

/// The number of `o` objects with at least one face, as ObMan's loader
/// splits the file (for messages and `inspect`).
pub fn obman_object_count(path: &Path) -> Result<usize> {
    let p = parse(path)?;
    let mut starts = p.object_starts.clone();
    starts.push(p.faces.len());
    let mut lo = 0;
    Ok(starts
        .iter()
        .filter(|&&s| {
            let has = s > lo;
            lo = s;
            has
        })
        .count())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("m.obj");
        std::fs::write(&p, text).unwrap();
        (d, p)
    }

    #[test]
    fn trimesh_drops_unused_v_lines_and_splits_uv_seams() {
        // v 4 is used by no face; v 1 is used with vt 1 and vt 2 (a seam).
        let (_d, p) = file("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 9 9 9\nvt 0 0\nvt 1 1\nf 1/1 2/1 3/1\nf 1/2 3/1 2/1\n");
        let m = read_trimesh(&p).unwrap();
        assert_eq!(m.vertices, vec![[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        assert_eq!(m.faces.len(), 2);
        // Without vt, only referenced v lines; normals split like UVs.
        let (_d, p) = file("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 9 9 9\nvn 0 0 1\nvn 0 0 -1\nf 1//1 2//1 3//1\nf 3//2 2//2 1//2\n");
        assert_eq!(read_trimesh(&p).unwrap().vertices.len(), 6);
        let (_d, p) = file("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 9 9 9\nf 1 2 3\n");
        assert_eq!(read_trimesh(&p).unwrap().vertices.len(), 3);
    }

    #[test]
    fn trimesh_groups_by_material_and_ignores_colours() {
        let (_d, p) = file("v 0 0 0 0.5 0.5 0.5\nv 1 0 0 1 1 1\nv 0 1 0 1 1 1\nv 1 1 0 1 1 1\nusemtl a\nf 1 2 3\nusemtl b\nf 2 4 3\n");
        let m = read_trimesh(&p).unwrap();
        // v 2 and v 3 sit in both groups: twice each.
        assert_eq!((m.vertices.len(), m.faces.len()), (6, 2));
        assert_eq!(m.vertices[0], [0.0, 0.0, 0.0]);
        // A quad and a pentagon fan into 2 and 3 triangles.
        let (_d, p) = file("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0 0\nf 1 2 3 4\nf 1 2 3 4 5\n");
        assert_eq!(read_trimesh(&p).unwrap().faces.len(), 5);
    }

    #[test]
    fn bad_indices_name_the_line() {
        for (text, want) in [
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "line 4: vertex index 4 is out of range"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -3\n", "line 4: vertex index -1"),
            ("v 0 0 0\nv 1 0 0\nf 1 2\n", "line 3: a face needs at least three corners"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2 2/1 3/1\n", "texture index 2 is out of range"),
            ("v 0 0\n", "line 1: a `v` line needs three numbers"),
            ("v 0 0 0\n", "no faces"),
        ] {
            let (_d, p) = file(text);
            let e = read_trimesh(&p).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains("m.obj"), "{text:?}: {e}");
        }
    }

    #[test]
    fn obman_keeps_the_first_object_with_faces() {
        let text = "o empty\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\no first\nf 1 2 3 4\no\nf 1 2 3\no second\nf 2 4 3\n";
        let (_d, p) = file(text);
        let m = read_obman_first_object(&p).unwrap();
        // The quad (split 0,1,2 / 2,3,0) and the triangle after a nameless `o`.
        assert_eq!(m.faces, vec![[0, 1, 2], [2, 3, 0], [0, 1, 2]]);
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(obman_object_count(&p).unwrap(), 2);
        // Tokens, not v indices, are vertices.
        let (_d, p) = file("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 1\nf 1/1 2/1 3/1\nf 1/2 3/1 2/1\n");
        assert_eq!(read_obman_first_object(&p).unwrap().vertices.len(), 4);
        let (_d, p) = file("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 2 2 0\nf 1 2 3 4 5\n");
        assert!(read_obman_first_object(&p).unwrap_err().to_string().contains("triangles and quads only"));
    }
}
