//! `tuftsweep lcp …`: solve one problem, check a collection against its references, benchmark.

pub mod bench;
pub mod profile;
pub mod scenes;

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use anyhow::{bail, Context};
use shared::lcp::io::read_problem;
use shared::lcp::policy::Warmup;
use shared::lcp::{solve as solve_lcp, Method, SolveOptions, Status};

use crate::input::BadInput;

/// Options for `method` at tolerance `tol`, with the warm-up for LCPs in general
/// ([`Warmup::GENERAL`]).
pub fn options(method: Method, tol: f64) -> SolveOptions {
    SolveOptions { method, tol, warmup: Warmup::GENERAL, ..SolveOptions::default() }
}

/// The benchmarks' options of a variant: `method` at `tol` with a time limit; `dense_only` turns
/// `auto`'s sparse pivoting step off (the policy before it).
pub fn variant_options(method: Method, tol: f64, time_limit: f64, dense_only: bool) -> SolveOptions {
    let o = SolveOptions { time_limit: Some(time_limit), ..options(method, tol) };
    SolveOptions { sparse_lemke_min_n: if dense_only { usize::MAX } else { o.sparse_lemke_min_n }, ..o }
}

/// A solve's CSV cells of the benchmarks: status, error, iterations, seconds, final method,
/// stages (`skipped` and empty cells for a solve not run).
pub fn report_cells(r: Option<&shared::lcp::SolveReport>) -> String {
    match r {
        Some(x) => {
            format!("{:?},{:e},{},{:e},{:?},{}", x.status, x.error, x.iterations, x.seconds, x.method, x.stages.len())
        }
        None => "skipped,,,,,".to_string(),
    }
}

/// Checks that a command-line number is finite and positive (bad input otherwise).
pub fn positive(flag: &str, v: f64) -> anyhow::Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(anyhow::Error::new(BadInput).context(format!("{flag}: expected a finite positive number, found {v}")))
    }
}

/// `tuftsweep lcp solve`.
pub fn solve(
    problem: &Path,
    q: Option<&Path>,
    method: Method,
    tol: f64,
    json: bool,
    time_limit: Option<f64>,
) -> anyhow::Result<()> {
    positive("--tol", tol)?;
    let lcp = read_problem(problem, q).map_err(|e| anyhow::Error::new(BadInput).context(e.to_string()))?;
    let report = solve_lcp(&lcp, &SolveOptions { time_limit, ..options(method, tol) });
    let mut out = std::io::stdout().lock();
    if json {
        serde_json::to_writer(&mut out, &report)?;
        writeln!(out)?;
    } else {
        writeln!(out, "n          {}", report.n)?;
        writeln!(out, "status     {}", status_name(report.status))?;
        writeln!(out, "error      {:.3e} (tolerance {:.1e})", report.error, report.tol)?;
        writeln!(out, "method     {}", serde_json::to_string(&report.method)?.trim_matches('"'))?;
        writeln!(out, "iterations {}", report.iterations)?;
        writeln!(out, "seconds    {:.6}", report.seconds)?;
        for s in &report.stages {
            writeln!(
                out,
                "  stage {:<15} {:>6} it  {:<18} error {:.3e}  {:.6} s",
                serde_json::to_string(&s.method)?.trim_matches('"'),
                s.iterations,
                serde_json::to_string(&s.termination)?.trim_matches('"'),
                s.error,
                s.seconds
            )?;
        }
        writeln!(out, "z          {:?}", report.z)?;
    }
    Ok(())
}

fn status_name(s: Status) -> &'static str {
    match s {
        Status::Converged => "converged",
        Status::Infeasible => "infeasible",
        Status::NotConverged => "not_converged",
    }
}

/// `tuftsweep lcp check DIR`.
pub fn check(dir: &Path, tol: f64, method: Method) -> anyhow::Result<()> {
    positive("--tol", tol)?;
    let refs_path = dir.join("reference_solutions.json");
    let refs_text = shared::files::read_text(&refs_path, 16 << 20)
        .with_context(|| format!("{}: cannot read the reference solutions", refs_path.display()))
        .context(BadInput)?;
    let refs: BTreeMap<String, serde_json::Value> = serde_json::from_str(&refs_text)
        .with_context(|| format!("{}: expected a JSON object mapping file names to references", refs_path.display()))
        .context(BadInput)?;
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list the folder", dir.display()))
        .context(BadInput)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "dat"))
        .collect();
    files.sort();
    let mut out = std::io::stdout().lock();
    writeln!(out, "| problem | n | expected | status | error | method | iterations | seconds | ok |")?;
    writeln!(out, "|---|---|---|---|---|---|---|---|---|")?;
    let mut failures = Vec::new();
    for f in &files {
        let name = f.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let lcp = match read_problem(f, None) {
            Ok(lcp) => lcp,
            Err(e) => {
                // One unreadable file is a failed check, not the end of the run.
                writeln!(out, "| {name} | – | – | unreadable: {e} | – | – | – | – | NO |")?;
                failures.push(name.clone());
                continue;
            }
        };
        let report = solve_lcp(&lcp, &options(method, tol));
        let expected = match refs.get(&name) {
            Some(r) if r.get("z_ref").is_some() => Some(Status::Converged),
            Some(_) => Some(Status::Infeasible),
            None => None,
        };
        let ok = match expected {
            Some(Status::Converged) => report.status == Status::Converged && report.error <= tol,
            Some(s) => report.status == s,
            None => true,
        };
        if !ok {
            failures.push(name.clone());
        }
        writeln!(
            out,
            "| {} | {} | {} | {} | {:.2e} | {} | {} | {:.2e} | {} |",
            name,
            report.n,
            expected.map_or("no reference", status_name),
            status_name(report.status),
            report.error,
            serde_json::to_string(&report.method)?.trim_matches('"'),
            report.iterations,
            report.seconds,
            if ok { "yes" } else { "NO" }
        )?;
    }
    writeln!(out, "\n{} passed, {} failed", files.len() - failures.len(), failures.len())?;
    if !failures.is_empty() {
        bail!("{} problem(s) not solved as expected at tolerance {tol:e}: {}", failures.len(), failures.join(", "));
    }
    Ok(())
}
