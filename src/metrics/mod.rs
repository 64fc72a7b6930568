//! Metrics, in two stages (as the BOP toolkit does): the expensive stage
//! ([`distances`]) runs the nearest-neighbour queries once per sample and
//! keeps a summary; the cheap stage ([`scores`]) turns summaries into scores
//! at any threshold, so `hortbench rescore` never runs a nearest-neighbour query again.
//!
//! Each metric has one identifier ([`Metric`]) that fixes its definition:
//! direction, squared or not, reduction, unit and threshold. Report column
//! names and labels come from it and from nowhere else.

pub mod contact;
pub mod distances;
pub mod hand;
pub mod scores;

use crate::{Error, Result};

/// A metric identifier. See [`Metric::definition`] for the exact formula.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Metric {
    /// F-score at a distance threshold (micrometres, a multiple of the
    /// histogram bin [`distances::BIN_UM`]).
    FScore {
        /// Threshold τ in µm.
        threshold_um: u32,
    },
    /// Chamfer distance in cm² (= m² × 1e4): the unit the paper's tables use.
    ChamferCm2,
    /// Chamfer distance in units of 1e-3 m² (= m² × 1000): what the official
    /// `_evaluate_pc` emits.
    ChamferX1000M2,
    /// Object-centre error in mm.
    CenterErrorMm,
    /// Contact ratio Cr: the percentage of samples in contact ([`contact`]).
    ContactRatioPct,
    /// Penetration depth Pd in cm, non-contact samples counted as 0.
    PenetrationDepthCm,
    /// Hand–object intersection volume in cm³, non-contact samples counted as 0.
    IntersectionVolumeCm3,
    /// Contact ratio Cr as a fraction in [0, 1] (0.98 = 98 %): how the HORT
    /// paper prints it. Only reported cells use it; `report` shows it in
    /// the `%` column of [`Metric::ContactRatioPct`] (× 100, exact).
    ContactRatioFraction,
    /// Hand joint error E_h in mm: mean over the 21 joints of the distance
    /// between the hand given to the predictor and the GT hand, absolute
    /// camera frame ([`hand::joint_error_mm`]; the noisy-hand sweep).
    EhMm,
    /// Frames per second of the model: 1 / wall time of one forward.
    FpsModel,
    /// Frames per second of the model followed by the alpha-shape meshing
    /// of its output cloud.
    FpsMesh,
    /// Compute of one forward in 10⁹ multiply-adds, each counted as one
    /// FLOP (the fvcore / thop convention; the HORT paper's "GFLOPs").
    Gflops1PerMac,
    /// Compute of one forward in 10⁹ FLOPs, one multiply-add = 2 FLOPs
    /// (torch.utils.flop_counter; `hortbench model info`).
    Gflops2PerMac,
    /// Trainable parameters (a count).
    Parameters,
    /// Points the method outputs (a count; no better or worse).
    OutputPoints,
    /// Vertices of the mesh the method outputs (a count; no better or worse).
    MeshVertices,
}

impl Metric {
    /// F@5 mm.
    pub const FS5: Metric = Metric::FScore { threshold_um: 5000 };
    /// F@10 mm.
    pub const FS10: Metric = Metric::FScore { threshold_um: 10000 };

    /// The metrics of a run with these F-score thresholds (µm), in report order.
    pub fn standard(thresholds_um: &[u32]) -> Vec<Metric> {
        let mut v: Vec<Metric> = thresholds_um.iter().map(|&t| Metric::FScore { threshold_um: t }).collect();
        v.extend([Metric::ChamferCm2, Metric::ChamferX1000M2, Metric::CenterErrorMm]);
        v
    }

    /// The runtime metrics of `hortbench bench`, in report order.
    pub const RUNTIME: [Metric; 7] = [
        Metric::OutputPoints,
        Metric::MeshVertices,
        Metric::Gflops1PerMac,
        Metric::Gflops2PerMac,
        Metric::Parameters,
        Metric::FpsModel,
        Metric::FpsMesh,
    ];

    /// Every metric id without a parameter (all but the F-scores), in report order.
    pub const FIXED: [Metric; 15] = [
        Metric::ChamferCm2,
        Metric::ChamferX1000M2,
        Metric::CenterErrorMm,
        Metric::ContactRatioPct,
        Metric::PenetrationDepthCm,
        Metric::IntersectionVolumeCm3,
        Metric::ContactRatioFraction,
        Metric::EhMm,
        Metric::FpsModel,
        Metric::FpsMesh,
        Metric::Gflops1PerMac,
        Metric::Gflops2PerMac,
        Metric::Parameters,
        Metric::OutputPoints,
        Metric::MeshVertices,
    ];

    /// The contact metrics, in report order.
    pub const CONTACT: [Metric; 3] = [Metric::ContactRatioPct, Metric::PenetrationDepthCm, Metric::IntersectionVolumeCm3];

    /// Whether the metric comes from the contact stage.
    pub fn is_contact(&self) -> bool {
        Metric::CONTACT.contains(self)
    }

    /// The column name in `per_sample.csv` and `summary.json`.
    pub fn id(&self) -> String {
        match self {
            Metric::FScore { threshold_um } => format!("fscore_{}mm", mm(*threshold_um)),
            Metric::ChamferCm2 => "chamfer_cm2".into(),
            Metric::ChamferX1000M2 => "chamfer_x1e3_m2".into(),
            Metric::CenterErrorMm => "center_error_mm".into(),
            Metric::ContactRatioPct => "contact_ratio_pct".into(),
            Metric::PenetrationDepthCm => "penetration_depth_cm".into(),
            Metric::IntersectionVolumeCm3 => "intersection_volume_cm3".into(),
            Metric::ContactRatioFraction => "contact_ratio_frac".into(),
            Metric::EhMm => "e_h_mm".into(),
            Metric::FpsModel => "fps_model".into(),
            Metric::FpsMesh => "fps_mesh".into(),
            Metric::Gflops1PerMac => "gflops_1_per_mac".into(),
            Metric::Gflops2PerMac => "gflops_2_per_mac".into(),
            Metric::Parameters => "parameters".into(),
            Metric::OutputPoints => "output_points".into(),
            Metric::MeshVertices => "mesh_vertices".into(),
        }
    }

    /// The table header, with unit and direction.
    pub fn label(&self) -> String {
        let arrow = match (self.is_ranked(), self.higher_is_better()) {
            (false, _) => "",
            (true, true) => " ↑",
            (true, false) => " ↓",
        };
        match self {
            Metric::FScore { threshold_um } => format!("FS@{}mm{arrow}", mm(*threshold_um)),
            Metric::ChamferCm2 => format!("CD [cm²]{arrow}"),
            Metric::ChamferX1000M2 => format!("CD [10⁻³ m²]{arrow}"),
            Metric::CenterErrorMm => format!("E_c [mm]{arrow}"),
            Metric::ContactRatioPct => format!("Cr [%]{arrow}"),
            Metric::PenetrationDepthCm => format!("Pd [cm]{arrow}"),
            Metric::IntersectionVolumeCm3 => format!("IV [cm³]{arrow}"),
            Metric::ContactRatioFraction => format!("Cr [fraction]{arrow}"),
            Metric::EhMm => format!("E_h [mm]{arrow}"),
            Metric::FpsModel => format!("fps [1/s]{arrow}"),
            Metric::FpsMesh => format!("fps mesh [1/s]{arrow}"),
            Metric::Gflops1PerMac => format!("GFLOPs [10⁹, 1 per MAC]{arrow}"),
            Metric::Gflops2PerMac => format!("GFLOPs [10⁹, 2 per MAC]{arrow}"),
            Metric::Parameters => format!("Params{arrow}"),
            Metric::OutputPoints => "#points".into(),
            Metric::MeshVertices => "#verts".into(),
        }
    }

    /// The same label for LaTeX.
    pub fn latex_label(&self) -> String {
        let arrow = match (self.is_ranked(), self.higher_is_better()) {
            (false, _) => "",
            (true, true) => " $\\uparrow$",
            (true, false) => " $\\downarrow$",
        };
        match self {
            Metric::FScore { threshold_um } => format!("FS@{}mm{arrow}", mm(*threshold_um)),
            Metric::ChamferCm2 => format!("CD [cm$^2$]{arrow}"),
            Metric::ChamferX1000M2 => format!("CD [$10^{{-3}}$ m$^2$]{arrow}"),
            Metric::CenterErrorMm => format!("$E_c$ [mm]{arrow}"),
            Metric::ContactRatioPct => format!("Cr [\\%]{arrow}"),
            Metric::PenetrationDepthCm => format!("Pd [cm]{arrow}"),
            Metric::IntersectionVolumeCm3 => format!("IV [cm$^3$]{arrow}"),
            Metric::ContactRatioFraction => format!("Cr [fraction]{arrow}"),
            Metric::EhMm => format!("$E_h$ [mm]{arrow}"),
            Metric::FpsModel => format!("fps [1/s]{arrow}"),
            Metric::FpsMesh => format!("fps mesh [1/s]{arrow}"),
            Metric::Gflops1PerMac => format!("GFLOPs [$10^9$, 1 per MAC]{arrow}"),
            Metric::Gflops2PerMac => format!("GFLOPs [$10^9$, 2 per MAC]{arrow}"),
            Metric::Parameters => format!("Params{arrow}"),
            Metric::OutputPoints => "\\#points".into(),
            Metric::MeshVertices => "\\#verts".into(),
        }
    }

    /// Whether larger values are better (meaningful for ranked metrics only,
    /// see [`Metric::is_ranked`]).
    pub fn higher_is_better(&self) -> bool {
        matches!(self, Metric::FScore { .. } | Metric::ContactRatioPct | Metric::ContactRatioFraction | Metric::FpsModel | Metric::FpsMesh)
    }

    /// Whether a value is better or worse than another at all: false for the
    /// counts that describe an output (#points, #verts), which tables show
    /// without an arrow and never in bold, and `compare` checks for change.
    pub fn is_ranked(&self) -> bool {
        !matches!(self, Metric::OutputPoints | Metric::MeshVertices)
    }

    /// The unit of the values.
    pub fn unit(&self) -> &'static str {
        match self {
            Metric::FScore { .. } => "1",
            Metric::ChamferCm2 => "cm^2",
            Metric::ChamferX1000M2 => "1e-3 m^2",
            Metric::CenterErrorMm => "mm",
            Metric::ContactRatioPct => "%",
            Metric::PenetrationDepthCm => "cm",
            Metric::IntersectionVolumeCm3 => "cm^3",
            Metric::ContactRatioFraction => "1",
            Metric::EhMm => "mm",
            Metric::FpsModel | Metric::FpsMesh => "1/s",
            Metric::Gflops1PerMac => "1e9 MAC",
            Metric::Gflops2PerMac => "1e9 FLOP",
            Metric::Parameters | Metric::OutputPoints | Metric::MeshVertices => "1",
        }
    }

    /// The exact definition, written into `summary.json` and the README.
    pub fn definition(&self) -> String {
        match self {
            Metric::FScore { threshold_um } => format!(
                "2PR/(P+R+1e-6); P = #{{pred points with d(pred->gt) < {t} m}}/N_pred, R = #{{gt points with d(gt->pred) < {t} m}}/N_gt; \
                 d = Euclidean nearest-neighbour distance, strict <",
                t = *threshold_um as f64 / 1e6
            ),
            Metric::ChamferCm2 => "(mean_i d(pred_i->gt)^2 + mean_j d(gt_j->pred)^2) in m^2, x 1e4 (cm^2)".into(),
            Metric::ChamferX1000M2 => "(mean_i d(pred_i->gt)^2 + mean_j d(gt_j->pred)^2) in m^2, x 1e3 (official _evaluate_pc scale)".into(),
            Metric::CenterErrorMm => "|R objtrans + palm_gt - obj_transform[:3,3]| x 1000 (mm); only for predictions with objtrans".into(),
            Metric::ContactRatioPct => "100 x mean over samples of contact; contact = S_min <= 0, S_min = min over hand vertices (+1e-10 m) of the signed distance \
                 (negative inside, |winding number| > 1/2) to the object mesh (route points: an object point inside the hand or within the tolerance of its surface) (gSDF eval_contact)"
                .into(),
            Metric::PenetrationDepthCm => "mean over samples of |S_min| x 100 (cm) in contact, 0 otherwise (route points: depth of the deepest object point inside the hand) (gSDF eval_contact)".into(),
            Metric::IntersectionVolumeCm3 => "mean over samples of (number of points of the 5 mm grid over the overlap of the hand and object vertex boxes, padded by 5 mm, \
                 inside both meshes) x 0.125 cm^3 in contact, 0 otherwise; mesh routes only (gSDF eval_contact)"
                .into(),
            Metric::ContactRatioFraction => "contact_ratio_pct / 100: the share of samples in contact as a fraction in [0, 1] (how the HORT paper prints Cr)".into(),
            Metric::EhMm => "mean over the 21 joints of |j_given - j_gt| x 1000 (mm), j_given = the joints of the hand the predictor receives, \
                 j_gt = the GT joints, absolute camera frame, no alignment; mean over samples"
                .into(),
            Metric::FpsModel => "1 / wall time (s) of one model forward (batch 1, input already prepared), per timed repetition; mean over repetitions".into(),
            Metric::FpsMesh => "1 / wall time (s) of one model forward followed by the alpha-shape meshing of its dense output cloud, \
                 per timed repetition; mean over repetitions"
                .into(),
            Metric::Gflops1PerMac => "multiply-adds of one forward (batch 1) / 1e9, one multiply-add counted as one FLOP (fvcore/thop); \
                 linears, convolutions, attention products; norms, softmax, activations not counted"
                .into(),
            Metric::Gflops2PerMac => "2 x multiply-adds of one forward (batch 1) / 1e9, one multiply-add counted as two FLOPs (torch.utils.flop_counter); \
                 linears, convolutions, attention products; norms, softmax, activations not counted"
                .into(),
            Metric::Parameters => "number of trainable parameters (state-dict tensors without buffers)".into(),
            Metric::OutputPoints => "number of points of the output cloud".into(),
            Metric::MeshVertices => "number of vertices of the output mesh".into(),
        }
    }

    /// Parses a metric id (`fscore_5mm`, `chamfer_cm2`, …).
    pub fn parse(id: &str) -> Result<Metric> {
        if let Some(m) = Metric::FIXED.iter().find(|m| m.id() == id) {
            return Ok(*m);
        }
        if let Some(t) = id.strip_prefix("fscore_").and_then(|s| s.strip_suffix("mm")) {
            return Ok(Metric::FScore { threshold_um: parse_threshold_mm(t)? });
        }
        Err(Error::Config(format!("unknown metric id `{id}`")))
    }
}

/// A threshold in µm written in mm with no trailing zeros (5000 → "5", 2500 → "2.5").
fn mm(um: u32) -> String {
    let s = format!("{:.3}", um as f64 / 1000.0);
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Parses a threshold given in mm ("5", "2.5") into µm; it must be a positive
/// multiple of the histogram bin and inside the histogram range.
pub fn parse_threshold_mm(s: &str) -> Result<u32> {
    let v: f64 = s.trim().parse().map_err(|_| Error::Config(format!("threshold `{s}` is not a number (mm)")))?;
    let um = (v * 1000.0).round();
    if um.is_nan() || um <= 0.0 || (um - v * 1000.0).abs() > 1e-6 || !(um as u32).is_multiple_of(distances::BIN_UM) || um as u32 > distances::MAX_UM {
        return Err(Error::Config(format!(
            "threshold {s} mm: must be a positive multiple of {} mm up to {} mm (the resolution of the kept distance histograms)",
            distances::BIN_UM as f64 / 1000.0,
            distances::MAX_UM / 1000
        )));
    }
    Ok(um as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_and_labels_carry_units() {
        for m in Metric::standard(&[2500, 5000, 10000]).into_iter().chain(Metric::CONTACT).chain(Metric::FIXED) {
            assert_eq!(Metric::parse(&m.id()).unwrap(), m);
        }
        let ids: std::collections::BTreeSet<String> = Metric::FIXED.iter().map(|m| m.id()).collect();
        assert_eq!(ids.len(), Metric::FIXED.len(), "ids are unique");
        assert_eq!(Metric::EhMm.label(), "E_h [mm] ↓");
        assert_eq!((Metric::EhMm.id(), Metric::EhMm.unit()), ("e_h_mm".to_string(), "mm"));
        assert_eq!(Metric::FpsModel.label(), "fps [1/s] ↑");
        assert_eq!(Metric::FpsMesh.label(), "fps mesh [1/s] ↑");
        // Both GFLOPs conventions, each named in its label and unit.
        assert_eq!((Metric::Gflops1PerMac.label(), Metric::Gflops1PerMac.unit()), ("GFLOPs [10⁹, 1 per MAC] ↓".to_string(), "1e9 MAC"));
        assert_eq!((Metric::Gflops2PerMac.label(), Metric::Gflops2PerMac.unit()), ("GFLOPs [10⁹, 2 per MAC] ↓".to_string(), "1e9 FLOP"));
        assert!(Metric::Gflops1PerMac.definition().contains("one multiply-add counted as one FLOP"));
        assert!(Metric::Gflops2PerMac.definition().contains("one multiply-add counted as two FLOPs"));
        assert_eq!(Metric::ContactRatioFraction.label(), "Cr [fraction] ↑");
        // Counts have no direction: no arrow.
        assert_eq!((Metric::OutputPoints.label(), Metric::MeshVertices.latex_label()), ("#points".to_string(), "\\#verts".to_string()));
        assert!(!Metric::OutputPoints.is_ranked() && Metric::Parameters.is_ranked() && !Metric::Parameters.higher_is_better());
        assert_eq!(Metric::ContactRatioPct.label(), "Cr [%] ↑");
        assert_eq!(Metric::IntersectionVolumeCm3.latex_label(), "IV [cm$^3$] $\\downarrow$");
        assert_eq!(Metric::FS5.id(), "fscore_5mm");
        assert_eq!(Metric::FScore { threshold_um: 2500 }.label(), "FS@2.5mm ↑");
        assert_eq!(Metric::ChamferCm2.label(), "CD [cm²] ↓");
        assert!(parse_threshold_mm("0.01").is_err());
        assert!(parse_threshold_mm("-5").is_err());
        assert!(parse_threshold_mm("500").is_err());
        assert_eq!(parse_threshold_mm("2.5").unwrap(), 2500);
    }
}
