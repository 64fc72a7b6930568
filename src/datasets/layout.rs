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

/// Where the GT object mesh of a sample comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum GtMeshRule {
    /// `<dir>/<id>.obj`, already in the camera frame (ObMan, DexYCB s0, MOW, synth).
    PerSample(PathBuf),
    /// `<models_dir>/<obj_name>/<file>` in the object frame, posed by the
    /// annotation's `obj_transform` (HO3D; DexYCB s1, whose meshes the
    /// official preprocessing does not write). The name comes from
    /// `obj_name`, or from `ycb_id` through [`super::ycb::name_of_id`].
    ModelPosed {
        /// The folder of model folders.
        models_dir: PathBuf,
        /// The file inside each model folder (`textured_simple.obj`).
        file: String,
    },
}

/// Where the parts of one dataset split live, relative to its root.
#[derive(Clone, Debug)]
pub struct Layout {
    /// Dataset name recorded in the manifest.
    pub dataset: String,
    /// Split name recorded in the manifest.
    pub split: String,
    /// The annotation JSON; the first of these that exists is used (the
    /// official loaders and preprocessors disagree on the name).
    pub annotation: Vec<PathBuf>,
    /// The split JSON.
    pub split_file: PathBuf,
    /// Where each sample's GT object mesh comes from.
    pub gt_mesh: GtMeshRule,
    /// Folder of `<id>.obj` GT hand meshes, when the layout has one.
    pub mesh_hand_dir: Option<PathBuf>,
    /// Intrinsics (fx, fy, cx, cy) the official loader hard-codes instead of
    /// reading annotation fields: ObMan's `obman.py` sets fx = fy = 480,
    /// cx = cy = 128 (its COCO annotations have no `fx`…`cy`). Annotation
    /// fields, when a file has them anyway, must agree.
    pub fixed_intrinsics: Option<[f64; 4]>,
}

impl Layout {
    /// The annotation file under `root` to read: the first candidate that
    /// exists, else the first candidate (so the error names it).
    pub fn annotation_path(&self, root: &Path) -> PathBuf {
        self.annotation.iter().map(|a| root.join(a)).find(|p| p.is_file()).unwrap_or_else(|| root.join(&self.annotation[0]))
    }

    /// Paths this layout needs under `root` that are missing (for the
    /// "wrong layout" message).
    pub fn missing_paths(&self, root: &Path) -> Vec<PathBuf> {
        let mut out = Vec::new();
        if !self.annotation.iter().any(|a| root.join(a).is_file()) {
            out.push(root.join(&self.annotation[0]));
        }
        if !root.join(&self.split_file).is_file() {
            out.push(root.join(&self.split_file));
        }
        let dir = match &self.gt_mesh {
            GtMeshRule::PerSample(d) => d,
            GtMeshRule::ModelPosed { models_dir, .. } => models_dir,
        };
        if !root.join(dir).is_dir() {
            out.push(root.join(dir));
        }
        out
    }

    /// A description of the layout for error messages.
    pub fn describe(&self) -> String {
        let mesh = match &self.gt_mesh {
            GtMeshRule::PerSample(d) => format!("{}/<id>.obj", d.display()),
            GtMeshRule::ModelPosed { models_dir, file } => format!("{}/<obj_name>/{file}", models_dir.display()),
        };
        let names: Vec<String> = self.annotation.iter().map(|a| a.display().to_string()).collect();
        format!("{} (annotations), {} (split ids), {mesh} (GT object meshes)", names.join(" or "), self.split_file.display())
    }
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
    let obj_name = match (obj.get("obj_name"), obj.get("ycb_id")) {
        (Some(Value::String(n)), _) => Some(n.clone()),
        (Some(_), _) => return Err(Error::field(path, ctx("obj_name"), "expected a string")),
        (None, Some(v)) => {
            let n = v.as_u64().ok_or_else(|| Error::field(path, ctx("ycb_id"), "expected an integer 1..21"))?;
            let name = super::ycb::name_of_id(n).ok_or_else(|| Error::field(path, ctx("ycb_id"), format!("{n} is not a YCB id 1..21")))?;
            Some(name.to_string())
        }
        (None, None) => None,
    };
    // DexYCB's MANO parameters: `hand_poses` is the layer's full pose (48,
    // absolute axis-angle, hands_mean included: flat mean, no PCA), with
    // `hand_trans` and `hand_shapes` (betas; zeros when absent, as ObMan's
    // loader supplies them). Without `hand_trans` (ObMan) the hand cannot be
    // regenerated in the camera frame, so it has none.
    let hand_mano = match (obj.get("hand_poses"), obj.get("hand_trans")) {
        (Some(p), Some(t)) => {
            let pose = array::<48>(p, &ctx("hand_poses"), true).map_err(|m| field_err(path, m))?;
            let trans = array::<3>(t, &ctx("hand_trans"), true).map_err(|m| field_err(path, m))?;
            let betas = match obj.get("hand_shapes") {
                Some(b) => array::<10>(b, &ctx("hand_shapes"), true).map_err(|m| field_err(path, m))?,
                None => [0.0; 10],
            };
            Some(super::hands::HandPose { side: hand_side, pose: pose.to_vec(), betas, trans, use_pca: false, flat_hand_mean: true, center_idx: None })
        }
        _ => None,
    };
    let record = Record {
        id: id.clone(),
        ann_id: id.clone(),
        gt_mesh: PathBuf::new(),
        gt_mesh_objects: crate::datasets::MeshObjects::All,
        gt_mesh_to_camera: None,
        obj_name,
        obj_transform,
        hand_palm,
        hand_joints,
        hand_mesh: None,
        hand_verts: None,
        unavailable: None,
        hand_mano,
        hand_side,
        intrinsics,
        bbox,
    };
    Ok((id, record))
}

/// Loads the records of the split ids from a dataset in this layout.
///
/// A split id without an annotation or a duplicate annotation id is an
/// error naming the file and field; a malformed field of one annotation
/// makes that sample unavailable (reported `invalid` with the field named). Mesh files are only checked
/// when a sample is scored (a missing mesh is that sample's status).
pub fn load(root: &Path, layout: &Layout) -> Result<Dataset> {
    let ann_path = layout.annotation_path(root);
    let split_path = root.join(&layout.split_file);
    let ids = read_split(&split_path)?;
    let bytes = crate::error::read_file(&ann_path)?;
    let v: Value = serde_json::from_slice(&bytes).map_err(|e| Error::format(&ann_path, format!("invalid JSON: {e}")))?;
    let anns = v
        .get("annotations")
        .and_then(Value::as_array)
        .ok_or_else(|| Error::field(&ann_path, "annotations", "missing or not a list"))?;
    // Sample names come from `images[].file_name` through `image_id`.
    let mut names: BTreeMap<u64, String> = BTreeMap::new();
    if let Some(images) = v.get("images").and_then(Value::as_array) {
        for (i, im) in images.iter().enumerate() {
            let iid = im
                .get("id")
                .and_then(Value::as_u64)
                .ok_or_else(|| Error::field(&ann_path, format!("images[{i}].id"), "missing or not a non-negative integer"))?;
            let name = match im.get("file_name") {
                Some(Value::String(s)) => s.clone(),
                _ => return Err(Error::field(&ann_path, format!("images[{i}].file_name"), "missing or not a string")),
            };
            validate_id(&name).map_err(|m| Error::field(&ann_path, format!("images[{i}].file_name"), m))?;
            names.insert(iid, name);
        }
    }
    let mut by_id: BTreeMap<String, Record> = BTreeMap::new();
    for (i, a) in anns.iter().enumerate() {
        // A malformed field makes its sample `invalid` (with the error as the
        // reason), not the whole split; without a readable `id` the
        // annotation cannot be told apart, and that is an error.
        let (id, mut rec) = match parse_annotation(&ann_path, i, a) {
            Ok(x) => x,
            Err(e) => {
                let Some(n) = a.get("id").and_then(Value::as_u64) else { return Err(e) };
                let id = format!("{n:08}");
                let name = a.get("image_id").and_then(Value::as_u64).and_then(|iid| names.get(&iid).cloned()).unwrap_or_else(|| id.clone());
                (id.clone(), Record::unavailable(&name, &id, e.to_string()))
            }
        };
        if rec.unavailable.is_some() {
            if by_id.insert(id.clone(), rec).is_some() {
                return Err(Error::field(&ann_path, format!("annotations[{i}].id"), format!("duplicate annotation id {id}")));
            }
            continue;
        }
        let image_id = match a.get("image_id") {
            None => id.parse::<u64>().expect("an 8-digit id"),
            Some(v) => v
                .as_u64()
                .ok_or_else(|| Error::field(&ann_path, format!("annotations[{i}].image_id"), "expected a non-negative integer"))?,
        };
        // Without an `images` list, the sample name is the 8-digit id.
        if !names.is_empty() {
            rec.id = names.get(&image_id).cloned().ok_or_else(|| {
                Error::field(&ann_path, format!("annotations[{i}].image_id"), format!("{image_id} has no entry in `images`"))
            })?;
        }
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
        if rec.unavailable.is_some() {
            records.push(rec);
            continue;
        }
        match &layout.gt_mesh {
            GtMeshRule::PerSample(dir) => rec.gt_mesh = root.join(dir).join(format!("{}.obj", rec.id)),
            GtMeshRule::ModelPosed { models_dir, file } => {
                let name = rec.obj_name.as_deref().ok_or_else(|| {
                    Error::field(&ann_path, format!("annotation {id}"), "needs `obj_name` or `ycb_id` to find its object model")
                })?;
                validate_id(name).map_err(|m| Error::field(&ann_path, format!("annotation {id}.obj_name"), m))?;
                rec.gt_mesh = root.join(models_dir).join(name).join(file);
                rec.gt_mesh_to_camera = Some(rec.obj_transform);
            }
        }
        rec.hand_mesh = layout.mesh_hand_dir.as_ref().map(|d| root.join(d).join(format!("{}.obj", rec.id)));
        if let Some(k) = layout.fixed_intrinsics {
            match rec.intrinsics {
                Some(given) if given != k => {
                    return Err(Error::field(
                        &ann_path,
                        format!("annotation {id}.fx/fy/cx/cy"),
                        format!("{given:?} differ from the {} camera {k:?} the official loader uses", layout.dataset),
                    ));
                }
                _ => rec.intrinsics = Some(k),
            }
        }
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
