//! Finished run folders read back: `summary.json` (counts and means),
//! `run.toml` (what the run was) and, on demand, `per_sample.csv`. `report`
//! and `compare` work on these files only, so a run folder copied to another
//! machine (or saved as a named baseline) is all they need.

use super::Summary;
use super::manifest::{self, Manifest};
use crate::formats::csv_records;
use crate::metrics::Metric;
use crate::{Error, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The files that make a folder a run folder.
pub const RUN_FILES: [&str; 3] = ["summary.json", "run.toml", "per_sample.csv"];

/// One finished run folder.
#[derive(Clone, Debug)]
pub struct StoredRun {
    /// The folder.
    pub dir: PathBuf,
    /// Its `summary.json`.
    pub summary: Summary,
    /// Its `run.toml`.
    pub manifest: Manifest,
}

impl StoredRun {
    /// Reads the run folder `dir`.
    pub fn read(dir: &Path) -> Result<StoredRun> {
        let path = dir.join("summary.json");
        let bytes = crate::error::read_file(&path)?;
        let summary: Summary =
            serde_json::from_slice(&bytes).map_err(|e| Error::format(&path, format!("not a hortbench summary (a single run's summary.json): {e}")))?;
        for (id, unit) in &summary.units {
            let m = Metric::parse(id).map_err(|e| Error::field(&path, format!("units.{id}"), e.to_string()))?;
            if m.unit() != unit {
                return Err(Error::field(&path, format!("units.{id}"), format!("unit `{unit}`, but {id} is in `{}`", m.unit())));
            }
        }
        let manifest = manifest::read(&dir.join("run.toml"))?;
        if manifest.method.name != summary.method || manifest.dataset.name != summary.dataset || manifest.dataset.split != summary.split {
            return Err(Error::format(
                &path,
                format!(
                    "summary is for {} on {} {}, run.toml for {} on {} {}",
                    summary.method, summary.dataset, summary.split, manifest.method.name, manifest.dataset.name, manifest.dataset.split
                ),
            ));
        }
        Ok(StoredRun { dir: dir.to_path_buf(), summary, manifest })
    }

    /// The key runs are matched by: (dataset, split, method).
    pub fn key(&self) -> (String, String, String) {
        (self.summary.dataset.clone(), self.summary.split.clone(), self.summary.method.clone())
    }

    /// The mean of `metric` (`None` when the run has no value for it).
    pub fn mean(&self, metric: Metric) -> Option<f64> {
        self.summary.metrics.get(&metric.id()).map(|r| r.mean).filter(|v| v.is_finite())
    }

    /// The metrics of the run, in report order.
    pub fn metrics(&self) -> Vec<Metric> {
        let mut v: Vec<Metric> = self.summary.metrics.keys().filter_map(|k| Metric::parse(k).ok()).collect();
        v.sort();
        v
    }
}

/// Refuses a folder that is not one method's run folder, and says which
/// to pass when it is the `<dataset>-<split>/` folder above them.
pub fn require_method_dir(dir: &Path) -> Result<()> {
    if dir.join("run.toml").is_file() {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(Error::Config(format!("{} is not a folder (pass a run folder, `<out>/<dataset>-<split>/<method>/`)", dir.display())));
    }
    let mut methods: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .flatten()
        .filter(|e| e.path().join("run.toml").is_file())
        .filter_map(|e| e.file_name().to_str().map(String::from))
        .collect();
    methods.sort();
    match methods.first() {
        Some(first) => Err(Error::Config(format!(
            "{} holds the run folders of {} method(s) ({}): pass a method folder, such as {}",
            dir.display(),
            methods.len(),
            methods.join(", "),
            dir.join(first).display()
        ))),
        None => Err(Error::Config(format!("{} is not a run folder (no run.toml): pass `<out>/<dataset>-<split>/<method>/`", dir.display()))),
    }
}

/// Whether `dir` is a run folder (has `summary.json` and `run.toml`).
pub fn is_run_dir(dir: &Path) -> bool {
    dir.join("summary.json").is_file() && dir.join("run.toml").is_file()
}

/// The run folders at `path`: `path` itself when it is one, else every run
/// folder up to two levels below it (`<dataset>-<split>/<method>/`, or a
/// named baseline folder holding those), sorted by path. None is an error.
pub fn find(path: &Path) -> Result<Vec<StoredRun>> {
    if !path.is_dir() {
        return Err(Error::format(path, "not a folder (expected a run folder, a folder of run folders or a saved baseline)"));
    }
    let mut dirs = Vec::new();
    collect(path, 3, &mut dirs)?;
    if dirs.is_empty() {
        return Err(Error::format(path, "holds no run folder (a folder with summary.json and run.toml, as `hortbench run` writes)"));
    }
    dirs.sort();
    dirs.iter().map(|d| StoredRun::read(d)).collect()
}

fn collect(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) -> Result<()> {
    if is_run_dir(dir) {
        out.push(dir.to_path_buf());
        return Ok(());
    }
    if depth == 0 {
        return Ok(());
    }
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    for e in entries {
        let p = e.map_err(|e| Error::io(dir, e))?.path();
        if p.is_dir() {
            collect(&p, depth - 1, out)?;
        }
    }
    Ok(())
}

/// One row of `per_sample.csv`: the status and the value of each metric column.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleRow {
    /// `ok`, `missing` or `invalid`.
    pub status: String,
    /// Per metric: the value (`None` when empty).
    pub values: BTreeMap<Metric, Option<f64>>,
}

/// Reads a run's `per_sample.csv` into rows by sample id. The metric columns
/// are those whose header is a metric id; a cell that is neither empty nor a
/// number is an error naming the file, line, sample id and column.
pub fn read_per_sample(dir: &Path) -> Result<BTreeMap<String, SampleRow>> {
    let path = dir.join("per_sample.csv");
    let bytes = crate::error::read_file(&path)?;
    let text = String::from_utf8(bytes).map_err(|_| Error::format(&path, "not UTF-8"))?;
    let records = csv_records::parse(&text).map_err(|m| Error::format(&path, m))?;
    let Some((header, rows)) = records.split_first() else {
        return Err(Error::format(&path, "empty file (no header)"));
    };
    let col = |name: &str| header.fields.iter().position(|h| h == name).ok_or_else(|| Error::field(&path, name, "column missing"));
    let id_col = col("id")?;
    let status_col = col("status")?;
    let metric_cols: Vec<(usize, Metric)> = header.fields.iter().enumerate().filter_map(|(i, h)| Metric::parse(h).ok().map(|m| (i, m))).collect();
    let mut out = BTreeMap::new();
    for r in rows {
        if r.fields.len() != header.fields.len() {
            return Err(Error::format(&path, format!("line {}: {} fields, the header has {}", r.line, r.fields.len(), header.fields.len())));
        }
        let id = r.fields[id_col].clone();
        let mut values = BTreeMap::new();
        for &(i, m) in &metric_cols {
            let cell = r.fields[i].trim();
            let v = if cell.is_empty() {
                None
            } else {
                Some(cell.parse::<f64>().map_err(|_| {
                    Error::field(&path, format!("line {} (sample {id}), column {}", r.line, m.id()), format!("`{cell}` is not a number"))
                })?)
            };
            values.insert(m, v);
        }
        if out.insert(id.clone(), SampleRow { status: r.fields[status_col].clone(), values }).is_some() {
            return Err(Error::format(&path, format!("line {}: sample {id} appears twice", r.line)));
        }
    }
    Ok(out)
}
