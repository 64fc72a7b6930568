//! The command line: one file per subcommand. Each returns the process exit
//! code ([`exit`]); errors (usage, I/O, broken configuration) exit with
//! [`exit::ERROR`], in `main.rs`.

pub mod bench;
pub mod compare;
pub mod import;
pub mod inspect;
pub mod merge;
pub mod mesh;
pub mod model;
pub mod pictures;
pub mod report;
pub mod rescore;
pub mod run;
pub mod splits;
pub mod sweep;
pub mod synth;
pub mod validate;

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// The exit codes of every command (README, "Exit codes"), so that CI can
/// tell a broken tool or configuration from a broken prediction folder.
pub mod exit {
    /// Everything done, nothing to report.
    pub const CLEAN: i32 = 0;
    /// A negative answer: a regression (`compare`), problems found
    /// (`validate`, `import`, `splits verify`).
    pub const NEGATIVE: i32 = 1;
    /// A usage, I/O or configuration error: nothing (more) was scored.
    pub const ERROR: i32 = 2;
    /// The run finished and wrote its reports, but some samples are missing
    /// or invalid (`run`, `sweep`; `--allow-failures` makes it 0).
    pub const INCOMPLETE: i32 = 3;
}

/// The exit codes, as `--help` shows them.
pub const EXIT_CODES_HELP: &str = "Exit codes:
  0  clean
  1  a negative answer (compare: regression; validate / import / splits verify: problems found)
  2  usage, I/O or configuration error
  3  the run finished, but some samples are missing or invalid (run, sweep; 0 with --allow-failures)";

/// hortbench: reproducible benchmark runs of hand-held object reconstruction.
#[derive(Parser, Debug)]
#[command(name = "hortbench", version, about, long_about = None, after_help = EXIT_CODES_HELP)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Score predictions on a dataset split (default: the built-in reference
    /// predictors on the embedded synthetic benchmark).
    Run(run::RunArgs),
    /// Recompute scores at other F-score thresholds from a run's kept
    /// distances, without new nearest-neighbour queries.
    Rescore(rescore::RescoreArgs),
    /// Write the synthetic benchmark to a folder.
    Synth(synth::SynthArgs),
    /// Print the records a dataset root yields (JSON), with GT mesh summaries.
    Inspect(inspect::InspectArgs),
    /// List the shipped split definitions, or verify a dataset root against one.
    Splits(splits::SplitsArgs),
    /// Mesh a point cloud by its alpha shape (the mesh the contact metrics
    /// use for point-cloud predictions) and write it as PLY or OBJ.
    Mesh(mesh::MeshArgs),
    /// The noisy-hand ablation: perturb the GT hand poses (σ radians, several
    /// seeds), record the hand error E_h and score hand-conditioned predictors
    /// (default --predictor palm-sphere,hand-sphere; other options as for `run`).
    Sweep(sweep::SweepArgs),
    /// Run the built-in HORT model (candle) on one image and hand; writes the
    /// official per-sample JSON and a PLY of the camera-frame cloud.
    Predict(model::PredictArgs),
    /// Check a HORT checkpoint against the model and write it as safetensors.
    Convert(model::ConvertArgs),
    /// The HORT model: parameters, GFLOPs per stage, checkpoint check.
    Model(model::ModelArgs),
    /// Time the built-in HORT model on this machine (fps, fps with meshing,
    /// GFLOPs, parameters): a run folder for `report --paper runtime`.
    Bench(bench::BenchArgs),
    /// PNG pictures of a run's best and worst samples (clouds of
    /// `run --save-clouds`), an HTML index with their scores and SVG
    /// histograms of the per-sample scores, in `<RUN_DIR>/pictures/`.
    Pictures(pictures::PicturesArgs),
    /// Check another method's predictions (hort, gsdf or generic layout)
    /// against a split: missing, extra, duplicate ids, wrong shapes, wrong
    /// units (exit 0 clean, 1 problems, 2 error).
    Validate(validate::ValidateArgs),
    /// Validate another method's predictions, then write the canonical
    /// folder `run --predictions` reads, with import.toml (exit 0 clean,
    /// 1 problems found and carried, 2 error).
    Import(import::ImportArgs),
    /// Join the run folders of `run --shard I/N` into the unsharded run's files.
    Merge(merge::MergeArgs),
    /// One table from finished runs (summary.json) and, with --paper TABLE,
    /// the paper's reported rows: Markdown or booktabs LaTeX, best in bold.
    Report(report::ReportArgs),
    /// Compare runs with a baseline (a folder or a named baseline): diff
    /// table; exit 1 on a regression beyond --tol, 2 on error.
    Compare(compare::CompareArgs),
}

/// Runs the parsed command line; returns the exit code.
pub fn dispatch(cli: Cli) -> crate::Result<i32> {
    match cli.command {
        Command::Run(a) => run::run(a),
        Command::Rescore(a) => rescore::rescore(a),
        Command::Synth(a) => synth::synth(a),
        Command::Inspect(a) => inspect::inspect(a),
        Command::Splits(a) => splits::splits(a),
        Command::Mesh(a) => mesh::mesh(a),
        Command::Sweep(a) => sweep::sweep(a),
        Command::Predict(a) => model::predict(a),
        Command::Convert(a) => model::convert(a),
        Command::Model(a) => model::model(a),
        Command::Bench(a) => bench::bench(a),
        Command::Pictures(a) => pictures::pictures(a),
        Command::Validate(a) => validate::validate(a),
        Command::Import(a) => import::import(a),
        Command::Merge(a) => merge::merge(a),
        Command::Report(a) => report::report(a),
        Command::Compare(a) => compare::compare(a),
    }
}

/// The cache folder: `--cache-dir`, else `$HORTBENCH_CACHE_DIR`, else
/// `$XDG_CACHE_HOME/hortbench`, else `~/.cache/hortbench`, else `./.hortbench-cache`.
pub fn cache_dir(flag: Option<PathBuf>) -> PathBuf {
    if let Some(d) = flag {
        return d;
    }
    let env = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    if let Some(d) = env("HORTBENCH_CACHE_DIR") {
        return d;
    }
    if let Some(d) = env("XDG_CACHE_HOME") {
        return d.join("hortbench");
    }
    if let Some(h) = env("HOME") {
        return h.join(".cache").join("hortbench");
    }
    PathBuf::from(".hortbench-cache")
}

/// Parses a comma-separated list of F-score thresholds in mm into µm.
pub fn parse_thresholds(list: &str) -> crate::Result<Vec<u32>> {
    let mut v = Vec::new();
    for part in list.split(',').filter(|s| !s.trim().is_empty()) {
        let t = crate::metrics::parse_threshold_mm(part)?;
        if !v.contains(&t) {
            v.push(t);
        }
    }
    if v.is_empty() {
        return Err(crate::Error::Config("no F-score threshold given".into()));
    }
    Ok(v)
}
