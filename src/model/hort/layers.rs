//! Small building blocks shared by the HORT blocks: `Linear` on the
//! model's own matrix product, 1×1 convolutions as matrix products,
//! eval-mode BatchNorm, SnowflakeNet's `MLP_CONV` and `MLP_Res`, and
//! multi-head attention. Each loads its weights by the checkpoint's key
//! names.

use super::gemm::{self, Bias, PackedB};
use super::kernels::contiguous_f32;
use candle_core::{CpuStorage, CustomOp1, DType, Layout, Module, Result, Shape, Tensor};
use candle_nn::VarBuilder;
use std::sync::Arc;

/// `torch.nn.Linear` (`weight (out, in)`, optional `bias (out)`): `y = x·Wᵀ + b`
/// over the last dimension.
///
/// Divergence from the reference: on AVX-512 CPUs the weight is kept only
/// in [`gemm`]'s packed layout (packed at load time) and the product is
/// that kernel's (the same sums in 256-deep blocks); elsewhere candle's.
#[derive(Clone)]
pub struct Linear {
    imp: LinearImpl,
}

#[derive(Clone)]
enum LinearImpl {
    Packed { weight: Arc<PackedB>, bias: Option<Arc<Vec<f32>>> },
    Candle(candle_nn::Linear),
}

impl std::fmt::Debug for Linear {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.imp {
            LinearImpl::Packed { weight, bias } => write!(f, "Linear({} → {}, packed, bias: {})", weight.k(), weight.n(), bias.is_some()),
            LinearImpl::Candle(l) => write!(f, "{l:?}"),
        }
    }
}

impl Linear {
    fn load(in_d: usize, out_d: usize, with_bias: bool, vb: VarBuilder) -> Result<Self> {
        let w = vb.get((out_d, in_d), "weight")?;
        let b = if with_bias { Some(vb.get(out_d, "bias")?) } else { None };
        // A weight that is not contiguous is a zero-stride placeholder (the
        // shape-only build that lists a preset's keys): nothing to pack.
        if gemm::available() && w.dtype() == DType::F32 && w.is_contiguous() {
            let packed = with_f32(&w, |wv| PackedB::new_transposed(wv, in_d, out_d, in_d).expect("AVX-512F was detected"))?;
            let bias = b.map(|b| b.to_vec1::<f32>().map(Arc::new)).transpose()?;
            return Ok(Linear { imp: LinearImpl::Packed { weight: Arc::new(packed), bias } });
        }
        Ok(Linear { imp: LinearImpl::Candle(candle_nn::Linear::new(w, b)) })
    }
}

impl Linear {
    /// `residual + x·Wᵀ + b`: on AVX-512 CPUs the residual (a block's skip
    /// connection, the shape of the output) is added as the product's last
    /// step, while each tile is in registers, instead of by a pass of its
    /// own (same sums, the same value).
    pub fn forward_residual(&self, x: &Tensor, residual: &Tensor) -> Result<Tensor> {
        match &self.imp {
            LinearImpl::Packed { weight, bias } => {
                let op = LinearOp { weight, bias: bias.as_ref().map(|b| b.as_slice()) };
                x.contiguous()?.apply_op2_no_bwd(&residual.contiguous()?, &op)
            }
            LinearImpl::Candle(l) => residual + l.forward(x)?,
        }
    }

    /// The layer with output j scaled by `s[j]` (weight row and bias):
    /// DINOv2's LayerScale `λ ⊙ (x·Wᵀ + b)` folded into the layer.
    /// Divergence from the reference: `x·(λ⊙W)ᵀ + λ⊙b` rounds differently
    /// (by about one unit in the last place), one pass less.
    pub fn scale_outputs(self, s: &Tensor) -> Result<Linear> {
        let sv = s.flatten_all()?.to_vec1::<f32>()?;
        match self.imp {
            LinearImpl::Packed { mut weight, bias } => {
                if sv.len() != weight.n() {
                    candle_core::bail!("LayerScale of {} values for a layer of {} outputs", sv.len(), weight.n());
                }
                match Arc::get_mut(&mut weight) {
                    Some(w) => w.scale_columns(&sv),
                    None => candle_core::bail!("scale_outputs on a shared layer"),
                }
                let bias = bias.map(|b| Arc::new(b.iter().zip(&sv).map(|(b, s)| b * s).collect()));
                Ok(Linear { imp: LinearImpl::Packed { weight, bias } })
            }
            // A weight that is not contiguous is a zero-stride placeholder
            // (the shape-only build that lists a preset's keys): scaling it
            // would allocate the full weight for nothing.
            LinearImpl::Candle(l) if !l.weight().is_contiguous() => Ok(Linear { imp: LinearImpl::Candle(l) }),
            LinearImpl::Candle(l) => {
                let col = s.reshape((sv.len(), 1))?;
                let w = l.weight().broadcast_mul(&col)?;
                let b = l.bias().map(|b| b * s).transpose()?;
                Ok(Linear { imp: LinearImpl::Candle(candle_nn::Linear::new(w, b)) })
            }
        }
    }

    /// The layer with every output multiplied by `f` ([`Linear::scale_outputs`]).
    pub fn scaled(self, f: f32) -> Result<Linear> {
        let n = match &self.imp {
            LinearImpl::Packed { weight, .. } => weight.n(),
            LinearImpl::Candle(l) => l.weight().dim(0)?,
        };
        self.scale_outputs(&Tensor::from_vec(vec![f; n], n, &candle_core::Device::Cpu)?)
    }

    /// One layer computing several layers of the same input side by side
    /// (output columns in the order given), or `None` when they are not all
    /// packed (no AVX-512) or not of compatible shapes. A divergence from
    /// the reference's separate q/k/v products: one product, the same sums.
    pub fn concat(parts: &[&Linear]) -> Option<Linear> {
        let mut weights = Vec::new();
        let mut biases = Vec::new();
        for p in parts {
            match &p.imp {
                LinearImpl::Packed { weight, bias } => {
                    weights.push(weight.as_ref());
                    biases.push(bias.as_ref());
                }
                LinearImpl::Candle(_) => return None,
            }
        }
        let weight = PackedB::concat(&weights)?;
        let bias = if biases.iter().all(|b| b.is_none()) {
            None
        } else {
            let mut all = Vec::with_capacity(weight.n());
            for (b, w) in biases.iter().zip(&weights) {
                match b {
                    Some(b) => all.extend_from_slice(b),
                    None => all.extend(std::iter::repeat_n(0.0, w.n())),
                }
            }
            Some(Arc::new(all))
        };
        Some(Linear { imp: LinearImpl::Packed { weight: Arc::new(weight), bias } })
    }
}

/// Query, key and value projections of one input: three layers, or one
/// product of their concatenation where [`Linear::concat`] can fuse them.
#[derive(Clone, Debug)]
pub enum QkvProjection {
    /// Separate products (candle's matmul).
    Separate(Linear, Linear, Linear),
    /// One product; each part has `width` columns.
    Fused(Linear, usize),
}

impl QkvProjection {
    /// From the three layers (each `… → width`).
    pub fn new(q: Linear, k: Linear, v: Linear, width: usize) -> Self {
        match Linear::concat(&[&q, &k, &v]) {
            Some(f) => QkvProjection::Fused(f, width),
            None => QkvProjection::Separate(q, k, v),
        }
    }

    /// `(q, k, v)` of `x` (for `Fused`, column ranges of one tensor).
    pub fn forward(&self, x: &Tensor) -> Result<(Tensor, Tensor, Tensor)> {
        match self {
            QkvProjection::Separate(q, k, v) => Ok((q.forward(x)?, k.forward(x)?, v.forward(x)?)),
            QkvProjection::Fused(f, w) => {
                let y = f.forward(x)?;
                let last = y.rank() - 1;
                Ok((y.narrow(last, 0, *w)?, y.narrow(last, *w, *w)?, y.narrow(last, 2 * w, *w)?))
            }
        }
    }
}

/// Runs `f` on the f32 values of `t` in row-major order (its own storage
/// when contiguous, else a copy).
fn with_f32<R>(t: &Tensor, f: impl FnOnce(&[f32]) -> R) -> Result<R> {
    {
        let (s, l) = t.storage_and_layout();
        if let (candle_core::Storage::Cpu(CpuStorage::F32(v)), Some((a, b))) = (&*s, l.contiguous_offsets()) {
            return Ok(f(&v[a..b]));
        }
    }
    let v = t.flatten_all()?.to_vec1::<f32>()?;
    Ok(f(&v))
}

/// A `Linear(in, out)` at `vb` (`weight`, `bias`).
pub fn linear(in_d: usize, out_d: usize, vb: VarBuilder) -> Result<Linear> {
    Linear::load(in_d, out_d, true, vb)
}

/// A `Linear(in, out, bias=False)` at `vb` (`weight`).
pub fn linear_no_bias(in_d: usize, out_d: usize, vb: VarBuilder) -> Result<Linear> {
    Linear::load(in_d, out_d, false, vb)
}

struct LinearOp<'a> {
    weight: &'a PackedB,
    bias: Option<&'a [f32]>,
}

impl CustomOp1 for LinearOp<'_> {
    fn name(&self) -> &'static str {
        "hort-linear"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = contiguous_f32(s, l, self.name())?;
        let (k, n) = (self.weight.k(), self.weight.n());
        let mut dims = l.dims().to_vec();
        if dims.last() != Some(&k) {
            candle_core::bail!("{}: input {:?} for a {k} → {n} layer", self.name(), l.shape());
        }
        let m = x.len() / k.max(1);
        let bias = self.bias.map_or(Bias::None, Bias::PerColumn);
        // SAFETY: C is the whole m × n buffer (ldc = n), written in full.
        let out = gemm::output_buffer(m * n, |c| unsafe { gemm::matmul_to(m, x, k, self.weight, bias, c, n, true) });
        if let Some(last) = dims.last_mut() {
            *last = n;
        }
        Ok((CpuStorage::F32(out), Shape::from(dims)))
    }
}

impl candle_core::CustomOp2 for LinearOp<'_> {
    fn name(&self) -> &'static str {
        "hort-linear-residual"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout, rs: &CpuStorage, rl: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = contiguous_f32(s, l, "hort-linear-residual")?;
        let r = contiguous_f32(rs, rl, "hort-linear-residual")?;
        let (k, n) = (self.weight.k(), self.weight.n());
        let mut dims = l.dims().to_vec();
        if dims.last() != Some(&k) {
            candle_core::bail!("{}: input {:?} for a {k} → {n} layer", "hort-linear-residual", l.shape());
        }
        if let Some(last) = dims.last_mut() {
            *last = n;
        }
        if rl.dims() != dims.as_slice() {
            candle_core::bail!("{}: residual {:?} for an output {dims:?}", "hort-linear-residual", rl.shape());
        }
        let m = x.len() / k.max(1);
        let bias = self.bias.map_or(Bias::None, Bias::PerColumn);
        // SAFETY: C is the whole m × n buffer (ldc = n), written in full;
        // R is a separate buffer of the same shape.
        let epi = gemm::Epilogue { residual: Some((r, n)), relu: false };
        let out = gemm::output_buffer(m * n, |c| unsafe { gemm::matmul_epilogue_to(m, x, k, self.weight, bias, epi, c, n, true) });
        Ok((CpuStorage::F32(out), Shape::from(dims)))
    }
}

impl Module for Linear {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        match &self.imp {
            LinearImpl::Packed { weight, bias } => x.contiguous()?.apply_op1_no_bwd(&LinearOp { weight, bias: bias.as_ref().map(|b| b.as_slice()) }),
            LinearImpl::Candle(l) => l.forward(x),
        }
    }
}

/// `torch.nn.LayerNorm` over the last dimension (`weight`, `bias`, eps as
/// the block's): rows normalised in parallel, mean and variance summed in
/// f64 (two passes), the output in f32. candle's own runs on one thread.
#[derive(Clone, Debug)]
pub struct LayerNorm {
    weight: Arc<Vec<f32>>,
    bias: Arc<Vec<f32>>,
    eps: f64,
}

/// Rows per unit of parallel work of [`LayerNorm`].
const NORM_ROWS: usize = 16;

impl LayerNorm {
    /// A `LayerNorm(d, eps)` at `vb`.
    pub fn new(d: usize, eps: f64, vb: VarBuilder) -> Result<Self> {
        let weight = vb.get(d, "weight")?.to_vec1::<f32>()?;
        let bias = vb.get(d, "bias")?.to_vec1::<f32>()?;
        Ok(LayerNorm { weight: Arc::new(weight), bias: Arc::new(bias), eps })
    }
}

impl CustomOp1 for LayerNorm {
    fn name(&self) -> &'static str {
        "hort-layer-norm"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        use rayon::prelude::*;
        let x = contiguous_f32(s, l, self.name())?;
        let d = self.weight.len();
        if l.dims().last() != Some(&d) || d == 0 {
            candle_core::bail!("{}: input {:?} for a norm of {d}", self.name(), l.shape());
        }
        let (w, b) = (self.weight.as_slice(), self.bias.as_slice());
        let mut out: Vec<std::mem::MaybeUninit<f32>> = Vec::with_capacity(x.len());
        // SAFETY: MaybeUninit needs no initialisation; every element is
        // written below (the rows cover the buffer).
        unsafe { out.set_len(x.len()) };
        out.par_chunks_mut(d * NORM_ROWS).zip(x.par_chunks(d * NORM_ROWS)).for_each(|(o, xr)| {
            for (o, r) in o.chunks_mut(d).zip(xr.chunks(d)) {
                let mean = r.iter().map(|&v| v as f64).sum::<f64>() / d as f64;
                let var = r.iter().map(|&v| (v as f64 - mean) * (v as f64 - mean)).sum::<f64>() / d as f64;
                let (mean, rstd) = (mean as f32, (1.0 / (var + self.eps).sqrt()) as f32);
                for (((o, &v), &wi), &bi) in o.iter_mut().zip(r).zip(w).zip(b) {
                    o.write((v - mean) * rstd * wi + bi);
                }
            }
        });
        let mut out = std::mem::ManuallyDrop::new(out);
        // SAFETY: all elements written; same allocation, length and capacity.
        let out = unsafe { Vec::from_raw_parts(out.as_mut_ptr() as *mut f32, out.len(), out.capacity()) };
        Ok((CpuStorage::F32(out), l.shape().clone()))
    }
}

impl Module for LayerNorm {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        x.contiguous()?.apply_op1_no_bwd(self)
    }
}

/// A 1×1 `Conv1d` (weight `(out, in, 1)`) or `Conv2d` (weight
/// `(out, in, 1, 1)`) applied to channels-first input `(B, in, …)`.
///
/// Divergence from the reference: computed as `W · x` on the flattened
/// spatial dimensions instead of a convolution kernel (same arithmetic, a
/// plain matrix product, much faster in candle).
#[derive(Clone, Debug)]
pub struct Conv1x1 {
    weight: Tensor,
    bias: Option<Tensor>,
}

impl Conv1x1 {
    /// A `Conv1d(in, out, 1)` at `vb` (`weight`, `bias`).
    pub fn conv1d(in_c: usize, out_c: usize, vb: VarBuilder) -> Result<Self> {
        let w = vb.get((out_c, in_c, 1), "weight")?.reshape((out_c, in_c))?;
        let b = vb.get(out_c, "bias")?.reshape((out_c, 1))?;
        Ok(Conv1x1 { weight: w, bias: Some(b) })
    }

    /// A `Conv2d(in, out, 1)` at `vb` (`weight`, `bias`).
    pub fn conv2d(in_c: usize, out_c: usize, vb: VarBuilder) -> Result<Self> {
        let w = vb.get((out_c, in_c, 1, 1), "weight")?.reshape((out_c, in_c))?;
        let b = vb.get(out_c, "bias")?.reshape((out_c, 1))?;
        Ok(Conv1x1 { weight: w, bias: Some(b) })
    }

    /// The weight `(out, in)` row-major, the bias (zeros when absent), out, in.
    pub(super) fn weight_and_bias(&self) -> Result<(Vec<f32>, Vec<f32>, usize, usize)> {
        let (o, i) = self.weight.dims2()?;
        let w = self.weight.flatten_all()?.to_vec1::<f32>()?;
        let b = match &self.bias {
            Some(b) => b.flatten_all()?.to_vec1::<f32>()?,
            None => vec![0.0; o],
        };
        Ok((w, b, o, i))
    }

    /// Applies the convolution to `(B, in, …)`; returns `(B, out, …)`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.forward_with(x, None, false)
    }

    /// `f(conv(x) + residual)` with f = ReLU when `relu`: on AVX-512 CPUs
    /// the residual (the output's shape) and the ReLU are applied by the
    /// product as it stores each tile (no passes of their own).
    pub fn forward_with(&self, x: &Tensor, residual: Option<&Tensor>, relu: bool) -> Result<Tensor> {
        let dims = x.dims().to_vec();
        let (b, c) = (dims[0], dims[1]);
        let m: usize = dims[2..].iter().product();
        if gemm::available() && x.dtype() == DType::F32 && self.weight.is_contiguous() {
            // W·x on hortbench's product: x packed per sample as B (a row
            // copy, cheap next to the products), W read as A.
            let o = self.weight.dim(0)?;
            let bias = self.bias.as_ref().map(|t| t.flatten_all()?.to_vec1::<f32>()).transpose()?;
            let x = x.contiguous()?;
            let mut od = dims.clone();
            od[1] = o;
            let residual = match residual {
                Some(r) if r.dims() != od.as_slice() => candle_core::bail!("1×1 convolution: residual {:?} for an output {od:?}", r.shape()),
                Some(r) => Some(r.contiguous()?),
                None => None,
            };
            let run = |rv: Option<&[f32]>| {
                with_f32(&x, |xv| {
                    with_f32(&self.weight, |w| {
                        gemm::output_buffer(b * o * m, |out| {
                            for (bi, xb) in xv.chunks(c * m.max(1)).enumerate().take(b) {
                                let pb = PackedB::new_rows(xb, m, c, m).expect("AVX-512F was detected");
                                let bias = bias.as_deref().map_or(Bias::None, Bias::PerRow);
                                let epi = gemm::Epilogue { residual: rv.map(|r| (&r[bi * o * m..], m)), relu };
                                // SAFETY: sample bi's (o × m) block of the
                                // buffer, written in full.
                                unsafe { gemm::matmul_epilogue_to(o, w, c, &pb, bias, epi, out.add(bi * o * m), m, true) };
                            }
                        })
                    })
                })
            };
            let out = match &residual {
                Some(r) => with_f32(r, |rv| run(Some(rv)))?,
                None => run(None),
            }??;
            let mut od = dims;
            od[1] = o;
            return Tensor::from_vec(out, od, x.device());
        }
        let x2 = x.reshape((b, c, m))?;
        let mut y = self.weight.broadcast_left(b)?.matmul(&x2)?;
        if let Some(bias) = &self.bias {
            y = y.broadcast_add(bias)?;
        }
        let mut out = dims;
        out[1] = self.weight.dim(0)?;
        let mut y = y.reshape(out)?;
        if let Some(r) = residual {
            y = (y + r)?;
        }
        if relu {
            y = y.relu()?;
        }
        Ok(y)
    }
}

/// `BatchNorm2d` in eval mode: `(x − mean) / sqrt(var + 1e-5) · weight + bias`
/// per channel of `(B, C, …)`.
#[derive(Clone, Debug)]
pub struct BatchNormEval {
    scale: Tensor,
    shift: Tensor,
}

impl BatchNormEval {
    /// Loads `weight`, `bias`, `running_mean`, `running_var` (and checks that
    /// `num_batches_tracked` exists, as a strict load does).
    pub fn new(c: usize, vb: VarBuilder) -> Result<Self> {
        let w = vb.get(c, "weight")?;
        let b = vb.get(c, "bias")?;
        let mean = vb.get(c, "running_mean")?;
        let var = vb.get(c, "running_var")?;
        vb.get_with_hints_dtype((), "num_batches_tracked", candle_nn::Init::Const(0.), DType::I64)?;
        let inv = (var + 1e-5)?.sqrt()?.recip()?;
        let scale = (w * &inv)?;
        let shift = (b - (mean * &scale)?)?;
        Ok(BatchNormEval { scale: scale.reshape((c, 1))?, shift: shift.reshape((c, 1))? })
    }

    /// Per channel: the factor and the offset of `x·scale + shift`.
    pub(super) fn scale_and_shift(&self) -> Result<(Vec<f32>, Vec<f32>)> {
        Ok((self.scale.flatten_all()?.to_vec1::<f32>()?, self.shift.flatten_all()?.to_vec1::<f32>()?))
    }

    /// Normalises `(B, C, …)`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let dims = x.dims().to_vec();
        let m: usize = dims[2..].iter().product();
        let x2 = x.reshape((dims[0], dims[1], m))?;
        x2.broadcast_mul(&self.scale)?.broadcast_add(&self.shift)?.reshape(dims)
    }
}

/// SnowflakeNet `MLP_CONV`: 1×1 Conv1d layers `mlp.{0,2,4,…}` with ReLU
/// between them (none after the last; no BatchNorm in HORT).
#[derive(Clone, Debug)]
pub struct MlpConv {
    layers: Vec<Conv1x1>,
}

impl MlpConv {
    /// `widths` = [in, hidden…, out]; keys `mlp.{2i}`.
    pub fn new(widths: &[usize], vb: VarBuilder) -> Result<Self> {
        let vb = vb.pp("mlp");
        let layers = widths
            .windows(2)
            .enumerate()
            .map(|(i, w)| Conv1x1::conv1d(w[0], w[1], vb.pp(2 * i)))
            .collect::<Result<Vec<_>>>()?;
        Ok(MlpConv { layers })
    }

    /// Applies the layers.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut x = x.clone();
        let last = self.layers.len().saturating_sub(1);
        for (i, l) in self.layers.iter().enumerate() {
            // The ReLU between layers, applied by the layer before it.
            x = l.forward_with(&x, None, i < last)?;
        }
        Ok(x)
    }
}

/// SnowflakeNet `MLP_Res`: `conv_2(ReLU(conv_1(x))) + conv_shortcut(x)`.
#[derive(Clone, Debug)]
pub struct MlpRes {
    conv_1: Conv1x1,
    conv_2: Conv1x1,
    conv_shortcut: Conv1x1,
}

impl MlpRes {
    /// `in → hidden → out` with an `in → out` shortcut.
    pub fn new(in_c: usize, hidden: usize, out_c: usize, vb: VarBuilder) -> Result<Self> {
        Ok(MlpRes {
            conv_1: Conv1x1::conv1d(in_c, hidden, vb.pp("conv_1"))?,
            conv_2: Conv1x1::conv1d(hidden, out_c, vb.pp("conv_2"))?,
            conv_shortcut: Conv1x1::conv1d(in_c, out_c, vb.pp("conv_shortcut"))?,
        })
    }

    /// Applies the block to `(B, in, N)`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let h = self.conv_1.forward_with(x, None, true)?;
        self.conv_2.forward_with(&h, Some(&self.conv_shortcut.forward(x)?), false)
    }
}

/// Multi-head scaled dot-product attention on `(B, T, H·Dh)` queries and
/// `(B, S, H·Dh)` keys/values; returns `(B, T, H·Dh)`. `q_scale` multiplies
/// the queries first: 1/√Dh, or 1 when the query projection already
/// applied it (the blocks fold it into their `to_q` weights at load: exact
/// for Dh = 64, whose 1/8 is a power of two). Fused per block of queries on
/// AVX-512 CPUs ([`super::kernels::attention`]), else candle's matmuls
/// around the softmax kernel.
pub fn attention(q: &Tensor, k: &Tensor, v: &Tensor, heads: usize, q_scale: f32) -> Result<Tensor> {
    if gemm::available() && q.dtype() == DType::F32 {
        return super::kernels::attention(q, k, v, heads, q_scale);
    }
    unfused_attention(q, k, v, heads, q_scale)
}

/// 1/√Dh, the attention's query scale.
pub fn query_scale(head_dim: usize) -> f32 {
    (1.0 / (head_dim as f64).sqrt()) as f32
}

/// [`attention`] with candle's matmuls (the reference the fused kernel is
/// tested against).
pub fn unfused_attention(q: &Tensor, k: &Tensor, v: &Tensor, heads: usize, q_scale: f32) -> Result<Tensor> {
    let (b, t, hd) = q.dims3()?;
    let s = k.dim(1)?;
    let dh = hd / heads;
    let q = q.reshape((b, t, heads, dh))?.transpose(1, 2)?.contiguous()?;
    let k = k.reshape((b, s, heads, dh))?.transpose(1, 2)?.contiguous()?;
    let v = v.reshape((b, s, heads, dh))?.transpose(1, 2)?.contiguous()?;
    // The 1/√dh scale is applied to q (T·dh products) rather than to the
    // T·S scores: the same value up to rounding, far fewer operations.
    let q = if q_scale == 1.0 { q } else { (q * q_scale as f64)? };
    let att = q.matmul(&k.t()?)?;
    let att = super::kernels::softmax_last_dim(&att)?;
    att.matmul(&v)?.transpose(1, 2)?.contiguous()?.reshape((b, t, hd))
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    /// Regression: folding a scale into the zero-stride placeholders of the
    /// key-listing build (`Checkpoint::expected_keys`) materialised every
    /// DINOv2 weight it touched (load 1.1 → 2.4 s, +270 MB peak).
    #[test]
    fn scaling_a_placeholder_layer_allocates_nothing() {
        let w = Tensor::zeros((), DType::F32, &Device::Cpu).unwrap().broadcast_as((8, 4)).unwrap();
        let l = Linear { imp: LinearImpl::Candle(candle_nn::Linear::new(w, None)) };
        let l = l.scaled(0.5).unwrap();
        match &l.imp {
            LinearImpl::Candle(c) => assert!(!c.weight().is_contiguous(), "the placeholder was materialised"),
            LinearImpl::Packed { .. } => panic!("a placeholder is never packed"),
        }
    }

    #[test]
    fn scaled_outputs_match_scaling_afterwards() {
        let dev = Device::Cpu;
        let w = Tensor::from_vec((0..12).map(|i| i as f32 * 0.25 - 1.0).collect::<Vec<_>>(), (3, 4), &dev).unwrap();
        let b = Tensor::from_vec(vec![0.5f32, -1.0, 2.0], 3, &dev).unwrap();
        let x = Tensor::from_vec((0..8).map(|i| (i as f32).sin()).collect::<Vec<_>>(), (2, 4), &dev).unwrap();
        let s = Tensor::from_vec(vec![2.0f32, -0.5, 0.125], 3, &dev).unwrap();
        let vb = VarBuilder::from_tensors([("weight".to_string(), w), ("bias".to_string(), b)].into_iter().collect(), DType::F32, &dev);
        let plain = linear(4, 3, vb.clone()).unwrap();
        let want = plain.forward(&x).unwrap().broadcast_mul(&s).unwrap();
        let got = linear(4, 3, vb).unwrap().scale_outputs(&s).unwrap().forward(&x).unwrap();
        let e = (got - want).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap();
        assert!(e < 1e-6, "{e}");
    }
}
