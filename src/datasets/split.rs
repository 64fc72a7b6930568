//! Split id lists: reading the official split JSON (a flat list of 8-digit
//! annotation-id strings, as HORT and gSDF ship them, or AlignSDF's
//! `{"filenames": ["data/obman/test/rgb/00008911.jpg", …]}`, whose ids are
//! the file stems, in no particular order), validating ids (they become
//! file names), and the split hash recorded in every run manifest.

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
/// zero-padded to 8 digits, as the official loaders cast ids to int), or
/// AlignSDF's object `{"filenames": [paths]}`, whose ids are the file stems
/// (`data/dexycb/test/rgb/00041054.jpg` → `00041054`). Ids keep file order
/// (unsorted lists are fine). Duplicates and unsafe ids are errors naming
/// the file and the position; any other JSON shape is an error saying
/// which two forms are expected.
pub fn read_split(path: &Path) -> Result<Vec<String>> {
    let bytes = crate::error::read_file(path)?;
    let v: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| Error::format(path, format!("invalid JSON: {e}")))?;
    const FORMS: &str = "a split file must be a JSON list of ids (HORT, gSDF) or an object {\"filenames\": [paths]} (AlignSDF)";
    let (list, field, stems) = match &v {
        serde_json::Value::Array(l) => (l, String::new(), false),
        serde_json::Value::Object(o) => match o.get("filenames") {
            Some(serde_json::Value::Array(l)) if o.len() == 1 => (l, "filenames".to_string(), true),
            Some(serde_json::Value::Array(_)) => {
                let keys: Vec<&str> = o.keys().map(String::as_str).filter(|k| *k != "filenames").collect();
                return Err(Error::format(path, format!("{FORMS}; this object also has {keys:?}")));
            }
            _ => return Err(Error::format(path, format!("{FORMS}; this object has keys {:?}", o.keys().collect::<Vec<_>>()))),
        },
        other => return Err(Error::format(path, format!("{FORMS}; found {}", json_kind(other)))),
    };
    let mut seen = BTreeSet::new();
    let mut ids = Vec::with_capacity(list.len());
    for (i, item) in list.iter().enumerate() {
        let at = format!("{field}[{i}]");
        let id = match item {
            serde_json::Value::String(s) if stems => stem(s).ok_or_else(|| Error::field(path, &at, format!("{s:?} has no file name")))?,
            serde_json::Value::String(s) => s.clone(),
            serde_json::Value::Number(n) if !stems && n.as_u64().is_some() => format!("{:08}", n.as_u64().unwrap()),
            other if stems => return Err(Error::field(path, &at, format!("expected a file path string, found {other}"))),
            other => return Err(Error::field(path, &at, format!("expected an id string, found {other}"))),
        };
        validate_id(&id).map_err(|m| Error::field(path, &at, m))?;
        if !seen.insert(id.clone()) {
            return Err(Error::field(path, &at, format!("duplicate id {id:?}")));
        }
        ids.push(id);
    }
    if ids.is_empty() {
        return Err(Error::format(path, "split file lists no ids"));
    }
    Ok(ids)
}

/// The file stem of a path written with `/` (AlignSDF's `filenames`).
fn stem(p: &str) -> Option<String> {
    let name = p.rsplit('/').next().filter(|n| !n.is_empty())?;
    let s = name.rsplit_once('.').map_or(name, |(s, _)| s);
    (!s.is_empty()).then(|| s.to_string())
}

fn json_kind(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "a list",
        serde_json::Value::Object(_) => "an object",
    }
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
    fn both_split_file_forms_read_and_others_say_which_are_expected() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("s.json");
        let read = |text: &str| {
            std::fs::write(&p, text).unwrap();
            read_split(&p)
        };
        // HORT / gSDF: a list, `indent=2`, with or without a final newline.
        assert_eq!(read("[\n  \"00000010\",\n  \"00000015\"\n]").unwrap(), ["00000010", "00000015"]);
        assert_eq!(read("[\n  \"00000010\",\n  \"00000015\"\n]\n").unwrap(), ["00000010", "00000015"]);
        // AlignSDF: file paths, unsorted; ids are the stems, in file order.
        let ids = read(r#"{"filenames": ["data/obman/test/rgb/00008911.jpg", "data/obman/test/rgb/00003052.jpg"]}"#).unwrap();
        assert_eq!(ids, ["00008911", "00003052"]);
        for (text, want) in [
            (r#"{"ids": ["1"]}"#, "AlignSDF"),
            (r#"{"filenames": ["a.jpg"], "extra": 1}"#, "also has [\"extra\"]"),
            (r#""00000001""#, "found a string"),
            (r#"{"filenames": ["data/rgb/"]}"#, "filenames[0]"),
            (r#"{"filenames": ["a/x.jpg", "b/x.png"]}"#, "duplicate id \"x\""),
        ] {
            let e = read(text).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains("s.json"), "{text}: {e}");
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
