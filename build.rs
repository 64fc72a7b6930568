//! Records the git revision of the checkout in `HORTBENCH_GIT_REVISION`, and
//! sets `cfg(hortbench_shared)` when the golden reference data of
//! `../shared` (or `$HORTBENCH_SHARED_DIR`) is present, so that the tests
//! needing it are listed as ignored, with the reason, where it is absent.
use std::path::PathBuf;
use std::process::Command;

fn shared_dir() -> PathBuf {
    match std::env::var_os("HORTBENCH_SHARED_DIR") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets it")).join("..").join("shared"),
    }
}

fn main() {
    println!("cargo::rustc-check-cfg=cfg(hortbench_shared)");
    println!("cargo::rerun-if-env-changed=HORTBENCH_SHARED_DIR");
    let golden = shared_dir().join("golden");
    println!("cargo::rerun-if-changed={}", golden.display());
    if golden.is_dir() {
        println!("cargo::rustc-cfg=hortbench_shared");
    }

    let rev = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".to_string());
    let dirty = Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| !o.stdout.is_empty())
        .unwrap_or(false);
    let rev = if dirty && rev != "unknown" { format!("{rev}-dirty") } else { rev };
    println!("cargo:rustc-env=HORTBENCH_GIT_REVISION={rev}");
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/index");
}
