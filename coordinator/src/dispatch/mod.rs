//! `tuftsweep run`'s process side: the cases are dispatched to `tuftsweep-worker` processes over
//! iceoryx2 (`shared::protocol`), every finished case goes through a [`Sink`] (the command's
//! journal) before its worker gets the next one, and crashes of workers lose nothing.
//!
//! - `sched` — the scheduling rules as a pure state machine (unit-tested without IPC);
//! - `ipc` — the event loop between iceoryx2 and the scheduler;
//! - `workers` — starting, reaping and killing the worker processes.

use std::ffi::OsString;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
pub use sched::Job;
pub use shared::protocol::CaseTask;
use shared::sim::CaseSummary;

mod ipc;
pub mod sched;
mod workers;

/// How a dispatch runs.
#[derive(Clone, Debug)]
pub struct DispatchOptions {
    /// The run id: the iceoryx2 prefix and service root (ASCII letters, digits, `-`, `_`; at most
    /// 40). Two dispatches with different ids never meet; a second dispatch with the same id
    /// while the first runs fails (one server per run).
    pub run_id: String,
    /// Worker processes to keep running.
    pub workers: usize,
    /// Light cases (no dynamics) in one assignment at most (default and most: `MAX_BATCH`).
    pub max_batch: usize,
    /// The `tuftsweep-worker` executable (see [`find_worker_exe`]).
    pub worker_exe: PathBuf,
    /// The sweep's base case configuration (TOML), given to every worker.
    pub config_path: PathBuf,
    /// Each case's time limit, which its worker enforces: a case still running then stops and
    /// comes back failed (default 30 min; `None`: no limit).
    pub case_limit: Option<Duration>,
    /// Per-assignment backstop: an assignment held longer is taken back and its worker killed
    /// (default: the case limit plus the smaller of it and a minute, see [`lease_for`]).
    pub lease: Duration,
    /// Retries of a failed case (default 2).
    pub max_retries: u32,
    /// After SIGINT/SIGTERM, how long running cases may go on before their workers are killed.
    pub stop_grace: Duration,
    /// How often [`Sink::progress`] is called.
    pub progress_every: Duration,
    /// Extra arguments for every worker (tests; empty normally).
    pub worker_args: Vec<OsString>,
}

impl DispatchOptions {
    /// Options with the defaults: batches of up to `MAX_BATCH` light cases, a case limit of 30
    /// min and its lease, 2 retries, 30 s stop grace, progress every 5 s.
    pub fn new(run_id: String, workers: usize, worker_exe: PathBuf, config_path: PathBuf) -> Self {
        let case_limit = Duration::from_secs(30 * 60);
        Self {
            run_id,
            workers,
            max_batch: shared::protocol::MAX_BATCH,
            worker_exe,
            config_path,
            case_limit: Some(case_limit),
            lease: lease_for(case_limit),
            max_retries: 2,
            stop_grace: Duration::from_secs(30),
            progress_every: Duration::from_secs(5),
            worker_args: Vec::new(),
        }
    }
}

/// The backstop lease of a case limit: the limit, plus a grace of the smaller of the limit and a
/// minute for the worker to stop the case and answer.
pub fn lease_for(case_limit: Duration) -> Duration {
    case_limit.saturating_add(case_limit.min(Duration::from_secs(60)))
}

/// Where finished cases and progress go.
pub trait Sink {
    /// Called once per finished case; an error stops the sweep. What it records needs to be
    /// durable only once [`Sink::commit`] returns.
    fn finished(&mut self, task: &CaseTask, outcome: &CaseSummary, worker: u32, attempts: u32) -> anyhow::Result<()>;
    /// Makes every case given to `finished` so far durable; called before any worker whose
    /// outcomes they are is answered. An error stops the sweep.
    fn commit(&mut self) -> anyhow::Result<()>;
    /// Called every `progress_every` (done, total, failures, live workers, rate, ETA).
    fn progress(&mut self, p: &Progress);
}

/// Where a dispatch is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Cases finished in this dispatch (done or failed for good).
    pub done: usize,
    /// Cases given to this dispatch.
    pub total: usize,
    /// Cases failed for good.
    pub failed: usize,
    /// Worker processes running.
    pub live_workers: usize,
    /// Cases per second since the dispatch started.
    pub rate: f64,
    /// Time left at that rate (`None` before the first case).
    pub eta: Option<Duration>,
}

/// How a dispatch ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DispatchEnd {
    /// Every case was given to the sink.
    Completed,
    /// Stopped by SIGINT/SIGTERM; `unfinished` cases were not given to the sink.
    Interrupted {
        /// Cases not finished.
        unfinished: usize,
    },
}

/// Runs `jobs` on `opts.workers` worker processes; every case reaches `sink.finished` exactly
/// once (unless interrupted), and `sink.commit` before its worker hears back. Returns when all
/// are done or a stop was requested, with every worker told to stop and reaped.
pub fn dispatch(jobs: Vec<Job>, opts: &DispatchOptions, sink: &mut dyn Sink) -> anyhow::Result<DispatchEnd> {
    let end = ipc::run(jobs, opts, sink);
    // Every process of the run is gone now (the loop's nodes are dropped, its workers reaped):
    // what they left in /dev/shm and iceoryx2's folders is removed.
    if let Ok(run) = shared::protocol::RunId::new(&opts.run_id) {
        shared::protocol::remove_run_leftovers(&run);
    }
    end
}

/// The worker executable: `$TUFTSWEEP_WORKER` if set, else `tuftsweep-worker` beside the running
/// executable (or beside its parent folder, for test binaries in `target/*/deps`).
pub fn find_worker_exe() -> anyhow::Result<PathBuf> {
    if let Some(p) = std::env::var_os("TUFTSWEEP_WORKER") {
        let p = PathBuf::from(p);
        anyhow::ensure!(p.is_file(), "TUFTSWEEP_WORKER={}: no such file", p.display());
        return Ok(p);
    }
    let exe = std::env::current_exe().context("finding the running executable")?;
    let dir = exe.parent().context("the running executable has no folder")?;
    for d in [Some(dir), dir.parent()].into_iter().flatten() {
        let candidate = d.join("tuftsweep-worker");
        if candidate.is_file() {
            return Ok(candidate);
        }
    }
    anyhow::bail!(
        "no tuftsweep-worker beside {} (build it with `cargo build -p worker`, or set TUFTSWEEP_WORKER)",
        exe.display()
    )
}

#[cfg(test)]
mod tests;
