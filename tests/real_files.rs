//! Genuine files of the datasets' and methods' authors in
//! `../shared/datasets/real/` (sources and quirks in its SOURCES.md): the
//! eight YCB-Video `textured_simple.obj` models, one DexYCB frame's
//! `labels.npz` with its camera's intrinsics yml, the HORT / gSDF / AlignSDF
//! split files, ObMan's ShapeNet selection, HORT's demo images. Each
//! `real_*` test skips, saying so, when the files are absent. Every quirk
//! they show is also a self-contained fixture here (`fixture_*`, written
//! from the format facts by tests/common/fixtures.rs), so the suite checks
//! it without ../shared.

mod common;

use common::{fixtures, shared_file};
use hortbench::datasets::catalog::{DatasetName, split_specs};
use hortbench::datasets::hands::ManoDir;
use hortbench::datasets::source::{LayoutKind, Source, open};
use hortbench::formats::obj_official::read_trimesh;
use hortbench::formats::read_mesh;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The eight models: name, `v` lines, trimesh's vertex count
/// (`trimesh.load(process=False, force='mesh')`, trimesh 5.2.5) and
/// trimesh's surface area (m²). Every model has 15,728 triangles.
const YCB: [(&str, usize, usize, f64); 8] = [
    ("003_cracker_box", 7866, 8291, 0.111514176000124),
    ("004_sugar_box", 7866, 8300, 0.05048948662836697),
    ("006_mustard_bottle", 7866, 10983, 0.04545434082122548),
    ("010_potted_meat_can", 7856, 8342, 0.03285698333564835),
    ("011_banana", 7866, 10710, 0.021648170873956284),
    ("021_bleach_cleanser", 7866, 8251, 0.06429357673017837),
    ("024_bowl", 7866, 8323, 0.06709126918069197),
    ("025_mug", 7860, 16763, 0.05513490527831208),
];

fn source(d: DatasetName, split: &str, root: &Path, layout: LayoutKind, mano: Option<PathBuf>) -> Source {
    Source {
        dataset: d,
        split: split.into(),
        root: root.to_path_buf(),
        layout,
        split_file: None,
        frame_list: None,
        mano: Arc::new(ManoDir::new(mano)),
        obman_objects: None,
    }
}

/// A rotation about a fixed tilted axis by angle `a`, row-major.
fn rotation(a: f64) -> [[f64; 3]; 3] {
    let k = [0.48, 0.6, 0.64];
    let (s, c) = a.sin_cos();
    std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            let cross = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]];
            (if i == j { c } else { 0.0 }) + s * cross[i][j] + (1.0 - c) * k[i] * k[j]
        })
    })
}

/// Scores each model as the posed GT object of an official-layout sample
/// (HO3D: by `obj_name`; DexYCB s1: by `ycb_id`), with the `gt` predictor:
/// every sample must be `ok`, with F@5 ≥ 0.999, a Chamfer distance within
/// 1.5× what two independent uniform samplings of the surface give
/// (tests/gt_as_prediction.rs), and the object's origin as the centre.
/// `models` = (YCB name, model file).
fn score_as_posed_models(models: &[(String, PathBuf)]) {
    let t = tempfile::tempdir().unwrap();
    for (dataset, split, ann_file, split_file) in [
        (DatasetName::Ho3d, "s1-test", "data/ho3dv3_test_s1.json", "splits/test_s1_1k.json"),
        (DatasetName::Dexycb, "s1-test", "data/dexycb_test_s1.json", "splits/test_s1_11k.json"),
    ] {
        let root = t.path().join(dataset.as_str());
        let (mut anns, mut ids) = (Vec::new(), Vec::new());
        for (i, (name, path)) in models.iter().enumerate() {
            let d = root.join("data/models").join(name);
            std::fs::create_dir_all(&d).unwrap();
            std::os::unix::fs::symlink(std::path::absolute(path).unwrap(), d.join("textured_simple.obj")).unwrap();
            let r = rotation(0.4 + 0.7 * i as f64);
            let tr = [0.05 * i as f64 - 0.2, -0.03, 0.55 + 0.02 * i as f64];
            let m: Vec<Vec<f64>> = (0..4).map(|row| if row < 3 { vec![r[row][0], r[row][1], r[row][2], tr[row]] } else { vec![0.0, 0.0, 0.0, 1.0] }).collect();
            let mut a = serde_json::json!({"id": i, "image_id": i, "hand_palm": [tr[0] + 0.04, tr[1], tr[2]], "obj_transform": m});
            if dataset == DatasetName::Ho3d {
                a["obj_name"] = serde_json::json!(name);
            } else {
                let id = hortbench::datasets::ycb::NAMES.iter().position(|n| n == name).unwrap() + 1;
                a["ycb_id"] = serde_json::json!(id);
            }
            anns.push(a);
            ids.push(format!("{i:08}"));
        }
        std::fs::create_dir_all(root.join("splits")).unwrap();
        std::fs::write(root.join(ann_file), serde_json::json!({"annotations": anns}).to_string()).unwrap();
        std::fs::write(root.join(split_file), serde_json::json!(ids).to_string()).unwrap();
        let ds = open(&source(dataset, split, &root, LayoutKind::Official, None)).unwrap();
        for (r, (name, _)) in ds.records.iter().zip(models) {
            assert_eq!(r.obj_name.as_deref(), Some(name.as_str()));
            assert!(r.gt_mesh.ends_with(format!("{name}/textured_simple.obj")), "{}", r.gt_mesh.display());
        }
        let out = t.path().join(format!("out-{}", dataset.as_str()));
        let args = common::run_args(&[
            "--dataset", dataset.as_str(), "--split", split, "--root", root.to_str().unwrap(), "--out", out.to_str().unwrap(),
            "--predictor", "gt", "--gt-points", "20000", "--pred-points", "20000",
        ]);
        let outcome = hortbench::cli::run::execute(&args).unwrap();
        let results = &outcome.reports[0].results;
        assert_eq!(results.len(), models.len());
        for (r, (_, path)) in results.iter().zip(models) {
            assert_eq!(r.status, hortbench::eval::Status::Ok, "{} {}: {}", dataset.as_str(), r.id, r.reason);
            let d = r.distances.as_ref().unwrap();
            let f5 = hortbench::metrics::scores::fscore(d, 5000);
            assert!(f5 >= 0.999, "{} {}: F@5 = {f5}", dataset.as_str(), r.id);
            let area = read_mesh(path).unwrap().surface_area();
            let n_unique = 20_000.0 * (1.0 - (-1.0f64).exp());
            let bound = 1.5 * area / std::f64::consts::PI * (1.0 / 20_000.0 + 1.0 / n_unique);
            let cd = hortbench::metrics::scores::chamfer_m2(d);
            assert!(cd < bound, "{} {}: CD {cd:e} m² ≥ {bound:e}", dataset.as_str(), r.id);
            assert!(r.center_error_mm.unwrap() < 1e-6, "{} {}: centre error", dataset.as_str(), r.id);
        }
    }
}

// ------------------------------------------------------------ YCB models

#[test]
fn real_ycb_models_read_as_trimesh_does() {
    let Some(dir) = shared_file("datasets/real/ycb_models", "real_ycb_models_read_as_trimesh_does") else {
        return;
    };
    for (name, v_lines, trimesh_verts, area) in YCB {
        let p = dir.join(name).join("textured_simple.obj");
        let text = std::fs::read_to_string(&p).unwrap();
        // The release's quirks (SOURCES.md) are there.
        assert!(text.contains("mtllib ./textured_simple.obj.mtl") && text.contains(" vertices, 0 vertices normals") && !text.ends_with('\n'), "{name}");
        assert!(text.lines().any(|l| l.starts_with("v ") && l.split_whitespace().count() == 7), "{name}: six numbers per v line");
        let t = read_trimesh(&p).unwrap();
        assert_eq!((t.vertices.len(), t.faces.len()), (trimesh_verts, 15728), "{name}: trimesh's counts");
        let m = read_mesh(&p).unwrap();
        assert_eq!((m.vertices.len(), m.faces.len()), (v_lines, 15728), "{name}: the surface reader's counts");
        for got in [m.surface_area(), t.surface_area()] {
            assert!((got - area).abs() < 1e-9 * area, "{name}: area {got} vs trimesh's {area}");
        }
    }
}

#[test]
fn real_ycb_models_score_as_posed_gt_models() {
    let Some(dir) = shared_file("datasets/real/ycb_models", "real_ycb_models_score_as_posed_gt_models") else {
        return;
    };
    let models: Vec<(String, PathBuf)> = YCB.iter().map(|(n, ..)| (n.to_string(), dir.join(n).join("textured_simple.obj"))).collect();
    score_as_posed_models(&models);
}

/// The YCB / MeshLab OBJ quirks, written from the format facts: `vn`
/// before each `v`, six-number `v` lines, the misleading normals comment,
/// `mtllib ./…`, `vt` interleaved with `f`, `a/b/a` faces, non-unit
/// normals, no final newline; UV seams make trimesh's list longer.
#[test]
fn fixture_meshlab_obj_reads_as_trimesh_does_and_scores_as_a_posed_model() {
    let t = tempfile::tempdir().unwrap();
    let s = fixtures::truth(3);
    let (r, tr) = (fixtures::rot(&s.obj_transform), fixtures::tr(&s.obj_transform));
    let verts: Vec<[f64; 3]> = s.object.vertices.iter().map(|&v| fixtures::mv(&fixtures::mt(&r), [v[0] - tr[0], v[1] - tr[1], v[2] - tr[2]])).collect();
    let faces = s.object.faces.clone();
    let uv = |f: usize, c: usize| -> u64 {
        let v = faces[f][c] as u64;
        if v % 4 == 1 { 2 * v + (f % 2) as u64 } else { 2 * v }
    };
    let text = fixtures::meshlab_obj("textured_simple.obj", &verts, &faces, uv, &[]);
    assert!(!text.ends_with('\n') && text.contains("mtllib ./textured_simple.obj.mtl"));
    let p = t.path().join("textured_simple.obj");
    std::fs::write(&p, &text).unwrap();
    // trimesh's list: one vertex per distinct (v, vt) corner.
    let mut corners: Vec<u64> = (0..faces.len()).flat_map(|f| (0..3).map(move |c| (f, c))).map(|(f, c)| uv(f, c)).collect();
    corners.sort();
    corners.dedup();
    assert!(corners.len() > verts.len(), "the fixture has seams");
    let tm = read_trimesh(&p).unwrap();
    assert_eq!((tm.vertices.len(), tm.faces.len()), (corners.len(), faces.len()));
    let m = read_mesh(&p).unwrap();
    assert_eq!((m.vertices.len(), m.faces.len()), (verts.len(), faces.len()));
    assert!((m.surface_area() - s.object.surface_area()).abs() < 1e-9, "colours after x y z are not coordinates");
    score_as_posed_models(&[("006_mustard_bottle".into(), p.clone()), ("025_mug".into(), p)]);
}

// ------------------------------------------------------------ DexYCB frame

/// The frame's checks, for the real files and their fixture twin: the
/// labels' members, the yml's numbers as intrinsics, the s0 rule dropping
/// the frame (the hand is mostly left of the image), and the frame loaded
/// through a split file with its joints projecting onto `joint_2d`.
fn check_dexycb_frame(labels: &Path, yml: &Path, model: &Path, mano: &Path, k: [f64; 4]) {
    let arrays = hortbench::formats::npz::read(labels).unwrap();
    let got: Vec<(&str, Vec<usize>, &str)> = arrays.iter().map(|(n, a)| (n.as_str(), a.shape.clone(), a.dtype_name())).collect();
    assert_eq!(
        got,
        [
            ("seg", vec![480, 640], "uint8"),
            ("pose_y", vec![4, 3, 4], "float32"),
            ("pose_m", vec![1, 51], "float32"),
            ("joint_3d", vec![1, 21, 3], "float32"),
            ("joint_2d", vec![1, 21, 2], "float32"),
        ]
    );
    let seg: std::collections::BTreeSet<i64> = arrays[0].1.to_i64().unwrap().into_iter().collect();
    assert_eq!(seg.into_iter().collect::<Vec<_>>(), [0, 5, 6, 13, 18, 255]);
    let y = hortbench::formats::yml::load(yml).unwrap();
    let c = |b: &str, k: &str| y[b][k].as_f64().unwrap();
    assert_eq!([c("color", "fx"), c("color", "fy"), c("color", "ppx"), c("color", "ppy")], k);
    assert!(y["depth"]["fx"].as_f64().is_some());
    assert_eq!(y["extrinsics"].as_array().map(Vec::len), Some(12), "the block-form !!python/tuple reads as 12 numbers");

    let t = tempfile::tempdir().unwrap();
    let raw = t.path().join("dexycb");
    fixtures::dexycb_one_frame(&raw, &std::fs::read(labels).unwrap(), &std::fs::read(yml).unwrap(), model);
    let mut s = source(DatasetName::Dexycb, "s0-test", &raw, LayoutKind::Raw, Some(mano.to_path_buf()));
    let j2: Vec<f64> = arrays[4].1.to_f64();
    assert!(!hortbench::datasets::dexycb::joints_inside(&j2.chunks(2).map(|p| [p[0], p[1]]).collect::<Vec<_>>()));
    assert_eq!(open(&s).unwrap().records.len(), 0, "the s0 rule drops the frame (joints outside the image)");
    let split = t.path().join("ids.json");
    std::fs::write(&split, r#"["00000000"]"#).unwrap();
    s.split_file = Some(split);
    let ds = open(&s).unwrap();
    let r = &ds.records[0];
    assert!(r.unavailable.is_none(), "{:?}", r.unavailable);
    assert_eq!(r.id, format!("3_{}_836212060125_0", fixtures::DEX_SEQ));
    assert_eq!(r.intrinsics, Some(k), "intrinsics are the yml's colour block");
    assert_eq!(r.obj_name.as_deref(), Some("006_mustard_bottle"));
    let worst = r.hand_joints.as_ref().unwrap().iter().zip(j2.chunks(2)).map(|(p, q)| {
        let uv = [k[0] * p[0] / p[2] + k[2], k[1] * p[1] / p[2] + k[3]];
        (uv[0] - q[0]).abs().max((uv[1] - q[1]).abs())
    });
    let worst = worst.fold(0.0, f64::max);
    assert!(worst < 1e-3, "joint_3d projected with the yml's K misses joint_2d by {worst} px");
    assert_eq!(r.hand_verts.as_ref().map(Vec::len), Some(778));
}

#[test]
fn real_dexycb_frame_labels_and_camera() {
    let name = "real_dexycb_frame_labels_and_camera";
    let (Some(d), Some(ycb), Some(mano)) = (
        shared_file("datasets/real/dexycb/any6d_demo_data", name),
        shared_file("datasets/real/ycb_models/006_mustard_bottle/textured_simple.obj", name),
        shared_file("mano", name),
    ) else {
        return;
    };
    let k = [616.640869140625, 616.2581787109375, 308.548095703125, 248.52310180664062];
    check_dexycb_frame(&d.join("labels.npz"), &d.join("836212060125_640x480.yml"), &ycb, &mano, k);
}

#[test]
fn fixture_dexycb_frame_labels_and_camera() {
    let t = tempfile::tempdir().unwrap();
    let labels = t.path().join("labels.npz");
    fixtures::dexycb_labels_npz(&labels);
    // Deflated, as np.savez_compressed writes it (zip method 8 in the first local header).
    let bytes = std::fs::read(&labels).unwrap();
    assert_eq!((&bytes[..4], u16::from_le_bytes([bytes[8], bytes[9]])), (&b"PK\x03\x04"[..], 8));
    let yml = t.path().join("836212060125_640x480.yml");
    let text = fixtures::dexycb_intrinsics_yml();
    assert!(text.contains("extrinsics: !!python/tuple\n- ") && text.ends_with('\n'));
    std::fs::write(&yml, text).unwrap();
    let model = t.path().join("textured_simple.obj");
    let s = fixtures::truth(2);
    std::fs::write(&model, fixtures::meshlab_obj("textured_simple.obj", &s.object.vertices, &s.object.faces, |_, _| 0, &[])).unwrap();
    let mano = t.path().join("mano");
    fixtures::mano_dir(&mano);
    check_dexycb_frame(&labels, &yml, &model, &mano, fixtures::DEX_FRAME_K);
}

// ------------------------------------------------------------ split files

#[test]
fn real_split_files_read_with_their_counts_and_hashes() {
    let Some(dir) = shared_file("datasets/real", "real_split_files_read_with_their_counts_and_hashes") else {
        return;
    };
    let shipped = |name: &str| split_specs().unwrap().into_iter().find(|s| s.name == name).unwrap();
    // (file, count, shipped split whose count and hash it must give)
    let files: [(&str, usize, Option<&str>); 12] = [
        ("obman/hort_train/splits/test_6k.json", 6285, Some("obman-test")),
        ("obman/alignsdf/input/obman.json", 6285, Some("obman-test")),
        ("obman/hort_train/splits/train_141k.json", 141_550, None),
        ("obman/gsdf/splits/train_30k.json", 30_000, None),
        ("dexycb/hort_train/splits/test_s0_5k.json", 5787, Some("dexycb-s0-test")),
        ("dexycb/gsdf/splits/test_s0_5k.json", 5928, Some("dexycb-s0-test-gsdf")),
        ("dexycb/hort_train/splits/test_s1_11k.json", 11_586, Some("dexycb-s1-test")),
        ("dexycb/gsdf/splits/test_s1_29k.json", 29_464, None),
        ("dexycb/alignsdf/input/dexycb.json", 29_464, None),
        ("ho3d/hort_train/splits/test_s1_1k.json", 1221, Some("ho3d-s1-test")),
        ("mow/hort_train/splits/test_s0_1k.json", 92, Some("mow-test")),
        ("mow/hort_train/splits/train_s0_1k.json", 350, None),
    ];
    let mut hashes = std::collections::BTreeMap::new();
    for (f, count, spec) in files {
        let ids = hortbench::datasets::split::read_split(&dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(ids.len(), count, "{f}");
        let h = hortbench::datasets::split::split_hash(&ids);
        if let Some(name) = spec {
            let s = shipped(name);
            assert_eq!((ids.len(), h.as_str()), (s.expected_count, s.sha256_sorted_ids.as_str()), "{f} vs splits/{name}");
        }
        hashes.insert(f, h);
    }
    // gSDF's DexYCB "s1 test" is AlignSDF's DexYCB test list.
    assert_eq!(hashes["dexycb/gsdf/splits/test_s1_29k.json"], hashes["dexycb/alignsdf/input/dexycb.json"]);
    // The quirks: AlignSDF's lists are unsorted; of the test lists only
    // HORT's DexYCB s0 one ends with a newline (HORT's ObMan train list does too).
    let ids = hortbench::datasets::split::read_split(&dir.join("obman/alignsdf/input/obman.json")).unwrap();
    assert!(ids.windows(2).any(|w| w[0] > w[1]));
    for (f, ..) in files.iter().filter(|(f, ..)| f.contains("/splits/")) {
        let ends = std::fs::read(dir.join(f)).unwrap().ends_with(b"\n");
        assert_eq!(ends, ["dexycb/hort_train/splits/test_s0_5k.json", "obman/hort_train/splits/train_141k.json"].contains(f), "{f}");
    }
}

/// ShapeNet model ids shorter than 32 hex digits (30 and 31 occur) are
/// valid sample ids; the ObMan loader must not expect 32.
#[test]
fn real_shapenet_ids_of_30_and_31_characters() {
    let Some(csv) = shared_file("datasets/real/obman/obman_render/assets/grasps/shapenet_grasps_splits.csv", "real_shapenet_ids_of_30_and_31_characters") else {
        return;
    };
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lengths = std::collections::BTreeSet::new();
    for line in text.lines() {
        let f: Vec<&str> = line.split(' ').collect();
        assert_eq!(f.len(), 3, "{line}");
        hortbench::datasets::split::validate_id(f[1]).unwrap();
        lengths.insert(f[1].len());
    }
    assert!(lengths.contains(&30) && lengths.contains(&31) && lengths.contains(&32), "{lengths:?}");
}

#[test]
fn fixture_obman_models_with_30_and_31_character_ids_load() {
    let t = tempfile::tempdir().unwrap();
    let (raw, off) = (t.path().join("raw"), t.path().join("off"));
    fixtures::obman(&raw, &off);
    let ds = open(&source(DatasetName::Obman, "test", &raw, LayoutKind::Raw, None)).unwrap();
    for (r, id) in ds.records.iter().zip(fixtures::OBMAN_MODEL_IDS) {
        assert!(r.unavailable.is_none(), "{:?}", r.unavailable);
        assert_eq!(r.obj_name.as_deref(), Some(format!("02876657/{id}").as_str()));
        assert!(id.len() < 32);
    }
}

// ------------------------------------------------------------ demo images

/// `hortbench predict` (tiny random weights, a synthetic hand) on an image;
/// returns the number of predicted points.
fn predict(image: &Path, dir: &Path, bbox: &str) -> usize {
    use hortbench::model::hort::{Checkpoint, HortConfig};
    let w = dir.join("tiny.safetensors");
    if !w.is_file() {
        Checkpoint::random(&HortConfig::tiny(), 4).unwrap().save_safetensors(&w).unwrap();
    }
    let hp = dir.join("hand.json");
    if !hp.is_file() {
        let verts: Vec<[f64; 3]> = (0..778).map(|i| [0.001 * (i % 30) as f64, 0.001 * (i / 30) as f64, 0.6]).collect();
        let joints: Vec<[f64; 3]> = (0..21).map(|i| [0.004 * i as f64, 0.01, 0.6]).collect();
        std::fs::write(&hp, serde_json::json!({"verts": verts, "joints": joints}).to_string()).unwrap();
    }
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let o = common::hortbench(&[
        "predict", "--image", image.to_str().unwrap(), "--hand", hp.to_str().unwrap(), "--weights", w.to_str().unwrap(), "--preset", "tiny",
        "--detection-box", bbox, "--out", out.to_str().unwrap(), "--name", "p",
    ]);
    assert!(o.status.success(), "{}: {}", image.display(), String::from_utf8_lossy(&o.stderr));
    hortbench::formats::hort_json::parse(common::read(&out.join("p.json")).as_bytes()).unwrap().pointclouds_up.len()
}

#[test]
fn real_demo_images_all_predict() {
    let Some(dir) = shared_file("datasets/real/hort/demo_img", "real_demo_images_all_predict") else {
        return;
    };
    let t = tempfile::tempdir().unwrap();
    let sizes = [
        ("test1.png", 350, 350),
        ("test2.png", 350, 350),
        ("test3.jpg", 1280, 720),
        ("test4.jpg", 1280, 676),
        ("test5.jpeg", 228, 221),
        ("test6.jpg", 550, 309),
        ("test7.jpg", 600, 394),
        ("test8.jpeg", 262, 192),
    ];
    for (name, w, h) in sizes {
        let p = dir.join(name);
        let img = hortbench::model::hort::preprocess::RgbImage::read(&p).unwrap();
        assert_eq!((img.width, img.height), (w, h), "{name}");
        assert!(img.data.iter().any(|&b| b > 0) && img.data.iter().any(|&b| b < 255), "{name}: decoded pixels vary");
        let bbox = format!("{},{},{},{}", w / 4, h / 4, w / 2, h / 2);
        assert_eq!(predict(&p, t.path(), &bbox), 2048, "{name}");
    }
}

/// A JPEG with an EXIF block (as demo image test7.jpg has): its size and
/// pixels read, and `predict` runs on it.
#[test]
fn fixture_jpeg_with_exif_reads_and_predicts() {
    let t = tempfile::tempdir().unwrap();
    let p = t.path().join("exif.jpg");
    std::fs::write(&p, fixtures::with_exif(&fixtures::tiny_jpeg())).unwrap();
    assert_eq!(hortbench::formats::jpeg::image_size(&p).unwrap(), (16, 16));
    let img = hortbench::model::hort::preprocess::RgbImage::read(&p).unwrap();
    assert_eq!((img.width, img.height, img.data.len()), (16, 16, 16 * 16 * 3));
    std::fs::write(t.path().join("hdr.jpg"), fixtures::with_exif(&fixtures::jpeg_header(228, 221))).unwrap();
    assert_eq!(hortbench::formats::jpeg::image_size(&t.path().join("hdr.jpg")).unwrap(), (228, 221));
    assert_eq!(predict(&p, t.path(), "2,2,10,10"), 2048);
}
