//! Datasets: every loader ends in the same [`Record`] per test sample (camera
//! frame, OpenCV axes, metres), so nothing downstream knows which dataset a
//! sample came from.
//!
//! - [`layout`]: the official HORT preprocessed layout (COCO-style annotation
//!   JSON, split JSON of annotation ids, `mesh_obj/<id>.obj`), shared by every
//!   dataset stored that way.
//! - [`synth`]: the embedded synthetic benchmark, written in that layout.
//! - [`split`]: split id lists, id validation and the split hash.

pub mod catalog;
pub mod crop;
pub mod dexycb;
pub mod gt_cache;
pub mod hands;
pub mod ho3d;
pub mod layout;
pub mod mow;
pub mod obman;
pub mod source;
pub mod record;
pub mod split;
pub mod synth;
pub mod synth_hand;
pub mod ycb;

pub use record::{Dataset, HandSide, MeshObjects, Record};
