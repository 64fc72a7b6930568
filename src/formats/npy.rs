//! `.npy` point clouds: N×3 arrays of float32 or float64, C or Fortran order.

use crate::{Error, Result};
use npyz::{DType, NpyFile, Order, TypeChar};
use std::path::Path;

/// Reads an N×3 float array as points (f64, as stored).
pub fn read_points(path: &Path) -> Result<Vec<[f64; 3]>> {
    let bytes = crate::error::read_file(path)?;
    parse_points(&bytes).map_err(|msg| Error::format(path, msg))
}

/// Reads the header's `shape` before npyz does (npyz multiplies the
/// dimensions unchecked: a hostile header overflows it) and refuses one
/// whose element count overflows or could not fit in the file (at one byte
/// per element, the smallest dtype).
fn check_shape(bytes: &[u8]) -> std::result::Result<(), String> {
    if bytes.len() < 10 || !bytes.starts_with(b"\x93NUMPY") {
        return Ok(()); // npyz names the problem
    }
    let (len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10usize),
        _ if bytes.len() >= 12 => (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12),
        _ => return Ok(()),
    };
    let header = String::from_utf8_lossy(&bytes[start..bytes.len().min(start.saturating_add(len))]);
    // npyz parses the header with a grammar that backtracks exponentially on
    // nested brackets (found by fuzzing: 150 bytes of `{{{{…` took over 10 s).
    // A point cloud's header is one flat dict with a shape tuple; anything
    // else (structured dtypes included) is refused before npyz sees it.
    let count = |c: char| header.matches(c).count();
    if count('{') != 1 || count('}') != 1 || count('(') > 1 || count(')') > 1 || count('[') > 0 || count(']') > 0 {
        return Err("invalid .npy: the header is not a flat dict of descr, fortran_order and shape (nested or structured headers are not point clouds)".into());
    }
    let Some(at) = header.find("'shape'").or_else(|| header.find("\"shape\"")) else { return Ok(()) };
    let rest = &header[at..];
    let (Some(open), Some(close)) = (rest.find('('), rest.find(')')) else { return Ok(()) };
    if close < open {
        return Ok(());
    }
    let mut count: u64 = 1;
    for dim in rest[open + 1..close].split(',').map(str::trim).filter(|d| !d.is_empty()) {
        let d: u64 = dim.parse().map_err(|_| format!("invalid .npy: shape dimension `{dim}` is not a whole number"))?;
        count = count.checked_mul(d).ok_or_else(|| format!("invalid .npy: the shape ({}) overflows", &rest[open + 1..close]))?;
    }
    if count > bytes.len() as u64 {
        return Err(format!("the header claims {count} elements ({} rows), but the file holds {} bytes (truncated, or a hostile shape)", rest[open + 1..close].split(',').next().unwrap_or("").trim(), bytes.len()));
    }
    Ok(())
}

/// Parses the bytes of an N×3 float `.npy` array.
pub fn parse_points(bytes: &[u8]) -> std::result::Result<Vec<[f64; 3]>, String> {
    check_shape(bytes)?;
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
    // The data must fit in the file before anything is allocated for it: a
    // header may claim 10¹² rows.
    let need = shape[0].checked_mul(3 * kind.size_field() as u64);
    if need.is_none_or(|b| b > bytes.len() as u64) {
        return Err(format!("the header claims {} rows of 3 × {} bytes, but the file holds {} bytes (truncated, or a hostile shape)", shape[0], kind.size_field(), bytes.len()));
    }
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

#[cfg(test)]
mod size_tests {
    /// Regression (issue 23): a header claiming 10¹² rows is refused before allocation.
    #[test]
    fn a_hostile_shape_is_refused() {
        let npy = |shape: &str, data: usize| {
            let mut h = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape}, }}");
            while (10 + h.len() + 1) % 64 != 0 {
                h.push(' ');
            }
            h.push('\n');
            let mut b = b"\x93NUMPY\x01\x00".to_vec();
            b.extend((h.len() as u16).to_le_bytes());
            b.extend(h.as_bytes());
            b.extend(std::iter::repeat_n(0u8, data));
            b
        };
        assert_eq!(super::parse_points(&npy("(2, 3)", 24)).unwrap().len(), 2);
        let e = super::parse_points(&npy("(1000000000000, 3)", 24)).unwrap_err();
        assert!(e.contains("1000000000000 rows"), "{e}");
        assert!(super::parse_points(&npy("(18446744073709551615, 3)", 0)).is_err());
    }

    /// Regression (fuzzing, target `npy`): nested braces in the header made
    /// npyz's grammar backtrack for over 10 s on a 150-byte input.
    #[test]
    fn a_nested_header_is_refused_at_once() {
        let mut h = "{';descr': '<f4', {{{{{{{{{{{{{{{{{{'fortran_order': Fals/e, 'shape': (4, 3), }`".to_string();
        while (10 + h.len() + 1) % 64 != 0 {
            h.push(' ');
        }
        h.push('\n');
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend((h.len() as u16).to_le_bytes());
        b.extend(h.as_bytes());
        b.extend([0u8; 48]);
        let e = super::parse_points(&b).unwrap_err();
        assert!(e.contains("not a flat dict"), "{e}");
    }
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
