//! `hortbench report`: measured runs and reported rows in one table —
//! `reported` / `measured` labels, ↑/↓ and units in the header, the best
//! value of each column in bold by the metric's direction, exact unit
//! conversion with a note, booktabs LaTeX — and the checks on the
//! reported-rows files (the committed ones included).
//!
//! The reported rows used here are a FIXTURE with made-up values, written
//! by the test; they are not numbers of the paper.

mod common;

use common::{hortbench, read, synth_root};
use std::path::{Path, PathBuf};

fn make_runs(tmp: &Path) -> PathBuf {
    let root = synth_root(tmp, 3);
    let out = tmp.join("runs");
    let o = hortbench(&[
        "run", "--root", root.to_str().unwrap(), "--predictor", "gt-noisy,palm-sphere", "--gt-points", "2000", "--pred-points", "2000",
        "--builtin-points", "2000", "--out", out.to_str().unwrap(), "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    out.join("synth-test")
}

const FIXTURE: &str = "\
source,table,method,dataset,setting,metric,value,unit,note
reported,fixture,M1,dexycb,s0,fscore_5mm,0.999,1,
reported,fixture,M1,dexycb,s0,chamfer_x1e3_m2,0.110,1e-3 m^2,
reported,fixture,M_3,dexycb,s0,fscore_5mm,0.10,1,\"marker, with comma\"
reported,fixture,M_3,dexycb,s0,chamfer_cm2,9.5,cm^2,
reported,other,M1,obman,,fscore_10mm,0.5,1,
";

fn paper_dir(tmp: &Path, text: &str) -> PathBuf {
    let d = tmp.join("paper");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("rows.csv"), text).unwrap();
    d
}

fn report(args: &[&str]) -> (Option<i32>, String, String) {
    let mut full = vec!["report"];
    full.extend_from_slice(args);
    let o = hortbench(&full);
    (o.status.code(), String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// The cells of the Markdown row of `method`.
fn md_row(out: &str, method: &str) -> Vec<String> {
    let line = out.lines().find(|l| l.starts_with(&format!("| {method} |"))).unwrap_or_else(|| panic!("no row {method}:\n{out}"));
    line.trim_matches('|').split(" | ").map(|c| c.trim().to_string()).collect()
}

#[test]
fn markdown_labels_arrows_units_and_bold_best() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = make_runs(tmp.path());
    let paper = paper_dir(tmp.path(), FIXTURE);
    let (code, out, err) = report(&[runs.to_str().unwrap(), "--paper", "fixture", "--paper-dir", paper.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let header = out.lines().find(|l| l.starts_with("| Method |")).unwrap();
    // Columns: the table's metrics only, CD in cm² (the 10⁻³ m² cell converted).
    assert_eq!(header, "| Method | Source | Data | FS@5mm ↑ | CD [cm²] ↓ | scored / samples |");

    let m1 = md_row(&out, "M1");
    assert_eq!(m1, ["M1", "reported", "dexycb s0", "**0.999**", "1.10", "–"]);
    let m3 = md_row(&out, "M_3");
    assert_eq!(m3, ["M_3", "reported", "dexycb s0", "0.10", "9.5", "–"]);
    let gt = md_row(&out, "gt-noisy");
    assert_eq!(&gt[1..3], ["measured", "synth test"]);
    assert_eq!(gt[5], "3 / 3");
    // gt-noisy has the lowest CD of all rows (about 0.1 cm² against 1.10 and 9.5): bold.
    assert!(gt[4].starts_with("**0.") && gt[4].ends_with("**"), "{gt:?}");
    let sphere = md_row(&out, "palm-sphere");
    assert!(!sphere[3].contains("**") && !sphere[4].contains("**"), "{sphere:?}");
    // Reported rows come first.
    assert!(out.find("| M1 |").unwrap() < out.find("| gt-noisy |").unwrap());

    assert!(out.contains("CD of M1 (dexycb s0) is printed in 10⁻³ m² and shown in cm² (× 10, an exact decimal shift)"), "{out}");
    assert!(out.contains("consistent with cm²"), "{out}");
    assert!(out.contains("measured rows are on synth, reported rows on dexycb: different data"), "{out}");
    assert!(out.contains("M_3 (dexycb s0), fscore_5mm: marker, with comma"), "{out}");
    assert!(!out.contains("M1 | reported | obman"), "rows of another table leak in:\n{out}");

    // Without --paper: measured rows only, every metric the runs have.
    let (code, out, _) = report(&[runs.join("gt-noisy").to_str().unwrap(), runs.join("palm-sphere").to_str().unwrap()]);
    assert_eq!(code, Some(0));
    assert!(out.contains("| FS@5mm ↑ | FS@10mm ↑ | CD [cm²] ↓ | CD [10⁻³ m²] ↓ | E_c [mm] ↓ |"), "{out}");
    assert!(!out.contains("| reported |"), "{out}");
    let gt = md_row(&out, "gt-noisy");
    let sphere = md_row(&out, "palm-sphere");
    for i in 3..8 {
        assert!(gt[i].starts_with("**") && !sphere[i].starts_with("**"), "column {i}: {gt:?} {sphere:?}");
    }
}

#[test]
fn latex_booktabs() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = make_runs(tmp.path());
    let paper = paper_dir(tmp.path(), FIXTURE);
    let out_file = tmp.path().join("t.tex");
    let (code, out, err) = report(&[
        runs.to_str().unwrap(), "--paper", "fixture", "--paper-dir", paper.to_str().unwrap(), "--format", "tex", "-o", out_file.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(read(&out_file), out);
    let lines: Vec<&str> = out.lines().collect();
    assert!(lines.contains(&"\\begin{tabular}{lllrrr}"), "{out}");
    assert!(lines.contains(&"Method & Source & Data & FS@5mm $\\uparrow$ & CD [cm$^2$] $\\downarrow$ & scored / samples \\\\"), "{out}");
    assert!(lines.contains(&"M1 & reported & dexycb s0 & \\textbf{0.999} & 1.10 & – \\\\"), "{out}");
    assert!(lines.contains(&"M\\_3 & reported & dexycb s0 & 0.10 & 9.5 & – \\\\"), "{out}");
    // toprule, midrule under the header, midrule between reported and measured, bottomrule, then notes.
    let pos = |s: &str| lines.iter().position(|l| *l == s).unwrap_or_else(|| panic!("no {s}:\n{out}"));
    let m3 = pos("M\\_3 & reported & dexycb s0 & 0.10 & 9.5 & – \\\\");
    assert_eq!(lines[m3 + 1], "\\midrule");
    assert!(lines[m3 + 2].starts_with("gt-noisy & measured & synth test & 0."), "{out}");
    assert!(pos("\\toprule") < pos("\\bottomrule") && pos("\\bottomrule") < pos("\\end{tabular}"));
    assert_eq!(lines.iter().filter(|l| **l == "\\midrule").count(), 2);
    assert!(lines.iter().any(|l| l.starts_with("\\multicolumn{6}{l}{\\footnotesize $\\uparrow$ higher is better")), "{out}");
    assert!(lines[m3 + 2].contains("& \\textbf{0."), "{out}");
}

#[test]
fn bad_reported_rows_and_unknown_tables_are_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = make_runs(tmp.path());
    let dir = |name: &str, text: &str| {
        let d = tmp.path().join(name);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("rows.csv"), text).unwrap();
        d
    };
    let cases = [
        ("unit", "reported,fixture,M1,dexycb,s0,chamfer_cm2,1.1,1e-3 m^2,\n", "line 2, unit"),
        ("metric", "reported,fixture,M1,dexycb,s0,cd,1.1,cm^2,\n", "line 2, metric"),
        ("value", "reported,fixture,M1,dexycb,s0,chamfer_cm2,n/a,cm^2,\n", "line 2, value"),
        ("source", "measured,fixture,M1,dexycb,s0,chamfer_cm2,1.1,cm^2,\n", "line 2, source"),
        ("twice", "reported,fixture,M1,dexycb,s0,fscore_5mm,0.5,1,\nreported,fixture,M1,dexycb,s0,fscore_5mm,0.6,1,\n", "line 3, metric"),
        ("fields", "reported,fixture,M1,dexycb,s0,fscore_5mm,0.5,1\n", "line 2: 8 fields"),
    ];
    for (name, body, expect) in cases {
        let d = dir(name, &format!("{}\n{body}", hortbench::report::paper::COLUMNS.join(",")));
        let (code, _, err) = report(&[runs.to_str().unwrap(), "--paper", "fixture", "--paper-dir", d.to_str().unwrap()]);
        assert_eq!(code, Some(2), "{name}: {err}");
        assert!(err.contains("rows.csv") && err.contains(expect), "{name}: {err}");
    }
    let d = dir("ok", FIXTURE);
    let (code, _, err) = report(&[runs.to_str().unwrap(), "--paper", "nope", "--paper-dir", d.to_str().unwrap()]);
    assert_eq!(code, Some(2));
    assert!(err.contains("no reported rows of table `nope`") && err.contains("fixture, other"), "{err}");
    let (code, _, err) = report(&[]);
    assert_eq!(code, Some(2));
    assert!(err.contains("give run folders"), "{err}");
    let (code, _, err) = report(&[tmp.path().join("paper-missing").to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
}

/// The committed reported-rows files follow the format (their cells are
/// checked against the paper in tests/paper_tables.rs).
#[test]
fn committed_reported_rows_are_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("reports").join("paper");
    let rows = hortbench::report::paper::read_dir(&dir).unwrap();
    for r in &rows {
        assert!(!r.table.is_empty() && r.value.is_none_or(f64::is_finite));
    }
    assert!(read(&dir.join("hort_iccv2025.csv")).starts_with(&hortbench::report::paper::COLUMNS.join(",")));
}
