//! Fuzzes the `.npy` point-cloud reader (`formats::npy::parse_points`: the
//! header pre-check, then npyz).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = hortbench::formats::npy::parse_points(data);
});
