//! Benchmark of the contact metrics (`cargo bench --bench contact`), on one
//! thread.
//!
//! One sample of the mesh route is what `metrics::contact` does per
//! hand–object pair: prepare the hand (778 vertices, 1,532 faces: the synth
//! benchmark's hand, closed at its boundary loops), prepare the object (a
//! 20,160-face torus: weld, topology, orientation, ray-crossing bins, BVH,
//! pseudo-normals), the signed distance of every hand vertex, and the 5 mm
//! grid volume. The torus is pushed 5 mm into the palm, so the sample is in
//! contact and the grid is evaluated. Also timed: parry3d's `TriMesh` with
//! `ORIENTED` on the same object (f32; build plus 778 `project_point`) for
//! comparison, the alpha-shape mesher on a 16,384-point cloud (a HORT-sized
//! prediction: torus samples with 3 mm noise), and both point-cloud routes.
//!
//! Prints min and median over repetitions (`HORTBENCH_BENCH_REPS`, default
//! 60; the whole sample 3 times as many, the mesher 1/5 as many), after 3
//! untimed warm-up runs. Figures vary with machine load: compare runs taken
//! in the same session.

// The binary's allocator, so the figures are those of `hortbench run`.
#[global_allocator]
static ALLOCATOR: hortbench::Allocator = hortbench::Allocator;

use hortbench::datasets::synth::hand_template;
use hortbench::geometry::alpha_shape::{DEFAULT_ALPHA_M, alpha_mesh};
use hortbench::geometry::containment::Solid;
use hortbench::geometry::sampler::sample_surface;
use hortbench::geometry::shapes::torus;
use hortbench::geometry::vecmath::{IDENTITY3, Vec3, rigid};
use hortbench::metrics::contact::{ContactOptions, ContactRoute, PreparedHand, mesh_contact, score_cloud};
use hortbench::rng::Rng;
use parry3d::math::Vector;
use parry3d::query::PointQuery;
use parry3d::shape::{TriMesh as ParryMesh, TriMeshFlags};
use std::time::Instant;

fn time<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, f64, T) {
    // Untimed warm-up (caches, the allocator's thresholds).
    for _ in 0..3 {
        std::hint::black_box(f());
    }
    let mut times = Vec::with_capacity(reps);
    let mut last = None;
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        let r = f();
        times.push(t.elapsed().as_secs_f64() * 1e3);
        last = Some(r);
    }
    times.sort_by(f64::total_cmp);
    (times[0], times[times.len() / 2], last.expect("at least one repetition"))
}

fn main() {
    let reps: usize = std::env::var("HORTBENCH_BENCH_REPS").ok().and_then(|s| s.parse().ok()).unwrap_or(60);
    let (hand_mesh, _) = hand_template();
    // The torus lies in the palm plane, its tube 5 mm into the palm's front (z = 14 mm).
    let object = torus(0.04, 0.012, 140, 72).transformed(&rigid(&IDENTITY3, [0.0, 0.02, 0.014 + 0.012 - 0.005]));
    println!(
        "hand: {} vertices, {} faces; object: {} vertices, {} faces",
        hand_mesh.vertices.len(),
        hand_mesh.faces.len(),
        object.vertices.len(),
        object.faces.len()
    );
    let one_sample = || {
        let hand = PreparedHand::new(&hand_mesh).expect("valid hand");
        let obj = Solid::new(&object, false).expect("valid object");
        mesh_contact(&hand.vertices, &hand.solid, &obj).expect("decidable")
    };
    // On the main thread, then on a rayon worker as `evaluate` runs it (the
    // allocator gives worker threads their own arena, which returns freed
    // memory to the system more eagerly: more page faults per sample).
    let (min, med, r) = time(3 * reps, one_sample);
    println!(
        "mesh route, one sample (prepare hand + object, 778 signed distances, 5 mm grid {:?}), main thread: min {min:.2} ms, median {med:.2} ms \
         [contact {}, Pd {:.3} cm, volume {} cm³, tests hand {} / object {}]",
        r.grid_dims.unwrap_or_default(),
        r.in_contact,
        r.penetration_depth_cm,
        r.intersection_volume_cm3,
        r.hand_test.as_str(),
        r.object_test.as_str()
    );
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a thread pool");
    pool.install(|| {
        let (min, med, _) = time(3 * reps, one_sample);
        println!("  the same on a 1-thread rayon worker: min {min:.2} ms, median {med:.2} ms");
        let (min, med, _) = time(reps, || PreparedHand::new(&hand_mesh).expect("valid hand"));
        println!("  prepare the hand: min {min:.3} ms, median {med:.3} ms");
        let (min, med, obj) = time(reps, || Solid::new(&object, false).expect("valid object"));
        println!("  prepare the 20K-face object: min {min:.3} ms, median {med:.3} ms");
        let hand = PreparedHand::new(&hand_mesh).expect("valid hand");
        let (min, med, _) = time(reps, || mesh_contact(&hand.vertices, &hand.solid, &obj).expect("decidable"));
        println!("  signed distances + grid: min {min:.3} ms, median {med:.3} ms");

        // parry3d, for comparison: build with ORIENTED, 778 projections (f32).
        let pv: Vec<Vector> = object.vertices.iter().map(|p| Vector::new(p[0] as f32, p[1] as f32, p[2] as f32)).collect();
        let (min, med, pm) = time(reps.min(20), || ParryMesh::with_flags(pv.clone(), object.faces.clone(), TriMeshFlags::ORIENTED).expect("non-empty"));
        println!("parry3d 0.31 TriMesh::with_flags(ORIENTED), same object: build min {min:.2} ms, median {med:.2} ms");
        let hq: Vec<Vector> = hand_mesh.vertices.iter().map(|p| Vector::new(p[0] as f32, p[1] as f32, p[2] as f32)).collect();
        let (min, med, inside) = time(reps, || hq.iter().filter(|&&q| pm.project_local_point(q, true).is_inside).count());
        println!("  778 project_local_point: min {min:.3} ms, median {med:.3} ms ({inside} hand vertices inside)");

        // A HORT-sized prediction: 16,384 torus samples with 3 mm noise.
        let mut rng = Rng::new(7);
        let cloud: Vec<[f32; 3]> = sample_surface(&object, 16_384, &mut rng)
            .into_iter()
            .map(|p| [p[0] + 0.003 * rng.normal() as f32, p[1] + 0.003 * rng.normal() as f32, p[2] + 0.003 * rng.normal() as f32])
            .collect();
        let pts: Vec<Vec3> = cloud.iter().map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]).collect();
        let mreps = (reps / 5).max(3);
        let (min, med, shape) = time(mreps, || alpha_mesh(&pts, DEFAULT_ALPHA_M));
        println!(
            "alpha-shape mesher, 16,384 points, alpha {} mm: min {min:.1} ms, median {med:.1} ms ({} faces, {} kept + {} enclosed tetrahedra)",
            DEFAULT_ALPHA_M * 1000.0,
            shape.mesh.faces.len(),
            shape.kept_tetrahedra,
            shape.filled_tetrahedra
        );
        for route in [ContactRoute::AlphaMesh, ContactRoute::Points] {
            let opts = ContactOptions { route, ..ContactOptions::default() };
            let (min, med, r) = time(mreps, || score_cloud(&cloud, &hand, &opts));
            println!(
                "route {} per sample (hand prepared): min {min:.1} ms, median {med:.1} ms [contact {:?}, Pd {:.3} cm, volume {:?} cm³]",
                route.as_str(),
                r.in_contact,
                r.penetration_depth_cm.unwrap_or(f64::NAN),
                r.intersection_volume_cm3
            );
        }
    });
}
