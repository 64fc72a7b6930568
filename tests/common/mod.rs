//! Helpers shared by the integration tests: temporary folders, a small
//! synthetic benchmark, the binary, and the optional `../shared` folder.
#![allow(dead_code)]

pub mod fixtures;

use hortbench::cli::{Cli, Command, run::RunArgs};
use clap::Parser;
use std::path::{Path, PathBuf};
use std::process::Output;

/// The `../shared` folder (or `$HORTBENCH_SHARED_DIR`), when present.
pub fn shared_dir() -> Option<PathBuf> {
    let p = std::env::var_os("HORTBENCH_SHARED_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("shared"));
    p.is_dir().then_some(p)
}

/// A file under `../shared`, or `None` with a printed skip notice.
pub fn shared_file(rel: &str, test: &str) -> Option<PathBuf> {
    match shared_dir().map(|d| d.join(rel)).filter(|p| p.exists()) {
        Some(p) => Some(p),
        None => {
            eprintln!("SKIPPED {test}: ../shared/{rel} is absent (set HORTBENCH_SHARED_DIR to run it)");
            None
        }
    }
}

/// Writes a synthetic benchmark of `count` samples into `dir/synth`.
pub fn synth_root(dir: &Path, count: usize) -> PathBuf {
    let root = dir.join("synth");
    hortbench::datasets::synth::generate(&root, 2025, count).unwrap();
    root
}

/// `hortbench run` arguments parsed from the command line, as a user gives them.
pub fn run_args(args: &[&str]) -> RunArgs {
    let mut full = vec!["hortbench", "run", "--quiet"];
    full.extend_from_slice(args);
    match Cli::try_parse_from(full).unwrap().command {
        Command::Run(a) => a,
        _ => unreachable!(),
    }
}

/// The binary under test: this build's, or `$HORTBENCH_TEST_BIN` (to run
/// the regression tests against an older build and see them fail there).
pub fn binary() -> PathBuf {
    std::env::var_os("HORTBENCH_TEST_BIN").map(PathBuf::from).unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_hortbench")))
}

/// Runs the binary with `args`.
pub fn hortbench(args: &[&str]) -> Output {
    // Keep the tests' GT sample cache out of the user's cache folder.
    std::process::Command::new(binary())
        .env("HORTBENCH_CACHE_DIR", std::env::temp_dir().join("hortbench-test-cache"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Every file under `dir` (path relative to `dir`, bytes), sorted; empty
/// when `dir` does not exist.
pub fn tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<(PathBuf, Vec<u8>)>) {
        let Ok(rd) = std::fs::read_dir(d) else { return };
        for e in rd {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                out.push((p.strip_prefix(base).unwrap().to_path_buf(), std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut v = Vec::new();
    walk(dir, dir, &mut v);
    v.sort();
    v
}

/// Reads a file to a string.
pub fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The rows of a CSV as (header, rows of cells); plain split on commas
/// outside quotes (enough for the files hortbench writes).
pub fn csv_rows(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines().map(split_csv_line);
    let header = lines.next().unwrap_or_default();
    (header, lines.collect())
}

fn split_csv_line(line: &str) -> Vec<String> {
    let mut cells = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => cells.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    cells.push(cur);
    cells
}

/// The value of column `col` for the row whose `id` is `id`.
pub fn cell(csv: &str, id: &str, col: &str) -> String {
    let (h, rows) = csv_rows(csv);
    let ci = h.iter().position(|c| c == col).unwrap_or_else(|| panic!("no column {col} in {h:?}"));
    let ii = h.iter().position(|c| c == "id").unwrap();
    rows.iter().find(|r| r[ii] == id).unwrap_or_else(|| panic!("no row {id}"))[ci].clone()
}
