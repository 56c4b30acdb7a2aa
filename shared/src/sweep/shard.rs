//! Shards of a sweep, for running it as a Slurm job array: shard `I/N` is a deterministic part of
//! the plan's cases; the N shards are disjoint and cover every case once.
//!
//! The cases are dealt round-robin, cases that need dynamics first, each kind in (point, layer,
//! tuft) order: every shard gets a fair share of the cases that cost (within one case of the
//! others, at every point and layer band), and the cases below the gauge (microseconds each) fill
//! in after them. A case's cost is set by its point and its layer far more than by its tuft, so
//! this stratified deal balances the shards' case-seconds better than a share by key would.

use std::fmt;
use std::str::FromStr;

use super::plan::{CasePlan, SweepPlan};
use crate::sim::below_gauge;

/// Shard `index` of `count` (0-based index).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// Its index, 0..count.
    pub index: u32,
    /// How many shards the sweep is split into.
    pub count: u32,
}

/// What is wrong with a shard's text or numbers.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected I/N with 0 ≤ I < N (e.g. 3/8), found {0:?}")]
pub struct ShardError(pub String);

impl Shard {
    /// Shard `index` of `count`, checked.
    pub fn new(index: u32, count: u32) -> Result<Self, ShardError> {
        if count == 0 || index >= count {
            return Err(ShardError(format!("{index}/{count}")));
        }
        Ok(Self { index, count })
    }

    /// The name of its run folder: `I-of-N`.
    pub fn folder_name(&self) -> String {
        format!("{}-of-{}", self.index, self.count)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = ShardError;
    fn from_str(s: &str) -> Result<Self, ShardError> {
        let bad = || ShardError(s.to_owned());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        Shard::new(i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?)
    }
}

impl SweepPlan {
    /// The index of the shard of `count` that each case of the plan belongs to, in the plan's case
    /// order (see the module documentation).
    pub fn shard_of_cases(&self, count: u32) -> Vec<u32> {
        let count = count.max(1) as usize;
        let heavy: Vec<bool> = self.cases.iter().map(|c| !below_gauge(&self.point(c).config, c.layer)).collect();
        let mut order: Vec<usize> = (0..self.cases.len()).collect();
        let rank = |i: &usize| {
            let c: &CasePlan = &self.cases[*i];
            (!heavy[*i], c.point, c.layer, c.tuft)
        };
        order.sort_by_key(rank);
        let mut shard = vec![0u32; self.cases.len()];
        for (k, &i) in order.iter().enumerate() {
            shard[i] = (k % count) as u32;
        }
        shard
    }

    /// The plan of shard `s`: the same sweep, points and series, with only its cases (in key
    /// order). The shards of one count are disjoint and cover the plan.
    pub fn shard(&self, s: Shard) -> SweepPlan {
        let of = self.shard_of_cases(s.count);
        let cases = self.cases.iter().zip(&of).filter(|(_, &k)| k == s.index).map(|(c, _)| *c).collect();
        SweepPlan { cases, ..self.clone() }
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;
    use std::path::Path;

    use proptest::prelude::*;

    use super::*;
    use crate::sweep::SweepSpec;

    fn plan() -> SweepPlan {
        let text = "[config.machine]\nlayers = 12\n[config.tuft]\ntufts = 3\n[grid]\nspeed_rpm = [500, 900]\ngauge_thou = [8, 16]\n";
        SweepSpec::from_toml_str(text, Path::new("s.toml")).unwrap().plan(None, None).unwrap()
    }

    #[test]
    fn shards_parse_and_refuse_what_is_not_one() {
        assert_eq!("3/8".parse(), Ok(Shard { index: 3, count: 8 }));
        assert_eq!(" 0 / 1 ".parse::<Shard>().map(|s| s.to_string()), Ok("0/1".to_owned()));
        for bad in ["8/8", "9/8", "0/0", "-1/4", "3", "a/b", "1/2/3", "", "1e3/2000"] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(e.to_string().starts_with("expected I/N with 0 ≤ I < N"), "{bad}: {e}");
        }
        assert_eq!(Shard::new(2, 5).unwrap().folder_name(), "2-of-5");
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        /// For any N from 1 to the number of cases, the shards are disjoint and cover every
        /// case once, and each shard's count of cases that need dynamics is within one of every
        /// other's, at every point too.
        #[test]
        fn shards_are_disjoint_covering_and_balanced_in_heavy_cases(n in 1u32..=144) {
            let p = plan();
            prop_assume!(n as usize <= p.cases.len());
            let mut seen = BTreeMap::new();
            let mut heavy = vec![BTreeMap::<u32, usize>::new(); n as usize];
            for i in 0..n {
                let s = p.shard(Shard::new(i, n).unwrap());
                prop_assert!(s.cases.windows(2).all(|w| w[0].key < w[1].key), "key order");
                for c in &s.cases {
                    prop_assert!(seen.insert(c.key, i).is_none(), "case {} in two shards", c.key);
                    if !below_gauge(&p.point(c).config, c.layer) {
                        *heavy[i as usize].entry(c.point).or_default() += 1;
                    }
                }
            }
            prop_assert_eq!(seen.len(), p.cases.len());
            let totals: Vec<usize> = heavy.iter().map(|h| h.values().sum()).collect();
            prop_assert!(totals.iter().max().unwrap() - totals.iter().min().unwrap() <= 1, "{:?}", totals);
            for point in 0..p.points.len() as u32 {
                let per: Vec<usize> = heavy.iter().map(|h| h.get(&point).copied().unwrap_or(0)).collect();
                prop_assert!(per.iter().max().unwrap() - per.iter().min().unwrap() <= 1, "point {}: {:?}", point, per);
            }
        }
    }

    /// The deal depends only on the plan: the same plan, the same shards, whatever the count
    /// asked before.
    #[test]
    fn the_deal_is_deterministic() {
        let (a, b) = (plan(), plan());
        assert_eq!(a.shard_of_cases(5), b.shard_of_cases(5));
        assert_eq!(a.shard(Shard::new(2, 5).unwrap()).cases, b.shard(Shard::new(2, 5).unwrap()).cases);
    }
}
