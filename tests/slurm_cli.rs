//! A sweep as a Slurm job array on a real Slurm (issue 31): `tuftsweep slurm --submit` a small
//! sweep as 3 tasks, cancel one while it runs, re-submit it by the index `status` names, merge,
//! and compare with a local run of the same sweep. Skipped, with the reason printed, when no
//! `sbatch` is on PATH, unless `TUFTSWEEP_REQUIRE_SLURM` is set (as `.ci/run` sets it after
//! starting a single-node Slurm): then a missing Slurm fails the test. Also the commands'
//! refusals, which need no Slurm.

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use crate::common::{read_csv, temp_dir, tuftsweep};

/// 2 points × 3 tufts × 6 layers = 36 cases, 30 carded: seconds of work per shard.
const SWEEP: &str = "\
[grid]
speed_rpm = [500, 900]
gauge_thou = [8]

[config.machine]
layers = 6
[config.tuft]
fibres = 40
tufts = 3
[config.fidelity]
substeps = 2
";

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn on_path(name: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(name).is_file()))
}

/// Whether a Slurm is here to test against; without `sbatch` on PATH the test is skipped, with
/// the reason printed, unless `TUFTSWEEP_REQUIRE_SLURM` is set (then it fails).
fn slurm_here() -> bool {
    if on_path("sbatch") {
        return true;
    }
    assert!(
        std::env::var_os("TUFTSWEEP_REQUIRE_SLURM").is_none(),
        "TUFTSWEEP_REQUIRE_SLURM is set but no sbatch is on PATH"
    );
    eprintln!("skipped: no sbatch on PATH (no Slurm here; .ci/run starts one)");
    false
}

fn sh(cmd: &str, args: &[&str]) -> Output {
    Command::new(cmd).args(args).output().unwrap_or_else(|e| panic!("{cmd}: {e}"))
}

/// cases.csv without the columns that depend on who ran a case and how long it took.
fn cases_less_times(path: &Path) -> Vec<Vec<String>> {
    let (header, rows) = read_csv(path);
    let keep: Vec<usize> =
        (0..header.len()).filter(|&i| !["seconds", "worker"].contains(&header[i].as_str())).collect();
    std::iter::once(header).chain(rows).map(|r| keep.iter().map(|&i| r[i].clone()).collect()).collect()
}

/// The array tasks of `job` in `state` (squeue's `%K`: the array index).
fn tasks_in(job: &str, state: &str) -> Vec<String> {
    let o = sh("squeue", &["-h", "-j", job, "-t", state, "-o", "%K"]);
    stdout(&o).split_whitespace().map(str::to_owned).collect()
}

/// The array indices `status` asks to re-submit (its `sbatch --array=…` line).
fn resubmitted(status: &str) -> Vec<String> {
    let line = status.lines().find(|l| l.starts_with("re-submit")).unwrap_or_else(|| panic!("{status}"));
    line.split_once("--array=")
        .map(|(_, rest)| rest.split(' ').next().unwrap_or("").split(',').map(str::to_owned).collect())
        .unwrap_or_default()
}

/// Waits until `job` has left the queue.
fn wait_for(job: &str, limit: Duration) {
    let t = Instant::now();
    while !stdout(&sh("squeue", &["-h", "-j", job])).trim().is_empty() {
        assert!(t.elapsed() < limit, "job {job} still queued after {limit:?}");
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// FNV-1a 64 of a path (the run id's hash), to find a run's iceoryx2 files.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

#[test]
fn slurm_refuses_bad_shards_and_says_when_sbatch_is_missing() {
    let t = temp_dir("slurm-refusals");
    let sweep = t.join("small.toml");
    std::fs::write(&sweep, SWEEP).unwrap();
    let out = t.join("split");
    // Too many tasks for the sweep's 36 cases; a shard of a folder that was not split.
    let o = tuftsweep(&["slurm", s(&sweep), "--out", s(&out), "--tasks", "37"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("at most 36 tasks"), "{}", stderr(&o));
    for bad in ["3/3", "x/3", "1"] {
        let o = tuftsweep(&["run", s(&sweep), "--out", s(&out), "--shard", bad]);
        assert_eq!(o.status.code(), Some(2), "--shard {bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("--shard"), "{}", stderr(&o));
    }
    let o = tuftsweep(&["run", s(&sweep), "--out", s(&t.join("none")), "--shard", "0/3", "--workers", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a sweep split by `tuftsweep slurm`"), "{}", stderr(&o));
    // Split into 3 without submitting: the script names the shard count and the absolute paths.
    let o = tuftsweep(&["slurm", s(&sweep), "--out", s(&out), "--tasks", "3", "--time", "10:00"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("sbatch ") && stdout(&o).contains("array.sh"), "{}", stdout(&o));
    let script = std::fs::read_to_string(out.join("slurm/array.sh")).unwrap();
    for line in
        ["#SBATCH --array=0-2", "#SBATCH --time=10:00", "#SBATCH --requeue", "--shard \"$SLURM_ARRAY_TASK_ID/3\""]
    {
        assert!(script.contains(line), "{line} not in\n{script}");
    }
    // Another shard count, or a local run, into the split folder: refused, the folder unchanged.
    let before = std::fs::read(out.join("manifest.json")).unwrap();
    let o = tuftsweep(&["run", s(&sweep), "--out", s(&out), "--shard", "0/4", "--workers", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("split into 3 shards, not 4"), "{}", stderr(&o));
    let o = tuftsweep(&["run", s(&sweep), "--out", s(&out), "--workers", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("split into 3 shards"), "{}", stderr(&o));
    assert_eq!(std::fs::read(out.join("manifest.json")).unwrap(), before);
    // A dry run of a shard lists the task's cases: with another shrink than the split's, refused.
    let o = tuftsweep(&["run", s(&sweep), "--out", s(&out), "--shard", "1/3", "--dry-run"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o).lines().count(), 1 + 12, "{}", stdout(&o));
    let o = tuftsweep(&["run", s(&sweep), "--out", s(&out), "--shard", "1/3", "--dry-run", "--tufts", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("it was split for --tufts 3"), "{}", stderr(&o));
    // Nothing ran: merge refuses, naming what each shard lacks; --partial writes what there is.
    let o = tuftsweep(&["merge", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("36 of 36 cases") && stderr(&o).contains("shard 0/3 lacks 12"), "{}", stderr(&o));
    let o = tuftsweep(&["merge", s(&out), "--partial"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(out.join("report.md")).unwrap().contains("**Partial:** 36 cases"));
    let o = tuftsweep(&["status", s(&out)]);
    assert!(stdout(&o).contains("re-submit        sbatch --array=0,1,2"), "{}", stdout(&o));
    if !on_path("sbatch") {
        let o = tuftsweep(&["slurm", s(&sweep), "--out", s(&out), "--tasks", "3", "--submit"]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains("sbatch is not on PATH"), "{}", stderr(&o));
    }
}

#[test]
fn a_job_array_with_a_cancelled_task_resubmitted_merges_to_the_local_run() {
    if !slurm_here() {
        return;
    }
    let t = temp_dir("slurm-array");
    let sweep = t.join("small.toml");
    std::fs::write(&sweep, SWEEP).unwrap();
    let local = t.join("local");
    let o = tuftsweep(&["run", s(&sweep), "--out", s(&local), "--workers", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));

    let out = t.join("split");
    let o = tuftsweep(&["slurm", s(&sweep), "--out", s(&out), "--tasks", "3", "--time", "10:00", "--submit"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let job = stdout(&o)
        .lines()
        .find_map(|l| l.strip_prefix("submitted job ").and_then(|r| r.split(':').next()).map(str::to_owned))
        .unwrap_or_else(|| panic!("no job id in {}", stdout(&o)));
    // status does not ask to re-submit a task Slurm still holds (queued or running throughout).
    let before = tasks_in(&job, "PENDING,RUNNING");
    let text = stdout(&tuftsweep(&["status", s(&out)]));
    let after = tasks_in(&job, "PENDING,RUNNING");
    let named = resubmitted(&text);
    for i in before.iter().filter(|i| after.contains(i)) {
        assert!(!named.contains(i), "task {i} is in Slurm's queue, yet status asks to re-submit it:\n{text}");
    }
    // A task that has started its shard: cancel it while it runs.
    let t0 = Instant::now();
    let victim = loop {
        let running = tasks_in(&job, "RUNNING");
        let started = running.iter().find(|i| {
            let j = out.join(format!("shards/{i}-of-3/journal.bin"));
            std::fs::metadata(&j).is_ok_and(|m| m.len() > 8)
        });
        if let Some(i) = started {
            break i.clone();
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "no task started its shard: {}", stdout(&sh("squeue", &[])));
        std::thread::sleep(Duration::from_millis(100));
    };
    let o = sh("scancel", &[&format!("{job}_{victim}")]);
    assert!(o.status.success(), "scancel: {}", stderr(&o));
    wait_for(&job, Duration::from_secs(300));
    // status names the cancelled task; merge refuses until it is run again.
    let o = tuftsweep(&["status", s(&out)]);
    let text = stdout(&o);
    assert_eq!(resubmitted(&text), std::slice::from_ref(&victim), "task {victim} was cancelled:\n{text}");
    let o = tuftsweep(&["merge", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("shard {victim}/3 lacks")), "{}", stderr(&o));
    // Re-submit it as status says, and wait.
    let o = sh("sbatch", &["--parsable", &format!("--array={victim}"), s(&out.join("slurm/array.sh"))]);
    assert!(o.status.success(), "sbatch: {}", stderr(&o));
    let again = stdout(&o).trim().split(';').next().unwrap_or("").to_owned();
    wait_for(&again, Duration::from_secs(300));
    let o = tuftsweep(&["status", s(&out)]);
    assert!(stdout(&o).contains("36 / 36 done") && stdout(&o).contains("re-submit        nothing"), "{}", stdout(&o));
    let o = tuftsweep(&["merge", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The merged results are the local run's.
    assert_eq!(std::fs::read(out.join("summary.csv")).unwrap(), std::fs::read(local.join("summary.csv")).unwrap());
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), std::fs::read(local.join("summary.json")).unwrap());
    assert_eq!(cases_less_times(&out.join("cases.csv")), cases_less_times(&local.join("cases.csv")));
    // Every task's log is in slurm/, and no shard left iceoryx2 files behind.
    let logs = std::fs::read_dir(out.join("slurm"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().ends_with(".log"))
        .count();
    assert!(logs >= 4, "{logs} task logs");
    for i in 0..3 {
        let dir = out.join(format!("shards/{i}-of-3")).canonicalize().unwrap();
        let id = format!("tsw-{:016x}", fnv1a(dir.as_os_str().as_encoded_bytes()));
        let left: Vec<String> = std::fs::read_dir("/dev/shm")
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(&id))
            .collect();
        assert!(left.is_empty(), "shard {i} left {left:?} in /dev/shm");
    }
}

/// A study (issue 34) as a job array: `slurm-array.sh` runs one evaluation a task, and the same
/// command afterwards writes the table, the same as the study run on one machine.
#[test]
fn a_study_runs_one_evaluation_a_task_and_gives_the_local_table() {
    if !slurm_here() {
        return;
    }
    let t = temp_dir("slurm-study");
    let base = t.join("base.toml");
    std::fs::write(&base, SWEEP.replace("speed_rpm = [500, 900]", "speed_rpm = [900]")).unwrap();
    let study = |out: &Path, extra: &[&str]| {
        let mut args = vec!["study", "sensitivity", s(&base), "--out", s(out), "--params", "mu", "--cases", "6"];
        args.extend_from_slice(extra);
        let o = tuftsweep(&args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    };
    let local = t.join("local");
    study(&local, &["--workers", "2"]);
    // Evaluation 0 here writes the array script; the array runs the three (0 is found done).
    let arr = t.join("array");
    study(&arr, &["--workers", "1", "--eval", "0"]);
    let script = arr.join("slurm-array.sh");
    let o = sh("sbatch", &["--parsable", "--time=10:00", s(&script)]);
    assert!(o.status.success(), "sbatch: {}", stderr(&o));
    let job = stdout(&o).trim().split(';').next().unwrap_or("").to_owned();
    wait_for(&job, Duration::from_secs(300));
    for e in ["base", "mu-low", "mu-high"] {
        let rows = read_csv(&arr.join("evals").join(e).join("cases.csv")).1;
        assert_eq!(rows.len(), 6, "evaluation {e} after the array");
    }
    study(&arr, &["--workers", "1"]);
    assert_eq!(
        std::fs::read(arr.join("sensitivity.csv")).unwrap(),
        std::fs::read(local.join("sensitivity.csv")).unwrap(),
        "the array's table differs from the local study's"
    );
}
