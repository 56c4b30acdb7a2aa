//! The payloads on the wire: `#[repr(C)]`, self-contained (no heap, no pointers), and named with
//! `#[type_name]` so that the type name in the service's identity does not depend on the module
//! path. Enumerations travel as `u32` codes (an out-of-range code from another process must not
//! be undefined behaviour) and are decoded with `Option`-returning accessors.

// The `ZeroCopySend` derive expands to an `unsafe impl` (the marker promises the type is
// self-contained); that is the only unsafe code here, and it is what the derive is for.
#![allow(unsafe_code)]

use iceoryx2::prelude::ZeroCopySend;

use crate::config::Point;
use crate::sim::stats::{Broken, Invariants, SolverStats};
use crate::sim::summary::{CaseSummary, FailureText};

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
    /// The point's speed and gauge.
    pub at: Point,
}

/// Marks types of `sim` that travel as they are as `ZeroCopySend`, with a fixed type name (part
/// of the service's identity): `#[repr(C)]` or `#[repr(transparent)]` plain data of numbers,
/// booleans and fixed arrays, no pointers (the derive cannot be used on types outside this
/// module without making `sim` depend on iceoryx2).
macro_rules! zero_copy {
    ($($t:ty => $name:literal),* $(,)?) => {$(
        // SAFETY: the type is plain `#[repr(C)]`/`#[repr(transparent)]` data without pointers or
        // references, the same layout in the coordinator and its workers (one build).
        unsafe impl iceoryx2::prelude::ZeroCopySend for $t {
            unsafe fn type_name() -> &'static str {
                $name
            }
        }
    )*};
}

zero_copy!(
    Point => "tuftsweep::Point",
    FailureText => "tuftsweep::FailureText",
    SolverStats => "tuftsweep::SolverStats",
    Invariants => "tuftsweep::Invariants",
    Broken => "tuftsweep::Broken",
    CaseSummary => "tuftsweep::CaseSummary",
);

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
    CaseSummary,
    "tuftsweep::OutcomeBatch"
);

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
    fn codes_round_trip() {
        let task = CaseTask { key: 7, point: 1, tuft: 2, layer: 3, attempt: 1, at: Point::new(700.0, 8.0) };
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
        let mut b = OutcomeBatch::new(&[CaseSummary::failed(3, "x")]).expect("one fits");
        assert_eq!(b.as_slice()[0].key, 3);
        b.len = MAX_BATCH as u32 + 1;
        assert!(b.as_slice().is_empty(), "a length beyond the capacity reads as empty");
    }
}
