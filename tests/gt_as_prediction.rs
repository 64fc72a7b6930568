//! GT-as-prediction (the BOP toolkit's sanity check): the `gt` predictor must
//! score F@5 = 1 and a Chamfer distance within the bound the sampling
//! density allows, on every synthetic object shape.

mod common;

use hortbench::cli::run::execute;
use hortbench::datasets::synth;
use hortbench::eval::Status;
use hortbench::formats::read_mesh;

/// Expected Chamfer distance (m²) between two independent uniform samplings
/// of a surface of area A: nearest-neighbour distances to a planar Poisson
/// process of density ρ have E[d²] = 1/(πρ), so
/// E[CD] = A/π · (1/N_gt + 1/N_pred_unique). The test allows 1.5× that (the
/// surfaces are curved and have edges, and each sample is one draw), and
/// the independent-draw bound uses the distinct points the resampling keeps
/// (16,384 · (1 − e^(−30000/16384)) ≈ 13,774).
fn chamfer_bound_m2(area: f64) -> f64 {
    let n_unique = 16_384.0 * (1.0 - (-30_000.0f64 / 16_384.0).exp());
    1.5 * area / std::f64::consts::PI * (1.0 / 30_000.0 + 1.0 / n_unique)
}

#[test]
fn gt_scores_perfect_f_and_bounded_chamfer_on_every_shape() {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::synth_root(tmp.path(), synth::SHAPES.len());
    let out = tmp.path().join("out");
    let args = common::run_args(&["--root", root.to_str().unwrap(), "--out", out.to_str().unwrap(), "--predictor", "gt"]);
    let outcome = execute(&args).unwrap();
    let report = &outcome.reports[0];
    assert_eq!(report.results.len(), synth::SHAPES.len());
    for (i, r) in report.results.iter().enumerate() {
        assert_eq!(r.status, Status::Ok, "{}: {}", r.id, r.reason);
        let d = r.distances.as_ref().unwrap();
        let f5 = hortbench::metrics::scores::fscore(d, 5000);
        assert!(f5 >= 1.0 - 1e-6, "{} ({}): F@5 = {f5}", r.id, synth::SHAPES[i]);
        let area = read_mesh(&root.join("data/mesh_obj").join(format!("{}.obj", r.id))).unwrap().surface_area();
        let cd = hortbench::metrics::scores::chamfer_m2(d);
        let bound = chamfer_bound_m2(area);
        assert!(cd < bound, "{} ({}): CD {cd:.3e} m² ≥ bound {bound:.3e} m² (area {area:.4} m²)", r.id, synth::SHAPES[i]);
        // The gt predictor goes through the official placement with the exact object origin.
        assert!(r.center_error_mm.unwrap() < 1e-9);
    }
}
