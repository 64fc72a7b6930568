//! Benchmark of the candle HORT model at full size with random weights
//! (`cargo bench --bench hort_model`).
//!
//! Phases, each in its own process so that the peak RSS of the measured one
//! is its own (`VmHWM` of /proc/self/status):
//! 1. `prepare`: draws the full-size random weights (seeded, 788 tensors,
//!    365,683,660 parameters) and writes them as safetensors into
//!    `$HORTBENCH_BENCH_DIR` (default: the system temp folder), ~1.46 GB.
//! 2. `measure`: loads that file (timed: read + strict key check + model
//!    build), then runs `HORTBENCH_BENCH_REPS` (default 3) fp32 forwards of
//!    batch 1 on a synthetic input, printing per-stage wall times (image
//!    encoder, hand encoder, sparse decoder, dense decoder), the total, and
//!    the peak RSS.
//!
//! 3. `ops` (only when asked: `cargo bench --bench hort_model -- ops`): the
//!    pieces of one sparse-decoder block at full size, best of 5 each,
//!    candle's way next to hortbench's.
//!
//! Threads: the matrix products and the kNN follow rayon (`RAYON_NUM_THREADS`,
//! default one per core). Compare with the official PyTorch model only side
//! by side on the same machine and load (README, Benchmarks: how that was
//! measured; the golden file's 5.45–6.14 s was taken on another day).

// The binary's allocator, so the figures are those of `hortbench run`.
#[global_allocator]
static ALLOCATOR: hortbench::Allocator = hortbench::Allocator;

use hortbench::model::hort::{Checkpoint, HortConfig, HortInput, StageTimes, Trace};
use std::path::PathBuf;
use std::time::Instant;

fn peak_rss_mb() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<f64>().ok())
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

fn weights_path() -> PathBuf {
    std::env::var_os("HORTBENCH_BENCH_DIR").map(PathBuf::from).unwrap_or_else(std::env::temp_dir).join("hortbench-hort-full-random.safetensors")
}

fn input(cfg: &HortConfig) -> HortInput {
    let s = cfg.image;
    let image = (0..3 * s * s).map(|i| (((i * 7919) % 1000) as f32 / 500.0) - 1.0).collect();
    let verts: Vec<[f32; 3]> = (0..778)
        .map(|i| {
            let a = i as f32 * 0.37;
            [0.04 * a.cos(), 0.04 * (a * 1.3).sin(), 0.6 + 0.02 * (a * 0.7).cos()]
        })
        .collect();
    let joints = (0..21).map(|j| verts[j * 37]).collect();
    let palm = [(verts[95][0] + verts[22][0]) / 2.0, (verts[95][1] + verts[22][1]) / 2.0, (verts[95][2] + verts[22][2]) / 2.0];
    HortInput { image, verts, joints, palm, cam_intr: [[600.0, 0.0, 112.0, 0.0], [0.0, 600.0, 112.0, 0.0], [0.0, 0.0, 1.0, 0.0]] }
}

fn prepare() {
    let cfg = HortConfig::full();
    let t = Instant::now();
    let ck = Checkpoint::random(&cfg, 2025).expect("random weights");
    println!("drew {} tensors, {} parameters in {:.1} s", ck.tensors.len(), ck.parameter_count(), t.elapsed().as_secs_f64());
    let p = weights_path();
    ck.save_safetensors(&p).expect("writing the weights");
    println!("wrote {} ({:.2} GB)", p.display(), std::fs::metadata(&p).map(|m| m.len() as f64 / 1e9).unwrap_or(0.0));
}

fn measure() {
    let cfg = HortConfig::full();
    let p = weights_path();
    let t = Instant::now();
    let ck = Checkpoint::load(&p).expect("loading the weights");
    let t_read = t.elapsed().as_secs_f64();
    let model = ck.into_model(&cfg).expect("strict build");
    let t_load = t.elapsed().as_secs_f64();
    println!("checkpoint load: {t_load:.2} s (read {t_read:.2} s + key check and build {:.2} s), peak RSS so far {:.0} MB", t_load - t_read, peak_rss_mb());
    let reps: usize = std::env::var("HORTBENCH_BENCH_REPS").ok().and_then(|s| s.parse().ok()).unwrap_or(3);
    let inp = input(&cfg);
    println!("threads: {}", rayon::current_num_threads());
    println!("{:>4} {:>9} {:>9} {:>9} {:>9} {:>9}", "run", "total s", "image s", "hand s", "sparse s", "dense s");
    let mut totals = Vec::new();
    for r in 0..reps {
        let mut st = StageTimes::default();
        let t = Instant::now();
        let out = model.forward(&inp, &mut Trace::off(), &mut st).expect("forward");
        let total = t.elapsed().as_secs_f64();
        assert_eq!(out.pointclouds_up.len(), 16_384);
        totals.push(total);
        println!(
            "{:>4} {:>9.2} {:>9.2} {:>9.3} {:>9.2} {:>9.2}",
            r + 1,
            total,
            st.image_encoder.as_secs_f64(),
            st.hand_encoder.as_secs_f64(),
            st.sparse_decoder.as_secs_f64(),
            st.dense_decoder.as_secs_f64()
        );
    }
    totals.sort_by(f64::total_cmp);
    let f = cfg.flops();
    println!("forward: best {:.2} s, median {:.2} s; {:.1} GFLOP counted → {:.0} GFLOP/s at best", totals[0], totals[totals.len() / 2], f.total() / 1e9, f.total() / 1e9 / totals[0]);
    println!("peak RSS (load + forwards): {:.0} MB", peak_rss_mb());
}

/// `ops`: the pieces of one full-size sparse-decoder block on random data
/// (2049 tokens, width 512, 8 heads of 64; cross-attention to 258 tokens),
/// best of 5 each, candle's way next to hortbench's, to show where the
/// block's time goes.
fn ops() {
    use candle_core::{D, DType, Device, Module, Tensor};
    use hortbench::model::hort::{kernels, layers};
    let dev = Device::Cpu;
    // Deterministic pseudo-random values (the timings do not depend on them).
    let fill = |shape: &[usize], scale: f32| {
        let n: usize = shape.iter().product();
        let v: Vec<f32> = (0..n).map(|i| ((i.wrapping_mul(2_654_435_761) % 10_007) as f32 / 10_007.0 - 0.5) * scale).collect();
        Tensor::from_vec(v, shape, &dev).unwrap()
    };
    let x = fill(&[1, 2049, 512], 2.0);
    let ctx = fill(&[1, 258, 512], 2.0);
    let weights: std::collections::HashMap<String, Tensor> =
        [("w.weight", fill(&[512, 512], 0.08)), ("ff.weight", fill(&[4096, 512], 0.08)), ("ffo.weight", fill(&[512, 2048], 0.04))].into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    let vb = candle_nn::VarBuilder::from_tensors(weights.clone(), DType::F32, &dev);
    let candle_lin = |k: &str| candle_nn::Linear::new(weights[&format!("{k}.weight")].clone(), None);
    let own_lin = |k: &str, i: usize, o: usize| layers::linear_no_bias(i, o, vb.pp(k)).unwrap();
    let (lin, ff, ffo) = (candle_lin("w"), candle_lin("ff"), candle_lin("ffo"));
    let (lin2, ff2, ffo2) = (own_lin("w", 512, 512), own_lin("ff", 512, 4096), own_lin("ffo", 2048, 512));
    let h = ff.forward(&x).unwrap();
    let g = h.narrow(D::Minus1, 0, 2048).unwrap().contiguous().unwrap();
    let time = |name: &str, f: &dyn Fn() -> Tensor| {
        let mut best = f64::INFINITY;
        for _ in 0..5 {
            let t = Instant::now();
            let _ = f();
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!("{name:<52} {:>8.1} ms", best * 1e3);
    };
    time("linear 512→512 (2049 tokens), candle", &|| lin.forward(&x).unwrap());
    time("linear 512→512, hortbench", &|| lin2.forward(&x).unwrap());
    time("self-attention (8 heads, 2049 × 2049), candle matmuls", &|| layers::unfused_attention(&x, &x, &x, 8, 0.125).unwrap());
    if hortbench::model::hort::gemm::available() {
        time("self-attention, hortbench fused", &|| kernels::attention(&x, &x, &x, 8, 0.125).unwrap());
        time("cross-attention (2049 × 258), hortbench fused", &|| kernels::attention(&x, &ctx, &ctx, 8, 0.125).unwrap());
    }
    time("cross-attention, candle matmuls", &|| layers::unfused_attention(&x, &ctx, &ctx, 8, 0.125).unwrap());
    time("GEGLU proj 512→4096, candle", &|| ff.forward(&x).unwrap());
    time("GEGLU proj 512→4096, hortbench", &|| ff2.forward(&x).unwrap());
    time("GEGLU gate, candle ops (narrow, gelu_erf, mul)", &|| (h.narrow(D::Minus1, 0, 2048).unwrap() * h.narrow(D::Minus1, 2048, 2048).unwrap().gelu_erf().unwrap()).unwrap());
    time("GEGLU gate, hortbench kernel", &|| kernels::geglu(&h).unwrap());
    time("FF out 2048→512, candle", &|| ffo.forward(&g).unwrap());
    time("FF out 2048→512, hortbench", &|| ffo2.forward(&g).unwrap());
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "ops") {
        return ops();
    }
    if args.iter().any(|a| a == "prepare") {
        return prepare();
    }
    if args.iter().any(|a| a == "measure") {
        return measure();
    }
    // Default (cargo bench): both phases, each in a child process.
    let exe = std::env::current_exe().expect("own path");
    for phase in ["prepare", "measure"] {
        let status = std::process::Command::new(&exe).arg(phase).status().expect("running a phase");
        assert!(status.success(), "phase {phase} failed");
    }
    let _ = std::fs::remove_file(weights_path());
}
