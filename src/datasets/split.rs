//! Split id lists: reading the official split JSON (a flat list of 8-digit
//! annotation-id strings), validating ids (they become file names), and the
//! split hash recorded in every run manifest.

use crate::{Error, Result};
use sha2::{Digest, Sha256};
use std::collections::BTreeSet;
use std::path::Path;

/// Checks that an id is safe to use as a file name: non-empty, no path
/// separator, no `..`, no control characters.
pub fn validate_id(id: &str) -> std::result::Result<(), String> {
    if id.is_empty() {
        return Err("empty sample id".into());
    }
    if id.contains('/') || id.contains('\\') || id.contains("..") || id.chars().any(|c| c.is_control()) {
        return Err(format!("sample id {id:?} contains a path separator, `..` or a control character"));
    }
    Ok(())
}

/// Reads a split file: a JSON list of id strings (numbers are accepted and
/// zero-padded to 8 digits, as the official loaders cast ids to int).
/// Duplicates and unsafe ids are errors naming the file and the position.
pub fn read_split(path: &Path) -> Result<Vec<String>> {
    let bytes = crate::error::read_file(path)?;
    let v: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| Error::format(path, format!("invalid JSON: {e}")))?;
    let list = v.as_array().ok_or_else(|| Error::format(path, "a split file must be a JSON list of ids"))?;
    let mut seen = BTreeSet::new();
    let mut ids = Vec::with_capacity(list.len());
    for (i, item) in list.iter().enumerate() {
        let id = match item {
            serde_json::Value::String(s) => s.clone(),
            serde_json::Value::Number(n) if n.as_u64().is_some() => format!("{:08}", n.as_u64().unwrap()),
            other => return Err(Error::field(path, format!("[{i}]"), format!("expected an id string, found {other}"))),
        };
        validate_id(&id).map_err(|m| Error::field(path, format!("[{i}]"), m))?;
        if !seen.insert(id.clone()) {
            return Err(Error::field(path, format!("[{i}]"), format!("duplicate id {id:?}")));
        }
        ids.push(id);
    }
    if ids.is_empty() {
        return Err(Error::format(path, "split file lists no ids"));
    }
    Ok(ids)
}

/// sha256 (hex) of the sorted ids joined by `\n` (no trailing newline).
pub fn split_hash(ids: &[String]) -> String {
    let mut sorted: Vec<&str> = ids.iter().map(String::as_str).collect();
    sorted.sort_unstable();
    let mut h = Sha256::new();
    h.update(sorted.join("\n").as_bytes());
    hex(&h.finalize())
}

/// Lower-case hex of bytes.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_with_separators_are_rejected() {
        assert!(validate_id("00000001").is_ok());
        for bad in ["", "a/b", "..", "x\\y", "a\nb", "../etc"] {
            assert!(validate_id(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn hash_ignores_order() {
        let a = vec!["2".to_string(), "1".to_string()];
        let b = vec!["1".to_string(), "2".to_string()];
        assert_eq!(split_hash(&a), split_hash(&b));
        // sha256("1\n2")
        assert_eq!(split_hash(&a).len(), 64);
    }
}
