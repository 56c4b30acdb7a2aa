//! The payloads on the wire: `#[repr(C)]`, self-contained (no heap, no pointers), and named with
//! `#[type_name]` so that the type name in the service's identity does not depend on the module
//! path. Enumerations travel as `u32` codes (an out-of-range code from another process must not
//! be undefined behaviour) and are decoded with `Option`-returning accessors.

// The `ZeroCopySend` derive expands to an `unsafe impl` (the marker promises the type is
// self-contained); that is the only unsafe code here, and it is what the derive is for.
#![allow(unsafe_code)]

use iceoryx2::prelude::ZeroCopySend;

use crate::sim::{CaseResult, Reason};

/// Bytes of a failure message that travel; longer messages are truncated at a char boundary.
pub const FAILURE_CAPACITY: usize = 480;

/// Cases in one assignment, and outcomes in one request, at most. Batches let cases that need
/// no dynamics (microseconds each) share one journal `fsync` (milliseconds); a case that needs
/// dynamics travels alone.
pub const MAX_BATCH: usize = 128;

/// One case to run: which point (its speed and gauge), which tuft, which layer, and how many
/// times it failed before.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("tuftsweep::CaseTask")]
pub struct CaseTask {
    /// The case key (a stable hash of the case's inputs).
    pub key: u64,
    /// Index of the parameter point in the sweep.
    pub point: u32,
    /// Tuft index τ.
    pub tuft: u32,
    /// Layer k (1-based).
    pub layer: u32,
    /// Failed attempts before this one (0 on the first run; a case lost with its worker keeps
    /// its count).
    pub attempt: u32,
    /// Taker-in speed, rpm.
    pub speed_rpm: f64,
    /// Gauge, thou.
    pub gauge_thou: f64,
}

/// A UTF-8 message of at most [`FAILURE_CAPACITY`] bytes.
#[repr(C)]
#[derive(Clone, Copy, ZeroCopySend)]
#[type_name("tuftsweep::FailureText")]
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

/// Defines a fixed-capacity batch payload of `$item`s (at most [`MAX_BATCH`]), with its
/// constructor from a slice and its view as a slice; `Debug` and `PartialEq` see only the used
/// part.
macro_rules! batch {
    ($(#[$doc:meta])* $name:ident, $item:ty, $type_name:literal) => {
        $(#[$doc])*
        #[repr(C)]
        #[derive(Clone, Copy, ZeroCopySend)]
        #[type_name($type_name)]
        pub struct $name {
            len: u32,
            items: [$item; MAX_BATCH],
        }

        impl $name {
            /// A batch of `items`; `None` if there are more than [`MAX_BATCH`].
            pub fn new(items: &[$item]) -> Option<Self> {
                if items.len() > MAX_BATCH {
                    return None;
                }
                let mut b = Self::default();
                b.items[..items.len()].copy_from_slice(items);
                b.len = items.len() as u32;
                Some(b)
            }

            /// The items (none if what arrived claims more than the capacity).
            pub fn as_slice(&self) -> &[$item] {
                self.items.get(..self.len as usize).unwrap_or(&[])
            }
        }

        impl Default for $name {
            fn default() -> Self {
                Self { len: 0, items: [<$item>::default(); MAX_BATCH] }
            }
        }

        impl std::fmt::Debug for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.debug_list().entries(self.as_slice()).finish()
            }
        }

        impl PartialEq for $name {
            fn eq(&self, other: &Self) -> bool {
                self.as_slice() == other.as_slice()
            }
        }
    };
}

batch!(
    /// The cases of one assignment, run in order.
    TaskBatch,
    CaseTask,
    "tuftsweep::TaskBatch"
);

batch!(
    /// The outcomes of one assignment, in its order.
    OutcomeBatch,
    CaseOutcome,
    "tuftsweep::OutcomeBatch"
);

/// How a case ended on its worker.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CaseStatus {
    /// The case ran; its result is in the outcome (solver non-convergence included).
    Done,
    /// The case panicked, returned an error, or produced non-finite values.
    Failed,
}

impl CaseStatus {
    fn code(self) -> u32 {
        match self {
            CaseStatus::Done => 1,
            CaseStatus::Failed => 2,
        }
    }
}

/// The code of a [`Reason`] on the wire.
pub fn reason_code(r: Reason) -> u32 {
    match r {
        Reason::BelowGauge => 1,
        Reason::NoCardingLength => 2,
        Reason::AllColumns => 3,
        Reason::NoFibreGripped => 4,
    }
}

/// The [`Reason`] of a code, `None` for 0 (a failed case) or an unknown code.
pub fn reason_from_code(code: u32) -> Option<Reason> {
    match code {
        1 => Some(Reason::BelowGauge),
        2 => Some(Reason::NoCardingLength),
        3 => Some(Reason::AllColumns),
        4 => Some(Reason::NoFibreGripped),
        _ => None,
    }
}

/// What a case gave: W and the solver's statistics, or why it failed.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("tuftsweep::CaseOutcome")]
pub struct CaseOutcome {
    /// The case key.
    pub key: u64,
    /// Weight percentage of the carded tuftlet, % (0 when failed).
    pub w_percent: f64,
    /// Wall time of the case on the worker (tuft generation excluded), s.
    pub seconds: f64,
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
    /// Deepest contact overlap, fraction of the fibre diameter.
    pub penetration: f64,
    /// Largest distance of a gripped point from the feed's path, mm.
    pub grip_error: f64,
    /// Largest distance of a carded point from its tooth's path, mm.
    pub card_error: f64,
    /// The status code (see [`CaseOutcome::status`]).
    pub status: u32,
    /// The [`Reason`] code (see [`reason_code`]; 0 when failed).
    pub reason: u32,
    /// Sub-steps run.
    pub substeps: u32,
    /// False when no dynamics was needed.
    pub carded: bool,
    /// Why the case failed (empty when done).
    pub failure: FailureText,
    /// The invariants a case that ran broke, `; `-separated (empty when they held): the case
    /// stays done and in W, but is reported.
    pub broken: FailureText,
}

impl CaseOutcome {
    /// The outcome of a case that ran, its invariants judged with the point's tooth tip radius
    /// `tip_radius` (mm; see [`crate::sim::stats::Invariants::broken`]).
    pub fn from_result(key: u64, r: &CaseResult, seconds: f64, tip_radius: f64) -> Self {
        Self {
            key,
            w_percent: r.w_percent,
            seconds,
            solves: r.solver.solves,
            newton_iterations: r.solver.newton_iterations,
            pgs_sweeps: r.solver.pgs_sweeps,
            fallbacks: r.solver.fallbacks,
            not_converged: r.solver.not_converged,
            worst_error: r.solver.worst_error,
            penetration: r.invariants.penetration,
            grip_error: r.invariants.grip_position_error,
            card_error: r.invariants.card_position_error,
            status: CaseStatus::Done.code(),
            reason: reason_code(r.reason),
            substeps: r.substeps,
            carded: r.carded,
            failure: FailureText::default(),
            broken: FailureText::new(&r.invariants.broken(tip_radius)),
        }
    }

    /// The outcome of a case that failed with `message`.
    pub fn failed(key: u64, message: &str) -> Self {
        Self { key, status: CaseStatus::Failed.code(), failure: FailureText::new(message), ..Self::default() }
    }

    /// The status, `None` for a code this version does not know.
    pub fn status(&self) -> Option<CaseStatus> {
        match self.status {
            1 => Some(CaseStatus::Done),
            2 => Some(CaseStatus::Failed),
            _ => None,
        }
    }

    /// True unless the status is [`CaseStatus::Done`].
    pub fn is_failed(&self) -> bool {
        self.status() != Some(CaseStatus::Done)
    }
}

/// What a worker's request says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RequestKind {
    /// The worker has started: check my protocol version, give me cases.
    Hello,
    /// Here are the outcomes of my last cases; give me the next.
    Outcomes,
}

/// A worker → coordinator request.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("tuftsweep::WorkerRequest")]
pub struct WorkerRequest {
    /// The kind code (see [`WorkerRequest::kind`]).
    pub kind: u32,
    /// The worker's [`PROTOCOL_VERSION`](super::PROTOCOL_VERSION).
    pub protocol_version: u32,
    /// The worker id the coordinator gave on the command line.
    pub worker: u32,
    /// The worker's process id (with `worker`, identifies the process).
    pub pid: u32,
    /// The last assignment's outcomes (for [`RequestKind::Outcomes`]).
    pub outcomes: OutcomeBatch,
}

impl WorkerRequest {
    /// A hello.
    pub fn hello(protocol_version: u32, worker: u32, pid: u32) -> Self {
        Self { kind: 1, protocol_version, worker, pid, outcomes: OutcomeBatch::default() }
    }

    /// The outcomes of an assignment, which is also a request for the next.
    pub fn outcomes(protocol_version: u32, worker: u32, pid: u32, outcomes: OutcomeBatch) -> Self {
        Self { kind: 2, protocol_version, worker, pid, outcomes }
    }

    /// The kind, `None` for an unknown code.
    pub fn kind(&self) -> Option<RequestKind> {
        match self.kind {
            1 => Some(RequestKind::Hello),
            2 => Some(RequestKind::Outcomes),
            _ => None,
        }
    }
}

/// Why the coordinator rejected a worker.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RejectReason {
    /// The worker's protocol version is not the coordinator's.
    ProtocolVersion,
    /// The coordinator did not start this worker (id and pid unknown), e.g. a worker of an
    /// earlier coordinator of the same run.
    UnknownWorker,
    /// The request could not be decoded.
    Malformed,
}

impl RejectReason {
    fn code(self) -> u32 {
        match self {
            RejectReason::ProtocolVersion => 1,
            RejectReason::UnknownWorker => 2,
            RejectReason::Malformed => 3,
        }
    }

    fn from_code(code: u32) -> Option<Self> {
        match code {
            1 => Some(RejectReason::ProtocolVersion),
            2 => Some(RejectReason::UnknownWorker),
            3 => Some(RejectReason::Malformed),
            _ => None,
        }
    }
}

impl std::fmt::Display for RejectReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RejectReason::ProtocolVersion => "protocol version mismatch",
            RejectReason::UnknownWorker => "not a worker of this coordinator",
            RejectReason::Malformed => "malformed request",
        })
    }
}

/// What the coordinator answers.
#[derive(Clone, Debug, PartialEq)]
pub enum ResponseKind {
    /// Run these cases.
    Assign(Box<TaskBatch>),
    /// There is no more work: exit.
    NoMoreWork,
    /// The worker is rejected: exit with an error. The coordinator's protocol version is given.
    Rejected {
        /// Why.
        reason: RejectReason,
        /// The coordinator's protocol version.
        protocol_version: u32,
    },
}

/// A coordinator → worker response.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("tuftsweep::CoordinatorResponse")]
pub struct CoordinatorResponse {
    /// 1 assign, 2 no more work, 3 rejected.
    pub kind: u32,
    /// The rejection's reason code.
    pub reject_reason: u32,
    /// The coordinator's protocol version.
    pub protocol_version: u32,
    /// The cases (for an assignment).
    pub tasks: TaskBatch,
}

impl CoordinatorResponse {
    /// The wire form of `kind`.
    pub fn new(kind: ResponseKind) -> Self {
        let version = super::PROTOCOL_VERSION;
        match kind {
            ResponseKind::Assign(tasks) => Self { kind: 1, reject_reason: 0, protocol_version: version, tasks: *tasks },
            ResponseKind::NoMoreWork => {
                Self { kind: 2, reject_reason: 0, protocol_version: version, tasks: TaskBatch::default() }
            }
            ResponseKind::Rejected { reason, protocol_version } => {
                Self { kind: 3, reject_reason: reason.code(), protocol_version, tasks: TaskBatch::default() }
            }
        }
    }

    /// The decoded response, `None` for unknown codes.
    pub fn kind(&self) -> Option<ResponseKind> {
        match self.kind {
            1 => Some(ResponseKind::Assign(Box::new(self.tasks))),
            2 => Some(ResponseKind::NoMoreWork),
            3 => Some(ResponseKind::Rejected {
                reason: RejectReason::from_code(self.reject_reason)?,
                protocol_version: self.protocol_version,
            }),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn codes_round_trip() {
        for r in [Reason::BelowGauge, Reason::NoCardingLength, Reason::AllColumns, Reason::NoFibreGripped] {
            assert_eq!(reason_from_code(reason_code(r)), Some(r));
        }
        assert_eq!(reason_from_code(0), None);
        let task = CaseTask { key: 7, point: 1, tuft: 2, layer: 3, attempt: 1, speed_rpm: 700.0, gauge_thou: 8.0 };
        let batch = TaskBatch::new(&[task, CaseTask { key: 8, ..task }]).expect("two fit");
        assert_eq!(batch.as_slice().len(), 2);
        for k in [
            ResponseKind::Assign(Box::new(batch)),
            ResponseKind::NoMoreWork,
            ResponseKind::Rejected { reason: RejectReason::ProtocolVersion, protocol_version: 9 },
        ] {
            assert_eq!(CoordinatorResponse::new(k.clone()).kind(), Some(k));
        }
        assert_eq!(CoordinatorResponse { kind: 9, ..Default::default() }.kind(), None);
        assert_eq!(WorkerRequest::hello(1, 2, 3).kind(), Some(RequestKind::Hello));
        assert_eq!(WorkerRequest { kind: 0, ..Default::default() }.kind(), None);
    }

    #[test]
    fn a_batch_holds_at_most_its_capacity_and_distrusts_a_length_beyond_it() {
        let tasks = vec![CaseTask::default(); MAX_BATCH];
        assert_eq!(TaskBatch::new(&tasks).map(|b| b.as_slice().len()), Some(MAX_BATCH));
        assert!(TaskBatch::new(&vec![CaseTask::default(); MAX_BATCH + 1]).is_none());
        let mut b = OutcomeBatch::new(&[CaseOutcome::failed(3, "x")]).expect("one fits");
        assert_eq!(b.as_slice()[0].key, 3);
        b.len = MAX_BATCH as u32 + 1;
        assert!(b.as_slice().is_empty(), "a length beyond the capacity reads as empty");
    }

    #[test]
    fn a_failed_outcome_carries_its_message_and_no_reason() {
        let o = CaseOutcome::failed(5, "panicked at 'boom'");
        assert!(o.is_failed());
        assert_eq!(o.status(), Some(CaseStatus::Failed));
        assert_eq!(o.failure.as_str(), "panicked at 'boom'");
        assert_eq!(reason_from_code(o.reason), None);
        assert!(CaseOutcome { status: 77, ..o }.is_failed(), "an unknown status is not done");
    }
}
