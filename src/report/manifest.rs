//! `run.toml`: the fully resolved configuration of a run and where its inputs
//! came from (hortbench version and git revision, seed, dataset, split and
//! its hash, method and parameters, protocol choices). Thread count and
//! timestamps are deliberately absent: the same configuration gives the same
//! bytes in every report file at any thread count.

use super::{Exporter, RunReport};
use crate::eval::EvalConfig;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;

/// The manifest of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// hortbench version.
    pub hortbench_version: String,
    /// git revision of the build.
    pub git_revision: String,
    /// Hash of everything that determines the kept distances (see [`config_hash`]).
    pub config_hash: String,
    /// The scoring configuration.
    pub eval: EvalConfig,
    /// F-score thresholds reported (mm).
    pub fscore_thresholds_mm: Vec<f64>,
    /// The method.
    pub method: MethodInfo,
    /// The dataset split.
    pub dataset: DatasetInfo,
    /// The protocol choices, in words.
    pub protocol: BTreeMap<String, String>,
    /// Prediction files whose id is not in the split (ignored).
    pub extra_predictions: Vec<String>,
    /// Set when the run scored one shard of the split (`run --shard I/N`);
    /// everything else, the config hash included, is the unsharded run's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardInfo>,
}

impl Manifest {
    /// The manifest of a run of `method` on `dataset` under `eval`: this
    /// build's version, the config hash, the protocol in words.
    pub fn new(eval: &EvalConfig, thresholds_um: &[u32], method: MethodInfo, dataset: &DatasetInfo, extra_predictions: Vec<String>, shard: Option<ShardInfo>) -> Manifest {
        Manifest {
            hortbench_version: crate::VERSION.into(),
            git_revision: crate::GIT_REVISION.into(),
            config_hash: config_hash(eval, &method, dataset),
            eval: eval.clone(),
            fscore_thresholds_mm: thresholds_um.iter().map(|&t| t as f64 / 1000.0).collect(),
            method,
            dataset: dataset.clone(),
            protocol: protocol_of(eval),
            extra_predictions,
            shard,
        }
    }
}

/// Which slice of the split a sharded run scored: the split ids sorted, the
/// ids at positions p with p mod `count` = `index` (0-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardInfo {
    /// This shard, 0-based.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
    /// Split ids in this shard.
    pub samples: usize,
}

/// The method of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodInfo {
    /// Method name.
    pub name: String,
    /// Its parameters.
    pub params: BTreeMap<String, String>,
}

/// The dataset split of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DatasetInfo {
    /// Dataset name.
    pub name: String,
    /// Split name.
    pub split: String,
    /// Dataset root.
    pub root: String,
    /// Annotation file.
    pub annotation_file: String,
    /// Split file.
    pub split_file: String,
    /// sha256 of the sorted split ids.
    pub split_hash: String,
    /// Number of split ids.
    pub samples: usize,
    /// Generator parameters for generated datasets (`synth`).
    pub generator: BTreeMap<String, String>,
}

/// The protocol choices recorded in every manifest.
pub fn protocol() -> BTreeMap<String, String> {
    BTreeMap::from([
        ("placement".into(), "R*pointclouds_up + R*objtrans + GT palm (R = cam_extr); camera-frame clouds as is; no ICP, no scale".into()),
        ("gt_sampling".into(), format!("area-weighted surface sampling, trimesh sample_surface rule, hortbench sampler v{}", crate::geometry::sampler::SURFACE_SAMPLER_VERSION)),
        ("pred_resampling".into(), "draws with replacement from the placed prediction".into()),
        ("nearest_neighbour".into(), "exact: uniform grid with a provable bound, kiddo kd-tree for the rest; f32 search, f64 distances".into()),
        ("distance_histogram".into(), format!("{} um bins up to {} mm", crate::metrics::distances::BIN_UM, crate::metrics::distances::MAX_UM / 1000)),
        ("reduction".into(), "mean (and median) over scored samples; failed samples counted, not averaged".into()),
        ("rng".into(), "xoshiro256++ per (seed, stream, sample id)".into()),
    ])
}

/// The protocol choices of a run configuration: [`protocol`], plus the
/// contact definition when the run scores contact.
pub fn protocol_of(eval: &EvalConfig) -> BTreeMap<String, String> {
    let mut p = protocol();
    if let Some(c) = &eval.contact {
        let route = match c.route {
            crate::metrics::contact::ContactRoute::Points => {
                format!("object points against the GT hand mesh, contact within {} mm of its surface", c.tolerance_m * 1000.0)
            }
            other => format!("{} (alpha shape with alpha = {} mm, enclosed voids filled), then mesh against mesh", other.as_str(), c.alpha_m * 1000.0),
        };
        let hand = match c.hand {
            crate::metrics::contact::HandSource::Predicted => "the method's predicted hand mesh (<id>_hand.ply)",
            _ => "GT hand",
        };
        p.insert(
            "contact".into(),
            format!(
                "gSDF eval_contact: S = signed distance of every hand vertex (+1e-10 m) to the object, sign |winding number| > 1/2; \
                 5 mm grid over the padded box overlap for the volume; {hand} closed at its boundary loops by fans; route: {route}; \
                 mesh predictions: the mesh itself (route mesh)"
            ),
        );
    }
    p
}

/// Hash of what determines the kept distances: version, scoring config,
/// method and parameters, dataset and split hash.
pub fn config_hash(eval: &EvalConfig, method: &MethodInfo, dataset: &DatasetInfo) -> String {
    let key = serde_json::json!({
        "version": crate::VERSION,
        "sampler": crate::geometry::sampler::SURFACE_SAMPLER_VERSION,
        "eval": eval,
        "method": method,
        "dataset": { "name": dataset.name, "split": dataset.split, "root": dataset.root, "split_hash": dataset.split_hash, "generator": dataset.generator },
    });
    let mut h = Sha256::new();
    h.update(key.to_string().as_bytes());
    crate::datasets::split::hex(&h.finalize()[..16])
}

/// One field where two configurations differ: its dotted path
/// (`eval.seed`, `method.params.dir`) and both values in plain text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Difference {
    /// The field's dotted path.
    pub field: String,
    /// Its value in the first configuration (`(absent)` when it has none).
    pub a: String,
    /// Its value in the second.
    pub b: String,
}

impl std::fmt::Display for Difference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {} vs {}", self.field, self.a, self.b)
    }
}

/// The leaf fields where two serialisable values differ, in path order:
/// what a refusal names ("eval.seed 3 vs 0"), never escaped JSON.
pub fn differences<T: Serialize>(a: &T, b: &T) -> Vec<Difference> {
    fn leaves(prefix: &str, v: &serde_json::Value, out: &mut BTreeMap<String, String>) {
        match v {
            serde_json::Value::Object(m) if !m.is_empty() => {
                for (k, x) in m {
                    let p = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                    leaves(&p, x, out);
                }
            }
            serde_json::Value::String(s) => {
                out.insert(prefix.to_string(), s.clone());
            }
            other => {
                out.insert(prefix.to_string(), other.to_string());
            }
        }
    }
    let (mut x, mut y) = (BTreeMap::new(), BTreeMap::new());
    leaves("", &serde_json::to_value(a).expect("configurations serialise"), &mut x);
    leaves("", &serde_json::to_value(b).expect("configurations serialise"), &mut y);
    let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
    let absent = || "(absent)".to_string();
    keys.into_iter()
        .filter(|k| x.get(*k) != y.get(*k))
        .map(|k| Difference { field: k.clone(), a: x.get(k).cloned().unwrap_or_else(absent), b: y.get(k).cloned().unwrap_or_else(absent) })
        .collect()
}

/// Differences as one line (at most `limit`, then a count).
pub fn differences_text(d: &[Difference], limit: usize) -> String {
    let mut parts: Vec<String> = d.iter().take(limit).map(|x| x.to_string()).collect();
    if d.len() > limit {
        parts.push(format!("and {} more", d.len() - limit));
    }
    parts.join("; ")
}

/// The manifest exporter.
pub struct ManifestToml;

impl Exporter for ManifestToml {
    fn file_name(&self) -> &'static str {
        "run.toml"
    }

    fn render(&self, runs: &[&RunReport]) -> Result<Vec<u8>> {
        to_toml(&runs.first().ok_or_else(|| Error::Config("no run to write".into()))?.manifest)
    }
}

/// The bytes of `run.toml` for a manifest.
pub fn to_toml(m: &Manifest) -> Result<Vec<u8>> {
    let text = toml::to_string(m).map_err(|e| Error::Report { path: "run.toml".into(), msg: e.to_string() })?;
    Ok(format!("# hortbench run manifest\n{text}").into_bytes())
}

/// Reads a run manifest.
pub fn read(path: &Path) -> Result<Manifest> {
    let bytes = crate::error::read_file(path)?;
    let text = String::from_utf8(bytes).map_err(|_| Error::format(path, "not UTF-8"))?;
    toml::from_str(&text).map_err(|e| Error::format(path, format!("invalid run manifest: {e}")))
}
