//! `hortbench sweep`: the noisy-hand ablation ([`crate::sweep`]). For each
//! σ and sweep seed, every sample's GT hand is perturbed and regenerated, its
//! E_h recorded, and the hand-conditioned predictors scored on it with the
//! pipeline of `run`. Writes `<out>/<dataset>-<split>-sweep/` (see
//! [`crate::sweep::report`]) and prints the appendix table.
//!
//! All (σ, seed, method) cells are scored in one pass over the samples, so
//! each GT mesh is read and sampled once. Each cell keeps its results in its
//! own run folder (`cells/sigma-<σ>_seed-<seed>/<method>/samples.jsonl`, the
//! store of `run`), tagged with a config hash that includes the sweep
//! parameters; `--resume` reuses them and scores only what is missing.

use super::run::{BuiltinArgs, ContactArgs, OutputArgs, ProtocolArgs, SplitArgs};
use crate::datasets::hands::ManoDir;
use crate::datasets::synth_hand::SynthMano;
use crate::eval::{Job, SampleFailure, SampleResult, Status, evaluate_with_inputs};
use crate::metrics::Metric;
use crate::predictors::Predictor;
use crate::report::manifest::{Manifest, MethodInfo};
use crate::report::run_dir;
use crate::report::store::{self, Appender};
use crate::report::{RunReport, write_run_dir};
use crate::sweep::report::{Cell, HandStats, NoiseInfo, Sweep, SweepManifest, exporters, has_failures};
use crate::sweep::{HandModel, NOISE_DEFINITION, NOISE_ID, NOISE_STREAM, NoiseSpec, NoiseUnit, noisy_hand};
use crate::{Error, Result};
use clap::Args;
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The predictors a sweep scores when none is named.
pub const DEFAULT_PREDICTORS: [&str; 2] = ["palm-sphere", "hand-sphere"];

/// Arguments of `hortbench sweep`: the dataset, predictor, protocol, contact
/// and output options it shares with `run`, plus the noise. Only what the
/// sweep uses is listed: prediction files (which cannot react to the
/// perturbed hand), the built-in model, events, shards and baselines are
/// `run`'s.
#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// The dataset split.
    #[command(flatten)]
    pub data: SplitArgs,
    /// The hand-conditioned predictors.
    #[command(flatten)]
    pub builtin: BuiltinArgs,
    /// The scoring protocol.
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    /// The contact metrics (against the GT hand mesh).
    #[command(flatten)]
    pub contact: ContactArgs,
    /// Output and execution.
    #[command(flatten)]
    pub output: OutputArgs,
    /// Hand-pose noise σ values in radians, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0,0.1,0.5", help_heading = "Noise")]
    pub noise: Vec<f64>,
    /// Sweep seeds of the noise draws, comma-separated (the scoring keeps --seed).
    #[arg(long, value_delimiter = ',', default_value = "0,1,2", help_heading = "Noise")]
    pub seeds: Vec<u64>,
    /// Perturb the 3 global-rotation values too (true) or only the 45 articulation values (false).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set, help_heading = "Noise")]
    pub noise_global: bool,
    /// What σ is the standard deviation of: each axis-angle component, or
    /// each joint's rotation (RMS angle; σ/√3 per component).
    #[arg(long, value_enum, default_value_t = NoiseUnit::Component, help_heading = "Noise")]
    pub noise_unit: NoiseUnit,
}

/// What a finished sweep produced.
pub struct SweepOutcome {
    /// The results.
    pub sweep: Sweep,
    /// The sweep folder.
    pub dir: PathBuf,
    /// The Markdown table (`sweep.md`).
    pub table: String,
    /// Sample results computed by this invocation (0 when `--resume` found everything done).
    pub computed: usize,
}

fn sorted_unique_sigmas(v: &[f64]) -> Result<Vec<f64>> {
    if v.is_empty() {
        return Err(Error::Config("--noise: give at least one σ".into()));
    }
    if let Some(bad) = v.iter().find(|x| !x.is_finite() || **x < 0.0) {
        return Err(Error::Config(format!("--noise: σ = {bad} is not a finite non-negative number (radians)")));
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.windows(2).any(|w| w[0] == w[1]) {
        return Err(Error::Config("--noise: a σ is given twice".into()));
    }
    // -0 and 0 are one σ; keep the positive zero in names.
    Ok(s.into_iter().map(|x| if x == 0.0 { 0.0 } else { x }).collect())
}

fn predictors(a: &BuiltinArgs) -> Result<Vec<Box<dyn Predictor>>> {
    let names: Vec<String> =
        if a.predictor.is_empty() { DEFAULT_PREDICTORS.iter().map(|s| s.to_string()).collect() } else { a.predictor.clone() };
    let out = a.build(&names)?;
    let mut seen = BTreeSet::new();
    for p in &out {
        if !seen.insert(p.name()) {
            return Err(Error::Config(format!("method `{}` is given twice", p.name())));
        }
    }
    Ok(out)
}

/// The hand model of a dataset: synth-MANO for `synth`, else the MANO
/// models of `--mano-dir` (loaded now, so a bad file stops the sweep).
fn hand_model(a: &SplitArgs, dataset: &crate::datasets::Dataset) -> Result<HandModel> {
    if dataset.name == "synth" {
        return Ok(HandModel::Synth(Box::new(SynthMano::build())));
    }
    let dir = a.mano_dir.clone().ok_or_else(|| {
        Error::Config(format!("sweep on {}: the hands are regenerated with MANO: pass --mano-dir with MANO_RIGHT.pkl and MANO_LEFT.pkl", dataset.name))
    })?;
    let mano = std::sync::Arc::new(ManoDir::new(Some(dir)));
    let mut sides = Vec::new();
    for p in dataset.records.iter().filter_map(|r| r.hand_mano.as_ref()) {
        if !sides.contains(&p.side) {
            mano.model(p.side, "the noisy-hand sweep")?;
            sides.push(p.side);
        }
    }
    Ok(HandModel::Mano(mano))
}

fn cell_name(spec: &NoiseSpec) -> String {
    format!("sigma-{}_seed-{}", spec.sigma, spec.seed)
}

/// Runs `hortbench sweep` and writes its files; returns what it wrote.
pub fn execute(a: &SweepArgs) -> Result<SweepOutcome> {
    let thresholds = super::run::check_protocol(&a.protocol)?;
    let sigmas = sorted_unique_sigmas(&a.noise)?;
    let mut seeds = a.seeds.clone();
    seeds.sort_unstable();
    if seeds.is_empty() || seeds.windows(2).any(|w| w[0] == w[1]) {
        return Err(Error::Config("--seeds: give at least one seed, none twice".into()));
    }
    // Contact (--contact) is scored against the GT hand mesh, as in `run`.
    let contact = super::run::contact_options(&a.contact, false)?;
    let mut metrics = Metric::standard(&thresholds);
    if contact.is_some() {
        metrics.extend(Metric::CONTACT);
    }
    let preds = predictors(&a.builtin)?;
    let super::run::Loaded { mut dataset, generator, source, kind } = super::run::load_dataset(&a.data)?;
    a.data.check_used(&source, kind, dataset.name != "synth", !a.output.no_gt_cache)?;
    super::run::apply_limit(&mut dataset, a.output.limit);
    let model = hand_model(&a.data, &dataset)?;
    let cfg = super::run::eval_config(&a.protocol, &a.output, &a.data, contact);
    super::run::check_cache(&cfg)?;
    let dinfo = super::run::dataset_info(&dataset, generator);
    let base = a.output.out.join(format!("{}-{}-sweep", dataset.name, dataset.split));
    let specs: Vec<NoiseSpec> =
        sigmas.iter().flat_map(|&sigma| seeds.iter().map(move |&seed| NoiseSpec { sigma, seed, global: a.noise_global, unit: a.noise_unit })).collect();

    // One job per (setting, method), setting-major.
    let mut cells_planned = Vec::new();
    for spec in &specs {
        for p in &preds {
            let mut params = p.params();
            params.insert("sweep_sigma_rad".into(), spec.sigma.to_string());
            params.insert("sweep_seed".into(), spec.seed.to_string());
            params.insert("sweep_noise".into(), NOISE_ID.into());
            params.insert("sweep_noise_global".into(), spec.global.to_string());
            params.insert("sweep_noise_unit".into(), spec.unit.as_str().into());
            params.insert("sweep_hand_model".into(), model.id());
            let method = MethodInfo { name: p.name(), params };
            let dir = base.join("cells").join(cell_name(spec)).join(&method.name);
            cells_planned.push((dir, Manifest::new(&cfg, &thresholds, method, &dinfo, Vec::new(), None)));
        }
    }
    // Every cell is checked before any is written; a finished sweep's own
    // files count as results too.
    let mode = a.output.write_mode();
    if mode == run_dir::WriteMode::Fresh && base.join("sweep.toml").is_file() {
        return Err(Error::Config(format!(
            "{} holds a finished sweep; pass --resume to keep what still matches this configuration, --force to replace it, or choose another --out",
            base.display()
        )));
    }
    let plans = run_dir::plan_all(&cells_planned, mode)?;
    let mut jobs = Vec::new();
    let mut manifests = Vec::new();
    let mut appenders = Vec::new();
    let mut done_count = 0usize;
    // Held until every file of the sweep is written.
    let mut locks = Vec::new();
    for (k, plan) in plans.iter().enumerate() {
        let (lock, done) = plan.lock_and_apply()?;
        locks.push(lock);
        done_count += done.len();
        let clouds_dir = a.output.save_clouds.then(|| plan.dir.join("clouds"));
        if let Some(c) = &clouds_dir {
            std::fs::create_dir_all(c).map_err(|e| Error::io(c, e))?;
        }
        appenders.push(Appender::open(&plan.dir.join(store::FILE_NAME), &plan.manifest.config_hash)?);
        manifests.push(plan.manifest.clone());
        jobs.push(Job { predictor: preds[k % preds.len()].as_ref(), done, clouds_dir });
    }
    if !a.output.quiet && a.output.resume {
        eprintln!("sweep: resuming with {done_count} of {} scored cell samples", jobs.len() * dataset.records.len());
    }

    let pool = a.output.pool()?;
    if !a.output.quiet {
        eprintln!(
            "sweeping {} samples of {} {} × {} setting(s) × {} method(s) on {} thread(s)",
            dataset.records.len(),
            dataset.name,
            dataset.split,
            specs.len(),
            preds.len(),
            pool.current_num_threads()
        );
    }
    // E_h of every (setting, record): cheap, always recomputed.
    let hands: Vec<Vec<std::result::Result<HandStats, String>>> = pool.install(|| {
        specs
            .iter()
            .map(|&spec| {
                dataset
                    .records
                    .par_iter()
                    .map(|rec| {
                        noisy_hand(&model, rec, spec).map(|h| HandStats {
                            e_h_mm: h.e_h_mm,
                            e_h_root_relative_mm: h.e_h_root_relative_mm,
                            hand_fit_mm: h.hand_fit_mm,
                        })
                    })
                    .collect()
            })
            .collect()
    });

    let bar = super::run::progress_bar(a.output.quiet, dataset.records.len(), &format!("sweeping {}", dataset.name));
    let np = preds.len();
    let input = |k: usize, rec: &crate::datasets::Record| -> std::result::Result<Option<crate::datasets::Record>, SampleFailure> {
        noisy_hand(&model, rec, specs[k / np]).map(|h| h.input).map_err(|m| SampleFailure::new(Status::Invalid, format!("hand noise: {m}")))
    };
    let computed = AtomicUsize::new(0);
    let append_errors = std::sync::Mutex::new(Vec::new());
    let on_result = |k: usize, res: &SampleResult, fresh: bool| {
        if !fresh {
            return;
        }
        computed.fetch_add(1, Ordering::Relaxed);
        if let Err(e) = appenders[k].append(res) {
            append_errors.lock().expect("lock").push(e.to_string());
        }
    };
    let on_sample = || bar.inc(1);
    let results = pool.install(|| evaluate_with_inputs(&dataset, &cfg, &jobs, &input, &on_result, &on_sample));
    bar.finish_and_clear();
    if let Some(e) = append_errors.into_inner().expect("lock").first() {
        return Err(Error::Config(format!("could not keep results: {e}")));
    }
    drop(appenders);

    let mut cells = Vec::new();
    for (k, (results, manifest)) in results.into_iter().zip(manifests).enumerate() {
        let spec = specs[k / np];
        let report = RunReport {
            method: preds[k % np].name(),
            dataset: dataset.name.clone(),
            split: dataset.split.clone(),
            metrics: metrics.clone(),
            results,
            extra_predictions: Vec::new(),
            manifest,
        };
        write_run_dir(&plans[k].dir, &report)?;
        cells.push(Cell { spec, setting: k / np, report });
    }
    let notes = BTreeMap::from([
        ("input".to_string(), "the predictor receives a copy of the GT record whose hand (palm, joints, vertices, MANO pose) is the perturbed hand; sigma = 0 gives it the GT record".to_string()),
        ("placement".to_string(), "placement and scoring use the GT record: official palm-relative predictions are placed with the GT palm, camera-frame predictions as they are".to_string()),
        ("e_h".to_string(), "mean over the 21 joints (HORT order) of the distance between the given and the GT hand joints, mm, absolute camera frame; e_h_root_relative_mm subtracts each hand's wrist".to_string()),
        ("run_seed".to_string(), "eval.seed drives GT sampling, resampling and the predictors' draws, the same in every cell; the sweep seeds drive only the hand noise".to_string()),
        ("contact".to_string(), "with --contact, Cr, Pd and IV are measured between the placed prediction and the GT hand mesh (the hand the predictor was given is not used)".to_string()),
    ]);
    let manifest = SweepManifest {
        hortbench_version: crate::VERSION.into(),
        git_revision: crate::GIT_REVISION.into(),
        dataset: dinfo,
        eval: cfg,
        fscore_thresholds_mm: thresholds.iter().map(|&t| t as f64 / 1000.0).collect(),
        noise: NoiseInfo {
            id: NOISE_ID.into(),
            definition: NOISE_DEFINITION.into(),
            sigmas_rad: sigmas,
            seeds,
            global_rotation: a.noise_global,
            unit: a.noise_unit,
            stream: NOISE_STREAM.into(),
            hand_model: model.id(),
        },
        methods: preds.iter().map(|p| MethodInfo { name: p.name(), params: p.params() }).collect(),
        notes,
    };
    let sweep = Sweep { manifest, metrics, hands, cells };
    let mut table = String::new();
    for e in exporters() {
        let bytes = e.render(&sweep)?;
        if e.file_name() == "sweep.md" {
            table = String::from_utf8(bytes.clone()).expect("tables are UTF-8");
        }
        crate::error::write_file_atomic(&base.join(e.file_name()), &bytes)?;
    }
    drop(locks);
    Ok(SweepOutcome { sweep, dir: base, table, computed: computed.into_inner() })
}

/// Runs `hortbench sweep` from the command line.
pub fn sweep(a: SweepArgs) -> Result<i32> {
    let out = execute(&a)?;
    print!("{}", out.table);
    if !a.output.quiet {
        eprintln!("wrote {}", out.dir.display());
    }
    let failed = has_failures(&out.sweep);
    // The failures of the first failing cell are enough to see why.
    if let Some(c) = out.sweep.cells.iter().find(|c| c.report.has_failures()) {
        eprintln!("sigma {} seed {}:", c.spec.sigma, c.spec.seed);
        super::run::report_failures(std::slice::from_ref(&c.report), 10);
    }
    Ok(if failed && !a.output.allow_failures { super::exit::INCOMPLETE } else { super::exit::CLEAN })
}
