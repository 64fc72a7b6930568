//! Benchmark of the full object metric (`cargo bench --bench object_metric`).
//!
//! What is timed is the library's own per-sample path, `eval::gt_samples`
//! then `eval::distances_of_cloud` then the F-score and Chamfer reduction:
//! 30,000 area-weighted GT surface samples on a ~20K-face mesh and their
//! index, 30,000 draws with replacement from a 16,384-point prediction (a
//! torus surface sample with 3 mm Gaussian noise per coordinate) and its
//! index, both nearest-neighbour directions, and the scores. Reading the mesh
//! file is not part of it (it is timed separately below, once).
//!
//! Prints: ms per sample on one thread (min and median of repeated runs), the
//! wall time of 5,000 samples on 2 threads, and the OBJ read time.
//! Figures vary with machine load: compare runs taken in the same session.

// The binary's allocator, so the figures are those of `hortbench run`.
#[global_allocator]
static ALLOCATOR: hortbench::Allocator = hortbench::Allocator;

use hortbench::eval::{EvalConfig, distances_of_cloud, gt_samples};
use hortbench::geometry::sampler::sample_surface;
use hortbench::geometry::shapes::torus;
use hortbench::geometry::vecmath::rigid;
use hortbench::metrics::scores::{chamfer_m2, fscore};
use hortbench::rng::Rng;
use rayon::prelude::*;
use std::time::Instant;

fn main() {
    // 140 × 72 × 2 = 20,160 faces, 10 cm across, 50 cm in front of the camera.
    let mesh = torus(0.04, 0.012, 140, 72).transformed(&rigid(&hortbench::geometry::vecmath::IDENTITY3, [0.0, 0.0, 0.5]));
    let cfg = EvalConfig::default();
    // A HORT-like prediction: 16,384 surface points with 3 mm noise.
    let mut rng = Rng::new(1);
    let pred: Vec<[f32; 3]> = sample_surface(&mesh, 16_384, &mut rng)
        .into_iter()
        .map(|p| [p[0] + 0.003 * rng.normal() as f32, p[1] + 0.003 * rng.normal() as f32, p[2] + 0.003 * rng.normal() as f32])
        .collect();
    println!("mesh: {} vertices, {} faces; prediction: {} points; {} GT samples, {} draws", mesh.vertices.len(), mesh.faces.len(), pred.len(), cfg.gt_points, cfg.pred_points);

    let one = |id: &str| {
        let gt = gt_samples(&mesh, id, &cfg);
        let d = distances_of_cloud(&pred, &gt, id, &cfg);
        (fscore(&d, 5000), fscore(&d, 10000), chamfer_m2(&d))
    };

    // Single thread.
    let pool1 = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let reps: usize = std::env::var("HORTBENCH_BENCH_REPS").ok().and_then(|s| s.parse().ok()).unwrap_or(60);
    let mut times = Vec::with_capacity(reps);
    let mut check = 0.0;
    pool1.install(|| {
        for i in 0..reps {
            let t = Instant::now();
            let (f5, _, _) = one(&format!("{i:08}"));
            times.push(t.elapsed().as_secs_f64() * 1e3);
            check += f5;
        }
    });
    times.sort_by(f64::total_cmp);
    println!(
        "full object metric, 1 thread: min {:.2} ms, median {:.2} ms per sample ({} runs; mean FS@5 {:.4})",
        times[0],
        times[times.len() / 2],
        reps,
        check / reps as f64
    );

    // 5,000 samples on 2 threads.
    let n: usize = std::env::var("HORTBENCH_BENCH_SAMPLES").ok().and_then(|s| s.parse().ok()).unwrap_or(5000);
    let pool2 = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let t = Instant::now();
    let sum: f64 = pool2.install(|| (0..n).into_par_iter().map(|i| one(&format!("{i:08}")).0).sum());
    let wall = t.elapsed().as_secs_f64();
    println!("{n} samples, 2 threads: {wall:.1} s wall ({:.2} ms per sample; mean FS@5 {:.4})", wall * 1e3 / n as f64, sum / n as f64);

    // Reading the mesh from OBJ, once.
    let dir = std::env::temp_dir().join(format!("hortbench-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("torus.obj");
    hortbench::formats::obj::write_mesh(&path, &mesh).unwrap();
    let t = Instant::now();
    let back = hortbench::formats::read_mesh(&path).unwrap();
    println!("reading the {}-face OBJ: {:.1} ms", back.faces.len(), t.elapsed().as_secs_f64() * 1e3);
    std::fs::remove_dir_all(&dir).ok();
}
