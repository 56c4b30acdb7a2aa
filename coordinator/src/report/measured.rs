//! Measured W (`--measured FILE.csv`): reading the file and comparing it with the simulated
//! points, per series.
//!
//! The file has a header naming the columns `speed_rpm`, `gauge_thou` and `w_percent` in any
//! order, and optionally `sd`, the measurement's standard deviation in pp (other columns are
//! ignored; `#` starts a comment line). A measured row matches the
//! simulated point with the same speed and gauge (within [`MATCH_TOL`]). Each series of the
//! sweep is compared over its matched rows (one pair per measured row, so replicate measurements
//! each count): Pearson r and p, Spearman ρ, MAE, relative MAE, RMSE, largest deviation. Points in
//! no series form the group [`ALL_GROUP`].

use std::path::{Path, PathBuf};

use shared::stats::{deviations, pearson, spearman, Deviations, Pearson};

use super::{Measured, Point, PointSummary};

/// Two speeds (rpm) or gauges (thou) closer than this are the same.
pub const MATCH_TOL: f64 = 1e-9;

/// The comparison group of points that belong to no series (a grid).
pub const ALL_GROUP: &str = "all";

/// The columns the measured file must have.
const COLUMNS: [&str; 3] = ["speed_rpm", "gauge_thou", "w_percent"];

/// Why a measured file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum MeasuredError {
    /// The file could not be opened or read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The header lacks a required column.
    #[error(
        "{file}:{line}: the header has no column `{column}` (expected the columns speed_rpm, gauge_thou, w_percent)"
    )]
    MissingColumn {
        /// The file.
        file: PathBuf,
        /// The header's line.
        line: u64,
        /// The missing column.
        column: &'static str,
    },
    /// A value is not a number, or not in its range.
    #[error("{file}:{line}: column `{column}`: expected {expected}, found `{found}`")]
    BadValue {
        /// The file.
        file: PathBuf,
        /// The 1-based line.
        line: u64,
        /// The column.
        column: &'static str,
        /// What the column holds.
        expected: &'static str,
        /// The offending text.
        found: String,
    },
    /// The CSV structure is broken (e.g. a row with a different number of fields).
    #[error("{file}:{line}: {message}")]
    Malformed {
        /// The file.
        file: PathBuf,
        /// The 1-based line (0 when unknown).
        line: u64,
        /// What the CSV reader found.
        message: String,
    },
    /// The file has a header but no rows.
    #[error("{file}: no measured rows (expected at least one line after the header)")]
    Empty {
        /// The file.
        file: PathBuf,
    },
}

fn malformed(file: &Path, e: &csv::Error) -> MeasuredError {
    let line = e.position().map_or(0, csv::Position::line);
    let message = match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            format!("expected {expected_len} fields as in the header, found {len}")
        }
        _ => e.to_string(),
    };
    MeasuredError::Malformed { file: file.to_path_buf(), line, message }
}

/// The largest measured file read, bytes (a few lines per parameter point).
const MAX_FILE_BYTES: u64 = 16 << 20;

/// Reads a measured file (see the module documentation).
pub fn read_measured(path: &Path) -> Result<Vec<Measured>, MeasuredError> {
    let text = shared::files::read_text(path, MAX_FILE_BYTES)
        .map_err(|source| MeasuredError::Io { file: path.to_path_buf(), source })?;
    let mut rdr = csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(text.as_bytes());
    let header = rdr.headers().map_err(|e| malformed(path, &e))?.clone();
    let header_line = rdr.position().line().saturating_sub(1).max(1);
    let mut idx = [0usize; 3];
    for (slot, column) in idx.iter_mut().zip(COLUMNS) {
        *slot = header.iter().position(|h| h.eq_ignore_ascii_case(column)).ok_or(MeasuredError::MissingColumn {
            file: path.to_path_buf(),
            line: header_line,
            column,
        })?;
    }
    let sd_col = header.iter().position(|h| h.eq_ignore_ascii_case("sd"));
    let mut out = Vec::new();
    for record in rdr.records() {
        let record = record.map_err(|e| malformed(path, &e))?;
        let line = record.position().map_or(0, csv::Position::line);
        let mut v = [0.0; 3];
        for ((value, &i), column) in v.iter_mut().zip(&idx).zip(COLUMNS) {
            let text = record.get(i).unwrap_or("");
            let (expected, ok): (&'static str, fn(f64) -> bool) = if column == "w_percent" {
                ("a percentage in 0..=100", |x| (0.0..=100.0).contains(&x))
            } else {
                ("a positive number", |x| x > 0.0 && x.is_finite())
            };
            *value = text.parse::<f64>().ok().filter(|&x| ok(x)).ok_or_else(|| MeasuredError::BadValue {
                file: path.to_path_buf(),
                line,
                column,
                expected,
                found: text.to_string(),
            })?;
        }
        let sd = match sd_col.map(|i| record.get(i).unwrap_or("")) {
            None | Some("") => None,
            Some(text) => Some(text.parse::<f64>().ok().filter(|x| *x > 0.0 && x.is_finite()).ok_or_else(|| {
                MeasuredError::BadValue {
                    file: path.to_path_buf(),
                    line,
                    column: "sd",
                    expected: "a positive number of pp (or nothing)",
                    found: text.to_string(),
                }
            })?),
        };
        out.push(Measured { at: Point::new(v[0], v[1]), w_percent: v[2], sd });
    }
    if out.is_empty() {
        return Err(MeasuredError::Empty { file: path.to_path_buf() });
    }
    Ok(out)
}

/// Which parameter a series varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    /// Speed varies, gauge fixed.
    Speed,
    /// Gauge varies, speed fixed.
    Gauge,
    /// Both or neither (a grid, or a single point).
    Mixed,
}

impl Axis {
    /// The axis's name in the outputs.
    pub fn name(self) -> &'static str {
        match self {
            Axis::Speed => "speed",
            Axis::Gauge => "gauge",
            Axis::Mixed => "mixed",
        }
    }

    /// The axis a set of points varies along.
    pub fn of(points: &[&PointSummary]) -> Axis {
        let distinct = |f: fn(&PointSummary) -> f64| {
            let mut v: Vec<f64> = points.iter().map(|p| f(p)).collect();
            v.sort_by(f64::total_cmp);
            v.dedup_by(|a, b| same(*a, *b));
            v.len()
        };
        match (distinct(|p| p.point.at.speed_rpm), distinct(|p| p.point.at.gauge_thou)) {
            (s, 1) if s > 1 => Axis::Speed,
            (1, g) if g > 1 => Axis::Gauge,
            _ => Axis::Mixed,
        }
    }
}

/// Whether two speeds or gauges are the same (within [`MATCH_TOL`]).
pub fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= MATCH_TOL
}

/// One measured row matched with its simulated point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair {
    /// The point.
    pub at: Point,
    /// Simulated mean W, %.
    pub simulated: f64,
    /// Measured W, %.
    pub measured: f64,
}

/// The comparison of one series.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesComparison {
    /// The series name (or [`ALL_GROUP`]).
    pub name: String,
    /// The parameter the series varies.
    pub axis: Axis,
    /// Matched pairs, ordered by speed then gauge (then the file's order).
    pub pairs: Vec<Pair>,
    /// Pearson r and p (n ≥ 3, non-zero variance).
    pub pearson: Option<Pearson>,
    /// Spearman ρ (n ≥ 3, not all tied).
    pub spearman: Option<f64>,
    /// MAE, relative MAE, RMSE, largest deviation (n ≥ 1); the largest's index is into `pairs`.
    pub deviations: Option<Deviations>,
}

/// A measured row that was not compared, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Unmatched {
    /// The row.
    pub measured: Measured,
    /// Why it was left out.
    pub reason: &'static str,
}

/// Every series' comparison and the rows left out.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// Per series, in the order the series first appear among the points.
    pub series: Vec<SeriesComparison>,
    /// Measured rows matching no simulated point with a W.
    pub unmatched: Vec<Unmatched>,
}

/// Compares the measured rows with the simulated points' mean W, per series.
pub fn compare(points: &[PointSummary], measured: &[Measured]) -> Comparison {
    let mut names: Vec<&str> = Vec::new();
    for p in points {
        let groups: Vec<&str> = if p.point.series.is_empty() {
            vec![ALL_GROUP]
        } else {
            p.point.series.iter().map(String::as_str).collect()
        };
        for g in groups {
            if !names.contains(&g) {
                names.push(g);
            }
        }
    }
    let mut unmatched = Vec::new();
    // For each measured row, its point (if any, with a W).
    let mut matched: Vec<(Measured, &PointSummary, f64)> = Vec::new();
    for &m in measured {
        let here = |p: &&PointSummary| {
            same(p.point.at.speed_rpm, m.at.speed_rpm) && same(p.point.at.gauge_thou, m.at.gauge_thou)
        };
        match points.iter().find(here) {
            None => unmatched.push(Unmatched { measured: m, reason: "no simulated point at this speed and gauge" }),
            Some(p) => match p.w.mean {
                None => {
                    unmatched.push(Unmatched { measured: m, reason: "the simulated point has no W (no finished case)" })
                }
                Some(w) => matched.push((m, p, w)),
            },
        }
    }
    let in_group = |p: &PointSummary, name: &str| {
        if p.point.series.is_empty() {
            name == ALL_GROUP
        } else {
            p.point.series.iter().any(|s| s == name)
        }
    };
    let series = names
        .into_iter()
        .map(|name| {
            let members: Vec<&PointSummary> = points.iter().filter(|p| in_group(p, name)).collect();
            let mut pairs: Vec<Pair> = matched
                .iter()
                .filter(|(_, p, _)| in_group(p, name))
                .map(|&(m, p, w)| Pair { at: p.point.at, simulated: w, measured: m.w_percent })
                .collect();
            pairs.sort_by(|a, b| {
                a.at.speed_rpm.total_cmp(&b.at.speed_rpm).then(a.at.gauge_thou.total_cmp(&b.at.gauge_thou))
            });
            let sim: Vec<f64> = pairs.iter().map(|p| p.simulated).collect();
            let meas: Vec<f64> = pairs.iter().map(|p| p.measured).collect();
            SeriesComparison {
                name: name.to_string(),
                axis: Axis::of(&members),
                pearson: pearson(&sim, &meas),
                spearman: spearman(&sim, &meas),
                deviations: deviations(&sim, &meas),
                pairs,
            }
        })
        .collect();
    Comparison { series, unmatched }
}
