//! A study's arguments, checked into its plan before anything is written: the inputs and their
//! ranges, the points, the cases, the evaluations (each a sweep); its manifest `study.toml`, its
//! progress and the cost estimate.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Serialize;
use shared::config::{Point, GAUGE_RANGE, SPEED_RANGE};
use shared::sweep::SweepSpec;

use super::design::{self, Evaluation, Trajectory};
use super::evals::{self, CaseId, EvalFlags, Outcome, RunOpts};
use super::inputs::{ranged, RangeArg, Ranged};
use crate::input::bad;

/// The study's plan file in its folder.
pub const MANIFEST: &str = "study.toml";
/// The Slurm array script in its folder: one evaluation a task.
pub const SLURM_SCRIPT: &str = "slurm-array.sh";

/// Cases a point without `--cases`: the probes put the per-case SD of ΔW at 7–16 pp, so 100
/// cases (about 80 carded) resolve an effect of about 3 pp (docs/notes/2026-12-24-study-cost.md).
pub const DEFAULT_CASES: u32 = 100;

/// The lines of `study.toml` that give the study's size, not its identity.
const SIZE_KEYS: [&str; 5] = ["cases_per_point =", "tufts =", "budget =", "target_se =", "max_cases_per_point ="];

/// Slurm's default `MaxArraySize` less one: the most indices an array may have by default.
const SLURM_MAX_ARRAY: usize = 1000;

/// Seconds of one core a case takes when the study has measured none yet: the paper's sweep,
/// 3 h 23 min for its 4500 cases on two cores (BENCHMARKS' "The paper's sweep").
pub const DEFAULT_CASE_SECONDS: f64 = 5.4;

/// A study that would take longer than this here says so before it starts, s.
const LONG_STUDY_SECONDS: f64 = 3.0 * 3600.0;

/// `tuftsweep study sensitivity`'s arguments (its command line).
#[derive(clap::Args, Clone, Debug)]
pub struct StudyArgs {
    /// The base sweep (TOML): its configuration, and its points without --points; the
    /// embedded default otherwise.
    pub sweep: Option<PathBuf>,
    /// The study's folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The inputs, comma-separated (mu, kappa, fibres, box, K, grip, lx_slope, bend, gap,
    /// tooth_spacing, tip_radius, or their configuration keys) [default: all].
    #[arg(long, value_delimiter = ',')]
    pub params: Vec<String>,
    /// An input's low and high value instead of its default range, NAME=LO,HI; repeatable.
    #[arg(long = "range", value_name = "NAME=LO,HI")]
    pub ranges: Vec<RangeArg>,
    /// Cases a point at least: whole tufts of all the sweep's layers (100 = tufts 0 and 1)
    /// [default: 100, or every case of a smaller sweep].
    #[arg(long)]
    pub cases: Option<u32>,
    /// The points, SPEED/GAUGE comma-separated (e.g. 500/8,900/8,700/16) [default: the
    /// sweep's].
    #[arg(long, value_delimiter = ',', value_parser = parse_point)]
    pub points: Vec<Point>,
    /// Sequential: start every evaluation at --cases and grow one, by whole tufts, while one
    /// of its ΔW is unresolved with an SE above this, pp (one at a time only).
    #[arg(long, value_name = "PP")]
    pub target_se: Option<f64>,
    /// The most cases a point a sequential study grows to [default: every case of the sweep].
    #[arg(long)]
    pub max_cases: Option<u32>,
    /// Morris screening with this many trajectories instead of one at a time.
    #[arg(long, value_parser = clap::value_parser!(u32).range(2..=1000))]
    pub morris: Option<u32>,
    /// The seed of Morris's trajectories.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Run evaluation I only (0-based; what each task of --out/slurm-array.sh runs).
    #[arg(long)]
    pub eval: Option<usize>,
    /// How the evaluations run.
    #[command(flatten)]
    pub run: EvalFlags,
}

/// `SPEED/GAUGE` (`500/8`), for `--points`.
pub fn parse_point(s: &str) -> Result<Point, String> {
    let expected = "expected SPEED/GAUGE in rpm and thou (e.g. 500/8)";
    let (a, b) = s.split_once('/').ok_or_else(|| format!("{s:?}: {expected}"))?;
    let num = |t: &str| t.trim().parse::<f64>().ok();
    let (Some(speed_rpm), Some(gauge_thou)) = (num(a), num(b)) else {
        return Err(format!("{s:?}: {expected}"));
    };
    if !SPEED_RANGE.contains(speed_rpm) {
        return Err(format!("{s:?}: the speed, expected {}", SPEED_RANGE.expected()));
    }
    if !GAUGE_RANGE.contains(gauge_thou) {
        return Err(format!("{s:?}: the gauge, expected {}", GAUGE_RANGE.expected()));
    }
    Ok(Point { speed_rpm, gauge_thou })
}

/// What the study does instead of one at a time.
#[derive(Clone, Debug, PartialEq)]
pub enum Design {
    /// The base and each input at its low and high value.
    OneAtATime,
    /// Morris's trajectories, seeded.
    Morris {
        /// The trajectories.
        trajectories: Vec<Trajectory>,
        /// Their seed.
        seed: u64,
    },
}

/// How a sequential study (`--target-se`) grows; its rounds are `sequential.rs`'s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sequential {
    /// The SE below which an unresolved ΔW is bounded well enough, pp.
    pub target_se: f64,
    /// The most tufts an evaluation grows to.
    pub max_tufts: u32,
}

/// A checked study.
#[derive(Clone, Debug)]
pub struct Study {
    /// Its folder.
    pub out: PathBuf,
    /// The base sweep's name, for the report.
    pub title: String,
    /// A hash of the base configuration (as TOML), for the manifest.
    pub base_hash: u64,
    /// The inputs with their ranges.
    pub inputs: Vec<Ranged>,
    /// The points.
    pub points: Vec<Point>,
    /// Tufts 0..N at every point, all layers (a sequential study's first size).
    pub tufts: u32,
    /// Layers a tuft.
    pub layers: u32,
    /// One at a time or Morris.
    pub design: Design,
    /// How a sequential study (`--target-se`) grows.
    pub sequential: Option<Sequential>,
    /// Every evaluation with its sweep.
    pub evaluations: Vec<(Evaluation, SweepSpec)>,
    /// How each evaluation runs.
    pub opts: RunOpts,
}

/// Reads and checks everything; nothing is written.
pub fn plan(a: &StudyArgs) -> anyhow::Result<Study> {
    let (base, _, title) = crate::run_cmd::load_sweep(a.sweep.as_deref())?;
    let out = evals::study_folder(a.out.as_deref(), a.run.dry_run)?;
    let inputs = ranged(&a.params, &a.ranges, &base.config).map_err(bad)?;
    let points = if a.points.is_empty() {
        base.plan(Some(1), Some(1)).map_err(|e| bad(e.to_string()))?.points.iter().map(|p| p.at).collect()
    } else {
        let mut seen: Vec<Point> = Vec::new();
        for p in &a.points {
            if seen.contains(p) {
                return Err(bad(format!("--points: {}/{} is given twice", p.speed_rpm, p.gauge_thou)));
            }
            seen.push(*p);
        }
        seen
    };
    let opts = RunOpts::new(&a.run, a.cases, DEFAULT_CASES, &base)?;
    let (tufts, layers) = (opts.tufts, base.config.machine.layers);
    let design = match a.morris {
        None => Design::OneAtATime,
        Some(r) => Design::Morris { trajectories: design::morris(inputs.len(), r, a.seed), seed: a.seed },
    };
    let list = match &design {
        Design::OneAtATime => design::one_at_a_time(&inputs),
        Design::Morris { trajectories, .. } => design::morris_evaluations(&inputs, trajectories),
    };
    let evaluations = list
        .into_iter()
        .map(|e| evals::sweep_of(&base, &inputs, &e, &points).map(|s| (e, s)))
        .collect::<anyhow::Result<Vec<_>>>()?;
    if let Some(i) = a.eval {
        if i >= evaluations.len() {
            return Err(bad(format!("--eval {i}: the study has evaluations 0 ..= {}", evaluations.len() - 1)));
        }
    }
    if let Some(seed) = &opts.seed {
        seed.check(evaluations.iter().map(|(e, s)| (e.name.as_str(), s)))?;
    }
    let sequential = sequential(a, &design, &base, tufts)?;
    let base_hash = shared::sweep::fnv1a64(toml::to_string(&base.config)?.as_bytes());
    let study = Study { out, title, base_hash, inputs, points, tufts, layers, design, sequential, evaluations, opts };
    if !a.run.dry_run || a.out.is_some() {
        study.check_manifest()?;
    }
    Ok(study)
}

/// `--target-se` and `--max-cases`, checked: one at a time only, the most at least the first size
/// and at most the sweep's cases.
fn sequential(a: &StudyArgs, design: &Design, base: &SweepSpec, tufts: u32) -> anyhow::Result<Option<Sequential>> {
    let Some(target_se) = a.target_se else {
        return match a.max_cases {
            Some(m) => Err(bad(format!("--max-cases {m}: it bounds a sequential study; give --target-se too"))),
            None => Ok(None),
        };
    };
    if !(target_se.is_finite() && target_se > 0.0) {
        return Err(bad(format!("--target-se {target_se}: expected an SE > 0 in pp")));
    }
    if *design != Design::OneAtATime {
        return Err(bad(format!(
            "--target-se {target_se}: only a one-at-a-time study grows sequentially; not with --morris"
        )));
    }
    let (tufts_max, layers) = (base.config.tuft.tufts, base.config.machine.layers);
    let max = a.max_cases.unwrap_or(tufts_max * layers);
    if max > tufts_max * layers || max < tufts * layers {
        return Err(bad(format!(
            "--max-cases {max}: expected {} ..= {} cases a point (from --cases to the sweep's {tufts_max} tufts × \
             {layers} layers)",
            tufts * layers,
            tufts_max * layers
        )));
    }
    Ok(Some(Sequential { target_se, max_tufts: max.div_ceil(layers) }))
}

/// `study.toml`: what the study is, so that the same command finds it again.
#[derive(Serialize)]
struct Manifest<'a> {
    design: &'a str,
    morris_seed: Option<u64>,
    base: String,
    cases_per_point: u32,
    tufts: u32,
    target_se: Option<f64>,
    max_cases_per_point: Option<u32>,
    layers: u32,
    points: Vec<String>,
    inputs: Vec<ManifestInput>,
    evaluations: Vec<ManifestEval>,
}

#[derive(Serialize)]
struct ManifestInput {
    name: String,
    key: String,
    base: f64,
    low: f64,
    high: f64,
}

#[derive(Serialize)]
struct ManifestEval {
    name: String,
    values: BTreeMap<String, f64>,
}

impl Study {
    /// Cases a point.
    pub fn cases_per_point(&self) -> u32 {
        self.tufts * self.layers
    }

    /// Cases of one evaluation of tufts 0..`tufts`.
    pub fn eval_cases(&self, tufts: u32) -> usize {
        (tufts * self.layers) as usize * self.points.len()
    }

    fn manifest_text(&self) -> String {
        let m = Manifest {
            design: match self.design {
                Design::OneAtATime => "one-at-a-time",
                Design::Morris { .. } => "morris",
            },
            morris_seed: match self.design {
                Design::Morris { seed, .. } => Some(seed),
                Design::OneAtATime => None,
            },
            base: format!("{:016x}", self.base_hash),
            cases_per_point: self.cases_per_point(),
            tufts: self.tufts,
            target_se: self.sequential.map(|q| q.target_se),
            max_cases_per_point: self.sequential.map(|q| q.max_tufts * self.layers),
            layers: self.layers,
            points: self.points.iter().map(|p| format!("{}/{}", p.speed_rpm, p.gauge_thou)).collect(),
            inputs: self
                .inputs
                .iter()
                .map(|r| ManifestInput {
                    name: r.input.name.into(),
                    key: r.input.key.into(),
                    base: r.base,
                    low: r.low,
                    high: r.high,
                })
                .collect(),
            evaluations: self
                .evaluations
                .iter()
                .map(|(e, _)| ManifestEval {
                    name: e.name.clone(),
                    values: e.values.iter().map(|&(i, v)| (self.inputs[i].input.name.to_owned(), v)).collect(),
                })
                .collect(),
        };
        let head = "# A tuftsweep study: the same command with the same --out resumes it; written by the study.\n";
        format!("{head}{}", toml::to_string(&m).unwrap_or_else(|e| unreachable!("a study manifest serialises: {e}")))
    }

    /// Refuses a folder that holds another study.
    fn check_manifest(&self) -> anyhow::Result<()> {
        check_manifest(&self.out, &self.manifest_text())
    }

    /// Writes `study.toml`.
    pub fn write_manifest(&self) -> anyhow::Result<()> {
        write_manifest(&self.out, &self.manifest_text())
    }

    /// Writes `slurm-array.sh`: this command, with `--eval $SLURM_ARRAY_TASK_ID`, one evaluation a
    /// task.
    pub fn write_slurm_script(&self) -> anyhow::Result<()> {
        let path = self.out.join(SLURM_SCRIPT);
        let args: Vec<String> = std::env::args().collect();
        let mut cmd: Vec<String> = Vec::new();
        let mut skip = false;
        for (i, a) in args.iter().enumerate() {
            if skip {
                skip = false;
                continue;
            }
            if a == "--eval" {
                skip = true;
                continue;
            }
            if a.starts_with("--eval=") || a == "--dry-run" {
                continue;
            }
            let a =
                if i == 0 { std::env::current_exe().map_or(a.clone(), |p| p.display().to_string()) } else { a.clone() };
            cmd.push(crate::slurm_cmd::quoted(Path::new(&a)));
        }
        let cwd = std::env::current_dir().context("the current folder")?;
        // Slurm does not make the log's folder; without one the log lands in sbatch's folder.
        let logs = self.out.join(crate::slurm_cmd::SLURM_DIR);
        std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
        let logs = logs.canonicalize().with_context(|| format!("resolving {}", logs.display()))?;
        let mut s = String::from("#!/bin/bash\n");
        let _ = writeln!(s, "#SBATCH --job-name=tuftsweep-study");
        let _ = writeln!(s, "#SBATCH --array=0-{}", self.evaluations.len() - 1);
        let _ = writeln!(s, "#SBATCH --cpus-per-task={}", self.opts.workers);
        let _ = writeln!(s, "#SBATCH --requeue");
        let _ = writeln!(s, "#SBATCH --output={}", logs.join("%A_%a.log").display());
        let _ = writeln!(s, "# One evaluation a task; then the same command without --eval writes the results.");
        if self.evaluations.len() > SLURM_MAX_ARRAY {
            let _ = writeln!(
                s,
                "# {} evaluations: more than Slurm's default MaxArraySize allows ({SLURM_MAX_ARRAY} indices); ask the \
                 cluster's admin, or run the rest without Slurm.",
                self.evaluations.len()
            );
            tracing::warn!(
                evaluations = self.evaluations.len(),
                "more evaluations than Slurm's default MaxArraySize ({SLURM_MAX_ARRAY}) allows in one array"
            );
        }
        let _ = writeln!(s, "cd {} || exit 1", crate::slurm_cmd::quoted(&cwd));
        let _ = writeln!(s, "exec {} --eval \"$SLURM_ARRAY_TASK_ID\"", cmd.join(" "));
        shared::files::write_atomic(&path, s.as_bytes()).with_context(|| format!("writing {}", path.display()))
    }

    /// Evaluation `i`'s cases of tufts 0..`tufts` journalled (none without a study folder).
    pub fn journalled(&self, i: usize, tufts: u32) -> anyhow::Result<usize> {
        if self.out.as_os_str().is_empty() {
            return Ok(0);
        }
        evals::progress(&evals::paths(&self.out, &self.evaluations[i].0.name).1, tufts)
    }

    /// Each evaluation's (journalled, planned) cases.
    pub fn progress(&self) -> anyhow::Result<Vec<(usize, usize)>> {
        let (most, total) = (self.max_tufts(), self.eval_cases(self.max_tufts()));
        (0..self.evaluations.len()).map(|i| Ok((self.journalled(i, most)?, total))).collect()
    }

    /// Seconds of one core a case: each evaluation's mean over its journalled cases, or where it
    /// has none the mean over the study's (the default without any); the study's mean; whether it
    /// was measured. An evaluation's own rate matters: 250 fibres cost 2.4× the base's cases.
    fn case_seconds(&self) -> (Vec<Option<f64>>, f64, bool) {
        let (mut sum, mut n) = (0.0, 0usize);
        let mut each = vec![None; self.evaluations.len()];
        // Without a study folder nothing is journalled (and a relative `evals/` is not ours).
        if !self.out.as_os_str().is_empty() {
            for ((e, spec), own) in self.evaluations.iter().zip(&mut each) {
                // An evaluation not started has no run folder yet: no rate of its own.
                let Ok(map) = evals::outcomes(&self.out, &e.name, spec, self.max_tufts(), &self.points) else {
                    continue;
                };
                let (s, k) = map.values().filter(|o| o.done).fold((0.0, 0usize), |(s, k), o| (s + o.seconds, k + 1));
                if k > 0 {
                    *own = Some(s / k as f64);
                    sum += s;
                    n += k;
                }
            }
        }
        if n == 0 {
            (each, DEFAULT_CASE_SECONDS, false)
        } else {
            (each, sum / n as f64, true)
        }
    }

    /// Wall seconds for `left[i]` more cases of each evaluation `i`, at its rate.
    fn wall(&self, left: &[usize]) -> (f64, f64, bool) {
        let (each, mean, measured) = self.case_seconds();
        let core: f64 = left.iter().zip(&each).map(|(&l, s)| l as f64 * s.unwrap_or(mean)).sum();
        (core / self.opts.workers as f64, mean, measured)
    }

    /// (cases in all, cases journalled, the estimated wall time left in seconds, its basis).
    fn estimate(&self, progress: &[(usize, usize)]) -> (usize, usize, f64, String) {
        let each_total = self.eval_cases(self.max_tufts());
        let total = self.evaluations.len() * each_total;
        let done: usize = progress.iter().map(|p| p.0).sum();
        let left: Vec<usize> = progress.iter().map(|p| each_total.saturating_sub(p.0)).collect();
        let (wall, mean, measured) = self.wall(&left);
        let basis = if measured {
            format!(
                "each evaluation's seconds of one core a case so far, where it has none this study's mean of {mean:.2}"
            )
        } else {
            format!(
                "{mean:.1} s of one core a case, the paper's sweep's rate; inputs that add fibres or teeth cost more"
            )
        };
        (total, done, wall, basis)
    }

    /// A round's (cases left, wall time left in seconds): every evaluation up to its tufts in
    /// `tufts`, at its rate. A sequential study knows this much exactly; the rounds that follow,
    /// only its bound.
    pub fn round_left(&self, tufts: &[u32]) -> anyhow::Result<(usize, f64)> {
        let left = tufts
            .iter()
            .enumerate()
            .map(|(i, &t)| Ok(self.eval_cases(t).saturating_sub(self.journalled(i, t)?)))
            .collect::<anyhow::Result<Vec<usize>>>()?;
        let (wall, _, _) = self.wall(&left);
        Ok((left.iter().sum(), wall))
    }

    /// How a sequential study grows, for its plan and report ("" when it does not).
    pub fn growth(&self) -> String {
        self.sequential.map_or(String::new(), |q| {
            format!(
                ", an evaluation growing while one of its ΔW is unresolved with an SE above {} pp, to {} cases a \
                 point at most",
                q.target_se,
                q.max_tufts * self.layers
            )
        })
    }

    /// The wall time the study has left, about (at most for a sequential study), as text.
    pub fn left(&self, progress: &[(usize, usize)]) -> String {
        hours(self.estimate(progress).2)
    }

    /// Logs the cost before the study starts, and a warning when it is long.
    pub fn log_estimate(&self, progress: &[(usize, usize)]) {
        let (total, done, wall, basis) = self.estimate(progress);
        tracing::info!(
            evaluations = self.evaluations.len(),
            cases = total,
            done,
            workers = self.opts.workers,
            left = %hours(wall),
            basis = %basis,
            "study"
        );
        if wall > LONG_STUDY_SECONDS {
            let most = if self.sequential.is_some() { "at most" } else { "about" };
            tracing::warn!(
                "this study takes {most} {} more here: run it as a Slurm array ({}), or narrow --params, --points or --cases",
                hours(wall),
                self.out.join(SLURM_SCRIPT).display()
            );
        }
    }

    /// `--dry-run`: the plan, each evaluation's state and the cost, on stdout.
    pub fn print(&self, progress: &[(usize, usize)]) -> anyhow::Result<()> {
        let (total, done, wall, basis) = self.estimate(progress);
        let mut o = std::io::stdout().lock();
        let design = match &self.design {
            Design::OneAtATime => "one at a time".to_owned(),
            Design::Morris { trajectories, seed } => {
                format!("Morris, {} trajectories, seed {seed}", trajectories.len())
            }
        };
        writeln!(o, "study            {design}, on {}", self.title)?;
        let pts: Vec<String> = self.points.iter().map(|p| format!("{}/{}", p.speed_rpm, p.gauge_thou)).collect();
        writeln!(o, "points           {}", pts.join(", "))?;
        writeln!(
            o,
            "cases a point    {} (tufts 0..{} × {} layers){}",
            self.cases_per_point(),
            self.tufts,
            self.layers,
            self.growth()
        )?;
        for r in &self.inputs {
            writeln!(o, "{}", r.plan_line())?;
        }
        writeln!(o, "cases            {done} / {total} journalled, {} evaluations", self.evaluations.len())?;
        if let Some(seed) = &self.opts.seed {
            writeln!(
                o,
                "outcomes         {}: journalled as their evaluations start, not counted here",
                seed.describe()
            )?;
        }
        let most = if self.sequential.is_some() { "at most" } else { "about" };
        writeln!(o, "left             {most} {} with {} workers ({basis})", hours(wall), self.opts.workers)?;
        if self.sequential.is_some() {
            let r = self.round()?;
            let state = if r.last { "the last: every ΔW resolved, bounded or at the most cases" } else { "running" };
            writeln!(o, "round            {} ({state}); cases a point: {}", r.index, self.sizes_text(&r.tufts))?;
            let (cases, secs) = self.round_left(&r.tufts)?;
            writeln!(o, "round left       {cases} cases, about {} with {} workers", hours(secs), self.opts.workers)?;
        }
        writeln!(o, "index name            cases      values")?;
        for (i, ((e, _), (d, t))) in self.evaluations.iter().zip(progress).enumerate() {
            let values: Vec<String> =
                e.values.iter().map(|&(k, v)| format!("{}={v}", self.inputs[k].input.name)).collect();
            let state = format!("{d}/{t}");
            writeln!(
                o,
                "{i:<5} {:<15} {state:<10} {}",
                e.name,
                if values.is_empty() { "base".into() } else { values.join(" ") }
            )?;
        }
        Ok(())
    }

    /// Every evaluation's outcomes of its tufts 0..`tufts[i]`, in the evaluations' order.
    pub fn outcomes(&self, tufts: &[u32]) -> anyhow::Result<Vec<BTreeMap<CaseId, Outcome>>> {
        self.evaluations
            .iter()
            .zip(tufts)
            .map(|((e, s), &t)| evals::outcomes(&self.out, &e.name, s, t, &self.points))
            .collect()
    }

    /// The most tufts an evaluation may have: the first size, or a sequential study's most.
    pub fn max_tufts(&self) -> u32 {
        self.sequential.map_or(self.tufts, |q| q.max_tufts)
    }
}

/// Refuses the folder `out` when its `study.toml` is another study's than `new` (the lines
/// that give a study's size aside), naming the first line that differs.
pub fn check_manifest(out: &Path, new: &str) -> anyhow::Result<()> {
    let path = out.join(MANIFEST);
    let Ok(old) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    // A study's size is not its identity: the same study with more cases a point (or a larger
    // budget) keeps the evaluations it has and runs the rest.
    let identity = |t: &str| -> Vec<String> {
        t.lines().filter(|l| !SIZE_KEYS.iter().any(|k| l.starts_with(k))).map(str::to_owned).collect()
    };
    let (old_id, new_id) = (identity(&old), identity(new));
    if old_id == new_id {
        return Ok(());
    }
    let (was, now) = old_id
        .iter()
        .map(String::as_str)
        .chain(std::iter::repeat("(nothing)"))
        .zip(new_id.iter().map(String::as_str).chain(std::iter::repeat("(nothing)")))
        .find(|(a, b)| a != b)
        .unwrap_or_default();
    Err(bad(format!(
        "--out {}: it holds another study: its {} has {was:?} where this study has {now:?}; give another folder",
        out.display(),
        path.display()
    )))
}

/// Writes `study.toml`.
pub fn write_manifest(out: &Path, text: &str) -> anyhow::Result<()> {
    let path = out.join(MANIFEST);
    shared::files::write_atomic(&path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))
}

/// Seconds as hours and minutes: `3 h 05 min`, `12 min`, `40 s`.
pub fn hours(s: f64) -> String {
    let m = (s / 60.0).round() as u64;
    if m >= 60 {
        format!("{} h {:02} min", m / 60, m % 60)
    } else if s >= 90.0 {
        format!("{m} min")
    } else {
        format!("{:.0} s", s.max(0.0))
    }
}
