//! The journal record of a finished case: the case's summary as its worker sent it, with where
//! the case sits in the sweep and how it was run.

use serde::{Deserialize, Serialize};

use super::key::CaseKey;
use super::plan::CasePlan;
use crate::sim::CaseSummary;

/// A finished case as the journal keeps it and the report reads it. The summary comes first, so
/// that a record's bytes begin with the case's key.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseRecord {
    /// What the recorded attempt gave (its key is the case's).
    pub summary: CaseSummary,
    /// Its point (index into the plan's points).
    pub point: u32,
    /// Its tuft, 0-based.
    pub tuft: u32,
    /// Its layer, 1-based.
    pub layer: u32,
    /// Attempts made, the recorded one included (≥ 1).
    pub attempts: u32,
    /// The worker that ran the recorded attempt.
    pub worker: u32,
}

impl CaseRecord {
    /// The record of `case` from its worker's `summary`, after `attempts` attempts, on worker
    /// `worker`.
    pub fn new(case: &CasePlan, summary: CaseSummary, worker: u32, attempts: u32) -> Self {
        Self { summary, point: case.point, tuft: case.tuft, layer: case.layer, attempts, worker }
    }

    /// The record of a case that failed on its last attempt, with the reason (the arguments in
    /// [`Self::new`]'s order).
    pub fn failed(case: &CasePlan, failure: &str, worker: u32, attempts: u32) -> Self {
        Self::new(case, CaseSummary::failed(case.key.0, failure), worker, attempts)
    }

    /// The case's key.
    pub fn key(&self) -> CaseKey {
        CaseKey(self.summary.key)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CASE: CasePlan = CasePlan { key: CaseKey(0xfeed), point: 3, tuft: 2, layer: 40, seed: 99 };

    #[test]
    fn a_record_is_its_summary_where_the_case_sits_and_how_it_ran() {
        let r = CaseRecord::failed(&CASE, "panicked: boom", 4, 3);
        assert_eq!((r.key(), r.point, r.tuft, r.layer, r.worker, r.attempts), (CaseKey(0xfeed), 3, 2, 40, 4, 3));
        assert_eq!(r.summary.failure(), Some("panicked: boom"));
    }

    #[test]
    fn records_round_trip_through_bincode() {
        let config = bincode::config::standard();
        let r = CaseRecord::failed(&CASE, "panicked: boom", 1, 3);
        let bytes = bincode::serde::encode_to_vec(r, config).unwrap();
        let (back, used): (CaseRecord, usize) = bincode::serde::decode_from_slice(&bytes, config).unwrap();
        assert_eq!(used, bytes.len());
        assert!(back.summary.w_percent.is_nan());
        let zero_w = |mut r: CaseRecord| {
            r.summary.w_percent = 0.0;
            r
        };
        assert_eq!(zero_w(back), zero_w(r));
    }
}
