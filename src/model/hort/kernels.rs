//! The hot operations of the model as fused, multi-threaded CPU kernels
//! (candle custom ops): multi-head attention in blocks of queries on
//! AVX-512 CPUs ([`attention`]), the softmax over the last dimension, the
//! exact GELU ([`gelu_erf`]) and the GEGLU gate `a · GELU_erf(g)` over the
//! halves of the feed-forward projection.
//!
//! [`attention`] computes, per head and block of 64 queries, the scores
//! transposed (k·qᵀ, one row of 64 (+6 unused) per key, the keys packed once per head)
//! into a buffer that stays in the core's cache, their softmax down the
//! columns, and the product with the values reading that buffer in place,
//! written straight into the `(B, T, H·Dh)` output (all products by
//! [`super::gemm`]). Divergences from the reference: the same arithmetic
//! in another order (block sums); the 1/√Dh scale applied to q rather than
//! to the scores, and the division by the softmax's sum applied to the
//! 64 outputs of a query rather than to its S probabilities. The scores of
//! a whole head are never stored (16.8 MB per head for 2049 tokens).
//!
//! The softmax's exponential is a polynomial (Cephes' expf scheme:
//! 2ⁿ·p(r), |relative error| < 2e-7), written so the compiler vectorises
//! it (and as AVX-512 code, the same scheme with fused multiply-adds); candle's
//! generic path calls libm per element and was the largest single cost of
//! the decoder (153 ms of ~490 ms per block, `cargo bench --bench
//! hort_model -- ops`). The GELU's erf: on AVX-512 CPUs Abramowitz &
//! Stegun 7.1.26 (|error| ≤ 1.5e-7), elsewhere candle's own.

use super::gemm::{self, PackedA, PackedB, SendPtr};
use candle_core::{CpuStorage, CustomOp1, CustomOp3, Layout, Result, Shape, Tensor};
use rayon::prelude::*;

/// exp(x) for x ≤ 0 (softmax arguments after the max shift); 0 below −87.
#[inline(always)]
fn exp_neg(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // Round to nearest by the 1.5·2²³ trick (plain adds, so the loop
    // vectorises on baseline x86-64, where `f32::round` is a libm call).
    const MAGIC: f32 = 12_582_912.0;
    let x = x.max(-87.0);
    let n = (x * LOG2E + MAGIC) - MAGIC;
    let r = x - n * LN2_HI - n * LN2_LO;
    let p = ((((1.987_569_1e-4 * r + 1.398_199_9e-3) * r + 8.333_452e-3) * r + 4.166_579_6e-2) * r + 1.666_666_5e-1) * r + 0.5;
    let e = p * r * r + r + 1.0;
    e * f32::from_bits(((n as i32 + 127) as u32) << 23)
}

/// Softmax of one row, in place.
fn softmax_in_place(o: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if gemm::available() {
        // SAFETY: AVX-512F is present.
        let inv = 1.0 / unsafe { simd::exp_shifted(o) };
        o.iter_mut().for_each(|v| *v *= inv);
        return;
    }
    // Eight independent lanes for the max and the sum, so that the
    // reductions vectorise; the exponentials are a separate loop.
    let mut m8 = [f32::NEG_INFINITY; 8];
    let chunks = o.chunks_exact(8);
    let tail = chunks.remainder();
    for c in chunks {
        for k in 0..8 {
            m8[k] = if c[k] > m8[k] { c[k] } else { m8[k] };
        }
    }
    let m = tail.iter().chain(m8.iter()).copied().fold(f32::NEG_INFINITY, f32::max);
    for oi in o.iter_mut() {
        *oi = exp_neg(*oi - m);
    }
    let mut s8 = [0f32; 8];
    let chunks = o.chunks_exact(8);
    let tail: f32 = chunks.remainder().iter().sum();
    for c in chunks {
        for k in 0..8 {
            s8[k] += c[k];
        }
    }
    let inv = 1.0 / (s8.iter().sum::<f32>() + tail);
    for oi in o.iter_mut() {
        *oi *= inv;
    }
}

pub(super) fn contiguous_f32<'a>(s: &'a CpuStorage, l: &Layout, op: &str) -> Result<&'a [f32]> {
    let (a, b) = l.contiguous_offsets().ok_or_else(|| candle_core::Error::Msg(format!("{op}: input must be contiguous")))?;
    match s {
        CpuStorage::F32(v) => Ok(&v[a..b]),
        _ => candle_core::bail!("{op}: f32 only"),
    }
}

/// The values of a `(B, T, D)` tensor whose rows are contiguous and evenly
/// spaced (a contiguous tensor, or a narrow of its last dimension): the
/// slice from the first element, and the row stride.
fn strided_rows<'a>(s: &'a CpuStorage, l: &Layout, op: &str) -> Result<(&'a [f32], usize)> {
    let (dims, st) = (l.dims(), l.stride());
    if !row_strided(dims, st) {
        candle_core::bail!("{op}: rows must be contiguous and evenly spaced, got {dims:?} with strides {st:?}");
    }
    match s {
        CpuStorage::F32(v) => Ok((&v[l.start_offset()..], st[1])),
        _ => candle_core::bail!("{op}: f32 only"),
    }
}

fn row_strided(dims: &[usize], st: &[usize]) -> bool {
    dims.len() == 3 && st[2] == 1 && st[1] >= dims[2] && (dims[0] <= 1 || st[0] == dims[1] * st[1])
}

/// A vector of `len` floats that `fill` writes in full (every element),
/// without zeroing it first (the outputs are tens of MB per call).
fn filled(len: usize, fill: impl FnOnce(&mut [std::mem::MaybeUninit<f32>])) -> Vec<f32> {
    let mut v = Vec::with_capacity(len);
    fill(&mut v.spare_capacity_mut()[..len]);
    // SAFETY: `fill` initialised the first `len` elements (the contract
    // above; its callers write each output element once).
    unsafe { v.set_len(len) };
    v
}

struct Softmax;

impl CustomOp1 for Softmax {
    fn name(&self) -> &'static str {
        "hort-softmax-last-dim"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = contiguous_f32(s, l, self.name())?;
        let d = *l.dims().last().unwrap_or(&1);
        let mut out = vec![0f32; x.len()];
        out.par_chunks_mut(d).zip(x.par_chunks(d)).for_each(|(o, r)| {
            o.copy_from_slice(r);
            softmax_in_place(o);
        });
        Ok((CpuStorage::F32(out), l.shape().clone()))
    }
}

struct Geglu;

impl CustomOp1 for Geglu {
    fn name(&self) -> &'static str {
        "hort-geglu"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = contiguous_f32(s, l, self.name())?;
        let dims = l.dims();
        let d = *dims.last().unwrap_or(&0);
        let h = d / 2;
        let out = filled(x.len() / 2, |out| {
            out.par_chunks_mut(h.max(1)).zip(x.par_chunks(d.max(1))).for_each(|(o, r)| {
                let (a, g) = r.split_at(h);
                #[cfg(target_arch = "x86_64")]
                if gemm::available() {
                    // SAFETY: AVX-512F is present.
                    unsafe { simd::gelu_erf(o, g, Some(a)) };
                    return;
                }
                for ((oi, &ai), &gi) in o.iter_mut().zip(a).zip(g) {
                    // candle's GELU_erf formula for f32, unchanged.
                    oi.write(ai * ((candle_core::cpu::erf::erf_f32(gi * std::f32::consts::FRAC_1_SQRT_2) + 1.0) * 0.5 * gi));
                }
            })
        });
        let mut od = dims.to_vec();
        if let Some(last) = od.last_mut() {
            *last = h;
        }
        Ok((CpuStorage::F32(out), Shape::from(od)))
    }
}

/// Queries per block of the fused attention: two whole 32-column panels
/// of the scores product (56, four 14-row tiles of the value product,
/// wasted 8 of 64 columns in the scores; 64 measured 42.7–61.1 vs
/// 53.0–62.8 ms for the self-attention in `-- ops`); 70 × 2049 scores
/// (574 KB) stay in the core's L2 cache.
const ATTENTION_ROWS: usize = 64;
/// Row length of the transposed scores: whole register tiles of queries
/// for the value product (which reads, and discards, rows up to there).
const SCORES_LD: usize = ATTENTION_ROWS.div_ceil(gemm::TILE_ROWS) * gemm::TILE_ROWS;

struct Attention {
    heads: usize,
    /// Factor applied to q first (1/√Dh; 1 when the projection applied it).
    q_scale: f32,
}

impl CustomOp3 for Attention {
    fn name(&self) -> &'static str {
        "hort-attention"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout, s3: &CpuStorage, l3: &Layout) -> Result<(CpuStorage, Shape)> {
        let ((q, lq), (k, lk), (v, lv)) = (strided_rows(s1, l1, self.name())?, strided_rows(s2, l2, self.name())?, strided_rows(s3, l3, self.name())?);
        let (b, t, hd) = l1.shape().dims3()?;
        let s = l2.shape().dims3()?.1;
        if l2.shape().dims3()? != (b, s, hd) || l3.shape().dims3()? != (b, s, hd) || hd % self.heads != 0 {
            candle_core::bail!("{}: shapes {:?}, {:?}, {:?} with {} heads", self.name(), l1.shape(), l2.shape(), l3.shape(), self.heads);
        }
        let (h, dh) = (self.heads, hd / self.heads);
        // The scaled queries, contiguous (B·T rows of hd), unless the scale
        // is 1 (then q is read in place, row stride lq).
        let (qs, lqs) = if self.q_scale == 1.0 {
            (std::borrow::Cow::Borrowed(q), lq)
        } else {
            let mut qs = Vec::with_capacity(b * t * hd);
            for r in 0..b * t {
                qs.extend(q[r * lq..r * lq + hd].iter().map(|x| x * self.q_scale));
            }
            (std::borrow::Cow::Owned(qs), hd)
        };
        // Keys and values of every (sample, head), packed once.
        let packed: Vec<(PackedA, PackedB)> = (0..b * h)
            .into_par_iter()
            .map(|bh| {
                let (bi, hi) = (bh / h, bh % h);
                let ka = PackedA::new(&k[bi * s * lk + hi * dh..], lk, s, dh);
                let vp = PackedB::new_rows(&v[bi * s * lv + hi * dh..], lv, s, dh);
                ka.zip(vp).ok_or_else(|| candle_core::Error::Msg("hort-attention needs AVX-512F".into()))
            })
            .collect::<Result<_>>()?;
        let blocks = t.div_ceil(ATTENTION_ROWS);
        // Every (sample, head, block) task writes its rows × dh outputs in
        // full, so the buffer is not zeroed first.
        let out = gemm::output_buffer(b * t * hd, |optr| {
            let optr = SendPtr(optr);
            (0..b * h * blocks).into_par_iter().for_each_init(Vec::new, |scores, task| {
                let (bh, blk) = (task / blocks, task % blocks);
                let (bi, hi) = (bh / h, bh % h);
                let r0 = blk * ATTENTION_ROWS;
                let rows = ATTENTION_ROWS.min(t - r0);
                let (ka, vp) = &packed[bh];
                let at = (bi * t + r0) * hd + hi * dh;
                // The scores transposed, one row of 64 queries per key (k·qᵀ):
                // the layout the value product reads as its left-hand side
                // without a copy.
                let qb = PackedB::new_transposed(&qs[(bi * t + r0) * lqs + hi * dh..], lqs, rows, dh).expect("AVX-512F was detected");
                scores.resize(s * SCORES_LD, 0.0);
                gemm::matmul_packed(ka, &qb, scores, SCORES_LD);
                // The softmax's exponentials per query (down the columns); its
                // division by the sum is applied to the query's 64 outputs
                // instead of to its S probabilities (the same value up to
                // rounding).
                let mut inv = [0f32; ATTENTION_ROWS];
                // SAFETY: AVX-512F is present (a PackedB exists only then).
                #[cfg(target_arch = "x86_64")]
                unsafe {
                    simd::exp_shifted_columns(scores, SCORES_LD, s, rows, &mut inv)
                };
                for v in inv.iter_mut() {
                    *v = 1.0 / *v;
                }
                // SAFETY: this task alone touches rows r0..r0+rows, columns
                // hi·dh..(hi+1)·dh of `out` (row stride hd), all inside it;
                // `scores` holds s rows of SCORES_LD.
                unsafe {
                    let o = optr.get().add(at);
                    gemm::matmul_transposed_a_to(rows, scores, SCORES_LD, vp, o, hd);
                    for (i, &iv) in inv.iter().enumerate().take(rows) {
                        for j in 0..dh {
                            *o.add(i * hd + j) *= iv;
                        }
                    }
                }
            });
        });
        Ok((CpuStorage::F32(out), Shape::from((b, t, hd))))
    }
}

/// Multi-head scaled dot-product attention on `(B, T, H·Dh)` queries and
/// `(B, S, H·Dh)` keys and values, fused per block of queries (AVX-512F
/// only: check [`gemm::available`]).
///
/// The three may be column ranges of one tensor (a fused q/k/v product):
/// rows need only be contiguous and evenly spaced, nothing is copied then.
///
/// `q_scale` multiplies the queries first: 1/√Dh, or 1 when the query
/// projection already applied it (see [`super::layers::attention`]).
pub fn attention(q: &Tensor, k: &Tensor, v: &Tensor, heads: usize, q_scale: f32) -> Result<Tensor> {
    let rows = |t: &Tensor| if row_strided(t.dims(), t.stride()) { Ok(t.clone()) } else { t.contiguous() };
    rows(q)?.apply_op3_no_bwd(&rows(k)?, &rows(v)?, &Attention { heads, q_scale })
}

struct GeluErf;

impl CustomOp1 for GeluErf {
    fn name(&self) -> &'static str {
        "hort-gelu-erf"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = contiguous_f32(s, l, self.name())?;
        #[cfg(target_arch = "x86_64")]
        // SAFETY: called only where AVX-512F is present (see `gelu_erf`).
        let out = filled(x.len(), |out| out.par_chunks_mut(4096).zip(x.par_chunks(4096)).for_each(|(o, g)| unsafe { simd::gelu_erf(o, g, None) }));
        #[cfg(not(target_arch = "x86_64"))]
        let out: Vec<f32> = candle_core::bail!("{}: AVX-512F only", self.name());
        Ok((CpuStorage::F32(out), l.shape().clone()))
    }
}

/// The exact (erf) GELU, `x · (1 + erf(x/√2)) / 2`: on AVX-512 CPUs the
/// vector kernel (erf by Abramowitz & Stegun 7.1.26, |error| ≤ 1.5e-7, a
/// divergence from PyTorch's erff of that size), elsewhere candle's.
pub fn gelu_erf(x: &Tensor) -> Result<Tensor> {
    if gemm::available() && x.dtype() == candle_core::DType::F32 {
        return x.contiguous()?.apply_op1_no_bwd(&GeluErf);
    }
    x.gelu_erf()
}

/// Softmax over the last dimension (f32, CPU).
pub fn softmax_last_dim(x: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op1_no_bwd(&Softmax)
}

/// `a · GELU_erf(g)` where `a` and `g` are the first and second halves of
/// the last dimension (f32, CPU).
pub fn geglu(x: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op1_no_bwd(&Geglu)
}

/// For each of the first `cols` columns of the `rows × ld` matrix `m`:
/// replaces each value v by exp(v − max of its column) and writes the
/// column's sum of them to `sums` (a softmax down the columns, before the
/// division).
pub(super) fn exp_shifted_columns(m: &mut [f32], ld: usize, rows: usize, cols: usize, sums: &mut [f32]) {
    assert!(cols <= ld && sums.len() >= cols && m.len() >= rows * ld);
    #[cfg(target_arch = "x86_64")]
    if gemm::available() {
        // SAFETY: AVX-512F is present.
        unsafe { simd::exp_shifted_columns(m, ld, rows, cols, sums) };
        return;
    }
    for c in 0..cols {
        let mx = (0..rows).map(|r| m[r * ld + c]).fold(f32::NEG_INFINITY, f32::max);
        let mut sum = 0.0;
        for r in 0..rows {
            let e = exp_neg(m[r * ld + c] - mx);
            m[r * ld + c] = e;
            sum += e;
        }
        sums[c] = sum;
    }
}

#[cfg(target_arch = "x86_64")]
mod simd {
    //! AVX-512F versions of the element-wise maths (16 lanes; masked tails).
    use std::arch::x86_64::*;

    /// [`super::exp_neg`] on 16 lanes with fused multiply-adds and
    /// `scalef` for the 2ⁿ factor (14 instructions instead of 26): the same
    /// scheme and coefficients, rounded differently (within a few units in
    /// the last place of the scalar version; test).
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn exp_neg16(x: __m512) -> __m512 {
        let c = _mm512_set1_ps;
        let x = _mm512_max_ps(x, c(-87.0));
        let n = _mm512_sub_ps(_mm512_fmadd_ps(x, c(std::f32::consts::LOG2_E), c(12_582_912.0)), c(12_582_912.0));
        let r = _mm512_fnmadd_ps(n, c(-2.121_944_4e-4), _mm512_fnmadd_ps(n, c(0.693_359_4), x));
        let mut p = c(1.987_569_1e-4);
        for k in [1.398_199_9e-3, 8.333_452e-3, 4.166_579_6e-2, 1.666_666_5e-1, 0.5] {
            p = _mm512_fmadd_ps(p, r, c(k));
        }
        let e = _mm512_add_ps(_mm512_fmadd_ps(p, _mm512_mul_ps(r, r), r), c(1.0));
        _mm512_scalef_ps(e, n)
    }

    /// Replaces each value v of `row` by exp(v − max(row)); returns their sum.
    #[target_feature(enable = "avx512f")]
    pub(super) fn exp_shifted(row: &mut [f32]) -> f32 {
        let n = row.len();
        let p = row.as_mut_ptr();
        let tail: __mmask16 = ((1u32 << (n % 16)) - 1) as u16;
        let full = n - n % 16;
        // SAFETY (loads and stores): full vectors at i + 16 ≤ n, then the
        // masked tail of n mod 16 values.
        unsafe {
            let mut m = _mm512_set1_ps(f32::NEG_INFINITY);
            for i in (0..full).step_by(16) {
                m = _mm512_max_ps(m, _mm512_loadu_ps(p.add(i)));
            }
            m = _mm512_mask_max_ps(m, tail, m, _mm512_maskz_loadu_ps(tail, p.add(full)));
            let m = _mm512_set1_ps(_mm512_reduce_max_ps(m));
            let mut sum = _mm512_setzero_ps();
            for i in (0..full).step_by(16) {
                let e = exp_neg16(_mm512_sub_ps(_mm512_loadu_ps(p.add(i)), m));
                _mm512_storeu_ps(p.add(i), e);
                sum = _mm512_add_ps(sum, e);
            }
            let e = exp_neg16(_mm512_sub_ps(_mm512_maskz_loadu_ps(tail, p.add(full)), m));
            _mm512_mask_storeu_ps(p.add(full), tail, e);
            sum = _mm512_mask_add_ps(sum, tail, sum, e);
            _mm512_reduce_add_ps(sum)
        }
    }

    /// For each of the first `cols` columns of the `rows × ld` matrix `m`:
    /// replaces each value v by exp(v − max of its column) and writes the
    /// column's sum of them to `sums`.
    #[target_feature(enable = "avx512f")]
    pub(super) fn exp_shifted_columns(m: &mut [f32], ld: usize, rows: usize, cols: usize, sums: &mut [f32]) {
        assert!(cols <= ld && sums.len() >= cols && m.len() >= rows * ld);
        let p = m.as_mut_ptr();
        for c0 in (0..cols).step_by(16) {
            let k: __mmask16 = if cols - c0 >= 16 { 0xffff } else { ((1u32 << (cols - c0)) - 1) as u16 };
            // SAFETY (loads and stores): row r, columns c0.. masked to cols.
            unsafe {
                let mut mx = _mm512_set1_ps(f32::NEG_INFINITY);
                for r in 0..rows {
                    mx = _mm512_mask_max_ps(mx, k, mx, _mm512_maskz_loadu_ps(k, p.add(r * ld + c0)));
                }
                let mut sum = _mm512_setzero_ps();
                for r in 0..rows {
                    let e = exp_neg16(_mm512_sub_ps(_mm512_maskz_loadu_ps(k, p.add(r * ld + c0)), mx));
                    _mm512_mask_storeu_ps(p.add(r * ld + c0), k, e);
                    sum = _mm512_mask_add_ps(sum, k, sum, e);
                }
                _mm512_mask_storeu_ps(sums.as_mut_ptr().add(c0), k, sum);
            }
        }
    }

    /// erf on 16 lanes (Abramowitz & Stegun 7.1.26, |error| ≤ 1.5e-7).
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn erf16(x: __m512) -> __m512 {
        let c = _mm512_set1_ps;
        let sign = _mm512_and_si512(_mm512_castps_si512(x), _mm512_set1_epi32(i32::MIN));
        let ax = _mm512_abs_ps(x);
        let t = _mm512_div_ps(c(1.0), _mm512_add_ps(c(1.0), _mm512_mul_ps(c(0.327_591_1), ax)));
        let mut p = c(1.061_405_429);
        for k in [-1.453_152_027, 1.421_413_741, -0.284_496_736, 0.254_829_592] {
            p = _mm512_add_ps(_mm512_mul_ps(p, t), c(k));
        }
        p = _mm512_mul_ps(p, t);
        let y = _mm512_sub_ps(c(1.0), _mm512_mul_ps(p, exp_neg16(_mm512_sub_ps(_mm512_setzero_ps(), _mm512_mul_ps(ax, ax)))));
        _mm512_castsi512_ps(_mm512_or_si512(_mm512_castps_si512(y), sign))
    }

    /// `out = a · GELU_erf(g)` (`a` = 1 when `None`), element-wise; every
    /// element of `out` (up to the inputs' length) is written.
    #[target_feature(enable = "avx512f")]
    pub(super) fn gelu_erf(out: &mut [std::mem::MaybeUninit<f32>], g: &[f32], a: Option<&[f32]>) {
        let n = out.len().min(g.len()).min(a.map_or(usize::MAX, |a| a.len()));
        let c = _mm512_set1_ps;
        let mut i = 0;
        // SAFETY (loads and stores): at i + 16 ≤ n, then masked to n − i.
        unsafe {
            while i < n {
                let k: __mmask16 = if n - i >= 16 { 0xffff } else { ((1u32 << (n - i)) - 1) as u16 };
                let gv = _mm512_maskz_loadu_ps(k, g.as_ptr().add(i));
                let e = erf16(_mm512_mul_ps(gv, c(std::f32::consts::FRAC_1_SQRT_2)));
                let mut y = _mm512_mul_ps(_mm512_mul_ps(_mm512_add_ps(e, c(1.0)), c(0.5)), gv);
                if let Some(a) = a {
                    y = _mm512_mul_ps(_mm512_maskz_loadu_ps(k, a.as_ptr().add(i)), y);
                }
                _mm512_mask_storeu_ps(out.as_mut_ptr().add(i) as *mut f32, k, y);
                i += 16;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    #[test]
    fn exp_is_accurate_on_the_softmax_range() {
        let mut worst = 0f64;
        for i in 0..200_000 {
            let x = -(i as f32) * 87.0 / 200_000.0;
            let want = (x as f64).exp();
            let got = exp_neg(x) as f64;
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 2e-7, "relative error {worst}");
        assert_eq!(exp_neg(0.0), 1.0);
        assert!(exp_neg(-1000.0) < 1e-37);
    }

    #[test]
    fn vector_maths_match_the_scalar_maths() {
        if !gemm::available() {
            eprintln!("skipped: this CPU has no AVX-512F");
            return;
        }
        #[cfg(target_arch = "x86_64")]
        {
            // exp: the scalar scheme with fused multiply-adds, as accurate
            // (relative error < 2e-7 on the whole softmax range, as the
            // scalar test) and within 2e-7 of the scalar version.
            let row: Vec<f32> = (0..200_001).map(|i| -(i as f32) * 87.0 / 200_000.0).collect();
            let mut v = row.clone();
            // SAFETY: AVX-512F is present.
            let sum = unsafe { simd::exp_shifted(&mut v) };
            for (g, &x) in v.iter().zip(&row) {
                let want = (x as f64).exp();
                assert!(((*g as f64 - want) / want).abs() < 2e-7, "exp({x}) = {g}, want {want}");
                let s = exp_neg(x) as f64;
                assert!(((*g as f64 - s) / s).abs() < 2e-7, "exp({x}) = {g}, scalar {s}");
            }
            let want: f64 = v.iter().map(|&e| e as f64).sum();
            assert!((sum as f64 - want).abs() <= 1e-5 * want, "{sum} vs {want}");
            // GELU: within the erf approximation's 1.5e-7 (plus f32 rounding).
            let g: Vec<f32> = (0..4001).map(|i| (i as f32 - 2000.0) / 250.0).collect();
            let mut out = vec![0f32; g.len()];
            // SAFETY: AVX-512F is present.
            let mut raw = vec![std::mem::MaybeUninit::<f32>::uninit(); g.len()];
            unsafe { simd::gelu_erf(&mut raw, &g, None) };
            // SAFETY: gelu_erf wrote every element.
            for (o, r) in out.iter_mut().zip(&raw) {
                *o = unsafe { r.assume_init() };
            }
            for (&o, &x) in out.iter().zip(&g) {
                let want = 0.5 * x as f64 * (1.0 + candle_core::cpu::erf::erf_f64(x as f64 / std::f64::consts::SQRT_2));
                assert!((o as f64 - want).abs() <= 2.5e-7 * (1.0 + x.abs() as f64), "gelu({x}) = {o}, want {want}");
            }
        }
    }

    #[test]
    fn fused_attention_matches_candle_matmuls() {
        if !gemm::available() {
            eprintln!("skipped: this CPU has no AVX-512F (attention runs unfused)");
            return;
        }
        let dev = Device::Cpu;
        let vals = |n: usize, seed: usize| -> Vec<f32> { (0..n).map(|i| (((i * 7919 + seed * 104_729) % 2003) as f32 / 2003.0 - 0.5) * 4.0).collect() };
        // Two samples, 3 heads of 8; T crosses a 64-row block, S a 32-column panel.
        let (b, t, s, h, dh) = (2, 71, 37, 3, 8);
        let q = Tensor::from_vec(vals(b * t * h * dh, 1), (b, t, h * dh), &dev).unwrap();
        let k = Tensor::from_vec(vals(b * s * h * dh, 2), (b, s, h * dh), &dev).unwrap();
        let v = Tensor::from_vec(vals(b * s * h * dh, 3), (b, s, h * dh), &dev).unwrap();
        let sc = 1.0 / (dh as f32).sqrt();
        let got = attention(&q, &k, &v, h, sc).unwrap();
        let want = super::super::layers::unfused_attention(&q, &k, &v, h, sc).unwrap();
        assert_eq!(got.dims(), want.dims());
        let e = (&got - &want).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap();
        assert!(e < 1e-5, "{e}");
        // Queries scaled beforehand and read in place from a column range
        // of a wider tensor (as after a fused q/k/v product).
        let wide = Tensor::cat(&[&(&q * sc as f64).unwrap(), &q], 2).unwrap();
        let pre = attention(&wide.narrow(2, 0, h * dh).unwrap(), &k, &v, h, 1.0).unwrap();
        let e = (pre - &want).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap();
        assert!(e < 1e-5, "prescaled: {e}");
    }

    #[test]
    fn kernels_match_candle() {
        let dev = Device::Cpu;
        // Deterministic inputs spread over about ±3.
        let v: Vec<f32> = (0..3 * 5 * 64).map(|i| ((i * 7919 % 1000) as f32 / 1000.0 - 0.5) * 6.0).collect();
        let x = Tensor::from_vec(v, (3, 5, 64), &dev).unwrap();
        let a = softmax_last_dim(&x).unwrap();
        let b = candle_nn::ops::softmax_last_dim(&x).unwrap();
        let e = (a - b).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap();
        assert!(e < 1e-6, "{e}");
        let g = geglu(&x).unwrap();
        let want = (x.narrow(2, 0, 32).unwrap() * x.narrow(2, 32, 32).unwrap().gelu_erf().unwrap()).unwrap();
        let e = (g - want).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap();
        if gemm::available() {
            // The vector erf (|error| ≤ 1.5e-7) against candle's, times |a| ≤ 3.
            assert!(e < 2e-6, "{e}");
        } else {
            assert_eq!(e, 0.0);
        }
    }
}
