//! The official HORT per-sample prediction file `<id>.json`
//! (written by `export_point_cloud_results` in zerchen/hort_train).
//!
//! Keys read: `pointclouds_up` (N×3, metres, relative to the object origin in
//! the prediction frame), `objtrans` (3, palm → object origin, prediction
//! frame), `cam_extr` (3×3 rotation R, prediction → camera frame) and
//! `cam_intr` (3×3, checked when present). `pointclouds` and `handpalm` are
//! ignored, as the official scorer ignores them.

use crate::geometry::vecmath::{Mat3, Vec3};
use super::jsonv::{array, kind, matrix, points};
use serde_json::Value;

/// A parsed official prediction.
#[derive(Clone, Debug, PartialEq)]
pub struct HortPrediction {
    /// Dense predicted points relative to the object origin (metres).
    pub pointclouds_up: Vec<Vec3>,
    /// Offset from the hand palm to the object origin (metres, prediction frame).
    pub objtrans: Vec3,
    /// Rotation from the prediction frame to the camera frame.
    pub cam_extr: Mat3,
    /// Intrinsics of the 224×224 crop, when present.
    pub cam_intr: Option<Mat3>,
}

/// Parses the JSON text of one prediction. Errors name the field (and the
/// point index for `pointclouds_up`).
pub fn parse(text: &[u8]) -> Result<HortPrediction, String> {
    let root: Value = serde_json::from_slice(text).map_err(|e| {
        // Python's json module writes NaN and ±Infinity as bare tokens, which
        // are not JSON; name them instead of a bare syntax error.
        let s = String::from_utf8_lossy(text);
        if s.contains("NaN") || s.contains("Infinity") {
            format!("non-finite coordinates (NaN/Infinity tokens) in the JSON: {e}")
        } else {
            format!("invalid JSON: {e}")
        }
    })?;
    let obj = root.as_object().ok_or_else(|| format!("expected a JSON object, found {}", kind(&root)))?;
    let get = |k: &str| obj.get(k).ok_or_else(|| format!("missing field `{k}`"));
    // Non-finite coordinates are reported later with their point index.
    let points = points(get("pointclouds_up")?, "pointclouds_up", false)?;
    let objtrans = array::<3>(get("objtrans")?, "objtrans", true)?;
    let cam_extr = matrix::<3, 3>(get("cam_extr")?, "cam_extr")?;
    let cam_intr = match obj.get("cam_intr") {
        Some(v) => Some(matrix::<3, 3>(v, "cam_intr")?),
        None => None,
    };
    // cam_extr must be a rotation: the placement would silently scale otherwise.
    let mut worst = 0.0f64;
    for i in 0..3 {
        for j in 0..3 {
            let d: f64 = (0..3).map(|k| cam_extr[k][i] * cam_extr[k][j]).sum();
            worst = worst.max((d - if i == j { 1.0 } else { 0.0 }).abs());
        }
    }
    if worst.is_nan() || worst >= 1e-4 {
        return Err(format!("field `cam_extr`: not a rotation (‖RᵀR − I‖max = {worst:.3e})"));
    }
    Ok(HortPrediction { pointclouds_up: points, objtrans, cam_extr, cam_intr })
}

/// The JSON text of a prediction in the official schema (for fixtures and tests).
pub fn to_json(p: &HortPrediction) -> String {
    let intr = p.cam_intr.unwrap_or([[0.0; 3]; 3]);
    serde_json::json!({
        "cam_extr": p.cam_extr,
        "cam_intr": intr,
        "pointclouds_up": p.pointclouds_up,
        "objtrans": p.objtrans,
        "handpalm": [0.0, 0.0, 0.0],
    })
    .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::vecmath::IDENTITY3;

    fn sample() -> HortPrediction {
        HortPrediction {
            pointclouds_up: vec![[0.01, 0.02, 0.03], [-0.01, 0.0, 0.02]],
            objtrans: [0.1, -0.2, 0.05],
            cam_extr: IDENTITY3,
            cam_intr: Some([[420.0, 0.0, 112.0], [0.0, 420.0, 112.0], [0.0, 0.0, 1.0]]),
        }
    }

    #[test]
    fn round_trip() {
        let p = sample();
        assert_eq!(parse(to_json(&p).as_bytes()).unwrap(), p);
    }

    #[test]
    fn errors_name_the_field() {
        let text = to_json(&sample()).replace("[-0.01,0.0,0.02]", "[-0.01,0.0]");
        assert_eq!(parse(text.as_bytes()).unwrap_err(), "field `pointclouds_up[1]`: expected 3 numbers, found 2");
        let text = to_json(&sample()).replace("\"objtrans\"", "\"objtransX\"");
        assert_eq!(parse(text.as_bytes()).unwrap_err(), "missing field `objtrans`");
        let text = to_json(&sample()).replace("[[1.0,0.0,0.0],[0.0,1.0,0.0],[0.0,0.0,1.0]]", "[[2.0,0.0,0.0],[0.0,1.0,0.0],[0.0,0.0,1.0]]");
        assert!(parse(text.as_bytes()).unwrap_err().starts_with("field `cam_extr`: not a rotation"));
        assert!(parse(b"[1,2]").unwrap_err().contains("expected a JSON object"));
    }
}
