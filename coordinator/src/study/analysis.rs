//! A study's statistics, on paired cases: the same (point, tuft, layer) at two evaluations has the
//! same random numbers, so the per-case difference carries the input's effect and the model's
//! chaos, not the tufts' spread. A case pairs when it is done at both and carded at one at least
//! (as `tuftsweep compare`: a case with no dynamics has W = 100 at both and would only dilute).

use std::collections::BTreeMap;

use shared::stats::Summary;

use super::evals::{CaseId, Outcome};

/// Each paired case at point `point`: its id, W at the first evaluation, W at the second.
fn paired<'a>(
    a: &'a BTreeMap<CaseId, Outcome>,
    b: &'a BTreeMap<CaseId, Outcome>,
    point: usize,
) -> impl Iterator<Item = (CaseId, f64, f64)> + 'a {
    a.iter().filter(move |(id, _)| id.0 == point).filter_map(|(id, x)| {
        let y = b.get(id)?;
        (x.done && y.done && (x.carded || y.carded)).then_some((*id, x.w, y.w))
    })
}

/// (W at the first evaluation, W at the second) of each paired case at point `point`.
pub fn pairs(a: &BTreeMap<CaseId, Outcome>, b: &BTreeMap<CaseId, Outcome>, point: usize) -> Vec<(f64, f64)> {
    paired(a, b, point).map(|(_, x, y)| (x, y)).collect()
}

/// The tuft of each case [`pairs`] pairs, in its order.
pub fn pair_tufts(a: &BTreeMap<CaseId, Outcome>, b: &BTreeMap<CaseId, Outcome>, point: usize) -> Vec<u32> {
    paired(a, b, point).map(|(id, _, _)| id.1).collect()
}

/// One input's effect at one point and one side of its range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Effect {
    /// Paired cases.
    pub n: usize,
    /// Mean W at the base over them, %.
    pub w_base: f64,
    /// Mean W at the value, %.
    pub w_value: f64,
    /// ΔW = W(value) − W(base) over the paired cases, pp: mean, SE and 95 % Student-t interval.
    pub dw: Summary,
    /// The elasticity (ΔW / W) / (Δx / x) and its SE (the ratio estimator's, by the delta method),
    /// `None` below two pairs or where W at the base is 0.
    pub elasticity: Option<(f64, f64)>,
}

impl Effect {
    /// The effect of moving an input from `base` to `value` on `pairs` of (W at base, W at value).
    pub fn of(pairs: &[(f64, f64)], base: f64, value: f64) -> Self {
        let n = pairs.len();
        let d: Vec<f64> = pairs.iter().map(|(a, b)| b - a).collect();
        let mean = |f: &dyn Fn(&(f64, f64)) -> f64| pairs.iter().map(f).sum::<f64>() / n.max(1) as f64;
        let (w_base, w_value) = if n == 0 { (f64::NAN, f64::NAN) } else { (mean(&|p| p.0), mean(&|p| p.1)) };
        let dw = Summary::of(&d);
        let relative = (value - base) / base;
        let elasticity = match dw.mean {
            Some(dm) if n >= 2 && w_base > 0.0 && relative != 0.0 => {
                // r = d̄ / w̄; var(r) ≈ Σ (d_i − r w_i)² / (n (n − 1) w̄²).
                let r = dm / w_base;
                let ss: f64 = pairs.iter().map(|&(a, b)| ((b - a) - r * a).powi(2)).sum();
                let se = (ss / (n as f64 * (n as f64 - 1.0))).sqrt() / w_base;
                Some((r / relative, se / relative.abs()))
            }
            _ => None,
        };
        Self { n, w_base, w_value, dw, elasticity }
    }

    /// Whether the 95 % interval excludes 0.
    pub fn resolved(&self) -> bool {
        matches!((self.dw.ci95_low, self.dw.ci95_high), (Some(lo), Some(hi)) if lo > 0.0 || hi < 0.0)
    }

    /// The verdict for a table: `resolved`, or the bound the interval sets on |ΔW|.
    pub fn verdict(&self) -> String {
        match (self.dw.ci95_low, self.dw.ci95_high) {
            _ if self.resolved() => "resolved".to_owned(),
            (Some(lo), Some(hi)) => format!("within ±{:.1} pp", lo.abs().max(hi.abs())),
            _ => "too few pairs".to_owned(),
        }
    }
}

/// One row of the one-at-a-time table: input `input` at side `high` (else low), point `point`.
pub struct OatRow {
    /// Index into the study's inputs.
    pub input: usize,
    /// The high end of its range (else the low).
    pub high: bool,
    /// Index into the study's points.
    pub point: usize,
    /// Its value.
    pub value: f64,
    /// The effect.
    pub effect: Effect,
    /// The tufts its pairs come from.
    pub tufts: usize,
    /// Its SE with the tufts as clusters (`shared::stats::cluster_se`), from two tufts.
    pub se_tufts: Option<f64>,
}

/// One elementary effect of Morris's: an input's step on one trajectory at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Elementary {
    /// (W after − W before) / (the step on the unit range), pp per whole range, over the paired
    /// cases; `None` when none paired.
    pub effect: Option<f64>,
    /// Its SE over the cases (the chaos it carries).
    pub se: Option<f64>,
    /// Paired cases.
    pub n: usize,
}

impl Elementary {
    /// The effect of a step `step` (±Δ) on `pairs` of (W before, W after).
    pub fn of(pairs: &[(f64, f64)], step: f64) -> Self {
        let d: Vec<f64> = pairs.iter().map(|(a, b)| (b - a) / step).collect();
        let s = Summary::of(&d);
        Self { effect: s.mean, se: s.se, n: d.len() }
    }
}

/// Morris's measures of one input at one point over its trajectories.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Screening {
    /// Trajectories with an effect.
    pub r: usize,
    /// μ* = mean |EE| (Campolongo et al. 2007), pp per whole range.
    pub mu_star: f64,
    /// μ = mean EE.
    pub mu: f64,
    /// σ = SD of EE over the trajectories (interactions and non-linearity, and the chaos).
    pub sigma: f64,
    /// The SE of μ*, SD(|EE|) / √r.
    pub mu_star_se: f64,
    /// The root mean square of the effects' own SEs over the cases: how much of σ the chaos
    /// alone would give.
    pub noise: f64,
}

impl Screening {
    /// The measures of `effects` (one per trajectory).
    pub fn of(effects: &[Elementary]) -> Self {
        let ee: Vec<f64> = effects.iter().filter_map(|e| e.effect).collect();
        let abs: Vec<f64> = ee.iter().map(|e| e.abs()).collect();
        let (s, a) = (Summary::of(&ee), Summary::of(&abs));
        let ses: Vec<f64> = effects.iter().filter_map(|e| e.se).collect();
        let noise = (ses.iter().map(|s| s * s).sum::<f64>() / ses.len().max(1) as f64).sqrt();
        Self {
            r: ee.len(),
            mu_star: a.mean.unwrap_or(f64::NAN),
            mu: s.mean.unwrap_or(f64::NAN),
            sigma: s.sd.unwrap_or(f64::NAN),
            mu_star_se: a.se.unwrap_or(f64::NAN),
            noise,
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn outcome(w: f64, carded: bool) -> Outcome {
        Outcome { w, carded, done: w.is_finite(), seconds: 1.0 }
    }

    #[test]
    fn cases_pair_when_done_at_both_and_carded_at_one() {
        let a: BTreeMap<CaseId, Outcome> = [
            ((0, 0, 1), outcome(100.0, false)),
            ((0, 0, 2), outcome(50.0, true)),
            ((0, 0, 3), outcome(40.0, true)),
            ((0, 0, 4), outcome(f64::NAN, false)),
            ((1, 0, 2), outcome(60.0, true)),
        ]
        .into();
        let b: BTreeMap<CaseId, Outcome> = [
            ((0, 0, 1), outcome(100.0, false)),
            ((0, 0, 2), outcome(100.0, false)),
            ((0, 0, 4), outcome(70.0, true)),
            ((1, 0, 2), outcome(65.0, true)),
        ]
        .into();
        assert_eq!(pairs(&a, &b, 0), vec![(50.0, 100.0)]);
        assert_eq!(pairs(&a, &b, 1), vec![(60.0, 65.0)]);
    }

    #[test]
    fn an_effect_is_the_paired_mean_with_its_interval_and_elasticity() {
        // W rises by 5 ± 1 pp (alternating 4 and 6) from 50 when x goes 1 → 1.1: elasticity 1.
        let p: Vec<(f64, f64)> = (0..10).map(|i| (50.0, 50.0 + if i % 2 == 0 { 4.0 } else { 6.0 })).collect();
        let e = Effect::of(&p, 1.0, 1.1);
        assert_eq!(e.n, 10);
        assert!((e.dw.mean.unwrap() - 5.0).abs() < 1e-12);
        assert!((e.dw.se.unwrap() - (10.0f64 / 9.0).sqrt() / 10f64.sqrt()).abs() < 1e-12);
        let (el, se) = e.elasticity.unwrap();
        assert!((el - 1.0).abs() < 1e-9, "{el}");
        // Every w_i is 50, so the ratio's SE is the difference's over 50, per 0.1.
        assert!((se - e.dw.se.unwrap() / 50.0 / 0.1).abs() < 1e-9, "{se}");
        assert!(e.resolved() && e.verdict() == "resolved");
        // No effect at all: not resolved, bounded by its interval.
        let flat: Vec<(f64, f64)> = (0..10).map(|i| (50.0, 50.0 + if i % 2 == 0 { -1.0 } else { 1.0 })).collect();
        let f = Effect::of(&flat, 1.0, 0.9);
        assert!(!f.resolved() && f.verdict().starts_with("within ±0."), "{}", f.verdict());
        assert_eq!(Effect::of(&[], 1.0, 2.0).verdict(), "too few pairs");
    }

    #[test]
    fn screening_takes_the_mean_absolute_effect() {
        let ee = |e: f64| Elementary { effect: Some(e), se: Some(2.0), n: 5 };
        let s = Screening::of(&[ee(3.0), ee(-3.0), ee(6.0)]);
        assert_eq!((s.r, s.mu_star, s.mu), (3, 4.0, 2.0));
        assert!((s.sigma - 21f64.sqrt()).abs() < 1e-12 && (s.noise - 2.0).abs() < 1e-12);
        let e = Elementary::of(&[(10.0, 12.0), (20.0, 24.0)], -2.0 / 3.0);
        assert!((e.effect.unwrap() + 4.5).abs() < 1e-12 && e.n == 2);
    }
}
