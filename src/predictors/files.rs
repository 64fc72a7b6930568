//! Per-sample prediction files in one folder: `<id>.json` (the official HORT
//! schema, placed by the official rule) or `<id>.ply` / `<id>.npy` (points
//! already in the camera frame, metres).
//!
//! The folder is indexed once. A split id without a file is `missing`; an id
//! with more than one file is `invalid` (duplicate predictions); files whose
//! id is not in the split are counted and reported as extra.

use super::Predictor;
use crate::datasets::Record;
use crate::eval::{SampleFailure, Status};
use crate::formats::{extension, hort_json, npy, ply};
use crate::geometry::TriMesh;
use crate::placement::PredictedCloud;
use crate::{Error, Result};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// File extensions read as predictions.
pub const EXTENSIONS: [&str; 3] = ["json", "ply", "npy"];

/// Predictions read from a folder.
pub struct FilePredictions {
    dir: PathBuf,
    name: String,
    by_id: BTreeMap<String, Vec<PathBuf>>,
}

impl FilePredictions {
    /// Indexes the prediction files of `dir`; `name` is the method name
    /// (default: the folder name).
    pub fn open(dir: &Path, name: Option<String>) -> Result<Self> {
        let mut by_id: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
        let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
        for entry in entries {
            let entry = entry.map_err(|e| Error::io(dir, e))?;
            let path = entry.path();
            if !EXTENSIONS.contains(&extension(&path).as_str()) || !path.is_file() {
                continue;
            }
            if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
                by_id.entry(stem.to_string()).or_default().push(path);
            }
        }
        for files in by_id.values_mut() {
            files.sort();
        }
        let name = name.unwrap_or_else(|| dir.file_name().and_then(|s| s.to_str()).unwrap_or("predictions").to_string());
        Ok(FilePredictions { dir: dir.to_path_buf(), name, by_id })
    }
}

fn read(path: &Path) -> std::result::Result<PredictedCloud, String> {
    let display = path.display();
    match extension(path).as_str() {
        "json" => {
            let bytes = std::fs::read(path).map_err(|e| format!("{display}: {e}"))?;
            hort_json::parse(&bytes).map(PredictedCloud::Hort).map_err(|m| format!("{display}: {m}"))
        }
        "ply" => ply::read_points(path).map(PredictedCloud::Camera).map_err(|e| e.to_string()),
        "npy" => npy::read_points(path).map(PredictedCloud::Camera).map_err(|e| e.to_string()),
        other => Err(format!("{display}: unsupported extension .{other}")),
    }
}

impl Predictor for FilePredictions {
    fn extra_ids(&self, split_ids: &BTreeSet<&str>) -> Vec<String> {
        self.by_id.keys().filter(|k| !split_ids.contains(k.as_str())).cloned().collect()
    }

    fn name(&self) -> String {
        self.name.clone()
    }
    fn params(&self) -> BTreeMap<String, String> {
        BTreeMap::from([("dir".into(), self.dir.display().to_string())])
    }
    fn predict(&self, record: &Record, _gt: &TriMesh, _seed: u64) -> std::result::Result<PredictedCloud, SampleFailure> {
        match self.by_id.get(&record.id).map(Vec::as_slice) {
            None | Some([]) => Err(SampleFailure::new(
                Status::Missing,
                format!("no prediction file {}.{{json,ply,npy}} in {}", record.id, self.dir.display()),
            )),
            Some([one]) => read(one).map_err(|m| SampleFailure::new(Status::Invalid, m)),
            Some(many) => {
                let names: Vec<String> = many.iter().filter_map(|p| p.file_name()?.to_str().map(String::from)).collect();
                Err(SampleFailure::new(Status::Invalid, format!("duplicate predictions for id {}: {}", record.id, names.join(", "))))
            }
        }
    }
}
