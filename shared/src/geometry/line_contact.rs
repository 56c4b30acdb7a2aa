//! The ends of the stretch where two nearly parallel segments face each other [C: the two-point
//! manifold of capsule–capsule contact in rigid-body engines, e.g. Box2D's `b2CollideCapsules`].
//!
//! Two segments at a small angle touch along a line, not at a point. A single contact at their
//! closest points holds the gap there only: a turn of one about that point, or a push that slides
//! the closest point along them, sinks the rest of it into the other. The stretch of A that faces
//! B is A's parameter interval covered by B's end points projected on A's line; its two ends, each
//! with its closest point on B, are where a second and third contact hold the line.

use nalgebra::Vector3;

use super::segment_segment::ClosestPoints;
use super::Real;

/// The two ends (lower s first) of the stretch of A (`p0`–`p1`) that faces B (`q0`–`q1`), each
/// with its closest point on B; `None` when B's projection covers at most one point of A (or
/// either segment has no length).
pub fn facing_ends(
    p0: Vector3<Real>,
    p1: Vector3<Real>,
    q0: Vector3<Real>,
    q1: Vector3<Real>,
) -> Option<[ClosestPoints; 2]> {
    let (d1, d2) = (p1 - p0, q1 - q0);
    let (a, e) = (d1.norm_squared(), d2.norm_squared());
    if !(a > 0.0 && e > 0.0) {
        return None;
    }
    let on_a = |q: Vector3<Real>| ((q - p0).dot(&d1) / a).clamp(0.0, 1.0);
    let (u, v) = (on_a(q0), on_a(q1));
    let (lo, hi) = (u.min(v), u.max(v));
    if hi <= lo {
        return None;
    }
    let end = |s: Real| {
        let point_a = p0 + s * d1;
        let t = ((point_a - q0).dot(&d2) / e).clamp(0.0, 1.0);
        let point_b = q0 + t * d2;
        ClosestPoints { s, t, point_a, point_b, distance: (point_b - point_a).norm() }
    };
    Some([end(lo), end(hi)])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: Real, y: Real, z: Real) -> Vector3<Real> {
        Vector3::new(x, y, z)
    }

    /// Parallel segments offset along their length face each other over the overlap of their
    /// projections; each end's partner is the closest point on B, at the segments' distance.
    #[test]
    fn parallel_segments_face_each_other_over_their_overlap() {
        let [lo, hi] = facing_ends(v(0., 0., 0.), v(1., 0., 0.), v(0.25, 0.1, 0.), v(1.5, 0.1, 0.)).expect("overlap");
        assert_eq!((lo.s, hi.s), (0.25, 1.0));
        assert!((lo.t - 0.0).abs() < 1e-15 && (hi.t - 0.6).abs() < 1e-15, "{} {}", lo.t, hi.t);
        assert!((lo.distance - 0.1).abs() < 1e-15 && (hi.distance - 0.1).abs() < 1e-15);
        // Reversing B gives the same stretch.
        let [lo2, hi2] = facing_ends(v(0., 0., 0.), v(1., 0., 0.), v(1.5, 0.1, 0.), v(0.25, 0.1, 0.)).expect("overlap");
        assert_eq!((lo2.s, hi2.s), (0.25, 1.0));
        assert!((lo2.t - 1.0).abs() < 1e-15 && (hi2.t - 0.4).abs() < 1e-15);
    }

    /// Segments whose projections do not overlap, a segment across the other's line at a right
    /// angle (its projection a point), and a point-segment face nothing.
    #[test]
    fn no_stretch_without_an_overlap() {
        let (p0, p1) = (v(0., 0., 0.), v(1., 0., 0.));
        assert!(facing_ends(p0, p1, v(2., 0.1, 0.), v(3., 0.1, 0.)).is_none());
        assert!(facing_ends(p0, p1, v(0.5, 0.1, 0.), v(0.5, 1.0, 0.)).is_none());
        assert!(facing_ends(p0, p1, v(0.5, 0.1, 0.), v(0.5, 0.1, 0.)).is_none());
    }

    /// A small angle: the ends' distances grow with the angle along the stretch, and each end's
    /// partner is the closest point of B to it.
    #[test]
    fn a_small_angle_gives_the_distances_at_the_ends() {
        let alpha: Real = 0.05;
        let (q0, q1) = (v(0., 0.01, 0.), v(alpha.cos(), 0.01 + alpha.sin(), 0.));
        let [lo, hi] = facing_ends(v(0., 0., 0.), v(1., 0., 0.), q0, q1).expect("overlap");
        assert_eq!(lo.s, 0.0);
        assert!((hi.s - alpha.cos()).abs() < 1e-15);
        assert!(hi.distance > lo.distance);
        // lo's foot on B's line is before q0, so its partner is q0; hi's is inside B.
        assert_eq!((lo.t, lo.point_b), (0.0, q0));
        assert!(hi.t > 0.0 && hi.t < 1.0);
        assert!(((hi.point_b - hi.point_a).dot(&(q1 - q0))).abs() < 1e-15, "the foot of the perpendicular");
    }
}
