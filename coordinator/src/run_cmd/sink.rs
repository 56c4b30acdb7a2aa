//! The run's sink (the finished cases of one wake appended to the journal with one write and one
//! fsync before their workers are answered; progress lines through `tracing`) and the results
//! read back from the journal.

use std::collections::{BTreeMap, HashMap};

use shared::journal::Journal;
use shared::protocol::CaseTask;
use shared::sim::CaseSummary;
use shared::sweep::{CaseKey, CasePlan, CaseRecord, PointPlan, SweepPlan};

use super::plan::RunPlan;
use crate::dispatch::{Progress, Sink};
use crate::report::{Measured, Origin, PointInfo, RunResults};

/// Appends finished cases to the journal.
pub struct JournalSink<'a> {
    cases: HashMap<u64, &'a CasePlan>,
    /// The sweep's points, to name a case's speed and gauge in the log.
    points: &'a [PointPlan],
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
    fn finished(&mut self, task: &CaseTask, outcome: &CaseSummary, worker: u32, attempts: u32) -> anyhow::Result<()> {
        let case = self
            .cases
            .get(&task.key)
            .ok_or_else(|| anyhow::anyhow!("a worker returned case {:016x}, which is not in the sweep", task.key))?;
        let r = CaseRecord::new(case, *outcome, worker, attempts);
        let point = self.points.get(r.point as usize);
        let (speed_rpm, gauge_thou) = (point.map(|p| p.at.speed_rpm), point.map(|p| p.at.gauge_thou));
        let (key, tuft, layer, s) = (r.key(), r.tuft, r.layer, &r.summary);
        if let Some(failure) = s.failure() {
            tracing::warn!(%key, speed_rpm, gauge_thou, tuft, layer, attempts, failure, "case failed");
        } else if s.is_broken() {
            tracing::warn!(%key, speed_rpm, gauge_thou, tuft, layer, broken = %s.broken_text(), "case broke an invariant");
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
            eta = p.eta.map_or_else(|| "?".to_owned(), duration),
            failed = p.failed,
            workers = p.live_workers,
            "progress"
        );
    }
}

/// A duration as people read it: `2 h 05 min`, `7 min 12 s`, `45 s`.
pub fn duration(d: std::time::Duration) -> String {
    let s = d.as_secs_f64().round() as u64;
    match (s / 3600, s / 60 % 60, s % 60) {
        (0, 0, sec) => format!("{sec} s"),
        (0, min, sec) => format!("{min} min {sec:02} s"),
        (h, min, _) => format!("{h} h {min:02} min"),
    }
}

/// The results of the plan's cases that the journal holds, in case-key order.
pub fn results(plan: &RunPlan, finished: &BTreeMap<CaseKey, CaseRecord>, wall_seconds: f64) -> RunResults {
    let origin = Origin::Run { wall_seconds, workers: plan.workers };
    let cases = plan.sweep.cases.iter().filter_map(|c| finished.get(&c.key)).copied().collect();
    results_of(&plan.sweep, &plan.title, plan.measured.clone(), cases, origin)
}

/// The results of `sweep` from the records of its finished `cases`, in the plan's (case-key)
/// order: a run's, or a merge's of its shards'.
pub fn results_of(
    sweep: &SweepPlan,
    title: &str,
    measured: Option<Vec<Measured>>,
    cases: Vec<CaseRecord>,
    origin: Origin,
) -> RunResults {
    RunResults {
        title: title.to_owned(),
        config_toml: sweep.spec.to_toml(),
        config_hash: format!("{:016x}", sweep.config_hash()),
        points: sweep.points.iter().map(|p| PointInfo { at: p.at, series: p.series.clone() }).collect(),
        cases,
        measured,
        origin,
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    #[test]
    fn durations_read_in_hours_and_minutes() {
        assert_eq!(super::duration(Duration::from_secs_f64(44.6)), "45 s");
        assert_eq!(super::duration(Duration::from_secs(432)), "7 min 12 s");
        assert_eq!(super::duration(Duration::from_secs(12_160)), "3 h 22 min");
    }
}
