//! Finding and running the binaries.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The path of a workspace binary: `$TUFTSWEEP_BIN` for `tuftsweep`, else `target/<profile>/NAME`.
pub fn binary(name: &str) -> PathBuf {
    if name == "tuftsweep" {
        if let Some(p) = std::env::var_os("TUFTSWEEP_BIN") {
            return PathBuf::from(p);
        }
    }
    // target/<profile>/deps/tests-<hash> → target/<profile>/NAME
    let exe = std::env::current_exe().expect("current_exe");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target folder");
    let p = dir.join(name);
    assert!(p.exists(), "{} not found: run `cargo build --workspace` first (or set TUFTSWEEP_BIN)", p.display());
    p
}

/// Runs `tuftsweep ARGS`.
pub fn tuftsweep(args: &[&str]) -> Output {
    Command::new(binary("tuftsweep")).args(args).output().expect("run tuftsweep")
}

/// A fresh temporary folder for one test (`tempfile`'s, named after `tag`), removed when dropped,
/// also when the test fails.
pub fn temp_dir(tag: &str) -> TempDir {
    let d = tempfile::Builder::new().prefix(&format!("tuftsweep-test-{tag}-")).tempdir().expect("create temp dir");
    TempDir(d)
}

/// A test's temporary folder (see [`temp_dir`]); dereferences to its path.
pub struct TempDir(tempfile::TempDir);

impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        self.0.path()
    }
}

impl AsRef<Path> for TempDir {
    fn as_ref(&self) -> &Path {
        self.0.path()
    }
}
