//! `hortbench compare`: exit 0 within tolerance, 1 on a planted regression
//! (direction-aware: only a worsening beyond the tolerance counts), 2 on
//! runs of another dataset, split or protocol; named baselines; the
//! per-sample count.

mod common;

use common::{hortbench, read, synth_root};
use std::path::{Path, PathBuf};

/// Two built-in methods on the first `limit` samples of a 4-sample synth, small point counts.
fn make_runs(tmp: &Path, name: &str, limit: &str, extra: &[&str]) -> PathBuf {
    let root = tmp.join("synth");
    if !root.exists() {
        synth_root(tmp, 4);
    }
    let out = tmp.join(name);
    let mut args = vec![
        "run", "--root", root.to_str().unwrap(), "--predictor", "gt-noisy,palm-sphere", "--limit", limit, "--gt-points", "2000", "--pred-points", "2000",
        "--builtin-points", "2000", "--out", out.to_str().unwrap(), "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = hortbench(&args);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    out.join(format!("synth-test-first{limit}"))
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let t = to.join(p.file_name().unwrap());
        if p.is_dir() { copy_dir(&p, &t) } else { std::fs::copy(&p, &t).map(|_| ()).unwrap() }
    }
}

/// Adds `delta` to the mean of `metric` in a run's summary.json.
fn plant(run: &Path, metric: &str, delta: f64) {
    let p = run.join("summary.json");
    let mut v: serde_json::Value = serde_json::from_str(&read(&p)).unwrap();
    let m = &mut v["metrics"][metric]["mean"];
    *m = serde_json::json!(m.as_f64().unwrap() + delta);
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

fn compare(args: &[&str]) -> (Option<i32>, String, String) {
    let mut full = vec!["compare"];
    full.extend_from_slice(args);
    let o = hortbench(&full);
    (o.status.code(), String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The status cell of `label` in the table of `method`.
fn status(out: &str, method: &str, label: &str) -> String {
    let block = out.split(&format!("`{method}` on")).nth(1).unwrap_or_else(|| panic!("no table for {method}:\n{out}"));
    let line = block.lines().find(|l| l.starts_with(&format!("| {label} "))).unwrap_or_else(|| panic!("no row {label}:\n{block}"));
    line.split('|').map(str::trim).nth(6).unwrap().to_string()
}

#[test]
fn planted_regressions_fail_and_changes_within_tolerance_pass() {
    let tmp = tempfile::tempdir().unwrap();
    let base = make_runs(tmp.path(), "base", "3", &[]);
    let new = tmp.path().join("new");
    copy_dir(&base, &new);

    let (code, out, err) = compare(&[s(&new), s(&base)]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(out.contains("No regression: 2 method(s)"), "{out}");
    assert_eq!(status(&out, "gt-noisy", "FS@5mm ↑"), "within tol");

    // F@5 (higher is better) drops by 0.01: a regression at tol 0.002, not at 0.02.
    plant(&new.join("gt-noisy"), "fscore_5mm", -0.01);
    let (code, out, _) = compare(&[s(&new), s(&base), "--tol", "fs5=0.002"]);
    assert_eq!(code, Some(1), "{out}");
    assert_eq!(status(&out, "gt-noisy", "FS@5mm ↑"), "REGRESSION");
    assert_eq!(status(&out, "palm-sphere", "FS@5mm ↑"), "within tol");
    assert!(out.contains("REGRESSION in 1 of 2 method(s): gt-noisy on synth test-first3"), "{out}");
    let (code, out, _) = compare(&[s(&new), s(&base), "--tol", "fs5=0.02"]);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(status(&out, "gt-noisy", "FS@5mm ↑"), "within tol");

    // CD (lower is better): a large drop is an improvement, never a regression ...
    plant(&new.join("gt-noisy"), "fscore_5mm", 0.01);
    plant(&new.join("palm-sphere"), "chamfer_cm2", -5.0);
    let (code, out, _) = compare(&[s(&new), s(&base), "--tol", "cd=0.05"]);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(status(&out, "palm-sphere", "CD [cm²] ↓"), "better");
    // ... and a rise beyond the tolerance is one.
    plant(&new.join("palm-sphere"), "chamfer_cm2", 5.1);
    let (code, out, _) = compare(&[s(&new), s(&base), "--tol", "fs5=0.002,cd=0.05"]);
    assert_eq!(code, Some(1), "{out}");
    assert_eq!(status(&out, "palm-sphere", "CD [cm²] ↓"), "REGRESSION");
    let (code, _, _) = compare(&[s(&new), s(&base), "--tol", "fs5=0.002,cd=0.2"]);
    assert_eq!(code, Some(0));

    // A bad tolerance is a usage error.
    let (code, _, err) = compare(&[s(&new), s(&base), "--tol", "fs5=abc"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("not a number"), "{err}");
}

#[test]
fn runs_of_another_dataset_split_or_protocol_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let base = make_runs(tmp.path(), "base", "3", &[]);

    // Another split (first 2 ids instead of 3): nothing in common.
    let other = make_runs(tmp.path(), "other", "2", &[]);
    let (code, _, err) = compare(&[s(&other), s(&base)]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("share no dataset, split and method"), "{err}");

    // Same names, other dataset content: the split hash differs.
    let edited = tmp.path().join("edited");
    copy_dir(&base, &edited);
    let toml = edited.join("gt-noisy").join("run.toml");
    let text = read(&toml);
    let hash_line = text.lines().find(|l| l.starts_with("split_hash")).unwrap().to_string();
    std::fs::write(&toml, text.replace(&hash_line, "split_hash = \"0000\"")).unwrap();
    let (code, _, err) = compare(&[s(&edited), s(&base)]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("split ids differs") && err.contains("dataset.split_hash 0000 vs "), "{err}");

    // Same data, another scoring configuration (seed).
    let seeded = tmp.path().join("seeded");
    copy_dir(&base, &seeded);
    let toml = seeded.join("palm-sphere").join("run.toml");
    std::fs::write(&toml, read(&toml).replace("seed = 0\n", "seed = 1\n")).unwrap();
    let (code, _, err) = compare(&[s(&seeded), s(&base)]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("scoring configuration"), "{err}");

    // A baseline method the new runs lack.
    let partial = tmp.path().join("partial");
    copy_dir(&base.join("gt-noisy"), &partial.join("gt-noisy"));
    let (code, _, err) = compare(&[s(&partial), s(&base)]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("the baseline has palm-sphere"), "{err}");
}

#[test]
fn named_baselines_and_the_per_sample_count() {
    let tmp = tempfile::tempdir().unwrap();
    let bl = tmp.path().join("baselines");
    let base = make_runs(tmp.path(), "base", "3", &["--save-baseline", "main", "--baselines-dir", s(&bl)]);
    for m in ["gt-noisy", "palm-sphere"] {
        for f in ["summary.json", "run.toml", "per_sample.csv"] {
            let saved = bl.join("main").join("synth-test-first3").join(m).join(f);
            assert_eq!(read(&saved), read(&base.join(m).join(f)), "{}", saved.display());
        }
    }
    let (code, out, err) = compare(&[s(&base), "--baseline", "main", "--baselines-dir", s(&bl)]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert_eq!(status(&out, "gt-noisy", "FS@10mm ↑"), "within tol");

    let (code, _, err) = compare(&[s(&base), "--baseline", "nope", "--baselines-dir", s(&bl)]);
    assert_eq!(code, Some(2));
    assert!(err.contains("no baseline `nope`") && err.contains("main"), "{err}");
    let (code, _, err) = compare(&[s(&base), "--save-baseline", "../x", "--baselines-dir", s(&bl)]);
    assert_eq!(code, Some(2));
    assert!(err.contains("baseline name"), "{err}");

    // One sample's F@5 drops by 0.3 in per_sample.csv (the mean is left alone):
    // counted as 1 of 3 samples worse, reported but not a regression of the mean.
    let new = tmp.path().join("new");
    copy_dir(&base, &new);
    let csv_path = new.join("gt-noisy").join("per_sample.csv");
    let csv = read(&csv_path);
    let (header, rows) = common::csv_rows(&csv);
    let col = header.iter().position(|h| h == "fscore_5mm").unwrap();
    let old: f64 = rows[1][col].parse().unwrap();
    let line = csv.lines().nth(2).unwrap();
    std::fs::write(&csv_path, csv.replace(line, &line.replace(&rows[1][col], &format!("{}", old - 0.3)))).unwrap();
    let (code, out, _) = compare(&[s(&new), "--baseline", "main", "--baselines-dir", s(&bl), "--tol", "fs5=0.002"]);
    assert_eq!(code, Some(0), "{out}");
    let block = out.split("`gt-noisy` on").nth(1).unwrap();
    let fs5 = block.lines().find(|l| l.starts_with("| FS@5mm")).unwrap();
    assert!(fs5.ends_with("| 1 / 3 |"), "{fs5}");
    let fs10 = block.lines().find(|l| l.starts_with("| FS@10mm")).unwrap();
    assert!(fs10.ends_with("| 0 / 3 |"), "{fs10}");

    // compare --save-baseline replaces the named baseline as a whole.
    let (code, _, err) = compare(&[s(&new.join("gt-noisy")), "--save-baseline", "main", "--baselines-dir", s(&bl)]);
    assert_eq!(code, Some(0), "{err}");
    assert!(bl.join("main/synth-test-first3/gt-noisy/per_sample.csv").is_file());
    assert!(!bl.join("main/synth-test-first3/palm-sphere").exists());
}
