//! Regression check of finished runs against a baseline (`hortbench
//! compare`): per method and metric the baseline mean, the new mean, the
//! delta and whether the change is within an absolute tolerance. Only a
//! worsening beyond the tolerance is a regression, in the direction the
//! metric id fixes (↑ F-scores and contact ratio, ↓ the rest). Runs on a
//! different dataset, split or protocol are refused, never compared.

use super::runs::{StoredRun, read_per_sample};
use crate::metrics::Metric;
use crate::{Error, Result};
use std::collections::BTreeMap;

/// The short names `--tol` accepts besides metric ids (and `fs<mm>` for any
/// F-score threshold, e.g. `fs2.5`).
pub const ALIASES: [(&str, &str); 9] = [
    ("cd", "chamfer_cm2"),
    ("cd1e3", "chamfer_x1e3_m2"),
    ("ce", "center_error_mm"),
    ("cr", "contact_ratio_pct"),
    ("pd", "penetration_depth_cm"),
    ("iv", "intersection_volume_cm3"),
    ("eh", "e_h_mm"),
    ("fps", "fps_model"),
    ("fpsmesh", "fps_mesh"),
];

/// Resolves a `--tol` key: an alias, `fs<mm>` or a metric id.
pub fn resolve_alias(key: &str) -> Result<Metric> {
    let key = key.trim();
    if let Some((_, id)) = ALIASES.iter().find(|(a, _)| *a == key) {
        return Metric::parse(id);
    }
    if let Some(mm) = key.strip_prefix("fs").filter(|s| !s.starts_with("core")) {
        return Ok(Metric::FScore { threshold_um: crate::metrics::parse_threshold_mm(mm)? });
    }
    Metric::parse(key).map_err(|_| {
        let aliases: Vec<&str> = ALIASES.iter().map(|(a, _)| *a).collect();
        Error::Config(format!("--tol: unknown metric `{key}` (a metric id, fs<mm> such as fs5, or one of {}; `*` for all others)", aliases.join(", ")))
    })
}

/// Absolute tolerances per metric, in the metric's unit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tolerances {
    /// For metrics not named (`*=`; default 0: any worsening is a regression).
    pub default: f64,
    /// Per metric.
    pub by_metric: BTreeMap<Metric, f64>,
}

impl Tolerances {
    /// Parses `key=value` items (`fs5=0.002`, `cd=0.05`, `*=1e-6`).
    pub fn parse(items: &[String]) -> Result<Tolerances> {
        let mut t = Tolerances::default();
        for item in items.iter().map(|s| s.trim()).filter(|s| !s.is_empty()) {
            let (k, v) = item.split_once('=').ok_or_else(|| Error::Config(format!("--tol: `{item}` is not KEY=VALUE (e.g. fs5=0.002)")))?;
            let v: f64 = v.trim().parse().map_err(|_| Error::Config(format!("--tol {item}: `{v}` is not a number")))?;
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::Config(format!("--tol {item}: a tolerance is a finite number >= 0")));
            }
            if k.trim() == "*" {
                t.default = v;
            } else {
                t.by_metric.insert(resolve_alias(k)?, v);
            }
        }
        Ok(t)
    }

    /// The tolerance of `m`.
    pub fn of(&self, m: Metric) -> f64 {
        self.by_metric.get(&m).copied().unwrap_or(self.default)
    }
}

/// What happened to one metric.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The change is within the tolerance.
    Within,
    /// Better by more than the tolerance.
    Better,
    /// Worse by more than the tolerance, or the value was lost.
    Regression,
    /// The baseline has no value; the new run has one.
    New,
    /// A count without a direction (#points, #verts) changed by more than
    /// the tolerance: a mismatch, counted as a regression.
    Changed,
}

impl Verdict {
    /// The word in the table.
    pub fn as_str(&self) -> &'static str {
        match self {
            Verdict::Within => "within tol",
            Verdict::Better => "better",
            Verdict::Regression => "REGRESSION",
            Verdict::New => "new value",
            Verdict::Changed => "CHANGED",
        }
    }
}

/// The verdict on a change from `base` to `new` of a metric with this direction.
pub fn verdict(higher_is_better: bool, base: Option<f64>, new: Option<f64>, tol: f64) -> Verdict {
    match (base, new) {
        (Some(b), Some(n)) => {
            let worsening = if higher_is_better { b - n } else { n - b };
            if worsening > tol {
                Verdict::Regression
            } else if -worsening > tol {
                Verdict::Better
            } else {
                Verdict::Within
            }
        }
        (Some(_), None) => Verdict::Regression,
        (None, Some(_)) => Verdict::New,
        (None, None) => Verdict::Within,
    }
}

/// The verdict on a change of `m`: by its direction ([`verdict`]), or for a
/// metric without one ([`Metric::is_ranked`]) any change beyond the
/// tolerance is [`Verdict::Changed`].
pub fn verdict_of(m: Metric, base: Option<f64>, new: Option<f64>, tol: f64) -> Verdict {
    match (m.is_ranked(), base, new) {
        (false, Some(b), Some(n)) if (n - b).abs() > tol => Verdict::Changed,
        _ => verdict(m.higher_is_better(), base, new, tol),
    }
}

/// One metric of one method.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricDiff {
    /// The metric.
    pub metric: Metric,
    /// Baseline mean.
    pub base: Option<f64>,
    /// New mean.
    pub new: Option<f64>,
    /// Tolerance (absolute, the metric's unit).
    pub tol: f64,
    /// The verdict on the means.
    pub verdict: Verdict,
    /// Samples whose value got worse beyond the tolerance (or lost it), and
    /// the samples compared (scored in the baseline).
    pub worse_samples: Option<(usize, usize)>,
}

/// One method's comparison.
#[derive(Clone, Debug)]
pub struct RunDiff {
    /// Dataset, split, method.
    pub key: (String, String, String),
    /// Scored / samples in the baseline.
    pub base_scored: (usize, usize),
    /// Scored / samples in the new run.
    pub new_scored: (usize, usize),
    /// Per metric, in report order.
    pub metrics: Vec<MetricDiff>,
    /// Informational differences (version, method parameters, metrics only on one side).
    pub notes: Vec<String>,
}

impl RunDiff {
    /// Whether any metric regressed or fewer samples were scored.
    pub fn regressed(&self) -> bool {
        self.new_scored.0 < self.base_scored.0 || self.metrics.iter().any(|m| matches!(m.verdict, Verdict::Regression | Verdict::Changed))
    }
}

/// Refuses a comparison of runs that are not on the same data under the same
/// protocol (dataset, split and its id hash, sample count, generator, scoring
/// configuration, protocol choices). Returns notes on harmless differences.
pub fn check_comparable(new: &StoredRun, base: &StoredRun) -> Result<Vec<String>> {
    let (n, b) = (&new.manifest, &base.manifest);
    let what = format!("{} ({}) against baseline {}", new.summary.method, new.dir.display(), base.dir.display());
    let refuse = |field: &str, diffs: Vec<super::manifest::Difference>| {
        Err(Error::Config(format!(
            "cannot compare {what}: {field} differs (new vs baseline: {}); compare runs of one dataset, split and protocol",
            super::manifest::differences_text(&diffs, 6)
        )))
    };
    let d = super::manifest::differences;
    if n.dataset.name != b.dataset.name {
        return refuse("dataset", d(&serde_json::json!({ "dataset.name": n.dataset.name }), &serde_json::json!({ "dataset.name": b.dataset.name })));
    }
    if n.dataset.split != b.dataset.split {
        return refuse("split", d(&serde_json::json!({ "dataset.split": n.dataset.split }), &serde_json::json!({ "dataset.split": b.dataset.split })));
    }
    if n.dataset.split_hash != b.dataset.split_hash || n.dataset.samples != b.dataset.samples {
        let ids = |x: &super::manifest::Manifest| serde_json::json!({ "dataset.split_hash": x.dataset.split_hash, "dataset.samples": x.dataset.samples });
        return refuse("split ids", d(&ids(n), &ids(b)));
    }
    if n.dataset.generator != b.dataset.generator {
        return refuse("dataset generator / layout", d(&serde_json::json!({ "dataset.generator": n.dataset.generator }), &serde_json::json!({ "dataset.generator": b.dataset.generator })));
    }
    if n.eval != b.eval {
        return refuse("scoring configuration", d(&serde_json::json!({ "eval": n.eval }), &serde_json::json!({ "eval": b.eval })));
    }
    if n.protocol != b.protocol {
        return refuse("protocol", d(&serde_json::json!({ "protocol": n.protocol }), &serde_json::json!({ "protocol": b.protocol })));
    }
    let mut notes = Vec::new();
    if n.method.params != b.method.params {
        let diffs = super::manifest::differences(&serde_json::json!({ "method": n.method.params }), &serde_json::json!({ "method": b.method.params }));
        notes.push(format!("method parameters differ (new vs baseline): {}", super::manifest::differences_text(&diffs, 6)));
    }
    if n.hortbench_version != b.hortbench_version || n.git_revision != b.git_revision {
        notes.push(format!(
            "hortbench {} ({}) against baseline hortbench {} ({})",
            n.hortbench_version, n.git_revision, b.hortbench_version, b.git_revision
        ));
    }
    Ok(notes)
}

/// Compares one method's new run with its baseline run. With `per_sample`,
/// also counts the samples that got worse beyond the tolerance (from both
/// `per_sample.csv` files).
pub fn compare_run(new: &StoredRun, base: &StoredRun, tol: &Tolerances, per_sample: bool) -> Result<RunDiff> {
    let mut notes = check_comparable(new, base)?;
    let (nm, bm) = (new.metrics(), base.metrics());
    for m in nm.iter().filter(|m| !bm.contains(m)) {
        notes.push(format!("{} is not in the baseline: not compared", m.id()));
    }
    let samples = if per_sample { Some((read_per_sample(&new.dir)?, read_per_sample(&base.dir)?)) } else { None };
    let mut metrics = Vec::new();
    for &m in &bm {
        if !nm.contains(&m) {
            notes.push(format!("{} is in the baseline but not in the new run", m.id()));
        }
        let t = tol.of(m);
        let (b, n) = (base.mean(m), new.mean(m));
        let worse_samples = samples.as_ref().map(|(ns, bs)| {
            let mut worse = 0;
            let mut compared = 0;
            for (id, brow) in bs {
                let Some(bv) = brow.values.get(&m).copied().flatten() else { continue };
                compared += 1;
                let nv = ns.get(id).and_then(|r| r.values.get(&m).copied().flatten());
                if matches!(verdict_of(m, Some(bv), nv, t), Verdict::Regression | Verdict::Changed) {
                    worse += 1;
                }
            }
            (worse, compared)
        });
        metrics.push(MetricDiff { metric: m, base: b, new: n, tol: t, verdict: verdict_of(m, b, n, t), worse_samples });
    }
    Ok(RunDiff {
        key: new.key(),
        base_scored: (base.summary.ok, base.summary.samples),
        new_scored: (new.summary.ok, new.summary.samples),
        metrics,
        notes,
    })
}

/// Pairs the new runs with the baseline runs by (dataset, split, method) and
/// compares each pair. A baseline run without a new counterpart, or new runs
/// that match no baseline run at all, are errors; new methods absent from
/// the baseline are returned as notes.
pub fn compare_all(new: &[StoredRun], base: &[StoredRun], tol: &Tolerances, per_sample: bool) -> Result<(Vec<RunDiff>, Vec<String>)> {
    let by_key: BTreeMap<_, &StoredRun> = new.iter().map(|r| (r.key(), r)).collect();
    let base_keys: Vec<_> = base.iter().map(|r| r.key()).collect();
    let mut notes = Vec::new();
    if !base.iter().any(|b| by_key.contains_key(&b.key())) {
        let show = |rs: &[StoredRun]| {
            let mut v: Vec<String> = rs.iter().map(|r| format!("{} {} {}", r.summary.dataset, r.summary.split, r.summary.method)).collect();
            v.dedup();
            v.join("; ")
        };
        return Err(Error::Config(format!(
            "nothing to compare: the new runs ({}) and the baseline runs ({}) share no dataset, split and method",
            show(new),
            show(base)
        )));
    }
    let mut diffs = Vec::new();
    for b in base {
        let n = by_key.get(&b.key()).ok_or_else(|| {
            Error::Config(format!("the baseline has {} on {} {} ({}), the new runs do not", b.summary.method, b.summary.dataset, b.summary.split, b.dir.display()))
        })?;
        diffs.push(compare_run(n, b, tol, per_sample)?);
    }
    for n in new.iter().filter(|n| !base_keys.contains(&n.key())) {
        notes.push(format!("{} on {} {} is not in the baseline: not compared", n.summary.method, n.summary.dataset, n.summary.split));
    }
    Ok((diffs, notes))
}

fn num(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.6}")).unwrap_or_else(|| "–".into())
}

/// The diff tables (Markdown), one per method.
pub fn render(diffs: &[RunDiff]) -> String {
    let mut s = String::new();
    for d in diffs {
        let (dataset, split, method) = &d.key;
        s.push_str(&format!("`{method}` on `{dataset}` split `{split}`:\n\n"));
        let header: Vec<String> =
            ["metric", "baseline", "new", "Δ (new − baseline)", "tolerance", "status", "samples worse"].iter().map(|h| h.to_string()).collect();
        let mut rows = Vec::new();
        let scored_verdict = if d.new_scored.0 < d.base_scored.0 { Verdict::Regression } else { Verdict::Within };
        rows.push(vec![
            "scored / samples".to_string(),
            format!("{} / {}", d.base_scored.0, d.base_scored.1),
            format!("{} / {}", d.new_scored.0, d.new_scored.1),
            format!("{:+}", d.new_scored.0 as i64 - d.base_scored.0 as i64),
            "0".into(),
            scored_verdict.as_str().into(),
            "".into(),
        ]);
        for m in &d.metrics {
            let delta = match (m.base, m.new) {
                (Some(b), Some(n)) => format!("{:+.3e}", n - b),
                _ => "–".into(),
            };
            rows.push(vec![
                m.metric.label(),
                num(m.base),
                num(m.new),
                delta,
                format!("{}", m.tol),
                m.verdict.as_str().into(),
                m.worse_samples.map(|(w, n)| format!("{w} / {n}")).unwrap_or_default(),
            ]);
        }
        s.push_str(&super::markdown::pipe_table(&header, &rows, 1));
        for n in &d.notes {
            s.push_str(&format!("\nnote: {n}\n"));
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direction_and_tolerance() {
        // F-score: higher is better.
        assert_eq!(verdict(true, Some(0.80), Some(0.799), 0.002), Verdict::Within);
        assert_eq!(verdict(true, Some(0.80), Some(0.797), 0.002), Verdict::Regression);
        assert_eq!(verdict(true, Some(0.80), Some(0.81), 0.002), Verdict::Better);
        // Chamfer: lower is better, so a drop is never a regression.
        assert_eq!(verdict(false, Some(1.0), Some(0.5), 0.05), Verdict::Better);
        assert_eq!(verdict(false, Some(1.0), Some(1.06), 0.05), Verdict::Regression);
        assert_eq!(verdict(false, Some(1.0), Some(1.0), 0.0), Verdict::Within);
        assert_eq!(verdict(false, Some(1.0), None, 0.05), Verdict::Regression);
        assert_eq!(verdict(false, None, Some(1.0), 0.05), Verdict::New);
        // E_h: lower is better; fps: higher is better.
        assert_eq!(verdict_of(Metric::EhMm, Some(7.67), Some(8.0), 0.1), Verdict::Regression);
        assert_eq!(verdict_of(Metric::EhMm, Some(7.67), Some(7.0), 0.1), Verdict::Better);
        assert_eq!(verdict_of(Metric::FpsModel, Some(0.30), Some(0.25), 0.01), Verdict::Regression);
        assert_eq!(verdict_of(Metric::FpsMesh, Some(0.30), Some(0.35), 0.01), Verdict::Better);
        // A count has no direction: a change either way is a mismatch.
        assert_eq!(verdict_of(Metric::OutputPoints, Some(16384.0), Some(16385.0), 0.0), Verdict::Changed);
        assert_eq!(verdict_of(Metric::MeshVertices, Some(900.0), Some(800.0), 0.0), Verdict::Changed);
        assert_eq!(verdict_of(Metric::MeshVertices, Some(900.0), Some(900.0), 0.0), Verdict::Within);
    }

    #[test]
    fn tolerance_keys() {
        let t = Tolerances::parse(&["fs5=0.002".into(), "cd=0.05".into(), "fs2.5=0.1".into(), "center_error_mm=1".into(), "*=1e-6".into()]).unwrap();
        assert_eq!(t.of(Metric::FS5), 0.002);
        assert_eq!(t.of(Metric::ChamferCm2), 0.05);
        assert_eq!(t.of(Metric::FScore { threshold_um: 2500 }), 0.1);
        assert_eq!(t.of(Metric::CenterErrorMm), 1.0);
        assert_eq!(t.of(Metric::FS10), 1e-6);
        assert!(Tolerances::parse(&["xx=1".into()]).is_err());
        assert!(Tolerances::parse(&["fs5=-1".into()]).is_err());
        assert!(Tolerances::parse(&["fs5".into()]).is_err());
        assert_eq!(resolve_alias("fscore_10mm").unwrap(), Metric::FS10);
        assert_eq!(resolve_alias("eh").unwrap(), Metric::EhMm);
        assert_eq!(resolve_alias("fps").unwrap(), Metric::FpsModel);
        assert_eq!(resolve_alias("fpsmesh").unwrap(), Metric::FpsMesh);
        assert_eq!(resolve_alias("gflops_2_per_mac").unwrap(), Metric::Gflops2PerMac);
    }
}
