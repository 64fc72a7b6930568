//! The image encoder: DINOv2 ViT-L/14 in the HF-transformers naming HORT's
//! checkpoint uses (prefix `image_tokenizer.model.`; model.md §2.1).
//!
//! Exactness points: separate q/k/v projections, LayerScale, exact (erf)
//! GELU, LayerNorm eps 1e-6, and the 37×37 → 16×16 bicubic resize of the
//! position table with PyTorch's scale-factor source mapping (computed once
//! at load time, since HORT always runs at 224×224).

use super::config::HortConfig;
use super::layers::{LayerNorm, Linear, QkvProjection, linear, query_scale};
use super::trace::Trace;
use candle_core::{DType, Module, Result, Tensor};
use candle_nn::VarBuilder;

/// One pre-norm transformer block (`encoder.layer.{i}`).
#[derive(Clone, Debug)]
struct Block {
    norm1: LayerNorm,
    /// `attention.attention.{query,key,value}`.
    qkv: QkvProjection,
    /// `attention.output.dense` with `layer_scale1.lambda1` folded in.
    dense: Linear,
    norm2: LayerNorm,
    fc1: Linear,
    /// `mlp.fc2` with `layer_scale2.lambda1` folded in.
    fc2: Linear,
    heads: usize,
}

impl Block {
    fn new(cfg: &HortConfig, vb: VarBuilder) -> Result<Self> {
        let d = cfg.dino_hidden;
        let att = vb.pp("attention");
        Ok(Block {
            norm1: LayerNorm::new(d, 1e-6, vb.pp("norm1"))?,
            // 1/√Dh folded into the query projection (attention gets 1).
            qkv: QkvProjection::new(linear(d, d, att.pp("attention.query"))?.scaled(query_scale(d / cfg.dino_heads))?, linear(d, d, att.pp("attention.key"))?, linear(d, d, att.pp("attention.value"))?, d),
            dense: linear(d, d, att.pp("output.dense"))?.scale_outputs(&vb.get(d, "layer_scale1.lambda1")?)?,
            norm2: LayerNorm::new(d, 1e-6, vb.pp("norm2"))?,
            fc1: linear(d, d * cfg.dino_mlp_ratio, vb.pp("mlp.fc1"))?,
            fc2: linear(d * cfg.dino_mlp_ratio, d, vb.pp("mlp.fc2"))?.scale_outputs(&vb.get(d, "layer_scale2.lambda1")?)?,
            heads: cfg.dino_heads,
        })
    }

    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let h = self.norm1.forward(x)?;
        let (q, k, v) = self.qkv.forward(&h)?;
        let a = super::layers::attention(&q, &k, &v, self.heads, 1.0)?;
        // x + λ₁ ⊙ dense(a), then x + λ₂ ⊙ fc2(GELU(fc1(norm2(x)))): the
        // scales are in the layers, the residuals added by their products.
        let x = self.dense.forward_residual(&a, x)?;
        let h = super::kernels::gelu_erf(&self.fc1.forward(&self.norm2.forward(&x)?)?)?;
        self.fc2.forward_residual(&h, &x)
    }
}

/// DINOv2 (`image_tokenizer.model`): patch embedding, CLS, position table,
/// blocks, final LayerNorm.
#[derive(Clone, Debug)]
pub struct Dinov2 {
    patch_weight: Tensor,
    patch_bias: Tensor,
    cls: Tensor,
    pos: Tensor,
    blocks: Vec<Block>,
    norm: LayerNorm,
    patch: usize,
    grid: usize,
}

impl Dinov2 {
    /// Loads the encoder from `vb` = `image_tokenizer.model`.
    pub fn new(cfg: &HortConfig, vb: VarBuilder) -> Result<Self> {
        let d = cfg.dino_hidden;
        let e = vb.pp("embeddings");
        let src = cfg.dino_image_size / cfg.patch;
        let table = e.get((1, src * src + 1, d), "position_embeddings")?;
        // Unused at inference, but part of a strict load (a persistent buffer).
        e.get((1, d), "mask_token")?;
        let pw = e.get((d, 3, cfg.patch, cfg.patch), "patch_embeddings.projection.weight")?;
        let blocks = (0..cfg.dino_layers)
            .map(|i| Block::new(cfg, vb.pp(format!("encoder.layer.{i}"))))
            .collect::<Result<Vec<_>>>()?;
        Ok(Dinov2 {
            patch_weight: pw.reshape((d, 3 * cfg.patch * cfg.patch))?.t()?.contiguous()?,
            patch_bias: e.get(d, "patch_embeddings.projection.bias")?,
            cls: e.get((1, 1, d), "cls_token")?,
            pos: interpolate_pos_embed(&table, src, cfg.grid())?,
            blocks,
            norm: LayerNorm::new(d, 1e-6, vb.pp("layernorm"))?,
            patch: cfg.patch,
            grid: cfg.grid(),
        })
    }

    /// The resized position table `(1, 257, D)` (golden `dino.pos_embed_interp`).
    pub fn position_table(&self) -> &Tensor {
        &self.pos
    }

    /// Image `(B, 3, 224, 224)` → tokens `(B, 257, D)` after the final LayerNorm.
    pub fn forward(&self, img: &Tensor, trace: &mut Trace) -> Result<Tensor> {
        let (b, c, _, _) = img.dims4()?;
        let (g, p) = (self.grid, self.patch);
        // The stride-14 patch convolution as a matrix product over unfolded
        // patches (row-major patch order, channel-major within a patch, as
        // the conv weight is laid out). Divergence: same sums, other order.
        let patches = img
            .reshape((b, c, g, p, g, p))?
            .permute([0, 2, 4, 1, 3, 5])?
            .contiguous()?
            .reshape((b, g * g, c * p * p))?;
        let x = patches.broadcast_matmul(&self.patch_weight)?.broadcast_add(&self.patch_bias)?;
        let d = x.dim(2)?;
        let cls = self.cls.broadcast_as((b, 1, d))?;
        trace.put("dino.pos_embed_interp", &self.pos);
        let mut x = Tensor::cat(&[&cls, &x], 1)?.broadcast_add(&self.pos)?;
        trace.put("dino.embeddings_out", &x);
        for (i, blk) in self.blocks.iter().enumerate() {
            x = blk.forward(&x)?;
            if i == 0 {
                trace.put("dino.layer0_out", &x);
            }
        }
        let x = self.norm.forward(&x)?;
        trace.put("dino.last_hidden_state", &x);
        Ok(x)
    }
}

/// Keys' cubic convolution kernel with A = −0.75 (PyTorch's bicubic).
fn cubic_weights(t: f64) -> [f64; 4] {
    const A: f64 = -0.75;
    let near = |x: f64| ((A + 2.0) * x - (A + 3.0)) * x * x + 1.0;
    let far = |x: f64| ((A * x - 5.0 * A) * x + 8.0 * A) * x - 4.0 * A;
    [far(t + 1.0), near(t), near(1.0 - t), far(2.0 - t)]
}

/// The 1-D resampling matrix `(out, src)` of `F.interpolate(mode="bicubic",
/// align_corners=False, scale_factor=(out+0.1)/src)`: output index d reads
/// source coordinate (d + 0.5)·src/(out + 0.1) − 0.5 (the "+0.1" trick makes
/// PyTorch use the given scale, not src/out), taps clamped to [0, src−1].
fn bicubic_matrix(src: usize, out: usize) -> Vec<Vec<f64>> {
    let scale = src as f64 / (out as f64 + 0.1);
    (0..out)
        .map(|d| {
            let x = (d as f64 + 0.5) * scale - 0.5;
            let x0 = x.floor();
            let w = cubic_weights(x - x0);
            let mut row = vec![0.0; src];
            for (k, wk) in w.iter().enumerate() {
                let i = (x0 as i64 - 1 + k as i64).clamp(0, src as i64 - 1) as usize;
                row[i] += wk;
            }
            row
        })
        .collect()
}

/// Resizes the `(1, 1 + src², D)` table to `(1, 1 + out², D)`; the CLS row is
/// kept as is. Computed in f64 and rounded once.
pub fn interpolate_pos_embed(table: &Tensor, src: usize, out: usize) -> Result<Tensor> {
    let d = table.dim(2)?;
    let t = table.to_dtype(DType::F64)?.squeeze(0)?.to_vec2::<f64>()?;
    let m = bicubic_matrix(src, out);
    let mut rows: Vec<f64> = Vec::with_capacity((1 + out * out) * d);
    rows.extend_from_slice(&t[0]);
    for oy in 0..out {
        for ox in 0..out {
            let mut acc = vec![0.0f64; d];
            for (iy, wy) in m[oy].iter().enumerate().filter(|(_, w)| **w != 0.0) {
                for (ix, wx) in m[ox].iter().enumerate().filter(|(_, w)| **w != 0.0) {
                    let w = wy * wx;
                    for (a, v) in acc.iter_mut().zip(&t[1 + iy * src + ix]) {
                        *a += w * v;
                    }
                }
            }
            rows.extend_from_slice(&acc);
        }
    }
    Tensor::from_vec(rows, (1, 1 + out * out, d), table.device())?.to_dtype(table.dtype())
}
