//! Geometry: triangle meshes, seeded surface sampling, exact nearest
//! neighbours, and the few vector/matrix helpers the protocol needs.
//!
//! One module per geometric operation, so that each query has one home.

pub mod mesh;
pub mod nearest;
pub mod sampler;
pub mod shapes;
pub mod vecmath;

pub use mesh::TriMesh;
