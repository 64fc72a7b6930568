//! Fuzzes the checkpoint reader on `torch.save` zip input
//! (`Checkpoint::load`: the zip container, the pickled state dict read by
//! candle, the storages), through a temporary file. Inputs not starting
//! with a zip signature get one, so the fuzzer spends its time in the zip
//! reader rather than in format detection.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

fn path() -> &'static PathBuf {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| std::env::temp_dir().join(format!("hortbench-fuzz-{}.pth.tar", std::process::id())))
}

fuzz_target!(|data: &[u8]| {
    let mut bytes = Vec::with_capacity(data.len() + 4);
    if !data.starts_with(b"PK\x03\x04") {
        bytes.extend_from_slice(b"PK\x03\x04");
    }
    bytes.extend_from_slice(data);
    std::fs::write(path(), &bytes).expect("temporary file");
    let _ = hortbench::model::hort::Checkpoint::load(path());
});
