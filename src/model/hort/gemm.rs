//! The model's single-precision matrix product on AVX-512 CPUs: `C = A·B
//! (+ bias)` with the right-hand side packed once (a layer's weight, or a
//! head's keys and values), the left-hand side row-major with any row
//! stride.
//!
//! Why not candle's matmul: its pure-Rust `gemm` backend ran the model's
//! shapes at 96–114 GFLOP/s on this project's 2-core machine (where the
//! FMA units peak at about 290 GFLOP/s); this kernel ran the same shapes at
//! 172–256 GFLOP/s side by side (`cargo bench --bench hort_model -- ops`).
//!
//! Method (the usual one for such kernels): B is stored in panels of 32
//! columns, k-major (`[k][32]`, 64-byte aligned); A is copied per block of
//! 336 rows × 256 depths into panels of 14 rows (`[k][14]`); a 14 × 32 tile
//! of C lives in 28 vector registers while the depth loop broadcasts one A
//! value per row and multiplies it with two vectors of B (fused
//! multiply-add). Threads take blocks of C (rows, and columns for short
//! A) one at a time; every element of C is summed in the same order at
//! any thread count (deterministic). The
//! sums run in 256-deep blocks, in order: the result differs from a
//! sequential sum only by rounding.
//!
//! Only built where the CPU has AVX-512F ([`PackedB::new_transposed`] and
//! [`PackedB::new_rows`] return `None` otherwise, and the layers fall back to
//! candle's matmul).

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// Rows of the register tile.
const MR: usize = 14;
/// [`MR`] for the attention's buffers.
pub(super) const TILE_ROWS: usize = MR;
/// Columns of the register tile (two vectors of 16).
const NR: usize = 32;
/// Depth of one block of the sum (B's panel block stays in L1).
const KC: usize = 256;
/// Rows of A packed at a time (stays in L2).
const MC: usize = MR * 24;
/// Rows of C per unit of parallel work.
const PART_ROWS: usize = MR * 8;
/// Column panels per unit of parallel work when A is short (shared).
const SHARED_PANELS: usize = 4;
/// Below this many multiply-adds a product runs on one thread.
const PARALLEL_FROM: usize = 1 << 18;

/// Whether the model uses this kernel: the CPU has AVX-512F and the
/// environment variable `HORTBENCH_NO_AVX512` is not set (it forces the
/// portable path, candle's matmul, e.g. to test it on an AVX-512 machine).
pub fn available() -> bool {
    static USE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *USE.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        let cpu = std::arch::is_x86_feature_detected!("avx512f");
        #[cfg(not(target_arch = "x86_64"))]
        let cpu = false;
        cpu && std::env::var_os("HORTBENCH_NO_AVX512").is_none()
    })
}

/// One 64-byte line of 16 floats (the alignment of packed B).
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Line([f32; 16]);

/// A right-hand side `B` (k × n) packed for [`matmul`].
pub struct PackedB {
    k: usize,
    n: usize,
    /// Panels of 32 columns (zeros past n), each `[k][32]`.
    data: Vec<Line>,
}

impl PackedB {
    fn zeroed(k: usize, n: usize) -> Self {
        PackedB { k, n, data: vec![Line([0.0; 16]); n.div_ceil(NR) * k * 2] }
    }

    fn floats_mut(&mut self) -> &mut [f32] {
        // SAFETY: `Line` is 16 plain f32 with no padding (repr C, size 64).
        unsafe { std::slice::from_raw_parts_mut(self.data.as_mut_ptr() as *mut f32, self.data.len() * 16) }
    }

    fn floats(&self) -> &[f32] {
        // SAFETY: as in `floats_mut`.
        unsafe { std::slice::from_raw_parts(self.data.as_ptr() as *const f32, self.data.len() * 16) }
    }

    /// `B = Wᵀ` for `W` (n × k) row-major with row stride `ldw` (a
    /// `Linear` weight `(out, in)`, or a head's keys for q·kᵀ). `None`
    /// without AVX-512.
    pub fn new_transposed(w: &[f32], ldw: usize, n: usize, k: usize) -> Option<Self> {
        if !available() {
            return None;
        }
        assert!(n == 0 || w.len() >= (n - 1) * ldw + k, "W too short for {n} × {k} with stride {ldw}");
        let mut p = PackedB::zeroed(k, n);
        let panel = k * NR;
        let fill = |(pi, dst): (usize, &mut [f32])| {
            for j in 0..NR.min(n - pi * NR) {
                let row = &w[(pi * NR + j) * ldw..][..k];
                for (kk, &v) in row.iter().enumerate() {
                    dst[kk * NR + j] = v;
                }
            }
        };
        if n * k >= PARALLEL_FROM {
            use rayon::prelude::*;
            p.floats_mut().par_chunks_mut(panel.max(1)).enumerate().for_each(fill);
        } else {
            p.floats_mut().chunks_mut(panel.max(1)).enumerate().for_each(fill);
        }
        Some(p)
    }

    /// `B` (k × n) row-major with row stride `ldb` (a head's values for
    /// att·v, or activations). `None` without AVX-512.
    pub fn new_rows(b: &[f32], ldb: usize, k: usize, n: usize) -> Option<Self> {
        if !available() {
            return None;
        }
        assert!(k == 0 || b.len() >= (k - 1) * ldb + n, "B too short for {k} × {n} with stride {ldb}");
        // Built line by line (no zero fill first: this runs per call on
        // activations, tens of MB in the dense decoder), panels in parallel
        // when large.
        let len = n.div_ceil(NR) * k * 2;
        let mut data = Vec::with_capacity(len);
        if k > 0 {
            let fill = |(pi, dst): (usize, &mut [std::mem::MaybeUninit<Line>])| {
                let (c0, w) = (pi * NR, NR.min(n - pi * NR));
                for (kk, pair) in dst.chunks_exact_mut(2).enumerate() {
                    let mut row = [0f32; NR];
                    row[..w].copy_from_slice(&b[kk * ldb + c0..][..w]);
                    let (lo, hi) = row.split_at(16);
                    pair[0].write(Line(lo.try_into().expect("16 floats")));
                    pair[1].write(Line(hi.try_into().expect("16 floats")));
                }
            };
            let spare = &mut data.spare_capacity_mut()[..len];
            if k * n >= PARALLEL_FROM {
                use rayon::prelude::*;
                spare.par_chunks_mut(2 * k).enumerate().for_each(fill);
            } else {
                spare.chunks_mut(2 * k).enumerate().for_each(fill);
            }
        }
        // SAFETY: every panel wrote its 2·k lines (k = 0: len = 0).
        unsafe { data.set_len(len) };
        Some(PackedB { k, n, data })
    }

    /// The columns of several packed matrices of the same depth side by
    /// side (`[B₁ B₂ …]`); `None` unless every part but the last has a
    /// multiple of 32 columns (whole panels).
    pub fn concat(parts: &[&PackedB]) -> Option<PackedB> {
        let k = parts.first()?.k;
        if parts.iter().any(|p| p.k != k) || parts[..parts.len() - 1].iter().any(|p| p.n % NR != 0) {
            return None;
        }
        let data = parts.iter().flat_map(|p| p.data.iter().copied()).collect();
        Some(PackedB { k, n: parts.iter().map(|p| p.n).sum(), data })
    }

    /// Multiplies column j by `s[j]` (folds a per-output scale into a
    /// layer's weight).
    ///
    /// # Panics
    /// When `s` has fewer than n values.
    pub fn scale_columns(&mut self, s: &[f32]) {
        use rayon::prelude::*;
        assert!(s.len() >= self.n, "{} scales for {} columns", s.len(), self.n);
        let (k, n) = (self.k, self.n);
        // Panels in parallel (this runs at load time on every DINOv2 layer).
        self.floats_mut().par_chunks_mut((k * NR).max(1)).enumerate().for_each(|(pi, panel)| {
            let mut f = [0f32; NR];
            let w = NR.min(n - pi * NR);
            f[..w].copy_from_slice(&s[pi * NR..][..w]);
            for row in panel.chunks_exact_mut(NR) {
                for (v, f) in row.iter_mut().zip(&f) {
                    *v *= f;
                }
            }
        });
    }

    /// Depth (rows of B).
    pub fn k(&self) -> usize {
        self.k
    }

    /// Columns of B.
    pub fn n(&self) -> usize {
        self.n
    }
}

/// What is added to every product.
#[derive(Clone, Copy)]
pub enum Bias<'a> {
    /// Nothing.
    None,
    /// One value per column of C (a `Linear` bias; length n).
    PerColumn(&'a [f32]),
    /// One value per row of C (a 1×1 convolution's bias; length m).
    PerRow(&'a [f32]),
}

/// `C (m × n, row stride ldc) = A (m × k, row stride lda) · B + bias`,
/// on the rayon pool's threads when `parallel` (and the product is large).
///
/// # Panics
/// When a slice is too short for its shape.
pub fn matmul(m: usize, a: &[f32], lda: usize, b: &PackedB, bias: Bias<'_>, c: &mut [f32], ldc: usize, parallel: bool) {
    if m == 0 || b.n == 0 {
        return;
    }
    assert!(c.len() >= (m - 1) * ldc + b.n && ldc >= b.n, "C too short");
    // SAFETY: C's extent was checked, and `c` is borrowed mutably.
    unsafe { matmul_to(m, a, lda, b, bias, c.as_mut_ptr(), ldc, parallel) }
}

/// [`matmul`] into C given by its first element, for callers that fill
/// interleaved parts of one buffer from several threads (the heads of an
/// attention).
///
/// # Safety
/// `c` must be valid for writes at `i·ldc + j` for every i < m, j < n
/// (`ldc ≥ n`), and nothing else may access those elements meanwhile.
///
/// # Panics
/// When `a` or the bias is too short for its shape.
#[allow(clippy::too_many_arguments)]
pub unsafe fn matmul_to(m: usize, a: &[f32], lda: usize, b: &PackedB, bias: Bias<'_>, c: *mut f32, ldc: usize, parallel: bool) {
    // SAFETY: the caller's promise about C.
    unsafe { product(m, a, lda, b, bias, NO_FIN, c, ldc, parallel) }
}

/// What a product does to each finished element of C before storing it,
/// while the tile is in registers (instead of a pass of its own): add R
/// (m × n, row stride `ld`; a block's skip connection), then clamp at 0
/// (a ReLU).
#[derive(Clone, Copy, Default)]
pub struct Epilogue<'a> {
    /// `(R, its row stride)`.
    pub residual: Option<(&'a [f32], usize)>,
    /// `max(·, 0)` after the residual.
    pub relu: bool,
}

/// [`matmul_to`] with an [`Epilogue`]: `C = f(A·B + bias + R)`.
///
/// # Safety
/// As [`matmul_to`]; R may not overlap C.
///
/// # Panics
/// When `a`, R or the bias is too short for its shape.
#[allow(clippy::too_many_arguments)]
pub unsafe fn matmul_epilogue_to(m: usize, a: &[f32], lda: usize, b: &PackedB, bias: Bias<'_>, epi: Epilogue<'_>, c: *mut f32, ldc: usize, parallel: bool) {
    if m == 0 || b.n == 0 {
        return;
    }
    if let Some((r, ldr)) = epi.residual {
        assert!(ldr >= b.n && r.len() >= (m - 1) * ldr + b.n, "R too short");
    }
    let fin = Fin { resid: epi.residual.map(|(r, ld)| (r.as_ptr(), ld)), relu: epi.relu };
    // SAFETY: the caller's promise about C; R was checked above.
    unsafe { product(m, a, lda, b, bias, fin, c, ldc, parallel) }
}

/// An [`Epilogue`] as raw parts, applied at the last depth block: R's
/// element for the tile's first value (and its row stride), the ReLU.
#[derive(Clone, Copy)]
struct Fin {
    resid: Option<(*const f32, usize)>,
    relu: bool,
}

const NO_FIN: Fin = Fin { resid: None, relu: false };

impl Fin {
    /// The epilogue of the tile at (r0, j0).
    ///
    /// # Safety
    /// (r0, j0) inside R.
    unsafe fn at(self, r0: usize, j0: usize) -> Fin {
        Fin { resid: self.resid.map(|(p, ld)| (unsafe { p.add(r0 * ld + j0) }, ld)), relu: self.relu }
    }
}

// SAFETY: R is only read, by threads that read disjoint tiles of it.
unsafe impl Send for Fin {}
unsafe impl Sync for Fin {}

/// The shared body of [`matmul_to`] and [`matmul_epilogue_to`].
#[allow(clippy::too_many_arguments)]
unsafe fn product(m: usize, a: &[f32], lda: usize, b: &PackedB, bias: Bias<'_>, fin: Fin, c: *mut f32, ldc: usize, parallel: bool) {
    let (k, n) = (b.k, b.n);
    if m == 0 || n == 0 {
        return;
    }
    assert!(a.len() >= (m - 1) * lda + k, "A too short");
    match bias {
        Bias::PerColumn(v) => assert!(v.len() >= n, "bias too short"),
        Bias::PerRow(v) => assert!(v.len() >= m, "bias too short"),
        Bias::None => {}
    }
    let panels = n.div_ceil(NR);
    let threads = if parallel && m * n * k >= PARALLEL_FROM { rayon::current_num_threads() } else { 1 };
    let cp = SendPtr(c);
    // SAFETY (for `part`): AVX-512F is present (a PackedB exists only
    // then); reads stay inside the slices checked above, writes inside C as
    // the caller promised; parts write disjoint blocks of C.
    let part = |r0: usize, rows: usize, p0: usize, p1: usize, apack: &mut Vec<f32>| {
        let bias = match bias {
            Bias::PerRow(v) => Bias::PerRow(&v[r0..]),
            other => other,
        };
        #[cfg(target_arch = "x86_64")]
        unsafe {
            columns(rows, &a[r0 * lda..], lda, b, bias, fin.at(r0, 0), cp.get().add(r0 * ldc), ldc, p0, p1, apack)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (r0, rows, p0, p1, apack, &cp, bias, fin);
    };
    if threads <= 1 {
        part(0, m, 0, panels, &mut Vec::new());
        return;
    }
    use rayon::prelude::*;
    let n_rows = m.div_ceil(PART_ROWS);
    if n_rows >= 4 * threads {
        // Blocks of 112 rows (all columns) handed out one at a time, so that
        // a thread slowed by other work on the machine takes fewer
        // (measured on the sparse decoder's shapes: 8% faster than halving
        // the columns between 2 threads).
        (0..n_rows).into_par_iter().with_max_len(1).for_each_init(Vec::new, |apack, ri| {
            let r0 = ri * PART_ROWS;
            part(r0, PART_ROWS.min(m - r0), 0, panels, apack);
        });
    } else {
        // A short A (the image encoder's 257 rows): A packed once, in
        // parallel by tiles of rows, shared by the threads, which take
        // chunks of SHARED_PANELS column panels one at a time (a thread
        // slowed by other work on the machine takes fewer). The packed A
        // lives in a buffer of the calling thread that only grows (no
        // zeroing per call: the packing writes every element).
        thread_local! {
            static SHARED_A: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        let tiles = m.div_ceil(MR);
        let run = |pa: &mut Vec<f32>| {
            if pa.len() < tiles * k * MR {
                pa.resize(tiles * k * MR, 0.0);
            }
            pa[..tiles * k * MR].par_chunks_mut((k * MR).max(1)).enumerate().for_each(|(pi, dst)| pack_panel(&a[pi * MR * lda..], lda, MR.min(m - pi * MR), k, dst));
            let pa = &pa[..tiles * k * MR];
            (0..panels.div_ceil(SHARED_PANELS)).into_par_iter().with_max_len(1).for_each(|t| {
                let range = t * SHARED_PANELS..((t + 1) * SHARED_PANELS).min(panels);
                #[cfg(target_arch = "x86_64")]
                // SAFETY: AVX-512F (a PackedB exists); tile r0's panel of A
                // starts at (r0/14)·k·14 and holds k depths of 14 rows; this
                // task alone writes these column panels of C.
                unsafe {
                    depth_major(m, b, |pc, r0| pa.get((r0 / MR) * k * MR + pc * MR..).map_or(pa.as_ptr(), |s| s.as_ptr()), MR, bias, fin, cp.get(), ldc, range)
                };
                #[cfg(not(target_arch = "x86_64"))]
                let _ = (range, pa);
            });
        };
        // (Busy when this thread, waiting inside a product, picked up
        // another: that one gets a buffer of its own.)
        SHARED_A.with(|cell| match cell.try_borrow_mut() {
            Ok(mut pa) => run(&mut pa),
            Err(_) => run(&mut Vec::new()),
        });
    }
}

/// A buffer of `len` floats for a product to write in full (every element
/// of C is stored by the first depth block), without zeroing it first.
pub fn output_buffer(len: usize, fill: impl FnOnce(*mut f32)) -> Vec<f32> {
    let mut v: Vec<std::mem::MaybeUninit<f32>> = Vec::with_capacity(len);
    // SAFETY: MaybeUninit needs no initialisation.
    unsafe { v.set_len(len) };
    fill(v.as_mut_ptr() as *mut f32);
    let mut v = std::mem::ManuallyDrop::new(v);
    // SAFETY: `fill` wrote all `len` elements (the caller's contract:
    // a product whose C is the whole buffer); same allocation and layout.
    unsafe { Vec::from_raw_parts(v.as_mut_ptr() as *mut f32, len, v.capacity()) }
}

/// A left-hand side `A` (m × k) packed once in tile order (an attention
/// head's keys, multiplied with every block of queries).
pub struct PackedA {
    m: usize,
    k: usize,
    /// Panels of 14 rows (zeros past m), each `[k][14]`.
    data: Vec<f32>,
}

impl PackedA {
    /// `A` row-major with row stride `lda`. `None` without AVX-512.
    pub fn new(a: &[f32], lda: usize, m: usize, k: usize) -> Option<Self> {
        if !available() {
            return None;
        }
        assert!(m == 0 || a.len() >= (m - 1) * lda + k, "A too short for {m} × {k} with stride {lda}");
        let mut data = vec![0f32; m.div_ceil(MR) * k * MR];
        for pi in 0..m.div_ceil(MR) {
            pack_panel(&a[pi * MR * lda..], lda, MR.min(m - pi * MR), k, &mut data[pi * k * MR..][..k * MR]);
        }
        Some(PackedA { m, k, data })
    }
}

/// `C (m × n, row stride ldc) = A · B` with both sides packed, on the
/// calling thread.
///
/// # Panics
/// When the depths differ or C is too short.
pub fn matmul_packed(a: &PackedA, b: &PackedB, c: &mut [f32], ldc: usize) {
    let (m, k, n) = (a.m, a.k, b.n);
    assert_eq!(k, b.k, "depths differ");
    if m == 0 || n == 0 {
        return;
    }
    assert!(c.len() >= (m - 1) * ldc + n && ldc >= n, "C too short");
    // SAFETY: AVX-512F (a PackedB exists); panel pi of A holds 14 × k
    // values from `data[pi·k·14]`, depth p at +p·14; C was checked above.
    #[cfg(target_arch = "x86_64")]
    unsafe {
        depth_major(m, b, |pc, r0| a.data.get((r0 / MR) * k * MR + pc * MR..).map_or(a.data.as_ptr(), |s| s.as_ptr()), MR, Bias::None, NO_FIN, c.as_mut_ptr(), ldc, 0..n.div_ceil(NR))
    };
}

/// `C (m × n, row stride ldc) = A · B` where A is given transposed:
/// value (i, p) at `at[p·ldat + i]` (the softmax-weighted scores of a block
/// of queries, one row per key), on the calling thread.
///
/// # Safety
/// `c` must be valid for writes at `i·ldc + j` for i < m, j < n (ldc ≥ n),
/// with nothing else accessing them meanwhile.
///
/// # Panics
/// When `at` is too short: it must hold `(k − 1)·ldat + 14·⌈m/14⌉` values
/// (whole tiles of rows are read; rows past m only feed discarded sums).
pub unsafe fn matmul_transposed_a_to(m: usize, at: &[f32], ldat: usize, b: &PackedB, c: *mut f32, ldc: usize) {
    let (k, n) = (b.k, b.n);
    if m == 0 || n == 0 {
        return;
    }
    assert!(ldat >= m.div_ceil(MR) * MR && (k == 0 || at.len() >= (k - 1) * ldat + m.div_ceil(MR) * MR), "A too short");
    // SAFETY: AVX-512F (a PackedB exists); A reads stay inside `at`
    // (checked above), the tiles inside C (the caller's promise).
    #[cfg(target_arch = "x86_64")]
    unsafe {
        // (With k = 0 nothing is read: the pointer may then be any.)
        depth_major(m, b, |pc, r0| at.get(pc * ldat + r0..).map_or(at.as_ptr(), |s| s.as_ptr()), ldat, Bias::None, NO_FIN, c, ldc, 0..n.div_ceil(NR))
    };
}

/// The tiles of `C (m × n) = A · B (+ bias) (+ R)` in column panels
/// `panels` on the calling thread, for an A already in depth-major order:
/// `a_at(p, r0)` points at A's value (r0, p) of a tile's first row r0 (a
/// multiple of 14); the tile's rows follow at stride 1, its depths at
/// stride `a_k`.
///
/// # Safety
/// AVX-512F; all 14 rows × the depths of every tile readable from
/// `a_at`; C valid for writes at `i·ldc + j`, i < m, j in the panels; R (if
/// any) readable there at `i·ldr + j`; the bias as long as its kind says.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
unsafe fn depth_major(m: usize, b: &PackedB, a_at: impl Fn(usize, usize) -> *const f32, a_k: usize, bias: Bias<'_>, fin: Fin, c: *mut f32, ldc: usize, panels: std::ops::Range<usize>) {
    let (k, n) = (b.k, b.n);
    let bf = b.floats();
    let mut pc = 0;
    loop {
        let kc = KC.min(k - pc);
        for jp in panels.clone() {
            let (j0, bp) = (jp * NR, &bf[jp * k * NR + pc * NR..][..kc * NR]);
            for r0 in (0..m).step_by(MR) {
                let init = Init::at(pc, bias, r0, j0);
                // SAFETY: as the function's contract.
                unsafe {
                    let fin = if pc + kc >= k { fin.at(r0, j0) } else { NO_FIN };
                    tile(kc, a_at(pc, r0), a_k, bp, c.add(r0 * ldc + j0), ldc, MR.min(m - r0), NR.min(n - j0), init, fin)
                };
            }
        }
        pc += kc;
        if pc >= k {
            break;
        }
    }
}

/// A raw pointer into C shared by threads that write disjoint parts of it.
#[derive(Clone, Copy)]
pub(super) struct SendPtr(pub(super) *mut f32);
// SAFETY: used only as described above.
unsafe impl Send for SendPtr {}
unsafe impl Sync for SendPtr {}
impl SendPtr {
    pub(super) fn get(self) -> *mut f32 {
        self.0
    }
}

/// Column panels `p0..p1` of C, all rows.
///
/// # Safety
/// AVX-512F; the shapes were checked by [`matmul`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
unsafe fn columns(m: usize, a: &[f32], lda: usize, b: &PackedB, bias: Bias<'_>, fin: Fin, c: *mut f32, ldc: usize, p0: usize, p1: usize, apack: &mut Vec<f32>) {
    let (k, n) = (b.k, b.n);
    let bf = b.floats();
    let mut pc = 0;
    loop {
        let kc = KC.min(k - pc);
        let mut ic = 0;
        while ic < m {
            let mc = MC.min(m - ic);
            let panels = mc.div_ceil(MR);
            // A's block copied into tile order (zero-padded last tile).
            if apack.len() < panels * kc * MR {
                apack.resize(panels * kc * MR, 0.0);
            }
            for pi in 0..panels {
                pack_panel(&a[(ic + pi * MR) * lda + pc..], lda, MR.min(mc - pi * MR), kc, &mut apack[pi * kc * MR..][..kc * MR]);
            }
            for jp in p0..p1 {
                let j0 = jp * NR;
                let cols = NR.min(n - j0);
                let bp = &bf[jp * k * NR + pc * NR..][..kc * NR];
                for pi in 0..panels {
                    let r0 = ic + pi * MR;
                    let rows = MR.min(m - r0);
                    let init = Init::at(pc, bias, r0, j0);
                    // The residual joins at the last depth block.
                    // SAFETY: the tile (rows × cols at r0, j0) lies inside C
                    // (and inside R).
                    unsafe {
                        let fin = if pc + kc >= k { fin.at(r0, j0) } else { NO_FIN };
                        tile(kc, apack[pi * kc * MR..][..kc * MR].as_ptr(), MR, bp, c.add(r0 * ldc + j0), ldc, rows, cols, init, fin)
                    };
                }
            }
            ic += mc;
        }
        pc += kc;
        if pc >= k {
            break;
        }
    }
}

/// `rows` (≤ 14) rows of `kc` values of A (row stride `lda`) into one
/// panel in tile order, `dst[p·14 + i]`, rows past `rows` as zeros. Written
/// depth by depth, so the stores run in order (row by row they jump a cache
/// line per value; `-- ops`, FF out 2048→512: 14.6 ms vs 15.3–15.9 ms).
fn pack_panel(a: &[f32], lda: usize, rows: usize, kc: usize, dst: &mut [f32]) {
    assert!(rows <= MR && dst.len() >= kc * MR && (rows == 0 || a.len() >= (rows - 1) * lda + kc));
    let mut src: [&[f32]; MR] = [&[]; MR];
    for (i, s) in src.iter_mut().enumerate().take(rows) {
        *s = &a[i * lda..][..kc];
    }
    if rows == MR {
        for (p, d) in dst.chunks_exact_mut(MR).take(kc).enumerate() {
            for i in 0..MR {
                // SAFETY: p < kc = src[i].len() (checked above).
                d[i] = unsafe { *src[i].get_unchecked(p) };
            }
        }
    } else {
        for (p, d) in dst.chunks_exact_mut(MR).take(kc).enumerate() {
            for i in 0..MR {
                d[i] = if i < rows { src[i][p] } else { 0.0 };
            }
        }
    }
}

/// How a tile's sums start.
#[derive(Clone, Copy)]
enum Init {
    Zero,
    /// From C (a later depth block).
    Add,
    /// From the bias of each column (`cols` values).
    Columns(*const f32),
    /// From the bias of each row (`rows` values).
    Rows(*const f32),
}

impl Init {
    /// How the tile at (r0, j0) starts in the depth block from `pc`: from
    /// C after the first block, else from the bias (or zero).
    fn at(pc: usize, bias: Bias<'_>, r0: usize, j0: usize) -> Init {
        if pc > 0 {
            return Init::Add;
        }
        match bias {
            Bias::None => Init::Zero,
            Bias::PerColumn(v) => Init::Columns(v[j0..].as_ptr()),
            Bias::PerRow(v) => Init::Rows(v[r0..].as_ptr()),
        }
    }
}

/// One `rows × cols` (≤ 14 × 32) tile of C over depth `kc`. A is stored
/// depth-major: value (i, p) at `a[p·a_k + i]` (`a_k` = 14 in tile
/// order); all 14 rows must be readable.
///
/// # Safety
/// AVX-512F; `a` holds the 14 × kc values as above, `b` `kc × 32`
/// (64-byte aligned rows); `c` points at a tile with `rows` rows of `cols`
/// writable floats, row stride `ldc`; the bias pointers hold `cols` /
/// `rows` values; `fin.resid` (a matrix added at the store) is a tile like C's.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
#[inline]
unsafe fn tile(kc: usize, a: *const f32, a_k: usize, b: &[f32], c: *mut f32, ldc: usize, rows: usize, cols: usize, init: Init, fin: Fin) {
    let m0: __mmask16 = if cols >= 16 { 0xffff } else { ((1u32 << cols) - 1) as u16 };
    let m1: __mmask16 = if cols >= 32 { 0xffff } else if cols > 16 { ((1u32 << (cols - 16)) - 1) as u16 } else { 0 };
    let mut acc = [[_mm512_setzero_ps(); 2]; MR];
    // SAFETY (all pointer reads and writes): within the bounds stated above.
    unsafe {
        match init {
            Init::Zero | Init::Add => {}
            Init::Columns(v) => {
                let (b0, b1) = (_mm512_maskz_loadu_ps(m0, v), _mm512_maskz_loadu_ps(m1, v.add(16)));
                for t in acc.iter_mut() {
                    *t = [b0, b1];
                }
            }
            Init::Rows(v) => {
                for (i, t) in acc.iter_mut().enumerate().take(rows) {
                    let r = _mm512_set1_ps(*v.add(i));
                    *t = [r, r];
                }
            }
        }
        let bp = b.as_ptr();
        for p in 0..kc {
            let b0 = _mm512_load_ps(bp.add(p * NR));
            let b1 = _mm512_load_ps(bp.add(p * NR + 16));
            for (i, t) in acc.iter_mut().enumerate() {
                let ai = _mm512_set1_ps(*a.add(p * a_k + i));
                t[0] = _mm512_fmadd_ps(ai, b0, t[0]);
                t[1] = _mm512_fmadd_ps(ai, b1, t[1]);
            }
        }
        let add = matches!(init, Init::Add);
        for (i, t) in acc.iter().enumerate().take(rows) {
            let ci = c.add(i * ldc);
            let (mut v0, mut v1) = (t[0], t[1]);
            if add {
                v0 = _mm512_add_ps(_mm512_maskz_loadu_ps(m0, ci), v0);
                v1 = _mm512_add_ps(_mm512_maskz_loadu_ps(m1, ci.add(16)), v1);
            }
            if let Some((r, ldr)) = fin.resid {
                let ri = r.add(i * ldr);
                v0 = _mm512_add_ps(_mm512_maskz_loadu_ps(m0, ri), v0);
                v1 = _mm512_add_ps(_mm512_maskz_loadu_ps(m1, ri.add(16)), v1);
            }
            if fin.relu {
                v0 = _mm512_max_ps(v0, _mm512_setzero_ps());
                v1 = _mm512_max_ps(v1, _mm512_setzero_ps());
            }
            _mm512_mask_storeu_ps(ci, m0, v0);
            _mm512_mask_storeu_ps(ci.add(16), m1, v1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(n: usize, seed: u32) -> Vec<f32> {
        (0..n).map(|i| (((i as u32).wrapping_mul(2_654_435_761).wrapping_add(seed) >> 8) as f32 / 16_777_216.0) - 0.5).collect()
    }

    /// C = A·B + bias in f64, the reference.
    fn reference(m: usize, k: usize, n: usize, a: &[f32], lda: usize, b_at: impl Fn(usize, usize) -> f32, bias: Bias<'_>) -> Vec<f64> {
        let mut c = vec![0f64; m * n];
        for i in 0..m {
            for j in 0..n {
                let mut s = match bias {
                    Bias::None => 0.0,
                    Bias::PerColumn(v) => v[j] as f64,
                    Bias::PerRow(v) => v[i] as f64,
                };
                for p in 0..k {
                    s += a[i * lda + p] as f64 * b_at(p, j) as f64;
                }
                c[i * n + j] = s;
            }
        }
        c
    }

    #[test]
    fn products_match_a_reference_on_edge_shapes() {
        if !available() {
            eprintln!("skipped: this CPU has no AVX-512F (the layers use candle's matmul)");
            return;
        }
        // Shapes around the tile (14 × 32), block (336 rows, depth 256) and
        // thread-split boundaries (1000 rows: blocks of rows per thread),
        // with padded strides.
        for &(m, k, n) in &[(1, 1, 1), (13, 7, 31), (14, 32, 32), (15, 257, 33), (337, 300, 70), (40, 513, 96), (3, 0, 5), (700, 64, 200), (1000, 40, 50)] {
            let (lda, ldc) = (k + 3, n + 5);
            let a = values(m * lda, 1);
            let w = values(n * (k + 2), 2);
            let bias_c = values(n, 3);
            let bias_r = values(m, 4);
            let pt = PackedB::new_transposed(&w, k + 2, n, k).unwrap();
            let br = values(k * (n + 1), 5);
            let pr = PackedB::new_rows(&br, n + 1, k, n).unwrap();
            let cases: [(&PackedB, Bias<'_>, Box<dyn Fn(usize, usize) -> f32>); 3] = [
                (&pt, Bias::PerColumn(&bias_c), Box::new(|p, j| w[j * (k + 2) + p])),
                (&pr, Bias::PerRow(&bias_r), Box::new(|p, j| br[p * (n + 1) + j])),
                (&pt, Bias::None, Box::new(|p, j| w[j * (k + 2) + p])),
            ];
            for (b, bias, at) in cases {
                let want = reference(m, k, n, &a, lda, at, bias);
                for parallel in [false, true] {
                    let mut c = vec![f32::NAN; (m - 1) * ldc + n];
                    matmul(m, &a, lda, b, bias, &mut c, ldc, parallel);
                    for i in 0..m {
                        for j in 0..n {
                            let (g, e) = (c[i * ldc + j] as f64, want[i * n + j]);
                            assert!((g - e).abs() <= 1e-5 * (1.0 + k as f64).sqrt(), "{m}×{k}×{n} at ({i}, {j}): {g} vs {e}");
                        }
                    }
                    // ReLU(the same plus a residual R (row stride n + 2)).
                    let ldr = n + 2;
                    let r = values((m - 1) * ldr + n, 6);
                    let mut c = vec![f32::NAN; (m - 1) * ldc + n];
                    // SAFETY: C holds m rows of stride ldc ≥ n.
                    let epi = Epilogue { residual: Some((&r, ldr)), relu: true };
                    unsafe { matmul_epilogue_to(m, &a, lda, b, bias, epi, c.as_mut_ptr(), ldc, parallel) };
                    for i in 0..m {
                        for j in 0..n {
                            let (g, e) = (c[i * ldc + j] as f64, (want[i * n + j] + r[i * ldr + j] as f64).max(0.0));
                            assert!((g - e).abs() <= 1e-5 * (1.0 + k as f64).sqrt(), "residual, {m}×{k}×{n} at ({i}, {j}): {g} vs {e}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn threads_do_not_change_the_result() {
        if !available() {
            eprintln!("skipped: this CPU has no AVX-512F");
            return;
        }
        let (m, k, n) = (100, 600, 130);
        let a = values(m * k, 7);
        let w = values(n * k, 8);
        let b = PackedB::new_transposed(&w, k, n, k).unwrap();
        let mut one = vec![0f32; m * n];
        matmul(m, &a, k, &b, Bias::None, &mut one, n, false);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let mut three = vec![0f32; m * n];
        pool.install(|| matmul(m, &a, k, &b, Bias::None, &mut three, n, true));
        assert!(one.iter().zip(&three).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}
