//! The real MOW release files in ../shared/datasets/mow_example (the full
//! poses.json, one image, one model): the raw loader poses the model as the
//! official recipe does, and with the real MANO model the hand lands where
//! the annotation puts it. Skips without ../shared.

mod common;

use common::{fixtures, hortbench, shared_file};
use hortbench::datasets::catalog::DatasetName;
use hortbench::datasets::hands::ManoDir;
use hortbench::datasets::source::{LayoutKind, Source, open};
use std::sync::Arc;

const ID: &str = "board_food_v_LUS1jeTGc68_frame000082";

#[test]
fn real_mow_example_record() {
    let (Some(root), Some(mano)) = (shared_file("datasets/mow_example", "real_mow_example_record"), shared_file("mano", "real_mow_example_record")) else {
        return;
    };
    let split = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(split.path(), r#"["00000000"]"#).unwrap();
    let src = Source {
        dataset: DatasetName::Mow,
        split: "test".into(),
        root: root.clone(),
        layout: LayoutKind::Auto,
        split_file: Some(split.path().to_path_buf()),
        frame_list: None,
        mano: Arc::new(ManoDir::new(Some(mano))),
        obman_objects: None,
    };
    let ds = open(&src).unwrap();
    assert_eq!(ds.records.len(), 1);
    let r = &ds.records[0];
    assert_eq!((r.id.as_str(), r.ann_id.as_str()), (ID, "00000000"));
    assert_eq!(r.intrinsics, Some([1280.0, 1280.0, 640.0, 640.0]));
    // The GT mesh equals the official step-by-step recipe on trimesh's vertex
    // list of the model (here its 16 `v` lines: one `vt`, every `v` used).
    let poses: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(root.join("poses.json")).unwrap()).unwrap();
    let e = &poses[0];
    let f = |k: &str| e[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>();
    let model = hortbench::formats::obj_official::read_trimesh(&root.join("models").join(format!("{ID}.obj"))).unwrap().vertices;
    assert_eq!(model.len(), 16);
    let want = fixtures::mow_posed(&model, &f("R").try_into().unwrap(), f("t").try_into().unwrap(), e["s"].as_f64().unwrap());
    let got: Vec<[f64; 3]> = model.iter().map(|&v| hortbench::geometry::vecmath::transform_point(r.gt_mesh_to_camera.as_ref().unwrap(), v)).collect();
    let err = want.iter().zip(&got).flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs())).fold(0.0, f64::max);
    assert!(err < 1e-12, "posed model differs from the official recipe by {err:e}");
    // In front of the camera, and the hand next to it (MOW units are nominal metres).
    assert!(want.iter().all(|v| v[2] > 1.0));
    let palm = r.hand_palm;
    let nearest = want.iter().map(|v| ((v[0] - palm[0]).powi(2) + (v[1] - palm[1]).powi(2) + (v[2] - palm[2]).powi(2)).sqrt()).fold(f64::INFINITY, f64::min);
    println!("palm {palm:?}, nearest object vertex {nearest:.4} m, wrist {:?}", r.hand_joints.as_ref().unwrap()[0]);
    assert!(nearest < 0.3, "the palm is {nearest} m from the object");
    let bbox = r.bbox.unwrap();
    assert!(bbox[2] > 50.0 && bbox[0] < 1280.0 && bbox[1] < 720.0 && bbox[0] + bbox[2] > 0.0, "{bbox:?}");
}

#[test]
fn inspect_prints_the_real_mow_object_without_mano() {
    let Some(root) = shared_file("datasets/mow_example", "inspect_prints_the_real_mow_object_without_mano") else {
        return;
    };
    let o = hortbench(&["inspect", "--dataset", "mow", "--root", root.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v[0]["id"], ID);
    assert_eq!(v[0]["gt_mesh_camera_frame"]["vertices"], 16);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--mano-dir"));
}
