//! `cases.csv`: one row per case, in case-key order.

use super::{RunResults, STATUS_DONE};

/// The columns of `cases.csv`.
pub(super) const HEADER: [&str; 24] = [
    "key",
    "speed_rpm",
    "gauge_thou",
    "tuft",
    "layer",
    "status",
    "w_percent",
    "carded",
    "reason",
    "solves",
    "newton_iterations",
    "pgs_sweeps",
    "fallbacks",
    "not_converged",
    "worst_error",
    "penetration_df",
    "grip_error_mm",
    "card_error_mm",
    "broken",
    "seconds",
    "worker",
    "attempts",
    "failure",
    "point",
];

/// A finite float in shortest round-trip form; empty otherwise.
fn num(x: f64) -> String {
    if x.is_finite() {
        x.to_string()
    } else {
        String::new()
    }
}

/// Renders `cases.csv`. W is left empty for a failed case.
pub(super) fn render(run: &RunResults) -> anyhow::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(HEADER)?;
    for c in &run.cases {
        let Some(p) = run.points.get(c.point as usize) else {
            anyhow::bail!("case {} names point {}, but the sweep has {} points", c.key, c.point, run.points.len());
        };
        let done = c.status == STATUS_DONE;
        w.write_record([
            c.key.clone(),
            num(p.speed_rpm),
            num(p.gauge_thou),
            c.tuft.to_string(),
            c.layer.to_string(),
            c.status.clone(),
            if done { num(c.w_percent) } else { String::new() },
            c.carded.to_string(),
            c.reason.clone(),
            c.solves.to_string(),
            c.newton_iterations.to_string(),
            c.pgs_sweeps.to_string(),
            c.fallbacks.to_string(),
            c.not_converged.to_string(),
            num(c.worst_error),
            num(c.penetration),
            num(c.grip_error),
            num(c.card_error),
            c.broken.clone(),
            num(c.seconds),
            c.worker.to_string(),
            c.attempts.to_string(),
            c.failure.clone().unwrap_or_default(),
            c.point.to_string(),
        ])?;
    }
    w.into_inner().map_err(|e| anyhow::anyhow!("cases.csv: {}", e.error()))
}
