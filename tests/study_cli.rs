//! `tuftsweep study sensitivity` from the outside (issue 34): real evaluations through the
//! coordinator and its workers on a small base sweep (1 point × 2 tufts × 6 layers of 24
//! fibres), checked against the evaluations' own `cases.csv`, against a plain `tuftsweep run`,
//! and across a rerun, a grown study, a killed coordinator and one Slurm-style evaluation.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::{binary, csv_column, read_csv, temp_dir, tuftsweep};

/// The base sweep: 900 rpm, 8 thou; 2 tufts × 6 layers, 24 fibres, one sub-step a tooth step.
const BASE: &str = "\
[[series]]
name = \"one\"
speed_rpm = [900]
gauge_thou = [8]

[config.machine]
layers = 6
[config.tuft]
fibres = 24
tufts = 2
[config.fidelity]
substeps = 1
";

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn study(base: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["study", "sensitivity", s(base), "--out", s(out), "--workers", "2"];
    args.extend_from_slice(extra);
    tuftsweep(&args)
}

fn study_ok(base: &Path, out: &Path, extra: &[&str]) {
    let o = study(base, out, extra);
    assert!(o.status.success(), "study {extra:?}: {}", stderr(&o));
}

/// W and carded of the done cases of a `cases.csv`, by (tuft, layer).
fn cases(path: &Path) -> BTreeMap<(u32, u32), (f64, bool)> {
    let (h, rows) = read_csv(path);
    let col = |n: &str| h.iter().position(|x| x == n).unwrap_or_else(|| panic!("no {n}"));
    let (t, l, st, w, c) = (col("tuft"), col("layer"), col("status"), col("w_percent"), col("carded"));
    rows.iter()
        .filter(|r| r[st] == "done")
        .map(|r| ((r[t].parse().unwrap(), r[l].parse().unwrap()), (r[w].parse().unwrap(), r[c] == "true")))
        .collect()
}

/// A row of `sensitivity.csv` as a map of its columns.
fn rows(path: &Path) -> Vec<BTreeMap<String, String>> {
    let (h, rows) = read_csv(path);
    rows.into_iter().map(|r| h.iter().cloned().zip(r).collect()).collect()
}

fn journal_len(dir: &Path) -> u64 {
    std::fs::metadata(dir.join("journal.bin")).map_or(0, |m| m.len())
}

#[test]
fn a_study_is_the_paired_difference_of_its_evaluations_and_its_base_is_the_sweep() {
    let t = temp_dir("study");
    let base = t.join("base.toml");
    std::fs::write(&base, BASE).unwrap();
    let out = t.join("st");
    study_ok(&base, &out, &["--params", "mu,grip", "--cases", "6"]);
    // --cases 6 is tuft 0: 6 cases an evaluation.
    let evals = out.join("evals");
    for e in ["base", "mu-low", "mu-high", "grip-low", "grip-high"] {
        assert_eq!(cases(&evals.join(e).join("cases.csv")).len(), 6, "{e}");
    }
    // The evaluation's sweep sets its input and nothing else.
    let high = std::fs::read_to_string(evals.join("mu-high.toml")).unwrap();
    assert!(high.contains("friction = 0.3"), "{high}");
    let low = std::fs::read_to_string(evals.join("grip-low.toml")).unwrap();
    assert!(low.contains("gripping_distance_mm = 2.0"), "{low}");
    // The base evaluation is the sweep itself: the same W, case by case, as `tuftsweep run`.
    let run = t.join("run");
    let o = tuftsweep(&["run", s(&base), "--out", s(&run), "--workers", "2", "--tufts", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(cases(&run.join("cases.csv")), cases(&evals.join("base").join("cases.csv")));

    // Every row is the paired mean of the two evaluations' cases (done at both, carded at one).
    let table = rows(&out.join("sensitivity.csv"));
    assert_eq!(table.len(), 4, "2 inputs × 2 sides × 1 point");
    let b = cases(&evals.join("base").join("cases.csv"));
    let mut moved = 0;
    for r in &table {
        let other = cases(&evals.join(format!("{}-{}", r["input"], r["side"])).join("cases.csv"));
        let d: Vec<f64> = b
            .iter()
            .filter_map(|(id, &(wa, ca))| other.get(id).filter(|&&(_, cb)| ca || cb).map(|&(wb, _)| wb - wa))
            .collect();
        assert_eq!(r["n"], d.len().to_string(), "{r:?}");
        assert!(!d.is_empty());
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let got: f64 = r["dw_pp"].parse().unwrap();
        assert!((got - mean).abs() < 1e-3, "{r:?}: ΔW {got} against {mean}");
        moved += usize::from(mean != 0.0);
    }
    assert!(moved > 0, "no input moved W on any case: {table:?}");
    for f in ["report.md", "tornado.svg", "study.toml", "slurm-array.sh"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## Inputs ranked") && report.contains("| 1 |"), "{report}");

    // `status` reads a study's folder: each evaluation complete.
    let o = tuftsweep(&["status", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(text.lines().filter(|l| l.starts_with("evaluation") && l.ends_with("complete")).count(), 5, "{text}");
    assert!(text.contains("30 / 30 done in the 5 evaluations"), "{text}");

    // Again: nothing runs, the same table.
    let before: Vec<u64> = ["base", "mu-low", "grip-high"].iter().map(|e| journal_len(&evals.join(e))).collect();
    let csv = std::fs::read(out.join("sensitivity.csv")).unwrap();
    study_ok(&base, &out, &["--params", "mu,grip", "--cases", "6"]);
    let after: Vec<u64> = ["base", "mu-low", "grip-high"].iter().map(|e| journal_len(&evals.join(e))).collect();
    assert_eq!(before, after, "a finished study ran cases again");
    assert_eq!(std::fs::read(out.join("sensitivity.csv")).unwrap(), csv);

    // Another study in the folder is refused, exit 2, and nothing there changes.
    let manifest = std::fs::read(out.join("study.toml")).unwrap();
    let o = study(&base, &out, &["--params", "mu,kappa", "--cases", "6"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("another study") && stderr(&o).contains("study.toml"), "{}", stderr(&o));
    assert_eq!(std::fs::read(out.join("study.toml")).unwrap(), manifest);
    assert_eq!(std::fs::read(out.join("sensitivity.csv")).unwrap(), csv);

    // Grown to both tufts: tuft 1 runs, tuft 0's cases are kept as they were.
    let small = cases(&evals.join("mu-low").join("cases.csv"));
    study_ok(&base, &out, &["--params", "mu,grip", "--cases", "12"]);
    let grown = cases(&evals.join("mu-low").join("cases.csv"));
    assert_eq!(grown.len(), 12);
    let first: BTreeMap<_, _> = grown.into_iter().filter(|(id, _)| id.0 == 0).collect();
    assert_eq!(first, small);
    let n: u32 = rows(&out.join("sensitivity.csv"))[0]["n"].parse().unwrap();
    assert!(n as usize > table[0]["n"].parse::<usize>().unwrap(), "more cases, more pairs");
}

#[test]
fn a_killed_study_resumes_to_the_same_table_and_one_evaluation_runs_alone() {
    let t = temp_dir("study-kill");
    let base = t.join("base.toml");
    std::fs::write(&base, BASE).unwrap();
    let args = ["--params", "mu", "--cases", "12"];
    // One evaluation alone (what a Slurm array task runs): only its folder, no results.
    let lone = t.join("lone");
    study_ok(&base, &lone, &[&args[..], &["--eval", "2"]].concat());
    assert!(lone.join("evals").join("mu-high").join("journal.bin").exists());
    assert!(!lone.join("evals").join("base").exists() && !lone.join("sensitivity.csv").exists());
    let script = std::fs::read_to_string(lone.join("slurm-array.sh")).unwrap();
    assert!(script.contains("#SBATCH --array=0-2") && script.contains("--eval \"$SLURM_ARRAY_TASK_ID\""), "{script}");
    assert!(!script.contains("'--eval' '2'"), "{script}");
    // Its tasks' logs go to the study's folder, which exists, not to wherever sbatch ran.
    let logs = lone.canonicalize().unwrap().join("slurm");
    assert!(logs.is_dir() && script.contains(&format!("#SBATCH --output={}/%A_%a.log", logs.display())), "{script}");
    study_ok(&base, &lone, &args);

    // The same study killed (SIGKILL) in its second evaluation, then run again.
    let out = t.join("killed");
    let err = std::fs::File::create(t.join("killed.log")).unwrap();
    let mut child = Command::new(binary("tuftsweep"))
        .args(["study", "sensitivity", s(&base), "--out", s(&out), "--workers", "2"])
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(err)
        .spawn()
        .unwrap();
    let second: PathBuf = out.join("evals").join("mu-low");
    let start = Instant::now();
    while journal_len(&second) == 0 {
        assert!(child.try_wait().unwrap().is_none(), "the study ended before it could be killed");
        assert!(start.elapsed() < Duration::from_secs(120), "no case of the second evaluation after 120 s");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.join("sensitivity.csv").exists());
    study_ok(&base, &out, &args);
    assert_eq!(
        std::fs::read(out.join("sensitivity.csv")).unwrap(),
        std::fs::read(lone.join("sensitivity.csv")).unwrap(),
        "the killed and resumed study differs from the one run evaluation by evaluation"
    );
}

#[test]
fn a_morris_screening_is_seeded_and_each_step_moves_one_input() {
    let t = temp_dir("study-morris");
    let base = t.join("base.toml");
    std::fs::write(&base, BASE).unwrap();
    let plan = |seed: &str| {
        let o = tuftsweep(&[
            "study",
            "sensitivity",
            s(&base),
            "--dry-run",
            "--params",
            "mu,grip,tip_radius",
            "--morris",
            "3",
            "--seed",
            seed,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = String::from_utf8(o.stdout).unwrap();
        let values: Vec<Vec<String>> = text
            .lines()
            .skip_while(|l| !l.starts_with("index"))
            .skip(1)
            .map(|l| l.split_whitespace().skip(3).map(str::to_owned).collect())
            .collect();
        values
    };
    let a = plan("5");
    assert_eq!(a.len(), 3 * 4, "3 trajectories of k + 1 = 4 points");
    assert_eq!(a, plan("5"));
    assert_ne!(a, plan("6"));
    for traj in a.chunks(4) {
        for w in traj.windows(2) {
            let changed = w[0].iter().zip(&w[1]).filter(|(x, y)| x != y).count();
            assert_eq!(changed, 1, "a step moves one input: {:?} → {:?}", w[0], w[1]);
        }
    }
    // A small screening runs and gives μ* ≥ |μ| for each input from its 2 trajectories.
    let out = t.join("m");
    study_ok(&base, &out, &["--params", "mu,grip", "--morris", "2", "--cases", "6"]);
    let r = csv_column(&out.join("morris.csv"), "r");
    assert_eq!(r, vec!["2", "2"]);
    // Each elementary effect is the paired ΔW of its step's two evaluations over the step (⅔ of
    // the range, signed), from those evaluations' own cases.
    let o = tuftsweep(&[
        "study",
        "sensitivity",
        s(&base),
        "--out",
        s(&out),
        "--params",
        "mu,grip",
        "--morris",
        "2",
        "--cases",
        "6",
        "--dry-run",
    ]);
    let listing = String::from_utf8(o.stdout).unwrap();
    let value = |name: &str, input: &str| -> f64 {
        let line = listing.lines().find(|l| l.split_whitespace().nth(1) == Some(name)).unwrap();
        let v = line.split_whitespace().find_map(|w| w.strip_prefix(&format!("{input}="))).unwrap();
        v.parse().unwrap()
    };
    let ranges = [("mu", 0.2, 0.3), ("grip", 2.0, 4.0)];
    for row in rows(&out.join("morris-effects.csv")) {
        let (t, step) = (row["trajectory"].parse::<usize>().unwrap(), row["step"].parse::<usize>().unwrap());
        let (a, b) = (format!("t{t:02}-s{:02}", step - 1), format!("t{t:02}-s{step:02}"));
        let input = row["input"].as_str();
        let (_, lo, hi) = ranges.iter().find(|r| r.0 == input).unwrap();
        let du = (value(&b, input) - value(&a, input)) / (hi - lo);
        assert!((du.abs() - 2.0 / 3.0).abs() < 1e-9, "{a} → {b} moves {input} by {du} of its range");
        let (ca, cb) = (
            cases(&out.join("evals").join(&a).join("cases.csv")),
            cases(&out.join("evals").join(&b).join("cases.csv")),
        );
        let d: Vec<f64> = ca
            .iter()
            .filter_map(|(id, &(wa, xa))| cb.get(id).filter(|&&(_, xb)| xa || xb).map(|&(wb, _)| (wb - wa) / du))
            .collect();
        assert_eq!(row["n"], d.len().to_string());
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let got: f64 = row["effect_pp"].parse().unwrap();
        assert!((got - mean).abs() < 1e-3, "{row:?}: effect {got} against {mean}");
    }
    assert!(out.join("morris.svg").exists());
}

#[test]
fn bad_study_arguments_exit_2_naming_them_and_write_nothing() {
    let t = temp_dir("study-bad");
    let base = t.join("base.toml");
    std::fs::write(&base, BASE).unwrap();
    let out = t.join("never");
    for (extra, says) in [
        (vec!["--params", "frictoin"], "frictoin"),
        (vec!["--params", "mu", "--range", "mu=0.3,0.4"], "strictly inside"),
        (vec!["--params", "mu", "--range", "kappa=1,4"], "not among"),
        (vec!["--params", "fibres", "--range", "fibres=1,100"], "tuft.fibres"),
        (vec!["--points", "900/8,900/8"], "twice"),
        (vec!["--points", "900"], "SPEED/GAUGE"),
        (vec!["--cases", "0"], "--cases"),
        (vec!["--cases", "13"], "--cases"),
        (vec!["--eval", "99"], "--eval 99"),
        (vec!["--target-se", "0"], "--target-se 0"),
        (vec!["--target-se", "1", "--morris", "4"], "--morris"),
        (vec!["--max-cases", "12"], "give --target-se"),
        (vec!["--cases", "12", "--target-se", "1", "--max-cases", "6"], "--max-cases 6"),
    ] {
        let o = study(&base, &out, &extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{extra:?}: {}", stderr(&o));
        assert!(!out.exists(), "{extra:?} wrote {}", out.display());
    }
    let o = tuftsweep(&["study", "sensitivity", s(&base), "--params", "mu"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--out"), "{}", stderr(&o));
    // A calibration's measured file is checked, row by row, before its folder is made.
    for (text, says) in [
        ("speed_rpm,gauge_thou,w_percent\n50000,8,30\n", "measured row 1 (50000 rpm, 8 thou): the speed"),
        ("speed_rpm,gauge_thou,w_percent,sd\n900,8,30,-2\n", "column `sd`"),
        ("speed_rpm,gauge_thou\n900,8\n", "`w_percent`"),
    ] {
        let file = t.join("m.csv");
        std::fs::write(&file, text).unwrap();
        let o =
            tuftsweep(&["study", "calibrate", s(&base), "--out", s(&out), "--measured", s(&file), "--params", "grip"]);
        assert_eq!(o.status.code(), Some(2), "{text}: {}", stderr(&o));
        assert!(stderr(&o).contains(says) && stderr(&o).contains("m.csv"), "{text}: {}", stderr(&o));
        assert!(!out.exists(), "{text} wrote {}", out.display());
    }
    std::fs::write(t.join("m.csv"), "speed_rpm,gauge_thou,w_percent\n900,8,30\n").unwrap();
    let o = tuftsweep(&[
        "study",
        "calibrate",
        "--dry-run",
        s(&base),
        "--measured",
        s(&t.join("m.csv")),
        "--params",
        "grip,mu",
        "--budget",
        "6",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--budget 6"), "{}", stderr(&o));
}

/// The tufts 0..N a `cases()` map holds.
fn tufts_of(m: &BTreeMap<(u32, u32), (f64, bool)>) -> u32 {
    m.keys().map(|k| k.0 + 1).max().unwrap_or(0)
}

/// ΔW case by case, `other` less `base`, over tufts 0..`tufts` (done at both, carded at one).
fn paired(base: &BTreeMap<(u32, u32), (f64, bool)>, other: &BTreeMap<(u32, u32), (f64, bool)>, tufts: u32) -> Vec<f64> {
    base.iter()
        .filter(|(id, _)| id.0 < tufts)
        .filter_map(|(id, &(wa, ca))| other.get(id).filter(|&&(_, cb)| ca || cb).map(|&(wb, _)| wb - wa))
        .collect()
}

#[test]
fn a_sequential_study_grows_an_evaluation_only_while_one_of_its_effects_wants_cases() {
    let t = temp_dir("study-seq");
    let base = t.join("base.toml");
    std::fs::write(&base, BASE.replace("tufts = 2", "tufts = 3")).unwrap();
    let out = t.join("st");
    let target = 0.5;
    let args = ["--params", "mu,grip", "--cases", "6", "--target-se", "0.5"];
    study_ok(&base, &out, &args);
    let evals = out.join("evals");
    let b = cases(&evals.join("base").join("cases.csv"));
    let wanting = |d: &[f64]| {
        let s = shared::stats::Summary::of(d);
        let resolved = matches!((s.ci95_low, s.ci95_high), (Some(lo), Some(hi)) if lo > 0.0 || hi < 0.0);
        !resolved && s.se.is_none_or(|se| se > target)
    };
    let mut sizes = vec![tufts_of(&b)];
    let mut grew = 0;
    for e in ["mu-low", "mu-high", "grip-low", "grip-high"] {
        let other = cases(&evals.join(e).join("cases.csv"));
        let n = tufts_of(&other);
        sizes.push(n);
        // Its row is the paired ΔW over its own tufts, against the base's same cases.
        let d = paired(&b, &other, n);
        let (input, side) = e.split_once('-').unwrap();
        let table = rows(&out.join("sensitivity.csv"));
        let r = table.iter().find(|r| r["input"] == input && r["side"] == side).expect("its row");
        assert_eq!(r["n"], d.len().to_string(), "{e}");
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        assert!((r["dw_pp"].parse::<f64>().unwrap() - mean).abs() < 1e-3, "{e}: {r:?} against {mean}");
        // Its tufts column counts the tufts its pairs come from, each carded at one evaluation.
        let with_pairs = (0..n).filter(|&t| paired(&b, &other, t + 1).len() != paired(&b, &other, t).len()).count();
        assert_eq!(r["tufts"], with_pairs.to_string(), "{e}");
        // It stopped where its effect no longer wanted cases, or at the sweep's 3 tufts.
        assert!(n == 3 || !wanting(&d), "{e} stopped at {n} tufts with ΔW wanting: {d:?}");
        // It grew only if its effect on tuft 0 alone wanted cases.
        if n > 1 {
            grew += 1;
            assert!(wanting(&paired(&b, &other, 1)), "{e} grew to {n} tufts with its tuft-0 effect settled");
        } else {
            assert!(!wanting(&d), "{e}");
        }
    }
    assert!(grew > 0, "no evaluation grew: the test exercised nothing ({sizes:?})");
    assert_eq!(sizes[0], *sizes.iter().max().unwrap(), "the base has the largest evaluation's tufts: {sizes:?}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("sequential") && report.contains(&format!("base {}", sizes[0] * 6)), "{report}");

    // Again: the rounds replay on the journals and nothing runs; the dry run says it is done.
    let before: Vec<u64> = ["base", "mu-low", "grip-high"].iter().map(|e| journal_len(&evals.join(e))).collect();
    study_ok(&base, &out, &args);
    let after: Vec<u64> = ["base", "mu-low", "grip-high"].iter().map(|e| journal_len(&evals.join(e))).collect();
    assert_eq!(before, after, "a finished sequential study ran cases again");
    let o = study(&base, &out, &[&args[..], &["--dry-run"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let done = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(done.contains("(the last:") && done.contains("round left       0 cases"), "{done}");

    // As a Slurm array would: each evaluation alone (`--eval I`, round 0), then the command
    // without --eval runs the rounds left and writes the same table.
    let arr = t.join("array");
    for i in 0..5 {
        let o = study(&base, &arr, &[&args[..], &["--eval", &i.to_string()]].concat());
        assert!(o.status.success(), "--eval {i}: {}", stderr(&o));
    }
    let o = study(&base, &arr, &[&args[..], &["--dry-run"]].concat());
    let plan = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(plan.contains("round            1 (running)"), "{plan}");
    // What round 1 costs: each evaluation's cases a point beyond round 0's 6, at every point.
    let sizes_line = plan.lines().find(|l| l.starts_with("round            1")).unwrap();
    let beyond: usize = sizes_line
        .split("cases a point: ")
        .nth(1)
        .unwrap()
        .split(", ")
        .map(|e| e.rsplit_once(' ').unwrap().1.parse::<usize>().unwrap() - 6)
        .sum();
    let points = plan.lines().find(|l| l.starts_with("points")).unwrap().split(", ").count();
    assert!(beyond > 0 && plan.contains(&format!("round left       {} cases", beyond * points)), "{plan}");
    assert!(!arr.join("sensitivity.csv").exists(), "--eval wrote the results");
    study_ok(&base, &arr, &args);
    assert_eq!(
        std::fs::read(arr.join("sensitivity.csv")).unwrap(),
        std::fs::read(out.join("sensitivity.csv")).unwrap()
    );
}

/// Two points of the small model, for a calibration.
const CAL_BASE: &str = "\
[[series]]
name = \"speed\"
speed_rpm = [500, 900]
gauge_thou = [8]

[config.machine]
layers = 6
[config.tuft]
fibres = 24
tufts = 2
[config.fidelity]
substeps = 1
";

#[test]
fn a_calibration_recovers_a_known_input_within_its_interval_and_resumes() {
    let t = temp_dir("study-cal");
    let base = t.join("base.toml");
    std::fs::write(&base, CAL_BASE).unwrap();
    // The known truth: the gripping distance 4 mm (the base has 3) on other tufts (seed 7), so
    // that the measured points are not the calibration's own cases; measured with sd 3 pp.
    let truth = t.join("truth.toml");
    let text = CAL_BASE
        .replace("[config.machine]\n", "[config.machine]\ngripping_distance_mm = 4.0\n")
        .replace("[config.tuft]\n", "[config.tuft]\nseed = 7\n");
    std::fs::write(&truth, text).unwrap();
    let o = tuftsweep(&["run", s(&truth), "--out", s(&t.join("truth")), "--workers", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let means = csv_column(&t.join("truth").join("summary.csv"), "mean_w");
    let speeds = csv_column(&t.join("truth").join("summary.csv"), "speed_rpm");
    let mut measured = String::from("speed_rpm,gauge_thou,w_percent,sd\n");
    for (v, w) in speeds.iter().zip(&means) {
        measured.push_str(&format!("{v},8,{w},3\n"));
    }
    let file = t.join("measured.csv");
    std::fs::write(&file, measured).unwrap();
    let out = t.join("cal");
    let args = [
        "study",
        "calibrate",
        s(&base),
        "--out",
        s(&out),
        "--measured",
        s(&file),
        "--params",
        "grip",
        "--range",
        "grip=1.5,4.5",
        "--budget",
        "12",
        "--workers",
        "2",
    ];
    let o = tuftsweep(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let fit = &rows(&out.join("fit.csv"))[0];
    let num = |k: &str| -> f64 { fit[k].parse().unwrap() };
    let fitted = num("fitted");
    assert!((fitted - 4.0).abs() < (3.0 - 4.0f64).abs(), "the fit {fitted} is no nearer the truth 4 than the base 3");
    for (lo, hi) in [("ci95_low", "ci95_high"), ("boot95_low", "boot95_high")] {
        let (lo, hi) = (num(lo), num(hi));
        assert!(lo < 4.0 && 4.0 < hi, "the truth 4 is outside the interval [{lo}, {hi}]");
        assert!(hi - lo < 3.0, "the interval [{lo}, {hi}] is wider than the range 1.5 .. 4.5");
    }
    assert_eq!(fit["at_range_end"], "false");
    let evals = rows(&out.join("calibration.csv"));
    assert!(evals.len() <= 12, "{} evaluations past the budget of 12", evals.len());
    assert_eq!(evals[0]["grip"], "3", "the search starts at the base");
    let loss = |r: &BTreeMap<String, String>| r["loss"].parse::<f64>().unwrap();
    let at_fit = evals.iter().find(|r| r["grip"].parse::<f64>().unwrap() == fitted).expect("the fit was evaluated");
    assert!(loss(at_fit) < loss(&evals[0]), "the fit's loss is not below the base's");
    // Two tufts a point: each point's SE is the larger of its cases' and its tufts' as clusters.
    for p in rows(&out.join("points.csv")) {
        let se = |k: &str| -> f64 { p[k].parse().unwrap_or_else(|_| panic!("{k} = {:?}", p[k])) };
        assert_eq!(se("se_fitted"), se("se_cases").max(se("se_tufts")), "{p:?}");
    }
    // Again: every evaluation is found done, and the same fit comes out.
    let before = std::fs::read(out.join("fit.csv")).unwrap();
    let o = tuftsweep(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("to_run"), "a finished calibration ran a sweep again: {}", stderr(&o));
    assert_eq!(std::fs::read(out.join("fit.csv")).unwrap(), before);
}

/// A study moved to another machine without its run folders: its `outcomes.csv` holds every
/// journalled case, and a new folder started from it with `--outcomes` runs only the rest and
/// gives the table the study grown in place gives. A file of another study is refused.
#[test]
fn a_study_resumes_in_a_new_folder_from_its_outcomes_and_refuses_another_studys() {
    let t = temp_dir("study-outcomes");
    let base = t.join("base.toml");
    std::fs::write(&base, BASE).unwrap();
    let first = t.join("first");
    study_ok(&base, &first, &["--params", "mu", "--cases", "6"]);
    let file = first.join("outcomes.csv");
    let given = std::fs::read_to_string(&file).unwrap();
    let (h, rows) = read_csv(&file);
    assert_eq!(h[..6], ["evaluation", "speed_rpm", "gauge_thou", "tuft", "layer", "key"]);
    assert_eq!(rows.len(), 18, "3 evaluations × tuft 0's 6 layers");
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    for r in &rows {
        let got = cases(&first.join("evals").join(&r[0]).join("cases.csv"));
        let (w, carded) = got[&(r[col("tuft")].parse().unwrap(), r[col("layer")].parse().unwrap())];
        assert_eq!((r[col("w_percent")].parse::<f64>().unwrap(), r[col("carded")] == "true"), (w, carded), "{r:?}");
    }

    // Grown to both tufts in a new folder from the file, and in place: the same table.
    let moved = t.join("moved");
    let o = study(&base, &moved, &["--params", "mu", "--cases", "12", "--outcomes", s(&file)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o).matches("journalled cases another copy of the study ran").count(), 3, "{}", stderr(&o));
    for e in ["base", "mu-low", "mu-high"] {
        let (h, rows) = read_csv(&moved.join("evals").join(e).join("cases.csv"));
        let (tuft, attempts) =
            (h.iter().position(|x| x == "tuft").unwrap(), h.iter().position(|x| x == "attempts").unwrap());
        assert_eq!(rows.len(), 12, "{e}");
        for r in &rows {
            assert_eq!(
                r[attempts] == "0",
                r[tuft] == "0",
                "{e}: tuft 0 is journalled from the file, tuft 1 runs: {r:?}"
            );
        }
    }
    study_ok(&base, &first, &["--params", "mu", "--cases", "12"]);
    assert_eq!(
        std::fs::read(moved.join("sensitivity.csv")).unwrap(),
        std::fs::read(first.join("sensitivity.csv")).unwrap(),
        "the moved study's table differs from the one grown in place"
    );
    assert_eq!(read_csv(&moved.join("outcomes.csv")).1.len(), 36);

    // One evaluation run from the file (as a Slurm task runs one): the folder's file still holds
    // every case it was given, the others' from the file, and the base's tuft 1 besides.
    let one = t.join("one");
    let copy = t.join("given.csv");
    std::fs::write(&copy, &given).unwrap();
    study_ok(&base, &one, &["--params", "mu", "--cases", "12", "--eval", "0", "--outcomes", s(&copy)]);
    let kept = std::fs::read_to_string(one.join("outcomes.csv")).unwrap();
    assert_eq!(kept.lines().count(), 1 + 12 + 6 + 6, "{kept}");
    for line in given.lines() {
        assert!(kept.lines().any(|l| l == line), "a case of the file is not in the new folder's: {line}");
    }

    // Refused, exit 2, nothing written: another study's file (μ's low end moved: other keys), an
    // evaluation the study does not have, a damaged field, a missing header.
    let refused = |extra: &[&str], text: &str, says: &str| {
        let bad = t.join("bad.csv");
        std::fs::write(&bad, text).unwrap();
        let out = t.join("refused");
        let o = study(&base, &out, &[&["--params", "mu", "--cases", "6", "--outcomes", s(&bad)], extra].concat());
        assert_eq!(o.status.code(), Some(2), "{says}: {}", stderr(&o));
        assert!(stderr(&o).contains(says) && stderr(&o).contains("bad.csv"), "{says}: {}", stderr(&o));
        assert!(!out.exists(), "{says}: the folder was written");
    };
    let text = std::fs::read_to_string(&file).unwrap();
    refused(&["--range", "mu=0.1,0.3"], &text, "is of another study, configuration or model version");
    refused(&[], &text.replacen("\nmu-low,", "\nmu-lo,", 1), "evaluation \"mu-lo\" is not one of this study's");
    refused(&[], &text.replacen(",done,", ",finished,", 1), "line 2: status \"finished\": expected done or failed");
    refused(&[], &text.replacen("evaluation,", "", 1), "line 1: expected the header");
}
