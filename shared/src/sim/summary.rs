//! What a sweep keeps of a case: one summary, from the worker that ran it, over the wire
//! (`protocol` sends it as it is: plain `#[repr(C)]` data, enumerations as `u32` codes), into the
//! journal (beside its attempt and worker, `sweep::CaseRecord`) and on to the report. Status,
//! reason and the broken invariants are defined here once.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::stats::{Broken, Invariants, SolverStats};
use super::{CaseResult, Reason};

/// Bytes of a failure message kept; longer messages are truncated at a char boundary.
pub const FAILURE_CAPACITY: usize = 480;

/// How a case ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseStatus {
    /// It ran to its end; its result is in the summary (solver non-convergence included: that is
    /// a result field, not a failure).
    Done,
    /// It panicked, returned an error, produced non-finite values or ran out of its time; the
    /// reason is in [`CaseSummary::failure`].
    Failed,
}

impl CaseStatus {
    /// Its name in `cases.csv` and the report: `done` or `failed`.
    pub fn name(self) -> &'static str {
        match self {
            CaseStatus::Done => "done",
            CaseStatus::Failed => "failed",
        }
    }

    fn code(self) -> u32 {
        match self {
            CaseStatus::Done => 1,
            CaseStatus::Failed => 2,
        }
    }

    fn from_code(code: u32) -> Option<Self> {
        match code {
            1 => Some(CaseStatus::Done),
            2 => Some(CaseStatus::Failed),
            _ => None,
        }
    }
}

impl Reason {
    /// Every reason's name, in code order (its code − 1 is its index): declared once, here.
    pub const NAMES: [&'static str; 4] = ["below_gauge", "no_carding_length", "all_columns", "no_fibre_gripped"];

    /// The reason of name `name` ([`Self::name`]'s inverse).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::NAMES.iter().position(|n| *n == name).and_then(|i| Self::from_code(i as u32 + 1))
    }

    /// Its name, as `CaseResult`'s serde writes it (`below_gauge`, …).
    pub fn name(self) -> &'static str {
        Self::NAMES[self.code() as usize - 1]
    }

    fn code(self) -> u32 {
        match self {
            Reason::BelowGauge => 1,
            Reason::NoCardingLength => 2,
            Reason::AllColumns => 3,
            Reason::NoFibreGripped => 4,
        }
    }

    fn from_code(code: u32) -> Option<Self> {
        match code {
            1 => Some(Reason::BelowGauge),
            2 => Some(Reason::NoCardingLength),
            3 => Some(Reason::AllColumns),
            4 => Some(Reason::NoFibreGripped),
            _ => None,
        }
    }
}

/// A UTF-8 message of at most [`FAILURE_CAPACITY`] bytes, in a fixed array (so that it can travel
/// in shared memory); serde writes it as a string.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct FailureText {
    len: u32,
    bytes: [u8; FAILURE_CAPACITY],
}

impl FailureText {
    /// `text`, truncated to the capacity at a char boundary.
    pub fn new(text: &str) -> Self {
        let mut end = text.len().min(FAILURE_CAPACITY);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let mut bytes = [0u8; FAILURE_CAPACITY];
        bytes[..end].copy_from_slice(&text.as_bytes()[..end]);
        Self { len: end as u32, bytes }
    }

    /// The message (empty if what arrived is not UTF-8 or claims more than the capacity).
    pub fn as_str(&self) -> &str {
        let len = (self.len as usize).min(FAILURE_CAPACITY);
        std::str::from_utf8(&self.bytes[..len]).unwrap_or("")
    }
}

impl Default for FailureText {
    fn default() -> Self {
        Self::new("")
    }
}

impl std::fmt::Debug for FailureText {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Debug::fmt(self.as_str(), f)
    }
}

impl PartialEq for FailureText {
    fn eq(&self, other: &Self) -> bool {
        self.as_str() == other.as_str()
    }
}

impl Serialize for FailureText {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for FailureText {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(Self::new(&String::deserialize(d)?))
    }
}

/// A case's summary: W, why it ended, the solver's statistics, the invariants and which of them
/// broke, its time; or why it failed.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CaseSummary {
    /// The case key.
    pub key: u64,
    /// The [`CaseStatus`] code (see [`Self::status`]).
    status: u32,
    /// The [`Reason`] code (see [`Self::reason`]; 0 when failed).
    reason: u32,
    /// Weight percentage W of the carded tuftlet, % (NaN when failed).
    pub w_percent: f64,
    /// False when no dynamics was needed (and when failed).
    pub carded: bool,
    /// Wall time of the case, tuft generation excluded, s (0 when failed).
    pub seconds: f64,
    /// Steps run.
    pub substeps: u32,
    /// The solver over the case.
    pub solver: SolverStats,
    /// The invariants over the case (their worst values).
    pub invariants: Invariants,
    /// The invariants the case broke, judged by its worker with the point's tooth tip radius: the
    /// case stays done and counts in W, and is reported.
    pub broken: Broken,
    /// Why it failed (empty when done).
    pub failure: FailureText,
}

impl CaseSummary {
    /// The summary of a case that ran, its invariants judged with the point's tooth tip radius
    /// `tip_radius` (mm; see [`Invariants::broken`]).
    pub fn of(key: u64, r: &CaseResult, tip_radius: f64) -> Self {
        Self {
            key,
            status: CaseStatus::Done.code(),
            reason: r.reason.code(),
            w_percent: r.w_percent,
            carded: r.carded,
            seconds: r.seconds,
            substeps: r.substeps,
            solver: r.solver,
            invariants: r.invariants,
            broken: r.invariants.broken(tip_radius),
            failure: FailureText::default(),
        }
    }

    /// A done case's summary with only its key and W, the rest zero: for tests of what carries
    /// summaries (the scheduler, the journal, the report).
    pub fn done(key: u64, w_percent: f64) -> Self {
        Self { key, status: CaseStatus::Done.code(), reason: Reason::AllColumns.code(), w_percent, ..Self::default() }
    }

    /// A done case's summary as a study's `outcomes.csv` keeps it: its key, why it ended, W,
    /// whether the teeth carded it and its time; the solver's statistics and the invariants zero
    /// (a case journalled from another copy of the study, which ran it).
    pub fn kept(key: u64, reason: Reason, w_percent: f64, carded: bool, seconds: f64) -> Self {
        Self {
            key,
            status: CaseStatus::Done.code(),
            reason: reason.code(),
            w_percent,
            carded,
            seconds,
            ..Self::default()
        }
    }

    /// The summary of a case that failed with `message` (an empty one says it had none).
    pub fn failed(key: u64, message: &str) -> Self {
        let message = if message.is_empty() { "failed without a message" } else { message };
        Self {
            key,
            status: CaseStatus::Failed.code(),
            w_percent: f64::NAN,
            failure: FailureText::new(message),
            ..Self::default()
        }
    }

    /// The status; an unknown code (from another build) reads as failed.
    pub fn status(&self) -> CaseStatus {
        CaseStatus::from_code(self.status).unwrap_or(CaseStatus::Failed)
    }

    /// True when the case ran to its end.
    pub fn is_done(&self) -> bool {
        self.status() == CaseStatus::Done
    }

    /// True unless the case is done.
    pub fn is_failed(&self) -> bool {
        !self.is_done()
    }

    /// True when the case is done and broke an invariant.
    pub fn is_broken(&self) -> bool {
        self.is_done() && !self.broken.is_empty()
    }

    /// Why the simulation ended, `None` when failed.
    pub fn reason(&self) -> Option<Reason> {
        Reason::from_code(self.reason)
    }

    /// What broke, one line, `; `-separated with the values (empty when nothing did).
    pub fn broken_text(&self) -> String {
        self.invariants.describe(self.broken)
    }

    /// Why it failed, `None` when done.
    pub fn failure(&self) -> Option<&str> {
        self.is_failed().then(|| self.failure.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::stats::StageTimes;

    pub(crate) fn result() -> CaseResult {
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
            eliminations: [0; 2],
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

    #[test]
    fn failure_text_truncates_at_a_char_boundary() {
        let long = "é".repeat(FAILURE_CAPACITY); // 2 bytes each
        let t = FailureText::new(&long);
        assert_eq!(t.as_str().len(), FAILURE_CAPACITY);
        let odd = format!("x{long}");
        let t = FailureText::new(&odd);
        assert_eq!(t.as_str().len(), FAILURE_CAPACITY - 1, "a split 'é' is dropped, not cut");
        assert_eq!(FailureText::new("boom").as_str(), "boom");
    }

    #[test]
    fn a_summary_keeps_the_result_and_judges_its_invariants_with_the_tip_radius() {
        let r = result();
        let s = CaseSummary::of(7, &r, 0.02);
        assert!(s.is_done() && !s.is_failed() && s.failure().is_none());
        assert_eq!((s.key, s.w_percent, s.carded, s.seconds, s.substeps), (7, 37.5, true, 1.25, 48));
        assert_eq!((s.reason(), s.solver, s.invariants), (Some(Reason::AllColumns), r.solver, r.invariants));
        assert_eq!(s.broken, Broken::GRIP, "a grip 10.2 µm off breaks the 5 µm invariant");
        assert_eq!(s.broken_text(), "gripped point 0.0102 mm off");
        assert!(s.is_broken());
        let small_tip = CaseSummary::of(7, &r, 0.003);
        assert_eq!(small_tip.broken_text(), "gripped point 0.0102 mm off; carded point 0.0040 mm off");
    }

    #[test]
    fn every_reason_is_found_by_its_name_and_a_kept_summary_by_what_it_keeps() {
        for r in [Reason::BelowGauge, Reason::NoCardingLength, Reason::AllColumns, Reason::NoFibreGripped] {
            assert_eq!(Reason::from_name(r.name()), Some(r));
        }
        assert_eq!(Reason::from_name("all columns"), None);
        let s = CaseSummary::kept(9, Reason::NoFibreGripped, 41.5, true, 2.5);
        assert!(s.is_done() && !s.is_broken());
        assert_eq!(
            (s.key, s.reason(), s.w_percent, s.carded, s.seconds),
            (9, Some(Reason::NoFibreGripped), 41.5, true, 2.5)
        );
        assert_eq!((s.substeps, s.solver), (0, SolverStats::default()), "what it does not keep is zero");
    }

    #[test]
    fn a_failed_summary_carries_its_message_and_no_reason() {
        let s = CaseSummary::failed(5, "panicked at 'boom'");
        assert!(s.is_failed() && !s.is_broken() && s.w_percent.is_nan());
        assert_eq!((s.status(), s.failure(), s.reason()), (CaseStatus::Failed, Some("panicked at 'boom'"), None));
        assert_eq!(CaseSummary::failed(5, "").failure(), Some("failed without a message"));
        assert!(CaseSummary { status: 77, ..CaseSummary::of(1, &result(), 0.02) }.is_failed(), "unknown is not done");
    }

    #[test]
    fn codes_and_names_round_trip() {
        for r in [Reason::BelowGauge, Reason::NoCardingLength, Reason::AllColumns, Reason::NoFibreGripped] {
            assert_eq!(Reason::from_code(r.code()), Some(r));
            assert_eq!(serde_json::to_value(r).unwrap(), serde_json::Value::from(r.name()));
        }
        assert_eq!(Reason::from_code(0), None);
        for s in [CaseStatus::Done, CaseStatus::Failed] {
            assert_eq!(CaseStatus::from_code(s.code()), Some(s));
            assert_eq!(serde_json::to_value(s).unwrap(), serde_json::Value::from(s.name()));
        }
    }

    #[test]
    fn summaries_round_trip_through_bincode() {
        let config = bincode::config::standard();
        for s in [CaseSummary::of(9, &result(), 0.02), CaseSummary::failed(9, "panicked: boom")] {
            let bytes = bincode::serde::encode_to_vec(s, config).unwrap();
            let (back, used): (CaseSummary, usize) = bincode::serde::decode_from_slice(&bytes, config).unwrap();
            assert_eq!(used, bytes.len());
            // NaN ≠ NaN: compare the bits of W.
            assert_eq!(back.w_percent.to_bits(), s.w_percent.to_bits());
            assert_eq!(CaseSummary { w_percent: 0.0, ..back }, CaseSummary { w_percent: 0.0, ..s });
        }
    }
}
