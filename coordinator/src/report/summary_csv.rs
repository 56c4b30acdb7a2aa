//! `summary.csv`: one row per parameter point. Floats in shortest round-trip form, empty when
//! undefined; a point's series joined with `;`.

use super::{fmt_opt, PointSummary};

/// The columns of `summary.csv`.
pub(super) const HEADER: [&str; 14] = [
    "speed_rpm",
    "gauge_thou",
    "series",
    "cases",
    "failed",
    "carded",
    "broken",
    "mean_w",
    "sd_w",
    "se_w",
    "ci95_low",
    "ci95_high",
    "tufts",
    "se_w_tufts",
];

/// Renders `summary.csv`.
pub(super) fn render(points: &[PointSummary]) -> anyhow::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(HEADER)?;
    for p in points {
        w.write_record([
            p.point.at.speed_rpm.to_string(),
            p.point.at.gauge_thou.to_string(),
            p.point.series.join(";"),
            p.cases.to_string(),
            p.failed.to_string(),
            p.carded.to_string(),
            p.broken.to_string(),
            fmt_opt(p.w.mean),
            fmt_opt(p.w.sd),
            fmt_opt(p.w.se),
            fmt_opt(p.w.ci95_low),
            fmt_opt(p.w.ci95_high),
            p.tufts.to_string(),
            fmt_opt(p.se_tufts),
        ])?;
    }
    w.into_inner().map_err(|e| anyhow::anyhow!("summary.csv: {}", e.error()))
}
