//! A Verlet list of near segment pairs [C: Verlet 1967's neighbour list with a skin, as in
//! molecular dynamics], kept across the steps of a case so that a step need not run the broad
//! phase over the whole scene.
//!
//! The list holds every pair (not adjacent on a fibre) whose distance at the segments' *reference*
//! positions is at most `reach`, with that distance. Each segment has its own reference position.
//! A segment whose end points have moved D from its reference is within D of it everywhere, so a
//! pair's distance now is at least its reference distance less D_i + D_j. Hence:
//!
//! - a pair **not** in the list is farther than `reach − D_i − D_j` now;
//! - a segment that has moved more than `(reach − limit) / 2` is *refreshed*: its reference is set
//!   to where it is, and its pairs are found again with the broad phase (over the references);
//! - after that every pair not in the list is farther than `limit`, and a listed pair whose
//!   reference distance less D_i + D_j exceeds `limit` is too.
//!
//! [`NearList::candidates`] so returns a superset of the pairs within `limit`, sorted, and the
//! caller's narrow phase finds exactly the pairs that the broad phase would have given it: the
//! answer does not depend on the list's history, only the work does.

use nalgebra::Vector3;

use super::broad_phase::{candidate_pairs_of, Segment};
use crate::geometry::closest_points;

/// Safety added to the bounds: far above the rounding of distances of mm-sized segments.
const SAFETY: f64 = 1e-9;

/// The near pairs of a scene, kept across steps.
#[derive(Clone, Debug, Default)]
pub struct NearList {
    /// The pairs' reference distance bound, mm.
    reach: f64,
    /// Per segment, its end points when last refreshed.
    refs: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// Sorted pairs (i < j) within `reach` at their references, with that distance.
    pairs: Vec<(u32, u32, f64)>,
    /// Full rebuilds and refreshed segments so far (for benchmarks and tests).
    pub rebuilds: u64,
    /// Segments refreshed one by one so far.
    pub refreshed: u64,
}

impl NearList {
    /// Every pair (i < j) with `active[i] || active[j]` whose distance may be at most `limit` —
    /// all pairs within it are among them — sorted, into `out`. `reach_factor` (> 1) sets how
    /// far beyond `limit` a rebuilt list looks; `cell` is the broad phase's cell size.
    pub fn candidates(
        &mut self,
        segs: &[Segment],
        active: &[bool],
        limit: f64,
        reach_factor: f64,
        cell: f64,
        out: &mut Vec<(usize, usize)>,
    ) {
        out.clear();
        let n = segs.len();
        // A list built for another scene, for a limit it leaves little room above (most segments
        // would be stale at once), or for a much larger one (it would be long), is rebuilt.
        if self.refs.len() != n || limit * 1.5 > self.reach || limit * reach_factor * 2.0 < self.reach {
            self.rebuild(segs, limit * reach_factor, cell);
        }
        let moved: Vec<f64> =
            segs.iter().zip(&self.refs).map(|(s, (a, b))| (s.a - a).norm().max((s.b - b).norm())).collect();
        let allowed = 0.5 * (self.reach - limit) - SAFETY;
        // (A non-finite displacement is stale too.)
        let stale: Vec<bool> = moved.iter().map(|&d| d.is_nan() || d > allowed).collect();
        let count = stale.iter().filter(|&&s| s).count();
        let moved = if count == 0 {
            moved
        } else if 2 * count > n {
            // Most of the scene moved: one rebuild is cheaper than refreshing each.
            self.rebuild(segs, self.reach, cell);
            vec![0.0; n]
        } else {
            self.refresh(segs, &stale, cell);
            moved.iter().zip(&stale).map(|(&d, &s)| if s { 0.0 } else { d }).collect()
        };
        for &(i, j, d) in &self.pairs {
            let (i, j) = (i as usize, j as usize);
            if (active[i] || active[j]) && d - moved[i] - moved[j] <= limit + SAFETY {
                out.push((i, j));
            }
        }
    }

    /// Every segment's reference set to where it is; the pairs within `reach` found anew.
    fn rebuild(&mut self, segs: &[Segment], reach: f64, cell: f64) {
        self.rebuilds += 1;
        self.reach = reach;
        self.refs = segs.iter().map(|s| (s.a, s.b)).collect();
        self.pairs = Self::within(segs, &vec![true; segs.len()], reach, cell);
    }

    /// The stale segments' references set to where they are, their pairs found anew.
    fn refresh(&mut self, segs: &[Segment], stale: &[bool], cell: f64) {
        for (k, s) in segs.iter().enumerate().filter(|&(k, _)| stale[k]) {
            self.refs[k] = (s.a, s.b);
            self.refreshed += 1;
        }
        let at_refs: Vec<Segment> = segs.iter().zip(&self.refs).map(|(s, &(a, b))| Segment { a, b, ..*s }).collect();
        let fresh = Self::within(&at_refs, stale, self.reach, cell);
        self.pairs.retain(|&(i, j, _)| !stale[i as usize] && !stale[j as usize]);
        self.pairs.extend(fresh);
        self.pairs.sort_unstable_by_key(|&(i, j, _)| (i, j));
    }

    /// The pairs with a segment in `mask` within `reach` of each other, sorted, with distances.
    fn within(segs: &[Segment], mask: &[bool], reach: f64, cell: f64) -> Vec<(u32, u32, f64)> {
        candidate_pairs_of(segs, mask, 0.5 * reach, cell)
            .into_iter()
            .filter_map(|(i, j)| {
                let d = closest_points(segs[i].a, segs[i].b, segs[j].a, segs[j].b).distance;
                (d <= reach).then_some((i as u32, j as u32, d))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn random_scene(r: &mut Rng, fibres: u32) -> Vec<Segment> {
        let mut out = Vec::new();
        for f in 0..fibres {
            let mut at = Vector3::new(r.range(0.0, 3.0), r.range(0.0, 1.0), r.range(0.0, 0.3));
            for k in 0..3 {
                let u = r.unit_vector();
                let next = at + Vector3::new(u[0], u[1], u[2]) * 0.5;
                out.push(Segment { fibre: f, index: k, a: at, b: next });
                at = next;
            }
        }
        out
    }

    /// Pairs within `limit`, by brute force.
    fn within(segs: &[Segment], active: &[bool], limit: f64) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for i in 0..segs.len() {
            for j in i + 1..segs.len() {
                let adjacent = segs[i].fibre == segs[j].fibre && segs[i].index.abs_diff(segs[j].index) <= 1;
                let d = closest_points(segs[i].a, segs[i].b, segs[j].a, segs[j].b).distance;
                if !adjacent && (active[i] || active[j]) && d <= limit {
                    out.push((i, j));
                }
            }
        }
        out
    }

    /// Over many steps of random motion (some segments fast, some still, the limit changing),
    /// the candidates always contain every pair within the limit, and the list was not simply
    /// rebuilt every step.
    #[test]
    fn candidates_contain_every_near_pair_as_the_scene_moves() {
        let mut r = Rng::new(11);
        let mut segs = random_scene(&mut r, 40);
        let speed: Vec<f64> = segs.iter().map(|_| if r.uniform() < 0.2 { 0.02 } else { 0.001 }).collect();
        let mut list = NearList::default();
        let mut out = Vec::new();
        for step in 0..200 {
            for (s, &v) in segs.iter_mut().zip(&speed) {
                let u = r.unit_vector();
                let d = Vector3::new(u[0], u[1], u[2]) * v;
                (s.a, s.b) = (s.a + d, s.b + d);
            }
            let limit = if step % 50 == 49 { 0.08 } else { 0.03 };
            let active: Vec<bool> = segs.iter().map(|_| r.uniform() < 0.7).collect();
            list.candidates(&segs, &active, limit, 3.0, 1.0, &mut out);
            let expect = within(&segs, &active, limit);
            assert!(out.windows(2).all(|w| w[0] < w[1]), "sorted, no repeats");
            for p in &expect {
                assert!(out.binary_search(p).is_ok(), "step {step}: {p:?} within {limit} is missing");
            }
            assert!(out.iter().all(|&(i, j)| active[i] || active[j]));
        }
        assert!(list.rebuilds < 40, "{} rebuilds in 200 steps", list.rebuilds);
        assert!(list.refreshed > 0);
    }
}
