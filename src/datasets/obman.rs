//! ObMan from its release files (`test/meta/<id>.pkl` + ShapeNetCore.v2
//! models), derived into the same records as the official preprocessing
//! (`cocoify_obman.py`); see `../shared/spec/datasets.md` §2.
//!
//! - Sample name = annotation id = the 8-digit file prefix (ids have gaps).
//! - Frames: ObMan stores the Blender (OpenGL) camera frame; records use
//!   OpenCV axes, C = diag(1, −1, −1) applied on the left.
//! - Object: `ShapeNetCore.v2/<class_id>/<sample_id>/models/model_normalized.obj`
//!   posed by C·`affine_transform` (which includes the object scale).
//!   `obj_transform` = C·[polar rotation of the affine's 3×3 | its translation]
//!   (scale removed), as the official annotation stores it.
//! - Hand: `verts_3d` (778 MANO-topology vertices) and `coords_3d` (21 joints,
//!   HORT order) are stored directly; palm = mean of vertices 95 and 22. No MANO needed.
//! - Camera: fx = fy = 480, cx = cy = 128; crop box = the whole 256×256 image.
//! - UNCONFIRMED: HORT samples the GT from AlignSDF's `mesh_obj/<id>.obj`
//!   files, which are presumably this same posed model; the raw route uses
//!   the ShapeNet model itself.
//! - A ShapeNet OBJ with several `o` objects: ObMan's toolkit keeps the
//!   first one (`get_obj_verts_faces` → `fast_load_obj(f)[0]`), and so does
//!   this loader by default ([`MeshObjects::First`]). Whether AlignSDF's
//!   `mesh_obj` files were made that way, and whether real ShapeNet models
//!   used by ObMan have several objects, is UNCONFIRMED (no real file has
//!   been seen): `--obman-objects all` takes the whole file instead.

use super::record::{Dataset, HandSide, MeshObjects, Record};
use super::split::{split_hash, validate_id};
use crate::formats::pickle::{self, Value};
use crate::geometry::vecmath::{Mat3, Mat4, Vec3, polar_rotation, rigid};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// ObMan's fixed camera fx, fy, cx, cy (256×256 renders; `obman.py` hard-codes it).
pub const INTRINSICS: [f64; 4] = [480.0, 480.0, 128.0, 128.0];

/// The release paths this loader needs under the root.
pub const RAW_FILES: &[&str] = &["test/meta", "ShapeNetCore.v2"];

/// C = diag(1, −1, −1) applied to a point.
pub fn gl_to_cv(p: Vec3) -> Vec3 {
    [p[0], -p[1], -p[2]]
}

/// C·M for an affine 4×4 M.
pub fn gl_to_cv_transform(m: &Mat4) -> Mat4 {
    [m[0], m[1].map(|x| -x), m[2].map(|x| -x), m[3]]
}

fn points(v: &Value, file: &Path, key: &str, n: usize) -> Result<Vec<Vec3>> {
    let flat = v.f64s(file, key, &[n, 3])?;
    Ok(flat.chunks_exact(3).map(|c| gl_to_cv([c[0], c[1], c[2]])).collect())
}

/// Loads the test samples `ids` (8-digit prefixes; `None` = every
/// `test/meta/*.pkl`) of an ObMan release at `root`; `objects` says which
/// objects of each ShapeNet model are the GT.
pub fn load_raw(root: &Path, ids: Option<Vec<String>>, split_file: PathBuf, objects: MeshObjects) -> Result<Dataset> {
    let meta_dir = root.join("test/meta");
    let ids = match ids {
        Some(ids) => ids,
        None => {
            let mut v = Vec::new();
            for e in std::fs::read_dir(&meta_dir).map_err(|e| Error::io(&meta_dir, e))? {
                let p = e.map_err(|e| Error::io(&meta_dir, e))?.path();
                if let Some(stem) = p.file_stem().and_then(|s| s.to_str()).filter(|_| p.extension().is_some_and(|x| x == "pkl")) {
                    v.push(stem.to_string());
                }
            }
            v.sort();
            v
        }
    };
    let mut records = Vec::with_capacity(ids.len());
    for id in &ids {
        validate_id(id).map_err(|m| Error::format(&split_file, m))?;
        records.push(super::record::or_unavailable(record(root, id, objects), id, id)?);
    }
    records.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(Dataset {
        name: "obman".into(),
        split: "test".into(),
        root: root.to_path_buf(),
        annotation_file: meta_dir,
        split_hash: split_hash(&ids),
        split_file,
        records,
    })
}

/// The record of test sample `id`.
pub fn record(root: &Path, id: &str, objects: MeshObjects) -> Result<Record> {
    let file = root.join("test/meta").join(format!("{id}.pkl"));
    let meta = pickle::load(&file)?;
    let a = meta.f64s(&file, "affine_transform", &[4, 4])?;
    let affine: Mat4 = std::array::from_fn(|i| std::array::from_fn(|j| a[4 * i + j]));
    let class_id = meta.string(&file, "class_id")?;
    let sample_id = meta.string(&file, "sample_id")?;
    for (k, v) in [("class_id", &class_id), ("sample_id", &sample_id)] {
        validate_id(v).map_err(|m| Error::field(&file, k, m))?;
    }
    let verts = points(&meta, &file, "verts_3d", 778)?;
    let joints = points(&meta, &file, "coords_3d", 21)?;
    let r3: Mat3 = std::array::from_fn(|i| std::array::from_fn(|j| affine[i][j]));
    let obj_transform = gl_to_cv_transform(&rigid(&polar_rotation(&r3), [affine[0][3], affine[1][3], affine[2][3]]));
    let palm = crate::model::mano::palm(&verts).expect("`points` checked the 778 vertices");
    Ok(Record {
        id: id.to_string(),
        ann_id: id.to_string(),
        gt_mesh: root.join("ShapeNetCore.v2").join(&class_id).join(&sample_id).join("models/model_normalized.obj"),
        gt_mesh_objects: objects,
        gt_mesh_to_camera: Some(gl_to_cv_transform(&affine)),
        obj_name: Some(format!("{class_id}/{sample_id}")),
        obj_transform,
        hand_palm: palm,
        hand_joints: Some(joints),
        hand_mesh: None,
        hand_verts: Some(verts),
        unavailable: None,
        hand_mano: None,
        hand_side: HandSide::Right,
        intrinsics: Some(INTRINSICS),
        bbox: Some([0.0, 0.0, 256.0, 256.0]),
    })
}
