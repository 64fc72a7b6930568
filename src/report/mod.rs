//! Reports: a run's per-sample rows and summary, written by one exporter per
//! output format ([`Exporter`]): `per_sample.csv` (polars), `per_sample.parquet`
//! (polars), `summary.json`, `events.jsonl` (the JSON Lines event stream),
//! `table.md`, `table.tex` (booktabs), the manifest `run.toml`, and the kept
//! distance summaries `samples.jsonl` ([`store`]) that `rescore` and resumed
//! runs read back. Finished run folders are read back by [`runs`] for
//! `hortbench report` ([`paper`]: measured and reported rows in one table)
//! and `hortbench compare` ([`compare`], named baselines in [`baseline`]).
//! [`html`] and [`svg`] write the pages of `hortbench pictures`.

pub mod baseline;
pub mod compare;
pub mod csv;
pub mod html;
pub mod json;
pub mod jsonl;
pub mod latex;
pub mod manifest;
pub mod markdown;
pub mod parquet;
pub mod paper;
pub mod run_dir;
pub mod runs;
pub mod store;
pub mod svg;

use crate::eval::{SampleResult, Status};
use crate::metrics::Metric;
use crate::metrics::scores::{Reduced, reduce, value};
use crate::{Error, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Everything known about one method's run on one split.
#[derive(Clone, Debug)]
pub struct RunReport {
    /// Method name.
    pub method: String,
    /// Dataset name.
    pub dataset: String,
    /// Split name.
    pub split: String,
    /// The metrics reported, in column order.
    pub metrics: Vec<Metric>,
    /// One result per split id, sorted by id.
    pub results: Vec<SampleResult>,
    /// Prediction files whose id is not in the split (ignored, reported).
    pub extra_predictions: Vec<String>,
    /// The manifest (`run.toml`).
    pub manifest: manifest::Manifest,
}

/// Counts and reduced metrics of a run: `summary.json`, written by the run
/// and read back by `report` and `compare` ([`runs::StoredRun`]).
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct Summary {
    /// Method name.
    pub method: String,
    /// Dataset name.
    pub dataset: String,
    /// Split name.
    pub split: String,
    /// Split ids.
    pub samples: usize,
    /// Samples scored.
    pub ok: usize,
    /// Split ids without a prediction.
    pub missing: usize,
    /// Samples that could not be scored.
    pub invalid: usize,
    /// Prediction files not in the split.
    #[serde(default)]
    pub extra_predictions: usize,
    /// Per metric id: mean and median over the scored samples with a value.
    pub metrics: BTreeMap<String, Reduced>,
    /// Per metric id: unit.
    pub units: BTreeMap<String, String>,
    /// Per metric id: the exact definition.
    #[serde(default)]
    pub definitions: BTreeMap<String, String>,
    /// Counts of the contact stage, when the run scores contact.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact: Option<ContactSummary>,
}

/// What the contact stage did over a run's samples: how many samples got
/// each contact status, and which containment test each mesh was judged by.
#[derive(Clone, Debug, Default, Serialize, serde::Deserialize)]
pub struct ContactSummary {
    /// Samples per contact status (`ok`, `no_hand_mesh`, …); scored samples only.
    pub statuses: BTreeMap<String, usize>,
    /// Samples per route.
    pub routes: BTreeMap<String, usize>,
    /// Samples per containment test of the hand mesh.
    pub hand_tests: BTreeMap<String, usize>,
    /// Samples per containment test of the object mesh.
    pub object_tests: BTreeMap<String, usize>,
}

impl ContactSummary {
    /// Counts over the results that have a contact result.
    pub fn of(results: &[SampleResult]) -> ContactSummary {
        let mut s = ContactSummary::default();
        for c in results.iter().filter_map(|r| r.contact.as_ref()) {
            *s.statuses.entry(c.status.as_str().into()).or_default() += 1;
            *s.routes.entry(c.route.as_str().into()).or_default() += 1;
            if let Some(t) = c.hand_test {
                *s.hand_tests.entry(t.as_str().into()).or_default() += 1;
            }
            if let Some(t) = c.object_test {
                *s.object_tests.entry(t.as_str().into()).or_default() += 1;
            }
        }
        s
    }
}

impl RunReport {
    /// The value of `metric` for each result (`None` where it does not apply).
    pub fn column(&self, metric: Metric) -> Vec<Option<f64>> {
        if metric.is_contact() {
            return self.results.iter().map(|r| r.contact.as_ref().and_then(|c| crate::metrics::contact::value(metric, c))).collect();
        }
        self.results
            .iter()
            .map(|r| r.distances.as_ref().and_then(|d| value(metric, d, r.center_error_mm)))
            .collect()
    }

    /// Counts and means (in id order, so the sums are deterministic).
    pub fn summary(&self) -> Summary {
        let count = |s: Status| self.results.iter().filter(|r| r.status == s).count();
        let mut metrics = BTreeMap::new();
        let mut units = BTreeMap::new();
        let mut definitions = BTreeMap::new();
        for &m in &self.metrics {
            let vals: Vec<f64> = self.column(m).into_iter().flatten().collect();
            metrics.insert(m.id(), reduce(&vals));
            units.insert(m.id(), m.unit().to_string());
            definitions.insert(m.id(), m.definition());
        }
        Summary {
            method: self.method.clone(),
            dataset: self.dataset.clone(),
            split: self.split.clone(),
            samples: self.results.len(),
            ok: count(Status::Ok),
            missing: count(Status::Missing),
            invalid: count(Status::Invalid),
            extra_predictions: self.extra_predictions.len(),
            metrics,
            units,
            definitions,
            contact: self.metrics.iter().any(|m| m.is_contact()).then(|| ContactSummary::of(&self.results)),
        }
    }

    /// Whether any sample was not scored.
    pub fn has_failures(&self) -> bool {
        self.results.iter().any(|r| r.status != Status::Ok)
    }
}

/// One output format.
pub trait Exporter {
    /// The file written in a run folder.
    fn file_name(&self) -> &'static str;
    /// The file's bytes for these runs (one row or block per run).
    fn render(&self, runs: &[&RunReport]) -> Result<Vec<u8>>;
}

/// The exporters of a run folder, in writing order.
pub fn run_exporters() -> Vec<Box<dyn Exporter>> {
    vec![
        Box::new(csv::PerSampleCsv),
        Box::new(parquet::PerSampleParquet),
        Box::new(json::SummaryJson),
        Box::new(jsonl::EventsJsonl),
        Box::new(markdown::MarkdownTable),
        Box::new(latex::LatexTable),
        Box::new(manifest::ManifestToml),
    ]
}

/// Writes every run file of `run` into `dir` (each atomically) and the
/// sorted `samples.jsonl`; `summary.json` last, so that a folder holding it
/// is a finished run whose other files are complete ([`run_dir`]).
pub fn write_run_dir(dir: &Path, run: &RunReport) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut summary = None;
    for e in run_exporters() {
        let bytes = e.render(&[run])?;
        if e.file_name() == json::SUMMARY_FILE {
            summary = Some(bytes);
            continue;
        }
        crate::error::write_file_atomic(&dir.join(e.file_name()), &bytes)?;
    }
    store::write_sorted(&dir.join(store::FILE_NAME), &run.manifest.config_hash, &run.results)?;
    crate::error::write_file_atomic(&dir.join(json::SUMMARY_FILE), &summary.expect("the summary exporter is listed"))
}

/// Formats a value with the number of decimals of its metric.
pub fn format_value(metric: Metric, v: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    let decimals = match metric {
        Metric::FScore { .. } => 3,
        Metric::ChamferCm2 => 3,
        Metric::ChamferX1000M2 => 4,
        Metric::CenterErrorMm => 2,
        Metric::ContactRatioPct => 1,
        Metric::PenetrationDepthCm => 2,
        Metric::IntersectionVolumeCm3 => 2,
        Metric::ContactRatioFraction => 3,
        Metric::EhMm => 2,
        Metric::FpsModel | Metric::FpsMesh => 3,
        Metric::Gflops1PerMac | Metric::Gflops2PerMac => 1,
        // Millions with an explicit suffix, as the paper prints parameters.
        Metric::Parameters => return format!("{:.1}M", v / 1e6),
        Metric::OutputPoints | Metric::MeshVertices => 0,
    };
    format!("{v:.decimals$}")
}
