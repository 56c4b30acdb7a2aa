//! `tuftsweep bench work-precision`: a fixed, seeded sample of carded cases across the paper's
//! points, run at the reference fidelity and at each rung of the ladder (`rungs`), in-process
//! on threads; per rung the time and the error of W against the reference (`output` writes the
//! CSV, the report and the plot).
//!
//! The error of a rung is paired: the same cases (point, tuft, layer) at both fidelities, so the
//! error of a point's mean W is the mean of the per-case differences there, and its standard
//! error is theirs. W of one case is chaotic (a small change moves it by tens of points), so a
//! point's error is only resolved to about sd / √(cases at the point): the report gives it.

mod output;
pub mod rungs;

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::Context;
use shared::config::{CaseConfig, Point};
use shared::rng::Rng;
use shared::sim::{below_gauge, run_case};
use shared::stats::quantile_sorted;
use shared::sweep::SweepSpec;
use shared::tuft::Tuft;

use crate::input::{bad, config_name, load_config, make_tuft};
use rungs::{Rung, DEFAULT, REFERENCE};

/// What `bench work-precision` was asked.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Cases in the sample.
    pub cases: usize,
    /// The output folder.
    pub out: PathBuf,
    /// Threads.
    pub threads: usize,
    /// The base configuration (TOML); the defaults otherwise.
    pub config: Option<PathBuf>,
    /// Only these rungs (and the reference and the default).
    pub rungs: Option<Vec<String>>,
    /// The sample's seed.
    pub seed: u64,
}

/// One sampled case: the point, the tuft, the layer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// The point (speed, gauge).
    pub at: Point,
    /// Tuft index.
    pub tuft: u32,
    /// Layer.
    pub layer: u32,
}

/// What one case gave at one rung.
#[derive(Clone, Copy, Debug, Default)]
pub struct Run {
    /// W, %.
    pub w: f64,
    /// Wall time, s.
    pub seconds: f64,
    /// Worst natural-map error of a returned answer.
    pub worst_error: f64,
    /// Solves answered by a fall-back.
    pub fallbacks: u64,
    /// Solves not converged.
    pub not_converged: u64,
}

/// One row of the study.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The rung's name.
    pub rung: String,
    /// What it changes.
    pub change: String,
    /// True for the shipped default.
    pub default: bool,
    /// Cases.
    pub cases: usize,
    /// Median time per case, s.
    pub median_seconds: f64,
    /// Total time, s.
    pub total_seconds: f64,
    /// Largest |error of a point's mean W|, percentage points.
    pub point_error_pp: f64,
    /// The standard error of that point's error, pp (`None` with one case at the point).
    pub point_error_se_pp: Option<f64>,
    /// RMS of the per-case errors of W, pp.
    pub case_rms_error_pp: f64,
    /// The mean of every per-case error (all points pooled), pp, and its standard error.
    pub mean_error_pp: f64,
    /// The standard error of `mean_error_pp` (`None` with one case).
    pub mean_error_se_pp: Option<f64>,
    /// Pearson r between the rung's W and the reference's over the cases (`None` when either is
    /// constant): near 1, the rung follows the reference case by case; near 0, a case's W is
    /// decorrelated by the change (chaos), and only means over many cases compare.
    pub w_correlation: Option<f64>,
    /// The solver's worst error over the rung's cases.
    pub solver_worst_error: f64,
    /// Fall-backs, summed.
    pub fallbacks: u64,
    /// Solves not converged, summed.
    pub not_converged: u64,
    /// On the Pareto front of (total time, point error).
    pub pareto: bool,
}

/// The paper's points (the embedded default sweep's).
fn paper_points() -> anyhow::Result<Vec<Point>> {
    let plan = SweepSpec::default_sweep().plan(Some(1), Some(1)).context("planning the default sweep")?;
    Ok(plan.points.iter().map(|p| p.at).collect())
}

/// `n` carded cases, spread evenly over the points (case i at point i mod points), each a seeded
/// draw of a tuft and a layer above the gauge, distinct while the point has cases left (a draw
/// that keeps meeting taken cases is kept after 64 tries). A point with no layer above the gauge
/// gives none.
pub fn sample(base: &CaseConfig, points: &[Point], n: usize, seed: u64) -> anyhow::Result<Vec<Sample>> {
    let mut rng = Rng::new(seed);
    let mut seen = BTreeSet::new();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let at = points[i % points.len()];
        let cfg = base
            .at(at)
            .map_err(|e| bad(format!("the configuration at {} rpm, {} thou: {e}", at.speed_rpm, at.gauge_thou)))?;
        let layers: Vec<u32> = (1..=cfg.machine.layers).filter(|&k| !below_gauge(&cfg, k)).collect();
        if layers.is_empty() || cfg.tuft.tufts == 0 {
            continue;
        }
        let choices = layers.len() * cfg.tuft.tufts as usize;
        let mut draw = Sample { at, tuft: 0, layer: 0 };
        for _ in 0..64 {
            draw.tuft = rng.below(cfg.tuft.tufts as usize) as u32;
            draw.layer = layers[rng.below(layers.len())];
            let key = (i % points.len(), draw.tuft, draw.layer);
            if seen.insert(key) || seen.iter().filter(|k| k.0 == key.0).count() >= choices {
                break;
            }
        }
        out.push(draw);
    }
    Ok(out)
}

/// Each rung's configuration at each sampled case's point, validated: `[rung][sample]`. A rung
/// that takes the base configuration out of a range is bad input, named.
fn rung_configs(rungs: &[Rung], base: &CaseConfig, samples: &[Sample]) -> anyhow::Result<Vec<Vec<CaseConfig>>> {
    rungs
        .iter()
        .map(|rung| {
            let mut cfg = base.clone();
            (rung.apply)(&mut cfg);
            samples
                .iter()
                .map(|s| cfg.at(s.at).map_err(|e| bad(format!("the rung {} ({}): {e}", rung.name, rung.change))))
                .collect()
        })
        .collect()
}

/// Runs every (rung, case) on `threads` threads, the reference's first (the longest); results
/// per rung, in sample order.
fn run_all(
    rungs: &[Rung],
    configs: &[Vec<CaseConfig>],
    samples: &[Sample],
    tufts: &BTreeMap<u32, Tuft>,
    threads: usize,
) -> Vec<Vec<Run>> {
    let jobs: Vec<(usize, usize)> = (0..rungs.len()).flat_map(|r| (0..samples.len()).map(move |s| (r, s))).collect();
    let done = AtomicUsize::new(0);
    let runs = crate::parallel::map(jobs.len(), threads, |i| {
        let (r, s) = jobs[i];
        let c = samples[s];
        let result = run_case(&configs[r][s], &tufts[&c.tuft], c.layer, false);
        let run = Run {
            w: result.w_percent,
            seconds: result.seconds,
            worst_error: result.solver.worst_error,
            fallbacks: result.solver.fallbacks,
            not_converged: result.solver.not_converged,
        };
        let n = done.fetch_add(1, Ordering::Relaxed) + 1;
        tracing::info!(
            done = n,
            of = jobs.len(),
            rung = rungs[r].name,
            speed = c.at.speed_rpm,
            gauge = c.at.gauge_thou,
            tuft = c.tuft,
            layer = c.layer,
            w = run.w,
            seconds = format!("{:.2}", run.seconds),
            "case"
        );
        run
    });
    // Jobs are rung-major: one chunk of samples per rung.
    runs.chunks(samples.len().max(1)).map(<[Run]>::to_vec).collect()
}

/// One rung's runs against a baseline's, case by case (W differences in pp).
pub struct Paired {
    /// Per case, the rung's W less the baseline's.
    pub diffs: Vec<f64>,
    /// RMS of `diffs`.
    pub rms: f64,
    /// Mean and standard error of `diffs`.
    pub mean: shared::stats::Summary,
    /// Pearson r of the two W columns (`None` when either is constant).
    pub r: Option<f64>,
}

impl Paired {
    /// `runs` against `baseline`, case by case.
    pub fn of(runs: &[Run], baseline: &[Run]) -> Self {
        let diffs: Vec<f64> = runs.iter().zip(baseline).map(|(a, b)| a.w - b.w).collect();
        let rms = (diffs.iter().map(|d| d * d).sum::<f64>() / diffs.len().max(1) as f64).sqrt();
        let (w, w_base): (Vec<f64>, Vec<f64>) = runs.iter().zip(baseline).map(|(a, b)| (a.w, b.w)).unzip();
        let mean = shared::stats::Summary::of(&diffs);
        Self { rms, mean, r: shared::stats::pearson(&w, &w_base).map(|p| p.r), diffs }
    }
}

/// The rows: each rung against the reference (the first rung), with the Pareto front marked.
pub fn rows(rungs: &[Rung], samples: &[Sample], runs: &[Vec<Run>]) -> Vec<Row> {
    let reference = &runs[0];
    let mut rows: Vec<Row> = rungs
        .iter()
        .zip(runs)
        .map(|(rung, rs)| {
            let paired = Paired::of(rs, reference);
            let diffs = &paired.diffs;
            // Per point: the mean of the per-case differences and its standard error.
            let mut by_point: Vec<(Point, Vec<f64>)> = Vec::new();
            for (s, d) in samples.iter().zip(diffs) {
                let p = s.at;
                match by_point.iter_mut().find(|(q, _)| *q == p) {
                    Some((_, v)) => v.push(*d),
                    None => by_point.push((p, vec![*d])),
                }
            }
            let (point_error, point_se) = by_point
                .iter()
                .map(|(_, v)| {
                    let s = shared::stats::Summary::of(v);
                    (s.mean.unwrap_or(0.0).abs(), s.se)
                })
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .unwrap_or((0.0, None));
            let mut seconds: Vec<f64> = rs.iter().map(|r| r.seconds).collect();
            seconds.sort_by(f64::total_cmp);
            Row {
                rung: rung.name.to_owned(),
                change: rung.change.to_owned(),
                default: rung.name == DEFAULT,
                cases: rs.len(),
                median_seconds: quantile_sorted(&seconds, 0.5).unwrap_or(0.0),
                total_seconds: seconds.iter().sum(),
                point_error_pp: point_error,
                point_error_se_pp: point_se,
                case_rms_error_pp: paired.rms,
                mean_error_pp: paired.mean.mean.unwrap_or(0.0),
                mean_error_se_pp: paired.mean.se,
                w_correlation: paired.r,
                solver_worst_error: rs.iter().map(|r| r.worst_error).fold(0.0, f64::max),
                fallbacks: rs.iter().map(|r| r.fallbacks).sum(),
                not_converged: rs.iter().map(|r| r.not_converged).sum(),
                pareto: false,
            }
        })
        .collect();
    let dominated = |a: &Row, b: &Row| {
        b.total_seconds <= a.total_seconds
            && b.point_error_pp <= a.point_error_pp
            && (b.total_seconds < a.total_seconds || b.point_error_pp < a.point_error_pp)
    };
    let front: Vec<bool> = rows.iter().map(|a| !rows.iter().any(|b| dominated(a, b))).collect();
    for (row, on) in rows.iter_mut().zip(front) {
        row.pareto = on;
    }
    rows
}

/// `tuftsweep bench work-precision`.
pub fn run(plan: &Plan) -> anyhow::Result<()> {
    let start = Instant::now();
    let base = load_config(plan.config.as_deref())?;
    let rungs = rungs::select(plan.rungs.as_deref()).map_err(bad)?;
    crate::input::output_folder(&plan.out, "--out")?;
    if plan.cases == 0 {
        return Err(bad("--cases: expected at least 1, found 0".to_owned()));
    }
    debug_assert_eq!(rungs[0].name, REFERENCE);
    let points = paper_points()?;
    let samples = sample(&base, &points, plan.cases, plan.seed)?;
    if samples.is_empty() {
        return Err(bad("the configuration has no layer above the gauge at any of the paper's points".to_owned()));
    }
    let mut tufts = BTreeMap::new();
    for s in &samples {
        if let std::collections::btree_map::Entry::Vacant(e) = tufts.entry(s.tuft) {
            e.insert(make_tuft(&base, s.tuft, &config_name(plan.config.as_deref()))?);
        }
    }
    let configs = rung_configs(&rungs, &base, &samples)?;
    let runs = run_all(&rungs, &configs, &samples, &tufts, plan.threads);
    let rows = rows(&rungs, &samples, &runs);
    output::write_all(&plan.out, &rows, &samples, &runs, &rungs, start.elapsed().as_secs_f64())?;
    let mut stdout = std::io::stdout().lock();
    let floor = output::chaos_floor(&rungs, &runs).unwrap_or_default();
    write!(stdout, "{}{}{floor}", output::table(&rows), output::verdict(&rows))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sample_is_seeded_distinct_carded_and_spread_over_the_points() {
        let base = CaseConfig::default();
        let points = paper_points().expect("the default sweep plans");
        assert_eq!(points.len(), 9);
        let a = sample(&base, &points, 36, 1).unwrap();
        assert_eq!(a, sample(&base, &points, 36, 1).unwrap(), "same seed, same sample");
        assert_ne!(a, sample(&base, &points, 36, 2).unwrap());
        assert_eq!(a.len(), 36);
        for (i, s) in a.iter().enumerate() {
            assert_eq!(s.at, points[i % 9]);
            assert!(!below_gauge(&base.at(s.at).unwrap(), s.layer), "{s:?} is below the gauge");
        }
        let keys: BTreeSet<(u64, u64, u32, u32)> =
            a.iter().map(|s| (s.at.speed_rpm.to_bits(), s.at.gauge_thou.to_bits(), s.tuft, s.layer)).collect();
        assert_eq!(keys.len(), 36, "distinct");
    }
}
