//! A calibration's results: every evaluation (`calibration.csv`), the fitted inputs with their
//! intervals (`fit.csv`), the points before and after (`points.csv`), `report.md`, and the
//! simulated curves against the measured points (`curves.svg`).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;
use plotters::prelude::*;
use shared::stats::{deviations, pearson, Summary};

use super::bootstrap::{Bootstrap, REPLICATES};
use super::fit::{Interval, NoInterval};
use super::nelder_mead::Stop;
use super::{Calibration, Evaluated};
use crate::study::inputs::shown;
use crate::study::plan::hours;

/// What the search and the interval gave.
pub struct Fit<'a> {
    /// Every evaluation, in the order run.
    pub log: &'a [Evaluated],
    /// The base's evaluation.
    pub base: &'a Evaluated,
    /// The search's best: the fit.
    pub best: &'a Evaluated,
    /// An evaluation of lower loss than the fit (one of the interval's), if any.
    pub better: Option<&'a Evaluated>,
    /// Why the search stopped.
    pub stop: Stop,
    /// The linearised intervals, or why there are none.
    pub intervals: Result<Vec<Interval>, NoInterval>,
    /// The bootstrap's.
    pub boot: Bootstrap,
    /// This command's wall time, s.
    pub elapsed: f64,
}

fn write_file(path: &Path, text: &str) -> anyhow::Result<()> {
    shared::files::write_atomic(path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))
}

/// Per-row simulated values of an evaluation.
fn sim_rows(c: &Calibration, e: &Evaluated) -> Vec<f64> {
    c.point_of.iter().map(|&p| e.means.mean[p]).collect()
}

/// Pearson r, MAE, relative MAE and RMSE of an evaluation against the rows, as a table row.
fn metrics(c: &Calibration, e: &Evaluated) -> String {
    let sim = sim_rows(c, e);
    let meas: Vec<f64> = c.rows.iter().map(|r| r.w_percent).collect();
    let r = pearson(&sim, &meas).map_or("–".into(), |p| format!("{:.3}", p.r));
    match deviations(&sim, &meas) {
        Some(d) => format!(
            "{r} | {:.2} | {} | {:.2} | {:.3}",
            d.mae,
            d.relative_mae.map_or("–".into(), |m| format!("{:.1} %", 100.0 * m)),
            d.rmse,
            e.loss
        ),
        None => format!("{r} | – | – | – | {:.3}", e.loss),
    }
}

/// Writes the results into the calibration's folder.
pub fn write(c: &Calibration, f: &Fit) -> anyhow::Result<()> {
    let names: Vec<&str> = c.inputs.iter().map(|r| r.input.name).collect();
    let mut csv = format!("order,name,role,{},loss\n", names.join(","));
    for (i, e) in f.log.iter().enumerate() {
        let v: Vec<String> = e.values.iter().map(f64::to_string).collect();
        let _ = writeln!(csv, "{i},{},{},{},{}", e.name, e.role, v.join(","), e.loss);
    }
    write_file(&c.out.join("calibration.csv"), &csv)?;

    let mut fit =
        String::from("input,key,low,base,high,fitted,se,ci95_low,ci95_high,boot95_low,boot95_high,at_range_end\n");
    for (i, r) in c.inputs.iter().enumerate() {
        let iv = f.intervals.as_ref().ok().map(|v| v[i]);
        let cell = |g: fn(&Interval) -> f64| iv.as_ref().map_or(String::new(), |v| g(v).to_string());
        let (blo, bhi) = f.boot.intervals[i];
        let _ = writeln!(
            fit,
            "{},{},{},{},{},{},{},{},{},{blo},{bhi},{}",
            r.input.name,
            r.input.key,
            r.low,
            r.base,
            r.high,
            f.best.values[i],
            cell(|v| v.se),
            cell(|v| v.low),
            cell(|v| v.high),
            at_end(c, f, i)
        );
    }
    write_file(&c.out.join("fit.csv"), &fit)?;

    // se_fitted is the SE the interval took; se_cases and se_tufts (with two tufts or more) are
    // its two candidates.
    let mut pts = String::from("speed_rpm,gauge_thou,measured_mean,w_base,w_fitted,se_fitted,se_cases,se_tufts\n");
    for (p, at) in c.points.iter().enumerate() {
        let m: Vec<f64> = c.rows.iter().zip(&c.point_of).filter(|(_, &q)| q == p).map(|(r, _)| r.w_percent).collect();
        let mean = m.iter().sum::<f64>() / m.len().max(1) as f64;
        let (w, tufts) = super::point_w(&f.best.outcomes, p);
        let se_cases = Summary::of(&w).se.map_or(String::new(), |v| format!("{v:.4}"));
        let se_tufts = shared::stats::cluster_se(&w, &tufts).map_or(String::new(), |(_, v)| format!("{v:.4}"));
        let _ = writeln!(
            pts,
            "{},{},{mean:.4},{:.4},{:.4},{:.4},{se_cases},{se_tufts}",
            at.speed_rpm, at.gauge_thou, f.base.means.mean[p], f.best.means.mean[p], f.best.means.se[p]
        );
    }
    write_file(&c.out.join("points.csv"), &pts)?;
    write_file(&c.out.join("report.md"), &report(c, f))?;
    curves(&c.out.join("curves.svg"), c, f)?;
    tracing::info!(report = %c.out.join("report.md").display(), "calibration results written");
    Ok(())
}

/// Whether input i's fit is at an end of its range (the search would have gone further).
fn at_end(c: &Calibration, f: &Fit, i: usize) -> bool {
    let r = &c.inputs[i];
    f.best.values[i] <= r.low || f.best.values[i] >= r.high
}

fn report(c: &Calibration, f: &Fit) -> String {
    let mut md = String::from("# Calibration of the model to measured W\n\n");
    let weighted = c.rows.iter().all(|r| r.sd.is_some());
    let pts: Vec<String> = c.points.iter().map(|p| format!("{}/{}", p.speed_rpm, p.gauge_thou)).collect();
    let _ = writeln!(
        md,
        "- Base: {}. {} measured rows at {} points ({}).",
        c.title,
        c.rows.len(),
        c.points.len(),
        pts.join(", ")
    );
    let _ = writeln!(
        md,
        "- Loss: {}. Nelder–Mead on each input's range scaled to [0, 1], from the base, simplex side {}; {} \
         evaluations of {} cases a point (tufts 0..{} × {} layers, the same at every evaluation), {} of them run \
         first for the interval's central differences; the search stopped {}.",
        if weighted {
            "the RMS of (W_sim − W) / sd over the rows"
        } else {
            "the RMSE of W_sim − W over the rows, pp"
        },
        super::STEP,
        f.log.len(),
        c.tufts * c.layers,
        c.tufts,
        c.layers,
        f.log.iter().filter(|e| e.role == "interval").count(),
        match f.stop {
            Stop::Converged => "with its simplex below 1/100 of every range",
            Stop::Budget => "at the budget",
        }
    );
    let _ = writeln!(
        md,
        "- This command ran {} (evaluations found done from an earlier run cost nothing).\n",
        hours(f.elapsed)
    );
    let _ = writeln!(
        md,
        "## Fitted inputs\n\n| input | key | range | base | fitted | SE | 95 % interval, linearised | 95 % interval, \
         bootstrap |\n|---|---|---|---|---|---|---|---|"
    );
    for (i, r) in c.inputs.iter().enumerate() {
        let (se, ci) = match &f.intervals {
            Ok(v) => (format!("{:.4}", v[i].se), format!("[{:.4}, {:.4}]", v[i].low, v[i].high)),
            Err(NoInterval::TooFewRows) => ("–".into(), "none: no more rows than inputs, and no sd".into()),
            Err(NoInterval::NotIdentified) => ("–".into(), "none: W does not pin the inputs down near the fit".into()),
        };
        let (blo, bhi) = f.boot.intervals[i];
        let end = if at_end(c, f, i) { " (at the end of its range: widen --range)" } else { "" };
        let _ = writeln!(
            md,
            "| {} | `{}` | {} .. {} | {} | {}{end} | {se} | {ci} | [{blo:.4}, {bhi:.4}] |",
            r.input.name,
            r.input.key,
            shown(r.low),
            shown(r.high),
            shown(r.base),
            shown(f.best.values[i])
        );
    }
    if let Some(b) = f.better {
        let v: Vec<String> = c.inputs.iter().zip(&b.values).map(|(r, v)| format!("{} = {v}", r.input.name)).collect();
        let _ = writeln!(
            md,
            "\n**The search had not converged**: the interval's evaluation at {} has a loss of {:.3}, below the fit's \
             {:.3}. A larger `--budget` continues the search.",
            v.join(", "),
            b.loss,
            f.best.loss
        );
    }
    let _ = writeln!(
        md,
        "\nThe linearised interval is least squares' at the fit (central differences of ±{} of each range), with \
         the simulated means' SE{}{}; it assumes W linear in the inputs near the fit. The bootstrap's \
         resamples {}, the same draw at every evaluation{}, {REPLICATES} times, and takes the \
         evaluation of least loss each time: it assumes no linearity but chooses only among the {} points the search \
         evaluated (the fit in {:.0} % of the replicates).\n",
        super::H,
        if c.tufts > 1 { " (the larger of the cases' and the tufts' as clusters)" } else { " over its cases" },
        if weighted { " added to each row's sd" } else { " in the residual variance" },
        if c.tufts > 1 { "the tufts and then the layers of each tuft drawn" } else { "the layers of the one tuft" },
        if weighted { ", and draws each measured row again from its sd" } else { "" },
        f.log.len(),
        100.0 * f.boot.best_share
    );
    if c.tufts == 1 {
        let _ = writeln!(
            md,
            "**One tuft a point**: neither interval sees the tufts' share of W (a point's cases share their tuft, \
             BENCHMARKS \"A point's SE\"), so both may be too narrow when the measurement is of other tufts. \
             `--cases 100` or more gives two tufts or more.\n"
        );
    }
    let _ = writeln!(md, "## Before and after\n\n| inputs | Pearson r | MAE, pp | relative MAE | RMSE, pp | loss |\n|---|---|---|---|---|---|");
    let _ = writeln!(md, "| base | {} |", metrics(c, f.base));
    let _ = writeln!(md, "| fitted | {} |", metrics(c, f.best));
    let _ = writeln!(md, "\n`curves.svg` draws the points; `calibration.csv` lists every evaluation.");
    md
}

fn curves(path: &Path, c: &Calibration, f: &Fit) -> anyhow::Result<()> {
    let fail = |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: cannot draw the curves: {e}", path.display());
    let n = c.points.len();
    let root = SVGBackend::new(path, (820, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let top = c
        .rows
        .iter()
        .map(|r| r.w_percent + r.sd.unwrap_or(0.0))
        .chain(f.best.means.mean.iter().copied())
        .chain(f.base.means.mean.iter().copied())
        .fold(10.0, f64::max)
        * 1.1;
    let labels: Vec<String> = c.points.iter().map(|p| format!("{}/{}", p.speed_rpm, p.gauge_thou)).collect();
    let mut chart = ChartBuilder::on(&root)
        .caption("W at the measured points: measured (black), base (grey), fitted (red, ± SE)", ("sans-serif", 17))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), 0.0..top.min(105.0))
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_labels(n.max(2))
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        })
        .x_desc("point, rpm / thou")
        .y_desc("W, %")
        .draw()
        .map_err(|e| fail(&e))?;
    let line = |e: &Evaluated| {
        (0..n).filter(|&p| e.means.mean[p].is_finite()).map(|p| (p as f64, e.means.mean[p])).collect::<Vec<_>>()
    };
    chart.draw_series(LineSeries::new(line(f.base), RGBColor(150, 150, 150).stroke_width(2))).map_err(|e| fail(&e))?;
    let red = RGBColor(210, 60, 50);
    chart.draw_series(LineSeries::new(line(f.best), red.stroke_width(2))).map_err(|e| fail(&e))?;
    chart
        .draw_series((0..n).filter(|&p| f.best.means.mean[p].is_finite()).map(|p| {
            let (m, s) = (f.best.means.mean[p], f.best.means.se[p]);
            ErrorBar::new_vertical(p as f64, m - s, m, m + s, red.filled(), 8)
        }))
        .map_err(|e| fail(&e))?;
    chart
        .draw_series(c.rows.iter().zip(&c.point_of).map(|(r, &p)| {
            let s = r.sd.unwrap_or(0.0);
            ErrorBar::new_vertical(p as f64, r.w_percent - s, r.w_percent, r.w_percent + s, BLACK.filled(), 10)
        }))
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}
