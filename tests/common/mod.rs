//! Finding and running the binaries.

pub mod procs;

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

/// A CSV file the binary wrote, parsed by the `csv` crate (quoted fields with commas, such as a
/// failed case's reason, stay one field): its header and its rows.
pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header = r.headers().expect("a header").iter().map(str::to_owned).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap_or_else(|e| panic!("{}: {e}", path.display())).iter().map(str::to_owned).collect())
        .collect();
    (header, rows)
}

/// Column `name` of a CSV file, row by row.
pub fn csv_column(path: &Path, name: &str) -> Vec<String> {
    let (header, rows) = read_csv(path);
    let i = header.iter().position(|h| h == name).unwrap_or_else(|| panic!("{}: no column {name}", path.display()));
    rows.into_iter().map(|mut r| r.swap_remove(i)).collect()
}
