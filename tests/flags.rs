//! No option is silently ignored (issue 16, item 8): for every subcommand,
//! every option its `--help` lists has a witness here, an invocation that
//! adds it (with a value other than the default) to a working base
//! invocation. The witness passes when the command then either does
//! something observably different (exit code, stdout, stderr or any file
//! it writes) or refuses with a usage error (exit 2). An option added to the
//! CLI without a witness fails the test, so a new flag is considered once.
//!
//! Each invocation runs in the same folder, rebuilt from scratch, so that
//! paths in the outputs are equal; durations on stderr are masked.

mod common;

use clap::CommandFactory;
use hortbench::formats::{npy, ply};
use hortbench::model::hort::{Checkpoint, HortConfig};
use std::path::{Path, PathBuf};

/// One option's witness: the arguments that add it (replacing the base's
/// own occurrence of the same flag), base flags it replaces, and whether
/// the folder first holds the base invocation's results.
struct Witness {
    flag: &'static str,
    args: Vec<&'static str>,
    drop: Vec<&'static str>,
    prior: bool,
}

fn w(flag: &'static str, args: &[&'static str]) -> Witness {
    Witness { flag, args: args.to_vec(), drop: Vec::new(), prior: false }
}
fn prior(flag: &'static str, args: &[&'static str]) -> Witness {
    Witness { prior: true, ..w(flag, args) }
}
fn instead(flag: &'static str, args: &[&'static str], drop: &[&'static str]) -> Witness {
    Witness { drop: drop.to_vec(), ..w(flag, args) }
}

/// A subcommand, how to set up its inputs, its base invocation and the witnesses.
struct Scenario {
    words: &'static [&'static str],
    setup: fn(&Path),
    base: Vec<&'static str>,
    witnesses: Vec<Witness>,
}

#[derive(PartialEq, Debug)]
struct Observation {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    files: Vec<(PathBuf, Vec<u8>)>,
}

fn mask_durations(s: &str) -> String {
    // Floating-point numbers (timings) become `#`; integers (counts) stay.
    let b = s.as_bytes();
    let mut out = String::with_capacity(s.len());
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let start = i;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
            if i + 1 < b.len() && b[i] == b'.' && b[i + 1].is_ascii_digit() {
                i += 1;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
                out.push('#');
            } else {
                out.push_str(&s[start..i]);
            }
        } else {
            let c = s[i..].chars().next().unwrap();
            out.push(c);
            i += c.len_utf8();
        }
    }
    out
}


fn invoke(work: &Path, words: &[&str], args: &[&str]) -> std::process::Output {
    std::process::Command::new(common::binary())
        .current_dir(work)
        .env("HORTBENCH_CACHE_DIR", work.join("cache"))
        .args(words)
        .args(args)
        .output()
        .unwrap()
}

/// The base arguments with `w` applied: its flag (and dropped flags) removed with their values, its arguments added.
fn with(base: &[&'static str], wit: &Witness) -> Vec<&'static str> {
    let mut out = Vec::new();
    let mut i = 0;
    let gone = |a: &str| a == format!("--{}", wit.flag) || wit.drop.iter().any(|d| a == format!("--{d}"));
    while i < base.len() {
        if gone(base[i]) {
            i += 1;
            while i < base.len() && !base[i].starts_with("--") {
                i += 1;
            }
            continue;
        }
        out.push(base[i]);
        i += 1;
    }
    out.extend_from_slice(&wit.args);
    out
}

fn observe(root: &Path, sc: &Scenario, args: &[&str], prior: bool) -> Observation {
    let work = root.join("work");
    if work.exists() {
        std::fs::remove_dir_all(&work).unwrap();
    }
    std::fs::create_dir_all(&work).unwrap();
    (sc.setup)(&work);
    if prior {
        invoke(&work, sc.words, &sc.base);
    }
    let o = invoke(&work, sc.words, args);
    Observation {
        code: o.status.code(),
        stdout: mask_durations(&String::from_utf8_lossy(&o.stdout)),
        stderr: mask_durations(&String::from_utf8_lossy(&o.stderr)),
        files: common::tree(&work),
    }
}

/// The long options of a subcommand, as its `--help` lists them.
fn options(words: &[&str]) -> Vec<String> {
    let mut cmd = hortbench::cli::Cli::command();
    for w in words {
        cmd = cmd.find_subcommand(w).unwrap_or_else(|| panic!("no subcommand {w}")).clone();
    }
    cmd.get_arguments()
        .filter(|a| !a.is_positional() && !a.is_hide_set())
        .filter_map(|a| a.get_long().map(String::from))
        .filter(|l| l != "help" && l != "version")
        .collect()
}

fn check(sc: Scenario) {
    let name = sc.words.join(" ");
    let opts = options(sc.words);
    let missing: Vec<&String> = opts.iter().filter(|o| !sc.witnesses.iter().any(|w| w.flag == o.as_str())).collect();
    assert!(missing.is_empty(), "`{name}` options without a witness (add one to tests/flags.rs): {missing:?}");
    let stale: Vec<&str> = sc.witnesses.iter().map(|w| w.flag).filter(|f| !opts.iter().any(|o| o == f)).collect();
    assert!(stale.is_empty(), "`{name}` witnesses of options it no longer has: {stale:?}");
    let tmp = tempfile::tempdir().unwrap();
    let base = observe(tmp.path(), &sc, &sc.base, false);
    assert!(matches!(base.code, Some(0 | 1 | 3)), "`{name}` base invocation failed: {}", base.stderr);
    let base_prior = sc.witnesses.iter().any(|w| w.prior).then(|| observe(tmp.path(), &sc, &sc.base, true));
    let mut ignored = Vec::new();
    for wit in &sc.witnesses {
        let args = with(&sc.base, wit);
        let o = observe(tmp.path(), &sc, &args, wit.prior);
        let reference = if wit.prior { base_prior.as_ref().unwrap() } else { &base };
        let usage_error = o.code == Some(2) && !o.stderr.trim().is_empty();
        if !usage_error && o == *reference {
            ignored.push(format!("--{} ({})", wit.flag, wit.args.join(" ")));
        }
    }
    assert!(ignored.is_empty(), "`{name}` options that changed nothing and were not refused: {ignored:?}");
}

// ---- inputs ---------------------------------------------------------------------

const IDS: usize = 4;

/// `synth` (4 samples) and `synth2` (another seed, 3 samples), `preds` (camera-frame
/// GT vertices; the last id has none, so runs finish with exit 3), `preds2`
/// (all ids), `two.json` (two split ids).
fn data(work: &Path) {
    let root = work.join("synth");
    hortbench::datasets::synth::generate(&root, 2025, IDS).unwrap();
    hortbench::datasets::synth::generate(&work.join("synth2"), 7, IDS - 1).unwrap();
    let ids: Vec<String> = serde_json::from_str(&std::fs::read_to_string(root.join("splits/test.json")).unwrap()).unwrap();
    for (dir, n) in [("preds", IDS - 1), ("preds2", IDS)] {
        std::fs::create_dir_all(work.join(dir)).unwrap();
        for id in &ids[..n] {
            let mesh = hortbench::formats::read_mesh(&root.join("data/mesh_obj").join(format!("{id}.obj"))).unwrap();
            let pts: Vec<[f32; 3]> = mesh.vertices.iter().map(|v| v.map(|x| x as f32)).collect();
            std::fs::write(work.join(dir).join(format!("{id}.npy")), npy::points_to_npy_f32(&pts)).unwrap();
        }
    }
    std::fs::write(work.join("two.json"), serde_json::to_string(&ids[..2]).unwrap()).unwrap();
}

fn run_in(work: &Path, args: &[&str]) {
    let o = invoke(work, &["run"], &[&["--root", "synth", "--gt-points", "300", "--pred-points", "300", "--builtin-points", "300"][..], args].concat());
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
}

/// [`data`] plus a finished run of `gt` with saved clouds in `runs/` and a copy in `runs2/`.
fn data_and_run(work: &Path) {
    data(work);
    run_in(work, &["--predictor", "gt", "--out", "runs", "--save-clouds", "--quiet"]);
    run_in(work, &["--predictor", "gt", "--out", "runs2", "--quiet"]);
}

/// [`data`] plus the two shards of a `gt` run.
fn data_and_shards(work: &Path) {
    data(work);
    for s in ["0/2", "1/2"] {
        run_in(work, &["--predictor", "gt", "--out", "out", "--shard", s, "--quiet"]);
    }
}

/// [`data`] with the last GT mesh cut (so a sweep has a failed sample).
fn data_broken_gt(work: &Path) {
    data(work);
    let dir = work.join("synth/data/mesh_obj");
    let last = common::tree(&dir).last().unwrap().0.clone();
    std::fs::write(dir.join(last), "v 0 0 0\nf 1").unwrap();
}

/// A tiny model checkpoint (and a second one), a 16×16 JPEG (and a copy),
/// a hand file (and a moved one).
fn model_inputs(work: &Path) {
    Checkpoint::random(&HortConfig::tiny(), 4).unwrap().save_safetensors(&work.join("w.safetensors")).unwrap();
    Checkpoint::random(&HortConfig::tiny(), 5).unwrap().save_safetensors(&work.join("w2.safetensors")).unwrap();
    std::fs::write(work.join("img.jpg"), common::fixtures::tiny_jpeg()).unwrap();
    std::fs::write(work.join("img2.jpg"), common::fixtures::tiny_jpeg()).unwrap();
    for (name, dz) in [("hand.json", 0.0), ("hand2.json", 0.05)] {
        let verts: Vec<[f64; 3]> = (0..778)
            .map(|i| {
                let a = i as f64 * 0.37;
                [0.04 * a.cos(), 0.04 * (a * 1.3).sin(), 0.5 + dz + 0.02 * (a * 0.7).cos()]
            })
            .collect();
        let joints: Vec<[f64; 3]> = (0..21).map(|j| verts[j * 37]).collect();
        std::fs::write(work.join(name), serde_json::json!({ "verts": verts, "joints": joints }).to_string()).unwrap();
    }
}

/// A 3 cm sphere of 2,000 points as a PLY cloud.
fn cloud(work: &Path) {
    let n = 2000;
    let pts: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let (r, phi) = ((1.0 - z * z).sqrt(), i as f64 * 2.399963);
            [(0.03 * r * phi.cos()) as f32, (0.03 * r * phi.sin()) as f32, (0.5 + 0.03 * z) as f32]
        })
        .collect();
    std::fs::write(work.join("cloud.ply"), ply::points_to_ply(&pts, None)).unwrap();
}

fn nothing(_: &Path) {}

/// Witnesses of the dataset options every dataset-reading command shares.
fn dataset_witnesses() -> Vec<Witness> {
    vec![
        w("dataset", &["--dataset", "obman"]),
        w("root", &["--root", "synth2"]),
        w("split", &["--split", "train"]),
        w("layout", &["--layout", "raw"]),
        w("split-file", &["--split-file", "two.json"]),
        w("frame-list", &["--frame-list", "two.json"]),
        w("mano-dir", &["--mano-dir", "synth"]),
        w("obman-objects", &["--obman-objects", "all"]),
        w("cache-dir", &["--cache-dir", "cache2"]),
        w("synth-seed", &["--synth-seed", "3"]),
        w("synth-count", &["--synth-count", "2"]),
    ]
}

/// Witnesses shared by `run` and `sweep`: predictors, protocol, contact, output.
fn scoring_witnesses() -> Vec<Witness> {
    vec![
        w("predictor", &["--predictor", "gt"]),
        w("builtin-points", &["--builtin-points", "100"]),
        w("noise-mm", &["--noise-mm", "3"]),
        w("sphere-radius-mm", &["--sphere-radius-mm", "30"]),
        w("seed", &["--seed", "5"]),
        w("gt-points", &["--gt-points", "200"]),
        w("pred-points", &["--pred-points", "200"]),
        w("fscore-mm", &["--fscore-mm", "2"]),
        w("fix-left-mirror", &["--fix-left-mirror"]),
        w("contact", &["--contact"]),
        w("hand", &["--hand", "predicted"]),
        w("contact-route", &["--contact-route", "points"]),
        w("alpha-mm", &["--alpha-mm", "5"]),
        w("contact-tolerance-mm", &["--contact-tolerance-mm", "2"]),
        w("out", &["--out", "out2"]),
        prior("resume", &["--resume"]),
        prior("force", &["--force"]),
        w("limit", &["--limit", "2"]),
        w("no-gt-cache", &["--no-gt-cache"]),
        w("save-clouds", &["--save-clouds"]),
        w("allow-failures", &["--allow-failures"]),
        w("threads", &["--threads", "7"]),
        w("quiet", &["--quiet"]),
    ]
}

// ---- the subcommands --------------------------------------------------------------

#[test]
fn run_options_are_honoured_or_refused() {
    let mut witnesses = dataset_witnesses();
    witnesses.extend(scoring_witnesses());
    witnesses.extend([
        w("predictions", &["--predictions", "preds2"]),
        w("method", &["--method", "other"]),
        w("no-unit-check", &["--no-unit-check"]),
        w("model", &["--model", "hort"]),
        w("weights", &["--weights", "w.safetensors"]),
        w("model-preset", &["--model-preset", "tiny"]),
        w("model-hands", &["--model-hands", "preds"]),
        w("unmirror", &["--unmirror"]),
        w("events", &["--events", "ev.jsonl"]),
        w("shard", &["--shard", "0/2"]),
        w("save-baseline", &["--save-baseline", "b"]),
        w("baselines-dir", &["--baselines-dir", "bl"]),
    ]);
    check(Scenario {
        words: &["run"],
        setup: data,
        base: vec!["--root", "synth", "--predictions", "preds", "--method", "m", "--gt-points", "300", "--pred-points", "300", "--out", "out"],
        witnesses,
    });
}

#[test]
fn sweep_options_are_honoured_or_refused() {
    let mut witnesses = dataset_witnesses();
    witnesses.extend(scoring_witnesses());
    witnesses.extend([
        w("noise", &["--noise", "0.1"]),
        w("seeds", &["--seeds", "1"]),
        w("noise-global", &["--noise-global", "false"]),
        w("noise-unit", &["--noise-unit", "joint-rms"]),
    ]);
    check(Scenario {
        words: &["sweep"],
        setup: data_broken_gt,
        base: vec!["--root", "synth", "--noise", "0", "--seeds", "0", "--gt-points", "300", "--pred-points", "300", "--builtin-points", "300", "--out", "out"],
        witnesses,
    });
}

#[test]
fn dataset_commands_options_are_honoured_or_refused() {
    let mut witnesses = dataset_witnesses();
    witnesses.extend([w("id", &["--id", "00000017"]), w("limit", &["--limit", "1"]), w("all", &["--all"])]);
    check(Scenario { words: &["inspect"], setup: data, base: vec!["--root", "synth"], witnesses });
    check(Scenario { words: &["splits", "verify"], setup: data, base: vec!["--root", "synth"], witnesses: dataset_witnesses() });
    for (words, extra) in [(&["validate"][..], None), (&["import"][..], Some(w("out", &["--out", "imp2"])))] {
        let mut witnesses = dataset_witnesses();
        witnesses.extend([
            w("format", &["--format", "hort"]),
            w("from", &["--from", "preds2"]),
            w("units", &["--units", "mm"]),
            w("threads", &["--threads", "7"]),
        ]);
        let mut base = vec!["--format", "generic", "--from", "preds", "--root", "synth"];
        if let Some(e) = extra {
            witnesses.push(e);
            base.extend(["--out", "imp"]);
        }
        check(Scenario { words, setup: data, base, witnesses });
    }
}

#[test]
fn run_folder_commands_options_are_honoured_or_refused() {
    check(Scenario {
        words: &["rescore"],
        setup: data_and_run,
        base: vec!["runs/synth-test/gt"],
        witnesses: vec![w("fscore-mm", &["--fscore-mm", "3"]), w("out", &["--out", "r2"]), prior("force", &["--force"])],
    });
    check(Scenario {
        words: &["merge"],
        setup: data_and_shards,
        base: vec!["out/synth-test-shard-0-of-2/gt", "out/synth-test-shard-1-of-2/gt", "--out", "merged"],
        witnesses: vec![w("out", &["--out", "m2"]), prior("force", &["--force"])],
    });
    check(Scenario {
        words: &["report"],
        setup: data_and_run,
        base: vec!["runs/synth-test/gt"],
        witnesses: vec![
            w("paper", &["--paper", "tab2-dexycb"]),
            w("paper-dir", &["--paper-dir", "pp"]),
            w("group", &["--group", "dexycb"]),
            w("format", &["--format", "tex"]),
            w("out", &["--out", "t.md"]),
        ],
    });
    check(Scenario {
        words: &["compare"],
        setup: data_and_run,
        base: vec!["runs2", "runs"],
        witnesses: vec![
            w("baseline", &["--baseline", "x"]),
            w("save-baseline", &["--save-baseline", "s"]),
            w("baselines-dir", &["--baselines-dir", "bl"]),
            w("tol", &["--tol", "fs5=0.1"]),
            w("no-per-sample", &["--no-per-sample"]),
        ],
    });
    check(Scenario {
        words: &["pictures"],
        setup: data_and_run,
        base: vec!["runs/synth-test/gt", "--size", "64", "--views", "1"],
        witnesses: vec![
            w("metric", &["--metric", "chamfer_cm2"]),
            w("best", &["--best", "1"]),
            w("worst", &["--worst", "1"]),
            w("views", &["--views", "2"]),
            w("size", &["--size", "72"]),
            w("max-error-mm", &["--max-error-mm", "3"]),
            w("out", &["--out", "pics"]),
        ],
    });
}

#[test]
fn file_and_model_commands_options_are_honoured_or_refused() {
    check(Scenario {
        words: &["synth"],
        setup: nothing,
        base: vec!["--out", "s", "--count", "2"],
        witnesses: vec![w("out", &["--out", "s2"]), w("seed", &["--seed", "3"]), w("count", &["--count", "3"])],
    });
    check(Scenario {
        words: &["mesh"],
        setup: cloud,
        base: vec!["cloud.ply", "--out", "m.ply"],
        witnesses: vec![w("out", &["--out", "m2.ply"]), w("alpha-mm", &["--alpha-mm", "20"]), w("palm", &["--palm", "0,0,0.5"])],
    });
    check(Scenario {
        words: &["predict"],
        setup: model_inputs,
        base: vec![
            "--image", "img.jpg", "--hand", "hand.json", "--weights", "w.safetensors", "--preset", "tiny", "--detection-box", "0,0,16,16",
            "--intrinsics", "400,400,8,8", "--out", "o",
        ],
        witnesses: vec![
            w("image", &["--image", "img2.jpg"]),
            w("hand", &["--hand", "hand2.json"]),
            w("weights", &["--weights", "w2.safetensors"]),
            w("preset", &["--preset", "full"]),
            instead("crop-box", &["--crop-box", "0,0,16,16"], &["detection-box"]),
            w("detection-box", &["--detection-box", "2,2,12,12"]),
            w("intrinsics", &["--intrinsics", "300,300,8,8"]),
            w("left", &["--left"]),
            w("unmirror", &["--unmirror"]),
            w("out", &["--out", "o2"]),
            w("name", &["--name", "x"]),
        ],
    });
    check(Scenario {
        words: &["convert"],
        setup: model_inputs,
        base: vec!["w.safetensors", "--out", "c.safetensors", "--preset", "tiny"],
        witnesses: vec![w("out", &["--out", "c2.safetensors"]), w("preset", &["--preset", "full"])],
    });
    check(Scenario {
        words: &["bench"],
        setup: model_inputs,
        base: vec!["--preset", "tiny", "--reps", "1", "--threads", "1", "--out", "b"],
        witnesses: vec![
            // The tiny checkpoint does not fit the full preset: refused (a full-size random model would take minutes here).
            w("preset", &["--preset", "full", "--weights", "w.safetensors"]),
            w("weights", &["--weights", "w.safetensors"]),
            w("seed", &["--seed", "3"]),
            w("reps", &["--reps", "2"]),
            w("threads", &["--threads", "2"]),
            w("alpha-mm", &["--alpha-mm", "20"]),
            w("method", &["--method", "other"]),
            w("out", &["--out", "b2"]),
            w("quiet", &["--quiet"]),
            prior("force", &["--force"]),
        ],
    });
    check(Scenario {
        words: &["model", "info"],
        setup: model_inputs,
        base: vec!["--preset", "tiny"],
        witnesses: vec![w("preset", &["--preset", "full"]), w("weights", &["--weights", "w.safetensors"]), w("all-keys", &["--all-keys"])],
    });
}

/// Every subcommand with options is covered by a scenario above.
#[test]
fn every_subcommand_has_a_scenario() {
    let covered = [
        "run", "sweep", "inspect", "splits verify", "validate", "import", "rescore", "merge", "report", "compare", "pictures", "synth", "mesh",
        "predict", "convert", "model info", "bench",
    ];
    fn leaves(cmd: &clap::Command, prefix: &str, out: &mut Vec<(String, bool)>) {
        for s in cmd.get_subcommands().filter(|s| s.get_name() != "help") {
            let name = if prefix.is_empty() { s.get_name().to_string() } else { format!("{prefix} {}", s.get_name()) };
            if s.has_subcommands() {
                leaves(s, &name, out);
            } else {
                let has_options = s.get_arguments().any(|a| !a.is_positional() && a.get_long().is_some_and(|l| l != "help"));
                out.push((name, has_options));
            }
        }
    }
    let mut all = Vec::new();
    leaves(&hortbench::cli::Cli::command(), "", &mut all);
    let uncovered: Vec<&String> = all.iter().filter(|(n, opts)| *opts && !covered.contains(&n.as_str())).map(|(n, _)| n).collect();
    assert!(uncovered.is_empty(), "subcommands without a scenario in tests/flags.rs: {uncovered:?}");
}
