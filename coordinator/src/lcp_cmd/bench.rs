//! `tuftsweep lcp bench`: the methods side by side on seeded synthetic friction LCPs.
//!
//! Every problem is solved by every method at tolerance 1e-5 and again at 1e-8, in one process,
//! one after the other, so the times compare as ratios on this shared machine.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use shared::lcp::generator::{friction_lcp, synthetic_set};
use shared::lcp::{solve, Method, SolveOptions, SolveReport, Status};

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
}

const METHODS: [(Method, &str); 4] =
    [(Method::Auto, "auto"), (Method::FbNewton, "fb-newton"), (Method::Pgs, "pgs"), (Method::Lemke, "lemke")];
const TOLS: [f64; 2] = [1e-5, 1e-8];
const BUCKETS: [(usize, usize); 4] = [(0, 100), (100, 300), (300, 1000), (1000, usize::MAX)];

struct Row {
    problem: usize,
    n: usize,
    directions: usize,
    dense: bool,
    method: &'static str,
    tol: f64,
    /// None when the method was skipped.
    report: Option<SolveReport>,
}

impl Row {
    fn solved(&self) -> bool {
        self.report.as_ref().is_some_and(|r| r.status == Status::Converged)
    }
}

fn options(method: Method, tol: f64, limit: f64) -> SolveOptions {
    let mut o = SolveOptions { method, tol, ..SolveOptions::default() };
    o.newton.time_limit = Some(limit);
    o.pgs.time_limit = Some(limit);
    o.lemke.time_limit = Some(limit);
    o
}

/// Runs the benchmark and prints the tables.
pub fn run(plan: &Plan) -> anyhow::Result<()> {
    let set = synthetic_set(plan.count, plan.min_n, plan.max_n, plan.seed);
    let mut rows = Vec::new();
    for (i, p) in set.iter().enumerate() {
        let g = friction_lcp(p);
        let n = g.lcp.n();
        for (method, name) in METHODS {
            for tol in TOLS {
                let report = if method == Method::Lemke && n > plan.lemke_max_n {
                    None
                } else {
                    Some(solve(&g.lcp, &options(method, tol, plan.time_limit)))
                };
                rows.push(Row {
                    problem: i,
                    n,
                    directions: p.directions,
                    dense: p.contacts_per_fibre > 4.0,
                    method: name,
                    tol,
                    report,
                });
            }
        }
        tracing::info!(problem = i, n, "benchmarked");
    }
    if let Some(path) = &plan.csv {
        write_csv(path, &rows).with_context(|| format!("{}: cannot write the CSV", path.display()))?;
    }
    print_tables(plan, &rows)
}

fn write_csv(path: &PathBuf, rows: &[Row]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "problem,n,directions,dense,method,tol,status,error,iterations,seconds,final_method")?;
    for r in rows {
        match &r.report {
            Some(rep) => writeln!(
                f,
                "{},{},{},{},{},{:e},{:?},{:e},{},{:e},{:?}",
                r.problem,
                r.n,
                r.directions,
                r.dense,
                r.method,
                r.tol,
                rep.status,
                rep.error,
                rep.iterations,
                rep.seconds,
                rep.method
            )?,
            None => {
                writeln!(f, "{},{},{},{},{},{:e},skipped,,,,", r.problem, r.n, r.directions, r.dense, r.method, r.tol)?
            }
        }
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

fn select<'a>(rows: &'a [Row], method: &str, tol: f64, lo: usize, hi: usize) -> Vec<&'a Row> {
    rows.iter().filter(|r| r.method == method && r.tol == tol && r.n >= lo && r.n < hi).collect()
}

fn print_tables(plan: &Plan, rows: &[Row]) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    let problems = plan.count;
    writeln!(
        out,
        "{} seeded friction LCPs, {}–{} unknowns, seed {}, time limit {} s per solve\n",
        problems, plan.min_n, plan.max_n, plan.seed, plan.time_limit
    )?;
    writeln!(out, "Solved (status converged) per method and tolerance:\n")?;
    writeln!(out, "| method | solved to 1e-5 | solved to 1e-8 | run on |")?;
    writeln!(out, "|---|---|---|---|")?;
    for (_, name) in METHODS {
        let run_on = select(rows, name, 1e-5, 0, usize::MAX).iter().filter(|r| r.report.is_some()).count();
        let s5 = select(rows, name, 1e-5, 0, usize::MAX).iter().filter(|r| r.solved()).count();
        let s8 = select(rows, name, 1e-8, 0, usize::MAX).iter().filter(|r| r.solved()).count();
        writeln!(out, "| {name} | {s5} | {s8} | {run_on} |")?;
    }
    writeln!(out, "\nMedian seconds (and median iterations) over the problems of each size, solved or not; a solve that hit the limit counts at its time:\n")?;
    write!(out, "| unknowns | problems |")?;
    for (_, name) in METHODS {
        for tol in TOLS {
            write!(out, " {name} {tol:.0e} |")?;
        }
    }
    writeln!(out)?;
    writeln!(out, "|---|---|{}", "---|".repeat(METHODS.len() * TOLS.len()))?;
    for (lo, hi) in BUCKETS {
        let count = select(rows, "auto", 1e-5, lo, hi).len();
        if count == 0 {
            continue;
        }
        let label = if hi == usize::MAX { format!("≥ {lo}") } else { format!("{lo}–{}", hi - 1) };
        write!(out, "| {label} | {count} |")?;
        for (_, name) in METHODS {
            for tol in TOLS {
                let sel = select(rows, name, tol, lo, hi);
                let mut t: Vec<f64> = sel.iter().filter_map(|r| r.report.as_ref().map(|x| x.seconds)).collect();
                let mut it: Vec<f64> =
                    sel.iter().filter_map(|r| r.report.as_ref().map(|x| x.iterations as f64)).collect();
                if t.is_empty() {
                    write!(out, " skipped |")?;
                } else {
                    let solved = sel.iter().filter(|r| r.solved()).count();
                    write!(out, " {:.2e} s ({:.0} it, {solved}/{}) |", median(&mut t), median(&mut it), t.len())?;
                }
            }
        }
        writeln!(out)?;
    }
    // Speed ratios, per problem, in one run.
    writeln!(out, "\nPer-problem time ratios (median over the set; a solve that did not converge counts at its time, so a ratio against it is a lower bound):\n")?;
    for tol in TOLS {
        let auto = select(rows, "auto", tol, 0, usize::MAX);
        let pgs = select(rows, "pgs", tol, 0, usize::MAX);
        let mut ratios: Vec<f64> = auto
            .iter()
            .zip(&pgs)
            .filter_map(|(a, p)| Some(p.report.as_ref()?.seconds / a.report.as_ref()?.seconds))
            .collect();
        let mut ta: Vec<f64> = auto.iter().filter_map(|r| r.report.as_ref().map(|x| x.seconds)).collect();
        let mut tp: Vec<f64> = pgs.iter().filter_map(|r| r.report.as_ref().map(|x| x.seconds)).collect();
        let pgs_solved = pgs.iter().filter(|r| r.solved()).count();
        writeln!(
            out,
            "- to {tol:.0e}: median time auto {:.3e} s, PGS {:.3e} s (PGS solved {pgs_solved}/{}); median per-problem PGS/auto = {:.1}×",
            median(&mut ta),
            median(&mut tp),
            pgs.len(),
            median(&mut ratios)
        )?;
    }
    let fallbacks = select(rows, "auto", 1e-8, 0, usize::MAX)
        .iter()
        .filter(|r| r.report.as_ref().is_some_and(|x| x.stages.len() > 1))
        .count();
    writeln!(out, "- auto at 1e-8 needed a fall-back beyond plain FB Newton on {fallbacks} of {problems} problems")?;
    Ok(())
}
