//! The per-sample record every dataset loader produces.

use crate::geometry::vecmath::{Mat4, Vec3};
use std::path::PathBuf;

/// Which hand holds the object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HandSide {
    /// A right hand (`hand_side` = 1 in the annotations).
    Right,
    /// A left hand (`hand_side` = 0).
    Left,
}

/// Everything the protocol needs about one test sample. Frame: original
/// camera, OpenCV axes (x right, y down, z forward), metres.
#[derive(Clone, Debug)]
pub struct Record {
    /// The sample id (8-digit annotation id in the official layout).
    pub id: String,
    /// The GT object mesh file.
    pub gt_mesh: PathBuf,
    /// A transform to apply to the GT mesh samples (HO3D stores YCB models in
    /// their object frame); `None` when the mesh is already in the camera frame.
    pub gt_mesh_to_camera: Option<Mat4>,
    /// The object pose [R | t]; t is the object-model origin (the "centre"
    /// of the centre error).
    pub obj_transform: Mat4,
    /// The GT hand palm: mean of MANO vertices 95 and 22.
    pub hand_palm: Vec3,
    /// The 21 GT hand joints (wrist, thumb 1–4, …, pinky 1–4), when known.
    pub hand_joints: Option<Vec<Vec3>>,
    /// The GT hand mesh file, when known.
    pub hand_mesh: Option<PathBuf>,
    /// Which hand.
    pub hand_side: HandSide,
    /// Intrinsics fx, fy, cx, cy of the original image, when known.
    pub intrinsics: Option<[f64; 4]>,
    /// The crop box [x0, y0, w, h] in original-image pixels, when known.
    pub bbox: Option<[f64; 4]>,
}

/// A loaded test split: its records plus what identifies it in a manifest.
#[derive(Clone, Debug)]
pub struct Dataset {
    /// Dataset name (`synth`, `dexycb`, …).
    pub name: String,
    /// Split name (`test`, `s0_test`, …).
    pub split: String,
    /// Where the dataset lives.
    pub root: PathBuf,
    /// The annotation file the records came from.
    pub annotation_file: PathBuf,
    /// The split file the ids came from.
    pub split_file: PathBuf,
    /// sha256 of the sorted split ids ([`crate::datasets::split::split_hash`]).
    pub split_hash: String,
    /// One record per split id, sorted by id.
    pub records: Vec<Record>,
}
