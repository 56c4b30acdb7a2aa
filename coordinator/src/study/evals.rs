//! A study's evaluations as sweeps: each is the base sweep's configuration with its inputs set, at
//! the study's points, written as `DIR/evals/NAME.toml` and run by the coordinator into its own
//! run folder `DIR/evals/NAME/` as `tuftsweep run` would (journalled, so a stopped study resumes
//! where it stood, and `tuftsweep status DIR/evals/NAME` reads it). A complete folder is not run
//! again.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context;
use shared::config::overrides::{apply, Override};
use shared::config::Point;
use shared::sweep::{RunDir, SeriesSpec, SweepSpec};

use super::design::Evaluation;
use super::inputs::Ranged;
use super::outcomes::Seed;
use crate::input::bad;
use crate::run_cmd::{self, RunArgs};

/// The folder of the evaluations, in a study's folder.
pub const EVALS_DIR: &str = "evals";

/// A case of a study, the same at every evaluation: (point index in the study, tuft, layer).
pub type CaseId = (usize, u32, u32);

/// What one case of one evaluation gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// W, % (NaN when failed).
    pub w: f64,
    /// Whether the teeth carded it.
    pub carded: bool,
    /// Done (not failed).
    pub done: bool,
    /// Its wall time, s (one core).
    pub seconds: f64,
}

/// The sweep of evaluation `e`: the base configuration with `e`'s inputs set, each study point a
/// series of one point (named `SPEEDrpm-GAUGEthou`).
pub fn sweep_of(base: &SweepSpec, inputs: &[Ranged], e: &Evaluation, points: &[Point]) -> anyhow::Result<SweepSpec> {
    let sets: Vec<Override> = e.values.iter().flat_map(|&(i, v)| inputs[i].input.overrides(v, &base.config)).collect();
    let text = toml::to_string(&base.config)?;
    let config = apply(&text, Path::new("the study's base configuration"), &sets)
        .map_err(|err| bad(format!("evaluation {}: {err}", e.name)))?;
    let series = points
        .iter()
        .map(|p| SeriesSpec {
            name: format!("{}rpm-{}thou", p.speed_rpm, p.gauge_thou),
            speed_rpm: vec![p.speed_rpm],
            gauge_thou: vec![p.gauge_thou],
        })
        .collect();
    let spec = SweepSpec { config, series, grid: None };
    spec.validate(Path::new(&e.name)).map_err(|err| bad(format!("evaluation {}: {err}", e.name)))?;
    Ok(spec)
}

/// The flags of both studies that say how their evaluations run.
#[derive(clap::Args, Clone, Debug)]
pub struct EvalFlags {
    /// Worker processes [default: the number of cores].
    #[arg(long, value_parser = crate::input::workers)]
    pub workers: Option<usize>,
    /// Print the plan, each evaluation's state and the cost; run nothing, write nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Retries of a failed case before it is recorded as failed.
    #[arg(long, default_value_t = 2, value_parser = crate::input::max_retries)]
    pub max_retries: u32,
    /// Each case's time limit, minutes.
    #[arg(long, default_value_t = 30.0, value_parser = crate::input::lease_minutes)]
    pub lease_minutes: f64,
    /// Another copy of this study's `outcomes.csv`: each case in it that an evaluation's journal
    /// lacks is journalled as it is (its key checked), and only the rest run; for a study moved
    /// to another machine without its run folders.
    #[arg(long, value_name = "FILE")]
    pub outcomes: Option<PathBuf>,
}

/// How the evaluations run.
#[derive(Clone, Debug)]
pub struct RunOpts {
    /// Worker processes.
    pub workers: usize,
    /// Tufts 0..N of every point.
    pub tufts: u32,
    /// Retries of a failed case.
    pub max_retries: u32,
    /// Each case's time limit, minutes.
    pub lease_minutes: f64,
    /// The cases of `--outcomes`.
    pub seed: Option<Arc<Seed>>,
}

impl RunOpts {
    /// The options of a study's evaluations: `flags` (the number of cores without `--workers`),
    /// the tufts `cases` (at least `default` a point, or every case of a smaller sweep) needs.
    pub fn new(flags: &EvalFlags, cases: Option<u32>, default: u32, base: &SweepSpec) -> anyhow::Result<Self> {
        let (tufts_max, layers) = (base.config.tuft.tufts, base.config.machine.layers);
        let most = tufts_max * layers;
        let cases = cases.unwrap_or(default.min(most));
        if cases == 0 || cases > most {
            return Err(bad(format!(
                "--cases {cases}: expected 1 ..= {most} cases a point (the sweep's {tufts_max} tufts × {layers} layers)"
            )));
        }
        let workers = flags.workers.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        Ok(Self {
            workers,
            tufts: cases.div_ceil(layers),
            max_retries: flags.max_retries,
            lease_minutes: flags.lease_minutes,
            seed: flags.outcomes.as_deref().map(Seed::read).transpose()?.map(Arc::new),
        })
    }
}

/// The study's folder `--out`: required unless it is a dry run (which writes nothing).
pub fn study_folder(out: Option<&Path>, dry_run: bool) -> anyhow::Result<PathBuf> {
    match (out, dry_run) {
        (Some(o), _) => Ok(o.to_path_buf()),
        (None, true) => Ok(PathBuf::new()),
        (None, false) => Err(bad("--out: the study's folder is required (except with --dry-run)".to_owned())),
    }
}

/// The sweep file and the run folder of evaluation `name` in the study folder `dir`.
pub fn paths(dir: &Path, name: &str) -> (PathBuf, PathBuf) {
    let evals = dir.join(EVALS_DIR);
    (evals.join(format!("{name}.toml")), evals.join(name))
}

/// Cases of the study's tufts (0..`tufts`) journalled in the run folder `out` (0 when it is not
/// one yet). A study grown to more cases keeps the cases it has; one shrunk reads only its own.
pub fn progress(out: &Path, tufts: u32) -> anyhow::Result<usize> {
    if !out.exists() {
        return Ok(0);
    }
    match RunDir::open(out) {
        Ok(run) => Ok(run.finished()?.values().filter(|r| r.tuft < tufts).count()),
        Err(_) => Ok(0),
    }
}

/// Runs evaluation `name` (its sweep `spec`, `total` cases) in the study folder `dir`, resuming
/// its journal; a complete folder is left as it is. A case that failed after its retries stays
/// failed (the study leaves it out and counts it); anything else that stops the run stops the
/// study.
pub fn run(dir: &Path, name: &str, spec: &SweepSpec, total: usize, opts: &RunOpts) -> anyhow::Result<()> {
    let (file, out) = paths(dir, name);
    if progress(&out, opts.tufts)? == total {
        tracing::info!(evaluation = name, cases = total, "evaluation already complete");
        return Ok(());
    }
    std::fs::create_dir_all(dir.join(EVALS_DIR))
        .with_context(|| format!("creating {}", dir.join(EVALS_DIR).display()))?;
    shared::files::write_atomic(&file, spec.to_toml().as_bytes())
        .with_context(|| format!("writing {}", file.display()))?;
    let args = RunArgs {
        sweep: Some(file),
        out: Some(out.clone()),
        workers: Some(opts.workers),
        tufts: Some(opts.tufts),
        layers: None,
        dry_run: false,
        measured: None,
        max_retries: opts.max_retries,
        lease_minutes: opts.lease_minutes,
        shard: None,
    };
    tracing::info!(evaluation = name, out = %out.display(), "evaluation");
    let mut plan = run_cmd::plan(&args)?;
    if let Some(seed) = &opts.seed {
        plan.seeded = seed.records(name, &plan.sweep, false)?;
    }
    let ran = super::outcomes::kept_current(dir, opts.seed.as_deref(), super::outcomes::REWRITE_EVERY, || {
        run_cmd::run(&plan)
    });
    // The study's table of every case, kept current whatever the run's end.
    if let Err(e) = super::outcomes::write(dir, opts.seed.as_deref()) {
        if ran.is_ok() {
            return Err(e);
        }
        tracing::warn!(error = %e, "outcomes.csv not written");
    }
    match ran {
        Ok(()) => Ok(()),
        Err(e) => match progress(&out, opts.tufts)? {
            done if done == total => {
                tracing::warn!(evaluation = name, error = %e, "evaluation complete with failed cases: the study leaves them out");
                Ok(())
            }
            _ => Err(e.context(format!("evaluation {name} did not finish; the same command again resumes the study"))),
        },
    }
}

/// The outcomes of evaluation `name`'s journal of tufts 0..`tufts`, by case (its points mapped to
/// the study's).
pub fn outcomes(
    dir: &Path,
    name: &str,
    spec: &SweepSpec,
    tufts: u32,
    points: &[Point],
) -> anyhow::Result<BTreeMap<CaseId, Outcome>> {
    let (_, out) = paths(dir, name);
    let plan = spec.plan(Some(tufts), None).map_err(|e| bad(format!("evaluation {name}: {e}")))?;
    let run = RunDir::open(&out).map_err(|e| bad(format!("evaluation {name}: {e}")))?;
    let mut map = BTreeMap::new();
    for r in run.finished()?.values().filter(|r| r.tuft < tufts) {
        let at = plan.points.get(r.point as usize).map(|p| p.at);
        let Some(index) = at.and_then(|at| points.iter().position(|p| *p == at)) else {
            anyhow::bail!("{}: a case at point {} that the study does not have", out.display(), r.point);
        };
        let s = &r.summary;
        map.insert(
            (index, r.tuft, r.layer),
            Outcome { w: s.w_percent, carded: s.carded, done: s.is_done(), seconds: s.seconds },
        );
    }
    Ok(map)
}
