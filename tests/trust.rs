//! Regression tests of issue 16 ("no silent wrong, stale or lost result"),
//! one or more per numbered item. Each drives the binary as a user does; run
//! with `HORTBENCH_TEST_BIN=<older hortbench>` to see them fail on a build
//! from before the fixes (they did on 1bc3b66, see the closing note).

mod common;

use common::{cell, hortbench, read};
use hortbench::formats::npy;
use hortbench::model::hort::{Checkpoint, HortConfig};
use std::path::PathBuf;
use std::process::Output;

/// A synth benchmark of `n` samples with one camera-frame `.npy` prediction
/// per id (the GT mesh's vertices), in a temporary folder.
struct Bench {
    tmp: tempfile::TempDir,
    root: PathBuf,
    preds: PathBuf,
    ids: Vec<String>,
}

fn bench(n: usize) -> Bench {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::synth_root(tmp.path(), n);
    let ids: Vec<String> = serde_json::from_str(&read(&root.join("splits/test.json"))).unwrap();
    let preds = tmp.path().join("preds");
    std::fs::create_dir_all(&preds).unwrap();
    let b = Bench { tmp, root, preds, ids };
    for i in 0..n {
        b.write_pred(i, [0.0; 3], 1.0);
    }
    b
}

impl Bench {
    fn path(&self, rel: &str) -> PathBuf {
        self.tmp.path().join(rel)
    }
    fn gt(&self, i: usize) -> PathBuf {
        self.root.join("data/mesh_obj").join(format!("{}.obj", self.ids[i]))
    }
    /// Prediction `i`: the GT vertices scaled by `scale` and shifted by `shift` (m).
    fn write_pred(&self, i: usize, shift: [f64; 3], scale: f64) {
        let mesh = hortbench::formats::read_mesh(&self.gt(i)).unwrap();
        let pts: Vec<[f32; 3]> = mesh.vertices.iter().map(|v| std::array::from_fn(|k| (v[k] * scale + shift[k]) as f32)).collect();
        std::fs::write(self.preds.join(format!("{}.npy", self.ids[i])), npy::points_to_npy_f32(&pts)).unwrap();
    }
    /// `hortbench run` on the predictions with small point counts.
    fn run(&self, out: &str, extra: &[&str]) -> Output {
        let mut args = vec!["run", "--root", self.root.to_str().unwrap(), "--out", self.tmp.path().join(out).to_str().unwrap().to_string().leak()];
        args.extend_from_slice(&["--gt-points", "2000", "--pred-points", "2000"]);
        args.extend_from_slice(extra);
        hortbench(&args)
    }
    fn files(&self) -> Vec<&str> {
        vec!["--predictions", self.preds.to_str().unwrap(), "--method", "m"]
    }
    fn csv(&self, out: &str, method: &str) -> String {
        read(&self.path(out).join("synth-test").join(method).join("per_sample.csv"))
    }
}

fn code(o: &Output) -> i32 {
    o.status.code().expect("exited")
}
fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
fn col(csv: &str, name: &str) -> Vec<String> {
    let (h, rows) = common::csv_rows(csv);
    let i = h.iter().position(|c| c == name).unwrap();
    rows.into_iter().map(|r| r[i].clone()).collect()
}


/// Asserts two snapshots are equal, naming the files that differ (not their bytes).
#[track_caller]
fn assert_same(a: &[(PathBuf, Vec<u8>)], b: &[(PathBuf, Vec<u8>)], what: &str) {
    let names = |s: &[(PathBuf, Vec<u8>)]| s.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(names(a), names(b), "{what}: the files differ");
    let changed: Vec<_> = a.iter().zip(b).filter(|(x, y)| x.1 != y.1).map(|(x, _)| x.0.display().to_string()).collect();
    assert!(changed.is_empty(), "{what}: changed {changed:?}");
}

// ---- 1. --resume and the content of the inputs -------------------------------

#[test]
fn resume_rescores_predictions_changed_in_place() {
    let b = bench(3);
    assert_eq!(code(&b.run("out", &b.files())), 0);
    let before = b.csv("out", "m");
    assert!(col(&before, "fscore_5mm").iter().all(|v| v.parse::<f64>().unwrap() > 0.1), "{before}");
    // The same folder now holds predictions 200 mm off.
    for i in 0..3 {
        b.write_pred(i, [0.2, 0.0, 0.0], 1.0);
    }
    let o = b.run("out", &[&b.files()[..], &["--resume"]].concat());
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(stderr(&o).contains("3 kept samples were scored again: their input files changed"), "{}", stderr(&o));
    let fresh = b.run("fresh", &b.files());
    assert_eq!(code(&fresh), 0);
    assert_eq!(b.csv("out", "m"), b.csv("fresh", "m"), "a resumed run equals a fresh one on the new files");
    assert!(col(&b.csv("out", "m"), "fscore_5mm").iter().all(|v| v == "0.000000" || v.parse::<f64>().unwrap() == 0.0));
}

#[test]
fn resume_rescores_a_sample_whose_gt_mesh_changed() {
    let b = bench(3);
    assert_eq!(code(&b.run("out", &["--predictor", "gt"])), 0);
    let before = b.csv("out", "gt");
    // Sample 1's GT mesh grows by 10 %, in place.
    let mesh = hortbench::formats::read_mesh(&b.gt(1)).unwrap();
    let c = mesh.vertices[0];
    let grown = hortbench::geometry::TriMesh {
        vertices: mesh.vertices.iter().map(|v| std::array::from_fn(|k| c[k] + 1.1 * (v[k] - c[k]))).collect(),
        faces: mesh.faces.clone(),
    };
    hortbench::formats::obj::write_mesh(&b.gt(1), &grown).unwrap();
    let o = b.run("out", &["--predictor", "gt", "--resume"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(stderr(&o).contains("1 kept samples were scored again"), "{}", stderr(&o));
    let after = b.csv("out", "gt");
    for (k, id) in b.ids.iter().enumerate() {
        let (x, y) = (cell(&before, id, "chamfer_cm2"), cell(&after, id, "chamfer_cm2"));
        assert_eq!(x == y, k != 1, "{id}: {x} vs {y}");
    }
}

#[test]
fn a_changed_checkpoint_is_another_configuration() {
    let b = bench(2);
    let w = b.path("tiny.safetensors");
    Checkpoint::random(&HortConfig::tiny(), 1).unwrap().save_safetensors(&w).unwrap();
    let model = ["--model", "hort", "--model-preset", "tiny", "--weights", w.to_str().unwrap()];
    let o = b.run("out", &model);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let toml = read(&b.path("out/synth-test/hort/run.toml"));
    let sha = hortbench::formats::sha256_file(&w).unwrap();
    assert!(toml.contains(&format!("weights_sha256 = \"{sha}\"")), "{toml}");
    // Other weights, same path.
    Checkpoint::random(&HortConfig::tiny(), 2).unwrap().save_safetensors(&w).unwrap();
    let o = b.run("out", &[&model[..], &["--resume"]].concat());
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("configuration changed") && stderr(&o).contains("method.params.weights_sha256"), "{}", stderr(&o));
    // --method names the model's run folder: two checkpoints side by side.
    let o = b.run("out", &[&model[..], &["--method", "hort-seed2"]].concat());
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(b.path("out/synth-test/hort-seed2/per_sample.csv").is_file());
}

// ---- 2. truncated OBJ files ---------------------------------------------------

#[test]
fn truncated_obj_files_are_invalid_naming_file_and_line() {
    let b = bench(3);
    // A GT mesh cut at 80 %.
    let text = read(&b.gt(0));
    let cut = &text[..text.len() * 8 / 10];
    std::fs::write(b.gt(0), cut.trim_end_matches('\n')).unwrap();
    // A prediction mesh (gSDF layout) cut in its last face line.
    std::fs::remove_file(b.preds.join(format!("{}.npy", b.ids[1]))).unwrap();
    let mesh_dir = b.preds.join("sdf_mesh");
    std::fs::create_dir_all(&mesh_dir).unwrap();
    let full = read(&b.gt(1));
    let obj = mesh_dir.join(format!("{}_obj.obj", b.ids[1]));
    std::fs::write(&obj, &full[..full.trim_end().rfind(' ').unwrap()]).unwrap();
    let o = b.run("out", &b.files());
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    let csv = b.csv("out", "m");
    assert_eq!(cell(&csv, &b.ids[0], "status"), "invalid");
    let r0 = cell(&csv, &b.ids[0], "reason");
    assert!(r0.contains(&format!("{}.obj", b.ids[0])) && r0.contains("line ") && r0.contains("truncated"), "{r0}");
    let r1 = cell(&csv, &b.ids[1], "reason");
    assert_eq!(cell(&csv, &b.ids[1], "status"), "invalid", "{r1}");
    assert!(r1.contains("_obj.obj") && r1.contains("line "), "{r1}");
    assert_eq!(cell(&csv, &b.ids[2], "status"), "ok");
}

// ---- 3. clouds in millimetres -------------------------------------------------

#[test]
fn run_applies_the_unit_rule_of_validate() {
    let b = bench(3);
    b.write_pred(1, [0.0; 3], 1000.0);
    let o = b.run("out", &b.files());
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    let csv = b.csv("out", "m");
    assert_eq!(cell(&csv, &b.ids[1], "status"), "invalid");
    let why = cell(&csv, &b.ids[1], "reason");
    assert!(why.contains(".npy") && why.contains("looks like mm") && why.contains("--units mm") && why.contains("--no-unit-check"), "{why}");
    assert_eq!(cell(&csv, &b.ids[0], "status"), "ok");
    // The explicit flag scores it as it is.
    let o = b.run("raw", &[&b.files()[..], &["--no-unit-check"]].concat());
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(cell(&b.csv("raw", "m"), &b.ids[1], "status"), "ok");
}

// ---- 4. --split and --split-file on synth ---------------------------------------

#[test]
fn split_flags_are_honoured_on_synth() {
    let b = bench(4);
    let o = b.run("out", &["--predictor", "gt", "--split-file", "/nonexistent/split.json"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("/nonexistent/split.json"), "{}", stderr(&o));
    let two = b.path("two.json");
    std::fs::write(&two, serde_json::to_string(&b.ids[1..3]).unwrap()).unwrap();
    let o = b.run("out", &["--predictor", "gt", "--split-file", two.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(col(&b.csv("out", "gt"), "id"), b.ids[1..3]);
    let o = b.run("other", &["--predictor", "gt", "--split", "train"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("no split `train`"), "{}", stderr(&o));
    // The generated benchmark too (same id scheme).
    let o = hortbench(&["run", "--predictor", "gt", "--synth-count", "3", "--gt-points", "500", "--pred-points", "500", "--split-file", two.to_str().unwrap(), "--out", b.path("gen").to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(col(&read(&b.path("gen/synth-test/gt/per_sample.csv")), "id"), b.ids[1..3]);
}

// ---- 5. inspect ---------------------------------------------------------------

#[test]
fn inspect_shows_status_and_reason_not_placeholders() {
    let t = tempfile::tempdir().unwrap();
    let (raw, off) = (t.path().join("raw"), t.path().join("off"));
    common::fixtures::obman(&raw, &off);
    std::fs::remove_file(raw.join("test/meta/00000007.pkl")).unwrap();
    let split = t.path().join("split.json");
    std::fs::write(&split, r#"["00000003", "00000007"]"#).unwrap();
    let o = hortbench(&["inspect", "--dataset", "obman", "--root", raw.to_str().unwrap(), "--split-file", split.to_str().unwrap(), "--all"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let bad = v.as_array().unwrap().iter().find(|r| r["id"] == "00000007").unwrap();
    assert_eq!(bad["status"], "invalid");
    assert!(bad["reason"].as_str().unwrap().contains("00000007.pkl"), "{bad}");
    assert!(bad.get("hand_palm_m").is_none() && bad.get("obj_transform").is_none(), "no placeholder values: {bad}");
    let good = v.as_array().unwrap().iter().find(|r| r["id"] == "00000003").unwrap();
    assert_eq!(good["status"], "ok");
    // An unknown id is an error.
    let o = hortbench(&["inspect", "--dataset", "obman", "--root", raw.to_str().unwrap(), "--split-file", split.to_str().unwrap(), "--id", "nope"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("--id nope"), "{}", stderr(&o));
}

#[test]
fn inspect_names_the_box_as_the_crop_it_is() {
    let b = bench(2);
    let o = hortbench(&["inspect", "--root", b.root.to_str().unwrap(), "--id", &b.ids[0]]);
    assert_eq!(code(&o), 0);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v[0]["crop_box_x0_y0_w_h_px"].is_array() && v[0].get("bbox_x0_y0_w_h_px").is_none(), "{}", v[0]);
}

// ---- 6. predict ---------------------------------------------------------------

struct PredictFixture {
    tmp: tempfile::TempDir,
    img: PathBuf,
    hand: PathBuf,
    weights: PathBuf,
}

fn predict_fixture() -> PredictFixture {
    let tmp = tempfile::tempdir().unwrap();
    let img = tmp.path().join("img.jpg");
    std::fs::write(&img, common::fixtures::tiny_jpeg()).unwrap();
    let verts: Vec<[f64; 3]> = (0..778).map(|i| {
        let a = i as f64 * 0.37;
        [0.04 * a.cos(), 0.04 * (a * 1.3).sin(), 0.5 + 0.02 * (a * 0.7).cos()]
    }).collect();
    let joints: Vec<[f64; 3]> = (0..21).map(|j| verts[j * 37]).collect();
    let hand = tmp.path().join("hand.json");
    std::fs::write(&hand, serde_json::json!({ "verts": verts, "joints": joints }).to_string()).unwrap();
    let weights = tmp.path().join("tiny.safetensors");
    Checkpoint::random(&HortConfig::tiny(), 4).unwrap().save_safetensors(&weights).unwrap();
    PredictFixture { tmp, img, hand, weights }
}

impl PredictFixture {
    fn predict(&self, out: &str, extra: &[&str]) -> Output {
        let out = self.tmp.path().join(out);
        std::fs::create_dir_all(&out).unwrap();
        let mut args = vec!["predict", "--image", self.img.to_str().unwrap(), "--hand", self.hand.to_str().unwrap()];
        args.extend_from_slice(&["--weights", self.weights.to_str().unwrap(), "--preset", "tiny", "--intrinsics", "400,400,8,8"]);
        args.extend_from_slice(&["--out", out.to_str().unwrap().to_string().leak()]);
        args.extend_from_slice(extra);
        hortbench(&args)
    }
}

#[test]
fn predict_refuses_what_it_cannot_use() {
    let f = predict_fixture();
    assert_eq!(code(&f.predict("ok", &["--crop-box", "0,0,16,16"])), 0);
    // A truncated JPEG.
    let jpeg = common::fixtures::tiny_jpeg();
    let cut = f.tmp.path().join("cut.jpg");
    std::fs::write(&cut, &jpeg[..jpeg.len() - 3]).unwrap();
    let o = hortbench(&["predict", "--image", cut.to_str().unwrap(), "--hand", f.hand.to_str().unwrap(), "--weights", f.weights.to_str().unwrap(), "--preset", "tiny", "--crop-box", "0,0,16,16"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("cut.jpg") && stderr(&o).contains("truncated"), "{}", stderr(&o));
    // Boxes of negative size, or outside the image.
    for (b, needle) in [("0,0,-16,16", "positive width"), ("100,100,16,16", "outside the 16×16 image"), ("-40,0,16,16", "outside")] {
        let o = f.predict("bad", &["--crop-box", b]);
        assert_eq!(code(&o), 2, "{b}");
        assert!(stderr(&o).contains(needle), "{b}: {}", stderr(&o));
    }
    // A hand in millimetres.
    let v: serde_json::Value = serde_json::from_str(&read(&f.hand)).unwrap();
    let scale = |x: &serde_json::Value| serde_json::Value::Array(x.as_array().unwrap().iter().map(|p| p.as_array().unwrap().iter().map(|c| c.as_f64().unwrap() * 1000.0).collect()).collect());
    std::fs::write(&f.hand, serde_json::json!({ "verts": scale(&v["verts"]), "joints": scale(&v["joints"]) }).to_string()).unwrap();
    let o = f.predict("mm", &["--crop-box", "0,0,16,16"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("hand.json") && stderr(&o).contains("millimetres"), "{}", stderr(&o));
}

#[test]
fn one_meaning_of_box_in_predict() {
    let f = predict_fixture();
    // The detector's box 4,4,8,8 made square ×1.25 is the crop 3,3,10,10.
    assert_eq!(code(&f.predict("det", &["--detection-box", "4,4,8,8"])), 0);
    assert_eq!(code(&f.predict("crop", &["--crop-box", "3,3,10,10"])), 0);
    assert_eq!(read(&f.tmp.path().join("det/img.json")), read(&f.tmp.path().join("crop/img.json")));
    // The old flag, whose meaning depended on another flag, is gone; one box is required.
    assert_eq!(code(&f.predict("old", &["--bbox", "3,3,10,10"])), 2);
    assert_eq!(code(&f.predict("none", &[])), 2);
    assert_eq!(code(&f.predict("both", &["--crop-box", "3,3,10,10", "--detection-box", "4,4,8,8"])), 2);
}

// ---- 7. finished work is never thrown away ---------------------------------------

#[test]
fn a_folder_holding_results_is_not_replaced_without_force() {
    let b = bench(3);
    assert_eq!(code(&b.run("out", &b.files())), 0);
    let dir = b.path("out/synth-test/m");
    let before = common::tree(&dir);
    // Re-running without --resume, with the same or another configuration.
    for extra in [&[][..], &["--seed", "3"][..]] {
        let o = b.run("out", &[&b.files()[..], extra].concat());
        assert_eq!(code(&o), 2, "{}", stderr(&o));
        assert!(stderr(&o).contains("--resume") && stderr(&o).contains("--force"), "{}", stderr(&o));
        assert_same(&common::tree(&dir), &before, "nothing was written");
    }
    // --resume with a changed configuration names the field and both values.
    let o = b.run("out", &[&b.files()[..], &["--resume", "--seed", "3"]].concat());
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("eval.seed 0 vs 3"), "{}", stderr(&o));
    assert_same(&common::tree(&dir), &before, "unchanged");
    // A second method of the same name (another folder of predictions).
    let other = b.path("other");
    std::fs::create_dir_all(&other).unwrap();
    for f in std::fs::read_dir(&b.preds).unwrap() {
        let p = f.unwrap().path();
        std::fs::copy(&p, other.join(p.file_name().unwrap())).unwrap();
    }
    let o = b.run("out", &["--predictions", other.to_str().unwrap(), "--method", "m"]);
    assert_eq!(code(&o), 2);
    assert_same(&common::tree(&dir), &before, "unchanged");
    // --force replaces it.
    let o = b.run("out", &[&b.files()[..], &["--force", "--seed", "3"]].concat());
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(read(&dir.join("run.toml")).contains("seed = 3"));
}

#[test]
fn an_interrupted_run_is_kept_until_resumed_or_forced() {
    let b = bench(4);
    assert_eq!(code(&b.run("out", &b.files())), 0);
    let dir = b.path("out/synth-test/m");
    // As a kill leaves it: two scored lines, no reports.
    let store = read(&dir.join("samples.jsonl"));
    let two: String = store.lines().take(2).map(|l| format!("{l}\n")).collect();
    for f in ["summary.json", "per_sample.csv", "per_sample.parquet", "table.md", "table.tex", "events.jsonl"] {
        std::fs::remove_file(dir.join(f)).unwrap();
    }
    std::fs::write(dir.join("samples.jsonl"), &two).unwrap();
    let o = b.run("out", &b.files());
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("2 scored samples of an interrupted run"), "{}", stderr(&o));
    assert_eq!(read(&dir.join("samples.jsonl")), two);
    let o = b.run("out", &[&b.files()[..], &["--resume"]].concat());
    assert_eq!(code(&o), 0);
    assert!(stderr(&o).contains("resuming with 2 scored samples"), "{}", stderr(&o));
    assert_eq!(read(&dir.join("samples.jsonl")), store);
}

#[test]
fn a_bad_events_path_writes_nothing() {
    let b = bench(3);
    assert_eq!(code(&b.run("out", &b.files())), 0);
    let dir = b.path("out/synth-test/m");
    let before = common::tree(&dir);
    for extra in [&[][..], &["--resume"][..], &["--force"][..]] {
        let o = b.run("out", &[&b.files()[..], extra, &["--events", "/nonexistent/dir/events.jsonl"]].concat());
        assert_eq!(code(&o), 2, "{extra:?}");
        assert_same(&common::tree(&dir), &before, &format!("{extra:?}: the kept results are untouched"));
    }
    // Nor is a new run folder created.
    let o = b.run("fresh", &[&b.files()[..], &["--events", "/nonexistent/dir/events.jsonl"]].concat());
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("/nonexistent/dir/events.jsonl"), "{}", stderr(&o));
    assert!(!b.path("fresh").exists());
}

#[test]
fn merge_does_not_overwrite_a_run() {
    let b = bench(4);
    for s in ["0/2", "1/2"] {
        assert_eq!(code(&b.run("out", &["--predictor", "gt", "--shard", s])), 0);
    }
    let shards: Vec<String> = ["0", "1"].iter().map(|i| b.path(&format!("out/synth-test-shard-{i}-of-2/gt")).display().to_string()).collect();
    let merged = b.path("merged");
    let merge = |extra: &[&str]| hortbench(&[&["merge", &shards[0], &shards[1], "--out", merged.to_str().unwrap()][..], extra].concat());
    assert_eq!(code(&merge(&[])), 0);
    let before = common::tree(&merged);
    let o = merge(&[]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_same(&common::tree(&merged), &before, "unchanged");
    assert_eq!(code(&merge(&["--force"])), 0);
    assert_same(&common::tree(&merged), &before, "the same shards merge to the same bytes");
    // A <dataset>-<split> folder instead of a method folder says which to pass.
    let o = hortbench(&["merge", &b.path("out/synth-test-shard-0-of-2").display().to_string(), &shards[1], "--out", b.path("m2").to_str().unwrap()]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("pass a method folder"), "{}", stderr(&o));
}

// ---- 8. flags that do nothing (see tests/flags.rs for every option) --------------

#[test]
fn flags_that_would_do_nothing_are_usage_errors() {
    let b = bench(2);
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--predictor", "gt", "--hand", "predicted"], "--contact"),
        (vec!["--predictor", "gt", "--contact", "--contact-route", "points", "--alpha-mm", "5"], "--alpha-mm applies to --contact-route alpha-mesh"),
        (vec!["--predictor", "gt", "--method", "x"], "--method names the method of --predictions or --model"),
        (vec!["--predictor", "gt", "--layout", "raw"], "synth has no raw layout"),
        (vec!["--predictor", "gt", "--model-hands", "/tmp"], "--model"),
        (vec!["--predictor", "gt", "--limit", "0"], "at least 1"),
        (vec!["--predictor", "gt", "--noise-mm", "3"], "--noise-mm applies to gt-noisy"),
        (vec!["--predictor", "gt", "--frame-list", "/tmp/x.json"], "--frame-list applies to HO3D's raw layout"),
        (vec!["--predictor", "gt", "--mano-dir", "/tmp"], "--mano-dir is not used here"),
        (vec!["--predictor", "gt", "--synth-seed", "3"], "--synth-seed applies to the generated synth benchmark"),
    ];
    for (args, needle) in cases {
        let o = b.run("out", &args);
        assert_eq!(code(&o), 2, "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!b.path("out").exists(), "{args:?} wrote something");
    }
    let o = hortbench(&["inspect", "--root", b.root.to_str().unwrap(), "--limit", "0"]);
    assert_eq!(code(&o), 2);
    // The sweep's help lists only what the sweep uses.
    let help = String::from_utf8(hortbench(&["sweep", "--help"]).stdout).unwrap();
    for flag in ["--events", "--method", "--model", "--weights", "--predictions", "--shard", "--save-baseline", "--model-hands"] {
        assert!(!help.contains(&format!("{flag} ")) && !help.contains(&format!("{flag}\n")), "sweep --help lists {flag}");
    }
    for flag in ["--events", "--method", "--model"] {
        let o = hortbench(&["sweep", "--root", b.root.to_str().unwrap(), flag, "x"]);
        assert_eq!(code(&o), 2, "sweep {flag}");
    }
}

#[test]
fn contact_route_points_is_honoured_for_mesh_predictions() {
    let b = bench(2);
    let mesh_dir = b.preds.join("sdf_mesh");
    std::fs::create_dir_all(&mesh_dir).unwrap();
    std::fs::remove_file(b.preds.join(format!("{}.npy", b.ids[0]))).unwrap();
    std::fs::copy(b.gt(0), mesh_dir.join(format!("{}_obj.obj", b.ids[0]))).unwrap();
    let o = b.run("out", &[&b.files()[..], &["--contact", "--contact-route", "points"]].concat());
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let csv = b.csv("out", "m");
    assert_eq!(cell(&csv, &b.ids[0], "contact_route"), "points", "{csv}");
}

// ---- 9. errors a user can act on --------------------------------------------------

#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    let b = bench(3);
    let mut child = std::process::Command::new(common::binary())
        .args(["inspect", "--root", b.root.to_str().unwrap(), "--all"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Read one byte, then close the pipe (as `head -c1` does).
    use std::io::Read;
    let mut one = [0u8; 1];
    child.stdout.take().unwrap().read_exact(&mut one).unwrap();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked") && !err.contains("Broken pipe"), "{err}");
}

#[test]
fn os_errors_are_printed_once() {
    let b = bench(2);
    let file = b.path("a-file");
    std::fs::write(&file, "x").unwrap();
    let o = b.run("a-file/out", &["--predictor", "gt"]);
    assert_eq!(code(&o), 2);
    let err = stderr(&o);
    assert_eq!(err.matches("os error 20").count(), 1, "{err}");
}

#[test]
fn rescore_and_pictures_point_to_a_method_folder() {
    let b = bench(2);
    assert_eq!(code(&b.run("out", &["--predictor", "gt"])), 0);
    let split_dir = b.path("out/synth-test");
    for cmd in ["rescore", "pictures"] {
        let o = hortbench(&[cmd, split_dir.to_str().unwrap()]);
        assert_eq!(code(&o), 2, "{cmd}");
        assert!(stderr(&o).contains("pass a method folder, such as") && stderr(&o).contains("synth-test/gt"), "{cmd}: {}", stderr(&o));
    }
}

#[test]
fn messages_name_the_right_thing() {
    let b = bench(3);
    // A bad method name is not a "sample id".
    let o = b.run("out", &["--predictions", b.preds.to_str().unwrap(), "--method", "a/b"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("method name `a/b`") && !stderr(&o).contains("sample id"), "{}", stderr(&o));
    // A file named without the leading zeros gets a hint.
    std::fs::rename(b.preds.join(format!("{}.npy", b.ids[1])), b.preds.join(format!("{}.npy", b.ids[1].trim_start_matches('0')))).unwrap();
    let o = b.run("out", &b.files());
    assert_eq!(code(&o), 3);
    assert!(stderr(&o).contains(&format!("looks like split id {} without its leading zeros", b.ids[1])), "{}", stderr(&o));
    // Kept split ids beyond --limit are not "extra" files.
    let o = b.run("lim", &[&b.files()[..], &["--limit", "1"]].concat());
    let toml = read(&b.path("lim/synth-test-first1/m/run.toml"));
    assert!(!toml.contains(&format!("\"{}\"", b.ids[2])), "{toml}");
    assert!(!stderr(&o).contains("2 prediction files have no split id"), "{}", stderr(&o));
}

#[test]
fn compare_refusals_name_the_field_and_both_values() {
    let b = bench(2);
    assert_eq!(code(&b.run("a", &["--predictor", "gt"])), 0);
    assert_eq!(code(&b.run("b", &["--predictor", "gt", "--seed", "3"])), 0);
    let o = hortbench(&["compare", b.path("b").to_str().unwrap(), b.path("a").to_str().unwrap()]);
    assert_eq!(code(&o), 2);
    let err = stderr(&o);
    assert!(err.contains("eval.seed 3 vs 0") && !err.contains("\\\""), "{err}");
}

#[test]
fn a_checkpoint_of_another_preset_says_which_it_matches() {
    let t = tempfile::tempdir().unwrap();
    let w = t.path().join("tiny.safetensors");
    Checkpoint::random(&HortConfig::tiny(), 1).unwrap().save_safetensors(&w).unwrap();
    let o = hortbench(&["model", "info", "--preset", "full", "--weights", w.to_str().unwrap()]);
    assert_eq!(code(&o), 2);
    let err = stderr(&o);
    assert!(err.contains("it matches the `tiny` preset"), "{err}");
    assert!(err.lines().count() < 25, "a few lines, not every key: {} lines", err.lines().count());
    assert!(err.contains("--all-keys"), "{err}");
    let o = hortbench(&["model", "info", "--preset", "full", "--weights", w.to_str().unwrap(), "--all-keys"]);
    assert_eq!(code(&o), 1);
    assert!(String::from_utf8_lossy(&o.stdout).lines().count() > 500);
}

#[test]
fn module_prefixes_are_stripped_from_safetensors() {
    let t = tempfile::tempdir().unwrap();
    let ck = Checkpoint::random(&HortConfig::tiny(), 1).unwrap();
    let tensors: std::collections::HashMap<String, candle_core::Tensor> = ck.tensors.iter().map(|(k, v)| (format!("module.{k}"), v.clone())).collect();
    let w = t.path().join("ddp.safetensors");
    candle_core::safetensors::save(&tensors, &w).unwrap();
    let o = hortbench(&["model", "info", "--preset", "tiny", "--weights", w.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
}

// ---- 10. exit codes ---------------------------------------------------------------

#[test]
fn exit_codes_tell_a_broken_tool_from_a_broken_prediction_folder() {
    let b = bench(3);
    std::fs::remove_file(b.preds.join(format!("{}.npy", b.ids[0]))).unwrap();
    let o = b.run("out", &b.files());
    assert_eq!(code(&o), 3, "a finished run with a missing sample: {}", stderr(&o));
    assert!(b.path("out/synth-test/m/summary.json").is_file());
    assert_eq!(code(&b.run("out2", &[&b.files()[..], &["--allow-failures"]].concat())), 0);
    assert_eq!(code(&b.run("out3", &["--predictions", "/nonexistent"])), 2);
    let help = String::from_utf8(hortbench(&["--help"]).stdout).unwrap();
    assert!(help.contains("Exit codes:") && help.contains("3  the run finished, but some samples are missing or invalid"), "{help}");
}
