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
mod atomic;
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

// The API `tuftsweep run` uses.
pub use aggregate::{summarise, PointSummary};
pub use measured::{compare, read_measured, Axis, Comparison};

/// Everything the results writers need from a finished (or stopped) sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResults {
    /// A title for the report, e.g. the sweep file's name.
    pub title: String,
    /// The resolved sweep configuration as TOML, shown in `report.md`.
    pub config_toml: String,
    /// The configuration's hash, as stored in the run directory.
    pub config_hash: String,
    /// The parameter points; [`CaseRow::point`] indexes this.
    pub points: Vec<PointInfo>,
    /// The cases, in case-key order (the order of every reduction).
    pub cases: Vec<CaseRow>,
    /// Measured W to compare against (`--measured`), if given.
    pub measured: Option<Vec<Measured>>,
    /// Wall time of the run, s (report only).
    pub wall_seconds: f64,
    /// Worker processes (report only).
    pub workers: usize,
}

/// One parameter point of the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct PointInfo {
    /// Taker-in speed, rpm.
    pub speed_rpm: f64,
    /// Gauge, thou.
    pub gauge_thou: f64,
    /// The series the point belongs to (e.g. `speed`, `gauge`); empty for grid points.
    pub series: Vec<String>,
}

/// One case's outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseRow {
    /// The case key (16 hex digits).
    pub key: String,
    /// Index into [`RunResults::points`].
    pub point: u32,
    /// Tuft index.
    pub tuft: u32,
    /// Layer index.
    pub layer: u32,
    /// `done` or `failed`.
    pub status: String,
    /// Why the case failed (after its last attempt); `None` when done.
    pub failure: Option<String>,
    /// W, % (meaningless for a failed case).
    pub w_percent: f64,
    /// Whether the case needed dynamics (the layer was carded).
    pub carded: bool,
    /// Why the simulation ended.
    pub reason: String,
    /// Time of the (last) attempt, s.
    pub seconds: f64,
    /// The worker that ran it.
    pub worker: u32,
    /// Attempts made (1 when it succeeded first time).
    pub attempts: u32,
    /// LCP solves.
    pub solves: u64,
    /// FB Newton iterations, summed.
    pub newton_iterations: u64,
    /// PGS sweeps, summed.
    pub pgs_sweeps: u64,
    /// Solves answered by a fall-back method.
    pub fallbacks: u64,
    /// Solves that did not converge.
    pub not_converged: u64,
    /// Worst natural-map error of a returned LCP answer.
    pub worst_error: f64,
    /// Deepest contact overlap, as a fraction of the fibre diameter.
    pub penetration: f64,
    /// Largest distance of a gripped point from the feed's path, mm.
    pub grip_error: f64,
    /// Largest distance of a carded point from its tooth's path, mm.
    pub card_error: f64,
    /// The invariants a finished case broke, `; `-separated; empty when they held. Such a case
    /// counts in W and is listed as broken.
    pub broken: String,
}

impl CaseRow {
    /// Whether the case finished (and so counts in the W statistics).
    pub fn is_done(&self) -> bool {
        self.status == STATUS_DONE
    }

    /// Whether the case finished and broke an invariant.
    pub fn is_broken(&self) -> bool {
        self.is_done() && !self.broken.is_empty()
    }
}

/// [`CaseRow::status`] of a finished case.
pub const STATUS_DONE: &str = "done";
/// [`CaseRow::status`] of a case that failed on every attempt.
pub const STATUS_FAILED: &str = "failed";

/// One measured value of W.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    /// Taker-in speed, rpm.
    pub speed_rpm: f64,
    /// Gauge, thou.
    pub gauge_thou: f64,
    /// Measured W, %.
    pub w_percent: f64,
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
    atomic::write(&dir.join(files::CASES_CSV), &cases_csv::render(run)?)?;
    atomic::write(&dir.join(files::SUMMARY_CSV), &summary_csv::render(&points)?)?;
    atomic::write(&dir.join(files::SUMMARY_JSON), summary_json::render(run, &points, comparison.as_ref())?.as_bytes())?;
    let measured = run.measured.as_deref();
    atomic::write(&dir.join(files::W_VS_SPEED_SVG), plots::render(Axis::Speed, &points, measured)?.as_bytes())?;
    atomic::write(&dir.join(files::W_VS_GAUGE_SVG), plots::render(Axis::Gauge, &points, measured)?.as_bytes())?;
    atomic::write(&dir.join(files::REPORT_MD), report_md::render(run, &points, comparison.as_ref()).as_bytes())?;
    Ok(())
}

/// A float as written into the summaries: Rust's shortest round-trip form (deterministic), empty
/// when undefined.
fn fmt_opt(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}
