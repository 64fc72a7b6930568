//! Predictions: one trait ([`Predictor`]), many sources — the built-in
//! reference predictors ([`builtin`]), per-sample prediction files
//! ([`files`]) and the candle HORT model ([`hort`]). Other methods' outputs
//! are validated and converted into the [`files`] layout by [`import`].

pub mod builtin;
pub mod files;
pub mod hort;
pub mod import;

use crate::datasets::Record;
use crate::eval::SampleFailure;
use crate::geometry::TriMesh;
use crate::placement::PredictedCloud;
use std::collections::{BTreeMap, BTreeSet};

/// A source of predictions for records.
pub trait Predictor: Send + Sync {
    /// The method name used in reports and as the run folder name.
    fn name(&self) -> String;
    /// The predictor's parameters, recorded in the run manifest.
    fn params(&self) -> BTreeMap<String, String>;
    /// The prediction for one record. `gt_mesh` is the sample's GT object mesh
    /// in the camera frame (used only by the GT-based reference predictors);
    /// `run_seed` seeds any randomness through [`crate::rng::Rng::for_stream`].
    fn predict(&self, record: &Record, gt_mesh: &TriMesh, run_seed: u64) -> Result<PredictedCloud, SampleFailure>;
    /// Predictions this source holds for ids outside the split (reported,
    /// never scored). Sources generated per record have none.
    fn extra_ids(&self, _split_ids: &BTreeSet<&str>) -> Vec<String> {
        Vec::new()
    }
    /// The files this source reads to predict `record` (their content is
    /// part of the sample's input digest, [`crate::eval::RecordInputs`]);
    /// none for predictions computed from the record alone.
    fn input_files(&self, _record: &Record) -> Vec<std::path::PathBuf> {
        Vec::new()
    }
    /// Tells the predictor its run folder (before any `predict`), for
    /// sources that write files of their own (the HORT model's JSON outputs).
    fn set_output_dir(&self, _dir: &std::path::Path) {}
}

/// Builds a predictor from its name on the command line.
pub fn by_name(name: &str, opts: &builtin::BuiltinOptions) -> crate::Result<Box<dyn Predictor>> {
    Ok(match name {
        "gt" => Box::new(builtin::GtSurface { points: opts.points }),
        "gt-noisy" => Box::new(builtin::GtNoisy { points: opts.points, sigma_mm: opts.noise_mm }),
        "palm-sphere" => Box::new(builtin::PalmSphere { points: opts.points, radius_mm: opts.sphere_radius_mm }),
        "hand-sphere" => Box::new(builtin::HandSphere { points: opts.points, radius_mm: opts.sphere_radius_mm }),
        other => {
            return Err(crate::Error::Config(format!(
                "unknown predictor `{other}` (built-in: {}); use --predictions DIR for files",
                builtin::NAMES.iter().chain(&builtin::HAND_NAMES).copied().collect::<Vec<_>>().join(", ")
            )));
        }
    })
}
