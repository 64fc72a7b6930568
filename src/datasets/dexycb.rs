//! DexYCB from its release files, derived into the same records as the
//! official preprocessing (`cocoify_dexycb.py` for s0, `cocoify_dexycb_s1.py`
//! for s1); see `../shared/spec/datasets.md` §3 and `splits/dexycb_*.toml`.
//!
//! - Enumeration (DexYCB toolkit): subjects of the split in toolkit order →
//!   their sequence folders sorted, filtered by the split's sequence rule →
//!   the 8 cameras in serial order → every frame of `meta.yml`'s
//!   `num_frames`. Annotation id = position in that enumeration (8-digit).
//! - Sample name = `<subject number>_<sequence>_<serial>_<frame>`, as HORT's `file_name`.
//! - Per frame, `labels_<frame:06d>.npz` (camera frame, OpenCV, metres):
//!   `pose_y[grasp]` = [R | t] of the grasped object, `pose_m` = MANO
//!   (3 global + 45 PCA coefficients relative to the mean pose + trans),
//!   `joint_3d`, `joint_2d`. Betas from `calibration/mano_<calib>/mano.yml`.
//! - GT object: `models/<ycb name>/textured_simple.obj` posed by [R | t].
//! - Hand: MANO (`--mano-dir`), left or right as `meta.yml` says (the left
//!   model's shapedirs are used as stored, as the toolkit does).
//! - Crop box: 2D joints and the 8 projected corners of the model's bounds.
//! - The rule-derived s0 test split keeps right hands, frame % 5 == 0, all
//!   2D joints strictly inside the 640×480 image and an object vertex within
//!   5 mm of a hand vertex (gSDF's 5,928 ids; HORT's 5,787 need --split-file).

use super::crop::{crop_box, project};
use super::hands::{HandPose, ManoDir, pose_hand};
use super::record::{Dataset, HandSide, Record};
use super::split::{split_hash, validate_id};
use crate::formats::array::NdArray;
use crate::formats::yml;
use crate::geometry::nearest::CloudIndex;
use crate::geometry::vecmath::{Mat4, Vec3, transform_point};
use crate::{Error, Result};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The release paths this loader needs under the root.
pub const RAW_FILES: &[&str] = &["calibration", "models", "20200709-subject-01"];

/// The 10 subjects in toolkit order.
pub const SUBJECTS: [&str; 10] = [
    "20200709-subject-01",
    "20200813-subject-02",
    "20200820-subject-03",
    "20200903-subject-04",
    "20200908-subject-05",
    "20200918-subject-06",
    "20200928-subject-07",
    "20201002-subject-08",
    "20201015-subject-09",
    "20201022-subject-10",
];

/// The 8 camera serials in toolkit order.
pub const SERIALS: [&str; 8] =
    ["836212060125", "839512060362", "840412060917", "841412060263", "932122060857", "932122060861", "932122061900", "932122062010"];

/// Image size of every camera.
pub const IMAGE_SIZE: (f64, f64) = (640.0, 480.0);

/// Which frames a split enumerates and which it keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Setup {
    /// s0 test: subjects 3–10, sequences i % 5 == 4; right hands; contact ≤ 5 mm.
    S0Test,
    /// s1 test: subjects 8–9, all sequences; both hands; mask contact.
    S1Test,
}

impl Setup {
    /// The setup of a split name.
    pub fn of_split(split: &str) -> Result<Setup> {
        match split {
            "s0-test" | "s0-test-gsdf" => Ok(Setup::S0Test),
            "s1-test" => Ok(Setup::S1Test),
            other => Err(Error::Config(format!("dexycb: no raw-layout rule for split `{other}`"))),
        }
    }

    fn subjects(&self) -> std::ops::Range<usize> {
        match self {
            Setup::S0Test => 2..10,
            Setup::S1Test => 7..9,
        }
    }

    fn keeps_sequence(&self, i: usize) -> bool {
        match self {
            Setup::S0Test => i % 5 == 4,
            Setup::S1Test => true,
        }
    }
}

/// One enumerated frame.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Position in the enumeration (the annotation id).
    pub index: usize,
    /// Subject folder.
    pub subject: usize,
    /// Sequence folder name (`YYYYMMDD_HHMMSS`).
    pub sequence: String,
    /// Camera serial.
    pub serial: &'static str,
    /// Frame number.
    pub frame: usize,
}

impl Frame {
    /// HORT's sample name.
    pub fn name(&self) -> String {
        format!("{}_{}_{}_{}", self.subject + 1, self.sequence, self.serial, self.frame)
    }
}

struct SeqMeta {
    num_frames: usize,
    ycb_ids: Vec<u64>,
    grasp: usize,
    side: HandSide,
    mano_calib: String,
}

fn read_meta(path: &Path) -> Result<SeqMeta> {
    let v = yml::load(path)?;
    let int = |k: &str| v.get(k).and_then(Value::as_u64).ok_or_else(|| Error::field(path, k, "missing or not a non-negative integer"));
    let list = |k: &str| v.get(k).and_then(Value::as_array).ok_or_else(|| Error::field(path, k, "missing or not a list"));
    let ycb_ids = list("ycb_ids")?.iter().map(|x| x.as_u64().ok_or_else(|| Error::field(path, "ycb_ids", "expected integers"))).collect::<Result<Vec<_>>>()?;
    let grasp = int("ycb_grasp_ind")? as usize;
    if grasp >= ycb_ids.len() {
        return Err(Error::field(path, "ycb_grasp_ind", format!("{grasp} is out of range for {} objects", ycb_ids.len())));
    }
    let side = match list("mano_sides")?.first().and_then(Value::as_str) {
        Some("right") => HandSide::Right,
        Some("left") => HandSide::Left,
        _ => return Err(Error::field(path, "mano_sides", "expected ['right'] or ['left']")),
    };
    let mano_calib = list("mano_calib")?.first().and_then(yml::as_text).ok_or_else(|| Error::field(path, "mano_calib", "expected a list of names"))?;
    Ok(SeqMeta { num_frames: int("num_frames")? as usize, ycb_ids, grasp, side, mano_calib })
}

/// Enumerates the frames of a setup (toolkit order) with their sequence metadata.
fn enumerate(root: &Path, setup: Setup) -> Result<Vec<(Frame, std::rc::Rc<SeqMeta>)>> {
    let mut out = Vec::new();
    for s in setup.subjects() {
        let dir = root.join(SUBJECTS[s]);
        let mut seqs: Vec<String> = std::fs::read_dir(&dir)
            .map_err(|e| Error::io(&dir, e))?
            .filter_map(|e| e.ok())
            .filter(|e| e.path().is_dir())
            .filter_map(|e| e.file_name().to_str().map(String::from))
            .collect();
        seqs.sort();
        for (i, seq) in seqs.iter().enumerate() {
            if !setup.keeps_sequence(i) {
                continue;
            }
            let meta = std::rc::Rc::new(read_meta(&dir.join(seq).join("meta.yml"))?);
            for serial in SERIALS {
                for frame in 0..meta.num_frames {
                    let index = out.len();
                    out.push((Frame { index, subject: s, sequence: seq.clone(), serial, frame }, meta.clone()));
                }
            }
        }
    }
    Ok(out)
}

fn array<'a>(arrays: &'a [(String, NdArray)], file: &Path, name: &str) -> Result<&'a NdArray> {
    arrays.iter().find(|(n, _)| n == name).map(|(_, a)| a).ok_or_else(|| Error::field(file, name, "missing array"))
}

fn shaped(a: &NdArray, file: &Path, name: &str, shape: &[usize]) -> Result<Vec<f64>> {
    if a.shape != shape {
        return Err(Error::field(file, name, format!("expected shape {shape:?}, found {:?}", a.shape)));
    }
    Ok(a.to_f64())
}

struct Calib {
    intrinsics: BTreeMap<&'static str, [f64; 4]>,
    betas: BTreeMap<String, [f64; 10]>,
    models: BTreeMap<u64, (PathBuf, [Vec3; 8], Vec<Vec3>)>,
}

impl Calib {
    fn intrinsics(&mut self, root: &Path, serial: &'static str) -> Result<[f64; 4]> {
        if let Some(k) = self.intrinsics.get(serial) {
            return Ok(*k);
        }
        let p = root.join("calibration/intrinsics").join(format!("{serial}_640x480.yml"));
        let v = yml::load(&p)?;
        let c = v.get("color").ok_or_else(|| Error::field(&p, "color", "missing"))?;
        let n = |k: &str| c.get(k).and_then(Value::as_f64).ok_or_else(|| Error::field(&p, format!("color.{k}"), "missing or not a number"));
        let k = [n("fx")?, n("fy")?, n("ppx")?, n("ppy")?];
        self.intrinsics.insert(serial, k);
        Ok(k)
    }

    fn betas(&mut self, root: &Path, calib: &str) -> Result<[f64; 10]> {
        if let Some(b) = self.betas.get(calib) {
            return Ok(*b);
        }
        validate_id(calib).map_err(|m| Error::Config(format!("mano_calib: {m}")))?;
        let p = root.join("calibration").join(format!("mano_{calib}")).join("mano.yml");
        let v = yml::load(&p)?;
        let list = v.get("betas").and_then(Value::as_array).ok_or_else(|| Error::field(&p, "betas", "missing or not a list"))?;
        if list.len() != 10 {
            return Err(Error::field(&p, "betas", format!("expected 10 numbers, found {}", list.len())));
        }
        let mut b = [0.0; 10];
        for (i, x) in list.iter().enumerate() {
            b[i] = x.as_f64().ok_or_else(|| Error::field(&p, format!("betas[{i}]"), "expected a number"))?;
        }
        self.betas.insert(calib.to_string(), b);
        Ok(b)
    }

    /// The model path, the 8 corners of its bounds (trimesh order) and its
    /// vertices: `cocoify_dexycb.py`'s `trimesh.load(obj_file, process=False)`
    /// vertex list (every distinct v/vt/vn corner, no unused `v` line), which
    /// its corners and its 5 mm rule use.
    fn model(&mut self, root: &Path, ycb_id: u64) -> Result<&(PathBuf, [Vec3; 8], Vec<Vec3>)> {
        if !self.models.contains_key(&ycb_id) {
            let name = super::ycb::name_of_id(ycb_id).ok_or_else(|| Error::Config(format!("YCB id {ycb_id} is not in 1..21")))?;
            let p = root.join("models").join(name).join(super::ycb::MODEL_FILE);
            let mesh = crate::formats::obj_official::read_trimesh(&p)?;
            let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for v in &mesh.vertices {
                for k in 0..3 {
                    lo[k] = lo[k].min(v[k]);
                    hi[k] = hi[k].max(v[k]);
                }
            }
            // trimesh.bounds.corners order.
            let c = [
                [lo[0], lo[1], lo[2]],
                [hi[0], lo[1], lo[2]],
                [hi[0], hi[1], lo[2]],
                [lo[0], hi[1], lo[2]],
                [lo[0], lo[1], hi[2]],
                [hi[0], lo[1], hi[2]],
                [hi[0], hi[1], hi[2]],
                [lo[0], hi[1], hi[2]],
            ];
            self.models.insert(ycb_id, (p, c, mesh.vertices));
        }
        Ok(&self.models[&ycb_id])
    }
}

/// What one frame's labels give, before filtering.
struct Labels {
    /// `seg` (480 × 640): 0 background, 1–21 YCB id, 255 hand.
    seg: Option<NdArray>,
    obj_transform: Mat4,
    pose_m: Vec<f64>,
    joints: Vec<Vec3>,
    joints_2d: Vec<[f64; 2]>,
}

fn read_labels(file: &Path, grasp: usize, n_obj: usize) -> Result<Labels> {
    let arrays = crate::formats::npz::read(file)?;
    let pose_y = shaped(array(&arrays, file, "pose_y")?, file, "pose_y", &[n_obj, 3, 4])?;
    let p = &pose_y[grasp * 12..grasp * 12 + 12];
    let obj_transform = [[p[0], p[1], p[2], p[3]], [p[4], p[5], p[6], p[7]], [p[8], p[9], p[10], p[11]], [0.0, 0.0, 0.0, 1.0]];
    let pose_m = shaped(array(&arrays, file, "pose_m")?, file, "pose_m", &[1, 51])?;
    let j3 = shaped(array(&arrays, file, "joint_3d")?, file, "joint_3d", &[1, 21, 3])?;
    let j2 = shaped(array(&arrays, file, "joint_2d")?, file, "joint_2d", &[1, 21, 2])?;
    let seg = arrays.iter().find(|(n, _)| n == "seg").map(|(_, a)| a.clone());
    Ok(Labels {
        seg,
        obj_transform,
        pose_m,
        joints: j3.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        joints_2d: j2.chunks_exact(2).map(|c| [c[0], c[1]]).collect(),
    })
}

/// The s1 rule's mask test: the hand mask (label 255) and the object mask
/// (label `obj_id`), each dilated once with a 3×3 cross, overlap. Two cross
/// dilations meet exactly when a hand pixel and an object pixel are at most
/// 2 apart in L1 distance.
pub fn masks_touch(seg: &NdArray, obj_id: u64) -> bool {
    let (Some(&h), Some(&w)) = (seg.shape.first(), seg.shape.get(1)) else {
        return false;
    };
    let labels: Vec<i64> = match seg.to_i64() {
        Some(v) if seg.shape.len() == 2 => v,
        _ => return false,
    };
    let dilate = |want: i64| {
        let mut out = vec![false; h * w];
        for y in 0..h {
            for x in 0..w {
                if labels[y * w + x] == want {
                    out[y * w + x] = true;
                    if x > 0 { out[y * w + x - 1] = true; }
                    if x + 1 < w { out[y * w + x + 1] = true; }
                    if y > 0 { out[(y - 1) * w + x] = true; }
                    if y + 1 < h { out[(y + 1) * w + x] = true; }
                }
            }
        }
        out
    };
    let (hand, obj) = (dilate(255), dilate(obj_id as i64));
    hand.iter().zip(&obj).any(|(a, b)| *a && *b)
}

/// Whether every 2D joint lies strictly inside the image (the official
/// `<= 0` / `>= size` test, which also drops the all −1 "no hand" frames).
pub fn joints_inside(j2: &[[f64; 2]]) -> bool {
    j2.iter().all(|p| p[0] > 0.0 && p[0] < IMAGE_SIZE.0 && p[1] > 0.0 && p[1] < IMAGE_SIZE.1)
}

/// The s0 test rule's contact distance: the smallest distance from a posed
/// object vertex to a hand vertex, in metres, as `cocoify_dexycb.py`
/// computes it: `KDTree(hand_verts).query(obj_verts)`, where `hand_verts` are
/// the MANO layer's float32 output (so rounded to f32 here) and `obj_verts`
/// the float64 product of the model vertices with pose_y's R, t; the
/// distance itself in float64. (Rounding the object vertices to f32 as well
/// moves a distance by up to ~1e-7 m, enough to keep a frame at 5.00003 mm.)
pub fn contact_distance(hand_verts: &[Vec3], obj_verts: &[Vec3]) -> f64 {
    let hand: Vec<Vec3> = hand_verts.iter().map(|v| v.map(|x| x as f32 as f64)).collect();
    // Candidates from an f32 index; then the exact f64 minimum over every
    // object vertex whose f32 distance is within a margin of the f32 minimum
    // (f32 rounding of a query moves its distance by far less than 1 µm).
    let idx = CloudIndex::build(hand.iter().map(|v| v.map(|x| x as f32)).collect());
    let q: Vec<[f32; 3]> = obj_verts.iter().map(|v| v.map(|x| x as f32)).collect();
    let approx: Vec<f64> = idx.nearest_sq(&q).into_iter().map(f64::sqrt).collect();
    let floor = approx.iter().copied().fold(f64::INFINITY, f64::min);
    let exact = |o: &Vec3| hand.iter().map(|h| ((o[0] - h[0]).powi(2) + (o[1] - h[1]).powi(2) + (o[2] - h[2]).powi(2)).sqrt()).fold(f64::INFINITY, f64::min);
    obj_verts.iter().zip(&approx).filter(|(_, d)| **d <= floor + 1e-6).map(|(o, _)| exact(o)).fold(f64::INFINITY, f64::min)
}

/// The s0 test rule: an object vertex within 5 mm of a hand vertex
/// (`obj2hand_distances.min() > 0.005` drops the frame).
pub fn within_contact(hand_verts: &[Vec3], obj_verts: &[Vec3]) -> bool {
    contact_distance(hand_verts, obj_verts) <= 0.005
}

/// Loads a DexYCB split from the raw release at `root`: the ids of
/// `ids` (an official split file), else the split's rule.
pub fn load_raw(root: &Path, split: &str, ids: Option<Vec<String>>, mano: &ManoDir, split_file: PathBuf) -> Result<Dataset> {
    let setup = Setup::of_split(split)?;
    let frames = enumerate(root, setup)?;
    let mut calib = Calib { intrinsics: BTreeMap::new(), betas: BTreeMap::new(), models: BTreeMap::new() };
    let wanted: Option<BTreeSet<usize>> = match &ids {
        Some(list) => Some(
            list.iter()
                .map(|id| {
                    let i: usize = id.parse().map_err(|_| Error::format(&split_file, format!("DexYCB ids are enumeration positions; `{id}` is not a number")))?;
                    if i >= frames.len() {
                        return Err(Error::format(&split_file, format!("id {id}: the {split} enumeration has only {} frames", frames.len())));
                    }
                    Ok(i)
                })
                .collect::<Result<_>>()?,
        ),
        None => None,
    };
    let mut records = Vec::new();
    for (f, meta) in &frames {
        if let Some(w) = &wanted {
            if !w.contains(&f.index) {
                continue;
            }
        } else if f.frame % 5 != 0 || (setup == Setup::S0Test && meta.side != HandSide::Right) {
            continue;
        }
        let labels_path = root.join(SUBJECTS[f.subject]).join(&f.sequence).join(f.serial).join(format!("labels_{:06}.npz", f.frame));
        let labels = match read_labels(&labels_path, meta.grasp, meta.ycb_ids.len()) {
            Ok(l) => l,
            Err(e) => {
                // Kept (and reported) whether or not the rule would have kept it.
                records.push(Record::unavailable(&f.name(), &format!("{:08}", f.index), e.to_string()));
                continue;
            }
        };
        if wanted.is_none() && !joints_inside(&labels.joints_2d) {
            continue;
        }
        let ann_id = format!("{:08}", f.index);
        // A missing calibration or model file: this sample's status, not the run's end.
        macro_rules! or_skip {
            ($e:expr) => {
                match $e {
                    Ok(v) => v,
                    Err(e @ Error::Config(_)) => return Err(e),
                    Err(e) => {
                        records.push(Record::unavailable(&f.name(), &ann_id, e.to_string()));
                        continue;
                    }
                }
            };
        }
        let intrinsics = or_skip!(calib.intrinsics(root, f.serial));
        let betas = or_skip!(calib.betas(root, &meta.mano_calib));
        let pose = HandPose {
            side: meta.side,
            pose: labels.pose_m[..48].to_vec(),
            betas,
            trans: [labels.pose_m[48], labels.pose_m[49], labels.pose_m[50]],
            use_pca: true,
            flat_hand_mean: false,
            center_idx: None,
        };
        let hand = pose_hand(mano, &pose, "DexYCB's raw hands (labels pose_m)")?;
        let (model, corners, verts) = or_skip!(calib.model(root, meta.ycb_ids[meta.grasp]).cloned());
        let posed: Vec<Vec3> = verts.iter().map(|&v| transform_point(&labels.obj_transform, v)).collect();
        if wanted.is_none() && setup == Setup::S1Test {
            // s1 test filter: hand and grasped-object masks touch after one cross dilation each.
            let seg = or_skip!(labels.seg.as_ref().ok_or_else(|| Error::field(&labels_path, "seg", "missing array")));
            if !masks_touch(seg, meta.ycb_ids[meta.grasp]) {
                continue;
            }
        }
        if wanted.is_none() && setup == Setup::S0Test && !within_contact(&hand.verts, &posed) {
            continue;
        }
        let corners_cam: Vec<Vec3> = corners.iter().map(|&c| transform_point(&labels.obj_transform, c)).collect();
        let mut pts = labels.joints_2d.clone();
        pts.extend(project(&corners_cam, intrinsics));
        let name = f.name();
        validate_id(&name).map_err(|m| Error::Config(format!("dexycb sample name: {m}")))?;
        records.push(Record {
            id: name,
            ann_id,
            gt_mesh: model,
            gt_mesh_objects: crate::datasets::MeshObjects::All,
            gt_mesh_to_camera: Some(labels.obj_transform),
            obj_name: super::ycb::name_of_id(meta.ycb_ids[meta.grasp]).map(String::from),
            obj_transform: labels.obj_transform,
            hand_palm: hand.palm(),
            hand_joints: Some(labels.joints),
            hand_mesh: None,
            hand_verts: Some(hand.verts),
            unavailable: None,
            hand_mano: Some(pose),
            hand_side: meta.side,
            intrinsics: Some(intrinsics),
            bbox: Some(crop_box(&pts)),
        });
    }
    if let Some(w) = wanted.as_ref().filter(|w| records.len() != w.len()) {
        return Err(Error::format(&split_file, format!("{} of its {} ids were not found", w.len() - records.len(), w.len())));
    }
    records.sort_by(|a, b| a.id.cmp(&b.id));
    let ann: Vec<String> = records.iter().map(|r| r.ann_id.clone()).collect();
    Ok(Dataset {
        name: "dexycb".into(),
        split: split.into(),
        root: root.to_path_buf(),
        annotation_file: root.join("calibration"),
        split_hash: split_hash(&ann),
        split_file,
        records,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::array::ArrayData;

    fn seg(pixels: &[((usize, usize), u8)]) -> NdArray {
        let mut v = vec![0u8; 20 * 30];
        for &((y, x), l) in pixels {
            v[y * 30 + x] = l;
        }
        NdArray::new(vec![20, 30], ArrayData::U8(v)).unwrap()
    }

    #[test]
    fn masks_touch_within_two_pixels_l1() {
        assert!(masks_touch(&seg(&[((10, 10), 255), ((10, 12), 5)]), 5));
        assert!(masks_touch(&seg(&[((10, 10), 255), ((11, 11), 5)]), 5));
        assert!(!masks_touch(&seg(&[((10, 10), 255), ((10, 13), 5)]), 5));
        assert!(!masks_touch(&seg(&[((10, 10), 255), ((11, 12), 5)]), 5), "L1 distance 3");
        assert!(!masks_touch(&seg(&[((10, 10), 255), ((10, 11), 6)]), 5), "another object's mask");
        assert!(masks_touch(&seg(&[((0, 0), 255), ((0, 1), 5)]), 5), "image border");
    }
}
