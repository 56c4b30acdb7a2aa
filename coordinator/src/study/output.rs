//! A study's results: the effects from the evaluations' outcomes, as CSV, a ranked report and a
//! plot (`tornado.svg` one at a time, `morris.svg` for the screening).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;

use super::analysis::{pair_tufts, pairs, Effect, Elementary, OatRow, Screening};
use super::evals::{CaseId, Outcome};
use super::inputs::shown;
use super::plan::{hours, Design, Study};
use super::plot;

/// The one-at-a-time table.
pub const SENSITIVITY_CSV: &str = "sensitivity.csv";
/// The screening's measures.
pub const MORRIS_CSV: &str = "morris.csv";
/// Each elementary effect.
pub const MORRIS_EFFECTS_CSV: &str = "morris-effects.csv";
/// The report.
pub const REPORT_MD: &str = "report.md";

/// Every one-at-a-time effect: evaluation 0 is the base, 1 + 2i and 2 + 2i input i's low and high.
pub fn one_at_a_time(study: &Study, results: &[BTreeMap<CaseId, Outcome>]) -> Vec<OatRow> {
    let mut rows = Vec::new();
    for (i, r) in study.inputs.iter().enumerate() {
        for (side, value) in [(false, r.low), (true, r.high)] {
            let e = 1 + 2 * i + usize::from(side);
            for point in 0..study.points.len() {
                let p = pairs(&results[0], &results[e], point);
                let effect = Effect::of(&p, r.base, value);
                let d: Vec<f64> = p.iter().map(|(a, b)| b - a).collect();
                let t = pair_tufts(&results[0], &results[e], point);
                let tufts = shared::stats::cluster_count(&t);
                let se_tufts = shared::stats::cluster_se(&d, &t).map(|c| c.1);
                rows.push(OatRow { input: i, high: side, point, value, effect, tufts, se_tufts });
            }
        }
    }
    rows
}

/// One elementary effect: trajectory, step, the input it moves, point, the effect.
pub struct EeRow {
    /// The trajectory.
    pub trajectory: usize,
    /// The step (1-based).
    pub step: usize,
    /// Index into the study's inputs.
    pub input: usize,
    /// Index into the study's points.
    pub point: usize,
    /// The effect.
    pub effect: Elementary,
}

/// Every elementary effect of the trajectories: evaluations t (k + 1) .. (t + 1)(k + 1).
pub fn elementary(study: &Study, results: &[BTreeMap<CaseId, Outcome>]) -> Vec<EeRow> {
    let Design::Morris { trajectories, .. } = &study.design else {
        return Vec::new();
    };
    let k = study.inputs.len();
    let mut rows = Vec::new();
    for (t, traj) in trajectories.iter().enumerate() {
        for (j, &i) in traj.order.iter().enumerate() {
            let (a, b) = (t * (k + 1) + j, t * (k + 1) + j + 1);
            let step = traj.points[j + 1][i] - traj.points[j][i];
            for point in 0..study.points.len() {
                let effect = Elementary::of(&pairs(&results[a], &results[b], point), step);
                rows.push(EeRow { trajectory: t, step: j + 1, input: i, point, effect });
            }
        }
    }
    rows
}

/// Morris's measures by (input, point).
pub fn screening(study: &Study, ee: &[EeRow]) -> Vec<Vec<Screening>> {
    (0..study.inputs.len())
        .map(|i| {
            (0..study.points.len())
                .map(|p| {
                    let e: Vec<Elementary> =
                        ee.iter().filter(|r| r.input == i && r.point == p).map(|r| r.effect).collect();
                    Screening::of(&e)
                })
                .collect()
        })
        .collect()
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |v| format!("{v:.4}"))
}

fn pt(study: &Study, p: usize) -> String {
    format!("{}/{}", study.points[p].speed_rpm, study.points[p].gauge_thou)
}

/// Inputs ranked by their largest |ΔW| over sides and points, largest first.
pub fn ranked(study: &Study, rows: &[OatRow]) -> Vec<(usize, f64)> {
    let mut rank: Vec<(usize, f64)> = (0..study.inputs.len())
        .map(|i| {
            let m = rows
                .iter()
                .filter(|r| r.input == i)
                .filter_map(|r| r.effect.dw.mean)
                .fold(0.0, |m: f64, d| m.max(d.abs()));
            (i, m)
        })
        .collect();
    rank.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    rank
}

/// Writes the results of a finished study into its folder.
pub fn write(study: &Study, results: &[BTreeMap<CaseId, Outcome>], tufts: &[u32], elapsed: f64) -> anyhow::Result<()> {
    let out = &study.out;
    let mut md = header(study, results, tufts, elapsed);
    match &study.design {
        Design::OneAtATime => {
            let rows = one_at_a_time(study, results);
            write_file(&out.join(SENSITIVITY_CSV), &oat_csv(study, &rows))?;
            oat_report(study, &rows, &mut md);
            plot::tornado(&out.join(plot::TORNADO_SVG), study, &rows, &ranked(study, &rows))?;
        }
        Design::Morris { .. } => {
            let ee = elementary(study, results);
            let s = screening(study, &ee);
            write_file(&out.join(MORRIS_CSV), &morris_csv(study, &s))?;
            write_file(&out.join(MORRIS_EFFECTS_CSV), &effects_csv(study, &ee))?;
            morris_report(study, &s, &mut md);
            plot::morris(&out.join(plot::MORRIS_SVG), study, &s)?;
        }
    }
    write_file(&out.join(REPORT_MD), &md)?;
    tracing::info!(report = %out.join(REPORT_MD).display(), "study results written");
    Ok(())
}

fn write_file(path: &Path, text: &str) -> anyhow::Result<()> {
    shared::files::write_atomic(path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))
}

fn oat_csv(study: &Study, rows: &[OatRow]) -> String {
    let mut s = String::from(
        "input,key,speed_rpm,gauge_thou,side,value,base_value,n,w_base,w_value,dw_pp,se_pp,ci95_low_pp,ci95_high_pp,\
         elasticity,elasticity_se,verdict,tufts,se_tufts_pp\n",
    );
    for r in rows {
        let inp = &study.inputs[r.input];
        let p = &study.points[r.point];
        let e = &r.effect;
        let (el, el_se) = e.elasticity.map_or((None, None), |(a, b)| (Some(a), Some(b)));
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            inp.input.name,
            inp.input.key,
            p.speed_rpm,
            p.gauge_thou,
            if r.high { "high" } else { "low" },
            r.value,
            inp.base,
            e.n,
            opt(Some(e.w_base).filter(|w| w.is_finite())),
            opt(Some(e.w_value).filter(|w| w.is_finite())),
            opt(e.dw.mean),
            opt(e.dw.se),
            opt(e.dw.ci95_low),
            opt(e.dw.ci95_high),
            opt(el),
            opt(el_se),
            e.verdict(),
            r.tufts,
            opt(r.se_tufts)
        );
    }
    s
}

fn morris_csv(study: &Study, s: &[Vec<Screening>]) -> String {
    let mut out =
        String::from("input,key,low,high,speed_rpm,gauge_thou,r,mu_star_pp,mu_star_se_pp,mu_pp,sigma_pp,noise_pp\n");
    for (i, per_point) in s.iter().enumerate() {
        let inp = &study.inputs[i];
        for (p, m) in per_point.iter().enumerate() {
            let at = &study.points[p];
            let f = |v: f64| opt(Some(v).filter(|v| v.is_finite()));
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{},{},{},{},{},{}",
                inp.input.name,
                inp.input.key,
                inp.low,
                inp.high,
                at.speed_rpm,
                at.gauge_thou,
                m.r,
                f(m.mu_star),
                f(m.mu_star_se),
                f(m.mu),
                f(m.sigma),
                f(m.noise)
            );
        }
    }
    out
}

fn effects_csv(study: &Study, ee: &[EeRow]) -> String {
    let mut out = String::from("trajectory,step,input,speed_rpm,gauge_thou,n,effect_pp,se_pp\n");
    for r in ee {
        let at = &study.points[r.point];
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{}",
            r.trajectory,
            r.step,
            study.inputs[r.input].input.name,
            at.speed_rpm,
            at.gauge_thou,
            r.effect.n,
            opt(r.effect.effect),
            opt(r.effect.se)
        );
    }
    out
}

/// The report's head: what was run, what it cost, what failed.
fn header(study: &Study, results: &[BTreeMap<CaseId, Outcome>], tufts: &[u32], elapsed: f64) -> String {
    let mut md = String::new();
    let design = match &study.design {
        Design::OneAtATime => "one at a time".to_owned(),
        Design::Morris { trajectories, seed } => {
            format!(
                "Morris screening, {} trajectories of {} levels, seed {seed}",
                trajectories.len(),
                super::design::LEVELS
            )
        }
    };
    let _ = writeln!(md, "# Sensitivity of W: {design}\n");
    let pts: Vec<String> = (0..study.points.len()).map(|p| pt(study, p)).collect();
    let _ = writeln!(md, "- Base: {}. Points (rpm/thou): {}.", study.title, pts.join(", "));
    if study.sequential.is_none() {
        let _ = writeln!(
            md,
            "- {} evaluations × {} cases a point (tufts 0..{} × {} layers), the same tufts and layers at every evaluation.",
            study.evaluations.len(),
            study.cases_per_point(),
            study.tufts,
            study.layers
        );
    } else {
        let _ = writeln!(
            md,
            "- {} evaluations, sequential: each started at {} cases a point (tufts 0..{} × {} layers){}; the same \
             tufts and layers at every evaluation. Cases a point: {}.",
            study.evaluations.len(),
            study.cases_per_point(),
            study.tufts,
            study.layers,
            study.growth(),
            study.sizes_text(tufts)
        );
    }
    let all: Vec<&Outcome> = results.iter().flat_map(|m| m.values()).collect();
    let failed = all.iter().filter(|o| !o.done).count();
    let core: f64 = all.iter().map(|o| o.seconds).sum();
    let _ = writeln!(
        md,
        "- {} cases, {failed} failed (left out of every pair); {} of one core in the cases; this command ran {}.",
        all.len(),
        hours(core),
        hours(elapsed)
    );
    let failing: Vec<String> = study
        .evaluations
        .iter()
        .zip(results)
        .filter_map(|((e, _), m)| {
            let f = m.values().filter(|o| !o.done).count();
            (f > 0).then(|| format!("{} {f} of {}", e.name, m.len()))
        })
        .collect();
    if !failing.is_empty() {
        let _ = writeln!(
            md,
            "- Failed cases by evaluation (their reasons are in `evals/NAME/cases.csv`): {}.",
            failing.join(", ")
        );
    }
    let _ = writeln!(
        md,
        "- A case pairs when it is done at both evaluations and carded at one of them. ΔW is the mean over the pairs \
         of W(value) − W(base) in percentage points, with its SE and 95 % Student-t interval.\n"
    );
    let _ = writeln!(md, "| input | key | low | base | high | range |\n|---|---|---|---|---|---|");
    for r in &study.inputs {
        let _ = writeln!(
            md,
            "| {} | `{}` | {} | {} | {} | {} |",
            r.input.name,
            r.input.key,
            shown(r.low),
            shown(r.base),
            shown(r.high),
            r.input.doc
        );
    }
    md.push('\n');
    md
}

fn pm(e: &Effect) -> String {
    match (e.dw.mean, e.dw.se) {
        (Some(m), Some(s)) => format!("{m:+.1} ± {s:.1}{}", if e.resolved() { "" } else { " (nr)" }),
        (Some(m), None) => format!("{m:+.1}"),
        _ => "–".to_owned(),
    }
}

fn oat_report(study: &Study, rows: &[OatRow], md: &mut String) {
    let rank = ranked(study, rows);
    let find = |i: usize, high: bool, p: usize| rows.iter().find(|r| r.input == i && r.high == high && r.point == p);
    let _ = writeln!(md, "## Inputs ranked by their largest |ΔW|\n");
    let _ = writeln!(
        md,
        "ΔW in pp at the low / the high value, ± its SE; (nr): not resolved, its 95 % interval holds 0. `tornado.svg` draws it.\n"
    );
    let mut head = String::from("| rank | input |");
    let mut rule = String::from("|---|---|");
    for p in 0..study.points.len() {
        let _ = write!(head, " {} low | {} high |", pt(study, p), pt(study, p));
        rule.push_str("---|---|");
    }
    let _ = writeln!(md, "{head}\n{rule}");
    for (rank_i, (i, _)) in rank.iter().enumerate() {
        let _ = write!(md, "| {} | {} |", rank_i + 1, study.inputs[*i].input.name);
        for p in 0..study.points.len() {
            for high in [false, true] {
                let _ = write!(md, " {} |", find(*i, high, p).map_or("–".into(), |r| pm(&r.effect)));
            }
        }
        md.push('\n');
    }
    let _ = writeln!(md, "\n## Elasticities (ΔW / W) / (Δx / x)\n");
    let _ = writeln!(
        md,
        "SE by tuft: the SE of ΔW with each tuft a cluster (cluster-robust, from two tufts): above the cases' SE where \
         the input's effect differs from tuft to tuft, which the cases' SE does not see.\n"
    );
    let _ = writeln!(
        md,
        "| input | point | side | n | tufts | W base | ΔW pp | 95 % interval | SE by tuft | elasticity | verdict |\n\
         |---|---|---|---|---|---|---|---|---|---|---|"
    );
    for (i, _) in &rank {
        for r in rows.iter().filter(|r| r.input == *i) {
            let e = &r.effect;
            let ci = match (e.dw.ci95_low, e.dw.ci95_high) {
                (Some(a), Some(b)) => format!("[{a:+.1}, {b:+.1}]"),
                _ => "–".into(),
            };
            let el = e.elasticity.map_or("–".into(), |(a, s)| format!("{a:+.3} ± {s:.3}"));
            let _ = writeln!(
                md,
                "| {} | {} | {} ({}) | {} | {} | {:.1} | {} | {ci} | {} | {el} | {} |",
                study.inputs[*i].input.name,
                pt(study, r.point),
                if r.high { "high" } else { "low" },
                shown(r.value),
                e.n,
                r.tufts,
                e.w_base,
                pm(e),
                r.se_tufts.map_or("–".into(), |s| format!("{s:.1}")),
                e.verdict()
            );
        }
    }
    let all = rows.len();
    let within = rows.iter().filter(|r| r.effect.dw.se.is_some_and(|s| s <= 1.0)).count();
    let resolved = rows.iter().filter(|r| r.effect.resolved()).count();
    let _ = writeln!(
        md,
        "\n{resolved} of {all} effects are resolved (95 % interval excludes 0); {within} of {all} have SE ≤ 1 pp. W per case \
         is chaotic: an effect not resolved here is bounded by its interval, not shown to be zero."
    );
}

fn morris_report(study: &Study, s: &[Vec<Screening>], md: &mut String) {
    let _ = writeln!(md, "## Inputs ranked by μ* (mean |elementary effect|), pp over the whole range\n");
    let _ = writeln!(
        md,
        "An elementary effect is the paired ΔW of one trajectory's step, divided by the step (⅔ of the range). σ is their \
         SD over the trajectories; noise is the RMS of their own SEs over the cases, the part of σ the chaos alone gives. \
         `morris.svg` draws μ* against σ.\n"
    );
    let mut order: Vec<usize> = (0..study.inputs.len()).collect();
    let score = |i: usize| s[i].iter().map(|m| m.mu_star).filter(|v| v.is_finite()).fold(0.0, f64::max);
    order.sort_by(|&a, &b| score(b).total_cmp(&score(a)).then(a.cmp(&b)));
    let _ = writeln!(md, "| rank | input | point | r | μ* ± SE | μ | σ | noise |\n|---|---|---|---|---|---|---|---|");
    for (k, &i) in order.iter().enumerate() {
        for (p, m) in s[i].iter().enumerate() {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {:.1} ± {:.1} | {:+.1} | {:.1} | {:.1} |",
                k + 1,
                study.inputs[i].input.name,
                pt(study, p),
                m.r,
                m.mu_star,
                m.mu_star_se,
                m.mu,
                m.sigma,
                m.noise
            );
        }
    }
}
