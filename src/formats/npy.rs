//! `.npy` point clouds: N×3 arrays of float32 or float64, C or Fortran order.

use crate::{Error, Result};
use npyz::{DType, NpyFile, Order, TypeChar};
use std::path::Path;

/// Reads an N×3 float array as points (f64, as stored).
pub fn read_points(path: &Path) -> Result<Vec<[f64; 3]>> {
    let bytes = crate::error::read_file(path)?;
    parse_points(&bytes).map_err(|msg| Error::format(path, msg))
}

/// Parses the bytes of an N×3 float `.npy` array.
pub fn parse_points(bytes: &[u8]) -> std::result::Result<Vec<[f64; 3]>, String> {
    let npy = NpyFile::new(bytes).map_err(|e| format!("invalid .npy: {e}"))?;
    let shape = npy.shape().to_vec();
    if shape.len() != 2 || shape[1] != 3 {
        return Err(format!("expected an N×3 array, found shape {shape:?}"));
    }
    let n = shape[0] as usize;
    let order = npy.order();
    let kind = match npy.dtype() {
        DType::Plain(t) => t,
        other => return Err(format!("expected a float32 or float64 array, found dtype {}", other.descr())),
    };
    let flat: Vec<f64> = match (kind.type_char(), kind.size_field()) {
        (TypeChar::Float, 4) => {
            npy.into_vec::<f32>().map_err(|e| format!("truncated or invalid data: {e}"))?.into_iter().map(f64::from).collect()
        }
        (TypeChar::Float, 8) => npy.into_vec::<f64>().map_err(|e| format!("truncated or invalid data: {e}"))?,
        _ => return Err(format!("expected a float32 or float64 array, found dtype {kind}")),
    };
    if flat.len() != n * 3 {
        return Err(format!("array holds {} values, shape says {}", flat.len(), n * 3));
    }
    Ok(match order {
        Order::C => flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        // Column-major: all x, then all y, then all z.
        Order::Fortran => (0..n).map(|i| [flat[i], flat[n + i], flat[2 * n + i]]).collect(),
    })
}

/// The bytes of a C-order N×3 float32 `.npy` file (format 1.0), for tests,
/// fixtures and `--save-clouds`.
pub fn points_to_npy_f32(points: &[[f32; 3]]) -> Vec<u8> {
    let dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, 3), }}", points.len());
    // Magic (6) + version (2) + header length (2) + header, padded with
    // spaces and a final newline to a multiple of 64 bytes.
    let unpadded = 10 + dict.len() + 1;
    let pad = (64 - unpadded % 64) % 64;
    let header_len = dict.len() + pad + 1;
    let mut out = Vec::with_capacity(10 + header_len + points.len() * 12);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header_len as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out.extend(std::iter::repeat_n(b' ', pad));
    out.push(b'\n');
    for p in points {
        for x in p {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_f32() {
        let pts = vec![[1.0f32, 2.0, 3.0], [-0.5, 0.25, 1e-3]];
        let bytes = points_to_npy_f32(&pts);
        assert_eq!((bytes.len() - 24) % 64, 0, "header is padded to 64 bytes");
        let back = parse_points(&bytes).unwrap();
        assert_eq!(back, vec![[1.0, 2.0, 3.0], [-0.5, 0.25, 1e-3f32 as f64]]);
    }

    #[test]
    fn wrong_shape_and_truncation_are_reported() {
        let mut bytes = points_to_npy_f32(&[[1.0, 2.0, 3.0]; 4]);
        let at = bytes.windows(6).position(|w| w == b"(4, 3)").unwrap();
        let mut swapped = bytes.clone();
        swapped[at..at + 6].copy_from_slice(b"(3, 4)");
        assert!(parse_points(&swapped).unwrap_err().contains("N×3"));
        bytes.truncate(bytes.len() - 5);
        assert!(parse_points(&bytes).unwrap_err().contains("truncated"));
    }
}
