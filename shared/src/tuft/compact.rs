//! Compaction [R], in two stages. First **gap closing** (`close`): near fibre pairs are brought to
//! touching by rigid moves and turns of whole fibres; this makes the contacts (several per fibre).
//! Then **pulling in the outsiders**: fibres outside the largest touching assembly move towards
//! it in small steps (at most half a radius a step, so no fibre passes through another), overlaps
//! are resolved after each step by moving whole fibres apart (rigid translations keep the joints
//! intact), until the tuft is one assembly in which every fibre touches another. Only outsiders
//! move, so the assembly is never squeezed and its overlaps resolve; overlaps are resolved to zero
//! gap, so every contact made is a touching contact (gap ≤ the tolerance of docs/model.md §8).
//!
//! Drawing the whole tuft together instead (an earlier option) squeezed it: measured on tufts
//! 0–2, 4.7–5.0 contacts per fibre cost overlaps of 0.13–0.21 d_f and 45 s a tuft.

use nalgebra::Vector3;

use super::close::close_gaps;
use crate::budget::Budget;
use crate::contact::{candidate_pairs, segments_of};
use crate::evaluate::{touching_pairs, UnionFind};
use crate::geometry::{capsule_gap, contact_normal};

/// Parameters of compaction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompactParams {
    /// Fibre radius, mm.
    pub radius: f64,
    /// Touching tolerance, mm.
    pub touching: f64,
    /// Fraction of its distance to the assembly's centroid an outsider moves per step [0.05].
    pub pull: f64,
    /// Steps at most [20 000].
    pub max_steps: usize,
    /// Overlap-resolution passes at most per step [50].
    pub resolve_passes: usize,
    /// Gap closing [R]: fibre pairs with a gap at most this are brought to touching, mm [0.024
    /// = 2 d_f at d_f = 12 µm; `generate` sets it from `tuft.closing_gap_diameters`; 0: off].
    pub closing_gap: f64,
    /// Gap closing: the most a bond's gap shrinks in one sweep, mm [0.003 = ½ radius].
    pub closing_step: f64,
    /// Gap closing: sweeps at most per round [800; measured on tufts 0–9, 200 gave 4.2–4.8
    /// contacts per fibre, 800 gave 5.0–5.6 at ≤ 0.75 s a tuft].
    pub closing_sweeps: usize,
    /// Gap closing: rounds at most; after each unsettled round the bonds still open are dropped
    /// [4].
    pub closing_rounds: usize,
    /// Gap closing: floor of a fibre's radius of gyration about any axis in the rigid-body metric,
    /// mm [0.1 = 0.1 l]: without it a nearly straight fibre would spin about its own axis.
    pub gyration_radius: f64,
    /// The time budget: compaction stops early once it has run out [none].
    pub budget: Budget,
}

impl Default for CompactParams {
    fn default() -> Self {
        Self {
            radius: 0.006,
            touching: 0.0006,
            pull: 0.05,
            max_steps: 20_000,
            resolve_passes: 50,
            closing_gap: 0.024,
            closing_step: 0.003,
            closing_sweeps: 800,
            closing_rounds: 4,
            gyration_radius: 0.1,
            budget: Budget::UNLIMITED,
        }
    }
}

/// What compaction did and left.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Compaction {
    /// Gap closing: fibre pairs chosen to close.
    pub bonds: usize,
    /// Gap closing: of those, the pairs closed to touching (the others were dropped).
    pub bonds_kept: usize,
    /// Gap closing: sweeps run.
    pub closing_sweeps: usize,
    /// Pull steps taken.
    pub iterations: usize,
    /// Assemblies at the end (1 for a good tuft).
    pub assemblies: usize,
    /// Fibres touching no other at the end.
    pub isolated: usize,
    /// Mean number of fibres each fibre touches.
    pub contacts_per_fibre: f64,
    /// Deepest remaining overlap, as a fraction of the fibre diameter.
    pub max_penetration: f64,
}

/// Compacts `fibres` in place.
pub fn compact(fibres: &mut [Vec<Vector3<f64>>], p: &CompactParams) -> Compaction {
    let n = fibres.len();
    let closing = close_gaps(fibres, p);
    let mut iterations = 0;
    loop {
        resolve_overlaps(fibres, p);
        let pairs = touching_pairs(fibres, p.radius, p.touching);
        let mut uf = UnionFind::new(n);
        let mut degree = vec![0usize; n];
        for &(i, j) in &pairs {
            uf.union(i, j);
            degree[i] += 1;
            degree[j] += 1;
        }
        let (assemblies, isolated) = (uf.sets(), degree.iter().filter(|&&d| d == 0).count());
        if (assemblies <= 1 && isolated == 0) || iterations >= p.max_steps || p.budget.exceeded() {
            return Compaction {
                bonds: closing.bonds,
                bonds_kept: closing.kept,
                closing_sweeps: closing.sweeps,
                iterations,
                assemblies,
                isolated,
                contacts_per_fibre: 2.0 * pairs.len() as f64 / n.max(1) as f64,
                max_penetration: max_penetration(fibres, p.radius) / (2.0 * p.radius),
            };
        }
        iterations += 1;
        // The largest assembly stays; every other fibre moves towards its centroid.
        let big = (0..n).max_by_key(|&i| (uf.set_size(i), std::cmp::Reverse(i))).unwrap_or(0);
        let root = uf.find(big);
        let members: Vec<bool> = (0..n).map(|i| uf.find(i) == root).collect();
        let target =
            centroid(&fibres.iter().zip(&members).filter(|(_, &m)| m).map(|(f, _)| centroid(f)).collect::<Vec<_>>());
        let cap = 0.5 * p.radius;
        for (f, &m) in fibres.iter_mut().zip(&members) {
            if m {
                continue;
            }
            let mut shift = -p.pull * (centroid(f) - target);
            if shift.norm() > cap {
                shift *= cap / shift.norm();
            }
            f.iter_mut().for_each(|q| *q += shift);
        }
    }
}

fn centroid(points: &[Vector3<f64>]) -> Vector3<f64> {
    points.iter().sum::<Vector3<f64>>() / points.len().max(1) as f64
}

/// Gauss–Seidel passes over the broad phase's candidate pairs of different fibres: an overlapping
/// pair moves its two fibres apart at once, by half the overlap each along the contact normal.
fn resolve_overlaps(fibres: &mut [Vec<Vector3<f64>>], p: &CompactParams) {
    let slop = 1e-3 * p.radius;
    for _ in 0..p.resolve_passes {
        // Candidates from the positions at the start of the pass, padded by a step's motion.
        let segs = segments_of(fibres);
        let cands = candidate_pairs(&segs, p.radius + p.radius, 1.0);
        let mut any = false;
        for (i, j) in cands {
            let (si, sj) = (segs[i], segs[j]);
            let (fi, fj) = (si.fibre as usize, sj.fibre as usize);
            if fi == fj {
                continue;
            }
            let (ki, kj) = (si.index as usize, sj.index as usize);
            let (a0, a1, b0, b1) = (fibres[fi][ki], fibres[fi][ki + 1], fibres[fj][kj], fibres[fj][kj + 1]);
            let (cp, gap) = capsule_gap(a0, a1, b0, b1, p.radius, p.radius);
            if gap < -slop {
                let d = 0.5 * (-gap) * 1.001 * contact_normal(a0, a1, b0, b1, &cp);
                fibres[fi].iter_mut().for_each(|q| *q -= d);
                fibres[fj].iter_mut().for_each(|q| *q += d);
                any = true;
            }
        }
        if !any {
            return;
        }
    }
}

fn max_penetration(fibres: &[Vec<Vector3<f64>>], radius: f64) -> f64 {
    let segs = segments_of(fibres);
    candidate_pairs(&segs, radius, 1.0)
        .into_iter()
        .filter(|&(i, j)| segs[i].fibre != segs[j].fibre)
        .map(|(i, j)| -capsule_gap(segs[i].a, segs[i].b, segs[j].a, segs[j].b, radius, radius).1)
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn documented_defaults() {
        let p = CompactParams::default();
        assert_eq!((p.radius, p.touching, p.pull, p.max_steps, p.resolve_passes), (0.006, 0.0006, 0.05, 20_000, 50));
        assert_eq!((p.closing_gap, p.closing_step, p.closing_sweeps, p.closing_rounds), (0.024, 0.003, 800, 4));
        assert_eq!(p.gyration_radius, 0.1);
    }
}
