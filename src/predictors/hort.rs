//! The built-in HORT model as a predictor (`hortbench run --model hort
//! --weights W`): per record, the RGB image, the GT hand and the crop box go
//! through the official test-time preprocessing (virtual crop camera, left
//! hands mirrored), the candle network predicts, and the output is written
//! as the official per-sample JSON (`predictions/<id>.json` in the run
//! folder; the camera-frame cloud as `predictions-ply/<id>.ply`) and scored
//! from that very file.
//!
//! Images: the official layouts keep them under `data/`, the raw releases at
//! the same relative place under the root (protocol.md §1.4): ObMan
//! `test/rgb/<id>.jpg`, DexYCB `<date>-subject-<NN>/<date_time>/<serial>/
//! color_<frame:06>.jpg` (from the sample name
//! `<NN>_<date_time>_<serial>_<frame>`), HO3D `evaluation/<SEQ>/rgb/<NNNN>.jpg`
//! (from `evaluation-SEQ-NNNN`), MOW `images/<id>.jpg`. The synthetic
//! benchmark has no image files: its image is rendered from the GT scene
//! (object and hand surface points, flat colours) at the record's
//! intrinsics, so the whole path runs without a download.

use super::Predictor;
use super::builtin::hand_vertices;
use crate::datasets::Record;
use crate::datasets::record::HandSide;
use crate::eval::{SampleFailure, Status};
use crate::geometry::TriMesh;
use crate::model::hort::preprocess::{self, CameraMode, Hand, RgbImage};
use crate::model::hort::{Hort, StageTimes, Trace};
use crate::placement::PredictedCloud;
use crate::rng::Rng;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The model predictor.
pub struct HortPredictor {
    model: Hort,
    name: String,
    weights: String,
    weights_sha256: Option<String>,
    dataset: String,
    root: Option<PathBuf>,
    unmirror: bool,
    hands: Option<PathBuf>,
    out_dir: OnceLock<PathBuf>,
}

impl HortPredictor {
    /// A predictor running `model` (loaded from `weights`) on `dataset` under `root`.
    pub fn new(model: Hort, weights: String, dataset: String, root: Option<PathBuf>, unmirror: bool) -> Self {
        HortPredictor { model, name: "hort".into(), weights, weights_sha256: None, dataset, root, unmirror, hands: None, out_dir: OnceLock::new() }
    }

    /// Records the checkpoint's sha256 (a parameter, so that two checkpoints
    /// never share a run identity).
    pub fn with_weights_sha256(mut self, sha: String) -> Self {
        self.weights_sha256 = Some(sha);
        self
    }

    /// Names the method (`run --model hort --method NAME`; default `hort`).
    pub fn with_name(mut self, name: Option<String>) -> Self {
        if let Some(n) = name {
            self.name = n;
        }
        self
    }

    /// Takes the input hands from `<dir>/<id>.json` (the `predict --hand`
    /// format, dataset camera frame) instead of the GT hands.
    pub fn with_hands(mut self, dir: Option<PathBuf>) -> Self {
        self.hands = dir;
        self
    }

    fn hand(&self, record: &Record) -> Result<Hand, SampleFailure> {
        if let Some(dir) = &self.hands {
            let p = dir.join(format!("{}.json", record.id));
            if !p.is_file() {
                return Err(SampleFailure::new(Status::Missing, format!("hort: no input hand file {}", p.display())));
            }
            return Hand::read_json(&p).map_err(|e| invalid(e.to_string()));
        }
        let verts = hand_vertices(record, "hort")?;
        let joints = record.hand_joints.clone().ok_or_else(|| invalid("the record has no hand joints (hand_joints_3d)"))?;
        Ok(Hand { verts, joints })
    }
}

fn invalid(m: impl Into<String>) -> SampleFailure {
    SampleFailure::new(Status::Invalid, format!("hort: {}", m.into()))
}

/// Candidate image paths of a record (relative to the root), in order.
pub fn image_candidates(dataset: &str, root: &Path, id: &str) -> Vec<PathBuf> {
    let bases = [root.join("data"), root.to_path_buf()];
    let mut out = Vec::new();
    for b in &bases {
        match dataset {
            "obman" => {
                out.push(b.join("test/rgb").join(format!("{id}.jpg")));
                out.push(b.join("rgb").join(format!("{id}.jpg")));
            }
            "mow" => out.push(b.join("images").join(format!("{id}.jpg"))),
            "ho3d" => {
                let parts: Vec<&str> = id.splitn(3, '-').collect();
                if parts.len() == 3 {
                    out.push(b.join(parts[0]).join(parts[1]).join("rgb").join(format!("{}.jpg", parts[2])));
                }
            }
            "dexycb" => {
                // <NN>_<YYYYMMDD>_<HHMMSS>_<serial>_<frame>
                let p: Vec<&str> = id.split('_').collect();
                if p.len() == 5
                    && let (Ok(subject), Ok(frame)) = (p[0].parse::<u32>(), p[4].parse::<u32>())
                {
                    let suffix = format!("-subject-{subject:02}");
                    if let Ok(entries) = std::fs::read_dir(b) {
                        let mut subjects: Vec<PathBuf> = entries
                            .flatten()
                            .map(|e| e.path())
                            .filter(|d| d.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.ends_with(&suffix)))
                            .collect();
                        subjects.sort();
                        for s in subjects {
                            out.push(s.join(format!("{}_{}", p[1], p[2])).join(p[3]).join(format!("color_{frame:06}.jpg")));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    out
}

/// The synthetic benchmark's image: grey background, object surface points
/// in orange, hand vertices in skin colour, each a 3×3 splat with a z-buffer.
pub fn render_synth(gt: &TriMesh, hand: &[[f64; 3]], k: [f64; 4], id: &str) -> RgbImage {
    let [fx, fy, cx, cy] = k;
    let (w, h) = ((2.0 * cx).round().max(1.0) as usize, (2.0 * cy).round().max(1.0) as usize);
    let mut data = vec![96u8; w * h * 3];
    let mut depth = vec![f64::INFINITY; w * h];
    let mut rng = Rng::for_stream(0, "synth-image", id);
    let obj: Vec<[f64; 3]> = crate::geometry::sampler::sample_surface(gt, 20_000, &mut rng).into_iter().map(|p| p.map(f64::from)).collect();
    for (pts, colour) in [(&obj[..], [230u8, 140, 40]), (hand, [225u8, 190, 160])] {
        for p in pts {
            if p[2] <= 0.0 {
                continue;
            }
            let (u, v) = (fx * p[0] / p[2] + cx, fy * p[1] / p[2] + cy);
            for dy in -1..=1i64 {
                for dx in -1..=1i64 {
                    let (x, y) = (u.floor() as i64 + dx, v.floor() as i64 + dy);
                    if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
                        continue;
                    }
                    let i = y as usize * w + x as usize;
                    if p[2] < depth[i] {
                        depth[i] = p[2];
                        data[3 * i..3 * i + 3].copy_from_slice(&colour);
                    }
                }
            }
        }
    }
    RgbImage { width: w, height: h, data }
}

impl HortPredictor {
    fn image(&self, record: &Record, gt: &TriMesh, hand: &[[f64; 3]], k: [f64; 4]) -> Result<RgbImage, SampleFailure> {
        if self.dataset == "synth" {
            return Ok(render_synth(gt, hand, k, &record.id));
        }
        let root = self.root.as_deref().ok_or_else(|| invalid("no dataset root to find images in"))?;
        let cands = image_candidates(&self.dataset, root, &record.id);
        match cands.iter().find(|p| p.is_file()) {
            Some(p) => RgbImage::read(p).map_err(|e| invalid(e.to_string())),
            None => Err(invalid(format!(
                "no image found for `{}` (looked for {})",
                record.id,
                cands.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
            ))),
        }
    }
}

/// The prediction in the (mirrored, unless un-mirrored) camera frame:
/// `cam_extr·(p + objtrans) + R·palm_crop`, the palm being the model's input
/// palm mapped back from the crop frame.
pub fn camera_cloud(pred: &crate::formats::hort_json::HortPrediction, r: crate::geometry::vecmath::Mat3, palm_crop: [f32; 3], flip: bool) -> Vec<[f32; 3]> {
    use crate::geometry::vecmath::{add, mat3_mul_vec};
    let mut palm = mat3_mul_vec(&r, palm_crop.map(f64::from));
    if flip {
        palm[0] = -palm[0];
    }
    pred.pointclouds_up
        .iter()
        .map(|p| {
            let q = add(mat3_mul_vec(&pred.cam_extr, add(*p, pred.objtrans)), palm);
            [q[0] as f32, q[1] as f32, q[2] as f32]
        })
        .collect()
}

impl Predictor for HortPredictor {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn params(&self) -> BTreeMap<String, String> {
        let mut p = BTreeMap::from([
            ("weights".into(), self.weights.clone()),
            ("preset".into(), self.model.config().name.clone()),
            ("hand".into(), self.hands.as_ref().map_or("gt".to_string(), |d| format!("files {}", d.display()))),
            ("crop_camera".into(), "virtual (official GT-hand test-time camera)".into()),
            ("unmirror".into(), self.unmirror.to_string()),
        ]);
        if let Some(sha) = &self.weights_sha256 {
            p.insert("weights_sha256".into(), sha.clone());
        }
        p
    }

    fn set_output_dir(&self, dir: &Path) {
        let _ = self.out_dir.set(dir.join("predictions"));
    }

    fn input_files(&self, record: &Record) -> Vec<PathBuf> {
        let mut out = Vec::new();
        if let Some(dir) = &self.hands {
            out.push(dir.join(format!("{}.json", record.id)));
        }
        // The synthetic benchmark's image is rendered from the record and its GT mesh.
        if self.dataset != "synth"
            && let Some(root) = &self.root
            && let Some(img) = image_candidates(&self.dataset, root, &record.id).into_iter().find(|p| p.is_file())
        {
            out.push(img);
        }
        out
    }

    fn predict(&self, record: &Record, gt: &TriMesh, _run_seed: u64) -> Result<PredictedCloud, SampleFailure> {
        let hand = self.hand(record)?;
        let k = record.intrinsics.ok_or_else(|| invalid("the record has no intrinsics"))?;
        let bbox = record.bbox.ok_or_else(|| invalid("the record has no crop box (bbox)"))?;
        let img = self.image(record, gt, &hand.verts, k)?;
        let size = self.model.config().image;
        let left = record.hand_side == HandSide::Left;
        let prep = preprocess::prepare(&img, bbox, &hand, CameraMode::Original(k), left, size).map_err(|e| invalid(e.to_string()))?;
        let out = self.model.forward(&prep.input, &mut Trace::off(), &mut StageTimes::default()).map_err(|e| invalid(format!("forward: {e}")))?;
        let json = preprocess::prediction_json(&out, &prep, self.model.config().recon_scale, self.unmirror);
        let text = serde_json::to_vec(&json).expect("JSON values serialise");
        let pred = crate::formats::hort_json::parse(&text).map_err(|e| invalid(format!("own output: {e}")))?;
        if let Some(dir) = self.out_dir.get() {
            crate::error::write_file_atomic(&dir.join(format!("{}.json", record.id)), &text).map_err(|e| invalid(e.to_string()))?;
            let cloud = camera_cloud(&pred, prep.camera.r, out.handpalm, self.unmirror && prep.mirrored);
            // A sibling folder: PLY files beside the JSON ones would make the
            // predictions folder ambiguous (two files per id) for `--predictions`.
            let ply_dir = dir.with_file_name("predictions-ply");
            crate::formats::ply::write_points(&ply_dir.join(format!("{}.ply", record.id)), &cloud, None).map_err(|e| invalid(e.to_string()))?;
        }
        Ok(PredictedCloud::Hort(pred))
    }
}
