//! `tuftsweep run` and `tuftsweep status` from the outside: real coordinators and workers, killed
//! with real signals (issue 4, "What must hold").
//!
//! Most tests run one small sweep, [`SWEEP`]: 2 points × 2 tufts × 10 layers = 40 cases, 32 of
//! them carded with a 24-fibre tuft and one sub-step per tooth step (~0.1–0.3 s each in a debug
//! build), so that a sweep lasts a few seconds and can be killed in the middle. Its
//! uninterrupted 2-worker run is made once ([`reference`]) and every other run is compared with
//! it byte for byte.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::common::procs::{is_running, proc_stat, signal, workers_of};
use crate::common::{binary, csv_column, read_csv, temp_dir, tuftsweep, TempDir};

/// The small sweep: the top layers of a 10-layer lap are carded at 8 thou.
const SWEEP: &str = "\
[grid]
speed_rpm = [500, 900]
gauge_thou = [8]

[config.machine]
layers = 10
[config.tuft]
fibres = 24
tufts = 2
[config.fidelity]
substeps = 1
";
/// Its cases.
const CASES: usize = 40;
/// The sweep file's name (the summary's title is the file name, so every test uses this one).
const SWEEP_NAME: &str = "small-sweep.toml";
/// The journal's magic.
const MAGIC: &[u8] = b"tsjrnl01";
/// The files a finished run leaves, whose bytes do not depend on timing.
const SUMMARY_FILES: [&str; 2] = ["summary.csv", "summary.json"];

/// A sweep test's temporary folder, removed when dropped (also when the test fails).
struct Tmp(TempDir);

impl Tmp {
    fn new(tag: &str) -> Self {
        Tmp(temp_dir(&format!("sweep-{tag}")))
    }
    /// The sweep file, written into the folder.
    fn sweep_file(&self) -> PathBuf {
        let p = self.0.join(SWEEP_NAME);
        std::fs::write(&p, SWEEP).unwrap();
        p
    }
    fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every file of a folder with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            let e = e.unwrap();
            (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap())
        })
        .collect()
}

fn restore(files: &BTreeMap<String, Vec<u8>>, dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    for (name, bytes) in files {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
}

/// `tuftsweep --log-format json run SWEEP --out OUT --workers N EXTRA…`, waited for.
fn run(sweep: &Path, out: &Path, workers: usize, extra: &[&str]) -> Output {
    let w = workers.to_string();
    let mut args = vec!["--log-format", "json", "run", s(sweep), "--out", s(out), "--workers", &w];
    args.extend_from_slice(extra);
    tuftsweep(&args)
}

fn run_ok(sweep: &Path, out: &Path, workers: usize) -> Output {
    let o = run(sweep, out, workers, &[]);
    assert!(o.status.success(), "run into {} with {workers} workers: {}", out.display(), stderr(&o));
    o
}

/// The fields of the JSON log line whose message is `message`.
fn log_fields(o: &Output, message: &str) -> Value {
    stderr(o)
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .map(|v| v["fields"].clone())
        .find(|f| f["message"] == message)
        .unwrap_or_else(|| panic!("no log line {message:?} in\n{}", stderr(o)))
}

/// The keys of the journal's complete records, in file order, and the bytes they end at.
fn journal(path: &Path) -> (Vec<u64>, Vec<usize>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(bytes.len() >= MAGIC.len() && &bytes[..MAGIC.len()] == MAGIC, "not a journal");
    let (mut keys, mut ends) = (Vec::new(), Vec::new());
    let mut pos = MAGIC.len();
    while pos + 8 <= bytes.len() {
        let len = u32::from_le_bytes(bytes[pos..pos + 4].try_into().unwrap()) as usize;
        let end = pos + 8 + len;
        if len == 0 || end > bytes.len() {
            break;
        }
        // The record's first field is the key, a u64 in bincode's varint encoding.
        let p = &bytes[pos + 8..end];
        let key = match p[0] {
            b @ 0..=250 => u64::from(b),
            251 => u64::from(u16::from_le_bytes(p[1..3].try_into().unwrap())),
            252 => u64::from(u32::from_le_bytes(p[1..5].try_into().unwrap())),
            253 => u64::from_le_bytes(p[1..9].try_into().unwrap()),
            b => panic!("a key's varint cannot start with {b}"),
        };
        keys.push(key);
        ends.push(end);
        pos = end;
    }
    (keys, ends)
}

fn journal_records(dir: &Path) -> usize {
    let p = dir.join("journal.bin");
    if !p.exists() || std::fs::metadata(&p).map_or(0, |m| m.len()) < MAGIC.len() as u64 {
        return 0;
    }
    journal(&p).0.len()
}

/// The sweep's keys, from `--dry-run`.
fn dry_run_keys(sweep: &Path) -> BTreeSet<String> {
    let o = tuftsweep(&["run", s(sweep), "--dry-run"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let keys: BTreeSet<String> =
        String::from_utf8_lossy(&o.stdout).lines().skip(1).map(|l| l.split(' ').next().unwrap().to_owned()).collect();
    assert_eq!(keys.len(), CASES);
    keys
}

fn cases_csv_keys(dir: &Path) -> Vec<String> {
    let (header, rows) = read_csv(&dir.join("cases.csv"));
    assert_eq!(header.first().map(String::as_str), Some("key"), "{header:?}");
    rows.into_iter().map(|mut r| r.swap_remove(0)).collect()
}

/// A column of cases.csv.
fn cases_csv_column(dir: &Path, name: &str) -> Vec<String> {
    csv_column(&dir.join("cases.csv"), name)
}

/// Every case of the sweep exactly once, in the journal and in cases.csv.
fn assert_every_case_once(dir: &Path, expected: &BTreeSet<String>) {
    let (keys, _) = journal(&dir.join("journal.bin"));
    let hex: Vec<String> = keys.iter().map(|k| format!("{k:016x}")).collect();
    let unique: BTreeSet<String> = hex.iter().cloned().collect();
    assert_eq!(hex.len(), unique.len(), "a case is in the journal twice: {hex:?}");
    assert_eq!(&unique, expected, "the journal's cases are not the sweep's");
    let rows = cases_csv_keys(dir);
    assert_eq!(rows.len(), CASES, "cases.csv: one row per case");
    assert_eq!(&rows.iter().cloned().collect::<BTreeSet<_>>(), expected, "cases.csv's cases are not the sweep's");
}

fn assert_same_summary(dir: &Path, what: &str) {
    let r = reference();
    for f in SUMMARY_FILES {
        let got = std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{what}: {f}: {e}"));
        assert!(
            got == r.files[f],
            "{what}: {f} differs from the uninterrupted run's:\n{}",
            String::from_utf8_lossy(&got)
        );
    }
}

/// The uninterrupted 2-worker run of [`SWEEP`]: its folder's files and its keys.
struct Reference {
    files: BTreeMap<String, Vec<u8>>,
    keys: BTreeSet<String>,
}

fn reference() -> &'static Reference {
    static R: OnceLock<Reference> = OnceLock::new();
    R.get_or_init(|| {
        let t = Tmp::new("reference");
        let sweep = t.sweep_file();
        let out = t.join("out");
        run_ok(&sweep, &out, 2);
        let keys = dry_run_keys(&sweep);
        assert_every_case_once(&out, &keys);
        let files = snapshot(&out);
        // The summary is not trivial: carded cases with different W.
        let carded: Vec<String> = cases_csv_column(&out, "carded");
        assert_eq!(carded.iter().filter(|c| *c == "true").count(), 32, "the sweep's carded cases");
        let ws: BTreeSet<String> = cases_csv_column(&out, "w_percent").into_iter().collect();
        assert!(ws.len() > 3, "W should vary between cases: {ws:?}");
        Reference { files, keys }
    })
}

/// A coordinator started in the background; killed (SIGKILL) and reaped if dropped running.
struct Coordinator {
    child: Child,
    stderr_file: PathBuf,
}

impl Coordinator {
    fn start(sweep: &Path, out: &Path, workers: usize, stderr_file: PathBuf) -> Self {
        let err = std::fs::File::create(&stderr_file).unwrap();
        let child = Command::new(binary("tuftsweep"))
            .args(["--log-format", "json", "run", s(sweep), "--out", s(out), "--workers", &workers.to_string()])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(err)
            .spawn()
            .expect("start tuftsweep run");
        Coordinator { child, stderr_file }
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr_file).unwrap_or_default()
    }

    /// Waits for its exit, at most `limit`.
    fn wait(&mut self, limit: Duration) -> ExitStatus {
        let t = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            if t.elapsed() > limit {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!("the coordinator did not exit within {limit:?}:\n{}", self.stderr());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Waits until the journal in `out` holds at least `n` records; the coordinator must still
    /// run then, with its journal short of the whole sweep.
    fn wait_for_records(&mut self, out: &Path, n: usize) -> usize {
        let t = Instant::now();
        loop {
            let have = journal_records(out);
            if have >= n {
                assert!(have < CASES, "the sweep ended before it could be interrupted ({have} cases)");
                assert!(self.child.try_wait().unwrap().is_none(), "the coordinator exited:\n{}", self.stderr());
                return have;
            }
            if let Some(status) = self.child.try_wait().unwrap() {
                panic!("the coordinator exited ({status}) with {have} cases:\n{}", self.stderr());
            }
            assert!(t.elapsed() < Duration::from_secs(60), "no {n} cases in the journal after 60 s");
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Coordinator {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// The workers of the run in `out` that are children of `coordinator`, at least one.
fn children_workers(coordinator: u32, out: &Path) -> Vec<u32> {
    let t = Instant::now();
    loop {
        let pids: Vec<u32> = workers_of(out)
            .into_iter()
            .filter(|&p| matches!(proc_stat(p), Some((_, _, ppid)) if ppid == coordinator))
            .collect();
        if !pids.is_empty() {
            return pids;
        }
        assert!(t.elapsed() < Duration::from_secs(10), "no worker of coordinator {coordinator} found");
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn a_sweep_gives_the_same_summary_with_1_2_and_3_workers() {
    let r = reference();
    let t = Tmp::new("workers");
    let sweep = t.sweep_file();
    for workers in [1, 3] {
        let out = t.join(&format!("w{workers}"));
        run_ok(&sweep, &out, workers);
        assert_same_summary(&out, &format!("{workers} workers"));
        assert_every_case_once(&out, &r.keys);
        let ids: BTreeSet<String> = cases_csv_column(&out, "worker").into_iter().collect();
        if workers == 1 {
            assert_eq!(ids, BTreeSet::from(["0".to_owned()]), "one worker ran every case");
        } else {
            assert!(ids.len() > 1, "3 workers: the cases ran on {ids:?}");
        }
    }
}

#[test]
fn dry_run_lists_every_case_and_writes_nothing() {
    let t = Tmp::new("dry-run");
    let out = t.join("never");
    let o = tuftsweep(&["run", "--dry-run", "--tufts", "1", "--layers", "3", "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("key point speed_rpm gauge_thou tuft layer"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(' ').collect()).collect();
    assert_eq!(rows.len(), 27, "9 points × 1 tuft × 3 layers:\n{text}");
    let mut keys = BTreeSet::new();
    let mut cases = BTreeSet::new();
    for r in &rows {
        assert_eq!(r.len(), 6, "{r:?}");
        assert!(r[0].len() == 16 && r[0].bytes().all(|b| b.is_ascii_hexdigit()), "not a 16-hex key: {r:?}");
        keys.insert(r[0]);
        assert_eq!(r[4], "0");
        cases.insert((r[2], r[3], r[5]));
    }
    assert_eq!(keys.len(), 27, "the keys are distinct");
    assert_eq!(cases.len(), 27, "every (speed, gauge, layer) once");
    let points: BTreeSet<(&str, &str)> = rows.iter().map(|r| (r[2], r[3])).collect();
    let expected: BTreeSet<(&str, &str)> = [
        ("500", "8"),
        ("600", "8"),
        ("700", "8"),
        ("800", "8"),
        ("900", "8"),
        ("700", "10"),
        ("700", "12"),
        ("700", "14"),
        ("700", "16"),
    ]
    .into();
    assert_eq!(points, expected);
    let layers: BTreeSet<&str> = rows.iter().map(|r| r[5]).collect();
    assert_eq!(layers, ["1", "2", "3"].into());
    assert!(!out.exists(), "--dry-run created {}", out.display());
    // The same listing twice (the keys are stable).
    let again = tuftsweep(&["run", "--dry-run", "--tufts", "1", "--layers", "3"]);
    assert_eq!(again.stdout, o.stdout);
}

#[test]
fn rerunning_a_finished_sweep_runs_nothing_and_keeps_the_summary() {
    let r = reference();
    let t = Tmp::new("rerun");
    let sweep = t.sweep_file();
    let out = t.join("out");
    restore(&r.files, &out);
    let o = run_ok(&sweep, &out, 2);
    let f = log_fields(&o, "sweep");
    assert_eq!((f["already_done"].as_u64(), f["to_run"].as_u64()), (Some(CASES as u64), Some(0)), "{f}");
    assert_same_summary(&out, "the rerun");
    let journal = std::fs::read(out.join("journal.bin")).unwrap();
    assert_eq!(journal.len(), r.files["journal.bin"].len(), "the journal's length changed");
    assert!(journal == r.files["journal.bin"], "the journal changed");
    assert_every_case_once(&out, &r.keys);
}

#[test]
fn a_sigkilled_worker_loses_no_case() {
    let r = reference();
    let t = Tmp::new("kill-worker");
    let sweep = t.sweep_file();
    let out = t.join("out");
    let mut c = Coordinator::start(&sweep, &out, 2, t.join("stderr"));
    let before = c.wait_for_records(&out, 6);
    let workers = children_workers(c.pid(), &out);
    let victim = workers[0];
    signal(victim, "KILL");
    let status = c.wait(Duration::from_secs(120));
    assert!(status.success(), "{status}:\n{}", c.stderr());
    assert!(!is_running(victim), "the killed worker {victim} runs");
    assert_every_case_once(&out, &r.keys);
    assert_same_summary(&out, "after a worker was killed");
    // A replacement (worker id ≥ 2) was started and ran cases.
    let ids: BTreeSet<u32> = cases_csv_column(&out, "worker").iter().map(|w| w.parse().unwrap()).collect();
    assert!(ids.iter().any(|&w| w >= 2), "no replacement worker ran a case (killed after {before}): {ids:?}");
    assert!(workers_of(&out).is_empty(), "workers left running");
}

#[test]
fn a_sigkilled_coordinator_resumes_from_its_journal() {
    let r = reference();
    let t = Tmp::new("kill-coordinator");
    let sweep = t.sweep_file();
    let out = t.join("out");
    let mut c = Coordinator::start(&sweep, &out, 2, t.join("stderr"));
    c.wait_for_records(&out, 8);
    let workers = children_workers(c.pid(), &out);
    let status = tuftsweep(&["status", s(&out)]);
    assert!(String::from_utf8_lossy(&status.stdout).contains("state            running"), "{status:?}");
    // A second coordinator on the folder is refused while this one holds it.
    let second = run(&sweep, &out, 1, &[]);
    assert_eq!(second.status.code(), Some(2), "{}", stderr(&second));
    assert!(stderr(&second).contains("another tuftsweep run is using this folder"), "{}", stderr(&second));
    signal(c.pid(), "KILL");
    let st = c.wait(Duration::from_secs(10));
    assert!(!st.success());
    let killed_at = Instant::now();
    // The orphans notice that their parent is gone and exit on their own.
    while workers.iter().any(|&w| is_running(w)) {
        assert!(
            killed_at.elapsed() < Duration::from_secs(5),
            "workers {workers:?} still run 5 s after the coordinator died"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(workers_of(&out).is_empty(), "workers of the killed coordinator left running");
    let done = journal_records(&out);
    assert!((1..CASES).contains(&done), "{done} cases in the journal");

    let o = run_ok(&sweep, &out, 2);
    let f = log_fields(&o, "sweep");
    assert_eq!(
        (f["already_done"].as_u64(), f["to_run"].as_u64()),
        (Some(done as u64), Some((CASES - done) as u64)),
        "the restart runs only what is missing: {f}"
    );
    assert_every_case_once(&out, &r.keys);
    assert_same_summary(&out, "after the coordinator was killed and restarted");
}

#[test]
fn a_torn_last_record_is_run_again() {
    let r = reference();
    let t = Tmp::new("torn");
    let sweep = t.sweep_file();
    let out = t.join("out");
    restore(&r.files, &out);
    let path = out.join("journal.bin");
    let full = std::fs::read(&path).unwrap();
    std::fs::write(&path, &full[..full.len() - 5]).unwrap();
    let (keys, _) = journal(&path);
    assert_eq!(keys.len(), CASES - 1);
    let o = run_ok(&sweep, &out, 2);
    let f = log_fields(&o, "sweep");
    assert_eq!((f["already_done"].as_u64(), f["to_run"].as_u64()), (Some(CASES as u64 - 1), Some(1)), "{f}");
    assert!(stderr(&o).contains("torn"), "no warning about the torn record:\n{}", stderr(&o));
    assert_every_case_once(&out, &r.keys);
    assert_same_summary(&out, "after a torn record");
}

#[test]
fn bad_input_exits_2_and_overwrites_nothing() {
    let r = reference();
    let t = Tmp::new("bad-input");
    let out = t.join("out");
    restore(&r.files, &out);
    let before = snapshot(&out);
    let write = |name: &str, text: &str| {
        let p = t.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let unknown = write("unknown-field.toml", &SWEEP.replace("fibres = 24", "fibres = 24\nfibers = 30"));
    let negative = write("negative-speed.toml", &SWEEP.replace("[500, 900]", "[500, -900]"));
    let missing = t.join("no-such-sweep.toml");
    let folder = t.join("a-folder.toml");
    std::fs::create_dir(&folder).unwrap();
    let cases: [(&Path, &[&str]); 4] = [
        (&unknown, &["unknown-field.toml", "fibers"]),
        (&negative, &["negative-speed.toml", "speed_rpm", "-900"]),
        (&missing, &["no-such-sweep.toml"]),
        (&folder, &["a-folder.toml"]),
    ];
    for (file, names) in cases {
        let o = run(file, &out, 2, &[]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{}: {err}", file.display());
        for n in names {
            assert!(err.contains(n), "{}: the message does not name {n:?}: {err}", file.display());
        }
        assert!(snapshot(&out) == before, "{}: the run folder changed", file.display());
    }
    // The folder of another sweep (another speed): refused, untouched.
    let other = write(SWEEP_NAME, &SWEEP.replace("[500, 900]", "[500, 800]"));
    let o = run(&other, &out, 2, &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("another sweep") && err.contains(s(&out)), "{err}");
    assert!(snapshot(&out) == before, "another sweep changed the run folder");
}

#[test]
fn sigint_stops_the_sweep_and_says_how_to_resume() {
    let r = reference();
    let t = Tmp::new("sigint");
    let sweep = t.sweep_file();
    let out = t.join("out");
    let mut c = Coordinator::start(&sweep, &out, 2, t.join("stderr"));
    c.wait_for_records(&out, 6);
    let workers = children_workers(c.pid(), &out);
    signal(c.pid(), "INT");
    let status = c.wait(Duration::from_secs(45));
    let err = c.stderr();
    assert!(!status.success(), "exit {status} after SIGINT:\n{err}");
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.contains("Run the same command again to resume"), "{err}");
    for w in &workers {
        assert!(!is_running(*w), "worker {w} runs after the coordinator stopped");
    }
    assert!(workers_of(&out).is_empty(), "workers left running: {:?}", workers_of(&out));
    let done = journal_records(&out);
    assert!(done < CASES, "SIGINT did not stop the sweep ({done} cases)");
    assert_eq!(cases_csv_keys(&out).len(), done, "cases.csv holds the finished cases");

    let o = run_ok(&sweep, &out, 2);
    let f = log_fields(&o, "sweep");
    assert_eq!(f["already_done"].as_u64(), Some(done as u64), "{f}");
    assert_every_case_once(&out, &r.keys);
    assert_same_summary(&out, "after SIGINT and a rerun");
}

#[test]
fn status_reports_done_and_total() {
    let r = reference();
    let t = Tmp::new("status");
    let out = t.join("out");
    restore(&r.files, &out);
    let status = |expect: &str| {
        let o = tuftsweep(&["status", s(&out)]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(text.contains(expect), "expected {expect:?} in:\n{text}");
        assert!(text.contains("not running"), "{text}");
        text
    };
    status(&format!("{CASES} / {CASES} done (100.0 %), 0 failed, 32 carded, "));
    // A stopped sweep: the journal cut after 15 records, then inside the 15th.
    let path = out.join("journal.bin");
    let (_, ends) = journal(&path);
    let full = std::fs::read(&path).unwrap();
    std::fs::write(&path, &full[..ends[14]]).unwrap();
    status(&format!("15 / {CASES} done (37.5 %)"));
    std::fs::write(&path, &full[..ends[14] - 3]).unwrap();
    status(&format!("14 / {CASES} done (35.0 %)"));
    assert_eq!(std::fs::metadata(&path).unwrap().len() as usize, ends[14] - 3, "status changed the journal");
    // Not a run folder: bad input.
    let o = tuftsweep(&["status", s(&t.0)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("manifest.json"), "{}", stderr(&o));
}

#[test]
fn a_case_that_fails_is_recorded_with_its_reason_the_sweep_goes_on_and_exits_1() {
    // 400 fibres do not fit a 0.05 mm box: the tuft cannot be made, so each of its cases fails
    // (after its retries) with generation's reason.
    let t = Tmp::new("failing");
    let sweep = t.join("no-tuft.toml");
    std::fs::write(&sweep, SWEEP.replace("fibres = 24\n", "fibres = 400\nbox_mm = [4.3, 0.05, 0.05]\n")).unwrap();
    let out = t.join("out");
    let o = run(&sweep, &out, 1, &["--tufts", "1", "--layers", "2"]);
    assert_eq!(o.status.code(), Some(1), "a sweep with failed cases exits 1: {}", stderr(&o));
    assert!(stderr(&o).contains("4 of 4 cases failed after their retries"), "{}", stderr(&o));
    let statuses = cases_csv_column(&out, "status");
    assert_eq!(statuses, vec!["failed"; 4], "2 points x 2 layers");
    let f = log_fields(&o, "case failed");
    assert!(f["failure"].as_str().is_some_and(|m| m.starts_with("generating tuft 0")), "{f}");
    assert!([500.0, 900.0].map(Some).contains(&f["speed_rpm"].as_f64()), "the point is named: {f}");
    assert_eq!(f["gauge_thou"].as_f64(), Some(8.0), "{f}");
    assert!(f["attempts"].as_u64().is_some_and(|a| a >= 2), "retried before it is recorded: {f}");
    let status = tuftsweep(&["status", s(&out)]);
    assert!(String::from_utf8_lossy(&status.stdout).contains("4 / 4 done (100.0 %), 4 failed"), "{status:?}");
}

#[test]
fn a_case_that_breaks_an_invariant_is_done_counted_and_reported() {
    // A tooth tip of 1 nm: the tip radius is only the card invariant's limit (no physics uses
    // it), so every carded case's point is "off" its tooth and breaks the invariant.
    let t = Tmp::new("broken");
    let sweep = t.join("tiny-tip.toml");
    std::fs::write(&sweep, SWEEP.replace("layers = 10\n", "layers = 10\ntip_radius_mm = 1e-6\n")).unwrap();
    let out = t.join("out");
    let o = run(&sweep, &out, 2, &["--tufts", "1", "--layers", "4"]);
    assert!(o.status.success(), "a broken invariant is not a failure: {}", stderr(&o));
    let (carded, broken) = (cases_csv_column(&out, "carded"), cases_csv_column(&out, "broken"));
    assert!(cases_csv_column(&out, "status").iter().all(|s| s == "done"));
    assert!(cases_csv_column(&out, "w_percent").iter().all(|w| w.parse::<f64>().is_ok()), "W is kept");
    for (c, b) in carded.iter().zip(&broken) {
        assert_eq!(c == "true", b.contains("carded point"), "carded {c}, broken {b:?}");
    }
    let n = carded.iter().filter(|c| *c == "true").count();
    assert!(n >= 1, "no carded case among {carded:?}");
    let summary = out.join("summary.csv");
    let count =
        |name: &str| -> Vec<usize> { csv_column(&summary, name).iter().map(|f| f.parse().expect("a count")).collect() };
    let (carded_per_point, broken_per_point) = (count("carded"), count("broken"));
    assert_eq!(carded_per_point, broken_per_point, "every carded case of a point broke");
    let sum = |v: &[usize]| v.iter().sum::<usize>();
    assert_eq!((sum(&carded_per_point), sum(&broken_per_point)), (n, n), "{carded_per_point:?}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains(&format!("Cases that broke an invariant ({n};")), "{report}");
    let f = log_fields(&o, "case broke an invariant");
    assert!(f["broken"].as_str().is_some_and(|b| b.contains("carded point")), "{f}");
    assert!(f["speed_rpm"].as_f64().is_some() && f["gauge_thou"].as_f64().is_some(), "the point is named: {f}");
    let status = tuftsweep(&["status", s(&out)]);
    assert!(String::from_utf8_lossy(&status.stdout).contains(&format!("{n} carded, {n} broke an invariant")));
}
