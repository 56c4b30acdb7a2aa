use std::collections::{BTreeMap, BTreeSet};

use super::*;

fn task(key: u64) -> CaseTask {
    CaseTask { key, point: 0, tuft: key as u32, layer: 1, attempt: 0, at: shared::config::Point::new(700.0, 8.0) }
}

/// `n` cases that need dynamics (each its own assignment).
fn tasks(n: u64) -> Vec<Job> {
    (0..n).map(|k| Job { task: task(100 + k), light: false }).collect()
}

fn params(workers: usize) -> SchedParams {
    SchedParams {
        workers,
        max_batch: 4,
        max_retries: 2,
        lease: Duration::from_secs(60),
        stop_grace: Duration::from_secs(10),
        max_respawns: 3,
        max_losses: 3,
    }
}

/// A done outcome, as a worker sends it.
fn done(key: u64) -> CaseSummary {
    let o = CaseSummary::done(key, 50.0);
    assert!(!o.is_failed());
    o
}

fn failed(key: u64, message: &str) -> CaseSummary {
    CaseSummary::failed(key, message)
}

/// The outcome of one case as a worker sends it.
fn one(worker: u32, outcome: CaseSummary) -> Event {
    Event::Outcomes { worker, outcomes: vec![outcome] }
}

/// The cases assigned to `worker`, if any.
fn batch(actions: &[Action], worker: u32) -> Option<Vec<CaseTask>> {
    actions.iter().find_map(|a| match a {
        Action::Assign { worker: w, tasks } if *w == worker => Some(tasks.clone()),
        _ => None,
    })
}

/// The one case assigned to `worker`, if any.
fn assigned(actions: &[Action], worker: u32) -> Option<CaseTask> {
    let tasks = batch(actions, worker)?;
    assert_eq!(tasks.len(), 1, "a heavy case travels alone: {tasks:?}");
    Some(tasks[0])
}

#[test]
fn every_case_is_persisted_exactly_once_and_a_worker_holds_one_case_at_a_time() {
    let t0 = Instant::now();
    let (mut s, start) = Scheduler::new(tasks(10), params(3));
    let started: Vec<u32> = start
        .iter()
        .filter_map(|a| if let Action::StartWorker { worker } = a { Some(*worker) } else { None })
        .collect();
    assert_eq!(started, vec![0, 1, 2]);
    let mut holding: BTreeMap<u32, u64> = BTreeMap::new();
    let mut persisted = Vec::new();
    let mut pending: Vec<Event> = started.iter().map(|&worker| Event::Hello { worker }).collect();
    let mut ended = None;
    while let Some(ev) = pending.pop() {
        for a in s.handle(ev, t0) {
            match a {
                Action::Assign { worker, tasks } => {
                    let [task] = tasks[..] else { panic!("a heavy case travels alone: {tasks:?}") };
                    assert!(holding.insert(worker, task.key).is_none(), "worker {worker} got a second case");
                    pending.insert(0, one(worker, done(task.key)));
                }
                Action::Persist { task, worker, attempts, .. } => {
                    assert_eq!(holding.remove(&worker), Some(task.key));
                    assert_eq!(attempts, 1);
                    persisted.push(task.key);
                }
                Action::NoMoreWork { .. } => {}
                Action::Done { unfinished } => ended = Some(unfinished),
                other => panic!("unexpected {other:?}"),
            }
        }
    }
    persisted.sort_unstable();
    assert_eq!(persisted, (100..110).collect::<Vec<_>>());
    assert_eq!(ended, Some(0));
    assert!(s.is_finished());
    assert_eq!(s.counts().done, 10);
}

#[test]
fn an_outcome_is_persisted_before_the_worker_gets_its_next_case() {
    let t0 = Instant::now();
    let (mut s, _) = Scheduler::new(tasks(3), params(1));
    let a = s.handle(Event::Hello { worker: 0 }, t0);
    let first = assigned(&a, 0).expect("a case");
    let a = s.handle(one(0, done(first.key)), t0);
    let persist = a.iter().position(|x| matches!(x, Action::Persist { .. })).expect("persist");
    let assign = a.iter().position(|x| matches!(x, Action::Assign { .. })).expect("assign");
    assert!(persist < assign, "{a:?}");
}

#[test]
fn a_dead_workers_case_goes_back_to_the_front_unchanged_and_a_replacement_starts() {
    let t0 = Instant::now();
    let (mut s, _) = Scheduler::new(tasks(5), params(2));
    let a0 = assigned(&s.handle(Event::Hello { worker: 0 }, t0), 0).expect("w0 case");
    let _a1 = assigned(&s.handle(Event::Hello { worker: 1 }, t0), 1).expect("w1 case");
    let a = s.handle(Event::Gone { worker: 0 }, t0);
    assert_eq!(a, vec![Action::StartWorker { worker: 2 }]);
    let again = assigned(&s.handle(Event::Hello { worker: 2 }, t0), 2).expect("replacement's case");
    assert_eq!(again, a0, "same case, same seed, same attempt");
    assert_eq!(s.counts().respawns, 1);
}

#[test]
fn an_expired_lease_kills_the_worker_its_case_runs_elsewhere_and_its_late_outcome_is_ignored() {
    let t0 = Instant::now();
    let (mut s, _) = Scheduler::new(tasks(2), params(2));
    let held = assigned(&s.handle(Event::Hello { worker: 0 }, t0), 0).expect("case");
    let later = t0 + Duration::from_secs(30);
    let other = assigned(&s.handle(Event::Hello { worker: 1 }, later), 1).expect("case");
    assert!(s.handle(Event::Tick, t0 + Duration::from_secs(59)).is_empty());
    let a = s.handle(Event::Tick, t0 + Duration::from_secs(60));
    assert_eq!(a, vec![Action::KillWorker { worker: 0 }]);
    // The late outcome of the killed worker is not persisted.
    let a = s.handle(one(0, done(held.key)), later);
    assert_eq!(a, vec![Action::NoMoreWork { worker: 0 }]);
    // Its exit starts a replacement, which gets the case back.
    assert_eq!(s.handle(Event::Gone { worker: 0 }, later), vec![Action::StartWorker { worker: 2 }]);
    assert_eq!(assigned(&s.handle(Event::Hello { worker: 2 }, later), 2), Some(held));
    let a = s.handle(one(1, done(other.key)), later);
    assert!(matches!(a[0], Action::Persist { .. }));
}

#[test]
fn a_failed_case_is_retried_up_to_the_limit_then_persisted_as_failed() {
    let t0 = Instant::now();
    let (mut s, _) = Scheduler::new(tasks(1), params(1));
    let mut t = assigned(&s.handle(Event::Hello { worker: 0 }, t0), 0).expect("case");
    for attempt in 1..=2 {
        let a = s.handle(one(0, failed(t.key, "boom")), t0);
        match &a[0] {
            Action::Retry { task, message, .. } => {
                assert_eq!(task.attempt, attempt);
                assert_eq!(message, "boom");
            }
            other => panic!("expected a retry, got {other:?}"),
        }
        t = assigned(&a, 0).expect("the case again");
        assert_eq!(t.attempt, attempt);
    }
    let a = s.handle(one(0, failed(t.key, "boom")), t0);
    match &a[0] {
        Action::Persist { outcome, attempts, .. } => {
            assert!(outcome.is_failed());
            assert_eq!(*attempts, 3);
        }
        other => panic!("expected persist, got {other:?}"),
    }
    assert_eq!(a[1..], [Action::NoMoreWork { worker: 0 }, Action::Done { unfinished: 0 }]);
    assert_eq!(s.counts().failed, 1);
}

#[test]
fn a_parked_worker_gets_a_case_that_comes_back() {
    let t0 = Instant::now();
    let (mut s, _) = Scheduler::new(tasks(2), params(2));
    let first = assigned(&s.handle(Event::Hello { worker: 0 }, t0), 0).expect("case");
    let second = assigned(&s.handle(Event::Hello { worker: 1 }, t0), 1).expect("case");
    let a = s.handle(one(0, done(first.key)), t0);
    assert!(matches!(a[..], [Action::Persist { .. }]), "nothing to give, the request is kept: {a:?}");
    // Worker 1 dies: its case goes to the parked worker 0 (and no replacement is needed).
    let a = s.handle(Event::Gone { worker: 1 }, t0);
    assert_eq!(a, vec![Action::Assign { worker: 0, tasks: vec![second] }]);
}

#[test]
fn after_a_stop_nothing_is_assigned_and_running_cases_may_finish() {
    let t0 = Instant::now();
    let (mut s, _) = Scheduler::new(tasks(5), params(2));
    let held = assigned(&s.handle(Event::Hello { worker: 0 }, t0), 0).expect("case");
    assert!(s.handle(Event::Stop, t0).is_empty());
    assert_eq!(s.handle(Event::Hello { worker: 1 }, t0), vec![Action::NoMoreWork { worker: 1 }]);
    let a = s.handle(one(0, done(held.key)), t0);
    assert!(matches!(a[0], Action::Persist { .. }));
    assert_eq!(a[1..], [Action::NoMoreWork { worker: 0 }, Action::Done { unfinished: 4 }]);
    // Workers leaving after a stop are not replaced.
    assert!(s.handle(Event::Gone { worker: 0 }, t0).is_empty());
}

#[test]
fn a_case_running_past_the_stop_grace_is_killed_and_left_unfinished() {
    let t0 = Instant::now();
    let (mut s, _) = Scheduler::new(tasks(3), params(1));
    let _ = assigned(&s.handle(Event::Hello { worker: 0 }, t0), 0).expect("case");
    s.handle(Event::Stop, t0);
    assert!(s.handle(Event::Tick, t0 + Duration::from_secs(9)).is_empty());
    let a = s.handle(Event::Tick, t0 + Duration::from_secs(10));
    assert_eq!(a, vec![Action::KillWorker { worker: 0 }, Action::Done { unfinished: 3 }]);
    assert!(s.handle(Event::Gone { worker: 0 }, t0).is_empty(), "no replacement after the end");
}

#[test]
fn workers_that_keep_dying_at_start_exhaust_the_respawns_and_abort() {
    let t0 = Instant::now();
    let (mut s, _) = Scheduler::new(tasks(4), params(1));
    let mut started = BTreeSet::from([0u32]);
    let mut worker = 0;
    for _ in 0..3 {
        let a = s.handle(Event::Gone { worker }, t0);
        let Action::StartWorker { worker: w } = a[0] else { panic!("{a:?}") };
        assert!(started.insert(w));
        worker = w;
    }
    let a = s.handle(Event::Gone { worker }, t0);
    assert!(matches!(a[..], [Action::Abort { .. }]), "{a:?}");
    assert!(s.is_finished());
}

#[test]
fn an_empty_sweep_is_done_at_once_and_stragglers_are_sent_home() {
    let (mut s, a) = Scheduler::new(Vec::new(), params(4));
    assert_eq!(a, vec![Action::Done { unfinished: 0 }]);
    assert_eq!(s.handle(Event::Hello { worker: 9 }, Instant::now()), vec![Action::NoMoreWork { worker: 9 }]);
}

#[test]
fn an_outcome_for_a_case_the_worker_does_not_hold_is_not_persisted() {
    let t0 = Instant::now();
    let (mut s, _) = Scheduler::new(tasks(2), params(1));
    let held = assigned(&s.handle(Event::Hello { worker: 0 }, t0), 0).expect("case");
    let a = s.handle(one(0, done(999)), t0);
    assert!(!a.iter().any(|x| matches!(x, Action::Persist { .. })));
    assert_eq!(assigned(&a, 0), Some(held), "the held case is given again");
}

#[test]
fn a_case_that_keeps_killing_its_worker_is_persisted_as_failed_and_the_sweep_goes_on() {
    let t0 = Instant::now();
    let (mut s, _) = Scheduler::new(tasks(2), params(1));
    let mut worker = 0;
    let first = assigned(&s.handle(Event::Hello { worker }, t0), worker).expect("case");
    for _ in 0..3 {
        let a = s.handle(Event::Gone { worker }, t0);
        let Action::StartWorker { worker: w } = a[0] else { panic!("{a:?}") };
        worker = w;
        assert_eq!(assigned(&s.handle(Event::Hello { worker }, t0), worker), Some(first), "same case, unchanged");
    }
    let a = s.handle(Event::Gone { worker }, t0);
    match &a[0] {
        Action::Persist { task, outcome, .. } => {
            assert_eq!(task.key, first.key);
            assert!(outcome.failure.as_str().contains("died"), "{:?}", outcome.failure);
        }
        other => panic!("expected persist, got {other:?}"),
    }
    // Workers that had said hello are replaced without limit: the sweep goes on.
    assert!(matches!(a[1], Action::StartWorker { .. }), "{a:?}");
}

/// Heavy cases 100.., then light cases 200.. .
fn mixed(heavy: u64, light: u64) -> Vec<Job> {
    let mut v = tasks(heavy);
    v.extend((0..light).map(|k| Job { task: task(200 + k), light: true }));
    v
}

fn keys(tasks: &[CaseTask]) -> Vec<u64> {
    tasks.iter().map(|t| t.key).collect()
}

#[test]
fn heavy_cases_go_first_alone_then_light_ones_in_even_shares_of_at_most_max_batch() {
    let t0 = Instant::now();
    // 2 workers, max_batch 4: 1 heavy, then 13 light in shares ceil(left / 2) capped at 4.
    let (mut s, _) = Scheduler::new(mixed(1, 13), params(2));
    assert_eq!(assigned(&s.handle(Event::Hello { worker: 0 }, t0), 0).map(|t| t.key), Some(100));
    let mut sizes = Vec::new();
    let mut next = s.handle(Event::Hello { worker: 1 }, t0);
    let mut worker = 1;
    while let Some(tasks) = batch(&next, worker) {
        sizes.push(tasks.len());
        next = s.handle(Event::Outcomes { worker, outcomes: tasks.iter().map(|t| done(t.key)).collect() }, t0);
        // The outcomes of the whole batch are persisted before the next assignment.
        let assign = next.iter().position(|a| matches!(a, Action::Assign { .. })).unwrap_or(next.len());
        assert_eq!(next[..assign].iter().filter(|a| matches!(a, Action::Persist { .. })).count(), tasks.len());
        worker = 1;
    }
    assert_eq!(sizes, vec![4, 4, 3, 1, 1], "13 → 4 (cap), 9 → 4 (cap), 5 → 3, 2 → 1, 1 → 1");
    assert_eq!(s.counts().done, 13);
}

#[test]
fn a_dead_workers_batch_goes_back_to_the_front_in_order() {
    let t0 = Instant::now();
    let (mut s, _) = Scheduler::new(mixed(0, 10), params(2));
    let first = batch(&s.handle(Event::Hello { worker: 0 }, t0), 0).expect("a batch");
    assert_eq!(keys(&first), vec![200, 201, 202, 203]);
    let second = batch(&s.handle(Event::Hello { worker: 1 }, t0), 1).expect("a batch");
    assert_eq!(keys(&second), vec![204, 205, 206]);
    assert_eq!(s.handle(Event::Gone { worker: 0 }, t0), vec![Action::StartWorker { worker: 2 }]);
    // 7 queued now (the 4 lost, then 207..209): a share of 4, the lost ones first, unchanged.
    let again = batch(&s.handle(Event::Hello { worker: 2 }, t0), 2).expect("a batch");
    assert_eq!(again, first, "same cases, same order, same attempts");
}

#[test]
fn outcomes_that_are_not_the_held_batch_are_not_persisted_and_the_batch_is_given_again() {
    let t0 = Instant::now();
    let (mut s, _) = Scheduler::new(mixed(0, 3), params(1));
    let held = batch(&s.handle(Event::Hello { worker: 0 }, t0), 0).expect("a batch");
    assert_eq!(held.len(), 3);
    // Two of the three, or all three in another order: neither is trusted.
    for outcomes in [vec![done(200), done(201)], vec![done(201), done(200), done(202)]] {
        let a = s.handle(Event::Outcomes { worker: 0, outcomes }, t0);
        assert!(!a.iter().any(|x| matches!(x, Action::Persist { .. })), "{a:?}");
        assert_eq!(batch(&a, 0), Some(held.clone()));
    }
    let a = s.handle(Event::Outcomes { worker: 0, outcomes: held.iter().map(|t| done(t.key)).collect() }, t0);
    assert_eq!(a.iter().filter(|x| matches!(x, Action::Persist { .. })).count(), 3);
    assert_eq!(a.last(), Some(&Action::Done { unfinished: 0 }));
}

#[test]
fn a_failed_case_of_a_batch_is_retried_alone_and_the_others_are_persisted() {
    let t0 = Instant::now();
    let (mut s, _) = Scheduler::new(mixed(0, 3), params(1));
    let held = batch(&s.handle(Event::Hello { worker: 0 }, t0), 0).expect("a batch");
    let outcomes = vec![done(held[0].key), failed(held[1].key, "boom"), done(held[2].key)];
    let a = s.handle(Event::Outcomes { worker: 0, outcomes }, t0);
    assert_eq!(a.iter().filter(|x| matches!(x, Action::Persist { .. })).count(), 2);
    assert!(matches!(&a[1], Action::Retry { task, .. } if task.key == held[1].key && task.attempt == 1), "{a:?}");
    let again = batch(&a, 0).expect("the retry");
    assert_eq!((keys(&again), again[0].attempt), (vec![held[1].key], 1));
}
