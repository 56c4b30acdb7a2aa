//! The worker's loop: handshake, then request → wait in the `WaitSet` → run the assigned cases
//! in order → send their outcomes with the next request, until the coordinator says there is no
//! more work, rejects us, or is gone (our parent changed, or the server disconnected).

use std::fmt::Debug;
use std::time::Duration;

use anyhow::Context;
use shared::config::CaseConfig;
use shared::protocol::iceoryx2::prelude::*;
use shared::protocol::iceoryx2::waitset::WaitSetRunResult;
use shared::protocol::{
    create_node, open_cases_client, open_event, requests_event_name, run_config, worker_event_name, Ipc, OutcomeBatch,
    ResponseKind, RunId, WorkerRequest, PROTOCOL_VERSION,
};

use crate::cases::Runner;
use crate::Args;

/// How often the worker checks that its coordinator is still its parent.
const TICK: Duration = Duration::from_millis(250);

/// Why the worker stopped.
#[derive(Debug, PartialEq, Eq)]
pub enum End {
    /// Told so: exit 0.
    NoMoreWork,
    /// The coordinator died or went away.
    CoordinatorGone,
    /// SIGINT/SIGTERM.
    Terminated,
}

/// The coordinator rejected this worker (exit code 2).
#[derive(Debug)]
pub struct Rejected(pub String);

impl std::fmt::Display for Rejected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "rejected by the coordinator: {}", self.0)
    }
}

impl std::error::Error for Rejected {}

fn iox<E: Debug>(what: &'static str) -> impl FnOnce(E) -> anyhow::Error {
    move |e| anyhow::anyhow!("iceoryx2: {what}: {e:?}")
}

/// Runs the worker.
pub fn run(args: &Args) -> anyhow::Result<End> {
    let span = tracing::info_span!("worker", id = args.worker);
    let _entered = span.enter();
    // The kernel kills this process when its parent (the coordinator's thread that started it)
    // dies, even in the middle of a case: an orphan must not hold the run's ports. A parent that
    // died before this line is caught by the comparison after it.
    rustix::process::set_parent_process_death_signal(Some(rustix::process::Signal::KILL))
        .context("asking to be killed with the coordinator (PR_SET_PDEATHSIG)")?;
    let parent = std::os::unix::process::parent_id();
    if args.coordinator_pid.is_some_and(|pid| pid != parent) {
        tracing::warn!("the coordinator (our parent) is gone");
        return Ok(End::CoordinatorGone);
    }
    let limit = match args.case_time_limit_s {
        Some(s) => Some(Duration::try_from_secs_f64(s).context("--case-time-limit-s: expected seconds ≥ 0")?),
        None => None,
    };
    let base = CaseConfig::load(&args.config).with_context(|| format!("loading {}", args.config.display()))?;
    let run = RunId::new(&args.run)?;
    let config = run_config(&run)?;
    let node = create_node(&config, &format!("worker-{}", args.worker))?;
    let cases = open_cases_client(&node, &run)?;
    let client = cases.client_builder().create().map_err(iox("creating the client"))?;
    let requests = open_event(&node, &requests_event_name(&run))?;
    let notifier = requests.notifier_builder().create().map_err(iox("creating the request notifier"))?;
    let mine = open_event(&node, &worker_event_name(&run, args.worker))?;
    let listener = mine.listener_builder().create().map_err(iox("creating the response listener"))?;
    let waitset = WaitSetBuilder::new().create::<Ipc>().map_err(iox("creating the WaitSet"))?;
    let response_guard = waitset.attach_notification(&listener).map_err(iox("attaching the listener"))?;
    let tick_guard = waitset.attach_interval(TICK).map_err(iox("attaching the tick"))?;

    let version = args.fake_protocol_version.unwrap_or(PROTOCOL_VERSION);
    let pid = std::process::id();
    let mut runner = Runner::new(base, limit);
    let mut request = WorkerRequest::hello(version, args.worker, pid);
    tracing::debug!(pid, "started");
    loop {
        let pending = client.send_copy(request).map_err(iox("sending a request"))?;
        notifier.notify().map_err(iox("notifying the coordinator"))?;
        let response = loop {
            if let Some(r) = pending.receive().map_err(iox("receiving a response"))? {
                break *r.payload();
            }
            if !pending.is_connected() {
                // A response sent just before the server let go of the request is still there.
                if let Some(r) = pending.receive().map_err(iox("receiving a response"))? {
                    break *r.payload();
                }
                tracing::warn!("the coordinator's server is gone");
                return Ok(End::CoordinatorGone);
            }
            let mut ticked = false;
            let result = waitset
                .wait_and_process_once(|id| {
                    if id.has_event_from(&response_guard) {
                        // Drain, or the WaitSet wakes again at once.
                        let _ = listener.try_wait(|_| {});
                    } else if id.has_event_from(&tick_guard) {
                        ticked = true;
                    }
                    CallbackProgression::Continue
                })
                .map_err(iox("waiting"))?;
            if matches!(result, WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) {
                return Ok(End::Terminated);
            }
            if ticked && std::os::unix::process::parent_id() != parent {
                tracing::warn!("the coordinator (our parent) is gone");
                return Ok(End::CoordinatorGone);
            }
        };
        drop(pending);
        match response.kind() {
            Some(ResponseKind::Assign(tasks)) => {
                let outcomes: Vec<shared::sim::CaseSummary> = tasks
                    .as_slice()
                    .iter()
                    .map(|task| {
                        if let Some(ms) = args.test_delay_ms {
                            std::thread::sleep(Duration::from_millis(ms));
                        }
                        tracing::info_span!("case", key = task.key).in_scope(|| {
                            let outcome = runner.run(task);
                            if outcome.is_failed() {
                                tracing::warn!(failure = outcome.failure.as_str(), "case failed");
                            }
                            outcome
                        })
                    })
                    .collect();
                let batch = OutcomeBatch::new(&outcomes).context("more outcomes than the wire's batch")?;
                request = WorkerRequest::outcomes(version, args.worker, pid, batch);
            }
            Some(ResponseKind::NoMoreWork) => return Ok(End::NoMoreWork),
            Some(ResponseKind::Rejected { reason, protocol_version }) => {
                return Err(anyhow::Error::new(Rejected(format!(
                    "{reason} (this worker speaks protocol {version}, the coordinator {protocol_version})"
                ))));
            }
            None => anyhow::bail!("the coordinator sent a response this worker cannot decode: {response:?}"),
        }
    }
}
