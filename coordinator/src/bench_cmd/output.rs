//! What `bench work-precision` writes in its folder: `work_precision.csv` (one row per rung),
//! `cases.csv` (every case at every rung), `report.md` (the table, the verdict on the default,
//! the sample) and `work_precision.svg` (time against error on log axes, the Pareto front
//! marked), and the table it prints.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;
use plotters::prelude::*;

use super::rungs::{self, Rung};
use super::{Paired, Row, Run, Sample};

/// A point's error may be called within 1 pp of the reference when it is below this.
pub const WITHIN_PP: f64 = 1.0;
/// Errors below this are drawn at it on the log axis (a rung identical to the reference).
const ERROR_FLOOR_PP: f64 = 0.01;

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| format!("{x:.4}"))
}

/// `work_precision.csv`.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "rung,default,cases,median_seconds,total_seconds,point_error_pp,point_error_se_pp,case_rms_error_pp,\
         mean_error_pp,mean_error_se_pp,w_correlation,solver_worst_error,fallbacks,not_converged,pareto,change\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{:.4},{:.3},{:.4},{},{:.4},{:.4},{},{},{:.3e},{},{},{},\"{}\"",
            r.rung,
            r.default,
            r.cases,
            r.median_seconds,
            r.total_seconds,
            r.point_error_pp,
            opt(r.point_error_se_pp),
            r.case_rms_error_pp,
            r.mean_error_pp,
            opt(r.mean_error_se_pp),
            opt(r.w_correlation),
            r.solver_worst_error,
            r.fallbacks,
            r.not_converged,
            r.pareto,
            r.change.replace('"', "'")
        );
    }
    s
}

/// `cases.csv`: every case at every rung.
fn cases_csv(rungs: &[Rung], samples: &[Sample], runs: &[Vec<Run>]) -> String {
    let mut s =
        String::from("rung,speed_rpm,gauge_thou,tuft,layer,w_percent,seconds,worst_error,fallbacks,not_converged\n");
    for (rung, rs) in rungs.iter().zip(runs) {
        for (c, r) in samples.iter().zip(rs) {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{:.4},{:.3e},{},{}",
                rung.name,
                c.at.speed_rpm,
                c.at.gauge_thou,
                c.tuft,
                c.layer,
                r.w,
                r.seconds,
                r.worst_error,
                r.fallbacks,
                r.not_converged
            );
        }
    }
    s
}

/// The table printed on stdout and put in the report.
pub fn table(rows: &[Row]) -> String {
    let mut s = String::from(
        "| rung | default | median s | total s | point error pp (± SE) | case RMS pp | mean error pp (± SE) | r with ref. | worst solver error | fall-backs | not conv. | front |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let pm = |x: Option<f64>| x.map_or_else(String::new, |x| format!(" ± {x:.2}"));
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} | {:.1} | {:.2}{} | {:.2} | {:+.2}{} | {} | {:.1e} | {} | {} | {} |",
            r.rung,
            if r.default { "yes" } else { "" },
            r.median_seconds,
            r.total_seconds,
            r.point_error_pp,
            pm(r.point_error_se_pp),
            r.case_rms_error_pp,
            r.mean_error_pp,
            pm(r.mean_error_se_pp),
            r.w_correlation.map_or_else(String::new, |x| format!("{x:.2}")),
            r.solver_worst_error,
            r.fallbacks,
            r.not_converged,
            if r.pareto { "*" } else { "" }
        );
    }
    s
}

/// The verdict on the default: its point error, whether that is within 1 pp, and the cheapest
/// rung other than the reference within 1 pp (or that there is none).
pub fn verdict(rows: &[Row]) -> String {
    let mut s = String::new();
    if let Some(d) = rows.iter().find(|r| r.default) {
        let se =
            d.point_error_se_pp.map_or_else(|| "no SE: one case per point".to_owned(), |x| format!("SE {x:.2} pp"));
        let _ = writeln!(
            s,
            "The default's largest error of a point's mean W is **{:.2} pp** ({se}); {} the {WITHIN_PP} pp \
             target.",
            d.point_error_pp,
            if d.point_error_pp < WITHIN_PP { "within" } else { "**not within**" }
        );
        if let Some(se) = d.point_error_se_pp {
            if se >= WITHIN_PP / 2.0 {
                let _ = writeln!(
                    s,
                    "\nWith an SE of {se:.2} pp this sample cannot resolve 1 pp: W of one case is chaotic, and a \
                     stable answer needs about (2 × case RMS / 1 pp)² cases per point."
                );
            }
        }
    }
    // The reference (the first row) is within 0 of itself: the question is which other rung is.
    let cheapest = rows
        .iter()
        .skip(1)
        .filter(|r| r.point_error_pp < WITHIN_PP)
        .min_by(|a, b| a.total_seconds.total_cmp(&b.total_seconds));
    match cheapest {
        Some(c) => {
            let _ = writeln!(
                s,
                "\nThe cheapest rung within {WITHIN_PP} pp on this sample: `{}` ({:.1} s).",
                c.rung, c.total_seconds
            );
        }
        None => {
            let _ = writeln!(s, "\nNo rung but the reference is within {WITHIN_PP} pp at every point on this sample.");
        }
    }
    s
}

/// The chaos floor: how far the control (the default at a 10 % tighter tolerance, which a
/// converged answer cannot feel) moves each case's W from the default's. Any rung whose case
/// RMS against the reference is near this says nothing about its fidelity case by case: only
/// the means over many cases carry information.
pub fn chaos_floor(rungs: &[Rung], runs: &[Vec<Run>]) -> Option<String> {
    let at = |name: &str| rungs.iter().position(|r| r.name == name).map(|i| &runs[i]);
    let (d, c) = (at(rungs::DEFAULT)?, at(rungs::CONTROL)?);
    if d.is_empty() {
        return None;
    }
    let p = Paired::of(c, d);
    let same = p.diffs.iter().filter(|x| **x == 0.0).count();
    let r = p.r.map_or_else(|| "undefined".to_owned(), |r| format!("{r:.2}"));
    Some(format!(
        "\nChaos floor: the control moves a case's W from the default's by **{:.2} pp RMS** (same W in \
         {same} of {} cases, r = {r}, mean {:+.2} ± {} pp). A case RMS near this is the trajectory's chaos, \
         not the rung's fidelity.\n",
        p.rms,
        p.diffs.len(),
        p.mean.mean.unwrap_or(0.0),
        p.mean.se.map_or_else(|| "—".to_owned(), |x| format!("{x:.2}"))
    ))
}

/// `work_precision.svg`: total time against the point error, log–log, the front joined.
pub fn plot(rows: &[Row]) -> anyhow::Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("plot: {e}"))?;
        let err = |r: &Row| r.point_error_pp.max(ERROR_FLOOR_PP);
        let (t_lo, t_hi) =
            rows.iter().fold((f64::INFINITY, 0.0_f64), |a, r| (a.0.min(r.total_seconds), a.1.max(r.total_seconds)));
        let e_hi = rows.iter().map(err).fold(ERROR_FLOOR_PP, f64::max);
        let t_lo = (0.5 * t_lo).max(1e-3);
        let mut chart = ChartBuilder::on(&root)
            .caption("Work against precision (errors below 0.01 pp drawn at 0.01)", ("sans-serif", 18))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(
                (t_lo..2.0 * t_hi.max(t_lo)).log_scale(),
                (0.5 * ERROR_FLOOR_PP..2.0 * e_hi).log_scale(),
            )
            .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
        chart
            .configure_mesh()
            .x_desc("total time over the sample, s")
            .y_desc("largest error of a point's mean W, pp")
            .draw()
            .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
        let mut front: Vec<(f64, f64)> = rows.iter().filter(|r| r.pareto).map(|r| (r.total_seconds, err(r))).collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart.draw_series(LineSeries::new(front, RED.stroke_width(2))).map_err(|e| anyhow::anyhow!("plot: {e}"))?;
        for r in rows {
            let p = (r.total_seconds, err(r));
            let style = if r.pareto { RED.filled() } else { BLUE.stroke_width(2) };
            let colour = if r.default { BLACK.mix(1.0) } else { BLACK.mix(0.7) };
            chart
                .draw_series(std::iter::once(Circle::new(p, if r.default { 7 } else { 5 }, style)))
                .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!(" {}", r.rung),
                    p,
                    ("sans-serif", 13).into_font().color(&colour),
                )))
                .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
        }
        root.present().map_err(|e| anyhow::anyhow!("plot: {e}"))?;
    }
    Ok(svg)
}

/// Writes the folder's files.
pub fn write_all(
    dir: &Path,
    rows: &[Row],
    samples: &[Sample],
    runs: &[Vec<Run>],
    rungs: &[Rung],
    seconds: f64,
) -> anyhow::Result<()> {
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
    };
    write("work_precision.csv", &csv(rows))?;
    write("cases.csv", &cases_csv(rungs, samples, runs))?;
    write("work_precision.svg", &plot(rows)?)?;
    let mut md = String::from("# Work against precision\n\n");
    let _ = writeln!(
        md,
        "{} carded cases (seeded, spread over the paper's points) at {} rungs, {seconds:.0} s wall. Errors are \
         of W against the reference on the same cases; a point's error is the mean of its per-case \
         differences, ± its standard error. `*` marks the Pareto front of (total time, point error).\n",
        samples.len(),
        rows.len()
    );
    md.push_str(&table(rows));
    md.push('\n');
    md.push_str(&verdict(rows));
    md.push_str(&chaos_floor(rungs, runs).unwrap_or_default());
    md.push_str("\n## Rungs\n\n");
    for r in rungs {
        let _ = writeln!(md, "- `{}`: {}", r.name, r.change);
    }
    md.push_str("\n## The sample\n\n| speed rpm | gauge thou | tuft | layer |\n|---|---|---|---|\n");
    for s in samples {
        let _ = writeln!(md, "| {} | {} | {} | {} |", s.at.speed_rpm, s.at.gauge_thou, s.tuft, s.layer);
    }
    md.push_str("\n![work against precision](work_precision.svg)\n");
    write("report.md", &md)
}
