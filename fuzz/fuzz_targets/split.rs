//! Fuzzes the split-file reader (`datasets::split::read_split`: HORT/gSDF
//! id lists and AlignSDF's `{"filenames": [...]}`), through a per-process
//! temporary file: the reader takes a path.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

fn path() -> &'static PathBuf {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| std::env::temp_dir().join(format!("hortbench-fuzz-{}-split.json", std::process::id())))
}

fuzz_target!(|data: &[u8]| {
    std::fs::write(path(), data).expect("temporary file");
    let _ = hortbench::datasets::split::read_split(path());
});
