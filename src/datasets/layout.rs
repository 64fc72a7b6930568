//! The official HORT preprocessed layout: a COCO-style annotation JSON
//! (`images`, `annotations` with `id`, `hand_palm`, `obj_transform`, …), a
//! split JSON listing annotation ids, and per-sample meshes
//! `mesh_obj/<id>.obj` (GT object, camera frame) and `mesh_hand/<id>.obj`.
//! See `../shared/spec/protocol.md` §7 for the schema.

use super::record::{Dataset, HandSide, Record};
use super::split::{read_split, split_hash, validate_id};
use crate::formats::jsonv::{array, matrix, points};
use crate::{Error, Result};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where the parts of one dataset split live, relative to its root.
#[derive(Clone, Debug)]
pub struct Layout {
    /// Dataset name recorded in the manifest.
    pub dataset: String,
    /// Split name recorded in the manifest.
    pub split: String,
    /// The annotation JSON.
    pub annotation: PathBuf,
    /// The split JSON.
    pub split_file: PathBuf,
    /// Folder of `<id>.obj` GT object meshes (camera frame).
    pub mesh_obj_dir: PathBuf,
    /// Folder of `<id>.obj` GT hand meshes, when the layout has one.
    pub mesh_hand_dir: Option<PathBuf>,
}

fn field_err(path: &Path, msg: String) -> Error {
    // `msg` comes from jsonv and already names the field.
    Error::format(path, msg)
}

fn parse_annotation(path: &Path, i: usize, a: &Value) -> Result<(String, Record)> {
    let ctx = |k: &str| format!("annotations[{i}].{k}");
    let obj = a.as_object().ok_or_else(|| Error::field(path, format!("annotations[{i}]"), "expected an object"))?;
    let get = |k: &str| obj.get(k).ok_or_else(|| Error::field(path, ctx(k), "missing"));
    let id_num = get("id")?.as_u64().ok_or_else(|| Error::field(path, ctx("id"), "expected a non-negative integer"))?;
    let id = format!("{id_num:08}");
    let hand_palm = array::<3>(get("hand_palm")?, &ctx("hand_palm"), true).map_err(|m| field_err(path, m))?;
    let obj_transform = matrix::<4, 4>(get("obj_transform")?, &ctx("obj_transform")).map_err(|m| field_err(path, m))?;
    let hand_joints = match obj.get("hand_joints_3d") {
        Some(v) => {
            let j = points(v, &ctx("hand_joints_3d"), true).map_err(|m| field_err(path, m))?;
            if j.len() != 21 {
                return Err(Error::field(path, ctx("hand_joints_3d"), format!("expected 21 joints, found {}", j.len())));
            }
            Some(j)
        }
        None => None,
    };
    let hand_side = match obj.get("hand_side").map(|v| v.as_i64()) {
        None => HandSide::Right,
        Some(Some(1)) => HandSide::Right,
        Some(Some(0)) => HandSide::Left,
        Some(_) => return Err(Error::field(path, ctx("hand_side"), "expected 0 (left) or 1 (right)")),
    };
    let intrinsics = match (obj.get("fx"), obj.get("fy"), obj.get("cx"), obj.get("cy")) {
        (Some(fx), Some(fy), Some(cx), Some(cy)) => {
            let n = |v: &Value, k: &str| v.as_f64().ok_or_else(|| Error::field(path, ctx(k), "expected a number"));
            Some([n(fx, "fx")?, n(fy, "fy")?, n(cx, "cx")?, n(cy, "cy")?])
        }
        _ => None,
    };
    let bbox = match obj.get("bbox") {
        Some(v) => Some(array::<4>(v, &ctx("bbox"), true).map_err(|m| field_err(path, m))?),
        None => None,
    };
    let record = Record {
        id: id.clone(),
        gt_mesh: PathBuf::new(),
        gt_mesh_to_camera: None,
        obj_transform,
        hand_palm,
        hand_joints,
        hand_mesh: None,
        hand_side,
        intrinsics,
        bbox,
    };
    Ok((id, record))
}

/// Loads the records of the split ids from a dataset in this layout.
///
/// A split id without an annotation, a duplicate annotation id or a malformed
/// field is an error naming the file and field. Mesh files are only checked
/// when a sample is scored (a missing mesh is that sample's status).
pub fn load(root: &Path, layout: &Layout) -> Result<Dataset> {
    let ann_path = root.join(&layout.annotation);
    let split_path = root.join(&layout.split_file);
    let ids = read_split(&split_path)?;
    let bytes = crate::error::read_file(&ann_path)?;
    let v: Value = serde_json::from_slice(&bytes).map_err(|e| Error::format(&ann_path, format!("invalid JSON: {e}")))?;
    let anns = v
        .get("annotations")
        .and_then(Value::as_array)
        .ok_or_else(|| Error::field(&ann_path, "annotations", "missing or not a list"))?;
    let mut by_id: BTreeMap<String, Record> = BTreeMap::new();
    for (i, a) in anns.iter().enumerate() {
        let (id, rec) = parse_annotation(&ann_path, i, a)?;
        if by_id.insert(id.clone(), rec).is_some() {
            return Err(Error::field(&ann_path, format!("annotations[{i}].id"), format!("duplicate annotation id {id}")));
        }
    }
    let mut records = Vec::with_capacity(ids.len());
    for id in &ids {
        validate_id(id).map_err(|m| Error::format(&split_path, m))?;
        let mut rec = by_id.remove(id).ok_or_else(|| {
            Error::format(&split_path, format!("split id {id} has no annotation in {}", ann_path.display()))
        })?;
        rec.gt_mesh = root.join(&layout.mesh_obj_dir).join(format!("{id}.obj"));
        rec.hand_mesh = layout.mesh_hand_dir.as_ref().map(|d| root.join(d).join(format!("{id}.obj")));
        records.push(rec);
    }
    records.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(Dataset {
        name: layout.dataset.clone(),
        split: layout.split.clone(),
        root: root.to_path_buf(),
        annotation_file: ann_path,
        split_file: split_path,
        split_hash: split_hash(&ids),
        records,
    })
}
