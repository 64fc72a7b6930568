//! The bad-input catalogue (issue 16): every bad input found so far, run
//! through the CLI. Each case checks the exit code (2 for a usage, I/O or
//! configuration error; 3 for a finished run with a failed sample), that the
//! message names the file or flag at fault (on stderr, or in the failed
//! sample's `reason`), and that the finished run already in the output
//! folder is byte for byte what it was.

mod common;

use hortbench::formats::{npy, ply};
use hortbench::model::hort::{Checkpoint, HortConfig};
use std::path::{Path, PathBuf};

/// Where a case's message must appear.
enum Said {
    /// On stderr.
    Stderr(&'static str),
    /// In the `reason` of split id number `k` of `out/synth-test/m/per_sample.csv`.
    Reason(usize, &'static str),
}

struct Case {
    name: &'static str,
    /// Breaks an input (in the work folder; `ids` are the split ids).
    bad: fn(&Path, &[String]),
    /// The command line (run in the work folder).
    args: Vec<&'static str>,
    code: i32,
    said: Said,
}

const RUN: [&str; 12] = ["run", "--root", "synth", "--predictions", "preds", "--method", "m", "--gt-points", "300", "--pred-points", "300", "--out"];

fn run_with(extra: &[&'static str]) -> Vec<&'static str> {
    [&RUN[..], &["out"], extra].concat()
}

fn noop(_: &Path, _: &[String]) {}

fn gt(work: &Path, id: &str) -> PathBuf {
    work.join("synth/data/mesh_obj").join(format!("{id}.obj"))
}
fn pred(work: &Path, id: &str, ext: &str) -> PathBuf {
    work.join("preds").join(format!("{id}.{ext}"))
}
fn cut(path: &Path, keep: f64) {
    let b = std::fs::read(path).unwrap();
    std::fs::write(path, &b[..(b.len() as f64 * keep) as usize]).unwrap();
}

fn cases() -> Vec<Case> {
    vec![
        // GT and prediction files.
        Case { name: "GT OBJ cut at 80 %", bad: |w, ids| cut(&gt(w, &ids[0]), 0.8), args: run_with(&[]), code: 3, said: Said::Reason(0, "line ") },
        Case {
            name: "GT OBJ face index out of range",
            bad: |w, ids| {
                let p = gt(w, &ids[1]);
                std::fs::write(&p, format!("{}f 1 2 99999\n", std::fs::read_to_string(&p).unwrap())).unwrap();
            },
            args: run_with(&[]),
            code: 3,
            said: Said::Reason(1, "position index 99999"),
        },
        Case {
            name: "GT OBJ without faces",
            bad: |w, ids| std::fs::write(gt(w, &ids[1]), "v 0 0 0.5\nv 0.01 0 0.5\nv 0 0.01 0.5\n").unwrap(),
            args: run_with(&[]),
            code: 3,
            said: Said::Reason(1, "no faces"),
        },
        Case {
            name: "prediction mesh (OBJ) cut in a face",
            bad: |w, ids| {
                std::fs::remove_file(pred(w, &ids[2], "npy")).unwrap();
                std::fs::create_dir_all(w.join("preds/sdf_mesh")).unwrap();
                let text = std::fs::read_to_string(gt(w, &ids[2])).unwrap();
                std::fs::write(w.join("preds/sdf_mesh").join(format!("{}_obj.obj", ids[2])), &text[..text.trim_end().rfind(' ').unwrap()]).unwrap();
            },
            args: run_with(&[]),
            code: 3,
            said: Said::Reason(2, "_obj.obj"),
        },
        Case {
            name: "prediction in millimetres",
            bad: |w, ids| {
                let p = pred(w, &ids[0], "npy");
                let pts: Vec<[f32; 3]> = npy::read_points(&p).unwrap().iter().map(|v| v.map(|x| (x * 1000.0) as f32)).collect();
                std::fs::write(&p, npy::points_to_npy_f32(&pts)).unwrap();
            },
            args: run_with(&[]),
            code: 3,
            said: Said::Reason(0, "looks like mm"),
        },
        Case {
            name: "NaN coordinate",
            bad: |w, ids| std::fs::write(pred(w, &ids[1], "npy"), npy::points_to_npy_f32(&[[0.0, 0.0, 0.5], [f32::NAN, 0.0, 0.5]])).unwrap(),
            args: run_with(&[]),
            code: 3,
            said: Said::Reason(1, "non-finite coordinate"),
        },
        Case {
            name: "empty PLY cloud",
            bad: |w, ids| {
                std::fs::remove_file(pred(w, &ids[0], "npy")).unwrap();
                std::fs::write(pred(w, &ids[0], "ply"), ply::points_to_ply(&[], None)).unwrap();
            },
            args: run_with(&[]),
            code: 3,
            said: Said::Reason(0, "empty point cloud"),
        },
        Case {
            name: "truncated PLY",
            bad: |w, ids| {
                std::fs::remove_file(pred(w, &ids[0], "npy")).unwrap();
                let b = ply::points_to_ply(&[[0.0, 0.0, 0.5]; 100], None);
                std::fs::write(pred(w, &ids[0], "ply"), &b[..b.len() - 30]).unwrap();
            },
            args: run_with(&[]),
            code: 3,
            said: Said::Reason(0, ".ply"),
        },
        Case {
            name: "official JSON of the wrong shape",
            bad: |w, ids| {
                std::fs::remove_file(pred(w, &ids[1], "npy")).unwrap();
                std::fs::write(pred(w, &ids[1], "json"), r#"{"cam_extr": [[1,0,0],[0,1,0],[0,0,1]], "objtrans": [0,0], "pointclouds_up": [[0,0,0]]}"#).unwrap();
            },
            args: run_with(&[]),
            code: 3,
            said: Said::Reason(1, ".json: field `objtrans`"),
        },
        Case {
            name: "two files for one id",
            bad: |w, ids| {
                std::fs::copy(pred(w, &ids[1], "npy"), pred(w, &ids[1], "ply")).unwrap();
            },
            args: run_with(&[]),
            code: 3,
            said: Said::Reason(1, "duplicate predictions"),
        },
        Case {
            name: "missing prediction",
            bad: |w, ids| std::fs::remove_file(pred(w, &ids[2], "npy")).unwrap(),
            args: run_with(&[]),
            code: 3,
            said: Said::Reason(2, "no prediction file"),
        },
        Case {
            name: "file named without leading zeros",
            bad: |w, ids| std::fs::rename(pred(w, &ids[1], "npy"), w.join("preds").join(format!("{}.npy", ids[1].trim_start_matches('0')))).unwrap(),
            args: run_with(&[]),
            code: 3,
            said: Said::Stderr("without its leading zeros"),
        },
        Case {
            name: "malformed annotation field",
            bad: |w, _| {
                let p = w.join("synth/data/synth_test.json");
                let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
                v["annotations"][0]["hand_palm"] = serde_json::json!([0.1, 0.2]);
                std::fs::write(&p, v.to_string()).unwrap();
            },
            args: run_with(&[]),
            code: 3,
            said: Said::Reason(0, "annotations[0].hand_palm"),
        },
        Case { name: "annotation file cut", bad: |w, _| cut(&w.join("synth/data/synth_test.json"), 0.5), args: run_with(&[]), code: 2, said: Said::Stderr("synth_test.json") },
        // Split files.
        Case { name: "split file that does not exist", bad: noop, args: run_with(&["--split-file", "nope.json"]), code: 2, said: Said::Stderr("nope.json") },
        Case {
            name: "split id given twice",
            bad: |w, ids| std::fs::write(w.join("dup.json"), serde_json::to_string(&[&ids[0], &ids[1], &ids[0]]).unwrap()).unwrap(),
            args: run_with(&["--split-file", "dup.json"]),
            code: 2,
            said: Said::Stderr("dup.json"),
        },
        Case {
            name: "split id with a path",
            bad: |w, _| std::fs::write(w.join("evil.json"), r#"["../../etc/passwd"]"#).unwrap(),
            args: run_with(&["--split-file", "evil.json"]),
            code: 2,
            said: Said::Stderr("evil.json"),
        },
        // Paths and flags.
        Case { name: "predictions folder that does not exist", bad: noop, args: vec!["run", "--root", "synth", "--predictions", "nope", "--out", "out"], code: 2, said: Said::Stderr("nope") },
        Case {
            name: "predictions path is a file",
            bad: |w, _| std::fs::write(w.join("a-file"), "x").unwrap(),
            args: vec!["run", "--root", "synth", "--predictions", "a-file", "--out", "out"],
            code: 2,
            said: Said::Stderr("a-file"),
        },
        Case { name: "events path in a missing folder", bad: noop, args: run_with(&["--events", "no/such/dir/ev.jsonl"]), code: 2, said: Said::Stderr("no/such/dir/ev.jsonl") },
        Case { name: "--hand without --contact", bad: noop, args: run_with(&["--hand", "predicted"]), code: 2, said: Said::Stderr("--contact") },
        Case { name: "--limit 0", bad: noop, args: run_with(&["--limit", "0"]), code: 2, said: Said::Stderr("--limit") },
        Case { name: "--method with built-in predictors only", bad: noop, args: vec!["run", "--root", "synth", "--predictor", "gt", "--method", "x", "--out", "out"], code: 2, said: Said::Stderr("--method") },
        Case { name: "--layout raw on synth", bad: noop, args: run_with(&["--layout", "raw"]), code: 2, said: Said::Stderr("raw layout") },
        Case { name: "--noise-mm without gt-noisy", bad: noop, args: run_with(&["--noise-mm", "3"]), code: 2, said: Said::Stderr("--noise-mm") },
        Case { name: "--mano-dir on synth", bad: noop, args: run_with(&["--mano-dir", "synth"]), code: 2, said: Said::Stderr("--mano-dir") },
        Case { name: "unknown predictor", bad: noop, args: vec!["run", "--root", "synth", "--predictor", "nope", "--out", "out"], code: 2, said: Said::Stderr("unknown predictor `nope`") },
        Case { name: "bad method name", bad: noop, args: vec!["run", "--root", "synth", "--predictions", "preds", "--method", "a/b", "--out", "out"], code: 2, said: Said::Stderr("method name `a/b`") },
        Case { name: "weights that do not exist", bad: noop, args: vec!["run", "--root", "synth", "--model", "hort", "--weights", "nope.safetensors", "--out", "out"], code: 2, said: Said::Stderr("nope.safetensors") },
        Case {
            name: "weights of another preset",
            bad: |w, _| Checkpoint::random(&HortConfig::tiny(), 1).unwrap().save_safetensors(&w.join("tiny.safetensors")).unwrap(),
            args: vec!["run", "--root", "synth", "--model", "hort", "--weights", "tiny.safetensors", "--out", "out"],
            code: 2,
            said: Said::Stderr("matches the `tiny` preset"),
        },
        // The earlier run's own folder.
        Case { name: "rerun into a finished run", bad: noop, args: vec!["run", "--root", "synth", "--predictor", "gt", "--gt-points", "300", "--pred-points", "300", "--out", "out"], code: 2, said: Said::Stderr("--force") },
        Case {
            name: "resume with another seed",
            bad: noop,
            args: vec!["run", "--root", "synth", "--predictor", "gt", "--gt-points", "300", "--pred-points", "300", "--out", "out", "--resume", "--seed", "1"],
            code: 2,
            said: Said::Stderr("eval.seed 0 vs 1"),
        },
        Case { name: "out is a file", bad: |w, _| std::fs::write(w.join("a-file"), "x").unwrap(), args: [&RUN[..], &["a-file/out"]].concat(), code: 2, said: Said::Stderr("a-file") },
        // Other commands.
        Case { name: "inspect an unknown id", bad: noop, args: vec!["inspect", "--root", "synth", "--id", "nope"], code: 2, said: Said::Stderr("--id nope") },
        Case { name: "rescore a dataset folder", bad: noop, args: vec!["rescore", "out/synth-test"], code: 2, said: Said::Stderr("pass a method folder") },
        Case { name: "merge a dataset folder", bad: noop, args: vec!["merge", "out/synth-test", "--out", "merged"], code: 2, said: Said::Stderr("pass a method folder") },
        Case { name: "pictures of a dataset folder", bad: noop, args: vec!["pictures", "out/synth-test"], code: 2, said: Said::Stderr("pass a method folder") },
        Case {
            name: "import into a folder holding files",
            bad: |w, _| {
                std::fs::create_dir_all(w.join("imp")).unwrap();
                std::fs::write(w.join("imp/keep.txt"), "x").unwrap();
            },
            args: vec!["import", "--format", "generic", "--from", "preds", "--root", "synth", "--out", "imp"],
            code: 2,
            said: Said::Stderr("imp"),
        },
        Case {
            name: "predict a truncated JPEG",
            bad: |w, _| {
                predict_inputs(w);
                cut(&w.join("img.jpg"), 0.95);
            },
            args: predict_with(&["--crop-box", "0,0,16,16"]),
            code: 2,
            said: Said::Stderr("img.jpg"),
        },
        Case { name: "predict a box outside the image", bad: |w, _| predict_inputs(w), args: predict_with(&["--crop-box", "100,100,8,8"]), code: 2, said: Said::Stderr("--crop-box") },
        Case { name: "predict a box of negative size", bad: |w, _| predict_inputs(w), args: predict_with(&["--crop-box", "0,0,-8,8"]), code: 2, said: Said::Stderr("--crop-box") },
        Case {
            name: "predict a hand in millimetres",
            bad: |w, _| {
                predict_inputs(w);
                let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(w.join("hand.json")).unwrap()).unwrap();
                let mm = |x: &serde_json::Value| x.as_array().unwrap().iter().map(|p| p.as_array().unwrap().iter().map(|c| c.as_f64().unwrap() * 1000.0).collect::<Vec<_>>()).collect::<Vec<_>>();
                std::fs::write(w.join("hand.json"), serde_json::json!({ "verts": mm(&v["verts"]), "joints": mm(&v["joints"]) }).to_string()).unwrap();
            },
            args: predict_with(&["--crop-box", "0,0,16,16"]),
            code: 2,
            said: Said::Stderr("hand.json"),
        },
    ]
}

fn predict_with(extra: &[&'static str]) -> Vec<&'static str> {
    [&["predict", "--image", "img.jpg", "--hand", "hand.json", "--weights", "w.safetensors", "--preset", "tiny", "--out", "pred"][..], extra].concat()
}

fn predict_inputs(w: &Path) {
    Checkpoint::random(&HortConfig::tiny(), 4).unwrap().save_safetensors(&w.join("w.safetensors")).unwrap();
    std::fs::write(w.join("img.jpg"), common::fixtures::tiny_jpeg()).unwrap();
    let verts: Vec<[f64; 3]> = (0..778).map(|i| {
        let a = i as f64 * 0.37;
        [0.04 * a.cos(), 0.04 * (a * 1.3).sin(), 0.5 + 0.02 * (a * 0.7).cos()]
    }).collect();
    let joints: Vec<[f64; 3]> = (0..21).map(|j| verts[j * 37]).collect();
    std::fs::write(w.join("hand.json"), serde_json::json!({ "verts": verts, "joints": joints }).to_string()).unwrap();
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let t = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &t);
        } else {
            std::fs::copy(&p, &t).unwrap();
        }
    }
}


fn invoke(work: &Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(common::binary()).current_dir(work).env("HORTBENCH_CACHE_DIR", work.join("cache")).args(args).output().unwrap()
}

#[test]
fn every_bad_input_is_reported_and_nothing_finished_is_lost() {
    let tmp = tempfile::tempdir().unwrap();
    // The template: 4 synth samples, one camera-frame prediction per id, and
    // a finished run of `gt` in out/ (the earlier result to keep).
    let template = tmp.path().join("template");
    hortbench::datasets::synth::generate(&template.join("synth"), 2025, 4).unwrap();
    let ids: Vec<String> = serde_json::from_str(&std::fs::read_to_string(template.join("synth/splits/test.json")).unwrap()).unwrap();
    std::fs::create_dir_all(template.join("preds")).unwrap();
    for id in &ids {
        let mesh = hortbench::formats::read_mesh(&gt(&template, id)).unwrap();
        let pts: Vec<[f32; 3]> = mesh.vertices.iter().map(|v| v.map(|x| x as f32)).collect();
        std::fs::write(pred(&template, id, "npy"), npy::points_to_npy_f32(&pts)).unwrap();
    }
    let o = invoke(&template, &["run", "--root", "synth", "--predictor", "gt", "--gt-points", "300", "--pred-points", "300", "--out", "out", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let mut failures = Vec::new();
    let all = cases();
    for (k, case) in all.iter().enumerate() {
        let work = tmp.path().join(format!("case-{k}"));
        copy_dir(&template, &work);
        let earlier = common::tree(&work.join("out/synth-test/gt"));
        (case.bad)(&work, &ids);
        let o = invoke(&work, &case.args);
        let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
        let mut problems = Vec::new();
        if o.status.code() != Some(case.code) {
            problems.push(format!("exit {:?}, expected {}", o.status.code(), case.code));
        }
        if stderr.contains("panicked") {
            problems.push("panicked".into());
        }
        match &case.said {
            Said::Stderr(needle) if !stderr.contains(needle) => problems.push(format!("stderr lacks `{needle}`")),
            Said::Reason(i, needle) => match std::fs::read_to_string(work.join("out/synth-test/m/per_sample.csv")) {
                Ok(csv) => {
                    let reason = common::cell(&csv, &ids[*i], "reason");
                    if !reason.contains(needle) {
                        problems.push(format!("reason of {} is `{reason}`, lacks `{needle}`", ids[*i]));
                    }
                }
                Err(e) => problems.push(format!("no per_sample.csv: {e}")),
            },
            _ => {}
        }
        let now = common::tree(&work.join("out/synth-test/gt"));
        if now.iter().map(|x| &x.0).ne(earlier.iter().map(|x| &x.0)) || now.iter().zip(&earlier).any(|(a, b)| a.1 != b.1) {
            problems.push("the earlier finished run changed".into());
        }
        if !problems.is_empty() {
            failures.push(format!("{}: {} (stderr: {})", case.name, problems.join("; "), stderr.lines().take(3).collect::<Vec<_>>().join(" | ")));
        }
    }
    eprintln!("{} bad inputs checked", all.len());
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), all.len(), failures.join("\n"));
}
