//! `summary.json`: the points (as in `summary.csv`, plus the per-layer mean W curve as
//! `[layer, mean_w, n]` triples), and, with measured data, the comparison per series under
//! `measured` (series name → statistics) with the rows left out under `measured_unmatched`.
//! Floats are serde_json's shortest round-trip form; undefined values are `null`. Nothing about
//! timing or workers, so the file is identical across worker counts.

use std::collections::BTreeMap;

use serde::Serialize;

use super::{Comparison, Measured, Point, PointSummary, RunResults};

#[derive(Serialize)]
struct Json<'a> {
    title: &'a str,
    config_hash: &'a str,
    points: Vec<PointJson<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    measured: Option<BTreeMap<&'a str, SeriesJson>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    measured_unmatched: Option<Vec<UnmatchedJson>>,
}

#[derive(Serialize)]
struct PointJson<'a> {
    #[serde(flatten)]
    at: Point,
    series: &'a [String],
    cases: usize,
    failed: usize,
    carded: usize,
    broken: usize,
    mean_w: Option<f64>,
    sd_w: Option<f64>,
    se_w: Option<f64>,
    ci95_low: Option<f64>,
    ci95_high: Option<f64>,
    tufts: usize,
    se_w_tufts: Option<f64>,
    /// `[layer, mean_w, n]`.
    layers: Vec<(u32, f64, usize)>,
}

#[derive(Serialize)]
struct LargestJson {
    #[serde(flatten)]
    at: Point,
    simulated: f64,
    measured: f64,
    /// simulated − measured, percentage points.
    deviation_pp: f64,
}

#[derive(Serialize)]
struct SeriesJson {
    axis: &'static str,
    n: usize,
    pearson_r: Option<f64>,
    pearson_p: Option<f64>,
    spearman_rho: Option<f64>,
    mae_pp: Option<f64>,
    relative_mae: Option<f64>,
    rmse_pp: Option<f64>,
    largest_deviation: Option<LargestJson>,
    /// `[speed_rpm, gauge_thou, simulated, measured]`.
    pairs: Vec<(f64, f64, f64, f64)>,
}

#[derive(Serialize)]
struct UnmatchedJson {
    #[serde(flatten)]
    at: Point,
    w_percent: f64,
    reason: &'static str,
}

/// Renders `summary.json` (pretty-printed, with a final newline).
pub(super) fn render(
    run: &RunResults,
    points: &[PointSummary],
    comparison: Option<&Comparison>,
) -> anyhow::Result<String> {
    let json = Json {
        title: &run.title,
        config_hash: &run.config_hash,
        points: points
            .iter()
            .map(|p| PointJson {
                at: p.point.at,
                series: &p.point.series,
                cases: p.cases,
                failed: p.failed,
                carded: p.carded,
                broken: p.broken,
                mean_w: p.w.mean,
                sd_w: p.w.sd,
                se_w: p.w.se,
                ci95_low: p.w.ci95_low,
                ci95_high: p.w.ci95_high,
                tufts: p.tufts,
                se_w_tufts: p.se_tufts,
                layers: p.layers.iter().map(|l| (l.layer, l.mean_w, l.n)).collect(),
            })
            .collect(),
        measured: comparison.map(|c| {
            c.series
                .iter()
                .map(|s| {
                    let d = s.deviations.as_ref();
                    let largest = d.and_then(|d| s.pairs.get(d.largest.index).map(|p| (p, d.largest.deviation)));
                    let json = SeriesJson {
                        axis: s.axis.name(),
                        n: s.pairs.len(),
                        pearson_r: s.pearson.map(|p| p.r),
                        pearson_p: s.pearson.map(|p| p.p),
                        spearman_rho: s.spearman,
                        mae_pp: d.map(|d| d.mae),
                        relative_mae: d.and_then(|d| d.relative_mae),
                        rmse_pp: d.map(|d| d.rmse),
                        largest_deviation: largest.map(|(p, dev)| LargestJson {
                            at: p.at,
                            simulated: p.simulated,
                            measured: p.measured,
                            deviation_pp: dev,
                        }),
                        pairs: s
                            .pairs
                            .iter()
                            .map(|p| (p.at.speed_rpm, p.at.gauge_thou, p.simulated, p.measured))
                            .collect(),
                    };
                    (s.name.as_str(), json)
                })
                .collect()
        }),
        measured_unmatched: comparison.map(|c| {
            c.unmatched
                .iter()
                .map(|u| {
                    let Measured { at, w_percent, .. } = u.measured;
                    UnmatchedJson { at, w_percent, reason: u.reason }
                })
                .collect()
        }),
    };
    let mut text = serde_json::to_string_pretty(&json)?;
    text.push('\n');
    Ok(text)
}
