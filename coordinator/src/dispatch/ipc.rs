//! The coordinator's event loop: translates between iceoryx2 and the scheduler. Requests come
//! in on the server (announced on the requests event service, so the loop blocks in a
//! `WaitSet`); each worker's request is held until the scheduler answers it; responses go out
//! with a notification on the worker's own event service. Worker exits are found on every tick
//! (`try_wait`), and nodes no longer alive once a second.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use anyhow::Context;
use shared::protocol::iceoryx2::active_request::ActiveRequest;
use shared::protocol::iceoryx2::port::notifier::Notifier;
use shared::protocol::iceoryx2::prelude::*;
use shared::protocol::iceoryx2::waitset::WaitSetRunResult;
use shared::protocol::{
    alive_node_names, create_node, event_service, open_cases, remove_stale_nodes, requests_event_name, run_config,
    worker_event_name, CoordinatorResponse, Event as EventService, Ipc, Limits, RejectReason, RequestKind,
    ResponseKind, RunId, TaskBatch, WorkerRequest, PROTOCOL_VERSION,
};

use super::sched::{Action, Event, Job, SchedParams, Scheduler};
use super::workers::Workers;
use super::{DispatchEnd, DispatchOptions, Progress, Sink};

type Held = ActiveRequest<Ipc, WorkerRequest, (), CoordinatorResponse, ()>;

/// The WaitSet's tick: reaping, leases, the stop grace period.
const TICK: Duration = Duration::from_millis(100);
/// How often the node list is read.
const NODE_CHECK: Duration = Duration::from_secs(1);
/// How long workers may take to exit once told there is no more work.
const EXIT_GRACE: Duration = Duration::from_secs(5);

fn iox<E: std::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> anyhow::Error {
    move |e| anyhow::anyhow!("iceoryx2: {what}: {e:?}")
}

struct WorkerPorts {
    _service: EventService,
    notifier: Notifier<Ipc>,
    said_hello: bool,
}

/// Runs the dispatch (see [`super::dispatch`]).
pub fn run(jobs: Vec<Job>, opts: &DispatchOptions, sink: &mut dyn Sink) -> anyhow::Result<DispatchEnd> {
    let run = RunId::new(&opts.run_id)?;
    let config = run_config(&run)?;
    let cleaned = remove_stale_nodes(&config)?;
    if cleaned > 0 {
        tracing::info!(nodes = cleaned, "removed the iceoryx2 resources of dead processes of this run");
    }
    // The folder's lock says no other coordinator runs this run.
    let files = shared::protocol::remove_orphaned_run_files(&run);
    if files > 0 {
        tracing::info!(files, "removed the iceoryx2 files a killed coordinator of this run left");
    }
    let limits = Limits::for_workers(opts.workers);
    let node = create_node(&config, "coordinator")?;
    let cases = open_cases(&node, &run, &limits)?;
    let server = cases.server_builder().create().map_err(|e| {
        let e = format!("{e:?}");
        // Only a second server means a second coordinator (the folder's lock should have caught it).
        let hint =
            if e.contains("ExceedsMaxSupportedServers") { " (is another coordinator running this run?)" } else { "" };
        anyhow::anyhow!("iceoryx2: creating the server of run {run} for {} workers: {e}{hint}", opts.workers)
    })?;
    let requests = event_service(&node, &requests_event_name(&run), &limits, limits.max_clients, 2)?;
    let listener = requests.listener_builder().create().map_err(iox("creating the request listener"))?;
    let waitset = WaitSetBuilder::new().create::<Ipc>().map_err(iox("creating the WaitSet"))?;
    let request_guard = waitset.attach_notification(&listener).map_err(iox("attaching the listener"))?;
    let tick_guard = waitset.attach_interval(TICK).map_err(iox("attaching the tick"))?;

    let total = jobs.len();
    let params = SchedParams {
        workers: opts.workers.max(1),
        max_batch: opts.max_batch,
        max_retries: opts.max_retries,
        lease: opts.lease,
        stop_grace: opts.stop_grace,
        max_respawns: 2 * opts.workers.max(1) + 2,
        max_losses: 3,
    };
    let mut procs =
        Workers::new(opts.worker_exe.clone(), run.as_str(), &opts.config_path, opts.case_limit, &opts.worker_args);
    let mut ports: BTreeMap<u32, WorkerPorts> = BTreeMap::new();
    let mut held: BTreeMap<u32, Held> = BTreeMap::new();
    let start = Instant::now();
    let (mut sched, first) = Scheduler::new(jobs, params);
    let mut lp =
        Loop { node: &node, run: &run, limits, procs: &mut procs, ports: &mut ports, held: &mut held, sink, end: None };
    lp.apply(first)?;
    let mut last_progress = Instant::now();
    let mut last_node_check = Instant::now();
    let mut stop_requested = false;
    let mut ended_at: Option<Instant> = None;
    loop {
        // Requests first: a notification may have been drained by an earlier wake. The actions
        // of every request waiting now are applied together, so that their outcomes share one
        // commit (one fsync).
        let mut actions = Vec::new();
        while let Some(active) = server.receive().map_err(iox("receiving a request"))? {
            let req = *active.payload();
            if let Some(event) = lp.admit(&req, active, &sched)? {
                actions.extend(sched.handle(event, Instant::now()));
            }
        }
        lp.apply(actions)?;
        let now = Instant::now();
        for (worker, status) in lp.procs.reap() {
            tracing::debug!(worker, %status, "worker exited");
            lp.forget(worker);
            let actions = sched.handle(Event::Gone { worker }, now);
            lp.apply(actions)?;
        }
        if now.duration_since(last_node_check) >= NODE_CHECK && ended_at.is_none() {
            last_node_check = now;
            let alive = alive_node_names(&config)?;
            let lost: Vec<u32> = lp
                .ports
                .iter()
                // A retired worker (sent home: no more work) drops its node as it exits; reap
                // collects it. Only a worker still at work is lost when its node goes.
                .filter(|(id, p)| p.said_hello && sched.knows(**id) && !alive.contains(&format!("worker-{id}")))
                .map(|(&id, _)| id)
                .collect();
            for worker in lost {
                tracing::warn!(worker, "the worker's node is no longer alive");
                lp.procs.kill(worker);
                lp.forget(worker);
                let actions = sched.handle(Event::Gone { worker }, now);
                lp.apply(actions)?;
            }
        }
        let actions = sched.handle(Event::Tick, now);
        lp.apply(actions)?;
        if now.duration_since(last_progress) >= opts.progress_every {
            last_progress = now;
            lp.sink.progress(&progress(&sched, start, total));
        }
        if lp.end.is_some() {
            let t = *ended_at.get_or_insert(now);
            if lp.procs.len() == 0 {
                break;
            }
            if now.duration_since(t) >= EXIT_GRACE {
                tracing::warn!(workers = lp.procs.len(), "workers did not exit after the end: killing them");
                lp.procs.kill_all();
                break;
            }
        }
        let result = waitset
            .wait_and_process_once(|id| {
                if id.has_event_from(&request_guard) {
                    let _ = listener.try_wait(|_| {});
                }
                let _ = id.has_event_from(&tick_guard);
                CallbackProgression::Continue
            })
            .map_err(iox("waiting"))?;
        if matches!(result, WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) && !stop_requested {
            stop_requested = true;
            tracing::warn!(
                grace_s = opts.stop_grace.as_secs_f64(),
                "stop requested: no new cases; running ones may finish"
            );
            let actions = sched.handle(Event::Stop, Instant::now());
            lp.apply(actions)?;
        }
    }
    lp.sink.progress(&progress(&sched, start, total));
    match lp.end {
        Some(end) => Ok(end),
        None => anyhow::bail!("the dispatch loop ended without an end"),
    }
}

fn progress(sched: &Scheduler, start: Instant, total: usize) -> Progress {
    let c = sched.counts();
    let elapsed = start.elapsed().as_secs_f64();
    let rate = if elapsed > 0.0 { c.done as f64 / elapsed } else { 0.0 };
    let left = total - c.done;
    let eta = (rate > 0.0).then(|| Duration::from_secs_f64(left as f64 / rate));
    Progress { done: c.done, total, failed: c.failed, live_workers: c.live_workers, rate, eta }
}

struct Loop<'a> {
    node: &'a Node<Ipc>,
    run: &'a RunId,
    limits: Limits,
    procs: &'a mut Workers,
    ports: &'a mut BTreeMap<u32, WorkerPorts>,
    held: &'a mut BTreeMap<u32, Held>,
    sink: &'a mut dyn Sink,
    end: Option<DispatchEnd>,
}

impl Loop<'_> {
    /// Checks a request and turns it into a scheduler event; requests from processes this
    /// coordinator did not start, or in another protocol version, are answered with a rejection.
    fn admit(&mut self, req: &WorkerRequest, active: Held, sched: &Scheduler) -> anyhow::Result<Option<Event>> {
        let ours = self.procs.pid(req.worker) == Some(req.pid) && self.ports.contains_key(&req.worker);
        if !ours {
            tracing::warn!(
                worker = req.worker,
                pid = req.pid,
                "a request from a process this coordinator did not start"
            );
            reject(&active, RejectReason::UnknownWorker)?;
            return Ok(None);
        }
        if req.protocol_version != PROTOCOL_VERSION {
            reject(&active, RejectReason::ProtocolVersion)?;
            self.notify(req.worker);
            anyhow::bail!(
                "worker {} speaks protocol version {}, this coordinator {}: the worker binary is from another build",
                req.worker,
                req.protocol_version,
                PROTOCOL_VERSION
            );
        }
        let event = match req.kind() {
            Some(RequestKind::Hello) => Event::Hello { worker: req.worker },
            Some(RequestKind::Outcomes) => {
                Event::Outcomes { worker: req.worker, outcomes: req.outcomes.as_slice().to_vec() }
            }
            None => {
                reject(&active, RejectReason::Malformed)?;
                self.notify(req.worker);
                return Ok(None);
            }
        };
        if let Some(p) = self.ports.get_mut(&req.worker) {
            p.said_hello = true;
        }
        if !sched.knows(req.worker) && !sched.is_finished() {
            // A killed or retired worker: the scheduler answers it with no more work.
            tracing::debug!(worker = req.worker, "request from a retired worker");
        }
        self.held.insert(req.worker, active);
        Ok(Some(event))
    }

    /// Applies `actions`: every `Persist` first and one commit, then the rest in order, so that
    /// no worker is answered before the outcomes it sent are durable.
    fn apply(&mut self, actions: Vec<Action>) -> anyhow::Result<()> {
        let (persist, rest): (Vec<Action>, Vec<Action>) =
            actions.into_iter().partition(|a| matches!(a, Action::Persist { .. }));
        for action in &persist {
            if let Action::Persist { task, outcome, worker, attempts } = action {
                self.sink
                    .finished(task, outcome, *worker, *attempts)
                    .with_context(|| format!("recording case {:016x}", task.key))?;
            }
        }
        if !persist.is_empty() {
            self.sink.commit().context("committing the finished cases")?;
        }
        for action in rest {
            match action {
                Action::Assign { worker, tasks } => {
                    tracing::debug!(worker, cases = tasks.len(), first = tasks[0].key, "assign");
                    let batch = TaskBatch::new(&tasks).context("an assignment larger than the wire's batch")?;
                    self.respond(worker, ResponseKind::Assign(Box::new(batch)))?;
                }
                Action::NoMoreWork { worker } => self.respond(worker, ResponseKind::NoMoreWork)?,
                Action::Persist { .. } => unreachable!("persisted above"),
                Action::Retry { task, worker, message } => {
                    tracing::warn!(key = format!("{:016x}", task.key), worker, attempt = task.attempt, %message, "case failed; it will run again");
                }
                Action::StartWorker { worker } => self.start(worker)?,
                Action::KillWorker { worker } => {
                    tracing::warn!(worker, "killing the worker");
                    self.held.remove(&worker);
                    self.procs.kill(worker);
                }
                Action::Done { unfinished } => {
                    self.end = Some(if unfinished == 0 {
                        DispatchEnd::Completed
                    } else {
                        DispatchEnd::Interrupted { unfinished }
                    });
                }
                Action::Abort { reason } => anyhow::bail!("the sweep cannot go on: {reason}"),
            }
        }
        Ok(())
    }

    fn start(&mut self, worker: u32) -> anyhow::Result<()> {
        let service = event_service(self.node, &worker_event_name(self.run, worker), &self.limits, 2, 2)?;
        let notifier = service.notifier_builder().create().map_err(iox("creating a worker's notifier"))?;
        self.ports.insert(worker, WorkerPorts { _service: service, notifier, said_hello: false });
        let pid = self.procs.spawn(worker)?;
        tracing::debug!(worker, pid, "worker started");
        Ok(())
    }

    fn respond(&mut self, worker: u32, kind: ResponseKind) -> anyhow::Result<()> {
        let Some(active) = self.held.remove(&worker) else {
            tracing::debug!(worker, ?kind, "no request of the worker is waiting");
            return Ok(());
        };
        if let Err(e) = active.send_copy(CoordinatorResponse::new(kind)) {
            // The worker is gone; the reaping will tell the scheduler.
            tracing::warn!(worker, error = ?e, "cannot answer the worker");
        }
        drop(active);
        self.notify(worker);
        Ok(())
    }

    fn notify(&self, worker: u32) {
        if let Some(p) = self.ports.get(&worker) {
            if let Err(e) = p.notifier.notify() {
                tracing::warn!(worker, error = ?e, "cannot notify the worker");
            }
        }
    }

    fn forget(&mut self, worker: u32) {
        self.held.remove(&worker);
        self.ports.remove(&worker);
    }
}

fn reject(active: &Held, reason: RejectReason) -> anyhow::Result<()> {
    active
        .send_copy(CoordinatorResponse::new(ResponseKind::Rejected { reason, protocol_version: PROTOCOL_VERSION }))
        .map_err(iox("sending a rejection"))
}
