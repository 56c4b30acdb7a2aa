//! The sweep's wire protocol over iceoryx2: the only module that uses iceoryx2 (ARCHITECTURE.md).
//!
//! - `wire` — the `#[repr(C)]` zero-copy payloads: a worker's [`WorkerRequest`] (hello, or the
//!   outcomes of its last assignment, which is also "ready for the next"), the coordinator's
//!   [`CoordinatorResponse`] (a [`TaskBatch`] of up to [`MAX_BATCH`] [`CaseTask`]s, no more
//!   work, or rejected); an outcome is `sim`'s [`crate::sim::CaseSummary`] as it is;
//! - `services` — the run's iceoryx2 configuration (a prefix unique to the run), the services
//!   with limits sized from the worker count, and the cleanup of dead processes' resources.
//!
//! Workers pull: the coordinator is the only server of the request–response service `cases`;
//! each worker is a client that sends "hello" and then "here are my last outcomes, give me the
//! next cases". Every request is followed by a notification on the event service of the same
//! name, and every response by a notification on the worker's own event service, so both sides
//! block in a `WaitSet` instead of polling.

/// iceoryx2 itself, for the binaries' event loops (`WaitSet`, ports): they use it through
/// this module so that one crate of the workspace depends on it.
pub use iceoryx2;

mod services;
mod wire;

pub use services::{
    alive_node_names, create_node, event_service, open_cases, open_cases_client, open_event, open_with_retry,
    remove_orphaned_run_files, remove_run_leftovers, remove_stale_nodes, requests_event_name, run_config,
    worker_event_name, CaseService, Event, Ipc, Limits, ProtocolError, RunId,
};
pub use wire::{
    CaseTask, CoordinatorResponse, OutcomeBatch, RejectReason, RequestKind, ResponseKind, TaskBatch, WorkerRequest,
    MAX_BATCH,
};

/// The version of this protocol; the coordinator rejects a worker whose hello carries another.
/// Version 2: assignments and outcomes travel in batches ([`TaskBatch`], [`OutcomeBatch`]).
/// Version 3: an outcome carries the grip and card errors and the invariants it broke.
/// Version 4: an outcome is a `sim::CaseSummary` (all the solver's statistics and invariants, the
/// broken ones as flags).
pub const PROTOCOL_VERSION: u32 = 4;
