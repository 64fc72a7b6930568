//! The cheap stage: scores from distance summaries, and their reduction over
//! a split (mean and median over the samples that have a value; samples that
//! failed are counted, never averaged in).

use super::Metric;
use super::distances::DistanceSummary;

/// The F-score 2PR/(P+R+1e-6) at `threshold_um`, as the official scorer
/// computes it.
pub fn fscore(d: &DistanceSummary, threshold_um: u32) -> f64 {
    let p = d.pred_to_gt.fraction_below(threshold_um);
    let r = d.gt_to_pred.fraction_below(threshold_um);
    2.0 * p * r / (p + r + 1e-6)
}

/// The Chamfer distance in m²: the sum of the two directional means of squared distances.
pub fn chamfer_m2(d: &DistanceSummary) -> f64 {
    d.pred_to_gt.mean_sq_m2 + d.gt_to_pred.mean_sq_m2
}

/// The value of `metric` for one sample (`None` when it does not apply).
pub fn value(metric: Metric, d: &DistanceSummary, center_error_mm: Option<f64>) -> Option<f64> {
    match metric {
        Metric::FScore { threshold_um } => Some(fscore(d, threshold_um)),
        Metric::ChamferCm2 => Some(chamfer_m2(d) * 1e4),
        Metric::ChamferX1000M2 => Some(chamfer_m2(d) * 1e3),
        Metric::CenterErrorMm => center_error_mm,
        // Contact metrics come from the contact result (see `contact::value`),
        // E_h from the sweep, the runtime figures from `bench`.
        _ => None,
    }
}

/// Mean, median and count of the finite values.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Reduced {
    /// Arithmetic mean (NaN when there are no values; JSON writes NaN as
    /// `null`, which reads back as NaN).
    #[serde(deserialize_with = "nan_if_null")]
    pub mean: f64,
    /// Median (mean of the two middle values for an even count).
    #[serde(deserialize_with = "nan_if_null")]
    pub median: f64,
    /// Number of values reduced.
    pub count: usize,
}

/// Reads a number, or `null` (how serde_json writes NaN) as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Reduces values in the given order (the caller sorts samples by id, so the
/// sum is deterministic).
pub fn reduce(values: &[f64]) -> Reduced {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return Reduced { mean: f64::NAN, median: f64::NAN, count: 0 };
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) };
    Reduced { mean, median, count: n }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduced_reads_back_from_json_with_nan_as_null() {
        // summary.json writes a mean without values as null; `report` and
        // `compare` read the same struct back.
        for r in [Reduced { mean: 0.25, median: 0.5, count: 3 }, reduce(&[])] {
            let text = serde_json::to_string(&r).unwrap();
            let back: Reduced = serde_json::from_str(&text).unwrap();
            assert_eq!(back.count, r.count);
            assert!(back.mean == r.mean || (back.mean.is_nan() && r.mean.is_nan()), "{text}");
            assert!(back.median == r.median || (back.median.is_nan() && r.median.is_nan()), "{text}");
        }
        assert!(serde_json::to_string(&reduce(&[])).unwrap().contains("\"mean\":null"));
    }
    use crate::metrics::distances::DirectionSummary;

    #[test]
    fn perfect_and_empty_overlap() {
        let near = DirectionSummary::from_sq(&[0.0; 10], None);
        let far = DirectionSummary::from_sq(&[1.0; 10], None);
        let d = DistanceSummary { pred_to_gt: near.clone(), gt_to_pred: near };
        assert!((fscore(&d, 5000) - 2.0 / (2.0 + 1e-6)).abs() < 1e-15);
        let d = DistanceSummary { pred_to_gt: far.clone(), gt_to_pred: far };
        assert_eq!(fscore(&d, 5000), 0.0);
        assert_eq!(chamfer_m2(&d), 2.0);
    }

    #[test]
    fn reduction_skips_non_finite() {
        let r = reduce(&[1.0, f64::NAN, 3.0, 2.0, f64::INFINITY]);
        assert_eq!(r, Reduced { mean: 2.0, median: 2.0, count: 3 });
        assert_eq!(reduce(&[1.0, 4.0]).median, 2.5);
        assert_eq!(reduce(&[]).count, 0);
    }
}
