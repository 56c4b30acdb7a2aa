//! Dispatch tests with the real `tuftsweep-worker` (build it first: `cargo build -p worker`).
//! The cases are below the gauge (layers 1..=5 at 8 thou) on small tufts, so they need no
//! dynamics.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::*;

fn run_id(tag: &str) -> String {
    format!("tswt-{tag}-{}", std::process::id())
}

/// What the run `run_id` left in /dev/shm and in iceoryx2's service and node folders (its files
/// are named `<run id>_…`; a node's are in a folder of its own).
fn leftovers(run_id: &str) -> Vec<String> {
    let prefix = format!("{run_id}_");
    let global = shared::protocol::iceoryx2::config::Config::default().global;
    let (services, nodes) = (global.service_dir().to_string(), global.node_dir().to_string());
    let files = |d: &Path| -> Vec<PathBuf> {
        std::fs::read_dir(d).map(|es| es.flatten().map(|e| e.path()).collect()).unwrap_or_default()
    };
    let mut all: Vec<PathBuf> = [Path::new("/dev/shm"), Path::new(&services)].into_iter().flat_map(files).collect();
    all.extend(files(Path::new(&nodes)).iter().flat_map(|d| files(d)));
    all.retain(|p| p.file_name().is_some_and(|f| f.to_string_lossy().starts_with(&prefix)));
    all.iter().map(|p| p.display().to_string()).collect()
}

fn config_file(dir: &Path) -> PathBuf {
    let p = dir.join("case.toml");
    std::fs::write(&p, "[tuft]\nfibres = 40\n").expect("writing the test configuration");
    p
}

/// `tufts` × layers 1..=5 at 700 rpm, 8 thou, keys from `base`, dispatched as light (batched)
/// or heavy (one per assignment) cases.
fn below_gauge(base: u64, tufts: u32, light: bool) -> Vec<Job> {
    let mut v = Vec::new();
    for tuft in 0..tufts {
        for layer in 1..=5 {
            let key = base + u64::from(tuft) * 10 + u64::from(layer);
            let task = CaseTask { key, point: 0, tuft, layer, attempt: 0, at: shared::config::Point::new(700.0, 8.0) };
            v.push(Job { task, light });
        }
    }
    v
}

fn options(tag: &str, workers: usize, config: PathBuf) -> DispatchOptions {
    let exe = find_worker_exe().expect("tuftsweep-worker is built (cargo build -p worker)");
    let mut o = DispatchOptions::new(run_id(tag), workers, exe, config);
    o.progress_every = Duration::from_secs(60);
    o
}

/// Records every finished case; optionally does something on the n-th.
#[derive(Default)]
struct Record {
    seen: BTreeMap<u64, (CaseSummary, u32, u32)>,
    duplicates: Vec<u64>,
    workers: Vec<u32>,
    on_nth: Option<(usize, Box<dyn FnMut()>)>,
    commits: usize,
}

impl Sink for Record {
    fn finished(&mut self, task: &CaseTask, outcome: &CaseSummary, worker: u32, attempts: u32) -> anyhow::Result<()> {
        if self.seen.insert(task.key, (*outcome, worker, attempts)).is_some() {
            self.duplicates.push(task.key);
        }
        self.workers.push(worker);
        if let Some((n, f)) = &mut self.on_nth {
            if self.seen.len() == *n {
                f();
            }
        }
        Ok(())
    }

    fn commit(&mut self) -> anyhow::Result<()> {
        self.commits += 1;
        Ok(())
    }

    fn progress(&mut self, _p: &Progress) {}
}

fn assert_all_once(rec: &Record, jobs: &[Job]) {
    assert!(rec.duplicates.is_empty(), "persisted twice: {:?}", rec.duplicates);
    let want: Vec<u64> = jobs.iter().map(|j| j.task.key).collect();
    let mut want = want;
    want.sort_unstable();
    let got: Vec<u64> = rec.seen.keys().copied().collect();
    assert_eq!(got, want);
    for (key, (o, _, _)) in &rec.seen {
        assert!(!o.is_failed(), "case {key} failed: {}", o.failure.as_str());
        assert_eq!(o.reason(), Some(shared::sim::Reason::BelowGauge));
    }
}

/// The pid of this process's child running as `--worker id` of `run`.
fn worker_pid(run: &str, id: u32) -> Option<u32> {
    let me = std::process::id();
    for entry in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else { continue };
        // Fields after the ")" of the command: state, ppid, ...
        let ppid = stat.rsplit_once(')').and_then(|(_, rest)| rest.split_whitespace().nth(1)?.parse::<u32>().ok());
        if ppid != Some(me) {
            continue;
        }
        let Ok(cmd) = std::fs::read(entry.path().join("cmdline")) else { continue };
        let args: Vec<String> = cmd.split(|b| *b == 0).map(|a| String::from_utf8_lossy(a).into_owned()).collect();
        let has = |flag: &str, value: &str| args.windows(2).any(|w| w[0] == flag && w[1] == value);
        if has("--run", run) && has("--worker", &id.to_string()) {
            return Some(pid);
        }
    }
    None
}

#[test]
fn below_gauge_cases_on_two_workers_complete_each_exactly_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    for light in [false, true] {
        let tasks = below_gauge(1000, 4, light);
        let opts = options(if light { "two-light" } else { "two" }, 2, config_file(dir.path()));
        let mut rec = Record::default();
        let end = dispatch(tasks.clone(), &opts, &mut rec).expect("dispatch");
        assert_eq!(end, DispatchEnd::Completed);
        assert_all_once(&rec, &tasks);
        assert!(rec.seen.values().all(|(_, _, attempts)| *attempts == 1));
        // Heavy cases commit one by one (or two, when both workers answer in one wake); light
        // ones in batches: 20 cases on 2 workers are 5 assignments (shares of 10, 5, 3, 1, 1).
        if light {
            assert!(rec.commits <= 5, "{} commits for 20 light cases", rec.commits);
        } else {
            assert!(rec.commits >= 10, "{} commits for 20 heavy cases", rec.commits);
        }
    }
}

/// A sink that SIGKILLs worker 0 of `run` when the `n`-th case is recorded.
fn kill_worker_0_at(run: &str, n: usize) -> Record {
    let run = run.to_owned();
    Record {
        on_nth: Some((
            n,
            Box::new(move || {
                let pid = worker_pid(&run, 0).expect("worker 0 runs");
                let status = std::process::Command::new("kill").args(["-KILL", &pid.to_string()]).status();
                assert!(status.map(|s| s.success()).unwrap_or(false), "kill -KILL {pid}");
            }),
        )),
        ..Record::default()
    }
}

#[test]
fn a_sigkilled_worker_holding_a_batch_loses_none_of_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let tasks = below_gauge(9000, 8, true);
    let mut opts = options("kill-batch", 2, config_file(dir.path()));
    // Batches of at most 5 light cases of ≥ 20 ms: worker 0 is killed once 5 cases are in, while
    // it holds a batch.
    opts.max_batch = 5;
    opts.worker_args = vec!["--test-delay-ms".into(), "20".into()];
    let mut rec = kill_worker_0_at(&opts.run_id, 5);
    let end = dispatch(tasks.clone(), &opts, &mut rec).expect("dispatch");
    assert_eq!(end, DispatchEnd::Completed);
    assert_all_once(&rec, &tasks);
    assert!(rec.workers.iter().any(|&w| w >= 2), "a replacement worker ran cases: {:?}", rec.workers);
}

#[test]
fn a_sigkilled_worker_loses_no_case_and_is_replaced() {
    let dir = tempfile::tempdir().expect("tempdir");
    let tasks = below_gauge(2000, 8, false);
    let mut opts = options("kill", 2, config_file(dir.path()));
    // 40 cases of ≥ 20 ms on 2 workers: ~0.4 s, so the kill lands mid-sweep.
    opts.worker_args = vec!["--test-delay-ms".into(), "20".into()];
    let mut rec = kill_worker_0_at(&opts.run_id, 4);
    let end = dispatch(tasks.clone(), &opts, &mut rec).expect("dispatch");
    assert_eq!(end, DispatchEnd::Completed);
    assert_all_once(&rec, &tasks);
    assert!(rec.workers.iter().any(|&w| w >= 2), "a replacement worker ran cases: {:?}", rec.workers);
    assert_eq!(leftovers(&opts.run_id), Vec::<String>::new(), "the killed worker's resources are removed");
    let after_kill: Vec<u32> = rec.workers[4..].to_vec();
    assert!(after_kill.iter().filter(|&&w| w == 0).count() <= 1, "worker 0 was killed: {after_kill:?}");
}

#[test]
fn a_worker_of_another_protocol_version_is_rejected() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut opts = options("version", 1, config_file(dir.path()));
    opts.worker_args = vec!["--fake-protocol-version".into(), "999".into()];
    let mut rec = Record::default();
    let err = dispatch(below_gauge(3000, 1, false), &opts, &mut rec).expect_err("a mismatch is an error");
    let msg = format!("{err:#}");
    assert!(msg.contains("protocol version 999"), "{msg}");
    assert!(rec.seen.is_empty());
    assert_eq!(leftovers(&opts.run_id), Vec::<String>::new(), "a dispatch that failed leaves nothing");
}

#[test]
fn two_dispatches_with_different_run_ids_at_once_do_not_meet() {
    let dir = tempfile::tempdir().expect("tempdir");
    let config = config_file(dir.path());
    let run_one = |tag: &'static str, base: u64, config: PathBuf| {
        std::thread::spawn(move || {
            let tasks = below_gauge(base, 3, false);
            let mut opts = options(tag, 1, config);
            opts.worker_args = vec!["--test-delay-ms".into(), "5".into()];
            let mut rec = Record::default();
            let end = dispatch(tasks.clone(), &opts, &mut rec).map_err(|e| format!("{e:#}"));
            (end, rec.seen.keys().copied().collect::<Vec<_>>(), tasks.iter().map(|j| j.task.key).collect::<Vec<_>>())
        })
    };
    let a = run_one("par-a", 4000, config.clone());
    let b = run_one("par-b", 5000, config);
    for h in [a, b] {
        let (end, got, mut want) = h.join().expect("thread");
        assert_eq!(end, Ok(DispatchEnd::Completed));
        want.sort_unstable();
        assert_eq!(got, want, "each dispatch sees exactly its own cases");
    }
}

#[test]
fn a_second_dispatch_of_the_same_run_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let config = config_file(dir.path());
    let mut opts = options("same", 1, config);
    opts.worker_args = vec!["--test-delay-ms".into(), "50".into()];
    let first = {
        let opts = opts.clone();
        std::thread::spawn(move || {
            let mut rec = Record::default();
            dispatch(below_gauge(6000, 2, false), &opts, &mut rec).map_err(|e| format!("{e:#}"))
        })
    };
    std::thread::sleep(Duration::from_millis(150));
    let mut rec = Record::default();
    let second = dispatch(below_gauge(7000, 1, false), &opts, &mut rec);
    let msg = format!("{:#}", second.expect_err("the run is taken"));
    assert!(msg.contains("another coordinator"), "{msg}");
    assert_eq!(first.join().expect("thread"), Ok(DispatchEnd::Completed));
}

#[test]
fn sigint_stops_the_dispatch_lets_running_cases_finish_and_stops_the_workers() {
    // The signal goes to the whole test process, whose other tests' WaitSets would see it too:
    // run the real test alone in a child test process.
    let exe = std::env::current_exe().expect("the test binary");
    let out = std::process::Command::new(exe)
        .args(["--ignored", "--exact", "dispatch::tests::sigint_inner", "--test-threads=1", "--nocapture"])
        .output()
        .expect("running the inner test");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "inner test failed:\n{stderr}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("1 passed"), "{stderr}");
}

#[test]
#[ignore = "run by sigint_stops_the_dispatch_lets_running_cases_finish_and_stops_the_workers"]
fn sigint_inner() {
    let dir = tempfile::tempdir().expect("tempdir");
    let tasks = below_gauge(8000, 8, false);
    let mut opts = options("sigint", 2, config_file(dir.path()));
    opts.worker_args = vec!["--test-delay-ms".into(), "30".into()];
    let run = opts.run_id.clone();
    let mut rec = Record {
        on_nth: Some((
            3,
            Box::new(|| {
                let me = std::process::id().to_string();
                let status = std::process::Command::new("kill").args(["-INT", &me]).status();
                assert!(status.map(|s| s.success()).unwrap_or(false), "kill -INT {me}");
                wait_until_sigint_delivered();
            }),
        )),
        ..Record::default()
    };
    let end = dispatch(tasks.clone(), &opts, &mut rec).expect("dispatch");
    let DispatchEnd::Interrupted { unfinished } = end else { panic!("expected an interrupt, got {end:?}") };
    assert!(unfinished > 0);
    assert_eq!(rec.seen.len() + unfinished, tasks.len(), "every case is either persisted or unfinished");
    assert!(rec.duplicates.is_empty());
    // Cases running at the stop were let finish, and nothing new was started: the signal is seen
    // at the next wake, so the other worker's outcome may be persisted in the same wake as the
    // third (1), and each worker may finish the case it was given with it (2).
    assert!(rec.seen.len() <= 3 + 1 + 2, "{} persisted", rec.seen.len());
    for id in 0..4 {
        assert_eq!(worker_pid(&run, id), None, "worker {id} still runs");
    }
}

/// Blocks until no SIGINT is pending for the process. `kill` signals the process, and the kernel
/// may hand the signal to another thread of the test binary (the harness's), which a loaded
/// machine may not run for tens of milliseconds: meanwhile this dispatch would go on assigning
/// 30 ms cases (CI once saw 7 persisted, not 6). Waiting here, inside the sink, lets the dispatch
/// go on only once the stop is requested, as in the coordinator, whose one thread takes it.
fn wait_until_sigint_delivered() {
    const SIGINT_BIT: u64 = 1 << 1;
    let pending = || {
        let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
        status
            .lines()
            .filter_map(|l| l.strip_prefix("ShdPnd:").or_else(|| l.strip_prefix("SigPnd:")))
            .any(|mask| u64::from_str_radix(mask.trim(), 16).expect("a signal mask") & SIGINT_BIT != 0)
    };
    let start = std::time::Instant::now();
    while pending() {
        assert!(start.elapsed() < Duration::from_secs(10), "SIGINT still pending after 10 s");
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Dispatch overhead: `cargo test -p coordinator --release dispatch_overhead -- --ignored --nocapture`.
#[test]
#[ignore = "a measurement, not a check"]
fn dispatch_overhead() {
    let dir = tempfile::tempdir().expect("tempdir");
    let n: u32 = std::env::var("TSW_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(4000);
    // Four tufts (generated once per worker), layers 1..=5 (light: batched), n distinct keys.
    let tasks: Vec<Job> = (0..n)
        .map(|i| Job {
            task: CaseTask {
                key: 10_000 + u64::from(i),
                point: 0,
                tuft: i % 4,
                layer: 1 + i % 5,
                attempt: 0,
                at: shared::config::Point::new(700.0, 8.0),
            },
            light: true,
        })
        .collect();
    let opts = options("bench", 2, config_file(dir.path()));
    let mut rec = Record::default();
    let start = Instant::now();
    let end = dispatch(tasks.clone(), &opts, &mut rec).expect("dispatch");
    let s = start.elapsed().as_secs_f64();
    let busy: f64 = rec.seen.values().map(|(o, _, _)| o.seconds).sum();
    eprintln!("time inside cases (W of the tuft as generated), summed over workers: {busy:.3} s");
    assert_eq!(end, DispatchEnd::Completed);
    assert_all_once(&rec, &tasks);
    eprintln!("{} cases on 2 workers in {s:.3} s: {:.0} cases/s", tasks.len(), tasks.len() as f64 / s);
}
