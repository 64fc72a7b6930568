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
#[command(group = clap::ArgGroup::new("box").required(true).multiple(false))]
pub struct PredictArgs {
    /// The RGB image (JPEG or PNG).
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
    /// The network's crop "x0,y0,w,h" in image pixels, used as it is: the
    /// final square box, as `inspect` prints it (`crop_box_x0_y0_w_h_px`)
    /// and `run --model hort` uses it.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, group = "box", value_name = "X0,Y0,W,H")]
    pub crop_box: Option<Vec<f64>>,
    /// A hand–object detector's box "x0,y0,w,h" in image pixels: made
    /// square about its centre and scaled ×1.25 (the official
    /// `process_bbox`) to give the crop box.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, group = "box", value_name = "X0,Y0,W,H")]
    pub detection_box: Option<Vec<f64>>,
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
    #[arg(long, requires = "left")]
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
    let (flag, given) = match (&a.crop_box, &a.detection_box) {
        (Some(b), _) => ("--crop-box", b),
        (None, Some(b)) => ("--detection-box", b),
        (None, None) => unreachable!("clap requires one of the boxes"),
    };
    let box4: [f64; 4] = given.as_slice().try_into().map_err(|_| Error::Config(format!("{flag} needs four numbers x0,y0,w,h")))?;
    if box4.iter().any(|v| !v.is_finite()) || box4[2] <= 0.0 || box4[3] <= 0.0 {
        return Err(Error::Config(format!("{flag} {}: needs finite numbers and a positive width and height", given.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(","))));
    }
    let bbox = if a.detection_box.is_some() { crate::datasets::crop::square(box4, 1.25) } else { box4 };
    let mode = match &a.intrinsics {
        Some(k) if k.len() == 4 && k.iter().all(|v| v.is_finite()) && k[0] > 0.0 && k[1] > 0.0 => CameraMode::Original([k[0], k[1], k[2], k[3]]),
        Some(_) => return Err(Error::Config("--intrinsics needs four finite numbers fx,fy,cx,cy with fx, fy > 0".into())),
        None => CameraMode::Demo,
    };
    let img = RgbImage::read(&a.image)?;
    let (w, h) = (img.width as f64, img.height as f64);
    if bbox[0] >= w || bbox[1] >= h || bbox[0] + bbox[2] <= 0.0 || bbox[1] + bbox[3] <= 0.0 {
        return Err(Error::Config(format!(
            "{flag}: the crop box [{:.1}, {:.1}, {:.1}, {:.1}] lies outside the {}×{} image {}",
            bbox[0],
            bbox[1],
            bbox[2],
            bbox[3],
            img.width,
            img.height,
            a.image.display()
        )));
    }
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
        /// With --weights: on a mismatch, list every missing, unexpected and
        /// mis-shaped key on stdout (exit 1) instead of the first few.
        #[arg(long, requires = "weights")]
        all_keys: bool,
    },
}

/// Runs `hortbench model`.
pub fn model(a: ModelArgs) -> Result<i32> {
    match a.command {
        ModelCommand::Info { preset, weights, all_keys } => {
            let cfg = preset.config();
            let keys = Checkpoint::expected_keys(&cfg)?;
            if let Some(w) = &weights {
                match Checkpoint::load(w)?.check(&cfg) {
                    Err(crate::model::hort::ModelError::Keys { path, preset, missing, unexpected, mismatched, .. }) if all_keys => {
                        println!(
                            "{}: does not match the `{preset}` HORT model: {} missing, {} unexpected, {} mis-shaped key(s){}",
                            path.display(),
                            missing.len(),
                            unexpected.len(),
                            mismatched.len(),
                            crate::model::hort::checkpoint::list_keys(&missing, &unexpected, &mismatched, usize::MAX, &path, &preset)
                        );
                        return Ok(super::exit::NEGATIVE);
                    }
                    r => r?,
                }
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
