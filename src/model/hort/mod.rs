//! HORT (ICCV 2025) in candle: one RGB crop and a 3D hand → the dense point
//! cloud of the held object. One file per block, each a constructor from a
//! candle `VarBuilder` whose path is the checkpoint key, plus `forward`:
//!
//! - [`dinov2`]: image encoder (`image_tokenizer.model.`),
//! - [`pointnet`]: hand encoder (`pointnet.`),
//! - [`transformer1d`]: query table, sparse decoder and heads (`tokenizer.`,
//!   `backbone.`, `post_processor.`, `post_processor_trans.`),
//! - [`snowflake`]: dense decoder (`pointcloud_upsampler.decoder.`),
//! - [`checkpoint`]: the official `.pth.tar` and `.safetensors` files, with a
//!   strict key check; [`config`]: presets and FLOPs; [`preprocess`]: crop,
//!   normalisation, hand inputs, output files;
//! - what the blocks compute with on CPUs: [`layers`] (Linear, LayerNorm,
//!   1×1 convolutions, attention), [`gemm`] (the AVX-512 matrix product),
//!   [`kernels`] (fused attention and element-wise kernels),
//!   [`local_attention`] (the dense decoder's fused local attention),
//!   [`sampling`] (kNN, pixel-aligned features).
//!
//! Architecture facts: `../shared/spec/model.md`; reference outputs:
//! `../shared/golden/hort_tiny/`.

pub mod checkpoint;
pub mod config;
pub mod dinov2;
pub mod gemm;
pub mod kernels;
pub mod layers;
pub mod local_attention;
pub mod pointnet;
pub mod preprocess;
pub mod sampling;
pub mod snowflake;
pub mod trace;
pub mod transformer1d;

pub use checkpoint::{Checkpoint, ModelError};
pub use config::HortConfig;
pub use trace::Trace;

use candle_core::{Device, Result, Tensor};
use candle_nn::VarBuilder;
use std::time::{Duration, Instant};

/// One sample's network inputs (right-hand convention; left hands are
/// mirrored before, see [`preprocess`]).
#[derive(Clone, Debug)]
pub struct HortInput {
    /// ImageNet-normalised RGB crop, `3 × 224 × 224`, channel-major.
    pub image: Vec<f32>,
    /// 778 MANO vertices, camera frame, metres.
    pub verts: Vec<[f32; 3]>,
    /// 21 joints (OpenPose order), camera frame, metres.
    pub joints: Vec<[f32; 3]>,
    /// Palm = (v95 + v22)/2, camera frame, metres.
    pub palm: [f32; 3],
    /// Intrinsics of the 224 crop, 3×4.
    pub cam_intr: [[f32; 4]; 3],
}

/// One sample's outputs, as the official `model.forward` returns them.
#[derive(Clone, Debug)]
pub struct HortOutput {
    /// Coarse points P0 `(2048, 3)`, normalised object space (metres / 0.3).
    pub pointclouds: Vec<[f32; 3]>,
    /// Object translation relative to the palm, metres.
    pub objtrans: [f32; 3],
    /// The palm input, passed through.
    pub handpalm: [f32; 3],
    /// Dense points P2 `(16384, 3)`, normalised object space.
    pub pointclouds_up: Vec<[f32; 3]>,
}

/// Wall time of each stage of one forward.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimes {
    /// DINOv2.
    pub image_encoder: Duration,
    /// Hand PointNet.
    pub hand_encoder: Duration,
    /// Transformer1D and heads.
    pub sparse_decoder: Duration,
    /// Dense decoder.
    pub dense_decoder: Duration,
}

/// The whole network.
#[derive(Clone, Debug)]
pub struct Hort {
    cfg: HortConfig,
    image_encoder: dinov2::Dinov2,
    hand_encoder: pointnet::PointNet,
    sparse: transformer1d::SparseDecoder,
    heads: transformer1d::Heads,
    dense: snowflake::DenseDecoder,
    device: Device,
}

impl Hort {
    /// Builds the model from `vb` (root = the checkpoint's key root, without
    /// `module.`).
    pub fn new(cfg: &HortConfig, vb: VarBuilder) -> Result<Self> {
        Ok(Hort {
            image_encoder: dinov2::Dinov2::new(cfg, vb.pp("image_tokenizer.model"))?,
            hand_encoder: pointnet::PointNet::new(cfg, vb.pp("pointnet"))?,
            sparse: transformer1d::SparseDecoder::new(cfg, vb.pp("tokenizer"), vb.pp("backbone"))?,
            heads: transformer1d::Heads::new(cfg, vb.pp("post_processor"), vb.pp("post_processor_trans"))?,
            dense: snowflake::DenseDecoder::new(cfg, vb.pp("pointcloud_upsampler.decoder"))?,
            device: vb.device().clone(),
            cfg: cfg.clone(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &HortConfig {
        &self.cfg
    }

    /// The image encoder (for its resized position table).
    pub fn image_encoder(&self) -> &dinov2::Dinov2 {
        &self.image_encoder
    }

    /// One forward pass; `trace` records the intermediates when enabled.
    pub fn forward(&self, input: &HortInput, trace: &mut Trace, times: &mut StageTimes) -> Result<HortOutput> {
        let dev = &self.device;
        let s = self.cfg.image;
        let n_v = input.verts.len();
        let t0 = Instant::now();
        let img = Tensor::from_slice(&input.image, (1, 3, s, s), dev)?;
        let tokens = self.image_encoder.forward(&img, trace)?;
        let t1 = Instant::now();
        let feats = pointnet::hand_features(&input.verts, &input.joints, input.palm);
        let feats = Tensor::from_vec(feats, (1, n_v, pointnet::HAND_FEATURES), dev)?;
        trace.put("hand.pointnet_input", &feats);
        let hand = self.hand_encoder.forward(&feats)?;
        trace.put("hand.token", &hand);
        let t2 = Instant::now();
        let ctx = Tensor::cat(&[&tokens, &hand.unsqueeze(1)?], 1)?;
        trace.put("sparse.cross_attn_context", &ctx);
        let out_tokens = self.sparse.forward(&ctx, trace)?;
        let (p0, trans) = self.heads.forward(&out_tokens)?;
        let t3 = Instant::now();
        let palm = Tensor::from_slice(&input.palm, (1, 3), dev)?;
        let t_abs = (&trans + &palm)?;
        let verts: Vec<f32> = input.verts.iter().flatten().copied().collect();
        let verts = Tensor::from_vec(verts, (1, n_v, 3), dev)?;
        let p2 = self.dense.forward(&tokens, &input.cam_intr, &p0, &verts, &t_abs, trace)?;
        let t4 = Instant::now();
        times.image_encoder += t1 - t0;
        times.hand_encoder += t2 - t1;
        times.sparse_decoder += t3 - t2;
        times.dense_decoder += t4 - t3;
        let rows = |t: &Tensor| -> Result<Vec<[f32; 3]>> {
            Ok(t.squeeze(0)?.to_vec2::<f32>()?.into_iter().map(|r| [r[0], r[1], r[2]]).collect())
        };
        let tr = trans.squeeze(0)?.to_vec1::<f32>()?;
        trace.put("out.pointclouds", &p0);
        trace.put("out.objtrans", &trans);
        trace.put("out.handpalm", &palm);
        trace.put("out.pointclouds_up", &p2);
        Ok(HortOutput { pointclouds: rows(&p0)?, objtrans: [tr[0], tr[1], tr[2]], handpalm: input.palm, pointclouds_up: rows(&p2)? })
    }
}
