//! The files of a sweep folder (`<out>/<dataset>-<split>-sweep/`), one
//! exporter per format ([`SweepExporter`]):
//!
//! - `sweep.csv` (polars): one row per (σ, seed, method) with its parameters
//!   (dataset, split and its hash, noise definition, hand model, run seed,
//!   config hash), counts, mean E_h (absolute and root-relative) and the mean
//!   object scores.
//! - `per_sample.csv` (polars): one row per (σ, seed, method, sample) with
//!   the noise switches and the cell's config hash (its `run.toml` holds the
//!   rest), status, reason, E_h, the hand-fit error and every metric.
//! - `sweep.md`: the appendix-table layout (σ, E_h, FS@…, CD, Cr, Pd), one row
//!   per (method, σ), means over seeds; Cr and Pd are "–" unless the sweep
//!   scored contact (`--contact`).
//! - `sweep.svg`: F-scores against E_h, one panel per F-score threshold and
//!   one polyline per method (points: the σ values, means over seeds).
//! - `sweep.toml`: the sweep's configuration.
//!
//! [`read_sweep`] reads `sweep.csv` back (per method and σ, the means over
//! seeds) for `hortbench report --paper hand-noise SWEEP_DIR`.
//!
//! Each (σ, seed, method) cell also has a complete run folder under
//! `cells/` (see [`crate::report::write_run_dir`]), which `--resume` and
//! `hortbench rescore` read.

use super::NoiseSpec;
use crate::eval::Status;
use crate::metrics::Metric;
use crate::report::RunReport;
use crate::report::manifest::{DatasetInfo, MethodInfo};
use crate::{Error, Result};
use polars::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// E_h figures of one sample at one noise setting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandStats {
    /// E_h, mm (absolute).
    pub e_h_mm: f64,
    /// Root-relative E_h, mm.
    pub e_h_root_relative_mm: f64,
    /// E_h of the unperturbed regenerated hand, mm.
    pub hand_fit_mm: f64,
}

/// One (σ, seed, method) cell.
#[derive(Clone, Debug)]
pub struct Cell {
    /// The noise setting.
    pub spec: NoiseSpec,
    /// Index of the noise setting in [`Sweep::hands`].
    pub setting: usize,
    /// The cell's run (its manifest carries the config hash and the sweep parameters).
    pub report: RunReport,
}

/// The configuration of a sweep (`sweep.toml`).
#[derive(Clone, Debug, Serialize)]
pub struct SweepManifest {
    /// hortbench version.
    pub hortbench_version: String,
    /// git revision of the build.
    pub git_revision: String,
    /// The dataset split.
    pub dataset: DatasetInfo,
    /// The scoring configuration (its seed is the run seed, not a sweep seed).
    pub eval: crate::eval::EvalConfig,
    /// F-score thresholds (mm).
    pub fscore_thresholds_mm: Vec<f64>,
    /// The noise.
    pub noise: NoiseInfo,
    /// The methods (their parameters without the sweep's).
    pub methods: Vec<MethodInfo>,
    /// How predictions are placed and what E_h means.
    pub notes: BTreeMap<String, String>,
}

/// The noise of a sweep.
#[derive(Clone, Debug, Serialize)]
pub struct NoiseInfo {
    /// [`super::NOISE_ID`].
    pub id: String,
    /// [`super::NOISE_DEFINITION`].
    pub definition: String,
    /// σ values (radians), ascending.
    pub sigmas_rad: Vec<f64>,
    /// Sweep seeds, ascending.
    pub seeds: Vec<u64>,
    /// Whether the global rotation is perturbed.
    pub global_rotation: bool,
    /// What σ is the standard deviation of ([`super::NoiseUnit`]).
    pub unit: super::NoiseUnit,
    /// The random stream.
    pub stream: String,
    /// The hand model ([`super::HandModel::id`]).
    pub hand_model: String,
}

/// Everything a sweep produced.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The configuration.
    pub manifest: SweepManifest,
    /// The metrics, in column order.
    pub metrics: Vec<Metric>,
    /// Per noise setting (σ-major, seed-minor), per record: the hand's E_h or why it has none.
    pub hands: Vec<Vec<std::result::Result<HandStats, String>>>,
    /// The cells, setting-major, method-minor.
    pub cells: Vec<Cell>,
}

/// Counts and means of one cell.
#[derive(Clone, Debug)]
pub struct CellSummary {
    /// Split samples.
    pub samples: usize,
    /// Samples scored.
    pub scored: usize,
    /// Samples whose hand could be perturbed.
    pub hand_ok: usize,
    /// Mean E_h over `hand_ok` samples (mm).
    pub e_h_mm: f64,
    /// Mean root-relative E_h (mm).
    pub e_h_root_relative_mm: f64,
    /// Largest hand-fit error (mm).
    pub hand_fit_max_mm: f64,
    /// Metric id → mean over scored samples.
    pub metrics: BTreeMap<String, f64>,
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v {
        s += x;
        n += 1;
    }
    if n == 0 { f64::NAN } else { s / n as f64 }
}

impl Sweep {
    /// The counts and means of cell `c`.
    pub fn summary(&self, c: &Cell) -> CellSummary {
        let hands = &self.hands[c.setting];
        let ok: Vec<&HandStats> = hands.iter().filter_map(|h| h.as_ref().ok()).collect();
        let s = c.report.summary();
        CellSummary {
            samples: s.samples,
            scored: s.ok,
            hand_ok: ok.len(),
            e_h_mm: mean(ok.iter().map(|h| h.e_h_mm)),
            e_h_root_relative_mm: mean(ok.iter().map(|h| h.e_h_root_relative_mm)),
            hand_fit_max_mm: ok.iter().map(|h| h.hand_fit_mm).fold(f64::NAN, f64::max),
            metrics: s.metrics.iter().map(|(k, r)| (k.clone(), r.mean)).collect(),
        }
    }

    /// The methods, in column order.
    pub fn methods(&self) -> Vec<String> {
        self.manifest.methods.iter().map(|m| m.name.clone()).collect()
    }

    /// Per method, per σ (ascending): (σ, mean over seeds of E_h, of each
    /// metric mean, scored summed over seeds, samples summed over seeds).
    pub fn table(&self) -> Vec<(String, Vec<TableRow>)> {
        let mut out = Vec::new();
        for m in self.methods() {
            let mut rows = Vec::new();
            for &sigma in &self.manifest.noise.sigmas_rad {
                let cells: Vec<CellSummary> =
                    self.cells.iter().filter(|c| c.report.method == m && c.spec.sigma == sigma).map(|c| self.summary(c)).collect();
                let metrics = self.metrics.iter().map(|k| (k.id(), mean(cells.iter().map(|c| c.metrics[&k.id()])))).collect();
                rows.push(TableRow {
                    sigma,
                    seeds: cells.len(),
                    e_h_mm: mean(cells.iter().map(|c| c.e_h_mm)),
                    metrics,
                    scored: cells.iter().map(|c| c.scored).sum(),
                    samples: cells.iter().map(|c| c.samples).sum(),
                });
            }
            out.push((m, rows));
        }
        out
    }
}

/// One row of the appendix table.
#[derive(Clone, Debug)]
pub struct TableRow {
    /// σ (radians).
    pub sigma: f64,
    /// Seeds averaged.
    pub seeds: usize,
    /// Mean over seeds of the mean E_h (mm).
    pub e_h_mm: f64,
    /// Metric id → mean over seeds of the metric mean.
    pub metrics: BTreeMap<String, f64>,
    /// Scored samples, summed over seeds.
    pub scored: usize,
    /// Samples, summed over seeds.
    pub samples: usize,
}

/// One output file of a sweep.
pub trait SweepExporter {
    /// The file name in the sweep folder.
    fn file_name(&self) -> &'static str;
    /// Its bytes.
    fn render(&self, sweep: &Sweep) -> Result<Vec<u8>>;
}

/// Every sweep exporter.
pub fn exporters() -> Vec<Box<dyn SweepExporter>> {
    vec![Box::new(SweepCsv), Box::new(SweepPerSampleCsv), Box::new(SweepMarkdown), Box::new(SweepSvg), Box::new(SweepToml)]
}

fn csv_bytes(name: &'static str, cols: Vec<Column>) -> Result<Vec<u8>> {
    let err = |e: PolarsError| Error::Report { path: name.into(), msg: e.to_string() };
    let mut df = DataFrame::new_infer_height(cols).map_err(err)?;
    let mut out = Vec::new();
    CsvWriter::new(&mut out).include_header(true).finish(&mut df).map_err(err)?;
    Ok(out)
}

fn opt(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// `sweep.csv`: one row per (σ, seed, method).
pub struct SweepCsv;

impl SweepExporter for SweepCsv {
    fn file_name(&self) -> &'static str {
        "sweep.csv"
    }

    fn render(&self, sw: &Sweep) -> Result<Vec<u8>> {
        let m = &sw.manifest;
        let n = sw.cells.len();
        let sums: Vec<CellSummary> = sw.cells.iter().map(|c| sw.summary(c)).collect();
        let rep = |s: &str| vec![s.to_string(); n];
        let mut cols = vec![
            Column::new("dataset".into(), rep(&m.dataset.name)),
            Column::new("split".into(), rep(&m.dataset.split)),
            Column::new("split_hash".into(), rep(&m.dataset.split_hash)),
            Column::new("method".into(), sw.cells.iter().map(|c| c.report.method.clone()).collect::<Vec<_>>()),
            Column::new("sigma_rad".into(), sw.cells.iter().map(|c| c.spec.sigma).collect::<Vec<_>>()),
            Column::new("seed".into(), sw.cells.iter().map(|c| c.spec.seed).collect::<Vec<_>>()),
            Column::new("noise".into(), rep(&m.noise.id)),
            Column::new("noise_global".into(), sw.cells.iter().map(|c| c.spec.global).collect::<Vec<_>>()),
            Column::new("noise_unit".into(), sw.cells.iter().map(|c| c.spec.unit.as_str()).collect::<Vec<_>>()),
            Column::new("hand_model".into(), rep(&m.noise.hand_model)),
            Column::new("run_seed".into(), vec![m.eval.seed; n]),
            Column::new("samples".into(), sums.iter().map(|s| s.samples as u64).collect::<Vec<_>>()),
            Column::new("scored".into(), sums.iter().map(|s| s.scored as u64).collect::<Vec<_>>()),
            Column::new("hand_ok".into(), sums.iter().map(|s| s.hand_ok as u64).collect::<Vec<_>>()),
            Column::new("e_h_mm".into(), sums.iter().map(|s| opt(s.e_h_mm)).collect::<Vec<_>>()),
            Column::new("e_h_root_relative_mm".into(), sums.iter().map(|s| opt(s.e_h_root_relative_mm)).collect::<Vec<_>>()),
            Column::new("hand_fit_max_mm".into(), sums.iter().map(|s| opt(s.hand_fit_max_mm)).collect::<Vec<_>>()),
        ];
        for k in &sw.metrics {
            cols.push(Column::new(k.id().into(), sums.iter().map(|s| opt(s.metrics[&k.id()])).collect::<Vec<_>>()));
        }
        cols.push(Column::new("config_hash".into(), sw.cells.iter().map(|c| c.report.manifest.config_hash.clone()).collect::<Vec<_>>()));
        csv_bytes("sweep.csv", cols)
    }
}

/// `per_sample.csv`: one row per (σ, seed, method, sample).
pub struct SweepPerSampleCsv;

impl SweepExporter for SweepPerSampleCsv {
    fn file_name(&self) -> &'static str {
        "per_sample.csv"
    }

    fn render(&self, sw: &Sweep) -> Result<Vec<u8>> {
        let (mut sigma, mut seed, mut method, mut id, mut status, mut reason) = (vec![], vec![], vec![], vec![], vec![], vec![]);
        let (mut global, mut unit, mut hash) = (vec![], vec![], vec![]);
        let (mut e_h, mut e_rr, mut fit) = (vec![], vec![], vec![]);
        let mut metric_cols: Vec<Vec<Option<f64>>> = vec![Vec::new(); sw.metrics.len()];
        for c in &sw.cells {
            for (k, col) in sw.metrics.iter().zip(metric_cols.iter_mut()) {
                col.extend(c.report.column(*k));
            }
            for (r, h) in c.report.results.iter().zip(&sw.hands[c.setting]) {
                sigma.push(c.spec.sigma);
                seed.push(c.spec.seed);
                method.push(c.report.method.clone());
                global.push(c.spec.global);
                unit.push(c.spec.unit.as_str());
                hash.push(c.report.manifest.config_hash.clone());
                id.push(r.id.clone());
                status.push(r.status.as_str());
                reason.push(r.reason.clone());
                let h = h.as_ref().ok();
                e_h.push(h.map(|h| h.e_h_mm));
                e_rr.push(h.map(|h| h.e_h_root_relative_mm));
                fit.push(h.map(|h| h.hand_fit_mm));
            }
        }
        let mut cols = vec![
            Column::new("sigma_rad".into(), sigma),
            Column::new("seed".into(), seed),
            Column::new("method".into(), method),
            Column::new("noise_global".into(), global),
            Column::new("noise_unit".into(), unit),
            Column::new("config_hash".into(), hash),
            Column::new("id".into(), id),
            Column::new("status".into(), status),
            Column::new("reason".into(), reason),
            Column::new("e_h_mm".into(), e_h),
            Column::new("e_h_root_relative_mm".into(), e_rr),
            Column::new("hand_fit_mm".into(), fit),
        ];
        for (k, col) in sw.metrics.iter().zip(metric_cols) {
            cols.push(Column::new(k.id().into(), col));
        }
        csv_bytes("per_sample.csv", cols)
    }
}

/// The metrics of the appendix table: the F-scores and CD in cm².
fn table_metrics(sw: &Sweep) -> Vec<Metric> {
    sw.metrics.iter().copied().filter(|m| matches!(m, Metric::FScore { .. } | Metric::ChamferCm2)).collect()
}

/// Cr and Pd, when the sweep scored contact.
fn contact_metrics(sw: &Sweep) -> Vec<Metric> {
    [Metric::ContactRatioPct, Metric::PenetrationDepthCm].into_iter().filter(|m| sw.metrics.contains(m)).collect()
}

fn num(x: f64, decimals: usize) -> String {
    if x.is_finite() { format!("{x:.decimals$}") } else { "–".into() }
}

/// `sweep.md`: the appendix table.
pub struct SweepMarkdown;

impl SweepExporter for SweepMarkdown {
    fn file_name(&self) -> &'static str {
        "sweep.md"
    }

    fn render(&self, sw: &Sweep) -> Result<Vec<u8>> {
        let m = &sw.manifest;
        let metrics = table_metrics(sw);
        let seeds: Vec<String> = m.noise.seeds.iter().map(|s| s.to_string()).collect();
        let mut s = String::new();
        let _ = writeln!(
            s,
            "Noisy-hand sweep: dataset `{}`, split `{}` ({} samples); noise `{}` on the MANO pose (σ per {}, global rotation {}), hand model `{}`; seeds {}; means over seeds of the means over scored samples.\n",
            m.dataset.name,
            m.dataset.split,
            m.dataset.samples,
            m.noise.id,
            match m.noise.unit {
                super::NoiseUnit::Component => "axis-angle component",
                super::NoiseUnit::JointRms => "joint (RMS rotation angle)",
            },
            if m.noise.global_rotation { "perturbed" } else { "kept" },
            m.noise.hand_model,
            seeds.join(", "),
        );
        let mut header = vec!["Method".to_string(), "σ [rad]".into(), Metric::EhMm.label()];
        header.extend(metrics.iter().map(|k| k.label()));
        let contact = contact_metrics(sw);
        if contact.is_empty() {
            header.extend(["Cr".to_string(), "Pd".into()]);
        } else {
            header.extend(contact.iter().map(|k| k.label()));
        }
        header.push("scored / samples".into());
        let _ = writeln!(s, "| {} |", header.join(" | "));
        let _ = writeln!(s, "|{}|", header.iter().enumerate().map(|(i, _)| if i == 0 { ":---" } else { "---:" }).collect::<Vec<_>>().join("|"));
        for (method, rows) in sw.table() {
            for r in rows {
                let mut cells = vec![method.clone(), format!("{}", r.sigma), num(r.e_h_mm, 2)];
                cells.extend(metrics.iter().map(|k| crate::report::format_value(*k, r.metrics[&k.id()])));
                if contact.is_empty() {
                    cells.extend(["–".to_string(), "–".into()]);
                } else {
                    cells.extend(contact.iter().map(|k| crate::report::format_value(*k, r.metrics[&k.id()])));
                }
                cells.push(format!("{} / {}", r.scored, r.samples));
                let _ = writeln!(s, "| {} |", cells.join(" | "));
            }
        }
        s.push_str(
            "\nE_h: mean over the 21 joints of the distance between the hand given to the predictor and the GT hand, \
absolute camera frame (root-relative E_h: sweep.csv). Scored / samples are summed over seeds.\n",
        );
        s.push_str(if contact.is_empty() {
            "Cr, Pd: contact metrics not scored (pass --contact): –.\n"
        } else {
            "Cr, Pd: contact ratio and penetration depth of the placed prediction against the GT hand mesh.\n"
        });
        Ok(s.into_bytes())
    }
}

/// `sweep.svg`: F-scores against E_h.
pub struct SweepSvg;

/// A step of 1, 2 or 5 × 10^k giving about `n` ticks over `span`.
fn nice_step(span: f64, n: f64) -> f64 {
    let raw = (span / n).max(1e-12);
    let p = 10f64.powf(raw.log10().floor());
    let f = raw / p;
    p * if f <= 1.0 { 1.0 } else if f <= 2.0 { 2.0 } else if f <= 5.0 { 5.0 } else { 10.0 }
}

fn axis_range(values: impl Iterator<Item = f64>, from_zero: bool) -> (f64, f64, f64) {
    let v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    let (mut lo, mut hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    if v.is_empty() {
        (lo, hi) = (0.0, 1.0);
    }
    if from_zero {
        lo = lo.min(0.0);
    }
    if hi - lo < 1e-9 {
        hi = lo + 1.0;
    }
    let step = nice_step(hi - lo, 5.0);
    ((lo / step).floor() * step, (hi / step).ceil() * step, step)
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Colours of the method lines, cycled.
const COLOURS: [&str; 8] = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"];

impl SweepExporter for SweepSvg {
    fn file_name(&self) -> &'static str {
        "sweep.svg"
    }

    fn render(&self, sw: &Sweep) -> Result<Vec<u8>> {
        let fs: Vec<Metric> = sw.metrics.iter().copied().filter(|m| matches!(m, Metric::FScore { .. })).collect();
        let table = sw.table();
        let (pw, ph, ml, mt, mb, gap) = (300.0, 220.0, 55.0, 40.0, 45.0, 40.0);
        let legend_h = 18.0 * table.len() as f64 + 10.0;
        let width = ml + fs.len().max(1) as f64 * (pw + gap + ml) - ml;
        let height = mt + ph + mb + legend_h;
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="sans-serif" font-size="11">"#
        );
        let _ = writeln!(s, "<title>hortbench sweep: {} {}, F-score against E_h</title>", escape(&sw.manifest.dataset.name), escape(&sw.manifest.dataset.split));
        let _ = writeln!(s, r#"<rect x="0" y="0" width="{width:.0}" height="{height:.0}" fill="white"/>"#);
        let (x0, x1, xs) = axis_range(table.iter().flat_map(|(_, r)| r.iter().map(|r| r.e_h_mm)), true);
        for (pi, metric) in fs.iter().enumerate() {
            let (y0, y1, ys) = axis_range(table.iter().flat_map(|(_, r)| r.iter().map(|r| r.metrics[&metric.id()])), false);
            let ox = ml + pi as f64 * (pw + gap + ml);
            let px = |x: f64| ox + (x - x0) / (x1 - x0) * pw;
            let py = |y: f64| mt + ph - (y - y0) / (y1 - y0) * ph;
            let _ = writeln!(s, r#"<g id="{}">"#, escape(&metric.id()));
            let _ = writeln!(s, r#"<text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="13">{}</text>"#, ox + pw / 2.0, mt - 14.0, escape(&metric.label()));
            let mut t = x0;
            while t <= x1 + xs * 1e-9 {
                let _ = writeln!(s, r##"<line x1="{0:.1}" y1="{1:.1}" x2="{0:.1}" y2="{2:.1}" stroke="#ddd"/><text x="{0:.1}" y="{3:.1}" text-anchor="middle">{4}</text>"##, px(t), mt, mt + ph, mt + ph + 14.0, tick(t, xs));
                t += xs;
            }
            let mut t = y0;
            while t <= y1 + ys * 1e-9 {
                let _ = writeln!(s, r##"<line x1="{0:.1}" y1="{1:.1}" x2="{2:.1}" y2="{1:.1}" stroke="#ddd"/><text x="{3:.1}" y="{4:.1}" text-anchor="end">{5}</text>"##, ox, py(t), ox + pw, ox - 5.0, py(t) + 4.0, tick(t, ys));
                t += ys;
            }
            let _ = writeln!(s, r##"<rect x="{ox:.1}" y="{mt:.1}" width="{pw:.1}" height="{ph:.1}" fill="none" stroke="#444"/>"##);
            let _ = writeln!(s, r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">E_h [mm]</text>"#, ox + pw / 2.0, mt + ph + 32.0);
            for (mi, (method, rows)) in table.iter().enumerate() {
                let colour = COLOURS[mi % COLOURS.len()];
                let pts: Vec<(f64, f64)> =
                    rows.iter().map(|r| (r.e_h_mm, r.metrics[&metric.id()])).filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
                let list: Vec<String> = pts.iter().map(|&(x, y)| format!("{:.2},{:.2}", px(x), py(y))).collect();
                let _ = writeln!(s, r#"<polyline class="method" data-method="{}" fill="none" stroke="{colour}" stroke-width="2" points="{}"/>"#, escape(method), list.join(" "));
                for &(x, y) in &pts {
                    let _ = writeln!(s, r#"<circle cx="{:.2}" cy="{:.2}" r="3" fill="{colour}"/>"#, px(x), py(y));
                }
            }
            s.push_str("</g>\n");
        }
        let ly = mt + ph + mb;
        s.push_str("<g id=\"legend\">\n");
        for (mi, (method, _)) in table.iter().enumerate() {
            let colour = COLOURS[mi % COLOURS.len()];
            let y = ly + 18.0 * mi as f64 + 8.0;
            let _ = writeln!(
                s,
                r#"<line x1="{ml:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{colour}" stroke-width="2"/><text x="{:.1}" y="{:.1}">{}</text>"#,
                ml + 24.0,
                ml + 30.0,
                y + 4.0,
                escape(method)
            );
        }
        s.push_str("</g>\n</svg>\n");
        Ok(s.into_bytes())
    }
}

fn tick(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 { 0 } else { (-step.log10().floor()) as usize };
    let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

/// `sweep.toml`: the configuration.
pub struct SweepToml;

impl SweepExporter for SweepToml {
    fn file_name(&self) -> &'static str {
        "sweep.toml"
    }

    fn render(&self, sw: &Sweep) -> Result<Vec<u8>> {
        let text = toml::to_string(&sw.manifest).map_err(|e| Error::Report { path: "sweep.toml".into(), msg: e.to_string() })?;
        Ok(format!("# hortbench sweep manifest\n{text}").into_bytes())
    }
}

/// Whether any cell has a sample that was not scored.
pub fn has_failures(sw: &Sweep) -> bool {
    sw.cells.iter().any(|c| c.report.results.iter().any(|r| r.status != Status::Ok))
}

/// A finished sweep folder read back (`sweep.csv`) for `hortbench report
/// --paper hand-noise`: per (method, σ), the means over seeds, as in
/// `sweep.md`.
#[derive(Clone, Debug)]
pub struct StoredSweep {
    /// The folder.
    pub dir: std::path::PathBuf,
    /// Dataset name.
    pub dataset: String,
    /// Split name.
    pub split: String,
    /// The noise id ([`super::NOISE_ID`]).
    pub noise: String,
    /// What σ is the standard deviation of (`component`, `joint-rms`).
    pub unit: String,
    /// Whether the global rotation was perturbed.
    pub global_rotation: bool,
    /// The hand model.
    pub hand_model: String,
    /// The sweep seeds, ascending.
    pub seeds: Vec<u64>,
    /// Per method (in file order), per σ (ascending).
    pub rows: Vec<StoredSweepRow>,
}

/// One (method, σ) row of a stored sweep: means over seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct StoredSweepRow {
    /// Method.
    pub method: String,
    /// σ (radians), as written in `sweep.csv`.
    pub sigma: String,
    /// Per metric (E_h as [`Metric::EhMm`] included): mean over seeds of the
    /// cell means (NaN when a seed's cell has no value).
    pub metrics: BTreeMap<Metric, f64>,
    /// Scored samples, summed over seeds.
    pub scored: usize,
    /// Samples, summed over seeds.
    pub samples: usize,
}

/// Whether `dir` is a sweep folder (`sweep.csv` and `sweep.toml`).
pub fn is_sweep_dir(dir: &std::path::Path) -> bool {
    dir.join("sweep.csv").is_file() && dir.join("sweep.toml").is_file()
}

/// Reads a sweep folder's `sweep.csv`. Every error names the file, line and column.
pub fn read_sweep(dir: &std::path::Path) -> Result<StoredSweep> {
    let path = dir.join("sweep.csv");
    let bytes = crate::error::read_file(&path)?;
    let text = String::from_utf8(bytes).map_err(|_| Error::format(&path, "not UTF-8"))?;
    let records = crate::formats::csv_records::parse(&text).map_err(|m| Error::format(&path, m))?;
    let Some((header, body)) = records.split_first() else {
        return Err(Error::format(&path, "empty file (no header)"));
    };
    let col = |name: &str| header.fields.iter().position(|h| h == name).ok_or_else(|| Error::field(&path, name, "column missing (not a hortbench sweep.csv)"));
    let [dataset, split, method, sigma, seed, noise, global, unit, hand_model, scored, samples, e_h] =
        ["dataset", "split", "method", "sigma_rad", "seed", "noise", "noise_global", "noise_unit", "hand_model", "scored", "samples", "e_h_mm"].map(col);
    let (dataset, split, method, sigma, seed, noise, global, unit, hand_model, scored, samples, e_h) =
        (dataset?, split?, method?, sigma?, seed?, noise?, global?, unit?, hand_model?, scored?, samples?, e_h?);
    let mut metric_cols: Vec<(usize, Metric)> = vec![(e_h, Metric::EhMm)];
    metric_cols.extend(header.fields.iter().enumerate().filter_map(|(i, h)| Metric::parse(h).ok().filter(|m| *m != Metric::EhMm).map(|m| (i, m))));
    if body.is_empty() {
        return Err(Error::format(&path, "no rows"));
    }
    // (method, σ) → per seed: metric values, scored, samples.
    type Cells = Vec<(BTreeMap<Metric, f64>, usize, usize)>;
    let mut groups: Vec<((String, String), Cells)> = Vec::new();
    let mut seeds = std::collections::BTreeSet::new();
    let first = &body[0].fields;
    for r in body {
        let f = &r.fields;
        if f.len() != header.fields.len() {
            return Err(Error::format(&path, format!("line {}: {} fields, the header has {}", r.line, f.len(), header.fields.len())));
        }
        for (i, name) in [(dataset, "dataset"), (split, "split"), (noise, "noise"), (global, "noise_global"), (unit, "noise_unit"), (hand_model, "hand_model")] {
            if f[i] != first[i] {
                return Err(Error::field(&path, format!("line {}, {name}", r.line), format!("`{}`, but the first row has `{}`: one sweep per file", f[i], first[i])));
            }
        }
        let field = |name: &str, msg: String| Error::field(&path, format!("line {}, {name}", r.line), msg);
        let count = |i: usize, name: &str| f[i].parse::<usize>().map_err(|_| field(name, format!("`{}` is not a count", f[i])));
        seeds.insert(f[seed].parse::<u64>().map_err(|_| field("seed", format!("`{}` is not a seed", f[seed])))?);
        f[sigma].parse::<f64>().map_err(|_| field("sigma_rad", format!("`{}` is not a number", f[sigma])))?;
        let mut values = BTreeMap::new();
        for &(i, m) in &metric_cols {
            let cell = f[i].trim();
            let v = if cell.is_empty() { f64::NAN } else { cell.parse().map_err(|_| field(&m.id(), format!("`{cell}` is not a number")))? };
            values.insert(m, v);
        }
        let key = (f[method].clone(), f[sigma].clone());
        let cell = (values, count(scored, "scored")?, count(samples, "samples")?);
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, cells)) => cells.push(cell),
            None => groups.push((key, vec![cell])),
        }
    }
    let mut methods: Vec<String> = Vec::new();
    for ((m, _), _) in &groups {
        if !methods.contains(m) {
            methods.push(m.clone());
        }
    }
    let sigma_of = |s: &str| s.parse::<f64>().unwrap_or(f64::NAN);
    let mut rows = Vec::new();
    for m in &methods {
        let mut mine: Vec<&((String, String), Cells)> = groups.iter().filter(|((gm, _), _)| gm == m).collect();
        mine.sort_by(|a, b| sigma_of(&a.0.1).total_cmp(&sigma_of(&b.0.1)));
        for ((method, sigma), cells) in mine {
            let metrics = metric_cols.iter().map(|&(_, k)| (k, mean(cells.iter().map(|c| c.0[&k])))).collect();
            rows.push(StoredSweepRow {
                method: method.clone(),
                sigma: sigma.clone(),
                metrics,
                scored: cells.iter().map(|c| c.1).sum(),
                samples: cells.iter().map(|c| c.2).sum(),
            });
        }
    }
    Ok(StoredSweep {
        dir: dir.to_path_buf(),
        dataset: first[dataset].clone(),
        split: first[split].clone(),
        noise: first[noise].clone(),
        unit: first[unit].clone(),
        global_rotation: first[global] == "true",
        hand_model: first[hand_model].clone(),
        seeds: seeds.into_iter().collect(),
        rows,
    })
}
