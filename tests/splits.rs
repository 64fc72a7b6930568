//! The split definitions under `splits/` agree with what the loaders derive.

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
