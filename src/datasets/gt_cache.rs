//! A content-addressed cache of GT surface samples, so that a second run over
//! a dataset does not resample its meshes. The key is the sha256 of: the
//! mesh file's bytes, the mesh-to-camera transform, the sampler version, the
//! point count and the sample's seed of stream `gt-surface`. An entry is a
//! small header plus the points as little-endian f32; the part of the file
//! that is the GT (`MeshObjects::First`) joins the key when it is not the
//! whole file. A damaged or foreign
//! entry is ignored (and rewritten), never trusted.

use crate::geometry::sampler::SURFACE_SAMPLER_VERSION as SAMPLER_VERSION;
use crate::geometry::vecmath::Mat4;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"HBGTS\x00\x00\x01";

/// The cache folder of GT samples under hortbench's cache folder.
pub fn dir(cache_root: &Path) -> PathBuf {
    cache_root.join("gt-samples")
}

/// The cache key of one sample's GT points.
pub fn key(mesh_bytes: &[u8], to_camera: Option<&Mat4>, objects: super::MeshObjects, n_points: usize, seed: u64) -> String {
    let mut h = Sha256::new();
    h.update(b"hortbench gt-samples\n");
    // Only a part adds to the key, so whole-file entries keep their keys.
    if objects == super::MeshObjects::First {
        h.update(b"first object\n");
    }
    h.update((mesh_bytes.len() as u64).to_le_bytes());
    h.update(mesh_bytes);
    match to_camera {
        None => h.update([0u8]),
        Some(m) => {
            h.update([1u8]);
            for x in m.iter().flatten() {
                h.update(x.to_le_bytes());
            }
        }
    }
    h.update(SAMPLER_VERSION.to_le_bytes());
    h.update((n_points as u64).to_le_bytes());
    h.update(seed.to_le_bytes());
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// The cached points of `key`, if a valid entry of `n_points` exists.
pub fn get(dir: &Path, key: &str, n_points: usize) -> Option<Vec<[f32; 3]>> {
    let bytes = std::fs::read(dir.join(format!("{key}.bin"))).ok()?;
    if bytes.len() != 16 + 12 * n_points || &bytes[..8] != MAGIC {
        return None;
    }
    if u64::from_le_bytes(bytes[8..16].try_into().ok()?) != n_points as u64 {
        return None;
    }
    let f = |i: usize| f32::from_le_bytes(bytes[16 + 4 * i..20 + 4 * i].try_into().expect("4 bytes"));
    Some((0..n_points).map(|p| [f(3 * p), f(3 * p + 1), f(3 * p + 2)]).collect())
}

/// Stores points under `key` (atomically; errors are returned, a failed
/// store never fails the run).
pub fn put(dir: &Path, key: &str, points: &[[f32; 3]]) -> crate::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
    let mut bytes = Vec::with_capacity(16 + 12 * points.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&(points.len() as u64).to_le_bytes());
    for p in points {
        for x in p {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
    }
    crate::error::write_file_atomic(&dir.join(format!("{key}.bin")), &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_key_sensitivity() {
        let t = tempfile::tempdir().unwrap();
        let pts = vec![[1.0f32, 2.0, 3.0], [-0.5, 0.25, 1e-7]];
        use crate::datasets::MeshObjects::{All, First};
        let k = key(b"v 0 0 0", None, All, 2, 7);
        assert!(get(t.path(), &k, 2).is_none());
        put(t.path(), &k, &pts).unwrap();
        assert_eq!(get(t.path(), &k, 2).unwrap(), pts);
        assert!(get(t.path(), &k, 3).is_none(), "a different count is a miss");
        for other in [
            key(b"v 0 0 1", None, All, 2, 7),
            key(b"v 0 0 0", None, All, 2, 8),
            key(b"v 0 0 0", None, All, 3, 7),
            key(b"v 0 0 0", Some(&[[0.0; 4]; 4]), All, 2, 7),
            key(b"v 0 0 0", None, First, 2, 7),
        ] {
            assert_ne!(other, k);
        }
        std::fs::write(t.path().join(format!("{k}.bin")), b"garbage").unwrap();
        assert!(get(t.path(), &k, 2).is_none(), "a damaged entry is ignored");
    }
}
