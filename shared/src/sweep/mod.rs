//! The sweep as plain library code (no IPC, no processes): the sweep file, its plan of points
//! and cases with their keys, the journal record of a finished case, and the run folder.
//!
//! - `spec` — [`SweepSpec`]: the TOML sweep file (series, grid, `[config]` overrides), the
//!   embedded default (the paper's two series, [`DEFAULT_SWEEP_TOML`] = `sweeps/paper.toml`);
//! - `key` — [`CaseKey`]: a stable hash of the model version, a case's resolved configuration,
//!   its tuft seed and its layer;
//! - `plan` — [`SweepPlan`]: distinct points, series, cases sorted by key, the configuration
//!   hash, the dry-run listing;
//! - `record` — [`CaseRecord`]: what the journal keeps of a finished case (its summary, where it
//!   sits, attempts and worker);
//! - `run_dir` — [`RunDir`]: `DIR/sweep.toml`, `DIR/manifest.json`, `DIR/journal.bin`; a split
//!   sweep's folder and its shards' folders `DIR/shards/I-of-N`;
//! - `shard` — [`Shard`]: the deterministic, balanced part `I/N` of a plan's cases;
//! - `error` — [`SweepError`].

mod error;
mod key;
mod plan;
mod record;
mod run_dir;
mod shard;
mod spec;

pub use error::SweepError;
pub use key::{fnv1a64, CaseKey, ParseKeyError};
pub use plan::{CasePlan, PointPlan, SeriesPlan, SweepPlan, Varies, DRY_RUN_HEADER};
pub use record::CaseRecord;
pub use run_dir::{shard_dir, FolderKind, Manifest, RunDir, Split, JOURNAL_FILE, MANIFEST_FILE, SHARDS_DIR, SPEC_FILE};
pub use shard::{Shard, ShardError};
pub use spec::{GridSpec, SeriesSpec, SweepSpec, DEFAULT_SWEEP_NAME, DEFAULT_SWEEP_TOML, GRID};
