//! What can go wrong with a sweep: its file, its plan, its run folder.

use std::path::PathBuf;

use crate::config::ConfigError;
use crate::journal::JournalError;

/// A sweep that cannot be run, or a run folder that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep file could not be read.
    #[error("{}: cannot read: {message}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The operating system's message.
        message: String,
    },
    /// Not valid TOML, an unknown field, or a value of the wrong type (toml's message names the
    /// field and the line).
    #[error("{}: {message}", file.display())]
    Parse {
        /// The file.
        file: PathBuf,
        /// toml's message.
        message: String,
    },
    /// The `[config]` overrides are out of range (the field is named as in the sweep file).
    #[error("{}: config.{source}", file.display())]
    Config {
        /// The file.
        file: PathBuf,
        /// The configuration's error, naming the field.
        source: ConfigError,
    },
    /// A series or the grid is wrong.
    #[error("{}: {field}: expected {expected}, found {found}", file.display())]
    Field {
        /// The file.
        file: PathBuf,
        /// The field, e.g. `series[1].speed_rpm[0]`.
        field: String,
        /// What was expected.
        expected: String,
        /// What was found.
        found: String,
    },
    /// A parameter point's configuration is out of range.
    #[error("{}: the point {} rpm, {} thou: {source}", file.display(), at.speed_rpm, at.gauge_thou)]
    Point {
        /// The file.
        file: PathBuf,
        /// The point.
        at: crate::config::Point,
        /// The configuration's error.
        source: ConfigError,
    },
    /// `--tufts` or `--layers` beyond what the sweep has.
    #[error("{flag} must be 1..={max} (the sweep's {field}), found {found}")]
    Shrink {
        /// The command-line flag.
        flag: &'static str,
        /// The configuration field it shrinks.
        field: &'static str,
        /// The sweep's value.
        max: u32,
        /// The value asked for.
        found: u32,
    },
    /// Two cases of a plan have the same key (a 64-bit hash collision: change `tuft.seed`).
    #[error("cases {first} and {second} have the same key {key}; change tuft.seed")]
    KeyCollision {
        /// The key.
        key: String,
        /// One case (point, tuft, layer).
        first: String,
        /// The other.
        second: String,
    },
    /// A run folder's file could not be written or read.
    #[error("{}: cannot {action}: {message}", file.display())]
    RunDirIo {
        /// The file or folder.
        file: PathBuf,
        /// What was being done.
        action: &'static str,
        /// The operating system's message.
        message: String,
    },
    /// The folder holds files of something else than a run of this sweep.
    #[error("{}: {problem}; nothing was changed — choose another --out", dir.display())]
    NotARunDir {
        /// The folder.
        dir: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// The folder holds a run of another sweep.
    #[error(
        "{}: holds a run of another sweep (configuration hash {found}, model version {found_model}); \
         this sweep's hash is {expected} (model version {expected_model}). Nothing was changed. To \
         resume that run, give the same sweep file (its resolved form is {}); to run this sweep, \
         choose a new --out",
        dir.display(),
        dir.join(super::run_dir::SPEC_FILE).display()
    )]
    ConfigMismatch {
        /// The folder.
        dir: PathBuf,
        /// The folder's configuration hash.
        found: String,
        /// The folder's model version.
        found_model: u32,
        /// This sweep's configuration hash.
        expected: String,
        /// This build's model version.
        expected_model: u32,
    },
    /// The journal cannot be used.
    #[error(transparent)]
    Journal(#[from] JournalError),
}
