//! The fuzz targets' seed corpora (`fuzz/corpus/<target>/seed-*`) are
//! inputs their readers accept, so that fuzzing starts from valid files and
//! mutates them, and every target has seeds.

use std::path::{Path, PathBuf};

fn seeds(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus").join(target);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("seed-")))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "fuzz target {target} has no seed");
    v
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap()
}

#[test]
fn every_seed_is_accepted_by_its_reader() {
    for p in seeds("npy") {
        hortbench::formats::npy::parse_points(&bytes(&p)).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    }
    for p in seeds("hort_json") {
        hortbench::formats::hort_json::parse(&bytes(&p)).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    }
    for p in seeds("split") {
        assert_eq!(hortbench::datasets::split::read_split(&p).unwrap().len(), 2, "{}", p.display());
    }
    for p in seeds("yml") {
        hortbench::formats::yml::load(&p).unwrap();
    }
    for t in ["safetensors", "pth"] {
        for p in seeds(t) {
            let ck = hortbench::model::hort::Checkpoint::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            assert_eq!(ck.tensors.len(), 1, "{}", p.display());
            assert_eq!(ck.tensors["w"].dims(), [2, 2]);
        }
    }
    for p in seeds("annotation") {
        let tmp = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(tmp.path().join("splits")).unwrap();
        std::fs::create_dir_all(tmp.path().join("data")).unwrap();
        std::fs::write(tmp.path().join("splits/test.json"), br#"["00000010", "00000017"]"#).unwrap();
        std::fs::copy(&p, tmp.path().join("data/synth_test.json")).unwrap();
        let ds = hortbench::datasets::layout::load(tmp.path(), &hortbench::datasets::synth::layout()).unwrap();
        assert!(ds.records.iter().all(|r| r.unavailable.is_none()), "{}", p.display());
    }
    for p in seeds("obj") {
        hortbench::formats::obj::parse_mesh(&bytes(&p)).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    }
    for p in seeds("ply") {
        hortbench::formats::ply::read_any(&p).unwrap();
    }
    for p in seeds("npz") {
        let b = bytes(&p);
        assert!(hortbench::formats::npz::read_bytes(&b, &p).is_ok() || hortbench::formats::npz::read_npy_bytes(&b, &p).is_ok(), "{}", p.display());
    }
    for p in seeds("pickle") {
        hortbench::formats::pickle::from_bytes(&bytes(&p), &p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    }
}

/// Every target listed in fuzz/Cargo.toml has a source file and seeds.
#[test]
fn every_fuzz_target_has_a_source_and_seeds() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let manifest = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    let names: Vec<&str> = manifest.lines().filter_map(|l| l.strip_prefix("name = \"")?.strip_suffix('"')).filter(|n| *n != "hortbench-fuzz").collect();
    assert!(names.len() >= 11, "{names:?}");
    for n in names {
        assert!(root.join("fuzz_targets").join(format!("{n}.rs")).is_file(), "{n}");
        seeds(n);
    }
}
