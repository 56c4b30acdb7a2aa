//! `report.md`: the run at a glance, its configuration, the summary table, the comparison with
//! measurement, the plots, the solver's health and the time per case. Meant for people: numbers
//! are rounded here (the CSV and JSON files hold them exactly).

use std::fmt::Write;

use shared::stats::quantile_sorted;

use super::{files, CaseRecord, Comparison, Origin, PointSummary, RunResults};

/// Failed (or broken) cases listed one by one before the rest are only counted.
const MAX_LISTED: usize = 50;

/// A rounded value or `–`.
fn r(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "–".to_string(), |v| format!("{v:.digits$}"))
}

/// A value in scientific notation or `–`.
fn e(x: Option<f64>) -> String {
    x.map_or_else(|| "–".to_string(), |v| format!("{v:.2e}"))
}

/// A code fence longer than any run of backticks in `text`.
fn fence(text: &str) -> String {
    let longest = text.split(|c| c != '`').map(str::len).max().unwrap_or(0);
    "`".repeat(longest.max(2) + 1)
}

/// min, median, p95, max of the finite values.
fn spread(mut v: Vec<f64>) -> [Option<f64>; 4] {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    [0.0, 0.5, 0.95, 1.0].map(|q| quantile_sorted(&v, q))
}

fn time_row(out: &mut String, label: &str, cases: &[&CaseRecord]) {
    let secs: Vec<f64> = cases.iter().map(|c| c.summary.seconds).collect();
    let total: f64 = secs.iter().filter(|s| s.is_finite()).sum();
    let [_, median, p95, _] = spread(secs);
    let _ = writeln!(out, "| {label} | {} | {} | {} | {total:.1} |", cases.len(), r(median, 3), r(p95, 3));
}

/// A table of `cases` (at most [`MAX_LISTED`] rows, the rest counted), its last column `what`
/// holding `text` of each case.
fn case_table(
    out: &mut String,
    run: &RunResults,
    cases: &[&CaseRecord],
    what: &str,
    text: impl Fn(&CaseRecord) -> String,
) {
    let _ = writeln!(
        out,
        "| key | speed (rpm) | gauge (thou) | tuft | layer | attempts | {what} |\n|---|---:|---:|---:|---:|---:|---|"
    );
    for c in cases.iter().take(MAX_LISTED) {
        let (speed, gauge) =
            run.points.get(c.point as usize).map_or((f64::NAN, f64::NAN), |p| (p.at.speed_rpm, p.at.gauge_thou));
        let cell = text(c).replace('|', "\\|").replace('\n', " ");
        let _ =
            writeln!(out, "| `{}` | {speed} | {gauge} | {} | {} | {} | {cell} |", c.key(), c.tuft, c.layer, c.attempts);
    }
    if cases.len() > MAX_LISTED {
        let _ = writeln!(out, "\n… and {} more: see `{}`.", cases.len() - MAX_LISTED, files::CASES_CSV);
    }
    out.push('\n');
}

/// Renders `report.md`.
pub(super) fn render(run: &RunResults, points: &[PointSummary], comparison: Option<&Comparison>) -> String {
    let mut out = String::new();
    let done: Vec<&CaseRecord> = run.cases.iter().filter(|c| c.summary.is_done()).collect();
    let failed: Vec<&CaseRecord> = run.cases.iter().filter(|c| c.summary.is_failed()).collect();
    let _ = writeln!(out, "# {}\n", run.title);
    let how = match &run.origin {
        Origin::Run { wall_seconds, workers } => format!(
            "Wall time {wall_seconds:.1} s with {workers} workers ({:.2} cases/s)",
            if *wall_seconds > 0.0 { run.cases.len() as f64 / wall_seconds } else { 0.0 }
        ),
        Origin::Merge { shards, .. } => {
            format!("Merged from {shards} shards by `tuftsweep merge` (each shard's wall time is in its own report.md)")
        }
    };
    let _ = writeln!(
        out,
        "{} cases at {} points: {} done, {} failed. {how}. Configuration hash `{}`.\n",
        run.cases.len(),
        run.points.len(),
        done.len(),
        failed.len(),
        run.config_hash,
    );
    if let Origin::Merge { missing, .. } = &run.origin {
        let total: usize = missing.iter().map(|(_, keys)| keys.len()).sum();
        if total > 0 {
            let _ = writeln!(
                out,
                "**Partial:** {total} cases are not in these results yet (`tuftsweep merge --partial`); the \
                 summary is over the cases the shards' journals hold.\n"
            );
            let _ = writeln!(out, "| shard | cases missing | first keys |\n|---|---:|---|");
            for (shard, keys) in missing.iter().filter(|(_, k)| !k.is_empty()) {
                let first: Vec<String> = keys.iter().take(5).map(|k| format!("`{k}`")).collect();
                let _ = writeln!(out, "| {shard} | {} | {} |", keys.len(), first.join(" "));
            }
            out.push('\n');
        }
    }

    let f = fence(&run.config_toml);
    let _ = writeln!(out, "## Configuration\n\n{f}toml\n{}\n{f}\n", run.config_toml.trim_end());

    let _ = writeln!(out, "## Summary\n");
    let _ = writeln!(
        out,
        "W in %, over the finished cases; the interval is Student t, 95 %, from the cases' se. se by tuft is the \
         SE with each tuft a cluster: a tuft's layers share its fibres, and where it is the larger, the cases' se \
         and interval are too narrow. Exact values: `{}`, `{}`.\n",
        files::SUMMARY_CSV,
        files::SUMMARY_JSON
    );
    let _ = writeln!(
        out,
        "| speed (rpm) | gauge (thou) | series | cases | failed | carded | broken | mean W | sd | se | 95 % interval | \
         tufts | se by tuft |"
    );
    let _ = writeln!(out, "|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|");
    for p in points {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} – {} | {} | {} |",
            p.point.at.speed_rpm,
            p.point.at.gauge_thou,
            p.point.series.join(", "),
            p.cases,
            p.failed,
            p.carded,
            p.broken,
            r(p.w.mean, 3),
            r(p.w.sd, 3),
            r(p.w.se, 3),
            r(p.w.ci95_low, 3),
            r(p.w.ci95_high, 3),
            p.tufts,
            r(p.se_tufts, 3),
        );
    }
    out.push('\n');

    if let Some(c) = comparison {
        let _ = writeln!(out, "## Against measurement\n");
        let _ = writeln!(out, "Simulated mean W against measured W per series (pp = percentage points).\n");
        let _ = writeln!(out, "| series | along | n | Pearson r | p | Spearman ρ | MAE (pp) | relative MAE | RMSE (pp) | largest deviation (pp) |");
        let _ = writeln!(out, "|---|---|---:|---:|---:|---:|---:|---:|---:|---|");
        for s in &c.series {
            let d = s.deviations.as_ref();
            let largest = d.and_then(|d| s.pairs.get(d.largest.index).map(|p| (p, d.largest.deviation))).map_or_else(
                || "–".to_string(),
                |(p, dev)| format!("{dev:+.3} at {} rpm, {} thou", p.at.speed_rpm, p.at.gauge_thou),
            );
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                s.name,
                s.axis.name(),
                s.pairs.len(),
                r(s.pearson.map(|p| p.r), 4),
                r(s.pearson.map(|p| p.p), 4),
                r(s.spearman, 4),
                r(d.map(|d| d.mae), 3),
                r(d.and_then(|d| d.relative_mae), 4),
                r(d.map(|d| d.rmse), 3),
                largest,
            );
        }
        out.push('\n');
        for s in c.series.iter().filter(|s| !s.pairs.is_empty()) {
            let _ = writeln!(out, "Series `{}`:\n\n| speed (rpm) | gauge (thou) | simulated | measured | deviation |\n|---:|---:|---:|---:|---:|", s.name);
            for p in &s.pairs {
                let _ = writeln!(
                    out,
                    "| {} | {} | {:.3} | {:.3} | {:+.3} |",
                    p.at.speed_rpm,
                    p.at.gauge_thou,
                    p.simulated,
                    p.measured,
                    p.simulated - p.measured
                );
            }
            out.push('\n');
        }
        if !c.unmatched.is_empty() {
            let _ = writeln!(out, "Measured rows not compared:\n");
            for u in &c.unmatched {
                let m = u.measured;
                let _ = writeln!(
                    out,
                    "- {} rpm, {} thou, W {} %: {}",
                    m.at.speed_rpm, m.at.gauge_thou, m.w_percent, u.reason
                );
            }
            out.push('\n');
        }
    }

    let _ = writeln!(
        out,
        "## Plots\n\n![W against speed]({})\n\n![W against gauge]({})\n",
        files::W_VS_SPEED_SVG,
        files::W_VS_GAUGE_SVG
    );

    let _ = writeln!(out, "## Solver health\n");
    let [lo, med, p95, hi] = spread(done.iter().map(|c| c.summary.solver.worst_error).collect());
    let _ = writeln!(
        out,
        "Worst LCP error per finished case: min {}, median {}, p95 {}, max {}.",
        e(lo),
        e(med),
        e(p95),
        e(hi)
    );
    let [_, _, pen95, pen_max] = spread(done.iter().map(|c| c.summary.invariants.penetration).collect());
    let _ = writeln!(
        out,
        "Deepest overlap per case (fraction of the fibre diameter d_f): p95 {}, max {}.",
        e(pen95),
        e(pen_max)
    );
    let solvers = || run.cases.iter().map(|c| &c.summary.solver);
    let solves: u64 = solvers().map(|s| s.solves).sum();
    let fallbacks: u64 = solvers().map(|s| s.fallbacks).sum();
    let not_converged: u64 = solvers().map(|s| s.not_converged).sum();
    let nc_cases = solvers().filter(|s| s.not_converged > 0).count();
    let retried = run.cases.iter().filter(|c| c.attempts > 1).count();
    let _ = writeln!(
        out,
        "{solves} LCP solves: {fallbacks} answered by a fall-back, {not_converged} not converged (in {nc_cases} cases). \
         Cases that needed more than one attempt: {retried}.\n"
    );
    if failed.is_empty() {
        let _ = writeln!(out, "No case failed.\n");
    } else {
        let _ = writeln!(out, "Failed cases ({}):\n", failed.len());
        case_table(&mut out, run, &failed, "reason", |c| c.summary.failure().unwrap_or("(no reason given)").to_owned());
    }
    let broken: Vec<&CaseRecord> = done.iter().copied().filter(|c| c.summary.is_broken()).collect();
    if broken.is_empty() {
        let _ = writeln!(out, "Every finished case held the invariants.\n");
    } else {
        let _ = writeln!(
            out,
            "Cases that broke an invariant ({}; done, and counted in W; replay one with `tuftsweep case --speed S \
             --gauge G --tuft T --layer L`):\n",
            broken.len()
        );
        case_table(&mut out, run, &broken, "broken", |c| c.summary.broken_text());
    }

    let _ = writeln!(out, "## Time per case\n\nSeconds per case (the last attempt).\n");
    let _ = writeln!(out, "| cases | n | median | p95 | total |\n|---|---:|---:|---:|---:|");
    let all: Vec<&CaseRecord> = run.cases.iter().collect();
    time_row(&mut out, "all", &all);
    let carded: Vec<&CaseRecord> = done.iter().copied().filter(|c| c.summary.carded).collect();
    let not_carded: Vec<&CaseRecord> = done.iter().copied().filter(|c| !c.summary.carded).collect();
    time_row(&mut out, "carded", &carded);
    time_row(&mut out, "not carded", &not_carded);
    if !failed.is_empty() {
        time_row(&mut out, "failed", &failed);
    }
    out
}
