//! Fuzzes the official layout's annotation JSON (`datasets::layout::load`):
//! the input is the annotation file of a synth-layout folder whose split
//! lists annotation ids 10 and 17 (per-process temporary folder).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

fn root() -> &'static PathBuf {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| {
        let r = std::env::temp_dir().join(format!("hortbench-fuzz-{}-layout", std::process::id()));
        std::fs::create_dir_all(r.join("splits")).expect("temporary folder");
        std::fs::create_dir_all(r.join("data")).expect("temporary folder");
        std::fs::write(r.join("splits/test.json"), br#"["00000010", "00000017"]"#).expect("split file");
        r
    })
}

fuzz_target!(|data: &[u8]| {
    let r = root();
    std::fs::write(r.join("data/synth_test.json"), data).expect("temporary file");
    let _ = hortbench::datasets::layout::load(r, &hortbench::datasets::synth::layout());
});
