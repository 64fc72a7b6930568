//! The official HORT prediction JSON is placed with the official rule
//! (R·pointclouds_up + R·objtrans + GT palm): a GT cloud expressed in a
//! rotated prediction frame, relative to the object origin and the palm,
//! scores like the GT itself, and its centre error is the offset put in.

mod common;

use common::{cell, hortbench, read};
use hortbench::formats::hort_json::{HortPrediction, to_json};
use hortbench::geometry::sampler::sample_surface;
use hortbench::geometry::vecmath::{mat3_mul_vec, rotation_axis_angle, sub, translation_of};
use hortbench::rng::Rng;

#[test]
fn rotated_prediction_frame_is_undone_by_cam_extr() {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::synth_root(tmp.path(), 3);
    let ds = hortbench::datasets::layout::load(&root, &hortbench::datasets::synth::layout()).unwrap();
    let preds = tmp.path().join("hort");
    std::fs::create_dir_all(&preds).unwrap();
    let offset_mm = 3.0;
    for (i, rec) in ds.records.iter().enumerate() {
        let mesh = hortbench::formats::read_mesh(&rec.gt_mesh).unwrap();
        let mut rng = Rng::new(i as u64);
        let pts = sample_surface(&mesh, 16_384, &mut rng);
        let r = rotation_axis_angle([0.3, -1.0, 0.2], 0.4 + i as f64);
        let rt = [[r[0][0], r[1][0], r[2][0]], [r[0][1], r[1][1], r[2][1]], [r[0][2], r[1][2], r[2][2]]];
        let origin = translation_of(&rec.obj_transform);
        // The predicted origin is off by `offset_mm` along x of the camera frame.
        let pred_origin = [origin[0] + offset_mm / 1000.0, origin[1], origin[2]];
        let p = HortPrediction {
            pointclouds_up: pts.iter().map(|q| mat3_mul_vec(&rt, sub([q[0] as f64, q[1] as f64, q[2] as f64], pred_origin))).collect(),
            objtrans: mat3_mul_vec(&rt, sub(pred_origin, rec.hand_palm)),
            cam_extr: r,
            cam_intr: None,
        };
        std::fs::write(preds.join(format!("{}.json", rec.id)), to_json(&p)).unwrap();
    }
    let out = tmp.path().join("out");
    let o = hortbench(&["run", "--quiet", "--root", root.to_str().unwrap(), "--predictions", preds.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = read(&out.join("synth-test/hort/per_sample.csv"));
    for rec in &ds.records {
        let ce: f64 = cell(&csv, &rec.id, "center_error_mm").parse().unwrap();
        assert!((ce - offset_mm).abs() < 1e-6, "{}: centre error {ce}", rec.id);
        // The whole cloud is shifted by 3 mm: every point is within 5 mm of the surface.
        let f10: f64 = cell(&csv, &rec.id, "fscore_10mm").parse().unwrap();
        assert!(f10 > 0.999, "{}: F@10 {f10}", rec.id);
    }
}
