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
//!    batch (an exhaustive search for 64 of its queries) finds the queries
//!    up to four cells away from the points (predictions scattered around a
//!    GT surface). A cell that holds many queries scans its block for
//!    sixteen of them at once, one query per vector lane;
//! 2. a query that its block does not settle keeps the nearest point found
//!    there as an upper bound and scans, on its own, only the rows of cells
//!    that lie closer than that bound ([`Grid::search`]: z layers and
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
/// Queries probed to choose the cell width of a batch (each by an
/// exhaustive search over the indexed points). 32 probes misjudged the
/// benchmark's median distance by 16% (1.65 vs 1.97 mm) and cost more in
/// narrow cells than they saved; 64 came within 2%.
const PROBES: usize = 64;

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

/// The cell width used for width `h` over a box of extent `ext`: at least
/// 1/512 of the largest extent (and 1 nm), in f32.
fn cell_width(ext: [f64; 3], h: f64) -> f32 {
    let max_ext = ext.iter().cloned().fold(0.0, f64::max);
    h.max(max_ext / MAX_CELLS_PER_AXIS as f64).max(1e-9) as f32
}

/// Cells per axis for cells of width `h` over a box of extent `ext`.
fn grid_dims(ext: [f64; 3], h: f32) -> [usize; 3] {
    [0, 1, 2].map(|k| ((ext[k] / h as f64).floor() as usize + 1).min(MAX_CELLS_PER_AXIS + 1))
}

/// Whether scanning a block for `queries` queries at once, one per vector
/// lane, beats scanning it once per query, for a block of `candidates`
/// points. Cost model (cycles, AVX-512, from the kernels' operation
/// counts): a lane scan costs about 6 per candidate plus 100, a per-query
/// scan about 1/2 per candidate plus 60 per query. On the object-metric
/// benchmark, coefficients 8, 12 and 16 (in place of the 12 below) timed
/// alike; with no lane scan the GT→pred direction took 2.0–2.2 ms instead
/// of 1.4–1.5 and pred→GT 2.7–2.8 instead of 2.6–2.7.
fn lanes_pay(queries: usize, candidates: usize) -> bool {
    queries * (candidates + 120) > 12 * candidates + 200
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
/// distance so far and its slot in the grid's arrays, and the block already
/// scanned (its cells are not scanned again), if any.
struct Search {
    best: f32,
    slot: usize,
    scanned: Option<([usize; 3], [usize; 3])>,
}

/// The row segments (slot ranges) of a gathered block, in buffer order.
struct Rows {
    segments: [(usize, usize); 9],
    len: usize,
}

impl Rows {
    /// The grid slot of position `at` of the gathered buffer.
    fn slot(&self, at: usize) -> usize {
        let mut start = 0;
        for &(a, b) in &self.segments[..self.len] {
            if at < start + (b - a) {
                return a + (at - start);
            }
            start += b - a;
        }
        unreachable!("position {at} lies past the gathered block")
    }
}

impl Grid {
    /// The grid over the box `lo + [0, ext]` with cell width `h` (at least
    /// 1/512 of the largest extent).
    fn new(points: &[[f32; 3]], lo: [f32; 3], ext: [f64; 3], h: f64) -> Grid {
        let h = cell_width(ext, h);
        let dims = grid_dims(ext, h);
        let scale = (0..3).map(|k| (lo[k].abs() as f64 + ext[k]) as f32).fold(0.0f32, f32::max);
        let margin = h * 1e-3 + scale * 8.0 * f32::EPSILON;
        let mut g = Grid { lo, h, inv_h: 1.0 / h, margin, dims, starts: Vec::new(), xs: Vec::new(), ys: Vec::new(), zs: Vec::new(), items: Vec::new() };
        let keys = g.cell_keys(points);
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

    /// `cell_index(cell(p))` of every point, sixteen at a time with AVX-512.
    fn cell_keys(&self, points: &[[f32; 3]]) -> Vec<u32> {
        let mut keys = Vec::with_capacity(points.len());
        #[cfg(target_arch = "x86_64")]
        if simd::has_avx512() {
            let n = points.len() / 16 * 16;
            let top = [0, 1, 2].map(|k| (self.dims[k] - 1) as f32);
            // SAFETY: the CPU has AVX-512F; the kernel writes n keys into
            // the capacity reserved above before the length covers them.
            unsafe {
                simd::cell_keys_avx512(&points[..n], self.lo, self.inv_h, top, [self.dims[0] as i32, self.dims[1] as i32], keys.as_mut_ptr());
                keys.set_len(n);
            }
        }
        let done = keys.len();
        keys.extend(points[done..].iter().map(|p| self.cell_index(self.cell(p)) as u32));
        keys
    }

    fn cell_index(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// The block of cells within `r` rings of cell `c` (inclusive bounds).
    fn block(&self, c: [usize; 3], r: usize) -> ([usize; 3], [usize; 3]) {
        ([0, 1, 2].map(|k| c[k].saturating_sub(r)), [0, 1, 2].map(|k| (c[k] + r).min(self.dims[k] - 1)))
    }

    /// The distance from `q` to the nearest face of the block (given by
    /// [`Grid::faces`]) that has cells beyond it (faces on the grid boundary
    /// have no points beyond, and lie at ∞), less a margin for f32 rounding
    /// (the grid's `margin`).
    #[inline]
    fn guard(&self, q: &[f32; 3], faces: &[f32; 6]) -> f32 {
        let d = |k: usize| (q[k] - faces[k]).min(faces[3 + k] - q[k]);
        d(0).min(d(1)).min(d(2)) - self.margin
    }

    /// The block's faces as coordinates, `[lo x, lo y, lo z, hi x, hi y,
    /// hi z]`, with −∞/+∞ for faces on the grid boundary (no points beyond
    /// them), for [`Grid::guard`].
    fn faces(&self, lo_c: [usize; 3], hi_c: [usize; 3]) -> [f32; 6] {
        let mut f = [f32::NEG_INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::INFINITY, f32::INFINITY];
        for k in 0..3 {
            if lo_c[k] > 0 {
                f[k] = self.lo[k] + lo_c[k] as f32 * self.h;
            }
            if hi_c[k] < self.dims[k] - 1 {
                f[3 + k] = self.lo[k] + (hi_c[k] + 1) as f32 * self.h;
            }
        }
        f
    }

    /// Gathers the points of a block of one ring (at most 3×3 rows of
    /// cells) into `out` (cleared first).
    fn gather(&self, lo_c: [usize; 3], hi_c: [usize; 3], out: &mut Candidates) -> Rows {
        let mut rows = [(0usize, 0usize); 9];
        let mut n_rows = 0;
        for z in lo_c[2]..=hi_c[2] {
            for y in lo_c[1]..=hi_c[1] {
                let row = self.cell_index([0, y, z]);
                rows[n_rows] = (self.starts[row + lo_c[0]] as usize, self.starts[row + hi_c[0] + 1] as usize);
                n_rows += 1;
            }
        }
        // Padding at +∞ (never nearer than anything) makes the length a
        // multiple of 4, so the vector scan has no scalar tail.
        let padded = rows[..n_rows].iter().map(|(a, b)| b - a).sum::<usize>().div_ceil(4) * 4;
        for (dst, src) in [(&mut out.xs, &self.xs), (&mut out.ys, &self.ys), (&mut out.zs, &self.zs)] {
            dst.clear();
            dst.reserve(padded);
            for &(a, b) in &rows[..n_rows] {
                extend_short(dst, &src[a..b]);
            }
            dst.resize(padded, f32::INFINITY);
        }
        Rows { segments: rows, len: n_rows }
    }

    /// The point nearest to `q` among the candidates (the block with
    /// `faces`), as its coordinates: `Ok` if it is provably the nearest of
    /// all points, else `Err` with its squared distance, an upper bound for
    /// the search beyond the block (∞ when the block is empty), and its
    /// position in the buffer.
    #[inline]
    fn settle(&self, c: &Candidates, q: &[f32; 3], faces: &[f32; 6]) -> Result<[f32; 3], (f32, usize)> {
        let guard = self.guard(q, faces);
        let (best, at) = scan_min(&c.xs, &c.ys, &c.zs, q);
        if at != usize::MAX && guard > 0.0 && best < guard * guard { Ok([c.xs[at], c.ys[at], c.zs[at]]) } else { Err((best, at)) }
    }

    /// The item nearest to `q` given only `bound`, the squared distance to
    /// some point (finite): [`Grid::search`] with nothing scanned yet (the
    /// tests' form; the queries' own path is [`Grid::nearest_outside`]).
    #[cfg(test)]
    fn nearest_within(&self, q: &[f32; 3], bound: f32) -> u32 {
        // Inflating the bound by a few ulps lets the point that gave it be
        // found again, so the answer is always a scanned slot.
        self.search(q, Search { best: bound * (1.0 + 4.0 * f32::EPSILON) + f32::MIN_POSITIVE, slot: usize::MAX, scanned: None })
    }

    /// The item nearest to `q` for a query whose block `lo_c..=hi_c` was
    /// scanned already, `best` (finite) at `slot` being the nearest point
    /// found there (the first slot among equals): the block's cells are not
    /// scanned again. The answer is the same point (ties go to the least
    /// slot either way); measured on the object-metric benchmark, the
    /// pred→GT direction took 2.37–2.58 ms instead of 2.49–2.69.
    fn nearest_outside(&self, q: &[f32; 3], best: f32, slot: usize, lo_c: [usize; 3], hi_c: [usize; 3]) -> u32 {
        self.search(q, Search { best, slot, scanned: Some((lo_c, hi_c)) })
    }

    /// The item nearest to `q` from state `s` (a finite bound): only rows
    /// of cells that lie closer than the bound are scanned, z layers and
    /// then y rows outwards from the cell of `q`, each row cut to the x
    /// range that the bound, as it shrinks, still allows. Every skip is
    /// decided on a lower bound of the distance (less the grid's rounding
    /// margin), so the answer is exact.
    fn search(&self, q: &[f32; 3], mut s: Search) -> u32 {
        let c = self.cell(q);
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
        // In a row through the scanned block, the block's x range is left out.
        let mut ranges = [(x0, x1), (1, 0)];
        if let Some((lo, hi)) = s.scanned {
            if (lo[1]..=hi[1]).contains(&y) && (lo[2]..=hi[2]).contains(&z) {
                ranges = [(x0, x1.min(lo[0].wrapping_sub(1))), (x0.max(hi[0] + 1), x1)];
                if lo[0] == 0 {
                    ranges[0] = (1, 0);
                }
            }
        }
        for (r0, r1) in ranges {
            if r0 > r1 {
                continue;
            }
            let (a, b) = (self.starts[row + r0] as usize, self.starts[row + r1 + 1] as usize);
            let (v, at) = scan_min(&self.xs[a..b], &self.ys[a..b], &self.zs[a..b], q);
            if at != usize::MAX && (v < s.best || (v == s.best && a + at < s.slot)) {
                s.best = v;
                s.slot = a + at;
            }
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
            let guard = self.guard(q, &self.faces(lo_c, hi_c));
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
}

/// A point cloud indexed for exact nearest-neighbour queries.
pub struct CloudIndex {
    points: Vec<[f32; 3]>,
    /// Bounding box corner and extent (m), and the mean point spacing over
    /// the box: the default cell width.
    lo: [f32; 3],
    ext: [f64; 3],
    spacing: f64,
    /// The grid of default cells, built on first use: a batch that the
    /// probe sends to wider cells never needs it.
    grid: OnceLock<Grid>,
    tree: OnceLock<Tree>,
}

impl CloudIndex {
    /// Indexes `points`, which must be non-empty and finite (the pipeline
    /// checks both before it gets here).
    pub fn build(points: Vec<[f32; 3]>) -> Self {
        assert!(!points.is_empty(), "CloudIndex needs at least one point");
        let (lo, hi) = bounding_box(&points);
        let ext: [f64; 3] = [0, 1, 2].map(|k| (hi[k] - lo[k]) as f64);
        // Cells of about one point each over the bounding box (surface
        // samples fill few cells, with several points each); a flat or
        // thin box counts at least 1/512 of its largest extent per axis.
        let floor = ext.iter().cloned().fold(0.0, f64::max) / MAX_CELLS_PER_AXIS as f64;
        let volume: f64 = ext.iter().map(|e| e.max(floor)).product();
        let spacing = (volume / points.len() as f64).cbrt();
        CloudIndex { points, lo, ext, spacing, grid: OnceLock::new(), tree: OnceLock::new() }
    }

    /// The indexed points, in the order given.
    pub fn points(&self) -> &[[f32; 3]] {
        &self.points
    }

    fn default_grid(&self) -> &Grid {
        self.grid.get_or_init(|| Grid::new(&self.points, self.lo, self.ext, self.spacing))
    }

    fn tree(&self) -> &Tree {
        self.tree.get_or_init(|| Tree::new_from_slice(&self.points).expect("u32 items hold any cloud under 2^32 points"))
    }

    fn tree_nearest(&self, q: &[f32; 3]) -> usize {
        self.tree().query(q).nearest_one::<SquaredEuclidean<f32>>().execute().item as usize
    }

    /// A grid with wider cells for this batch when its queries lie at some
    /// distance from the points: if the median nearest-point distance m of
    /// [`PROBES`] evenly spaced queries (found by exhaustive search) is
    /// between h/2 and [`WIDEN_UP_TO`]·h (h the default cell width), cells
    /// of width [`WIDEN_FACTOR`]·m settle most queries in one block. Farther
    /// and nearer batches use the default grid.
    fn grid_for(&self, queries: &[[f32; 3]]) -> Option<Grid> {
        let step = (queries.len() / PROBES).max(1);
        let probes: Vec<[f32; 3]> = queries.iter().step_by(step).copied().collect();
        let mut d = nearest_sq_exhaustive(&self.points, &probes);
        d.sort_by(f32::total_cmp);
        let m = d.get(d.len() / 2)?.sqrt();
        let h = cell_width(self.ext, self.spacing);
        if !(m > 0.5 * h && m <= WIDEN_UP_TO * h) {
            return None;
        }
        // The wide grid covers the default grid's cells (its box rounded up
        // to whole default cells).
        let dims = grid_dims(self.ext, h);
        let ext = [0, 1, 2].map(|k| dims[k] as f64 * h as f64);
        Some(Grid::new(&self.points, self.lo, ext, WIDEN_FACTOR * m as f64))
    }

    /// For every query, the squared distance (m², f64) to its nearest indexed point.
    pub fn nearest_sq(&self, queries: &[[f32; 3]]) -> Vec<f64> {
        self.nearest_sq_with(queries, true)
    }

    /// [`CloudIndex::nearest_sq`]; `lanes` allows the many-queries scan
    /// ([`lanes_pay`]), which gives the same answers (tested).
    fn nearest_sq_with(&self, queries: &[[f32; 3]], lanes: bool) -> Vec<f64> {
        let tuned = self.grid_for(queries);
        let g = match &tuned {
            Some(g) => g,
            None => self.default_grid(),
        };
        let keys = g.cell_keys(queries);
        let (starts, order) = bucket_order(&keys, g.starts.len() - 1);
        let mut out = vec![0f64; queries.len()];
        let mut buf = Candidates::default();
        // A query its block does not settle searches on from the nearest
        // point found there. One whose block is empty tries the blocks of
        // two and three rings; the kd-tree (built on first use, which costs
        // more than all the rest) takes what is left.
        let beyond = |q: &[f32; 3], bound: f32, at: usize, rows: &Rows, lo_c: [usize; 3], hi_c: [usize; 3]| -> [f32; 3] {
            if bound.is_finite() {
                return self.points[g.nearest_outside(q, bound, rows.slot(at), lo_c, hi_c) as usize];
            }
            match g.nearest_in_rings(q, 2..=3) {
                Some((i, _)) => self.points[i as usize],
                None => self.points[self.tree_nearest(q)],
            }
        };
        for cell in 0..starts.len() - 1 {
            let group = &order[starts[cell] as usize..starts[cell + 1] as usize];
            if group.is_empty() {
                continue;
            }
            let c = [cell % g.dims[0], (cell / g.dims[0]) % g.dims[1], cell / (g.dims[0] * g.dims[1])];
            let (lo_c, hi_c) = g.block(c, 1);
            let rows = g.gather(lo_c, hi_c, &mut buf);
            let faces = g.faces(lo_c, hi_c);
            // (A settled point's coordinates come from the block buffer,
            // already in cache: the same f32 values as `self.points[item]`.)
            for chunk in group.chunks(16) {
                #[cfg(target_arch = "x86_64")]
                if lanes && simd::has_avx512() && lanes_pay(chunk.len(), buf.xs.len()) {
                    let qs = by_axis(chunk.iter().map(|&qi| &queries[qi as usize]));
                    // SAFETY: the CPU has AVX-512F (checked at run time).
                    let (best, at, settled) = unsafe { simd::settle_lanes(&buf, &qs, chunk.len(), &faces, g.margin) };
                    for (l, &qi) in chunk.iter().enumerate() {
                        let q = &queries[qi as usize];
                        let p = if settled & (1 << l) != 0 {
                            let a = at[l] as usize;
                            [buf.xs[a], buf.ys[a], buf.zs[a]]
                        } else {
                            beyond(q, best[l], at[l] as usize, &rows, lo_c, hi_c)
                        };
                        out[qi as usize] = sq_dist_f64(q, &p);
                    }
                    continue;
                }
                for &qi in chunk {
                    let q = &queries[qi as usize];
                    let p = g.settle(&buf, q, &faces).unwrap_or_else(|(bound, at)| beyond(q, bound, at, &rows, lo_c, hi_c));
                    out[qi as usize] = sq_dist_f64(q, &p);
                }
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
    //! time, and AVX-512F, sixteen at a time with a masked tail (or sixteen
    //! queries at a time, one per lane), chosen at run time; with AVX-512F
    //! also the cell keys and the short row copies. Every path computes each
    //! distance as the scalar code does, ((dx·dx + dy·dy) + dz·dz) in f32
    //! with no fused multiply-add, so all give the same distances and the
    //! same first minimum: results do not depend on the CPU. (Fused
    //! multiply-adds in the AVX-512 kernels measured 6% faster on the
    //! object-metric benchmark and would give up that identity.)
    use std::arch::x86_64::*;

    /// Whether this CPU has AVX-512F and the environment variable
    /// `HORTBENCH_NO_AVX512` is not set (it forces the portable paths, as
    /// for the model's kernels). Decided once.
    #[inline]
    pub(super) fn has_avx512() -> bool {
        static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *ON.get_or_init(|| std::arch::is_x86_feature_detected!("avx512f") && std::env::var_os("HORTBENCH_NO_AVX512").is_none())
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

    /// Up to 16 queries (lanes `0..n` of `q`, by axis) against every
    /// candidate of a block: per lane the least squared distance, its first
    /// position (−1 if none), and the mask of lanes the block settles
    /// (`best < guard²` with the guard of [`super::Grid::faces`], as
    /// [`super::Grid::settle`] decides). Four accumulators (candidates
    /// i mod 4) break the compare–select chain; merging them keeps the
    /// least position among equal minima, so the answers are the per-query
    /// scan's.
    ///
    /// # Safety
    /// The CPU must have AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn settle_lanes(c: &super::Candidates, q: &[[f32; 16]; 3], n: usize, faces: &[f32; 6], margin: f32) -> ([f32; 16], [i32; 16], u16) {
        let (xs, ys, zs) = (&c.xs[..], &c.ys[..c.xs.len()], &c.zs[..c.xs.len()]);
        // SAFETY: 16 floats per axis array.
        let (qx, qy, qz) = unsafe { (_mm512_loadu_ps(q[0].as_ptr()), _mm512_loadu_ps(q[1].as_ptr()), _mm512_loadu_ps(q[2].as_ptr())) };
        let d2 = |i: usize| {
            let dx = _mm512_sub_ps(_mm512_set1_ps(xs[i]), qx);
            let dy = _mm512_sub_ps(_mm512_set1_ps(ys[i]), qy);
            let dz = _mm512_sub_ps(_mm512_set1_ps(zs[i]), qz);
            _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)), _mm512_mul_ps(dz, dz))
        };
        let mut m = [_mm512_set1_ps(f32::INFINITY); 4];
        let mut at = [_mm512_set1_epi32(-1); 4];
        let mut step = |k: usize, i: usize| {
            let v = d2(i);
            let better = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(v, m[k]);
            m[k] = _mm512_mask_mov_ps(m[k], better, v);
            at[k] = _mm512_mask_mov_epi32(at[k], better, _mm512_set1_epi32(i as i32));
        };
        let mut i = 0;
        while i + 4 <= xs.len() {
            step(0, i);
            step(1, i + 1);
            step(2, i + 2);
            step(3, i + 3);
            i += 4;
        }
        // (Gathered blocks are padded to a multiple of 4; a tail, if any,
        // goes to the first accumulator, which keeps its first minimum.)
        while i < xs.len() {
            step(0, i);
            i += 1;
        }
        // −1 (nothing found) is the greatest position as unsigned.
        let merge = |(ma, aa): (__m512, __m512i), (mb, ab): (__m512, __m512i)| {
            let take = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(mb, ma) | (_mm512_cmp_ps_mask::<_CMP_EQ_OQ>(mb, ma) & _mm512_cmplt_epu32_mask(ab, aa));
            (_mm512_mask_mov_ps(ma, take, mb), _mm512_mask_mov_epi32(aa, take, ab))
        };
        let (m, at) = merge(merge((m[0], at[0]), (m[1], at[1])), merge((m[2], at[2]), (m[3], at[3])));
        let face = |k: usize| _mm512_set1_ps(faces[k]);
        let min = |a: __m512, b: __m512| _mm512_min_ps(a, b);
        let guard = min(
            min(min(_mm512_sub_ps(qx, face(0)), _mm512_sub_ps(face(3), qx)), min(_mm512_sub_ps(qy, face(1)), _mm512_sub_ps(face(4), qy))),
            min(_mm512_sub_ps(qz, face(2)), _mm512_sub_ps(face(5), qz)),
        );
        let guard = _mm512_sub_ps(guard, _mm512_set1_ps(margin));
        let lanes = ((1u32 << n) - 1) as u16;
        let found = _mm512_cmpge_epi32_mask(at, _mm512_setzero_si512());
        let positive = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(guard, _mm512_setzero_ps());
        let inside = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(m, _mm512_mul_ps(guard, guard));
        let (mut best, mut first) = ([0f32; 16], [0i32; 16]);
        // SAFETY: 16 lanes into 16-element arrays.
        unsafe {
            _mm512_storeu_ps(best.as_mut_ptr(), m);
            _mm512_storeu_epi32(first.as_mut_ptr(), at);
        }
        (best, first, lanes & found & positive & inside)
    }

    /// Per lane, the least squared distance from query lane l (of `q`, by
    /// axis) to the points.
    ///
    /// # Safety
    /// The CPU must have AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn min_sq_lanes(points: &[[f32; 3]], q: &[[f32; 16]; 3]) -> [f32; 16] {
        // SAFETY: 16 floats per axis array.
        let (qx, qy, qz) = unsafe { (_mm512_loadu_ps(q[0].as_ptr()), _mm512_loadu_ps(q[1].as_ptr()), _mm512_loadu_ps(q[2].as_ptr())) };
        let d2 = |p: &[f32; 3]| {
            let dx = _mm512_sub_ps(_mm512_set1_ps(p[0]), qx);
            let dy = _mm512_sub_ps(_mm512_set1_ps(p[1]), qy);
            let dz = _mm512_sub_ps(_mm512_set1_ps(p[2]), qz);
            _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)), _mm512_mul_ps(dz, dz))
        };
        let mut m = [_mm512_set1_ps(f32::INFINITY); 4];
        let mut chunks = points.chunks_exact(4);
        for c in &mut chunks {
            for k in 0..4 {
                m[k] = _mm512_min_ps(m[k], d2(&c[k]));
            }
        }
        for p in chunks.remainder() {
            m[0] = _mm512_min_ps(m[0], d2(p));
        }
        let mut out = [0f32; 16];
        // SAFETY: 16 lanes into a 16-element array.
        unsafe { _mm512_storeu_ps(out.as_mut_ptr(), _mm512_min_ps(_mm512_min_ps(m[0], m[1]), _mm512_min_ps(m[2], m[3]))) };
        out
    }

    /// [`min_sq_lanes`] in SSE2: the 16 queries as four vectors of four.
    #[inline]
    pub(super) fn min_sq_lanes_sse2(points: &[[f32; 3]], q: &[[f32; 16]; 3]) -> [f32; 16] {
        // SAFETY: SSE2 is part of the x86-64 baseline; every load reads 4
        // floats at 4v < 16 of a 16-element array.
        unsafe {
            let load = |k: usize, v: usize| _mm_loadu_ps(q[k].as_ptr().add(4 * v));
            let qv: [[__m128; 3]; 4] = [0, 1, 2, 3].map(|v| [load(0, v), load(1, v), load(2, v)]);
            let mut m = [_mm_set1_ps(f32::INFINITY); 4];
            for p in points {
                let (x, y, z) = (_mm_set1_ps(p[0]), _mm_set1_ps(p[1]), _mm_set1_ps(p[2]));
                for v in 0..4 {
                    let (dx, dy, dz) = (_mm_sub_ps(x, qv[v][0]), _mm_sub_ps(y, qv[v][1]), _mm_sub_ps(z, qv[v][2]));
                    let d = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
                    m[v] = _mm_min_ps(m[v], d);
                }
            }
            let mut out = [0f32; 16];
            for v in 0..4 {
                _mm_storeu_ps(out.as_mut_ptr().add(4 * v), m[v]);
            }
            out
        }
    }

    /// `cell_index(cell(p))` of each point (a multiple of 16 of them), with
    /// the f32 operations of `Grid::axis_cell`: (v − lo)·inv_h clamped to
    /// [0, top] and truncated. `top[k]` is dims[k] − 1; `dims` the first two
    /// axes' cell counts.
    ///
    /// # Safety
    /// The CPU must have AVX-512F; `out` must have room for `points.len()` keys.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn cell_keys_avx512(points: &[[f32; 3]], lo: [f32; 3], inv_h: f32, top: [f32; 3], dims: [i32; 2], out: *mut u32) {
        let stride = _mm512_setr_epi32(0, 3, 6, 9, 12, 15, 18, 21, 24, 27, 30, 33, 36, 39, 42, 45);
        let inv = _mm512_set1_ps(inv_h);
        let (d0, d1) = (_mm512_set1_epi32(dims[0]), _mm512_set1_epi32(dims[1]));
        for (c, chunk) in points.chunks_exact(16).enumerate() {
            let base = chunk.as_ptr() as *const f32;
            let axis = |k: usize| {
                // SAFETY: lane l reads float 3l + k < 48 of this chunk.
                let v = unsafe { _mm512_i32gather_ps::<4>(stride, base.add(k)) };
                let t = _mm512_mul_ps(_mm512_sub_ps(v, _mm512_set1_ps(lo[k])), inv);
                _mm512_cvttps_epi32(_mm512_min_ps(_mm512_max_ps(t, _mm512_setzero_ps()), _mm512_set1_ps(top[k])))
            };
            let key = _mm512_add_epi32(axis(0), _mm512_mullo_epi32(d0, _mm512_add_epi32(axis(1), _mm512_mullo_epi32(d1, axis(2)))));
            // SAFETY: keys 16c..16c + 16 lie in the room of `out`.
            unsafe { _mm512_storeu_epi32(out.add(16 * c) as *mut i32, key) };
        }
    }

    /// Copies `src` (at most 16 floats) to `dst` by one masked move.
    ///
    /// # Safety
    /// The CPU must have AVX-512F; `dst` must have room for `src.len()` floats.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn copy_up_to_16(dst: *mut f32, src: &[f32]) {
        debug_assert!(src.len() <= 16);
        let k: __mmask16 = ((1u32 << src.len()) - 1) as u16;
        // SAFETY: the mask covers src.len() floats of both.
        unsafe { _mm512_mask_storeu_ps(dst, k, _mm512_maskz_loadu_ps(k, src.as_ptr())) };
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

/// For each query, the least squared f32 distance to the points, by
/// exhaustive search (the probe of a batch): sixteen queries at a time, in
/// AVX-512 or SSE2 lanes; every path computes ((dx·dx + dy·dy) + dz·dz) in
/// f32, so they give the same minima.
fn nearest_sq_exhaustive(points: &[[f32; 3]], queries: &[[f32; 3]]) -> Vec<f32> {
    #[cfg(target_arch = "x86_64")]
    {
        let mut out = Vec::with_capacity(queries.len());
        for chunk in queries.chunks(16) {
            let qs = by_axis(chunk.iter());
            let m = if simd::has_avx512() {
                // SAFETY: the CPU has AVX-512F (checked at run time).
                unsafe { simd::min_sq_lanes(points, &qs) }
            } else {
                simd::min_sq_lanes_sse2(points, &qs)
            };
            out.extend_from_slice(&m[..chunk.len()]);
        }
        out
    }
    #[cfg(not(target_arch = "x86_64"))]
    queries
        .iter()
        .map(|q| {
            points.iter().fold(f32::INFINITY, |m, p| {
                let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                m.min(dx * dx + dy * dy + dz * dz)
            })
        })
        .collect()
}

/// Up to 16 points as the lanes of three axis arrays (unused lanes 0).
fn by_axis<'a>(points: impl Iterator<Item = &'a [f32; 3]>) -> [[f32; 16]; 3] {
    let mut lanes = [[0f32; 16]; 3];
    for (l, p) in points.take(16).enumerate() {
        for k in 0..3 {
            lanes[k][l] = p[k];
        }
    }
    lanes
}

/// The least and greatest coordinate along each axis of finite points.
/// Sixteen points (48 floats) at a time into 48 independent lanes (lane j
/// holds axis j mod 3), which the compiler keeps in vector registers.
fn bounding_box(points: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 48];
    let mut hi = [f32::NEG_INFINITY; 48];
    let chunks = points.chunks_exact(16);
    let rest = chunks.remainder();
    for c in chunks {
        for (j, &v) in c.as_flattened().iter().enumerate() {
            lo[j] = if v < lo[j] { v } else { lo[j] };
            hi[j] = if v > hi[j] { v } else { hi[j] };
        }
    }
    let (mut l, mut h) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for j in 0..48 {
        l[j % 3] = l[j % 3].min(lo[j]);
        h[j % 3] = h[j % 3].max(hi[j]);
    }
    for p in rest {
        for k in 0..3 {
            l[k] = l[k].min(p[k]);
            h[k] = h[k].max(p[k]);
        }
    }
    (l, h)
}

/// `dst.extend_from_slice(src)` where `dst` has room: a row of at most 16
/// floats by one masked vector move (the rows of a block are short, and a
/// call to memcpy per row cost more than the copy).
#[inline]
fn extend_short(dst: &mut Vec<f32>, src: &[f32]) {
    #[cfg(target_arch = "x86_64")]
    if src.len() <= 16 && dst.capacity() - dst.len() >= src.len() && simd::has_avx512() {
        // SAFETY: the CPU has AVX-512F; the room is checked; the floats
        // are written before the length covers them.
        unsafe {
            simd::copy_up_to_16(dst.as_mut_ptr().add(dst.len()), src);
            dst.set_len(dst.len() + src.len());
        }
        return;
    }
    dst.extend_from_slice(src);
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
        // farther from it than their block's guard, so they go on beyond
        // it; a loose start bound must give the same answer.
        let plane: Vec<[f32; 3]> = (0..3600).map(|i| [(i % 60) as f32 * 1e-3, (i / 60) as f32 * 1e-3, 0.5]).collect();
        let mut rng = Rng::new(17);
        let q: Vec<[f32; 3]> = (0..2000)
            .map(|_| [(rng.uniform() * 0.07 - 0.005) as f32, (rng.uniform() * 0.07 - 0.005) as f32, (0.5 + (rng.uniform() - 0.5) * 0.024) as f32])
            .collect();
        let idx = CloudIndex::build(plane.clone());
        let want = brute_force_nearest_sq(&plane, &q);
        assert_close(&idx.nearest_sq(&q), &want);
        let g = idx.default_grid();
        let mut buf = Candidates::default();
        let mut outside = 0;
        for (qi, p) in q.iter().enumerate() {
            let item = g.nearest_within(p, 1.0) as usize;
            let got = sq_dist_f64(p, &plane[item]);
            assert!((got - want[qi]).abs() <= 1e-6 * want[qi].max(1e-12), "{qi}: {got} vs {}", want[qi]);
            // Starting from its scanned block, the search finds the same point.
            let (lo_c, hi_c) = g.block(g.cell(p), 1);
            let rows = g.gather(lo_c, hi_c, &mut buf);
            if let Err((best, at)) = g.settle(&buf, p, &g.faces(lo_c, hi_c)) {
                if best.is_finite() {
                    assert_eq!(g.nearest_outside(p, best, rows.slot(at), lo_c, hi_c) as usize, item, "{qi}");
                    outside += 1;
                }
            }
        }
        assert!(outside > 500, "{outside} queries searched beyond their block");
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
    fn lane_scan_equals_per_query_scan() {
        // Blocks with duplicated points (exact ties, where the first
        // position must win), of lengths around the unrolling, against
        // 1 to 16 queries inside and outside a block.
        if !simd::has_avx512() {
            eprintln!("skipped: AVX-512F absent or disabled by HORTBENCH_NO_AVX512 (the lane scan is not used)");
            return;
        }
        let mut rng = Rng::new(23);
        let plane: Vec<[f32; 3]> = (0..400).map(|i| [(i % 20) as f32 * 1e-3, (i / 20) as f32 * 1e-3, 0.5]).collect();
        let g = Grid::new(&plane, [0.0, 0.0, 0.5], [0.019, 0.019, 0.0], 2e-3);
        for n in [0usize, 1, 3, 4, 5, 8, 17, 40] {
            let pts = cloud(&mut rng, n, 0.004);
            let pts: Vec<[f32; 3]> = pts.iter().chain(pts.iter()).map(|p| [p[0] + 0.01, p[1] + 0.01, p[2]]).collect();
            let mut c = Candidates::default();
            (c.xs, c.ys, c.zs) = (pts.iter().map(|p| p[0]).collect(), pts.iter().map(|p| p[1]).collect(), pts.iter().map(|p| p[2]).collect());
            let (lo_c, hi_c) = g.block([5, 5, 0], 1);
            for lanes in [1usize, 7, 16] {
                let qs_list: Vec<[f32; 3]> = cloud(&mut rng, lanes, 0.003).into_iter().map(|p| [p[0] + 0.011, p[1] + 0.011, p[2]]).collect();
                let qs = by_axis(qs_list.iter());
                let (best, at, settled) = unsafe { simd::settle_lanes(&c, &qs, lanes, &g.faces(lo_c, hi_c), g.margin) };
                for (l, q) in qs_list.iter().enumerate() {
                    let (v, i) = scan_min(&c.xs, &c.ys, &c.zs, q);
                    assert_eq!((best[l], at[l]), (v, if i == usize::MAX { -1 } else { i as i32 }), "n {n}, lane {l}");
                    assert_eq!(settled & (1 << l) != 0, g.settle(&c, q, &g.faces(lo_c, hi_c)).is_ok(), "n {n}, lane {l}");
                }
                assert_eq!((settled as u32) >> lanes, 0, "lanes beyond n are never settled");
            }
        }
        // A query whose nearest point lies inside its guard but within the
        // rounding margin of it is not settled (the margin applies).
        let (lo_c, hi_c) = g.block([5, 5, 0], 1);
        let f = g.faces(lo_c, hi_c);
        let t = 0.5 * g.h;
        let q = [f[0] + t, 0.5 * (f[1] + f[4]), 0.5];
        let d = t - 0.5 * g.margin;
        let c = Candidates { xs: vec![q[0]; 4], ys: vec![q[1] + d; 4], zs: vec![q[2]; 4] };
        let qs = by_axis([q].iter());
        let (_, _, settled) = unsafe { simd::settle_lanes(&c, &qs, 1, &f, g.margin) };
        assert!(g.settle(&c, &q, &f).is_err());
        assert_eq!(settled, 0);
    }

    #[test]
    fn lanes_give_the_per_query_answers() {
        // Many queries per cell (the lane path) near a noisy surface, with
        // outliers that go beyond their blocks: the same bits both ways, and
        // the brute-force distances.
        let mut rng = Rng::new(29);
        let pts = surface(&mut rng, 1500, 0.002);
        let q = surface(&mut rng, 20_000, 0.004);
        let idx = CloudIndex::build(pts.clone());
        let with = idx.nearest_sq_with(&q, true);
        let without = idx.nearest_sq_with(&q, false);
        assert!(with.iter().zip(&without).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert_close(&with, &brute_force_nearest_sq(&pts, &q));
    }

    #[test]
    fn vector_helpers_equal_their_scalar_forms() {
        let mut rng = Rng::new(31);
        let g = Grid::new(&cloud(&mut rng, 500, 0.02), [-0.03, -0.03, 0.47], [0.06, 0.06, 0.06], 4e-3);
        for n in [1usize, 2, 15, 16, 17, 33, 48, 100] {
            // Points inside and far outside the grid (clamped cells).
            let pts = cloud(&mut rng, n, 0.05);
            let want: Vec<u32> = pts.iter().map(|p| g.cell_index(g.cell(p)) as u32).collect();
            assert_eq!(g.cell_keys(&pts), want, "keys, n {n}");
            let (lo, hi) = bounding_box(&pts);
            for k in 0..3 {
                assert_eq!(lo[k], pts.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min));
                assert_eq!(hi[k], pts.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max));
            }
            let queries = cloud(&mut rng, n.min(40), 0.05);
            let want: Vec<f32> = queries
                .iter()
                .map(|q| {
                    pts.iter().fold(f32::INFINITY, |m, p| {
                        let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                        m.min(dx * dx + dy * dy + dz * dz)
                    })
                })
                .collect();
            assert_eq!(nearest_sq_exhaustive(&pts, &queries), want, "probe, n {n}");
            // The SSE2 lanes, whichever path this CPU takes.
            let sse2 = simd::min_sq_lanes_sse2(&pts, &by_axis(queries.iter()));
            assert_eq!(sse2[..queries.len().min(16)], want[..queries.len().min(16)], "SSE2 probe, n {n}");
            let src: Vec<f32> = pts.iter().map(|p| p[0]).collect();
            for len in [0, 1, n.min(16), n.min(17)] {
                let mut dst = Vec::with_capacity(40);
                dst.push(-1.0);
                extend_short(&mut dst, &src[..len]);
                assert_eq!(dst[1..], src[..len]);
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
