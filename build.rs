//! Records the git revision of the checkout in `HORTBENCH_GIT_REVISION`, and
//! sets `cfg(hortbench_shared)` when the golden reference data of
//! `../shared` (or `$HORTBENCH_SHARED_DIR`) is present, so that the tests
//! needing it are listed as ignored, with the reason, where it is absent.
//!
//! Cargo treats a `rerun-if-changed` path that does not exist as always
//! changed, which would rebuild the crate on every `cargo run` of a user's
//! machine (no `../shared` there, no `.git` in a source tarball). So only
//! paths that exist are watched ([`build_support::watched_paths`]); the
//! environment variable is watched always.

#[path = "src/build_support.rs"]
mod build_support;

use std::path::PathBuf;
use std::process::Command;

fn shared_dir() -> PathBuf {
    match std::env::var_os("HORTBENCH_SHARED_DIR") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets it")).join("..").join("shared"),
    }
}

fn git(args: &[&str]) -> Option<String> {
    Command::new("git")
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
}

fn main() {
    println!("cargo::rustc-check-cfg=cfg(hortbench_shared)");
    println!("cargo::rerun-if-env-changed=HORTBENCH_SHARED_DIR");
    let shared = shared_dir();
    if shared.join("golden").is_dir() {
        println!("cargo::rustc-cfg=hortbench_shared");
    }
    // In a linked worktree `.git` is a file: ask git where HEAD and the index are.
    let git_dir = git(&["rev-parse", "--git-dir"]).map(PathBuf::from);
    for p in build_support::watched_paths(&shared, git_dir.as_deref()) {
        println!("cargo::rerun-if-changed={}", p.display());
    }

    let rev = git(&["rev-parse", "--short=12", "HEAD"]).unwrap_or_else(|| "unknown".to_string());
    let dirty = Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| !o.stdout.is_empty())
        .unwrap_or(false);
    let rev = if dirty && rev != "unknown" { format!("{rev}-dirty") } else { rev };
    println!("cargo::rustc-env=HORTBENCH_GIT_REVISION={rev}");
}
