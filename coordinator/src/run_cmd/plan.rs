//! `tuftsweep run`'s arguments, validated into a plan before anything is written.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use shared::protocol::CaseTask;
use shared::sweep::{
    shard_dir, CaseKey, CaseRecord, FolderKind, RunDir, Shard, SweepPlan, SweepSpec, DEFAULT_SWEEP_NAME,
    DEFAULT_SWEEP_TOML, DRY_RUN_HEADER,
};

use crate::dispatch::Job;
use crate::input::bad;
use crate::report::{read_measured, Measured};

/// `tuftsweep run`'s raw arguments.
#[derive(Clone, Debug)]
pub struct RunArgs {
    /// The sweep file; the embedded default (`sweeps/paper.toml`) when absent.
    pub sweep: Option<PathBuf>,
    /// The output folder.
    pub out: Option<PathBuf>,
    /// Worker processes; the number of cores when absent.
    pub workers: Option<usize>,
    /// Only tufts 0..N.
    pub tufts: Option<u32>,
    /// Only layers 1..=N.
    pub layers: Option<u32>,
    /// List the cases and their keys, run nothing.
    pub dry_run: bool,
    /// Measured W to compare with.
    pub measured: Option<PathBuf>,
    /// Retries of a failed case.
    pub max_retries: u32,
    /// Each case's time limit, minutes.
    pub lease_minutes: f64,
    /// Only this shard of a sweep that `tuftsweep slurm` split, in its folder `--out/shards/I-of-N`.
    pub shard: Option<Shard>,
}

/// A validated run.
#[derive(Clone, Debug)]
pub struct RunPlan {
    /// The sweep's points and cases.
    pub sweep: SweepPlan,
    /// The sweep file's text as given (stored in the run folder).
    pub spec_text: String,
    /// Where the sweep came from, for the report's title.
    pub title: String,
    /// The folder the run writes: `--out`, or a shard's folder in it.
    pub out: PathBuf,
    /// What that folder is for.
    pub kind: FolderKind,
    /// Worker processes.
    pub workers: usize,
    /// List only.
    pub dry_run: bool,
    /// Measured W, read and checked.
    pub measured: Option<Vec<Measured>>,
    /// Retries of a failed case.
    pub max_retries: u32,
    /// Each case's time limit.
    pub case_limit: Duration,
    /// Finished cases from elsewhere (a study's `--outcomes`), journalled before the run when the
    /// journal lacks them: the run does not run them again.
    pub seeded: Vec<CaseRecord>,
}

/// The sweep file `path` (or the embedded default): the sweep, its text and its name in reports.
pub fn load_sweep(path: Option<&Path>) -> anyhow::Result<(SweepSpec, String, String)> {
    Ok(match path {
        Some(p) => {
            let (spec, text) = SweepSpec::load(p).map_err(|e| bad(e.to_string()))?;
            (spec, text, p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned()))
        }
        None => (SweepSpec::default_sweep(), DEFAULT_SWEEP_TOML.to_owned(), DEFAULT_SWEEP_NAME.to_owned()),
    })
}

/// Reads and checks everything the run needs; nothing is written.
pub fn plan(a: &RunArgs) -> anyhow::Result<RunPlan> {
    let (spec, spec_text, title) = load_sweep(a.sweep.as_deref())?;
    let sweep = spec.plan(a.tufts, a.layers).map_err(|e| bad(e.to_string()))?;
    // clap has checked the flags' ranges; checked again for a plan made in code.
    let workers = a.workers.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    crate::input::WORKERS.check(workers as f64).map_err(|e| bad(e.to_string()))?;
    crate::input::LEASE_MINUTES.check(a.lease_minutes).map_err(|e| bad(e.to_string()))?;
    let out = match (&a.out, a.dry_run) {
        (Some(o), _) => o.clone(),
        (None, true) => PathBuf::new(),
        (None, false) => return Err(bad("--out: the output folder is required (except with --dry-run)".to_owned())),
    };
    let measured = match &a.measured {
        Some(p) => Some(read_measured(p).map_err(|e| bad(e.to_string()))?),
        None => None,
    };
    let (sweep, out, title, kind) = match a.shard {
        None => (sweep, out, title, FolderKind::Local),
        Some(s) => {
            if s.count as usize > sweep.cases.len() {
                let n = sweep.cases.len();
                return Err(bad(format!("--shard {s}: the sweep has {n} cases, so at most {n} shards")));
            }
            if a.out.is_none() {
                // A dry run without a folder: the shard of the sweep as given.
                (sweep.shard(s), out, title, FolderKind::Shard(s))
            } else {
                // Checked against the split folder (read only) even for a dry run, so that it lists
                // the cases the task would run.
                let title = split_parent(&out, &sweep, s)?;
                (sweep.shard(s), shard_dir(&out, s), title, FolderKind::Shard(s))
            }
        }
    };
    Ok(RunPlan {
        sweep,
        spec_text,
        title,
        out,
        kind,
        workers,
        dry_run: a.dry_run,
        measured,
        max_retries: a.max_retries,
        case_limit: Duration::from_secs_f64(60.0 * a.lease_minutes),
        seeded: Vec::new(),
    })
}

/// Checks that `dir` holds the sweep `sweep` split into `s.count` shards by `tuftsweep slurm`,
/// with the same shrink; returns the sweep's title.
fn split_parent(dir: &Path, sweep: &SweepPlan, s: Shard) -> anyhow::Result<String> {
    let not = |why: String| bad(format!("--shard {s} --out {}: {why}", dir.display()));
    let parent = RunDir::open(dir).map_err(|e| {
        not(format!(
            "not a sweep split by `tuftsweep slurm` ({e}); make it with `tuftsweep slurm SWEEP --out DIR --tasks N`"
        ))
    })?;
    let m = parent.manifest();
    let FolderKind::Split(split) = m.kind() else {
        return Err(not(
            "not a sweep split by `tuftsweep slurm`: make it with `tuftsweep slurm SWEEP --out DIR --tasks N`".into(),
        ));
    };
    if split.shards != s.count {
        return Err(not(format!("the sweep there is split into {} shards, not {}", split.shards, s.count)));
    }
    let hash = format!("{:016x}", sweep.config_hash());
    if m.config_hash != hash {
        return Err(not(format!(
            "it holds another sweep (configuration hash {}; this one's is {hash})",
            m.config_hash
        )));
    }
    if (m.tufts, m.layers) != (sweep.tufts, sweep.layers) {
        return Err(not(format!(
            "it was split for --tufts {} --layers {}, not --tufts {} --layers {}",
            m.tufts, m.layers, sweep.tufts, sweep.layers
        )));
    }
    Ok(split.title)
}

/// The cases of the plan the journal does not hold, in key order; those below the gauge are
/// light (they may share an assignment).
pub fn jobs(sweep: &SweepPlan, finished: &BTreeMap<CaseKey, CaseRecord>) -> Vec<Job> {
    sweep
        .cases
        .iter()
        .filter(|c| !finished.contains_key(&c.key))
        .map(|c| {
            let p = sweep.point(c);
            let light = shared::sim::below_gauge(&p.config, c.layer);
            let task = CaseTask { key: c.key.0, point: c.point, tuft: c.tuft, layer: c.layer, attempt: 0, at: p.at };
            Job { task, light }
        })
        .collect()
}

/// `--dry-run`: the cases and their keys on stdout.
pub fn print_dry_run(plan: &RunPlan) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{DRY_RUN_HEADER}")?;
    for line in plan.sweep.dry_run() {
        writeln!(out, "{line}")?;
    }
    Ok(())
}
