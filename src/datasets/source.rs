//! Opening a dataset split from the command line's point of view: which
//! dataset, which split, where its root is, and in which of the two layouts
//! (the official HORT preprocessed layout, or the raw release) it is stored.
//! Every loader ends in the same [`Dataset`] of [`Record`]s.

use super::catalog::{DatasetName, official_layout, split_spec};
use super::hands::ManoDir;
use super::record::{Dataset, MeshObjects};
use super::split::{read_split, split_hash};
use super::{dexycb, ho3d, layout, mow, obman};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// Which on-disk layout a root holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LayoutKind {
    /// Detect it: the official layout when its files are there, else the raw release.
    Auto,
    /// The official HORT preprocessed layout (COCO-style JSON, split JSON, meshes).
    Official,
    /// The dataset's own release files.
    Raw,
}

/// Everything that selects the records of a run.
#[derive(Clone, Debug)]
pub struct Source {
    /// The dataset.
    pub dataset: DatasetName,
    /// The split name (`test`, `s0-test`, …).
    pub split: String,
    /// The dataset root.
    pub root: PathBuf,
    /// The layout.
    pub layout: LayoutKind,
    /// An official split file to take the ids from instead of the rule
    /// (raw layout) or instead of the layout's own split file (official).
    pub split_file: Option<PathBuf>,
    /// HO3D, raw layout: HORT's frame list (`test_s1.json`, entries
    /// `evaluation-<SEQ>-<NNNN>`), whose positions are the annotation ids.
    pub frame_list: Option<PathBuf>,
    /// The MANO models, for raw layouts that store hands as MANO parameters.
    pub mano: std::sync::Arc<ManoDir>,
    /// ObMan, raw layout: which objects of a ShapeNet OBJ are the GT
    /// (`--obman-objects`; `None` = [`MeshObjects::First`], ObMan's toolkit).
    /// Given for any other dataset or layout, it is an error.
    pub obman_objects: Option<MeshObjects>,
}

/// The raw-release files each dataset's root must hold.
pub fn raw_markers(d: DatasetName) -> &'static [&'static str] {
    match d {
        DatasetName::Synth => &[],
        DatasetName::Obman => obman::RAW_FILES,
        DatasetName::Dexycb => dexycb::RAW_FILES,
        DatasetName::Ho3d => ho3d::RAW_FILES,
        DatasetName::Mow => &mow::RAW_FILES,
    }
}

fn missing_raw(d: DatasetName, root: &Path) -> Vec<PathBuf> {
    raw_markers(d).iter().map(|m| root.join(m)).filter(|p| !p.exists()).collect()
}

/// Resolves `Auto` for a root: official when nothing it needs is missing,
/// raw when the raw markers are there, else an error describing both layouts
/// and the first missing paths of each.
pub fn detect(src: &Source) -> Result<LayoutKind> {
    if !src.root.is_dir() {
        return Err(Error::Config(format!("dataset root {} is not a folder", src.root.display())));
    }
    let official = official_layout(src.dataset, &src.split)?;
    let miss_official = official.missing_paths(&src.root);
    match src.layout {
        LayoutKind::Official | LayoutKind::Raw => return Ok(src.layout),
        LayoutKind::Auto => {}
    }
    if miss_official.is_empty() {
        return Ok(LayoutKind::Official);
    }
    let miss_raw = missing_raw(src.dataset, &src.root);
    if miss_raw.is_empty() && src.dataset != DatasetName::Synth {
        return Ok(LayoutKind::Raw);
    }
    let list = |v: &[PathBuf]| v.iter().take(3).map(|p| format!("    missing: {}", p.display())).collect::<Vec<_>>().join("\n");
    Err(Error::Config(format!(
        "{} does not look like a {} dataset root.\n  official HORT layout: {}\n{}\n  raw release: {}\n{}",
        src.root.display(),
        src.dataset.as_str(),
        official.describe(),
        list(&miss_official),
        raw_markers(src.dataset).join(", "),
        list(&miss_raw)
    )))
}

/// Loads the records of a split.
pub fn open(src: &Source) -> Result<Dataset> {
    let spec = split_spec(src.dataset, &src.split)?;
    let kind = detect(src)?;
    if let Some(o) = src.obman_objects
        && (src.dataset != DatasetName::Obman || kind != LayoutKind::Raw)
    {
        return Err(Error::Config(format!(
            "--obman-objects {} applies to the raw ObMan release only (ShapeNet models); {} in the {} layout has none",
            format!("{o:?}").to_lowercase(),
            src.dataset.as_str(),
            format!("{kind:?}").to_lowercase()
        )));
    }
    let mut ds = match kind {
        LayoutKind::Official | LayoutKind::Auto => {
            let mut l = official_layout(src.dataset, &src.split)?;
            if let Some(f) = &src.split_file {
                l.split_file = std::path::absolute(f).map_err(|e| Error::io(f, e))?;
            }
            layout::load(&src.root, &l)?
        }
        LayoutKind::Raw => {
            let ids = match &src.split_file {
                Some(f) => Some(read_split(f)?),
                None => None,
            };
            let split_file = src.split_file.clone().unwrap_or_else(|| PathBuf::from(format!("(rule of splits/{}_{}.toml)", spec.dataset, spec.split)));
            match src.dataset {
                DatasetName::Synth => return Err(Error::Config("synth has no raw layout".into())),
                DatasetName::Obman => obman::load_raw(&src.root, ids, split_file, src.obman_objects.unwrap_or(MeshObjects::First))?,
                DatasetName::Dexycb => dexycb::load_raw(&src.root, &src.split, ids, &src.mano, split_file)?,
                DatasetName::Ho3d => ho3d::load_raw(&src.root, ids, src.frame_list.as_deref(), split_file)?,
                DatasetName::Mow => mow::load_raw(&src.root, ids, &src.mano, split_file)?,
            }
        }
    };
    ds.split = src.split.clone();
    let ann_ids: Vec<String> = ds.records.iter().map(|r| r.ann_id.clone()).collect();
    ds.split_hash = split_hash(&ann_ids);
    Ok(ds)
}
