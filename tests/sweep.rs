//! The noisy-hand sweep (`hortbench sweep`): zero noise reproduces the GT
//! hand and a plain run, E_h grows with σ, files are bit-identical at 1 and 2
//! threads, `--resume` skips finished cells and gives identical files, the
//! table and the SVG plot are written; the real-dataset path (MANO
//! parameters of the official annotation, `--mano-dir`) on a synthetic MANO
//! pickle; and the calibration of the noise definition against the paper's
//! E_h (7.67 mm at σ = 0.1, 36.11 mm at σ = 0.5), on the synth hands and on
//! the golden MANO poses with the real model (printed; run with
//! `--nocapture` to see the figures).

mod common;

use clap::Parser;
use common::{csv_rows, read};
use hortbench::cli::sweep::{SweepArgs, SweepOutcome, execute};
use hortbench::cli::{Cli, Command};
use hortbench::datasets::hands::{HandPose, ManoDir, forward};
use hortbench::datasets::synth_hand::SynthMano;
use hortbench::datasets::{HandSide, Record, layout, synth};
use hortbench::geometry::vecmath::{norm, sub};
use hortbench::metrics::hand::joint_error_mm;
use hortbench::model::mano::ManoModel;
use hortbench::sweep::{HandModel, NoiseSpec, NoiseUnit, noisy_hand, perturb, standard_normals};
use std::path::{Path, PathBuf};

const SMALL: [&str; 7] = ["--gt-points", "2000", "--pred-points", "2000", "--builtin-points", "1500", "--no-gt-cache"];

fn sweep_args(root: &Path, out: &Path, extra: &[&str]) -> SweepArgs {
    let mut full = vec!["hortbench", "sweep", "--quiet", "--root", root.to_str().unwrap(), "--out", out.to_str().unwrap()];
    full.extend_from_slice(&SMALL);
    full.extend_from_slice(extra);
    match Cli::try_parse_from(full).unwrap().command {
        Command::Sweep(a) => a,
        _ => unreachable!(),
    }
}

fn sweep(root: &Path, out: &Path, extra: &[&str]) -> SweepOutcome {
    execute(&sweep_args(root, out, extra)).unwrap()
}

fn col(text: &str, name: &str) -> Vec<String> {
    let (h, rows) = csv_rows(text);
    let i = h.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name} in {h:?}"));
    rows.into_iter().map(|r| r[i].clone()).collect()
}

fn floats(text: &str, name: &str) -> Vec<f64> {
    col(text, name).iter().map(|s| s.parse().unwrap_or(f64::NAN)).collect()
}

/// Every file under `dir`, relative, sorted.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                out.push(p.strip_prefix(base).unwrap().to_path_buf());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

fn assert_same_tree(a: &Path, b: &Path) {
    let (fa, fb) = (files_under(a), files_under(b));
    assert_eq!(fa, fb);
    for f in fa {
        assert_eq!(std::fs::read(a.join(&f)).unwrap(), std::fs::read(b.join(&f)).unwrap(), "{} differs", f.display());
    }
}

#[test]
fn zero_noise_regenerates_the_gt_hand_and_reproduces_a_plain_run() {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::synth_root(tmp.path(), 6);
    let ds = layout::load(&root, &synth::layout()).unwrap();
    let model = SynthMano::build();
    for r in &ds.records {
        let hand = model.pose(&model.gt_pose(r).unwrap()).unwrap();
        let verts = hortbench::formats::obj::read_vertex_lines(r.hand_mesh.as_ref().unwrap()).unwrap();
        let dv = hand.verts.iter().zip(&verts).map(|(a, b)| norm(sub(*a, *b))).fold(0.0, f64::max);
        let dj = hand.joints.iter().zip(r.hand_joints.as_ref().unwrap()).map(|(a, b)| norm(sub(*a, *b))).fold(0.0, f64::max);
        let dp = norm(sub(hand.palm(), r.hand_palm));
        println!("{}: regenerated GT hand max error: vertices {dv:.2e} m, joints {dj:.2e} m, palm {dp:.2e} m", r.id);
        assert!(dv < 1e-9 && dj < 1e-9 && dp < 1e-9, "{}: {dv:e} {dj:e} {dp:e}", r.id);
    }
    let out = tmp.path().join("out");
    let s = sweep(&root, &out, &["--noise", "0", "--seeds", "0", "--predictor", "palm-sphere,hand-sphere"]);
    let ps = read(&s.dir.join("per_sample.csv"));
    assert!(floats(&ps, "e_h_mm").iter().all(|&x| x == 0.0));
    assert!(floats(&ps, "hand_fit_mm").iter().all(|&x| x < 1e-6));
    assert!(col(&ps, "status").iter().all(|x| x == "ok"));
    // The same methods in a plain run: bit-identical per-sample scores.
    let mut run_args = vec!["--root", root.to_str().unwrap(), "--out", out.to_str().unwrap(), "--predictor", "palm-sphere,hand-sphere"];
    run_args.extend_from_slice(&SMALL);
    hortbench::cli::run::execute(&common::run_args(&run_args)).unwrap();
    for m in ["palm-sphere", "hand-sphere"] {
        let cell = read(&s.dir.join("cells/sigma-0_seed-0").join(m).join("per_sample.csv"));
        assert_eq!(cell, read(&out.join("synth-test").join(m).join("per_sample.csv")), "{m}");
    }
}

#[test]
fn e_h_grows_with_sigma_and_the_hand_conditioned_scores_drop() {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::synth_root(tmp.path(), 4);
    let s = sweep(&root, &tmp.path().join("out"), &["--noise", "0.5,0,0.05,0.2", "--seeds", "0,1", "--predictor", "hand-sphere"]);
    let rows = read(&s.dir.join("sweep.csv"));
    let (sigma, seed, e_h) = (floats(&rows, "sigma_rad"), col(&rows, "seed"), floats(&rows, "e_h_mm"));
    assert_eq!(sigma, [0.0, 0.0, 0.05, 0.05, 0.2, 0.2, 0.5, 0.5], "σ ascending, seeds inside");
    for sd in ["0", "1"] {
        let e: Vec<f64> = e_h.iter().zip(&seed).filter(|(_, s)| *s == sd).map(|(e, _)| *e).collect();
        assert_eq!(e[0], 0.0);
        assert!(e.windows(2).all(|w| w[1] > w[0]), "seed {sd}: {e:?}");
    }
    // Root-relative E_h is named differently and, MANO rotating about the
    // fixed wrist, equals the absolute one here.
    let rr = floats(&rows, "e_h_root_relative_mm");
    assert!(rr.iter().zip(&e_h).all(|(a, b)| (a - b).abs() < 1e-9));
    let f10 = floats(&rows, "fscore_10mm");
    assert!(f10[7] < f10[0] && f10[6] < f10[0], "{f10:?}");
    // Every row carries its parameters.
    for c in ["dataset", "split", "split_hash", "method", "noise", "noise_global", "hand_model", "run_seed", "config_hash"] {
        assert!(col(&rows, c).iter().all(|v| !v.is_empty()), "{c}");
    }
    assert!(col(&rows, "noise_global").iter().all(|v| v == "true"));
    // Without the global rotation the error is smaller.
    let a = sweep(&root, &tmp.path().join("art"), &["--noise", "0.2", "--seeds", "0,1", "--predictor", "hand-sphere", "--noise-global", "false"]);
    let art = floats(&read(&a.dir.join("sweep.csv")), "e_h_mm");
    assert!(art[0] < e_h[4] && art[1] < e_h[5], "{art:?} vs {e_h:?}");
    // σ as each joint's RMS angle is σ/√3 per component.
    let ds = layout::load(&root, &synth::layout()).unwrap();
    let hm = HandModel::Synth(Box::new(SynthMano::build()));
    let at = |sigma: f64, unit| noisy_hand(&hm, &ds.records[0], NoiseSpec { sigma, seed: 3, global: true, unit }).unwrap().e_h_mm;
    assert_eq!(at(0.3, NoiseUnit::JointRms), at(0.3 / 3f64.sqrt(), NoiseUnit::Component));
    let j = sweep(&root, &tmp.path().join("rms"), &["--noise", "0.2", "--seeds", "0", "--predictor", "hand-sphere", "--noise-unit", "joint-rms"]);
    let rows = read(&j.dir.join("sweep.csv"));
    assert_eq!(col(&rows, "noise_unit"), ["joint-rms"]);
    assert!(floats(&rows, "e_h_mm")[0] < e_h[4]);
}

#[test]
fn contact_metrics_fill_the_cr_and_pd_columns_when_scored() {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::synth_root(tmp.path(), 3);
    let s = sweep(&root, &tmp.path().join("out"), &["--noise", "0,0.5", "--seeds", "0", "--predictor", "hand-sphere", "--contact"]);
    let md = read(&s.dir.join("sweep.md"));
    assert!(md.contains("| CD [cm²] ↓ | Cr [%] ↑ | Pd [cm] ↓ |"), "{md}");
    let rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| hand-sphere")).collect();
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|r| !r.contains('–')), "{rows:?}");
    let csv = read(&s.dir.join("sweep.csv"));
    assert!(floats(&csv, "contact_ratio_pct").iter().all(|x| x.is_finite()));
    assert!(floats(&read(&s.dir.join("per_sample.csv")), "penetration_depth_cm").iter().all(|x| x.is_finite()));
}

/// A minimal XML well-formedness check: every tag closes in order, one root.
fn assert_well_formed(svg: &str) -> Vec<String> {
    let mut stack: Vec<String> = Vec::new();
    let mut opened = Vec::new();
    let mut rest = svg;
    let mut roots = 0;
    while let Some(i) = rest.find('<') {
        let j = rest[i..].find('>').expect("unclosed tag") + i;
        let tag = &rest[i + 1..j];
        assert!(!tag.contains('<'), "a '<' inside a tag: {tag}");
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(stack.pop().as_deref(), Some(name.trim()), "mismatched </{name}>");
        } else {
            let name = tag.split_whitespace().next().unwrap().trim_end_matches('/').to_string();
            if stack.is_empty() {
                roots += 1;
            }
            opened.push(name.clone());
            if !tag.ends_with('/') {
                stack.push(name);
            }
        }
        // Attribute values are quoted and balanced.
        assert_eq!(tag.matches('"').count() % 2, 0, "{tag}");
        rest = &rest[j + 1..];
    }
    assert!(stack.is_empty(), "unclosed: {stack:?}");
    assert_eq!(roots, 1);
    assert!(!svg.replace("&amp;", "").replace("&lt;", "").replace("&gt;", "").replace("&quot;", "").contains('&'));
    opened
}

#[test]
fn bit_identical_at_one_and_two_threads_with_table_and_plot() {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::synth_root(tmp.path(), 4);
    let extra = ["--noise", "0,0.1,0.5", "--seeds", "0,1"];
    let a = sweep(&root, &tmp.path().join("t1"), &[&extra[..], &["--threads", "1"]].concat());
    let b = sweep(&root, &tmp.path().join("t2"), &[&extra[..], &["--threads", "2"]].concat());
    assert_same_tree(&a.dir, &b.dir);
    for f in ["sweep.csv", "per_sample.csv", "sweep.md", "sweep.svg", "sweep.toml"] {
        assert!(a.dir.join(f).is_file(), "{f}");
    }
    assert_eq!(csv_rows(&read(&a.dir.join("sweep.csv"))).1.len(), 3 * 2 * 2);
    assert_eq!(csv_rows(&read(&a.dir.join("per_sample.csv"))).1.len(), 3 * 2 * 2 * 4);
    // The appendix table: one row per (method, σ), Cr and Pd as –.
    let md = read(&a.dir.join("sweep.md"));
    assert!(md.contains("| Method | σ [rad] | E_h [mm] ↓ | FS@5mm ↑ | FS@10mm ↑ | CD [cm²] ↓ | Cr | Pd |"), "{md}");
    let rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| palm-sphere") || l.starts_with("| hand-sphere")).collect();
    assert_eq!(rows.len(), 6);
    assert!(rows.iter().all(|r| r.contains("| – | – |")));
    // The plot: an SVG with one polyline per method in each F-score panel.
    let svg = read(&a.dir.join("sweep.svg"));
    assert!(svg.starts_with("<svg"), "{}", &svg[..40]);
    assert!(svg.ends_with("</svg>\n"));
    let tags = assert_well_formed(&svg);
    assert_eq!(tags.iter().filter(|t| *t == "polyline").count(), 2 * 2);
    for panel in ["fscore_5mm", "fscore_10mm"] {
        let start = svg.find(&format!("<g id=\"{panel}\">")).unwrap_or_else(|| panic!("no panel {panel}"));
        let body = &svg[start..start + svg[start..].find("</g>").unwrap()];
        for m in ["palm-sphere", "hand-sphere"] {
            assert_eq!(body.matches(&format!("<polyline class=\"method\" data-method=\"{m}\"")).count(), 1, "{panel} {m}");
        }
        // Three points (σ values) per line.
        let pts = body.split("points=\"").skip(1).map(|p| p[..p.find('"').unwrap()].split(' ').count()).collect::<Vec<_>>();
        assert_eq!(pts, [3, 3]);
    }
}

#[test]
fn resume_skips_finished_cells_and_gives_identical_files() {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::synth_root(tmp.path(), 4);
    let extra = ["--noise", "0,0.3", "--seeds", "0,1", "--predictor", "palm-sphere,hand-sphere"];
    let full = sweep(&root, &tmp.path().join("full"), &extra);
    assert_eq!(full.computed, 2 * 2 * 2 * 4);
    // An interrupted sweep: one cell never started, one cut after one and a
    // half samples, the others finished.
    let part = tmp.path().join("part");
    let first = sweep(&root, &part, &extra);
    let cells = first.dir.join("cells");
    std::fs::remove_file(cells.join("sigma-0.3_seed-1/hand-sphere/samples.jsonl")).unwrap();
    let cut = cells.join("sigma-0_seed-0").join("palm-sphere/samples.jsonl");
    let text = read(&cut);
    let lines: Vec<&str> = text.lines().collect();
    std::fs::write(&cut, format!("{}\n{}", lines[0], &lines[1][..lines[1].len() / 2])).unwrap();
    for f in ["sweep.csv", "sweep.md", "sweep.svg", "per_sample.csv"] {
        std::fs::remove_file(first.dir.join(f)).unwrap();
    }
    let resumed = sweep(&root, &part, &[&extra[..], &["--resume"]].concat());
    assert_eq!(resumed.computed, 4 + 3, "only the missing cell samples are scored");
    assert_same_tree(&full.dir, &resumed.dir);
    // Resuming a finished sweep scores nothing and changes nothing.
    let again = sweep(&root, &tmp.path().join("full"), &[&extra[..], &["--resume"]].concat());
    assert_eq!(again.computed, 0);
    assert_same_tree(&full.dir, &resumed.dir);
    // Without --resume a folder holding results is refused; --force scores everything again.
    let refused = execute(&sweep_args(&root, &part, &extra)).err().expect("refused").to_string();
    assert!(refused.contains("--resume") && refused.contains("--force"), "{refused}");
    assert_eq!(sweep(&root, &part, &[&extra[..], &["--force"]].concat()).computed, 2 * 2 * 2 * 4);
}

/// The MANO forward of the fixture model at a pose (right hand).
fn fixture_pose(i: usize) -> HandPose {
    let mut rng = hortbench::rng::Rng::new(100 + i as u64);
    HandPose {
        side: HandSide::Right,
        pose: (0..48).map(|_| 0.3 * rng.normal()).collect(),
        betas: std::array::from_fn(|_| rng.normal()),
        trans: [0.05 * rng.normal(), 0.05 * rng.normal(), 0.6],
        use_pca: false,
        flat_hand_mean: true,
        center_idx: None,
    }
}

#[test]
fn real_dataset_path_uses_the_annotation_mano_parameters() {
    let tmp = tempfile::tempdir().unwrap();
    let mano = tmp.path().join("mano");
    let model = common::fixtures::mano_dir(&mano);
    // A DexYCB official-layout root from the synth benchmark, with the
    // annotation's hand fields replaced by a MANO hand of the fixture model
    // (hand_poses, hand_shapes, hand_trans, joints, palm, mesh_hand); the
    // second sample has no MANO parameters.
    let synth_root = common::synth_root(tmp.path(), 3);
    let root = tmp.path().join("dexycb");
    std::fs::create_dir_all(root.join("data/mesh_data/mesh_hand")).unwrap();
    std::fs::create_dir_all(root.join("splits")).unwrap();
    std::fs::rename(synth_root.join("data/mesh_obj"), root.join("data/mesh_data/mesh_obj")).unwrap();
    std::fs::rename(synth_root.join("splits/test.json"), root.join("splits/test_s0_5k.json")).unwrap();
    let mut ann: serde_json::Value = serde_json::from_str(&read(&synth_root.join("data/synth_test.json"))).unwrap();
    for (i, a) in ann["annotations"].as_array_mut().unwrap().iter_mut().enumerate() {
        let p = fixture_pose(i);
        let hand = forward(&model, &p).unwrap();
        a["hand_joints_3d"] = serde_json::json!(hand.joints);
        a["hand_palm"] = serde_json::json!(hand.palm());
        if i != 1 {
            a["hand_poses"] = serde_json::json!(p.pose);
            a["hand_shapes"] = serde_json::json!(p.betas);
            a["hand_trans"] = serde_json::json!(p.trans);
        }
        let name = format!("{:08}", a["id"].as_u64().unwrap());
        let mesh = hortbench::geometry::TriMesh { vertices: hand.verts, faces: model.faces.clone() };
        hortbench::formats::obj::write_mesh(&root.join("data/mesh_data/mesh_hand").join(format!("{name}.obj")), &mesh).unwrap();
    }
    std::fs::write(root.join("data/dexycb_test_s0.json"), serde_json::to_string(&ann).unwrap()).unwrap();

    // The loader keeps the parameters.
    let src = hortbench::datasets::source::Source {
        dataset: hortbench::datasets::catalog::DatasetName::Dexycb,
        split: "s0-test".into(),
        root: root.clone(),
        layout: hortbench::datasets::source::LayoutKind::Official,
        split_file: None,
        frame_list: None,
        mano: std::sync::Arc::new(ManoDir::new(None)),
        obman_objects: None,
    };
    let ds = hortbench::datasets::source::open(&src).unwrap();
    assert!(ds.records[0].hand_mano.is_some() && ds.records[1].hand_mano.is_none());
    let hm = HandModel::Mano(std::sync::Arc::new(ManoDir::new(Some(mano.clone()))));
    let zero = noisy_hand(&hm, &ds.records[0], NoiseSpec { sigma: 0.0, seed: 0, global: true, unit: NoiseUnit::Component }).unwrap();
    assert!(zero.input.is_none() && zero.e_h_mm == 0.0 && zero.hand_fit_mm < 1e-9, "{}", zero.hand_fit_mm);
    let n = noisy_hand(&hm, &ds.records[0], NoiseSpec { sigma: 0.1, seed: 0, global: true, unit: NoiseUnit::Component }).unwrap();
    let input = n.input.unwrap();
    assert!(n.e_h_mm > 0.0);
    assert_eq!(input.hand_verts.as_ref().unwrap().len(), 778);
    assert_eq!(input.hand_palm, hortbench::model::mano::palm(input.hand_verts.as_ref().unwrap()).unwrap());
    let want = perturb(&model, ds.records[0].hand_mano.as_ref().unwrap(), &standard_normals(0, &ds.records[0].id), 0.1, true).unwrap();
    assert_eq!(input.hand_mano.as_ref().unwrap().pose, want.pose);
    let err = noisy_hand(&hm, &ds.records[1], NoiseSpec { sigma: 0.1, seed: 0, global: true, unit: NoiseUnit::Component }).unwrap_err();
    assert!(err.contains("no MANO parameters"), "{err}");

    // The command: --mano-dir is required; the sample without parameters is a per-sample status at every σ.
    let args = |extra: &[&str]| {
        let mut v = vec!["--dataset", "dexycb", "--noise", "0,0.1", "--seeds", "0", "--predictor", "hand-sphere"];
        v.extend_from_slice(extra);
        v.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let out = tmp.path().join("out");
    let no_mano = args(&[]);
    let e = execute(&sweep_args(&root, &out, &no_mano.iter().map(String::as_str).collect::<Vec<_>>())).err().unwrap();
    assert!(e.to_string().contains("--mano-dir"), "{e}");
    let with = args(&["--mano-dir", mano.to_str().unwrap()]);
    let s = execute(&sweep_args(&root, &out, &with.iter().map(String::as_str).collect::<Vec<_>>())).unwrap();
    let ps = read(&s.dir.join("per_sample.csv"));
    let (status, reason, e_h) = (col(&ps, "status"), col(&ps, "reason"), col(&ps, "e_h_mm"));
    let id1 = &ds.records[1].id;
    for ((id, st), (re, e)) in col(&ps, "id").iter().zip(&status).zip(reason.iter().zip(&e_h)) {
        if id == id1 {
            assert_eq!(st, "invalid");
            assert!(re.contains("hand noise: the record has no MANO parameters"), "{re}");
            assert!(e.is_empty());
        } else {
            assert_eq!(st, "ok", "{id}: {re}");
            assert!(!e.is_empty());
        }
    }
    assert!(col(&read(&s.dir.join("sweep.csv")), "hand_model").iter().all(|m| m.starts_with("mano:")));
}

// ------------------------------------------------------------ calibration

/// The paper's E_h (DexYCB appendix table).
const PAPER: [(f64, f64); 2] = [(0.1, 7.67), (0.5, 36.11)];

/// Noise draws per hand: `$HORTBENCH_CALIBRATION_SEEDS`, else `default`
/// (the test profile's MANO forward pass takes milliseconds).
fn calibration_seeds(default: u64) -> u64 {
    std::env::var("HORTBENCH_CALIBRATION_SEEDS").ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// Mean E_h (mm) of the GT `poses` perturbed at σ, over seeds 0..seeds.
fn mean_e_h(model: &ManoModel, poses: &[(String, HandPose, [[f64; 3]; 21])], seeds: u64, sigma: f64, global: bool) -> f64 {
    let mut sum = 0.0;
    for (id, p, gj) in poses {
        for seed in 0..seeds {
            let noisy = perturb(model, p, &standard_normals(seed, id), sigma, global).unwrap();
            sum += joint_error_mm(&forward(model, &noisy).unwrap().joints.as_slice().try_into().unwrap(), gj);
        }
    }
    sum / (poses.len() as u64 * seeds) as f64
}

/// The σ at which `f` (increasing, smooth) equals `target`: secant steps
/// from two bracketing evaluations.
fn sigma_for(target: f64, f: impl Fn(f64) -> f64, (mut s0, mut f0): (f64, f64), (mut s1, mut f1): (f64, f64)) -> f64 {
    for _ in 0..8 {
        let s2 = (s1 + (target - f1) * (s1 - s0) / (f1 - f0)).max(1e-6);
        if (s2 - s1).abs() < 1e-5 {
            return s2;
        }
        (s0, f0, s1, f1) = (s1, f1, s2, f(s2));
    }
    s1
}

/// Prints the calibration of one pose set: E_h at σ = 0.1 and 0.5 with and
/// without global-rotation noise, and the σ giving the paper's E_h values.
/// Returns [E(0.1, on), E(0.5, on), E(0.1, off), E(0.5, off)].
fn calibrate(what: &str, model: &ManoModel, poses: &[(String, HandPose)], seeds: u64) -> Vec<f64> {
    let poses: Vec<(String, HandPose, [[f64; 3]; 21])> = poses
        .iter()
        .map(|(id, p)| (id.clone(), p.clone(), forward(model, p).unwrap().joints.as_slice().try_into().unwrap()))
        .collect();
    let mut out = Vec::new();
    println!("calibration on {what} ({} hands x {seeds} seeds):", poses.len());
    for global in [true, false] {
        let f = |s: f64| mean_e_h(model, &poses, seeds, s, global);
        let (e1, e5) = (f(PAPER[0].0), f(PAPER[1].0));
        let s1 = sigma_for(PAPER[0].1, f, (0.1, e1), (0.5, e5));
        let s5 = sigma_for(PAPER[1].1, f, (0.1, e1), (0.5, e5));
        println!(
            "  noise_global={global:<5}: E_h(0.1) = {e1:6.2} mm, E_h(0.5) = {e5:6.2} mm (paper 7.67 / 36.11, ratio {:.2} / 4.71); \
             7.67 mm at sigma = {s1:.4} (x{:.3}), 36.11 mm at sigma = {s5:.4} (x{:.3})",
            e5 / e1,
            s1 / 0.1,
            s5 / 0.5,
        );
        // The variant whose σ is each joint's RMS rotation angle (σ/√3 per component).
        let (r1, r5) = (f(PAPER[0].0 / 3f64.sqrt()), f(PAPER[1].0 / 3f64.sqrt()));
        println!("    sigma/sqrt(3) per component: E_h(0.1) = {r1:6.2} mm, E_h(0.5) = {r5:6.2} mm");
        assert!(e5 > e1 && e1 > 0.0);
        out.extend([e1, e5]);
    }
    assert!(out[0] > out[2] && out[1] > out[3], "global rotation noise adds error");
    out
}

#[test]
fn calibration_on_the_synth_hands() {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::synth_root(tmp.path(), synth::DEFAULT_COUNT);
    let ds = layout::load(&root, &synth::layout()).unwrap();
    let sm = SynthMano::build();
    let poses: Vec<(String, HandPose)> = ds.records.iter().map(|r: &Record| (r.id.clone(), sm.gt_pose(r).unwrap())).collect();
    // The synth-MANO hands in the model's own vertex order (E_h needs joints only).
    let seeds = calibration_seeds(1);
    let e = calibrate("the synth hands (synth-MANO)", &sm.model, &poses, seeds);
    // The command's E_h is the same figure (GT joints from the annotation).
    let hm = HandModel::Synth(Box::new(sm));
    let mut sum = 0.0;
    for r in &ds.records {
        for seed in 0..seeds {
            sum += noisy_hand(&hm, r, NoiseSpec { sigma: 0.1, seed, global: true, unit: NoiseUnit::Component }).unwrap().e_h_mm;
        }
    }
    let via_sweep = sum / (ds.records.len() as u64 * seeds) as f64;
    assert!((via_sweep - e[0]).abs() < 1e-9, "{via_sweep} vs {}", e[0]);
}

#[test]
#[cfg_attr(not(hortbench_shared), ignore = "needs ../shared/golden and ../shared/mano")]
fn calibration_on_the_golden_mano_poses() {
    let (Some(mano), Some(golden)) = (
        common::shared_file("mano/MANO_RIGHT.pkl", "calibration_on_the_golden_mano_poses"),
        common::shared_file("golden/mano/mano_golden.safetensors", "calibration_on_the_golden_mano_poses"),
    ) else {
        return;
    };
    let model = ManoModel::load(&mano, HandSide::Right).unwrap();
    let bytes = std::fs::read(golden).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let f64s = |name: &str| -> Vec<f64> {
        let t = st.tensor(name).unwrap();
        t.data().chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().unwrap())).collect()
    };
    let poses_of = |config: &str, use_pca: bool, flat: bool| -> Vec<(String, HandPose)> {
        let (pose, betas, trans) = (f64s(&format!("{config}/pose_coeffs")), f64s(&format!("{config}/betas")), f64s(&format!("{config}/trans")));
        (0..betas.len() / 10)
            .map(|i| {
                let p = HandPose {
                    side: HandSide::Right,
                    pose: pose[i * 48..(i + 1) * 48].to_vec(),
                    betas: betas[i * 10..(i + 1) * 10].try_into().unwrap(),
                    trans: trans[i * 3..(i + 1) * 3].try_into().unwrap(),
                    use_pca,
                    flat_hand_mean: flat,
                    center_idx: None,
                };
                (format!("{config}-{i}"), p)
            })
            .collect()
    };
    let seeds = calibration_seeds(4);
    // hands_components: orthonormal rows make noise on PCA coefficients the
    // same in distribution as noise on the 45 axis-angle values.
    let c = &model.hands_components;
    let ortho = (0..45 * 45).map(|k| ((0..45).map(|i| c[k / 45 * 45 + i] * c[k % 45 * 45 + i]).sum::<f64>() - if k / 45 == k % 45 { 1.0 } else { 0.0 }).abs()).fold(0.0, f64::max);
    println!("MANO hands_components: max |C C^T - I| = {ortho:.3e}");
    calibrate("the golden aa_flat poses (real MANO, random articulation N(0, 0.35^2))", &model, &poses_of("aa_flat", false, true), seeds);
    let pca = poses_of("pca45_mean", true, false);
    calibrate("the golden pca45_mean poses (real MANO, DexYCB convention)", &model, &pca, seeds);
    // Variant: noise on DexYCB's own parameters (3 global + 45 PCA coefficients, mean added after).
    for global in [true, false] {
        let e: Vec<f64> = PAPER
            .iter()
            .map(|&(sigma, _)| {
                let mut sum = 0.0;
                for (id, p) in &pca {
                    let gj = forward(&model, p).unwrap().joints;
                    for seed in 0..seeds {
                        let z = standard_normals(seed, id);
                        let mut q = p.clone();
                        for (i, x) in q.pose.iter_mut().enumerate() {
                            if i >= 3 || global {
                                *x += sigma * z[i];
                            }
                        }
                        let h = forward(&model, &q).unwrap();
                        sum += joint_error_mm(&h.joints.as_slice().try_into().unwrap(), &gj.as_slice().try_into().unwrap());
                    }
                }
                sum / (pca.len() as u64 * seeds) as f64
            })
            .collect();
        println!("  noise on the PCA coefficients, noise_global={global:<5}: E_h(0.1) = {:6.2} mm, E_h(0.5) = {:6.2} mm", e[0], e[1]);
    }
}
