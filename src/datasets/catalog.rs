//! The datasets and named splits hortbench knows: for each, where the
//! official HORT preprocessed layout keeps its files, and the split
//! definition shipped in `splits/<dataset>_<split>.toml` (the rule that
//! derives the id list, the expected count and the sha256 of the sorted ids).

use super::layout::{GtMeshRule, Layout};
use crate::{Error, Result};
use serde::Deserialize;
use std::path::PathBuf;

/// A dataset hortbench can load.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DatasetName {
    /// The embedded synthetic benchmark.
    Synth,
    /// ObMan (synthetic renders of ShapeNet objects).
    Obman,
    /// DexYCB.
    Dexycb,
    /// HO3D v3.
    Ho3d,
    /// MOW (in-the-wild images).
    Mow,
}

impl DatasetName {
    /// The name used in run folders and manifests.
    pub fn as_str(&self) -> &'static str {
        match self {
            DatasetName::Synth => "synth",
            DatasetName::Obman => "obman",
            DatasetName::Dexycb => "dexycb",
            DatasetName::Ho3d => "ho3d",
            DatasetName::Mow => "mow",
        }
    }

    /// The split used when `--split` is not given (the one HORT reports).
    pub fn default_split(&self) -> &'static str {
        match self {
            DatasetName::Synth | DatasetName::Obman | DatasetName::Mow => "test",
            DatasetName::Dexycb => "s0-test",
            DatasetName::Ho3d => "s1-test",
        }
    }
}

/// One named split definition (`splits/<dataset>_<split>.toml`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SplitSpec {
    /// `<dataset>-<split>`.
    pub name: String,
    /// The dataset name.
    pub dataset: String,
    /// The split name (`--split`).
    pub split: String,
    /// How the id list is derived from the dataset.
    pub rule: String,
    /// The number of ids.
    pub expected_count: usize,
    /// sha256 of the ids sorted ascending and joined by "\n" (see
    /// [`super::split::split_hash`]).
    pub sha256_sorted_ids: String,
    /// The official split file, relative to the HORT dataset folder.
    #[serde(default)]
    pub official_split_file: Option<String>,
    /// Where the count and hash were taken from.
    #[serde(default)]
    pub source: Option<String>,
    /// Parts of the rule the public code does not confirm.
    #[serde(default)]
    pub unconfirmed: Vec<String>,
}

/// The split definitions shipped with hortbench (embedded at build time).
pub const SPLIT_FILES: [(&str, &str); 7] = [
    ("synth_test.toml", include_str!("../../splits/synth_test.toml")),
    ("obman_test.toml", include_str!("../../splits/obman_test.toml")),
    ("dexycb_s0-test.toml", include_str!("../../splits/dexycb_s0-test.toml")),
    ("dexycb_s0-test-gsdf.toml", include_str!("../../splits/dexycb_s0-test-gsdf.toml")),
    ("dexycb_s1-test.toml", include_str!("../../splits/dexycb_s1-test.toml")),
    ("ho3d_s1-test.toml", include_str!("../../splits/ho3d_s1-test.toml")),
    ("mow_test.toml", include_str!("../../splits/mow_test.toml")),
];

/// Every shipped split definition.
pub fn split_specs() -> Result<Vec<SplitSpec>> {
    SPLIT_FILES
        .iter()
        .map(|(file, text)| {
            toml::from_str::<SplitSpec>(text).map_err(|e| Error::format(PathBuf::from("splits").join(file), format!("invalid split definition: {e}")))
        })
        .collect()
}

/// The definition of `split` of `dataset`.
pub fn split_spec(dataset: DatasetName, split: &str) -> Result<SplitSpec> {
    let all = split_specs()?;
    let names: Vec<String> = all.iter().filter(|s| s.dataset == dataset.as_str()).map(|s| s.split.clone()).collect();
    all.into_iter().find(|s| s.dataset == dataset.as_str() && s.split == split).ok_or_else(|| {
        Error::Config(format!("{} has no split `{split}` (known: {})", dataset.as_str(), names.join(", ")))
    })
}

/// The official HORT preprocessed layout of a split, relative to the HORT
/// dataset folder (`datasets/<dataset>/` in the HORT repositories).
pub fn official_layout(dataset: DatasetName, split: &str) -> Result<Layout> {
    let spec = split_spec(dataset, split)?;
    let p = |s: &str| PathBuf::from(s);
    let per_sample = |d: &str| GtMeshRule::PerSample(p(d));
    let models = GtMeshRule::ModelPosed { models_dir: p("data/models"), file: super::ycb::MODEL_FILE.into() };
    let (annotation, gt_mesh, hand): (Vec<PathBuf>, GtMeshRule, Option<PathBuf>) = match (dataset, split) {
        (DatasetName::Synth, _) => return Ok(super::synth::layout()),
        (DatasetName::Obman, _) => (
            vec![p("data/obman_test.json"), p("obman_test.json")],
            per_sample("data/test/mesh_obj"),
            Some(p("data/test/mesh_hand")),
        ),
        (DatasetName::Dexycb, "s1-test") => {
            (vec![p("data/dexycb_test_s1.json"), p("dexycb_test_s1_t.json")], models, None)
        }
        (DatasetName::Dexycb, _) => (
            vec![p("data/dexycb_test_s0.json"), p("dexycb_test_s0_t.json")],
            per_sample("data/mesh_data/mesh_obj"),
            Some(p("data/mesh_data/mesh_hand")),
        ),
        (DatasetName::Ho3d, _) => (vec![p("data/ho3dv3_test_s1.json"), p("ho3dv3_test_s1_t.json")], models, None),
        (DatasetName::Mow, _) => (
            vec![p("data/mow_test_s0.json"), p("mow_test.json")],
            per_sample("data/mesh_obj"),
            Some(p("data/mesh_hand")),
        ),
    };
    let split_file = spec.official_split_file.clone().map(PathBuf::from).ok_or_else(|| {
        Error::Config(format!("split {} has no official split file", spec.name))
    })?;
    // obman.py hard-codes the camera (its annotations have no intrinsics).
    let fixed_intrinsics = (dataset == DatasetName::Obman).then_some(super::obman::INTRINSICS);
    Ok(Layout { dataset: dataset.as_str().into(), split: split.into(), annotation, split_file, gt_mesh, mesh_hand_dir: hand, fixed_intrinsics })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_split_definition_parses_and_names_itself() {
        let specs = split_specs().unwrap();
        assert_eq!(specs.len(), SPLIT_FILES.len());
        for (s, (file, _)) in specs.iter().zip(SPLIT_FILES) {
            assert_eq!(format!("{}_{}.toml", s.dataset, s.split), file);
            assert_eq!(s.name, format!("{}-{}", s.dataset, s.split));
            assert_eq!(s.sha256_sorted_ids.len(), 64, "{file}");
        }
    }

    #[test]
    fn every_dataset_has_its_default_split() {
        for d in [DatasetName::Synth, DatasetName::Obman, DatasetName::Dexycb, DatasetName::Ho3d, DatasetName::Mow] {
            let l = official_layout(d, d.default_split()).unwrap();
            assert_eq!(l.dataset, d.as_str());
        }
    }
}
