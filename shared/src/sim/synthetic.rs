//! Seeded synthetic friction LCPs of the form a scene's sub-step produces (`docs/model.md`,
//! "Contact and the LCP"), for the solver's tests and benchmarks (`tuftsweep lcp bench`).
//!
//! Random chains of three rigid 1 mm segments (polyester: 0.156 µg, radius 6 µm; units mm, ms,
//! µg) joined by spherical joints, with random capsule contacts between segments of nearby
//! fibres. The joints (and a grip's or card's anchor, rigid here) are eliminated per fibre by the
//! scene's own [`super::chain::chain_dynamics`], the contact rows J give the Delassus
//! matrix W = J A Jᵀ, and the Stewart–Trinkle / Anitescu–Potra LCP in z = per contact
//! `[p_n, β_1..β_nd, γ]` is
//!
//! ```text
//! [ W_nn  W_nt  0 ] [p_n]   [J_n ν + φ/h]
//! [ W_tn  W_tt  E ] [β  ] + [J_t ν      ]   ⊥ z ≥ 0
//! [ μ     −Eᵀ   0 ] [γ  ]   [0          ]
//! ```
//!
//! Unknowns are ordered contact by contact, contacts by fibre, so the coupling is local and the
//! sparse LU fills little. With many contacts per fibre W is rank-deficient (more contact rows
//! than the 12 free velocities of a 3-segment chain), as in a dense tuft.

use nalgebra::{SMatrix, SVector, Vector3};

use super::chain::{chain_dynamics, Anchor, SegmentInertia, SegmentState};
use crate::lcp::matrix::{CscMatrix, Matrix};
use crate::lcp::problem::Lcp;
use crate::lcp::Real;
use crate::rng::Rng;

type Mat18 = SMatrix<Real, 18, 18>;
type Vec18 = SVector<Real, 18>;

/// Segments per fibre.
const SEGMENTS: usize = 3;
/// Segment length, mm.
const SEGMENT_LENGTH: Real = 1.0;
/// Fibre radius, mm (polyester, 1.56 dtex).
const RADIUS: Real = 0.006;
/// Segment mass, µg (1.56 dtex × 0.1 µg/mm × 1 mm).
const MASS: Real = 0.156;
/// Tooth speed, mm/ms (700 rpm on a 135 mm taker-in).
const TOOTH_SPEED: Real = 4.948;
/// Feed speed after the ×500 scale-up, mm/ms (500 × 2.388 mm/s).
const FEED_SPEED: Real = 500.0 * 2.388e-3;

/// What to generate. Sizes are in contacts; unknowns = contacts × (2 + directions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionParams {
    /// Number of contacts.
    pub contacts: usize,
    /// Friction directions of the polyhedral cone (4 or 8).
    pub directions: usize,
    /// Coulomb coefficient range; each contact draws μ uniformly in it.
    pub mu: (Real, Real),
    /// Mean contacts per fibre (2 ≈ sparse contact, 8 ≈ a dense tuft).
    pub contacts_per_fibre: Real,
    /// A contact joins a fibre to one at most this many places further in the fibre order.
    pub neighbour_window: usize,
    /// Sub-step, ms.
    pub h: Real,
    /// Fraction of fibres gripped: a point of the fibre is held at the feed velocity.
    pub gripped: Real,
    /// Fraction of fibres carded: a point of the fibre moves with a tooth (+x at 4.948 mm/ms).
    pub carded: Real,
    /// Range of the contact gaps, in fibre radii (negative: penetration).
    pub gap: (Real, Real),
    /// Spread of the free fibres' velocities about the feed velocity, mm/ms.
    pub noise: Real,
    /// Seed.
    pub seed: u64,
}

impl Default for FrictionParams {
    fn default() -> Self {
        Self {
            contacts: 50,
            directions: 4,
            mu: (0.1, 1.0),
            contacts_per_fibre: 4.0,
            neighbour_window: 6,
            h: 0.02,
            gripped: 0.3,
            carded: 0.1,
            gap: (-0.1, 0.5),
            noise: 0.05,
            seed: 1,
        }
    }
}

impl FrictionParams {
    /// Unknowns of the LCP this produces.
    pub fn unknowns(&self) -> usize {
        self.contacts.max(1) * (2 + self.directions.max(2))
    }
}

/// A generated problem with its description.
#[derive(Clone, Debug)]
pub struct FrictionLcp {
    /// The LCP, with one block per contact.
    pub lcp: Lcp,
    /// What produced it.
    pub params: FrictionParams,
    /// Fibres in the scene.
    pub fibres: usize,
}

struct Body {
    centre: Vector3<Real>,
    axis: Vector3<Real>,
}

/// The velocity Jacobian row of a point at lever `r` on a body, along `t`: [tᵀ, (r × t)ᵀ].
fn point_row(r: &Vector3<Real>, t: &Vector3<Real>) -> [Real; 6] {
    let rt = r.cross(t);
    [t.x, t.y, t.z, rt.x, rt.y, rt.z]
}

/// The constrained inverse mass of one fibre: joints eliminated, and the anchor (segment, lever
/// from its centre along the axis) too when the fibre is gripped or carded.
fn fibre_inverse_mass(bodies: &[Body], anchor: Option<(usize, Real)>) -> Mat18 {
    let segs: Vec<SegmentState> = bodies
        .iter()
        .map(|b| SegmentState { centre: b.centre, axis: b.axis, v: Vector3::zeros(), w: Vector3::zeros() })
        .collect();
    let inertia = SegmentInertia {
        mass: MASS,
        inertia_perp: MASS * (SEGMENT_LENGTH * SEGMENT_LENGTH / 12.0 + RADIUS * RADIUS / 4.0),
        length: SEGMENT_LENGTH,
    };
    let anchor = anchor.map(|(segment, along)| {
        let at = bodies[segment].centre + along * bodies[segment].axis;
        Anchor { segment, along, target: at, velocity: Vector3::zeros(), max_correction: f64::INFINITY }
    });
    // Only A matters here (the free velocities are drawn below): a rigid anchor, no drift.
    let d = chain_dynamics(&segs, &inertia, anchor.as_ref(), 1.0, 0.0, 0.0);
    Mat18::from_column_slice(d.a.as_slice())
}

/// Generates one friction LCP.
pub fn friction_lcp(p: &FrictionParams) -> FrictionLcp {
    let mut rng = Rng::new(p.seed);
    let nc = p.contacts.max(1);
    let nd = p.directions.max(2);
    let nf = ((2.0 * nc as Real / p.contacts_per_fibre.max(0.1)).round() as usize).max(2);
    // Fibre geometry: a random chain with crimp, roughly along ±x.
    let mut bodies: Vec<Body> = Vec::with_capacity(nf * SEGMENTS);
    for _ in 0..nf {
        let mut start = Vector3::new(rng.range(0.0, 4.3), rng.range(0.0, 1.2), rng.range(0.0, 0.35));
        let u = rng.unit_vector();
        let mut dir = Vector3::new(3.0 + u[0], u[1], u[2]).normalize();
        for _ in 0..SEGMENTS {
            let b = rng.unit_vector();
            dir = (dir + 0.5 * Vector3::new(b[0], b[1], b[2])).normalize();
            bodies.push(Body { centre: start + 0.5 * SEGMENT_LENGTH * dir, axis: dir });
            start += SEGMENT_LENGTH * dir;
        }
    }
    // Roles as in a tuft sub-step (docs/model.md §6, §11): gripped fibres held at the feed, carded
    // ones pulled by a tooth, the rest free and moving with the feed up to a small spread. The
    // free velocity ν of each fibre is a rigid translation, consistent with its constraints.
    let feed = Vector3::new(FEED_SPEED, 0.0, 0.0);
    let mut a = Vec::with_capacity(nf);
    let mut vel = Vec::with_capacity(nf);
    for chain in bodies.chunks(SEGMENTS) {
        let u = rng.uniform();
        let s = rng.below(SEGMENTS);
        let along = rng.range(-0.5, 0.5) * SEGMENT_LENGTH;
        if u < p.gripped + p.carded {
            a.push(fibre_inverse_mass(chain, Some((s, along))));
            vel.push(if u < p.gripped { feed } else { Vector3::new(TOOTH_SPEED, 0.0, 0.0) });
        } else {
            a.push(fibre_inverse_mass(chain, None));
            vel.push(feed + p.noise * Vector3::new(rng.normal(), rng.normal(), rng.normal()));
        }
    }

    // Contacts: (fibre 1, fibre 2, rows on fibre 1, rows on fibre 2, q of the rows, μ).
    struct Contact {
        f: [usize; 2],
        rows: [Vec<Vec18>; 2],
        q: Vec<Real>,
        mu: Real,
    }
    let mut contacts: Vec<Contact> = (0..nc)
        .map(|_| {
            let f1 = rng.below(nf);
            let off = 1 + rng.below(p.neighbour_window.max(1));
            let f2 = if f1 + off < nf { f1 + off } else { f1.saturating_sub(off) };
            let f2 = if f2 == f1 { (f1 + 1) % nf } else { f2 };
            let (s1, s2) = (rng.below(SEGMENTS), rng.below(SEGMENTS));
            let (b1, b2) = (&bodies[f1 * SEGMENTS + s1], &bodies[f2 * SEGMENTS + s2]);
            let mut n = b1.axis.cross(&b2.axis);
            if n.norm() < 1e-6 {
                let r = rng.unit_vector();
                n = b1.axis.cross(&Vector3::new(r[0], r[1], r[2]));
            }
            let n = if rng.uniform() < 0.5 { n.normalize() } else { -n.normalize() };
            let t1 = n.cross(&b1.axis).normalize();
            let t2 = n.cross(&t1);
            let h = 0.5 * SEGMENT_LENGTH;
            let r1 = rng.range(-h, h) * b1.axis + RADIUS * n;
            let r2 = rng.range(-h, h) * b2.axis - RADIUS * n;
            let mut dirs = vec![n];
            for k in 0..nd {
                let th = std::f64::consts::TAU * k as Real / nd as Real;
                dirs.push(th.cos() * t1 + th.sin() * t2);
            }
            let gap = rng.range(p.gap.0, p.gap.1) * RADIUS;
            let mut rows = [Vec::new(), Vec::new()];
            let mut q = Vec::with_capacity(nd + 1);
            for (k, t) in dirs.iter().enumerate() {
                // Relative velocity of body 2 w.r.t. body 1 along t.
                let mut j1 = Vec18::zeros();
                let mut j2 = Vec18::zeros();
                for (x, v) in point_row(&r1, t).iter().enumerate() {
                    j1[6 * s1 + x] = -v;
                }
                for (x, v) in point_row(&r2, t).iter().enumerate() {
                    j2[6 * s2 + x] = *v;
                }
                let vrel = t.dot(&(vel[f2] - vel[f1]));
                q.push(if k == 0 { vrel + gap / p.h } else { vrel });
                rows[0].push(j1);
                rows[1].push(j2);
            }
            Contact { f: [f1, f2], rows, q, mu: rng.range(p.mu.0, p.mu.1) }
        })
        .collect();
    contacts.sort_by_key(|c| (c.f[0].min(c.f[1]), c.f[0].max(c.f[1])));

    // Assemble M by fibre: every pair of contact rows on a common fibre couples.
    let bs = nd + 2;
    let n = nc * bs;
    let mut touching: Vec<Vec<(usize, usize)>> = vec![Vec::new(); nf]; // (contact, side)
    for (c, ct) in contacts.iter().enumerate() {
        for side in 0..2 {
            touching[ct.f[side]].push((c, side));
        }
    }
    let mut trip: Vec<(usize, usize, Real)> = Vec::new();
    for (f, list) in touching.iter().enumerate() {
        for &(cb, sb) in list {
            for (kb, jb) in contacts[cb].rows[sb].iter().enumerate() {
                let y = a[f] * jb;
                for &(ca, sa) in list {
                    for (ka, ja) in contacts[ca].rows[sa].iter().enumerate() {
                        trip.push((ca * bs + ka, cb * bs + kb, ja.dot(&y)));
                    }
                }
            }
        }
    }
    let mut q = vec![0.0; n];
    for (c, ct) in contacts.iter().enumerate() {
        let o = c * bs;
        q[o..o + nd + 1].copy_from_slice(&ct.q);
        let g = o + nd + 1;
        trip.push((g, o, ct.mu));
        for k in 1..=nd {
            trip.push((o + k, g, 1.0));
            trip.push((g, o + k, -1.0));
        }
    }
    // Indices are in range by construction; entries are finite (bounded geometry).
    let m = CscMatrix::from_triplets(n, n, &trip).unwrap_or_else(|| unreachable!());
    let lcp = Lcp::new(Matrix::Sparse(m), q)
        .and_then(|l| l.with_blocks(vec![bs; nc]))
        .unwrap_or_else(|e| unreachable!("generated LCP is malformed: {e}"));
    FrictionLcp { lcp, params: *p, fibres: nf }
}

/// The benchmark set: `count` problems with unknowns log-uniform in [min_n, max_n], cone
/// directions alternating 4 and 8, contact density alternating sparse (2 per fibre) and dense
/// (8 per fibre), μ in [0.1, `mu_max`] (1.0 is the set BENCHMARKS.md has always used), seeds
/// derived from `seed`.
pub fn synthetic_set(count: usize, min_n: usize, max_n: usize, seed: u64, mu_max: Real) -> Vec<FrictionParams> {
    let mut rng = Rng::new(seed);
    (0..count)
        .map(|i| {
            let directions = if i % 2 == 0 { 4 } else { 8 };
            let dense = (i / 2) % 2 == 1;
            let target = (min_n as Real) * ((max_n as Real) / (min_n as Real)).powf(rng.uniform());
            let contacts = ((target / (2 + directions) as Real).round() as usize).max(1);
            FrictionParams {
                contacts,
                directions,
                mu: (0.1, mu_max),
                contacts_per_fibre: if dense { 8.0 } else { 2.0 },
                seed: rng.next_u64(),
                ..FrictionParams::default()
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_problem() {
        let p = FrictionParams::default();
        let (a, b) = (friction_lcp(&p), friction_lcp(&p));
        assert_eq!(a.lcp.m, b.lcp.m);
        assert_eq!(a.lcp.q, b.lcp.q);
        let c = friction_lcp(&FrictionParams { seed: 2, ..p });
        assert_ne!(a.lcp.q, c.lcp.q);
    }

    #[test]
    fn structure_is_the_stewart_trinkle_form() {
        let p = FrictionParams { contacts: 20, directions: 4, ..Default::default() };
        let g = friction_lcp(&p);
        let m = &g.lcp.m;
        assert_eq!(g.lcp.n(), 20 * 6);
        for c in 0..20 {
            let o = 6 * c;
            let gam = o + 5;
            assert_eq!(m.get(gam, gam), 0.0, "γ has no diagonal");
            let mu = m.get(gam, o);
            assert!((0.1..1.0).contains(&mu));
            for k in 1..=4 {
                assert_eq!(m.get(o + k, gam), 1.0);
                assert_eq!(m.get(gam, o + k), -1.0);
            }
            // The Delassus part is symmetric positive semi-definite: its diagonal is ≥ 0.
            for k in 0..5 {
                assert!(m.get(o + k, o + k) >= 0.0);
            }
        }
        // W is symmetric.
        for i in 0..g.lcp.n() {
            for j in 0..g.lcp.n() {
                if i % 6 != 5 && j % 6 != 5 {
                    let (a, b) = (m.get(i, j), m.get(j, i));
                    assert!((a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0), "{i} {j} {a} {b}");
                }
            }
        }
    }

    #[test]
    fn the_set_spans_the_sizes() {
        let set = synthetic_set(40, 30, 3000, 9, 1.0);
        let n: Vec<usize> = set.iter().map(|p| p.unknowns()).collect();
        assert!(n.iter().all(|&k| (18..=3010).contains(&k)), "{n:?}");
        assert!(n.iter().any(|&k| k < 100) && n.iter().any(|&k| k > 1000));
    }
}
