//! `tuftsweep compare A... --against B...`: two sets of finished cases paired case by case, by
//! (speed, gauge, tuft, layer), never by key (the key hashes the configuration, so it differs
//! between the schemes being compared). This is issue 32's accuracy criterion as a command:
//!
//! - per point: n, both means, the paired ΔW = W_A − W_B with its SE, and the per-case RMS (the
//!   chaos a single case carries);
//! - pooled: the mean ΔW over every paired case with its 95 % Student-t interval;
//! - one common shift: χ² = Σ_p ((ΔW_p − ΔW̄)/SE_p)² about the inverse-variance weighted mean,
//!   on P − 1 degrees of freedom, and its p-value;
//! - the worst point against `within` + 2 SE;
//! - the time of both sides over the paired carded cases, and the invariants' distributions.
//!
//! A case enters when it is `done` on both sides and carded on at least one (a case that needs no
//! dynamics has W = 100 on both, which would only dilute the differences).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use shared::stats::{quantile_sorted, Summary};
use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::input::bad;

/// A cases file is at most this big (1M cases of a sweep's `cases.csv` are about 200 MB).
const MAX_FILE_BYTES: u64 = 512 << 20;

/// One finished case of one side.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// W, %.
    pub w: f64,
    /// Whether the teeth carded it.
    pub carded: bool,
    /// Seconds it took.
    pub seconds: f64,
    /// Deepest overlap, d_f; grip and card position errors, mm.
    pub invariants: [f64; 3],
}

/// (speed rpm, gauge thou, tuft, layer), speed and gauge as written.
pub type CaseId = (String, String, u32, u32);

/// A point in numeric order (speed, gauge × 1000), then as written.
type PointKey = (u64, u64, String, String);

/// What to compare.
#[derive(Debug)]
pub struct Plan {
    /// Side A: `cases.csv` files or run folders.
    pub a: Vec<PathBuf>,
    /// Side B.
    pub b: Vec<PathBuf>,
    /// The accuracy bound, pp.
    pub within: f64,
}

/// The invariants' names, in `Case::invariants` order, as `cases.csv` names them.
const INVARIANTS: [&str; 3] = ["penetration_df", "grip_error_mm", "card_error_mm"];

fn file_of(p: &Path) -> PathBuf {
    if p.is_dir() {
        p.join("cases.csv")
    } else {
        p.to_path_buf()
    }
}

/// Reads the `done` cases of one side; a case in two of its files is bad input.
pub fn read_side(paths: &[PathBuf]) -> anyhow::Result<(BTreeMap<CaseId, Case>, usize)> {
    let mut out = BTreeMap::new();
    let mut not_done = 0;
    for p in paths {
        let file = file_of(p);
        let text = shared::files::read_text(&file, MAX_FILE_BYTES).map_err(|e| {
            let hint = if p.is_dir() { " (a split run: `tuftsweep merge` it first)" } else { "" };
            bad(format!("{}: cannot read the cases: {e}{hint}", file.display()))
        })?;
        not_done += parse(&text, &file, &mut out)?;
    }
    Ok((out, not_done))
}

/// Parses one `cases.csv` into `out`; returns how many of its cases were not `done`.
fn parse(text: &str, file: &Path, out: &mut BTreeMap<CaseId, Case>) -> anyhow::Result<usize> {
    let mut rd = csv::Reader::from_reader(text.as_bytes());
    let at = |e: String| bad(format!("{}: {e}", file.display()));
    let header = rd.headers().map_err(|e| at(format!("the header: {e}")))?.clone();
    let col = |name: &str| header.iter().position(|h| h == name).ok_or_else(|| at(format!("no column `{name}`")));
    let id_cols = [col("speed_rpm")?, col("gauge_thou")?, col("tuft")?, col("layer")?];
    let (status, w, carded, seconds) = (col("status")?, col("w_percent")?, col("carded")?, col("seconds")?);
    let inv = [col(INVARIANTS[0])?, col(INVARIANTS[1])?, col(INVARIANTS[2])?];
    let mut not_done = 0;
    for (i, row) in rd.records().enumerate() {
        let line = i + 2;
        let row = row.map_err(|e| at(format!("line {line}: {e}")))?;
        let field = |c: usize| row.get(c).unwrap_or("");
        let num = |c: usize| -> anyhow::Result<f64> {
            let s = field(c);
            s.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                at(format!("line {line}, column `{}`: expected a finite number, found {s:?}", &header[c]))
            })
        };
        let int = |c: usize| -> anyhow::Result<u32> {
            field(c).parse::<u32>().map_err(|_| {
                at(format!("line {line}, column `{}`: expected a whole number, found {:?}", &header[c], field(c)))
            })
        };
        if field(status) != "done" {
            not_done += 1;
            continue;
        }
        num(id_cols[0])?;
        num(id_cols[1])?;
        let id = (field(id_cols[0]).to_string(), field(id_cols[1]).to_string(), int(id_cols[2])?, int(id_cols[3])?);
        let carded = match field(carded) {
            "true" => true,
            "false" => false,
            s => return Err(at(format!("line {line}, column `carded`: expected true or false, found {s:?}"))),
        };
        let case =
            Case { w: num(w)?, carded, seconds: num(seconds)?, invariants: [num(inv[0])?, num(inv[1])?, num(inv[2])?] };
        if out.insert(id.clone(), case).is_some() {
            return Err(at(format!(
                "line {line}: the case speed {} gauge {} tuft {} layer {} is already on this side",
                id.0, id.1, id.2, id.3
            )));
        }
    }
    Ok(not_done)
}

/// One point's paired differences.
#[derive(Clone, Debug)]
pub struct PointRow {
    /// Speed and gauge as written.
    pub point: (String, String),
    /// Mean W of A and of B.
    pub w: (f64, f64),
    /// The paired differences' summary.
    pub d: Summary,
    /// Per-case RMS of the differences.
    pub rms: f64,
}

/// The comparison.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// Per point, in point order.
    pub points: Vec<PointRow>,
    /// Every paired case's difference.
    pub pooled: Summary,
    /// χ² of one common shift, its degrees of freedom and p-value (points with an SE > 0, at least 2).
    pub chi2: Option<(f64, usize, f64)>,
    /// Paired cases, (seconds A, seconds B) over them.
    pub seconds: (Vec<f64>, Vec<f64>),
    /// Per invariant, both sides' values over the paired cases.
    pub invariants: [(Vec<f64>, Vec<f64>); 3],
    /// Cases only in A, only in B, and in both but carded on neither (left out).
    pub unpaired: (usize, usize, usize),
}

/// Pairs the two sides.
pub fn compare(a: &BTreeMap<CaseId, Case>, b: &BTreeMap<CaseId, Case>) -> Comparison {
    let mut by_point: BTreeMap<PointKey, Vec<(f64, f64)>> = BTreeMap::new();
    let mut all = Vec::new();
    let mut seconds = (Vec::new(), Vec::new());
    let mut invariants: [(Vec<f64>, Vec<f64>); 3] = Default::default();
    let (mut only_a, mut uncarded) = (0, 0);
    for (id, ca) in a {
        let Some(cb) = b.get(id) else {
            only_a += 1;
            continue;
        };
        if !(ca.carded || cb.carded) {
            uncarded += 1;
            continue;
        }
        // Points in numeric order, written as the files write them.
        let sort = |s: &str| s.parse::<f64>().map_or(0, |x| (x * 1000.0) as u64);
        by_point.entry((sort(&id.0), sort(&id.1), id.0.clone(), id.1.clone())).or_default().push((ca.w, cb.w));
        all.push(ca.w - cb.w);
        seconds.0.push(ca.seconds);
        seconds.1.push(cb.seconds);
        for (k, inv) in invariants.iter_mut().enumerate() {
            inv.0.push(ca.invariants[k]);
            inv.1.push(cb.invariants[k]);
        }
    }
    let points: Vec<PointRow> = by_point
        .into_iter()
        .map(|((_, _, s, g), ws)| {
            let n = ws.len() as f64;
            let d: Vec<f64> = ws.iter().map(|(x, y)| x - y).collect();
            let rms = (d.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
            let w = (ws.iter().map(|p| p.0).sum::<f64>() / n, ws.iter().map(|p| p.1).sum::<f64>() / n);
            PointRow { point: (s, g), w, d: Summary::of(&d), rms }
        })
        .collect();
    // Every case of B that A lacks: B's cases less those A shares with it.
    let only_b = b.len() - (a.len() - only_a);
    let unpaired = (only_a, only_b, uncarded);
    Comparison { chi2: common_shift(&points), points, pooled: Summary::of(&all), seconds, invariants, unpaired }
}

/// χ² of the points' ΔW about their inverse-variance weighted mean.
fn common_shift(points: &[PointRow]) -> Option<(f64, usize, f64)> {
    let ms: Vec<(f64, f64)> =
        points.iter().filter_map(|p| Some((p.d.mean?, p.d.se?))).filter(|&(_, se)| se > 0.0).collect();
    if ms.len() < 2 {
        return None;
    }
    let wsum: f64 = ms.iter().map(|(_, se)| 1.0 / (se * se)).sum();
    let mean = ms.iter().map(|(m, se)| m / (se * se)).sum::<f64>() / wsum;
    let chi2: f64 = ms.iter().map(|(m, se)| ((m - mean) / se).powi(2)).sum();
    let dof = ms.len() - 1;
    let p = ChiSquared::new(dof as f64).ok()?.sf(chi2);
    Some((chi2, dof, p))
}

fn fmt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "–".into(), |v| format!("{v:.digits$}"))
}

fn sorted(v: &[f64]) -> Vec<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s
}

fn spread(v: &[f64]) -> String {
    let s = sorted(v);
    let q = |p: f64| quantile_sorted(&s, p).map_or_else(|| "–".into(), |x| format!("{x:.3e}"));
    format!("{} / {} / {}", q(0.5), q(0.99), q(1.0))
}

/// The report, as Markdown.
/// `not_done`: cases of either side's files that are not `done`.
pub fn report(c: &Comparison, plan: &Plan, not_done: usize) -> String {
    let names = |ps: &[PathBuf]| ps.iter().map(|p| format!("`{}`", p.display())).collect::<Vec<_>>().join(", ");
    let mut s = String::new();
    let _ = writeln!(s, "# A against B, paired case by case (speed, gauge, tuft, layer)\n");
    let _ = writeln!(s, "- A: {}\n- B: {}", names(&plan.a), names(&plan.b));
    let (only_a, only_b, uncarded) = c.unpaired;
    let _ = writeln!(
        s,
        "- {} cases paired (done on both sides, carded on one at least); {uncarded} carded on neither left out; \
         {only_a} only in A, {only_b} only in B; {not_done} not done\n",
        c.pooled.n
    );
    let _ =
        writeln!(s, "| point | n | W A | W B | ΔW = A − B, pp | SE | case RMS | within {} pp + 2 SE |", plan.within);
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for p in &c.points {
        let ok = match (p.d.mean, p.d.se) {
            (Some(m), Some(se)) => {
                if m.abs() <= plan.within + 2.0 * se {
                    "yes"
                } else {
                    "**no**"
                }
            }
            _ => "–",
        };
        let _ = writeln!(
            s,
            "| {}/{} | {} | {:.2} | {:.2} | {} | {} | {:.1} | {ok} |",
            p.point.0,
            p.point.1,
            p.d.n,
            p.w.0,
            p.w.1,
            fmt(p.d.mean, 2),
            fmt(p.d.se, 2),
            p.rms
        );
    }
    let inside = match (c.pooled.ci95_low, c.pooled.ci95_high) {
        (Some(lo), Some(hi)) => {
            if lo >= -plan.within && hi <= plan.within {
                "inside"
            } else {
                "**not inside**"
            }
        }
        _ => "–",
    };
    let _ = writeln!(
        s,
        "\n- **Pooled:** ΔW = {} ± {} pp (95 % interval {} … {}): {inside} ±{} pp.",
        fmt(c.pooled.mean, 2),
        fmt(c.pooled.se, 2),
        fmt(c.pooled.ci95_low, 2),
        fmt(c.pooled.ci95_high, 2),
        plan.within
    );
    match c.chi2 {
        Some((x, dof, p)) => {
            let verdict = if p < 0.05 { "**rejected** at 5 %" } else { "not rejected at 5 %" };
            let _ =
                writeln!(s, "- **One common shift:** χ² = {x:.2} on {dof} degrees of freedom, p = {p:.3}: {verdict}.");
        }
        None => {
            let _ = writeln!(s, "- **One common shift:** fewer than two points with an SE: not tested.");
        }
    }
    let (ta, tb): (f64, f64) = (c.seconds.0.iter().sum(), c.seconds.1.iter().sum());
    let med = |v: &[f64]| quantile_sorted(&sorted(v), 0.5);
    let _ = writeln!(
        s,
        "- **Time** over the paired cases: A {ta:.0} s, B {tb:.0} s, A/B = {} (a case's median: A {} s, B {} s). \
         Compare times only between runs made on the same machine under the same load.",
        if tb > 0.0 { format!("{:.3}", ta / tb) } else { "–".into() },
        fmt(med(&c.seconds.0), 2),
        fmt(med(&c.seconds.1), 2)
    );
    let _ = writeln!(s, "\n| invariant over the paired cases | A: median / p99 / max | B: median / p99 / max |");
    let _ = writeln!(s, "|---|---|---|");
    for (k, name) in INVARIANTS.iter().enumerate() {
        let _ = writeln!(s, "| `{name}` | {} | {} |", spread(&c.invariants[k].0), spread(&c.invariants[k].1));
    }
    s
}

/// Runs the command: the report on stdout.
pub fn run(plan: &Plan) -> anyhow::Result<()> {
    if !(plan.within.is_finite() && plan.within > 0.0 && plan.within <= 100.0) {
        return Err(bad(format!("--within {}: expected a positive number of pp, at most 100", plan.within)));
    }
    let (a, nd_a) = read_side(&plan.a)?;
    let (b, nd_b) = read_side(&plan.b)?;
    let c = compare(&a, &b);
    if c.pooled.n == 0 {
        return Err(bad(format!(
            "no carded case is done on both sides ({} cases in A, {} in B, {} only in A)",
            a.len(),
            b.len(),
            c.unpaired.0
        )));
    }
    #[allow(clippy::print_stdout)]
    {
        print!("{}", report(&c, plan, nd_a + nd_b));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn side(rows: &[(&str, u32, f64, bool)]) -> BTreeMap<CaseId, Case> {
        rows.iter()
            .map(|&(p, layer, w, carded)| {
                let (s, g) = p.split_once('/').unwrap_or((p, "8"));
                ((s.into(), g.into(), 0, layer), Case { w, carded, seconds: 1.0, invariants: [0.01, 0.0, 0.0] })
            })
            .collect()
    }

    #[test]
    fn pairs_by_case_and_leaves_out_what_neither_side_carded() {
        let a = side(&[
            ("500/8", 1, 100.0, false),
            ("500/8", 2, 70.0, true),
            ("500/8", 3, 60.0, true),
            ("900/8", 2, 50.0, true),
        ]);
        let b = side(&[
            ("500/8", 1, 100.0, false),
            ("500/8", 2, 68.0, true),
            ("500/8", 3, 61.0, false),
            ("700/8", 2, 1.0, true),
        ]);
        let c = compare(&a, &b);
        assert_eq!(c.pooled.n, 2, "layer 1 carded on neither side, 900/8 and 700/8 on one side only");
        assert_eq!(c.unpaired, (1, 1, 1));
        assert_eq!(c.points.len(), 1);
        assert!((c.pooled.mean.unwrap_or(f64::NAN) - 0.5).abs() < 1e-12);
        assert!(c.chi2.is_none(), "one point: no test of a common shift");
    }

    /// Two points shifted alike do not reject one shift; two shifted far apart do.
    #[test]
    fn the_common_shift_test_sees_points_that_disagree() {
        let mk = |shift: [f64; 2]| {
            let mut a = Vec::new();
            let mut b = Vec::new();
            for (k, p) in ["500/8", "900/8"].iter().enumerate() {
                for l in 0..40u32 {
                    let noise = f64::from((l * 7919) % 13) - 6.0;
                    b.push((*p, l, 70.0, true));
                    a.push((*p, l, 70.0 + shift[k] + noise, true));
                }
            }
            compare(&side(&a), &side(&b))
        };
        let alike = mk([1.0, 1.0]).chi2.map_or(0.0, |c| c.2);
        let apart = mk([-4.0, 4.0]).chi2.map_or(1.0, |c| c.2);
        assert!(alike > 0.5, "p = {alike}");
        assert!(apart < 1e-6, "p = {apart}");
    }

    #[test]
    fn a_bad_file_names_the_line_and_the_column() {
        let mut out = BTreeMap::new();
        let head = "speed_rpm,gauge_thou,tuft,layer,status,w_percent,carded,seconds,penetration_df,grip_error_mm,card_error_mm\n";
        let text = format!("{head}500,8,0,1,done,abc,true,1,0,0,0\n");
        let e = parse(&text, Path::new("x.csv"), &mut out).err().map(|e| format!("{e:#}")).unwrap_or_default();
        assert!(e.contains("x.csv") && e.contains("line 2") && e.contains("w_percent"), "{e}");
        let e =
            parse("speed_rpm,tuft\n", Path::new("y.csv"), &mut out).err().map(|e| format!("{e:#}")).unwrap_or_default();
        assert!(e.contains("y.csv") && e.contains("gauge_thou"), "{e}");
        let twice = format!("{head}500,8,0,1,done,70,true,1,0,0,0\n500,8,0,1,done,71,true,1,0,0,0\n");
        let e =
            parse(&twice, Path::new("z.csv"), &mut BTreeMap::new()).err().map(|e| format!("{e:#}")).unwrap_or_default();
        assert!(e.contains("line 3") && e.contains("already"), "{e}");
    }
}
