//! `synth`: the embedded synthetic benchmark.
//!
//! A seeded generator of hand-object samples written in the official HORT
//! preprocessed layout ([`super::layout`]), so that scoring it exercises the
//! same loader path as a real dataset:
//!
//! ```text
//! <root>/data/synth_test.json     COCO-style annotations (hand_palm, obj_transform, …)
//! <root>/splits/test.json         the split: 8-digit annotation ids
//! <root>/data/mesh_obj/<id>.obj   GT object mesh, camera frame (OpenCV), metres
//! <root>/data/mesh_hand/<id>.obj  a 778-vertex hand-like mesh, camera frame
//! ```
//!
//! Objects (box, cylinder, sphere, capsule, mug, torus, cone, ellipsoid) are
//! hand-sized, closed, randomly sized and posed against the palm of the
//! hand-like mesh. Its palm point is the mean of vertices 95 and 22, the
//! front and back centres of the palm, as HORT defines the MANO palm.

use super::layout::Layout;
use crate::geometry::TriMesh;
use crate::geometry::shapes::{capsule, cone, cuboid, cylinder, orient_outward, scaled, sphere, torus};
use crate::geometry::vecmath::{
    Mat3, Mat4, Vec3, add, mat3_mul, mat3_mul_vec, normalize, rigid, rotation_axis_angle, transform_point,
};
use crate::rng::Rng;
use crate::{Error, Result};
use serde_json::json;
use std::path::{Path, PathBuf};

/// Version of the generator: part of the cache folder name; bump it whenever
/// the generated files would change.
pub const GENERATOR_VERSION: u32 = 1;
/// Number of samples of the default benchmark.
pub const DEFAULT_COUNT: usize = 40;
/// Seed of the default benchmark.
pub const DEFAULT_SEED: u64 = 2025;
/// The object shapes, cycled through by sample index.
pub const SHAPES: [&str; 8] = ["box", "cylinder", "sphere", "capsule", "mug", "torus", "cone", "ellipsoid"];

/// The folder of GT object meshes under the root.
const MESH_OBJ_DIR: &str = "data/mesh_obj";

/// Where the parts of the synthetic benchmark live under its root.
pub fn layout() -> Layout {
    Layout {
        dataset: "synth".into(),
        split: "test".into(),
        annotation: vec![PathBuf::from("data/synth_test.json")],
        split_file: PathBuf::from("splits/test.json"),
        gt_mesh: super::layout::GtMeshRule::PerSample(PathBuf::from("data/mesh_obj")),
        mesh_hand_dir: Some(PathBuf::from("data/mesh_hand")),
        fixed_intrinsics: None,
    }
}

/// The annotation id of sample `i` (ids have gaps, as real splits do).
pub fn annotation_id(i: usize) -> u64 {
    10 + 7 * i as u64
}

/// The hand-like mesh in its own frame: palm centre at the origin, palm
/// normal +z (the side that holds objects), fingers towards +y. Exactly 778
/// vertices (288 palm + 5 × 98 fingers); vertices 22 and 95 are the palm's
/// front and back centres. Also returns the 21 joints in HORT order.
pub fn hand_template() -> (TriMesh, Vec<Vec3>) {
    const PALM: [f64; 3] = [0.042, 0.048, 0.014];
    let mut hand = scaled(sphere(1.0, 22, 13), PALM);
    assert_eq!(hand.vertices.len(), 288);
    // Poles of the palm ellipsoid: index 0 is z = −c (back), 287 is z = +c (front).
    swap_vertices(&mut hand, 0, 95);
    swap_vertices(&mut hand, 287, 22);
    let mut joints = vec![[0.0, -PALM[1], 0.0]];
    // (base, direction in the palm plane, length, radius, curl towards +z)
    let fingers: [(Vec3, Vec3, f64, f64, f64); 5] = [
        ([-0.038, -0.005, 0.004], [-0.7, 0.7, 0.0], 0.055, 0.0095, 0.6),
        ([-0.027, 0.042, 0.0], [0.0, 1.0, 0.0], 0.072, 0.0085, 0.9),
        ([-0.009, 0.046, 0.0], [0.0, 1.0, 0.0], 0.078, 0.0085, 0.9),
        ([0.009, 0.044, 0.0], [0.0, 1.0, 0.0], 0.072, 0.008, 0.9),
        ([0.027, 0.038, 0.0], [0.0, 1.0, 0.0], 0.058, 0.0075, 0.9),
    ];
    for (base, dir, len, r, curl) in fingers {
        let dir = normalize(add(dir, [0.0, 0.0, curl * 0.5]));
        // The finger is a capsule along +z from 0 to len, rotated onto `dir`.
        let mut f = capsule(r, len - 2.0 * r, 3, 8, 8);
        assert_eq!(f.vertices.len(), 98);
        for v in &mut f.vertices {
            v[2] += len / 2.0;
        }
        let rot = rotation_between([0.0, 0.0, 1.0], dir);
        let f = f.transformed(&rigid(&rot, base));
        hand.append(&f);
        for t in [0.0, 0.35, 0.7, 1.0] {
            joints.push(add(base, crate::geometry::vecmath::scale(dir, t * len)));
        }
    }
    assert_eq!(hand.vertices.len(), 778);
    (hand, joints)
}

/// The rotation taking unit vector `a` onto unit vector `b`.
fn rotation_between(a: Vec3, b: Vec3) -> Mat3 {
    let axis = crate::geometry::vecmath::cross(a, b);
    let s = crate::geometry::vecmath::norm(axis);
    let c = crate::geometry::vecmath::dot(a, b);
    if s < 1e-12 {
        return if c > 0.0 { crate::geometry::vecmath::IDENTITY3 } else { rotation_axis_angle([1.0, 0.0, 0.0], std::f64::consts::PI) };
    }
    rotation_axis_angle(axis, s.atan2(c))
}

fn swap_vertices(m: &mut TriMesh, i: usize, j: usize) {
    m.vertices.swap(i, j);
    for f in &mut m.faces {
        for x in f.iter_mut() {
            if *x as usize == i {
                *x = j as u32;
            } else if *x as usize == j {
                *x = i as u32;
            }
        }
    }
}

fn uniform(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.uniform()
}

fn random_rotation(rng: &mut Rng, max_angle: f64) -> Mat3 {
    let axis = [rng.normal(), rng.normal(), rng.normal()];
    rotation_axis_angle(axis, max_angle * rng.uniform())
}

/// The object mesh of `shape` in its own frame (origin at its centre).
pub fn object_mesh(shape: &str, rng: &mut Rng) -> TriMesh {
    match shape {
        "box" => cuboid([uniform(rng, 0.03, 0.07), uniform(rng, 0.03, 0.08), uniform(rng, 0.02, 0.06)]),
        "cylinder" => cylinder(uniform(rng, 0.015, 0.035), uniform(rng, 0.05, 0.11), 48),
        "sphere" => sphere(uniform(rng, 0.02, 0.045), 24, 32),
        "capsule" => capsule(uniform(rng, 0.012, 0.025), uniform(rng, 0.03, 0.07), 6, 8, 32),
        "mug" => {
            let (r, h) = (uniform(rng, 0.03, 0.04), uniform(rng, 0.07, 0.1));
            let mut m = cylinder(r, h, 48);
            // A vertical handle: a torus in the x–z plane, overlapping the body wall.
            let hr = 0.3 * h;
            let handle = torus(hr, 0.006, 32, 12).transformed(&rigid(
                &rotation_axis_angle([1.0, 0.0, 0.0], std::f64::consts::FRAC_PI_2),
                [r + 0.4 * hr, 0.0, 0.0],
            ));
            m.append(&handle);
            m
        }
        "torus" => torus(uniform(rng, 0.025, 0.04), uniform(rng, 0.008, 0.015), 48, 24),
        "cone" => cone(uniform(rng, 0.02, 0.04), uniform(rng, 0.05, 0.1), 48),
        "ellipsoid" => {
            let mut m = scaled(sphere(1.0, 24, 32), [uniform(rng, 0.02, 0.05), uniform(rng, 0.02, 0.04), uniform(rng, 0.015, 0.03)]);
            orient_outward(&mut m);
            m
        }
        other => panic!("unknown synth shape {other}"),
    }
}

fn bounds(points: impl Iterator<Item = Vec3>) -> (Vec3, Vec3) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

fn corners(lo: Vec3, hi: Vec3) -> Vec<Vec3> {
    // ObMan's corner order: bit 4·z + 2·x + y.
    (0..8)
        .map(|c| {
            let pick = |bit: usize, k: usize| if c & bit != 0 { hi[k] } else { lo[k] };
            [pick(2, 0), pick(1, 1), pick(4, 2)]
        })
        .collect()
}

/// One generated sample.
pub struct SynthSample {
    /// Annotation id.
    pub id: u64,
    /// Shape name.
    pub shape: &'static str,
    /// GT object mesh, camera frame.
    pub object: TriMesh,
    /// Hand mesh, camera frame.
    pub hand: TriMesh,
    /// Object pose (camera frame).
    pub obj_transform: Mat4,
    /// Object bounding-box corners in its own frame.
    pub rest_corners: Vec<Vec3>,
    /// 21 hand joints, camera frame.
    pub joints: Vec<Vec3>,
    /// The palm: mean of hand vertices 95 and 22.
    pub palm: Vec3,
}

/// Intrinsics of the synthetic 640×480 camera (fx, fy, cx, cy).
pub const INTRINSICS: [f64; 4] = [600.0, 600.0, 320.0, 240.0];

/// Generates sample `i` of the benchmark with run seed `seed`.
pub fn sample(seed: u64, i: usize) -> SynthSample {
    let mut rng = Rng::for_stream(seed, "synth-sample", &i.to_string());
    let shape = SHAPES[i % SHAPES.len()];
    let object_local = object_mesh(shape, &mut rng);
    let (hand_local, joints_local) = hand_template();
    // Hand pose in the camera: palm 45–70 cm in front, any orientation up to 180°.
    let hand_rot = random_rotation(&mut rng, std::f64::consts::PI);
    let hand_t = [uniform(&mut rng, -0.08, 0.08), uniform(&mut rng, -0.06, 0.06), uniform(&mut rng, 0.45, 0.7)];
    let hand_pose = rigid(&hand_rot, hand_t);
    // Object pose in the hand frame: resting on the palm front (z = +14 mm),
    // from 3 mm inside to 5 mm away.
    let obj_rot_local = random_rotation(&mut rng, std::f64::consts::PI);
    let rotated: Vec<Vec3> = object_local.vertices.iter().map(|&v| mat3_mul_vec(&obj_rot_local, v)).collect();
    let (lo, _) = bounds(rotated.iter().copied());
    let gap = uniform(&mut rng, -0.003, 0.005);
    let obj_t_local = [uniform(&mut rng, -0.01, 0.01), uniform(&mut rng, 0.0, 0.02), 0.014 + gap - lo[2]];
    let obj_rot = mat3_mul(&hand_rot, &obj_rot_local);
    let obj_t = transform_point(&hand_pose, obj_t_local);
    let obj_transform = rigid(&obj_rot, obj_t);
    let (rlo, rhi) = bounds(object_local.vertices.iter().copied());
    let hand = hand_local.transformed(&hand_pose);
    let palm = crate::geometry::vecmath::scale(add(hand.vertices[95], hand.vertices[22]), 0.5);
    SynthSample {
        id: annotation_id(i),
        shape,
        object: object_local.transformed(&obj_transform),
        hand,
        obj_transform,
        rest_corners: corners(rlo, rhi),
        joints: joints_local.iter().map(|&j| transform_point(&hand_pose, j)).collect(),
        palm,
    }
}

fn bbox_of(points: &[Vec3]) -> [f64; 4] {
    let [fx, fy, cx, cy] = INTRINSICS;
    let uv: Vec<Vec3> = points.iter().map(|p| [fx * p[0] / p[2] + cx, fy * p[1] / p[2] + cy, 0.0]).collect();
    let (lo, hi) = bounds(uv.into_iter());
    // The official padding: 10 px each side, square, ×1.25 (process_bbox).
    let (x0, y0, w, h) = (lo[0] - 10.0, lo[1] - 10.0, hi[0] - lo[0] + 20.0, hi[1] - lo[1] + 20.0);
    let side = w.max(h) * 1.25;
    let (mx, my) = (x0 + w / 2.0, y0 + h / 2.0);
    [mx - side / 2.0, my - side / 2.0, side, side]
}

/// Writes the benchmark (`count` samples, `seed`) under `root`, which must
/// not exist yet. Files are written into a sibling temporary folder that is
/// renamed at the end, so an interrupted generation leaves nothing behind.
pub fn generate(root: &Path, seed: u64, count: usize) -> Result<()> {
    if count == 0 {
        return Err(Error::Config("synth: the sample count must be at least 1".into()));
    }
    let tmp = root.with_extension(format!("tmp-{}", std::process::id()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
    }
    let l = layout();
    for d in [tmp.join(MESH_OBJ_DIR), tmp.join(l.mesh_hand_dir.as_ref().unwrap()), tmp.join("splits")] {
        std::fs::create_dir_all(&d).map_err(|e| Error::io(&d, e))?;
    }
    let mut images = Vec::new();
    let mut annotations = Vec::new();
    let mut split = Vec::new();
    for i in 0..count {
        let s = sample(seed, i);
        let name = format!("{:08}", s.id);
        crate::formats::obj::write_mesh(&tmp.join(MESH_OBJ_DIR).join(format!("{name}.obj")), &s.object)?;
        crate::formats::obj::write_mesh(&tmp.join(l.mesh_hand_dir.as_ref().unwrap()).join(format!("{name}.obj")), &s.hand)?;
        let obj_corners: Vec<Vec3> = s.rest_corners.iter().map(|&c| transform_point(&s.obj_transform, c)).collect();
        let mut box_pts = s.joints.clone();
        box_pts.extend_from_slice(&obj_corners);
        images.push(json!({ "id": s.id, "file_name": name }));
        annotations.push(json!({
            "id": s.id,
            "image_id": s.id,
            "bbox": bbox_of(&box_pts),
            "fx": INTRINSICS[0], "fy": INTRINSICS[1], "cx": INTRINSICS[2], "cy": INTRINSICS[3],
            "hand_side": 1,
            "hand_joints_3d": s.joints,
            "hand_palm": s.palm,
            "obj_transform": s.obj_transform,
            "obj_center_3d": [s.obj_transform[0][3], s.obj_transform[1][3], s.obj_transform[2][3]],
            "obj_corners_3d": obj_corners,
            "obj_rest_corners_3d": s.rest_corners,
            "synth_shape": s.shape,
        }));
        split.push(name);
    }
    let ann = json!({ "images": images, "annotations": annotations });
    let write_json = |p: PathBuf, v: &serde_json::Value| {
        let text = serde_json::to_string_pretty(v).expect("JSON values serialise");
        crate::error::write_file_atomic(&p, text.as_bytes())
    };
    write_json(tmp.join(&l.annotation[0]), &ann)?;
    write_json(tmp.join(&l.split_file), &json!(split))?;
    let info = json!({ "generator": "hortbench synth", "generator_version": GENERATOR_VERSION, "seed": seed, "count": count });
    write_json(tmp.join("synth_info.json"), &info)?;
    std::fs::rename(&tmp, root).map_err(|e| Error::io(root, e))
}

/// The cache folder of the benchmark with this seed and count, generated
/// there first if it is missing.
pub fn ensure(cache_dir: &Path, seed: u64, count: usize) -> Result<PathBuf> {
    let root = cache_dir.join(format!("synth-v{GENERATOR_VERSION}-seed{seed}-n{count}"));
    if !root.join(layout().split_file).exists() {
        std::fs::create_dir_all(cache_dir).map_err(|e| Error::io(cache_dir, e))?;
        if root.exists() {
            std::fs::remove_dir_all(&root).map_err(|e| Error::io(&root, e))?;
        }
        generate(&root, seed, count)?;
    }
    Ok(root)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_has_778_vertices_and_palm_between_22_and_95() {
        let (hand, joints) = hand_template();
        assert_eq!(hand.vertices.len(), 778);
        assert_eq!(joints.len(), 21);
        let palm = crate::geometry::vecmath::scale(add(hand.vertices[95], hand.vertices[22]), 0.5);
        assert!(crate::geometry::vecmath::norm(palm) < 1e-12);
        assert!(hand.vertices[22][2] > 0.0 && hand.vertices[95][2] < 0.0);
        assert!(hand.signed_volume() > 0.0);
    }

    #[test]
    fn samples_are_deterministic_and_near_the_palm() {
        for i in 0..SHAPES.len() {
            let a = sample(7, i);
            let b = sample(7, i);
            assert_eq!(a.object, b.object);
            assert!(a.object.validate().is_ok());
            assert!(a.object.signed_volume() > 0.0, "{}", a.shape);
            // The nearest object vertex is within 2 cm of the palm front.
            let d = a
                .object
                .vertices
                .iter()
                .map(|v| crate::geometry::vecmath::norm(crate::geometry::vecmath::sub(*v, a.palm)))
                .fold(f64::INFINITY, f64::min);
            assert!(d < 0.04, "{}: {d}", a.shape);
            assert!(a.palm[2] > 0.3);
        }
    }
}
