//! The hand encoder (`pointnet.`, model.md §2.2): per-vertex features of the
//! 778 MANO vertices relative to the palm and the 21 joints, a shared MLP
//! with LayerNorm, max-pooling over vertices, and a projection to one hand
//! token of the DINOv2 width.

use super::config::HortConfig;
use super::layers::{LayerNorm, Linear, linear};
use candle_core::{D, Module, Result, Tensor};
use candle_nn::VarBuilder;

/// MANO vertices per hand.
pub const HAND_VERTS: usize = 778;
/// Joints per hand (OpenPose order).
pub const HAND_JOINTS: usize = 21;
/// Per-vertex input features: 3 (palm) + 1 (index) + 63 (joints).
pub const HAND_FEATURES: usize = 3 + 1 + 3 * HAND_JOINTS;
/// Inner widths of the shared MLP (hard-coded in the official code).
const WIDTHS: [usize; 5] = [HAND_FEATURES, 64, 128, 256, 512];

/// The per-vertex features `(778, 67)` of one hand, row-major:
/// `[v − palm, k/778, v − J_0, …, v − J_20]` (camera metres; f32 like the
/// official tensor arithmetic).
pub fn hand_features(verts: &[[f32; 3]], joints: &[[f32; 3]], palm: [f32; 3]) -> Vec<f32> {
    let mut out = Vec::with_capacity(verts.len() * HAND_FEATURES);
    for (k, v) in verts.iter().enumerate() {
        out.extend((0..3).map(|c| v[c] - palm[c]));
        out.push(k as f32 / HAND_VERTS as f32);
        for j in joints {
            out.extend((0..3).map(|c| v[c] - j[c]));
        }
    }
    out
}

/// `PointNetEncoder(67, D)`.
#[derive(Clone, Debug)]
pub struct PointNet {
    mlp: Vec<(Linear, LayerNorm)>,
    proj: Linear,
    proj_norm: LayerNorm,
}

impl PointNet {
    /// Loads `pointnet.mlp.{0,1,3,4,6,7,9,10}` and `pointnet.final_projection.{0,1}`.
    pub fn new(cfg: &HortConfig, vb: VarBuilder) -> Result<Self> {
        let m = vb.pp("mlp");
        let mlp = WIDTHS
            .windows(2)
            .enumerate()
            .map(|(i, w)| Ok((linear(w[0], w[1], m.pp(3 * i))?, LayerNorm::new(w[1], 1e-5, m.pp(3 * i + 1))?)))
            .collect::<Result<Vec<_>>>()?;
        let f = vb.pp("final_projection");
        Ok(PointNet {
            mlp,
            proj: linear(512, cfg.dino_hidden, f.pp(0))?,
            proj_norm: LayerNorm::new(cfg.dino_hidden, 1e-5, f.pp(1))?,
        })
    }

    /// Features `(B, 778, 67)` → hand token `(B, D)`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut x = x.clone();
        for (lin, ln) in &self.mlp {
            x = ln.forward(&lin.forward(&x)?)?.relu()?;
        }
        let x = x.max(D::Minus2)?;
        self.proj_norm.forward(&self.proj.forward(&x)?)
    }
}
