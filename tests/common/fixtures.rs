//! Tiny dataset fixtures in the exact on-disk formats of the raw releases and
//! of the official HORT layout, written from one synthetic "truth" sample
//! (camera frame, OpenCV axes, metres) by code independent of the loaders:
//! each writer applies the dataset's forward conventions (OpenGL frames,
//! object scale, MANO joint order), the loaders must undo them.
#![allow(dead_code)]

use hortbench::datasets::synth::{SynthSample, sample};
use hortbench::formats::obj::write_mesh;
use hortbench::formats::pickle::writer::{PyObj, Style, write};
use hortbench::geometry::TriMesh;
use serde_json::json;
use std::path::Path;

pub type V3 = [f64; 3];
pub type M3 = [[f64; 3]; 3];

pub fn truth(i: usize) -> SynthSample {
    sample(77, i)
}

pub fn rot(m: &[[f64; 4]; 4]) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| m[i][j]))
}
pub fn tr(m: &[[f64; 4]; 4]) -> V3 {
    [m[0][3], m[1][3], m[2][3]]
}
pub fn mv(r: &M3, v: V3) -> V3 {
    std::array::from_fn(|i| (0..3).map(|k| r[i][k] * v[k]).sum())
}
pub fn mt(r: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| r[j][i]))
}
pub fn mm(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}
pub fn gl(v: V3) -> V3 {
    [v[0], -v[1], -v[2]]
}
pub const C: M3 = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];

/// Axis-angle of a rotation matrix (log map), for writing `objRot`.
pub fn axis_angle(r: &M3) -> V3 {
    let c = ((r[0][0] + r[1][1] + r[2][2] - 1.0) / 2.0).clamp(-1.0, 1.0);
    let th = c.acos();
    if th < 1e-12 {
        return [0.0; 3];
    }
    let w = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]];
    let s = th.sin();
    if s.abs() > 1e-6 {
        return w.map(|x| x * th / (2.0 * s));
    }
    // θ ≈ π: axis from the diagonal.
    let a = [((r[0][0] + 1.0) / 2.0).max(0.0).sqrt(), ((r[1][1] + 1.0) / 2.0).max(0.0).sqrt(), ((r[2][2] + 1.0) / 2.0).max(0.0).sqrt()];
    let mut a = a;
    if r[0][1] < 0.0 { a[1] = -a[1]; }
    if r[0][2] < 0.0 { a[2] = -a[2]; }
    a.map(|x| x * th)
}

fn f32s(points: &[V3]) -> Vec<f32> {
    points.iter().flat_map(|p| p.map(|x| x as f32)).collect()
}

fn write_json(path: &Path, v: &serde_json::Value) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, serde_json::to_string_pretty(v).unwrap()).unwrap();
}

fn mesh_in(frame: &TriMesh, f: impl Fn(V3) -> V3) -> TriMesh {
    TriMesh { vertices: frame.vertices.iter().map(|&v| f(v)).collect(), faces: frame.faces.clone() }
}

pub fn palm(h: &TriMesh) -> V3 {
    std::array::from_fn(|k| (h.vertices[95][k] + h.vertices[22][k]) / 2.0)
}

/// HORT order → MANO joint order (the inverse of the official reorder).
pub const MANO_TO_HORT: [usize; 21] = [0, 13, 14, 15, 16, 1, 2, 3, 17, 4, 5, 6, 18, 10, 11, 12, 19, 7, 8, 9, 20];

// ---------------------------------------------------------------- ObMan

pub const OBMAN_IDS: [&str; 2] = ["00000003", "00000007"];
/// The fixture's ShapeNet model ids: 30 and 31 hex digits, as some real
/// ObMan models have (shapenet_grasps_splits.csv), not the usual 32.
pub const OBMAN_MODEL_IDS: [&str; 2] = ["0a1b2c3d4e5f60718293a4b5c6d7e8", "f0e1d2c3b4a5968778695a4b3c2d1e0"];
pub const OBMAN_SCALE: f64 = 0.85;

/// Writes the same samples as an ObMan release (`raw`) and in the official layout (`official`).
pub fn obman(raw: &Path, official: &Path) {
    let mut anns = Vec::new();
    let mut images = Vec::new();
    for (k, id) in OBMAN_IDS.iter().enumerate() {
        let s = truth(k);
        let (r, t) = (rot(&s.obj_transform), tr(&s.obj_transform));
        // Model frame: v_cv = σ·R·m + t.
        let model = mesh_in(&s.object, |v| {
            let d = [v[0] - t[0], v[1] - t[1], v[2] - t[2]];
            mv(&mt(&r), d).map(|x| x / OBMAN_SCALE)
        });
        let (class, model_id) = ("02876657", OBMAN_MODEL_IDS[k].to_string());
        let mdir = raw.join("ShapeNetCore.v2").join(class).join(&model_id).join("models");
        std::fs::create_dir_all(&mdir).unwrap();
        write_mesh(&mdir.join("model_normalized.obj"), &model).unwrap();
        // affine_transform (OpenGL) = C·[σR | t].
        let rg = mm(&C, &r);
        let tg = gl(t);
        let mut aff = Vec::new();
        for i in 0..3 {
            for j in 0..3 {
                aff.push((rg[i][j] * OBMAN_SCALE) as f32);
            }
            aff.push(tg[i] as f32);
        }
        aff.extend([0.0f32, 0.0, 0.0, 1.0]);
        let verts_gl: Vec<V3> = s.hand.vertices.iter().map(|&v| gl(v)).collect();
        let joints_gl: Vec<V3> = s.joints.iter().map(|&v| gl(v)).collect();
        let meta = PyObj::str_dict(vec![
            ("side", PyObj::str("right")),
            ("coords_2d", PyObj::f32_array(&[21, 2], &vec![100.0; 42])),
            ("coords_3d", PyObj::f32_array(&[21, 3], &f32s(&joints_gl))),
            ("verts_3d", PyObj::f32_array(&[778, 3], &f32s(&verts_gl))),
            ("affine_transform", PyObj::f32_array(&[4, 4], &aff)),
            ("obj_scale", PyObj::Float(OBMAN_SCALE)),
            ("obj_path", PyObj::str(&format!("/sequoia/data2/dataset/shapenet/ShapeNetCore.v2/{class}/{model_id}/models/model_normalized.pkl"))),
            ("class_id", PyObj::str(class)),
            ("sample_id", PyObj::str(&model_id)),
            ("pca_pose", PyObj::f64_array(&[45], &[0.1; 45])),
            ("hand_pose", PyObj::float_list(&[0.05; 48])),
            ("depth_min", PyObj::f32_scalar(0.9)),
            ("depth_max", PyObj::f32_scalar(0.4)),
            ("obj_visibility_ratio", PyObj::f64_scalar(0.7)),
            ("z", PyObj::Float(0.6)),
        ]);
        let mdir = raw.join("test/meta");
        std::fs::create_dir_all(&mdir).unwrap();
        std::fs::write(mdir.join(format!("{id}.pkl")), write(&meta, Style::Py3Protocol3)).unwrap();

        // Official layout, straight from the truth.
        let n: u64 = id.parse().unwrap();
        images.push(json!({"id": n, "file_name": id}));
        anns.push(json!({
            "id": n, "image_id": n, "bbox": [0, 0, 256, 256],
            "hand_joints_3d": s.joints, "hand_palm": palm(&s.hand),
            "obj_transform": s.obj_transform,
        }));
        for (dir, m) in [("data/test/mesh_obj", &s.object), ("data/test/mesh_hand", &s.hand)] {
            std::fs::create_dir_all(official.join(dir)).unwrap();
            write_mesh(&official.join(dir).join(format!("{id}.obj")), m).unwrap();
        }
    }
    write_json(&official.join("data/obman_test.json"), &json!({"images": images, "annotations": anns}));
    write_json(&official.join("splits/test_6k.json"), &json!(OBMAN_IDS));
}

// ---------------------------------------------------------------- HO3D

/// evaluation.txt frames; the frame list (HORT's test_s1.json) keeps 1 and 2.
pub const HO3D_FRAMES: [&str; 3] = ["MC1/0000", "MC1/0005", "SM2/0003"];
pub const HO3D_MODELS: [&str; 3] = ["003_cracker_box", "006_mustard_bottle", "025_mug"];
pub const HO3D_K: [f64; 9] = [614.6, 0.0, 320.2, 0.0, 614.9, 241.7, 0.0, 0.0, 1.0];

/// The official crop box rule, written out independently of the loader.
pub fn ho3d_bbox(joints_cv: &[V3], corners_cv: &[V3]) -> [f64; 4] {
    let k = HO3D_K;
    let pix = |p: &V3| [p[0] / (p[2] + 1e-8) * k[0] + k[2], p[1] / (p[2] + 1e-8) * k[4] + k[5]];
    let pts: Vec<[f64; 2]> = joints_cv.iter().chain(corners_cv).map(pix).collect();
    let x0 = pts.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let y0 = pts.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let x1 = pts.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
    let y1 = pts.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
    let (w, h) = (x1 - x0 + 20.0, y1 - y0 + 20.0);
    let (cx, cy) = (x0 - 10.0 + w / 2.0, y0 - 10.0 + h / 2.0);
    let side = w.max(h) * 1.25;
    [cx - side / 2.0, cy - side / 2.0, side, side]
}

pub fn ho3d(raw: &Path, official: &Path) {
    let mut lines = String::new();
    let (mut xyz, mut verts) = (Vec::new(), Vec::new());
    let mut images = Vec::new();
    let mut anns = Vec::new();
    for (k, f) in HO3D_FRAMES.iter().enumerate() {
        lines.push_str(f);
        lines.push('\n');
        let s = truth(k + 3);
        let (r, t) = (rot(&s.obj_transform), tr(&s.obj_transform));
        let model = mesh_in(&s.object, |v| mv(&mt(&r), [v[0] - t[0], v[1] - t[1], v[2] - t[2]]));
        for root in [raw.join("models"), official.join("data/models")] {
            std::fs::create_dir_all(root.join(HO3D_MODELS[k])).unwrap();
            write_mesh(&root.join(HO3D_MODELS[k]).join("textured_simple.obj"), &model).unwrap();
        }
        let corners_rest = s.rest_corners.clone();
        let corners_cv: Vec<V3> = corners_rest.iter().map(|&c| { let p = mv(&r, c); [p[0] + t[0], p[1] + t[1], p[2] + t[2]] }).collect();
        let mut joints_mano = vec![[0.0; 3]; 21];
        for (h, &m) in MANO_TO_HORT.iter().enumerate() {
            joints_mano[m] = gl(s.joints[h]);
        }
        xyz.push(json!(joints_mano));
        verts.push(json!(s.hand.vertices.iter().map(|&v| gl(v)).collect::<Vec<_>>()));
        let (seq, frame) = f.split_once('/').unwrap();
        let rg = mm(&C, &r);
        let meta = PyObj::str_dict(vec![
            ("objRot", PyObj::f64_array(&[3, 1], &axis_angle(&rg))),
            ("objTrans", PyObj::f64_array(&[3], &gl(t))),
            ("handJoints3D", PyObj::f32_array(&[3], &f32s(&[gl(s.joints[0])]))),
            ("handBoundingBox", PyObj::float_list(&[10.0, 20.0, 200.0, 220.0])),
            ("camMat", PyObj::f64_array(&[3, 3], &HO3D_K)),
            ("objName", PyObj::str(HO3D_MODELS[k])),
            ("objLabel", PyObj::Int(k as i64)),
            ("objCorners3D", PyObj::f64_array(&[8, 3], &corners_cv.iter().flat_map(|&c| gl(c)).collect::<Vec<_>>())),
            ("objCorners3DRest", PyObj::f64_array(&[8, 3], &corners_rest.iter().flatten().copied().collect::<Vec<_>>())),
        ]);
        let dir = raw.join("evaluation").join(seq).join("meta");
        std::fs::create_dir_all(&dir).unwrap();
        // One frame as a Python-2 pickle (latin-1 strings), the others Python 3.
        let style = if k == 1 { Style::Py2Protocol2 } else { Style::Py3Protocol3 };
        std::fs::write(dir.join(format!("{frame}.pkl")), write(&meta, style)).unwrap();
        if k >= 1 {
            // Official annotation ids run over HORT's frame list (frames 1 and 2).
            let aid = (k - 1) as u64;
            let name = format!("evaluation-{seq}-{frame}");
            images.push(json!({"id": aid, "file_name": name}));
            anns.push(json!({
                "id": aid, "image_id": aid,
                "fx": HO3D_K[0], "fy": HO3D_K[4], "cx": HO3D_K[2], "cy": HO3D_K[5],
                "hand_joints_3d": s.joints, "hand_palm": palm(&s.hand),
                "obj_name": HO3D_MODELS[k], "obj_transform": s.obj_transform,
                "obj_center_3d": t, "bbox": ho3d_bbox(&s.joints, &corners_cv),
            }));
        }
    }
    std::fs::create_dir_all(raw).unwrap();
    std::fs::write(raw.join("evaluation.txt"), lines).unwrap();
    write_json(&raw.join("evaluation_xyz.json"), &json!(xyz));
    write_json(&raw.join("evaluation_verts.json"), &json!(verts));
    write_json(&raw.join("test_s1.json"), &json!(["evaluation-MC1-0005", "evaluation-SM2-0003"]));
    write_json(&official.join("data/ho3dv3_test_s1.json"), &json!({"images": images, "annotations": anns}));
    write_json(&official.join("splits/test_s1_1k.json"), &json!(["00000000", "00000001"]));
}

// ---------------------------------------------------------------- MANO

/// Writes a synthetic 778-vertex MANO_RIGHT.pkl / MANO_LEFT.pkl into `dir`.
pub fn mano_dir(dir: &Path) -> hortbench::model::mano::ManoModel {
    use hortbench::model::mano_file::fixture::mini_mano_pickle;
    std::fs::create_dir_all(dir).unwrap();
    for (f, seed) in [("MANO_RIGHT.pkl", 1), ("MANO_LEFT.pkl", 2)] {
        std::fs::write(dir.join(f), mini_mano_pickle(778, seed, Style::Py2Protocol2)).unwrap();
    }
    hortbench::model::mano::ManoModel::load(&dir.join("MANO_RIGHT.pkl"), hortbench::datasets::HandSide::Right).unwrap()
}

/// A JPEG with only its markers (SOI, JFIF APP0, SOF0 of `w`×`h`, EOI):
/// enough for readers of the frame size.
pub fn jpeg_header(w: u16, h: u16) -> Vec<u8> {
    let mut b = vec![0xFF, 0xD8, 0xFF, 0xE0, 0x00, 0x10, b'J', b'F', b'I', b'F', 0, 1, 2, 0, 0, 1, 0, 1, 0, 0];
    b.extend([0xFF, 0xC0, 0x00, 0x11, 0x08]);
    b.extend(h.to_be_bytes());
    b.extend(w.to_be_bytes());
    b.extend([3, 1, 0x22, 0, 2, 0x11, 1, 3, 0x11, 1, 0xFF, 0xD9]);
    b
}

// ---------------------------------------------------------------- MOW

pub const MOW_IDS: [&str; 2] = ["mug_v_AbCdEfGhIjK_frame000010", "bottle_v_ZyXwVuTsRqP_frame000123"];

fn py2_json(v: &serde_json::Value) -> String {
    // Python 2 json.dumps(indent=4, separators=(', ', ': ')): a space after
    // every comma, so lines end in "," + space.
    let mut out = Vec::new();
    let fmt = serde_json::ser::PrettyFormatter::with_indent(b"    ");
    let mut ser = serde_json::Serializer::with_formatter(&mut out, fmt);
    serde::Serialize::serialize(v, &mut ser).unwrap();
    String::from_utf8(out).unwrap().replace(",\n", ", \n")
}

/// The official MOW object recipe, step by step as `cocoify_mow.py` does it.
pub fn mow_posed(raw: &[V3], r: &[f64; 9], t: V3, s: f64) -> Vec<V3> {
    let mut v: Vec<V3> = raw.to_vec();
    let lo: V3 = std::array::from_fn(|k| v.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min));
    v.iter_mut().for_each(|p| (0..3).for_each(|k| p[k] -= lo[k]));
    let amax = v.iter().flatten().fold(0.0f64, |a, &x| a.max(x.abs()));
    v.iter_mut().for_each(|p| (0..3).for_each(|k| p[k] = p[k] / amax * 2.0));
    let hi: V3 = std::array::from_fn(|k| v.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max));
    v.iter_mut().for_each(|p| (0..3).for_each(|k| p[k] -= hi[k] / 2.0));
    let n = v.len() as f64;
    let mean: V3 = std::array::from_fn(|k| v.iter().map(|p| p[k]).sum::<f64>() / n);
    v.iter_mut().for_each(|p| (0..3).for_each(|k| p[k] -= mean[k]));
    v.iter_mut().for_each(|p| p[1] = -p[1]);
    v.iter().map(|p| std::array::from_fn(|j| ((0..3).map(|k| p[k] * r[3 * k + j]).sum::<f64>() + t[j]) * s)).collect()
}

fn crop(points: &[[f64; 2]]) -> [f64; 4] {
    let x0 = points.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let y0 = points.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let x1 = points.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
    let y1 = points.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
    let (w, h) = (x1 - x0 + 20.0, y1 - y0 + 20.0);
    let (cx, cy) = (x0 - 10.0 + w / 2.0, y0 - 10.0 + h / 2.0);
    let side = w.max(h) * 1.25;
    [cx - side / 2.0, cy - side / 2.0, side, side]
}

/// A MeshLab-style OBJ as the YCB-Video `textured_simple.obj` and MOW
/// models are written (../shared/datasets/real/SOURCES.md): a `####` header
/// with counts, `mtllib ./<name>.mtl`, a (non-unit) `vn` line before every
/// `v`, `v` lines of six numbers (position, colour), the misleading
/// `# N vertices, 0 vertices normals` comment, two blank lines,
/// `usemtl material_0`, `vt` lines interleaved with the faces (each just
/// before the face that first uses it), `v/vt/v` faces, and
/// `# End of File` without a final newline. Corner `c` of face `f` gets the
/// UV label `uv(f, c)` (equal labels share a `vt` line). `unused` are `v`
/// lines (after the others) that no face references.
pub fn meshlab_obj(name: &str, verts: &[V3], faces: &[[u32; 3]], uv: impl Fn(usize, usize) -> u64, unused: &[V3]) -> String {
    use std::fmt::Write as _;
    let n = verts.len() + unused.len();
    let mut s = format!("####\n#\n# OBJ File Generated by Meshlab\n#\n####\n# Object {name}\n#\n# Vertices: {n}\n# Faces: {}\n#\n####\nmtllib ./{name}.mtl\n\n", faces.len());
    for (i, v) in verts.iter().chain(unused).enumerate() {
        let _ = write!(s, "vn {:.6} {:.6} {:.6}\nv {:?} {:?} {:?} 0.752941 0.752941 0.752941\n", 0.2 + i as f64 * 0.01, 0.22, -6.275571, v[0], v[1], v[2]);
    }
    let _ = write!(s, "# {n} vertices, 0 vertices normals\n\n\nusemtl material_0\n");
    let mut vt: std::collections::BTreeMap<u64, usize> = std::collections::BTreeMap::new();
    for (fi, f) in faces.iter().enumerate() {
        let mut corners = Vec::new();
        for (c, &v) in f.iter().enumerate() {
            let label = uv(fi, c);
            let next = vt.len() + 1;
            let t = *vt.entry(label).or_insert_with(|| {
                let _ = writeln!(s, "vt {:.6} {:.6}", (label % 97) as f64 / 97.0, (label % 89) as f64 / 89.0);
                next
            });
            corners.push(format!("{0}/{t}/{0}", v + 1));
        }
        let _ = writeln!(s, "f {}", corners.join(" "));
    }
    s.push_str("# End of File");
    s
}

/// How the MOW fixture writes entry 0's model (the official preprocessing
/// normalises over trimesh's vertex list, which differs from the `v` lines
/// in the last two cases).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MowModel {
    /// `v` and `f` lines only, every vertex used.
    Plain,
    /// One extra `v` line, far away, that no face uses.
    UnusedVertex,
    /// MeshLab style, and every third vertex used with two different `vt`
    /// (a UV seam), so trimesh lists it twice.
    UvSeams,
}

/// Writes a MOW release (2 entries) into `raw`, the official layout into
/// `official`, and the synthetic MANO files into `mano`. Entry 1 has an
/// integer identity hand_R and an integer hand_s, as 197 real entries do.
pub fn mow(raw: &Path, official: &Path, mano: &Path) {
    mow_with(raw, official, mano, MowModel::Plain)
}

/// [`mow`] with entry 0's model written as `style` says; the official layout
/// is what the official preprocessing makes of that file.
pub fn mow_with(raw: &Path, official: &Path, mano: &Path, style: MowModel) {
    use hortbench::model::mano::{ManoOptions, ManoParams};
    let model = mano_dir(mano);
    let (w, h) = (1280u16, 720u16);
    let f = w.max(h) as f64;
    let k = [f, f, f / 2.0, f / 2.0];
    let mut entries = Vec::new();
    let (mut images, mut anns) = (Vec::new(), Vec::new());
    for (i, id) in MOW_IDS.iter().enumerate() {
        let s = truth(i + 6);
        let name = ["mug", "bottle"][i];
        // A raw model in arbitrary units (MeshLab export of the object).
        let raw_mesh = mesh_in(&s.object, |v| [37.0 * v[0] + 3.0, 37.0 * v[1] - 1.0, 37.0 * v[2] + 0.5]);
        let rm = rot(&s.obj_transform);
        let r: [f64; 9] = std::array::from_fn(|q| rm[q / 3][q % 3]);
        let (t, sc) = ([0.02 * i as f64, -0.01, 1.2], 0.3);
        let hand_pose: Vec<f64> = (0..48).map(|q| 0.1 * ((q * 7 + i) % 5) as f64 - 0.2).collect();
        let trans = [0.05, 0.01, 0.9 + 0.1 * i as f64];
        let (hand_r, hand_s): ([f64; 9], f64) =
            if i == 1 { ([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], 2.0) } else { ([0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0], 1.85) };
        let hand_t = [0.01, 0.02, 0.03];
        let out = model
            .forward(
                &ManoParams::from_pose_coeffs(&hand_pose, [0.0; 10], trans).unwrap(),
                &ManoOptions { use_pca: false, flat_hand_mean: false, center_idx: Some(0) },
            )
            .unwrap();
        let row = |v: V3| -> V3 { std::array::from_fn(|j| ((0..3).map(|q| v[q] * hand_r[3 * q + j]).sum::<f64>() + hand_t[j]) * hand_s) };
        let hverts: Vec<V3> = out.verts.iter().map(|&v| row(v)).collect();
        let hjoints: Vec<V3> = out.joints.iter().map(|&v| row(v)).collect();
        // trimesh's vertex list of the model file: one entry per distinct
        // (v, vt) corner (v = vn index here), used `v` lines only.
        let style = if i == 0 { style } else { MowModel::Plain };
        let seam = |f: usize, c: usize| -> u64 {
            let v = raw_mesh.faces[f][c] as u64;
            if v.is_multiple_of(3) { 2 * v + (f % 2) as u64 } else { 2 * v }
        };
        let corners: Vec<usize> = match style {
            MowModel::UvSeams => {
                let mut labels: Vec<u64> = (0..raw_mesh.faces.len()).flat_map(|f| (0..3).map(move |c| (f, c))).map(|(f, c)| seam(f, c)).collect();
                labels.sort();
                labels.dedup();
                labels.iter().map(|l| (l / 2) as usize).collect()
            }
            _ => (0..raw_mesh.vertices.len()).collect(),
        };
        let listed: Vec<V3> = corners.iter().map(|&v| raw_mesh.vertices[v]).collect();
        let posed_list = mow_posed(&listed, &r, t, sc);
        // Duplicates of a `v` pose to the same point: one per `v` line, as
        // the official export (trimesh, process=True) merges them.
        let mut posed = vec![[0.0; 3]; raw_mesh.vertices.len()];
        for (&v, p) in corners.iter().zip(&posed_list) {
            posed[v] = *p;
        }
        let posed_mesh = TriMesh { vertices: posed.clone(), faces: raw_mesh.faces.iter().map(|f| [f[2], f[1], f[0]]).collect() };
        let proj = |p: &V3| [k[0] * p[0] / p[2] + k[2], k[1] * p[1] / p[2] + k[3]];
        let pts: Vec<[f64; 2]> = hverts.iter().chain(&posed).map(proj).collect();
        let hand_r_json = if i == 1 { json!([1, 0, 0, 0, 1, 0, 0, 0, 1]) } else { json!(hand_r) };
        let hand_s_json = if i == 1 { json!(2) } else { json!(hand_s) };
        let mut e = serde_json::Map::new();
        for (key, v) in [
            ("state", json!("done")), ("hand_t", json!(hand_t)), ("queue_id", json!("queue-0")),
            ("hand_pose", json!(hand_pose)), ("s", json!(sc)), ("hand_R", hand_r_json), ("hand_s", hand_s_json),
            ("image_id", json!(id)), ("obj_url", json!(format!("http://example.invalid/models/{id}.obj"))),
            ("R", json!(r)), ("t", json!(t)), ("obj_name", json!(name)), ("trans", json!(trans)),
        ] {
            e.insert(key.into(), v);
        }
        entries.push(serde_json::Value::Object(e));
        std::fs::create_dir_all(raw.join("models")).unwrap();
        std::fs::create_dir_all(raw.join("images")).unwrap();
        let model_path = raw.join("models").join(format!("{id}.obj"));
        match style {
            MowModel::Plain => write_mesh(&model_path, &raw_mesh).unwrap(),
            MowModel::UnusedVertex => {
                let text = hortbench::formats::obj::mesh_to_string(&raw_mesh);
                std::fs::write(&model_path, format!("v 500.0 -400.0 300.0\n{}", shift_faces(&text, 1))).unwrap();
            }
            MowModel::UvSeams => std::fs::write(&model_path, meshlab_obj(name, &raw_mesh.vertices, &raw_mesh.faces, seam, &[])).unwrap(),
        }
        std::fs::write(raw.join("images").join(format!("{id}.jpg")), jpeg_header(w, h)).unwrap();

        images.push(json!({"id": i, "file_name": id}));
        let obj_transform = [
            [r[0] * sc, r[1] * sc, r[2] * sc, t[0] * sc],
            [r[3] * sc, r[4] * sc, r[5] * sc, t[1] * sc],
            [r[6] * sc, r[7] * sc, r[8] * sc, t[2] * sc],
            [0.0, 0.0, 0.0, 1.0],
        ];
        anns.push(json!({
            "id": i, "image_id": i, "fx": k[0], "fy": k[1], "cx": k[2], "cy": k[3],
            "hand_palm": std::array::from_fn::<f64, 3, _>(|q| (hverts[95][q] + hverts[22][q]) / 2.0),
            "hand_joints_3d": hjoints, "hand_verts_3d": hverts, "obj_name": name,
            "obj_transform": obj_transform, "obj_center_3d": [t[0] * sc, t[1] * sc, t[2] * sc], "bbox": crop(&pts),
        }));
        for dir in ["data/mesh_obj", "data/mesh_hand"] {
            std::fs::create_dir_all(official.join(dir)).unwrap();
        }
        write_mesh(&official.join("data/mesh_obj").join(format!("{id}.obj")), &posed_mesh).unwrap();
        write_mesh(&official.join("data/mesh_hand").join(format!("{id}.obj")), &TriMesh { vertices: hverts, faces: model.faces.clone() }).unwrap();
    }
    std::fs::write(raw.join("poses.json"), py2_json(&json!(entries))).unwrap();
    write_json(&official.join("data/mow_test_s0.json"), &json!({"images": images, "annotations": anns}));
    write_json(&official.join("splits/test_s0_1k.json"), &json!(["00000000", "00000001"]));
}

/// OBJ text with every face index raised by `k` (for `v` lines inserted first).
fn shift_faces(text: &str, k: u32) -> String {
    text.lines()
        .map(|l| match l.strip_prefix("f ") {
            Some(rest) => format!("f {}", rest.split_whitespace().map(|i| (i.parse::<u32>().unwrap() + k).to_string()).collect::<Vec<_>>().join(" ")),
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

// ---------------------------------------------------------------- DexYCB

pub const DEX_SEQ: &str = "20200820_135508";
pub const DEX_K: [f64; 4] = [613.0, 612.0, 313.0, 245.0];

fn f32r(x: f64) -> f64 {
    x as f32 as f64
}

fn npz_f32(shape: &[usize], v: &[f64]) -> hortbench::formats::array::NdArray {
    use hortbench::formats::array::{ArrayData, NdArray};
    NdArray::new(shape.to_vec(), ArrayData::F32(v.iter().map(|&x| x as f32).collect())).unwrap()
}

/// What each (camera, frame) of the fixture sequence holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DexCase {
    /// Hand touching the object, joints inside: kept by the s0 test rule.
    Kept,
    /// Object 20 cm away from the hand: removed by the 5 mm rule.
    Far,
    /// A 2D joint outside the image: removed.
    Outside,
    /// No hand (all −1 joints, zero pose): removed.
    NoHand,
    /// The closest object vertex 3e-8 m beyond the 5 mm rule, measured as
    /// the official code does (float32 hand vertices, float64 posed object
    /// vertices); rounding the object vertices to float32 too brings it
    /// within 5 mm. Removed.
    JustOver,
}

/// The (camera, frame) of the [`DexCase::JustOver`] frame.
pub const DEX_JUST_OVER: (usize, usize) = (4, 0);

/// The case of camera `c`, frame `f` (frames 0 and 5 are the ones with labels).
pub fn dex_case(c: usize, f: usize) -> DexCase {
    match (c, f) {
        (0, 0) | (2, 0) | (2, 5) | (3, 5) => DexCase::Kept,
        (0, 5) => DexCase::Far,
        (1, 0) => DexCase::Outside,
        DEX_JUST_OVER => DexCase::JustOver,
        _ => DexCase::NoHand,
    }
}

/// Writes a DexYCB release (subject 3 with one right-hand s0-test sequence of
/// 6 frames × 8 cameras; subject 4 with a left-hand one) into `raw`, the
/// official s0 layout of the kept frames into `official` and the synthetic
/// MANO files into `mano`. Returns the kept annotation ids.
pub fn dexycb(raw: &Path, official: &Path, mano: &Path) -> Vec<String> {
    use hortbench::datasets::dexycb::{SERIALS, SUBJECTS};
    use hortbench::formats::npz;
        let hand_model = mano_dir(mano);
    std::fs::create_dir_all(raw.join(SUBJECTS[0])).unwrap();
    // Subjects 3..10 (toolkit 2..9): 5 sequences each; the 5th (i % 5 == 4) is the test one.
    for (s, subject) in SUBJECTS.iter().enumerate().skip(2) {
        for q in 0..5 {
            let seq = if q == 4 && s == 2 { DEX_SEQ.to_string() } else { format!("2020{:02}{:02}_10{q}000", s, q + 1) };
            let dir = raw.join(subject).join(&seq);
            std::fs::create_dir_all(&dir).unwrap();
            if q == 4 {
                let (frames, side) = match s {
                    2 => (6, "right"),
                    3 => (1, "left"),
                    _ => (0, "right"),
                };
                let serials: Vec<String> = SERIALS.iter().map(|x| format!("'{x}'")).collect();
                std::fs::write(
                    dir.join("meta.yml"),
                    format!(
                        "serials:\n{}\nnum_frames: {frames}\nextrinsics: '20200820_135000'\nycb_ids:\n- 14\n- 5\nycb_grasp_ind: 1\nmano_sides:\n- {side}\nmano_calib:\n- 20200820-subject-03_{side}\n",
                        serials.iter().map(|x| format!("- {x}")).collect::<Vec<_>>().join("\n")
                    ),
                )
                .unwrap();
            }
        }
    }
    let cal = raw.join("calibration");
    for (c, serial) in SERIALS.iter().enumerate() {
        let d = cal.join("intrinsics");
        std::fs::create_dir_all(&d).unwrap();
        let k = [DEX_K[0] + c as f64, DEX_K[1] + c as f64, DEX_K[2], DEX_K[3]];
        std::fs::write(d.join(format!("{serial}_640x480.yml")), format!("color:\n  fx: {}\n  fy: {}\n  ppx: {}\n  ppy: {}\ndepth:\n  fx: 380.0\n", k[0], k[1], k[2], k[3])).unwrap();
    }
    let betas: [f64; 10] = std::array::from_fn(|i| f32r(0.1 * i as f64 - 0.4));
    for side in ["right", "left"] {
        let d = cal.join(format!("mano_20200820-subject-03_{side}"));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("mano.yml"), format!("betas:\n{}\n", betas.iter().map(|b| format!("- {b}")).collect::<Vec<_>>().join("\n"))).unwrap();
    }
    let d = cal.join("extrinsics_20200820_135000");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("extrinsics.yml"), "extrinsics:\n  '836212060125': !!python/tuple [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0]\nmaster: '840412060917'\n").unwrap();
    // Models: the grasped one (id 5) and another (id 14), object frame.
    let s = truth(9);
    let (r, t) = (rot(&s.obj_transform), tr(&s.obj_transform));
    let ycb = mesh_in(&s.object, |v| mv(&mt(&r), [v[0] - t[0], v[1] - t[1], v[2] - t[2]]));
    for name in ["006_mustard_bottle", "025_mug"] {
        let d = raw.join("models").join(name);
        std::fs::create_dir_all(&d).unwrap();
        // MeshLab style: vn/v interleaved, one vt, v/vt/vn faces.
        let mut text = String::from("####\n# OBJ File Generated by Meshlab\n####\nmtllib ./textured_simple.obj.mtl\n\n");
        for v in &ycb.vertices {
            text.push_str(&format!("vn 0 0 1\nv {:?} {:?} {:?}\n", v[0], v[1], v[2]));
        }
        text.push_str("vt 0.5 0.5\nusemtl material_0\n");
        for f in &ycb.faces {
            text.push_str(&format!("f {0}/1/{0} {1}/1/{1} {2}/1/{2}\n", f[0] + 1, f[1] + 1, f[2] + 1));
        }
        std::fs::write(d.join("textured_simple.obj"), text).unwrap();
    }
    let (lo, hi) = {
        let lo: V3 = std::array::from_fn(|k| ycb.vertices.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min));
        let hi: V3 = std::array::from_fn(|k| ycb.vertices.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max));
        (lo, hi)
    };
    let corners: Vec<V3> = (0..8).map(|b| [if b & 1 == 0 { lo[0] } else { hi[0] }, if b & 2 == 0 { lo[1] } else { hi[1] }, if b & 4 == 0 { lo[2] } else { hi[2] }]).collect();

    let (mut images, mut anns, mut kept) = (Vec::new(), Vec::new(), Vec::new());
    let dir = raw.join(SUBJECTS[2]).join(DEX_SEQ);
    for (c, serial) in SERIALS.iter().enumerate() {
        let k = [DEX_K[0] + c as f64, DEX_K[1] + c as f64, DEX_K[2], DEX_K[3]];
        let sd = dir.join(serial);
        std::fs::create_dir_all(&sd).unwrap();
        for f in [0usize, 5] {
            let case = dex_case(c, f);
            let mut pose_m = vec![0.0; 51];
            let (mut j3, mut j2) = (vec![-1.0; 63], vec![-1.0; 42]);
            let mut obj = [[0.0; 4]; 3];
            let r_o = rot(&truth(c + f).obj_transform);
            if case != DexCase::NoHand {
                for (i, p) in pose_m.iter_mut().enumerate().take(48) {
                    *p = f32r(0.05 * (((i * 3 + c + f) % 7) as f64 - 3.0));
                }
                pose_m[48..51].copy_from_slice(&[f32r(0.01 * c as f64), f32r(-0.02), f32r(0.6)]);
                let out = model_forward(&hand_model, &pose_m, betas);
                let joints: Vec<V3> = out.1.iter().map(|p| p.map(f32r)).collect();
                for (q, p) in joints.iter().enumerate() {
                    j3[3 * q..3 * q + 3].copy_from_slice(p);
                    let uv = [k[0] * p[0] / p[2] + k[2], k[1] * p[1] / p[2] + k[3]];
                    j2[2 * q] = f32r(if case == DexCase::Outside && q == 4 { 700.0 } else { uv[0] });
                    j2[2 * q + 1] = f32r(uv[1]);
                }
                // Put model vertex 0 2 mm from hand vertex 100 (or 20 cm away).
                let target = out.0[100];
                let place = |gap: V3| {
                    let mut obj = [[0.0; 4]; 3];
                    let v0 = mv(&r_o, ycb.vertices[0]);
                    for i in 0..3 {
                        for j in 0..3 {
                            obj[i][j] = f32r(r_o[i][j]);
                        }
                        obj[i][3] = f32r(target[i] - v0[i] + gap[i]);
                    }
                    obj
                };
                obj = match case {
                    DexCase::Far => place([0.2, 0.0, 0.0]),
                    DexCase::JustOver => just_over(&out.0, &ycb.vertices, &r_o),
                    _ => place([0.002, 0.0, 0.0]),
                };
            }
            let tf = [obj[0], obj[1], obj[2], [0.0, 0.0, 0.0, 1.0]];
            let other = [1.0, 0.0, 0.0, 0.5, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 2.0];
            let pose_y: Vec<f64> = other.iter().copied().chain(obj.iter().flatten().copied()).collect();
            let seg = hortbench::formats::array::NdArray::new(vec![480, 640], hortbench::formats::array::ArrayData::U8(vec![0; 480 * 640])).unwrap();
            let arrays = [
                ("seg", seg),
                ("pose_y", npz_f32(&[2, 3, 4], &pose_y)),
                ("pose_m", npz_f32(&[1, 51], &pose_m)),
                ("joint_3d", npz_f32(&[1, 21, 3], &j3)),
                ("joint_2d", npz_f32(&[1, 21, 2], &j2)),
            ];
            let refs: Vec<(&str, &hortbench::formats::array::NdArray)> = arrays.iter().map(|(n, a)| (*n, a)).collect();
            npz::write(&sd.join(format!("labels_{f:06}.npz")), &refs, c % 2 == 1).unwrap();
            if case == DexCase::Kept {
                let index = c * 6 + f;
                let name = format!("3_{DEX_SEQ}_{serial}_{f}");
                let (verts, _) = model_forward(&hand_model, &pose_m, betas);
                let posed = mesh_in(&ycb, |v| { let p = mv(&rot(&tf), v); [p[0] + tf[0][3], p[1] + tf[1][3], p[2] + tf[2][3]] });
                let mut pts: Vec<[f64; 2]> = j2.chunks(2).map(|u| [u[0], u[1]]).collect();
                pts.extend(corners.iter().map(|&cr| {
                    let p = mv(&rot(&tf), cr);
                    let p = [p[0] + tf[0][3], p[1] + tf[1][3], p[2] + tf[2][3]];
                    [k[0] * p[0] / p[2] + k[2], k[1] * p[1] / p[2] + k[3]]
                }));
                images.push(json!({"id": index, "file_name": name}));
                anns.push(json!({
                    "id": index, "image_id": index, "fx": k[0], "fy": k[1], "cx": k[2], "cy": k[3],
                    "hand_palm": std::array::from_fn::<f64, 3, _>(|q| (verts[95][q] + verts[22][q]) / 2.0),
                    "hand_joints_3d": j3.chunks(3).map(|u| [u[0], u[1], u[2]]).collect::<Vec<_>>(),
                    "hand_trans": &pose_m[48..51], "hand_shapes": betas, "ycb_id": 5,
                    "obj_transform": tf, "obj_center_3d": [tf[0][3], tf[1][3], tf[2][3]], "bbox": crop(&pts),
                }));
                for (d, m) in [("data/mesh_data/mesh_obj", &posed), ("data/mesh_data/mesh_hand", &TriMesh { vertices: verts, faces: hand_model.faces.clone() })] {
                    std::fs::create_dir_all(official.join(d)).unwrap();
                    write_mesh(&official.join(d).join(format!("{name}.obj")), m).unwrap();
                }
                kept.push(format!("{index:08}"));
            }
        }
    }
    kept.sort();
    write_json(&official.join("data/dexycb_test_s0.json"), &json!({"images": images, "annotations": anns}));
    write_json(&official.join("splits/test_s0_5k.json"), &json!(kept));
    kept
}

/// The smallest hand-to-object distance (m), in float64, between `hand`
/// and `obj` as given (brute force).
pub fn min_distance(hand: &[V3], obj: &[V3]) -> f64 {
    obj.iter()
        .flat_map(|o| hand.iter().map(move |h| ((o[0] - h[0]).powi(2) + (o[1] - h[1]).powi(2) + (o[2] - h[2]).powi(2)).sqrt()))
        .fold(f64::INFINITY, f64::min)
}

/// The object pose of the [`DexCase::JustOver`] frame: rotation `r`, and
/// the object pushed away from hand vertex 100 (along hand centroid → that
/// vertex, model vertex `j` as the anchor) until the official distance
/// (float32 hand vertices, float64 object vertices R·v + t with pose_y's
/// float32 R, t) lies in (5 mm, 5 mm + 1e-7 m] while the same distance with
/// the object vertices rounded to float32 is at most 5 mm. Anchors are
/// tried in turn, since the rounding of the closest vertex decides it.
fn just_over(hand: &[V3], model: &[V3], r: &M3) -> [[f64; 4]; 3] {
    let hand32: Vec<V3> = hand.iter().map(|v| v.map(f32r)).collect();
    let n = hand.len() as f64;
    let centroid: V3 = std::array::from_fn(|k| hand.iter().map(|v| v[k]).sum::<f64>() / n);
    let d: V3 = std::array::from_fn(|k| hand[100][k] - centroid[k]);
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    for j in 0..model.len().min(50) {
        let at = |s: f64| {
            let vj = mv(r, model[j]);
            let mut obj = [[0.0; 4]; 3];
            for i in 0..3 {
                for k in 0..3 {
                    obj[i][k] = f32r(r[i][k]);
                }
                obj[i][3] = f32r(hand[100][i] - vj[i] + d[i] / len * s);
            }
            let posed: Vec<V3> = model
                .iter()
                .map(|v| std::array::from_fn(|i| obj[i][0] * v[0] + obj[i][1] * v[1] + obj[i][2] * v[2] + obj[i][3]))
                .collect();
            let rounded: Vec<V3> = posed.iter().map(|v| v.map(f32r)).collect();
            (obj, min_distance(&hand32, &posed), min_distance(&hand32, &rounded))
        };
        // Bisection for a push at 5 mm + 3e-8 m, then a scan of nearby pushes.
        let (mut lo, mut hi) = (0.0, 0.3);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if at(mid).1 < 0.005 + 3e-8 { lo = mid } else { hi = mid }
        }
        for k in 0..40 {
            let (obj, official, rounded) = at(lo + 5e-9 * (k as f64 - 20.0));
            if official > 0.005 + 1e-9 && official <= 0.005 + 1e-7 && rounded <= 0.005 {
                return obj;
            }
        }
    }
    panic!("no object placement 3e-8 m over the 5 mm rule found");
}

/// MANO vertices and joints of a DexYCB `pose_m` (PCA, mean pose added).
fn model_forward(model: &hortbench::model::mano::ManoModel, pose_m: &[f64], betas: [f64; 10]) -> (Vec<V3>, Vec<V3>) {
    use hortbench::model::mano::{ManoOptions, ManoParams};
    let p = ManoParams::from_pose_coeffs(&pose_m[..48], betas, [pose_m[48], pose_m[49], pose_m[50]]).unwrap();
    let out = model.forward(&p, &ManoOptions { use_pca: true, flat_hand_mean: false, center_idx: None }).unwrap();
    (out.verts, out.joints.to_vec())
}

// ------------------------------------------------ DexYCB, one real-style frame

/// The YCB ids of the real Any6D DexYCB frame's sequence, in `pose_y`
/// order (006_mustard_bottle, 007_tuna_fish_can, 024_bowl, 040_large_marker).
pub const DEX_FRAME_YCB_IDS: [u64; 4] = [5, 6, 13, 18];

/// A minimal DexYCB release around one frame's files, for the real frame
/// of ../shared and its fixture twin: every subject folder, subject 3 with
/// five sequences whose fifth (the s0-test one) has `meta.yml` (the four
/// objects, grasping the first, right hand, one frame), every camera
/// holding `labels` as `labels_000000.npz` and `intrinsics` as its
/// `calibration/intrinsics/<serial>_640x480.yml`, zero betas, and `model`
/// as `models/006_mustard_bottle/textured_simple.obj`. The frame of camera
/// 836212060125 is annotation id 00000000.
pub fn dexycb_one_frame(raw: &Path, labels: &[u8], intrinsics: &[u8], model: &Path) {
    use hortbench::datasets::dexycb::{SERIALS, SUBJECTS};
    for s in SUBJECTS {
        std::fs::create_dir_all(raw.join(s)).unwrap();
    }
    let seq = raw.join(SUBJECTS[2]).join(DEX_SEQ);
    for q in 0..4 {
        std::fs::create_dir_all(raw.join(SUBJECTS[2]).join(format!("20200820_10{q}000"))).unwrap();
    }
    let serials: Vec<String> = SERIALS.iter().map(|x| format!("- '{x}'")).collect();
    let ids: Vec<String> = DEX_FRAME_YCB_IDS.iter().map(|i| format!("- {i}")).collect();
    std::fs::create_dir_all(&seq).unwrap();
    std::fs::write(
        seq.join("meta.yml"),
        format!(
            "serials:\n{}\nnum_frames: 1\nextrinsics: '20200820_135000'\nycb_ids:\n{}\nycb_grasp_ind: 0\nmano_sides:\n- right\nmano_calib:\n- 20200820-subject-03_right\n",
            serials.join("\n"),
            ids.join("\n")
        ),
    )
    .unwrap();
    let intr = raw.join("calibration/intrinsics");
    std::fs::create_dir_all(&intr).unwrap();
    for serial in SERIALS {
        std::fs::create_dir_all(seq.join(serial)).unwrap();
        std::fs::write(seq.join(serial).join("labels_000000.npz"), labels).unwrap();
        std::fs::write(intr.join(format!("{serial}_640x480.yml")), intrinsics).unwrap();
    }
    let m = raw.join("calibration/mano_20200820-subject-03_right");
    std::fs::create_dir_all(&m).unwrap();
    std::fs::write(m.join("mano.yml"), format!("betas:\n{}\n", ["- 0.0"; 10].join("\n"))).unwrap();
    let d = raw.join("models/006_mustard_bottle");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::copy(model, d.join("textured_simple.obj")).unwrap();
}

/// The colour camera of the fixture intrinsics yml ([`dexycb_intrinsics_yml`]).
pub const DEX_FRAME_K: [f64; 4] = [616.25, 616.5, 308.75, 248.5];

/// An intrinsics yml as DexYCB's calibration writes it: `color:` and
/// `depth:` blocks (fx, fy, ppx, ppy), and `extrinsics: !!python/tuple` as a
/// *block* sequence of 12 floats (depth → colour 3×4), ending with "\n".
pub fn dexycb_intrinsics_yml() -> String {
    let [fx, fy, cx, cy] = DEX_FRAME_K;
    let ext = [1.0, 0.002, -0.006, 0.015, -0.002, 1.0, 0.0057, -1.9e-5, 0.006, -0.0057, 1.0, -0.00014];
    format!(
        "color:\n  fx: {fx}\n  fy: {fy}\n  ppx: {cx}\n  ppy: {cy}\ndepth:\n  fx: 596.75\n  fy: 596.75\n  ppx: 320.5\n  ppy: 237.5\nextrinsics: !!python/tuple\n{}\n",
        ext.iter().map(|x| format!("- {x:?}")).collect::<Vec<_>>().join("\n")
    )
}

/// A `labels_%06d.npz` as np.savez_compressed writes DexYCB's (deflated),
/// members in the real order: `seg` |u1 (480, 640) with labels 0, the four
/// object ids and 255; `pose_y` <f4 (4, 3, 4); `pose_m` <f4 (1, 51);
/// `joint_3d` <f4 (1, 21, 3); `joint_2d` <f4 (1, 21, 2). The hand is there
/// but mostly left of the image (joint x from −50 to 13 px), so HORT's s0
/// rule (joints strictly inside) drops the frame. `joint_2d` is `joint_3d`
/// projected with [`DEX_FRAME_K`].
pub fn dexycb_labels_npz(path: &Path) {
    use hortbench::formats::array::{ArrayData, NdArray};
    let mut seg = vec![0u8; 480 * 640];
    for (b, &l) in DEX_FRAME_YCB_IDS.iter().chain(&[255u64]).enumerate() {
        for y in 100 + 40 * b..130 + 40 * b {
            for x in 300..340 {
                seg[y * 640 + x] = l as u8;
            }
        }
    }
    let mut pose_y = Vec::new();
    for i in 0..4 {
        pose_y.extend([1.0, 0.0, 0.0, 0.05 * i as f64, 0.0, 1.0, 0.0, 0.02, 0.0, 0.0, 1.0, 0.8]);
    }
    let mut pose_m: Vec<f64> = (0..48).map(|i| 0.02 * ((i % 7) as f64 - 3.0)).collect();
    pose_m.extend([-0.636, 0.197, 0.988]);
    let [fx, fy, cx, cy] = DEX_FRAME_K;
    let (mut j3, mut j2) = (Vec::new(), Vec::new());
    for q in 0..21 {
        let (u, v, z) = (-50.0 + 3.15 * q as f64, 200.0 + 2.0 * q as f64, 0.95 + 0.002 * q as f64);
        let p = [f32r((u - cx) * z / fx), f32r((v - cy) * z / fy), f32r(z)];
        j3.extend(p);
        j2.extend([f32r(fx * p[0] / p[2] + cx), f32r(fy * p[1] / p[2] + cy)]);
    }
    let arrays = [
        ("seg", NdArray::new(vec![480, 640], ArrayData::U8(seg)).unwrap()),
        ("pose_y", npz_f32(&[4, 3, 4], &pose_y)),
        ("pose_m", npz_f32(&[1, 51], &pose_m)),
        ("joint_3d", npz_f32(&[1, 21, 3], &j3)),
        ("joint_2d", npz_f32(&[1, 21, 2], &j2)),
    ];
    let refs: Vec<(&str, &NdArray)> = arrays.iter().map(|(n, a)| (*n, a)).collect();
    hortbench::formats::npz::write(path, &refs, true).unwrap();
}

/// A JPEG with an EXIF APP1 segment (a little-endian TIFF header with one
/// IFD entry) right after SOI, as camera and Lightroom exports carry.
pub fn with_exif(jpeg: &[u8]) -> Vec<u8> {
    let tiff: [u8; 26] = [b'I', b'I', 42, 0, 8, 0, 0, 0, 1, 0, 0x31, 0x01, 2, 0, 4, 0, 0, 0, b'h', b'b', b'0', 0, 0, 0, 0, 0];
    let mut seg = b"Exif\0\0".to_vec();
    seg.extend(tiff);
    let mut out = jpeg[..2].to_vec();
    out.extend([0xFF, 0xE1]);
    out.extend(((seg.len() + 2) as u16).to_be_bytes());
    out.extend(seg);
    out.extend(&jpeg[2..]);
    out
}

/// A 16×16 baseline JPEG (grey), written by hand: SOI, DQT, SOF0, DHT, SOS
/// with all-zero DC/AC coefficients, EOI.
pub fn tiny_jpeg() -> Vec<u8> {
    let mut j = vec![0xFF, 0xD8];
    // DQT: table 0, all ones.
    j.extend([0xFF, 0xDB, 0x00, 0x43, 0x00]);
    j.extend([1u8; 64]);
    // SOF0: 8-bit, 16×16, 1 component (grey), 1×1 sampling, table 0.
    j.extend([0xFF, 0xC0, 0x00, 0x0B, 0x08, 0x00, 0x10, 0x00, 0x10, 0x01, 0x01, 0x11, 0x00]);
    // DHT DC table 0: one code of length 1 for category 0.
    j.extend([0xFF, 0xC4, 0x00, 0x14, 0x00, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x00]);
    // DHT AC table 0: one code of length 1 for EOB (0x00).
    j.extend([0xFF, 0xC4, 0x00, 0x14, 0x10, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x00]);
    // SOS: 1 component, tables 0/0, spectral 0..63.
    j.extend([0xFF, 0xDA, 0x00, 0x08, 0x01, 0x01, 0x00, 0x00, 0x3F, 0x00]);
    // 4 blocks × (DC code '0' + EOB '0') = 8 zero bits.
    j.push(0x00);
    j.extend([0xFF, 0xD9]);
    j
}
