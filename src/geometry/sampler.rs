//! Seeded sampling: area-weighted points on a mesh surface (the GT side of the
//! protocol) and draws with replacement from a point cloud (the prediction
//! side).
//!
//! The surface rule is trimesh's `sample_surface`, which the official scorer
//! calls: a face is picked by `searchsorted(cumsum(areas), u · total)`, then
//! two uniforms (a, b) are drawn, replaced by (1 − a, 1 − b) when a + b > 1,
//! and the point is v0 + a·(v1 − v0) + b·(v2 − v0). The bits differ from
//! numpy's (hortbench has its own generator, see [`crate::rng`]); the
//! distribution is the same.

use super::mesh::TriMesh;
use crate::rng::Rng;

/// Version of the surface sampler; it is part of the GT cache key and of the
/// run manifest, and must change whenever the drawn points would.
pub const SURFACE_SAMPLER_VERSION: u32 = 1;

/// Area-weighted uniform points on the surface of `mesh`, cast to f32 as the
/// official scorer does. The mesh must be valid ([`TriMesh::validate`]).
pub fn sample_surface(mesh: &TriMesh, n: usize, rng: &mut Rng) -> Vec<[f32; 3]> {
    let areas = mesh.face_areas();
    let mut cumulative = Vec::with_capacity(areas.len());
    let mut acc = 0.0f64;
    for a in &areas {
        acc += a;
        cumulative.push(acc);
    }
    let total = acc;
    let search = GuideTable::new(&cumulative, total);
    // Face picks first, then the in-face coordinates: the two are independent,
    // so the order of the draws does not change the distribution.
    let picks: Vec<usize> = (0..n).map(|_| search.first_at_least(rng.uniform() * total)).collect();
    picks
        .into_iter()
        .map(|fi| {
            let [v0, v1, v2] = mesh.triangle(fi);
            let (a, b) = (rng.uniform(), rng.uniform());
            // (a, b) → (1 − a, 1 − b) when a + b > 1, without a branch (it
            // is taken half the time, at random): s = ±1, t = 0 or 1.
            let flip = (a + b > 1.0) as u8 as f64;
            let (s, t) = (1.0 - 2.0 * flip, flip);
            let (a, b) = (t + s * a, t + s * b);
            let p = |k: usize| v0[k] + a * (v1[k] - v0[k]) + b * (v2[k] - v0[k]);
            [p(0) as f32, p(1) as f32, p(2) as f32]
        })
        .collect()
}

/// `numpy.searchsorted(cumulative, r, side='left')`, the first index whose
/// cumulative area is ≥ r (clamped to the last face), in expected O(1): a
/// guide table holds the answer at evenly spaced values of r, and the search
/// walks forward from the entry below r. The answers are exactly those of a
/// binary search over the whole array.
struct GuideTable<'a> {
    cumulative: &'a [f64],
    /// Scale from r to a table slot.
    slots_per_area: f64,
    /// `edges[b]` = b · total / slots, the value whose answer is `first[b]`.
    edges: Vec<f64>,
    first: Vec<u32>,
}

impl<'a> GuideTable<'a> {
    fn new(cumulative: &'a [f64], total: f64) -> Self {
        let slots = cumulative.len().max(1);
        let edges: Vec<f64> = (0..=slots).map(|b| total * (b as f64 / slots as f64)).collect();
        let mut first = Vec::with_capacity(slots + 1);
        let mut i = 0;
        for &e in &edges {
            while i < cumulative.len() && cumulative[i] < e {
                i += 1;
            }
            first.push(i as u32);
        }
        GuideTable { cumulative, slots_per_area: if total > 0.0 { slots as f64 / total } else { 0.0 }, edges, first }
    }

    #[inline]
    fn first_at_least(&self, r: f64) -> usize {
        let last = self.cumulative.len() - 1;
        let mut b = ((r * self.slots_per_area) as usize).min(self.edges.len() - 1);
        // Rounding may put edge(b) above r: step back until it is not.
        while b > 0 && self.edges[b] > r {
            b -= 1;
        }
        // The answer is first[b] or a face or two after it. Two steps are
        // taken without branches: whether a step is due is a coin flip,
        // decided right after a cache miss, that a branch mispredicts
        // (measured: the picks of 30,000 samples took 0.68 ms with the plain
        // loop, 0.28 ms so). The loop is for faces smaller than a slot.
        let mut i = (self.first[b] as usize).min(last);
        i += (self.cumulative[i] < r) as usize;
        i = i.min(last);
        i += (self.cumulative[i] < r) as usize;
        i = i.min(last);
        while i < last && self.cumulative[i] < r {
            i += 1;
        }
        i
    }
}

/// `n` draws with replacement from `0..n_source`, returned as a multiplicity
/// per source index (`numpy.random.choice(n_source, n)` seen as counts).
///
/// The metrics only need each drawn point once with its multiplicity, which
/// gives exactly the same means and counts as the 30,000 duplicated points.
pub fn resample_counts(n_source: usize, n: usize, rng: &mut Rng) -> Vec<u32> {
    let mut counts = vec![0u32; n_source];
    for _ in 0..n {
        counts[rng.index(n_source)] += 1;
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_lie_on_faces_in_proportion_to_area() {
        // Two triangles in the z = 0 plane, areas 1/2 and 3/2.
        let mesh = TriMesh {
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [10.0, 0.0, 0.0], [13.0, 0.0, 0.0], [10.0, 1.0, 0.0]],
            faces: vec![[0, 1, 2], [3, 4, 5]],
        };
        let mut rng = Rng::new(1);
        let pts = sample_surface(&mesh, 40_000, &mut rng);
        let on_second = pts.iter().filter(|p| p[0] >= 10.0).count();
        let frac = on_second as f64 / pts.len() as f64;
        assert!((frac - 0.75).abs() < 0.01, "{frac}");
        for p in &pts {
            assert_eq!(p[2], 0.0);
            if p[0] < 10.0 {
                assert!(p[0] >= 0.0 && p[1] >= 0.0 && p[0] + p[1] <= 1.0 + 1e-6);
            } else {
                let (x, y) = (p[0] - 10.0, p[1]);
                assert!(x >= 0.0 && y >= 0.0 && x / 3.0 + y <= 1.0 + 1e-6);
            }
        }
        // Uniform inside a face: the mean of the first triangle's points is its centroid.
        let first: Vec<_> = pts.iter().filter(|p| p[0] < 10.0).collect();
        let mx = first.iter().map(|p| p[0] as f64).sum::<f64>() / first.len() as f64;
        let my = first.iter().map(|p| p[1] as f64).sum::<f64>() / first.len() as f64;
        assert!((mx - 1.0 / 3.0).abs() < 0.01 && (my - 1.0 / 3.0).abs() < 0.01);
    }

    #[test]
    fn guide_table_equals_binary_search() {
        let mut rng = Rng::new(11);
        for n in [1usize, 2, 3, 17, 1000, 5000] {
            let mut cum = Vec::new();
            let mut acc = 0.0;
            for i in 0..n {
                // Zero-area runs and a wide range of face sizes.
                acc += if i % 7 == 3 { 0.0 } else { rng.uniform().powi(4) };
                cum.push(acc);
            }
            let g = GuideTable::new(&cum, acc);
            let mut probes: Vec<f64> = (0..4000).map(|_| rng.uniform() * acc).collect();
            probes.extend(cum.iter().copied());
            probes.extend(cum.iter().map(|&c| f64::from_bits(c.to_bits().saturating_sub(1))));
            probes.extend([0.0, acc]);
            for r in probes {
                let want = cum.partition_point(|&c| c < r).min(n - 1);
                assert_eq!(g.first_at_least(r), want, "n {n}, r {r}");
            }
        }
    }

    #[test]
    fn zero_area_faces_are_never_picked() {
        let mesh = TriMesh {
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [5.0, 5.0, 5.0]],
            faces: vec![[3, 3, 3], [0, 1, 2], [3, 3, 3]],
        };
        let mut rng = Rng::new(2);
        assert!(sample_surface(&mesh, 5000, &mut rng).iter().all(|p| p[0] < 2.0));
    }

    #[test]
    fn resample_counts_sum_to_n() {
        let mut rng = Rng::new(3);
        let c = resample_counts(16_384, 30_000, &mut rng);
        assert_eq!(c.iter().map(|&x| x as usize).sum::<usize>(), 30_000);
        let unique = c.iter().filter(|&&x| x > 0).count() as f64;
        // Expected unique draws: N (1 - exp(-n/N)) ≈ 13,774.
        assert!((unique - 13_774.0).abs() < 200.0, "{unique}");
    }
}
