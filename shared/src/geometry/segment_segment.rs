//! The closest points of two segments A: P(s) = p0 + s (p1 − p0), s ∈ [0, 1] and
//! B: Q(t) = q0 + t (q1 − q0), t ∈ [0, 1], with the capsule gap and contact normal built on them.
//!
//! The method is Ericson's (*Real-Time Collision Detection*, 2005, §5.1.9, `ClosestPtSegmentSegment`), as
//! parry implements it in `closest_points_segment_segment`: take the closest points of the two lines, clamp
//! s to [0, 1], project P(s) onto B, and if t has to be clamped, project Q(t) back onto A and clamp.
//! The degenerate cases are handled explicitly, each with a tolerance relative to M, the largest absolute
//! input coordinate (the inputs themselves are only known to about ε M):
//!
//! - **Scale.** All work is done on the inputs divided by the power of two 2^⌊log₂ M⌋ (an exact operation),
//!   so no difference or product overflows or underflows; for finite inputs no result is NaN, and a distance
//!   is infinite only when the true one exceeds `Real::MAX`.
//! - **Zero-length segments.** A segment shorter than 16 ε M is a point, its parameter 1/2 (its midpoint:
//!   within half its length of all of it, and unchanged when it is reversed); the other parameter is the
//!   clamped projection of that point. Both short: s = t = 1/2. The distance moves by at most that length.
//!   (A difference of two coordinates below 2M carries up to about 2 ε M of rounding; 16 is 8 times that.)
//! - **Parallel segments.** n = d1 × d2 with |n| ≤ 4 ε |d1| |d2| (sin θ ≤ 4 ε) is parallel: each component
//!   of the computed n carries about 2 ε |d1| |d2| of rounding, so below that it has no direction. The
//!   cross product rather than Ericson's a e − b² resolves sin θ to ε rather than to √ε. Parallel segments
//!   have a family of closest pairs: we return the one at the **middle of the overlap** of [0, 1] with B's
//!   projection onto A's line, or, when the projections do not overlap, the nearest pair of end points.
//!   Unlike parry's s = 0, the middle maps to itself (up to rounding) when A and B are swapped or either is
//!   reversed. Taking θ ≤ 4 ε as 0 moves the distance by at most 4 ε times the overlap length.
//! - **Crossing and touching segments** need no special case: s = ((q0 − p0) × d2)·n / |n|² (Ericson's
//!   (b f − c e)/(a e − b²) by Lagrange's identity) and a distance of 0 is an ordinary result.

use nalgebra::Vector3;

use super::Real;

/// A segment shorter than this times M is a point (see the module docs).
const POINT_LENGTH: Real = 16.0 * Real::EPSILON;
/// Directions with sin θ at most this are parallel (see the module docs).
const PARALLEL_SIN: Real = 4.0 * Real::EPSILON;
/// Closest points nearer than this times M give no usable direction: [`contact_normal`] falls back. 64 is
/// about the rounding of the closest points themselves (a few ε M) plus the point-length tolerance.
const NORMAL_LENGTH: Real = 64.0 * Real::EPSILON;

/// The closest points of two segments A (points `p0`, `p1`) and B (`q0`, `q1`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestPoints {
    /// The parameter of the closest point on A, in [0, 1]: `point_a = p0 + s (p1 − p0)`.
    pub s: Real,
    /// The parameter of the closest point on B, in [0, 1]: `point_b = q0 + t (q1 − q0)`.
    pub t: Real,
    /// The closest point on A (exactly `p0` when `s` is 0, `p1` when it is 1, barring underflow).
    pub point_a: Vector3<Real>,
    /// The closest point on B (exactly `q0` when `t` is 0, `q1` when it is 1, barring underflow).
    pub point_b: Vector3<Real>,
    /// The distance |point_b − point_a| ≥ 0.
    pub distance: Real,
}

/// The end points divided by `scale` = 2^⌊log₂ M⌋ (at least the smallest normal number), and `scale`.
fn scaled(points: [Vector3<Real>; 4]) -> ([Vector3<Real>; 4], Real) {
    let m = points.iter().fold(0.0, |m: Real, v| m.max(v.amax()));
    // The exponent bits alone are 2^⌊log₂ m⌋ for normal m, and 0 for m = 0 or subnormal.
    let scale = Real::from_bits(m.to_bits() & 0x7ff0_0000_0000_0000).max(Real::MIN_POSITIVE);
    // 1 / 2^k is exact (down to 2^-1074), so this product is the quotient, rounded the same way.
    let inverse = 1.0 / scale;
    (points.map(|v| v * inverse), scale)
}

/// The parameter of the point of the segment from the origin to `d` nearest to `v`, clamped to [0, 1].
fn project(v: Vector3<Real>, d: Vector3<Real>, dd: Real) -> Real {
    (v.dot(&d) / dd).clamp(0.0, 1.0)
}

/// The closest-point parameters (s, t) of the scaled segments; every division is by a quantity that the
/// degeneracy tests keep away from zero, so the results are finite.
fn parameters([p0, p1, q0, q1]: [Vector3<Real>; 4]) -> (Real, Real) {
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e) = (d1.norm_squared(), d2.norm_squared());
    let point = POINT_LENGTH * POINT_LENGTH;
    match (a <= point, e <= point) {
        (true, true) => return (0.5, 0.5),
        (true, false) => return (0.5, project(r + d1 * 0.5, d2, e)),
        (false, true) => return (project(d2 * 0.5 - r, d1, a), 0.5),
        (false, false) => {}
    }
    let n = d1.cross(&d2);
    let nn = n.norm_squared();
    if nn <= PARALLEL_SIN * PARALLEL_SIN * a * e {
        // The middle of B's projection onto A's line clamped to A: the middle of the overlap if there is
        // one, else A's end nearest B (then the projection of that end onto B is B's end nearest A).
        let s = 0.5 * (project(-r, d1, a) + project(d2 - r, d1, a));
        return (s, project(r + d1 * s, d2, e));
    }
    let s = ((-r).cross(&d2).dot(&n) / nn).clamp(0.0, 1.0);
    let t = (r + d1 * s).dot(&d2) / e;
    if t < 0.0 {
        (project(-r, d1, a), 0.0)
    } else if t > 1.0 {
        (project(d2 - r, d1, a), 1.0)
    } else {
        (s, t)
    }
}

/// The closest points of segment A from `p0` to `p1` and segment B from `q0` to `q1` (Ericson §5.1.9; the
/// degenerate cases and the choice among equally close pairs are in the module docs).
pub fn closest_points(p0: Vector3<Real>, p1: Vector3<Real>, q0: Vector3<Real>, q1: Vector3<Real>) -> ClosestPoints {
    let (g, scale) = scaled([p0, p1, q0, q1]);
    let (s, t) = parameters(g);
    // The lerp form is exact at both ends, so a touching pair of end points is at distance exactly 0.
    let (a, b) = (g[0] * (1.0 - s) + g[1] * s, g[2] * (1.0 - t) + g[3] * t);
    ClosestPoints { s, t, point_a: a * scale, point_b: b * scale, distance: (b - a).norm() * scale }
}

/// True when segments A (`p0`–`p1`) and B (`q0`–`q1`) are certainly farther apart than `limit`, from two
/// cheap lower bounds on their distance (a pre-test before [`closest_points`]; false means "maybe not"):
/// the distance of the midpoints less the two half-lengths, and the distance of the two lines (taken only
/// when the axes are clearly not parallel, sin θ > 1e-6). Either bound must exceed `limit` by a margin of
/// 1e-9 (1 + |limit| + M), M the largest coordinate, far above their rounding.
pub fn apart_beyond(p0: Vector3<Real>, p1: Vector3<Real>, q0: Vector3<Real>, q1: Vector3<Real>, limit: Real) -> bool {
    let m = [p0, p1, q0, q1].iter().fold(0.0, |m: Real, v| m.max(v.amax()));
    let limit = limit + 1e-9 * (1.0 + limit.abs() + m);
    let (d1, d2) = (p1 - p0, q1 - q0);
    let mid = (q0 + q1 - p0 - p1) * 0.5;
    if mid.norm() - 0.5 * (d1.norm() + d2.norm()) > limit {
        return true;
    }
    let n = d1.cross(&d2);
    let nn = n.norm_squared();
    nn > 1e-12 * d1.norm_squared() * d2.norm_squared() && (q0 - p0).dot(&n).abs() > limit * nn.sqrt()
}

/// The closest points of the capsules around segments A (radius `ra`) and B (radius `rb`), and their gap
/// φ = distance − (ra + rb): positive when they are apart, negative when they overlap.
pub fn capsule_gap(
    p0: Vector3<Real>,
    p1: Vector3<Real>,
    q0: Vector3<Real>,
    q1: Vector3<Real>,
    ra: Real,
    rb: Real,
) -> (ClosestPoints, Real) {
    let closest = closest_points(p0, p1, q0, q1);
    (closest, closest.distance - (ra + rb))
}

/// The unit contact normal from A to B, for `closest` = [`closest_points`] of the same segments.
///
/// It is (point_b − point_a) / distance when the distance exceeds 64 ε M (M the largest coordinate).
/// Nearer than that the difference has no reliable direction, and the normal is, in order of preference:
/// the unit d1 × d2 of non-parallel axes (crossing segments); a unit vector perpendicular to A's axis, or to
/// B's if A is a point (e_i × d, with e_i the coordinate axis least aligned with d); +z if both are points.
/// Its sign then agrees with point_b − point_a whenever that is not exactly zero. Swapping A and B negates
/// the normal, except in the fall-back for parallel axes or points at exactly zero distance.
pub fn contact_normal(
    p0: Vector3<Real>,
    p1: Vector3<Real>,
    q0: Vector3<Real>,
    q1: Vector3<Real>,
    closest: &ClosestPoints,
) -> Vector3<Real> {
    let ([p0, p1, q0, q1], scale) = scaled([p0, p1, q0, q1]);
    let gap = closest.point_b / scale - closest.point_a / scale;
    let length = gap.norm();
    if length > NORMAL_LENGTH && length.is_finite() {
        return gap / length;
    }
    let (d1, d2) = (p1 - p0, q1 - q0);
    let (a, e) = (d1.norm_squared(), d2.norm_squared());
    let point = POINT_LENGTH * POINT_LENGTH;
    let cross = d1.cross(&d2);
    let n = if a > point && e > point && cross.norm_squared() > PARALLEL_SIN * PARALLEL_SIN * a * e {
        cross
    } else if a > point {
        perpendicular(d1)
    } else if e > point {
        perpendicular(d2)
    } else {
        Vector3::z()
    };
    let sign = if n.dot(&gap) < 0.0 { -1.0 } else { 1.0 };
    n.normalize() * sign
}

/// A vector perpendicular to the non-zero `d`: e_i × d with e_i the coordinate axis least aligned with `d`
/// (its length is at least √(2/3) |d|).
fn perpendicular(d: Vector3<Real>) -> Vector3<Real> {
    let mut axis = Vector3::zeros();
    axis[d.iamin()] = 1.0;
    axis.cross(&d)
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;
    use proptest::test_runner::RngSeed;

    use super::*;

    type V = Vector3<Real>;

    fn v(x: Real, y: Real, z: Real) -> V {
        V::new(x, y, z)
    }

    fn at(x0: V, x1: V, u: Real) -> V {
        x0 + (x1 - x0) * u
    }

    /// The distance tolerance 64 ε M, M the largest coordinate. Basis: the routine's thresholds move the
    /// distance by at most 16 ε M (point-like segments) or 4 ε ℓ ≤ 14 ε M (parallel ones), and computing the
    /// points and norms, here and in the references, rounds by a few ε M each; 64 covers the sum with margin.
    fn tol(g: &[V; 4]) -> Real {
        64.0 * Real::EPSILON * g.iter().fold(Real::MIN_POSITIVE, |m, x| m.max(x.amax()))
    }

    fn point_segment(x: V, x0: V, x1: V) -> Real {
        let (d, dd) = (x1 - x0, (x1 - x0).norm_squared());
        let u = if dd > 0.0 { ((x - x0).dot(&d) / dd).clamp(0.0, 1.0) } else { 0.0 };
        (at(x0, x1, u) - x).norm()
    }

    /// The exact minimum by enumeration rather than clamping: the minimum of the convex |Q(t) − P(s)| over
    /// [0, 1]² is at the lines' stationary point if that lies inside, or on an edge (a point–segment case).
    fn reference(g: &[V; 4]) -> Real {
        let [p0, p1, q0, q1] = *g;
        let edges = [point_segment(p0, q0, q1), point_segment(p1, q0, q1), point_segment(q0, p0, p1)];
        let mut best = edges.iter().fold(point_segment(q1, p0, p1), |m, &d| m.min(d));
        let (d1, d2, w) = (p1 - p0, q1 - q0, q0 - p0);
        let (n, unit) = (d1.cross(&d2), 0.0..=1.0);
        if n.norm_squared() > 0.0 {
            let (s, t) = (w.cross(&d2).dot(&n) / n.norm_squared(), w.cross(&d1).dot(&n) / n.norm_squared());
            if unit.contains(&s) && unit.contains(&t) {
                best = best.min((at(q0, q1, t) - at(p0, p1, s)).norm());
            }
        }
        best
    }

    /// Brute force: the best of a 200 × 200 grid over (s, t), then three 21 × 21 grids of a tenth the step
    /// around the best so far. Every sample is a pair of points on the segments: an upper bound on the minimum.
    fn brute_force(g: &[V; 4]) -> Real {
        let [p0, p1, q0, q1] = *g;
        let (mut best, mut s0, mut t0, mut h, mut n) = (Real::INFINITY, 0.0, 0.0, 1.0 / 199.0, 200);
        for _ in 0..4 {
            let (mut bs, mut bt) = (s0, t0);
            for i in 0..n {
                for j in 0..n {
                    let (s, t) = ((s0 + i as Real * h).clamp(0.0, 1.0), (t0 + j as Real * h).clamp(0.0, 1.0));
                    let d = (at(q0, q1, t) - at(p0, p1, s)).norm();
                    if d < best {
                        (best, bs, bt) = (d, s, t);
                    }
                }
            }
            (s0, t0, h, n) = (bs - h, bt - h, h / 10.0, 21);
        }
        best
    }

    /// Checks one case: parameters in [0, 1], the points at them, the distance theirs, within `tol` of the
    /// exact minimum and no more than `tol` above brute force.
    fn check(g: [V; 4]) -> ClosestPoints {
        let ([p0, p1, q0, q1], tol) = (g, tol(&g));
        let c = closest_points(p0, p1, q0, q1);
        assert!((0.0..=1.0).contains(&c.s) && (0.0..=1.0).contains(&c.t), "{c:?}");
        assert!((c.point_a - at(p0, p1, c.s)).amax() <= tol && (c.point_b - at(q0, q1, c.t)).amax() <= tol);
        assert!((c.distance - (c.point_b - c.point_a).norm()).abs() <= tol, "{c:?}");
        let (exact, brute) = (reference(&g), brute_force(&g));
        assert!((c.distance - exact).abs() <= tol, "{g:?}: {c:?}, exact {exact}");
        assert!(c.distance <= brute + tol, "{g:?}: {c:?}, brute force {brute}");
        c
    }

    /// `check`, then the expected s, t and distance to 1e-12 (the cases are of size ~1); and the same with
    /// A and B swapped (t, s) and with both reversed (1 − s, 1 − t).
    fn expect([p0, p1, q0, q1]: [V; 4], s: Real, t: Real, distance: Real) {
        for (g, s, t) in [([p0, p1, q0, q1], s, t), ([q0, q1, p0, p1], t, s), ([p1, p0, q1, q0], 1.0 - s, 1.0 - t)] {
            let c = check(g);
            let ok = (c.s - s).abs() <= 1e-12 && (c.t - t).abs() <= 1e-12 && (c.distance - distance).abs() <= 1e-12;
            assert!(ok, "{g:?}: {c:?}, expected s {s}, t {t}, distance {distance}");
        }
    }

    #[test]
    fn skew_crossing_and_touching_segments() {
        expect([v(-1., 0., 0.), v(1., 0., 0.), v(0.3, -1., 1.), v(0.3, 1., 1.)], 0.65, 0.5, 1.0);
        expect([v(-1., 0., 0.), v(1., 0., 0.), v(0., -1., 0.), v(0., 1., 0.)], 0.5, 0.5, 0.0); // crossing
        expect([v(-1., 0., 0.), v(1., 0., 0.), v(3., -1., 1.), v(3., 1., 1.)], 1.0, 0.5, 5f64.sqrt()); // s clamped
        expect([v(-1., 0., 0.), v(0., 0., 0.), v(0., -1., 0.), v(0., 1., 0.)], 1.0, 0.5, 0.0); // end on interior
        expect([v(0., 0., 2.), v(0., 0., 0.5), v(-1., 0., 0.), v(3., 0., 0.)], 1.0, 0.25, 0.5); // end over interior
        let (x, y, z) = (v(0.1, 0.2, 0.3), v(1.7, -0.4, 0.9), v(2.5, 1.1, -0.6)); // shared end points
        expect([x, y, y, z], 1.0, 0.0, 0.0);
        expect([x, y, z, y], 1.0, 1.0, 0.0);
        expect([y, x, y, z], 0.0, 0.0, 0.0);
        expect([y, x, z, y], 0.0, 1.0, 0.0);
    }

    #[test]
    fn parallel_segments_take_the_middle_of_the_overlap_or_the_nearest_ends() {
        // B projects onto s ∈ [0.5, 1.5] of A; the overlap [0.5, 1] has its middle at s = 0.75.
        expect([v(0., 0., 0.), v(2., 0., 0.), v(1., 1., 0.), v(3., 1., 0.)], 0.75, 0.25, 1.0);
        expect([v(0., 0., 0.), v(2., 0., 0.), v(3., 1., 0.), v(1., 1., 0.)], 0.75, 0.75, 1.0); // antiparallel
        expect([v(0., 0., 0.), v(4., 0., 0.), v(1., 0., 2.), v(2., 0., 2.)], 0.375, 0.5, 2.0); // B inside A
        expect([v(0., 0., 0.), v(1., 0., 0.), v(2., 1., 0.), v(3., 1., 0.)], 1.0, 0.0, 2f64.sqrt()); // disjoint
        expect([v(0., 0., 0.), v(1., 0., 0.), v(3., 1., 0.), v(2., 1., 0.)], 1.0, 1.0, 2f64.sqrt());
        expect([v(0., 0., 0.), v(1., 0., 0.), v(-3., 1., 0.), v(-2., 1., 0.)], 0.0, 1.0, 5f64.sqrt());
        // Collinear: overlapping, end to end, and apart.
        expect([v(0., 0., 0.), v(1., 0., 0.), v(0.5, 0., 0.), v(2., 0., 0.)], 0.75, 1.0 / 6.0, 0.0);
        expect([v(0., 0., 0.), v(1., 0., 0.), v(1., 0., 0.), v(2., 0., 0.)], 1.0, 0.0, 0.0);
        expect([v(0., 0., 0.), v(1., 0., 0.), v(3., 0., 0.), v(2., 0., 0.)], 1.0, 1.0, 1.0);
    }

    #[test]
    fn zero_length_segments_are_points_at_their_middle() {
        let (x, y) = (v(1., 2., 3.), v(1., 2., 5.));
        expect([x, x, y, y], 0.5, 0.5, 2.0);
        expect([x, x, x, x], 0.5, 0.5, 0.0);
        expect([x, x, v(0., 2., 4.), v(2., 2., 4.)], 0.5, 0.5, 1.0); // point over B's interior
        expect([v(0., 2., 4.), v(2., 2., 4.), x, x], 0.5, 0.5, 1.0); // the same with A and B swapped
        expect([x, x, v(2., 0., 3.), v(3., 0., 3.)], 0.5, 0.0, 5f64.sqrt()); // beyond B's end: clamped
        expect([x, x + v(1e-20, 0., 0.), v(0., 2., 4.), v(2., 2., 4.)], 0.5, 0.5, 1.0); // far below 16 ε M
        expect([x, x, x, v(3., 2., 3.)], 0.5, 0.0, 0.0); // point at B's end
    }

    #[test]
    fn extreme_coordinates_give_finite_results() {
        let (big, tiny, max) = (1e300, 5e-324, Real::MAX);
        let c = closest_points(v(big, 0., 0.), v(-big, 0., 0.), v(0., big, big), v(0., -big, big));
        assert!((c.s, c.t) == (0.5, 0.5) && (c.distance / big - 1.0).abs() <= 1e-15, "{c:?}");
        let cases = [
            [v(max, max, max), v(-max, -max, -max), v(max, -max, 0.), v(-max, max, 0.)],
            [v(max, 0., 0.), v(-max, 0., 0.), v(max, tiny, 0.), v(-max, tiny, 0.)],
            [v(tiny, 0., 0.), v(0., tiny, 0.), v(0., 0., tiny), v(0., 0., 0.)],
            [v(0., 0., 0.); 4],
            [v(big, 1., 0.), v(big, 1. + 1e-290, 0.), v(-big, 0., 1e-300), v(big, 0., -1e-300)],
        ];
        for [p0, p1, q0, q1] in cases {
            let c = closest_points(p0, p1, q0, q1);
            let n = contact_normal(p0, p1, q0, q1, &c);
            let finite = [c.s, c.t, c.distance].iter().chain(&c.point_a).chain(&c.point_b).all(|x| x.is_finite());
            assert!(finite && (0.0..=1.0).contains(&c.s) && (n.norm() - 1.0).abs() <= 1e-15, "{c:?} {n:?}");
        }
    }

    #[test]
    fn capsule_gap_subtracts_both_radii() {
        let (p0, p1, q0, q1) = (v(-1., 0., 0.), v(1., 0., 0.), v(0.3, -1., 1.), v(0.3, 1., 1.));
        let (c, gap) = capsule_gap(p0, p1, q0, q1, 0.25, 0.5);
        assert!(c == closest_points(p0, p1, q0, q1) && (gap - 0.25).abs() <= 1e-15);
        assert!((capsule_gap(p0, p1, q0, q1, 0.75, 0.5).1 + 0.25).abs() <= 1e-15, "overlap: negative gap");
    }

    #[test]
    fn normal_points_from_a_to_b_and_falls_back_at_zero_distance() {
        let normal = |p0, p1, q0, q1, expected: V| {
            let n = contact_normal(p0, p1, q0, q1, &closest_points(p0, p1, q0, q1));
            assert!((n - expected).amax() <= 1e-15, "{n:?}, expected {expected:?}");
        };
        let (a0, a1) = (v(-1., 0., 0.), v(1., 0., 0.));
        normal(a0, a1, v(0.3, -1., 1.), v(0.3, 1., 1.), v(0., 0., 1.)); // skew
        normal(v(0.3, -1., 1.), v(0.3, 1., 1.), a0, a1, v(0., 0., -1.)); // swapped: negated
        normal(a0, a1, v(0., 2., 0.), v(3., 2., 0.), v(0., 1., 0.)); // parallel, apart
        let (b0, b1) = (v(0., -1., -1.), v(0., 3., 3.)); // crossing A at distance 0: d1 × d2, negated when swapped
        normal(a0, a1, b0, b1, v(0., -1., 1.) / 2f64.sqrt());
        normal(b0, b1, a0, a1, v(0., 1., -1.) / 2f64.sqrt());
        // Collinear overlap: e_y × d1 ⊥ A. A point on B's axis: e_x × d2 ⊥ B. Equal points: +z.
        normal(v(0., 0., 0.), v(2., 0., 0.), v(1., 0., 0.), v(3., 0., 0.), v(0., 0., -1.));
        normal(v(1., 1., 1.), v(1., 1., 1.), v(1., 1., 0.), v(1., 1., 3.), v(0., -1., 0.));
        normal(v(1., 1., 1.), v(1., 1., 1.), v(1., 1., 1.), v(1., 1., 1.), v(0., 0., 1.));
    }

    #[test]
    fn apart_beyond_sees_pairs_apart_and_not_pairs_near() {
        let (o, x, y, z) = (v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0), v(0.0, 0.0, 1.0));
        // Far along x (midpoint bound), and crossing 0.5 apart in z (line bound).
        assert!(apart_beyond(o, x, x * 3.0, x * 4.0, 1.0));
        assert!(apart_beyond(o, x, z * 0.5 + y * -1.0 + x * 0.5, z * 0.5 + y + x * 0.5, 0.4));
        assert!(!apart_beyond(o, x, z * 0.5 + y * -1.0 + x * 0.5, z * 0.5 + y + x * 0.5, 0.5));
        // Parallel 0.5 apart but 3 along: the lines are near, the segments are not; no line bound.
        assert!(!apart_beyond(o, x, y * 0.5 + x * 1.5, y * 0.5 + x * 2.5, 0.6));
        assert!(apart_beyond(o, x, y * 0.5 + x * 3.5, y * 0.5 + x * 4.5, 0.6));
    }

    fn point() -> impl Strategy<Value = V> {
        (-1.0..1.0, -1.0..1.0, -1.0..1.0).prop_map(|(x, y, z)| v(x, y, z))
    }

    fn unit() -> impl Strategy<Value = V> {
        point().prop_filter("not too short", |x| x.norm() > 1e-3).prop_map(|x| x.normalize())
    }

    proptest! {
        // A fixed seed: the cases are the same on every run.
        #![proptest_config(ProptestConfig { cases: 256, rng_seed: RngSeed::Fixed(0x5e6), ..ProptestConfig::default() })]

        #[test]
        fn random_segments_match_brute_force(p0 in point(), p1 in point(), q0 in point(), q1 in point()) {
            check([p0, p1, q0, q1]);
        }

        #[test]
        fn apart_beyond_is_a_lower_bound(
            p0 in point(), p1 in point(), q0 in point(), dir in unit(), lb in 0.0..2.0, limit in 0.0..1.0,
            parallel in any::<bool>(),
        ) {
            // Half the cases nearly parallel, where the line bound must not be trusted.
            let d = if parallel { (p1 - p0).try_normalize(1e-6).unwrap_or(dir) + dir * 1e-9 } else { dir };
            let (q1, c) = (q0 + d * lb, closest_points(p0, p1, q0, q0 + d * lb));
            if apart_beyond(p0, p1, q0, q1, limit) {
                prop_assert!(c.distance > limit, "{c:?} limit {limit}");
            }
        }

        #[test]
        fn near_parallel_segments_match_brute_force(
            p0 in point(), off in point(), dir in unit(), kick in unit(), la in 0.01..2.0, lb in -2.0..2.0,
            perturbed in any::<bool>(),
        ) {
            let g = [p0, p0 + dir * la, p0 + off, p0 + off + (dir + kick * if perturbed { 1e-9 } else { 0.0 }) * lb];
            let (a, b) = (check(g), check([g[2], g[3], g[0], g[1]]));
            prop_assert!((a.distance - b.distance).abs() <= tol(&g), "swapped: {a:?} {b:?}");
        }

        #[test]
        fn tiny_segments_match_brute_force(
            p0 in point(), q0 in point(), q1 in point(), da in unit(), db in unit(), ea in -20..-4i32, eb in -20..1i32,
        ) {
            check([p0, p0 + da * 10f64.powi(ea), q0, q1]);
            check([p0, p0 + da * 10f64.powi(ea), q0, q0 + db * 10f64.powi(eb)]);
        }

        #[test]
        fn swapping_reversing_and_translating_keep_the_result(
            p0 in point(), p1 in point(), q0 in point(), q1 in point(), shift in point(), far in 0.0..100.0,
        ) {
            let c = closest_points(p0, p1, q0, q1);
            let same = |d: ClosestPoints, s: Real, t: Real, tol: Real| {
                (d.s - s).abs() <= 1e-6 && (d.t - t).abs() <= 1e-6 && (d.distance - c.distance).abs() <= tol
            };
            let (small, [a0, a1, b0, b1]) = (tol(&[p0, p1, q0, q1]), [p0, p1, q0, q1].map(|p| p + shift * far));
            prop_assert!(same(closest_points(q0, q1, p0, p1), c.t, c.s, small));
            prop_assert!(same(closest_points(p1, p0, q1, q0), 1.0 - c.s, 1.0 - c.t, small));
            // The shifted inputs are rounded to ε times their own size: the two tolerances add.
            prop_assert!(same(closest_points(a0, a1, b0, b1), c.s, c.t, small + tol(&[a0, a1, b0, b1])));
        }
    }
}
