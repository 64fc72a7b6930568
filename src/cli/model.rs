//! The HORT model commands: `hortbench predict` (one image), `hortbench
//! convert` (checkpoint → safetensors, keys checked first) and `hortbench
//! model info` (parameters, GFLOPs per stage, checkpoint check).

use crate::model::hort::preprocess::{self, CameraMode, Hand, RgbImage};
use crate::model::hort::{Checkpoint, HortConfig, StageTimes, Trace};
use crate::{Error, Result};
use clap::{Args, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Model size preset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Preset {
    /// The released model (DINOv2-L, 2049 × 512 tokens, 10 blocks).
    Full,
    /// The reduced model of the golden reference files.
    Tiny,
}

impl Preset {
    /// Its configuration.
    pub fn config(self) -> HortConfig {
        match self {
            Preset::Full => HortConfig::full(),
            Preset::Tiny => HortConfig::tiny(),
        }
    }
}

/// Loads a checkpoint and builds the model, timing the load on stderr.
pub fn load_model(weights: &Path, preset: Preset, quiet: bool) -> Result<crate::model::hort::Hort> {
    let t = Instant::now();
    let ck = Checkpoint::load(weights)?;
    let n = ck.tensors.len();
    let model = ck.into_model(&preset.config())?;
    if !quiet {
        eprintln!("loaded {} ({n} tensors) in {:.2} s", weights.display(), t.elapsed().as_secs_f64());
    }
    Ok(model)
}

/// Arguments of `hortbench predict`.
#[derive(Args, Debug)]
pub struct PredictArgs {
    /// The RGB image (JPEG).
    #[arg(long)]
    pub image: PathBuf,
    /// The hand: a JSON file with `verts` (778×3) and `joints` (21×3, OpenPose
    /// order), metres; WiLoR's names `pred_vertices` / `pred_keypoints_3d`
    /// work too, and `cam_t` / `pred_cam_t_full` (3) is added to both.
    #[arg(long)]
    pub hand: PathBuf,
    /// The checkpoint (`.pth.tar` or `.safetensors`).
    #[arg(long)]
    pub weights: PathBuf,
    /// Model preset.
    #[arg(long, value_enum, default_value_t = Preset::Full)]
    pub preset: Preset,
    /// The hand–object box "x0,y0,w,h" in image pixels (made square ×1.25
    /// as the official `process_bbox` does unless --box-is-crop).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub bbox: Vec<f64>,
    /// The box is already the final square crop.
    #[arg(long)]
    pub box_is_crop: bool,
    /// Intrinsics "fx,fy,cx,cy" of the image: the hand is in this camera
    /// (official virtual crop camera). Without it, the hand is taken to be in
    /// the demo's crop camera (f = 4375, c = 112), as WiLoR + cam_t give it.
    #[arg(long, value_delimiter = ',')]
    pub intrinsics: Option<Vec<f64>>,
    /// A left hand: image, box and camera are mirrored first (as the official
    /// demo does).
    #[arg(long)]
    pub left: bool,
    /// Map a left hand's outputs back to the un-mirrored camera (the official
    /// demo leaves them mirrored).
    #[arg(long)]
    pub unmirror: bool,
    /// Output folder: `<name>.json` (official schema) and `<name>.ply`.
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
    /// Output file name (default: the image's stem).
    #[arg(long)]
    pub name: Option<String>,
}

/// Runs `hortbench predict`.
pub fn predict(a: PredictArgs) -> Result<i32> {
    if a.bbox.len() != 4 {
        return Err(Error::Config("--bbox needs four numbers x0,y0,w,h".into()));
    }
    let mut bbox = [a.bbox[0], a.bbox[1], a.bbox[2], a.bbox[3]];
    if !a.box_is_crop {
        bbox = crate::datasets::crop::square(bbox, 1.25);
    }
    let mode = match &a.intrinsics {
        Some(k) if k.len() == 4 => CameraMode::Original([k[0], k[1], k[2], k[3]]),
        Some(_) => return Err(Error::Config("--intrinsics needs four numbers fx,fy,cx,cy".into())),
        None => CameraMode::Demo,
    };
    let img = RgbImage::read_jpeg(&a.image)?;
    let hand = Hand::read_json(&a.hand)?;
    let model = load_model(&a.weights, a.preset, false)?;
    let size = model.config().image;
    let prep = preprocess::prepare(&img, bbox, &hand, mode, a.left, size)?;
    let mut times = StageTimes::default();
    let t = Instant::now();
    let out = model.forward(&prep.input, &mut Trace::off(), &mut times).map_err(crate::model::hort::ModelError::from)?;
    eprintln!(
        "forward {:.2} s (image encoder {:.2}, hand {:.3}, sparse decoder {:.2}, dense decoder {:.2})",
        t.elapsed().as_secs_f64(),
        times.image_encoder.as_secs_f64(),
        times.hand_encoder.as_secs_f64(),
        times.sparse_decoder.as_secs_f64(),
        times.dense_decoder.as_secs_f64()
    );
    let json = preprocess::prediction_json(&out, &prep, model.config().recon_scale, a.unmirror);
    let name = a.name.clone().unwrap_or_else(|| a.image.file_stem().and_then(|s| s.to_str()).unwrap_or("prediction").to_string());
    let jpath = a.out.join(format!("{name}.json"));
    let text = serde_json::to_string(&json).expect("JSON values serialise");
    crate::error::write_file_atomic(&jpath, text.as_bytes())?;
    // The PLY holds the camera-frame cloud: cam_extr·(p + objtrans) + palm.
    let pred = crate::formats::hort_json::parse(text.as_bytes()).map_err(|m| Error::format(&jpath, m))?;
    let cloud = crate::predictors::hort::camera_cloud(&pred, prep.camera.r, out.handpalm, a.unmirror && prep.mirrored);
    let ppath = a.out.join(format!("{name}.ply"));
    crate::formats::ply::write_points(&ppath, &cloud, None)?;
    println!("{}\n{}", jpath.display(), ppath.display());
    Ok(0)
}

/// Arguments of `hortbench convert`.
#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// The checkpoint to read (`.pth.tar` / `.pth` zip, or `.safetensors`).
    pub input: PathBuf,
    /// The safetensors file to write.
    #[arg(long, short)]
    pub out: PathBuf,
    /// The preset the keys are checked against before writing.
    #[arg(long, value_enum, default_value_t = Preset::Full)]
    pub preset: Preset,
}

/// Runs `hortbench convert`.
pub fn convert(a: ConvertArgs) -> Result<i32> {
    let t = Instant::now();
    let ck = Checkpoint::load(&a.input)?;
    ck.check(&a.preset.config())?;
    ck.save_safetensors(&a.out)?;
    eprintln!("wrote {} tensors ({} parameters) to {} in {:.2} s", ck.tensors.len(), ck.parameter_count(), a.out.display(), t.elapsed().as_secs_f64());
    Ok(0)
}

/// `hortbench model …`.
#[derive(Args, Debug)]
pub struct ModelArgs {
    /// The model subcommand.
    #[command(subcommand)]
    pub command: ModelCommand,
}

/// Model subcommands.
#[derive(Subcommand, Debug)]
pub enum ModelCommand {
    /// Parameters and GFLOPs per stage of a preset (and, with --weights, a
    /// strict check of a checkpoint against it).
    Info {
        /// Model preset.
        #[arg(long, value_enum, default_value_t = Preset::Full)]
        preset: Preset,
        /// A checkpoint to check.
        #[arg(long)]
        weights: Option<PathBuf>,
    },
}

/// Runs `hortbench model`.
pub fn model(a: ModelArgs) -> Result<i32> {
    match a.command {
        ModelCommand::Info { preset, weights } => {
            let cfg = preset.config();
            let keys = Checkpoint::expected_keys(&cfg)?;
            if let Some(w) = &weights {
                Checkpoint::load(w)?.check(&cfg)?;
            }
            let f = cfg.flops();
            let g = |x: f64| x / 1e9;
            println!("HORT preset `{}`", cfg.name);
            if let Some(w) = &weights {
                println!("checkpoint      {} (all {} keys match)", w.display(), keys.len());
            }
            println!("state-dict keys {}", keys.len());
            println!("parameters      {}", Checkpoint::count_parameters(keys.iter().map(|(k, d)| (k.as_str(), d.iter().product()))));
            println!("points          {} coarse -> {:?}", cfg.num_points(), cfg.stage_points());
            println!("GFLOPs per forward (batch 1; 1 multiply-add = 2 FLOPs; norms, softmax, activations not counted):");
            println!("  image encoder  {:8.2}", g(f.image_encoder));
            println!("  hand encoder   {:8.2}", g(f.hand_encoder));
            println!("  sparse decoder {:8.2}", g(f.sparse_decoder));
            println!("  heads          {:8.2}", g(f.heads));
            println!("  dense decoder  {:8.2}", g(f.dense_decoder));
            println!("  total          {:8.2}", g(f.total()));
            println!("the same total counting 1 multiply-add = 1 FLOP (fvcore/thop; the HORT paper's GFLOPs, which include its hand estimator): {:.2}", g(f.total() / 2.0));
            Ok(0)
        }
    }
}
