//! `hortbench run`: load a split, score every method, write one run folder
//! per method (`<out>/<dataset>-<split>/<method>/`) plus the combined tables,
//! and print the table on stdout.

use crate::datasets::{Dataset, layout, synth};
use crate::eval::{EvalConfig, Job, evaluate};
use crate::metrics::Metric;
use crate::metrics::contact::{ContactOptions, ContactRoute, HandSource};
use crate::placement::PlacementOptions;
use crate::predictors::builtin::{BuiltinOptions, NAMES};
use crate::predictors::files::FilePredictions;
use crate::predictors::{Predictor, by_name};
use crate::report::manifest::{DatasetInfo, Manifest, MethodInfo, config_hash, protocol_of};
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
/// load it the same way.
#[derive(Args, Debug, Clone)]
pub struct SplitArgs {
    /// The dataset.
    #[arg(long, value_enum, default_value_t = DatasetName::Synth)]
    pub dataset: DatasetName,
    /// The dataset root: the HORT dataset folder (official layout) or the
    /// release folder (raw layout). synth: a folder written by `hortbench synth`.
    #[arg(long)]
    pub root: Option<PathBuf>,
    /// The split (default: the one HORT reports: dexycb s0-test, ho3d s1-test, else test).
    #[arg(long)]
    pub split: Option<String>,
    /// The on-disk layout of --root.
    #[arg(long, value_enum, default_value_t = LayoutKind::Auto)]
    pub layout: LayoutKind,
    /// An official split JSON to take the ids from (instead of the layout's
    /// split file, or of the split rule for a raw release).
    #[arg(long)]
    pub split_file: Option<PathBuf>,
    /// HO3D raw layout: HORT's frame list (test_s1.json) whose positions are the ids.
    #[arg(long)]
    pub frame_list: Option<PathBuf>,
    /// Folder with MANO_RIGHT.pkl and MANO_LEFT.pkl (raw DexYCB and MOW hands).
    #[arg(long)]
    pub mano_dir: Option<PathBuf>,
    /// ObMan raw layout: which `o` objects of a ShapeNet model are the GT
    /// object: `first` (default; ObMan's toolkit loads the first) or `all`.
    #[arg(long, value_enum)]
    pub obman_objects: Option<crate::datasets::MeshObjects>,
    /// Cache folder (synth benchmark, GT surface samples); see the README for the default.
    #[arg(long)]
    pub cache_dir: Option<PathBuf>,
    /// Seed of the generated synth benchmark.
    #[arg(long, default_value_t = synth::DEFAULT_SEED)]
    pub synth_seed: u64,
    /// Number of samples of the generated synth benchmark.
    #[arg(long, default_value_t = synth::DEFAULT_COUNT)]
    pub synth_count: usize,
}

impl SplitArgs {
    /// The source these arguments select. `--root` is required except for
    /// synth, whose benchmark is generated in the cache folder if missing.
    pub fn source(&self) -> Result<Source> {
        let root = match (&self.root, self.dataset) {
            (Some(r), _) => r.clone(),
            (None, DatasetName::Synth) => synth::ensure(&super::cache_dir(self.cache_dir.clone()), self.synth_seed, self.synth_count)?,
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
}

/// Built-in models of `run --model`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ModelName {
    /// The candle HORT network.
    Hort,
}

/// Arguments of `hortbench run`.
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// The dataset split.
    #[command(flatten)]
    pub data: SplitArgs,
    /// Built-in predictors to score, comma-separated (gt, gt-noisy,
    /// palm-sphere). Default: all of them, unless --predictions is given.
    #[arg(long, value_delimiter = ',')]
    pub predictor: Vec<String>,
    /// A folder of per-sample predictions (`<id>.json` official HORT files,
    /// or `<id>.ply` / `<id>.npy` camera-frame clouds).
    #[arg(long)]
    pub predictions: Option<PathBuf>,
    /// Also predict with a built-in model and score it: `hort` (the candle
    /// HORT network; needs --weights). Its outputs are kept as official JSON
    /// files in `<run folder>/predictions/`.
    #[arg(long, value_enum)]
    pub model: Option<ModelName>,
    /// The model checkpoint (`.pth.tar` or `.safetensors`).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// The model size preset (`tiny` = the golden reference configuration).
    #[arg(long, value_enum, default_value_t = super::model::Preset::Full)]
    pub model_preset: super::model::Preset,
    /// Input hands of --model from files `<DIR>/<id>.json` (verts 778×3,
    /// joints 21×3, dataset camera frame, metres; as `predict --hand`)
    /// instead of the GT hands: e.g. a hand estimator's outputs.
    #[arg(long)]
    pub model_hands: Option<PathBuf>,
    /// Map left-hand model outputs back to the un-mirrored camera (the
    /// official code leaves them mirrored; see also --fix-left-mirror).
    #[arg(long)]
    pub unmirror: bool,
    /// Method name for --predictions (default: the folder name).
    #[arg(long)]
    pub method: Option<String>,
    /// Run seed: every random draw derives from it and the sample id.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// GT surface samples per sample.
    #[arg(long, default_value_t = 30_000)]
    pub gt_points: usize,
    /// Draws with replacement from each prediction.
    #[arg(long, default_value_t = 30_000)]
    pub pred_points: usize,
    /// F-score thresholds in mm (multiples of 0.05 mm).
    #[arg(long, default_value = "5,10")]
    pub fscore_mm: String,
    /// Output folder.
    #[arg(long, default_value = "hortbench-runs")]
    pub out: PathBuf,
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Exit 0 even when some samples are missing or invalid.
    #[arg(long)]
    pub allow_failures: bool,
    /// Reuse the scored samples of an interrupted run with the same configuration.
    #[arg(long)]
    pub resume: bool,
    /// Score only the first N split ids (a quick check; recorded in the manifest).
    #[arg(long)]
    pub limit: Option<usize>,
    /// Do not read or write cached GT surface samples.
    #[arg(long)]
    pub no_gt_cache: bool,
    /// Points per built-in prediction (HORT outputs 16,384).
    #[arg(long, default_value_t = 16_384)]
    pub builtin_points: usize,
    /// σ of gt-noisy (mm).
    #[arg(long, default_value_t = 2.0)]
    pub noise_mm: f64,
    /// Radius of palm-sphere (mm).
    #[arg(long, default_value_t = 40.0)]
    pub sphere_radius_mm: f64,
    /// Un-mirror left-hand predictions (the official scorer does not).
    #[arg(long)]
    pub fix_left_mirror: bool,
    /// Write each placed prediction and the GT samples as `clouds/<id>_pred.ply`
    /// and `clouds/<id>_gt.ply` in the run folder (binary PLY, camera frame).
    #[arg(long)]
    pub save_clouds: bool,
    /// No progress bar and no notes on stderr.
    #[arg(long, short)]
    pub quiet: bool,
    /// Also score hand–object contact: contact ratio Cr, penetration depth
    /// Pd and intersection volume (gSDF's definitions) against the hand mesh.
    #[arg(long)]
    pub contact: bool,
    /// The hand of the contact metrics: the sample's GT hand mesh, the
    /// hand the method was given (not available yet), or the method's own
    /// predicted hand mesh (`<id>_hand.ply`).
    #[arg(long, value_enum, default_value_t = HandArg::Gt)]
    pub hand: HandArg,
    /// How a point-cloud prediction enters the contact metrics: meshed by
    /// its alpha shape (α = --alpha-mm), or its points tested against the hand.
    #[arg(long, value_enum, default_value_t = ContactRouteArg::AlphaMesh)]
    pub contact_route: ContactRouteArg,
    /// α of the alpha shape of --contact-route alpha-mesh (mm).
    #[arg(long, default_value_t = 10.0)]
    pub alpha_mm: f64,
    /// Contact tolerance of --contact-route points (mm): a point this close
    /// to the hand surface is in contact.
    #[arg(long, default_value_t = 1.0)]
    pub contact_tolerance_mm: f64,
    /// Stream the JSON Lines events of `events.jsonl` while scoring (every
    /// method; a sample's lines once it and all before it are done): `-`
    /// for stdout (the table then goes to stderr), or a file.
    #[arg(long, value_name = "PATH|-")]
    pub events: Option<PathBuf>,
    /// Score only shard I of N (0-based, `I/N`): the split ids sorted, the
    /// ids at positions p with p mod N = I. The run folder is
    /// `<out>/<dataset>-<split>-shard-I-of-N/<method>/`; `hortbench merge`
    /// joins the N shard folders into the unsharded run's files.
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<ShardInfo>,
    /// `run` only: also keep the run folders as the named baseline NAME
    /// (`<baselines-dir>/NAME/`), for `hortbench compare --baseline NAME`.
    #[arg(long, value_name = "NAME")]
    pub save_baseline: Option<String>,
    /// Folder of named baselines.
    #[arg(long, default_value = crate::report::baseline::DEFAULT_DIR)]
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

/// The contact options of `--contact` (`None` without it).
pub fn contact_options(a: &RunArgs) -> Result<Option<ContactOptions>> {
    if !a.contact {
        return Ok(None);
    }
    if a.hand == HandArg::Input {
        return Err(Error::Config(
            "--hand input: the dataset records carry no input hand yet (a record has only its GT hand mesh); use --hand gt".into(),
        ));
    }
    if !(a.alpha_mm.is_finite() && a.alpha_mm > 0.0) {
        return Err(Error::Config(format!("--alpha-mm must be a positive number of mm, not {}", a.alpha_mm)));
    }
    if !(a.contact_tolerance_mm.is_finite() && a.contact_tolerance_mm >= 0.0) {
        return Err(Error::Config(format!("--contact-tolerance-mm must be a non-negative number of mm, not {}", a.contact_tolerance_mm)));
    }
    Ok(Some(ContactOptions {
        hand: if a.hand == HandArg::Predicted { HandSource::Predicted } else { HandSource::Gt },
        route: match a.contact_route {
            ContactRouteArg::AlphaMesh => ContactRoute::AlphaMesh,
            ContactRouteArg::Points => ContactRoute::Points,
        },
        alpha_m: a.alpha_mm / 1000.0,
        tolerance_m: a.contact_tolerance_mm / 1000.0,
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
pub(crate) fn eval_config(a: &RunArgs, contact: Option<ContactOptions>) -> EvalConfig {
    EvalConfig {
        seed: a.seed,
        gt_points: a.gt_points,
        pred_points: a.pred_points,
        placement: PlacementOptions { fix_left_mirror: a.fix_left_mirror },
        gt_cache: (!a.no_gt_cache).then(|| crate::datasets::gt_cache::dir(&super::cache_dir(a.data.cache_dir.clone()))),
        contact,
    }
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

pub(crate) fn load_dataset(a: &SplitArgs) -> Result<(Dataset, BTreeMap<String, String>)> {
    match a.dataset {
        DatasetName::Synth => {
            let (root, generator) = match &a.root {
                Some(r) => (r.clone(), BTreeMap::from([("source".to_string(), "--root".to_string())])),
                None => {
                    let cache = super::cache_dir(a.cache_dir.clone());
                    let root = synth::ensure(&cache, a.synth_seed, a.synth_count)?;
                    let g = BTreeMap::from([
                        ("generator_version".to_string(), synth::GENERATOR_VERSION.to_string()),
                        ("seed".to_string(), a.synth_seed.to_string()),
                        ("count".to_string(), a.synth_count.to_string()),
                    ]);
                    (root, g)
                }
            };
            Ok((layout::load(&root, &synth::layout())?, generator))
        }
        _ => {
            let src = a.source()?;
            let ds = crate::datasets::source::open(&src)?;
            let kind = crate::datasets::source::detect(&src)?;
            let g = BTreeMap::from([("layout".to_string(), format!("{kind:?}").to_lowercase())]);
            Ok((ds, g))
        }
    }
}

fn predictors(a: &RunArgs) -> Result<Vec<Box<dyn Predictor>>> {
    let opts = BuiltinOptions { points: a.builtin_points, noise_mm: a.noise_mm, sphere_radius_mm: a.sphere_radius_mm };
    let mut out: Vec<Box<dyn Predictor>> = Vec::new();
    if let Some(dir) = &a.predictions {
        out.push(Box::new(FilePredictions::open(dir, a.method.clone())?));
    }
    if let Some(ModelName::Hort) = a.model {
        let w = a.weights.as_ref().ok_or_else(|| Error::Config("--model hort needs --weights FILE".into()))?;
        let model = super::model::load_model(w, a.model_preset, a.quiet)?;
        out.push(Box::new(crate::predictors::hort::HortPredictor::new(
            model,
            w.display().to_string(),
            a.data.dataset.as_str().to_string(),
            a.data.root.clone(),
            a.unmirror,
        ).with_hands(a.model_hands.clone())));
    } else if a.weights.is_some() {
        return Err(Error::Config("--weights is given without --model".into()));
    }
    let names: Vec<String> = if a.predictor.is_empty() && a.predictions.is_none() && a.model.is_none() {
        NAMES.iter().map(|s| s.to_string()).collect()
    } else {
        a.predictor.clone()
    };
    for n in names {
        out.push(by_name(n.trim(), &opts)?);
    }
    let mut seen = BTreeSet::new();
    for p in &out {
        let name = p.name();
        crate::datasets::split::validate_id(&name).map_err(|m| Error::Config(format!("method name: {m}")))?;
        if !seen.insert(name.clone()) {
            return Err(Error::Config(format!("method `{name}` is given twice")));
        }
    }
    Ok(out)
}

/// Runs `hortbench run` and writes its files; returns what it wrote.
pub fn execute(a: &RunArgs) -> Result<RunOutcome> {
    if a.gt_points == 0 || a.pred_points == 0 || a.builtin_points == 0 {
        return Err(Error::Config("--gt-points, --pred-points and --builtin-points must be at least 1".into()));
    }
    if a.seed > i64::MAX as u64 {
        return Err(Error::Config(format!("--seed must be at most {}", i64::MAX)));
    }
    let thresholds = super::parse_thresholds(&a.fscore_mm)?;
    let contact = contact_options(a)?;
    let mut metrics = Metric::standard(&thresholds);
    if contact.is_some() {
        metrics.extend(Metric::CONTACT);
    }
    let preds = predictors(a)?;
    let (mut dataset, generator) = load_dataset(&a.data)?;
    apply_limit(&mut dataset, a.limit);
    let cfg = eval_config(a, contact);
    let dinfo = dataset_info(&dataset, generator);
    // Extra prediction files are judged against the whole split, shard or not.
    let all_ids: Vec<String> = dataset.records.iter().map(|r| r.id.clone()).collect();
    let split_ids: BTreeSet<&str> = all_ids.iter().map(String::as_str).collect();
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
        None => a.out.join(format!("{}-{}", dataset.name, dataset.split)),
        Some(s) => a.out.join(format!("{}-{}-shard-{}-of-{}", dataset.name, dataset.split, s.index, s.count)),
    };
    let mut manifests = Vec::new();
    let mut jobs = Vec::new();
    let mut appenders = Vec::new();
    for p in &preds {
        let method = MethodInfo { name: p.name(), params: p.params() };
        let hash = config_hash(&cfg, &method, &dinfo);
        let dir = base.join(&method.name);
        let store_path = dir.join(store::FILE_NAME);
        let done = store::prepare(&store_path, &hash, a.resume)?;
        if !a.quiet && a.resume {
            eprintln!("{}: resuming with {} scored samples", method.name, done.len());
        }
        p.set_output_dir(&dir);
        let clouds_dir = a.save_clouds.then(|| dir.join("clouds"));
        if let Some(c) = &clouds_dir {
            std::fs::create_dir_all(c).map_err(|e| Error::io(c, e))?;
        }
        appenders.push(Appender::open(&store_path, &hash)?);
        let extra = p.extra_ids(&split_ids);
        if !a.quiet && !extra.is_empty() {
            eprintln!("{}: {} prediction files have no split id and are ignored (listed in run.toml)", method.name, extra.len());
        }
        manifests.push(Manifest {
            hortbench_version: crate::VERSION.into(),
            git_revision: crate::GIT_REVISION.into(),
            config_hash: hash,
            eval: cfg.clone(),
            fscore_thresholds_mm: thresholds.iter().map(|&t| t as f64 / 1000.0).collect(),
            method,
            dataset: dinfo.clone(),
            protocol: protocol_of(&cfg),
            extra_predictions: extra,
            shard,
        });
        jobs.push(Job { predictor: p.as_ref(), done, clouds_dir });
    }

    let live = match &a.events {
        Some(p) => {
            let (writer, name): (Box<dyn std::io::Write + Send>, String) = if p.as_os_str() == "-" {
                (Box::new(std::io::stdout()), "<stdout>".into())
            } else {
                let f = std::fs::File::create(p).map_err(|e| Error::io(p, e))?;
                (Box::new(std::io::BufWriter::new(f)), p.display().to_string())
            };
            let ids: Vec<String> = dataset.records.iter().map(|r| r.id.clone()).collect();
            let live = LiveEvents::new(writer, &name, &ids, preds.iter().map(|p| p.name()).collect(), metrics.clone());
            for (k, j) in jobs.iter().enumerate() {
                for r in j.done.values() {
                    live.push(k, r);
                }
            }
            Some(live)
        }
        None => None,
    };
    let bar = if !a.quiet && std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(dataset.records.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} samples, {elapsed} elapsed, eta {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        b.set_prefix(format!("scoring {}", dataset.name));
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let append_errors = std::sync::Mutex::new(Vec::new());
    let on_result = |k: usize, r: &crate::eval::SampleResult| {
        if let Err(e) = appenders[k].append(r) {
            append_errors.lock().expect("lock").push(e.to_string());
        }
        if let Some(l) = &live {
            l.push(k, r);
        }
    };
    let on_sample = || bar.inc(1);
    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(t) = a.threads {
            b = b.num_threads(t.max(1));
        }
        b.build().map_err(|e| Error::Config(format!("thread pool: {e}")))?
    };
    let results = pool.install(|| evaluate(&dataset, &cfg, &jobs, &on_result, &on_sample));
    bar.finish_and_clear();
    if let Some(e) = append_errors.into_inner().expect("lock").first() {
        return Err(Error::Config(format!("could not keep results: {e}")));
    }
    drop(appenders);

    let mut reports = Vec::new();
    let mut dirs = Vec::new();
    for ((p, results), manifest) in preds.iter().zip(results).zip(manifests) {
        let report = RunReport {
            method: p.name(),
            dataset: dataset.name.clone(),
            split: dataset.split.clone(),
            metrics: metrics.clone(),
            results,
            extra_predictions: manifest.extra_predictions.clone(),
            manifest,
        };
        let dir = base.join(&report.method);
        write_run_dir(&dir, &report)?;
        reports.push(report);
        dirs.push(dir);
    }
    let refs: Vec<&RunReport> = reports.iter().collect();
    if let Some(l) = live {
        l.finish(&refs)?;
    }
    let table = String::from_utf8(MarkdownTable.render(&refs)?).expect("tables are UTF-8");
    crate::error::write_file_atomic(&base.join("table.md"), table.as_bytes())?;
    crate::error::write_file_atomic(&base.join("table.tex"), &LatexTable.render(&refs)?)?;
    Ok(RunOutcome { reports, dirs, table })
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
    if let Some(n) = &a.save_baseline {
        crate::report::baseline::validate_name(n)?;
    }
    let out = execute(&a)?;
    if a.events.as_ref().is_some_and(|p| p.as_os_str() == "-") {
        eprint!("{}", out.table);
    } else {
        print!("{}", out.table);
    }
    if !a.quiet {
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
    Ok(if failed && !a.allow_failures { 2 } else { 0 })
}
