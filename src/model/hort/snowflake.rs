//! The dense decoder (`pointcloud_upsampler.decoder.`, model.md §2.6): the
//! SnowflakeNet SPD variant `SPD_pp` with pixel-aligned image features and
//! the 778 hand vertices injected as extra points, two stages (×2, ×4).

use super::config::HortConfig;
use super::layers::{BatchNormEval, Conv1x1, MlpConv, MlpRes};
use super::local_attention::LocalAttention;
use super::sampling::{knn, pixel_features};
use super::trace::Trace;
use candle_core::{D, Result, Tensor};
use candle_nn::VarBuilder;

/// Neighbours of the local attention (hard-coded 16).
pub const NEIGHBOURS: usize = 16;

/// `SkipTransformer(in 128, dim 64, n_knn 16, pos_hidden 64, attn ×4)`.
#[derive(Clone, Debug)]
struct SkipTransformer {
    mlp_v: MlpRes,
    conv_key: Conv1x1,
    conv_query: Conv1x1,
    conv_value: Conv1x1,
    pos_0: Conv1x1,
    pos_bn: BatchNormEval,
    pos_3: Conv1x1,
    attn_0: Conv1x1,
    attn_bn: BatchNormEval,
    attn_3: Conv1x1,
    conv_end: Conv1x1,
    /// The same `pos_mlp`/`attn_mlp` packed for the fused kernel (AVX-512
    /// CPUs); `None` runs the reference's tensor ops.
    fused: Option<std::sync::Arc<LocalAttention>>,
}

impl SkipTransformer {
    fn new(f: usize, vb: VarBuilder) -> Result<Self> {
        let dim = 64;
        let pos_0 = Conv1x1::conv2d(3, 64, vb.pp("pos_mlp.0"))?;
        let pos_bn = BatchNormEval::new(64, vb.pp("pos_mlp.1"))?;
        let pos_3 = Conv1x1::conv2d(64, dim, vb.pp("pos_mlp.3"))?;
        let attn_0 = Conv1x1::conv2d(dim, 4 * dim, vb.pp("attn_mlp.0"))?;
        let attn_bn = BatchNormEval::new(4 * dim, vb.pp("attn_mlp.1"))?;
        let attn_3 = Conv1x1::conv2d(4 * dim, dim, vb.pp("attn_mlp.3"))?;
        let fused = LocalAttention::new(&pos_0, &pos_bn, &pos_3, &attn_0, &attn_bn, &attn_3)?.map(std::sync::Arc::new);
        Ok(SkipTransformer {
            mlp_v: MlpRes::new(2 * f, f, f, vb.pp("mlp_v"))?,
            conv_key: Conv1x1::conv1d(f, dim, vb.pp("conv_key"))?,
            conv_query: Conv1x1::conv1d(f, dim, vb.pp("conv_query"))?,
            conv_value: Conv1x1::conv1d(f, dim, vb.pp("conv_value"))?,
            pos_0,
            pos_bn,
            pos_3,
            attn_0,
            attn_bn,
            attn_3,
            conv_end: Conv1x1::conv1d(dim, f, vb.pp("conv_end"))?,
            fused,
        })
    }

    /// `pos` (1, 3, n), `key`/`query` (1, f, n) → (1, f, n). Batch 1.
    fn forward(&self, pos: &Tensor, key: &Tensor, query: &Tensor, stage: usize, trace: &mut Trace) -> Result<Tensor> {
        let n = pos.dim(2)?;
        let value = self.mlp_v.forward(&Tensor::cat(&[key, query], 1)?)?;
        let identity = value.clone();
        let k = self.conv_key.forward(key)?;
        let q = self.conv_query.forward(query)?;
        let v = self.conv_value.forward(&value)?;

        let pts: Vec<[f32; 3]> = pos.squeeze(0)?.t()?.to_vec2::<f32>()?.into_iter().map(|r| [r[0], r[1], r[2]]).collect();
        let idx = knn(&pts, NEIGHBOURS);
        let kk = NEIGHBOURS.min(n);
        trace.put_with(&format!("dense.stage{stage}.knn_idx"), || {
            Tensor::from_vec(idx.clone(), (1, n, kk), pos.device())
        })?;
        let agg = match &self.fused {
            Some(f) => Self::fused_attention(f, &pts, &q, &k, &v, &idx, kk)?,
            None => self.reference_attention(pos, &q, &k, &v, idx, kk)?,
        };
        self.conv_end.forward_with(&agg, Some(&identity), false)
    }

    /// The local attention by [`LocalAttention`]: (1, d, n) in and out.
    fn fused_attention(f: &LocalAttention, pts: &[[f32; 3]], q: &Tensor, k: &Tensor, v: &Tensor, idx: &[u32], kk: usize) -> Result<Tensor> {
        let rows = |t: &Tensor| t.squeeze(0)?.t()?.contiguous()?.flatten_all()?.to_vec1::<f32>();
        let agg = f.forward(pts, &rows(q)?, &rows(k)?, &rows(v)?, idx, kk)?;
        Tensor::from_vec(agg, (1, pts.len(), f.dim()), q.device())?.transpose(1, 2)?.contiguous()
    }

    /// The local attention as the reference's tensor operations (the
    /// portable path, and the fused kernel's reference in the tests).
    fn reference_attention(&self, pos: &Tensor, q: &Tensor, k: &Tensor, v: &Tensor, idx: Vec<u32>, kk: usize) -> Result<Tensor> {
        let n = pos.dim(2)?;
        let idx_t = Tensor::from_vec(idx, n * kk, pos.device())?;
        let group = |x: &Tensor| -> Result<Tensor> {
            let c = x.dim(1)?;
            x.index_select(&idx_t, 2)?.reshape((1, c, n, kk))
        };
        let qk_rel = q.unsqueeze(3)?.broadcast_sub(&group(k)?)?;
        let pos_rel = pos.unsqueeze(3)?.broadcast_sub(&group(pos)?)?;
        let pe = self.pos_3.forward(&self.pos_bn.forward(&self.pos_0.forward(&pos_rel)?)?.relu()?)?;
        let a = self.attn_3.forward(&self.attn_bn.forward(&self.attn_0.forward(&(qk_rel + &pe)?)?)?.relu()?)?;
        let a = super::kernels::softmax_last_dim(&a)?;
        // As the official code (and upstream SnowflakeNet): the value is the
        // centre point's own v_i plus the relative position encoding.
        let val = v.unsqueeze(3)?.broadcast_add(&pe)?;
        (a * val)?.sum(D::Minus1)
    }
}

/// One `SPD_pp` stage (`uppers.{s}`).
#[derive(Clone, Debug)]
struct Stage {
    mlp_1: MlpConv,
    mlp_2: MlpConv,
    skip: SkipTransformer,
    mlp_ps: MlpConv,
    ps: Tensor,
    mlp_delta_feature: MlpRes,
    mlp_delta: MlpConv,
    up: usize,
}

impl Stage {
    fn new(f: usize, up: usize, vb: VarBuilder) -> Result<Self> {
        let ps = vb.get((32, f, up), "ps.weight")?;
        // ConvTranspose1d(32 → f, kernel = stride = r): out[o, n·r + t] =
        // Σ_c W[c, o, t]·in[c, n], i.e. a (f·r, 32) matrix product.
        let ps = ps.permute((1, 2, 0))?.contiguous()?.reshape((f * up, 32))?;
        Ok(Stage {
            mlp_1: MlpConv::new(&[3, 64, f], vb.pp("mlp_1"))?,
            mlp_2: MlpConv::new(&[3 * f, 256, f], vb.pp("mlp_2"))?,
            skip: SkipTransformer::new(f, vb.pp("skip_transformer"))?,
            mlp_ps: MlpConv::new(&[f, 64, 32], vb.pp("mlp_ps"))?,
            ps,
            mlp_delta_feature: MlpRes::new(2 * f, f, f, vb.pp("mlp_delta_feature"))?,
            mlp_delta: MlpConv::new(&[f, 64, 3], vb.pp("mlp_delta"))?,
            up,
        })
    }

    /// Repeats every column of `(1, C, N)` `r` times → `(1, C, N·r)`.
    fn repeat(x: &Tensor, r: usize) -> Result<Tensor> {
        let (b, c, n) = x.dims3()?;
        x.unsqueeze(3)?.broadcast_as((b, c, n, r))?.contiguous()?.reshape((b, c, n * r))
    }

    #[allow(clippy::too_many_arguments)]
    fn forward(&self, p: &Tensor, hand: &Tensor, fo: &Tensor, fh: &Tensor, k_prev: Option<&Tensor>, stage: usize, trace: &mut Trace) -> Result<(Tensor, Tensor)> {
        let n = p.dim(2)?;
        let x = Tensor::cat(&[p, hand], 2)?;
        let f1 = self.mlp_1.forward(&x)?;
        let g = f1.max_keepdim(2)?.broadcast_as(f1.shape())?;
        let c = Tensor::cat(&[fo, fh], 2)?;
        let q = self.mlp_2.forward(&Tensor::cat(&[&f1, &g, &c], 1)?)?;
        trace.put(&format!("dense.stage{stage}.Q"), &q);
        let key = match k_prev {
            None => q.clone(),
            Some(kp) => Tensor::cat(&[kp, fh], 2)?,
        };
        trace.put_with(&format!("dense.stage{stage}.knn_pos"), || x.transpose(1, 2)?.contiguous())?;
        let h = self.skip.forward(&x, &key, &q, stage, trace)?;
        trace.put(&format!("dense.stage{stage}.skip_transformer_out"), &h);
        let h = h.narrow(2, 0, n)?;
        let child = self.mlp_ps.forward(&h)?;
        let f = h.dim(1)?;
        let child = self
            .ps
            .unsqueeze(0)?
            .matmul(&child)?
            .reshape((1, f, self.up, n))?
            .transpose(2, 3)?
            .contiguous()?
            .reshape((1, f, n * self.up))?;
        let hup = Self::repeat(&h, self.up)?;
        let kc = self.mlp_delta_feature.forward(&Tensor::cat(&[&child, &hup], 1)?)?;
        // radius^stage = 1 (radius 1, bounding on): the tanh bound alone.
        let delta = self.mlp_delta.forward(&kc.relu()?)?.tanh()?;
        let p_next = (Self::repeat(p, self.up)? + delta)?;
        Ok((p_next, kc))
    }
}

/// `SnowflakeModelSPDPP.decoder`: the feature MLP and the stages.
#[derive(Clone, Debug)]
pub struct DenseDecoder {
    feat: MlpConv,
    stages: Vec<Stage>,
    grid: usize,
    image: f32,
    scale: f32,
}

impl DenseDecoder {
    /// Loads `mlp_feat_cond` and `uppers.{s}` from `vb` = `pointcloud_upsampler.decoder`.
    pub fn new(cfg: &HortConfig, vb: VarBuilder) -> Result<Self> {
        let f = cfg.dim_feat;
        let stages = cfg
            .up_factors
            .iter()
            .enumerate()
            .map(|(s, &r)| Stage::new(f, r, vb.pp(format!("uppers.{s}"))))
            .collect::<Result<Vec<_>>>()?;
        Ok(DenseDecoder {
            feat: MlpConv::new(&[cfg.dino_hidden, 256, f], vb.pp("mlp_feat_cond"))?,
            stages,
            grid: cfg.grid(),
            image: cfg.image as f32,
            scale: cfg.recon_scale,
        })
    }

    /// One sample: image tokens `(1, 257, D)`, intrinsics `(3, 4)`, coarse
    /// points `(1, N, 3)`, hand vertices `(1, 778, 3)` (camera metres) and
    /// `T` = translation + palm `(1, 3)` → dense points `(1, N·Πr, 3)`.
    pub fn forward(&self, tokens: &Tensor, k: &[[f32; 4]; 3], p0: &Tensor, verts: &Tensor, t: &Tensor, trace: &mut Trace) -> Result<Tensor> {
        let dev = tokens.device();
        let fmap = self.feat.forward(&tokens.transpose(1, 2)?.contiguous()?)?;
        trace.put("dense.feat_cond", &fmap);
        let fc = fmap.dim(1)?;
        let g = self.grid;
        let map: Vec<f32> = fmap.narrow(2, 1, g * g)?.contiguous()?.flatten_all()?.to_vec1()?;
        let sample = |pts: &Tensor| -> Result<Tensor> {
            // pts (1, 3, n) camera metres → (1, fc, n)
            let v: Vec<[f32; 3]> = pts.squeeze(0)?.t()?.to_vec2::<f32>()?.into_iter().map(|r| [r[0], r[1], r[2]]).collect();
            let f = pixel_features(&map, fc, g, g, k, self.image, &v);
            Tensor::from_vec(f, (1, fc, v.len()), dev)
        };
        let t_col = t.reshape((1, 3, 1))?;
        let verts_cf = verts.transpose(1, 2)?.contiguous()?;
        let hand = (verts_cf.broadcast_sub(&t_col)? / self.scale as f64)?;
        let mut p = p0.transpose(1, 2)?.contiguous()?;
        let mut k_prev: Option<Tensor> = None;
        for (s, stage) in self.stages.iter().enumerate() {
            let obj_cam = (&p * self.scale as f64)?.broadcast_add(&t_col)?;
            let fo = sample(&obj_cam)?;
            let fh = sample(&verts_cf)?;
            trace.put(&format!("dense.stage{s}.in_pcd"), &p);
            trace.put(&format!("dense.stage{s}.in_hand_pcd"), &hand);
            trace.put(&format!("dense.stage{s}.in_obj_feat"), &fo);
            trace.put(&format!("dense.stage{s}.in_hand_feat"), &fh);
            if let Some(kp) = &k_prev {
                trace.put(&format!("dense.stage{s}.in_K_prev"), kp);
            }
            let (pn, kc) = stage.forward(&p, &hand, &fo, &fh, k_prev.as_ref(), s, trace)?;
            trace.put(&format!("dense.stage{s}.out_pcd"), &pn);
            trace.put(&format!("dense.stage{s}.out_K"), &kc);
            p = pn;
            k_prev = Some(kc);
        }
        p.transpose(1, 2)?.contiguous()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::hort::{Checkpoint, HortConfig};
    use candle_core::{DType, Device};

    /// Deterministic values in [−0.5, 0.5).
    fn values(n: usize, seed: u32) -> Vec<f32> {
        (0..n).map(|i| (((i as u32).wrapping_mul(2_654_435_761).wrapping_add(seed) >> 8) as f32 / 16_777_216.0) - 0.5).collect()
    }

    #[test]
    fn fused_local_attention_matches_the_tensor_ops() {
        if !super::super::gemm::available() {
            eprintln!("skipped: this CPU has no AVX-512F (only the tensor ops run)");
            return;
        }
        let cfg = HortConfig::tiny();
        let ck = Checkpoint::random(&cfg, 11).unwrap();
        let vb = VarBuilder::from_tensors(ck.tensors.clone(), DType::F32, &Device::Cpu);
        let f = cfg.dim_feat;
        let st = SkipTransformer::new(f, vb.pp("pointcloud_upsampler.decoder.uppers.1.skip_transformer")).unwrap();
        let fused = st.fused.as_ref().expect("packed on AVX-512");
        // 203 points: not a multiple of the 16-point blocks.
        let n = 203;
        let dev = Device::Cpu;
        let pos = Tensor::from_vec(values(3 * n, 1), (1, 3, n), &dev).unwrap();
        let key = Tensor::from_vec(values(f * n, 2), (1, f, n), &dev).unwrap();
        let query = Tensor::from_vec(values(f * n, 3), (1, f, n), &dev).unwrap();
        let k = st.conv_key.forward(&key).unwrap();
        let q = st.conv_query.forward(&query).unwrap();
        let v = st.conv_value.forward(&query).unwrap();
        let pts: Vec<[f32; 3]> = pos.squeeze(0).unwrap().t().unwrap().to_vec2::<f32>().unwrap().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
        let idx = knn(&pts, NEIGHBOURS);
        let a = SkipTransformer::fused_attention(fused, &pts, &q, &k, &v, &idx, NEIGHBOURS).unwrap();
        let b = st.reference_attention(&pos, &q, &k, &v, idx, NEIGHBOURS).unwrap();
        assert_eq!(a.dims(), b.dims());
        let (a, b) = (a.flatten_all().unwrap().to_vec1::<f32>().unwrap(), b.flatten_all().unwrap().to_vec1::<f32>().unwrap());
        let scale = b.iter().fold(0f32, |m, x| m.max(x.abs()));
        let err = a.iter().zip(&b).fold(0f32, |m, (x, y)| m.max((x - y).abs()));
        assert!(scale > 0.01, "degenerate reference (max |value| {scale})");
        // Same arithmetic in another order (folded BatchNorm, block sums):
        // rounding-level differences only.
        assert!(err <= 1e-5 * scale.max(1.0), "max |fused − reference| = {err} (values up to {scale})");
    }
}
