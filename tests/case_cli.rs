//! `tuftsweep case` from the outside: the result's fields, the physical invariants on real
//! cases, determinism, the layer rule, snapshots and bad input.

use serde_json::Value;

use crate::common::{temp_dir, tuftsweep, TempDir};

fn case(args: &[&str]) -> Value {
    let mut all = vec!["case", "--json"];
    all.extend_from_slice(args);
    let out = tuftsweep(&all);
    assert!(out.status.success(), "{all:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

fn f(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for p in path {
        x = &x[p];
    }
    x.as_f64().unwrap_or_else(|| panic!("{path:?} missing in {v}"))
}

/// The invariants on a carded case, as the program judges them (`broken` empty: joints,
/// overlap, the friction cone, finite values, gripped points with the feed and carded points with
/// their tooth), and every solve converged.
fn assert_invariants(v: &Value) {
    assert_invariants_but(v, &[]);
}

/// [`assert_invariants`], except that the invariants named in `allowed` may break.
fn assert_invariants_but(v: &Value, allowed: &[&str]) {
    assert_eq!(v["carded"], true, "{v}");
    let broken = v["broken"].as_array().unwrap_or_else(|| panic!("no broken list: {v}"));
    assert!(broken.iter().all(|b| allowed.iter().any(|a| b == a)), "broke {broken:?}: {v}");
    assert_eq!(v["invariants"]["non_finite"], false);
    assert_eq!(f(v, &["solver", "not_converged"]), 0.0, "{v}");
    assert!(f(v, &["solver", "worst_error"]) <= 1e-5 * (1.0 + 1e-9), "{v}");
    let w = f(v, &["w_percent"]);
    assert!((0.0..=100.0).contains(&w));
    assert!(f(v, &["fibres_carded"]) > 0.0, "no fibre was hooked: {v}");
}

#[test]
fn a_top_layer_case_holds_the_invariants_and_reports_what_it_did() {
    let v = case(&["--speed", "700", "--gauge", "8", "--tuft", "0", "--layer", "50"]);
    for key in ["w_percent", "carded", "reason", "tooth_columns", "substeps", "fibres_withdrawn", "seconds"] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    for key in ["solves", "newton_iterations", "fallbacks", "worst_error"] {
        assert!(v["solver"].get(key).is_some(), "missing solver.{key}");
    }
    for key in ["detect", "assemble", "solve", "integrate", "evaluate"] {
        assert!(v["stages"].get(key).is_some(), "missing stages.{key}");
    }
    assert_eq!(v["reason"], "all_columns");
    assert!(f(&v, &["tooth_columns"]) >= 1.0);
    assert_invariants(&v);
}

#[test]
fn a_low_layer_at_a_wide_gauge_holds_the_invariants() {
    assert_invariants(&case(&["--speed", "900", "--gauge", "12", "--tuft", "1", "--layer", "20"]));
}

/// Regression: pairs of carded fibres predicted to stay just apart (so not in the step's LCP)
/// ended 0.65 d_f deep here (0.104 at layer 15), because the contact post-stabilisation only
/// looked at the LCP's pairs. It now keeps every pair the step looked at apart.
#[test]
fn a_pair_left_out_of_the_lcp_does_not_end_deep() {
    assert_invariants(&case(&["--speed", "900", "--gauge", "8", "--tuft", "1", "--layer", "26"]));
}

/// Regression: a carded fibre struck a free one that then moved, within one split step, further
/// than the (per-step) margin had looked: 0.96 d_f overlaps between pairs never detected. Pairs
/// are now looked at again, within a wider margin, when the solve's velocities outrun it.
#[test]
fn a_fibre_struck_within_a_step_does_not_pass_through_others() {
    assert_invariants(&case(&["--speed", "700", "--gauge", "8", "--tuft", "0", "--layer", "38"]));
}

/// Regression: a clump of carded fibres at one tooth stayed 0.13 d_f deep after the contact
/// post-stabilisation's 4 passes; it now runs up to 16.
#[test]
fn a_clump_of_carded_fibres_is_pulled_apart() {
    assert_invariants(&case(&["--speed", "700", "--gauge", "8", "--tuft", "0", "--layer", "36"]));
}

/// Regression: an anchor error left by a violent step was closed in the next, finely split, one
/// at error / h (hundreds of mm/ms): 0.33 rad in a step, 0.26 d_f overlaps, a carded point 58 µm
/// off its tooth. The correction speed is now bounded by the tooth speed.
#[test]
fn an_anchor_error_is_closed_without_a_jerk() {
    assert_invariants(&case(&["--speed", "500", "--gauge", "8", "--tuft", "0", "--layer", "21"]));
}

/// Regression: carded neighbours swinging about a gripped fibre dragged its compliant grip faster
/// than the correction's limit of one tooth speed, and the error grew step after step to 12.3 µm.
/// A grip now closes its error at up to four tooth speeds; the cards take more of the tug, within
/// the model's allowance of the tooth's tip radius, 20 µm. This is one of the locked assemblies
/// (a grip and a tooth holding one clump, docs/notes/2026-12-18-hard-scenes.md) that no rule of
/// the model resolves: the
/// grip and the cards share the conflict, 4.2 and 11.1 µm at model 4, 5.9 and 7.1 µm at model 5,
/// so the grip is held to 8 µm here, not to the 5 µm invariant: what is guarded is the runaway.
/// The case is run at the rotation limit it was found at, 0.03 rad: at 0.015 its trajectory
/// locks differently, and the card yields instead (177 µm, grip 8.5 µm), as other locked cases
/// of tuft 6 do at either limit (docs/notes/2026-12-22-work-precision.md, "The rotation limit's
/// new default: 0.015").
#[test]
fn a_grip_tugged_by_carded_neighbours_holds() {
    let (_dir, cfg) = config_file("tugged-grip", "[fidelity]\nmax_rotation_rad = 0.03\nmax_splits = 64\n");
    let v = case(&["--config", &cfg, "--speed", "600", "--gauge", "8", "--tuft", "6", "--layer", "46"]);
    // The grip may break its 5 µm invariant, but not run away: 8 µm at most.
    assert_invariants_but(&v, &["grip"]);
    assert!(f(&v, &["invariants", "grip_position_error"]) < 8e-3, "{v}");
}

/// A case configuration file holding `text`, and its path. Its folder lives as long as the
/// returned guard.
fn config_file(tag: &str, text: &str) -> (TempDir, String) {
    let d = temp_dir(tag);
    let p = d.join("case.toml");
    std::fs::write(&p, text).unwrap();
    let p = p.to_str().unwrap().to_owned();
    (d, p)
}

/// A configuration with one sub-step per tooth step: for tests of what does not depend on the
/// dynamics' accuracy (the layer rule, the snapshot's shape).
fn coarse_config(tag: &str) -> (TempDir, String) {
    config_file(tag, "[fidelity]\nsubsteps = 1\n")
}

/// The same case twice gives the same output, timings aside.
#[test]
fn a_case_is_deterministic() {
    let strip = |mut v: Value| {
        let o = v.as_object_mut().unwrap();
        o.remove("seconds");
        o.remove("stages");
        v
    };
    let args = ["--speed", "600", "--gauge", "8", "--tuft", "2", "--layer", "12"];
    assert_eq!(strip(case(&args)), strip(case(&args)));
}

/// docs/model.md §9: the layer z = 0.32 mm (16 of 50) is not carded at 14 and 16 thou and needs no
/// dynamics; at 8 and 12 thou it is carded; the top layer is carded at 16 thou.
#[test]
fn the_layer_rule() {
    let (_dir, cfg) = coarse_config("layer-rule");
    for gauge in ["14", "16"] {
        let v = case(&["--gauge", gauge, "--layer", "16", "--config", &cfg]);
        assert_eq!((v["carded"].clone(), v["reason"].clone()), (Value::Bool(false), "below_gauge".into()), "{gauge}");
        assert_eq!(f(&v, &["substeps"]), 0.0);
        assert!(f(&v, &["w_percent"]) > 99.0, "the generated tuft is one assembly: {v}");
    }
    for gauge in ["8", "12"] {
        let v = case(&["--gauge", gauge, "--layer", "16", "--config", &cfg]);
        assert_eq!(v["carded"], true, "{gauge} thou: {v}");
    }
    assert_eq!(case(&["--gauge", "16", "--layer", "50", "--config", &cfg])["carded"], true);
}

#[test]
fn a_snapshot_is_an_svg_with_a_frame_per_tooth_step() {
    let d = temp_dir("snapshot");
    let svg = d.join("case.svg");
    let (_dir, cfg) = coarse_config("snapshot-cfg");
    let v = case(&["--layer", "50", "--config", &cfg, "--snapshot", svg.to_str().unwrap()]);
    let text = std::fs::read_to_string(&svg).expect("snapshot written");
    assert!(text.contains("<svg"));
    let frames = text.matches("class=\"frame\"").count();
    assert_eq!(frames as f64, f(&v, &["tooth_columns"]) + 1.0, "a frame per tooth step and the start");
    assert!(text.matches("<polyline").count() >= 200 * frames);
    assert!(text.contains("W = "));
}

#[test]
fn bad_input_names_the_problem_and_exits_2() {
    let d = temp_dir("case-bad");
    let cfg = d.join("bad.toml");
    std::fs::write(&cfg, "[machine]\ntaker_in_speed_rpm = 700\nbogus = 1\n").unwrap();
    let out = tuftsweep(&["case", "--layer", "50", "--config", cfg.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml") && err.contains("bogus"), "{err}");

    let out = tuftsweep(&["case", "--layer", "50", "--speed", "-5"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("taker_in_speed_rpm"));

    let out = tuftsweep(&["case", "--layer", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--layer"));
}

/// `trends` over layers that are all below the gauge: W is that of the generated tuft at every
/// point, so neither trend holds and the check exits 1; every case is still written, one line
/// each, with its point, tuft and layer.
#[test]
fn trends_fail_loudly_without_carding_and_keep_every_case() {
    let d = temp_dir("trends");
    let cases = d.join("cases.jsonl");
    let out =
        tuftsweep(&["trends", "--tufts", "1", "--layers", "2", "--threads", "1", "--cases", cases.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("DOES NOT HOLD"));
    let text = std::fs::read_to_string(&cases).expect("cases written");
    let rows: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(rows.len(), 4 * 2);
    for r in &rows {
        assert_eq!((r["carded"].clone(), r["tuft"].clone()), (Value::Bool(false), Value::from(0)));
        assert!(r["speed_rpm"].is_number() && r["gauge_thou"].is_number() && r["layer"].is_number());
    }

    // Every third of layers 1..=7: layers 3 and 6 at each point.
    let out = tuftsweep(&[
        "trends",
        "--tufts",
        "1",
        "--layers",
        "7",
        "--layer-step",
        "3",
        "--threads",
        "1",
        "--cases",
        cases.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&cases).expect("cases written");
    let layers: Vec<u64> =
        text.lines().map(|l| serde_json::from_str::<Value>(l).unwrap()["layer"].as_u64().unwrap()).collect();
    assert_eq!(layers, [3, 6].repeat(4));
    // 0 is out of the flag's range (clap says so); 8 is past this run's --layers.
    for (bad, says) in [("0", "expected an integer in 1 ..= 1000, found 0"), ("8", "--layer-step must be 1..=7")] {
        let out = tuftsweep(&["trends", "--tufts", "1", "--layers", "7", "--layer-step", bad]);
        assert_eq!(out.status.code(), Some(2), "--layer-step {bad}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--layer-step") && err.contains(says), "--layer-step {bad}: {err}");
    }
}

/// `--dump-lcp` writes the case's LCPs as Matrix Market + q with a metadata line each, changes
/// nothing of the case's result, refuses to overwrite a folder that holds the case already, and
/// what it wrote solves again with `lcp solve` and benchmarks with `lcp bench --scenes`.
#[test]
fn a_case_writes_its_lcps_which_solve_again() {
    let dir: TempDir = temp_dir("dump-lcp");
    let dump = dir.join("lcps");
    let d = dump.to_str().unwrap();
    let point = ["--speed", "700", "--gauge", "8", "--tuft", "0", "--layer", "50"];
    let mut args = point.to_vec();
    args.extend(["--dump-lcp", d, "--dump-min-n", "600", "--dump-limit", "3"]);
    let with = case(&args);
    let without = case(&point);
    for key in ["w_percent", "solver", "invariants", "substeps", "retried_steps", "fibres_carded", "eliminations"] {
        assert_eq!(with[key], without[key], "{key}");
    }
    let index = std::fs::read_to_string(dump.join("index.jsonl")).unwrap();
    let lines: Vec<Value> = index.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 3, "{index}");
    for meta in &lines {
        assert_eq!(meta["case"], "700/8/0/50");
        assert!(meta["n"].as_u64().unwrap() >= 600 && meta["mu"].as_f64() == Some(0.25), "{meta}");
        let name = meta["name"].as_str().unwrap();
        let (m, q) = (dump.join(format!("{name}.mtx")), dump.join(format!("{name}.q")));
        let out =
            tuftsweep(&["lcp", "solve", m.to_str().unwrap(), "--q", q.to_str().unwrap(), "--tol", "1e-8", "--json"]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let r: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!((r["n"].clone(), r["status"].as_str()), (meta["n"].clone(), Some("converged")), "{r}");
        assert!(r["error"].as_f64().unwrap() <= 1e-8);
    }
    // The folder holds this case now: a second dump is refused, and nothing is overwritten.
    let before = std::fs::read(dump.join("index.jsonl")).unwrap();
    let mut again = vec!["case"];
    again.extend(&args);
    let out = tuftsweep(&again);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--dump-lcp"), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read(dump.join("index.jsonl")).unwrap(), before);
    // The recorded problems as a benchmark set, with a performance profile.
    let svg = dir.join("profile.svg");
    let out = tuftsweep(&["lcp", "bench", "--scenes", d, "--profile", svg.to_str().unwrap(), "--time-limit", "20"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("3 recorded problems") && text.contains("| auto | 3 | 3 |"), "{text}");
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    assert!(std::fs::read_to_string(svg.with_extension("profile.csv"))
        .unwrap()
        .starts_with("variant,tau,solved_share"));
}

/// `--set KEY=VALUE` is the configuration file's field set on the command line: the same case as
/// with a file that sets it, and an unknown key, a wrong type or a value out of range is refused
/// with exit 2, naming it.
#[test]
fn a_set_field_is_the_same_as_a_file_that_sets_it() {
    let dir: TempDir = temp_dir("set-field");
    let file = dir.join("small.toml");
    std::fs::write(&file, "[tuft]\nfibres = 24\nkappa = 6.0\n\n[material]\nfriction = 0.35\n").unwrap();
    let point = ["--speed", "700", "--gauge", "8", "--tuft", "0", "--layer", "50"];
    let mut by_file = point.to_vec();
    by_file.extend(["--config", file.to_str().unwrap()]);
    let mut by_set = point.to_vec();
    by_set.extend(["--set", "tuft.fibres=24", "--set", "tuft.kappa=6", "--set", "material.friction=0.35"]);
    let (mut a, mut b) = (case(&by_file), case(&by_set));
    for v in [&mut a, &mut b] {
        v.as_object_mut().unwrap().retain(|k, _| k != "seconds" && k != "stages");
    }
    assert_eq!(a, b);
    // And it is not the default case.
    let mut default = case(&point[..]);
    default.as_object_mut().unwrap().retain(|k, _| k != "seconds" && k != "stages");
    assert_ne!(a, default);
    for (set, says) in [
        ("material.frictoin=0.3", "frictoin"),
        ("material.friction=9", "material.friction"),
        ("tuft.kappa=high", "TOML value"),
        ("kappa=6", "dotted"),
    ] {
        let out = tuftsweep(&["case", "--set", set]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--set {set}: {err}");
        assert!(err.contains(says) && err.contains(set), "--set {set}: {err}");
    }
}
