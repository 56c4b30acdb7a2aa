//! A sequential one-at-a-time study (`--target-se S`): every evaluation starts at `--cases`, and
//! an evaluation grows, a tuft of all layers at a time or more, while one of its ΔW is neither
//! resolved nor has an SE ≤ S, up to `--max-cases`; the base grows with the largest. An effect
//! resolved early stops costing: the effects the whole-point table of issue 34 needed were 15
//! evaluations × 500 cases, most of them resolved at 100.
//!
//! The rounds are not stored: round k's sizes follow from the cases of round k − 1's sizes
//! alone (each evaluation's journal read up to its size), so a stopped study, rerun, replays the
//! same rounds and finds the same sizes, whatever a killed round left beyond them.

use std::collections::BTreeMap;

use super::analysis::{pairs, Effect};
use super::evals::{CaseId, Outcome};
use super::plan::{Sequential, Study};

/// A growth step's margin over the tufts the SE's 1/√n predicts, so that most effects get there
/// in one round rather than falling just short.
const MARGIN: f64 = 1.1;

/// Where a study stands: its round and each evaluation's tufts in it.
#[derive(Clone, Debug, PartialEq)]
pub struct Round {
    /// Rounds before this one (0: every evaluation at the study's first size).
    pub index: usize,
    /// Tufts 0..N of every evaluation in this round.
    pub tufts: Vec<u32>,
    /// Whether no round follows: without `--target-se` always; with it, when every evaluation is
    /// complete at this round and each of its ΔW resolved, bounded or at the most tufts.
    pub last: bool,
}

/// Whether `e` leaves the study wanting: not resolved, and its SE above `target` (or not known).
pub fn wanting(e: &Effect, target: f64) -> bool {
    !e.resolved() && e.dw.se.is_none_or(|se| se > target)
}

impl Study {
    /// Each evaluation's tufts when nothing grows.
    pub fn fixed_sizes(&self) -> Vec<u32> {
        vec![self.tufts; self.evaluations.len()]
    }

    /// Each evaluation's cases a point at `tufts`, for the plan and the report: `base 500, mu-low 150`.
    pub fn sizes_text(&self, tufts: &[u32]) -> String {
        let each: Vec<String> =
            self.evaluations.iter().zip(tufts).map(|((e, _), &t)| format!("{} {}", e.name, t * self.layers)).collect();
        each.join(", ")
    }

    /// Whether evaluation `i` has every case of tufts 0..`tufts` journalled.
    pub fn complete(&self, i: usize, tufts: u32) -> anyhow::Result<bool> {
        Ok(self.journalled(i, tufts)? == self.eval_cases(tufts))
    }

    /// The round the study is in, replayed from round 0 on the journals; without `--target-se`,
    /// the one round of fixed sizes.
    pub fn round(&self) -> anyhow::Result<Round> {
        let mut tufts = self.fixed_sizes();
        let Some(seq) = self.sequential else {
            return Ok(Round { index: 0, tufts, last: true });
        };
        for index in 0.. {
            if self.out.as_os_str().is_empty() {
                return Ok(Round { index, tufts, last: false });
            }
            for (i, &t) in tufts.iter().enumerate() {
                if !self.complete(i, t)? {
                    return Ok(Round { index, tufts, last: false });
                }
            }
            let results = self.outcomes(&tufts)?;
            let next = grow(self, &results, &tufts, seq);
            if next == tufts {
                return Ok(Round { index, tufts, last: true });
            }
            tufts = next;
        }
        unreachable!("every round grows an evaluation by a tuft at least, up to the most")
    }
}

/// The next round's tufts: each evaluation with a wanting ΔW grows to the tufts its worst one
/// needs (n × (SE / S)², with the margin), a tuft at least and the most at most; the base grows
/// to the largest evaluation.
fn grow(study: &Study, results: &[BTreeMap<CaseId, Outcome>], tufts: &[u32], seq: Sequential) -> Vec<u32> {
    let mut next = tufts.to_vec();
    for (i, (e, _)) in study.evaluations.iter().enumerate().skip(1) {
        if tufts[i] >= seq.max_tufts {
            continue;
        }
        let mut factor: Option<f64> = None;
        for p in 0..study.points.len() {
            // One at a time: the evaluation sets one input.
            let Some(&(input, value)) = e.values.first() else { continue };
            let effect = Effect::of(&pairs(&results[0], &results[i], p), study.inputs[input].base, value);
            if wanting(&effect, seq.target_se) {
                // Too few pairs to know the SE: double.
                let f = effect.dw.se.map_or(2.0, |se| (se / seq.target_se).powi(2));
                factor = Some(factor.map_or(f, |g: f64| g.max(f)));
            }
        }
        if let Some(f) = factor {
            let want = (f64::from(tufts[i]) * f * MARGIN).ceil() as u32;
            next[i] = want.clamp(tufts[i] + 1, seq.max_tufts);
        }
    }
    next[0] = next.iter().copied().max().unwrap_or(next[0]).max(next[0]);
    next
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::stats::Summary;

    fn effect(d: &[f64]) -> Effect {
        Effect { n: d.len(), w_base: 50.0, w_value: 50.0, dw: Summary::of(d), elasticity: None }
    }

    #[test]
    fn an_effect_wants_cases_only_while_unresolved_and_its_se_above_the_target() {
        // Resolved: its interval excludes 0, whatever its SE.
        assert!(!wanting(&effect(&[9.0, 11.0, 10.0, 12.0]), 0.1));
        // Unresolved with an SE of 0.5: wanting at a target of 0.25, bounded at 1.
        let d = [1.0, -1.0, 0.5, -0.5, 0.0, 0.2, -0.2, 1.2];
        let e = effect(&d);
        let se = e.dw.se.unwrap();
        assert!(!e.resolved() && se > 0.25 && se < 1.0, "{e:?}");
        assert!(wanting(&e, 0.25));
        assert!(!wanting(&e, 1.0));
        // One pair: no SE, wanting.
        assert!(wanting(&effect(&[0.0]), 1.0));
    }
}
