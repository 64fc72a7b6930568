//! Fuzzes the official per-sample prediction JSON reader
//! (`formats::hort_json::parse`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = hortbench::formats::hort_json::parse(data);
});
