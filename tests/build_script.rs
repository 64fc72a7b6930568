//! Regression (issue 16, item 11): `build.rs` used to watch
//! `../shared/golden` even where it does not exist, and cargo reruns a build
//! script whose watched path is missing, so every `cargo run` on a user's
//! machine rebuilt hortbench. The build now watches only existing paths.

#[path = "../src/build_support.rs"]
mod build_support;

use std::path::Path;

#[test]
fn no_missing_path_is_watched_without_shared_or_git() {
    let tmp = tempfile::tempdir().unwrap();
    let absent = tmp.path().join("no-shared-here");
    assert!(build_support::watched_paths(&absent, None).is_empty());
    assert!(build_support::watched_paths(&absent, Some(&tmp.path().join("no-git"))).is_empty());
    // A shared folder without golden data is watched itself (golden may appear).
    std::fs::create_dir(&absent).unwrap();
    assert_eq!(build_support::watched_paths(&absent, None), vec![absent.clone()]);
    std::fs::create_dir(absent.join("golden")).unwrap();
    assert_eq!(build_support::watched_paths(&absent, None), vec![absent.join("golden")]);
}

/// What this very build's script printed: every watched path exists.
#[test]
fn this_build_watches_only_existing_paths() {
    let out_dir = Path::new(env!("OUT_DIR"));
    let output = out_dir.parent().unwrap().join("output");
    let text = std::fs::read_to_string(&output).unwrap_or_else(|e| panic!("{}: {e}", output.display()));
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let watched: Vec<&str> = text.lines().filter_map(|l| l.strip_prefix("cargo::rerun-if-changed=").or_else(|| l.strip_prefix("cargo:rerun-if-changed="))).collect();
    for p in &watched {
        let path = manifest.join(p);
        assert!(path.exists(), "build.rs watches {p}, which does not exist: cargo would rebuild on every run");
    }
    assert!(text.contains("rerun-if-env-changed=HORTBENCH_SHARED_DIR"), "{text}");
}
