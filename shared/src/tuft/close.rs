//! Gap closing [R]: the first stage of compaction. After placement many fibre pairs are near each
//! other but few touch (tufts 0–2: 510–540 pairs within 2 d_f, 12–16 touching). Every pair whose
//! gap is at most `closing_gap` becomes a *bond*, and so does each fibre's nearest pair when it
//! has none that near; then Gauss–Seidel sweeps of position-based projection (Müller et al. 2007;
//! for rigid bodies, Müller et al. 2020, "Detailed rigid body simulation with extended position
//! based dynamics") move whole fibres as rigid bodies, so that each bond's gap falls into
//! [0, ½ touching] and no pair overlaps:
//!
//! - a bond with gap φ above the band moves its two fibres towards each other, closing at most
//!   `closing_step` of its gap a sweep; an overlapping pair (φ < 0) of any two fibres is pushed apart;
//! - each correction is split between the two fibres' translations and rotations about their
//!   centres of mass in the rigid-body metric (mass = length, inertia of the chain of rods,
//!   floored at `gyration_radius`), so a fibre can turn to meet neighbours at different points;
//! - a rotation is applied exactly (a unit quaternion about the centre of mass), so segment
//!   lengths and bend angles are kept to rounding.
//!
//! Bonds that cannot close (another fibre is in the way, or they conflict) are dropped after each
//! round of sweeps, and the remaining ones settle again. Every sweep ends with the overlap pass,
//! so the last word is always non-penetration.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::CompactParams;
use crate::contact::{candidate_pairs, segments_of};
use crate::geometry::{capsule_gap, contact_normal, ClosestPoints};

/// The centre of mass of a chain of equal-density segments, mm.
pub(super) fn centre_of_mass(chain: &[Vector3<f64>]) -> Vector3<f64> {
    let (mut sum, mut length) = (Vector3::zeros(), 0.0);
    for w in chain.windows(2) {
        let l = (w[1] - w[0]).norm();
        sum += 0.5 * l * (w[0] + w[1]);
        length += l;
    }
    if length > 0.0 {
        sum / length
    } else {
        chain.first().copied().unwrap_or_default()
    }
}

/// A fibre as a rigid body during one sweep.
struct Body {
    centre: Vector3<f64>,
    inv_mass: f64,
    inv_inertia: Matrix3<f64>,
}

impl Body {
    /// Mass = length (unit line density), inertia of the chain of thin rods about the centre of
    /// mass, plus m ρ² about every axis (ρ = `gyration`).
    fn of(chain: &[Vector3<f64>], gyration: f64) -> Self {
        let centre = centre_of_mass(chain);
        let (mut second, mut mass) = (Matrix3::zeros(), 0.0);
        for w in chain.windows(2) {
            let (a, d) = (w[0] - centre, w[1] - w[0]);
            let l = d.norm();
            // ∫₀¹ (a + s d)(a + s d)ᵀ l ds.
            second += l * (a * a.transpose() + 0.5 * (a * d.transpose() + d * a.transpose()) + d * d.transpose() / 3.0);
            mass += l;
        }
        let inertia = Matrix3::identity() * (second.trace() + mass * gyration * gyration) - second;
        let inv_inertia = inertia.try_inverse().unwrap_or_else(Matrix3::zeros);
        Self { centre, inv_mass: 1.0 / mass.max(f64::MIN_POSITIVE), inv_inertia }
    }

    /// Moves the chain by `dx` and turns it by the rotation vector `dtheta` about the centre.
    fn shift(&mut self, chain: &mut [Vector3<f64>], dx: Vector3<f64>, dtheta: Vector3<f64>) {
        let turn = UnitQuaternion::from_scaled_axis(dtheta);
        let c = self.centre;
        chain.iter_mut().for_each(|q| *q = c + dx + turn * (*q - c));
        self.centre += dx;
    }
}

/// A segment pair (fibre, segment) × 2 of two fibres, a < b, to be brought to touching.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Bond {
    a: (usize, usize),
    b: (usize, usize),
}

/// What gap closing did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Closing {
    /// Fibre pairs chosen to close.
    pub bonds: usize,
    /// Of those, the pairs kept (closed to touching) at the end.
    pub kept: usize,
    /// Sweeps run.
    pub sweeps: usize,
}

fn segment(fibres: &[Vec<Vector3<f64>>], (f, k): (usize, usize)) -> (Vector3<f64>, Vector3<f64>) {
    (fibres[f][k], fibres[f][k + 1])
}

fn gap_of(fibres: &[Vec<Vector3<f64>>], bond: &Bond, radius: f64) -> (ClosestPoints, f64) {
    let ((a0, a1), (b0, b1)) = (segment(fibres, bond.a), segment(fibres, bond.b));
    capsule_gap(a0, a1, b0, b1, radius, radius)
}

/// The bonds: the closest segment pair of every fibre pair with gap ≤ `closing_gap`, and of each
/// fibre's nearest pair (gap ≤ 2 `closing_gap`) when it has none that near. Sorted, each once.
fn select_bonds(fibres: &[Vec<Vector3<f64>>], p: &CompactParams) -> Vec<Bond> {
    let segs = segments_of(fibres);
    // Padded boxes overlap for every pair with gap ≤ 2 closing_gap.
    let mut near: Vec<(Bond, f64)> = candidate_pairs(&segs, p.radius + p.closing_gap, 1.0)
        .into_iter()
        .filter(|&(i, j)| segs[i].fibre != segs[j].fibre)
        .map(|(i, j)| {
            let (si, sj) = (segs[i], segs[j]);
            let a = (si.fibre as usize, si.index as usize);
            let b = (sj.fibre as usize, sj.index as usize);
            let bond = if a < b { Bond { a, b } } else { Bond { a: b, b: a } };
            (bond, capsule_gap(si.a, si.b, sj.a, sj.b, p.radius, p.radius).1)
        })
        .filter(|&(_, g)| g <= 2.0 * p.closing_gap)
        .collect();
    // Per fibre pair, its closest segment pair (ties: the lower segment indices).
    near.sort_by(|x, y| {
        (x.0.a.0, x.0.b.0)
            .cmp(&(y.0.a.0, y.0.b.0))
            .then(x.1.total_cmp(&y.1))
            .then((x.0.a.1, x.0.b.1).cmp(&(y.0.a.1, y.0.b.1)))
    });
    near.dedup_by(|later, first| (later.0.a.0, later.0.b.0) == (first.0.a.0, first.0.b.0));
    let mut nearest: Vec<Option<(f64, usize)>> = vec![None; fibres.len()];
    let mut chosen = vec![false; near.len()];
    for (k, &(bond, g)) in near.iter().enumerate() {
        chosen[k] = g <= p.closing_gap;
        for f in [bond.a.0, bond.b.0] {
            if nearest[f].is_none_or(|(best, _)| g < best) {
                nearest[f] = Some((g, k));
            }
        }
    }
    for (g, k) in nearest.into_iter().flatten() {
        if g > p.closing_gap {
            chosen[k] = true;
        }
    }
    near.into_iter().zip(chosen).filter(|(_, c)| *c).map(|((b, _), _)| b).collect()
}

/// One position-based correction: moves fibres `fa` and `fb` so that the gap between `cp`'s points
/// (normal `n` from A to B) shrinks by `c` (grows when `c` < 0), in the rigid-body metric.
fn project(
    fibres: &mut [Vec<Vector3<f64>>],
    bodies: &mut [Body],
    (fa, fb): (usize, usize),
    cp: &ClosestPoints,
    n: Vector3<f64>,
    c: f64,
) {
    let (ta, tb) = ((cp.point_a - bodies[fa].centre).cross(&n), (cp.point_b - bodies[fb].centre).cross(&n));
    let (ia, ib) = (bodies[fa].inv_inertia * ta, bodies[fb].inv_inertia * tb);
    let w = bodies[fa].inv_mass + bodies[fb].inv_mass + ta.dot(&ia) + tb.dot(&ib);
    if w <= 0.0 || !w.is_finite() {
        return;
    }
    let lambda = c / w;
    let (ma, mb) = (bodies[fa].inv_mass, bodies[fb].inv_mass);
    bodies[fa].shift(&mut fibres[fa], lambda * ma * n, lambda * ia);
    bodies[fb].shift(&mut fibres[fb], -lambda * mb * n, -lambda * ib);
}

/// The upper end of a bond's band, and the gap a correction aims at: ½ and ¼ of the touching
/// tolerance, so that a closed bond touches with room to spare.
fn band(p: &CompactParams) -> (f64, f64) {
    (0.5 * p.touching, 0.25 * p.touching)
}

/// The segment pairs of different fibres within `margin` of touching, kept between rebuilds as
/// long as no fibre has moved by more than half the margin since (a Verlet list): then a pair not
/// in the list cannot overlap. Rebuilding from the broad phase every sweep cost ~40 % of the time.
struct Neighbours {
    pairs: Vec<Bond>,
    at: Vec<Vec<Vector3<f64>>>,
    margin: f64,
}

impl Neighbours {
    fn new(margin: f64) -> Self {
        Self { pairs: Vec::new(), at: Vec::new(), margin }
    }

    /// The list for the fibres' current positions, rebuilt when it is stale.
    fn update(&mut self, fibres: &[Vec<Vector3<f64>>], radius: f64) -> &[Bond] {
        let moved = |(f, g): (&Vec<Vector3<f64>>, &Vec<Vector3<f64>>)| {
            f.iter().zip(g).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max)
        };
        let stale = self.at.len() != fibres.len() || fibres.iter().zip(&self.at).any(|x| moved(x) > 0.5 * self.margin);
        if stale {
            let segs = segments_of(fibres);
            // Padded boxes overlap for every pair with gap ≤ margin.
            self.pairs = candidate_pairs(&segs, radius + 0.5 * self.margin, 1.0)
                .into_iter()
                .filter(|&(i, j)| segs[i].fibre != segs[j].fibre)
                .filter(|&(i, j)| {
                    let (si, sj) = (segs[i], segs[j]);
                    capsule_gap(si.a, si.b, sj.a, sj.b, radius, radius).1 <= self.margin
                })
                .map(|(i, j)| Bond {
                    a: (segs[i].fibre as usize, segs[i].index as usize),
                    b: (segs[j].fibre as usize, segs[j].index as usize),
                })
                .collect();
            self.at = fibres.to_vec();
        }
        &self.pairs
    }
}

/// One sweep: the active bonds, then the overlaps of all fibre pairs (`near`: every segment pair
/// that may overlap). Returns the widest open bond (gap above the band, mm) and the deepest
/// overlap (mm).
fn sweep(fibres: &mut [Vec<Vector3<f64>>], bonds: &[Bond], near: &mut Neighbours, p: &CompactParams) -> (f64, f64) {
    let mut bodies: Vec<Body> = fibres.iter().map(|f| Body::of(f, p.gyration_radius)).collect();
    let (hi, aim) = band(p);
    let mut open: f64 = 0.0;
    for bond in bonds {
        let (cp, g) = gap_of(fibres, bond, p.radius);
        if g > hi {
            open = open.max(g - hi);
            let ((a0, a1), (b0, b1)) = (segment(fibres, bond.a), segment(fibres, bond.b));
            let n = contact_normal(a0, a1, b0, b1, &cp);
            project(fibres, &mut bodies, (bond.a.0, bond.b.0), &cp, n, (g - aim).min(p.closing_step));
        }
    }
    let mut overlap: f64 = 0.0;
    // The list is valid for the positions after the bonds; the overlap pass's own motions are a
    // fraction of an overlap, far below the margin, so it stays valid within the pass.
    for bond in near.update(fibres, p.radius) {
        let (cp, g) = gap_of(fibres, bond, p.radius);
        if g < 0.0 {
            overlap = overlap.max(-g);
            let ((a0, a1), (b0, b1)) = (segment(fibres, bond.a), segment(fibres, bond.b));
            let n = contact_normal(a0, a1, b0, b1, &cp);
            project(fibres, &mut bodies, (bond.a.0, bond.b.0), &cp, n, g - 0.1 * p.touching);
        }
    }
    (open, overlap)
}

/// Closes the gaps of near fibre pairs in place (see the module docs).
pub(super) fn close_gaps(fibres: &mut [Vec<Vector3<f64>>], p: &CompactParams) -> Closing {
    if p.closing_gap <= 0.0 {
        return Closing::default();
    }
    let mut bonds = select_bonds(fibres, p);
    let chosen = bonds.len();
    let (hi, _) = band(p);
    let slop = 1e-3 * p.radius;
    let mut sweeps = 0;
    let mut near = Neighbours::new(2.0 * p.closing_step.max(p.radius));
    for _ in 0..p.closing_rounds {
        let mut settled = false;
        for _ in 0..p.closing_sweeps {
            if p.budget.exceeded() {
                return Closing { bonds: chosen, kept: bonds.len(), sweeps };
            }
            sweeps += 1;
            let (open, overlap) = sweep(fibres, &bonds, &mut near, p);
            if open <= 0.0 && overlap <= slop {
                settled = true;
                break;
            }
        }
        if settled {
            break;
        }
        // Drop the bonds still open; the others settle again.
        bonds.retain(|b| gap_of(fibres, b, p.radius).1 <= hi);
    }
    Closing { bonds: chosen, kept: bonds.len(), sweeps }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fibre(points: &[[f64; 3]]) -> Vec<Vector3<f64>> {
        points.iter().map(|p| Vector3::new(p[0], p[1], p[2])).collect()
    }

    /// A rigid move keeps the segments; the inertia of a straight rod is m l²/12 across it.
    #[test]
    fn bodies_are_rigid() {
        let mut f = fibre(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.5, 0.0], [2.5, 1.0, 0.7]]);
        let lengths: Vec<f64> = f.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
        let mut b = Body::of(&f, 0.0);
        b.shift(&mut f, Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.3, 0.2, -0.1));
        for (w, l) in f.windows(2).zip(&lengths) {
            assert!(((w[1] - w[0]).norm() - l).abs() < 1e-14);
        }
        assert!((centre_of_mass(&f) - b.centre).norm() < 1e-14);
        let rod = Body::of(&fibre(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]]), 0.1);
        // m = 3, I⊥ = m l²/12 + m ρ² = 2.25 + 0.03, I∥ = m ρ² = 0.03.
        assert!((rod.inv_inertia[(1, 1)] - 1.0 / 2.28).abs() < 1e-12);
        assert!((rod.inv_inertia[(0, 0)] - 1.0 / 0.03).abs() < 1e-9);
    }

    /// Two crossing fibres a few diameters apart are brought to touching, without overlap.
    #[test]
    fn a_near_pair_closes_to_touching() {
        let p = CompactParams { closing_gap: 0.05, ..CompactParams::default() };
        let mut fs = vec![
            fibre(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]]),
            fibre(&[[1.5, -1.0, 0.04], [1.5, 0.0, 0.04], [1.5, 1.0, 0.04], [1.5, 2.0, 0.04]]),
        ];
        let c = close_gaps(&mut fs, &p);
        assert_eq!((c.bonds, c.kept), (1, 1));
        let g = (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .map(|(i, j)| gap_of(&fs, &Bond { a: (0, i), b: (1, j) }, p.radius).1)
            .fold(f64::INFINITY, f64::min);
        assert!((0.0..=p.touching).contains(&g), "gap {g}");
    }
}
