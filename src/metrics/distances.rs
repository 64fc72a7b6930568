//! The expensive stage: nearest-neighbour distances in both directions
//! between the placed, resampled prediction and the GT surface samples,
//! summarised so that every score can be recomputed without new queries.
//!
//! A [`DirectionSummary`] keeps the number of points, the mean squared
//! distance (m², summed in f64 in point order) and a histogram of the
//! unsquared distances in bins of [`BIN_UM`] µm up to [`MAX_UM`] µm (plus an
//! overflow count). Bin k holds the distances d with e_k ≤ d < e_{k+1},
//! e_k = k·BIN_UM/1e6 m (the correctly rounded f64), so the count of
//! d < τ for any τ on a bin edge is exact, with the protocol's strict `<`.

use crate::geometry::nearest::CloudIndex;
use serde::{Deserialize, Serialize};

/// Histogram bin width (µm).
pub const BIN_UM: u32 = 50;
/// Histogram range (µm); larger distances go to the overflow count.
pub const MAX_UM: u32 = 100_000;
const N_BINS: usize = (MAX_UM / BIN_UM) as usize;

/// The lower edge of bin k, in metres.
fn edge(k: usize) -> f64 {
    (k as u64 * BIN_UM as u64) as f64 / 1e6
}

/// The bin edges e_0..=e_{N_BINS}, computed once.
fn edges() -> &'static [f64] {
    static EDGES: std::sync::OnceLock<Vec<f64>> = std::sync::OnceLock::new();
    EDGES.get_or_init(|| (0..=N_BINS).map(edge).collect())
}

/// The bin of distance `d` (m), exact with respect to [`edge`]: the first
/// guess from a division is corrected against the exact edges `e`
/// ([`edges`], fetched once per loop by the caller: 0.25 → 0.21 ms for the
/// two summaries of a sample).
#[inline]
fn bin_of(e: &[f64], d: f64) -> usize {
    let mut k = ((d * (1e6 / BIN_UM as f64)).max(0.0) as usize).min(N_BINS);
    while k > 0 && d < e[k] {
        k -= 1;
    }
    while k < N_BINS && d >= e[k + 1] {
        k += 1;
    }
    k
}

/// Summary of the distances from one point set to the other.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DirectionSummary {
    /// Number of points (with multiplicity).
    pub n: u64,
    /// Mean of the squared distances (m²).
    pub mean_sq_m2: f64,
    /// Counts per bin, trailing empty bins dropped.
    pub hist: Vec<u32>,
    /// Number of distances ≥ MAX_UM.
    pub overflow: u32,
}

impl DirectionSummary {
    /// Summarises squared distances `d2` with multiplicities `weights`
    /// (`None`: every point once).
    pub fn from_sq(d2: &[f64], weights: Option<&[u32]>) -> Self {
        let mut hist = vec![0u32; N_BINS];
        let mut overflow = 0u32;
        let mut sum = 0.0f64;
        let mut n = 0u64;
        let e = edges();
        for (i, &d) in d2.iter().enumerate() {
            let w = weights.map_or(1, |w| w[i]);
            if w == 0 {
                continue;
            }
            sum += d * w as f64;
            n += w as u64;
            let k = bin_of(e, d.sqrt());
            if k >= N_BINS {
                overflow += w;
            } else {
                hist[k] += w;
            }
        }
        while hist.last() == Some(&0) {
            hist.pop();
        }
        DirectionSummary { n, mean_sq_m2: if n > 0 { sum / n as f64 } else { f64::NAN }, hist, overflow }
    }

    /// The number of distances strictly below `threshold_um` (a multiple of BIN_UM).
    pub fn count_below(&self, threshold_um: u32) -> u64 {
        debug_assert_eq!(threshold_um % BIN_UM, 0);
        let k = (threshold_um / BIN_UM) as usize;
        self.hist.iter().take(k).map(|&c| c as u64).sum()
    }

    /// The fraction of distances strictly below `threshold_um`.
    pub fn fraction_below(&self, threshold_um: u32) -> f64 {
        self.count_below(threshold_um) as f64 / self.n as f64
    }
}

/// Both directions of one prediction against one GT sample set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DistanceSummary {
    /// Predicted points → nearest GT point (precision side; pytorch3d's d10).
    pub pred_to_gt: DirectionSummary,
    /// GT points → nearest predicted point (recall side; d20).
    pub gt_to_pred: DirectionSummary,
}

/// Runs both nearest-neighbour directions. `pred` holds each distinct drawn
/// prediction point once, with its multiplicity in `pred_weights`; `gt` is the
/// indexed GT sample set.
pub fn compute(gt: &CloudIndex, pred: Vec<[f32; 3]>, pred_weights: &[u32]) -> DistanceSummary {
    let pred_index = CloudIndex::build(pred);
    let d_pred = gt.nearest_sq(pred_index.points());
    let d_gt = pred_index.nearest_sq(gt.points());
    DistanceSummary {
        pred_to_gt: DirectionSummary::from_sq(&d_pred, Some(pred_weights)),
        gt_to_pred: DirectionSummary::from_sq(&d_gt, None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_respect_strict_thresholds() {
        // A distance exactly at 5 mm is not below 5 mm; the next float down is.
        let at = 0.005f64;
        let below = f64::from_bits(at.to_bits() - 1);
        let s = DirectionSummary::from_sq(&[at * at, below * below, 0.0], None);
        // sqrt(at²) may round; recompute what the summary saw.
        let want_at = ((at * at).sqrt() < 0.005) as u64;
        let want_below = ((below * below).sqrt() < 0.005) as u64;
        assert_eq!(s.count_below(5000), 1 + want_at + want_below);
        assert_eq!(edge(100), 0.005);
        assert_eq!(edge(200), 0.01);
        for k in [0usize, 1, 99, 100, 101, 1999] {
            assert_eq!(bin_of(edges(), edge(k)), k);
            if k > 0 {
                assert_eq!(bin_of(edges(), f64::from_bits(edge(k).to_bits() - 1)), k - 1);
            }
        }
        assert_eq!(bin_of(edges(), 1.0), N_BINS);
    }

    #[test]
    fn weights_count_as_repeats() {
        let a = DirectionSummary::from_sq(&[1e-6, 4e-6], Some(&[3, 1]));
        let b = DirectionSummary::from_sq(&[1e-6, 1e-6, 1e-6, 4e-6], None);
        assert_eq!(a, b);
        assert_eq!(a.n, 4);
    }
}
