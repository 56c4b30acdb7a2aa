//! `tuftsweep study calibrate`: the inputs that bring the simulated point means closest to a
//! user's measured W. Nelder–Mead on the inputs' ranges (each scaled to [0, 1]) from the base,
//! within a budget of evaluations; then central differences at the fit for the interval
//! ([`fit`]). Every evaluation is a sweep at the measured points on the same tufts and layers
//! (common random numbers, so the loss is a deterministic function of the inputs), run or found
//! under `--out/evals/e-HASH`: a stopped calibration run again walks the same steps and finds
//! each finished evaluation there.

mod bootstrap;
mod fit;
mod nelder_mead;
mod output;

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::Context;
use serde::Serialize;
use shared::config::{Point, GAUGE_RANGE, SPEED_RANGE};
use shared::stats::Summary;
use shared::sweep::SweepSpec;

use super::design::Evaluation;
use super::evals::{self, EvalFlags, RunOpts};
use super::inputs::{ranged, RangeArg, Ranged};
use super::plan::{check_manifest, hours, write_manifest, DEFAULT_CASE_SECONDS};
use crate::input::{bad, output_folder};
use crate::report::{read_measured, Measured};
use fit::{NoInterval, PointMeans};

/// Cases a point without `--cases`: two tufts, so that the intervals see the tufts' share of W
/// (docs/decisions.md).
pub const DEFAULT_CASES: u32 = 100;
/// The initial simplex's side on the unit range.
const STEP: f64 = 0.25;
/// The simplex is small enough below this side on the unit range (a hundredth of the range:
/// smaller steps than that only follow the chaos).
const TOL: f64 = 0.01;
/// The central differences' half step on the unit range.
const H: f64 = 0.1;

/// `tuftsweep study calibrate`'s arguments (its command line).
#[derive(clap::Args, Clone, Debug)]
pub struct CalibrateArgs {
    /// The base sweep (TOML): its configuration; the embedded default otherwise.
    pub sweep: Option<PathBuf>,
    /// The study's folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Measured W (CSV: speed_rpm, gauge_thou, w_percent, optionally sd).
    #[arg(long)]
    pub measured: PathBuf,
    /// The inputs to fit, comma-separated (as `study sensitivity --params`).
    #[arg(long, value_delimiter = ',', required = true)]
    pub params: Vec<String>,
    /// An input's range instead of its default, NAME=LO,HI; repeatable.
    #[arg(long = "range", value_name = "NAME=LO,HI")]
    pub ranges: Vec<RangeArg>,
    /// Cases a point at least: whole tufts of all the sweep's layers [default: 100].
    #[arg(long)]
    pub cases: Option<u32>,
    /// Evaluations at most, the 2 × inputs of the interval included.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub budget: u32,
    /// How the evaluations run.
    #[command(flatten)]
    pub run: EvalFlags,
}

/// A checked calibration.
pub struct Calibration {
    out: PathBuf,
    title: String,
    base: SweepSpec,
    inputs: Vec<Ranged>,
    points: Vec<Point>,
    rows: Vec<Measured>,
    point_of: Vec<usize>,
    tufts: u32,
    layers: u32,
    budget: u32,
    opts: RunOpts,
    manifest: String,
}

#[derive(Serialize)]
struct Manifest {
    design: &'static str,
    base: String,
    measured: String,
    // Not `cases_per_point`: for a calibration the cases change every loss, so they are its
    // identity; only the budget may grow.
    calibration_cases: u32,
    budget: u32,
    points: Vec<String>,
    inputs: Vec<(String, f64, f64, f64)>,
}

/// One evaluation's result.
#[derive(Clone, Debug)]
pub struct Evaluated {
    /// Its name (its folder's).
    pub name: String,
    /// Why it was run: `simplex` or `interval`.
    pub role: &'static str,
    /// Each input's value.
    pub values: Vec<f64>,
    /// The point means.
    pub means: PointMeans,
    /// The loss.
    pub loss: f64,
    /// Its cases, for the bootstrap.
    pub outcomes: BTreeMap<evals::CaseId, evals::Outcome>,
}

/// Reads and checks everything; nothing is written.
pub fn plan(a: &CalibrateArgs) -> anyhow::Result<Calibration> {
    let (base, _, title) = crate::run_cmd::load_sweep(a.sweep.as_deref())?;
    let out = evals::study_folder(a.out.as_deref(), a.run.dry_run)?;
    if a.params.is_empty() {
        return Err(bad("--params: name the inputs to fit (e.g. --params mu,kappa)".to_owned()));
    }
    let inputs = ranged(&a.params, &a.ranges, &base.config).map_err(bad)?;
    let rows = read_measured(&a.measured).map_err(|e| bad(e.to_string()))?;
    let mut points: Vec<Point> = Vec::new();
    for r in &rows {
        let p = Point { speed_rpm: r.at.speed_rpm, gauge_thou: r.at.gauge_thou };
        if !points.contains(&p) {
            points.push(p);
        }
    }
    points.sort_by(|a, b| a.speed_rpm.total_cmp(&b.speed_rpm).then(a.gauge_thou.total_cmp(&b.gauge_thou)));
    let point_of = rows
        .iter()
        .map(|r| points.iter().position(|p| p.speed_rpm == r.at.speed_rpm && p.gauge_thou == r.at.gauge_thou))
        .collect::<Option<Vec<usize>>>()
        .unwrap_or_default();
    let k = inputs.len() as u32;
    if a.budget < 3 * k + 1 {
        return Err(bad(format!(
            "--budget {}: {k} inputs need at least {} evaluations (a simplex of {} and {} for the interval)",
            a.budget,
            3 * k + 1,
            k + 1,
            2 * k
        )));
    }
    let opts = RunOpts::new(&a.run, a.cases, DEFAULT_CASES, &base)?;
    let (tufts, layers) = (opts.tufts, base.config.machine.layers);
    // Every evaluation's sweep is the base's with some inputs set (each value checked by
    // `ranged`): the base's is built here, so that a measured point the sweep cannot run is
    // refused before anything is written.
    for (i, r) in rows.iter().enumerate() {
        for (range, v, what) in [(&SPEED_RANGE, r.at.speed_rpm, "speed"), (&GAUGE_RANGE, r.at.gauge_thou, "gauge")] {
            if !range.contains(v) {
                return Err(bad(format!(
                    "{}: measured row {} ({} rpm, {} thou): the {what}, expected {}",
                    a.measured.display(),
                    i + 1,
                    r.at.speed_rpm,
                    r.at.gauge_thou,
                    range.expected()
                )));
            }
        }
    }
    let at_base = Evaluation { name: "base".into(), values: Vec::new() };
    evals::sweep_of(&base, &inputs, &at_base, &points)
        .with_context(|| format!("{}: the sweep of the measured points", a.measured.display()))?;
    let measured_text = std::fs::read(&a.measured).unwrap_or_default();
    let m = Manifest {
        design: "calibration",
        base: format!("{:016x}", shared::sweep::fnv1a64(toml::to_string(&base.config)?.as_bytes())),
        measured: format!("{:016x}", shared::sweep::fnv1a64(&measured_text)),
        calibration_cases: tufts * layers,
        budget: a.budget,
        points: points.iter().map(|p| format!("{}/{}", p.speed_rpm, p.gauge_thou)).collect(),
        inputs: inputs.iter().map(|r| (r.input.name.to_owned(), r.low, r.base, r.high)).collect(),
    };
    let manifest = format!(
        "# A tuftsweep calibration: the same command with the same --out resumes it; written by the study.\n{}",
        toml::to_string(&m)?
    );
    if a.out.is_some() {
        check_manifest(&out, &manifest)?;
    }
    Ok(Calibration {
        out,
        title,
        base,
        inputs,
        points,
        rows,
        point_of,
        tufts,
        layers,
        budget: a.budget,
        opts,
        manifest,
    })
}

impl Calibration {
    fn cases_per_eval(&self) -> usize {
        (self.tufts * self.layers) as usize * self.points.len()
    }

    /// The inputs' real values at `u` on the unit box.
    fn values(&self, u: &[f64]) -> Vec<f64> {
        self.inputs.iter().zip(u).map(|(r, &u)| r.input.round(r.low + u * (r.high - r.low))).collect()
    }

    /// Runs (or finds) the evaluation at `values`.
    fn evaluate(&self, values: &[f64], role: &'static str) -> anyhow::Result<Evaluated> {
        let name = name_of(values);
        let e = Evaluation { name: name.clone(), values: values.iter().copied().enumerate().collect() };
        let spec = evals::sweep_of(&self.base, &self.inputs, &e, &self.points)?;
        evals::run(&self.out, &name, &spec, self.cases_per_eval(), &self.opts)?;
        let outcomes = evals::outcomes(&self.out, &name, &spec, self.opts.tufts, &self.points)?;
        let mut mean = Vec::new();
        let mut se = Vec::new();
        for p in 0..self.points.len() {
            let (w, tufts) = point_w(&outcomes, p);
            let s = Summary::of(&w);
            if s.mean.is_none() {
                let at = &self.points[p];
                tracing::warn!(
                    evaluation = %name,
                    point = %format!("{}/{}", at.speed_rpm, at.gauge_thou),
                    "no case finished at this point: the evaluation's loss is infinite"
                );
            }
            mean.push(s.mean.unwrap_or(f64::NAN));
            se.push(sim_se(s.se.unwrap_or(0.0), &w, &tufts));
        }
        let means = PointMeans { mean, se };
        // A point with no finished case (every case failed) makes the loss infinite, so that the
        // search moves away from it (and a rerun, which finds the same evaluation, does too).
        let loss = match fit::loss(&means, &self.rows, &self.point_of) {
            l if l.is_finite() => l,
            _ => f64::INFINITY,
        };
        tracing::info!(evaluation = %name, role, values = ?values, loss, "calibration");
        Ok(Evaluated { name, role, values: values.to_vec(), means, loss, outcomes })
    }
}

/// The W of study point `p`'s done cases, and each one's tuft.
fn point_w(outcomes: &BTreeMap<evals::CaseId, evals::Outcome>, p: usize) -> (Vec<f64>, Vec<u32>) {
    outcomes.iter().filter(|(id, o)| id.0 == p && o.done).map(|(id, o)| (o.w, id.1)).unzip()
}

/// A simulated point mean's SE: its cases' SE, or with two tufts or more the larger of that and
/// the SE with each tuft a cluster, for W's cases share their tuft (BENCHMARKS, "A point's SE")
/// and the tufts of the measurement are not the simulation's. With one tuft only the cases' SE
/// can be had, and the report says that it misses the tufts' share.
fn sim_se(cases: f64, w: &[f64], tufts: &[u32]) -> f64 {
    shared::stats::cluster_se(w, tufts).map_or(cases, |(_, by_tuft)| cases.max(by_tuft))
}

/// Runs `tuftsweep study calibrate`.
pub fn calibrate(a: &CalibrateArgs) -> anyhow::Result<()> {
    let c = plan(a)?;
    let per_case = DEFAULT_CASE_SECONDS;
    let most = c.budget as f64 * c.cases_per_eval() as f64 * per_case / c.opts.workers as f64;
    if a.run.dry_run {
        use std::io::Write as _;
        let mut o = std::io::stdout().lock();
        writeln!(
            o,
            "calibration      {} inputs on {}, {} measured rows at {} points",
            c.inputs.len(),
            c.title,
            c.rows.len(),
            c.points.len()
        )?;
        for r in &c.inputs {
            writeln!(o, "{}", r.plan_line())?;
        }
        writeln!(o, "cases a point    {} (tufts 0..{} × {} layers)", c.tufts * c.layers, c.tufts, c.layers)?;
        writeln!(
            o,
            "budget           {} evaluations of {} cases: at most about {} with {} workers ({per_case} s of one core a case)",
            c.budget,
            c.cases_per_eval(),
            hours(most),
            c.opts.workers
        )?;
        return Ok(());
    }
    output_folder(&c.out, "--out")?;
    write_manifest(&c.out, &c.manifest)?;
    super::outcomes::write(&c.out, c.opts.seed.as_deref())?;
    tracing::info!(budget = c.budget, cases = c.cases_per_eval(), at_most = %hours(most), "calibration");
    if most > 3.0 * 3600.0 {
        tracing::warn!(
            "this calibration may take about {} here: narrow --params, --cases or --budget, or give it a whole node",
            hours(most)
        );
    }
    let start = std::time::Instant::now();
    let k = c.inputs.len();
    let mut log: Vec<Evaluated> = Vec::new();
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let simplex_budget = c.budget as usize - 2 * k;
    let u0: Vec<f64> = c.inputs.iter().map(|r| (r.base - r.low) / (r.high - r.low)).collect();
    let found = nelder_mead::minimise(&u0, STEP, TOL, |u| -> anyhow::Result<Option<f64>> {
        let values = c.values(u);
        let e = c.evaluate_cached(&values, "simplex", &mut log, &mut seen, simplex_budget)?;
        Ok(e)
    })?;
    let best_u = found.x.clone();
    let best = c.values(&best_u);
    // Central differences at the fit (one-sided at an end of a range).
    let mut jac = vec![vec![0.0; k]; c.rows.len()];
    for i in 0..k {
        let (mut up, mut down) = (best_u.clone(), best_u.clone());
        up[i] = (best_u[i] + H).min(1.0);
        down[i] = (best_u[i] - H).max(0.0);
        let (vu, vd) = (c.values(&up), c.values(&down));
        let limit = usize::MAX;
        c.evaluate_cached(&vu, "interval", &mut log, &mut seen, limit)?;
        c.evaluate_cached(&vd, "interval", &mut log, &mut seen, limit)?;
        let (eu, ed) = (&log[seen[&name_of(&vu)]], &log[seen[&name_of(&vd)]]);
        let dx = vu[i] - vd[i];
        for (r, &p) in c.point_of.iter().enumerate() {
            jac[r][i] = if dx != 0.0 { (eu.means.mean[p] - ed.means.mean[p]) / dx } else { 0.0 };
        }
    }
    let at_best = &log[seen[&name_of(&best)]];
    let at_base = &log[0];
    let residuals: Vec<f64> =
        c.rows.iter().zip(&c.point_of).map(|(r, &p)| at_best.means.mean[p] - r.w_percent).collect();
    let sim_se: Vec<f64> = c.point_of.iter().map(|&p| at_best.means.se[p]).collect();
    let intervals: Result<Vec<fit::Interval>, NoInterval> = fit::intervals(&best, &jac, &residuals, &sim_se, &c.rows);
    let fit_index = seen[&name_of(&best)];
    let boot = bootstrap::bootstrap(&log, fit_index, &c.rows, &c.point_of, c.points.len());
    // An evaluation of the interval's that beats the search's best says the search had not
    // converged; the fit stays the search's (where the derivatives were taken), and says so.
    let better = log.iter().filter(|e| e.loss < at_best.loss).min_by(|a, b| a.loss.total_cmp(&b.loss));
    output::write(
        &c,
        &output::Fit {
            log: &log,
            base: at_base,
            best: at_best,
            better,
            stop: found.stop,
            intervals,
            boot,
            elapsed: start.elapsed().as_secs_f64(),
        },
    )
}

/// The folder name of the evaluation at `values`.
fn name_of(values: &[f64]) -> String {
    let text: Vec<String> = values.iter().map(|v| format!("{v:e}")).collect();
    format!("e-{:016x}", shared::sweep::fnv1a64(text.join(",").as_bytes()))
}

impl Calibration {
    /// The loss at `values`: from `log` when it was evaluated, else run, unless `limit`
    /// evaluations are already in the log (`None`: the budget is spent).
    fn evaluate_cached(
        &self,
        values: &[f64],
        role: &'static str,
        log: &mut Vec<Evaluated>,
        seen: &mut BTreeMap<String, usize>,
        limit: usize,
    ) -> anyhow::Result<Option<f64>> {
        let name = name_of(values);
        if let Some(&i) = seen.get(&name) {
            return Ok(Some(log[i].loss));
        }
        if log.len() >= limit {
            return Ok(None);
        }
        let e = self.evaluate(values, role)?;
        let loss = e.loss;
        seen.insert(name, log.len());
        log.push(e);
        Ok(Some(loss))
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_points_se_takes_the_tufts_when_there_are_two() {
        // One tuft: the cases' SE, whatever the cases.
        assert_eq!(super::sim_se(1.5, &[40.0, 60.0], &[0, 0]), 1.5);
        // Tufts 10 pp apart: their SE (5) over the cases' 1.5.
        let w = [44.0, 46.0, 54.0, 56.0];
        assert!((super::sim_se(1.5, &w, &[0, 0, 1, 1]) - 5.0).abs() < 1e-12);
        // Tufts alike: the cases' SE stays.
        assert_eq!(super::sim_se(1.5, &[44.0, 56.0, 44.0, 56.0], &[0, 0, 1, 1]), 1.5);
    }
}
