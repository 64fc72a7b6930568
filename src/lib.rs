//! hortbench: reproducible evaluation of hand-held object reconstruction.
//!
//! The library is one pipeline that every sample flows through once, in one
//! direction (see `README.md`, "Architecture"):
//!
//! ```text
//! dataset record -> prediction -> placement -> sampling -> distances -> scores -> report
//!  (datasets)       (predictors)   (placement)  (geometry)   (metrics)    (metrics)  (report)
//! ```
//!
//! The binary (`src/main.rs`) is a thin layer over [`cli`]; everything else
//! returns typed errors ([`Error`]).
#![deny(missing_docs)]

pub mod cli;
pub mod datasets;
pub mod error;
pub mod eval;
pub mod formats;
pub mod geometry;
pub mod metrics;
pub mod model;
pub mod placement;
pub mod predictors;
pub mod render;
pub mod report;
pub mod rng;
pub mod sweep;

pub use error::{Error, Result};

/// The allocator of the `hortbench` binary and of the benchmarks, each of
/// which declares it with `#[global_allocator]` (a library does not impose
/// one on its users). glibc's malloc gave freed arenas back to the system
/// and page-faulted them in again on every sample; mimalloc keeps them for
/// reuse (one contact sample: 5.6 → 4.3 ms; README, "Allocator").
pub use mimalloc::MiMalloc as Allocator;

/// The hortbench version string recorded in every run manifest.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The git revision the binary was built from (`unknown` outside a checkout).
pub const GIT_REVISION: &str = env!("HORTBENCH_GIT_REVISION");
