//! `tuftsweep lcp bench`: the methods side by side on seeded synthetic friction LCPs.
//!
//! Every problem is solved by every variant at tolerance 1e-5 and again at 1e-8, in one process,
//! one after the other, so the times compare as ratios on this shared machine. Two scenarios:
//! *cold* (from z = 0) and *warm* (the problem with q perturbed by 1 %, started from the cold
//! solution: what consecutive sub-steps of a scene look like).

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use shared::lcp::policy::solve_warm;
use shared::lcp::policy::Warmup;
use shared::lcp::{Lcp, Method, SolveOptions, SolveReport, Status};
use shared::rng::Rng;
use shared::sim::synthetic::{friction_lcp, synthetic_set};

/// What to run.
pub struct Plan {
    /// Problems.
    pub count: usize,
    /// Smallest size.
    pub min_n: usize,
    /// Largest size.
    pub max_n: usize,
    /// Seed of the set.
    pub seed: u64,
    /// Per method and problem, seconds.
    pub time_limit: f64,
    /// Lemke is skipped above this size.
    pub lemke_max_n: usize,
    /// Per-problem CSV.
    pub csv: Option<PathBuf>,
    /// The largest friction coefficient of the set (μ uniform in [0.1, this]).
    pub mu_max: f64,
    /// The performance profile of the cold solves to 1e-8, as SVG (its table beside it, NAME.profile.csv).
    pub profile: Option<PathBuf>,
    /// A folder to write each problem to (Matrix Market and q).
    pub write_problems: Option<PathBuf>,
}

/// A solver configuration under test.
struct Variant {
    name: &'static str,
    method: Method,
    /// The warm-up of `auto` (None: the general one, [`Warmup::GENERAL`]).
    warmup: Option<Warmup>,
    /// Run in the warm scenario too.
    warm: bool,
    /// `auto` with the sparse pivoting step off: the policy as it was before it.
    dense_only: bool,
}

const VARIANTS: [Variant; 7] = [
    Variant { name: "auto", method: Method::Auto, warmup: None, warm: true, dense_only: false },
    Variant { name: "auto-dense-lemke", method: Method::Auto, warmup: None, warm: false, dense_only: true },
    Variant { name: "newton-first", method: Method::Auto, warmup: Some(Warmup::Off), warm: true, dense_only: false },
    Variant { name: "fb-newton", method: Method::FbNewton, warmup: None, warm: true, dense_only: false },
    Variant { name: "pgs", method: Method::Pgs, warmup: None, warm: true, dense_only: false },
    Variant { name: "lemke", method: Method::Lemke, warmup: None, warm: false, dense_only: false },
    Variant { name: "sparse-lemke", method: Method::SparseLemke, warmup: None, warm: false, dense_only: false },
];
const TOLS: [f64; 2] = [1e-5, 1e-8];
const BUCKETS: [(usize, usize); 4] = [(0, 100), (100, 300), (300, 1000), (1000, usize::MAX)];

struct Row {
    problem: usize,
    n: usize,
    directions: usize,
    dense: bool,
    warm: bool,
    variant: &'static str,
    tol: f64,
    /// None when the method was skipped.
    report: Option<SolveReport>,
}

impl Row {
    fn solved(&self) -> bool {
        self.report.as_ref().is_some_and(|r| r.status == Status::Converged)
    }
}

fn options(v: &Variant, tol: f64, limit: f64) -> SolveOptions {
    let o = super::variant_options(v.method, tol, limit, v.dense_only);
    SolveOptions { warmup: v.warmup.unwrap_or(o.warmup), ..o }
}

/// q perturbed by 1 % (relative, seeded): the next sub-step's problem.
fn perturbed(lcp: &Lcp, seed: u64) -> Lcp {
    let mut rng = Rng::new(seed);
    let mut next = lcp.clone();
    for q in &mut next.q {
        *q *= 1.0 + 0.01 * rng.normal();
    }
    next
}

/// Runs the benchmark and prints the tables.
pub fn run(plan: &Plan) -> anyhow::Result<()> {
    super::positive("--time-limit", plan.time_limit)?;
    if plan.count == 0 || plan.min_n == 0 || plan.min_n > plan.max_n {
        return Err(anyhow::Error::new(crate::input::BadInput).context(format!(
            "--count, --min-n, --max-n: expected count ≥ 1 and 1 ≤ min-n ≤ max-n, found {}, {}, {}",
            plan.count, plan.min_n, plan.max_n
        )));
    }
    for (path, flag) in [(&plan.csv, "--csv"), (&plan.profile, "--profile")] {
        if let Some(p) = path {
            crate::input::output_file(p, flag)?;
        }
    }
    if !(plan.mu_max.is_finite() && plan.mu_max > 0.1) {
        return Err(anyhow::Error::new(crate::input::BadInput).context(format!(
            "--mu-max: expected a number above 0.1 (μ is drawn from [0.1, it]), found {}",
            plan.mu_max
        )));
    }
    let set = synthetic_set(plan.count, plan.min_n, plan.max_n, plan.seed, plan.mu_max);
    let name = |i: usize| format!("synthetic-seed{}-{i:03}", plan.seed);
    if let Some(dir) = &plan.write_problems {
        crate::input::output_folder(dir, "--write-problems")?;
        if let Some(i) = (0..set.len()).find(|&i| dir.join(format!("{}.mtx", name(i))).exists()) {
            return Err(anyhow::Error::new(crate::input::BadInput).context(format!(
                "--write-problems {}: expected a folder without this set's problems, found {}.mtx (nothing was written)",
                dir.display(),
                name(i)
            )));
        }
        // All of them first, so that they are there before the (long) benchmark.
        for (i, p) in set.iter().enumerate() {
            let (g, n) = (friction_lcp(p), p.unknowns());
            let (m, q) = (dir.join(format!("{}.mtx", name(i))), dir.join(format!("{}.q", name(i))));
            let about = format!(
                "tuftsweep lcp bench --seed {} --count {} --min-n {} --max-n {} --mu-max {}: problem {i}, n {n}, \
                 {} contacts, {} directions, {} contacts a fibre",
                plan.seed,
                plan.count,
                plan.min_n,
                plan.max_n,
                plan.mu_max,
                p.contacts,
                p.directions,
                p.contacts_per_fibre
            );
            shared::lcp::io::matrix_market::write(&g.lcp, &m, &q, &[about])
                .with_context(|| format!("--write-problems: cannot write {}", m.display()))?;
        }
        tracing::info!(dir = %dir.display(), problems = set.len(), "problems written");
    }
    let mut rows = Vec::new();
    for (i, p) in set.iter().enumerate() {
        let g = friction_lcp(p);
        let n = g.lcp.n();
        let dense = p.contacts_per_fibre > 4.0;
        let reference = solve_warm(&g.lcp, &vec![0.0; n], &super::options(Method::Auto, 1e-10));
        let next = perturbed(&g.lcp, p.seed ^ 0x5eed);
        for v in &VARIANTS {
            for tol in TOLS {
                let skip = v.method == Method::Lemke && n > plan.lemke_max_n;
                let o = options(v, tol, plan.time_limit);
                let cold = (!skip).then(|| solve_warm(&g.lcp, &vec![0.0; n], &o));
                rows.push(Row {
                    problem: i,
                    n,
                    directions: p.directions,
                    dense,
                    warm: false,
                    variant: v.name,
                    tol,
                    report: cold,
                });
                if v.warm {
                    let warm = solve_warm(&next, &reference.z, &o);
                    rows.push(Row {
                        problem: i,
                        n,
                        directions: p.directions,
                        dense,
                        warm: true,
                        variant: v.name,
                        tol,
                        report: Some(warm),
                    });
                }
            }
        }
        tracing::info!(problem = i, n, "benchmarked");
    }
    if let Some(path) = &plan.csv {
        write_csv(path, &rows).with_context(|| format!("{}: cannot write the CSV", path.display()))?;
    }
    if let Some(path) = &plan.profile {
        write_profile(plan, path, &rows)?;
    }
    print_tables(plan, &rows)
}

/// The performance profile of the cold solves to 1e-8 (a skipped solve counts as unsolved).
fn write_profile(plan: &Plan, path: &std::path::Path, rows: &[Row]) -> anyhow::Result<()> {
    let names: Vec<&str> = VARIANTS.iter().map(|v| v.name).collect();
    let times: Vec<Vec<Option<f64>>> = names
        .iter()
        .map(|&name| {
            let sel = select(rows, false, name, 1e-8, 0, usize::MAX);
            sel.iter().map(|r| r.report.as_ref().filter(|x| x.status == Status::Converged).map(|x| x.seconds)).collect()
        })
        .collect();
    let profile = super::profile::profile(&times);
    let table = path.with_extension("profile.csv");
    super::profile::write_csv(&table, &names, &profile, plan.count)
        .with_context(|| format!("{}: cannot write", table.display()))?;
    let title = format!(
        "Performance profile: {} synthetic friction LCPs, {}–{} unknowns, to 1e-8, cold",
        plan.count, plan.min_n, plan.max_n
    );
    super::profile::plot(path, &names, &profile, plan.count, &title)
}

fn write_csv(path: &PathBuf, rows: &[Row]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "problem,n,directions,dense,scenario,variant,tol,status,error,iterations,seconds,final_method,stages")?;
    for r in rows {
        let scenario = if r.warm { "warm" } else { "cold" };
        write!(f, "{},{},{},{},{scenario},{},{:e},", r.problem, r.n, r.directions, r.dense, r.variant, r.tol)?;
        writeln!(f, "{}", super::report_cells(r.report.as_ref()))?;
    }
    f.flush()
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let k = v.len() / 2;
    if v.len() % 2 == 1 {
        v[k]
    } else {
        0.5 * (v[k - 1] + v[k])
    }
}

fn select<'a>(rows: &'a [Row], warm: bool, variant: &str, tol: f64, lo: usize, hi: usize) -> Vec<&'a Row> {
    rows.iter().filter(|r| r.warm == warm && r.variant == variant && r.tol == tol && r.n >= lo && r.n < hi).collect()
}

fn seconds(rows: &[&Row]) -> Vec<f64> {
    rows.iter().filter_map(|r| r.report.as_ref().map(|x| x.seconds)).collect()
}

fn print_tables(plan: &Plan, rows: &[Row]) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    let d = Warmup::GENERAL;
    writeln!(
        out,
        "{} seeded friction LCPs, {}–{} unknowns, seed {}, time limit {} s per solve; `auto` is the policy for LCPs in general (PGS warm-up while it contracts, {} sweeps at most), `newton-first` the same with no warm-up\n",
        plan.count, plan.min_n, plan.max_n, plan.seed, plan.time_limit, d.max_sweeps()
    )?;
    for warm in [false, true] {
        let scenario =
            if warm { "warm (q perturbed 1 %, started from the previous solution)" } else { "cold (from z = 0)" };
        writeln!(out, "### {scenario}\n")?;
        writeln!(out, "| variant | solved to 1e-5 | solved to 1e-8 | run on |")?;
        writeln!(out, "|---|---|---|---|")?;
        let variants: Vec<&Variant> = VARIANTS.iter().filter(|v| !warm || v.warm).collect();
        for v in &variants {
            let all5 = select(rows, warm, v.name, 1e-5, 0, usize::MAX);
            let run_on = all5.iter().filter(|r| r.report.is_some()).count();
            let s5 = all5.iter().filter(|r| r.solved()).count();
            let s8 = select(rows, warm, v.name, 1e-8, 0, usize::MAX).iter().filter(|r| r.solved()).count();
            writeln!(out, "| {} | {s5} | {s8} | {run_on} |", v.name)?;
        }
        writeln!(
            out,
            "\nMedian seconds, median iterations and solved/run per size (every solve counts, at the time it took):\n"
        )?;
        write!(out, "| unknowns | problems |")?;
        for v in &variants {
            for tol in TOLS {
                write!(out, " {} {tol:.0e} |", v.name)?;
            }
        }
        writeln!(out)?;
        writeln!(out, "|---|---|{}", "---|".repeat(variants.len() * TOLS.len()))?;
        for (lo, hi) in BUCKETS {
            let count = select(rows, warm, "auto", 1e-5, lo, hi).len();
            if count == 0 {
                continue;
            }
            let label = if hi == usize::MAX { format!("≥ {lo}") } else { format!("{lo}–{}", hi - 1) };
            write!(out, "| {label} | {count} |")?;
            for v in &variants {
                for tol in TOLS {
                    let sel = select(rows, warm, v.name, tol, lo, hi);
                    let mut t = seconds(&sel);
                    let mut it: Vec<f64> =
                        sel.iter().filter_map(|r| r.report.as_ref().map(|x| x.iterations as f64)).collect();
                    if t.is_empty() {
                        write!(out, " skipped |")?;
                    } else {
                        let solved = sel.iter().filter(|r| r.solved()).count();
                        write!(out, " {:.2e} s, {:.0} it, {solved}/{} |", median(&mut t), median(&mut it), t.len())?;
                    }
                }
            }
            writeln!(out)?;
        }
        writeln!(out, "\nSpeed of auto against the others, per problem (median of t_other / t_auto; above 1 means auto is faster; an unconverged solve counts at its time):\n")?;
        for tol in TOLS {
            let auto = select(rows, warm, "auto", tol, 0, usize::MAX);
            let mut parts = Vec::new();
            for v in variants.iter().filter(|v| v.name != "auto") {
                let other = select(rows, warm, v.name, tol, 0, usize::MAX);
                let mut ratios: Vec<f64> = auto
                    .iter()
                    .zip(&other)
                    .filter_map(|(a, o)| Some(o.report.as_ref()?.seconds / a.report.as_ref()?.seconds))
                    .collect();
                parts.push(format!("{} {:.2}×", v.name, median(&mut ratios)));
            }
            let mut ta = seconds(&auto);
            writeln!(out, "- to {tol:.0e} (auto median {:.2e} s): {}", median(&mut ta), parts.join(", "))?;
        }
        let fallbacks = select(rows, warm, "auto", 1e-8, 0, usize::MAX)
            .iter()
            .filter(|r| {
                r.report.as_ref().is_some_and(|x| {
                    x.stages.iter().any(|s| {
                        !matches!(
                            s.method,
                            shared::lcp::report::MethodUsed::FbNewton | shared::lcp::report::MethodUsed::Pgs
                        )
                    })
                })
            })
            .count();
        writeln!(
            out,
            "- auto at 1e-8 went past Newton (proximal or Lemke) on {fallbacks} of {} problems\n",
            plan.count
        )?;
    }
    Ok(())
}
