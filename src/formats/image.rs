//! Decoding whole RGB images for the model's input: PNG here (JPEG is
//! decoded by `zune-jpeg` in [`crate::model::hort::preprocess::RgbImage`]).
//! The result is what `cv2.imread(path)` (IMREAD_COLOR, then BGR → RGB)
//! gives, which HORT's demo reads its images with: 16-bit samples keep
//! their high byte, grey is repeated on the three channels, palettes are
//! expanded, an alpha channel is dropped (not blended), no gamma is applied.

use crate::{Error, Result};
use std::path::Path;

/// The PNG file signature.
pub const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];

/// Whether `bytes` start like a PNG file.
pub fn is_png(bytes: &[u8]) -> bool {
    bytes.starts_with(&PNG_SIGNATURE)
}

/// Decodes a PNG file's bytes (`path` names it in errors) into (width,
/// height, `height × width × 3` RGB bytes).
pub fn decode_png_rgb(bytes: &[u8], path: &Path) -> Result<(usize, usize, Vec<u8>)> {
    let err = |m: String| Error::format(path, format!("PNG: {m}"));
    let mut dec = png::Decoder::new(std::io::Cursor::new(bytes));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec.read_info().map_err(|e| err(e.to_string()))?;
    let size = reader.output_buffer_size().ok_or_else(|| err("image too large".into()))?;
    let mut buf = vec![0; size];
    let info = reader.next_frame(&mut buf).map_err(|e| err(e.to_string()))?;
    let channels = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => return Err(err(format!("unsupported colour type {other:?} after expansion"))),
    };
    if info.bit_depth != png::BitDepth::Eight {
        return Err(err(format!("unexpected bit depth {:?} after expansion", info.bit_depth)));
    }
    let (w, h) = (info.width as usize, info.height as usize);
    if w == 0 || h == 0 {
        return Err(err(format!("zero image size {w}×{h}")));
    }
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        let row = &buf[y * info.line_size..y * info.line_size + w * channels];
        for p in row.chunks_exact(channels) {
            if channels >= 3 {
                data.extend_from_slice(&p[..3]);
            } else {
                data.extend_from_slice(&[p[0]; 3]);
            }
        }
    }
    Ok((w, h, data))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn encode(w: u32, h: u32, color: png::ColorType, depth: png::BitDepth, data: &[u8], palette: Option<Vec<u8>>) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, w, h);
            enc.set_color(color);
            enc.set_depth(depth);
            if let Some(p) = palette {
                enc.set_palette(p);
            }
            enc.write_header().unwrap().write_image_data(data).unwrap();
        }
        out
    }

    #[test]
    fn every_colour_type_reads_as_cv2_would() {
        let p = Path::new("x.png");
        // RGB 8-bit, odd width (row filters and no padding).
        let rgb: Vec<u8> = (0..3 * 3 * 2).map(|i| i as u8 * 10).collect();
        let b = encode(3, 2, png::ColorType::Rgb, png::BitDepth::Eight, &rgb, None);
        assert!(is_png(&b));
        assert_eq!(decode_png_rgb(&b, p).unwrap(), (3, 2, rgb.clone()));
        // RGBA: alpha dropped, not blended.
        let rgba = [10, 20, 30, 0, 40, 50, 60, 255];
        let b = encode(2, 1, png::ColorType::Rgba, png::BitDepth::Eight, &rgba, None);
        assert_eq!(decode_png_rgb(&b, p).unwrap().2, vec![10, 20, 30, 40, 50, 60]);
        // Grey 16-bit: the high byte, on three channels.
        let b = encode(2, 1, png::ColorType::Grayscale, png::BitDepth::Sixteen, &[0x12, 0x34, 0xAB, 0xCD], None);
        assert_eq!(decode_png_rgb(&b, p).unwrap().2, vec![0x12, 0x12, 0x12, 0xAB, 0xAB, 0xAB]);
        // Palette.
        let b = encode(2, 1, png::ColorType::Indexed, png::BitDepth::Eight, &[1, 0], Some(vec![1, 2, 3, 7, 8, 9]));
        assert_eq!(decode_png_rgb(&b, p).unwrap().2, vec![7, 8, 9, 1, 2, 3]);
        // A truncated file names the file.
        let e = decode_png_rgb(&b[..b.len() / 2], p).unwrap_err().to_string();
        assert!(e.contains("x.png") && e.contains("PNG"), "{e}");
    }
}
