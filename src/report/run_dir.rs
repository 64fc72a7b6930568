//! The overwrite rule of run folders: a folder that holds results is never
//! replaced unless the user says so.
//!
//! Before a run writes anything, every run folder it will write is checked
//! ([`plan`]); only when all of them pass are they readied ([`Plan::apply`]).
//!
//! - **Fresh** (no flag): a folder that holds results (a scored sample in
//!   `samples.jsonl`, or the reports of a finished run) is refused, saying
//!   what it holds and which flag keeps or replaces it.
//! - **Resume** (`--resume`): the folder's configuration (its `run.toml`)
//!   must be this run's; a changed configuration is refused, naming each
//!   differing field with both values. The scored samples are kept;
//!   [`crate::eval`] then rescores those whose input files changed.
//! - **Force** (`--force`): the earlier results are removed (only the files
//!   and folders a run writes; anything else in the folder stays).
//!
//! A readied folder holds this run's `run.toml` (written first, so an
//! interrupted run says what it was) and its kept samples, and none of the
//! report files: `summary.json`, the mark of a finished run, is written
//! last ([`super::write_run_dir`]), so a folder without it is never read as
//! a finished run.

use super::manifest::{self, Manifest};
use super::store;
use crate::eval::{SampleResult, Status};
use crate::{Error, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How existing run folders are treated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WriteMode {
    /// Refuse a folder that holds results.
    Fresh,
    /// Keep the scored samples of the same configuration.
    Resume,
    /// Replace earlier results.
    Force,
}

/// The report files a run writes besides `samples.jsonl` and `run.toml`.
pub const REPORT_FILES: [&str; 6] = ["per_sample.csv", "per_sample.parquet", "summary.json", "events.jsonl", "table.md", "table.tex"];
/// The folders a run writes (`--save-clouds`, the model's outputs, `hortbench pictures`).
pub const RUN_SUBDIRS: [&str; 4] = ["clouds", "predictions", "predictions-ply", "pictures"];

/// What an existing run folder holds.
#[derive(Clone, Debug, Default)]
pub struct Existing {
    /// Readable lines of `samples.jsonl`, by config hash.
    pub scored_by_hash: BTreeMap<String, usize>,
    /// Whether the reports of a finished run are there.
    pub finished: bool,
    /// Its `run.toml`, when readable.
    pub manifest: Option<Manifest>,
}

impl Existing {
    /// Reads what `dir` holds (nothing when it does not exist).
    pub fn read(dir: &Path) -> Result<Existing> {
        let mut e = Existing { finished: dir.join("summary.json").is_file() || dir.join("per_sample.csv").is_file(), ..Default::default() };
        let store_path = dir.join(store::FILE_NAME);
        if store_path.is_file() {
            e.scored_by_hash = store::count_by_hash(&store_path)?;
        }
        let toml_path = dir.join("run.toml");
        if toml_path.is_file() {
            e.manifest = manifest::read(&toml_path).ok();
        }
        Ok(e)
    }

    /// Whether the folder holds results a user would lose.
    pub fn holds_results(&self) -> bool {
        self.finished || self.scored_by_hash.values().any(|&n| n > 0)
    }

    fn describe(&self) -> String {
        let n: usize = self.scored_by_hash.values().sum();
        match (self.finished, n) {
            (true, _) => format!("the results of a finished run ({n} kept samples)"),
            (false, n) => format!("{n} scored samples of an interrupted run"),
        }
    }
}

/// A run folder, checked and ready to be readied.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The folder.
    pub dir: PathBuf,
    /// This run's manifest (written as `run.toml` by [`Plan::apply`]).
    pub manifest: Manifest,
    /// The mode.
    pub mode: WriteMode,
    /// What the folder held.
    pub existing: Existing,
}

/// The fields of a manifest that make up a run's configuration (the
/// version stamp and the list of extra files are not configuration).
fn configuration(m: &Manifest) -> serde_json::Value {
    serde_json::json!({ "eval": m.eval, "method": m.method, "dataset": m.dataset, "fscore_thresholds_mm": m.fscore_thresholds_mm, "shard": m.shard })
}

/// Checks that `dir` may receive the run of `manifest` in `mode`; writes nothing.
pub fn plan(dir: &Path, manifest: &Manifest, mode: WriteMode) -> Result<Plan> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::Config(format!("{} exists and is not a folder: it cannot hold a run", dir.display())));
    }
    let existing = Existing::read(dir)?;
    let hash = &manifest.config_hash;
    match mode {
        WriteMode::Force => {}
        WriteMode::Fresh => {
            if existing.holds_results() {
                return Err(Error::Config(format!(
                    "{} holds {}; pass --resume to keep what still matches this configuration, --force to replace it, or choose another --out or --method",
                    dir.display(),
                    existing.describe()
                )));
            }
        }
        WriteMode::Resume => {
            let changed = match &existing.manifest {
                Some(old) if old.config_hash != *hash => {
                    let diffs = manifest::differences(&configuration(old), &configuration(manifest));
                    let what = if diffs.is_empty() {
                        format!("hortbench {} vs {}", old.hortbench_version, manifest.hortbench_version)
                    } else {
                        manifest::differences_text(&diffs, 6)
                    };
                    Some(format!("the configuration changed since that run (earlier vs now: {what})"))
                }
                Some(_) => None,
                None => {
                    let others: usize = existing.scored_by_hash.iter().filter(|(h, _)| *h != hash).map(|(_, n)| n).sum();
                    let ours = existing.scored_by_hash.get(hash).copied().unwrap_or(0);
                    (others > 0 && ours == 0).then(|| format!("its {others} kept samples are of another configuration (config hash differs, and it has no run.toml to say how)"))
                }
            };
            if let Some(why) = changed {
                return Err(Error::Config(format!(
                    "cannot resume {}: {why}; pass --force to replace its results, or choose another --out or --method",
                    dir.display()
                )));
            }
        }
    }
    Ok(Plan { dir: dir.to_path_buf(), manifest: manifest.clone(), mode, existing })
}

impl Plan {
    /// Readies the folder: removes what the mode replaces and the stale
    /// report files, writes `run.toml`, and returns the kept scored samples
    /// (resume only; failed samples are retried, so they are not kept).
    pub fn apply(&self) -> Result<BTreeMap<String, SampleResult>> {
        let dir = &self.dir;
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let store_path = dir.join(store::FILE_NAME);
        // summary.json first: without it the folder is not a finished run.
        for f in REPORT_FILES.iter().rev() {
            remove_file(&dir.join(f))?;
        }
        let mut kept = BTreeMap::new();
        match self.mode {
            WriteMode::Resume if store_path.is_file() => {
                let (mut m, _) = store::read(&store_path, Some(&self.manifest.config_hash))?;
                m.retain(|_, r| r.status == Status::Ok);
                let rows: Vec<SampleResult> = m.values().cloned().collect();
                // Rewritten with just those, so that a partial last line left by an
                // interrupted write is never glued to the next appended line.
                store::write_sorted(&store_path, &self.manifest.config_hash, &rows)?;
                kept = m;
            }
            WriteMode::Resume => {}
            WriteMode::Fresh | WriteMode::Force => {
                remove_file(&store_path)?;
                remove_file(&dir.join("run.toml"))?;
                if self.mode == WriteMode::Force {
                    for d in RUN_SUBDIRS {
                        let p = dir.join(d);
                        if p.is_dir() {
                            std::fs::remove_dir_all(&p).map_err(|e| Error::io(&p, e))?;
                        }
                    }
                }
            }
        }
        crate::error::write_file_atomic(&dir.join("run.toml"), &manifest::to_toml(&self.manifest)?)?;
        Ok(kept)
    }
}

fn remove_file(p: &Path) -> Result<()> {
    match std::fs::remove_file(p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(Error::io(p, e)),
        _ => Ok(()),
    }
}

/// Plans every folder first, then readies them: a refusal of any folder
/// leaves all of them as they were.
pub fn plan_all(items: &[(PathBuf, Manifest)], mode: WriteMode) -> Result<Vec<Plan>> {
    items.iter().map(|(d, m)| plan(d, m, mode)).collect()
}

/// The output folder of a command that writes one folder of its own
/// (`merge --out`): refused when it holds anything, unless `force`.
pub fn check_output_dir(dir: &Path, force: bool, flag: &str) -> Result<()> {
    if !dir.exists() {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(Error::Config(format!("{flag} {} exists and is not a folder", dir.display())));
    }
    let nonempty = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?.next().is_some();
    if nonempty && !force {
        return Err(Error::Config(format!("{flag} {} is not empty (an earlier result?): give a new or empty folder", dir.display())));
    }
    Ok(())
}
