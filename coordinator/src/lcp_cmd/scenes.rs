//! `tuftsweep lcp bench --scenes DIR`: the methods side by side on LCPs recorded from real cases
//! (`tuftsweep case … --dump-lcp DIR`, one case's dump in DIR or one in each of its sub-folders),
//! with a Dolan–Moré performance profile.
//!
//! Every problem in DIR (each `NAME.mtx` with its `NAME.q`) is solved by every variant from z = 0
//! at the tolerance, one after the other in one process, so times compare as ratios on this
//! shared machine. The profile of a variant is ρ(τ), the share of problems it solved within τ
//! times the best variant's time on that problem (Dolan & Moré 2002; Acary, Brémond & Huber 2018
//! report friction solvers this way).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use shared::lcp::io::read_problem;
use shared::lcp::policy::solve_warm;
use shared::lcp::{Lcp, Method, SolveReport, Status};

use super::profile::{self, rho, TAUS};
use crate::input::BadInput;

/// What to run.
pub struct Plan {
    /// The folder of recorded problems.
    pub dir: PathBuf,
    /// The tolerance.
    pub tol: f64,
    /// Per method and problem, seconds.
    pub time_limit: f64,
    /// Per-problem CSV.
    pub csv: Option<PathBuf>,
    /// The performance profile as SVG (and its table as CSV beside it, `NAME.profile.csv`).
    pub profile: Option<PathBuf>,
}

/// A solver configuration under test.
struct Variant {
    name: &'static str,
    method: Method,
    /// `auto` with the sparse pivoting step off: the policy as it was before it.
    dense_only: bool,
}

const VARIANTS: [Variant; 6] = [
    Variant { name: "auto", method: Method::Auto, dense_only: false },
    Variant { name: "auto, dense Lemke only", method: Method::Auto, dense_only: true },
    Variant { name: "sparse-lemke", method: Method::SparseLemke, dense_only: false },
    Variant { name: "lemke", method: Method::Lemke, dense_only: false },
    Variant { name: "fb-newton", method: Method::FbNewton, dense_only: false },
    Variant { name: "pgs", method: Method::Pgs, dense_only: false },
];

/// The recorded problems of `dir` and of its sub-folders (one dump a folder), sorted by path.
fn problems(dir: &Path) -> anyhow::Result<Vec<(String, Lcp)>> {
    let bad = |m: String| anyhow::Error::new(BadInput).context(m);
    let read = |d: &Path| {
        std::fs::read_dir(d).map_err(|e| bad(format!("--scenes {}: cannot read the folder: {e}", d.display())))
    };
    let mut names = Vec::new();
    for path in read(dir)?.flatten().map(|e| e.path()) {
        if path.is_dir() {
            names.extend(read(&path)?.flatten().map(|e| e.path()));
        } else {
            names.push(path);
        }
    }
    names.retain(|p: &PathBuf| p.extension().is_some_and(|x| x == "mtx"));
    names.sort();
    if names.is_empty() {
        return Err(bad(format!(
            "--scenes {}: expected recorded problems (NAME.mtx with NAME.q, as `tuftsweep case --dump-lcp` writes), found none",
            dir.display()
        )));
    }
    names
        .into_iter()
        .map(|m| {
            let q = m.with_extension("q");
            let lcp = read_problem(&m, Some(&q)).map_err(|e| bad(e.to_string()))?;
            let name = m.strip_prefix(dir).unwrap_or(&m).with_extension("").display().to_string();
            Ok((name, lcp))
        })
        .collect()
}

/// Runs the benchmark, prints the tables, writes the CSV and the profile.
pub fn run(plan: &Plan) -> anyhow::Result<()> {
    super::positive("--time-limit", plan.time_limit)?;
    super::positive("--tol", plan.tol)?;
    for (path, flag) in [(&plan.csv, "--csv"), (&plan.profile, "--profile")] {
        if let Some(p) = path {
            crate::input::output_file(p, flag)?;
        }
    }
    let set = problems(&plan.dir)?;
    // results[v][p]; every variant runs on every problem (the dense tableau refuses the largest
    // itself: run, not solved).
    let mut results: Vec<Vec<SolveReport>> = vec![Vec::new(); VARIANTS.len()];
    for (name, lcp) in &set {
        for (v, var) in VARIANTS.iter().enumerate() {
            let o = super::variant_options(var.method, plan.tol, plan.time_limit, var.dense_only);
            results[v].push(solve_warm(lcp, &vec![0.0; lcp.n()], &o));
        }
        tracing::info!(problem = name.as_str(), n = lcp.n(), "benchmarked");
    }
    if let Some(path) = &plan.csv {
        write_csv(path, &set, &results).with_context(|| format!("{}: cannot write the CSV", path.display()))?;
    }
    let solved = |r: &SolveReport| (r.status == Status::Converged).then_some(r.seconds);
    let times: Vec<Vec<Option<f64>>> = results.iter().map(|v| v.iter().map(solved).collect()).collect();
    let profile = profile::profile(&times);
    if let Some(path) = &plan.profile {
        let names: Vec<&str> = VARIANTS.iter().map(|v| v.name).collect();
        let table = path.with_extension("profile.csv");
        profile::write_csv(&table, &names, &profile, set.len())
            .with_context(|| format!("{}: cannot write", table.display()))?;
        let title = format!("Performance profile: {} recorded scene LCPs to {:.0e}", set.len(), plan.tol);
        profile::plot(path, &names, &profile, set.len(), &title)?;
    }
    print_tables(plan, &set, &results, &profile)
}

fn write_csv(path: &Path, set: &[(String, Lcp)], results: &[Vec<SolveReport>]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "problem,n,variant,status,error,iterations,seconds,final_method,stages")?;
    for (p, (name, lcp)) in set.iter().enumerate() {
        for (v, var) in VARIANTS.iter().enumerate() {
            writeln!(f, "{name},{},\"{}\",{}", lcp.n(), var.name, super::report_cells(Some(&results[v][p])))?;
        }
    }
    f.flush()
}

fn print_tables(
    plan: &Plan,
    set: &[(String, Lcp)],
    results: &[Vec<SolveReport>],
    profile: &[Vec<f64>],
) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    let (lo, hi) = set.iter().fold((usize::MAX, 0), |(a, b), (_, l)| (a.min(l.n()), b.max(l.n())));
    writeln!(
        out,
        "{} recorded problems in {} ({lo}–{hi} unknowns), tolerance {:.0e}, from z = 0, time limit {} s a solve; `auto` is the policy for LCPs in general\n",
        set.len(),
        plan.dir.display(),
        plan.tol,
        plan.time_limit
    )?;
    writeln!(
        out,
        "| variant | solved | run on | median s | largest s | total s | reported converged above the tolerance |"
    )?;
    writeln!(out, "|---|---|---|---|---|---|---|")?;
    for (v, var) in VARIANTS.iter().enumerate() {
        let run = &results[v];
        let solved = run.iter().filter(|r| r.status == Status::Converged).count();
        let lying = run.iter().filter(|r| r.status == Status::Converged && r.error > plan.tol).count();
        let mut t: Vec<f64> = run.iter().map(|r| r.seconds).collect();
        t.sort_by(f64::total_cmp);
        let median = t.get(t.len() / 2).copied().unwrap_or(f64::NAN);
        let largest = t.last().copied().unwrap_or(f64::NAN);
        let total: f64 = t.iter().sum();
        writeln!(
            out,
            "| {} | {solved} | {} | {median:.3e} | {largest:.3e} | {total:.3} | {lying} |",
            var.name,
            run.len()
        )?;
    }
    writeln!(out, "\nPerformance profile ρ(τ), the share solved within τ × the fastest time:\n")?;
    write!(out, "| variant |")?;
    for tau in TAUS {
        write!(out, " τ = {tau} |")?;
    }
    writeln!(out, "\n|---|{}", "---|".repeat(TAUS.len()))?;
    for (v, var) in VARIANTS.iter().enumerate() {
        write!(out, "| {} |", var.name)?;
        for tau in TAUS {
            write!(out, " {:.2} |", rho(&profile[v], tau, set.len()))?;
        }
        writeln!(out)?;
    }
    Ok(())
}
