//! Fuzzes the checkpoint reader on safetensors input (`Checkpoint::load`:
//! the header, offsets and tensor sizes), through a temporary file.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

fn path() -> &'static PathBuf {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| std::env::temp_dir().join(format!("hortbench-fuzz-{}.safetensors", std::process::id())))
}

fuzz_target!(|data: &[u8]| {
    std::fs::write(path(), data).expect("temporary file");
    let _ = hortbench::model::hort::Checkpoint::load(path());
});
