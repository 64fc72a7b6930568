//! Benchmark of the MANO forward pass (`cargo bench --bench mano_forward`).
//!
//! What is timed: `ManoModel::forward_batch` on a batch of 256 random hands
//! (axis-angle articulation N(0, 0.35²), hands_mean added, random betas and
//! translation), on a rayon pool of one thread and on one with all threads.
//! The model is the real right hand (`../shared/mano/MANO_RIGHT.pkl` or
//! `$HORTBENCH_SHARED_DIR/mano/…`) when it exists and loads, else a synthetic
//! 778-vertex model with the same shapes (the output says which).
//!
//! Prints hands per second from the minimum and the median of repeated
//! batches (`HORTBENCH_BENCH_REPS`, default 40). Figures vary with machine
//! load: compare runs taken in the same session.

// The binary's allocator, so the figures are those of `hortbench run`.
#[global_allocator]
static ALLOCATOR: hortbench::Allocator = hortbench::Allocator;

use hortbench::datasets::HandSide;
use hortbench::model::mano::{ManoModel, ManoOptions, ManoParams};
use hortbench::rng::Rng;
use std::path::PathBuf;
use std::time::Instant;

const BATCH: usize = 256;

fn model() -> (ManoModel, String) {
    let shared = std::env::var_os("HORTBENCH_SHARED_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared")));
    let path = shared.join("mano/MANO_RIGHT.pkl");
    if path.exists() {
        match ManoModel::load(&path, HandSide::Right) {
            Ok(m) => return (m, format!("real model {}", path.display())),
            Err(e) => return (ManoModel::synthetic(1, HandSide::Right), format!("synthetic 778-vertex model (the real one did not load: {e})")),
        }
    }
    (ManoModel::synthetic(1, HandSide::Right), format!("synthetic 778-vertex model ({} is absent)", path.display()))
}

fn main() {
    let (model, which) = model();
    println!("MANO forward: {which}; batch {BATCH}");
    let mut rng = Rng::new(7);
    let params: Vec<ManoParams> = (0..BATCH)
        .map(|_| ManoParams {
            global_rot: std::array::from_fn(|_| rng.normal()),
            articulation: (0..45).map(|_| 0.35 * rng.normal()).collect(),
            betas: std::array::from_fn(|_| rng.normal()),
            trans: [0.05 * rng.normal(), 0.05 * rng.normal(), 0.4 + 0.4 * rng.uniform()],
        })
        .collect();
    let opts = ManoOptions { use_pca: false, flat_hand_mean: false, center_idx: None };
    let reps: usize = std::env::var("HORTBENCH_BENCH_REPS").ok().and_then(|s| s.parse().ok()).unwrap_or(40);
    let all = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    for threads in [1, all] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a rayon pool");
        let mut times = Vec::with_capacity(reps);
        let mut check = 0.0;
        pool.install(|| {
            // One warm-up batch, then the timed ones.
            let _ = model.forward_batch(&params, &opts).expect("valid inputs");
            for _ in 0..reps {
                let t = Instant::now();
                let out = model.forward_batch(&params, &opts).expect("valid inputs");
                times.push(t.elapsed().as_secs_f64());
                check += out[BATCH - 1].verts[0][2];
            }
        });
        times.sort_by(f64::total_cmp);
        let (min, med) = (times[0], times[times.len() / 2]);
        println!(
            "{threads} thread(s): {:.0} hands/s at the min, {:.0} hands/s at the median ({:.3} / {:.3} ms per batch of {BATCH}, {:.1} µs per hand at the min; {reps} batches; check {:.6})",
            BATCH as f64 / min,
            BATCH as f64 / med,
            min * 1e3,
            med * 1e3,
            min * 1e6 / BATCH as f64,
            check / reps as f64
        );
    }
}
