//! The per-sample record every dataset loader produces.

use crate::geometry::vecmath::{Mat4, Vec3};
use std::path::PathBuf;

/// Which objects of a GT mesh file form the GT object.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum MeshObjects {
    /// The whole file (every `o` object): every layout but raw ObMan.
    #[default]
    All,
    /// The first `o` object with faces, as ObMan's toolkit loads a ShapeNet
    /// model (`fast_load_obj(f)[0]`; [`crate::formats::obj_official::read_obman_first_object`]).
    First,
}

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
    /// The sample name: the annotation's `images.file_name` (ObMan `00000123`,
    /// DexYCB `3_20200820_135508_836212060125_10`, MOW `<image_id>`). The
    /// official scorer names prediction files and GT meshes `<id>.json` /
    /// `<id>.obj` after it, so hortbench does too.
    pub id: String,
    /// The 8-digit annotation id, as listed in split files.
    pub ann_id: String,
    /// The GT object mesh file.
    pub gt_mesh: PathBuf,
    /// Which of its objects are the GT ([`Record::read_gt_mesh`]).
    pub gt_mesh_objects: MeshObjects,
    /// A similarity transform (rotation, uniform scale, optional reflection,
    /// translation) from the mesh file's frame to the camera frame: HO3D and
    /// the raw releases store object models in their own frame. `None` when
    /// the mesh is already in the camera frame. A similarity commutes with
    /// area-weighted sampling, so "transform, then sample" equals the
    /// official "sample, then transform".
    pub gt_mesh_to_camera: Option<Mat4>,
    /// The object's name (YCB model, ShapeNet synset/model, MOW category), when known.
    pub obj_name: Option<String>,
    /// The object pose [R | t]; t is the object-model origin (the "centre"
    /// of the centre error).
    pub obj_transform: Mat4,
    /// The GT hand palm: mean of MANO vertices 95 and 22.
    pub hand_palm: Vec3,
    /// The 21 GT hand joints (wrist, thumb 1–4, …, pinky 1–4), when known.
    pub hand_joints: Option<Vec<Vec3>>,
    /// The GT hand mesh file, when known.
    pub hand_mesh: Option<PathBuf>,
    /// The 778 GT hand vertices (MANO topology, camera frame), when a loader
    /// computed them (raw releases) instead of reading a mesh file.
    pub hand_verts: Option<Vec<Vec3>>,
    /// The GT hand's MANO parameters (camera frame), when the dataset gives
    /// them: the official annotation's `hand_poses` / `hand_shapes` /
    /// `hand_trans`, or a raw loader's pose. The noisy-hand sweep perturbs them.
    pub hand_mano: Option<super::hands::HandPose>,
    /// Which hand.
    pub hand_side: HandSide,
    /// Intrinsics fx, fy, cx, cy of the original image, when known.
    pub intrinsics: Option<[f64; 4]>,
    /// The crop box [x0, y0, w, h] in original-image pixels, when known.
    pub bbox: Option<[f64; 4]>,
    /// Why this split sample could not be loaded (a missing or unreadable
    /// per-sample file of a raw release), naming the file. Such a sample is
    /// kept, reported with status `invalid` and counted, never dropped.
    pub unavailable: Option<String>,
}

/// A per-sample load result: configuration errors (a missing `--mano-dir`,
/// a bad flag) stop the run; a sample's unreadable files make it
/// [`Record::unavailable`].
pub fn or_unavailable(r: crate::Result<Record>, id: &str, ann_id: &str) -> crate::Result<Record> {
    match r {
        Err(e @ crate::Error::Config(_)) => Err(e),
        Err(e) => Ok(Record::unavailable(id, ann_id, e.to_string())),
        ok => ok,
    }
}

impl Record {
    /// Reads the GT object mesh (mesh-file frame; see `gt_mesh_to_camera`):
    /// the file, or the part of it [`Record::gt_mesh_objects`] selects.
    pub fn read_gt_mesh(&self) -> crate::Result<crate::geometry::TriMesh> {
        match self.gt_mesh_objects {
            MeshObjects::All => crate::formats::read_mesh(&self.gt_mesh),
            MeshObjects::First => crate::formats::obj_official::read_obman_first_object(&self.gt_mesh),
        }
    }

    /// [`Record::read_gt_mesh`] from the file's bytes, already read (the
    /// scorer reads them once for the input digest, the GT sample cache and
    /// the mesh). The ObMan first-object rule reads the file itself.
    pub fn parse_gt_mesh(&self, bytes: &[u8]) -> crate::Result<crate::geometry::TriMesh> {
        match self.gt_mesh_objects {
            MeshObjects::All => crate::formats::parse_mesh(&self.gt_mesh, bytes),
            MeshObjects::First => crate::formats::obj_official::read_obman_first_object(&self.gt_mesh),
        }
    }

    /// A split sample whose files could not be read: every other field is a
    /// placeholder that nothing reads, since the scorer stops at `unavailable`.
    pub fn unavailable(id: &str, ann_id: &str, reason: String) -> Record {
        const I: Mat4 = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];
        Record {
            id: id.into(),
            ann_id: ann_id.into(),
            gt_mesh: PathBuf::new(),
            gt_mesh_objects: MeshObjects::All,
            gt_mesh_to_camera: None,
            obj_name: None,
            obj_transform: I,
            hand_palm: [0.0; 3],
            hand_joints: None,
            hand_mesh: None,
            hand_verts: None,
            hand_mano: None,
            hand_side: HandSide::Right,
            intrinsics: None,
            bbox: None,
            unavailable: Some(reason),
        }
    }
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
