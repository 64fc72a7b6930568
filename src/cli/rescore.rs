//! `hortbench rescore`: scores at new F-score thresholds from a run's kept
//! distance histograms (`samples.jsonl`), with no nearest-neighbour query.

use crate::metrics::Metric;
use crate::report::manifest;
use crate::report::run_dir::{self, WriteMode};
use crate::report::store;
use crate::report::{Exporter, RunReport, write_run_dir};
use crate::{Error, Result};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `hortbench rescore`.
#[derive(Args, Debug)]
pub struct RescoreArgs {
    /// A run folder written by `hortbench run`.
    pub run_dir: PathBuf,
    /// F-score thresholds in mm (multiples of 0.05 mm, up to 100 mm).
    #[arg(long, default_value = "1,2,5,10,20")]
    pub fscore_mm: String,
    /// Where to write the rescored run (default: `<run_dir>/rescore`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace an earlier rescore's results in the output folder.
    #[arg(long)]
    pub force: bool,
}

/// Runs `hortbench rescore`.
pub fn rescore(a: RescoreArgs) -> Result<i32> {
    let thresholds = super::parse_thresholds(&a.fscore_mm)?;
    crate::report::runs::require_method_dir(&a.run_dir)?;
    let mut m = manifest::read(&a.run_dir.join("run.toml"))?;
    let store_path = a.run_dir.join(store::FILE_NAME);
    let (by_id, skipped) = store::read(&store_path, Some(&m.config_hash))?;
    if skipped > 0 {
        return Err(Error::format(&store_path, format!("{skipped} lines do not belong to this run (config hash {})", m.config_hash)));
    }
    let expected = m.shard.map_or(m.dataset.samples, |s| s.samples);
    if by_id.len() != expected {
        return Err(Error::format(&store_path, format!("holds {} samples, run.toml says {expected}", by_id.len())));
    }
    m.fscore_thresholds_mm = thresholds.iter().map(|&t| t as f64 / 1000.0).collect();
    let mut metrics = Metric::standard(&thresholds);
    if m.eval.contact.is_some() {
        metrics.extend(Metric::CONTACT);
    }
    let report = RunReport {
        method: m.method.name.clone(),
        dataset: m.dataset.name.clone(),
        split: m.dataset.split.clone(),
        metrics,
        results: by_id.into_values().collect(),
        extra_predictions: m.extra_predictions.clone(),
        manifest: m,
    };
    let out = a.out.unwrap_or_else(|| a.run_dir.join("rescore"));
    let mode = if a.force { WriteMode::Force } else { WriteMode::Fresh };
    run_dir::plan(&out, &report.manifest, mode)?.apply()?;
    write_run_dir(&out, &report)?;
    let table = crate::report::markdown::MarkdownTable.render(&[&report])?;
    print!("{}", String::from_utf8_lossy(&table));
    eprintln!("wrote {}", out.display());
    Ok(0)
}
