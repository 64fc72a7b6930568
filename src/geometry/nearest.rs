//! Exact nearest-neighbour distances between point clouds.
//!
//! The queries of one batch are answered by two exact structures:
//!
//! 1. a uniform grid over the indexed points. Queries are grouped by grid
//!    cell; the points of each cell's 3×3×3 block of cells are gathered once
//!    into a contiguous buffer that every query of the cell scans. If the
//!    nearest point found is closer than the distance from the query to the
//!    outside of the block, no point outside can be nearer: the answer is
//!    exact. The cell width is the mean point spacing of the bounding box,
//!    widened to 2.5 times the typical query distance when a probe of the
//!    batch finds the queries up to four cells away from the points
//!    (predictions scattered around a GT surface);
//! 2. a query that its block does not settle keeps the nearest point found
//!    there as an upper bound and scans, on its own, only the rows of cells
//!    that lie closer than that bound ([`Grid::nearest_within`]: z layers and
//!    y rows outwards from its cell, each row cut to the x range the bound
//!    allows). A query whose block is empty (outliers, badly placed
//!    predictions) tries the blocks of two and three rings the same way,
//!    and what is left goes to kiddo's exact kd-tree, built on first use.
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

/// Most cells per axis.
const MAX_CELLS_PER_AXIS: usize = 512;
/// Widened cells are this many times the probed median distance m, and a
/// batch is widened while m is at most `WIDEN_UP_TO` default cells. Measured
/// on the object-metric benchmark's cloud (30,000 surface samples, queries
/// with 3 mm and 1 cm noise; 2026-12-15): factor 2.5 beat 1.5, 2 and 3
/// (2.7 vs 3.0 ms for the 3 mm direction), and widening up to 4 cells
/// instead of 2 halved the 1 cm case (23 → 12 ms) and changed nothing else.
const WIDEN_FACTOR: f64 = 2.5;
const WIDEN_UP_TO: f32 = 4.0;
/// Queries probed to choose the cell width of a batch.
const PROBES: usize = 256;

/// `order` lists 0..keys.len() sorted (stably) by key; the items of key k are
/// `order[starts[k]..starts[k + 1]]` (a counting sort).
fn bucket_order(keys: &[u32], n_keys: usize) -> (Vec<u32>, Vec<u32>) {
    let mut starts = vec![0u32; n_keys + 1];
    for &k in keys {
        starts[k as usize + 1] += 1;
    }
    for i in 0..n_keys {
        starts[i + 1] += starts[i];
    }
    // Scatter with starts[k] as the cursor of key k: afterwards starts[k]
    // is the old starts[k + 1], so one shift restores the table (no copy of
    // it, which has one entry per grid cell).
    let mut order = vec![0u32; keys.len()];
    for (i, &k) in keys.iter().enumerate() {
        order[starts[k as usize] as usize] = i as u32;
        starts[k as usize] += 1;
    }
    starts.copy_within(0..n_keys, 1);
    starts[0] = 0;
    (starts, order)
}

/// The uniform grid: point coordinates (structure of arrays) sorted by cell,
/// x fastest, so that every row of cells is one contiguous range.
struct Grid {
    lo: [f32; 3],
    h: f32,
    inv_h: f32,
    /// Slack subtracted from every guard distance: f32 rounding of cell
    /// assignment and face positions is a few ulps of the coordinates.
    margin: f32,
    dims: [usize; 3],
    starts: Vec<u32>,
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
    items: Vec<u32>,
}

/// The coordinates of the points of a block of cells, gathered
/// contiguously (the search needs only the coordinates of the answer).
#[derive(Default)]
struct Candidates {
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
}

/// The state of one query's search beyond its block: the least squared
/// distance so far and its slot in the grid's arrays.
struct Search {
    best: f32,
    slot: usize,
}

impl Grid {
    /// The grid with cells of about one point each over the bounding box
    /// (surface samples fill few cells, with several points each).
    fn with_spacing_cells(points: &[[f32; 3]]) -> Grid {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let ext: [f64; 3] = [0, 1, 2].map(|k| (hi[k] - lo[k]) as f64);
        let floor = ext.iter().cloned().fold(0.0, f64::max) / MAX_CELLS_PER_AXIS as f64;
        let volume: f64 = ext.iter().map(|e| e.max(floor)).product();
        Grid::new(points, lo, ext, (volume / points.len() as f64).cbrt())
    }

    /// The grid over the box `lo + [0, ext]` with cell width `h` (at least
    /// 1/512 of the largest extent).
    fn new(points: &[[f32; 3]], lo: [f32; 3], ext: [f64; 3], h: f64) -> Grid {
        let max_ext = ext.iter().cloned().fold(0.0, f64::max);
        let h = h.max(max_ext / MAX_CELLS_PER_AXIS as f64).max(1e-9) as f32;
        let dims = [0, 1, 2].map(|k| ((ext[k] / h as f64).floor() as usize + 1).min(MAX_CELLS_PER_AXIS + 1));
        let scale = (0..3).map(|k| (lo[k].abs() as f64 + ext[k]) as f32).fold(0.0f32, f32::max);
        let margin = h * 1e-3 + scale * 8.0 * f32::EPSILON;
        let mut g = Grid { lo, h, inv_h: 1.0 / h, margin, dims, starts: Vec::new(), xs: Vec::new(), ys: Vec::new(), zs: Vec::new(), items: Vec::new() };
        let keys: Vec<u32> = points.iter().map(|p| g.cell_index(g.cell(p)) as u32).collect();
        let (starts, order) = bucket_order(&keys, dims[0] * dims[1] * dims[2]);
        g.starts = starts;
        // One pass over the (random-order) points fills all three arrays.
        let (mut xs, mut ys, mut zs) = (Vec::with_capacity(order.len()), Vec::with_capacity(order.len()), Vec::with_capacity(order.len()));
        for &i in &order {
            let p = points[i as usize];
            xs.push(p[0]);
            ys.push(p[1]);
            zs.push(p[2]);
        }
        (g.xs, g.ys, g.zs) = (xs, ys, zs);
        g.items = order;
        g
    }

    /// The cell coordinates of `q`, clamped into the grid.
    #[inline]
    fn cell(&self, q: &[f32; 3]) -> [usize; 3] {
        [self.axis_cell(q[0], 0), self.axis_cell(q[1], 1), self.axis_cell(q[2], 2)]
    }

    /// The cell index of coordinate `v` along axis `k`, clamped into the grid.
    #[inline]
    fn axis_cell(&self, v: f32, k: usize) -> usize {
        let t = ((v - self.lo[k]) * self.inv_h).max(0.0).min((self.dims[k] - 1) as f32);
        // SAFETY: t is finite (coordinates are, and inv_h is) and clamped
        // into 0..dims, so the truncation is in range (and cheaper than the
        // saturating `as`, which this hot path felt).
        unsafe { t.to_int_unchecked::<u32>() as usize }
    }

    fn cell_index(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// The block of cells within `r` rings of cell `c` (inclusive bounds).
    fn block(&self, c: [usize; 3], r: usize) -> ([usize; 3], [usize; 3]) {
        ([0, 1, 2].map(|k| c[k].saturating_sub(r)), [0, 1, 2].map(|k| (c[k] + r).min(self.dims[k] - 1)))
    }

    /// The distance from `q` to the nearest face of the block that has cells
    /// beyond it (faces on the grid boundary have no points beyond), less a
    /// margin for f32 rounding (the grid's `margin`).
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
        guard - self.margin
    }

    /// Gathers the points of a block into `out` (cleared first).
    fn gather(&self, lo_c: [usize; 3], hi_c: [usize; 3], out: &mut Candidates) {
        out.xs.clear();
        out.ys.clear();
        out.zs.clear();
        for z in lo_c[2]..=hi_c[2] {
            for y in lo_c[1]..=hi_c[1] {
                let row = self.cell_index([0, y, z]);
                let (a, b) = (self.starts[row + lo_c[0]] as usize, self.starts[row + hi_c[0] + 1] as usize);
                out.xs.extend_from_slice(&self.xs[a..b]);
                out.ys.extend_from_slice(&self.ys[a..b]);
                out.zs.extend_from_slice(&self.zs[a..b]);
            }
        }
        // Padding at +∞ (never nearer than anything) makes the length a
        // multiple of 4, so the vector scan has no scalar tail.
        while out.xs.len() % 4 != 0 {
            out.xs.push(f32::INFINITY);
            out.ys.push(f32::INFINITY);
            out.zs.push(f32::INFINITY);
        }
    }

    /// The point nearest to `q` among the candidates (the block
    /// `lo_c..=hi_c`), as its coordinates: `Ok` if it is provably the
    /// nearest of all points, else `Err` with its squared distance, an upper
    /// bound for the search beyond the block (∞ when the block is empty).
    #[inline]
    fn settle(&self, c: &Candidates, q: &[f32; 3], lo_c: [usize; 3], hi_c: [usize; 3]) -> Result<[f32; 3], f32> {
        let guard = self.guard(q, lo_c, hi_c);
        let (best, at) = scan_min(&c.xs, &c.ys, &c.zs, q);
        if at != usize::MAX && guard > 0.0 && best < guard * guard { Ok([c.xs[at], c.ys[at], c.zs[at]]) } else { Err(best) }
    }

    /// The item nearest to `q` given `bound`, the squared distance to some
    /// point (finite): only rows of cells that lie closer than the bound are
    /// scanned, z layers and then y rows outwards from the cell of `q`, each
    /// row cut to the x range that the bound, as it shrinks, still allows.
    /// Every skip is decided on a lower bound of the distance (less the
    /// grid's rounding margin), so the answer is exact.
    fn nearest_within(&self, q: &[f32; 3], bound: f32) -> u32 {
        let c = self.cell(q);
        // Inflating the bound by a few ulps lets the point that gave it be
        // found again, so the answer is always a scanned slot.
        let mut s = Search { best: bound * (1.0 + 4.0 * f32::EPSILON) + f32::MIN_POSITIVE, slot: usize::MAX };
        self.scan_layer(q, c, c[2], 0.0, &mut s);
        for z in (0..c[2]).rev() {
            let d = self.gap(q, c, 2, z);
            if d * d >= s.best {
                break;
            }
            self.scan_layer(q, c, z, d * d, &mut s);
        }
        for z in c[2] + 1..self.dims[2] {
            let d = self.gap(q, c, 2, z);
            if d * d >= s.best {
                break;
            }
            self.scan_layer(q, c, z, d * d, &mut s);
        }
        self.items[s.slot]
    }

    /// A lower bound of the distance from `q` (in cell `c`) to the points
    /// of layer `i` along axis `k`: 0 for its own layer.
    #[inline]
    fn gap(&self, q: &[f32; 3], c: [usize; 3], k: usize, i: usize) -> f32 {
        let d = if i < c[k] {
            q[k] - (self.lo[k] + (i + 1) as f32 * self.h)
        } else if i > c[k] {
            self.lo[k] + i as f32 * self.h - q[k]
        } else {
            0.0
        };
        (d - self.margin).max(0.0)
    }

    /// The rows of layer `z` (squared z gap `dz2`), outwards in y from the
    /// row of `q` until a row lies beyond the bound.
    #[inline]
    fn scan_layer(&self, q: &[f32; 3], c: [usize; 3], z: usize, dz2: f32, s: &mut Search) {
        self.scan_row(q, c, c[1], z, dz2, s);
        for y in (0..c[1]).rev() {
            if !self.scan_row(q, c, y, z, dz2, s) {
                break;
            }
        }
        for y in c[1] + 1..self.dims[1] {
            if !self.scan_row(q, c, y, z, dz2, s) {
                break;
            }
        }
    }

    /// Scans the x range of row (y, z) that the bound allows; false when the
    /// whole row lies beyond it.
    #[inline]
    fn scan_row(&self, q: &[f32; 3], c: [usize; 3], y: usize, z: usize, dz2: f32, s: &mut Search) -> bool {
        let dy = self.gap(q, c, 1, y);
        let dyz = dz2 + dy * dy;
        if dyz >= s.best {
            return false;
        }
        let rx = (s.best - dyz).sqrt() + self.margin;
        let row = self.cell_index([0, y, z]);
        let (x0, x1) = (self.axis_cell(q[0] - rx, 0), self.axis_cell(q[0] + rx, 0));
        let (a, b) = (self.starts[row + x0] as usize, self.starts[row + x1 + 1] as usize);
        let (v, at) = scan_min(&self.xs[a..b], &self.ys[a..b], &self.zs[a..b], q);
        if at != usize::MAX && (v < s.best || (v == s.best && a + at < s.slot)) {
            s.best = v;
            s.slot = a + at;
        }
        true
    }

    /// The item nearest to `q` if one of the blocks of `rings` rings
    /// settles it, with its squared f32 distance.
    /// (Rows are scanned in place; nothing is gathered for a single query.)
    fn nearest_in_rings(&self, q: &[f32; 3], rings: std::ops::RangeInclusive<usize>) -> Option<(u32, f32)> {
        let c = self.cell(q);
        rings.into_iter().find_map(|r| {
            let (lo_c, hi_c) = self.block(c, r);
            let guard = self.guard(q, lo_c, hi_c);
            if guard <= 0.0 {
                return None;
            }
            let mut best = f32::INFINITY;
            let mut best_slot = usize::MAX;
            for z in lo_c[2]..=hi_c[2] {
                for y in lo_c[1]..=hi_c[1] {
                    let row = self.cell_index([0, y, z]);
                    let (a, b) = (self.starts[row + lo_c[0]] as usize, self.starts[row + hi_c[0] + 1] as usize);
                    let (m, at) = scan_min(&self.xs[a..b], &self.ys[a..b], &self.zs[a..b], q);
                    if at != usize::MAX && m < best {
                        best = m;
                        best_slot = a + at;
                    }
                }
            }
            (best_slot != usize::MAX && best < guard * guard).then(|| (self.items[best_slot], best))
        })
    }

    /// The nearest-point distance of `q` if a block of 1 to 3 rings settles
    /// it (used to probe a batch).
    fn probe(&self, q: &[f32; 3]) -> Option<f32> {
        self.nearest_in_rings(q, 1..=3).map(|(_, d2)| d2.sqrt())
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
        let grid = Grid::with_spacing_cells(&points);
        CloudIndex { points, grid, tree: OnceLock::new() }
    }

    /// The indexed points, in the order given.
    pub fn points(&self) -> &[[f32; 3]] {
        &self.points
    }

    fn tree(&self) -> &Tree {
        self.tree.get_or_init(|| Tree::new_from_slice(&self.points).expect("u32 items hold any cloud under 2^32 points"))
    }

    fn tree_nearest(&self, q: &[f32; 3]) -> usize {
        self.tree().query(q).nearest_one::<SquaredEuclidean<f32>>().execute().item as usize
    }

    /// A grid with wider cells for this batch when its queries lie at some
    /// distance from the points: if the median nearest-point distance m of
    /// evenly spaced probe queries is between h/2 and [`WIDEN_UP_TO`]·h (h
    /// the cell width), cells of width [`WIDEN_FACTOR`]·m settle most
    /// queries in one block. Farther batches (whose probes mostly find
    /// nothing within three rings) and nearer ones keep the default grid.
    fn grid_for(&self, queries: &[[f32; 3]]) -> Option<Grid> {
        let step = (queries.len() / PROBES).max(1);
        let mut d: Vec<f32> = queries.iter().step_by(step).map(|q| self.grid.probe(q).unwrap_or(f32::INFINITY)).collect();
        d.sort_by(f32::total_cmp);
        let m = *d.get(d.len() / 2)?;
        let h = self.grid.h;
        if !(m > 0.5 * h && m <= WIDEN_UP_TO * h) {
            return None;
        }
        let ext = [0, 1, 2].map(|k| self.grid.dims[k] as f64 * h as f64);
        Some(Grid::new(&self.points, self.grid.lo, ext, WIDEN_FACTOR * m as f64))
    }

    /// For every query, the squared distance (m², f64) to its nearest indexed point.
    pub fn nearest_sq(&self, queries: &[[f32; 3]]) -> Vec<f64> {
        let tuned = self.grid_for(queries);
        let g = tuned.as_ref().unwrap_or(&self.grid);
        let keys: Vec<u32> = queries.iter().map(|q| g.cell_index(g.cell(q)) as u32).collect();
        let (starts, order) = bucket_order(&keys, g.starts.len() - 1);
        let mut out = vec![0f64; queries.len()];
        let mut buf = Candidates::default();
        for cell in 0..starts.len() - 1 {
            let group = &order[starts[cell] as usize..starts[cell + 1] as usize];
            if group.is_empty() {
                continue;
            }
            let c = [cell % g.dims[0], (cell / g.dims[0]) % g.dims[1], cell / (g.dims[0] * g.dims[1])];
            let (lo_c, hi_c) = g.block(c, 1);
            g.gather(lo_c, hi_c, &mut buf);
            for &qi in group {
                let q = &queries[qi as usize];
                // A query its block does not settle searches on from the
                // nearest point found there. One whose block is empty tries
                // the blocks of two and three rings; the kd-tree (built on
                // first use, which costs more than all the rest) takes what
                // is left.
                // (The settled point's coordinates come from the block
                // buffer, already in cache: the same f32 values as
                // `self.points[item]`.)
                let p = match g.settle(&buf, q, lo_c, hi_c) {
                    Ok(p) => p,
                    Err(bound) if bound.is_finite() => self.points[g.nearest_within(q, bound) as usize],
                    Err(_) => match g.nearest_in_rings(q, 2..=3) {
                        Some((i, _)) => self.points[i as usize],
                        None => self.points[self.tree_nearest(q)],
                    },
                };
                out[qi as usize] = sq_dist_f64(q, &p);
            }
        }
        out
    }

    /// The same distances from kiddo's kd-tree alone (no grid): the
    /// reference the combined search is tested against.
    pub fn nearest_sq_tree_only(&self, queries: &[[f32; 3]]) -> Vec<f64> {
        queries.iter().map(|q| sq_dist_f64(q, &self.points[self.tree_nearest(q)])).collect()
    }
}

/// The smallest squared f32 distance from `q` to the points (xs, ys, zs) and
/// its position (`usize::MAX` when there are none); ties go to the first.
/// Every distance is ((dx·dx + dy·dy) + dz·dz) in f32, in every code path.
#[inline]
fn scan_min(xs: &[f32], ys: &[f32], zs: &[f32], q: &[f32; 3]) -> (f32, usize) {
    let n = xs.len().min(ys.len()).min(zs.len());
    #[cfg(target_arch = "x86_64")]
    if simd::has_avx512() {
        // SAFETY: the CPU has AVX-512F (checked at run time).
        return unsafe { simd::scan_min_avx512(&xs[..n], &ys[..n], &zs[..n], q) };
    }
    scan_min_baseline(&xs[..n], &ys[..n], &zs[..n], q)
}

/// [`scan_min`] without AVX-512: SSE2 four at a time, then the scalar tail.
#[inline]
fn scan_min_baseline(xs: &[f32], ys: &[f32], zs: &[f32], q: &[f32; 3]) -> (f32, usize) {
    let n = xs.len().min(ys.len()).min(zs.len());
    #[cfg(target_arch = "x86_64")]
    let (mut best, mut best_at, done) = simd::scan_min_sse2(&xs[..n], &ys[..n], &zs[..n], q);
    #[cfg(not(target_arch = "x86_64"))]
    let (mut best, mut best_at, done) = (f32::INFINITY, usize::MAX, 0usize);
    for i in done..n {
        let (dx, dy, dz) = (xs[i] - q[0], ys[i] - q[1], zs[i] - q[2]);
        let v = dx * dx + dy * dy + dz * dz;
        if v < best {
            best = v;
            best_at = i;
        }
    }
    (best, best_at)
}

#[cfg(target_arch = "x86_64")]
mod simd {
    //! Vector scans: SSE2 (part of every x86-64 CPU), four candidates at a
    //! time, and AVX-512F, sixteen at a time with a masked tail, chosen at
    //! run time. Both compute each lane as the scalar code does (no fused
    //! multiply-add), so every path gives the same distances and the same
    //! first minimum.
    use std::arch::x86_64::*;

    /// Whether this CPU has AVX-512F (std caches the detection).
    #[inline]
    pub(super) fn has_avx512() -> bool {
        std::arch::is_x86_feature_detected!("avx512f")
    }

    /// The least value and its first position over all candidates
    /// (`usize::MAX` when there are none).
    ///
    /// # Safety
    /// The CPU must have AVX-512F ([`has_avx512`]); the slices must have
    /// equal lengths.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn scan_min_avx512(xs: &[f32], ys: &[f32], zs: &[f32], q: &[f32; 3]) -> (f32, usize) {
        let n = xs.len();
        debug_assert!(ys.len() == n && zs.len() == n);
        let (qx, qy, qz) = (_mm512_set1_ps(q[0]), _mm512_set1_ps(q[1]), _mm512_set1_ps(q[2]));
        let d2 = |x: __m512, y: __m512, z: __m512| {
            let (dx, dy, dz) = (_mm512_sub_ps(x, qx), _mm512_sub_ps(y, qy), _mm512_sub_ps(z, qz));
            _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)), _mm512_mul_ps(dz, dz))
        };
        let mut m = _mm512_set1_ps(f32::INFINITY);
        let mut at = _mm512_set1_epi32(-1);
        let mut idx = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let sixteen = _mm512_set1_epi32(16);
        let mut i = 0;
        // SAFETY (loads): full loads read 16 floats at i + 16 ≤ n; the tail
        // load is masked to the n − i < 16 floats left.
        while i + 16 <= n {
            let v = unsafe { d2(_mm512_loadu_ps(xs.as_ptr().add(i)), _mm512_loadu_ps(ys.as_ptr().add(i)), _mm512_loadu_ps(zs.as_ptr().add(i))) };
            let better = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(v, m);
            m = _mm512_mask_mov_ps(m, better, v);
            at = _mm512_mask_mov_epi32(at, better, idx);
            idx = _mm512_add_epi32(idx, sixteen);
            i += 16;
        }
        if i < n {
            let k: __mmask16 = ((1u32 << (n - i)) - 1) as u16;
            let v = unsafe {
                d2(_mm512_maskz_loadu_ps(k, xs.as_ptr().add(i)), _mm512_maskz_loadu_ps(k, ys.as_ptr().add(i)), _mm512_maskz_loadu_ps(k, zs.as_ptr().add(i)))
            };
            let better = _mm512_mask_cmp_ps_mask::<_CMP_LT_OQ>(k, v, m);
            m = _mm512_mask_mov_ps(m, better, v);
            at = _mm512_mask_mov_epi32(at, better, idx);
        }
        // The least value, then the least position holding it (lanes never
        // updated hold ∞ and −1: all of them when nothing was found).
        let best = _mm512_reduce_min_ps(m);
        let eq = _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(m, _mm512_set1_ps(best));
        let first = if eq.count_ones() == 1 {
            // One lane holds the least value (the usual case): read it.
            let mut lanes = [0i32; 16];
            unsafe { _mm512_storeu_epi32(lanes.as_mut_ptr(), at) };
            lanes[eq.trailing_zeros() as usize]
        } else {
            _mm512_reduce_min_epi32(_mm512_mask_mov_epi32(_mm512_set1_epi32(i32::MAX), eq, at))
        };
        (best, if first < 0 || first == i32::MAX { usize::MAX } else { first as usize })
    }

    /// The minimum over the first multiple-of-4 candidates: (value, first
    /// position, number of candidates covered).
    #[inline]
    pub(super) fn scan_min_sse2(xs: &[f32], ys: &[f32], zs: &[f32], q: &[f32; 3]) -> (f32, usize, usize) {
        let n = xs.len() / 4 * 4;
        if n == 0 {
            return (f32::INFINITY, usize::MAX, 0);
        }
        // SAFETY: SSE2 is part of the x86-64 baseline; every load reads 4
        // floats at i < n ≤ len of each slice (unaligned loads).
        unsafe {
            let (qx, qy, qz) = (_mm_set1_ps(q[0]), _mm_set1_ps(q[1]), _mm_set1_ps(q[2]));
            let mut m = _mm_set1_ps(f32::INFINITY);
            let mut at = _mm_set1_epi32(-1);
            let mut idx = _mm_setr_epi32(0, 1, 2, 3);
            let four = _mm_set1_epi32(4);
            let mut i = 0;
            while i < n {
                let dx = _mm_sub_ps(_mm_loadu_ps(xs.as_ptr().add(i)), qx);
                let dy = _mm_sub_ps(_mm_loadu_ps(ys.as_ptr().add(i)), qy);
                let dz = _mm_sub_ps(_mm_loadu_ps(zs.as_ptr().add(i)), qz);
                let v = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
                let better = _mm_cmplt_ps(v, m);
                m = _mm_min_ps(v, m);
                let bi = _mm_castps_si128(better);
                at = _mm_or_si128(_mm_and_si128(bi, idx), _mm_andnot_si128(bi, at));
                idx = _mm_add_epi32(idx, four);
                i += 4;
            }
            let mut mv = [0f32; 4];
            let mut av = [0i32; 4];
            _mm_storeu_ps(mv.as_mut_ptr(), m);
            _mm_storeu_si128(av.as_mut_ptr() as *mut __m128i, at);
            // Branch-free (these branches mispredicted often enough to
            // show in profiles): the least value, then the least position
            // holding it; a lane never updated holds ∞ and −1.
            let best = mv[0].min(mv[1]).min(mv[2].min(mv[3]));
            let pick = |l: usize| if mv[l] == best && av[l] >= 0 { av[l] } else { i32::MAX };
            let at = pick(0).min(pick(1)).min(pick(2).min(pick(3)));
            (best, if at == i32::MAX { usize::MAX } else { at as usize }, n)
        }
    }
}

/// ‖a − b‖² in f64.
pub fn sq_dist_f64(a: &[f32; 3], b: &[f32; 3]) -> f64 {
    let dx = a[0] as f64 - b[0] as f64;
    let dy = a[1] as f64 - b[1] as f64;
    let dz = a[2] as f64 - b[2] as f64;
    dx * dx + dy * dy + dz * dz
}

/// The same distances by exhaustive search: the reference the index is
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
    fn search_beyond_the_block_is_exact() {
        // Queries 0–12 mm above and below a 1 mm lattice plane: most lie
        // farther from it than their block's guard, so they go on to
        // `nearest_within`; a loose start bound must give the same answer.
        let plane: Vec<[f32; 3]> = (0..3600).map(|i| [(i % 60) as f32 * 1e-3, (i / 60) as f32 * 1e-3, 0.5]).collect();
        let mut rng = Rng::new(17);
        let q: Vec<[f32; 3]> = (0..2000)
            .map(|_| [(rng.uniform() * 0.07 - 0.005) as f32, (rng.uniform() * 0.07 - 0.005) as f32, (0.5 + (rng.uniform() - 0.5) * 0.024) as f32])
            .collect();
        let idx = CloudIndex::build(plane.clone());
        let want = brute_force_nearest_sq(&plane, &q);
        assert_close(&idx.nearest_sq(&q), &want);
        let g = &idx.grid;
        for (qi, p) in q.iter().enumerate() {
            let item = g.nearest_within(p, 1.0) as usize;
            let got = sq_dist_f64(p, &plane[item]);
            assert!((got - want[qi]).abs() <= 1e-6 * want[qi].max(1e-12), "{qi}: {got} vs {}", want[qi]);
        }
    }

    #[test]
    fn simd_scan_equals_scalar_scan() {
        let mut rng = Rng::new(21);
        for n in [0usize, 1, 3, 4, 5, 8, 13, 15, 16, 17, 31, 32, 33, 64, 101] {
            let pts = cloud(&mut rng, n, 0.01);
            // Duplicates make ties.
            let pts: Vec<[f32; 3]> = pts.iter().chain(pts.iter()).copied().collect();
            let (xs, ys, zs): (Vec<f32>, Vec<f32>, Vec<f32>) = (pts.iter().map(|p| p[0]).collect(), pts.iter().map(|p| p[1]).collect(), pts.iter().map(|p| p[2]).collect());
            for q in cloud(&mut rng, 20, 0.01) {
                let mut want = (f32::INFINITY, usize::MAX);
                for (i, p) in pts.iter().enumerate() {
                    let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                    let v = dx * dx + dy * dy + dz * dz;
                    if v < want.0 {
                        want = (v, i);
                    }
                }
                assert_eq!(scan_min(&xs, &ys, &zs, &q), want, "n {n}");
                assert_eq!(scan_min_baseline(&xs, &ys, &zs, &q), want, "n {n} (SSE2)");
            }
        }
    }

    #[test]
    fn tiny_cells_far_from_the_origin() {
        // A 1 mm cloud 10 m away: cells are ~70 µm while an f32 ulp there is ~1 µm.
        let mut rng = Rng::new(13);
        let shift = |v: Vec<[f32; 3]>| -> Vec<[f32; 3]> { v.into_iter().map(|p| [p[0] + 10.0, p[1] - 10.0, p[2] + 9.5]).collect() };
        let a = shift(cloud(&mut rng, 3000, 0.0005));
        let b = shift(cloud(&mut rng, 2000, 0.0005));
        let ib = CloudIndex::build(b.clone());
        let want = brute_force_nearest_sq(&b, &a);
        let got = ib.nearest_sq(&a);
        for i in 0..a.len() {
            // At 10 m, f32 coordinates carry ~1e-6 m of rounding: compare the distances found.
            assert!((got[i].sqrt() - want[i].sqrt()).abs() < 1e-9, "{i}: {} vs {}", got[i], want[i]);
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
