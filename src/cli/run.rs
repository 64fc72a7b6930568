//! `hortbench run`: load a split, score every method, write one run folder
//! per method (`<out>/<dataset>-<split>/<method>/`) plus the combined tables,
//! and print the table on stdout.

use crate::datasets::{Dataset, synth};
use crate::eval::{EvalConfig, Job, evaluate};
use crate::metrics::Metric;
use crate::metrics::contact::{ContactOptions, ContactRoute, HandSource};
use crate::placement::PlacementOptions;
use crate::predictors::builtin::{BuiltinOptions, NAMES};
use crate::predictors::files::FilePredictions;
use crate::predictors::{Predictor, by_name};
use crate::report::manifest::{DatasetInfo, Manifest, MethodInfo};
use crate::report::run_dir::{self, WriteMode};
use crate::report::store::{self, Appender};
use crate::report::jsonl::LiveEvents;
use crate::report::{Exporter, RunReport, latex::LatexTable, markdown::MarkdownTable, write_run_dir};
use crate::{Error, Result};
use crate::datasets::source::{LayoutKind, Source};
use clap::{Args, ValueEnum};
use std::collections::{BTreeMap, BTreeSet};
use std::io::IsTerminal;
use std::path::PathBuf;

pub use crate::datasets::catalog::DatasetName;

/// The dataset split a command works on: shared by `run`, `sweep`,
/// `validate`, `import`, `inspect` and `splits verify`, so that all of them
/// load it the same way. A flag that the chosen dataset and layout do not use
/// is a usage error ([`SplitArgs::check_used`]), never silently ignored.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Dataset")]
pub struct SplitArgs {
    /// The dataset.
    #[arg(long, value_enum, default_value_t = DatasetName::Synth)]
    pub dataset: DatasetName,
    /// The dataset root: the HORT dataset folder (official layout) or the
    /// release folder (raw layout). synth: a folder written by `hortbench
    /// synth` (default: the embedded benchmark, generated in the cache folder).
    #[arg(long)]
    pub root: Option<PathBuf>,
    /// The split (default: the one HORT reports: dexycb s0-test, ho3d s1-test, else test).
    #[arg(long)]
    pub split: Option<String>,
    /// The on-disk layout of --root (synth has only the official one).
    #[arg(long, value_enum, default_value_t = LayoutKind::Auto)]
    pub layout: LayoutKind,
    /// An official split JSON to take the ids from (instead of the layout's
    /// split file, or of the split rule for a raw release).
    #[arg(long)]
    pub split_file: Option<PathBuf>,
    /// HO3D raw layout only: HORT's frame list (test_s1.json) whose positions are the ids.
    #[arg(long)]
    pub frame_list: Option<PathBuf>,
    /// Folder with MANO_RIGHT.pkl and MANO_LEFT.pkl (raw DexYCB and MOW hands;
    /// the noisy-hand sweep on real datasets).
    #[arg(long)]
    pub mano_dir: Option<PathBuf>,
    /// ObMan raw layout: which `o` objects of a ShapeNet model are the GT
    /// object: `first` (default; ObMan's toolkit loads the first) or `all`.
    #[arg(long, value_enum)]
    pub obman_objects: Option<crate::datasets::MeshObjects>,
    /// Cache folder (the generated synth benchmark, GT surface samples); see
    /// the README for the default.
    #[arg(long)]
    pub cache_dir: Option<PathBuf>,
    /// Seed of the generated synth benchmark (synth without --root) [default: 2025].
    #[arg(long)]
    pub synth_seed: Option<u64>,
    /// Number of samples of the generated synth benchmark (synth without
    /// --root) [default: 40].
    #[arg(long, value_parser = parse_count)]
    pub synth_count: Option<usize>,
}

/// Parses a count that must be at least 1 (`--limit`, `--synth-count`, …).
pub fn parse_count(s: &str) -> std::result::Result<usize, String> {
    let n: usize = s.trim().parse().map_err(|_| format!("`{s}` is not a whole number"))?;
    if n == 0 {
        return Err("must be at least 1".into());
    }
    Ok(n)
}

impl SplitArgs {
    /// Whether the records come from the synth benchmark generated in the
    /// cache folder (synth without `--root`).
    pub fn generated(&self) -> bool {
        self.dataset == DatasetName::Synth && self.root.is_none()
    }

    /// The source these arguments select. `--root` is required except for
    /// synth, whose benchmark is generated in the cache folder if missing.
    pub fn source(&self) -> Result<Source> {
        if !self.generated() {
            for (given, flag) in [(self.synth_seed.is_some(), "--synth-seed"), (self.synth_count.is_some(), "--synth-count")] {
                if given {
                    return Err(Error::Config(format!("{flag} applies to the generated synth benchmark (--dataset synth without --root)")));
                }
            }
        }
        let root = match (&self.root, self.dataset) {
            (Some(r), _) => r.clone(),
            (None, DatasetName::Synth) => synth::ensure(&super::cache_dir(self.cache_dir.clone()), self.synth_seed(), self.synth_count())?,
            (None, other) => return Err(Error::Config(format!("--dataset {} needs --root", other.as_str()))),
        };
        Ok(Source {
            dataset: self.dataset,
            split: self.split.clone().unwrap_or_else(|| self.dataset.default_split().to_string()),
            root,
            layout: self.layout,
            split_file: self.split_file.clone(),
            frame_list: self.frame_list.clone(),
            mano: std::sync::Arc::new(crate::datasets::hands::ManoDir::new(self.mano_dir.clone())),
            obman_objects: self.obman_objects,
        })
    }

    /// The generated synth benchmark's seed.
    pub fn synth_seed(&self) -> u64 {
        self.synth_seed.unwrap_or(synth::DEFAULT_SEED)
    }

    /// The generated synth benchmark's sample count.
    pub fn synth_count(&self) -> usize {
        self.synth_count.unwrap_or(synth::DEFAULT_COUNT)
    }

    /// Refuses the flags that the loaded source did not use: `--frame-list`
    /// outside HO3D's raw layout, `--mano-dir` that no loader consulted
    /// (`mano_needed_later`: the command itself will use it, as the sweep
    /// does), `--cache-dir` with nothing to cache (`caches`: the command
    /// caches GT samples).
    pub fn check_used(&self, src: &Source, kind: LayoutKind, mano_needed_later: bool, caches: bool) -> Result<()> {
        if self.frame_list.is_some() && !(self.dataset == DatasetName::Ho3d && kind == LayoutKind::Raw) {
            return Err(Error::Config(format!(
                "--frame-list applies to HO3D's raw layout only (this is {} in the {} layout)",
                self.dataset.as_str(),
                layout_name(kind)
            )));
        }
        if self.mano_dir.is_some() && !mano_needed_later && !src.mano.was_used() {
            return Err(Error::Config(format!(
                "--mano-dir is not used here: {} in the {} layout carries its hands without MANO (the raw DexYCB and MOW layouts, and the noisy-hand sweep on real datasets, read it)",
                self.dataset.as_str(),
                layout_name(kind)
            )));
        }
        if self.cache_dir.is_some() && !caches && !self.generated() {
            return Err(Error::Config("--cache-dir is not used here: nothing is generated or cached (it holds the generated synth benchmark and GT surface samples)".into()));
        }
        Ok(())
    }
}

fn layout_name(kind: LayoutKind) -> &'static str {
    match kind {
        LayoutKind::Raw => "raw",
        _ => "official",
    }
}

/// Built-in models of `run --model`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ModelName {
    /// The candle HORT network.
    Hort,
}

/// The built-in reference predictors (`run` and `sweep`). A parameter of a
/// predictor the command does not score is a usage error.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Built-in predictors")]
pub struct BuiltinArgs {
    /// Built-in predictors to score, comma-separated: gt, gt-noisy,
    /// palm-sphere, hand-sphere. Default in `run`: gt, gt-noisy and
    /// palm-sphere when no other method is given; in `sweep`: palm-sphere
    /// and hand-sphere.
    #[arg(long, value_delimiter = ',')]
    pub predictor: Vec<String>,
    /// Points per built-in prediction (HORT outputs 16,384) [default: 16384].
    #[arg(long, value_parser = parse_count)]
    pub builtin_points: Option<usize>,
    /// σ of gt-noisy, mm [default: 2].
    #[arg(long, value_name = "MM")]
    pub noise_mm: Option<f64>,
    /// Radius of palm-sphere and hand-sphere, mm [default: 40].
    #[arg(long, value_name = "MM")]
    pub sphere_radius_mm: Option<f64>,
}

impl BuiltinArgs {
    /// The options of the built-in predictors.
    pub fn options(&self) -> BuiltinOptions {
        BuiltinOptions {
            points: self.builtin_points.unwrap_or(16_384),
            noise_mm: self.noise_mm.unwrap_or(2.0),
            sphere_radius_mm: self.sphere_radius_mm.unwrap_or(40.0),
        }
    }

    /// Builds the named predictors; refuses a parameter none of them uses.
    pub fn build(&self, names: &[String]) -> Result<Vec<Box<dyn Predictor>>> {
        let opts = self.options();
        let names: Vec<&str> = names.iter().map(|n| n.trim()).collect();
        let unused = |flag: &str, users: &[&str]| -> Result<()> {
            if names.iter().any(|n| users.contains(n)) {
                return Ok(());
            }
            let scored = if names.is_empty() { "no built-in predictor".to_string() } else { format!("only {}", names.join(", ")) };
            Err(Error::Config(format!("{flag} applies to {}, and this command scores {scored}", users.join(" and "))))
        };
        if self.builtin_points.is_some() {
            unused("--builtin-points", &["gt", "gt-noisy", "palm-sphere", "hand-sphere"])?;
        }
        if self.noise_mm.is_some() {
            unused("--noise-mm", &["gt-noisy"])?;
        }
        if self.sphere_radius_mm.is_some() {
            unused("--sphere-radius-mm", &["palm-sphere", "hand-sphere"])?;
        }
        if !(opts.noise_mm.is_finite() && opts.noise_mm >= 0.0) || !(opts.sphere_radius_mm.is_finite() && opts.sphere_radius_mm > 0.0) {
            return Err(Error::Config("--noise-mm must be a finite number >= 0 and --sphere-radius-mm a positive one".into()));
        }
        names.iter().map(|n| by_name(n, &opts)).collect()
    }
}

/// The scoring protocol's options (`run` and `sweep`): every one of them is
/// in the configuration hash and `run.toml`.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Protocol")]
pub struct ProtocolArgs {
    /// Run seed: every random draw derives from it and the sample id.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// GT surface samples per sample.
    #[arg(long, default_value_t = 30_000, value_parser = parse_count)]
    pub gt_points: usize,
    /// Draws with replacement from each prediction.
    #[arg(long, default_value_t = 30_000, value_parser = parse_count)]
    pub pred_points: usize,
    /// F-score thresholds in mm (multiples of 0.05 mm).
    #[arg(long, default_value = "5,10")]
    pub fscore_mm: String,
    /// Un-mirror left-hand predictions of the official JSON form (the
    /// official scorer does not).
    #[arg(long)]
    pub fix_left_mirror: bool,
}

/// The contact metrics (`run` and `sweep`); every option but `--contact`
/// needs `--contact`.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Contact")]
pub struct ContactArgs {
    /// Also score hand–object contact: contact ratio Cr, penetration depth
    /// Pd and intersection volume (gSDF's definitions) against the hand mesh.
    #[arg(long)]
    pub contact: bool,
    /// The hand of the contact metrics: the sample's GT hand mesh, the
    /// hand the method was given (not available yet), or the method's own
    /// predicted hand mesh (`<id>_hand.ply`; run only).
    #[arg(long, value_enum, default_value_t = HandArg::Gt, requires = "contact")]
    pub hand: HandArg,
    /// How a prediction enters the contact metrics: a point cloud meshed by
    /// its alpha shape (α = --alpha-mm; mesh predictions are their own
    /// mesh), or the object's points (a mesh's surface samples) tested
    /// against the hand.
    #[arg(long, value_enum, default_value_t = ContactRouteArg::AlphaMesh, requires = "contact")]
    pub contact_route: ContactRouteArg,
    /// α of the alpha shape of --contact-route alpha-mesh, mm [default: 10].
    #[arg(long, requires = "contact", value_name = "MM")]
    pub alpha_mm: Option<f64>,
    /// Contact tolerance of --contact-route points, mm: a point this close
    /// to the hand surface is in contact [default: 1].
    #[arg(long, requires = "contact", value_name = "MM")]
    pub contact_tolerance_mm: Option<f64>,
}

/// Where results go and how the work runs (`run` and `sweep`).
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Output")]
pub struct OutputArgs {
    /// Output folder.
    #[arg(long, default_value = "hortbench-runs")]
    pub out: PathBuf,
    /// Reuse the scored samples of an interrupted or finished run with the
    /// same configuration; samples whose input files changed are rescored.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Replace the results an earlier run left in the run folder (without
    /// it, a folder holding results is never overwritten).
    #[arg(long)]
    pub force: bool,
    /// Score only the first N split ids (a quick check; recorded in the manifest).
    #[arg(long, value_parser = parse_count)]
    pub limit: Option<usize>,
    /// Do not read or write cached GT surface samples.
    #[arg(long)]
    pub no_gt_cache: bool,
    /// Write each placed prediction and the GT samples as `clouds/<id>_pred.ply`
    /// and `clouds/<id>_gt.ply` in the run folder (binary PLY, camera frame).
    #[arg(long)]
    pub save_clouds: bool,
    /// Exit 0 even when some samples are missing or invalid (else 3).
    #[arg(long)]
    pub allow_failures: bool,
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long, value_parser = parse_count)]
    pub threads: Option<usize>,
    /// No progress bar and no notes on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

impl OutputArgs {
    /// How existing run folders are treated.
    pub fn write_mode(&self) -> WriteMode {
        if self.force {
            WriteMode::Force
        } else if self.resume {
            WriteMode::Resume
        } else {
            WriteMode::Fresh
        }
    }

    /// The thread pool of `--threads`.
    pub fn pool(&self) -> Result<rayon::ThreadPool> {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(t) = self.threads {
            b = b.num_threads(t);
        }
        b.build().map_err(|e| Error::Config(format!("thread pool: {e}")))
    }
}

/// The methods `run` scores besides the built-in predictors.
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Predictions")]
pub struct PredictionArgs {
    /// A folder of per-sample predictions (`<id>.json` official HORT files,
    /// or `<id>.ply` / `<id>.npy` camera-frame clouds).
    #[arg(long)]
    pub predictions: Option<PathBuf>,
    /// Method name of --predictions (default: the folder name) or of --model
    /// (default: hort), the run folder's name.
    #[arg(long)]
    pub method: Option<String>,
    /// Score --predictions files whose scale looks like cm or mm (the unit
    /// rule of `validate`); without it such a sample is `invalid`.
    #[arg(long, requires = "predictions")]
    pub no_unit_check: bool,
}

/// The built-in model (`run --model`).
#[derive(Args, Debug, Clone)]
#[command(next_help_heading = "Model")]
pub struct ModelRunArgs {
    /// Also predict with a built-in model and score it: `hort` (the candle
    /// HORT network; needs --weights). Its outputs are kept as official JSON
    /// files in `<run folder>/predictions/`.
    #[arg(long, value_enum, requires = "weights")]
    pub model: Option<ModelName>,
    /// The model checkpoint (`.pth.tar` or `.safetensors`); its sha256 is
    /// part of the run's identity.
    #[arg(long, requires = "model")]
    pub weights: Option<PathBuf>,
    /// The model size preset (`tiny` = the golden reference configuration).
    #[arg(long, value_enum, default_value_t = super::model::Preset::Full, requires = "model")]
    pub model_preset: super::model::Preset,
    /// Input hands of --model from files `<DIR>/<id>.json` (verts 778×3,
    /// joints 21×3, dataset camera frame, metres; as `predict --hand`)
    /// instead of the GT hands: e.g. a hand estimator's outputs.
    #[arg(long, requires = "model")]
    pub model_hands: Option<PathBuf>,
    /// Map left-hand model outputs back to the un-mirrored camera (the
    /// official code leaves them mirrored; see also --fix-left-mirror).
    #[arg(long, requires = "model")]
    pub unmirror: bool,
}

/// Arguments of `hortbench run`.
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// The dataset split.
    #[command(flatten)]
    pub data: SplitArgs,
    /// Prediction files.
    #[command(flatten)]
    pub input: PredictionArgs,
    /// The built-in predictors.
    #[command(flatten)]
    pub builtin: BuiltinArgs,
    /// The built-in model.
    #[command(flatten)]
    pub model: ModelRunArgs,
    /// The scoring protocol.
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    /// The contact metrics.
    #[command(flatten)]
    pub contact: ContactArgs,
    /// Output and execution.
    #[command(flatten)]
    pub output: OutputArgs,
    /// Stream the JSON Lines events of `events.jsonl` while scoring (every
    /// method; a sample's lines once it and all before it are done): `-`
    /// for stdout (the table then goes to stderr), or a file.
    #[arg(long, value_name = "PATH|-", help_heading = "Output")]
    pub events: Option<PathBuf>,
    /// Score only shard I of N (0-based, `I/N`): the split ids sorted, the
    /// ids at positions p with p mod N = I. The run folder is
    /// `<out>/<dataset>-<split>-shard-I-of-N/<method>/`; `hortbench merge`
    /// joins the N shard folders into the unsharded run's files.
    #[arg(long, value_parser = parse_shard, help_heading = "Output")]
    pub shard: Option<ShardInfo>,
    /// Also keep the run folders as the named baseline NAME
    /// (`<baselines-dir>/NAME/`), for `hortbench compare --baseline NAME`.
    #[arg(long, value_name = "NAME", help_heading = "Output")]
    pub save_baseline: Option<String>,
    /// Folder of named baselines (with --save-baseline).
    #[arg(long, default_value = crate::report::baseline::DEFAULT_DIR, requires = "save_baseline", help_heading = "Output")]
    pub baselines_dir: PathBuf,
}

pub use crate::report::manifest::ShardInfo;

/// Parses `--shard I/N` (0 ≤ I < N).
pub fn parse_shard(s: &str) -> std::result::Result<ShardInfo, String> {
    let (i, n) = s.split_once('/').ok_or_else(|| format!("expected I/N (e.g. 0/8), got `{s}`"))?;
    let index: usize = i.trim().parse().map_err(|_| format!("shard index `{i}` is not a non-negative integer"))?;
    let count: usize = n.trim().parse().map_err(|_| format!("shard count `{n}` is not a positive integer"))?;
    if count == 0 {
        return Err("the shard count N of I/N must be at least 1".into());
    }
    if index >= count {
        return Err(format!("shard index {index} must be below the shard count {count} (shards are 0-based: 0/{count} … {}/{count})", count - 1));
    }
    Ok(ShardInfo { index, count, samples: 0 })
}

/// `--hand`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum HandArg {
    /// The sample's GT hand mesh.
    Gt,
    /// The hand the method was given as input.
    Input,
    /// The hand mesh the method predicted (`<id>_hand.ply` next to a mesh
    /// prediction); samples without one get contact status `no_hand_mesh`.
    Predicted,
}

/// `--contact-route`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ContactRouteArg {
    /// Alpha-shape mesh of the cloud, then mesh against mesh.
    AlphaMesh,
    /// The cloud's points against the hand mesh.
    Points,
}

/// The contact options of `--contact` (`None` without it). `predicted_hands`:
/// the command can score methods that predict a hand mesh (`run`).
pub fn contact_options(a: &ContactArgs, predicted_hands: bool) -> Result<Option<ContactOptions>> {
    if !a.contact {
        return Ok(None);
    }
    match a.hand {
        HandArg::Input => {
            return Err(Error::Config(
                "--hand input: the dataset records carry no input hand yet (a record has only its GT hand mesh); use --hand gt".into(),
            ));
        }
        HandArg::Predicted if !predicted_hands => {
            return Err(Error::Config("--hand predicted: the built-in predictors predict no hand mesh; use --hand gt".into()));
        }
        _ => {}
    }
    let points = a.contact_route == ContactRouteArg::Points;
    if a.alpha_mm.is_some() && points {
        return Err(Error::Config("--alpha-mm applies to --contact-route alpha-mesh, not to --contact-route points".into()));
    }
    if a.contact_tolerance_mm.is_some() && !points {
        return Err(Error::Config("--contact-tolerance-mm applies to --contact-route points (the alpha-mesh route has no tolerance)".into()));
    }
    let alpha_mm = a.alpha_mm.unwrap_or(10.0);
    let tolerance_mm = a.contact_tolerance_mm.unwrap_or(1.0);
    if !(alpha_mm.is_finite() && alpha_mm > 0.0) {
        return Err(Error::Config(format!("--alpha-mm must be a positive number of mm, not {alpha_mm}")));
    }
    if !(tolerance_mm.is_finite() && tolerance_mm >= 0.0) {
        return Err(Error::Config(format!("--contact-tolerance-mm must be a non-negative number of mm, not {tolerance_mm}")));
    }
    Ok(Some(ContactOptions {
        hand: if a.hand == HandArg::Predicted { HandSource::Predicted } else { HandSource::Gt },
        route: if points { ContactRoute::Points } else { ContactRoute::AlphaMesh },
        alpha_m: alpha_mm / 1000.0,
        tolerance_m: tolerance_mm / 1000.0,
    }))
}

/// What a finished `run` produced.
pub struct RunOutcome {
    /// One report per method.
    pub reports: Vec<RunReport>,
    /// The run folder of each method.
    pub dirs: Vec<PathBuf>,
    /// The combined Markdown table.
    pub table: String,
}

/// `--limit N`: keeps the first N ids and renames the split after them
/// (`<split>-firstN`, with the hash of the ids kept).
pub(crate) fn apply_limit(dataset: &mut Dataset, limit: Option<usize>) {
    if let Some(n) = limit {
        dataset.records.truncate(n);
        let ids: Vec<String> = dataset.records.iter().map(|r| r.id.clone()).collect();
        dataset.split = format!("{}-first{}", dataset.split, ids.len());
        dataset.split_hash = crate::datasets::split::split_hash(&ids);
    }
}

/// The scoring configuration of `run` (and `sweep`) arguments.
pub(crate) fn eval_config(p: &ProtocolArgs, o: &OutputArgs, data: &SplitArgs, contact: Option<ContactOptions>) -> EvalConfig {
    EvalConfig {
        seed: p.seed,
        gt_points: p.gt_points,
        pred_points: p.pred_points,
        placement: PlacementOptions { fix_left_mirror: p.fix_left_mirror },
        gt_cache: (!o.no_gt_cache).then(|| crate::datasets::gt_cache::dir(&super::cache_dir(data.cache_dir.clone()))),
        contact,
    }
}

/// Refuses an unwritable GT sample cache up front (one clear error, not a
/// warning per sample); `--no-gt-cache` or `--cache-dir` are the ways out.
pub(crate) fn check_cache(cfg: &EvalConfig) -> Result<()> {
    if let Some(dir) = &cfg.gt_cache {
        crate::error::ensure_writable_dir(dir)
            .map_err(|e| Error::Config(format!("the GT sample cache cannot be written ({e}); pass --cache-dir DIR or --no-gt-cache")))?;
    }
    Ok(())
}

/// Checks the protocol options that clap cannot (`--seed`, `--fscore-mm`);
/// returns the F-score thresholds (µm).
pub(crate) fn check_protocol(p: &ProtocolArgs) -> Result<Vec<u32>> {
    if p.seed > i64::MAX as u64 {
        return Err(Error::Config(format!("--seed must be at most {}", i64::MAX)));
    }
    super::parse_thresholds(&p.fscore_mm)
}

/// What the manifest records about the loaded split.
pub(crate) fn dataset_info(dataset: &Dataset, generator: BTreeMap<String, String>) -> DatasetInfo {
    DatasetInfo {
        name: dataset.name.clone(),
        split: dataset.split.clone(),
        root: dataset.root.display().to_string(),
        annotation_file: dataset.annotation_file.display().to_string(),
        split_file: dataset.split_file.display().to_string(),
        split_hash: dataset.split_hash.clone(),
        samples: dataset.records.len(),
        generator,
    }
}

/// A loaded split with what selected it.
pub(crate) struct Loaded {
    /// The records.
    pub dataset: Dataset,
    /// Generator parameters (synth) or the layout, for the manifest.
    pub generator: BTreeMap<String, String>,
    /// The source (its MANO models, for the flag check).
    pub source: Source,
    /// The layout the root was read in.
    pub kind: LayoutKind,
}

/// Loads a split the same way for every command: the generated synth
/// benchmark, a synth folder and the real datasets all go through
/// [`crate::datasets::source::open`], so `--split` and `--split-file` mean
/// the same everywhere.
pub(crate) fn load_dataset(a: &SplitArgs) -> Result<Loaded> {
    let src = a.source()?;
    let kind = crate::datasets::source::detect(&src)?;
    let dataset = crate::datasets::source::open(&src)?;
    let generator = if a.generated() {
        BTreeMap::from([
            ("generator_version".to_string(), synth::GENERATOR_VERSION.to_string()),
            ("seed".to_string(), a.synth_seed().to_string()),
            ("count".to_string(), a.synth_count().to_string()),
        ])
    } else if a.dataset == DatasetName::Synth {
        BTreeMap::from([("source".to_string(), "--root".to_string())])
    } else {
        let mut g = BTreeMap::from([("layout".to_string(), layout_name(kind).to_string())]);
        if a.dataset == DatasetName::Obman && kind == LayoutKind::Raw {
            let objects = src.obman_objects.unwrap_or(crate::datasets::MeshObjects::First);
            g.insert("obman_objects".to_string(), format!("{objects:?}").to_lowercase());
        }
        g
    };
    Ok(Loaded { dataset, generator, source: src, kind })
}

fn predictors(a: &RunArgs) -> Result<Vec<Box<dyn Predictor>>> {
    let (p, m) = (&a.input, &a.model);
    match (&p.method, &p.predictions, m.model) {
        (Some(_), None, None) => {
            return Err(Error::Config(
                "--method names the method of --predictions or --model; the built-in predictors keep their names (gt, gt-noisy, palm-sphere, hand-sphere)".into(),
            ));
        }
        (Some(_), Some(_), Some(_)) => {
            return Err(Error::Config("--method is ambiguous with both --predictions and --model: score them in two runs to name each".into()));
        }
        _ => {}
    }
    if let Some(d) = &m.model_hands
        && !d.is_dir()
    {
        return Err(Error::Config(format!("--model-hands {} is not a folder", d.display())));
    }
    let mut out: Vec<Box<dyn Predictor>> = Vec::new();
    if let Some(dir) = &p.predictions {
        let f = FilePredictions::open(dir, p.method.clone())?;
        out.push(Box::new(if p.no_unit_check { f.without_unit_check() } else { f }));
    }
    if let (Some(ModelName::Hort), Some(w)) = (m.model, &m.weights) {
        // The checkpoint's content, not its path, identifies the model's outputs.
        let sha = crate::formats::sha256_file(w)?;
        let model = super::model::load_model(w, m.model_preset, a.output.quiet)?;
        out.push(Box::new(
            crate::predictors::hort::HortPredictor::new(model, w.display().to_string(), a.data.dataset.as_str().to_string(), a.data.root.clone(), m.unmirror)
                .with_hands(m.model_hands.clone())
                .with_weights_sha256(sha)
                .with_name(p.method.clone()),
        ));
    }
    let names: Vec<String> = if a.builtin.predictor.is_empty() && p.predictions.is_none() && m.model.is_none() {
        NAMES.iter().map(|s| s.to_string()).collect()
    } else {
        a.builtin.predictor.clone()
    };
    out.extend(a.builtin.build(&names)?);
    let mut seen = BTreeSet::new();
    for p in &out {
        let name = p.name();
        crate::datasets::split::validate_id(&name).map_err(|m| Error::Config(format!("method name `{name}`: {}", m.replace("sample id", "name"))))?;
        if !seen.insert(name.clone()) {
            return Err(Error::Config(format!("method `{name}` is given twice")));
        }
    }
    Ok(out)
}

/// A hint for an extra prediction file whose name is a split id written
/// another way (`10.npy` for split id `00000010`).
fn naming_hint(extra: &str, split_ids: &BTreeSet<&str>) -> Option<String> {
    let padded = format!("{:08}", extra.parse::<u64>().ok()?);
    (padded != extra && split_ids.contains(padded.as_str())).then(|| {
        format!("`{extra}` looks like split id {padded} without its leading zeros: prediction files are named after the split id exactly (`{padded}.json`, `{padded}.ply`, `{padded}.npy`)")
    })
}

/// Runs `hortbench run` and writes its files; returns what it wrote.
pub fn execute(a: &RunArgs) -> Result<RunOutcome> {
    let thresholds = check_protocol(&a.protocol)?;
    let contact = contact_options(&a.contact, true)?;
    let mut metrics = Metric::standard(&thresholds);
    if contact.is_some() {
        metrics.extend(Metric::CONTACT);
    }
    if let Some(n) = &a.save_baseline {
        crate::report::baseline::validate_name(n)?;
    }
    let Loaded { mut dataset, generator, source, kind } = load_dataset(&a.data)?;
    a.data.check_used(&source, kind, false, !a.output.no_gt_cache)?;
    let preds = predictors(a)?;
    // Extra prediction files are judged against the whole split (before
    // --limit and --shard): a kept split id is never "extra".
    let full_ids: Vec<String> = dataset.records.iter().map(|r| r.id.clone()).collect();
    let split_ids: BTreeSet<&str> = full_ids.iter().map(String::as_str).collect();
    apply_limit(&mut dataset, a.output.limit);
    let cfg = eval_config(&a.protocol, &a.output, &a.data, contact);
    check_cache(&cfg)?;
    let dinfo = dataset_info(&dataset, generator);
    let shard = a.shard.map(|s| {
        // Records are sorted by id: position p goes to shard p mod N.
        let mut k = 0;
        dataset.records.retain(|_| {
            k += 1;
            (k - 1) % s.count == s.index
        });
        ShardInfo { samples: dataset.records.len(), ..s }
    });
    let base = match &shard {
        None => a.output.out.join(format!("{}-{}", dataset.name, dataset.split)),
        Some(s) => a.output.out.join(format!("{}-{}-shard-{}-of-{}", dataset.name, dataset.split, s.index, s.count)),
    };
    let manifests: Vec<(PathBuf, Manifest)> = preds
        .iter()
        .map(|p| {
            let method = MethodInfo { name: p.name(), params: p.params() };
            (base.join(&method.name), Manifest::new(&cfg, &thresholds, method, &dinfo, p.extra_ids(&split_ids), shard))
        })
        .collect();
    // Everything that can be checked is checked before anything is written.
    let plans = run_dir::plan_all(&manifests, a.output.write_mode())?;
    let events_writer: Option<(Box<dyn std::io::Write + Send>, String)> = match &a.events {
        Some(p) if p.as_os_str() == "-" => Some((Box::new(std::io::stdout()), "<stdout>".into())),
        Some(p) => {
            if plans.iter().any(|pl| p.starts_with(&pl.dir)) {
                return Err(Error::Config(format!("--events {}: inside a run folder, where `events.jsonl` is written anyway; give a path outside it", p.display())));
            }
            let f = std::fs::File::create(p).map_err(|e| Error::io(p, e))?;
            Some((Box::new(std::io::BufWriter::new(f)), p.display().to_string()))
        }
        None => None,
    };
    let mut jobs = Vec::new();
    let mut appenders = Vec::new();
    // Held until every file of the run is written.
    let mut locks = Vec::new();
    for (p, plan) in preds.iter().zip(&plans) {
        let (lock, done) = plan.lock_and_apply()?;
        locks.push(lock);
        if !a.output.quiet && plan.mode == WriteMode::Resume {
            eprintln!("{}: resuming with {} scored samples", plan.manifest.method.name, done.len());
        }
        p.set_output_dir(&plan.dir);
        let clouds_dir = a.output.save_clouds.then(|| plan.dir.join("clouds"));
        if let Some(c) = &clouds_dir {
            std::fs::create_dir_all(c).map_err(|e| Error::io(c, e))?;
        }
        appenders.push(Appender::open(&plan.dir.join(store::FILE_NAME), &plan.manifest.config_hash)?);
        let extra = &plan.manifest.extra_predictions;
        if !a.output.quiet && !extra.is_empty() {
            eprintln!("{}: {} prediction files have no split id and are ignored (listed in run.toml)", plan.manifest.method.name, extra.len());
            for hint in extra.iter().filter_map(|e| naming_hint(e, &split_ids)).take(3) {
                eprintln!("  hint: {hint}");
            }
        }
        jobs.push(Job { predictor: p.as_ref(), done, clouds_dir });
    }

    let pool = a.output.pool()?;
    let live = events_writer.map(|(writer, name)| {
        let ids: Vec<String> = dataset.records.iter().map(|r| r.id.clone()).collect();
        LiveEvents::new(writer, &name, &ids, preds.iter().map(|p| p.name()).collect(), metrics.clone())
    });
    if !a.output.quiet {
        eprintln!("scoring {} samples of {} {} × {} method(s) on {} thread(s)", dataset.records.len(), dataset.name, dataset.split, preds.len(), pool.current_num_threads());
    }
    let bar = progress_bar(a.output.quiet, dataset.records.len(), &format!("scoring {}", dataset.name));
    let append_errors = std::sync::Mutex::new(Vec::new());
    let on_result = |k: usize, r: &crate::eval::SampleResult, computed: bool| {
        if computed && let Err(e) = appenders[k].append(r) {
            append_errors.lock().expect("lock").push(e.to_string());
        }
        if let Some(l) = &live {
            l.push(k, r);
        }
    };
    let on_sample = || bar.inc(1);
    let results = pool.install(|| evaluate(&dataset, &cfg, &jobs, &on_result, &on_sample));
    bar.finish_and_clear();
    if let Some(e) = append_errors.into_inner().expect("lock").first() {
        return Err(Error::Config(format!("could not keep results: {e}")));
    }
    drop(appenders);

    let mut reports = Vec::new();
    let mut dirs = Vec::new();
    for ((job, results), plan) in jobs.iter().zip(results).zip(plans) {
        let stale = results.iter().filter(|r| job.done.get(&r.id).is_some_and(|old| old.inputs != r.inputs)).count();
        if stale > 0 && !a.output.quiet {
            eprintln!("{}: {stale} kept samples were scored again: their input files changed", plan.manifest.method.name);
        }
        let report = RunReport {
            method: plan.manifest.method.name.clone(),
            dataset: dataset.name.clone(),
            split: dataset.split.clone(),
            metrics: metrics.clone(),
            results,
            extra_predictions: plan.manifest.extra_predictions.clone(),
            manifest: plan.manifest,
        };
        write_run_dir(&plan.dir, &report)?;
        reports.push(report);
        dirs.push(plan.dir);
    }
    let refs: Vec<&RunReport> = reports.iter().collect();
    if let Some(l) = live {
        l.finish(&refs)?;
    }
    let table = String::from_utf8(MarkdownTable.render(&refs)?).expect("tables are UTF-8");
    crate::error::write_file_atomic(&base.join("table.md"), table.as_bytes())?;
    crate::error::write_file_atomic(&base.join("table.tex"), &LatexTable.render(&refs)?)?;
    drop(locks);
    Ok(RunOutcome { reports, dirs, table })
}

/// A progress bar on stderr when it is a terminal and not `--quiet`.
pub(crate) fn progress_bar(quiet: bool, len: usize, prefix: &str) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(len as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} samples, {elapsed} elapsed, eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    b.set_prefix(prefix.to_string());
    b
}

/// Prints the failures of a run on stderr (at most `limit` lines per method).
pub fn report_failures(reports: &[RunReport], limit: usize) {
    for r in reports {
        let failed: Vec<_> = r.results.iter().filter(|x| x.status != crate::eval::Status::Ok).collect();
        if failed.is_empty() {
            continue;
        }
        eprintln!("{}: {} of {} samples not scored:", r.method, failed.len(), r.results.len());
        for f in failed.iter().take(limit) {
            eprintln!("  {} {}: {}", f.id, f.status.as_str(), f.reason);
        }
        if failed.len() > limit {
            eprintln!("  … and {} more (see per_sample.csv)", failed.len() - limit);
        }
    }
    for r in reports {
        let no_contact: Vec<_> = r
            .results
            .iter()
            .filter_map(|x| x.contact.as_ref().map(|c| (x, c)))
            .filter(|(_, c)| c.status != crate::metrics::contact::ContactStatus::Ok)
            .collect();
        if no_contact.is_empty() {
            continue;
        }
        eprintln!("{}: {} of {} samples without contact numbers (not in Cr, Pd, IV):", r.method, no_contact.len(), r.results.len());
        for (x, c) in no_contact.iter().take(limit) {
            eprintln!("  {} {}: {}", x.id, c.status.as_str(), c.reason);
        }
        if no_contact.len() > limit {
            eprintln!("  … and {} more (see per_sample.csv)", no_contact.len() - limit);
        }
    }
}

/// Runs `hortbench run` from the command line.
pub fn run(a: RunArgs) -> Result<i32> {
    let out = execute(&a)?;
    if a.events.as_ref().is_some_and(|p| p.as_os_str() == "-") {
        eprint!("{}", out.table);
    } else {
        print!("{}", out.table);
    }
    if !a.output.quiet {
        for d in &out.dirs {
            eprintln!("wrote {}", d.display());
        }
    }
    if let Some(name) = &a.save_baseline {
        let runs: Vec<_> = out.dirs.iter().map(|d| crate::report::runs::StoredRun::read(d)).collect::<Result<_>>()?;
        let p = crate::report::baseline::save(&a.baselines_dir, name, &runs)?;
        eprintln!("saved baseline `{name}` in {}", p.display());
    }
    report_failures(&out.reports, 10);
    let failed = out.reports.iter().any(RunReport::has_failures);
    Ok(if failed && !a.output.allow_failures { super::exit::INCOMPLETE } else { super::exit::CLEAN })
}
