//! `tuftsweep bench work-precision` from the outside, on 30-fibre tufts so that a rung costs
//! a fraction of a second: the files and their columns, the reference's zero error, exactly one
//! default row, the same W whatever the thread count, and bad input.

use crate::common::{read_csv, temp_dir, tuftsweep};

fn small_config(dir: &std::path::Path) -> String {
    let p = dir.join("small.toml");
    std::fs::write(&p, "[tuft]\nfibres = 30\n").expect("writing the configuration");
    p.display().to_string()
}

/// Runs the bench into `dir/out` and returns `work_precision.csv` as rows of named fields.
fn bench(dir: &std::path::Path, out: &str, threads: &str) -> Vec<std::collections::BTreeMap<String, String>> {
    let config = small_config(dir);
    let out = dir.join(out);
    let o = out.display().to_string();
    let args = [
        "bench",
        "work-precision",
        "--cases",
        "2",
        "--rungs",
        "substeps-half",
        "--config",
        &config,
        "--out",
        &o,
        "--threads",
        threads,
    ];
    let r = tuftsweep(&args);
    assert!(r.status.success(), "{args:?}: {}", String::from_utf8_lossy(&r.stderr));
    let (header, rows) = read_csv(&out.join("work_precision.csv"));
    rows.into_iter().map(|r| header.iter().cloned().zip(r).collect()).collect()
}

#[test]
fn the_study_writes_its_rows_with_the_reference_exact_and_one_default() {
    let dir = temp_dir("bench-wp");
    let rows = bench(&dir, "out", "2");
    let names: Vec<&str> = rows.iter().map(|r| r["rung"].as_str()).collect();
    assert_eq!(names, vec!["reference", "default", "control", "substeps-half"]);
    for col in
        ["median_seconds", "total_seconds", "point_error_pp", "case_rms_error_pp", "solver_worst_error", "fallbacks"]
    {
        assert!(rows.iter().all(|r| r.contains_key(col)), "column {col}");
    }
    assert_eq!(rows.iter().filter(|r| r["default"] == "true").count(), 1);
    assert_eq!(rows.iter().find(|r| r["default"] == "true").map(|r| r["rung"].as_str()), Some("default"));
    let reference = &rows[0];
    assert_eq!((reference["point_error_pp"].as_str(), reference["case_rms_error_pp"].as_str()), ("0.0000", "0.0000"));
    assert_eq!(reference["pareto"], "true", "nothing is more exact than the reference");
    let worst: f64 = reference["solver_worst_error"].parse().expect("a number");
    assert!(worst <= 1e-8 * (1.0 + 1e-9), "the reference solves to 1e-8: {worst}");
    for r in &rows {
        assert_eq!(r["cases"], "2");
        assert_eq!(r["not_converged"], "0", "{r:?}");
        assert!(r["total_seconds"].parse::<f64>().expect("seconds") > 0.0);
    }
    let md = std::fs::read_to_string(dir.join("out/report.md")).expect("report.md");
    assert!(md.contains("| substeps-half |") && md.contains("largest error of a point's mean W"), "{md}");
    assert!(md.contains("Chaos floor: the control moves a case's W") && md.contains("of 2 cases, r = "), "{md}");
    let svg = std::fs::read_to_string(dir.join("out/work_precision.svg")).expect("the plot");
    assert!(svg.starts_with("<svg") && svg.contains("substeps-half"));
    let cases = std::fs::read_to_string(dir.join("out/cases.csv")).expect("cases.csv");
    assert_eq!(cases.lines().count(), 1 + 4 * 2, "every case at every rung");
}

#[test]
fn the_w_of_every_case_at_every_rung_does_not_depend_on_the_threads() {
    let dir = temp_dir("bench-wp-threads");
    let w = |rows: &[std::collections::BTreeMap<String, String>]| {
        rows.iter()
            .map(|r| (r["rung"].clone(), r["point_error_pp"].clone(), r["case_rms_error_pp"].clone()))
            .collect::<Vec<_>>()
    };
    assert_eq!(w(&bench(&dir, "one", "1")), w(&bench(&dir, "two", "2")));
    let strip = |name: &str| {
        let (header, mut rows) = read_csv(&dir.join(name).join("cases.csv"));
        // Every field but the time.
        let time = header.iter().position(|h| h == "seconds").expect("a seconds column");
        for r in &mut rows {
            r.remove(time);
        }
        rows
    };
    assert_eq!(strip("one"), strip("two"));
}

#[test]
fn an_unknown_rung_or_no_cases_is_refused_with_exit_2() {
    for (args, needle) in [
        (vec!["bench", "work-precision", "--rungs", "fast"], "no rung named \"fast\""),
        (vec!["bench", "work-precision", "--cases", "0"], "--cases"),
    ] {
        let r = tuftsweep(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}
