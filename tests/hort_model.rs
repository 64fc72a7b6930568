//! The candle HORT model against the official PyTorch outputs of the reduced
//! model in `../shared/golden/hort_tiny/` (skipped, saying so, when absent),
//! and self-contained checks with seeded random weights: shapes,
//! determinism, strict checkpoint-key errors, safetensors round trip.

mod common;

use candle_core::{DType, Device, Tensor};
use hortbench::model::hort::{Checkpoint, HortConfig, HortInput, ModelError, StageTimes, Trace};
use std::collections::HashMap;
use std::path::Path;

/// Tolerance of every parity comparison (issue: 1e-4 absolute).
const ATOL: f32 = 1e-4;

fn load(p: &Path) -> HashMap<String, Tensor> {
    candle_core::safetensors::load(p, &Device::Cpu).unwrap()
}

fn rows3(t: &Tensor) -> Vec<[f32; 3]> {
    t.squeeze(0).unwrap().to_vec2::<f32>().unwrap().into_iter().map(|r| [r[0], r[1], r[2]]).collect()
}

fn input_of(t: &HashMap<String, Tensor>) -> HortInput {
    let k = t["cam_intr"].squeeze(0).unwrap().to_vec2::<f32>().unwrap();
    let palm = t["right_hand_palm"].flatten_all().unwrap().to_vec1::<f32>().unwrap();
    HortInput {
        image: t["input_img"].flatten_all().unwrap().to_vec1().unwrap(),
        verts: rows3(&t["right_hand_verts_3d"]),
        joints: rows3(&t["right_hand_joints_3d"]),
        palm: [palm[0], palm[1], palm[2]],
        cam_intr: [
            [k[0][0], k[0][1], k[0][2], k[0][3]],
            [k[1][0], k[1][1], k[1][2], k[1][3]],
            [k[2][0], k[2][1], k[2][2], k[2][3]],
        ],
    }
}

fn max_abs(a: &Tensor, b: &Tensor) -> f32 {
    assert_eq!(a.dims(), b.dims(), "shapes differ");
    (a.to_dtype(DType::F32).unwrap() - b.to_dtype(DType::F32).unwrap())
        .unwrap()
        .abs()
        .unwrap()
        .flatten_all()
        .unwrap()
        .max(0)
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
}

/// Compares the kNN sets row by row; a row may differ only where the golden
/// file marks the 16th/17th distances as nearly tied (relative gap < 1e-3).
fn check_knn(ours: &Tensor, gold: &Tensor, gap: Option<&Tensor>, name: &str) -> usize {
    let ours = ours.squeeze(0).unwrap().to_dtype(DType::I64).unwrap().to_vec2::<i64>().unwrap();
    let gold = gold.squeeze(0).unwrap().to_dtype(DType::I64).unwrap().to_vec2::<i64>().unwrap();
    let gap = gap.map(|g| g.flatten_all().unwrap().to_vec1::<f32>().unwrap());
    assert_eq!(ours.len(), gold.len());
    let mut differ = 0;
    for (i, (a, b)) in ours.iter().zip(&gold).enumerate() {
        let mut a = a.clone();
        let mut b = b.clone();
        a.sort();
        b.sort();
        if a != b {
            differ += 1;
            let g = gap.as_ref().map(|g| g[i]).unwrap_or(0.0);
            assert!(g < 1e-3, "{name}: row {i} has another neighbour set with relative gap {g}");
        }
    }
    differ
}

fn run_golden(model: &hortbench::model::hort::Hort, inputs: &str, outputs: &str) {
    let dir = common::shared_dir().unwrap().join("golden/hort_tiny");
    let inp = load(&dir.join(inputs));
    let gold = load(&dir.join(outputs));
    let mut trace = Trace::on();
    let mut times = StageTimes::default();
    let out = model.forward(&input_of(&inp), &mut trace, &mut times).unwrap();
    assert_eq!(out.pointclouds.len(), 256);
    assert_eq!(out.pointclouds_up.len(), 2048);
    let mut names: Vec<&String> = gold.keys().collect();
    names.sort();
    let mut worst = (String::new(), 0f32);
    for name in names {
        if name.ends_with("knn_rel_gap") {
            continue;
        }
        let ours = trace.get(name).unwrap_or_else(|| panic!("the model does not produce `{name}`"));
        if name.ends_with("knn_idx") {
            let gap = gold.get(&name.replace("knn_idx", "knn_rel_gap"));
            let d = check_knn(ours, &gold[name], gap, name);
            eprintln!("{outputs}: {name}: {d} row(s) with another neighbour set");
            continue;
        }
        let e = max_abs(ours, &gold[name]);
        eprintln!("{outputs}: {name}: max |candle − PyTorch| = {e:.3e}");
        assert!(e <= ATOL, "{name}: max abs error {e} > {ATOL}");
        if e > worst.1 {
            worst = (name.clone(), e);
        }
    }
    eprintln!("{outputs}: largest error {:.3e} ({})", worst.1, worst.0);
}

#[test]
#[cfg_attr(not(hortbench_shared), ignore = "needs ../shared/golden/hort_tiny (or HORTBENCH_SHARED_DIR)")]
fn golden_tiny_checkpoints_load_and_agree() {
    let (Some(pth), Some(st)) = (
        common::shared_file("golden/hort_tiny/hort_tiny_snapshot.pth.tar", "golden_tiny_checkpoints_load_and_agree"),
        common::shared_file("golden/hort_tiny/hort_tiny_weights.safetensors", "golden_tiny_checkpoints_load_and_agree"),
    ) else {
        return;
    };
    let a = Checkpoint::load(&pth).unwrap();
    let b = Checkpoint::load(&st).unwrap();
    assert_eq!(a.tensors.len(), 232);
    assert_eq!(b.tensors.len(), 232);
    assert!(a.tensors.keys().all(|k| !k.contains("module.")));
    assert_eq!(a.parameter_count(), 1_542_412);
    for (k, t) in &a.tensors {
        assert_eq!(max_abs(t, &b.tensors[k]), 0.0, "{k} differs between the two files");
    }
    // Both build the tiny model with no key problem.
    a.build(&HortConfig::tiny()).unwrap();
    b.build(&HortConfig::tiny()).unwrap();
    // The full preset rejects them with the list of problems, not a panic.
    match a.build(&HortConfig::full()) {
        Err(ModelError::Keys { missing, mismatched, .. }) => {
            assert!(missing.iter().any(|k| k.starts_with("image_tokenizer.model.encoder.layer.23.")));
            assert!(!mismatched.is_empty());
        }
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("the tiny checkpoint built the full model"),
    }
}

#[test]
#[cfg_attr(not(hortbench_shared), ignore = "needs ../shared/golden/hort_tiny (or HORTBENCH_SHARED_DIR)")]
fn golden_tiny_forward_matches_pytorch() {
    let Some(pth) = common::shared_file("golden/hort_tiny/hort_tiny_snapshot.pth.tar", "golden_tiny_forward_matches_pytorch") else {
        return;
    };
    let model = Checkpoint::load(&pth).unwrap().build(&HortConfig::tiny()).unwrap();
    run_golden(&model, "inputs.safetensors", "outputs_fp32.safetensors");
}

#[test]
#[cfg_attr(not(hortbench_shared), ignore = "needs ../shared/golden/hort_tiny (or HORTBENCH_SHARED_DIR)")]
fn golden_tiny_edge_case_matches_pytorch() {
    let Some(st) = common::shared_file("golden/hort_tiny/hort_tiny_weights.safetensors", "golden_tiny_edge_case_matches_pytorch") else {
        return;
    };
    let model = Checkpoint::load(&st).unwrap().build(&HortConfig::tiny()).unwrap();
    run_golden(&model, "inputs_edge.safetensors", "outputs_edge_fp32.safetensors");
}

fn synthetic_input(cfg: &HortConfig) -> HortInput {
    let s = cfg.image;
    let image = (0..3 * s * s).map(|i| ((i % 97) as f32 / 97.0 - 0.5) * 2.0).collect();
    // A hand-sized blob 0.5 m in front of the crop camera.
    let verts: Vec<[f32; 3]> = (0..778)
        .map(|i| {
            let a = i as f32 * 0.37;
            [0.04 * a.cos(), 0.04 * (a * 1.3).sin(), 0.5 + 0.02 * (a * 0.7).cos()]
        })
        .collect();
    let joints = (0..21).map(|j| verts[j * 37]).collect();
    let palm = [(verts[95][0] + verts[22][0]) / 2.0, (verts[95][1] + verts[22][1]) / 2.0, (verts[95][2] + verts[22][2]) / 2.0];
    HortInput { image, verts, joints, palm, cam_intr: [[400.0, 0.0, 112.0, 0.0], [0.0, 400.0, 112.0, 0.0], [0.0, 0.0, 1.0, 0.0]] }
}

#[test]
fn random_tiny_model_has_the_official_shapes_and_is_deterministic() {
    let cfg = HortConfig::tiny();
    let a = Checkpoint::random(&cfg, 11).unwrap();
    assert_eq!(a.tensors.len(), 232, "the tiny model has the golden file's 232 state-dict entries");
    assert_eq!(a.parameter_count(), 1_542_412);
    let b = Checkpoint::random(&cfg, 11).unwrap();
    for (k, t) in &a.tensors {
        assert_eq!(max_abs(t, &b.tensors[k]), 0.0, "{k}: same seed, other weights");
    }
    let model = a.build(&cfg).unwrap();
    let input = synthetic_input(&cfg);
    let mut times = StageTimes::default();
    let o1 = model.forward(&input, &mut Trace::off(), &mut times).unwrap();
    let o2 = b.build(&cfg).unwrap().forward(&input, &mut Trace::off(), &mut times).unwrap();
    assert_eq!(o1.pointclouds.len(), 256);
    assert_eq!(o1.pointclouds_up.len(), 256 * 2 * 4);
    assert!(o1.pointclouds_up.iter().flatten().all(|v| v.is_finite()));
    assert_eq!(o1.pointclouds_up, o2.pointclouds_up, "same weights and input, other output");
    assert_eq!(o1.objtrans, o2.objtrans);
    assert_eq!(o1.handpalm, input.palm);
    // Another seed gives other weights and another output.
    let c = Checkpoint::random(&cfg, 12).unwrap().build(&cfg).unwrap();
    let o3 = c.forward(&input, &mut Trace::off(), &mut times).unwrap();
    assert_ne!(o1.pointclouds_up, o3.pointclouds_up);
}

#[test]
fn model_output_does_not_depend_on_the_thread_count() {
    // Every product, kernel and the kNN sum each value in a fixed order
    // whatever the threads: the same bits on 1 and 3 threads.
    let cfg = HortConfig::tiny();
    let model = Checkpoint::random(&cfg, 5).unwrap().build(&cfg).unwrap();
    let input = synthetic_input(&cfg);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| model.forward(&input, &mut Trace::off(), &mut StageTimes::default()).unwrap())
    };
    let (one, three) = (run(1), run(3));
    let bits = |v: &[[f32; 3]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one.pointclouds_up), bits(&three.pointclouds_up));
    assert_eq!(bits(&one.pointclouds), bits(&three.pointclouds));
    assert_eq!(one.objtrans.map(f32::to_bits), three.objtrans.map(f32::to_bits));
}

#[test]
fn checkpoint_key_problems_are_listed() {
    let cfg = HortConfig::tiny();
    let mut ck = Checkpoint::random(&cfg, 3).unwrap();
    ck.tensors.remove("backbone.proj_in.weight").unwrap();
    ck.tensors.insert("backbone.extra.weight".into(), Tensor::zeros(4, DType::F32, &Device::Cpu).unwrap());
    ck.tensors.insert("pointnet.mlp.0.bias".into(), Tensor::zeros(65, DType::F32, &Device::Cpu).unwrap());
    let err = ck.build(&cfg).expect_err("a broken checkpoint must not build");
    let msg = err.to_string();
    match err {
        ModelError::Keys { missing, unexpected, mismatched, .. } => {
            assert_eq!(missing, vec!["backbone.proj_in.weight".to_string()]);
            assert_eq!(unexpected, vec!["backbone.extra.weight".to_string()]);
            assert_eq!(mismatched, vec![("pointnet.mlp.0.bias".to_string(), vec![64], vec![65])]);
        }
        e => panic!("unexpected error {e}"),
    }
    assert!(msg.contains("1 missing, 1 unexpected, 1 mis-shaped"), "{msg}");
    assert!(msg.contains("backbone.proj_in.weight") && msg.contains("model needs [64], file has [65]"), "{msg}");
    // The check without a build (`convert`, `model info`) and the consuming
    // build (`load_model`) report the same lists.
    assert_eq!(ck.check(&cfg).expect_err("check").to_string(), msg);
    assert_eq!(ck.into_model(&cfg).err().expect("into_model").to_string(), msg);
}

#[test]
fn safetensors_round_trip_and_bad_files() {
    let cfg = HortConfig::tiny();
    let dir = tempfile::tempdir().unwrap();
    let ck = Checkpoint::random(&cfg, 5).unwrap();
    let p = dir.path().join("w.safetensors");
    ck.save_safetensors(&p).unwrap();
    let back = Checkpoint::load(&p).unwrap();
    assert_eq!(back.tensors.len(), ck.tensors.len());
    for (k, t) in &ck.tensors {
        assert_eq!(max_abs(t, &back.tensors[k]), 0.0, "{k}");
    }
    back.build(&cfg).unwrap();
    let bad = dir.path().join("bad.pth.tar");
    std::fs::write(&bad, b"\x80\x02}q\x00.").unwrap();
    let e = Checkpoint::load(&bad).err().unwrap().to_string();
    assert!(e.contains("bad.pth.tar") && e.contains("legacy"), "{e}");
    let junk = dir.path().join("junk.bin");
    std::fs::write(&junk, b"0123456789abcdef").unwrap();
    let e = Checkpoint::load(&junk).err().unwrap().to_string();
    assert!(e.contains("junk.bin"), "{e}");
}

#[test]
fn flop_count_matches_the_spec_table() {
    // model.md §8 (torch.utils.flop_counter, batch 1): DINOv2-L 162.0,
    // PointNet 0.28, Transformer1D 297.7, dense decoder 17.4, total 477.4 GFLOPs.
    let f = HortConfig::full().flops();
    let g = |x: f64| x / 1e9;
    assert!((g(f.image_encoder) - 162.0).abs() < 0.1, "{}", g(f.image_encoder));
    assert!((g(f.hand_encoder) - 0.28).abs() < 0.01, "{}", g(f.hand_encoder));
    assert!((g(f.sparse_decoder) - 297.7).abs() < 0.1, "{}", g(f.sparse_decoder));
    assert!((g(f.dense_decoder) - 17.4).abs() < 0.1, "{}", g(f.dense_decoder));
    assert!((g(f.total()) - 477.4).abs() < 0.2, "{}", g(f.total()));
}

/// `hortbench run --model hort` on the embedded benchmark with tiny random
/// weights: every sample is predicted, written as an official JSON file,
/// scored from it, the same at 1 and 2 threads, and a resumed run reuses it.
#[test]
fn run_model_on_synth_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let root = common::synth_root(dir.path(), 3);
    let w = dir.path().join("tiny.safetensors");
    Checkpoint::random(&HortConfig::tiny(), 9).unwrap().save_safetensors(&w).unwrap();
    let mut csvs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("runs{threads}"));
        let o = common::hortbench(&[
            "run", "--quiet", "--root", root.to_str().unwrap(), "--model", "hort", "--model-preset", "tiny", "--weights", w.to_str().unwrap(),
            "--threads", threads, "--gt-points", "2000", "--pred-points", "2000", "--out", out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let run = out.join("synth-test/hort");
        let csv = common::read(&run.join("per_sample.csv"));
        let (h, rows) = common::csv_rows(&csv);
        let st = h.iter().position(|c| c == "status").unwrap();
        assert_eq!(rows.len(), 3);
        assert!(rows.iter().all(|r| r[st] == "ok"), "{csv}");
        for r in &rows {
            let id = &r[h.iter().position(|c| c == "id").unwrap()];
            let p = hortbench::formats::hort_json::parse(common::read(&run.join("predictions").join(format!("{id}.json"))).as_bytes()).unwrap();
            assert_eq!(p.pointclouds_up.len(), 2048, "the tiny model outputs 256·2·4 points");
        }
        let manifest = common::read(&run.join("run.toml"));
        assert!(manifest.contains("weights") && manifest.contains("tiny"), "{manifest}");
        csvs.push(csv);
    }
    assert_eq!(csvs[0], csvs[1], "thread count changed the scores");
    // Scoring the written predictions as files gives the same numbers.
    let out = dir.path().join("runs1");
    let o = common::hortbench(&[
        "run", "--quiet", "--root", root.to_str().unwrap(), "--predictions", out.join("synth-test/hort/predictions").to_str().unwrap(),
        "--method", "hort-files", "--gt-points", "2000", "--pred-points", "2000", "--out", out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = common::read(&out.join("synth-test/hort/per_sample.csv"));
    let b = common::read(&out.join("synth-test/hort-files/per_sample.csv"));
    assert_eq!(common::cell(&a, "00000010", "fscore_5mm"), common::cell(&b, "00000010", "fscore_5mm"));
    assert_eq!(common::cell(&a, "00000010", "chamfer_cm2"), common::cell(&b, "00000010", "chamfer_cm2"));
    // A wrong preset fails with the key list and exit 2, before any sample.
    let o = common::hortbench(&["run", "--quiet", "--root", root.to_str().unwrap(), "--model", "hort", "--weights", w.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("does not match the `full` HORT model") && err.contains("missing:"), "{err}");
}

/// `hortbench predict` on a JPEG with a hand file; `--left --unmirror`
/// mirrors the prediction back (x negated relative to the mirrored output).
#[test]
fn predict_one_image() {
    let dir = tempfile::tempdir().unwrap();
    let w = dir.path().join("tiny.safetensors");
    Checkpoint::random(&HortConfig::tiny(), 4).unwrap().save_safetensors(&w).unwrap();
    let img = dir.path().join("img.jpg");
    std::fs::write(&img, common::fixtures::tiny_jpeg()).unwrap();
    let input = synthetic_input(&HortConfig::tiny());
    let hand = serde_json::json!({ "verts": input.verts, "joints": input.joints });
    let hp = dir.path().join("hand.json");
    std::fs::write(&hp, hand.to_string()).unwrap();
    let mut outs = Vec::new();
    for extra in [&[][..], &["--left"][..], &["--left", "--unmirror"][..]] {
        let out = dir.path().join(format!("out{}", extra.len()));
        std::fs::create_dir_all(&out).unwrap();
        let mut args = vec![
            "predict", "--image", img.to_str().unwrap(), "--hand", hp.to_str().unwrap(), "--weights", w.to_str().unwrap(), "--preset", "tiny",
            "--detection-box", "0,0,16,16", "--intrinsics", "400,400,8,8", "--out", out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = common::hortbench(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let p = hortbench::formats::hort_json::parse(common::read(&out.join("img.json")).as_bytes()).unwrap();
        assert_eq!(p.pointclouds_up.len(), 2048);
        assert!(out.join("img.ply").is_file());
        outs.push(p);
    }
    // Un-mirroring negates x of the points and the translation, and
    // conjugates cam_extr by diag(−1, 1, 1).
    let (m, u) = (&outs[1], &outs[2]);
    for (a, b) in m.pointclouds_up.iter().zip(&u.pointclouds_up).take(50) {
        assert!((a[0] + b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6);
    }
    assert!((m.objtrans[0] + u.objtrans[0]).abs() < 1e-6);
    // A hand file with the wrong vertex count names the file and field.
    std::fs::write(&hp, serde_json::json!({ "verts": [[0.0, 0.0, 1.0]], "joints": input.joints }).to_string()).unwrap();
    let o = common::hortbench(&["predict", "--image", img.to_str().unwrap(), "--hand", hp.to_str().unwrap(), "--weights", w.to_str().unwrap(), "--preset", "tiny", "--detection-box", "0,0,16,16"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("hand.json") && err.contains("verts") && err.contains("expected 778"), "{err}");
}

/// `hortbench predict` on PNG images (two of HORT's eight demo images are
/// PNG, 350×350 RGB): RGB and RGBA files of odd sizes, and a PNG whose name
/// says `.jpg` (the format is told by the signature). Regression (issue 18):
/// only JPEG used to be read ("JPEG: ..." error on a PNG).
#[test]
fn predict_reads_png_images() {
    let dir = tempfile::tempdir().unwrap();
    let w = dir.path().join("tiny.safetensors");
    Checkpoint::random(&HortConfig::tiny(), 4).unwrap().save_safetensors(&w).unwrap();
    let input = synthetic_input(&HortConfig::tiny());
    let hp = dir.path().join("hand.json");
    std::fs::write(&hp, serde_json::json!({ "verts": input.verts, "joints": input.joints }).to_string()).unwrap();
    for (name, (iw, ih), color) in [("rgb.png", (35, 23), png::ColorType::Rgb), ("rgba.png", (22, 21), png::ColorType::Rgba), ("png_named.jpg", (16, 16), png::ColorType::Rgb)] {
        let ch = if color == png::ColorType::Rgba { 4 } else { 3 };
        let pixels: Vec<u8> = (0..iw * ih * ch).map(|i| (i * 37 % 251) as u8).collect();
        let mut bytes = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut bytes, iw as u32, ih as u32);
            enc.set_color(color);
            enc.set_depth(png::BitDepth::Eight);
            enc.write_header().unwrap().write_image_data(&pixels).unwrap();
        }
        let img = dir.path().join(name);
        std::fs::write(&img, &bytes).unwrap();
        let out = dir.path().join(format!("out-{name}"));
        std::fs::create_dir_all(&out).unwrap();
        let o = common::hortbench(&[
            "predict", "--image", img.to_str().unwrap(), "--hand", hp.to_str().unwrap(), "--weights", w.to_str().unwrap(), "--preset", "tiny",
            "--detection-box", "2,3,12,10", "--out", out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let stem = name.rsplit_once('.').unwrap().0;
        let p = hortbench::formats::hort_json::parse(common::read(&out.join(format!("{stem}.json"))).as_bytes()).unwrap();
        assert_eq!(p.pointclouds_up.len(), 2048, "{name}");
    }
    // Neither JPEG nor PNG: an error naming the file.
    let bad = dir.path().join("x.gif");
    std::fs::write(&bad, b"GIF89a....").unwrap();
    let o = common::hortbench(&["predict", "--image", bad.to_str().unwrap(), "--hand", hp.to_str().unwrap(), "--weights", w.to_str().unwrap(), "--preset", "tiny", "--detection-box", "0,0,4,4"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("x.gif") && err.contains("not a JPEG or PNG"), "{err}");
}

#[test]
fn expected_keys_of_the_full_model_match_the_official_state_dict() {
    // model.md §1: 788 entries, 365,683,660 parameters (buffers excluded).
    let keys = Checkpoint::expected_keys(&HortConfig::full()).unwrap();
    assert_eq!(keys.len(), 788);
    assert_eq!(Checkpoint::count_parameters(keys.iter().map(|(k, d)| (k.as_str(), d.iter().product()))), 365_683_660);
    let find = |k: &str| keys.iter().find(|(n, _)| n == k).map(|(_, d)| d.clone());
    assert_eq!(find("image_tokenizer.model.embeddings.position_embeddings"), Some(vec![1, 1370, 1024]));
    assert_eq!(find("pointcloud_upsampler.decoder.uppers.1.ps.weight"), Some(vec![32, 128, 4]));
    assert_eq!(find("backbone.transformer_blocks.9.attn2.to_k.weight"), Some(vec![512, 1024]));
    // Against model_keys.tsv when ../shared is present: the same names and shapes.
    if let Some(tsv) = common::shared_file("spec/model_keys.tsv", "expected_keys (tsv part)") {
        let text = common::read(&tsv);
        let mut n = 0;
        for line in text.lines().filter(|l| !l.starts_with('#') && !l.trim().is_empty()) {
            let cols: Vec<&str> = line.split('\t').collect();
            let d = find(cols[0]).unwrap_or_else(|| panic!("the model does not ask for `{}`", cols[0]));
            n += 1;
            let dims: Vec<usize> = if cols[1] == "scalar" { vec![] } else { cols[1].split('x').map(|x| x.parse().unwrap()).collect() };
            assert_eq!(d, dims, "{}", cols[0]);
        }
        assert_eq!(n, 788);
    }
}

/// `--model-hands DIR`: hands read from files give the same predictions as
/// the same GT hands from the dataset; a sample without a file is `missing`.
#[test]
fn run_model_with_hand_files() {
    let dir = tempfile::tempdir().unwrap();
    let root = common::synth_root(dir.path(), 3);
    let w = dir.path().join("tiny.safetensors");
    Checkpoint::random(&HortConfig::tiny(), 9).unwrap().save_safetensors(&w).unwrap();
    let ds = hortbench::datasets::layout::load(&root, &hortbench::datasets::synth::layout()).unwrap();
    let hands = dir.path().join("hands");
    std::fs::create_dir_all(&hands).unwrap();
    for r in ds.records.iter().take(2) {
        let verts = hortbench::formats::obj::read_vertex_lines(r.hand_mesh.as_ref().unwrap()).unwrap();
        let j = serde_json::json!({ "verts": verts, "joints": r.hand_joints.as_ref().unwrap() });
        std::fs::write(hands.join(format!("{}.json", r.id)), j.to_string()).unwrap();
    }
    let run = |extra: &[&str], out: &str| {
        let out = dir.path().join(out);
        let mut args = vec![
            "run", "--quiet", "--allow-failures", "--root", root.to_str().unwrap(), "--model", "hort", "--model-preset", "tiny", "--weights", w.to_str().unwrap(),
            "--gt-points", "1000", "--pred-points", "1000", "--out", out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = common::hortbench(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        common::read(&out.join("synth-test/hort/per_sample.csv"))
    };
    let gt = run(&[], "gt");
    let files = run(&["--model-hands", hands.to_str().unwrap()], "files");
    let ids: Vec<String> = ds.records.iter().map(|r| r.id.clone()).collect();
    for id in &ids[..2] {
        assert_eq!(common::cell(&gt, id, "chamfer_cm2"), common::cell(&files, id, "chamfer_cm2"), "{id}");
    }
    assert_eq!(common::cell(&files, &ids[2], "status"), "missing");
    assert!(common::cell(&files, &ids[2], "reason").contains("no input hand file"));
}
