//! The paths `build.rs` asks cargo to watch (shared with the build-script
//! test, `tests/build_script.rs`; not part of the library).
//!
//! Cargo reruns a build script whenever a watched path is missing, so a
//! path enters the list only when it exists: the golden folder (or, when it
//! is absent, the `../shared` folder that would hold it), and git's `HEAD`
//! and index for the revision stamp.

use std::path::{Path, PathBuf};

/// The existing paths among those the build depends on.
pub fn watched_paths(shared: &Path, git_dir: Option<&Path>) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let golden = shared.join("golden");
    if golden.is_dir() {
        out.push(golden);
    } else if shared.is_dir() {
        out.push(shared.to_path_buf());
    }
    if let Some(g) = git_dir {
        for f in ["HEAD", "index"] {
            let p = g.join(f);
            if p.exists() {
                out.push(p);
            }
        }
    }
    out
}
