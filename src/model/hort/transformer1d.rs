//! The sparse point decoder (`tokenizer.` query table and `backbone.`
//! Transformer1D, model.md §2.3–2.4): GroupNorm, `proj_in`, blocks of
//! self-attention → cross-attention to the image tokens plus the hand token
//! → GEGLU feed-forward, `proj_out`, and the residual to the query table.

use super::config::HortConfig;
use super::layers::{LayerNorm, Linear, QkvProjection, attention, linear, linear_no_bias, query_scale};
use super::trace::Trace;
use candle_core::{Module, Result, Tensor};
use candle_nn::{GroupNorm, VarBuilder, group_norm};

/// diffusers `Attention` without biases on q/k/v, with `to_out.0`.
#[derive(Clone, Debug)]
struct Attn {
    to_q: Linear,
    to_k: Linear,
    to_v: Linear,
    to_out: Linear,
    heads: usize,
}

impl Attn {
    fn new(width: usize, ctx: usize, inner: usize, heads: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Attn {
            // 1/√Dh folded into the query projection (attention gets 1).
            to_q: linear_no_bias(width, inner, vb.pp("to_q"))?.scaled(query_scale(inner / heads))?,
            to_k: linear_no_bias(ctx, inner, vb.pp("to_k"))?,
            to_v: linear_no_bias(ctx, inner, vb.pp("to_v"))?,
            to_out: linear(inner, width, vb.pp("to_out.0"))?,
            heads,
        })
    }

    /// The attention before `to_out`.
    fn attend(&self, x: &Tensor, ctx: &Tensor) -> Result<Tensor> {
        attention(&self.to_q.forward(x)?, &self.to_k.forward(ctx)?, &self.to_v.forward(ctx)?, self.heads, 1.0)
    }
}

/// The self-attention `attn1`: the same keys as [`Attn`], with the three
/// projections of its one input fused into one product where possible.
#[derive(Clone, Debug)]
struct SelfAttn {
    qkv: QkvProjection,
    to_out: Linear,
    heads: usize,
}

impl SelfAttn {
    fn new(width: usize, inner: usize, heads: usize, vb: VarBuilder) -> Result<Self> {
        // 1/√Dh folded into the query projection (attention gets 1).
        let q = linear_no_bias(width, inner, vb.pp("to_q"))?.scaled(query_scale(inner / heads))?;
        let (k, v) = (linear_no_bias(width, inner, vb.pp("to_k"))?, linear_no_bias(width, inner, vb.pp("to_v"))?);
        Ok(SelfAttn { qkv: QkvProjection::new(q, k, v, inner), to_out: linear(inner, width, vb.pp("to_out.0"))?, heads })
    }

    /// The attention before `to_out`.
    fn attend(&self, x: &Tensor) -> Result<Tensor> {
        let (q, k, v) = self.qkv.forward(x)?;
        attention(&q, &k, &v, self.heads, 1.0)
    }
}

/// `BasicTransformerBlock` (`transformer_blocks.{b}`).
#[derive(Clone, Debug)]
struct Block {
    norm1: LayerNorm,
    attn1: SelfAttn,
    norm2: LayerNorm,
    attn2: Attn,
    norm3: LayerNorm,
    ff_proj: Linear,
    ff_out: Linear,
}

impl Block {
    fn new(cfg: &HortConfig, vb: VarBuilder) -> Result<Self> {
        let (w, inner) = (cfg.width, cfg.heads * cfg.head_dim);
        Ok(Block {
            norm1: LayerNorm::new(w, 1e-5, vb.pp("norm1"))?,
            attn1: SelfAttn::new(w, inner, cfg.heads, vb.pp("attn1"))?,
            norm2: LayerNorm::new(w, 1e-5, vb.pp("norm2"))?,
            attn2: Attn::new(w, cfg.dino_hidden, inner, cfg.heads, vb.pp("attn2"))?,
            norm3: LayerNorm::new(w, 1e-5, vb.pp("norm3"))?,
            ff_proj: linear(w, 8 * w, vb.pp("ff.net.0.proj"))?,
            ff_out: linear(4 * w, w, vb.pp("ff.net.2"))?,
        })
    }

    fn forward(&self, x: &Tensor, ctx: &Tensor, trace: &mut Trace, first: bool) -> Result<Tensor> {
        let a1 = self.attn1.attend(&self.norm1.forward(x)?)?;
        let x = add_projected(&self.attn1.to_out, &a1, x, trace, first.then_some("sparse.block0.attn1_out"))?;
        let a2 = self.attn2.attend(&self.norm2.forward(&x)?, ctx)?;
        let x = add_projected(&self.attn2.to_out, &a2, &x, trace, first.then_some("sparse.block0.attn2_out"))?;
        // GEGLU: the projection's first half is the value, the second the gate.
        let h = self.ff_proj.forward(&self.norm3.forward(&x)?)?;
        let g = super::kernels::geglu(&h)?;
        add_projected(&self.ff_out, &g, &x, trace, first.then_some("sparse.block0.ff_out"))
    }
}

/// `residual + layer(a)`; the residual is added by the layer's product
/// ([`Linear::forward_residual`]) unless `layer(a)` is to be recorded under
/// `name` (tracing the first block; the same value either way).
fn add_projected(layer: &Linear, a: &Tensor, residual: &Tensor, trace: &mut Trace, name: Option<&str>) -> Result<Tensor> {
    match name {
        Some(name) if trace.enabled() => {
            let o = layer.forward(a)?;
            trace.put(name, &o);
            residual + o
        }
        _ => layer.forward_residual(a, residual),
    }
}

/// The learned queries and the Transformer1D.
#[derive(Clone, Debug)]
pub struct SparseDecoder {
    queries: Tensor,
    norm: GroupNorm,
    proj_in: Linear,
    blocks: Vec<Block>,
    proj_out: Linear,
}

impl SparseDecoder {
    /// Loads `tokenizer.pcl_embeddings.weight` from `tokenizer` and the
    /// decoder from `backbone`.
    pub fn new(cfg: &HortConfig, tokenizer: VarBuilder, vb: VarBuilder) -> Result<Self> {
        let w = cfg.width;
        let blocks = (0..cfg.layers)
            .map(|b| Block::new(cfg, vb.pp(format!("transformer_blocks.{b}"))))
            .collect::<Result<Vec<_>>>()?;
        Ok(SparseDecoder {
            queries: tokenizer.get((cfg.num_queries, w), "pcl_embeddings.weight")?,
            norm: group_norm(cfg.groups, w, 1e-6, vb.pp("norm"))?,
            proj_in: linear(w, w, vb.pp("proj_in"))?,
            blocks,
            proj_out: linear(w, w, vb.pp("proj_out"))?,
        })
    }

    /// Context `(B, 258, D)` → tokens `(B, 2049, W)`.
    pub fn forward(&self, ctx: &Tensor, trace: &mut Trace) -> Result<Tensor> {
        let b = ctx.dim(0)?;
        let (q, w) = self.queries.dims2()?;
        // Channels-first query table (B, W, Q), as the official tokenizer emits it.
        let residual = self.queries.t()?.unsqueeze(0)?.broadcast_as((b, w, q))?.contiguous()?;
        trace.put("sparse.query_tokens_in", &residual);
        let x = self.norm.forward(&residual)?;
        trace.put("sparse.groupnorm_out", &x);
        let mut x = self.proj_in.forward(&x.transpose(1, 2)?.contiguous()?)?;
        trace.put("sparse.proj_in_out", &x);
        for (i, blk) in self.blocks.iter().enumerate() {
            x = blk.forward(&x, ctx, trace, i == 0)?;
            if i == 0 {
                trace.put("sparse.block0_out", &x);
            }
        }
        let x = self.proj_out.forward(&x)?.transpose(1, 2)?;
        let out = (x + residual)?;
        trace.put("sparse.backbone_out", &out);
        out.transpose(1, 2)?.contiguous()
    }
}

/// The point head (`post_processor.point_layer`) and the translation MLP
/// (`post_processor_trans.{0,2,4}`).
#[derive(Clone, Debug)]
pub struct Heads {
    point: Linear,
    trans: [Linear; 3],
}

impl Heads {
    /// Loads both heads.
    pub fn new(cfg: &HortConfig, point: VarBuilder, trans: VarBuilder) -> Result<Self> {
        Ok(Heads {
            point: linear(cfg.width, 3, point.pp("point_layer"))?,
            trans: [linear(cfg.width, 256, trans.pp(0))?, linear(256, 128, trans.pp(2))?, linear(128, 3, trans.pp(4))?],
        })
    }

    /// Tokens `(B, Q, W)` → coarse points `(B, Q−1, 3)` (normalised object
    /// space) and the translation `(B, 3)` (metres, relative to the palm).
    pub fn forward(&self, tokens: &Tensor) -> Result<(Tensor, Tensor)> {
        let q = tokens.dim(1)?;
        let points = self.point.forward(&tokens.narrow(1, 0, q - 1)?)?;
        let t = tokens.narrow(1, q - 1, 1)?.squeeze(1)?;
        let t = self.trans[0].forward(&t)?.relu()?;
        let t = self.trans[1].forward(&t)?.relu()?;
        Ok((points, self.trans[2].forward(&t)?))
    }
}
