//! Compaction [R]: fibres outside the largest touching assembly move towards it in small steps
//! (at most half a radius a step, so no fibre passes through another), overlaps are resolved
//! after each step by moving whole fibres apart (rigid translations keep the joints intact),
//! until the tuft is one assembly in which every fibre touches another. Only outsiders move, so
//! the assembly is never squeezed and its overlaps resolve; overlaps are resolved to zero gap, so
//! every contact made is a touching contact (gap ≤ the tolerance of MODEL.md §8).

use nalgebra::Vector3;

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
    /// Once connected, the whole tuft is drawn together until each fibre touches this many
    /// others on average [0: off]. MODEL.md §10 finds 3–10 plausible for loose tufts, but drawing
    /// the tuft together squeezes it: measured on seeds 0–2, a target of 4 gave 4.7–5.0 contacts
    /// per fibre with overlaps of 0.13–0.21 d_f and 45 s a tuft, against 2.0 contacts, overlaps
    /// below 0.001 d_f and 1.3 s without it. Open problem (issue 3).
    pub target_contacts: f64,
    /// Fraction of its distance to the tuft's centroid a fibre moves per densification step [0.01].
    pub densify_pull: f64,
}

impl Default for CompactParams {
    fn default() -> Self {
        Self {
            radius: 0.006,
            touching: 0.0006,
            pull: 0.05,
            max_steps: 20_000,
            resolve_passes: 50,
            target_contacts: 0.0,
            densify_pull: 0.01,
        }
    }
}

/// What compaction did and left.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Compaction {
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
    let mut iterations = 0;
    let mut densifying = false;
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
        let connected = assemblies <= 1 && isolated == 0;
        let dense = 2.0 * pairs.len() as f64 / n.max(1) as f64 >= p.target_contacts;
        if (connected && dense) || iterations >= p.max_steps {
            return Compaction {
                iterations,
                assemblies,
                isolated,
                contacts_per_fibre: 2.0 * pairs.len() as f64 / n.max(1) as f64,
                max_penetration: max_penetration(fibres, p.radius) / (2.0 * p.radius),
            };
        }
        iterations += 1;
        densifying |= connected;
        if densifying {
            // Draw the whole tuft together, gently, for more contacts.
            let all: Vec<Vector3<f64>> = fibres.iter().map(|f| centroid(f)).collect();
            let c = centroid(&all);
            let cap = 0.25 * p.radius;
            for (f, fc) in fibres.iter_mut().zip(&all) {
                let mut shift = -p.densify_pull * (fc - c);
                if shift.norm() > cap {
                    shift *= cap / shift.norm();
                }
                f.iter_mut().for_each(|q| *q += shift);
            }
            continue;
        }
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
