//! Exact nearest-neighbour distances between point clouds.
//!
//! Two exact structures answer each query together:
//!
//! 1. a uniform grid over the indexed points (cell width h ≈ the mean point
//!    spacing in the bounding box). A query scans the 3×3×3 cells around its
//!    own; if the nearest point found there is closer than the distance from
//!    the query to the outside of that block, no point outside can be nearer,
//!    so the answer is exact. For a reasonable prediction this settles almost
//!    every query at the cost of a few dozen distance evaluations;
//! 2. otherwise (far outliers, badly placed predictions) kiddo's exact
//!    kd-tree answers it. The tree is built on first use.
//!
//! The search runs in f32, like the official float32 pipeline; the squared
//! distance to the neighbour found is then re-evaluated in f64 from the f32
//! coordinates, so sums over 30,000 points do not accumulate f32 rounding.
//! (Between two f32-equidistant candidates the choice is deterministic for
//! the same input; their f64 distances can differ in the last bits.)

use kiddo::{Eytzinger, FlatVec, KdTree, SquaredEuclidean};
use std::sync::OnceLock;

/// kiddo's kd-tree with flat leaves of 16 points (the fastest layout measured
/// here for 30,000-point clouds).
type Tree = KdTree<f32, u32, Eytzinger, FlatVec<f32, u32, 3, 16>, 3, 16>;

/// Rings of cells searched around a query's cell before the kd-tree answers.
const MAX_RINGS: usize = 3;

/// The uniform grid: point coordinates (structure of arrays) sorted by cell,
/// x fastest, so that every row of cells is one contiguous range.
struct Grid {
    lo: [f32; 3],
    h: f32,
    inv_h: f32,
    dims: [usize; 3],
    starts: Vec<u32>,
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
    items: Vec<u32>,
}

impl Grid {
    fn build(points: &[[f32; 3]]) -> Grid {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let ext: Vec<f64> = (0..3).map(|k| (hi[k] - lo[k]) as f64).collect();
        let max_ext = ext.iter().cloned().fold(0.0, f64::max);
        // Cells of about one point each over the bounding box (surface
        // samples fill few of them, with several points each); at most 512
        // cells per axis.
        let volume: f64 = ext.iter().map(|e| e.max(max_ext / 512.0)).product();
        let h = (volume / points.len() as f64).cbrt().max(max_ext / 512.0).max(1e-9);
        Grid::build_with_cell(points, lo, ext, h)
    }

    /// The grid with cell width `h` (at least 1/512 of the largest extent).
    fn build_with_cell(points: &[[f32; 3]], lo: [f32; 3], ext: Vec<f64>, h: f64) -> Grid {
        let max_ext = ext.iter().cloned().fold(0.0, f64::max);
        let h = h.max(max_ext / 512.0).max(1e-9) as f32;
        let inv_h = 1.0 / h;
        let dims = [0, 1, 2].map(|k| ((ext[k] / h as f64).floor() as usize + 1).min(513));
        let n_cells = dims[0] * dims[1] * dims[2];
        let cell_of = |p: &[f32; 3]| {
            let c = |k: usize| (((p[k] - lo[k]) * inv_h) as usize).min(dims[k] - 1);
            c(0) + dims[0] * (c(1) + dims[1] * c(2))
        };
        let cells: Vec<u32> = points.iter().map(|p| cell_of(p) as u32).collect();
        let mut starts = vec![0u32; n_cells + 1];
        for &c in &cells {
            starts[c as usize + 1] += 1;
        }
        for i in 0..n_cells {
            starts[i + 1] += starts[i];
        }
        let mut fill = starts.clone();
        let n = points.len();
        let (mut xs, mut ys, mut zs, mut items) = (vec![0f32; n], vec![0f32; n], vec![0f32; n], vec![0u32; n]);
        for (i, (&c, p)) in cells.iter().zip(points).enumerate() {
            let slot = fill[c as usize] as usize;
            fill[c as usize] += 1;
            xs[slot] = p[0];
            ys[slot] = p[1];
            zs[slot] = p[2];
            items[slot] = i as u32;
        }
        Grid { lo, h, inv_h, dims, starts, xs, ys, zs, items }
    }

    /// The nearest point of slots a..b to `q`, if closer than `best`.
    #[inline]
    fn scan(&self, a: usize, b: usize, q: &[f32; 3], best: &mut f32, best_slot: &mut usize) {
        const L: usize = 8;
        let (xs, ys, zs) = (&self.xs[a..b], &self.ys[a..b], &self.zs[a..b]);
        let n = xs.len();
        // Eight independent lanes of (minimum, slot), so the loop vectorises.
        let mut m = [f32::INFINITY; L];
        let mut at = [0u32; L];
        let full = n / L * L;
        let (cx, cy, cz) = (xs[..full].chunks_exact(L), ys[..full].chunks_exact(L), zs[..full].chunks_exact(L));
        for (ci, ((x, y), z)) in cx.zip(cy).zip(cz).enumerate() {
            for l in 0..L {
                let (dx, dy, dz) = (x[l] - q[0], y[l] - q[1], z[l] - q[2]);
                let v = dx * dx + dy * dy + dz * dz;
                let better = v < m[l];
                m[l] = if better { v } else { m[l] };
                at[l] = if better { (ci * L + l) as u32 } else { at[l] };
            }
        }
        for i in full..n {
            let (dx, dy, dz) = (xs[i] - q[0], ys[i] - q[1], zs[i] - q[2]);
            let v = dx * dx + dy * dy + dz * dz;
            let l = i % L;
            if v < m[l] {
                m[l] = v;
                at[l] = i as u32;
            }
        }
        for l in 0..L {
            // Ties between lanes go to the lowest slot, for a deterministic choice.
            if m[l] < *best || (m[l] == *best && m[l].is_finite() && a + (at[l] as usize) < *best_slot) {
                *best = m[l];
                *best_slot = a + at[l] as usize;
            }
        }
    }

    /// The cell coordinates of `q`, clamped into the grid.
    #[inline]
    fn cell(&self, q: &[f32; 3]) -> [usize; 3] {
        let mut c = [0usize; 3];
        for k in 0..3 {
            let t = (q[k] - self.lo[k]) * self.inv_h;
            c[k] = if t <= 0.0 { 0 } else { (t as usize).min(self.dims[k] - 1) };
        }
        c
    }

    /// The block of cells within `r` rings of cell `c` (inclusive bounds).
    #[inline]
    fn block(&self, c: [usize; 3], r: usize) -> ([usize; 3], [usize; 3]) {
        let lo_c = [0, 1, 2].map(|k| c[k].saturating_sub(r));
        let hi_c = [0, 1, 2].map(|k| (c[k] + r).min(self.dims[k] - 1));
        (lo_c, hi_c)
    }

    /// The distance from `q` to the nearest face of the block that has cells
    /// beyond it (faces on the grid boundary have no points beyond), less a
    /// margin for f32 rounding of cell assignment and face positions.
    #[inline]
    fn guard(&self, q: &[f32; 3], lo_c: [usize; 3], hi_c: [usize; 3]) -> f32 {
        let mut guard = f32::INFINITY;
        for k in 0..3 {
            if lo_c[k] > 0 {
                guard = guard.min(q[k] - (self.lo[k] + lo_c[k] as f32 * self.h));
            }
            if hi_c[k] < self.dims[k] - 1 {
                guard = guard.min(self.lo[k] + (hi_c[k] + 1) as f32 * self.h - q[k]);
            }
        }
        guard - self.h * 1e-3
    }

    /// The nearest point within the (2R+1)³ block of cells around `q`'s cell
    /// for R = 1..=MAX_RINGS, as soon as it is provably the nearest of all
    /// points (closer than the block's nearest inner face): (squared f32 distance, item).
    #[inline]
    fn query(&self, q: &[f32; 3]) -> Option<(f32, u32)> {
        let c = self.cell(q);
        for r in 1..=MAX_RINGS {
            let (lo_c, hi_c) = self.block(c, r);
            let guard = self.guard(q, lo_c, hi_c);
            if guard <= 0.0 {
                continue;
            }
            let mut best = f32::INFINITY;
            let mut best_slot = usize::MAX;
            for z in lo_c[2]..=hi_c[2] {
                for y in lo_c[1]..=hi_c[1] {
                    let row = self.dims[0] * (y + self.dims[1] * z);
                    let (a, b) = (self.starts[row + lo_c[0]] as usize, self.starts[row + hi_c[0] + 1] as usize);
                    if a < b {
                        self.scan(a, b, q, &mut best, &mut best_slot);
                    }
                }
            }
            if best_slot != usize::MAX && best < guard * guard {
                return Some((best, self.items[best_slot]));
            }
        }
        None
    }
}

/// A point cloud indexed for exact nearest-neighbour queries.
pub struct CloudIndex {
    points: Vec<[f32; 3]>,
    grid: Grid,
    tree: OnceLock<Tree>,
}

impl CloudIndex {
    /// Indexes `points`, which must be non-empty and finite (the pipeline
    /// checks both before it gets here).
    pub fn build(points: Vec<[f32; 3]>) -> Self {
        assert!(!points.is_empty(), "CloudIndex needs at least one point");
        let grid = Grid::build(&points);
        CloudIndex { points, grid, tree: OnceLock::new() }
    }

    /// The indexed points, in the order given.
    pub fn points(&self) -> &[[f32; 3]] {
        &self.points
    }

    fn tree(&self) -> &Tree {
        self.tree.get_or_init(|| Tree::new_from_slice(&self.points).expect("u32 items hold any cloud under 2^32 points"))
    }

    /// The index of the nearest indexed point to `q`.
    pub fn nearest(&self, q: &[f32; 3]) -> usize {
        match self.grid.query(q) {
            Some((_, item)) => item as usize,
            None => self.tree().query(q).nearest_one::<SquaredEuclidean<f32>>().execute().item as usize,
        }
    }

    /// A grid with wider cells when the queries lie at some distance from
    /// the points: if the median nearest-neighbour distance m of 64 probe
    /// queries is between h/2 and 2h (h the cell width), cells of width 2m
    /// settle most queries within one ring. Farther queries are left to the
    /// kd-tree, nearer ones to the default grid.
    fn grid_for(&self, queries: &[[f32; 3]]) -> Option<Grid> {
        if queries.is_empty() {
            return None;
        }
        let step = (queries.len() / 64).max(1);
        let mut d: Vec<f32> = queries.iter().step_by(step).map(|q| self.grid.query(q).map_or(f32::INFINITY, |(b, _)| b.sqrt())).collect();
        d.sort_by(f32::total_cmp);
        let m = d[d.len() / 2];
        let h = self.grid.h;
        if !(m > 0.5 * h && m <= 2.0 * h) {
            return None;
        }
        let ext: Vec<f64> = (0..3).map(|k| self.grid.dims[k] as f64 * h as f64).collect();
        Some(Grid::build_with_cell(&self.points, self.grid.lo, ext, 2.0 * m as f64))
    }

    /// For every query, the squared distance (m², f64) to its nearest indexed point.
    ///
    /// Queries are grouped by grid cell; the candidate points of each cell's
    /// 3×3×3 block are gathered once into a small contiguous buffer that all
    /// queries of the cell scan, and a query whose answer is not provably
    /// exact there goes through [`CloudIndex::nearest`].
    pub fn nearest_sq(&self, queries: &[[f32; 3]]) -> Vec<f64> {
        let tuned = self.grid_for(queries);
        let g = tuned.as_ref().unwrap_or(&self.grid);
        let n_cells = g.starts.len() - 1;
        let cell_ids: Vec<u32> = queries
            .iter()
            .map(|q| {
                let c = g.cell(q);
                (c[0] + g.dims[0] * (c[1] + g.dims[1] * c[2])) as u32
            })
            .collect();
        // Counting sort of the queries by cell.
        let mut qstart = vec![0u32; n_cells + 1];
        for &c in &cell_ids {
            qstart[c as usize + 1] += 1;
        }
        for i in 0..n_cells {
            qstart[i + 1] += qstart[i];
        }
        let mut fill = qstart.clone();
        let mut order = vec![0u32; queries.len()];
        for (i, &c) in cell_ids.iter().enumerate() {
            order[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        let mut out = vec![0f64; queries.len()];
        let (mut bx, mut by, mut bz, mut bslot) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut pending: Vec<u32> = Vec::new();
        let mut i = 0;
        while i < order.len() {
            let cell = cell_ids[order[i] as usize] as usize;
            let end = qstart[cell + 1] as usize;
            let c = [cell % g.dims[0], (cell / g.dims[0]) % g.dims[1], cell / (g.dims[0] * g.dims[1])];
            // The 3×3×3 block's points, gathered once for the cell's queries.
            let (lo_c, hi_c) = g.block(c, 1);
            bx.clear();
            by.clear();
            bz.clear();
            bslot.clear();
            for z in lo_c[2]..=hi_c[2] {
                for y in lo_c[1]..=hi_c[1] {
                    let row = g.dims[0] * (y + g.dims[1] * z);
                    let (a, b) = (g.starts[row + lo_c[0]] as usize, g.starts[row + hi_c[0] + 1] as usize);
                    bx.extend_from_slice(&g.xs[a..b]);
                    by.extend_from_slice(&g.ys[a..b]);
                    bz.extend_from_slice(&g.zs[a..b]);
                    bslot.extend(a as u32..b as u32);
                }
            }
            pending.clear();
            for &qi in &order[i..end] {
                let q = &queries[qi as usize];
                let guard = g.guard(q, lo_c, hi_c);
                let (best, at) = scan_min(&bx, &by, &bz, q);
                if at != usize::MAX && guard > 0.0 && best < guard * guard {
                    out[qi as usize] = sq_dist_f64(q, &self.points[g.items[bslot[at] as usize] as usize]);
                } else {
                    pending.push(qi);
                }
            }
            // Farther rings would cost more rows than the kd-tree does.
            for &qi in &pending {
                let q = &queries[qi as usize];
                let nn = self.tree().query(q).nearest_one::<SquaredEuclidean<f32>>().execute();
                out[qi as usize] = sq_dist_f64(q, &self.points[nn.item as usize]);
            }
            i = end;
        }
        out
    }

    /// The same distances from kiddo's kd-tree alone (no grid): the
    /// reference the combined search is tested against.
    pub fn nearest_sq_tree_only(&self, queries: &[[f32; 3]]) -> Vec<f64> {
        queries
            .iter()
            .map(|q| {
                let nn = self.tree().query(q).nearest_one::<SquaredEuclidean<f32>>().execute();
                sq_dist_f64(q, &self.points[nn.item as usize])
            })
            .collect()
    }
}

/// The smallest squared f32 distance from `q` to the points (xs, ys, zs) and
/// its position (`usize::MAX` when there are none); ties go to the first.
#[inline]
fn scan_min(xs: &[f32], ys: &[f32], zs: &[f32], q: &[f32; 3]) -> (f32, usize) {
    const L: usize = 8;
    let n = xs.len().min(ys.len()).min(zs.len());
    // Eight independent lanes of (minimum, position), so the loop vectorises.
    let mut m = [f32::INFINITY; L];
    let mut at = [u32::MAX; L];
    let full = n / L * L;
    let mut base = 0;
    while base < full {
        let (x, y, z) = (&xs[base..base + L], &ys[base..base + L], &zs[base..base + L]);
        for l in 0..L {
            let (dx, dy, dz) = (x[l] - q[0], y[l] - q[1], z[l] - q[2]);
            let v = dx * dx + dy * dy + dz * dz;
            let better = v < m[l];
            m[l] = if better { v } else { m[l] };
            at[l] = if better { (base + l) as u32 } else { at[l] };
        }
        base += L;
    }
    let mut best = f32::INFINITY;
    let mut best_at = usize::MAX;
    for i in full..n {
        let (dx, dy, dz) = (xs[i] - q[0], ys[i] - q[1], zs[i] - q[2]);
        let v = dx * dx + dy * dy + dz * dz;
        if v < best {
            best = v;
            best_at = i;
        }
    }
    for l in 0..L {
        if at[l] != u32::MAX && (m[l] < best || (m[l] == best && (at[l] as usize) < best_at)) {
            best = m[l];
            best_at = at[l] as usize;
        }
    }
    (best, best_at)
}

/// ‖a − b‖² in f64.
pub fn sq_dist_f64(a: &[f32; 3], b: &[f32; 3]) -> f64 {
    let dx = a[0] as f64 - b[0] as f64;
    let dy = a[1] as f64 - b[1] as f64;
    let dz = a[2] as f64 - b[2] as f64;
    dx * dx + dy * dy + dz * dz
}

/// The same distances by exhaustive search: the reference the kd-tree is
/// tested against.
pub fn brute_force_nearest_sq(points: &[[f32; 3]], queries: &[[f32; 3]]) -> Vec<f64> {
    queries
        .iter()
        .map(|q| points.iter().map(|p| sq_dist_f64(q, p)).fold(f64::INFINITY, f64::min))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn cloud(rng: &mut Rng, n: usize, spread: f64) -> Vec<[f32; 3]> {
        (0..n)
            .map(|_| [(rng.normal() * spread) as f32, (rng.normal() * spread) as f32, (0.5 + rng.normal() * spread) as f32])
            .collect()
    }

    fn surface(rng: &mut Rng, n: usize, noise: f64) -> Vec<[f32; 3]> {
        // A torus-like surface, with noise and 3% far outliers.
        (0..n)
            .map(|i| {
                if i % 33 == 0 {
                    return [(rng.uniform() * 0.3 - 0.15) as f32, (rng.uniform() * 0.3 - 0.15) as f32, (0.5 + rng.uniform() * 0.2) as f32];
                }
                let (u, v) = (rng.uniform() * std::f64::consts::TAU, rng.uniform() * std::f64::consts::TAU);
                let rho = 0.04 + 0.012 * v.cos();
                [(rho * u.cos() + noise * rng.normal()) as f32, (rho * u.sin() + noise * rng.normal()) as f32, (0.5 + 0.012 * v.sin() + noise * rng.normal()) as f32]
            })
            .collect()
    }

    fn assert_close(got: &[f64], want: &[f64]) {
        for i in 0..want.len() {
            // An f32 tie may pick another point; allow f32 rounding only.
            assert!((got[i] - want[i]).abs() <= 1e-6 * want[i].max(1e-12), "{i}: {} vs {}", got[i], want[i]);
        }
    }

    #[test]
    fn grid_and_tree_match_brute_force() {
        let mut rng = Rng::new(5);
        for (a, b) in [
            (cloud(&mut rng, 3000, 0.05), cloud(&mut rng, 2000, 0.04)),
            (surface(&mut rng, 4000, 0.0), surface(&mut rng, 3000, 0.003)),
            (surface(&mut rng, 3000, 0.003), cloud(&mut rng, 500, 0.2)),
        ] {
            let ib = CloudIndex::build(b.clone());
            let want = brute_force_nearest_sq(&b, &a);
            assert_close(&ib.nearest_sq(&a), &want);
            assert_close(&ib.nearest_sq_tree_only(&a), &want);
        }
    }

    #[test]
    fn degenerate_clouds() {
        // All points equal; all points on a line; a plane.
        let p = vec![[0.1f32, 0.2, 0.3]; 100];
        let idx = CloudIndex::build(p);
        let d = idx.nearest_sq(&[[0.1, 0.2, 0.3], [0.1, 0.2, 1.3]]);
        assert_eq!(d[0], 0.0);
        assert!((d[1] - 1.0).abs() < 1e-6);
        let line: Vec<[f32; 3]> = (0..1000).map(|i| [i as f32 * 1e-3, 0.0, 0.5]).collect();
        let plane: Vec<[f32; 3]> = (0..2500).map(|i| [(i % 50) as f32 * 1e-3, (i / 50) as f32 * 1e-3, 0.5]).collect();
        let mut rng = Rng::new(9);
        let q = cloud(&mut rng, 500, 0.03);
        for pts in [line, plane] {
            let idx = CloudIndex::build(pts.clone());
            assert_close(&idx.nearest_sq(&q), &brute_force_nearest_sq(&pts, &q));
        }
    }
}
