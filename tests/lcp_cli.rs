//! `tuftsweep lcp …` from the outside: JSON output, exit codes, error messages.

use crate::common::{temp_dir, tuftsweep};

/// deudeu (Siconos), column-major: M = [[2, 1], [1, 2]], q = (−5, −6), z* = (4/3, 7/3).
const DEUDEU: &str = "2\n0\n2\n2\n2\t2\n2 1\n1 2\n-5 -6\n";

#[test]
fn solve_prints_one_json_object_with_the_answer() {
    let d = temp_dir("solve-json");
    let f = d.join("deudeu.dat");
    std::fs::write(&f, DEUDEU).unwrap();
    let out = tuftsweep(&["lcp", "solve", f.to_str().unwrap(), "--json", "--tol", "1e-10"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object on stdout");
    assert_eq!(v["n"], 2);
    assert_eq!(v["status"], "converged");
    assert!(v["error"].as_f64().unwrap() <= 1e-10);
    for key in ["method", "iterations", "seconds"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let z: Vec<f64> = v["z"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!((z[0] - 4.0 / 3.0).abs() < 1e-9 && (z[1] - 7.0 / 3.0).abs() < 1e-9, "{z:?}");
}

#[test]
fn every_method_solves_a_p_matrix_problem() {
    let d = temp_dir("methods");
    let f = d.join("deudeu.dat");
    std::fs::write(&f, DEUDEU).unwrap();
    for m in ["auto", "fb-newton", "lemke", "pgs"] {
        let out = tuftsweep(&["lcp", "solve", f.to_str().unwrap(), "--json", "--method", m, "--tol", "1e-9"]);
        assert!(out.status.success(), "{m}");
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["status"], "converged", "{m}: {v}");
    }
}

#[test]
fn an_infeasible_problem_exits_zero_and_says_infeasible() {
    // Pang's perturbed isolated-solution problem: no solution exists.
    let text = "3\n0\n3\n3\n3\t3\n0 1 -1\n-1 0 0\n-1 0 0\n-0.0001 -1 1\n";
    let d = temp_dir("infeasible");
    let f = d.join("pang.dat");
    std::fs::write(&f, text).unwrap();
    let out = tuftsweep(&["lcp", "solve", f.to_str().unwrap(), "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "infeasible", "{v}");
}

#[test]
fn matrix_market_with_q() {
    let d = temp_dir("mtx");
    let (m, q) = (d.join("m.mtx"), d.join("q.txt"));
    std::fs::write(&m, "%%MatrixMarket matrix coordinate real general\n2 2 4\n1 1 2\n2 1 1\n1 2 1\n2 2 2\n").unwrap();
    std::fs::write(&q, "-5\n-6\n").unwrap();
    let out = tuftsweep(&["lcp", "solve", m.to_str().unwrap(), "--q", q.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "converged");
}

#[test]
fn bad_input_exits_2_naming_the_file_and_line() {
    let d = temp_dir("bad");
    let f = d.join("broken.dat");
    std::fs::write(&f, "2\n0\n2\n2\n2\t2\n2 1\n1 x\n-5 -6\n").unwrap();
    let out = tuftsweep(&["lcp", "solve", f.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.dat") && err.contains(":7:"), "{err}");
    assert!(out.stdout.is_empty());
    // A missing file and a missing q are bad input too.
    let out = tuftsweep(&["lcp", "solve", d.join("nope.dat").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.dat"));
    let m = d.join("m.mtx");
    std::fs::write(&m, "%%MatrixMarket matrix coordinate real general\n1 1 1\n1 1 1\n").unwrap();
    let out = tuftsweep(&["lcp", "solve", m.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--q"));
    let out = tuftsweep(&["lcp", "solve", f.to_str().unwrap(), "--tol", "-1"]);
    assert_eq!(out.status.code(), Some(2));
}

/// The Siconos collection, when `TUFTSWEEP_LCP_PROBLEMS` points at a copy of it (CI sets it):
/// every feasible problem to 1e-8, the infeasible one reported.
#[test]
fn siconos_collection_when_available() {
    let Some(dir) = std::env::var_os("TUFTSWEEP_LCP_PROBLEMS") else {
        eprintln!("TUFTSWEEP_LCP_PROBLEMS not set: the Siconos check is left to .ci/run");
        return;
    };
    let out = tuftsweep(&["lcp", "check", dir.to_str().unwrap(), "--tol", "1e-8"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("20 passed, 0 failed"), "{text}");
}

/// `lcp bench --write-problems` writes the synthetic set as Matrix Market + q, which solve again
/// with `lcp solve` to the sizes the bench reports, and a second run does not overwrite them.
#[test]
fn the_synthetic_set_is_written_and_solves_again() {
    let d = temp_dir("write-problems");
    let dir = d.join("set");
    let args = ["lcp", "bench", "--count", "3", "--min-n", "30", "--max-n", "90", "--time-limit", "5"];
    let mut with = args.to_vec();
    with.extend(["--write-problems", dir.to_str().unwrap()]);
    let out = tuftsweep(&with);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    names.sort();
    let mtx: Vec<_> = names.iter().filter(|p| p.extension().is_some_and(|x| x == "mtx")).collect();
    assert_eq!((mtx.len(), names.len()), (3, 6), "{names:?}");
    for m in &mtx {
        let text = std::fs::read_to_string(m).unwrap();
        let size: usize =
            text.lines().find(|l| !l.starts_with('%')).unwrap().split_whitespace().next().unwrap().parse().unwrap();
        assert!((30..=90).contains(&size), "{}: {size} unknowns", m.display());
        let q = m.with_extension("q");
        let out =
            tuftsweep(&["lcp", "solve", m.to_str().unwrap(), "--q", q.to_str().unwrap(), "--tol", "1e-8", "--json"]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!((r["n"].as_u64(), r["status"].as_str()), (Some(size as u64), Some("converged")), "{r}");
    }
    let before = std::fs::read(mtx[0]).unwrap();
    let out = tuftsweep(&with);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--write-problems"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(std::fs::read(mtx[0]).unwrap(), before);
}
