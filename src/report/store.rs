//! `samples.jsonl`: the kept per-sample results (status and distance
//! summaries), one JSON object per line, each tagged with the run's config
//! hash. Lines are appended and flushed as samples finish, so an interrupted
//! run loses nothing; `--resume` reuses the scored lines of the same
//! configuration ([`super::run_dir`]), and the finished run rewrites the
//! file sorted by id.
//! `rescore` reads it to compute scores at new thresholds.

use crate::eval::SampleResult;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// File name of the store in a run folder.
pub const FILE_NAME: &str = "samples.jsonl";

#[derive(Serialize, Deserialize)]
struct Line {
    config_hash: String,
    #[serde(flatten)]
    result: SampleResult,
}

fn line(hash: &str, r: &SampleResult) -> String {
    let mut s = serde_json::to_string(&Line { config_hash: hash.to_string(), result: r.clone() }).expect("results serialise");
    s.push('\n');
    s
}

/// Appends results as they finish (thread-safe).
pub struct Appender {
    path: PathBuf,
    hash: String,
    file: Mutex<std::fs::File>,
}

impl Appender {
    /// Opens `path` for appending (creating it and its folder).
    pub fn open(path: &Path, hash: &str) -> Result<Self> {
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d).map_err(|e| Error::io(d, e))?;
        }
        let file = std::fs::OpenOptions::new().create(true).append(true).open(path).map_err(|e| Error::io(path, e))?;
        Ok(Appender { path: path.to_path_buf(), hash: hash.to_string(), file: Mutex::new(file) })
    }

    /// Appends one result and flushes it to the OS.
    pub fn append(&self, r: &SampleResult) -> Result<()> {
        let text = line(&self.hash, r);
        let mut f = self.file.lock().expect("appender lock");
        f.write_all(text.as_bytes()).and_then(|_| f.flush()).map_err(|e| Error::io(&self.path, e))
    }
}

/// Reads the results of `path` (all of them when `hash` is `None`, else only
/// those of that config hash). A truncated last line (an interrupted write)
/// is skipped; any other malformed line is an error naming its line number.
/// Returns the results by id and the number of lines skipped.
pub fn read(path: &Path, hash: Option<&str>) -> Result<(BTreeMap<String, SampleResult>, usize)> {
    let bytes = crate::error::read_file(path)?;
    let text = String::from_utf8_lossy(&bytes);
    let lines: Vec<&str> = text.lines().collect();
    let mut out = BTreeMap::new();
    let mut skipped = 0;
    for (i, l) in lines.iter().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<Line>(l) {
            Ok(parsed) => {
                if hash.is_none_or(|h| h == parsed.config_hash) {
                    out.insert(parsed.result.id.clone(), parsed.result);
                } else {
                    skipped += 1;
                }
            }
            Err(_) if i + 1 == lines.len() && !text.ends_with('\n') => skipped += 1,
            Err(e) => return Err(Error::format(path, format!("line {}: {e}", i + 1))),
        }
    }
    Ok((out, skipped))
}

/// The number of readable lines of `path` per config hash (a truncated
/// last line is not counted).
pub fn count_by_hash(path: &Path) -> Result<BTreeMap<String, usize>> {
    let bytes = crate::error::read_file(path)?;
    let text = String::from_utf8_lossy(&bytes);
    let mut out = BTreeMap::new();
    for l in text.lines() {
        if let Ok(parsed) = serde_json::from_str::<Line>(l) {
            *out.entry(parsed.config_hash).or_insert(0) += 1;
        }
    }
    Ok(out)
}

/// Rewrites the store with `results` in order (atomically).
pub fn write_sorted(path: &Path, hash: &str, results: &[SampleResult]) -> Result<()> {
    let mut text = String::new();
    for r in results {
        text.push_str(&line(hash, r));
    }
    crate::error::write_file_atomic(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::Status;

    fn ok(id: &str) -> SampleResult {
        SampleResult { id: id.into(), status: Status::Ok, reason: String::new(), n_pred_points: Some(3), center_error_mm: None, distances: None, contact: None, inputs: None }
    }

    /// Regression: appending after a resumed store whose last line was cut
    /// must not merge the new line into the partial one.
    #[test]
    fn resume_after_a_partial_line_keeps_the_store_readable() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(FILE_NAME);
        let mut text = String::new();
        text.push_str(&line("h", &ok("a")));
        text.push_str(&line("other", &ok("x")));
        text.push_str(&line("h", &SampleResult { status: Status::Missing, ..ok("b") }));
        let partial = line("h", &ok("c"));
        text.push_str(&partial[..partial.len() / 2]);
        std::fs::write(&path, text).unwrap();
        let (mut done, _) = read(&path, Some("h")).unwrap();
        done.retain(|_, r| r.status == Status::Ok);
        write_sorted(&path, "h", &done.values().cloned().collect::<Vec<_>>()).unwrap();
        assert_eq!(done.keys().collect::<Vec<_>>(), ["a"]);
        let app = Appender::open(&path, "h").unwrap();
        app.append(&ok("c")).unwrap();
        app.append(&ok("b")).unwrap();
        let (all, skipped) = read(&path, None).unwrap();
        assert_eq!(all.keys().collect::<Vec<_>>(), ["a", "b", "c"]);
        assert_eq!(skipped, 0);
        assert_eq!(count_by_hash(&path).unwrap(), BTreeMap::from([("h".to_string(), 3)]));
    }
}
