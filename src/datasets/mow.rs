//! MOW from its release files (`poses.json`, `models/<image_id>.obj`,
//! `images/<image_id>.jpg`), derived into the same records as the official
//! preprocessing (`cocoify_mow.py`): see `../shared/spec/datasets.md` §5.
//!
//! - Sample name = `image_id`; annotation id = the entry's position in
//!   `poses.json`, 8-digit.
//! - Object: the model is normalised as neural_renderer loads it (shift the
//!   minimum to 0, divide by the largest coordinate, ×2, subtract half the
//!   maximum), centred on the mean of its vertices, y flipped (faces
//!   reversed), then posed with row vectors, v·R + t, and scaled by s. The
//!   minimum, maximum and mean run over the vertex list of
//!   `trimesh.load(path, process=False, force='mesh')` (`cocoify_mow.py`),
//!   not over the `v` lines: a `v` no face uses is left out and a `v` used
//!   with two `vt` counts twice ([`crate::formats::obj_official::read_trimesh`]). Taken
//!   together this is the similarity v ↦ s·(Rᵀ·F·k·(v − mean) + t) with
//!   k = 2 / max(v − min) and F = diag(1, −1, 1), which the record keeps as
//!   `gt_mesh_to_camera` on the model file.
//! - `obj_transform` = [R·s | t·s] exactly as the official file stores it
//!   (only the translation, the object centre, is used by the scorer).
//! - Hand: right MANO, 45 axis-angle values relative to the mean pose,
//!   betas 0, `trans` added; then v·hand_R + hand_t, times hand_s. Needs `--mano-dir`.
//! - Camera: fx = fy = max(H, W), cx = cy = max(H, W) / 2.
//! - Units: MOW is defined up to a global scale; "metres" are nominal.

use super::crop::{crop_box, project};
use super::hands::{HandPose, ManoDir, pose_hand};
use super::record::{Dataset, HandSide, Record};
use super::split::{split_hash, validate_id};
use crate::formats::jsonv::array;
use crate::geometry::vecmath::{Mat4, Vec3, transform_point};
use crate::{Error, Result};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The release files this loader needs under the root.
pub const RAW_FILES: [&str; 3] = ["poses.json", "models", "images"];

/// The similarity that maps MOW model vertices to the camera frame.
pub fn model_to_camera(verts: &[Vec3], r: &[f64; 9], t: Vec3, s: f64) -> std::result::Result<Mat4, String> {
    if verts.is_empty() {
        return Err("the model has no vertices".into());
    }
    let n = verts.len() as f64;
    let mut lo = [f64::INFINITY; 3];
    let mut mean = [0.0; 3];
    for v in verts {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            mean[k] += v[k] / n;
        }
    }
    let extent = verts.iter().flat_map(|v| (0..3).map(move |k| v[k] - lo[k])).fold(0.0f64, f64::max);
    if extent <= 0.0 || !extent.is_finite() {
        return Err("the model's vertices are all equal or not finite".into());
    }
    let k = 2.0 / extent;
    // Linear part L = s·Rᵀ·F·k, F = diag(1, −1, 1); translation s·(t − Rᵀ·F·k·mean).
    let mut m = [[0.0; 4]; 4];
    let f = [1.0, -1.0, 1.0];
    for i in 0..3 {
        for j in 0..3 {
            // (Rᵀ)[i][j] = R[j][i]; R is row-major: R[j][i] = r[3j + i].
            m[i][j] = s * r[3 * j + i] * f[j] * k;
        }
        let lm: f64 = (0..3).map(|j| m[i][j] * mean[j]).sum();
        m[i][3] = s * t[i] - lm;
    }
    m[3][3] = 1.0;
    Ok(m)
}

fn num(v: &Value, file: &Path, field: &str) -> Result<f64> {
    v.as_f64().ok_or_else(|| Error::field(file, field, "expected a number"))
}

fn floats<const N: usize>(e: &Value, file: &Path, ctx: &str, key: &str) -> Result<[f64; N]> {
    let v = e.get(key).ok_or_else(|| Error::field(file, format!("{ctx}.{key}"), "missing"))?;
    array::<N>(v, &format!("{ctx}.{key}"), true).map_err(|m| Error::format(file, m))
}

/// Loads the entries `ids` (8-digit positions in `poses.json`; `None` = all)
/// of a MOW release at `root`.
pub fn load_raw(root: &Path, ids: Option<Vec<String>>, mano: &ManoDir, split_file: PathBuf) -> Result<Dataset> {
    let poses_path = root.join("poses.json");
    let bytes = crate::error::read_file(&poses_path)?;
    let v: Value = serde_json::from_slice(&bytes).map_err(|e| Error::format(&poses_path, format!("invalid JSON: {e}")))?;
    let list = v.as_array().ok_or_else(|| Error::format(&poses_path, "expected a list of annotation entries"))?;
    let ids: Vec<String> = ids.unwrap_or_else(|| (0..list.len()).map(|i| format!("{i:08}")).collect());
    let mut records = Vec::with_capacity(ids.len());
    for id in &ids {
        let i: usize = id.parse().map_err(|_| Error::format(&split_file, format!("MOW ids are positions in poses.json; `{id}` is not a number")))?;
        let e = list.get(i).ok_or_else(|| {
            Error::format(&split_file, format!("id {id}: poses.json has only {} entries", list.len()))
        })?;
        let name = e.get("image_id").and_then(Value::as_str).filter(|n| validate_id(n).is_ok()).unwrap_or(id).to_string();
        records.push(super::record::or_unavailable(record(root, &poses_path, i, e, mano), &name, id)?);
    }
    records.sort_by(|a, b| a.id.cmp(&b.id));
    let ann_ids: Vec<String> = records.iter().map(|r| r.ann_id.clone()).collect();
    Ok(Dataset {
        name: "mow".into(),
        split: "test".into(),
        root: root.to_path_buf(),
        annotation_file: poses_path,
        split_file,
        split_hash: split_hash(&ann_ids),
        records,
    })
}

/// The object side of one entry: everything a record needs except the hand.
#[derive(Clone, Debug)]
pub struct ObjectSide {
    /// `image_id`.
    pub id: String,
    /// 8-digit position in `poses.json`.
    pub ann_id: String,
    /// The model file.
    pub model: PathBuf,
    /// Model file → camera frame.
    pub to_camera: Mat4,
    /// The object transform as the official annotation stores it.
    pub obj_transform: Mat4,
    /// The category.
    pub obj_name: Option<String>,
    /// fx, fy, cx, cy.
    pub intrinsics: [f64; 4],
    /// The posed model vertices (camera frame), trimesh's vertex list.
    pub posed_verts: Vec<Vec3>,
    /// The hand parameters of the entry (right MANO, relative to the mean pose).
    pub hand_pose: HandPose,
    /// hand_R (row-major), hand_t, hand_s.
    pub hand_rts: ([f64; 9], Vec3, f64),
}

/// Reads the object side of entry `i` of `poses.json`.
pub fn object_side(root: &Path, file: &Path, i: usize, e: &Value) -> Result<ObjectSide> {
    let ctx = format!("[{i}]");
    let image_id = e
        .get("image_id")
        .and_then(Value::as_str)
        .ok_or_else(|| Error::field(file, format!("{ctx}.image_id"), "missing or not a string"))?
        .to_string();
    validate_id(&image_id).map_err(|m| Error::field(file, format!("{ctx}.image_id"), m))?;
    let r = floats::<9>(e, file, &ctx, "R")?;
    let t = floats::<3>(e, file, &ctx, "t")?;
    let s = num(e.get("s").unwrap_or(&Value::Null), file, &format!("{ctx}.s"))?;
    let hand_r = floats::<9>(e, file, &ctx, "hand_R")?;
    let hand_t = floats::<3>(e, file, &ctx, "hand_t")?;
    let hand_s = num(e.get("hand_s").unwrap_or(&Value::Null), file, &format!("{ctx}.hand_s"))?;
    let hand_pose = floats::<48>(e, file, &ctx, "hand_pose")?;
    let trans = floats::<3>(e, file, &ctx, "trans")?;
    let obj_name = e.get("obj_name").and_then(Value::as_str).map(String::from);

    let model = root.join("models").join(format!("{image_id}.obj"));
    // cocoify_mow.py: `obj_mesh = trimesh.load(..., process=False, force='mesh')`,
    // then min / max / mean over `obj_mesh.vertices`; the box projects the same list.
    let verts = crate::formats::obj_official::read_trimesh(&model)?.vertices;
    let to_camera = model_to_camera(&verts, &r, t, s).map_err(|m| Error::format(&model, m))?;
    let image = root.join("images").join(format!("{image_id}.jpg"));
    let (w, h) = crate::formats::jpeg::image_size(&image)?;
    // cv2's img.shape is (H, W, 3): the official max(img.shape) includes the 3.
    let m = w.max(h).max(3) as f64;
    let obj_transform = [
        [r[0] * s, r[1] * s, r[2] * s, t[0] * s],
        [r[3] * s, r[4] * s, r[5] * s, t[1] * s],
        [r[6] * s, r[7] * s, r[8] * s, t[2] * s],
        [0.0, 0.0, 0.0, 1.0],
    ];
    Ok(ObjectSide {
        id: image_id,
        ann_id: format!("{i:08}"),
        posed_verts: verts.iter().map(|&v| transform_point(&to_camera, v)).collect(),
        model,
        to_camera,
        obj_transform,
        obj_name,
        intrinsics: [m, m, 0.5 * m, 0.5 * m],
        hand_pose: HandPose { side: HandSide::Right, pose: hand_pose.to_vec(), betas: [0.0; 10], trans, use_pca: false, flat_hand_mean: false, center_idx: Some(0) },
        hand_rts: (hand_r, hand_t, hand_s),
    })
}

/// The record of entry `i` of `poses.json` (needs MANO for the hand).
pub fn record(root: &Path, file: &Path, i: usize, e: &Value, mano: &ManoDir) -> Result<Record> {
    let o = object_side(root, file, i, e)?;
    let (hand_r, hand_t, hand_s) = o.hand_rts;
    let hand = pose_hand(mano, &o.hand_pose, "MOW's raw hands (poses.json hand_pose)")?.map(|v| {
        // Row vector times hand_R, plus hand_t, times hand_s.
        let mut out = [0.0; 3];
        for j in 0..3 {
            out[j] = ((0..3).map(|k| v[k] * hand_r[3 * k + j]).sum::<f64>() + hand_t[j]) * hand_s;
        }
        out
    });
    let mut pts = project(&hand.verts, o.intrinsics);
    pts.extend(project(&o.posed_verts, o.intrinsics));
    Ok(Record {
        id: o.id,
        ann_id: o.ann_id,
        gt_mesh: o.model,
        gt_mesh_objects: crate::datasets::MeshObjects::All,
        gt_mesh_to_camera: Some(o.to_camera),
        obj_name: o.obj_name,
        obj_transform: o.obj_transform,
        hand_palm: hand.palm(),
        hand_joints: Some(hand.joints.clone()),
        hand_mesh: None,
        hand_verts: Some(hand.verts),
        unavailable: None,
        // MANO followed by MOW's similarity (hand_R, hand_t, hand_s): not a MANO pose the sweep can perturb.
        hand_mano: None,
        hand_side: HandSide::Right,
        intrinsics: Some(o.intrinsics),
        bbox: Some(crop_box(&pts)),
    })
}
