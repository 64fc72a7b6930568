//! Per-sample prediction files in one folder (`run --predictions DIR`):
//!
//! - `<id>.json`: the official HORT schema, placed by the official rule;
//! - `<id>.ply` / `<id>.npy`: points already in the camera frame (metres); a
//!   `.ply` with a `face` element is a mesh prediction (camera frame, metres);
//! - `sdf_mesh/<id>_obj.ply` (or `.obj`), optionally with
//!   `sdf_mesh/<id>_hand.ply`: gSDF/AlignSDF mesh predictions (camera frame,
//!   metres), so a gSDF output folder is read as it is;
//! - `<id>.invalid`: a sample `hortbench import` found invalid; the file
//!   holds the reason, and the sample is reported `invalid` with it.
//!
//! The folder is indexed once. A split id without a file is `missing`; an id
//! with more than one file is `invalid` (duplicate predictions); files whose
//! id is not in the split are counted and reported as extra. Mesh
//! predictions are scored by surface samples ([`crate::eval`]).

use super::Predictor;
use crate::datasets::Record;
use crate::eval::{SampleFailure, Status};
use crate::formats::{extension, hort_json, npy, obj, ply};
use crate::geometry::TriMesh;
use crate::placement::{PredictedCloud, PredictedMesh};
use crate::{Error, Result};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// File extensions read as predictions at the top of the folder.
pub const EXTENSIONS: [&str; 4] = ["json", "ply", "npy", "invalid"];
/// The sub-folder of gSDF-style mesh predictions.
pub const MESH_DIR: &str = "sdf_mesh";
/// Suffix of an object mesh file in [`MESH_DIR`] (`<id>_obj.ply`).
pub const OBJECT_SUFFIX: &str = "_obj";
/// Suffix of a hand mesh file in [`MESH_DIR`] (`<id>_hand.ply`).
pub const HAND_SUFFIX: &str = "_hand";
/// Extension of the marker of a sample found invalid at import.
pub const INVALID_EXTENSION: &str = "invalid";

/// Predictions read from a folder.
pub struct FilePredictions {
    dir: PathBuf,
    name: String,
    by_id: BTreeMap<String, Vec<PathBuf>>,
    hands: BTreeMap<String, Vec<PathBuf>>,
    unit_check: bool,
}

/// Splits a mesh file name of [`MESH_DIR`] into (id, is_hand), for
/// `<id>_obj.{ply,obj}` and `<id>_hand.{ply,obj}`.
pub fn mesh_file_id(path: &Path) -> Option<(String, bool)> {
    if !matches!(extension(path).as_str(), "ply" | "obj") {
        return None;
    }
    let stem = path.file_stem()?.to_str()?;
    if let Some(id) = stem.strip_suffix(OBJECT_SUFFIX) {
        return (!id.is_empty()).then(|| (id.to_string(), false));
    }
    let id = stem.strip_suffix(HAND_SUFFIX)?;
    (!id.is_empty()).then(|| (id.to_string(), true))
}

/// The regular files of a folder, sorted.
pub fn list_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let path = entry.map_err(|e| Error::io(dir, e))?.path();
        if path.is_file() {
            out.push(path);
        }
    }
    out.sort();
    Ok(out)
}

impl FilePredictions {
    /// Indexes the prediction files of `dir` (and of `dir/sdf_mesh`); `name`
    /// is the method name (default: the folder name).
    pub fn open(dir: &Path, name: Option<String>) -> Result<Self> {
        let mut by_id: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
        let mut hands: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
        for path in list_files(dir)? {
            if !EXTENSIONS.contains(&extension(&path).as_str()) {
                continue;
            }
            if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
                by_id.entry(stem.to_string()).or_default().push(path);
            }
        }
        let meshes = dir.join(MESH_DIR);
        if meshes.is_dir() {
            for path in list_files(&meshes)? {
                match mesh_file_id(&path) {
                    Some((id, false)) => by_id.entry(id).or_default().push(path),
                    Some((id, true)) => hands.entry(id).or_default().push(path),
                    None => {}
                }
            }
        }
        for files in by_id.values_mut().chain(hands.values_mut()) {
            files.sort();
        }
        let name = name.unwrap_or_else(|| dir.file_name().and_then(|s| s.to_str()).unwrap_or("predictions").to_string());
        Ok(FilePredictions { dir: dir.to_path_buf(), name, by_id, hands, unit_check: true })
    }

    /// Turns the unit rule of `validate` off (`run --no-unit-check`): files
    /// whose scale looks like cm or mm are then scored as they are.
    pub fn without_unit_check(mut self) -> Self {
        self.unit_check = false;
        self
    }
}

/// Reads one prediction file (see the module doc for the formats); `hand`
/// is the hand mesh file given next to a mesh prediction. Errors name the
/// file and field.
pub fn read_prediction(path: &Path, hand: Option<&Path>) -> std::result::Result<PredictedCloud, String> {
    let display = path.display();
    let pred = match extension(path).as_str() {
        "json" => {
            let bytes = std::fs::read(path).map_err(|e| format!("{display}: {e}"))?;
            return hort_json::parse(&bytes).map(PredictedCloud::Hort).map_err(|m| format!("{display}: {m}"));
        }
        "ply" => {
            let m = ply::read_any(path).map_err(|e| e.to_string())?;
            if m.faces.is_empty() {
                return Ok(PredictedCloud::Camera(m.vertices));
            }
            m
        }
        "obj" => obj::read_mesh(path).map_err(|e| e.to_string())?,
        "npy" => return npy::read_points(path).map(PredictedCloud::Camera).map_err(|e| e.to_string()),
        "invalid" => {
            let text = std::fs::read_to_string(path).map_err(|e| format!("{display}: {e}"))?;
            return Err(format!("found invalid at import ({display}): {}", text.trim()));
        }
        other => return Err(format!("{display}: unsupported extension .{other}")),
    };
    if let Err(e) = pred.validate() {
        return Err(format!("{display}: object mesh: {e}"));
    }
    let hand = match hand {
        None => None,
        Some(h) => {
            let m = crate::formats::read_mesh(h).map_err(|e| format!("hand mesh: {e}"))?;
            m.validate().map_err(|e| format!("{}: hand mesh: {e}", h.display()))?;
            Some(m)
        }
    };
    Ok(PredictedCloud::Mesh(PredictedMesh { object: pred, hand }))
}

/// Names of files, for messages.
pub fn file_names(files: &[PathBuf]) -> String {
    files.iter().filter_map(|p| p.file_name()?.to_str().map(String::from)).collect::<Vec<_>>().join(", ")
}

impl Predictor for FilePredictions {
    fn extra_ids(&self, split_ids: &BTreeSet<&str>) -> Vec<String> {
        self.by_id.keys().filter(|k| !split_ids.contains(k.as_str())).cloned().collect()
    }

    fn name(&self) -> String {
        self.name.clone()
    }
    fn params(&self) -> BTreeMap<String, String> {
        BTreeMap::from([("dir".into(), self.dir.display().to_string()), ("unit_check".into(), self.unit_check.to_string())])
    }
    fn input_files(&self, record: &Record) -> Vec<PathBuf> {
        let files = self.by_id.get(&record.id).into_iter().flatten();
        files.chain(self.hands.get(&record.id).into_iter().flatten()).cloned().collect()
    }
    fn predict(&self, record: &Record, gt: &TriMesh, _seed: u64) -> std::result::Result<PredictedCloud, SampleFailure> {
        let hands = self.hands.get(&record.id).map(Vec::as_slice).unwrap_or_default();
        match self.by_id.get(&record.id).map(Vec::as_slice) {
            None | Some([]) => Err(SampleFailure::new(
                Status::Missing,
                format!("no prediction file {}.{{json,ply,npy}} or {MESH_DIR}/{}{OBJECT_SUFFIX}.ply in {}", record.id, record.id, self.dir.display()),
            )),
            Some([one]) => {
                let hand = match hands {
                    [] => None,
                    [h] => Some(h.as_path()),
                    many => {
                        return Err(SampleFailure::new(Status::Invalid, format!("duplicate hand meshes for id {}: {}", record.id, file_names(many))));
                    }
                };
                let pred = read_prediction(one, hand).map_err(|m| SampleFailure::new(Status::Invalid, m))?;
                // Placed here too (the scorer places again with the run's
                // options), so that a failure names the file.
                let placed = crate::placement::place(&pred, record, crate::placement::PlacementOptions::default())
                    .map_err(|m| SampleFailure::new(Status::Invalid, format!("{}: {m}", one.display())))?;
                if self.unit_check
                    && let Some(why) = super::import::unit_problem(one, &pred, &placed.points, gt, record, None)
                {
                    return Err(SampleFailure::new(Status::Invalid, why));
                }
                Ok(pred)
            }
            Some(many) => Err(SampleFailure::new(Status::Invalid, format!("duplicate predictions for id {}: {}", record.id, file_names(many)))),
        }
    }
}
