//! The two paper tables that need measured figures of their own: the
//! runtime table (`hortbench bench` → a run folder → `report --paper
//! runtime`, `compare`) and the hand-noise table (a sweep folder →
//! `report --paper hand-noise`); E_h and the runtime ids in `report` and
//! `compare`; `--group`; the fraction → % conversion note on a data file
//! of one's own.
//!
//! The timing runs use the tiny preset (random weights), one repetition:
//! the figures are checked for what they must be (positive, consistent,
//! the model's parameter and FLOP counts), never for a speed.

mod common;

use common::{hortbench, read, synth_root};
use hortbench::model::hort::{Checkpoint, HortConfig};
use std::path::{Path, PathBuf};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn run(args: &[&str]) -> (Option<i32>, String, String) {
    let o = hortbench(args);
    (o.status.code(), String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

const PAPER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/reports/paper");

fn md_row<'a>(out: &'a str, start: &str) -> Vec<&'a str> {
    let line = out.lines().find(|l| l.starts_with(start)).unwrap_or_else(|| panic!("no row {start}:\n{out}"));
    line.trim_matches('|').split(" | ").map(str::trim).collect()
}

fn bench(out: &Path) -> PathBuf {
    let (code, stdout, err) = run(&["bench", "--preset", "tiny", "--reps", "1", "--threads", "1", "--out", s(out), "--quiet"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(stdout.contains("report --paper runtime"), "{stdout}");
    out.join("bench-tiny").join("hortbench-hort")
}

/// Adds `delta` to the mean of `metric` in a run's summary.json (adding the
/// metric with its unit when `unit` is given).
fn plant(run: &Path, metric: &str, value: f64, unit: Option<&str>) {
    let p = run.join("summary.json");
    let mut v: serde_json::Value = serde_json::from_str(&read(&p)).unwrap();
    match unit {
        Some(u) => {
            v["metrics"][metric] = serde_json::json!({ "mean": value, "median": value, "count": 1 });
            v["units"][metric] = serde_json::json!(u);
        }
        None => {
            let m = &mut v["metrics"][metric]["mean"];
            *m = serde_json::json!(m.as_f64().unwrap() + value);
        }
    }
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let t = to.join(p.file_name().unwrap());
        if p.is_dir() { copy_dir(&p, &t) } else { std::fs::copy(&p, &t).map(|_| ()).unwrap() }
    }
}

fn compare_status(out: &str, label: &str) -> String {
    let line = out.lines().find(|l| l.starts_with(&format!("| {label} |"))).unwrap_or_else(|| panic!("no row {label}:\n{out}"));
    line.split('|').map(str::trim).nth(6).unwrap().to_string()
}

#[test]
fn bench_writes_the_runtime_row_and_report_puts_it_under_the_papers() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = bench(tmp.path());
    let summary: serde_json::Value = serde_json::from_str(&read(&dir.join("summary.json"))).unwrap();
    let mean = |id: &str| summary["metrics"][id]["mean"].as_f64().unwrap_or_else(|| panic!("{id}: {summary}"));
    let cfg = HortConfig::tiny();
    // Parameters and FLOPs are the model's own counts; both GFLOPs conventions, each under its id and unit.
    let keys = Checkpoint::expected_keys(&cfg).unwrap();
    let params = Checkpoint::count_parameters(keys.iter().map(|(k, d)| (k.as_str(), d.iter().product())));
    assert_eq!(mean("parameters"), params as f64);
    assert_eq!(mean("gflops_2_per_mac"), cfg.flops().total() / 1e9);
    assert_eq!(mean("gflops_1_per_mac") * 2.0, mean("gflops_2_per_mac"));
    assert_eq!((summary["units"]["gflops_1_per_mac"].as_str(), summary["units"]["gflops_2_per_mac"].as_str()), (Some("1e9 MAC"), Some("1e9 FLOP")));
    assert_eq!(summary["units"]["fps_model"], "1/s");
    assert_eq!(mean("output_points"), *cfg.stage_points().last().unwrap() as f64);
    let (fps, fps_mesh) = (mean("fps_model"), mean("fps_mesh"));
    assert!(fps > 0.0 && fps_mesh > 0.0 && fps_mesh < fps, "{fps} {fps_mesh}");
    // An earlier timing run is kept unless --force.
    let before = read(&dir.join("summary.json"));
    let (code, _, err) = run(&["bench", "--preset", "tiny", "--reps", "1", "--threads", "1", "--out", s(tmp.path()), "--quiet"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("holds an earlier timing run") && err.contains("--force"), "{err}");
    assert_eq!(read(&dir.join("summary.json")), before);
    let toml = read(&dir.join("run.toml"));
    assert!(toml.contains("random weights (seed 2025") && toml.contains("1 thread(s)") && toml.contains("model only"), "{toml}");
    // per_sample.csv: one row per repetition, fps = 1 / forward time.
    let (h, rows) = common::csv_rows(&read(&dir.join("per_sample.csv")));
    assert_eq!(rows.len(), 1);
    let col = |n: &str| rows[0][h.iter().position(|c| c == n).unwrap()].parse::<f64>().unwrap();
    assert!((col("fps_model") * col("forward_s") - 1.0).abs() < 1e-12);
    assert!((col("fps_mesh") * (col("forward_s") + col("mesh_s")) - 1.0).abs() < 1e-12);

    let (code, out, err) = run(&["report", "--paper", "runtime", "--paper-dir", PAPER, s(&dir)]);
    assert_eq!(code, Some(0), "{err}");
    // The column the paper does not have (2 FLOPs per MAC) appears with a measured value.
    assert_eq!(
        out.lines().find(|l| l.starts_with("| Method")).unwrap(),
        "| Method | Source | Data | #points | #verts | GFLOPs [10⁹, 1 per MAC] ↓ | GFLOPs [10⁹, 2 per MAC] ↓ | Params ↓ | fps [1/s] ↑ | fps mesh [1/s] ↑ | CD [cm²] ↓ | scored / samples |"
    );
    let hort = md_row(&out, "| HORT | reported |");
    assert_eq!(&hort[3..], ["16k", "1k", "0.25k", "–", "366M", "16.9", "4.8", "**1.0**", "–"]);
    let m = md_row(&out, "| hortbench-hort | measured |");
    assert_eq!(m[2], "bench tiny (CPU, 1 thread(s), model only, random weights)");
    assert_eq!(m[3], "2048");
    assert_eq!(m[4].trim_matches('*'), format!("{}", mean("mesh_vertices")));
    assert_eq!(m[5].trim_matches('*'), format!("{:.1}", mean("gflops_1_per_mac")));
    assert_eq!(m[6].trim_matches('*'), format!("{:.1}", mean("gflops_2_per_mac")));
    assert_eq!(m[7].trim_matches('*'), format!("{:.1}M", params as f64 / 1e6));
    assert_eq!(m[8], format!("{fps:.3}"));
    assert_eq!(m[10], "–");
    assert_eq!(m[11], "1 / 1");
    // The notes: the paper's rows are A100 with the hand estimator; this one CPU, model only, its threads.
    assert!(out.contains("measured on an NVIDIA A100 GPU for hand-held object reconstruction including hand prediction"), "{out}");
    let note = out.lines().find(|l| l.starts_with("- measured `hortbench-hort`")).unwrap_or_else(|| panic!("{out}"));
    assert!(note.contains(": CPU ") && note.contains("1 thread(s), kernel path") && note.contains("random weights") && note.contains("model only (no hand estimator"), "{note}");
    assert!(out.contains("counts one multiply-add as one FLOP"), "{out}");

    // Without --paper: the runtime ids with their labels.
    let (code, out, _) = run(&["report", s(&dir)]);
    assert_eq!(code, Some(0));
    assert!(out.contains("| fps [1/s] ↑ | fps mesh [1/s] ↑ | GFLOPs [10⁹, 1 per MAC] ↓ | GFLOPs [10⁹, 2 per MAC] ↓ | Params ↓ | #points | #verts |"), "{out}");
}

#[test]
fn compare_checks_the_runtime_and_e_h_ids_by_their_direction() {
    let tmp = tempfile::tempdir().unwrap();
    let base = bench(&tmp.path().join("base"));
    let new = tmp.path().join("new");
    copy_dir(&base, &new);
    let (code, out, err) = run(&["compare", s(&new), s(&base)]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert_eq!(compare_status(&out, "fps [1/s] ↑"), "within tol");

    // fps (higher is better) falls: a regression; rises: better.
    let fps = {
        let v: serde_json::Value = serde_json::from_str(&read(&base.join("summary.json"))).unwrap();
        v["metrics"]["fps_model"]["mean"].as_f64().unwrap()
    };
    plant(&new, "fps_model", -0.5 * fps, None);
    let (code, out, _) = run(&["compare", s(&new), s(&base), "--tol", "fps=0.01"]);
    assert_eq!(code, Some(1), "{out}");
    assert_eq!(compare_status(&out, "fps [1/s] ↑"), "REGRESSION");
    plant(&new, "fps_model", fps, None);
    let (code, out, _) = run(&["compare", s(&new), s(&base), "--tol", "fps=0.01"]);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(compare_status(&out, "fps [1/s] ↑"), "better");
    // A count has no direction: any change is a mismatch.
    plant(&new, "mesh_vertices", -1.0, None);
    let (code, out, _) = run(&["compare", s(&new), s(&base), "--tol", "fps=0.01"]);
    assert_eq!(code, Some(1), "{out}");
    assert_eq!(compare_status(&out, "#verts"), "CHANGED");

    // Timings of another thread count are refused (device differs).
    let other = bench(&tmp.path().join("other"));
    let toml = other.join("run.toml");
    std::fs::write(&toml, read(&toml).replace("1 thread(s)", "2 thread(s)")).unwrap();
    let (code, _, err) = run(&["compare", s(&other), s(&base)]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("protocol"), "{err}");

    // E_h (lower is better) in a run's summary: a rise is a regression, a fall is better.
    let root = synth_root(tmp.path(), 2);
    let runs = tmp.path().join("runs");
    let (code, _, err) = run(&[
        "run", "--root", s(&root), "--predictor", "palm-sphere", "--gt-points", "1000", "--pred-points", "1000", "--builtin-points", "1000", "--out", s(&runs), "--quiet",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let b = runs.join("synth-test").join("palm-sphere");
    let n = tmp.path().join("eh-new");
    plant(&b, "e_h_mm", 7.67, Some("mm"));
    copy_dir(&b, &n);
    plant(&n, "e_h_mm", 8.0, Some("mm"));
    let (code, out, _) = run(&["compare", s(&n), s(&b), "--tol", "eh=0.1"]);
    assert_eq!(code, Some(1), "{out}");
    assert_eq!(compare_status(&out, "E_h [mm] ↓"), "REGRESSION");
    plant(&n, "e_h_mm", 7.0, Some("mm"));
    let (code, out, _) = run(&["compare", s(&n), s(&b), "--tol", "eh=0.1"]);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(compare_status(&out, "E_h [mm] ↓"), "better");
    // A wrong unit for the id is refused when the run is read.
    plant(&n, "e_h_mm", 7.0, Some("cm"));
    let (code, _, err) = run(&["compare", s(&n), s(&b)]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("units.e_h_mm"), "{err}");
    // report shows E_h under its label, best (lowest) in bold.
    let (code, out, _) = run(&["report", s(&b)]);
    assert_eq!(code, Some(0));
    assert!(out.contains("| E_h [mm] ↓ |"), "{out}");
}

#[test]
fn a_sweep_goes_under_the_papers_hand_noise_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let root = synth_root(tmp.path(), 2);
    let out_dir = tmp.path().join("sw");
    let (code, _, err) = run(&[
        "sweep", "--root", s(&root), "--noise", "0,0.1", "--seeds", "0,1", "--predictor", "hand-sphere", "--contact", "--gt-points", "1000", "--pred-points",
        "1000", "--builtin-points", "1000", "--no-gt-cache", "--out", s(&out_dir), "--quiet",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let sweep = out_dir.join("synth-test-sweep");
    let (code, out, err) = run(&["report", "--paper", "hand-noise", "--paper-dir", PAPER, s(&sweep)]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(
        out.lines().find(|l| l.starts_with("| Method")).unwrap(),
        "| Method | Source | Data | noise σ | E_h [mm] ↓ | FS@5mm ↑ | FS@10mm ↑ | CD [cm²] ↓ | Cr [%] ↑ | Pd [cm] ↓ | scored / samples |"
    );
    // The paper's three rows first, then the sweep's, one per σ.
    let lines: Vec<&str> = out.lines().filter(|l| l.starts_with("| HORT |") || l.starts_with("| hand-sphere |")).collect();
    assert_eq!(lines.len(), 5, "{out}");
    assert!(lines[..3].iter().all(|l| l.starts_with("| HORT | reported | dexycb |")), "{out}");
    let r01 = md_row(&out, "| HORT | reported | dexycb | 0.1 |");
    assert_eq!(&r01[4..], ["7.67", "0.60", "0.85", "1.3", "96", "0.93", "–"]);
    // The sweep's own numbers, means over the two seeds (sweep.csv, read independently here).
    let (h, rows) = common::csv_rows(&read(&sweep.join("sweep.csv")));
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let mean_of = |sigma: &str, name: &str| {
        let v: Vec<f64> = rows.iter().filter(|r| r[col("sigma_rad")] == sigma).map(|r| r[col(name)].parse::<f64>().unwrap()).collect();
        assert_eq!(v.len(), 2);
        (v[0] + v[1]) / 2.0
    };
    for (sigma, shown) in [("0.0", "0.0"), ("0.1", "0.1")] {
        let m = md_row(&out, &format!("| hand-sphere | measured | synth test (sweep) | {shown} |"));
        assert_eq!(m[4].trim_matches('*'), format!("{:.2}", mean_of(sigma, "e_h_mm")), "{sigma}");
        assert_eq!(m[5].trim_matches('*'), format!("{:.3}", mean_of(sigma, "fscore_5mm")), "{sigma}");
        assert_eq!(m[7].trim_matches('*'), format!("{:.3}", mean_of(sigma, "chamfer_cm2")), "{sigma}");
        // Cr measured in %, the column's unit (no conversion).
        assert_eq!(m[8].trim_matches('*'), format!("{:.1}", mean_of(sigma, "contact_ratio_pct")), "{sigma}");
        assert_eq!(m[10], "4 / 4");
    }
    assert_eq!(mean_of("0.0", "e_h_mm"), 0.0);
    assert!(mean_of("0.1", "e_h_mm") > 1.0);
    assert!(out.contains("- Cr of every reported row: printed in the paper as a fraction (0.98 = 98 %), shown in % (× 100, an exact decimal shift)."), "{out}");
    assert!(out.contains("measured rows of sweep") && out.contains("noise σ in rad") && out.contains("means over seeds 0, 1"), "{out}");
    assert!(out.contains("measured rows are on synth, reported rows on dexycb: different data"), "{out}");

    // A sweep folder goes only with --paper hand-noise.
    let (code, _, err) = run(&["report", "--paper", "runtime", "--paper-dir", PAPER, s(&sweep)]);
    assert_eq!(code, Some(2));
    assert!(err.contains("a sweep folder goes with --paper hand-noise"), "{err}");
    let (code, _, err) = run(&["report", s(&sweep)]);
    assert_eq!(code, Some(2));
    assert!(err.contains("a sweep folder goes with --paper hand-noise"), "{err}");
}

#[test]
fn measured_rows_fill_the_column_group_of_their_dataset_or_of_group() {
    let tmp = tempfile::tempdir().unwrap();
    let root = synth_root(tmp.path(), 2);
    let runs = tmp.path().join("runs");
    let (code, _, err) = run(&[
        "run", "--root", s(&root), "--predictor", "gt-noisy", "--gt-points", "1000", "--pred-points", "1000", "--builtin-points", "1000", "--out", s(&runs), "--quiet",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let r = runs.join("synth-test");
    // Two groups, none of them synth: --group is needed.
    let (code, _, err) = run(&["report", "--paper", "ho3d-dexycb", "--paper-dir", PAPER, s(&r)]);
    assert_eq!(code, Some(2));
    assert!(err.contains("Give --group, one of ho3d (ho3d), dexycb (dexycb)"), "{err}");
    let (code, out, err) = run(&["report", "--paper", "ho3d-dexycb", "--group", "dexycb", "--paper-dir", PAPER, s(&r)]);
    assert_eq!(code, Some(0), "{err}");
    let m = md_row(&out, "| gt-noisy | measured |");
    assert_eq!(&m[3..6], ["–", "–", "–"], "{out}");
    assert!(m[6] != "–" && m[7] != "–" && m[8] != "–", "{out}");
    let (code, _, err) = run(&["report", "--paper", "ho3d-dexycb", "--group", "mow", "--paper-dir", PAPER, s(&r)]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--group mow"), "{err}");
    // One group: the measured rows go there; --group is refused where it means nothing.
    let (code, out, _) = run(&["report", "--paper", "ablation-decoder", "--paper-dir", PAPER, s(&r)]);
    assert_eq!(code, Some(0));
    assert!(md_row(&out, "| gt-noisy | measured |")[3..8] == ["–"; 5]);
    let (code, _, err) = run(&["report", "--paper", "ablation-decoder", "--group", "obman", "--paper-dir", PAPER, s(&r)]);
    assert_eq!(code, Some(2));
    assert!(err.contains("single column group"), "{err}");
    let (code, _, err) = run(&["report", "--group", "obman", s(&r)]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--paper"), "{err}");
}

/// Data of one's own (a table without a built-in layout): a fraction cell
/// is shown in % with the note naming it; a cell already in % is not converted.
#[test]
fn fraction_cells_are_shown_in_percent_with_a_note() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("paper");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(
        d.join("rows.csv"),
        "source,table,method,dataset,setting,metric,value,unit,note\n\
         reported,mine,A,dexycb,,contact_ratio_frac,0.925,1,\n\
         reported,mine,B,dexycb,,contact_ratio_pct,93.0,%,\n\
         reported,mine,C,dexycb,,contact_ratio_frac,1.5k,1,\n",
    )
    .unwrap();
    let (code, out, err) = run(&["report", "--paper", "mine", "--paper-dir", s(&d)]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("| Method | Source | Data | Cr [%] ↑ |"), "{out}");
    assert_eq!(md_row(&out, "| A |")[3], "92.5");
    assert_eq!(md_row(&out, "| B |")[3], "93.0");
    assert_eq!(md_row(&out, "| C |")[3], "**150000**");
    assert!(out.contains("- Cr of A (dexycb), C (dexycb): printed in the paper as a fraction (0.98 = 98 %), shown in % (× 100, an exact decimal shift)."), "{out}");
    assert!(!out.contains("B (dexycb): printed"), "{out}");
    let (_, tex, _) = run(&["report", "--paper", "mine", "--paper-dir", s(&d), "--format", "tex"]);
    assert!(tex.contains("A & reported & dexycb & 92.5 & – \\\\") && tex.contains("shown in \\% (x 100"), "{tex}");
}
