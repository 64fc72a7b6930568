//! Each dataset's two input layouts (the raw release and the official HORT
//! preprocessed layout), written from the same synthetic truth by
//! tests/common/fixtures.rs, must give identical records: sample names,
//! annotation ids, frames (OpenCV camera, metres), palm, joints, object
//! transform, intrinsics, crop box and the GT object mesh in the camera frame.

mod common;

use common::fixtures;
use hortbench::datasets::catalog::DatasetName;
use hortbench::datasets::hands::ManoDir;
use hortbench::datasets::source::{LayoutKind, Source, open};
use hortbench::datasets::{Dataset, Record};
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn source(d: DatasetName, root: &Path, layout: LayoutKind) -> Source {
    Source {
        dataset: d,
        split: d.default_split().into(),
        root: root.to_path_buf(),
        layout,
        split_file: None,
        frame_list: None,
        mano: Arc::new(ManoDir::new(None)),
        obman_objects: None,
    }
}

fn close(a: &[f64], b: &[f64], tol: f64, what: &str, id: &str) {
    assert_eq!(a.len(), b.len(), "{id}: {what} lengths");
    let err = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(err <= tol, "{id}: {what} differs by {err:e} (tolerance {tol:e})");
}

fn camera_mesh(r: &Record) -> Vec<f64> {
    let mut m = r.read_gt_mesh().unwrap();
    if let Some(t) = &r.gt_mesh_to_camera {
        m = m.transformed(t);
    }
    m.vertices.into_iter().flatten().collect()
}

/// Records must match to float32 storage precision (the raw releases store f32).
fn same_records(a: &Dataset, b: &Dataset, tol: f64) {
    assert_eq!(a.records.len(), b.records.len());
    assert_eq!(a.split_hash, b.split_hash);
    for (x, y) in a.records.iter().zip(&b.records) {
        let id = &x.id;
        assert_eq!(x.id, y.id);
        assert_eq!(x.ann_id, y.ann_id);
        assert_eq!(x.hand_side, y.hand_side);
        close(&x.hand_palm, &y.hand_palm, tol, "palm", id);
        close(&x.obj_transform.concat(), &y.obj_transform.concat(), tol, "obj_transform", id);
        close(&x.hand_joints.clone().unwrap().concat(), &y.hand_joints.clone().unwrap().concat(), tol, "joints", id);
        match (x.intrinsics, y.intrinsics) {
            (Some(i), Some(j)) => close(&i, &j, 1e-9, "intrinsics", id),
            (i, j) => assert_eq!(i, j, "{id}: intrinsics"),
        }
        if let (Some(i), Some(j)) = (x.bbox, y.bbox) {
            close(&i, &j, 1e-3, "bbox (px)", id);
        }
        // Vertex order may differ (a reader indexes vertices by first use in
        // the faces, and MOW reverses the faces): compare as point sets.
        let (p, q) = (camera_mesh(x), camera_mesh(y));
        assert_eq!(p.len(), q.len(), "{id}: vertex counts");
        let far = |a: &[f64], b: &[f64]| {
            a.chunks(3).map(|u| b.chunks(3).map(|v| (0..3).map(|k| (u[k] - v[k]).powi(2)).sum::<f64>()).fold(f64::INFINITY, f64::min)).fold(0.0, f64::max).sqrt()
        };
        let d = far(&p, &q).max(far(&q, &p));
        assert!(d <= tol, "{id}: GT mesh vertices (camera frame) differ by {d:e} m (tolerance {tol:e})");
    }
}

fn dirs() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let t = tempfile::tempdir().unwrap();
    let (raw, off) = (t.path().join("raw"), t.path().join("official"));
    (t, raw, off)
}

#[test]
fn obman_raw_and_official_layouts_agree() {
    let (_t, raw, off) = dirs();
    fixtures::obman(&raw, &off);
    let a = open(&source(DatasetName::Obman, &raw, LayoutKind::Auto)).unwrap();
    let b = open(&source(DatasetName::Obman, &off, LayoutKind::Auto)).unwrap();
    assert_eq!(a.records.iter().map(|r| r.id.as_str()).collect::<Vec<_>>(), fixtures::OBMAN_IDS);
    same_records(&a, &b, 2e-6);
    // The raw route keeps the whole hand and the fixed ObMan camera.
    assert_eq!(a.records[0].hand_verts.as_ref().unwrap().len(), 778);
    assert_eq!(a.records[0].intrinsics, Some([480.0, 480.0, 128.0, 128.0]));
}

/// Regression (issue 18, mismatch 3): ObMan's official loader hard-codes
/// fx = fy = 480, cx = cy = 128 (its annotations carry no intrinsics);
/// hortbench's official layout used to leave them unset, so `run --model
/// hort` marked every ObMan sample invalid. Fields that disagree are an error.
#[test]
fn obman_official_layout_has_the_fixed_camera() {
    let (_t, raw, off) = dirs();
    fixtures::obman(&raw, &off);
    let ann = off.join("data/obman_test.json");
    assert!(!std::fs::read_to_string(&ann).unwrap().contains("\"fx\""), "the fixture, like the official file, has no intrinsics");
    let b = open(&source(DatasetName::Obman, &off, LayoutKind::Official)).unwrap();
    for r in &b.records {
        assert_eq!(r.intrinsics, Some([480.0, 480.0, 128.0, 128.0]), "{}", r.id);
    }
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&ann).unwrap()).unwrap();
    for (k, x) in [("fx", 500.0), ("fy", 480.0), ("cx", 128.0), ("cy", 128.0)] {
        v["annotations"][1][k] = serde_json::json!(x);
    }
    std::fs::write(&ann, v.to_string()).unwrap();
    let err = open(&source(DatasetName::Obman, &off, LayoutKind::Official)).unwrap_err().to_string();
    assert!(err.contains("obman_test.json") && err.contains("00000007") && err.contains("fx") && err.contains("480"), "{err}");
}

/// Regression (issue 18, mismatch 4): a ShapeNet OBJ with two `o` objects.
/// ObMan's toolkit keeps the first (`fast_load_obj(f)[0]`), and so does the
/// raw loader by default; hortbench used to take the whole file. The
/// official layout's `mesh_obj` is taken to be that first object
/// (UNCONFIRMED); `--obman-objects all` keeps the whole file.
#[test]
fn obman_raw_keeps_the_first_object_of_a_shapenet_model() {
    let (_t, raw, off) = dirs();
    fixtures::obman(&raw, &off);
    let model = raw.join("ShapeNetCore.v2/02876657").join(fixtures::OBMAN_MODEL_IDS[0]).join("models/model_normalized.obj");
    let text = std::fs::read_to_string(&model).unwrap();
    let n = text.lines().filter(|l| l.starts_with("v ")).count();
    // A second object: a 1 m² triangle 3 m away, never read by ObMan's loader.
    std::fs::write(&model, format!("o part_0\n{text}o part_1\nv 3 3 3\nv 4.5 3 3\nv 3 4.33 3\nf {} {} {}\n", n + 1, n + 2, n + 3)).unwrap();
    let cfg = hortbench::eval::EvalConfig { gt_points: 500, ..Default::default() };
    let gt = |r: &Record| match hortbench::eval::gt_side(r, &cfg) {
        Ok(g) => g.mesh,
        Err(e) => panic!("{}: {}", r.id, e.reason),
    };
    let a = open(&source(DatasetName::Obman, &raw, LayoutKind::Raw)).unwrap();
    let b = open(&source(DatasetName::Obman, &off, LayoutKind::Official)).unwrap();
    let (ma, mb) = (gt(&a.records[0]), gt(&b.records[0]));
    assert_eq!(ma.faces.len(), mb.faces.len(), "the raw GT has the first object's faces only");
    assert!((ma.surface_area() - mb.surface_area()).abs() < 1e-4 * mb.surface_area());
    same_records(&a, &b, 2e-6);
    // --obman-objects all: the whole file.
    let mut s = source(DatasetName::Obman, &raw, LayoutKind::Raw);
    s.obman_objects = Some(hortbench::datasets::MeshObjects::All);
    let whole = gt(&open(&s).unwrap().records[0]);
    assert_eq!(whole.faces.len(), mb.faces.len() + 1);
    // The flag means nothing for another layout or dataset: an error, not ignored.
    for (d, root, l) in [(DatasetName::Obman, &off, LayoutKind::Official), (DatasetName::Ho3d, &raw, LayoutKind::Raw)] {
        let mut s = source(d, root, l);
        s.obman_objects = Some(hortbench::datasets::MeshObjects::First);
        let err = open(&s).unwrap_err().to_string();
        assert!(err.contains("--obman-objects first applies to the raw ObMan release only"), "{err}");
    }
}

#[test]
fn ho3d_raw_and_official_layouts_agree() {
    let (_t, raw, off) = dirs();
    fixtures::ho3d(&raw, &off);
    let mut s = source(DatasetName::Ho3d, &raw, LayoutKind::Raw);
    s.frame_list = Some(raw.join("test_s1.json"));
    let a = open(&s).unwrap();
    let b = open(&source(DatasetName::Ho3d, &off, LayoutKind::Auto)).unwrap();
    assert_eq!(a.records.iter().map(|r| r.id.as_str()).collect::<Vec<_>>(), ["evaluation-MC1-0005", "evaluation-SM2-0003"]);
    same_records(&a, &b, 2e-6);
    // Without the frame list every evaluation.txt frame is a sample.
    let all = open(&source(DatasetName::Ho3d, &raw, LayoutKind::Raw)).unwrap();
    assert_eq!(all.records.len(), 3);
}

#[test]
fn a_wrong_root_describes_both_layouts() {
    let t = tempfile::tempdir().unwrap();
    let err = open(&source(DatasetName::Ho3d, t.path(), LayoutKind::Auto)).unwrap_err().to_string();
    for want in ["official HORT layout", "ho3dv3_test_s1.json", "raw release", "evaluation.txt", "missing:"] {
        assert!(err.contains(want), "{want:?} not in: {err}");
    }
}

#[test]
fn unreadable_sample_files_are_per_sample_statuses() {
    let (t, raw, off) = dirs();
    fixtures::obman(&raw, &off);
    // A truncated pickle: the sample stays, marked with the file and byte offset.
    std::fs::write(raw.join("test/meta/00000007.pkl"), b"\x80\x03}q\x00(X").unwrap();
    let ds = open(&source(DatasetName::Obman, &raw, LayoutKind::Raw)).unwrap();
    assert_eq!(ds.records.len(), 2);
    let why = ds.records[1].unavailable.as_deref().unwrap();
    assert!(why.contains("00000007.pkl") && why.contains("byte"), "{why}");
    // A missing meta file of a listed id: the same, and the run counts it.
    std::fs::remove_file(raw.join("test/meta/00000007.pkl")).unwrap();
    let split = t.path().join("split.json");
    std::fs::write(&split, r#"["00000003", "00000007"]"#).unwrap();
    let out = t.path().join("out");
    let o = common::hortbench(&[
        "run", "--dataset", "obman", "--root", raw.to_str().unwrap(), "--split-file", split.to_str().unwrap(),
        "--predictor", "gt", "--gt-points", "2000", "--pred-points", "2000", "--out", out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(3), "a failed sample fails the run: {}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("obman-test/gt/per_sample.csv")).unwrap();
    assert!(csv.lines().any(|l| l.starts_with("00000007") && l.contains("invalid") && l.contains("00000007.pkl")), "{csv}");
    assert!(csv.lines().any(|l| l.starts_with("00000003") && l.contains(",ok,")), "{csv}");
}

#[test]
fn mow_raw_and_official_layouts_agree() {
    let (t, raw, off) = dirs();
    let mano = t.path().join("mano");
    fixtures::mow(&raw, &off, &mano);
    let text = std::fs::read_to_string(raw.join("poses.json")).unwrap();
    assert!(text.contains(", \n"), "Python-2 separators leave a space after commas");
    let mut s = source(DatasetName::Mow, &raw, LayoutKind::Auto);
    s.mano = Arc::new(ManoDir::new(Some(mano)));
    let a = open(&s).unwrap();
    let b = open(&source(DatasetName::Mow, &off, LayoutKind::Auto)).unwrap();
    // Sorted by sample name (the image id).
    assert_eq!(a.records.iter().map(|r| r.id.as_str()).collect::<Vec<_>>(), [fixtures::MOW_IDS[1], fixtures::MOW_IDS[0]]);
    same_records(&a, &b, 1e-9);
    // Without --mano-dir the raw hands are an error that says what to pass.
    let err = open(&source(DatasetName::Mow, &raw, LayoutKind::Raw)).unwrap_err().to_string();
    assert!(err.contains("--mano-dir"), "{err}");
}

#[test]
fn dexycb_raw_and_official_layouts_agree() {
    let (t, raw, off) = dirs();
    let mano = t.path().join("mano");
    let kept = fixtures::dexycb(&raw, &off, &mano);
    assert_eq!(kept.len(), 4);
    let mut s = source(DatasetName::Dexycb, &raw, LayoutKind::Auto);
    s.mano = Arc::new(ManoDir::new(Some(mano.clone())));
    // The s0 test rule (right hand, frame % 5, joints inside, 5 mm contact) keeps exactly the fixture's kept frames.
    let a = open(&s).unwrap();
    let ids: Vec<&str> = a.records.iter().map(|r| r.ann_id.as_str()).collect();
    let mut sorted = ids.clone();
    sorted.sort();
    assert_eq!(sorted, kept.iter().map(String::as_str).collect::<Vec<_>>());
    let b = open(&source(DatasetName::Dexycb, &off, LayoutKind::Auto)).unwrap();
    same_records(&a, &b, 1e-9);
    // The same ids through an official split file.
    s.split_file = Some(off.join("splits/test_s0_5k.json"));
    let c = open(&s).unwrap();
    same_records(&c, &b, 1e-9);
}

/// Regression (issue 18, mismatch 1): a MOW model with a `v` line that no
/// face uses. The official preprocessing normalises over trimesh's vertex
/// list, which leaves it out; hortbench used to normalise over every `v`
/// line (object 4× too small, box off by 24 px on the real case).
#[test]
fn mow_raw_leaves_out_a_v_line_no_face_uses() {
    let (t, raw, off) = dirs();
    let mano = t.path().join("mano");
    fixtures::mow_with(&raw, &off, &mano, fixtures::MowModel::UnusedVertex);
    let mut s = source(DatasetName::Mow, &raw, LayoutKind::Raw);
    s.mano = Arc::new(ManoDir::new(Some(mano)));
    let b = open(&source(DatasetName::Mow, &off, LayoutKind::Auto)).unwrap();
    same_records(&open(&s).unwrap(), &b, 1e-9);
}

/// Regression (issue 18, mismatch 2): a MOW model with UV seams (a `v` used
/// with two `vt`). trimesh lists such a vertex once per distinct v/vt/vn
/// corner, and the official centring averages over that list; hortbench
/// used to average over the `v` lines (centre off by up to 9.8e-3).
#[test]
fn mow_raw_centres_over_trimesh_corners_at_uv_seams() {
    let (t, raw, off) = dirs();
    let mano = t.path().join("mano");
    fixtures::mow_with(&raw, &off, &mano, fixtures::MowModel::UvSeams);
    let text = std::fs::read_to_string(raw.join("models").join(format!("{}.obj", fixtures::MOW_IDS[0]))).unwrap();
    assert!(text.contains("0 vertices normals") && !text.ends_with('\n'), "the MeshLab quirks are in the fixture");
    let mut s = source(DatasetName::Mow, &raw, LayoutKind::Raw);
    s.mano = Arc::new(ManoDir::new(Some(mano)));
    let b = open(&source(DatasetName::Mow, &off, LayoutKind::Auto)).unwrap();
    same_records(&open(&s).unwrap(), &b, 1e-9);
}

/// Regression (issue 18, mismatch 5): a DexYCB s0 frame whose closest object
/// vertex is 3e-8 m over 5 mm when measured as the official code does
/// (float32 MANO vertices against float64 posed model vertices) is dropped;
/// hortbench used to round the object vertices to float32 too and keep it.
#[test]
fn dexycb_s0_drops_a_frame_just_over_5_mm() {
    let (t, raw, off) = dirs();
    let mano = t.path().join("mano");
    let kept = fixtures::dexycb(&raw, &off, &mano);
    let (c, f) = fixtures::DEX_JUST_OVER;
    let id = format!("{:08}", c * 6 + f);
    assert!(!kept.contains(&id));
    let mut s = source(DatasetName::Dexycb, &raw, LayoutKind::Raw);
    s.mano = Arc::new(ManoDir::new(Some(mano)));
    let a = open(&s).unwrap();
    assert!(a.records.iter().all(|r| r.ann_id != id), "frame {id} (3e-8 m over 5 mm) was kept");
    assert_eq!(a.records.len(), kept.len());
    // Named by a split file, the frame loads (no rule is applied then).
    let split = t.path().join("one.json");
    std::fs::write(&split, format!("[\"{id}\"]")).unwrap();
    s.split_file = Some(split);
    assert_eq!(open(&s).unwrap().records[0].ann_id, id);
}
