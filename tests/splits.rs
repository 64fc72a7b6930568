//! The split definitions under `splits/` agree with what the loaders derive.

mod common;

use hortbench::datasets::split::split_hash;
use hortbench::datasets::synth;

#[test]
fn synth_split_definition_matches_the_generator() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/splits/synth_test.toml")).unwrap();
    let def: toml::Table = toml::from_str(&text).unwrap();
    let count = def["expected_count"].as_integer().unwrap() as usize;
    assert_eq!(count, synth::DEFAULT_COUNT);
    let ids: Vec<String> = (0..count).map(|i| format!("{:08}", synth::annotation_id(i))).collect();
    assert_eq!(def["sha256_sorted_ids"].as_str().unwrap(), split_hash(&ids));
}

#[test]
fn splits_verify_matches_synth_and_flags_a_different_id_list() {
    let tmp = tempfile::tempdir().unwrap();
    let root = common::synth_root(tmp.path(), 40);
    let o = common::hortbench(&["splits", "verify", "--dataset", "synth", "--root", root.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("MATCH") && out.contains("count      40 (expected 40)"), "{out}");
    // An ObMan root with 2 of the 6,285 test ids: a mismatch, exit code 1.
    let (raw, off) = (tmp.path().join("raw"), tmp.path().join("off"));
    common::fixtures::obman(&raw, &off);
    for r in [&raw, &off] {
        let o = common::hortbench(&["splits", "verify", "--dataset", "obman", "--root", r.to_str().unwrap()]);
        let out = String::from_utf8_lossy(&o.stdout);
        assert_eq!(o.status.code(), Some(1), "{out}");
        assert!(out.contains("MISMATCH") && out.contains("count      2 (expected 6285)"), "{out}");
    }
    let o = common::hortbench(&["splits", "list"]);
    let out = String::from_utf8_lossy(&o.stdout);
    for s in ["obman-test\t6285", "dexycb-s0-test\t5787", "dexycb-s0-test-gsdf\t5928", "dexycb-s1-test\t11586", "ho3d-s1-test\t1221", "mow-test\t92"] {
        assert!(out.contains(s), "{s} not in {out}");
    }
}

#[test]
fn inspect_and_verify_share_the_run_dataset_flags() {
    // `inspect` and `splits verify` take the same flags as `run`: synth
    // needs no --root (generated in the cache folder), the others do.
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let o = common::hortbench(&["inspect", "--cache-dir", cache.to_str().unwrap(), "--limit", "2"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v.as_array().map(Vec::len), Some(2));
    let o = common::hortbench(&["splits", "verify", "--cache-dir", cache.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stdout));
    let o = common::hortbench(&["splits", "verify", "--dataset", "dexycb"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--dataset dexycb needs --root"));
}
