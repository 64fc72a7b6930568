//! Placement: the only place where frame conventions live.
//!
//! An official HORT prediction is placed exactly as the official point-cloud
//! scorer (`_evaluate_pc`, `icp=False`) does:
//!
//! ```text
//! p_camera = R · pointclouds_up + R · objtrans + palm_gt        (R = cam_extr)
//! centre   = R · objtrans + palm_gt                             (compared with obj_transform[:3,3])
//! ```
//!
//! with the GT palm of the sample, no ICP, no scale fit, no centroid
//! alignment. The arithmetic is f64 and the result is cast to f32, as the
//! official code casts before the nearest-neighbour search.
//!
//! Left hands: the official code mirrors left-hand inputs but does not
//! un-mirror the predicted points (protocol.md §1.2). That behaviour is the
//! default; `fix_left_mirror` applies M = diag(−1, 1, 1) after R to points and
//! centre (`M·R·(pc + objtrans) + palm`) for left-hand samples.
//!
//! A prediction already in the camera frame (generic PLY/NPY) is taken as is
//! and has no centre. A mesh prediction (gSDF-style `<id>_obj.ply`, camera
//! frame, metres) is not placed either: the scorer samples its surface
//! ([`crate::eval`]); [`place`] gives its vertices (for checks such as the
//! unit test of `hortbench validate`).

use crate::datasets::{HandSide, Record};
use crate::formats::hort_json::HortPrediction;
use crate::geometry::vecmath::{Vec3, add, mat3_mul_vec};

/// A predicted point cloud as a method delivers it.
#[derive(Clone, Debug)]
pub enum PredictedCloud {
    /// Points already in the camera frame (metres).
    Camera(Vec<Vec3>),
    /// The official HORT prediction (object-relative points + transform).
    Hort(HortPrediction),
    /// A predicted object mesh in the camera frame (metres), with the
    /// method's hand mesh when it predicts one (legacy mesh protocol).
    Mesh(PredictedMesh),
}

/// A mesh prediction: the object and, optionally, the hand (camera frame, metres).
#[derive(Clone, Debug)]
pub struct PredictedMesh {
    /// The predicted object mesh.
    pub object: crate::geometry::TriMesh,
    /// The predicted hand mesh, when given (`<id>_hand.ply`).
    pub hand: Option<crate::geometry::TriMesh>,
}

/// Options of the placement rule (recorded in the run manifest).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct PlacementOptions {
    /// Un-mirror left-hand predictions (off: the official behaviour).
    pub fix_left_mirror: bool,
}

/// A prediction in the camera frame.
#[derive(Clone, Debug)]
pub struct Placed {
    /// Points (f32, camera frame, metres).
    pub points: Vec<[f32; 3]>,
    /// The predicted object origin, when the prediction has one.
    pub center: Option<Vec3>,
}

fn check_points(points: &[Vec3]) -> Result<(), String> {
    if points.is_empty() {
        return Err("empty point cloud".into());
    }
    if let Some(i) = points.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
        return Err(format!("non-finite coordinate at point {i} of {}", points.len()));
    }
    Ok(())
}

/// Places a prediction for `record`. Errors (empty cloud, non-finite
/// coordinates) become the sample's `invalid` status.
pub fn place(pred: &PredictedCloud, record: &Record, opts: PlacementOptions) -> Result<Placed, String> {
    let to_f32 = |p: Vec3| [p[0] as f32, p[1] as f32, p[2] as f32];
    match pred {
        PredictedCloud::Camera(points) => {
            check_points(points)?;
            Ok(Placed { points: points.iter().map(|&p| to_f32(p)).collect(), center: None })
        }
        PredictedCloud::Mesh(m) => {
            m.object.validate().map_err(|e| format!("object mesh: {e}"))?;
            Ok(Placed { points: m.object.vertices.iter().map(|&p| to_f32(p)).collect(), center: None })
        }
        PredictedCloud::Hort(h) => {
            check_points(&h.pointclouds_up)?;
            let mirror = opts.fix_left_mirror && record.hand_side == HandSide::Left;
            let rot = |v: Vec3| {
                let mut r = mat3_mul_vec(&h.cam_extr, v);
                if mirror {
                    r[0] = -r[0];
                }
                r
            };
            let offset = add(rot(h.objtrans), record.hand_palm);
            let points = h.pointclouds_up.iter().map(|&p| to_f32(add(rot(p), offset))).collect();
            Ok(Placed { points, center: Some(offset) })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::vecmath::{IDENTITY3, rotation_axis_angle};
    use std::path::PathBuf;

    fn record(side: HandSide) -> Record {
        Record {
            id: "1".into(),
            ann_id: "00000001".into(),
            gt_mesh: PathBuf::new(),
            gt_mesh_objects: crate::datasets::MeshObjects::All,
            gt_mesh_to_camera: None,
            obj_name: None,
            obj_transform: [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.5], [0.0, 0.0, 0.0, 1.0]],
            hand_palm: [0.01, 0.02, 0.45],
            hand_joints: None,
            hand_mesh: None,
            hand_verts: None,
            unavailable: None,
            hand_mano: None,
            hand_side: side,
            intrinsics: None,
            bbox: None,
        }
    }

    #[test]
    fn official_rule_rotates_points_and_offset_then_adds_gt_palm() {
        let r = rotation_axis_angle([0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2);
        let h = HortPrediction { pointclouds_up: vec![[0.01, 0.0, 0.0]], objtrans: [0.0, 0.02, 0.0], cam_extr: r, cam_intr: None };
        let p = place(&PredictedCloud::Hort(h.clone()), &record(HandSide::Right), PlacementOptions::default()).unwrap();
        // R maps x to y and y to -x.
        let want = [0.01 - 0.02, 0.02 + 0.01, 0.45];
        for (got, want) in p.points[0].iter().zip(want) {
            assert!((*got as f64 - want).abs() < 1e-7);
        }
        let c = p.center.unwrap();
        assert!((c[0] - (0.01 - 0.02)).abs() < 1e-12 && (c[1] - 0.02).abs() < 1e-12);
        // Left hand: official (no un-mirroring) unless asked.
        let left = place(&PredictedCloud::Hort(h.clone()), &record(HandSide::Left), PlacementOptions::default()).unwrap();
        assert_eq!(left.points, p.points);
        let fixed = place(&PredictedCloud::Hort(h), &record(HandSide::Left), PlacementOptions { fix_left_mirror: true }).unwrap();
        assert!((fixed.points[0][0] as f64 - (0.01 + 0.02)).abs() < 1e-7);
    }

    #[test]
    fn bad_clouds_are_named() {
        let rec = record(HandSide::Right);
        let e = place(&PredictedCloud::Camera(vec![]), &rec, PlacementOptions::default()).unwrap_err();
        assert_eq!(e, "empty point cloud");
        let h = HortPrediction { pointclouds_up: vec![[0.0; 3], [f64::NAN, 0.0, 0.0]], objtrans: [0.0; 3], cam_extr: IDENTITY3, cam_intr: None };
        let e = place(&PredictedCloud::Hort(h), &rec, PlacementOptions::default()).unwrap_err();
        assert_eq!(e, "non-finite coordinate at point 1 of 2");
    }
}
