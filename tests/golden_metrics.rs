//! Parity with the official scorer's formulas on the golden metric cases of
//! `../shared/golden/metrics/` (skipped, saying so, when that folder is absent).
//!
//! Case 1 (fixed clouds, no resampling): CD and F-scores to 1e-6 relative and
//! the integer threshold counts exactly. Case 2 (resampling distribution):
//! the mean over seeds lands within 4 combined standard errors of the
//! official 50-seed mean, and the centre error matches to 1e-9 mm.
//! Without `../shared` the tests are listed as ignored (see build.rs).

mod common;

use hortbench::datasets::{HandSide, Record};
use hortbench::eval::{EvalConfig, distances_of_cloud, gt_samples};
use hortbench::formats::hort_json::HortPrediction;
use hortbench::formats::{npy, read_mesh};
use hortbench::geometry::nearest::CloudIndex;
use hortbench::geometry::vecmath::IDENTITY3;
use hortbench::metrics::distances::compute;
use hortbench::metrics::scores::{chamfer_m2, fscore};
use hortbench::placement::{PlacementOptions, PredictedCloud, place};
use serde_json::Value;

fn golden() -> Option<Value> {
    let p = common::shared_file("golden/metrics/metrics_golden.json", "golden_metrics")?;
    Some(serde_json::from_str(&common::read(&p)).unwrap())
}

fn f32_points(p: &std::path::Path) -> Vec<[f32; 3]> {
    npy::read_points(p).unwrap().into_iter().map(|q| [q[0] as f32, q[1] as f32, q[2] as f32]).collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
#[cfg_attr(not(hortbench_shared), ignore = "needs ../shared/golden (or HORTBENCH_SHARED_DIR)")]
fn case1_fixed_clouds_match_the_official_values() {
    let Some(g) = golden() else { return };
    let dir = common::shared_dir().unwrap().join("golden/metrics");
    let pred = f32_points(&dir.join("case1_pred_30000.npy"));
    let gt = f32_points(&dir.join("case1_gt_30000.npy"));
    let gt = CloudIndex::build(gt);
    let weights = vec![1u32; pred.len()];
    let d = compute(&gt, pred, &weights);
    let want = &g["case1_fixed_clouds"]["results"]["exact"];
    let counts = &g["case1_fixed_clouds"]["results"]["counts"];
    let cd_x1000 = chamfer_m2(&d) * 1e3;
    eprintln!("case 1: CD x1000 {cd_x1000:.12} (official {}), F@5 {:.10}, F@10 {:.10}", want["chamfer_obj_x1000"], fscore(&d, 5000), fscore(&d, 10000));
    assert!(rel(cd_x1000, want["chamfer_obj_x1000"].as_f64().unwrap()) < 1e-6);
    assert!(rel(d.pred_to_gt.mean_sq_m2, want["mean_d_pred_to_gt_sq_m2"].as_f64().unwrap()) < 1e-6);
    assert!(rel(d.gt_to_pred.mean_sq_m2, want["mean_d_gt_to_pred_sq_m2"].as_f64().unwrap()) < 1e-6);
    assert!(rel(fscore(&d, 5000), want["fscore_obj_5"].as_f64().unwrap()) < 1e-6);
    assert!(rel(fscore(&d, 10000), want["fscore_obj_10"].as_f64().unwrap()) < 1e-6);
    assert_eq!(d.pred_to_gt.count_below(5000), counts["pred_within_5mm"].as_u64().unwrap());
    assert_eq!(d.gt_to_pred.count_below(5000), counts["gt_within_5mm"].as_u64().unwrap());
    assert_eq!(d.pred_to_gt.count_below(10000), counts["pred_within_10mm"].as_u64().unwrap());
    assert_eq!(d.gt_to_pred.count_below(10000), counts["gt_within_10mm"].as_u64().unwrap());
}

#[test]
#[cfg_attr(not(hortbench_shared), ignore = "needs ../shared/golden (or HORTBENCH_SHARED_DIR)")]
fn case2_resampling_distribution_matches_the_official_mean() {
    let Some(g) = golden() else { return };
    let dir = common::shared_dir().unwrap().join("golden/metrics");
    let case = &g["case2_resampling_distribution"];
    let v3 = |v: &Value| [v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap()];
    let objtrans = v3(&case["inputs"]["objtrans"]);
    let palm = v3(&case["inputs"]["hand_palm_gt"]);
    let center = v3(&case["inputs"]["gt_obj_center (obj_transform[:3,3])"]);
    // The JSON stores float32 values; the official placement casts pc_up and objtrans to float32.
    let objtrans = objtrans.map(|x| x as f32 as f64);
    let pc_up = npy::read_points(&dir.join("case2_pointclouds_up_16384.npy")).unwrap();
    let record = Record {
        id: "case2".into(),
        ann_id: "00000002".into(),
        gt_mesh: dir.join("case2_gt_mesh.obj"),
        gt_mesh_objects: hortbench::datasets::MeshObjects::All,
        gt_mesh_to_camera: None,
        obj_name: None,
        obj_transform: [[1.0, 0.0, 0.0, center[0]], [0.0, 1.0, 0.0, center[1]], [0.0, 0.0, 1.0, center[2]], [0.0, 0.0, 0.0, 1.0]],
        hand_palm: palm,
        hand_joints: None,
        hand_mesh: None,
        hand_verts: None,
        unavailable: None,
        hand_mano: None,
        hand_side: HandSide::Right,
        intrinsics: None,
        bbox: None,
    };
    let pred = PredictedCloud::Hort(HortPrediction { pointclouds_up: pc_up, objtrans, cam_extr: IDENTITY3, cam_intr: None });
    let placed = place(&pred, &record, PlacementOptions::default()).unwrap();
    let center_err = hortbench::geometry::vecmath::norm(hortbench::geometry::vecmath::sub(placed.center.unwrap(), center)) * 1e3;
    let want_center = case["obj_center_err_mm"].as_f64().unwrap();
    assert!((center_err - want_center).abs() < 1e-9, "centre error {center_err} vs {want_center}");

    let mesh = read_mesh(&record.gt_mesh).unwrap();
    let seeds = 20u64;
    let (mut cds, mut f5s, mut f10s) = (Vec::new(), Vec::new(), Vec::new());
    for seed in 0..seeds {
        let cfg = EvalConfig { seed, ..EvalConfig::default() };
        let gt = gt_samples(&mesh, &record.id, &cfg);
        let d = distances_of_cloud(&placed.points, &gt, &record.id, &cfg);
        cds.push(chamfer_m2(&d) * 1e3);
        f5s.push(fscore(&d, 5000));
        f10s.push(fscore(&d, 10000));
    }
    let s = &case["summary"];
    for (name, vals, key) in [("CD x1000", &cds, "chamfer_obj_x1000"), ("F@5", &f5s, "fscore_obj_5"), ("F@10", &f10s, "fscore_obj_10")] {
        let mean = vals.iter().sum::<f64>() / vals.len() as f64;
        let (g_mean, g_std, g_se) = (s[key]["mean"].as_f64().unwrap(), s[key]["std"].as_f64().unwrap(), s[key]["std_error_of_mean"].as_f64().unwrap());
        let se = (g_se * g_se + g_std * g_std / seeds as f64).sqrt();
        eprintln!("case 2 {name}: hortbench mean over {seeds} seeds {mean:.5}, official 50-seed mean {g_mean:.5} (combined SE {se:.5})");
        assert!((mean - g_mean).abs() < 4.0 * se, "{name}: {mean} vs {g_mean} ± {se}");
    }
}
