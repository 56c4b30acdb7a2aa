//! The run's sink (the finished cases of one wake appended to the journal with one write and one
//! fsync before their workers are answered; progress lines through `tracing`) and the results
//! read back from the journal.

use std::collections::{BTreeMap, HashMap};

use shared::journal::Journal;
use shared::protocol::{CaseOutcome, CaseTask};
use shared::sweep::{CaseKey, CasePlan, CaseRecord, CaseStatus, Point, SweepPlan};

use super::plan::RunPlan;
use crate::dispatch::{Progress, Sink};
use crate::report::{CaseRow, PointInfo, RunResults, STATUS_DONE, STATUS_FAILED};

/// Appends finished cases to the journal.
pub struct JournalSink<'a> {
    cases: HashMap<u64, &'a CasePlan>,
    /// The sweep's points, to name a case's speed and gauge in the log.
    points: &'a [Point],
    journal: Journal<CaseRecord>,
    records: Vec<CaseRecord>,
    /// Records given to `finished` and not yet committed.
    uncommitted: Vec<CaseRecord>,
    /// Cases the journal held before this dispatch.
    before: usize,
    total: usize,
}

impl<'a> JournalSink<'a> {
    /// A sink for the cases of `sweep`, `before` of which the journal holds already.
    pub fn new(sweep: &'a SweepPlan, journal: Journal<CaseRecord>, before: usize) -> Self {
        let cases = sweep.cases.iter().map(|c| (c.key.0, c)).collect();
        let (records, uncommitted, total) = (Vec::new(), Vec::new(), sweep.cases.len());
        Self { cases, points: &sweep.points, journal, records, uncommitted, before, total }
    }

    /// The records appended (and committed) by this dispatch.
    pub fn into_records(self) -> Vec<CaseRecord> {
        self.records
    }
}

impl Sink for JournalSink<'_> {
    fn finished(&mut self, task: &CaseTask, outcome: &CaseOutcome, worker: u32, attempts: u32) -> anyhow::Result<()> {
        let case = self
            .cases
            .get(&task.key)
            .ok_or_else(|| anyhow::anyhow!("a worker returned case {:016x}, which is not in the sweep", task.key))?;
        let r = CaseRecord::from_outcome(case, outcome, worker, attempts);
        let point = self.points.get(r.point as usize);
        let (speed_rpm, gauge_thou) = (point.map(|p| p.speed_rpm), point.map(|p| p.gauge_thou));
        let (tuft, layer) = (r.tuft, r.layer);
        if r.status == CaseStatus::Failed {
            let failure = r.failure.as_deref().unwrap_or("");
            tracing::warn!(key = %r.key, speed_rpm, gauge_thou, tuft, layer, attempts, failure, "case failed");
        } else if !r.broken.is_empty() {
            tracing::warn!(key = %r.key, speed_rpm, gauge_thou, tuft, layer, broken = %r.broken, "case broke an invariant");
        }
        self.uncommitted.push(r);
        Ok(())
    }

    fn commit(&mut self) -> anyhow::Result<()> {
        self.journal.append_all(&self.uncommitted)?;
        self.records.append(&mut self.uncommitted);
        Ok(())
    }

    fn progress(&mut self, p: &Progress) {
        let done = self.before + p.done;
        tracing::info!(
            done,
            total = self.total,
            percent = format!("{:.1}", 100.0 * done as f64 / self.total.max(1) as f64),
            rate = format!("{:.2}/s", p.rate),
            eta = p.eta.map_or_else(|| "?".to_owned(), |d| format!("{:.0} s", d.as_secs_f64())),
            failed = p.failed,
            workers = p.live_workers,
            "progress"
        );
    }
}

/// The results of the plan's cases that the journal holds, in case-key order.
pub fn results(plan: &RunPlan, finished: &BTreeMap<CaseKey, CaseRecord>, wall_seconds: f64) -> RunResults {
    let sweep = &plan.sweep;
    let cases = sweep.cases.iter().filter_map(|c| finished.get(&c.key)).map(row).collect();
    RunResults {
        title: plan.title.clone(),
        config_toml: sweep.spec.to_toml(),
        config_hash: format!("{:016x}", sweep.config_hash()),
        points: sweep
            .points
            .iter()
            .map(|p| PointInfo { speed_rpm: p.speed_rpm, gauge_thou: p.gauge_thou, series: p.series.clone() })
            .collect(),
        cases,
        measured: plan.measured.clone(),
        wall_seconds,
        workers: plan.workers,
    }
}

fn row(r: &CaseRecord) -> CaseRow {
    CaseRow {
        key: r.key.to_string(),
        point: r.point,
        tuft: r.tuft,
        layer: r.layer,
        status: if r.status == CaseStatus::Done { STATUS_DONE } else { STATUS_FAILED }.to_owned(),
        failure: r.failure.clone(),
        w_percent: r.w_percent,
        carded: r.carded,
        reason: r.reason.clone(),
        seconds: r.seconds,
        worker: r.worker,
        attempts: r.attempts,
        solves: r.solves,
        newton_iterations: r.newton_iterations,
        pgs_sweeps: r.pgs_sweeps,
        fallbacks: r.fallbacks,
        not_converged: r.not_converged,
        worst_error: r.worst_error,
        penetration: r.penetration,
        grip_error: r.grip_error,
        card_error: r.card_error,
        broken: r.broken.clone(),
    }
}
