//! `tuftsweep case`: one case in-process, with its result as text or JSON and optionally a
//! snapshot of the tuft at each tooth step.

use std::io::Write;
use std::path::{Path, PathBuf};

use shared::config::CaseConfig;
use shared::sim::{run_case, CaseResult};
use shared::tuft::{self, Tuft};

use crate::cli::BadInput;

/// A validated `tuftsweep case` request.
#[derive(Debug)]
pub struct Plan {
    /// The configuration with the command line's point applied.
    pub config: CaseConfig,
    /// Tuft index τ.
    pub tuft: u32,
    /// Layer k (1-based).
    pub layer: u32,
    /// Print JSON.
    pub json: bool,
    /// Write an SVG strip here.
    pub snapshot: Option<PathBuf>,
}

fn bad(message: String) -> anyhow::Error {
    anyhow::Error::new(BadInput).context(message)
}

/// The configuration in `config`, or the default one; a file that cannot be used is bad input.
pub fn load_config(config: Option<&Path>) -> anyhow::Result<CaseConfig> {
    match config {
        Some(p) => CaseConfig::load(p).map_err(|e| bad(e.to_string())),
        None => Ok(CaseConfig::default()),
    }
}

/// The configuration from `--config` (or the default) with `--speed` and `--gauge` applied,
/// validated, and the tuft and layer checked against it.
pub fn plan(
    config: Option<&Path>,
    speed: Option<f64>,
    gauge: Option<f64>,
    tuft: u32,
    layer: u32,
    json: bool,
    snapshot: Option<PathBuf>,
) -> anyhow::Result<Plan> {
    let mut cfg = load_config(config)?;
    let source = config.map_or_else(|| "the default configuration".to_owned(), |p| p.display().to_string());
    if let Some(s) = speed {
        cfg.machine.taker_in_speed_rpm = s;
    }
    if let Some(g) = gauge {
        cfg.machine.gauge_thou = g;
    }
    cfg.validate().map_err(|e| bad(format!("{source} with the command line's --speed/--gauge: {e}")))?;
    if tuft >= cfg.tuft.tufts {
        return Err(bad(format!("--tuft: expected an index below tuft.tufts = {}, found {tuft}", cfg.tuft.tufts)));
    }
    if !(1..=cfg.machine.layers).contains(&layer) {
        return Err(bad(format!("--layer: expected 1..={} (machine.layers), found {layer}", cfg.machine.layers)));
    }
    Ok(Plan { config: cfg, tuft, layer, json, snapshot })
}

/// Generates tuft τ of a configuration.
pub fn make_tuft(cfg: &CaseConfig, index: u32) -> anyhow::Result<Tuft> {
    Ok(tuft::for_case(cfg, index)?)
}

/// Runs the plan.
pub fn run(plan: &Plan) -> anyhow::Result<()> {
    let tuft = make_tuft(&plan.config, plan.tuft)?;
    let result = run_case(&plan.config, &tuft, plan.layer, plan.snapshot.is_some());
    if let Some(path) = &plan.snapshot {
        crate::snapshot::write_case(path, &result, &plan.config, plan.tuft, plan.layer)?;
    }
    let mut out = std::io::stdout().lock();
    if plan.json {
        let mut value = serde_json::to_value(&result)?;
        if let Some(o) = value.as_object_mut() {
            o.remove("frames");
        }
        serde_json::to_writer(&mut out, &value)?;
        writeln!(out)?;
    } else {
        print_text(&mut out, &result)?;
    }
    if result.invariants.non_finite {
        anyhow::bail!("the case produced non-finite values (see the invariants above)");
    }
    Ok(())
}

fn print_text(out: &mut impl Write, r: &CaseResult) -> anyhow::Result<()> {
    writeln!(out, "w_percent        {:.2}", r.w_percent)?;
    writeln!(out, "carded           {}", r.carded)?;
    writeln!(out, "reason           {}", serde_json::to_string(&r.reason)?.trim_matches('"'))?;
    writeln!(out, "tuft length      {:.3} mm", r.tuft_length_mm)?;
    if let Some(lx) = r.gripping_distance_mm {
        writeln!(out, "L_x              {lx:.3} mm")?;
    }
    writeln!(out, "tooth columns    {}", r.tooth_columns)?;
    writeln!(out, "substeps         {}", r.substeps)?;
    writeln!(out, "fibres carded    {}", r.fibres_carded)?;
    writeln!(out, "fibres withdrawn {}", r.fibres_withdrawn)?;
    let s = &r.solver;
    writeln!(
        out,
        "solver           {} solves, {} skipped islands, {} Newton it, {} PGS sweeps, {} fall-backs, {} not converged, worst error {:.2e}, largest LCP {}",
        s.solves, s.skipped_islands, s.newton_iterations, s.pgs_sweeps, s.fallbacks, s.not_converged, s.worst_error, s.largest_lcp
    )?;
    let i = &r.invariants;
    writeln!(
        out,
        "invariants       joint sep {:.2e} l, penetration {:.3} d_f, cone excess {:.2e}, grip err {:.2e} mm, card err {:.2e} mm, drift {:.2e} l",
        i.joint_separation, i.penetration, i.cone_excess, i.grip_position_error, i.card_position_error, i.joint_drift
    )?;
    let t = &r.stages;
    writeln!(
        out,
        "stages (s)       classify {:.3} dynamics {:.3} detect {:.3} assemble {:.3} solve {:.3} integrate {:.3} evaluate {:.3}",
        t.classify, t.dynamics, t.detect, t.assemble, t.solve, t.integrate, t.evaluate
    )?;
    writeln!(out, "seconds          {:.3}", r.seconds)?;
    Ok(())
}
