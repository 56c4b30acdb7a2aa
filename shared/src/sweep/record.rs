//! The journal record of a finished case.

use serde::{Deserialize, Serialize};

use super::key::CaseKey;
use super::plan::CasePlan;
use crate::protocol::{reason_from_code, CaseOutcome};
use crate::sim::Reason;

/// How a case ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseStatus {
    /// It ran to its end; its result is in the record (solver non-convergence included: that is
    /// a result field, not a failure).
    Done,
    /// It failed (panicked or returned an error) on every attempt; the reason is in `failure`.
    Failed,
}

/// A finished case as the journal keeps it: what the summary, `cases.csv` and the health report
/// need, nothing bulky.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseRecord {
    /// The case's key.
    pub key: CaseKey,
    /// Its point (index into the plan's points).
    pub point: u32,
    /// Its tuft, 0-based.
    pub tuft: u32,
    /// Its layer, 1-based.
    pub layer: u32,
    /// Done or failed.
    pub status: CaseStatus,
    /// Why it failed (the last attempt's panic message or error), when it did.
    pub failure: Option<String>,
    /// Attempts made, this one included (≥ 1).
    pub attempts: u32,
    /// The worker that ran the recorded attempt.
    pub worker: u32,
    /// Weight percentage W of the carded tuftlet, % (NaN when failed).
    pub w_percent: f64,
    /// False when no dynamics was needed (or when failed).
    pub carded: bool,
    /// Why the case ended (`below_gauge`, `no_carding_length`, `all_columns`,
    /// `no_fibre_gripped`; empty when failed).
    pub reason: String,
    /// Wall time of the case, seconds (0 when failed).
    pub seconds: f64,
    /// Steps run.
    pub substeps: u32,
    /// LCP solves.
    pub solves: u64,
    /// FB Newton iterations, summed.
    pub newton_iterations: u64,
    /// PGS sweeps, summed.
    pub pgs_sweeps: u64,
    /// Solves answered by a fall-back.
    pub fallbacks: u64,
    /// Solves that ended not converged or infeasible.
    pub not_converged: u64,
    /// Worst natural-map error of a returned answer.
    pub worst_error: f64,
    /// Deepest contact overlap, as a fraction of the fibre diameter.
    pub penetration: f64,
    /// Largest distance of a gripped point from the feed's path, mm.
    pub grip_error: f64,
    /// Largest distance of a carded point from its tooth's path, mm.
    pub card_error: f64,
    /// The invariants the case broke, `; `-separated (empty when they held, and when failed).
    /// Such a case is done and counted in W, and reported as broken.
    pub broken: String,
}

/// A reason's name, as `CaseResult`'s serde writes it.
pub fn reason_name(r: Reason) -> &'static str {
    match r {
        Reason::BelowGauge => "below_gauge",
        Reason::NoCardingLength => "no_carding_length",
        Reason::AllColumns => "all_columns",
        Reason::NoFibreGripped => "no_fibre_gripped",
    }
}

impl CaseRecord {
    /// The record of a worker's outcome for `case`, after `attempts` attempts, on worker
    /// `worker` (the outcome carries the invariants already judged, with the point's tip radius).
    pub fn from_outcome(case: &CasePlan, o: &CaseOutcome, worker: u32, attempts: u32) -> Self {
        if o.is_failed() {
            let failure = o.failure.as_str();
            let failure = if failure.is_empty() { "failed without a message" } else { failure };
            return Self::failed(case, failure.to_owned(), worker, attempts);
        }
        Self {
            key: case.key,
            point: case.point,
            tuft: case.tuft,
            layer: case.layer,
            status: CaseStatus::Done,
            failure: None,
            attempts,
            worker,
            w_percent: o.w_percent,
            carded: o.carded,
            reason: reason_from_code(o.reason).map_or("unknown", reason_name).to_owned(),
            seconds: o.seconds,
            substeps: o.substeps,
            solves: o.solves,
            newton_iterations: o.newton_iterations,
            pgs_sweeps: o.pgs_sweeps,
            fallbacks: o.fallbacks,
            not_converged: o.not_converged,
            worst_error: o.worst_error,
            penetration: o.penetration,
            grip_error: o.grip_error,
            card_error: o.card_error,
            broken: o.broken.as_str().to_owned(),
        }
    }

    /// The record of a case that failed on its last attempt, with the reason (the arguments in
    /// [`Self::from_outcome`]'s order).
    pub fn failed(case: &CasePlan, failure: String, worker: u32, attempts: u32) -> Self {
        Self {
            key: case.key,
            point: case.point,
            tuft: case.tuft,
            layer: case.layer,
            status: CaseStatus::Failed,
            failure: Some(failure),
            attempts,
            worker,
            w_percent: f64::NAN,
            carded: false,
            reason: String::new(),
            seconds: 0.0,
            substeps: 0,
            solves: 0,
            newton_iterations: 0,
            pgs_sweeps: 0,
            fallbacks: 0,
            not_converged: 0,
            worst_error: 0.0,
            penetration: 0.0,
            grip_error: 0.0,
            card_error: 0.0,
            broken: String::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::stats::{Invariants, SolverStats, StageTimes};
    use crate::sim::CaseResult;

    fn result() -> CaseResult {
        CaseResult {
            w_percent: 37.5,
            carded: true,
            reason: Reason::AllColumns,
            tuft_length_mm: 4.3,
            gripping_distance_mm: Some(3.1),
            tooth_columns: 6,
            substeps: 48,
            retried_steps: 3,
            overlap_retries: 1,
            fibres_withdrawn: 20,
            fibres_carded: 11,
            solver: SolverStats {
                solves: 90,
                newton_iterations: 12,
                pgs_sweeps: 3000,
                fallbacks: 2,
                not_converged: 1,
                worst_error: 2e-5,
                ..SolverStats::default()
            },
            invariants: Invariants {
                penetration: 0.02,
                grip_position_error: 0.0102,
                card_position_error: 0.004,
                ..Invariants::default()
            },
            stages: StageTimes::default(),
            seconds: 1.25,
            frames: Vec::new(),
        }
    }

    const CASE: CasePlan = CasePlan { key: CaseKey(0xfeed), point: 3, tuft: 2, layer: 40, seed: 99 };

    /// The record of `result()` as a worker returns it, judged with tip radius `tip` (mm).
    fn done(tip: f64, attempts: u32, worker: u32) -> CaseRecord {
        let r = result();
        CaseRecord::from_outcome(&CASE, &CaseOutcome::from_result(CASE.key.0, &r, r.seconds, tip), worker, attempts)
    }

    #[test]
    fn a_failed_outcome_is_recorded_with_its_message() {
        let r = CaseRecord::from_outcome(&CASE, &CaseOutcome::failed(CASE.key.0, "panicked: boom"), 4, 3);
        assert_eq!(
            (r.status, r.failure.as_deref(), r.attempts, r.worker),
            (CaseStatus::Failed, Some("panicked: boom"), 3, 4)
        );
        assert!(r.w_percent.is_nan());
        let silent = CaseRecord::from_outcome(&CASE, &CaseOutcome::failed(CASE.key.0, ""), 4, 3);
        assert_eq!(silent.failure.as_deref(), Some("failed without a message"));
    }

    #[test]
    fn a_record_keeps_the_result_and_the_solver_statistics() {
        let r = done(0.02, 2, 5);
        assert_eq!((r.key, r.point, r.tuft, r.layer, r.attempts, r.worker), (CaseKey(0xfeed), 3, 2, 40, 2, 5));
        assert_eq!((r.status, r.failure.as_deref(), r.w_percent, r.carded), (CaseStatus::Done, None, 37.5, true));
        assert_eq!((r.reason.as_str(), r.seconds, r.substeps), ("all_columns", 1.25, 48));
        assert_eq!((r.solves, r.newton_iterations, r.pgs_sweeps, r.fallbacks, r.not_converged), (90, 12, 3000, 2, 1));
        assert_eq!((r.worst_error, r.penetration, r.grip_error, r.card_error), (2e-5, 0.02, 0.0102, 0.004));
        assert_eq!(r.broken, "gripped point 0.0102 mm off", "a grip 10.2 µm off breaks the 5 µm invariant");
        let small_tip = done(0.003, 2, 5);
        assert_eq!(
            small_tip.broken, "gripped point 0.0102 mm off; carded point 0.0040 mm off",
            "a 3 µm tip does not hold a point 4 µm off"
        );
    }

    #[test]
    fn records_round_trip_through_bincode() {
        let config = bincode::config::standard();
        for r in [done(0.02, 1, 0), CaseRecord::failed(&CASE, "panicked: boom".into(), 1, 3)] {
            let bytes = bincode::serde::encode_to_vec(&r, config).unwrap();
            let (back, used): (CaseRecord, usize) = bincode::serde::decode_from_slice(&bytes, config).unwrap();
            assert_eq!(used, bytes.len());
            // NaN ≠ NaN: compare the bits of W.
            assert_eq!(back.w_percent.to_bits(), r.w_percent.to_bits());
            assert_eq!(CaseRecord { w_percent: 0.0, ..back }, CaseRecord { w_percent: 0.0, ..r });
        }
        let failed = CaseRecord::failed(&CASE, "x".into(), 1, 3);
        assert!(failed.w_percent.is_nan() && failed.status == CaseStatus::Failed);
        assert_eq!((failed.worker, failed.attempts), (1, 3));
    }

    #[test]
    fn reason_names_are_the_serde_names() {
        for r in [Reason::BelowGauge, Reason::NoCardingLength, Reason::AllColumns, Reason::NoFibreGripped] {
            assert_eq!(serde_json::to_value(r).unwrap(), serde_json::Value::from(reason_name(r)));
        }
    }
}
