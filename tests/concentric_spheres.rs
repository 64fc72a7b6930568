//! Analytic check of the Chamfer distance: points on concentric spheres of
//! radii r and r + δ are δ apart in both directions, so CD = 2δ² up to the
//! sampling term A/(πN) per direction (see gt_as_prediction.rs).

use hortbench::geometry::nearest::CloudIndex;
use hortbench::metrics::distances::compute;
use hortbench::metrics::scores::{chamfer_m2, fscore};
use hortbench::rng::Rng;

fn sphere_points(rng: &mut Rng, n: usize, r: f64, c: [f64; 3]) -> Vec<[f32; 3]> {
    (0..n)
        .map(|_| {
            let v = [rng.normal(), rng.normal(), rng.normal()];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [(c[0] + r * v[0] / l) as f32, (c[1] + r * v[1] / l) as f32, (c[2] + r * v[2] / l) as f32]
        })
        .collect()
}

#[test]
fn concentric_spheres_give_two_delta_squared() {
    let c = [0.02, -0.01, 0.6];
    let r = 0.05;
    for delta in [0.002, 0.005, 0.01] {
        let mut rng = Rng::new(42);
        let gt = CloudIndex::build(sphere_points(&mut rng, 30_000, r, c));
        let pred = sphere_points(&mut rng, 30_000, r + delta, c);
        let weights = vec![1u32; pred.len()];
        let d = compute(&gt, pred, &weights);
        let cd = chamfer_m2(&d);
        let want = 2.0 * delta * delta;
        // Sampling term per direction ≤ A/(πN) with A the larger sphere's area.
        let area = 4.0 * std::f64::consts::PI * (r + delta) * (r + delta);
        let slack = 2.0 * area / (std::f64::consts::PI * 30_000.0);
        assert!(cd >= want * (1.0 - 1e-4) && cd <= want + slack, "δ = {delta}: CD {cd:.4e}, want {want:.4e} (+ ≤ {slack:.2e})");
        // Every distance is ≥ δ, so F at a threshold below δ is 0.
        let below = ((delta * 1e6) as u32 / 50) * 50 - 50;
        assert_eq!(fscore(&d, below), 0.0, "δ = {delta}");
    }
}
