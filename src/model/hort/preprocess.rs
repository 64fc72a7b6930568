//! Pre- and post-processing around the network, as the official test-time
//! pipeline does it (model.md §3–4, protocol.md §8):
//!
//! - the image crop: the square hand–object box (already ×1.25, see
//!   `datasets::crop`) mapped to 224×224 by an affine warp, bilinear, zero
//!   border, then ImageNet normalisation;
//! - the crop camera: for datasets with GT hands the official *virtual
//!   perspective-crop camera* (rotation R turning the optical axis through the
//!   box centre, focal × 224/box size, principal point 112) with the hand
//!   rotated into it by Rᵀ; or the demo's fixed camera (f = 4375, c = 112,
//!   R = I) for hands already expressed in it (WiLoR outputs + cam_t);
//! - left hands mirrored (image flipped, cx' = W − cx, hand x → −x), as the
//!   official code does; outputs stay mirrored unless `unmirror`;
//! - the output file in the official per-sample JSON schema.

use super::{HortInput, HortOutput};
use crate::geometry::vecmath::Mat3;
use serde_json::json;

/// ImageNet mean (RGB).
pub const MEAN: [f32; 3] = [0.485, 0.456, 0.406];
/// ImageNet standard deviation (RGB).
pub const STD: [f32; 3] = [0.229, 0.224, 0.225];
/// The demo's crop focal length, 5000/256·224.
pub const DEMO_FOCAL: f64 = 5000.0 / 256.0 * 224.0;

/// An 8-bit RGB image, row-major, interleaved.
#[derive(Clone, Debug)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `height × width × 3` bytes.
    pub data: Vec<u8>,
}

impl RgbImage {
    /// Decodes a JPEG or PNG file, told apart by their signatures (HORT's
    /// demo images are both, whatever the extension says).
    pub fn read(path: &std::path::Path) -> crate::Result<Self> {
        let bytes = crate::error::read_file(path)?;
        if crate::formats::image::is_png(&bytes) {
            let (width, height, data) = crate::formats::image::decode_png_rgb(&bytes, path)?;
            return Ok(RgbImage { width, height, data });
        }
        if !bytes.starts_with(&[0xFF, 0xD8]) {
            return Err(crate::Error::format(path, "not a JPEG or PNG image (unknown signature)"));
        }
        Self::jpeg_from_bytes(&bytes, path)
    }

    /// Decodes a JPEG file.
    pub fn read_jpeg(path: &std::path::Path) -> crate::Result<Self> {
        Self::jpeg_from_bytes(&crate::error::read_file(path)?, path)
    }

    fn jpeg_from_bytes(bytes: &[u8], path: &std::path::Path) -> crate::Result<Self> {
        // zune-jpeg decodes a cut file and fills the missing rows; a whole
        // file has its end-of-image marker after the scan data (whose 0xFF
        // bytes are stuffed, so FF D9 there can only be that marker).
        let scan = bytes.windows(2).position(|w| w == [0xFF, 0xDA]);
        if !scan.is_some_and(|i| bytes[i..].windows(2).any(|w| w == [0xFF, 0xD9])) {
            return Err(crate::Error::format(path, "JPEG: no end-of-image marker after the image data: the file is truncated"));
        }
        use zune_jpeg::zune_core::{bytestream::ZCursor, colorspace::ColorSpace, options::DecoderOptions};
        let opts = DecoderOptions::default().jpeg_set_out_colorspace(ColorSpace::RGB);
        let mut dec = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), opts);
        let data = dec.decode().map_err(|e| crate::Error::format(path, format!("JPEG: {e:?}")))?;
        let (w, h) = dec.dimensions().ok_or_else(|| crate::Error::format(path, "JPEG: no dimensions"))?;
        if data.len() != w * h * 3 {
            return Err(crate::Error::format(path, format!("JPEG: {} bytes decoded for {w}×{h} RGB", data.len())));
        }
        Ok(RgbImage { width: w, height: h, data })
    }

    /// The image mirrored left–right (`cv2.flip(img, 1)`).
    pub fn mirrored(&self) -> Self {
        let mut data = Vec::with_capacity(self.data.len());
        for y in 0..self.height {
            for x in (0..self.width).rev() {
                let i = 3 * (y * self.width + x);
                data.extend_from_slice(&self.data[i..i + 3]);
            }
        }
        RgbImage { width: self.width, height: self.height, data }
    }
}

/// The 224×224 network crop of `bbox` = [x0, y0, w, h], ImageNet-normalised,
/// channel-major. Destination pixel (x, y) reads source
/// ((x − 112)·w/224 + cx, (y − 112)·h/224 + cy), (cx, cy) the box centre,
/// bilinearly; outside the image reads 0 (black), as `cv2.warpAffine` with a
/// constant border. Divergence: cv2 quantises coordinates to 1/32 px and
/// weights to 1/1024 for 8-bit images; this uses exact f64 weights.
pub fn crop(img: &RgbImage, bbox: [f64; 4], size: usize) -> Vec<f32> {
    let [x0, y0, w, h] = bbox;
    let (cx, cy) = (x0 + w / 2.0, y0 + h / 2.0);
    let half = size as f64 / 2.0;
    let px = |x: i64, y: i64, c: usize| -> f64 {
        if x < 0 || y < 0 || x >= img.width as i64 || y >= img.height as i64 {
            0.0
        } else {
            img.data[3 * (y as usize * img.width + x as usize) + c] as f64
        }
    };
    let mut out = vec![0f32; 3 * size * size];
    for y in 0..size {
        let sy = (y as f64 - half) * h / size as f64 + cy;
        let (fy, ty) = (sy.floor(), sy - sy.floor());
        for x in 0..size {
            let sx = (x as f64 - half) * w / size as f64 + cx;
            let (fx, tx) = (sx.floor(), sx - sx.floor());
            let (ix, iy) = (fx as i64, fy as i64);
            for c in 0..3 {
                let v = (1.0 - ty) * ((1.0 - tx) * px(ix, iy, c) + tx * px(ix + 1, iy, c))
                    + ty * ((1.0 - tx) * px(ix, iy + 1, c) + tx * px(ix + 1, iy + 1, c));
                out[c * size * size + y * size + x] = ((v / 255.0) as f32 - MEAN[c]) / STD[c];
            }
        }
    }
    out
}

/// The camera the network sees: rotation `r` (crop frame → original camera
/// frame, the output's `cam_extr`) and 3×3 intrinsics of the 224 crop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CropCamera {
    /// Crop frame → camera frame.
    pub r: Mat3,
    /// Intrinsics of the crop.
    pub k: Mat3,
}

impl CropCamera {
    /// The demo's fixed camera: f = 4375, c = 112, R = I.
    pub fn demo(size: usize) -> Self {
        let c = size as f64 / 2.0;
        CropCamera { r: IDENTITY, k: [[DEMO_FOCAL, 0.0, c], [0.0, DEMO_FOCAL, c], [0.0, 0.0, 1.0]] }
    }

    /// The official virtual perspective-crop camera of a GT-hand sample:
    /// R = R_y(φ)·R_x(θ) with R·ẑ ∥ K⁻¹·[u_c, v_c, 1] ((u_c, v_c) the box
    /// centre), focal × size/box side, principal point size/2.
    pub fn virtual_crop([fx, fy, cx, cy]: [f64; 4], [x0, y0, w, h]: [f64; 4], size: usize) -> Self {
        let (uc, vc) = (x0 + w / 2.0, y0 + h / 2.0);
        let d = [(uc - cx) / fx, (vc - cy) / fy, 1.0];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let d = [d[0] / n, d[1] / n, d[2] / n];
        let theta = (-d[1]).asin();
        let phi = d[0].atan2(d[2]);
        let rx = [[1.0, 0.0, 0.0], [0.0, theta.cos(), -theta.sin()], [0.0, theta.sin(), theta.cos()]];
        let ry = [[phi.cos(), 0.0, phi.sin()], [0.0, 1.0, 0.0], [-phi.sin(), 0.0, phi.cos()]];
        let r = matmul(&ry, &rx);
        let c = size as f64 / 2.0;
        CropCamera { r, k: [[fx * size as f64 / w, 0.0, c], [0.0, fy * size as f64 / h, c], [0.0, 0.0, 1.0]] }
    }

    /// The 3×4 `cam_intr` the network takes (`[K | 0]`, f32).
    pub fn k34(&self) -> [[f32; 4]; 3] {
        let k = &self.k;
        [0, 1, 2].map(|i| [k[i][0] as f32, k[i][1] as f32, k[i][2] as f32, 0.0])
    }

    /// A camera-frame point in the crop frame (Rᵀ·p).
    pub fn to_crop(&self, p: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|i| (0..3).map(|k| self.r[k][i] * p[k]).sum())
    }
}

const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

fn matmul(a: &Mat3, b: &Mat3) -> Mat3 {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

/// The diagonal of a hand's vertex box that [`Hand::read_json`] accepts,
/// metres (a MANO hand spans about 0.2 m).
pub const HAND_SPAN_M: (f64, f64) = (0.03, 1.0);

/// A hand for the network: 778 MANO vertices and 21 joints (OpenPose
/// order), in the original camera frame (metres), or in the demo camera.
#[derive(Clone, Debug)]
pub struct Hand {
    /// Vertices.
    pub verts: Vec<[f64; 3]>,
    /// Joints.
    pub joints: Vec<[f64; 3]>,
}

impl Hand {
    /// The palm: mean of vertices 95 and 22.
    pub fn palm(&self) -> [f64; 3] {
        [0, 1, 2].map(|c| (self.verts[95][c] + self.verts[22][c]) / 2.0)
    }

    /// Reads a hand file: JSON with `verts` (778×3) and `joints` (21×3,
    /// OpenPose order), metres; WiLoR's names `pred_vertices` /
    /// `pred_keypoints_3d` are accepted too, and `cam_t` / `pred_cam_t_full`
    /// (3) is added to both.
    pub fn read_json(path: &std::path::Path) -> crate::Result<Hand> {
        let text = crate::error::read_file(path)?;
        let v: serde_json::Value = serde_json::from_slice(&text).map_err(|e| crate::Error::format(path, format!("invalid JSON: {e}")))?;
        let pick = |names: &[&'static str]| -> Option<(&'static str, &serde_json::Value)> { names.iter().find_map(|&n| v.get(n).map(|x| (n, x))) };
        let field = |names: &[&'static str], want: usize| -> crate::Result<Vec<[f64; 3]>> {
            let (n, x) = pick(names).ok_or_else(|| crate::Error::field(path, names[0], format!("missing (also looked for {})", names[1..].join(", "))))?;
            let p = crate::formats::jsonv::points(x, n, true).map_err(|m| crate::Error::field(path, n, m))?;
            if p.len() != want {
                return Err(crate::Error::field(path, n, format!("{} rows; expected {want}", p.len())));
            }
            Ok(p)
        };
        let mut verts = field(&["verts", "vertices", "pred_vertices"], 778)?;
        let mut joints = field(&["joints", "keypoints_3d", "pred_keypoints_3d"], 21)?;
        // A MANO hand spans about 0.15–0.25 m; one in mm or cm spans 100×–1000× that.
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in &verts {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let span = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
        if !(HAND_SPAN_M.0..=HAND_SPAN_M.1).contains(&span) {
            let unit = if span > 20.0 { "millimetres" } else if span > 2.0 { "centimetres" } else { "another unit" };
            return Err(crate::Error::field(
                path,
                "verts",
                format!("the hand's bounding box spans {span:.3} (diagonal), which looks like {unit}: a hand in metres spans about 0.2; give the hand in metres"),
            ));
        }
        if let Some((n, t)) = pick(&["cam_t", "pred_cam_t_full"]) {
            let t = crate::formats::jsonv::array::<3>(t, n, true).map_err(|m| crate::Error::field(path, n, m))?;
            for p in verts.iter_mut().chain(joints.iter_mut()) {
                for c in 0..3 {
                    p[c] += t[c];
                }
            }
        }
        Ok(Hand { verts, joints })
    }

    /// The hand mirrored in x (a left hand seen as a right one).
    pub fn mirrored(&self) -> Self {
        let m = |v: &Vec<[f64; 3]>| v.iter().map(|p| [-p[0], p[1], p[2]]).collect();
        Hand { verts: m(&self.verts), joints: m(&self.joints) }
    }
}

/// Everything needed to turn an output back into a prediction file.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The network input.
    pub input: HortInput,
    /// The crop camera.
    pub camera: CropCamera,
    /// Whether the sample was mirrored (a left hand).
    pub mirrored: bool,
}

/// How the hand's frame relates to the image.
#[derive(Clone, Copy, Debug)]
pub enum CameraMode {
    /// The hand is in the original camera with these intrinsics
    /// (fx, fy, cx, cy): the official virtual crop camera.
    Original([f64; 4]),
    /// The hand is already in the demo's crop camera (f = 4375, R = I).
    Demo,
}

/// Builds the network input of one sample. `left` mirrors image, box,
/// camera and hand first (the hand must then be the *left* hand in the
/// original camera; in demo mode it must already be mirrored, as WiLoR's
/// outputs on the flipped image are).
pub fn prepare(img: &RgbImage, bbox: [f64; 4], hand: &Hand, mode: CameraMode, left: bool, size: usize) -> crate::Result<Prepared> {
    if hand.verts.len() != 778 || hand.joints.len() != 21 {
        return Err(crate::Error::Config(format!("the hand has {} vertices and {} joints; HORT needs 778 and 21", hand.verts.len(), hand.joints.len())));
    }
    let w = img.width as f64;
    let (img, bbox, mode, hand) = if left {
        let [x0, y0, bw, bh] = bbox;
        let mode = match mode {
            CameraMode::Original([fx, fy, cx, cy]) => CameraMode::Original([fx, fy, w - cx, cy]),
            CameraMode::Demo => CameraMode::Demo,
        };
        let hand = match mode {
            CameraMode::Original(_) => hand.mirrored(),
            CameraMode::Demo => hand.clone(),
        };
        (img.mirrored(), [w - (x0 + bw), y0, bw, bh], mode, hand)
    } else {
        (img.clone(), bbox, mode, hand.clone())
    };
    let camera = match mode {
        CameraMode::Original(k) => CropCamera::virtual_crop(k, bbox, size),
        CameraMode::Demo => CropCamera::demo(size),
    };
    let f32s = |p: [f64; 3]| {
        let q = camera.to_crop(p);
        [q[0] as f32, q[1] as f32, q[2] as f32]
    };
    let input = HortInput {
        image: crop(&img, bbox, size),
        verts: hand.verts.iter().map(|&p| f32s(p)).collect(),
        joints: hand.joints.iter().map(|&p| f32s(p)).collect(),
        palm: f32s(hand.palm()),
        cam_intr: camera.k34(),
    };
    Ok(Prepared { input, camera, mirrored: left })
}

/// The prediction in the official per-sample JSON schema: `pointclouds_up`
/// and `pointclouds` × 0.3 (metres, object-relative, crop frame), `objtrans`,
/// `handpalm` (crop frame), `cam_extr` = R, `cam_intr` (3×3).
///
/// With `unmirror`, a mirrored (left-hand) sample is mapped back to the real
/// camera: with M = diag(−1, 1, 1), points and translation become M·p and
/// `cam_extr` M·R·M, so that `cam_extr·(p + objtrans) + palm` is the
/// un-mirrored cloud (a documented fix; the official code leaves it
/// mirrored).
pub fn prediction_json(out: &HortOutput, prep: &Prepared, scale: f32, unmirror: bool) -> serde_json::Value {
    let flip = unmirror && prep.mirrored;
    let m = |p: [f32; 3]| if flip { [-p[0], p[1], p[2]] } else { p };
    let pts = |v: &[[f32; 3]]| v.iter().map(|p| m([p[0] * scale, p[1] * scale, p[2] * scale])).collect::<Vec<_>>();
    let mut r = prep.camera.r;
    if flip {
        for (i, row) in r.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                if (i == 0) != (j == 0) {
                    *v = -*v;
                }
            }
        }
    }
    json!({
        "pointclouds_up": pts(&out.pointclouds_up),
        "pointclouds": pts(&out.pointclouds),
        "objtrans": m(out.objtrans),
        "handpalm": m(out.handpalm),
        "cam_extr": r,
        "cam_intr": prep.camera.k,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn virtual_camera_centres_the_box_and_is_a_rotation() {
        let k = [600.0, 610.0, 320.0, 240.0];
        let bbox = [400.0, 100.0, 150.0, 150.0];
        let cam = CropCamera::virtual_crop(k, bbox, 224);
        // A point on the ray through the box centre projects to (112, 112).
        let (uc, vc) = (475.0, 175.0);
        let p = [(uc - k[2]) / k[0] * 2.0, (vc - k[3]) / k[1] * 2.0, 2.0];
        let q = cam.to_crop(p);
        assert!((q[0]).abs() < 1e-12 && (q[1]).abs() < 1e-12, "{q:?}");
        let rtr = matmul(&[0, 1, 2].map(|i| [0, 1, 2].map(|j| cam.r[j][i])), &cam.r);
        for (i, row) in rtr.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        // A box centred on the principal point gives R = I (the ObMan case).
        let c = CropCamera::virtual_crop(k, [320.0 - 50.0, 240.0 - 50.0, 100.0, 100.0], 224);
        assert_eq!(c.r, IDENTITY);
        assert!((c.k[0][0] - 600.0 * 2.24).abs() < 1e-9);
    }

    #[test]
    fn crop_maps_the_box_centre_to_the_patch_centre() {
        let (w, h) = (40, 30);
        let mut data = vec![0u8; w * h * 3];
        // One white pixel at (25, 10).
        let i = 3 * (10 * w + 25);
        data[i..i + 3].copy_from_slice(&[255, 255, 255]);
        let img = RgbImage { width: w, height: h, data };
        // A 4-px box centred on that pixel: scale 224/4 = 56 px per source px.
        let out = crop(&img, [23.0, 8.0, 4.0, 4.0], 224);
        let at = |c: usize, x: usize, y: usize| out[c * 224 * 224 + y * 224 + x];
        assert!((at(0, 112, 112) - (1.0 - MEAN[0]) / STD[0]).abs() < 1e-5);
        // Outside the image: black, normalised.
        let far = crop(&img, [-100.0, -100.0, 4.0, 4.0], 224);
        assert!((far[0] - (0.0 - MEAN[0]) / STD[0]).abs() < 1e-6);
        // Mirroring moves the pixel to x = w − 1 − 25.
        let m = img.mirrored();
        assert_eq!(m.data[3 * (10 * w + (w - 1 - 25))], 255);
    }
}
