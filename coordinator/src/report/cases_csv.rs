//! `cases.csv`: one row per case, in case-key order.

use shared::sim::Reason;

use super::RunResults;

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
            anyhow::bail!("case {} names point {}, but the sweep has {} points", c.key(), c.point, run.points.len());
        };
        let (s, solver, inv) = (&c.summary, &c.summary.solver, &c.summary.invariants);
        w.write_record([
            c.key().to_string(),
            num(p.at.speed_rpm),
            num(p.at.gauge_thou),
            c.tuft.to_string(),
            c.layer.to_string(),
            s.status().name().to_owned(),
            if s.is_done() { num(s.w_percent) } else { String::new() },
            s.carded.to_string(),
            s.reason().map_or("", Reason::name).to_owned(),
            solver.solves.to_string(),
            solver.newton_iterations.to_string(),
            solver.pgs_sweeps.to_string(),
            solver.fallbacks.to_string(),
            solver.not_converged.to_string(),
            num(solver.worst_error),
            num(inv.penetration),
            num(inv.grip_position_error),
            num(inv.card_position_error),
            s.broken_text(),
            num(s.seconds),
            c.worker.to_string(),
            c.attempts.to_string(),
            s.failure().unwrap_or_default().to_owned(),
            c.point.to_string(),
        ])?;
    }
    w.into_inner().map_err(|e| anyhow::anyhow!("cases.csv: {}", e.error()))
}
