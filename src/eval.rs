//! The per-sample pipeline: record → prediction → placement → sampling →
//! distances, run in parallel over samples (rayon) with results that depend
//! only on the configuration and the sample, never on thread count or order.
//!
//! For each sample the GT mesh is read and sampled once (stream
//! `gt-surface`) and its search index built once; every predictor is then scored
//! against the same GT samples. The prediction is resampled with replacement
//! (stream `pred-resample`, the same for every method, so identical
//! predictions get identical scores). When the run scores contact, the
//! sample's hand mesh is prepared once with the GT side and every placed
//! prediction is scored against it ([`crate::metrics::contact`]).
//!
//! A mesh prediction ([`PredictedCloud::Mesh`]) follows the legacy mesh
//! protocol (protocol.md §2.3): `pred_points` area-weighted surface samples
//! (stream `pred-surface`), each used once, take the place of the draws
//! with replacement; in the contact metrics the mesh itself is the object
//! (route `mesh`), against the GT hand or, with `--hand predicted`, the
//! method's own hand mesh.

use crate::datasets::{Dataset, Record};
use crate::formats::read_mesh;
use crate::geometry::nearest::CloudIndex;
use crate::geometry::sampler::{resample_counts, sample_surface};
use crate::geometry::vecmath::{norm, sub, translation_of};
use crate::geometry::TriMesh;
use crate::metrics::contact::{self, ContactOptions, ContactResult, PreparedHand};
use crate::metrics::distances::{self, DistanceSummary};
use crate::placement::{PlacementOptions, PredictedCloud, PredictedMesh, place};
use crate::predictors::Predictor;
use crate::rng::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The outcome of one sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Scored.
    Ok,
    /// No prediction for this split id.
    Missing,
    /// A prediction or GT file that cannot be scored (the reason says why).
    Invalid,
}

impl Status {
    /// The name written in reports.
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Missing => "missing",
            Status::Invalid => "invalid",
        }
    }
}

/// Why a sample could not be scored.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleFailure {
    /// `Missing` or `Invalid`.
    pub status: Status,
    /// A message naming the file and field.
    pub reason: String,
}

impl SampleFailure {
    /// A failure with a status and a reason.
    pub fn new(status: Status, reason: impl Into<String>) -> Self {
        SampleFailure { status, reason: reason.into() }
    }
}

/// Everything the scores of one sample are computed from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleResult {
    /// The sample id.
    pub id: String,
    /// The outcome.
    pub status: Status,
    /// Empty when `ok`.
    pub reason: String,
    /// Points in the prediction before resampling.
    pub n_pred_points: Option<usize>,
    /// Object-centre error (mm), for predictions with an object origin.
    pub center_error_mm: Option<f64>,
    /// The kept distance summary (`None` unless `ok`).
    pub distances: Option<DistanceSummary>,
    /// The contact result, when the run scores contact and the sample is `ok`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact: Option<ContactResult>,
    /// The digest of everything this result was computed from
    /// ([`input_digest`]): a resumed run reuses the result only while it
    /// still matches.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inputs: Option<String>,
}

impl SampleResult {
    fn failed(id: &str, f: SampleFailure) -> Self {
        // One line per reason: reports are line-oriented.
        let reason = f.reason.split_whitespace().collect::<Vec<_>>().join(" ");
        SampleResult { id: id.to_string(), status: f.status, reason, n_pred_points: None, center_error_mm: None, distances: None, contact: None, inputs: None }
    }
}

/// The content digest of a record's inputs (the record as loaded, the bytes
/// of its GT mesh and, when the run scores contact, of its hand mesh), the
/// first part of [`input_digest`].
pub struct RecordInputs {
    /// The GT mesh file's bytes (read once for the digest, the GT sample
    /// cache and the mesh itself), or why they could not be read.
    pub gt_bytes: Result<Vec<u8>, String>,
    digest: Sha256,
}

fn hash_file(h: &mut Sha256, role: &str, path: &std::path::Path, bytes: Option<&[u8]>) {
    h.update(role.as_bytes());
    h.update([0]);
    h.update(path.as_os_str().as_encoded_bytes());
    h.update([0]);
    let owned;
    let bytes = match bytes {
        Some(b) => Some(b),
        None => {
            owned = std::fs::read(path).ok();
            owned.as_deref()
        }
    };
    match bytes {
        Some(b) => {
            h.update((b.len() as u64).to_le_bytes());
            h.update(Sha256::digest(b));
        }
        None => h.update(b"(unreadable)"),
    }
}

impl RecordInputs {
    /// Reads the record's files and digests them.
    pub fn read(record: &Record, cfg: &EvalConfig) -> RecordInputs {
        let mut digest = Sha256::new();
        // Every field of the record as loaded (palm, transforms, intrinsics,
        // hand, side, paths): `Debug` prints floats exactly (shortest
        // round-trip form), so equal records give equal bytes.
        digest.update(format!("{record:?}").as_bytes());
        let gt_bytes = if record.unavailable.is_some() {
            Err("not loaded".to_string())
        } else {
            std::fs::read(&record.gt_mesh).map_err(|e| crate::Error::io(&record.gt_mesh, e).to_string())
        };
        hash_file(&mut digest, "gt", &record.gt_mesh, gt_bytes.as_deref().ok());
        if cfg.contact.is_some()
            && let Some(h) = &record.hand_mesh
        {
            hash_file(&mut digest, "hand", h, None);
        }
        RecordInputs { gt_bytes, digest }
    }

    /// The digest of one job's inputs: the record's, plus the content of
    /// every file the predictor reads for it.
    pub fn input_digest(&self, predictor: &dyn Predictor, record: &Record) -> String {
        let mut h = self.digest.clone();
        for f in predictor.input_files(record) {
            hash_file(&mut h, "prediction", &f, None);
        }
        crate::datasets::split::hex(&h.finalize()[..16])
    }
}

/// The configuration that determines every number of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalConfig {
    /// The run seed.
    pub seed: u64,
    /// GT surface samples per sample (official: 30,000).
    pub gt_points: usize,
    /// Draws with replacement from the prediction (official: 30,000).
    pub pred_points: usize,
    /// Placement options.
    pub placement: PlacementOptions,
    /// Where GT surface samples are cached (content-addressed, see
    /// [`crate::datasets::gt_cache`]); `None` = no cache. Not part of the
    /// configuration hash: a cache hit gives the very points a miss draws.
    #[serde(skip)]
    pub gt_cache: Option<PathBuf>,
    /// Contact metrics (hand–object), when scored.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact: Option<ContactOptions>,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig { seed: 0, gt_points: 30_000, pred_points: 30_000, placement: PlacementOptions::default(), gt_cache: None, contact: None }
    }
}

/// One method to score, with the results a previous interrupted run already
/// computed for it (by sample id).
pub struct Job<'a> {
    /// The predictor.
    pub predictor: &'a dyn Predictor,
    /// Results to reuse instead of recomputing.
    pub done: BTreeMap<String, SampleResult>,
    /// Where to write the placed prediction (`<id>_pred.ply`) and the GT
    /// surface samples (`<id>_gt.ply`) for inspection, if anywhere.
    pub clouds_dir: Option<PathBuf>,
}

/// The GT side of one sample: mesh, samples and their search index.
pub struct GtSide {
    /// The GT mesh in the camera frame.
    pub mesh: TriMesh,
    /// The indexed GT surface samples.
    pub index: CloudIndex,
    /// The hand for the contact metrics (when the run scores contact; `Err`
    /// holds the sample's contact result without numbers).
    pub hand: Option<Result<PreparedHand, Box<ContactResult>>>,
}

/// Reads, checks and samples the GT mesh of a record.
pub fn gt_side(record: &Record, cfg: &EvalConfig) -> Result<GtSide, SampleFailure> {
    gt_side_of_bytes(record, cfg, &RecordInputs::read(record, cfg).gt_bytes)
}

/// [`gt_side`] from the GT mesh file's bytes, already read (or why they could not be).
pub fn gt_side_of_bytes(record: &Record, cfg: &EvalConfig, bytes: &Result<Vec<u8>, String>) -> Result<GtSide, SampleFailure> {
    if let Some(why) = &record.unavailable {
        return Err(SampleFailure::new(Status::Invalid, format!("sample not loaded: {why}")));
    }
    let invalid = |m: String| SampleFailure::new(Status::Invalid, format!("GT mesh: {m}"));
    let bytes = bytes.as_ref().map_err(|m| invalid(m.clone()))?;
    let mut mesh = record.parse_gt_mesh(bytes).map_err(|e| invalid(e.to_string()))?;
    if let Some(m) = &record.gt_mesh_to_camera {
        // A rigid map commutes with area-weighted sampling, so transforming the
        // mesh first equals the official "sample, then transform".
        mesh = mesh.transformed(m);
    }
    mesh.validate().map_err(|m| invalid(format!("{}: {m}", record.gt_mesh.display())))?;
    let hand = cfg.contact.as_ref().map(|o| contact::hand_of_record(record, o));
    let Some(dir) = &cfg.gt_cache else {
        let mut gt = gt_side_of_mesh(mesh, &record.id, cfg);
        gt.hand = hand;
        return Ok(gt);
    };
    let seed = crate::rng::stream_seed(cfg.seed, "gt-surface", &record.id);
    let key = crate::datasets::gt_cache::key(bytes, record.gt_mesh_to_camera.as_ref(), record.gt_mesh_objects, cfg.gt_points, seed);
    let points = match crate::datasets::gt_cache::get(dir, &key, cfg.gt_points) {
        Some(p) => p,
        None => {
            let p = sample_surface(&mesh, cfg.gt_points, &mut Rng::for_stream(cfg.seed, "gt-surface", &record.id));
            if let Err(e) = crate::datasets::gt_cache::put(dir, &key, &p) {
                eprintln!("warning: GT sample cache: {e}");
            }
            p
        }
    };
    Ok(GtSide { mesh, index: CloudIndex::build(points), hand })
}

/// Samples a valid GT mesh (stream `gt-surface` of `id`) and indexes the samples.
pub fn gt_samples(mesh: &TriMesh, id: &str, cfg: &EvalConfig) -> CloudIndex {
    let mut rng = Rng::for_stream(cfg.seed, "gt-surface", id);
    CloudIndex::build(sample_surface(mesh, cfg.gt_points, &mut rng))
}

/// The GT side of a valid mesh: the mesh and its indexed samples ([`gt_samples`]).
pub fn gt_side_of_mesh(mesh: TriMesh, id: &str, cfg: &EvalConfig) -> GtSide {
    let index = gt_samples(&mesh, id, cfg);
    GtSide { mesh, index, hand: None }
}

/// Resamples a placed (camera-frame, non-empty) cloud with replacement
/// (stream `pred-resample` of `id`) and measures it against the GT side.
pub fn distances_of_cloud(points: &[[f32; 3]], gt: &CloudIndex, id: &str, cfg: &EvalConfig) -> DistanceSummary {
    let mut rng = Rng::for_stream(cfg.seed, "pred-resample", id);
    let counts = resample_counts(points.len(), cfg.pred_points, &mut rng);
    let mut unique = Vec::new();
    let mut weights = Vec::new();
    for (p, &c) in points.iter().zip(&counts) {
        if c > 0 {
            unique.push(*p);
            weights.push(c);
        }
    }
    distances::compute(gt, unique, &weights)
}

/// Scores one predictor on one record against its GT side.
pub fn score_one(record: &Record, gt: &GtSide, job: &Job<'_>, cfg: &EvalConfig) -> SampleResult {
    score_one_with_input(record, record, gt, job, cfg)
}

/// [`score_one`] where the predictor receives `input` (a copy of `record`
/// with, say, a perturbed hand) while placement and scoring use the GT
/// `record`, as the official scorer places with the GT palm.
pub fn score_one_with_input(record: &Record, input: &Record, gt: &GtSide, job: &Job<'_>, cfg: &EvalConfig) -> SampleResult {
    let pred = match job.predictor.predict(input, &gt.mesh, cfg.seed) {
        Ok(p) => p,
        Err(f) => return SampleResult::failed(&record.id, f),
    };
    if let PredictedCloud::Mesh(m) = &pred {
        return score_mesh(record, m, gt, job, cfg);
    }
    let placed = match place(&pred, record, cfg.placement) {
        Ok(p) => p,
        Err(m) => return SampleResult::failed(&record.id, SampleFailure::new(Status::Invalid, m)),
    };
    if let Some(dir) = &job.clouds_dir {
        let pred = dir.join(format!("{}_pred.ply", record.id));
        let gt_path = dir.join(format!("{}_gt.ply", record.id));
        for (path, points) in [(pred, &placed.points[..]), (gt_path, gt.index.points())] {
            if let Err(e) = crate::formats::ply::write_points(&path, points, None) {
                eprintln!("warning: {e}");
            }
        }
        if let Err(e) = save_hand(record, &dir.join(format!("{}_hand.ply", record.id))) {
            eprintln!("warning: {e}");
        }
    }
    let n_source = placed.points.len();
    let d = distances_of_cloud(&placed.points, &gt.index, &record.id, cfg);
    let center_error_mm = placed.center.map(|c| norm(sub(c, translation_of(&record.obj_transform))) * 1000.0);
    let contact = match (&cfg.contact, &gt.hand) {
        (Some(o), Some(Ok(hand))) => Some(contact::score_cloud(&placed.points, hand, o)),
        (Some(_), Some(Err(failed))) => Some((**failed).clone()),
        _ => None,
    };
    SampleResult { id: record.id.clone(), status: Status::Ok, reason: String::new(), n_pred_points: Some(n_source), center_error_mm, distances: Some(d), contact, inputs: None }
}

/// Writes the record's GT hand for inspection (`run --save-clouds`, read
/// by `hortbench pictures`): its mesh file as a PLY mesh, else its vertices
/// as a PLY point cloud; nothing when the record has no hand.
fn save_hand(record: &Record, path: &std::path::Path) -> crate::Result<()> {
    if let Some(mesh_path) = record.hand_mesh.as_ref().filter(|p| p.is_file()) {
        return crate::formats::ply::write_mesh(path, &read_mesh(mesh_path)?);
    }
    if let Some(v) = &record.hand_verts {
        let pts: Vec<[f32; 3]> = v.iter().map(|p| [p[0] as f32, p[1] as f32, p[2] as f32]).collect();
        return crate::formats::ply::write_points(path, &pts, None);
    }
    Ok(())
}

/// Scores a mesh prediction: surface samples instead of draws with
/// replacement, the mesh itself as the contact object.
fn score_mesh(record: &Record, m: &PredictedMesh, gt: &GtSide, job: &Job<'_>, cfg: &EvalConfig) -> SampleResult {
    let invalid = |msg: String| SampleResult::failed(&record.id, SampleFailure::new(Status::Invalid, msg));
    if let Err(e) = m.object.validate() {
        return invalid(format!("object mesh: {e}"));
    }
    let points = sample_surface(&m.object, cfg.pred_points, &mut Rng::for_stream(cfg.seed, "pred-surface", &record.id));
    if let Some(dir) = &job.clouds_dir {
        let pred = dir.join(format!("{}_pred.ply", record.id));
        let gt_path = dir.join(format!("{}_gt.ply", record.id));
        for (path, pts) in [(pred, &points[..]), (gt_path, gt.index.points())] {
            if let Err(e) = crate::formats::ply::write_points(&path, pts, None) {
                eprintln!("warning: {e}");
            }
        }
        if let Err(e) = save_hand(record, &dir.join(format!("{}_hand.ply", record.id))) {
            eprintln!("warning: {e}");
        }
    }
    let n = points.len();
    // Route `points` tests the mesh's surface samples against the hand.
    let contact_points = cfg.contact.as_ref().filter(|o| o.route == contact::ContactRoute::Points).map(|_| points.clone());
    let d = distances::compute(&gt.index, points, &vec![1; n]);
    let contact = cfg.contact.as_ref().map(|o| {
        let route = if contact_points.is_some() { contact::ContactRoute::Points } else { contact::ContactRoute::Mesh };
        let own;
        let hand = match (o.hand, &m.hand, &gt.hand) {
            (contact::HandSource::Predicted, Some(h), _) => {
                own = contact::PreparedHand::new(h);
                match &own {
                    Ok(h) => h,
                    Err((s, msg)) => return ContactResult::failed(route, *s, format!("predicted hand: {msg}")),
                }
            }
            (_, _, Some(Ok(h))) => h,
            (_, _, Some(Err(failed))) => return ContactResult { route, ..(**failed).clone() },
            (_, _, None) => return ContactResult::failed(route, contact::ContactStatus::NoHandMesh, "no hand prepared"),
        };
        if let Some(p) = &contact_points {
            return contact::score_cloud(p, hand, o);
        }
        match crate::geometry::containment::Solid::new(&m.object, false) {
            Ok(object) => contact::score_meshes(hand, &object, route),
            Err(msg) => ContactResult::failed(route, contact::ContactStatus::UnreliableObject, format!("object mesh: {msg}")),
        }
    });
    SampleResult { id: record.id.clone(), status: Status::Ok, reason: String::new(), n_pred_points: Some(n), center_error_mm: None, distances: Some(d), contact, inputs: None }
}

/// Scores every job on every record of `dataset`. Returns, per job, one
/// result per record in record (id) order. `on_result(job_index, result,
/// computed)` is called (from worker threads) for every result, `computed`
/// false for a kept one reused, and `on_sample()` once per finished sample.
pub fn evaluate(
    dataset: &Dataset,
    cfg: &EvalConfig,
    jobs: &[Job<'_>],
    on_result: &(dyn Fn(usize, &SampleResult, bool) + Sync),
    on_sample: &(dyn Fn() + Sync),
) -> Vec<Vec<SampleResult>> {
    evaluate_with_inputs(dataset, cfg, jobs, &|_, _| Ok(None), on_result, on_sample)
}

/// What job `k`'s predictor receives for a record: `Ok(None)` the record
/// itself, `Ok(Some(r))` a replacement (see [`score_one_with_input`]),
/// `Err(f)` no prediction at all (the result is that failure). Must be a
/// pure function of its arguments, so that results do not depend on threads.
pub type InputFn<'a> = dyn Fn(usize, &Record) -> Result<Option<Record>, SampleFailure> + Sync + 'a;

/// [`evaluate`] with a per-job input record ([`InputFn`]); the GT side of each
/// record is still read and sampled once for all jobs.
pub fn evaluate_with_inputs(
    dataset: &Dataset,
    cfg: &EvalConfig,
    jobs: &[Job<'_>],
    input: &InputFn<'_>,
    on_result: &(dyn Fn(usize, &SampleResult, bool) + Sync),
    on_sample: &(dyn Fn() + Sync),
) -> Vec<Vec<SampleResult>> {
    let per_record: Vec<Vec<SampleResult>> = dataset
        .records
        .par_iter()
        .map(|record| {
            let inputs = RecordInputs::read(record, cfg);
            let digests: Vec<String> = jobs.iter().map(|j| inputs.input_digest(j.predictor, record)).collect();
            // A kept result counts only while its inputs are unchanged.
            let mut out: Vec<Option<SampleResult>> = jobs
                .iter()
                .zip(&digests)
                .map(|(j, d)| j.done.get(&record.id).filter(|r| r.inputs.as_deref() == Some(d.as_str())).cloned())
                .collect();
            for (k, r) in out.iter().enumerate() {
                if let Some(r) = r {
                    on_result(k, r, false);
                }
            }
            if out.iter().any(Option::is_none) {
                let gt = gt_side_of_bytes(record, cfg, &inputs.gt_bytes);
                for (k, job) in jobs.iter().enumerate() {
                    if out[k].is_some() {
                        continue;
                    }
                    let mut r = match (&gt, input(k, record)) {
                        (Err(f), _) => SampleResult::failed(&record.id, f.clone()),
                        (Ok(_), Err(f)) => SampleResult::failed(&record.id, f),
                        (Ok(gt), Ok(None)) => score_one(record, gt, job, cfg),
                        (Ok(gt), Ok(Some(inp))) => score_one_with_input(record, &inp, gt, job, cfg),
                    };
                    r.inputs = Some(digests[k].clone());
                    on_result(k, &r, true);
                    out[k] = Some(r);
                }
            }
            on_sample();
            out.into_iter().map(|r| r.expect("every job has a result")).collect()
        })
        .collect();
    (0..jobs.len()).map(|k| per_record.iter().map(|r| r[k].clone()).collect()).collect()
}
