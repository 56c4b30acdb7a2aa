//! The results writers on made-up sweeps.

use std::path::Path;

use shared::sim::stats::{Broken, Invariants, SolverStats};
use shared::sim::CaseSummary;

use super::aggregate::LayerMean;
use super::measured::MeasuredError;
use super::*;

/// Four points: a speed series (500, 600, 700 rpm at 8 thou) and a gauge series (8, 12 thou at
/// 700 rpm), sharing 700 rpm / 8 thou. Two tufts × two layers per point; one case of the last
/// point failed. W per point, in case order (tuft 0 layer 0, t0 l1, t1 l0, t1 l1):
/// P0 10 20 30 40; P1 30 30 40 40; P2 40 50 50 60; P3 5 (failed) 7 9. The last case of P1 broke
/// the grip invariant.
fn made_up() -> RunResults {
    let points = vec![
        PointInfo { at: Point::new(500.0, 8.0), series: vec!["speed".into()] },
        PointInfo { at: Point::new(600.0, 8.0), series: vec!["speed".into()] },
        PointInfo { at: Point::new(700.0, 8.0), series: vec!["speed".into(), "gauge".into()] },
        PointInfo { at: Point::new(700.0, 12.0), series: vec!["gauge".into()] },
    ];
    let w = [[10.0, 20.0, 30.0, 40.0], [30.0, 30.0, 40.0, 40.0], [40.0, 50.0, 50.0, 60.0], [5.0, f64::NAN, 7.0, 9.0]];
    let mut cases = Vec::new();
    for (p, ws) in w.iter().enumerate() {
        for (i, &wp) in ws.iter().enumerate() {
            let failed = wp.is_nan();
            let key = (0x1000 * (p + 1) + i) as u64;
            let mut s = if failed {
                CaseSummary::failed(key, "panic: index out of bounds, at \"x\"")
            } else {
                CaseSummary::done(key, wp)
            };
            s.carded = i % 2 == 1;
            s.seconds = 0.5 + i as f64;
            s.solver = SolverStats {
                solves: 10,
                newton_iterations: 40,
                pgs_sweeps: 5,
                fallbacks: u64::from(i == 3),
                worst_error: 1e-9 * (i + 1) as f64,
                ..SolverStats::default()
            };
            let grip_broken = p == 1 && i == 3;
            s.invariants = Invariants {
                penetration: 1e-4,
                grip_position_error: if grip_broken { 0.0102 } else { 1e-4 },
                card_position_error: 2e-3,
                ..Invariants::default()
            };
            s.broken = if grip_broken { Broken::GRIP } else { Broken::NONE };
            cases.push(CaseRecord {
                summary: s,
                point: p as u32,
                tuft: (i / 2) as u32,
                layer: (i % 2) as u32,
                attempts: if failed { 3 } else { 1 },
                worker: (i % 2) as u32,
            });
        }
    }
    RunResults {
        title: "made-up.toml".into(),
        config_toml: "[sweep]\ntufts = 2\n".into(),
        config_hash: "0123456789abcdef".into(),
        points,
        cases,
        measured: None,
        origin: Origin::Run { wall_seconds: 12.5, workers: 2 },
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).expect("written")
}

#[test]
fn summary_rows_equal_hand_computed_values() {
    let points = summarise(&made_up()).expect("valid");
    assert_eq!(points.len(), 4);
    // P0: mean 25, s² = (225 + 25 + 25 + 225)/3, se = s/2, t_{0.975,3} = 3.182446305284263.
    let p0 = &points[0];
    assert_eq!((p0.cases, p0.failed, p0.carded, p0.broken), (4, 0, 2, 0));
    // P1: the broken case is counted, and kept in W.
    assert_eq!((points[1].broken, points[1].w.n, points[1].w.mean), (1, 4, Some(35.0)));
    assert_eq!(p0.w.mean, Some(25.0));
    let sd = (500.0_f64 / 3.0).sqrt();
    assert!(close(p0.w.sd.expect("n = 4"), sd));
    assert!(close(p0.w.se.expect("n = 4"), sd / 2.0));
    let half = 3.182_446_305_284_263 * sd / 2.0;
    assert!((p0.w.ci95_low.expect("n = 4") - (25.0 - half)).abs() < 1e-9);
    assert!((p0.w.ci95_high.expect("n = 4") - (25.0 + half)).abs() < 1e-9);
    // Per-layer curve: layer 0 holds 10 and 30, layer 1 holds 20 and 40.
    assert_eq!(p0.layers, vec![LayerMean { layer: 0, mean_w: 20.0, n: 2 }, LayerMean { layer: 1, mean_w: 30.0, n: 2 }]);
    // P3: the failed case is counted and excluded: W over 5, 7, 9, s = 2, t_{0.975,2}.
    let p3 = &points[3];
    assert_eq!((p3.cases, p3.failed, p3.carded, p3.w.n), (4, 1, 1, 3));
    assert_eq!(p3.w.mean, Some(7.0));
    assert!(close(p3.w.sd.expect("n = 3"), 2.0));
    let half = 4.302_652_729_911_275 * 2.0 / 3.0_f64.sqrt();
    assert!((p3.w.ci95_high.expect("n = 3") - (7.0 + half)).abs() < 1e-9);
    assert_eq!(p3.layers, vec![LayerMean { layer: 0, mean_w: 6.0, n: 2 }, LayerMean { layer: 1, mean_w: 9.0, n: 1 }]);
}

#[test]
fn a_case_naming_a_missing_point_is_an_error() {
    let mut run = made_up();
    run.cases[0].point = 9;
    let err = summarise(&run).expect_err("point 9 does not exist");
    assert!(err.to_string().contains("point 9"), "{err}");
}

#[test]
fn summary_files_are_byte_identical_across_worker_counts_and_timing() {
    let a = tempfile::tempdir().expect("tempdir");
    let b = tempfile::tempdir().expect("tempdir");
    let run = made_up();
    write_all(a.path(), &run).expect("written");
    // The same cases run differently: other workers, times, and merged from shards.
    let mut other = run.clone();
    other.origin = Origin::Merge { shards: 3, missing: Vec::new() };
    for c in &mut other.cases {
        c.worker += 3;
        c.summary.seconds *= 1.7;
    }
    write_all(b.path(), &other).expect("written");
    for name in [files::SUMMARY_CSV, files::SUMMARY_JSON] {
        assert_eq!(read(a.path(), name).as_bytes(), read(b.path(), name).as_bytes(), "{name}");
    }
    assert_ne!(read(a.path(), files::CASES_CSV), read(b.path(), files::CASES_CSV), "timing is in cases.csv");
    // And no temporary files are left behind.
    let names: Vec<String> = std::fs::read_dir(a.path())
        .expect("listable")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");
}

#[test]
fn summary_csv_rows_hold_the_statistics() {
    let dir = tempfile::tempdir().expect("tempdir");
    write_all(dir.path(), &made_up()).expect("written");
    let text = read(dir.path(), files::SUMMARY_CSV);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "speed_rpm,gauge_thou,series,cases,failed,carded,broken,mean_w,sd_w,se_w,ci95_low,ci95_high,tufts,se_w_tufts"
    );
    assert_eq!(lines.len(), 5);
    assert!(lines[1].starts_with("500,8,speed,4,0,2,0,25,"), "{}", lines[1]);
    assert!(lines[2].starts_with("600,8,speed,4,0,2,1,35,"), "{}", lines[2]);
    assert!(lines[3].starts_with("700,8,speed;gauge,4,0,2,0,50,"), "{}", lines[3]);
    assert!(lines[4].starts_with("700,12,gauge,4,1,1,0,7,2,"), "{}", lines[4]);
    // Every float round-trips exactly to the in-memory value.
    let points = summarise(&made_up()).expect("valid");
    let fields: Vec<&str> = lines[4].split(',').collect();
    assert_eq!(fields[9].parse::<f64>().ok(), points[3].w.se);
    assert_eq!(fields[11].parse::<f64>().ok(), points[3].w.ci95_high);
    // 600/8 is tuft 0 at 30, 30 and tuft 1 at 40, 40: by tuft, the SE of the means 30 and 40, 5,
    // where the cases' SE, which takes the four as independent, is 2.89.
    let fields: Vec<&str> = lines[2].split(',').collect();
    assert_eq!(fields[12], "2");
    assert!((fields[13].parse::<f64>().unwrap() - 5.0).abs() < 1e-12, "{}", lines[2]);
    assert!((fields[9].parse::<f64>().unwrap() - 2.886751345948129).abs() < 1e-9, "{}", lines[2]);
}

#[test]
fn cases_csv_has_one_row_per_case_and_quotes_the_failure() {
    let dir = tempfile::tempdir().expect("tempdir");
    write_all(dir.path(), &made_up()).expect("written");
    let mut rdr = csv::Reader::from_path(dir.path().join(files::CASES_CSV)).expect("readable");
    let header: Vec<String> = rdr.headers().expect("header").iter().map(String::from).collect();
    assert_eq!(header, cases_csv::HEADER.map(String::from).to_vec());
    let rows: Vec<csv::StringRecord> = rdr.records().collect::<Result<_, _>>().expect("valid CSV");
    assert_eq!(rows.len(), 16);
    let col = |name: &str| header.iter().position(|h| h == name).expect("column");
    let failed = &rows[13];
    assert_eq!(&failed[col("status")], "failed");
    assert_eq!(&failed[col("w_percent")], "", "no W for a failed case");
    assert_eq!(&failed[col("failure")], "panic: index out of bounds, at \"x\"");
    assert_eq!(&failed[col("attempts")], "3");
    assert_eq!(&rows[0][col("key")], "0000000000001000");
    assert_eq!(&rows[0][col("speed_rpm")], "500");
    assert_eq!(&rows[5][col("w_percent")], "30");
    assert_eq!((&rows[7][col("broken")], &rows[7][col("grip_error_mm")]), ("gripped point 0.0102 mm off", "0.0102"));
    assert_eq!(&rows[6][col("broken")], "", "a case that held the invariants");
}

#[test]
fn summary_json_holds_points_and_layer_curves() {
    let dir = tempfile::tempdir().expect("tempdir");
    write_all(dir.path(), &made_up()).expect("written");
    let v: serde_json::Value = serde_json::from_str(&read(dir.path(), files::SUMMARY_JSON)).expect("JSON");
    let p3 = &v["points"][3];
    assert_eq!(p3["failed"], 1);
    assert_eq!((&v["points"][1]["broken"], &p3["broken"]), (&serde_json::json!(1), &serde_json::json!(0)));
    assert_eq!(p3["mean_w"], 7.0);
    assert_eq!(p3["layers"], serde_json::json!([[0, 6.0, 2], [1, 9.0, 1]]));
    assert!(v.get("measured").is_none(), "no measured data given");
    let single =
        RunResults { cases: made_up().cases.into_iter().filter(|c| c.point == 0).take(1).collect(), ..made_up() };
    write_all(dir.path(), &single).expect("written");
    let v: serde_json::Value = serde_json::from_str(&read(dir.path(), files::SUMMARY_JSON)).expect("JSON");
    assert_eq!(v["points"][0]["sd_w"], serde_json::Value::Null, "n = 1: no spread");
    assert_eq!(v["points"][1]["mean_w"], serde_json::Value::Null, "no cases");
}

fn write_file(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("writable");
    path
}

/// Measured: 500/8 → 20, 600/8 → 40, 700/8 → 45, 700/12 → 10, and 900/8 (no such point).
/// Speed series: sim 25, 35, 50 vs 20, 40, 45: d = +5, −5, +5; MAE = RMSE = 5; relative
/// (5/20 + 5/40 + 5/45)/3; largest +5 at 500 rpm (the first); Sxx = 950/3, Syy = 350, Sxy = 300;
/// ρ = 1 (same order). Gauge series: 50 vs 45, 7 vs 10: MAE 4, largest +5 at 8 thou; n = 2,
/// so no correlation.
#[test]
fn measured_statistics_per_series() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_file(
        dir.path(),
        "m.csv",
        "# W measured on the rig\nw_percent,speed_rpm,gauge_thou,operator\n20,500,8,a\n40,600,8,a\n45,700,8.0,b\n10,700,12,b\n1,900,8,c\n",
    );
    let measured = read_measured(&path).expect("valid");
    assert_eq!(measured.len(), 5);
    assert_eq!(measured[2], Measured { at: Point::new(700.0, 8.0), w_percent: 45.0, sd: None });
    let mut run = made_up();
    run.measured = Some(measured);
    let points = summarise(&run).expect("valid");
    let c = compare(&points, run.measured.as_deref().expect("given"));
    assert_eq!(c.series.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(), ["speed", "gauge"]);
    let speed = &c.series[0];
    assert_eq!((speed.axis, speed.pairs.len()), (Axis::Speed, 3));
    let pr = speed.pearson.expect("n = 3");
    assert!(close(pr.r, 300.0 / (950.0_f64 / 3.0 * 350.0).sqrt()), "r = {}", pr.r);
    let t = pr.r * (1.0 / (1.0 - pr.r * pr.r)).sqrt();
    assert!(close(pr.p, shared::stats::t_two_sided_p(t, 1.0).expect("defined")));
    assert_eq!(speed.spearman, Some(1.0));
    let d = speed.deviations.expect("n = 3");
    assert!(close(d.mae, 5.0) && close(d.rmse, 5.0));
    assert!(close(d.relative_mae.expect("no zero"), (0.25 + 0.125 + 5.0 / 45.0) / 3.0));
    assert_eq!((d.largest.index, d.largest.deviation), (0, 5.0));
    let gauge = &c.series[1];
    assert_eq!((gauge.axis, gauge.pairs.len(), gauge.pearson, gauge.spearman), (Axis::Gauge, 2, None, None));
    let d = gauge.deviations.expect("n = 2");
    assert!(close(d.mae, 4.0));
    assert_eq!(gauge.pairs[d.largest.index].at.gauge_thou, 8.0);
    assert_eq!(c.unmatched.len(), 1);
    assert_eq!(c.unmatched[0].measured.at.speed_rpm, 900.0);

    // The same numbers reach summary.json and report.md.
    write_all(dir.path(), &run).expect("written");
    let v: serde_json::Value = serde_json::from_str(&read(dir.path(), files::SUMMARY_JSON)).expect("JSON");
    assert_eq!(v["measured"]["speed"]["mae_pp"], 5.0);
    assert_eq!(v["measured"]["speed"]["spearman_rho"], 1.0);
    assert_eq!(v["measured"]["gauge"]["pearson_r"], serde_json::Value::Null);
    assert_eq!(v["measured"]["gauge"]["largest_deviation"]["deviation_pp"], 5.0);
    assert_eq!(v["measured_unmatched"][0]["speed_rpm"], 900.0);
    let md = read(dir.path(), files::REPORT_MD);
    assert!(md.contains("## Against measurement"), "{md}");
    assert!(md.contains("| speed | speed | 3 | 0.9011 |"), "{md}");
    assert!(md.contains("- 900 rpm, 8 thou, W 1 %: no simulated point"), "{md}");
}

#[test]
fn bad_measured_files_name_file_line_and_column() {
    let dir = tempfile::tempdir().expect("tempdir");
    let missing = write_file(dir.path(), "missing.csv", "speed_rpm,gauge_thou,w\n500,8,20\n");
    let err = read_measured(&missing).expect_err("no w_percent").to_string();
    assert!(err.contains("missing.csv:1") && err.contains("`w_percent`"), "{err}");

    let nan = write_file(dir.path(), "nan.csv", "speed_rpm,gauge_thou,w_percent\n500,8,20\n600,abc,25\n");
    let err = read_measured(&nan).expect_err("not a number");
    assert!(
        matches!(&err, MeasuredError::BadValue { line: 3, column: "gauge_thou", found, .. } if found == "abc"),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("nan.csv:3: column `gauge_thou`: expected a positive number, found `abc`"), "{msg}");

    let range = write_file(dir.path(), "range.csv", "speed_rpm,gauge_thou,w_percent\n500,8,120\n");
    let msg = read_measured(&range).expect_err("W > 100").to_string();
    assert!(msg.contains("range.csv:2: column `w_percent`: expected a percentage"), "{msg}");

    let short = write_file(dir.path(), "short.csv", "speed_rpm,gauge_thou,w_percent\n500,8,20\n600,8\n");
    let msg = read_measured(&short).expect_err("two fields").to_string();
    assert!(msg.contains("short.csv:3") && msg.contains("expected 3 fields"), "{msg}");

    let sd =
        write_file(dir.path(), "sd.csv", "speed_rpm,gauge_thou,w_percent,sd\n500,8,20,1.5\n600,8,25,\n700,8,30,-1\n");
    let msg = read_measured(&sd).expect_err("a negative sd").to_string();
    assert!(msg.contains("sd.csv:4: column `sd`: expected a positive number"), "{msg}");
    let sd = write_file(dir.path(), "sd2.csv", "speed_rpm,gauge_thou,w_percent,SD\n500,8,20,1.5\n600,8,25,\n");
    let m = read_measured(&sd).expect("an sd column, one value left empty");
    assert_eq!((m[0].sd, m[1].sd), (Some(1.5), None));

    let empty = write_file(dir.path(), "empty.csv", "speed_rpm,gauge_thou,w_percent\n");
    assert!(matches!(read_measured(&empty), Err(MeasuredError::Empty { .. })));
    let absent = dir.path().join("absent.csv");
    let msg = read_measured(&absent).expect_err("no file").to_string();
    assert!(msg.contains("absent.csv: cannot read"), "{msg}");
}

/// Counts `<circle` in an SVG: one per simulated mean (the error bar's dot, or a lone dot) and
/// one per measured point.
fn circles(svg: &str) -> usize {
    svg.matches("<circle").count()
}

#[test]
fn svg_plots_exist_and_contain_the_points() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut run = made_up();
    write_all(dir.path(), &run).expect("written");
    let speed = read(dir.path(), files::W_VS_SPEED_SVG);
    let gauge = read(dir.path(), files::W_VS_GAUGE_SVG);
    assert!(speed.starts_with("<svg") || speed.contains("<svg"), "an SVG");
    assert_eq!(circles(&speed), 3, "the speed series' three points");
    assert_eq!(circles(&gauge), 2, "the gauge series' two points");
    assert!(speed.contains("taker-in speed (rpm)") && gauge.contains("gauge (thou)"));
    // With measured data, the matching measured points too (900/8 is on the speed plot's gauge).
    run.measured = Some(vec![
        Measured { at: Point::new(500.0, 8.0), w_percent: 20.0, sd: None },
        Measured { at: Point::new(900.0, 8.0), w_percent: 1.0, sd: None },
        Measured { at: Point::new(700.0, 12.0), w_percent: 10.0, sd: None },
    ]);
    write_all(dir.path(), &run).expect("written");
    assert_eq!(circles(&read(dir.path(), files::W_VS_SPEED_SVG)), 3 + 2);
    assert_eq!(circles(&read(dir.path(), files::W_VS_GAUGE_SVG)), 2 + 1, "700/12 is on the gauge plot");
}

#[test]
fn plots_of_a_grid_use_the_most_common_gauge() {
    let mut run = made_up();
    for p in &mut run.points {
        p.series.clear();
    }
    let points = summarise(&run).expect("valid");
    let chosen = plots::select(Axis::Speed, &points);
    assert_eq!(chosen.iter().map(|p| p.point.at.speed_rpm).collect::<Vec<_>>(), [500.0, 600.0, 700.0]);
    let chosen = plots::select(Axis::Gauge, &points);
    assert_eq!(chosen.iter().map(|p| p.point.at.gauge_thou).collect::<Vec<_>>(), [8.0, 12.0], "speed 700 twice");
    let empty = plots::render(Axis::Speed, &[], None).expect("drawn");
    assert!(empty.contains("no data") && circles(&empty) == 0);
}

#[test]
fn report_md_has_every_section() {
    let dir = tempfile::tempdir().expect("tempdir");
    write_all(dir.path(), &made_up()).expect("written");
    let md = read(dir.path(), files::REPORT_MD);
    for needle in [
        "# made-up.toml",
        "16 cases at 4 points: 15 done, 1 failed",
        "```toml\n[sweep]\ntufts = 2\n```",
        "| 700 | 12 | gauge | 4 | 1 | 1 | 0 | 7.000 | 2.000 |",
        "![W against speed](w_vs_speed.svg)",
        "Worst LCP error per finished case: min 1.00e-9, median 3.00e-9",
        "160 LCP solves: 4 answered by a fall-back, 0 not converged",
        "| `0000000000004001` | 700 | 12 | 0 | 1 | 3 | panic: index out of bounds, at \"x\" |",
        "| carded | 7 |",
        "Cases that broke an invariant (1; done, and counted in W;",
        "| `0000000000002003` | 600 | 8 | 1 | 1 | 1 | gripped point 0.0102 mm off |",
    ] {
        assert!(md.contains(needle), "missing {needle:?} in\n{md}");
    }
    assert!(!md.contains("## Against measurement"));
}
