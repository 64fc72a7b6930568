//! Readers and writers of the on-disk formats hortbench touches: OBJ and PLY
//! meshes, PLY / NPY point clouds, and the official HORT per-sample
//! prediction JSON. Each reader names the file in its errors.

pub mod array;
pub mod csv_records;
pub mod hort_json;
pub mod image;
pub mod jpeg;
pub mod jsonv;
pub mod npy;
pub mod npz;
pub mod obj;
pub mod obj_official;
pub mod pickle;
pub mod ply;
pub mod yml;

use crate::geometry::TriMesh;
use crate::{Error, Result};
use std::path::Path;

/// Reads a triangle mesh from an `.obj` or `.ply` file (by extension).
pub fn read_mesh(path: &Path) -> Result<TriMesh> {
    match extension(path).as_str() {
        "obj" => obj::read_mesh(path),
        "ply" => ply::read_mesh(path),
        other => Err(Error::format(path, format!("unsupported mesh extension `.{other}` (expected .obj or .ply)"))),
    }
}

/// Parses the bytes of an `.obj` or `.ply` file (by the extension of `path`,
/// which errors name).
pub fn parse_mesh(path: &Path, bytes: &[u8]) -> Result<TriMesh> {
    match extension(path).as_str() {
        "obj" => obj::parse_mesh(bytes).map_err(|m| Error::format(path, m)),
        "ply" => ply::parse_mesh(path, bytes),
        other => Err(Error::format(path, format!("unsupported mesh extension `.{other}` (expected .obj or .ply)"))),
    }
}

/// The sha256 of a file's content, in hex (read in blocks: checkpoints are large).
pub fn sha256_file(path: &Path) -> Result<String> {
    use sha2::{Digest, Sha256};
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(crate::datasets::split::hex(&h.finalize()))
}

/// The lower-case extension of `path` ("" when it has none).
pub fn extension(path: &Path) -> String {
    path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase()
}
