//! Fuzzes the YAML reader of DexYCB's camera and meta files
//! (`formats::yml::load`), through a per-process temporary file.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

fn path() -> &'static PathBuf {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| std::env::temp_dir().join(format!("hortbench-fuzz-{}.yml", std::process::id())))
}

fuzz_target!(|data: &[u8]| {
    std::fs::write(path(), data).expect("temporary file");
    if let Ok(v) = hortbench::formats::yml::load(path()) {
        let _ = hortbench::formats::yml::as_text(&v);
    }
});
