//! `.npz` archives (zip files of `.npy` members, as `np.savez` /
//! `np.savez_compressed` write them) and the `.npy` member format itself:
//! headers v1.0 / v2.0 / v3.0, every dtype of
//! [`ArrayData`](crate::formats::array::ArrayData), C or Fortran order
//! (converted to C order), little- or big-endian.
//!
//! Reading accepts stored and deflated members and the ZIP64 extra fields
//! numpy writes. Writing produces the same members, local headers and data
//! as numpy 2.x `np.savez` (see [`write()`] for what differs).

use crate::formats::array::{ElemType, NdArray, element_count, shape_string};
use crate::{Error, Result};
use std::io::{Cursor, Read, Write};
use std::path::Path;

/// The most an archive's members may inflate to, in all (1 GiB).
pub const MAX_INFLATED: u64 = 1 << 30;

/// Reads every member of an `.npz` file, in archive order; names lose their
/// `.npy` suffix.
pub fn read(path: &Path) -> Result<Vec<(String, NdArray)>> {
    let bytes = crate::error::read_file(path)?;
    read_bytes(&bytes, path)
}

/// [`read`] from the bytes of an archive; `path` names it in errors.
pub fn read_bytes(bytes: &[u8], path: &Path) -> Result<Vec<(String, NdArray)>> {
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| Error::format(path, format!("not a valid .npz (zip) archive: {e}")))?;
    let mut out = Vec::with_capacity(zip.len().min(4096));
    // Deflate expands at most ~1032:1, so no honest archive holds more than
    // this; members that share their data (a zip bomb) could otherwise. And
    // never more than MAX_INFLATED in all (a dataset's label files are a few MB).
    let mut allowance = (bytes.len() as u64).saturating_mul(1100).saturating_add(16 << 20).min(MAX_INFLATED);
    // The declared sizes of all members first, from the central directory:
    // an archive over the allowance is refused before anything is inflated.
    let mut declared_total: u64 = 0;
    for i in 0..zip.len() {
        let m = zip.by_index_raw(i).map_err(|e| Error::format(path, format!("zip member {i}: {e}")))?;
        declared_total = declared_total.saturating_add(m.size());
    }
    if declared_total > allowance {
        return Err(Error::format(path, format!("the members declare {declared_total} bytes in all, more than this {}-byte archive may hold ({allowance}): refused as a zip bomb", bytes.len())));
    }
    for i in 0..zip.len() {
        let mut member = zip.by_index(i).map_err(|e| Error::format(path, format!("zip member {i}: {e}")))?;
        let name = String::from_utf8_lossy(member.name_raw()).into_owned();
        if member.is_dir() {
            continue;
        }
        // Never trust the declared size for an allocation: read at most
        // what it declares (plus one byte to detect a lie).
        let declared = member.size();
        if declared > allowance {
            return Err(Error::format(path, format!("member `{name}` declares {declared} bytes, more than the archive can hold")));
        }
        allowance -= declared;
        let mut data = Vec::new();
        (&mut member)
            .take(declared.saturating_add(1))
            .read_to_end(&mut data)
            .map_err(|e| Error::format(path, format!("member `{name}`: {e}")))?;
        if data.len() as u64 != declared {
            return Err(Error::format(path, format!("member `{name}`: holds {} bytes, its header says {declared}", data.len())));
        }
        let member_path = path.join(&name);
        let array = read_npy_bytes(&data, &member_path)?;
        let key = name.strip_suffix(".npy").unwrap_or(&name).to_string();
        out.push((key, array));
    }
    Ok(out)
}

/// The header fields of an `.npy` file.
#[derive(Debug)]
struct Header {
    descr: String,
    fortran: bool,
    shape: Vec<usize>,
}

/// Parses the Python-literal header dict, e.g.
/// `{'descr': '<f8', 'fortran_order': False, 'shape': (1552, 3), }`.
fn parse_header(text: &str) -> std::result::Result<Header, String> {
    let s = text.trim_end_matches(['\n', ' ', '\x00']).trim();
    let inner = s.strip_prefix('{').and_then(|s| s.strip_suffix('}')).ok_or("header is not a dict")?;
    let mut rest = inner.trim();
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    while !rest.is_empty() {
        let (key, after) = quoted(rest).ok_or_else(|| format!("malformed header near `{}`", head(rest)))?;
        let after = after.trim_start().strip_prefix(':').ok_or_else(|| format!("malformed header near `{}`", head(after)))?.trim_start();
        rest = match key.as_str() {
            "descr" => {
                let (d, a) = quoted(after).ok_or("`descr` is not a simple type string (structured dtypes are not supported)")?;
                descr = Some(d);
                a
            }
            "fortran_order" => {
                if let Some(a) = after.strip_prefix("True") {
                    fortran = Some(true);
                    a
                } else if let Some(a) = after.strip_prefix("False") {
                    fortran = Some(false);
                    a
                } else {
                    return Err("`fortran_order` is neither True nor False".into());
                }
            }
            "shape" => {
                let a = after.strip_prefix('(').ok_or("`shape` is not a tuple")?;
                let end = a.find(')').ok_or("`shape` is not a tuple")?;
                let dims = a[..end]
                    .split(',')
                    .map(str::trim)
                    .filter(|d| !d.is_empty())
                    .map(|d| d.trim_end_matches('L').parse::<usize>().map_err(|_| format!("shape entry `{d}` is not a size")))
                    .collect::<std::result::Result<Vec<_>, _>>()?;
                shape = Some(dims);
                &a[end + 1..]
            }
            other => return Err(format!("unexpected header key `{other}`")),
        };
        rest = rest.trim_start();
        rest = rest.strip_prefix(',').unwrap_or(rest).trim_start();
    }
    Ok(Header {
        descr: descr.ok_or("header has no `descr`")?,
        fortran: fortran.ok_or("header has no `fortran_order`")?,
        shape: shape.ok_or("header has no `shape`")?,
    })
}

fn head(s: &str) -> &str {
    let end = s.char_indices().nth(20).map_or(s.len(), |(i, _)| i);
    &s[..end]
}

/// A single- or double-quoted literal without escapes and what follows it.
fn quoted(s: &str) -> Option<(String, &str)> {
    let q = s.chars().next().filter(|&c| c == '\'' || c == '"')?;
    let body = &s[1..];
    let end = body.find(q)?;
    Some((body[..end].to_string(), &body[end + 1..]))
}

/// Decodes one `.npy` file (versions 1.0, 2.0 and 3.0); `path` names it.
pub fn read_npy_bytes(bytes: &[u8], path: &Path) -> Result<NdArray> {
    parse_npy(bytes).map_err(|m| Error::format(path, m))
}

fn parse_npy(bytes: &[u8]) -> std::result::Result<NdArray, String> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err("not a .npy file (bad magic)".into());
    }
    let (major, minor) = (bytes[6], bytes[7]);
    let (hlen, start) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10usize),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err("truncated .npy header".into());
            }
            (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12)
        }
        _ => return Err(format!("unsupported .npy format version {major}.{minor}")),
    };
    let end = start.checked_add(hlen).filter(|&e| e <= bytes.len()).ok_or("truncated .npy header")?;
    let raw = &bytes[start..end];
    // v1/v2 headers are latin-1 (in practice ASCII), v3 UTF-8.
    let text: String = if major == 3 {
        std::str::from_utf8(raw).map_err(|_| "header is not UTF-8")?.to_string()
    } else {
        raw.iter().map(|&b| b as char).collect()
    };
    let h = parse_header(&text)?;
    let (elem, endian) = ElemType::parse_descr(&h.descr)?;
    let n = element_count(&h.shape).ok_or_else(|| format!("shape {} overflows", shape_string(&h.shape)))?;
    let want = n.checked_mul(elem.size()).ok_or_else(|| format!("shape {} overflows", shape_string(&h.shape)))?;
    let data = &bytes[end..];
    if data.len() < want {
        return Err(format!("truncated data: shape {} of {} needs {want} bytes, file has {}", shape_string(&h.shape), elem.name(), data.len()));
    }
    if data.len() > want {
        return Err(format!("{} bytes after the data of shape {}", data.len() - want, shape_string(&h.shape)));
    }
    NdArray::from_raw(elem, endian, h.shape, h.fortran, data)
}

/// Python's `repr` of a shape tuple: `(2, 3)`, `(5,)`, `()`.
fn shape_repr(shape: &[usize]) -> String {
    shape_string(shape)
}

/// The bytes of a `.npy` file for `a`, exactly as numpy 2.x `np.save`
/// writes a C-order little-endian array: format 1.0 (2.0 when the header
/// needs it), the header dict with keys sorted, the 21-digit growth space
/// numpy reserves after it, then spaces and a newline up to a multiple of 64.
pub fn npy_bytes(a: &NdArray) -> Vec<u8> {
    let mut dict = format!("{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}", a.elem_type().descr(), shape_repr(&a.shape));
    if let Some(first) = a.shape.first() {
        dict.push_str(&" ".repeat(21usize.saturating_sub(first.to_string().len())));
    }
    // numpy: padlen = 64 - (prefix + hlen) % 64 (a full 64 when aligned);
    // format 1.0 unless its 16-bit length field would overflow.
    let hlen = dict.len() + 1;
    let pad = 64 - (10 + hlen) % 64;
    let (version, pad) = if hlen + pad < 65536 { (1u8, pad) } else { (2u8, 64 - (12 + hlen) % 64) };
    let mut out = Vec::with_capacity(12 + hlen + pad + a.len() * a.elem_type().size());
    out.extend_from_slice(b"\x93NUMPY");
    out.extend_from_slice(&[version, 0]);
    let total = hlen + pad;
    if version == 1 {
        out.extend_from_slice(&(total as u16).to_le_bytes());
    } else {
        out.extend_from_slice(&(total as u32).to_le_bytes());
    }
    out.extend_from_slice(dict.as_bytes());
    out.extend(std::iter::repeat_n(b' ', pad));
    out.push(b'\n');
    out.extend_from_slice(&a.to_le_bytes());
    out
}

/// Writes an `.npz` archive of `arrays` (member `<name>.npy` each), like
/// `np.savez` (`compressed` = false: stored) or `np.savez_compressed`
/// (deflate).
///
/// Like numpy 2.x (checked byte for byte against `np.savez` output in
/// `tests/npz.rs`): npy v1.0 members with numpy's header padding, local
/// headers with version 4.5, 0xFFFFFFFF 32-bit sizes and a ZIP64 extra
/// field (id 0x0001) holding the real sizes, timestamps 1980-01-01 00:00:00,
/// external attributes 0o600 << 16. Everything up to the central directory
/// is identical for stored archives. What differs: the zip crate's
/// `large_file(true)` also puts the ZIP64 extra field (and 0xFFFFFFFF sizes)
/// into each central-directory entry, where Python's zipfile writes the
/// plain 32-bit sizes (20 bytes more per member; readers see the same
/// sizes); and deflated data comes from zlib-rs rather than zlib, so
/// compressed archives decode identically but need not be byte-equal.
pub fn write(path: &Path, arrays: &[(&str, &NdArray)], compressed: bool) -> Result<()> {
    let bytes = npz_bytes(arrays, compressed).map_err(|m| Error::format(path, m))?;
    crate::error::write_file_atomic(path, &bytes)
}

/// The bytes [`write()`] writes.
pub fn npz_bytes(arrays: &[(&str, &NdArray)], compressed: bool) -> std::result::Result<Vec<u8>, String> {
    let method = if compressed { zip::CompressionMethod::Deflated } else { zip::CompressionMethod::Stored };
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(method)
        .last_modified_time(zip::DateTime::default())
        // Python's zipfile writes mode 0o600 without a file-type bit.
        .external_attributes(0o600 << 16)
        .large_file(true);
    let mut zw = zip::ZipWriter::new(Cursor::new(Vec::new()));
    for (name, a) in arrays {
        zw.start_file(format!("{name}.npy"), opts).map_err(|e| format!("member `{name}`: {e}"))?;
        zw.write_all(&npy_bytes(a)).map_err(|e| format!("member `{name}`: {e}"))?;
    }
    Ok(zw.finish().map_err(|e| e.to_string())?.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::formats::array::ArrayData;

    fn sample() -> Vec<(String, NdArray)> {
        vec![
            ("pose".into(), NdArray::new(vec![2, 3], ArrayData::F32(vec![1.5, -2.0, 3.25, 0.0, 1e-3, 7.0])).unwrap()),
            ("idx".into(), NdArray::new(vec![3, 2], ArrayData::I64((0..6).collect())).unwrap()),
            ("flags".into(), NdArray::new(vec![3], ArrayData::Bool(vec![true, false, true])).unwrap()),
            ("u".into(), NdArray::new(vec![], ArrayData::U16(vec![65535])).unwrap()),
        ]
    }

    #[test]
    fn npy_headers_are_padded_like_numpy() {
        let a = NdArray::new(vec![2, 3], ArrayData::F32(vec![0.0; 6])).unwrap();
        let b = npy_bytes(&a);
        assert_eq!(&b[..10], b"\x93NUMPY\x01\x00v\x00");
        assert_eq!(b.len(), 128 + 24);
        assert_eq!(b[127], b'\n');
        assert_eq!(parse_npy(&b).unwrap(), a);
        // 0-d: no growth space; the header still ends on a 64-byte boundary.
        let s = npy_bytes(&NdArray::new(vec![], ArrayData::F64(vec![2.5])).unwrap());
        assert_eq!((s.len() - 8) % 64, 0);
    }

    #[test]
    fn npy_versions_2_and_3() {
        for major in [2u8, 3] {
            let dict = b"{'descr': '>u4', 'fortran_order': True, 'shape': (2, 2), }\n";
            let mut b = b"\x93NUMPY".to_vec();
            b.extend_from_slice(&[major, 0]);
            b.extend_from_slice(&(dict.len() as u32).to_le_bytes());
            b.extend_from_slice(dict);
            for x in [1u32, 3, 2, 4] {
                b.extend_from_slice(&x.to_be_bytes());
            }
            let a = parse_npy(&b).unwrap();
            assert_eq!(a, NdArray::new(vec![2, 2], crate::formats::array::ArrayData::U32(vec![1, 2, 3, 4])).unwrap());
        }
    }

    #[test]
    fn header_variants_parse() {
        let h = parse_header("{'shape': (4L, 3), 'fortran_order': True, 'descr': '>i2'}").unwrap();
        assert_eq!((h.descr.as_str(), h.fortran, h.shape), (">i2", true, vec![4, 3]));
        let h = parse_header("{\"descr\": \"|u1\", \"fortran_order\": False, \"shape\": (5,), }   \n").unwrap();
        assert_eq!(h.shape, vec![5]);
        assert!(parse_header("{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (1,)}").unwrap_err().contains("structured"));
        assert!(parse_header("{'descr': '<f4', 'shape': (1,)}").unwrap_err().contains("fortran_order"));
    }

    #[test]
    fn npz_round_trip_stored_and_compressed() {
        let arrays = sample();
        let refs: Vec<(&str, &NdArray)> = arrays.iter().map(|(n, a)| (n.as_str(), a)).collect();
        for compressed in [false, true] {
            let b = npz_bytes(&refs, compressed).unwrap();
            let back = read_bytes(&b, Path::new("x.npz")).unwrap();
            assert_eq!(back, arrays);
        }
    }

    #[test]
    fn bad_npy_is_reported() {
        let a = NdArray::new(vec![4], ArrayData::F64(vec![1.0; 4])).unwrap();
        let b = npy_bytes(&a);
        let e = read_npy_bytes(&b[..b.len() - 1], Path::new("a.npy")).unwrap_err().to_string();
        assert!(e.contains("truncated data") && e.starts_with("a.npy"), "{e}");
        let e = read_npy_bytes(b"\x93NUMPY\x01\x00\xff\xff{", Path::new("a.npy")).unwrap_err().to_string();
        assert!(e.contains("truncated .npy header"), "{e}");
        let e = read_bytes(b"PK\x05\x06garbage", Path::new("b.npz")).unwrap_err().to_string();
        assert!(e.contains("b.npz"), "{e}");
    }
}
