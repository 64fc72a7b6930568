//! Bad input: every case gives the sample a status with a reason (or, for a
//! broken split, an error naming the file and field), the other samples are
//! still written, and the exit code is 3 (a finished run with failed
//! samples) unless `--allow-failures`; errors exit 2.

mod common;

use common::{cell, hortbench, read};
use hortbench::formats::{npy, ply};
use std::path::{Path, PathBuf};

struct Fixture {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    preds: PathBuf,
    out: PathBuf,
    ids: Vec<String>,
}

/// A 6-sample synth benchmark with one valid camera-frame `.npy` prediction per id
/// (GT vertices of the mesh), to be broken one file at a time.
fn fixture() -> Fixture {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::synth_root(tmp.path(), 6);
    let ids: Vec<String> = serde_json::from_str(&read(&root.join("splits/test.json"))).unwrap();
    let preds = tmp.path().join("preds");
    std::fs::create_dir_all(&preds).unwrap();
    for id in &ids {
        let mesh = hortbench::formats::read_mesh(&root.join("data/mesh_obj").join(format!("{id}.obj"))).unwrap();
        let pts: Vec<[f32; 3]> = mesh.vertices.iter().map(|v| [v[0] as f32, v[1] as f32, v[2] as f32]).collect();
        std::fs::write(preds.join(format!("{id}.npy")), npy::points_to_npy_f32(&pts)).unwrap();
    }
    let out = tmp.path().join("out");
    Fixture { _tmp: tmp, root, preds, out, ids }
}

impl Fixture {
    fn run(&self, extra: &[&str]) -> (i32, String, String) {
        let mut args = vec!["run", "--root", self.root.to_str().unwrap(), "--predictions", self.preds.to_str().unwrap()];
        // --force: each case rescores the same folder after breaking one more file.
        args.extend_from_slice(&["--out", self.out.to_str().unwrap(), "--method", "m", "--gt-points", "3000", "--pred-points", "3000", "--force"]);
        args.extend_from_slice(extra);
        let o = hortbench(&args);
        (o.status.code().unwrap(), String::from_utf8_lossy(&o.stdout).into(), String::from_utf8_lossy(&o.stderr).into())
    }
    fn csv(&self) -> String {
        read(&self.out.join("synth-test/m/per_sample.csv"))
    }
    fn pred(&self, i: usize, ext: &str) -> PathBuf {
        self.preds.join(format!("{}.{ext}", self.ids[i]))
    }
    /// Asserts sample `i` has `status` with a reason containing `needle`, and the others are ok.
    fn expect(&self, i: usize, status: &str, needle: &str) {
        let csv = self.csv();
        for (k, id) in self.ids.iter().enumerate() {
            if k == i {
                assert_eq!(cell(&csv, id, "status"), status, "{csv}");
                let reason = cell(&csv, id, "reason");
                assert!(reason.contains(needle), "reason {reason:?} lacks {needle:?}");
                assert_eq!(cell(&csv, id, "fscore_5mm"), "");
            } else {
                assert_eq!(cell(&csv, id, "status"), "ok", "{id}: {}", cell(&csv, id, "reason"));
            }
        }
    }
}

fn remove(p: &Path) {
    std::fs::remove_file(p).unwrap();
}

#[test]
fn clean_run_exits_zero() {
    let f = fixture();
    let (code, stdout, _) = f.run(&[]);
    assert_eq!(code, 0);
    assert!(stdout.contains("| m |"), "{stdout}");
}

#[test]
fn missing_prediction() {
    let f = fixture();
    remove(&f.pred(2, "npy"));
    let (code, _, stderr) = f.run(&[]);
    assert_eq!(code, 3, "{stderr}");
    f.expect(2, "missing", "no prediction file");
    let (code, _, _) = f.run(&["--allow-failures"]);
    assert_eq!(code, 0);
}

#[test]
fn nan_and_inf_coordinates() {
    let f = fixture();
    std::fs::write(f.pred(1, "npy"), npy::points_to_npy_f32(&[[0.0, 0.0, 0.5], [f32::NAN, 0.0, 0.5]])).unwrap();
    assert_eq!(f.run(&[]).0, 3);
    f.expect(1, "invalid", "non-finite coordinate at point 1");
    std::fs::write(f.pred(1, "npy"), npy::points_to_npy_f32(&[[f32::INFINITY, 0.0, 0.5]])).unwrap();
    f.run(&[]);
    f.expect(1, "invalid", "non-finite coordinate at point 0");
    // Python's json module writes NaN as a bare token.
    remove(&f.pred(1, "npy"));
    std::fs::write(f.pred(1, "json"), r#"{"cam_extr": [[1,0,0],[0,1,0],[0,0,1]], "objtrans": [0,0,0], "pointclouds_up": [[NaN, 0, 0]]}"#).unwrap();
    f.run(&[]);
    f.expect(1, "invalid", "NaN");
}

#[test]
fn empty_cloud() {
    let f = fixture();
    remove(&f.pred(0, "npy"));
    std::fs::write(f.pred(0, "ply"), ply::points_to_ply(&[], None)).unwrap();
    assert_eq!(f.run(&[]).0, 3);
    f.expect(0, "invalid", "empty point cloud");
}

#[test]
fn wrong_shape_in_json() {
    let f = fixture();
    remove(&f.pred(3, "npy"));
    std::fs::write(f.pred(3, "json"), r#"{"cam_extr": [[1,0,0],[0,1,0],[0,0,1]], "objtrans": [0,0], "pointclouds_up": [[0,0,0]]}"#).unwrap();
    assert_eq!(f.run(&[]).0, 3);
    f.expect(3, "invalid", "field `objtrans`: expected 3 numbers, found 2");
    std::fs::write(f.pred(3, "json"), r#"{"cam_extr": [[1,0,0],[0,1,0],[0,0,1]], "objtrans": [0,0,0], "pointclouds_up": [[0,0,0],[1,2]]}"#).unwrap();
    f.run(&[]);
    f.expect(3, "invalid", "field `pointclouds_up[1]`: expected 3 numbers, found 2");
}

#[test]
fn truncated_ply() {
    let f = fixture();
    remove(&f.pred(4, "npy"));
    let bytes = ply::points_to_ply(&[[0.0, 0.0, 0.5]; 100], None);
    std::fs::write(f.pred(4, "ply"), &bytes[..bytes.len() - 30]).unwrap();
    assert_eq!(f.run(&[]).0, 3);
    f.expect(4, "invalid", "truncated");
}

#[test]
fn obj_without_faces() {
    let f = fixture();
    let gt = f.root.join("data/mesh_obj").join(format!("{}.obj", f.ids[5]));
    std::fs::write(&gt, "v 0 0 0.5\nv 0.01 0 0.5\nv 0 0.01 0.5\n").unwrap();
    assert_eq!(f.run(&[]).0, 3);
    f.expect(5, "invalid", "OBJ has no faces");
}

#[test]
fn duplicate_prediction_files() {
    let f = fixture();
    std::fs::copy(f.pred(2, "npy"), f.pred(2, "ply")).unwrap();
    assert_eq!(f.run(&[]).0, 3);
    f.expect(2, "invalid", "duplicate predictions");
}

#[test]
fn duplicate_ids_in_the_split_name_file_and_field() {
    let f = fixture();
    let split = f.root.join("splits/test.json");
    let mut ids = f.ids.clone();
    ids.push(ids[1].clone());
    std::fs::write(&split, serde_json::to_string(&ids).unwrap()).unwrap();
    let (code, _, stderr) = f.run(&[]);
    assert_eq!(code, 2);
    assert!(stderr.contains("splits/test.json") && stderr.contains("field `[6]`") && stderr.contains("duplicate id"), "{stderr}");
}

#[test]
fn unsafe_id_in_the_split_is_rejected() {
    let f = fixture();
    std::fs::write(f.root.join("splits/test.json"), r#"["../../etc/passwd"]"#).unwrap();
    let (code, _, stderr) = f.run(&[]);
    assert_eq!(code, 2);
    assert!(stderr.contains("path separator"), "{stderr}");
}

#[test]
fn malformed_annotation_names_the_field() {
    let f = fixture();
    let p = f.root.join("data/synth_test.json");
    let mut v: serde_json::Value = serde_json::from_str(&read(&p)).unwrap();
    v["annotations"][2]["hand_palm"] = serde_json::json!([0.1, 0.2]);
    std::fs::write(&p, v.to_string()).unwrap();
    // Regression (issue 16, item 9): one malformed annotation used to stop
    // the whole run; now that sample is invalid, naming the file and field.
    let (code, _, stderr) = f.run(&[]);
    assert_eq!(code, 3, "{stderr}");
    let id = v["annotations"][2]["id"].as_u64().map(|n| format!("{n:08}")).unwrap();
    f.expect(f.ids.iter().position(|x| *x == id).unwrap(), "invalid", "annotations[2].hand_palm");
    assert!(cell(&f.csv(), &id, "reason").contains("synth_test.json"));
}

#[test]
fn usage_errors_exit_two() {
    let o = hortbench(&["run", "--no-such-flag"]);
    assert_eq!(o.status.code(), Some(2));
    let o = hortbench(&["run", "--predictor", "nope", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown predictor `nope`"));
}

#[test]
fn extra_prediction_files_are_reported() {
    let f = fixture();
    std::fs::copy(f.pred(0, "npy"), f.preds.join("99999999.npy")).unwrap();
    let (code, _, stderr) = f.run(&[]);
    assert_eq!(code, 0);
    assert!(stderr.contains("1 prediction files have no split id"), "{stderr}");
    assert!(read(&f.out.join("synth-test/m/run.toml")).contains("99999999"));
}
