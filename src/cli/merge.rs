//! `hortbench merge SHARD_DIR... --out DIR`: join the run folders of the N
//! shards of one run (`hortbench run --shard I/N`) into the run folder the
//! unsharded run writes: `per_sample.csv`, `summary.json`, `table.md`,
//! `table.tex`, `samples.jsonl` and `run.toml` byte for byte. It refuses
//! (exit 2, saying why) folders that are not shards, shards of different
//! configurations (config hash, or any other manifest field), shards given
//! twice or overlapping, missing shards, and shards whose ids do not make
//! up the split (its sha256).

use crate::metrics::Metric;
use crate::report::manifest;
use crate::report::run_dir::{self, WriteMode};
use crate::report::{Exporter, RunReport, store, write_run_dir};
use crate::{Error, Result};
use clap::Args;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Arguments of `hortbench merge`.
#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The shard run folders (each holds `run.toml` with a `[shard]` table).
    #[arg(required = true)]
    pub shard_dirs: Vec<PathBuf>,
    /// The merged run folder to write (refused when it holds results).
    #[arg(long)]
    pub out: PathBuf,
    /// Replace the results --out already holds.
    #[arg(long)]
    pub force: bool,
}

fn refuse(msg: String) -> Error {
    Error::Config(format!("merge refused: {msg}"))
}

/// Merges shard run folders into one report (not written).
pub fn merge_reports(dirs: &[PathBuf]) -> Result<RunReport> {
    let mut shards = Vec::new();
    for d in dirs {
        crate::report::runs::require_method_dir(d)?;
        let m = manifest::read(&d.join("run.toml"))?;
        let Some(s) = m.shard else {
            return Err(refuse(format!("{} is not a shard run folder (its run.toml has no [shard] table)", d.display())));
        };
        shards.push((d.clone(), m, s));
    }
    let (first_dir, first, first_shard) = shards[0].clone();
    let mut by_index: BTreeMap<usize, PathBuf> = BTreeMap::new();
    for (d, m, s) in &shards {
        if m.config_hash != first.config_hash {
            return Err(refuse(format!(
                "shards of different configurations: {} has config hash {}, {} has {}",
                first_dir.display(),
                first.config_hash,
                d.display(),
                m.config_hash
            )));
        }
        if s.count != first_shard.count {
            return Err(refuse(format!("{} is shard {}/{} but {} is shard {}/{}", first_dir.display(), first_shard.index, first_shard.count, d.display(), s.index, s.count)));
        }
        let (mut x, mut y) = (first.clone(), m.clone());
        x.shard = None;
        y.shard = None;
        if x != y {
            return Err(refuse(format!(
                "{} and {} have the same config hash but different manifests ({})",
                first_dir.display(),
                d.display(),
                manifest::differences_text(&manifest::differences(&x, &y), 6)
            )));
        }
        if let Some(other) = by_index.insert(s.index, d.clone()) {
            return Err(refuse(format!("overlapping shards: shard {}/{} is given twice ({} and {})", s.index, s.count, other.display(), d.display())));
        }
    }
    let n = first_shard.count;
    let missing: Vec<String> = (0..n).filter(|i| !by_index.contains_key(i)).map(|i| i.to_string()).collect();
    if !missing.is_empty() {
        return Err(refuse(format!("missing shards of {n}: {} (got {})", missing.join(", "), by_index.keys().map(|i| i.to_string()).collect::<Vec<_>>().join(", "))));
    }
    let mut results = BTreeMap::new();
    let mut owner: BTreeMap<String, usize> = BTreeMap::new();
    for (d, m, s) in &shards {
        let path = d.join(store::FILE_NAME);
        let (by_id, skipped) = store::read(&path, Some(&m.config_hash))?;
        if skipped > 0 || by_id.len() != s.samples {
            return Err(refuse(format!(
                "{}: holds {} results of this configuration ({skipped} other lines), its run.toml says the shard has {} samples (an unfinished shard?)",
                path.display(),
                by_id.len(),
                s.samples
            )));
        }
        for (id, r) in by_id {
            if let Some(i) = owner.insert(id.clone(), s.index) {
                return Err(refuse(format!("overlapping shards: id {id} is in shard {i} and shard {}", s.index)));
            }
            results.insert(id, r);
        }
    }
    let ids: Vec<String> = results.keys().cloned().collect();
    if ids.len() != first.dataset.samples || crate::datasets::split::split_hash(&ids) != first.dataset.split_hash {
        return Err(refuse(format!(
            "the shards hold {} ids whose sha256 is {}, the split has {} ids with sha256 {}",
            ids.len(),
            crate::datasets::split::split_hash(&ids),
            first.dataset.samples,
            first.dataset.split_hash
        )));
    }
    // Every id must sit in the shard the rule gives it (sorted position mod N).
    for (p, id) in ids.iter().enumerate() {
        if owner[id] != p % n {
            return Err(refuse(format!("id {id} (position {p} of the sorted split) is in shard {}, the rule puts it in shard {}", owner[id], p % n)));
        }
    }
    let mut m = first;
    m.shard = None;
    let thresholds: Vec<u32> = m.fscore_thresholds_mm.iter().map(|t| (t * 1000.0).round() as u32).collect();
    let mut metrics = Metric::standard(&thresholds);
    if m.eval.contact.is_some() {
        metrics.extend(Metric::CONTACT);
    }
    Ok(RunReport {
        method: m.method.name.clone(),
        dataset: m.dataset.name.clone(),
        split: m.dataset.split.clone(),
        metrics,
        results: results.into_values().collect(),
        extra_predictions: m.extra_predictions.clone(),
        manifest: m,
    })
}

/// Runs `hortbench merge`: writes the merged run folder, prints its table.
pub fn merge(a: MergeArgs) -> Result<i32> {
    let same = |d: &PathBuf| d.canonicalize().ok().is_some_and(|c| a.out.canonicalize().ok() == Some(c));
    if let Some(d) = a.shard_dirs.iter().find(|d| same(d)) {
        return Err(refuse(format!("--out {} is one of the shard folders", d.display())));
    }
    let report = merge_reports(&a.shard_dirs)?;
    let mode = if a.force { WriteMode::Force } else { WriteMode::Fresh };
    run_dir::plan(&a.out, &report.manifest, mode)?.apply()?;
    write_run_dir(&a.out, &report)?;
    let table = crate::report::markdown::MarkdownTable.render(&[&report])?;
    print!("{}", String::from_utf8_lossy(&table));
    eprintln!("merged {} shards into {}", a.shard_dirs.len(), a.out.display());
    crate::cli::run::report_failures(std::slice::from_ref(&report), 10);
    Ok(0)
}
