//! The two non-network operations of the dense decoder, in plain Rust:
//! the exact 16-nearest-neighbour search of the local attention and the
//! pixel-aligned feature lookup (`grid_sample`, bilinear, `align_corners =
//! True`, zero padding) — model.md §2.6 (b) and §6.

use rayon::prelude::*;

/// The k nearest neighbours (self included) of every point among `pts`,
/// by exact squared Euclidean distance; row-major `(n, k)` indices, nearest
/// first, ties broken by the lower index.
///
/// Method: kiddo's exact kd-tree asked for k + 1 neighbours; when the
/// (k+1)-th is as far as the k-th (a tie across the cut, where the tree's
/// choice need not be the lower index) the row is ranked by brute force.
/// The result equals the brute-force ranking; the tree makes the second
/// stage's 4,874 points take ~10 ms instead of ~0.25 s of CPU.
///
/// Divergence from the reference: the official `query_knn` ranks an fp32
/// distance matrix built by the expansion formula with an unstable argsort;
/// only the neighbour *set* matters downstream (softmax and sum over the
/// neighbours are order-free), and the sets agree except at exact ties or
/// rounding-level near-ties (golden README §2.5).
pub fn knn(pts: &[[f32; 3]], k: usize) -> Vec<u32> {
    let n = pts.len();
    let k = k.min(n);
    let mut out = vec![0u32; n * k];
    if k == 0 {
        return out;
    }
    let tree = (k < n).then(|| kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(pts).ok()).flatten();
    let cmp = |x: &(f32, u32), y: &(f32, u32)| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1));
    out.par_chunks_mut(k).enumerate().for_each(|(i, row)| {
        if let Some(tree) = &tree {
            let want = std::num::NonZeroUsize::new(k + 1).expect("k + 1 > 0");
            let found = tree.query(&pts[i]).nearest_n::<kiddo::SquaredEuclidean<f32>>(want).execute();
            let mut d: Vec<(f32, u32)> = found.iter().map(|r| (r.distance, r.item)).collect();
            d.sort_unstable_by(cmp);
            if d.len() == k + 1 && d[k].0 > d[k - 1].0 {
                for (r, (_, j)) in row.iter_mut().zip(&d) {
                    *r = *j;
                }
                return;
            }
        }
        brute_force_row(pts, i, k, row, cmp);
    });
    out
}

/// Row `i` of [`knn`] by ranking every point.
fn brute_force_row(pts: &[[f32; 3]], i: usize, k: usize, row: &mut [u32], cmp: impl Fn(&(f32, u32), &(f32, u32)) -> std::cmp::Ordering) {
    let p = pts[i];
    let mut d: Vec<(f32, u32)> = pts
        .iter()
        .enumerate()
        .map(|(j, q)| {
            let (a, b, c) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
            (a * a + b * b + c * c, j as u32)
        })
        .collect();
    if k < pts.len() {
        d.select_nth_unstable_by(k - 1, &cmp);
    }
    let best = &mut d[..k];
    best.sort_unstable_by(&cmp);
    for (r, (_, j)) in row.iter_mut().zip(best.iter()) {
        *r = *j;
    }
}

/// Bilinear lookup of a channels-first feature map `(c, h, w)` at camera
/// points projected by the 3×4 intrinsics `k` into an `image`×`image`
/// crop; returns channels-first `(c, n)`.
///
/// As the official `points_projection_v2`: `(u, v) = (K·[X;1])_{xy} / z`,
/// grid = (u, v)/image·2 − 1, and `grid_sample(align_corners=True)` maps the
/// grid to map coordinates ((g + 1)/2)·(w − 1). Taps outside the map count
/// as zero.
pub fn pixel_features(map: &[f32], c: usize, h: usize, w: usize, k: &[[f32; 4]; 3], image: f32, pts: &[[f32; 3]]) -> Vec<f32> {
    let n = pts.len();
    let mut out = vec![0f32; c * n];
    for (j, x) in pts.iter().enumerate() {
        let proj = |r: usize| k[r][0] * x[0] + k[r][1] * x[1] + k[r][2] * x[2] + k[r][3];
        let z = proj(2);
        let (u, v) = (proj(0) / z, proj(1) / z);
        let gx = u / image * 2.0 - 1.0;
        let gy = v / image * 2.0 - 1.0;
        let ix = (gx + 1.0) / 2.0 * (w as f32 - 1.0);
        let iy = (gy + 1.0) / 2.0 * (h as f32 - 1.0);
        if !ix.is_finite() || !iy.is_finite() {
            continue;
        }
        let (x0, y0) = (ix.floor(), iy.floor());
        let (tx, ty) = (ix - x0, iy - y0);
        let taps = [
            (x0, y0, (1.0 - tx) * (1.0 - ty)),
            (x0 + 1.0, y0, tx * (1.0 - ty)),
            (x0, y0 + 1.0, (1.0 - tx) * ty),
            (x0 + 1.0, y0 + 1.0, tx * ty),
        ];
        for (xi, yi, wt) in taps {
            if xi < 0.0 || yi < 0.0 || xi > (w - 1) as f32 || yi > (h - 1) as f32 {
                continue;
            }
            let base = yi as usize * w + xi as usize;
            for ch in 0..c {
                out[ch * n + j] += wt * map[ch * h * w + base];
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knn_finds_self_first_and_the_true_neighbours() {
        let pts: Vec<[f32; 3]> = (0..10).map(|i| [i as f32 * i as f32, 0.0, 0.0]).collect();
        let idx = knn(&pts, 3);
        assert_eq!(&idx[0..3], &[0, 1, 2]);
        // Point 5 (x = 25): neighbours 16 (4), 36 (6) → distances 9, 11.
        assert_eq!(&idx[15..18], &[5, 4, 6]);
    }

    #[test]
    fn knn_equals_the_brute_force_ranking_with_and_without_ties() {
        let cmp = |x: &(f32, u32), y: &(f32, u32)| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1));
        let random: Vec<[f32; 3]> = (0..700u32)
            .map(|i| {
                let h = |s: u32| ((i.wrapping_mul(2_654_435_761).wrapping_add(s) >> 8) as f32) / 16_777_216.0;
                [h(1), h(7_777), h(99_991)]
            })
            .collect();
        // A 6×6×6 lattice: many points at equal distances (ties across the cut).
        let lattice: Vec<[f32; 3]> = (0..216).map(|i| [(i % 6) as f32, ((i / 6) % 6) as f32, (i / 36) as f32]).collect();
        for pts in [&random, &lattice] {
            let idx = knn(pts, 16);
            let mut row = vec![0u32; 16];
            for i in 0..pts.len() {
                brute_force_row(pts, i, 16, &mut row, cmp);
                assert_eq!(&idx[i * 16..][..16], &row[..], "row {i}");
            }
        }
    }

    #[test]
    fn pixel_features_interpolate_and_pad_with_zero() {
        // A 2-channel 2×2 map, crop of 2 pixels: pixel u maps to map x = u/2·1.
        let map = [1.0, 2.0, 3.0, 4.0, 10.0, 20.0, 30.0, 40.0];
        let k = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]];
        let pts = [[1.0, 1.0, 1.0], [0.0, 0.0, 1.0], [5.0, 0.0, 1.0]];
        let f = pixel_features(&map, 2, 2, 2, &k, 2.0, &pts);
        assert!((f[0] - 2.5).abs() < 1e-6, "{f:?}");
        assert!((f[1] - 1.0).abs() < 1e-6);
        assert_eq!(f[2], 0.0);
        assert!((f[3] - 25.0).abs() < 1e-5);
    }
}
