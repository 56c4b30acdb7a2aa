//! `tuftsweep case`: one case in-process, with its result as text or JSON and optionally a
//! snapshot of the tuft at each tooth step.

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use shared::budget::Budget;
use shared::config::overrides::Override;
use shared::config::{CaseConfig, Point};
use shared::sim::dump::LcpDump;
use shared::sim::{run_case_dumping, run_case_within, CaseResult};

use crate::input::{bad, config_name, load_config_with, make_tuft_within, output_file};

/// `tuftsweep case`'s raw arguments.
#[derive(Debug)]
pub struct CaseArgs {
    /// The configuration file, or the defaults.
    pub config: Option<PathBuf>,
    /// `--set` overrides of it.
    pub sets: Vec<Override>,
    /// `--speed`, rpm.
    pub speed: Option<f64>,
    /// `--gauge`, thou.
    pub gauge: Option<f64>,
    /// `--tuft`.
    pub tuft: u32,
    /// `--layer`.
    pub layer: u32,
    /// `--json`.
    pub json: bool,
    /// `--snapshot`.
    pub snapshot: Option<PathBuf>,
    /// `--time-limit`, seconds.
    pub time_limit: Option<f64>,
    /// `--dump-lcp` and its options.
    pub dump: Option<DumpArgs>,
}

/// `--dump-lcp DIR`, `--dump-min-n`, `--dump-limit`.
#[derive(Debug)]
pub struct DumpArgs {
    /// The folder.
    pub dir: PathBuf,
    /// Every LCP of at least this many unknowns too.
    pub min_n: Option<usize>,
    /// LCPs at most.
    pub limit: usize,
}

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
    /// The case's time limit, tuft generation included.
    pub time_limit: Option<Duration>,
    /// Where the configuration came from, for messages.
    pub source: String,
    /// Where the case's LCPs go.
    pub dump: Option<LcpDump>,
}

/// The configuration from `--config` (or the default) with `--speed` and `--gauge` applied,
/// validated, and the tuft and layer checked against it.
pub fn plan(a: CaseArgs) -> anyhow::Result<Plan> {
    let CaseArgs { config, sets, speed, gauge, tuft, layer, json, snapshot, time_limit, dump } = a;
    let base = load_config_with(config.as_deref(), &sets)?;
    let source = config_name(config.as_deref());
    let here = base.point();
    let at = Point::new(speed.unwrap_or(here.speed_rpm), gauge.unwrap_or(here.gauge_thou));
    let cfg = base.at(at).map_err(|e| bad(format!("{source} with the command line's --speed/--gauge: {e}")))?;
    if tuft >= cfg.tuft.tufts {
        return Err(bad(format!("--tuft: expected an index below tuft.tufts = {}, found {tuft}", cfg.tuft.tufts)));
    }
    if !(1..=cfg.machine.layers).contains(&layer) {
        return Err(bad(format!("--layer: expected 1..={} (machine.layers), found {layer}", cfg.machine.layers)));
    }
    if let Some(path) = &snapshot {
        output_file(path, "--snapshot")?;
    }
    let time_limit = time_limit.map(Duration::from_secs_f64);
    let case = format!("{}/{}/{tuft}/{layer}", at.speed_rpm, at.gauge_thou);
    let dump = dump.map(|d| dump_plan(&d, &case)).transpose()?;
    Ok(Plan { config: cfg, tuft, layer, json, snapshot, time_limit, source, dump })
}

/// The dump of `--dump-lcp`: its folder made, and refused if it already holds this case's LCPs
/// (nothing written before is overwritten).
fn dump_plan(d: &DumpArgs, case: &str) -> anyhow::Result<LcpDump> {
    let fail = |why: String| bad(format!("--dump-lcp {}: {why}", d.dir.display()));
    if d.dir.is_file() {
        return Err(fail("expected a folder, found a file".to_owned()));
    }
    if LcpDump::holds(&d.dir, case) {
        return Err(fail(format!("already holds LCPs of case {case}: choose another folder or remove them")));
    }
    if d.limit == 0 {
        return Err(bad("--dump-limit: expected at least 1, found 0".to_owned()));
    }
    LcpDump::new(&d.dir, case, d.min_n, d.limit).map_err(|e| fail(format!("cannot make the folder: {e}")))
}

/// Runs the plan.
pub fn run(plan: &Plan) -> anyhow::Result<()> {
    let budget = Budget::starting_now(plan.time_limit);
    let tuft = make_tuft_within(&plan.config, plan.tuft, &plan.source, budget)?;
    let frames = plan.snapshot.is_some();
    let result = match &plan.dump {
        Some(d) => run_case_dumping(&plan.config, &tuft, plan.layer, frames, budget, d.clone())?,
        None => run_case_within(&plan.config, &tuft, plan.layer, frames, budget)?,
    };
    if let Some(path) = &plan.snapshot {
        crate::snapshot::write_case(path, &result, &plan.config, plan.tuft, plan.layer)?;
    }
    let broken = result.invariants.broken(plan.config.machine.tip_radius_mm);
    let mut out = std::io::stdout().lock();
    if plan.json {
        let mut value = serde_json::to_value(&result)?;
        if let Some(o) = value.as_object_mut() {
            o.remove("frames");
            // The invariants it broke, judged as a sweep judges them (with the point's tip radius).
            o.insert("broken".to_owned(), serde_json::to_value(broken.names())?);
        }
        serde_json::to_writer(&mut out, &value)?;
        writeln!(out)?;
    } else {
        print_text(&mut out, &result)?;
        let what = result.invariants.describe(broken);
        writeln!(out, "broken           {}", if what.is_empty() { "none" } else { &what })?;
    }
    if let Some(d) = &plan.dump {
        let s = d.state();
        eprintln!("wrote {} LCPs to {} (index.jsonl), {} more not written", s.written, d.dir().display(), s.skipped);
        if let Some(e) = s.error {
            anyhow::bail!("writing the LCPs failed: {e}");
        }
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
