//! The bootstrap interval of a calibration's fit: resample the cases with replacement in two
//! stages, the tufts and then the layers within each tuft drawn (Davison & Hinkley 1997, §3.8:
//! a tuft's cases share its tuft's share of W, so the tufts are the units that vary; with one
//! tuft only the layers are drawn), the same draw at every evaluation and point (so the common
//! random numbers stay paired), and draw each measured row again from N(W, sd²) when the file
//! gives its sd; in each replicate the fit is the evaluation of least loss, and the interval is
//! the 2.5 % and 97.5 % percentiles of those fits. It sees the tufts' and layers' sampling and
//! the measurement's noise and no linearity is assumed, but it can only choose among the points
//! the search evaluated.

use std::collections::BTreeMap;

use shared::rng::Rng;

use super::fit::{loss, PointMeans};
use super::Evaluated;
use crate::report::Measured;

/// Replicates.
pub const REPLICATES: usize = 2000;
/// Their seed (fixed: the interval of a calibration is reproducible).
pub const SEED: u64 = 34;

/// The bootstrap's percentile interval of each input, and how often each evaluation was the fit.
#[derive(Clone, Debug, PartialEq)]
pub struct Bootstrap {
    /// (2.5 %, 97.5 %) of each input's fitted value over the replicates.
    pub intervals: Vec<(f64, f64)>,
    /// The share of replicates in which the best of all evaluations was the fit.
    pub best_share: f64,
}

/// The bootstrap over `log`'s evaluations; `best` is the index of the fit in `log`.
pub fn bootstrap(log: &[Evaluated], best: usize, rows: &[Measured], point_of: &[usize], points: usize) -> Bootstrap {
    // Each evaluation's W by case and point (NaN where not done).
    let mut ids: Vec<(u32, u32)> =
        log.iter().flat_map(|e| e.outcomes.keys().map(|&(_, t, l)| (t, l))).collect::<Vec<_>>();
    ids.sort_unstable();
    ids.dedup();
    let index: BTreeMap<(u32, u32), usize> = ids.iter().enumerate().map(|(i, &id)| (id, i)).collect();
    let table: Vec<Vec<Vec<f64>>> = log
        .iter()
        .map(|e| {
            let mut w = vec![vec![f64::NAN; ids.len()]; points];
            for (&(p, t, l), o) in &e.outcomes {
                if let (true, Some(&i)) = (o.done, index.get(&(t, l))) {
                    w[p][i] = o.w;
                }
            }
            w
        })
        .collect();
    let k = log.first().map_or(0, |e| e.values.len());
    let mut rng = Rng::new(SEED);
    let mut fits: Vec<Vec<f64>> = vec![Vec::with_capacity(REPLICATES); k];
    let mut best_count = 0usize;
    let mut counts = vec![0u32; ids.len()];
    let mut measured: Vec<Measured> = rows.to_vec();
    // Each tuft's run of indices in `ids` (sorted by tuft, then layer).
    let mut tufts: Vec<std::ops::Range<usize>> = Vec::new();
    for run in ids.chunk_by(|a, b| a.0 == b.0) {
        let start = tufts.last().map_or(0, |r| r.end);
        tufts.push(start..start + run.len());
    }
    for _ in 0..REPLICATES {
        counts.iter_mut().for_each(|c| *c = 0);
        for _ in 0..tufts.len() {
            // One tuft: nothing to draw (and the draws stay those of a one-stage bootstrap).
            let tuft = if tufts.len() == 1 { &tufts[0] } else { &tufts[rng.below(tufts.len())] };
            for _ in 0..tuft.len() {
                counts[tuft.start + rng.below(tuft.len())] += 1;
            }
        }
        for (m, r) in measured.iter_mut().zip(rows) {
            m.w_percent = r.w_percent + r.sd.map_or(0.0, |sd| sd * rng.normal());
        }
        let chosen = (0..log.len())
            .map(|e| {
                let mean = (0..points).map(|p| weighted_mean(&table[e][p], &counts)).collect();
                (e, loss(&PointMeans { mean, se: vec![0.0; points] }, &measured, point_of))
            })
            .filter(|(_, l)| l.is_finite())
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
            .map_or(best, |(e, _)| e);
        best_count += usize::from(chosen == best);
        for (i, f) in fits.iter_mut().enumerate() {
            f.push(log[chosen].values[i]);
        }
    }
    let intervals = fits
        .into_iter()
        .map(|mut v| {
            v.sort_by(f64::total_cmp);
            let q = |p: f64| shared::stats::quantile_sorted(&v, p).unwrap_or(f64::NAN);
            (q(0.025), q(0.975))
        })
        .collect();
    Bootstrap { intervals, best_share: best_count as f64 / REPLICATES as f64 }
}

/// Σ c_i w_i / Σ c_i over the cases with a W (NaN when none).
fn weighted_mean(w: &[f64], counts: &[u32]) -> f64 {
    let (mut s, mut n) = (0.0, 0u64);
    for (&w, &c) in w.iter().zip(counts) {
        if w.is_finite() && c > 0 {
            s += w * f64::from(c);
            n += u64::from(c);
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::report::Point;
    use crate::study::evals::Outcome;

    fn eval(value: f64, w: &[f64]) -> Evaluated {
        // One point; case (0, layer) has W w[layer].
        let cases: Vec<(u32, u32, f64)> = w.iter().enumerate().map(|(l, &w)| (0, l as u32, w)).collect();
        eval_cases(value, &cases)
    }

    fn eval_cases(value: f64, cases: &[(u32, u32, f64)]) -> Evaluated {
        // One point; case (tuft, layer) has W w.
        let outcomes =
            cases.iter().map(|&(t, l, w)| ((0, t, l), Outcome { w, carded: true, done: true, seconds: 1.0 })).collect();
        let mean = cases.iter().map(|c| c.2).sum::<f64>() / cases.len() as f64;
        Evaluated {
            name: format!("{value}"),
            role: "simplex",
            values: vec![value],
            means: PointMeans { mean: vec![mean], se: vec![0.0] },
            loss: 0.0,
            outcomes,
        }
    }

    #[test]
    fn a_clear_fit_is_chosen_every_time_and_a_tie_splits() {
        let rows = [Measured { at: Point::new(500.0, 8.0), w_percent: 50.0, sd: None }];
        // The evaluation at 2 is W = 50 on every case: the fit in every replicate.
        let log = vec![eval(1.0, &[30.0; 20]), eval(2.0, &[50.0; 20]), eval(3.0, &[70.0; 20])];
        let b = bootstrap(&log, 1, &rows, &[0], 1);
        assert_eq!((b.intervals[0], b.best_share), ((2.0, 2.0), 1.0));
        // Noisy cases: 40 or 60 at 2 and at 3 they're shifted; the resampling moves the fit.
        let noisy: Vec<f64> = (0..20).map(|i| if i % 2 == 0 { 44.0 } else { 58.0 }).collect();
        let shifted: Vec<f64> = noisy.iter().map(|w| w - 1.0).collect();
        let log = vec![eval(1.0, &[30.0; 20]), eval(2.0, &noisy), eval(3.0, &shifted)];
        let b = bootstrap(&log, 1, &rows, &[0], 1);
        assert_eq!(b.intervals[0], (2.0, 3.0));
        assert!(b.best_share > 0.2 && b.best_share < 0.9, "{}", b.best_share);
    }

    #[test]
    fn the_tufts_are_drawn_so_a_tufts_share_of_w_widens_the_interval() {
        // Two tufts of 20 layers, tuft 1 10 pp above tuft 0 at every value, the layers within a
        // tuft 1 pp apart. The fit at 2 has mean 50 = measured; 1 and 3 are 4 pp off.
        let rows = [Measured { at: Point::new(500.0, 8.0), w_percent: 50.0, sd: None }];
        let at = |value: f64, mean: f64| {
            let cases: Vec<(u32, u32, f64)> = (0..2u32)
                .flat_map(|t| {
                    (0..20u32).map(move |l| (t, l, mean - 5.0 + 10.0 * f64::from(t) + f64::from(l % 2) - 0.5))
                })
                .collect();
            eval_cases(value, &cases)
        };
        let log = vec![at(1.0, 46.0), at(2.0, 50.0), at(3.0, 54.0)];
        let b = bootstrap(&log, 1, &rows, &[0], 1);
        // Both tufts drawn as tuft 0 (a quarter of the replicates) put the mean 5 below, where 3
        // is the nearest; both as tuft 1 put it 5 above, where 1 is. Drawing the cases alone, the
        // mean moves by about 0.8 pp (its SE over the 40 cases) and 2 stays the fit
        // in all but about 1 % of the replicates.
        assert_eq!(b.intervals[0], (1.0, 3.0));
        assert!(b.best_share > 0.4 && b.best_share < 0.6, "{}", b.best_share);
        // The same cases with one tuft label: the one-stage draw of the cases.
        let one = |e: &Evaluated| {
            let cases: Vec<(u32, u32, f64)> =
                e.outcomes.iter().enumerate().map(|(i, (_, o))| (0, i as u32, o.w)).collect();
            eval_cases(e.values[0], &cases)
        };
        let b = bootstrap(&log.iter().map(one).collect::<Vec<_>>(), 1, &rows, &[0], 1);
        assert_eq!(b.intervals[0], (2.0, 2.0));
    }
}
