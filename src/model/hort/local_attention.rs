//! The skip-transformer's local attention (model.md §2.6 (b)) fused per
//! block of points on AVX-512 CPUs: for every point i and each of its k
//! nearest neighbours j, the position encoding
//! `pe = pos_mlp(pos_i − pos_j)`, the attention logits
//! `attn_mlp((q_i − k_j) + pe)`, their softmax over the neighbours per
//! channel, and the weighted sum `Σ_j softmax · (v_i + pe)`.
//!
//! The reference (and [`super::snowflake`]'s portable path) builds each of
//! these as a `(C, n, k)` tensor: up to 256 × 4,874 × 16 floats (80 MB) per
//! intermediate in the second stage, each a separate pass over memory on
//! one thread. Here a block of 16 points (256 point–neighbour rows) goes
//! through the whole chain while it stays in the core's cache, blocks are
//! shared out to the threads, and the rows are point-major (row = (i, j),
//! columns = channels), so every 1×1 convolution is a product with a
//! weight packed once at load time ([`super::gemm`]).
//!
//! Divergences from the reference (same arithmetic up to rounding): the
//! eval-mode BatchNorms are folded into the convolutions before them
//! (`s·(W·x + b) + t` = `(s·W)·x + (s·b + t)`), the products sum in
//! [`super::gemm`]'s order, and the softmax's division by its sum is applied
//! to the weighted sum of a channel rather than to its k probabilities.

use super::gemm::{self, Bias, PackedB};
use super::layers::{BatchNormEval, Conv1x1};
use candle_core::Result;
use rayon::prelude::*;

/// Points per unit of work: with 16 neighbours, 256 rows, whose largest
/// intermediate (256 rows × 256 channels, 256 KB) stays in L2.
const POINTS: usize = 16;

/// A 1×1 convolution (optionally followed by an eval BatchNorm, folded in)
/// as a product with its packed transposed weight: `y = x·Wᵀ + b` on
/// point-major rows.
struct Dense {
    w: PackedB,
    b: Vec<f32>,
}

impl Dense {
    fn new(conv: &Conv1x1, bn: Option<&BatchNormEval>) -> Result<Option<Self>> {
        let (mut w, mut b, out, inp) = conv.weight_and_bias()?;
        if let Some(bn) = bn {
            let (s, t) = bn.scale_and_shift()?;
            if s.len() != out {
                candle_core::bail!("local attention: BatchNorm of {} channels after a convolution of {out}", s.len());
            }
            for o in 0..out {
                w[o * inp..][..inp].iter_mut().for_each(|x| *x *= s[o]);
                b[o] = b[o] * s[o] + t[o];
            }
        }
        Ok(PackedB::new_transposed(&w, inp, out, inp).map(|w| Dense { w, b }))
    }

    /// `y (rows × out) = x (rows × in) · Wᵀ + b`, then ReLU when `relu`
    /// (applied by the product as it stores), on the calling thread.
    fn apply(&self, rows: usize, x: &[f32], y: &mut [f32], relu: bool) {
        let n = self.w.n();
        assert!(y.len() >= rows * n, "output too short");
        let epi = gemm::Epilogue { residual: None, relu };
        // SAFETY: y holds rows × n values (checked above), borrowed mutably.
        unsafe { gemm::matmul_epilogue_to(rows, x, self.w.k(), &self.w, Bias::PerColumn(&self.b), epi, y.as_mut_ptr(), n, false) };
    }
}

/// The packed weights of one skip-transformer's `pos_mlp` and `attn_mlp`.
pub struct LocalAttention {
    pos_0: Dense,
    pos_3: Dense,
    attn_0: Dense,
    attn_3: Dense,
}

impl std::fmt::Debug for LocalAttention {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "LocalAttention(dim {}, hidden {})", self.pos_3.w.n(), self.attn_0.w.n())
    }
}

/// Scratch buffers of one thread (one block of points).
#[derive(Default)]
struct Scratch {
    rel: Vec<f32>,
    hidden: Vec<f32>,
    pe: Vec<f32>,
    logits_in: Vec<f32>,
    wide: Vec<f32>,
    logits: Vec<f32>,
    sums: Vec<f32>,
}

impl LocalAttention {
    /// Packs `pos_mlp` = (conv 3 → h, BN, ReLU, conv h → d) and `attn_mlp` =
    /// (conv d → 4d, BN, ReLU, conv 4d → d); `None` without AVX-512 (the
    /// caller then runs the reference's tensor ops).
    pub fn new(pos_0: &Conv1x1, pos_bn: &BatchNormEval, pos_3: &Conv1x1, attn_0: &Conv1x1, attn_bn: &BatchNormEval, attn_3: &Conv1x1) -> Result<Option<Self>> {
        if !gemm::available() {
            return Ok(None);
        }
        let (Some(pos_0), Some(pos_3), Some(attn_0), Some(attn_3)) =
            (Dense::new(pos_0, Some(pos_bn))?, Dense::new(pos_3, None)?, Dense::new(attn_0, Some(attn_bn))?, Dense::new(attn_3, None)?)
        else {
            return Ok(None);
        };
        let d = pos_3.w.n();
        if pos_0.w.k() != 3 || pos_3.w.k() != pos_0.w.n() || attn_0.w.k() != d || attn_3.w.k() != attn_0.w.n() || attn_3.w.n() != d {
            candle_core::bail!("local attention: inconsistent widths");
        }
        Ok(Some(LocalAttention { pos_0, pos_3, attn_0, attn_3 }))
    }

    /// Width of q, k, v and the output.
    pub fn dim(&self) -> usize {
        self.pos_3.w.n()
    }

    /// `pos` (n points), `q`, `k`, `v` point-major `(n, d)`, `idx` the
    /// `(n, kk)` neighbour indices → the aggregated values `(n, d)`,
    /// point-major. Threads take blocks of [`POINTS`] points; each output
    /// value is computed by one thread in a fixed order (deterministic).
    #[allow(clippy::too_many_arguments)]
    pub fn forward(&self, pos: &[[f32; 3]], q: &[f32], k: &[f32], v: &[f32], idx: &[u32], kk: usize) -> Result<Vec<f32>> {
        let (n, d) = (pos.len(), self.dim());
        let (h, w) = (self.pos_0.w.n(), self.attn_0.w.n());
        if q.len() != n * d || k.len() != n * d || v.len() != n * d || idx.len() != n * kk || kk == 0 || idx.iter().any(|&j| j as usize >= n) {
            candle_core::bail!("local attention: inputs do not match {n} points × {d} channels × {kk} neighbours");
        }
        let mut out = vec![0f32; n * d];
        out.par_chunks_mut(POINTS * d).enumerate().for_each_init(Scratch::default, |s, (bi, o)| {
            let i0 = bi * POINTS;
            let pts = o.len() / d;
            let rows = pts * kk;
            let nb = &idx[i0 * kk..][..rows];
            s.rel.clear();
            for (r, &j) in nb.iter().enumerate() {
                let (a, b) = (pos[i0 + r / kk], pos[j as usize]);
                s.rel.extend_from_slice(&[a[0] - b[0], a[1] - b[1], a[2] - b[2]]);
            }
            s.hidden.resize(rows * h, 0.0);
            s.pe.resize(rows * d, 0.0);
            s.logits_in.resize(rows * d, 0.0);
            s.wide.resize(rows * w, 0.0);
            s.logits.resize(rows * d, 0.0);
            s.sums.resize(d, 0.0);
            self.pos_0.apply(rows, &s.rel, &mut s.hidden, true);
            self.pos_3.apply(rows, &s.hidden, &mut s.pe, false);
            // (q_i − k_j) + pe, in the reference's order.
            for (r, &j) in nb.iter().enumerate() {
                let (qi, kj) = (&q[(i0 + r / kk) * d..][..d], &k[j as usize * d..][..d]);
                let (pe, t) = (&s.pe[r * d..][..d], &mut s.logits_in[r * d..][..d]);
                for c in 0..d {
                    t[c] = (qi[c] - kj[c]) + pe[c];
                }
            }
            self.attn_0.apply(rows, &s.logits_in, &mut s.wide, true);
            self.attn_3.apply(rows, &s.wide, &mut s.logits, false);
            for (p, op) in o.chunks_mut(d).enumerate() {
                let block = &mut s.logits[p * kk * d..][..kk * d];
                super::kernels::exp_shifted_columns(block, d, kk, d, &mut s.sums);
                let vi = &v[(i0 + p) * d..][..d];
                for (j, e) in block.chunks(d).enumerate() {
                    let pe = &s.pe[(p * kk + j) * d..][..d];
                    for c in 0..d {
                        op[c] += e[c] * (vi[c] + pe[c]);
                    }
                }
                for c in 0..d {
                    op[c] /= s.sums[c];
                }
            }
        });
        Ok(out)
    }
}
