//! `hortbench bench`: the runtime row of the paper's runtime table
//! (`report --paper runtime`), measured on this machine. It times the
//! built-in HORT model (candle, fp32, batch 1, CPU): one untimed warm-up
//! forward, then `--reps` timed repetitions of a forward alone and of a
//! forward followed by the alpha-shape meshing of its dense output cloud
//! (the paper's "fps" and "fps mesh"), and records the parameters and the
//! GFLOPs in both conventions (one multiply-add counted as one FLOP, as the
//! paper's column; and as two FLOPs, as `model info`).
//!
//! The input is synthetic (a fixed image pattern and a hand ring), so no
//! data is needed; without `--weights` the weights are random (seeded):
//! neither changes the work of a forward. The cloud of random weights is not
//! an object's, though, so the meshing time is that of meshing this cloud.
//!
//! It writes a run folder `<out>/bench-<preset>/<method>/` (`run.toml`,
//! `per_sample.csv`: one row per repetition, and `summary.json` last) that
//! `report` and `compare` read like any other; its `run.toml` `[protocol]`
//! says what was timed, on which CPU, kernel path and thread count, with
//! which weights. A folder holding an earlier timing run is refused unless
//! `--force` (checked before the model is built).

use super::model::Preset;
use crate::geometry::alpha_shape::{DEFAULT_ALPHA_M, alpha_mesh};
use crate::metrics::Metric;
use crate::metrics::scores::reduce;
use crate::model::hort::{Checkpoint, HortConfig, HortInput, StageTimes, Trace};
use crate::report::Summary;
use crate::report::manifest::{DatasetInfo, Manifest, MethodInfo, config_hash};
use crate::{Error, Result};
use clap::Args;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// The dataset name of a timing run folder (its split is the preset).
pub const DATASET: &str = "bench";

/// Arguments of `hortbench bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Model preset.
    #[arg(long, value_enum, default_value_t = Preset::Full)]
    pub preset: Preset,
    /// A checkpoint (`.pth.tar` or `.safetensors`) to time; default: random weights.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Seed of the random weights.
    #[arg(long, default_value_t = 2025, conflicts_with = "weights")]
    pub seed: u64,
    /// Timed repetitions (after one untimed warm-up forward and meshing).
    #[arg(long, default_value_t = 3)]
    pub reps: usize,
    /// Worker threads of the matrix products, kNN and meshing (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// α of the alpha shape (mm), as for `hortbench mesh`.
    #[arg(long, default_value_t = DEFAULT_ALPHA_M * 1000.0)]
    pub alpha_mm: f64,
    /// Method name of the run folder.
    #[arg(long, default_value = "hortbench-hort")]
    pub method: String,
    /// Output folder: the run folder is `<out>/bench-<preset>/<method>/`.
    #[arg(long, default_value = "hortbench-runs")]
    pub out: PathBuf,
    /// Replace the results of an earlier timing run in the same run folder.
    #[arg(long)]
    pub force: bool,
    /// No progress lines on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// The files a timing run writes into its run folder, in writing order
/// (`summary.json`, the mark of a finished run, last).
pub const FILES: [&str; 3] = ["run.toml", "per_sample.csv", "summary.json"];

/// The fixed synthetic input of a timing run: an image pattern in [-1, 1]
/// and a ring of 778 "vertices" 0.6 m in front of the camera (the work of
/// a forward does not depend on the values).
pub fn synthetic_input(cfg: &HortConfig) -> HortInput {
    let s = cfg.image;
    let image = (0..3 * s * s).map(|i| (((i * 7919) % 1000) as f32 / 500.0) - 1.0).collect();
    let verts: Vec<[f32; 3]> = (0..778)
        .map(|i| {
            let a = i as f32 * 0.37;
            [0.04 * a.cos(), 0.04 * (a * 1.3).sin(), 0.6 + 0.02 * (a * 0.7).cos()]
        })
        .collect();
    let joints = (0..21).map(|j| verts[j * 37]).collect();
    let palm = std::array::from_fn(|c| (verts[95][c] + verts[22][c]) / 2.0);
    HortInput { image, verts, joints, palm, cam_intr: [[600.0, 0.0, 112.0, 0.0], [0.0, 600.0, 112.0, 0.0], [0.0, 0.0, 1.0, 0.0]] }
}

/// The CPU's model name (`/proc/cpuinfo`), or `unknown CPU`.
pub fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split_once(':')).map(|(_, v)| v.trim().to_string()))
        .unwrap_or_else(|| "unknown CPU".into())
}

/// One timed repetition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rep {
    /// Wall time of the forward, s.
    pub forward_s: f64,
    /// Wall time of the meshing that followed, s.
    pub mesh_s: f64,
    /// Vertices of the mesh.
    pub mesh_vertices: usize,
    /// Points of the dense output cloud.
    pub output_points: usize,
}

/// What a timing run measured.
#[derive(Clone, Debug)]
pub struct BenchOutcome {
    /// The run folder written.
    pub dir: PathBuf,
    /// The repetitions.
    pub reps: Vec<Rep>,
    /// The summary written.
    pub summary: Summary,
    /// Worker threads.
    pub threads: usize,
}

fn per_sample_csv(reps: &[Rep], constants: &[(Metric, f64)]) -> String {
    let mut s = String::from("id,status,reason,forward_s,mesh_s,fps_model,fps_mesh,output_points,mesh_vertices");
    for (m, _) in constants {
        s.push(',');
        s.push_str(&m.id());
    }
    s.push('\n');
    for (i, r) in reps.iter().enumerate() {
        let _ = write!(s, "rep{:03},ok,,{},{},{},{},{},{}", i + 1, r.forward_s, r.mesh_s, 1.0 / r.forward_s, 1.0 / (r.forward_s + r.mesh_s), r.output_points, r.mesh_vertices);
        for (_, v) in constants {
            let _ = write!(s, ",{v}");
        }
        s.push('\n');
    }
    s
}

/// Runs the timing and writes the run folder (see the module documentation).
pub fn execute(a: &BenchArgs) -> Result<BenchOutcome> {
    if a.reps == 0 {
        return Err(Error::Config("--reps must be at least 1".into()));
    }
    if !(a.alpha_mm.is_finite() && a.alpha_mm > 0.0) {
        return Err(Error::Config(format!("--alpha-mm must be a positive number of mm, not {}", a.alpha_mm)));
    }
    if a.method.trim().is_empty() || a.method.contains(['/', '\\']) {
        return Err(Error::Config(format!("--method `{}`: a method name is a non-empty folder name", a.method)));
    }
    let cfg = a.preset.config();
    // The overwrite rule of run folders: earlier results stay unless --force.
    let dir = a.out.join(format!("{DATASET}-{}", cfg.name)).join(&a.method);
    if let Some(f) = FILES.iter().find(|f| dir.join(f).exists()) {
        if !a.force {
            return Err(Error::Config(format!(
                "{} holds an earlier timing run ({f}): give --force to replace it, or another --out or --method",
                dir.display()
            )));
        }
    }
    let say = |m: String| {
        if !a.quiet {
            eprintln!("{m}");
        }
    };
    let t = Instant::now();
    let (ck, weights) = match &a.weights {
        Some(w) => (Checkpoint::load(w)?, format!("checkpoint {}", w.display())),
        None => (Checkpoint::random(&cfg, a.seed)?, format!("random weights (seed {}; the timing does not depend on the values)", a.seed)),
    };
    let parameters = ck.parameter_count();
    let model = ck.into_model(&cfg)?;
    say(format!("model `{}` built in {:.1} s ({parameters} parameters, {weights})", cfg.name, t.elapsed().as_secs_f64()));
    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = a.threads {
            b = b.num_threads(n.max(1));
        }
        b.build().map_err(|e| Error::Config(format!("thread pool: {e}")))?
    };
    let threads = pool.current_num_threads();
    let input = synthetic_input(&cfg);
    let alpha = a.alpha_mm / 1000.0;
    let scale = f64::from(cfg.recon_scale);
    let once = || -> Result<Rep> {
        let t0 = Instant::now();
        let out = model.forward(&input, &mut Trace::off(), &mut StageTimes::default()).map_err(crate::model::hort::ModelError::from)?;
        let forward_s = t0.elapsed().as_secs_f64();
        // The dense cloud in metres (object frame), as the official code scales it.
        let points: Vec<[f64; 3]> = out.pointclouds_up.iter().map(|p| p.map(|x| f64::from(x) * scale)).collect();
        let t1 = Instant::now();
        let shape = alpha_mesh(&points, alpha);
        let mesh_s = t1.elapsed().as_secs_f64();
        Ok(Rep { forward_s, mesh_s, mesh_vertices: shape.mesh.vertices.len(), output_points: points.len() })
    };
    let reps: Vec<Rep> = pool.install(|| -> Result<Vec<Rep>> {
        let w = once()?;
        say(format!("warm-up: forward {:.3} s, meshing {:.3} s", w.forward_s, w.mesh_s));
        let mut v = Vec::with_capacity(a.reps);
        for i in 0..a.reps {
            let r = once()?;
            say(format!("rep {}/{}: forward {:.3} s, meshing {:.3} s ({} points -> {} mesh vertices)", i + 1, a.reps, r.forward_s, r.mesh_s, r.output_points, r.mesh_vertices));
            v.push(r);
        }
        Ok(v)
    })?;

    let flops = cfg.flops().total();
    let constants = [(Metric::Gflops1PerMac, flops / 2e9), (Metric::Gflops2PerMac, flops / 1e9), (Metric::Parameters, parameters as f64)];
    let mut columns: BTreeMap<Metric, Vec<f64>> = BTreeMap::new();
    columns.insert(Metric::FpsModel, reps.iter().map(|r| 1.0 / r.forward_s).collect());
    columns.insert(Metric::FpsMesh, reps.iter().map(|r| 1.0 / (r.forward_s + r.mesh_s)).collect());
    columns.insert(Metric::OutputPoints, reps.iter().map(|r| r.output_points as f64).collect());
    columns.insert(Metric::MeshVertices, reps.iter().map(|r| r.mesh_vertices as f64).collect());
    for (m, v) in constants {
        columns.insert(m, vec![v; reps.len()]);
    }
    let mut summary = Summary {
        method: a.method.clone(),
        dataset: DATASET.into(),
        split: cfg.name.clone(),
        samples: reps.len(),
        ok: reps.len(),
        missing: 0,
        invalid: 0,
        extra_predictions: 0,
        metrics: BTreeMap::new(),
        units: BTreeMap::new(),
        definitions: BTreeMap::new(),
        contact: None,
    };
    for (m, v) in &columns {
        summary.metrics.insert(m.id(), reduce(v));
        summary.units.insert(m.id(), m.unit().into());
        summary.definitions.insert(m.id(), m.definition());
    }

    let kernel = if crate::model::hort::gemm::available() { "AVX-512 (hortbench's matrix product)" } else { "portable (candle's matrix product)" };
    let protocol = BTreeMap::from([
        ("device".to_string(), format!("CPU {}, {threads} thread(s), kernel path {kernel}", cpu_name())),
        ("weights".to_string(), weights.clone()),
        (
            "timing".to_string(),
            format!(
                "model only (no hand estimator, no image decoding or cropping), preset `{}`, fp32, batch 1, synthetic input; \
                 1 untimed warm-up, then {} timed repetitions of a forward (fps) and of a forward followed by the alpha-shape meshing \
                 (alpha = {} mm) of its {} output points (fps mesh); wall clock, mean over repetitions",
                cfg.name,
                reps.len(),
                a.alpha_mm,
                reps[0].output_points
            ),
        ),
    ]);
    let method = MethodInfo {
        name: a.method.clone(),
        params: BTreeMap::from([
            ("preset".to_string(), cfg.name.clone()),
            ("reps".to_string(), reps.len().to_string()),
            ("alpha_mm".to_string(), a.alpha_mm.to_string()),
            // What `report` prints in the row's Data cell.
            ("row".to_string(), format!("CPU, {threads} thread(s), model only, {}", if a.weights.is_some() { "checkpoint weights" } else { "random weights" })),
        ]),
    };
    let dataset = DatasetInfo {
        name: DATASET.into(),
        split: cfg.name.clone(),
        root: String::new(),
        annotation_file: String::new(),
        split_file: String::new(),
        split_hash: String::new(),
        samples: reps.len(),
        generator: BTreeMap::from([("input".to_string(), "synthetic (hortbench bench): fixed image pattern, 778-vertex hand ring at 0.6 m".to_string())]),
    };
    let eval = crate::eval::EvalConfig::default();
    let manifest = Manifest {
        hortbench_version: crate::VERSION.into(),
        git_revision: crate::GIT_REVISION.into(),
        config_hash: config_hash(&eval, &method, &dataset),
        eval,
        fscore_thresholds_mm: Vec::new(),
        method,
        dataset,
        protocol,
        extra_predictions: Vec::new(),
        shard: None,
    };
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    for f in FILES.iter().rev() {
        match std::fs::remove_file(dir.join(f)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(Error::io(dir.join(f), e)),
            _ => {}
        }
    }
    let toml = toml::to_string(&manifest).map_err(|e| Error::Report { path: "run.toml".into(), msg: e.to_string() })?;
    let mut json = serde_json::to_string_pretty(&summary).expect("summaries serialise");
    json.push('\n');
    let contents = [format!("# hortbench run manifest (timing run, hortbench bench)\n{toml}"), per_sample_csv(&reps, &constants), json];
    for (f, text) in FILES.iter().zip(contents) {
        crate::error::write_file_atomic(&dir.join(f), text.as_bytes())?;
    }
    Ok(BenchOutcome { dir, reps, summary, threads })
}

/// The table `bench` prints: the measured row next to what it means.
pub fn render(o: &BenchOutcome) -> String {
    let s = &o.summary;
    let mean = |m: Metric| s.metrics.get(&m.id()).map(|r| r.mean).unwrap_or(f64::NAN);
    let median = |m: Metric| s.metrics.get(&m.id()).map(|r| r.median).unwrap_or(f64::NAN);
    let mut t = String::new();
    let _ = writeln!(t, "{} on `{} {}` ({} repetitions, {} thread(s)); run folder {}", s.method, s.dataset, s.split, o.reps.len(), o.threads, o.dir.display());
    for m in [Metric::FpsModel, Metric::FpsMesh] {
        let _ = writeln!(t, "  {:<28} mean {}  median {}", m.label(), crate::report::format_value(m, mean(m)), crate::report::format_value(m, median(m)));
    }
    for m in [Metric::OutputPoints, Metric::MeshVertices, Metric::Gflops1PerMac, Metric::Gflops2PerMac, Metric::Parameters] {
        let _ = writeln!(t, "  {:<28} {}", m.label(), crate::report::format_value(m, mean(m)));
    }
    let _ = writeln!(t, "`hortbench report --paper runtime {}` puts it next to the paper's rows (NVIDIA A100, hand estimator included).", o.dir.display());
    t
}

/// Runs `hortbench bench`.
pub fn bench(a: BenchArgs) -> Result<i32> {
    let o = execute(&a)?;
    print!("{}", render(&o));
    Ok(0)
}
