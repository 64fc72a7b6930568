//! HORT weights: the official `torch.save` checkpoint (`hort_final.pth.tar`,
//! zip container, weights under `network`, DDP `module.` prefixes stripped as
//! the official `load_hort` does) and `.safetensors`, loaded into a tensor
//! map, checked strictly against the model (missing, unexpected and
//! mis-shaped keys are listed, never a panic), or drawn at random from a
//! seed for benchmarks and self-contained tests.

use super::config::HortConfig;
use super::Hort;
use crate::rng::Rng;
use candle_core::{DType, Device, Shape, Tensor};
use candle_nn::var_builder::SimpleBackend;
use candle_nn::{Init, VarBuilder};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Errors of the model code.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A checkpoint file that cannot be read.
    #[error("{}: {msg}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        msg: String,
    },
    /// A checkpoint whose keys do not match the model.
    #[error(
        "{}: does not match the `{preset}` HORT model: {} missing, {} unexpected, {} mis-shaped key(s){}{}",
        path.display(),
        missing.len(),
        unexpected.len(),
        mismatched.len(),
        matches.as_ref().map(|m| format!("; it matches the `{m}` preset: pass that preset (`--model-preset {m}` to run, `--preset {m}` elsewhere)")).unwrap_or_default(),
        list_keys(missing, unexpected, mismatched, KEY_LINES, path, preset)
    )]
    Keys {
        /// The file.
        path: PathBuf,
        /// The configuration preset it was checked against.
        preset: String,
        /// Another preset whose keys and shapes the file matches exactly.
        matches: Option<String>,
        /// Keys the model needs and the file lacks.
        missing: Vec<String>,
        /// Keys of the file the model does not use.
        unexpected: Vec<String>,
        /// (key, shape the model needs, shape in the file).
        mismatched: Vec<(String, Vec<usize>, Vec<usize>)>,
    },
    /// Bad model input (shapes of the hand, image size…).
    #[error("model input: {0}")]
    Input(String),
    /// A tensor-library failure.
    #[error("model: {0}")]
    Candle(#[from] candle_core::Error),
}

/// Keys listed per kind in a key-mismatch message (the rest are counted;
/// `hortbench model info --weights FILE --all-keys` lists every one).
pub const KEY_LINES: usize = 5;

/// The key lists of a mismatch, at most `limit` lines per kind.
pub fn list_keys(missing: &[String], unexpected: &[String], mismatched: &[(String, Vec<usize>, Vec<usize>)], limit: usize, path: &Path, preset: &str) -> String {
    let mut s = String::new();
    let mut more = 0;
    for (kind, lines) in [
        ("missing:   ", missing.to_vec()),
        ("unexpected:", unexpected.to_vec()),
        ("mis-shaped:", mismatched.iter().map(|(k, want, got)| format!("{k}: model needs {want:?}, file has {got:?}")).collect()),
    ] {
        for l in lines.iter().take(limit) {
            s.push_str(&format!("\n  {kind} {l}"));
        }
        more += lines.len().saturating_sub(limit);
    }
    if more > 0 {
        s.push_str(&format!(
            "\n  … and {more} more (`hortbench model info --preset {preset} --weights {} --all-keys` lists them all)",
            path.display()
        ));
    }
    s
}

/// The on-disk format of a checkpoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `torch.save` zip container.
    Torch,
    /// safetensors.
    Safetensors,
    /// Drawn from a seed (no file).
    Random,
}

/// A loaded tensor map, keyed by the official state-dict names (no `module.`).
pub struct Checkpoint {
    /// Where it came from (`random:<seed>` for drawn weights).
    pub path: PathBuf,
    /// Its format.
    pub format: Format,
    /// The tensors.
    pub tensors: HashMap<String, Tensor>,
}

impl Checkpoint {
    /// Reads a `.pth`/`.pth.tar` (zip) or `.safetensors` file, by content.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let read_err = |msg: String| ModelError::Read { path: path.to_path_buf(), msg };
        let mut magic = [0u8; 8];
        let n = std::fs::File::open(path)
            .and_then(|mut f| f.read(&mut magic))
            .map_err(|e| read_err(e.to_string()))?;
        if n >= 4 && magic[..4] == *b"PK\x03\x04" {
            let tensors = read_torch(path).map_err(read_err)?;
            Ok(Checkpoint { path: path.to_path_buf(), format: Format::Torch, tensors })
        } else if n >= 2 && magic[0] == 0x80 && magic[1] <= 5 {
            Err(read_err("a legacy (pre-1.6, non-zip) torch.save file: not supported; re-save it with a current PyTorch (torch.save writes zip) or convert it to safetensors".into()))
        } else if n == 8 {
            let tensors = read_safetensors(path).map_err(|e| read_err(format!("not a torch zip checkpoint, and as safetensors: {e}")))?;
            Ok(Checkpoint { path: path.to_path_buf(), format: Format::Safetensors, tensors })
        } else {
            Err(read_err("too short to be a checkpoint".into()))
        }
    }

    /// Seeded random weights for `cfg` (every key the model asks for).
    ///
    /// Rule (in the spirit of the golden files' init, not identical):
    /// matrices and kernels N(0, 1/fan_in); the point head and the last
    /// translation/delta layers scaled down (×0.1) so the geometry stays
    /// plausible; biases N(0, 0.01); norm weights 1 + N(0, 0.01), norm
    /// biases N(0, 0.01); BatchNorm running variance U(0.5, 1.5); tables
    /// (queries, CLS, positions) N(0, 0.25); `num_batches_tracked` 0.
    pub fn random(cfg: &HortConfig, seed: u64) -> Result<Self, ModelError> {
        let backend = RandomBackend { seed, drawn: Mutex::new(Vec::new()) };
        let shared = Arc::new(backend);
        let vb = VarBuilder::from_backend(Box::new(SharedRandom(shared.clone())), DType::F32, Device::Cpu);
        Hort::new(cfg, vb)?;
        let drawn = std::mem::take(&mut *shared.drawn.lock().expect("no poisoning"));
        Ok(Checkpoint { path: PathBuf::from(format!("random:{seed}")), format: Format::Random, tensors: drawn.into_iter().collect() })
    }

    /// Every key the model asks for, with its shape, in request order,
    /// without allocating the weights (the model is built on zero-stride
    /// views of one zero).
    pub fn expected_keys(cfg: &HortConfig) -> Result<KeyShapes, ModelError> {
        let rec = Arc::new(Mutex::new(Vec::new()));
        let vb = VarBuilder::from_backend(Box::new(ShapeOnly(rec.clone())), DType::F32, Device::Cpu);
        Hort::new(cfg, vb)?;
        let keys = std::mem::take(&mut *rec.lock().expect("no poisoning"));
        Ok(keys)
    }

    /// Builds the model; fails with the full list of missing, unexpected
    /// and mis-shaped keys when the tensors do not match `cfg` exactly.
    pub fn build(&self, cfg: &HortConfig) -> Result<Hort, ModelError> {
        let state = Arc::new(CheckState { tensors: &self.tensors, report: Mutex::new(Report::default()) });
        let vb = VarBuilder::from_backend(Box::new(Checked(state.clone())), DType::F32, Device::Cpu);
        let model = Hort::new(cfg, vb)?;
        let report = std::mem::take(&mut *state.report.lock().expect("no poisoning"));
        let requested: BTreeSet<&str> = report.requested.iter().map(|s| s.as_str()).collect();
        let mut unexpected: Vec<String> = self.tensors.keys().filter(|k| !requested.contains(k.as_str())).cloned().collect();
        unexpected.sort();
        if report.missing.is_empty() && report.mismatched.is_empty() && unexpected.is_empty() {
            Ok(model)
        } else {
            Err(self.keys_error(cfg, report.missing, unexpected, report.mismatched))
        }
    }

    /// The strict key check of [`Checkpoint::build`] without building: the
    /// model's keys and shapes against the file's.
    pub fn check(&self, cfg: &HortConfig) -> Result<(), ModelError> {
        let expected = Checkpoint::expected_keys(cfg)?;
        let (mut missing, mut mismatched) = (Vec::new(), Vec::new());
        for (name, shape) in &expected {
            match self.tensors.get(name) {
                None => missing.push(name.clone()),
                Some(t) if t.dims() != shape.as_slice() => mismatched.push((name.clone(), shape.clone(), t.dims().to_vec())),
                Some(_) => {}
            }
        }
        let known: BTreeSet<&str> = expected.iter().map(|(k, _)| k.as_str()).collect();
        let mut unexpected: Vec<String> = self.tensors.keys().filter(|k| !known.contains(k.as_str())).cloned().collect();
        unexpected.sort();
        if missing.is_empty() && mismatched.is_empty() && unexpected.is_empty() {
            Ok(())
        } else {
            Err(self.keys_error(cfg, missing, unexpected, mismatched))
        }
    }

    /// The key-mismatch error, naming the preset the file matches instead, if any.
    fn keys_error(&self, cfg: &HortConfig, missing: Vec<String>, unexpected: Vec<String>, mismatched: Vec<(String, Vec<usize>, Vec<usize>)>) -> ModelError {
        let matches = [HortConfig::full(), HortConfig::tiny()].into_iter().filter(|c| c.name != cfg.name).find(|c| self.matches_exactly(c)).map(|c| c.name);
        ModelError::Keys { path: self.path.clone(), preset: cfg.name.clone(), matches, missing, unexpected, mismatched }
    }

    /// Whether the file's keys and shapes are exactly those of `cfg`.
    fn matches_exactly(&self, cfg: &HortConfig) -> bool {
        Checkpoint::expected_keys(cfg).is_ok_and(|keys| {
            keys.len() == self.tensors.len() && keys.iter().all(|(k, shape)| self.tensors.get(k).is_some_and(|t| t.dims() == shape.as_slice()))
        })
    }

    /// [`Checkpoint::build`] that hands each tensor over to the model as it
    /// is built, so that a weight the model repacks (the `Linear` layers,
    /// see `layers.rs`) is freed at once: the peak memory stays near one
    /// copy of the weights instead of two.
    pub fn into_model(self, cfg: &HortConfig) -> Result<Hort, ModelError> {
        self.check(cfg)?;
        let vb = VarBuilder::from_backend(Box::new(Taking(Mutex::new(self.tensors))), DType::F32, Device::Cpu);
        Ok(Hort::new(cfg, vb)?)
    }

    /// Writes the tensors as safetensors (sorted keys, no prefix).
    pub fn save_safetensors(&self, out: &Path) -> Result<(), ModelError> {
        let sorted: BTreeMap<&String, &Tensor> = self.tensors.iter().collect();
        let map: HashMap<String, Tensor> = sorted.into_iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        candle_core::safetensors::save(&map, out).map_err(|e| ModelError::Read { path: out.to_path_buf(), msg: format!("writing safetensors: {e}") })
    }

    /// Parameters of a key list (buffers excluded, see [`Checkpoint::parameter_count`]).
    pub fn count_parameters<'a>(keys: impl Iterator<Item = (&'a str, usize)>) -> usize {
        keys.filter(|(k, _)| !is_buffer(k)).map(|(_, n)| n).sum()
    }

    /// Parameters: elements of all tensors except the buffers (the mask
    /// token, BatchNorm running statistics and batch counters), as PyTorch's
    /// `parameters()` counts them.
    pub fn parameter_count(&self) -> usize {
        Self::count_parameters(self.tensors.iter().map(|(k, t)| (k.as_str(), t.elem_count())))
    }
}

/// Buffers of the state dict (not parameters): the mask token, BatchNorm
/// running statistics and batch counters.
fn is_buffer(k: &str) -> bool {
    k.ends_with("running_mean") || k.ends_with("running_var") || k.ends_with("num_batches_tracked") || k.ends_with("mask_token")
}

/// Reads every tensor of a torch zip checkpoint: under `network` when the
/// top-level object is the trainer's dict, else the top level (a bare
/// state dict). `module.` is removed wherever it occurs, as `load_hort` does.
fn read_torch(path: &Path) -> Result<HashMap<String, Tensor>, String> {
    use candle_core::pickle::read_pth_tensor_info;
    let infos = match read_pth_tensor_info(path, false, Some("network")) {
        Ok(v) if !v.is_empty() => v,
        _ => read_pth_tensor_info(path, false, None).map_err(|e| format!("reading the pickled state dict: {e}"))?,
    };
    if infos.is_empty() {
        return Err("no tensors found (looked under `network` and at the top level)".into());
    }
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut zip = zip::ZipArchive::new(std::io::BufReader::new(file)).map_err(|e| format!("zip container: {e}"))?;
    let mut out = HashMap::with_capacity(infos.len());
    for info in infos {
        let layout = &info.layout;
        if !layout.is_contiguous() {
            return Err(format!("tensor `{}` is not contiguous (stride {:?}): re-save it contiguous", info.name, layout.stride()));
        }
        let mut entry = zip.by_name(&info.path).map_err(|e| format!("tensor `{}`: storage `{}`: {e}", info.name, info.path))?;
        let nbytes = layout.shape().elem_count() * info.dtype.size_in_bytes();
        let start = layout.start_offset();
        let mut buf = vec![0u8; start + nbytes];
        entry.read_exact(&mut buf).map_err(|e| format!("tensor `{}`: storage `{}` shorter than its shape {:?}: {e}", info.name, info.path, layout.dims()))?;
        let t = Tensor::from_raw_buffer(&buf[start..], info.dtype, layout.dims(), &Device::Cpu).map_err(|e| e.to_string())?;
        out.insert(info.name.replace("module.", ""), t);
    }
    Ok(out)
}

/// Reads a safetensors file tensor by tensor (header, then each tensor's
/// bytes in offset order), so that the peak memory is the tensors plus one
/// tensor's buffer, not twice the file.
fn read_safetensors(path: &Path) -> Result<HashMap<String, Tensor>, String> {
    use std::io::{Seek, SeekFrom};
    let mut f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let file_len = f.metadata().map_err(|e| e.to_string())?.len();
    let mut len = [0u8; 8];
    f.read_exact(&mut len).map_err(|e| format!("header length: {e}"))?;
    let n = u64::from_le_bytes(len);
    if n > 100_000_000 || 8 + n > file_len {
        return Err(format!("header length {n} does not fit the file ({file_len} bytes)"));
    }
    let mut header = vec![0u8; n as usize];
    f.read_exact(&mut header).map_err(|e| format!("header: {e}"))?;
    let header: serde_json::Value = serde_json::from_slice(&header).map_err(|e| format!("header JSON: {e}"))?;
    let obj = header.as_object().ok_or("the header is not a JSON object")?;
    let mut entries = Vec::new();
    for (name, info) in obj.iter().filter(|(k, _)| *k != "__metadata__") {
        let dtype = match info.get("dtype").and_then(|v| v.as_str()) {
            Some("F32") => DType::F32,
            Some("F64") => DType::F64,
            Some("F16") => DType::F16,
            Some("BF16") => DType::BF16,
            Some("I64") => DType::I64,
            Some("U8") => DType::U8,
            Some("U32") => DType::U32,
            other => return Err(format!("tensor `{name}`: unsupported dtype {other:?}")),
        };
        let shape: Vec<usize> = info
            .get("shape")
            .and_then(|v| v.as_array())
            .ok_or_else(|| format!("tensor `{name}`: no shape"))?
            .iter()
            .map(|d| d.as_u64().map(|d| d as usize).ok_or_else(|| format!("tensor `{name}`: bad shape")))
            .collect::<Result<_, _>>()?;
        let off = info.get("data_offsets").and_then(|v| v.as_array()).filter(|a| a.len() == 2).ok_or_else(|| format!("tensor `{name}`: no data_offsets"))?;
        let (b, e) = (off[0].as_u64().unwrap_or(u64::MAX), off[1].as_u64().unwrap_or(u64::MAX));
        let want = shape.iter().product::<usize>() * dtype.size_in_bytes();
        if e < b || (e - b) as usize != want || 8 + n + e > file_len {
            return Err(format!("tensor `{name}`: data_offsets [{b}, {e}] do not fit its shape {shape:?} or the file"));
        }
        entries.push((b, name.clone(), dtype, shape));
    }
    entries.sort_by_key(|e| e.0);
    let mut out = HashMap::with_capacity(entries.len());
    let mut buf = Vec::new();
    for (b, name, dtype, shape) in entries {
        buf.resize(shape.iter().product::<usize>() * dtype.size_in_bytes(), 0);
        f.seek(SeekFrom::Start(8 + n + b)).map_err(|e| e.to_string())?;
        f.read_exact(&mut buf).map_err(|e| format!("tensor `{name}`: {e}"))?;
        let t = Tensor::from_raw_buffer(&buf, dtype, &shape, &Device::Cpu).map_err(|e| e.to_string())?;
        // DDP's `module.` prefix, removed as from `.pth.tar` files (and as `load_hort` does).
        out.insert(name.replace("module.", ""), t);
    }
    Ok(out)
}

#[derive(Default)]
struct Report {
    requested: Vec<String>,
    missing: Vec<String>,
    mismatched: Vec<(String, Vec<usize>, Vec<usize>)>,
}

struct CheckState<'a> {
    tensors: &'a HashMap<String, Tensor>,
    report: Mutex<Report>,
}

/// A `VarBuilder` backend that serves a tensor map and records every key
/// asked for; a missing or mis-shaped key is noted and served as zeros, so
/// that one build lists all problems at once.
struct Checked<'a>(Arc<CheckState<'a>>);

impl SimpleBackend for Checked<'_> {
    fn get(&self, s: Shape, name: &str, _h: Init, dtype: DType, dev: &Device) -> candle_core::Result<Tensor> {
        let mut r = self.0.report.lock().expect("no poisoning");
        r.requested.push(name.to_string());
        match self.0.tensors.get(name) {
            None => {
                r.missing.push(name.to_string());
                Tensor::zeros(s, dtype, dev)
            }
            Some(t) if t.dims() != s.dims() => {
                r.mismatched.push((name.to_string(), s.dims().to_vec(), t.dims().to_vec()));
                Tensor::zeros(s, dtype, dev)
            }
            Some(t) => t.to_dtype(dtype)?.to_device(dev),
        }
    }

    fn get_unchecked(&self, name: &str, dtype: DType, dev: &Device) -> candle_core::Result<Tensor> {
        match self.0.tensors.get(name) {
            Some(t) => t.to_dtype(dtype)?.to_device(dev),
            None => candle_core::bail!("no tensor `{name}`"),
        }
    }

    fn contains_tensor(&self, name: &str) -> bool {
        self.0.tensors.contains_key(name)
    }
}

/// A `VarBuilder` backend that moves each tensor out of the map when the
/// model asks for it (keys and shapes were checked before).
struct Taking(Mutex<HashMap<String, Tensor>>);

impl SimpleBackend for Taking {
    fn get(&self, s: Shape, name: &str, _h: Init, dtype: DType, dev: &Device) -> candle_core::Result<Tensor> {
        let t = self.get_unchecked(name, dtype, dev)?;
        if t.dims() != s.dims() {
            candle_core::bail!("`{name}`: the model needs {:?}, the file has {:?}", s.dims(), t.dims());
        }
        Ok(t)
    }

    fn get_unchecked(&self, name: &str, dtype: DType, dev: &Device) -> candle_core::Result<Tensor> {
        match self.0.lock().expect("no poisoning").remove(name) {
            Some(t) => t.to_dtype(dtype)?.to_device(dev),
            None => candle_core::bail!("no tensor `{name}` (or it was asked for twice)"),
        }
    }

    fn contains_tensor(&self, name: &str) -> bool {
        self.0.lock().expect("no poisoning").contains_key(name)
    }
}

struct RandomBackend {
    seed: u64,
    drawn: Mutex<Vec<(String, Tensor)>>,
}

struct SharedRandom(Arc<RandomBackend>);

impl SimpleBackend for SharedRandom {
    fn get(&self, s: Shape, name: &str, _h: Init, dtype: DType, dev: &Device) -> candle_core::Result<Tensor> {
        let t = if dtype == DType::I64 {
            Tensor::zeros(s.clone(), DType::I64, dev)?
        } else {
            let mut rng = Rng::for_stream(self.0.seed, "hort-random-weights", name);
            let dims = s.dims();
            let n = s.elem_count();
            let leaf = name.rsplit('.').next().unwrap_or(name);
            let small = name.contains("post_processor.point_layer") || name.ends_with("post_processor_trans.4.weight") || name.contains("mlp_delta.mlp.2");
            let gain = if small { 0.1 } else { 1.0 };
            let table = matches!(leaf, "cls_token" | "position_embeddings" | "mask_token") || name.ends_with("pcl_embeddings.weight");
            let v: Vec<f32> = if table {
                (0..n).map(|_| (0.5 * rng.normal()) as f32).collect()
            } else if leaf == "running_var" {
                (0..n).map(|_| (0.5 + rng.uniform()) as f32).collect()
            } else if leaf == "weight" && dims.len() == 1 {
                (0..n).map(|_| (1.0 + 0.1 * rng.normal()) as f32).collect()
            } else if leaf == "weight" {
                let fan_in: usize = if name.ends_with("ps.weight") { dims[0] } else { dims[1..].iter().product() };
                let sd = gain / (fan_in as f64).sqrt();
                (0..n).map(|_| (sd * rng.normal()) as f32).collect()
            } else {
                (0..n).map(|_| (0.1 * rng.normal()) as f32).collect()
            };
            Tensor::from_vec(v, s, dev)?.to_dtype(dtype)?
        };
        self.0.drawn.lock().expect("no poisoning").push((name.to_string(), t.clone()));
        Ok(t)
    }

    fn get_unchecked(&self, name: &str, _dtype: DType, _dev: &Device) -> candle_core::Result<Tensor> {
        candle_core::bail!("random weights: `{name}` must be requested with its shape")
    }

    fn contains_tensor(&self, _name: &str) -> bool {
        true
    }
}

/// Keys with their shapes, in request order.
pub type KeyShapes = Vec<(String, Vec<usize>)>;

/// Serves zero-stride views of a single zero and records (key, shape).
struct ShapeOnly(Arc<Mutex<KeyShapes>>);

impl SimpleBackend for ShapeOnly {
    fn get(&self, s: Shape, name: &str, _h: Init, dtype: DType, dev: &Device) -> candle_core::Result<Tensor> {
        self.0.lock().expect("no poisoning").push((name.to_string(), s.dims().to_vec()));
        let one = Tensor::zeros((), dtype, dev)?;
        if s.dims().is_empty() { Ok(one) } else { one.broadcast_as(s) }
    }

    fn get_unchecked(&self, name: &str, _dtype: DType, _dev: &Device) -> candle_core::Result<Tensor> {
        candle_core::bail!("shape recording: `{name}` must be requested with its shape")
    }

    fn contains_tensor(&self, _name: &str) -> bool {
        true
    }
}
