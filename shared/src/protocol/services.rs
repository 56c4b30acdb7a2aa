//! The run's iceoryx2 world: its configuration (a `global.prefix` unique to the run, so two
//! sweeps on one machine never meet), its nodes, its services with limits sized from the worker
//! count and overflow off, and the cleanup of what dead processes left behind.

use std::fmt::Debug;
use std::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, request_response};

use super::wire::{CoordinatorResponse, WorkerRequest};

/// The iceoryx2 service flavour used: inter-process, shared memory.
pub type Ipc = iceoryx2::service::ipc::Service;

/// The request–response service of a run.
pub type CaseService = request_response::PortFactory<Ipc, WorkerRequest, (), CoordinatorResponse, ()>;

/// An event service of a run.
pub type Event = event::PortFactory<Ipc>;

/// Errors of the protocol layer.
#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    /// A run id that cannot be a file-name prefix.
    #[error("run id {0:?}: expected 1 to 40 ASCII letters, digits or '-'")]
    BadRunId(String),
    /// An iceoryx2 operation failed.
    #[error("iceoryx2: {what}: {detail}")]
    Iceoryx {
        /// What was being done (which node or service).
        what: String,
        /// iceoryx2's error.
        detail: String,
    },
}

fn iox(what: impl Into<String>, e: impl Debug) -> ProtocolError {
    ProtocolError::Iceoryx { what: what.into(), detail: format!("{e:?}") }
}

/// A run's id: the prefix of all its iceoryx2 files and the root of its service names.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct RunId(String);

impl RunId {
    /// Checks `id` (ASCII letters, digits and `-`; 1 to 40 characters). No `_`: the run's files
    /// are named `<id>_…`, so with it run `a` would own the files of run `a_b`.
    pub fn new(id: &str) -> Result<Self, ProtocolError> {
        let ok = (1..=40).contains(&id.len()) && id.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-');
        if ok {
            Ok(Self(id.to_owned()))
        } else {
            Err(ProtocolError::BadRunId(id.to_owned()))
        }
    }

    /// The id.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Display for RunId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// The limits of a run's services, sized from the worker count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Clients (workers) at once: the live workers, replacements started while a dead worker's
    /// port is not yet cleaned, and stray workers of an earlier coordinator of the same run.
    pub max_clients: usize,
    /// Nodes at once: the coordinator and `max_clients` workers.
    pub max_nodes: usize,
}

impl Limits {
    /// Limits for `workers` workers.
    pub fn for_workers(workers: usize) -> Self {
        let max_clients = 2 * workers.max(1) + 4;
        Self { max_clients, max_nodes: max_clients + 2 }
    }
}

/// The iceoryx2 configuration of a run: the default one (not the machine's config file, so that
/// the coordinator and its workers agree) with the prefix `<run id>_`.
pub fn run_config(run: &RunId) -> Result<Config, ProtocolError> {
    let mut config = Config::default();
    let prefix = format!("{run}_");
    config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| iox(format!("prefix {prefix}"), e))?;
    Ok(config)
}

/// A node of the run, named `name` (`coordinator`, `worker-3`); SIGINT and SIGTERM are turned
/// into termination requests that the node's `WaitSet`s report.
pub fn create_node(config: &Config, name: &str) -> Result<Node<Ipc>, ProtocolError> {
    let node_name = NodeName::new(name).map_err(|e| iox(format!("node name {name}"), e))?;
    let node = open_with_retry(&format!("creating node {name}"), || {
        NodeBuilder::new()
            .config(config)
            .name(&node_name)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<Ipc>()
    })?;
    // iceoryx2 installs its SIGINT/SIGTERM handlers at the first check for a termination
    // request, not at node creation: check once now, so that a signal before the first wait is
    // a request too rather than the default action (death).
    let _ = node.wait(Duration::ZERO);
    Ok(node)
}

fn service_name(name: &str) -> Result<ServiceName, ProtocolError> {
    ServiceName::new(name).map_err(|e| iox(format!("service name {name}"), e))
}

fn cases_name(run: &RunId) -> String {
    format!("tuftsweep/{run}/cases")
}

/// The name of the event service on which workers announce a request (the request–response
/// service's name).
pub fn requests_event_name(run: &RunId) -> String {
    cases_name(run)
}

/// The name of the event service on which the coordinator announces a response to `worker`.
pub fn worker_event_name(run: &RunId, worker: u32) -> String {
    format!("tuftsweep/{run}/worker-{worker}")
}

/// Opens (or creates) the run's request–response service: one server (the coordinator; a second
/// coordinator of the same run fails with `ExceedsMaxSupportedServers`), `limits.max_clients`
/// clients, one request in flight per client (two allowed, for a request racing its
/// predecessor's release), no overwriting of requests or responses.
pub fn open_cases(node: &Node<Ipc>, run: &RunId, limits: &Limits) -> Result<CaseService, ProtocolError> {
    let name = cases_name(run);
    let sname = service_name(&name)?;
    open_with_retry(&format!("opening service {name}"), || {
        node.service_builder(&sname)
            .request_response::<WorkerRequest, CoordinatorResponse>()
            .max_servers(1)
            .max_clients(limits.max_clients)
            .max_nodes(limits.max_nodes)
            .max_active_requests_per_client(2)
            .max_loaned_requests(2)
            .max_response_buffer_size(2)
            .max_borrowed_responses_per_pending_response(2)
            .enable_safe_overflow_for_requests(false)
            .enable_safe_overflow_for_responses(false)
            .enable_fire_and_forget_requests(false)
            .open_or_create()
    })
}

/// Opens the run's request–response service as a worker: it must exist (the coordinator creates
/// it before starting workers); the limits are the coordinator's.
pub fn open_cases_client(node: &Node<Ipc>, run: &RunId) -> Result<CaseService, ProtocolError> {
    let name = cases_name(run);
    let sname = service_name(&name)?;
    open_with_retry(&format!("opening service {name}"), || {
        node.service_builder(&sname).request_response::<WorkerRequest, CoordinatorResponse>().open()
    })
}

/// Opens an existing event service of the run (a worker's side).
pub fn open_event(node: &Node<Ipc>, name: &str) -> Result<Event, ProtocolError> {
    let sname = service_name(name)?;
    open_with_retry(&format!("opening event service {name}"), || node.service_builder(&sname).event().open())
}

/// Opens (or creates) an event service of the run with room for `notifiers` notifiers and
/// `listeners` listeners.
pub fn event_service(
    node: &Node<Ipc>,
    name: &str,
    limits: &Limits,
    notifiers: usize,
    listeners: usize,
) -> Result<Event, ProtocolError> {
    let sname = service_name(name)?;
    open_with_retry(&format!("opening event service {name}"), || {
        node.service_builder(&sname)
            .event()
            .max_nodes(limits.max_nodes)
            .max_notifiers(notifiers)
            .max_listeners(listeners)
            .open_or_create()
    })
}

/// Runs `f` until it succeeds, retrying errors that concurrent creation or cleanup cause
/// (`ServiceInCorruptedState`, `IsMarkedForDestruction`, `SystemInFlux`, a service being
/// created by another process: iceoryx2 #1578) for up to about 2 s.
pub fn open_with_retry<T, E: Debug>(what: &str, mut f: impl FnMut() -> Result<T, E>) -> Result<T, ProtocolError> {
    const TRANSIENT: [&str; 6] =
        ["Corrupted", "MarkedForDestruction", "InFlux", "IsBeingCreated", "AlreadyExists", "HangsInCreation"];
    let mut delay = Duration::from_millis(5);
    let mut waited = Duration::ZERO;
    loop {
        match f() {
            Ok(v) => return Ok(v),
            Err(e) => {
                let text = format!("{e:?}");
                if waited >= Duration::from_secs(2) || !TRANSIENT.iter().any(|t| text.contains(t)) {
                    return Err(iox(what, text));
                }
                tracing::debug!(what, error = %text, "transient iceoryx2 error, retrying");
                std::thread::sleep(delay);
                waited += delay;
                delay = (delay * 2).min(Duration::from_millis(200));
            }
        }
    }
}

/// Removes the resources of the run's dead nodes (a crashed earlier coordinator of the same run,
/// SIGKILLed workers) and returns how many nodes were cleaned. iceoryx2 removes both the shared
/// memory (`/dev/shm/<prefix>*`) and the node files under its root path, never one without the
/// other (iceoryx2 #601). A node that cannot be cleaned now is left for a later call.
pub fn remove_stale_nodes(config: &Config) -> Result<usize, ProtocolError> {
    let mut dead = Vec::new();
    Node::<Ipc>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| iox("listing nodes", e))?;
    let mut cleaned = 0;
    for view in dead {
        let id = format!("{:?}", view.id());
        match view.try_remove_stale_resources() {
            Ok(()) => cleaned += 1,
            Err(e) => tracing::warn!(node = %id, error = ?e, "could not remove a dead node's resources"),
        }
    }
    Ok(cleaned)
}

/// Removes what a finished run left, so that it leaves nothing behind: the resources of its dead
/// nodes (workers that were killed, not stopped), then every file with the run's prefix in
/// `/dev/shm` and in iceoryx2's service directory. What is left after the first step is the node
/// management's `…_node.<version>.global_mgmt` (16 bytes), and the pieces of a service that a
/// worker was killed in the middle of creating, which no node owns (seen under load: a
/// `….dynamic` and a `….service`). Removes nothing while iceoryx2 lists any node of the run: a
/// second coordinator of the same run, refused, must not remove the first one's files, nor a
/// dead node that could not be cleaned lose its shared memory without its node files. Returns
/// how many files were removed.
pub fn remove_run_leftovers(run: &RunId) -> usize {
    let Ok(config) = run_config(run) else { return 0 };
    if let Err(e) = remove_stale_nodes(&config) {
        tracing::warn!(error = %e, "could not remove the resources of the run's dead nodes");
    }
    // Any node still listed, in whatever state (alive, being created, unreadable, or dead and not
    // cleaned), may own some of the files: then nothing is removed.
    let mut listed = 0;
    if Node::<Ipc>::list(&config, |_| {
        listed += 1;
        CallbackProgression::Continue
    })
    .is_err()
        || listed > 0
    {
        return 0;
    }
    remove_prefixed(run, &config)
}

/// Removes the files a coordinator killed while it created a service left behind: the service's
/// pieces, which no node owns, make opening it fail with `HangsInCreation` (iceoryx2 #1584; seen
/// when a study was killed as an evaluation began). Only for a coordinator that holds its run
/// folder's lock, before it creates anything: no other coordinator of the run exists then.
/// Nothing is removed while a node of the run is alive, being created (a worker of the killed
/// coordinator that has not died yet) or inaccessible, or is dead with resources iceoryx2 could
/// not remove: those may own some of the files. A dead node whose resources are already cleaned
/// up (the killed coordinator's, seen as `ResourcesAlreadyCleanedUp`) owns none and does not
/// block. Returns how many files were removed.
pub fn remove_orphaned_run_files(run: &RunId) -> usize {
    let Ok(config) = run_config(run) else { return 0 };
    let mut dead = Vec::new();
    let mut blocking = 0;
    if Node::<Ipc>::list(&config, |state| {
        match state {
            NodeState::Dead(view) => dead.push(view),
            _ => blocking += 1,
        }
        CallbackProgression::Continue
    })
    .is_err()
    {
        return 0;
    }
    for view in dead {
        if let Err(e) = view.try_remove_stale_resources() {
            if !format!("{e:?}").contains("ResourcesAlreadyCleanedUp") {
                blocking += 1;
            }
        }
    }
    if blocking > 0 {
        return 0;
    }
    remove_prefixed(run, &config)
}

/// Removes every file with the run's prefix in `/dev/shm` and in iceoryx2's service folder.
fn remove_prefixed(run: &RunId, config: &Config) -> usize {
    let prefix = format!("{}_", run.as_str());
    let service_dir = config.global.service_dir().to_string();
    [std::path::Path::new("/dev/shm"), std::path::Path::new(&service_dir)]
        .into_iter()
        .filter_map(|dir| std::fs::read_dir(dir).ok())
        .flat_map(|entries| entries.flatten())
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .filter(|e| std::fs::remove_file(e.path()).is_ok())
        .count()
}

/// The names of the run's nodes that are alive now.
pub fn alive_node_names(config: &Config) -> Result<std::collections::BTreeSet<String>, ProtocolError> {
    let mut names = std::collections::BTreeSet::new();
    Node::<Ipc>::list(config, |state| {
        if let NodeState::Alive(view) = state {
            if let Some(details) = view.details() {
                names.insert(details.name().as_str().to_owned());
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| iox("listing nodes", e))?;
    Ok(names)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_id_must_be_a_short_file_name_prefix() {
        assert!(RunId::new("tsw-0123abcd").is_ok());
        for bad in ["", "a/b", "dots.no", "space here", "a_b", &"x".repeat(41)] {
            assert!(RunId::new(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn the_run_config_has_the_run_prefix_and_limits_grow_with_the_workers() {
        let run = RunId::new("tsw-test").expect("valid");
        let c = run_config(&run).expect("config");
        assert_eq!(c.global.prefix.as_bytes(), b"tsw-test_");
        let (a, b) = (Limits::for_workers(2), Limits::for_workers(16));
        assert!(a.max_clients >= 2 * 2 && b.max_clients >= 2 * 16, "{a:?} {b:?}");
        assert!(b.max_nodes > b.max_clients, "the coordinator's node counts too");
    }
}
