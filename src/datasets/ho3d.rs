//! HO3D v3 from its release files, derived into the same records as the
//! official preprocessing (`cocoify_ho3dv3_s1.py`); see
//! `../shared/spec/datasets.md` §4. Only the evaluation subset (the test
//! split) is read; its hands come from the released `evaluation_xyz.json` /
//! `evaluation_verts.json`, so no MANO is needed.
//!
//! - Frames: a frame list of `evaluation-<SEQ>-<NNNN>` names (HORT's
//!   `data/test_s1.json`, via `--frame-list`), else every line `SEQ/NNNN` of
//!   `evaluation.txt` in file order. Annotation id = the position in that
//!   list (8-digit); sample name = the list entry, as HORT's `file_name`.
//! - Frames: HO3D stores OpenGL camera coordinates; records use OpenCV axes
//!   (C = diag(1, −1, −1)): joints and vertices have y and z negated, the
//!   object pose becomes [C·R(objRot) | C·objTrans].
//! - Joints: `evaluation_xyz.json` (MANO joint order) reordered to HORT order.
//! - GT object: `models/<objName>/textured_simple.obj` posed by `obj_transform`.
//! - Crop box: projected joints and `objCorners3D` (z + 1e-8 as the official
//!   `cam2pixel`), padded by 10 px, squared, ×1.25.

use super::crop::square;
use super::record::{Dataset, HandSide, Record};
use super::split::{split_hash, validate_id};
use crate::formats::pickle;
use crate::geometry::vecmath::{Mat3, Vec3, mat3_mul, rigid, rodrigues};
use crate::{Error, Result};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The release paths this loader needs under the root.
pub const RAW_FILES: &[&str] = &["evaluation.txt", "evaluation", "evaluation_xyz.json", "evaluation_verts.json", "models"];

/// MANO joint order (16 joints + 5 tips) → HORT order.
pub const MANO_TO_HORT: [usize; 21] = [0, 13, 14, 15, 16, 1, 2, 3, 17, 4, 5, 6, 18, 10, 11, 12, 19, 7, 8, 9, 20];

const C: Mat3 = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];

fn gl_to_cv(p: Vec3) -> Vec3 {
    [p[0], -p[1], -p[2]]
}

fn read_json(path: &Path) -> Result<serde_json::Value> {
    let bytes = crate::error::read_file(path)?;
    serde_json::from_slice(&bytes).map_err(|e| Error::format(path, format!("invalid JSON: {e}")))
}

/// The frame names of the evaluation subset, in `evaluation.txt` order.
pub fn evaluation_frames(root: &Path) -> Result<Vec<String>> {
    let path = root.join("evaluation.txt");
    let text = String::from_utf8(crate::error::read_file(&path)?).map_err(|_| Error::format(&path, "not UTF-8 text"))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let (seq, frame) = line.split_once('/').ok_or_else(|| Error::format(&path, format!("line {}: expected SEQ/NNNN, found {line:?}", i + 1)))?;
        let name = format!("evaluation-{seq}-{frame}");
        validate_id(&name).map_err(|m| Error::format(&path, format!("line {}: {m}", i + 1)))?;
        out.push(name);
    }
    Ok(out)
}

fn frame_list(path: &Path) -> Result<Vec<String>> {
    let v = read_json(path)?;
    let list = v.as_array().ok_or_else(|| Error::format(path, "a frame list is a JSON list of names evaluation-<SEQ>-<NNNN>"))?;
    list.iter()
        .enumerate()
        .map(|(i, x)| {
            let s = x.as_str().ok_or_else(|| Error::field(path, format!("[{i}]"), "expected a string"))?;
            validate_id(s).map_err(|m| Error::field(path, format!("[{i}]"), m))?;
            Ok(s.to_string())
        })
        .collect()
}

fn points(v: &serde_json::Value, path: &Path, ctx: &str, n: usize) -> Result<Vec<Vec3>> {
    let p = crate::formats::jsonv::points(v, ctx, true).map_err(|m| Error::format(path, m))?;
    if p.len() != n {
        return Err(Error::field(path, ctx, format!("expected {n} points, found {}", p.len())));
    }
    Ok(p)
}

/// Loads the evaluation frames `ids` (8-digit positions in the frame list;
/// `None` = all of them) of an HO3D v3 release at `root`.
pub fn load_raw(root: &Path, ids: Option<Vec<String>>, frame_list_file: Option<&Path>, split_file: PathBuf) -> Result<Dataset> {
    let eval_frames = evaluation_frames(root)?;
    let frames = match frame_list_file {
        Some(f) => frame_list(f)?,
        None => eval_frames.clone(),
    };
    let position: HashMap<&str, usize> = eval_frames.iter().enumerate().map(|(i, n)| (n.as_str(), i)).collect();
    let xyz_path = root.join("evaluation_xyz.json");
    let verts_path = root.join("evaluation_verts.json");
    let xyz = read_json(&xyz_path)?;
    let verts = read_json(&verts_path)?;
    let (xyz, verts) = match (xyz.as_array(), verts.as_array()) {
        (Some(a), Some(b)) => (a, b),
        _ => return Err(Error::format(&xyz_path, "evaluation_xyz.json and evaluation_verts.json must be JSON lists")),
    };
    for (p, n) in [(&xyz_path, xyz.len()), (&verts_path, verts.len())] {
        if n != eval_frames.len() {
            return Err(Error::format(p, format!("{n} entries, but evaluation.txt lists {} frames", eval_frames.len())));
        }
    }
    let ids: Vec<String> = ids.unwrap_or_else(|| (0..frames.len()).map(|i| format!("{i:08}")).collect());
    let mut records = Vec::with_capacity(ids.len());
    for id in &ids {
        let i: usize = id.parse().map_err(|_| Error::format(&split_file, format!("HO3D ids are positions in the frame list; `{id}` is not a number")))?;
        let name = frames.get(i).ok_or_else(|| Error::format(&split_file, format!("id {id}: the frame list has {} frames", frames.len())))?;
        let k = *position.get(name.as_str()).ok_or_else(|| {
            Error::format(frame_list_file.unwrap_or(&split_file), format!("frame {name} is not in evaluation.txt"))
        })?;
        let r = points(&xyz[k], &xyz_path, &format!("[{k}]"), 21).and_then(|joints_gl| {
            let verts_gl = points(&verts[k], &verts_path, &format!("[{k}]"), 778)?;
            record(root, id, name, &joints_gl, &verts_gl)
        });
        records.push(super::record::or_unavailable(r, name, id)?);
    }
    records.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(Dataset {
        name: "ho3d".into(),
        split: "s1-test".into(),
        root: root.to_path_buf(),
        annotation_file: root.join("evaluation"),
        split_hash: split_hash(&ids),
        split_file,
        records,
    })
}

/// The record of frame `name` (`evaluation-<SEQ>-<NNNN>`) with annotation id `id`;
/// `verts_gl` must be MANO's 778 vertices.
pub fn record(root: &Path, id: &str, name: &str, joints_gl: &[Vec3], verts_gl: &[Vec3]) -> Result<Record> {
    let mut parts = name.splitn(3, '-');
    let (subset, seq, frame) = match (parts.next(), parts.next(), parts.next()) {
        (Some(a), Some(b), Some(c)) => (a, b, c),
        _ => return Err(Error::Config(format!("frame name {name:?} is not <subset>-<SEQ>-<NNNN>"))),
    };
    let file = root.join(subset).join(seq).join("meta").join(format!("{frame}.pkl"));
    let meta = pickle::load(&file)?;
    let rot = match meta.field(&file, "objRot")?.as_array().map(|a| a.shape.clone()) {
        Some(s) if s == [3, 1] => meta.f64s(&file, "objRot", &[3, 1])?,
        _ => meta.f64s(&file, "objRot", &[3])?,
    };
    let trans = meta.f64s(&file, "objTrans", &[3])?;
    let k = meta.f64s(&file, "camMat", &[3, 3])?;
    let obj_name = meta.string(&file, "objName")?;
    validate_id(&obj_name).map_err(|m| Error::field(&file, "objName", m))?;
    let corners = meta.f64s(&file, "objCorners3D", &[8, 3])?;
    let r = mat3_mul(&C, &rodrigues([rot[0], rot[1], rot[2]]));
    let t = gl_to_cv([trans[0], trans[1], trans[2]]);
    let obj_transform = rigid(&r, t);
    let joints: Vec<Vec3> = MANO_TO_HORT.iter().map(|&j| gl_to_cv(joints_gl[j])).collect();
    let verts: Vec<Vec3> = verts_gl.iter().map(|&v| gl_to_cv(v)).collect();
    let palm = crate::model::mano::palm(&verts).expect("MANO's 778 vertices (the caller's `points` checked them)");
    let intrinsics = [k[0], k[4], k[2], k[5]];
    let pix = |p: Vec3| [p[0] / (p[2] + 1e-8) * k[0] + k[2], p[1] / (p[2] + 1e-8) * k[4] + k[5]];
    let mut pts: Vec<[f64; 2]> = corners.chunks_exact(3).map(|c| pix(gl_to_cv([c[0], c[1], c[2]]))).collect();
    pts.extend(joints.iter().map(|&j| pix(j)));
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &pts {
        for a in 0..2 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let bbox = square([lo[0] - 10.0, lo[1] - 10.0, hi[0] - lo[0] + 20.0, hi[1] - lo[1] + 20.0], 1.25);
    Ok(Record {
        id: name.to_string(),
        ann_id: id.to_string(),
        gt_mesh: root.join("models").join(&obj_name).join(super::ycb::MODEL_FILE),
        gt_mesh_objects: crate::datasets::MeshObjects::All,
        gt_mesh_to_camera: Some(obj_transform),
        obj_name: Some(obj_name),
        obj_transform,
        hand_palm: palm,
        hand_joints: Some(joints),
        hand_mesh: None,
        hand_verts: Some(verts),
        unavailable: None,
        hand_mano: None,
        hand_side: HandSide::Right,
        intrinsics: Some(intrinsics),
        bbox: Some(bbox),
    })
}
