//! `hortbench inspect`: print the records a dataset root yields (JSON on
//! stdout), with a summary of each GT object mesh as the scorer sees it
//! (camera frame, metres), to check a loader against the data by eye.

use super::run::SplitArgs;
use crate::datasets::Record;
use crate::datasets::catalog::DatasetName;
use crate::datasets::source::{LayoutKind, detect, open};
use crate::formats::read_mesh;
use crate::{Error, Result};
use clap::Args;
use serde_json::{Value, json};

/// Arguments of `hortbench inspect`.
#[derive(Args, Debug)]
pub struct InspectArgs {
    /// The dataset split.
    #[command(flatten)]
    pub data: SplitArgs,
    /// Only the sample with this name or annotation id (an unknown id is an error).
    #[arg(long)]
    pub id: Option<String>,
    /// At most this many records.
    #[arg(long, default_value_t = 3, value_parser = super::run::parse_count, conflicts_with = "all")]
    pub limit: usize,
    /// Every record of the split.
    #[arg(long)]
    pub all: bool,
}

impl InspectArgs {
    fn max(&self) -> usize {
        if self.all || self.id.is_some() { usize::MAX } else { self.limit }
    }
}

fn mesh_summary(mesh: crate::Result<crate::geometry::TriMesh>, to_camera: Option<&crate::geometry::vecmath::Mat4>) -> Value {
    match mesh {
        Err(e) => json!({ "error": e.to_string() }),
        Ok(mut m) => {
            if let Some(t) = to_camera {
                m = m.transformed(t);
            }
            let (mut lo, mut hi, mut mean) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3], [0.0; 3]);
            for v in &m.vertices {
                for k in 0..3 {
                    lo[k] = lo[k].min(v[k]);
                    hi[k] = hi[k].max(v[k]);
                    mean[k] += v[k] / m.vertices.len() as f64;
                }
            }
            json!({
                "vertices": m.vertices.len(),
                "faces": m.faces.len(),
                "bounds_min_m": lo,
                "bounds_max_m": hi,
                "vertex_mean_m": mean,
                "surface_area_m2": m.surface_area(),
                "signed_volume_m3": m.signed_volume(),
            })
        }
    }
}

/// The JSON view of a record: `status` says whether the scorer could score
/// it (`ok`) or not (`invalid`, with the `reason` the run would report); a
/// record that could not be loaded shows only its ids, status and reason,
/// never placeholder values as data.
pub fn record_json(r: &Record) -> Value {
    if let Some(why) = &r.unavailable {
        return json!({ "id": r.id, "ann_id": r.ann_id, "status": "invalid", "reason": format!("sample not loaded: {why}") });
    }
    // The mesh the scorer reads (the first object of a raw ObMan model, say).
    let mesh = mesh_summary(r.read_gt_mesh(), r.gt_mesh_to_camera.as_ref());
    let (status, reason) = match mesh.get("error").and_then(Value::as_str) {
        Some(e) => ("invalid", format!("GT mesh: {e}")),
        None => ("ok", String::new()),
    };
    json!({
        "id": r.id,
        "ann_id": r.ann_id,
        "status": status,
        "reason": reason,
        "obj_name": r.obj_name,
        "gt_mesh": r.gt_mesh.display().to_string(),
        "gt_mesh_to_camera": r.gt_mesh_to_camera,
        "gt_mesh_camera_frame": mesh,
        "obj_transform": r.obj_transform,
        "hand_side": r.hand_side,
        "hand_palm_m": r.hand_palm,
        "hand_joints_m": r.hand_joints,
        "hand_vertices": r.hand_verts.as_ref().map(|v| v.len()),
        "hand_mesh": r.hand_mesh.as_ref().map(|p| p.display().to_string()),
        "intrinsics_fx_fy_cx_cy_px": r.intrinsics,
        "crop_box_x0_y0_w_h_px": r.bbox,
    })
}

fn no_match(id: &Option<String>, n: usize) -> Error {
    match id {
        Some(id) => Error::Config(format!("--id {id}: no record of the split has this sample name or annotation id (the split has {n} records)")),
        None => Error::Config(format!("no record to show (the split has {n} records)")),
    }
}

/// Runs `hortbench inspect`.
pub fn inspect(a: InspectArgs) -> Result<i32> {
    let src = a.data.source()?;
    let kind = detect(&src)?;
    let records = match open(&src) {
        Ok(ds) => ds.records,
        // MOW's objects need no MANO: show them, and say what the hand needs.
        Err(Error::Config(m)) if m.contains("--mano-dir") && src.dataset == DatasetName::Mow && kind == LayoutKind::Raw => {
            eprintln!("note: {m}\nnote: showing the object side only");
            return inspect_mow_objects(&a, &src.root);
        }
        Err(e) => return Err(e),
    };
    a.data.check_used(&src, kind, false, false)?;
    let picked: Vec<&Record> = records.iter().filter(|r| a.id.as_ref().is_none_or(|id| &r.id == id || &r.ann_id == id)).take(a.max()).collect();
    if picked.is_empty() {
        return Err(no_match(&a.id, records.len()));
    }
    let out: Vec<Value> = picked.into_iter().map(record_json).collect();
    println!("{}", serde_json::to_string_pretty(&out).expect("JSON"));
    Ok(0)
}

fn inspect_mow_objects(a: &InspectArgs, root: &std::path::Path) -> Result<i32> {
    let file = root.join("poses.json");
    let v: Value = serde_json::from_slice(&crate::error::read_file(&file)?).map_err(|e| Error::format(&file, format!("invalid JSON: {e}")))?;
    let list = v.as_array().ok_or_else(|| Error::format(&file, "expected a list"))?;
    let mut out = Vec::new();
    for (i, e) in list.iter().enumerate() {
        let name = e.get("image_id").and_then(Value::as_str).unwrap_or("");
        if let Some(id) = &a.id {
            if id != name && *id != format!("{i:08}") {
                continue;
            }
        } else if !root.join("models").join(format!("{name}.obj")).exists() {
            continue; // the example holds one model of the 512 entries
        }
        let o = crate::datasets::mow::object_side(root, &file, i, e)?;
        out.push(json!({
            "id": o.id,
            "ann_id": o.ann_id,
            "obj_name": o.obj_name,
            "gt_mesh": o.model.display().to_string(),
            "gt_mesh_to_camera": o.to_camera,
            "gt_mesh_camera_frame": mesh_summary(read_mesh(&o.model), Some(&o.to_camera)),
            "status": "ok",
            "reason": "",
            "obj_transform": o.obj_transform,
            "intrinsics_fx_fy_cx_cy_px": o.intrinsics,
            "hand": "needs --mano-dir",
        }));
        if out.len() >= a.max() {
            break;
        }
    }
    if out.is_empty() {
        return Err(no_match(&a.id, list.len()));
    }
    println!("{}", serde_json::to_string_pretty(&out).expect("JSON"));
    Ok(0)
}
