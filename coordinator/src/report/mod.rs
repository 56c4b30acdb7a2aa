//! The sweep's results, written into the run's directory from a [`RunResults`]:
//!
//! - `cases.csv` ([`cases_csv`]): one row per case;
//! - `summary.csv`, `summary.json` ([`summary_csv`], [`summary_json`]): one row per parameter
//!   point, aggregated by [`aggregate`] in the order the cases are given (case-key order), so
//!   they are bit-identical whatever the worker count or the order of completion; nothing about
//!   timing or workers goes into them;
//! - error statistics against a measured file ([`measured`]), into `summary.json` and the report;
//! - `report.md` ([`report_md`]) with the plots `w_vs_speed.svg` and `w_vs_gauge.svg` ([`plots`]).
//!
//! Every file is written atomically (a temporary file in the same directory, then a rename), so
//! a crash leaves either the old file or the new one.

mod aggregate;
mod cases_csv;
mod measured;
mod plots;
mod report_md;
mod summary_csv;
mod summary_json;
#[cfg(test)]
mod tests;

use std::path::Path;

use anyhow::Context;
pub use shared::config::Point;
pub use shared::sweep::CaseRecord;

// The API `tuftsweep run` uses.
pub use aggregate::{summarise, PointSummary};
pub use measured::{compare, read_measured, Axis, Comparison};

/// Writes one result file atomically (`shared::files::write_atomic`), naming it on failure.
fn write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    shared::files::write_atomic(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Everything the results writers need from a finished (or stopped) sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResults {
    /// A title for the report, e.g. the sweep file's name.
    pub title: String,
    /// The resolved sweep configuration as TOML, shown in `report.md`.
    pub config_toml: String,
    /// The configuration's hash, as stored in the run directory.
    pub config_hash: String,
    /// The parameter points; [`CaseRecord::point`] indexes this.
    pub points: Vec<PointInfo>,
    /// The cases as the journal holds them, in case-key order (the order of every reduction).
    pub cases: Vec<CaseRecord>,
    /// Measured W to compare against (`--measured`), if given.
    pub measured: Option<Vec<Measured>>,
    /// How the results were made (report only).
    pub origin: Origin,
}

/// How a sweep's results were made, for `report.md` (nothing else depends on it).
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// One run: its wall time and worker processes.
    Run {
        /// Wall time, s.
        wall_seconds: f64,
        /// Worker processes.
        workers: usize,
    },
    /// `tuftsweep merge` of a split sweep's shards.
    Merge {
        /// How many shards.
        shards: u32,
        /// Per shard (`I/N`) the keys of the cases its journal does not hold yet (`--partial`).
        missing: Vec<(String, Vec<String>)>,
    },
}

/// One parameter point of the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct PointInfo {
    /// The point (speed, gauge).
    pub at: Point,
    /// The series the point belongs to, in the sweep's order (`speed`, `gauge`; `grid` for a
    /// grid's points). A point of no series (made in code) is compared as [`measured::ALL_GROUP`].
    pub series: Vec<String>,
}

/// One measured value of W.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    /// The point it was measured at.
    pub at: Point,
    /// Measured W, %.
    pub w_percent: f64,
    /// Its standard deviation (the optional column `sd`), pp.
    pub sd: Option<f64>,
}

/// The names of the files [`write_all`] writes.
pub mod files {
    /// One row per case.
    pub const CASES_CSV: &str = "cases.csv";
    /// One row per point.
    pub const SUMMARY_CSV: &str = "summary.csv";
    /// One object per point, the per-layer curves, the measured comparison.
    pub const SUMMARY_JSON: &str = "summary.json";
    /// The human-readable report.
    pub const REPORT_MD: &str = "report.md";
    /// W against speed.
    pub const W_VS_SPEED_SVG: &str = "w_vs_speed.svg";
    /// W against gauge.
    pub const W_VS_GAUGE_SVG: &str = "w_vs_gauge.svg";
}

/// Writes every result file into `dir` (created if missing), each atomically: `cases.csv`,
/// `summary.csv`, `summary.json`, the two plots, then `report.md`.
pub fn write_all(dir: &Path, run: &RunResults) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let points = summarise(run)?;
    let comparison = run.measured.as_deref().map(|m| compare(&points, m));
    write(&dir.join(files::CASES_CSV), &cases_csv::render(run)?)?;
    write(&dir.join(files::SUMMARY_CSV), &summary_csv::render(&points)?)?;
    write(&dir.join(files::SUMMARY_JSON), summary_json::render(run, &points, comparison.as_ref())?.as_bytes())?;
    let measured = run.measured.as_deref();
    write(&dir.join(files::W_VS_SPEED_SVG), plots::render(Axis::Speed, &points, measured)?.as_bytes())?;
    write(&dir.join(files::W_VS_GAUGE_SVG), plots::render(Axis::Gauge, &points, measured)?.as_bytes())?;
    write(&dir.join(files::REPORT_MD), report_md::render(run, &points, comparison.as_ref()).as_bytes())?;
    Ok(())
}

/// A float as written into the summaries: Rust's shortest round-trip form (deterministic), empty
/// when undefined.
fn fmt_opt(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}
