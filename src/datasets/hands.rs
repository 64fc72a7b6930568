//! GT hands of the raw releases: the MANO parameters a dataset stores, turned
//! into the 778 vertices and 21 joints (HORT joint order, metres) its records
//! need, with the MANO model files of `--mano-dir`.

use super::record::HandSide;
use crate::geometry::vecmath::Vec3;
use crate::model::mano::{ManoModel, ManoOptions, ManoParams};
use crate::{Error, Result};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The MANO parameters of one GT hand, in a dataset's own convention.
#[derive(Clone, Debug)]
pub struct HandPose {
    /// Which MANO model.
    pub side: HandSide,
    /// 3 global axis-angle values, then 45 axis-angle values or PCA coefficients.
    pub pose: Vec<f64>,
    /// Shape (10 betas).
    pub betas: [f64; 10],
    /// Translation (m).
    pub trans: [f64; 3],
    /// Whether `pose[3..]` are PCA coefficients.
    pub use_pca: bool,
    /// Whether the pose is absolute (true) or relative to `hands_mean` (false).
    pub flat_hand_mean: bool,
    /// The layer's `center_idx`: for a zero `trans`, the joint moved to the origin.
    pub center_idx: Option<usize>,
}

/// A posed hand.
#[derive(Clone, Debug)]
pub struct Hand {
    /// The 778 vertices.
    pub verts: Vec<Vec3>,
    /// The 21 joints, HORT order.
    pub joints: Vec<Vec3>,
}

impl Hand {
    /// The HORT palm: the mean of vertices 95 and 22.
    pub fn palm(&self) -> Vec3 {
        let (a, b) = (self.verts[95], self.verts[22]);
        [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0, (a[2] + b[2]) / 2.0]
    }

    /// Every vertex and joint mapped by `f`.
    pub fn map(&self, f: impl Fn(Vec3) -> Vec3) -> Hand {
        Hand { verts: self.verts.iter().map(|&v| f(v)).collect(), joints: self.joints.iter().map(|&v| f(v)).collect() }
    }
}

/// The MANO models of a `--mano-dir`, loaded on first use.
#[derive(Debug)]
pub struct ManoDir {
    dir: Option<PathBuf>,
    right: OnceLock<std::result::Result<ManoModel, String>>,
    left: OnceLock<std::result::Result<ManoModel, String>>,
}

impl ManoDir {
    /// The models in `dir` (`MANO_RIGHT.pkl`, `MANO_LEFT.pkl`); `None` when
    /// the user gave no `--mano-dir` (loaders that need MANO then say so).
    pub fn new(dir: Option<PathBuf>) -> ManoDir {
        ManoDir { dir, right: OnceLock::new(), left: OnceLock::new() }
    }

    /// The model of one side.
    pub fn model(&self, side: HandSide, needed_for: &str) -> Result<&ManoModel> {
        let dir = self.dir.as_ref().ok_or_else(|| {
            Error::Config(format!(
                "{needed_for} needs the MANO model: pass --mano-dir with MANO_RIGHT.pkl and MANO_LEFT.pkl (MANO v1.2, https://mano.is.tue.mpg.de)"
            ))
        })?;
        let (cell, file) = match side {
            HandSide::Right => (&self.right, "MANO_RIGHT.pkl"),
            HandSide::Left => (&self.left, "MANO_LEFT.pkl"),
        };
        cell.get_or_init(|| ManoModel::load(&dir.join(file), side).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|m| Error::Config(m.clone()))
    }

    /// Whether a model was asked for (so a given `--mano-dir` was used).
    pub fn was_used(&self) -> bool {
        self.right.get().is_some() || self.left.get().is_some()
    }

    /// The folder, when given.
    pub fn dir(&self) -> Option<&Path> {
        self.dir.as_deref()
    }
}

/// Poses a GT hand with MANO (vertices and joints in metres, in the frame
/// of the dataset's MANO parameters).
pub fn pose_hand(mano: &ManoDir, p: &HandPose, needed_for: &str) -> Result<Hand> {
    let model = mano.model(p.side, needed_for)?;
    forward(model, p)
}

/// Poses a hand with a given model (vertices and joints in metres, in the
/// frame of the parameters).
pub fn forward(model: &ManoModel, p: &HandPose) -> Result<Hand> {
    let params = ManoParams::from_pose_coeffs(&p.pose, p.betas, p.trans)
        .ok_or_else(|| Error::Config(format!("a MANO pose needs at least 4 values, found {}", p.pose.len())))?;
    let opts = ManoOptions { use_pca: p.use_pca, flat_hand_mean: p.flat_hand_mean, center_idx: p.center_idx };
    let out = model.forward(&params, &opts).map_err(|e| Error::Config(e.to_string()))?;
    if out.verts.len() <= 95 {
        return Err(Error::Config(format!("the MANO model has {} vertices; the palm needs vertices 22 and 95", out.verts.len())));
    }
    Ok(Hand { verts: out.verts, joints: out.joints.to_vec() })
}
