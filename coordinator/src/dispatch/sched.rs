//! The sweep's scheduler: a pure state machine (ARCHITECTURE.md). Events come in (a worker's hello or
//! outcome, a worker gone, a tick, a stop request), actions go out (assign, no more work,
//! persist, start or kill a worker, done). No IPC and no clock: the time is passed in.
//!
//! Rules:
//! - a worker holds at most one assignment: one case that needs dynamics ("heavy"), or up to
//!   `max_batch` cases that need none ("light", from the layer rule: microseconds each, so they
//!   share one journal `fsync`); heavy cases go first, in case-key order (a hash, so the points
//!   mix), light ones fill in at the end, in batches no larger than an even share of what is
//!   left;
//! - the outcomes of an assignment are persisted before the worker that sent them gets its next
//!   one (the `Persist` actions precede the `Assign` in the same list);
//! - cases held by a worker that dies, or whose lease expires, go back to the front of their
//!   queue unchanged (same seed, same `attempt`: it was not the cases' fault), up to
//!   `max_losses` times; lost once more, a case is persisted as failed;
//! - a failed outcome is retried, `attempt + 1`, at the back of the queue, up to `max_retries`
//!   times, then persisted as failed;
//! - every case is persisted exactly once (late outcomes of killed workers are ignored);
//! - after a stop request nothing new is assigned; running cases may finish until the grace
//!   period ends, then their workers are killed and the dispatch ends interrupted.

use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

use shared::protocol::CaseTask;
use shared::sim::CaseSummary;

/// A case to dispatch, and whether it is light (needs no dynamics: it may share an assignment).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Job {
    /// The case.
    pub task: CaseTask,
    /// True if the layer rule answers it without dynamics.
    pub light: bool,
}

/// What happened.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// A worker said hello and waits for cases.
    Hello {
        /// Its id.
        worker: u32,
    },
    /// A worker sent the outcomes of its assignment and waits for the next.
    Outcomes {
        /// Its id.
        worker: u32,
        /// What the cases gave, in the assignment's order.
        outcomes: Vec<CaseSummary>,
    },
    /// A worker's process exited or its node is gone.
    Gone {
        /// Its id.
        worker: u32,
    },
    /// Time passed (leases, the stop grace period).
    Tick,
    /// SIGINT/SIGTERM: stop.
    Stop,
}

/// What to do, in order.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Answer the worker's waiting request with these cases (1 to `max_batch`).
    Assign {
        /// The worker.
        worker: u32,
        /// The cases, to run in order.
        tasks: Vec<CaseTask>,
    },
    /// Answer the worker's waiting request with "no more work".
    NoMoreWork {
        /// The worker.
        worker: u32,
    },
    /// Record a finished case (done, or failed for the last time) durably.
    Persist {
        /// The case as last run.
        task: CaseTask,
        /// Its outcome.
        outcome: Box<CaseSummary>,
        /// The worker that ran it.
        worker: u32,
        /// Attempts made (`task.attempt + 1`).
        attempts: u32,
    },
    /// A case failed and will run again (for the log).
    Retry {
        /// The case as it will run again (`attempt` already incremented).
        task: CaseTask,
        /// The worker it failed on.
        worker: u32,
        /// Why it failed.
        message: String,
    },
    /// Start a worker with this id.
    StartWorker {
        /// The new worker's id.
        worker: u32,
    },
    /// Kill this worker (its lease expired, or the stop grace period ended).
    KillWorker {
        /// The worker.
        worker: u32,
    },
    /// The dispatch is over.
    Done {
        /// Cases not persisted (0 when complete).
        unfinished: usize,
    },
    /// The dispatch cannot go on (every worker died and no respawn is left).
    Abort {
        /// Why.
        reason: String,
    },
}

/// The scheduler's parameters.
#[derive(Clone, Copy, Debug)]
pub struct SchedParams {
    /// Workers to keep running.
    pub workers: usize,
    /// Light cases in one assignment at most (1 ..= `protocol::MAX_BATCH`).
    pub max_batch: usize,
    /// Retries of a failed case.
    pub max_retries: u32,
    /// An assignment held longer than this is taken back and its worker killed.
    pub lease: Duration,
    /// How long running cases may go on after a stop request.
    pub stop_grace: Duration,
    /// Workers that may die before saying hello (a worker that cannot start must not be
    /// restarted forever); workers that die later are always replaced.
    pub max_respawns: usize,
    /// Times a case may be lost with its worker (killed, or its lease expired) before it is
    /// persisted as failed: a case that kills or hangs its worker must not loop forever.
    pub max_losses: u32,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum WorkerState {
    /// Started, no hello yet.
    Starting,
    /// Its request waits for an answer.
    Waiting,
    /// Running the assignment in `Scheduler::held` since the instant.
    Busy(Instant),
    /// Told there is no more work: its requests are ignored.
    Retired,
    /// Killed (lease expired, or the stop grace ended): its requests are ignored, and when it is
    /// gone a replacement starts if work remains.
    Killed,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum CaseState {
    Queued,
    Running,
    Persisted,
}

/// Counters for progress reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Cases persisted.
    pub done: usize,
    /// Cases persisted as failed.
    pub failed: usize,
    /// Cases in the sweep.
    pub total: usize,
    /// Workers started and not gone.
    pub live_workers: usize,
    /// Workers started as replacements.
    pub respawns: usize,
}

/// The state machine.
#[derive(Debug)]
pub struct Scheduler {
    params: SchedParams,
    tasks: Vec<CaseTask>,
    light: Vec<bool>,
    cases: Vec<CaseState>,
    losses: Vec<u32>,
    failed_starts: usize,
    /// Queued cases that need dynamics, and those that do not.
    heavy_queue: VecDeque<usize>,
    light_queue: VecDeque<usize>,
    workers: BTreeMap<u32, WorkerState>,
    /// The cases of each busy worker's assignment, in order.
    held: BTreeMap<u32, Vec<usize>>,
    next_worker: u32,
    counts: Counts,
    stop_deadline: Option<Instant>,
    finished: bool,
}

impl Scheduler {
    /// A scheduler for `jobs`, and the actions that start it (the first workers; `Done` at
    /// once when there is nothing to do).
    pub fn new(jobs: Vec<Job>, params: SchedParams) -> (Self, Vec<Action>) {
        let n = jobs.len();
        let params = SchedParams { max_batch: params.max_batch.clamp(1, shared::protocol::MAX_BATCH), ..params };
        let light: Vec<bool> = jobs.iter().map(|j| j.light).collect();
        let mut s = Self {
            params,
            cases: vec![CaseState::Queued; n],
            losses: vec![0; n],
            failed_starts: 0,
            heavy_queue: (0..n).filter(|&c| !light[c]).collect(),
            light_queue: (0..n).filter(|&c| light[c]).collect(),
            light,
            tasks: jobs.into_iter().map(|j| j.task).collect(),
            workers: BTreeMap::new(),
            held: BTreeMap::new(),
            next_worker: 0,
            counts: Counts { total: n, ..Counts::default() },
            stop_deadline: None,
            finished: false,
        };
        let mut out = Vec::new();
        if n == 0 {
            s.finish(&mut out);
        } else {
            for _ in 0..params.workers.clamp(1, n) {
                s.start_worker(&mut out);
            }
        }
        (s, out)
    }

    /// The counters.
    pub fn counts(&self) -> Counts {
        self.counts
    }

    /// True once `Done` or `Abort` was emitted.
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// True if `worker` was started by this scheduler and is not retired or gone.
    pub fn knows(&self, worker: u32) -> bool {
        matches!(self.workers.get(&worker), Some(s) if !matches!(s, WorkerState::Retired | WorkerState::Killed))
    }

    /// The actions for `event` at `now`.
    pub fn handle(&mut self, event: Event, now: Instant) -> Vec<Action> {
        let mut out = Vec::new();
        if self.finished {
            // Stragglers after the end: whoever still asks is sent home.
            if let Event::Hello { worker } | Event::Outcomes { worker, .. } = event {
                out.push(Action::NoMoreWork { worker });
            }
            return out;
        }
        match event {
            Event::Hello { worker } => match self.workers.get(&worker) {
                Some(WorkerState::Starting) => self.serve(worker, now, &mut out),
                // A second hello from a worker holding cases (it restarted its loop): take them
                // back, then serve it as new.
                Some(WorkerState::Busy(..)) | Some(WorkerState::Waiting) => {
                    self.requeue_held(worker);
                    self.serve(worker, now, &mut out);
                }
                Some(WorkerState::Retired) | Some(WorkerState::Killed) | None => {
                    out.push(Action::NoMoreWork { worker })
                }
            },
            Event::Outcomes { worker, outcomes } => match self.workers.get(&worker).copied() {
                Some(WorkerState::Busy(_)) if self.answers_held(worker, &outcomes) => {
                    let cases = self.held.remove(&worker).unwrap_or_default();
                    for (case, outcome) in cases.into_iter().zip(outcomes) {
                        self.finish_case(case, worker, outcome, &mut out);
                    }
                    self.workers.insert(worker, WorkerState::Waiting);
                    self.serve(worker, now, &mut out);
                }
                // Outcomes that are not those of the cases it holds: not trusted; the held
                // cases go back.
                Some(WorkerState::Busy(..)) | Some(WorkerState::Waiting) | Some(WorkerState::Starting) => {
                    self.requeue_held(worker);
                    self.serve(worker, now, &mut out);
                }
                Some(WorkerState::Retired) | Some(WorkerState::Killed) | None => {
                    out.push(Action::NoMoreWork { worker })
                }
            },
            Event::Gone { worker } => {
                if let Some(state) = self.workers.remove(&worker) {
                    self.counts.live_workers -= 1;
                    self.lose_held(worker, &mut out);
                    if state == WorkerState::Starting {
                        self.failed_starts += 1;
                    }
                    let replace =
                        state != WorkerState::Retired && !self.stopping() && self.outstanding() > self.live_active();
                    if replace {
                        if self.failed_starts <= self.params.max_respawns {
                            self.counts.respawns += 1;
                            self.start_worker(&mut out);
                        } else if self.live_active() == 0 {
                            self.finished = true;
                            out.push(Action::Abort {
                                reason: format!(
                                    "every worker died; {} of them before saying hello (the limit is {})",
                                    self.failed_starts, self.params.max_respawns
                                ),
                            });
                            return out;
                        }
                    }
                    self.assign_waiting(now, &mut out);
                }
            }
            Event::Tick => {
                let expired: Vec<u32> = self
                    .workers
                    .iter()
                    .filter_map(|(&w, s)| match s {
                        WorkerState::Busy(since) if now.duration_since(*since) >= self.params.lease => Some(w),
                        _ => None,
                    })
                    .collect();
                for worker in expired {
                    self.lose_held(worker, &mut out);
                    self.workers.insert(worker, WorkerState::Killed);
                    out.push(Action::KillWorker { worker });
                }
                if let Some(deadline) = self.stop_deadline {
                    if now >= deadline {
                        let busy: Vec<u32> = self
                            .workers
                            .iter()
                            .filter(|(_, s)| matches!(s, WorkerState::Busy(..)))
                            .map(|(&w, _)| w)
                            .collect();
                        for worker in busy {
                            self.requeue_held(worker);
                            self.workers.insert(worker, WorkerState::Killed);
                            out.push(Action::KillWorker { worker });
                        }
                    }
                }
                self.assign_waiting(now, &mut out);
            }
            Event::Stop => {
                if self.stop_deadline.is_none() {
                    self.stop_deadline = Some(now + self.params.stop_grace);
                }
                self.assign_waiting(now, &mut out);
            }
        }
        if !self.finished && self.is_over() {
            self.finish(&mut out);
        }
        out
    }

    fn start_worker(&mut self, out: &mut Vec<Action>) {
        let worker = self.next_worker;
        self.next_worker += 1;
        self.workers.insert(worker, WorkerState::Starting);
        self.counts.live_workers += 1;
        out.push(Action::StartWorker { worker });
    }

    /// Cases not persisted.
    fn outstanding(&self) -> usize {
        self.counts.total - self.counts.done
    }

    /// Live workers that are not retired.
    fn live_active(&self) -> usize {
        self.workers.values().filter(|s| !matches!(s, WorkerState::Retired | WorkerState::Killed)).count()
    }

    fn stopping(&self) -> bool {
        self.stop_deadline.is_some()
    }

    fn is_over(&self) -> bool {
        let running = self.workers.values().any(|s| matches!(s, WorkerState::Busy(..)));
        !running && (self.outstanding() == 0 || self.stopping())
    }

    fn finish(&mut self, out: &mut Vec<Action>) {
        let waiting: Vec<u32> =
            self.workers.iter().filter(|(_, s)| **s == WorkerState::Waiting).map(|(&w, _)| w).collect();
        for worker in waiting {
            self.workers.insert(worker, WorkerState::Retired);
            out.push(Action::NoMoreWork { worker });
        }
        for s in self.workers.values_mut() {
            if *s == WorkerState::Starting {
                *s = WorkerState::Retired;
            }
        }
        self.finished = true;
        out.push(Action::Done { unfinished: self.outstanding() });
    }

    /// True if `outcomes` are those of the cases `worker` holds, in order.
    fn answers_held(&self, worker: u32, outcomes: &[CaseSummary]) -> bool {
        let held = self.held.get(&worker).map_or(&[][..], Vec::as_slice);
        held.len() == outcomes.len() && held.iter().zip(outcomes).all(|(&c, o)| self.tasks[c].key == o.key)
    }

    /// The next assignment: one heavy case, else an even share of the light ones left (at least
    /// one, at most `max_batch`).
    fn next_batch(&mut self) -> Vec<usize> {
        if let Some(case) = self.heavy_queue.pop_front() {
            return vec![case];
        }
        let share = self.light_queue.len().div_ceil(self.params.workers.max(1));
        let n = share.clamp(1, self.params.max_batch).min(self.light_queue.len());
        self.light_queue.drain(..n).collect()
    }

    /// Gives `worker` (whose request waits) the next cases, or parks it, or sends it home.
    fn serve(&mut self, worker: u32, now: Instant, out: &mut Vec<Action>) {
        if self.stopping() {
            self.workers.insert(worker, WorkerState::Retired);
            out.push(Action::NoMoreWork { worker });
            return;
        }
        let batch = self.next_batch();
        if !batch.is_empty() {
            for &case in &batch {
                debug_assert_eq!(self.cases[case], CaseState::Queued);
                self.cases[case] = CaseState::Running;
            }
            let tasks = batch.iter().map(|&c| self.tasks[c]).collect();
            self.workers.insert(worker, WorkerState::Busy(now));
            self.held.insert(worker, batch);
            out.push(Action::Assign { worker, tasks });
        } else if self.outstanding() == 0 {
            self.workers.insert(worker, WorkerState::Retired);
            out.push(Action::NoMoreWork { worker });
        } else {
            // Nothing queued, but cases are running elsewhere and may come back (a failure to
            // retry, a worker that dies): keep the request.
            self.workers.insert(worker, WorkerState::Waiting);
        }
    }

    /// Serves every parked worker (after cases came back, or to send them home).
    fn assign_waiting(&mut self, now: Instant, out: &mut Vec<Action>) {
        let waiting: Vec<u32> =
            self.workers.iter().filter(|(_, s)| **s == WorkerState::Waiting).map(|(&w, _)| w).collect();
        for worker in waiting {
            if self.queue_is_empty() && self.outstanding() > 0 && !self.stopping() {
                break;
            }
            self.serve(worker, now, out);
        }
    }

    fn queue_is_empty(&self) -> bool {
        self.heavy_queue.is_empty() && self.light_queue.is_empty()
    }

    fn queue_of(&mut self, case: usize) -> &mut VecDeque<usize> {
        if self.light[case] {
            &mut self.light_queue
        } else {
            &mut self.heavy_queue
        }
    }

    /// Cases back to the front of their queues, in their order.
    fn requeue(&mut self, cases: &[usize]) {
        for &case in cases.iter().rev() {
            self.cases[case] = CaseState::Queued;
            self.queue_of(case).push_front(case);
        }
    }

    /// The cases `worker` held, lost with it (see [`Self::lose`]).
    fn lose_held(&mut self, worker: u32, out: &mut Vec<Action>) {
        for case in self.held.remove(&worker).unwrap_or_default().into_iter().rev() {
            self.lose(case, worker, out);
        }
    }

    /// A case lost with its worker: back to the front of its queue unchanged, or, lost too
    /// often, persisted as failed.
    fn lose(&mut self, case: usize, worker: u32, out: &mut Vec<Action>) {
        self.losses[case] += 1;
        if self.losses[case] <= self.params.max_losses {
            self.requeue(&[case]);
            return;
        }
        let task = self.tasks[case];
        let message = format!("its worker died or hung {} times while running it", self.losses[case]);
        self.cases[case] = CaseState::Persisted;
        self.counts.done += 1;
        self.counts.failed += 1;
        out.push(Action::Persist {
            task,
            outcome: Box::new(CaseSummary::failed(task.key, &message)),
            worker,
            attempts: task.attempt + 1,
        });
    }

    fn requeue_held(&mut self, worker: u32) {
        if let Some(cases) = self.held.remove(&worker) {
            self.requeue(&cases);
            self.workers.insert(worker, WorkerState::Waiting);
        }
    }

    fn finish_case(&mut self, case: usize, worker: u32, outcome: CaseSummary, out: &mut Vec<Action>) {
        let task = self.tasks[case];
        debug_assert_eq!(self.cases[case], CaseState::Running, "a case is persisted once");
        if outcome.is_failed() && task.attempt < self.params.max_retries {
            let again = CaseTask { attempt: task.attempt + 1, ..task };
            self.tasks[case] = again;
            self.cases[case] = CaseState::Queued;
            self.queue_of(case).push_back(case);
            out.push(Action::Retry { task: again, worker, message: outcome.failure.as_str().to_owned() });
        } else {
            self.cases[case] = CaseState::Persisted;
            self.counts.done += 1;
            if outcome.is_failed() {
                self.counts.failed += 1;
            }
            out.push(Action::Persist { task, outcome: Box::new(outcome), worker, attempts: task.attempt + 1 });
        }
    }
}

#[cfg(test)]
#[path = "sched_tests.rs"]
mod tests;
