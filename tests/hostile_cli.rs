//! The program against a hostile user (issue 29): every class of input that once panicked,
//! aborted, ran without end or gave the wrong exit code, end to end; a case past its time limit;
//! and a worker whose coordinator dies in the middle of a case.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::procs::{is_running, proc_stat, signal, workers_of};
use crate::common::{binary, csv_column, temp_dir, tuftsweep};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `tuftsweep ARGS`, which must exit 2 within a few seconds with a message holding every
/// one of `names`.
fn refused(args: &[&str], names: &[&str]) {
    let t = Instant::now();
    let o = tuftsweep(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(t.elapsed() < Duration::from_secs(10), "{args:?} took {:?}", t.elapsed());
    for n in names {
        assert!(err.contains(n), "{args:?}: the message does not name {n:?}: {err}");
    }
    assert!(!err.contains("panicked"), "{args:?}: {err}");
}

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

/// A flag out of its range is refused by clap with the range, before anything runs.
#[test]
fn absurd_flags_exit_2_with_the_range() {
    refused(&["run", "--dry-run", "--lease-minutes", "1e18"], &["--lease-minutes", "(0, 10080] min"]);
    refused(&["run", "--dry-run", "--lease-minutes", "1e300"], &["--lease-minutes"]);
    refused(&["run", "--dry-run", "--workers", "100000"], &["--workers", "1 ..= 256"]);
    refused(&["run", "--dry-run", "--max-retries", "1000"], &["--max-retries", "0 ..= 100"]);
    refused(&["case", "--time-limit", "0"], &["--time-limit"]);
    refused(&["case", "--speed", "1e18"], &["machine.taker_in_speed_rpm", "found 1e18"]);
    refused(&["case", "--layer", "4294967295"], &["--layer"]);
    refused(&["trends", "--threads", "0"], &["--threads"]);
    refused(&["lcp", "bench", "--count", "1e9"], &["--count"]);
    refused(&["lcp", "solve", "x.dat", "--tol", "nan"], &["--tol"]);
}

/// Sizes that once aborted on allocation, and values that once made one case run for minutes or
/// for ever, are refused by name at validation, at once.
#[test]
fn inputs_that_would_allocate_or_work_without_bound_exit_2_naming_the_field() {
    let t = temp_dir("hostile-sizes");
    let write = |name: &str, text: &str| {
        let p = t.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let grid = "[grid]\nspeed_rpm = [700]\ngauge_thou = [8]\n";
    let tufts = write("tufts.toml", &format!("[config.tuft]\ntufts = 1000000\n{grid}"));
    refused(&["run", s(&tufts), "--dry-run", "--tufts", "1000000"], &["tufts.toml", "tuft.tufts", "10000"]);
    let layers = write("layers.toml", &format!("[config.machine]\nlayers = 4294967295\n{grid}"));
    refused(&["run", s(&layers), "--dry-run"], &["layers.toml", "machine.layers", "4294967295"]);
    let speeds: Vec<String> = (0..300).map(|i| format!("{}", 500 + i)).collect();
    let gauges: Vec<String> = (0..300).map(|i| format!("{}", 5.0 + 0.1 * f64::from(i))).collect();
    let big = write(
        "big.toml",
        &format!("[grid]\nspeed_rpm = [{}]\ngauge_thou = [{}]\n", speeds.join(","), gauges.join(",")),
    );
    refused(&["run", s(&big), "--dry-run"], &["big.toml", "at most 10000 parameter points", "90000"]);
    for (name, text, field) in [
        ("fibres.toml", "[tuft]\nfibres = 4294967295\n", "tuft.fibres"),
        ("friction.toml", "[material]\nfriction = 100\n", "material.friction"),
        ("substeps.toml", "[fidelity]\nsubsteps = 1000000000\n", "fidelity.substeps"),
        ("density.toml", "[material]\ndensity_g_cm3 = 1000\n", "material.density_g_cm3"),
        ("segment.toml", "[tuft]\nsegment_length_mm = 1e5\n", "tuft.segment_length_mm"),
    ] {
        let p = write(name, text);
        refused(&["case", "--config", s(&p), "--layer", "1"], &[name, field]);
    }
    // A file that never ends is read no further than the limit.
    let zero = t.join("zero.dat");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    refused(&["lcp", "solve", s(&zero)], &["zero.dat", "larger than"]);
    let zero_toml = t.join("zero.toml");
    std::os::unix::fs::symlink("/dev/zero", &zero_toml).unwrap();
    refused(&["run", s(&zero_toml), "--dry-run"], &["zero.toml", "larger than"]);
    // Fibres that cannot fit their box: the input's fault, named.
    let tight = write("tight.toml", "[tuft]\nfibres = 400\nbox_mm = [4.3, 0.05, 0.05]\n");
    refused(&["case", "--config", s(&tight), "--layer", "1"], &["tight.toml", "do not fit their box", "tuft.box_mm"]);
}

/// An output path that cannot be the output is bad input, and what is there is left alone.
#[test]
fn a_bad_out_exits_2_and_writes_nothing() {
    let t = temp_dir("hostile-out");
    let file = t.join("a-file");
    std::fs::write(&file, "keep me").unwrap();
    let long = t.join("n".repeat(300));
    for out in [file.clone(), file.join("below"), Path::new("/proc/tuftsweep-out").to_path_buf(), long] {
        refused(&["run", "--out", s(&out), "--tufts", "1", "--layers", "1", "--workers", "1"], &["--out"]);
        refused(&["bench", "work-precision", "--out", s(&out), "--cases", "1"], &["--out"]);
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
    refused(&["case", "--layer", "1", "--snapshot", s(&t.join("no-folder/x.svg"))], &["--snapshot"]);
    refused(&["lcp", "bench", "--count", "1", "--csv", s(&t)], &["--csv", "folder"]);
    let entries: Vec<_> = std::fs::read_dir(&*t).unwrap().flatten().map(|e| e.file_name()).collect();
    assert_eq!(entries.len(), 1, "{entries:?}");
}

/// A case past `--time-limit` stops there and fails with exit 1, the limit in its message.
#[test]
fn a_case_past_its_time_limit_stops_and_exits_1() {
    let t = Instant::now();
    let o = tuftsweep(&["case", "--layer", "50", "--time-limit", "0.5"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("exceeded its time limit of 0.5 s") || err.contains("exceeded the time limit of 0.5 s"),
        "{err}"
    );
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
}

/// One carded case of a full-size tuft: a few seconds of work for a worker.
const SLOW_SWEEP: &str =
    "[config.machine]\nlayers = 1\n[config.tuft]\ntufts = 1\n[grid]\nspeed_rpm = [700]\ngauge_thou = [8]\n";

/// In a sweep, a case past `--lease-minutes` is stopped by its worker and recorded as failed
/// with its reason; the run exits 1 with the results written.
#[test]
fn a_sweep_case_past_its_time_limit_is_recorded_failed() {
    let t = temp_dir("hostile-lease");
    let sweep = t.join("slow.toml");
    std::fs::write(&sweep, SLOW_SWEEP).unwrap();
    let out = t.join("out");
    let start = Instant::now();
    let o = tuftsweep(&[
        "run",
        s(&sweep),
        "--out",
        s(&out),
        "--workers",
        "1",
        "--lease-minutes",
        "0.005",
        "--max-retries",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(start.elapsed() < Duration::from_secs(30), "{:?}", start.elapsed());
    let reasons = csv_column(&out.join("cases.csv"), "failure");
    assert_eq!(reasons.len(), 1);
    assert!(reasons[0].contains("time limit of 0.3 s"), "{reasons:?}");
}

/// A worker dies within a second of its coordinator, even in the middle of a case, and a
/// coordinator restarted at once runs the sweep to its end without meeting it.
#[test]
fn a_worker_dies_with_its_coordinator_mid_case_and_the_restart_does_not_meet_it() {
    let t = temp_dir("hostile-orphan");
    let sweep = t.join("slow.toml");
    std::fs::write(&sweep, SLOW_SWEEP).unwrap();
    let out = t.join("out");
    let err = std::fs::File::create(t.join("stderr")).unwrap();
    let mut c = Command::new(binary("tuftsweep"))
        .args(["--log-format", "json", "run", s(&sweep), "--out", s(&out), "--workers", "1"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(err)
        .spawn()
        .unwrap();
    // The worker, once it has started its case (it has said hello and holds the assignment).
    let wait = Instant::now();
    let worker = loop {
        let mine: Vec<u32> = workers_of(&out)
            .into_iter()
            .filter(|&p| matches!(proc_stat(p), Some((_, _, ppid)) if ppid == c.id()))
            .collect();
        if let Some(&w) = mine.first() {
            break w;
        }
        assert!(wait.elapsed() < Duration::from_secs(10), "no worker started");
        std::thread::sleep(Duration::from_millis(10));
    };
    std::thread::sleep(Duration::from_millis(1500));
    assert!(is_running(worker), "the worker ended before its coordinator was killed");
    assert!(!out.join("journal.bin").exists() || std::fs::metadata(out.join("journal.bin")).unwrap().len() <= 8);
    signal(c.id(), "KILL");
    let killed = Instant::now();
    let _ = c.wait();
    while is_running(worker) {
        assert!(killed.elapsed() < Duration::from_secs(1), "the worker {worker} outlived its coordinator by 1 s");
        std::thread::sleep(Duration::from_millis(5));
    }
    let gone_after = killed.elapsed();
    let o = tuftsweep(&["--log-format", "json", "run", s(&sweep), "--out", s(&out), "--workers", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("ExceedsMaxSupported"), "{}", stderr(&o));
    assert_eq!(csv_column(&out.join("cases.csv"), "status"), ["done"]);
    eprintln!("the worker was gone {gone_after:?} after its coordinator's SIGKILL");
}

/// `compare` pairs two cases files case by case; a file it cannot read, or a value that is not
/// a number, exits 2 naming the file, the line and the column.
#[test]
fn compare_pairs_cases_and_refuses_a_bad_file_by_name() {
    let dir = temp_dir("compare");
    let head = "key,speed_rpm,gauge_thou,tuft,layer,status,w_percent,carded,seconds,penetration_df,grip_error_mm,card_error_mm\n";
    let (a, b, bad) = (dir.join("a.csv"), dir.join("b.csv"), dir.join("bad.csv"));
    let rows = |ws: [f64; 3]| {
        let mut t = head.to_string();
        for (l, w) in ws.iter().enumerate() {
            t.push_str(&format!("k{l},500,8,0,{},done,{w},true,1.5,0.01,0,0\n", l + 1));
        }
        t
    };
    std::fs::write(&a, rows([70.0, 60.0, 50.0])).expect("write a");
    std::fs::write(&b, rows([69.0, 58.0, 50.0])).expect("write b");
    std::fs::write(&bad, format!("{head}k,500,8,0,1,done,70,maybe,1,0,0,0\n")).expect("write bad");
    let o = tuftsweep(&["compare", s(&a), "--against", s(&b)]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(out.contains("| 500/8 | 3 |") && out.contains("ΔW = 1.00 ±"), "{out}");
    refused(&["compare", s(&bad), "--against", s(&b)], &["bad.csv", "line 2", "carded"]);
    refused(&["compare", s(&dir.join("none.csv")), "--against", s(&b)], &["none.csv"]);
    refused(&["compare", s(&a), "--against", s(&b), "--within", "-1"], &["--within"]);
}
