//! `tuftsweep trends`: docs/model.md §9's two trends over the layers of a few tufts, in-process.
//!
//! Mean W at 900 rpm must be below mean W at 500 rpm (8 thou), and mean W at 16 thou above mean
//! W at 8 thou (700 rpm). Exit status 1 when a trend does not hold: that is a finding about the
//! model to investigate and report, not to tune away. Exit status 1 too when a case breaks one of
//! the scene's invariants ([`shared::sim::stats::Invariants::violations`]) or has an unconverged solve.

use std::io::Write;
use std::path::Path;

use shared::config::overrides::Override;
use shared::config::{CaseConfig, Point};
use shared::sim::{run_case, CaseResult};
use shared::tuft::Tuft;

use crate::input::{bad, BadInput};
use crate::input::{config_name, load_config_with, make_tuft};

/// The four points the trends compare.
pub const POINTS: [Point; 4] =
    [Point::new(500.0, 8.0), Point::new(900.0, 8.0), Point::new(700.0, 8.0), Point::new(700.0, 16.0)];

/// One point's outcome.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PointMean {
    /// The point.
    #[serde(flatten)]
    pub at: Point,
    /// Cases.
    pub cases: usize,
    /// Cases that needed dynamics.
    pub carded_cases: usize,
    /// Mean W, %.
    pub mean_w: f64,
    /// Standard error of the mean, %.
    pub se_w: f64,
    /// Mean seconds per carded case.
    pub seconds_per_carded_case: f64,
    /// Worst invariants over the point.
    pub max_penetration: f64,
    /// Largest joint separation, fraction of l.
    pub max_joint_separation: f64,
    /// Solves that did not converge.
    pub not_converged: u64,
}

/// One case of the check: point index, tuft index, layer, result.
pub type Case = (usize, usize, u32, CaseResult);

/// The layers of the check: every `step`-th of 1..=`layers` (step, 2·step, …), all of them at step 1.
pub fn layer_list(layers: u32, step: u32) -> Vec<u32> {
    (1..=layers).filter(|k| k % step.max(1) == 0).collect()
}

/// A list of layers for a message: every one when there are at most three, else the first two,
/// an ellipsis and the last.
fn describe_layers(layers: &[u32]) -> String {
    match layers {
        [a, b, .., z] if layers.len() > 3 => format!("{a}, {b}, …, {z}"),
        _ => layers.iter().map(u32::to_string).collect::<Vec<_>>().join(", "),
    }
}

/// Runs every (point, tuft, layer) case on `threads` threads; results in point, tuft, layer order.
/// A point whose configuration is out of range is bad input.
pub fn run_cases(base: &CaseConfig, tufts: &[Tuft], layers: &[u32], threads: usize) -> anyhow::Result<Vec<Case>> {
    let configs: Vec<CaseConfig> = POINTS
        .iter()
        .map(|&at| base.at(at).map_err(|e| bad(format!("at {} rpm, {} thou: {e}", at.speed_rpm, at.gauge_thou))))
        .collect::<anyhow::Result<_>>()?;
    let jobs: Vec<(usize, usize, u32)> = (0..POINTS.len())
        .flat_map(|p| (0..tufts.len()).flat_map(move |t| layers.iter().map(move |&k| (p, t, k))))
        .collect();
    Ok(crate::parallel::map(jobs.len(), threads, |i| {
        let (p, t, k) = jobs[i];
        (p, t, k, run_case(&configs[p], &tufts[t], k, false))
    }))
}

fn summarise(results: &[Case]) -> Vec<PointMean> {
    (0..POINTS.len())
        .map(|p| {
            let rs: Vec<&CaseResult> = results.iter().filter(|c| c.0 == p).map(|c| &c.3).collect();
            let n = rs.len().max(1) as f64;
            let mean = rs.iter().map(|r| r.w_percent).sum::<f64>() / n;
            let var = rs.iter().map(|r| (r.w_percent - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
            let carded: Vec<&&CaseResult> = rs.iter().filter(|r| r.carded).collect();
            PointMean {
                at: POINTS[p],
                cases: rs.len(),
                carded_cases: carded.len(),
                mean_w: mean,
                se_w: (var / n).sqrt(),
                seconds_per_carded_case: carded.iter().map(|r| r.seconds).sum::<f64>() / carded.len().max(1) as f64,
                max_penetration: rs.iter().map(|r| r.invariants.penetration).fold(0.0, f64::max),
                max_joint_separation: rs.iter().map(|r| r.invariants.joint_separation).fold(0.0, f64::max),
                not_converged: rs.iter().map(|r| r.solver.not_converged).sum(),
            }
        })
        .collect()
}

/// Writes one JSON line per case (its point, tuft and layer, then the case's result).
fn write_cases(path: &Path, results: &[Case]) -> anyhow::Result<()> {
    use anyhow::Context;
    let mut text = String::new();
    for (p, t, k, r) in results {
        let mut v = serde_json::to_value(r)?;
        if let Some(o) = v.as_object_mut() {
            o.remove("frames");
            o.insert("speed_rpm".into(), POINTS[*p].speed_rpm.into());
            o.insert("gauge_thou".into(), POINTS[*p].gauge_thou.into());
            o.insert("tuft".into(), (*t).into());
            o.insert("layer".into(), (*k).into());
        }
        text.push_str(&v.to_string());
        text.push('\n');
    }
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// What `tuftsweep trends` is asked for.
pub struct Plan<'a> {
    /// A configuration file; the defaults otherwise.
    pub config: Option<&'a Path>,
    /// `--set` overrides of it.
    pub sets: &'a [Override],
    /// Tufts 0..tufts.
    pub tufts: u32,
    /// Layers 1..=layers …
    pub layers: u32,
    /// … every `layer_step`-th of them.
    pub layer_step: u32,
    /// Threads.
    pub threads: usize,
    /// One JSON object on stdout instead of the table.
    pub json: bool,
    /// Where to write every case's result, if anywhere.
    pub cases: Option<&'a Path>,
}

/// `tuftsweep trends`.
pub fn run(plan: &Plan) -> anyhow::Result<()> {
    let Plan { config, sets, tufts, layers, layer_step, threads, json, cases } = *plan;
    let cfg = load_config_with(config, sets)?;
    if tufts == 0 || tufts > cfg.tuft.tufts || layers == 0 || layers > cfg.machine.layers {
        return Err(anyhow::Error::new(BadInput).context(format!(
            "--tufts must be 1..={} and --layers 1..={}, found {tufts} and {layers}",
            cfg.tuft.tufts, cfg.machine.layers
        )));
    }
    if layer_step == 0 || layer_step > layers {
        return Err(anyhow::Error::new(BadInput)
            .context(format!("--layer-step must be 1..={layers} (the --layers value), found {layer_step}")));
    }
    if let Some(path) = cases {
        crate::input::output_file(path, "--cases")?;
    }
    let start = std::time::Instant::now();
    let source = config_name(config);
    let made: Vec<Tuft> = (0..tufts).map(|i| make_tuft(&cfg, i, &source)).collect::<anyhow::Result<_>>()?;
    let list = layer_list(layers, layer_step);
    let results = run_cases(&cfg, &made, &list, threads)?;
    if let Some(path) = cases {
        write_cases(path, &results)?;
    }
    let means = summarise(&results);
    let (speed_ok, gauge_ok) = (means[1].mean_w < means[0].mean_w, means[3].mean_w > means[2].mean_w);
    let mut out = std::io::stdout().lock();
    if json {
        let v = serde_json::json!({ "points": means, "speed_trend": speed_ok, "gauge_trend": gauge_ok,
            "tufts": tufts, "layers": layers, "layer_step": layer_step, "seconds": start.elapsed().as_secs_f64() });
        writeln!(out, "{v}")?;
    } else {
        writeln!(out, "speed_rpm gauge_thou cases carded  mean_w   se_w  s/carded  max_pen  not_conv")?;
        for m in &means {
            writeln!(
                out,
                "{:>9} {:>10} {:>5} {:>6} {:>7.2} {:>6.2} {:>9.3} {:>8.3} {:>9}",
                m.at.speed_rpm,
                m.at.gauge_thou,
                m.cases,
                m.carded_cases,
                m.mean_w,
                m.se_w,
                m.seconds_per_carded_case,
                m.max_penetration,
                m.not_converged
            )?;
        }
        writeln!(out, "speed trend (W at 900 < W at 500 rpm): {}", if speed_ok { "holds" } else { "DOES NOT HOLD" })?;
        writeln!(out, "gauge trend (W at 16 > W at 8 thou):   {}", if gauge_ok { "holds" } else { "DOES NOT HOLD" })?;
        writeln!(out, "{} cases in {:.1} s", results.len(), start.elapsed().as_secs_f64())?;
    }
    if !(speed_ok && gauge_ok) {
        anyhow::bail!(
            "a trend of docs/model.md §9 does not hold over {tufts} tufts × layers {} (see the table)",
            describe_layers(&list)
        );
    }
    let broken: Vec<String> = results
        .iter()
        .filter_map(|(p, t, k, r)| {
            let i = &r.invariants;
            let mut v: Vec<String> =
                Some(i.describe(i.broken(cfg.machine.tip_radius_mm))).filter(|d| !d.is_empty()).into_iter().collect();
            if r.solver.not_converged > 0 {
                v.push(format!("{} solves not converged", r.solver.not_converged));
            }
            let Point { speed_rpm: rpm, gauge_thou: thou } = POINTS[*p];
            (!v.is_empty()).then(|| format!("{rpm} rpm, {thou} thou, tuft {t}, layer {k}: {}", v.join(", ")))
        })
        .collect();
    if !broken.is_empty() {
        anyhow::bail!(
            "{} of {} cases break an invariant (replay one with `tuftsweep case`):\n  {}",
            broken.len(),
            results.len(),
            broken.join("\n  ")
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The failure message names the layers the check ran, however the step falls.
    #[test]
    fn the_layers_are_described_as_run() {
        assert_eq!(describe_layers(&layer_list(50, 2)), "2, 4, …, 50");
        assert_eq!(describe_layers(&layer_list(50, 1)), "1, 2, …, 50");
        assert_eq!(describe_layers(&layer_list(50, 30)), "30");
        assert_eq!(describe_layers(&layer_list(50, 20)), "20, 40");
        assert_eq!(describe_layers(&layer_list(10, 3)), "3, 6, 9");
        assert_eq!(describe_layers(&layer_list(50, 12)), "12, 24, …, 48");
    }
}
