//! Contact post-stabilisation, and what it tells the step about its own error.
//!
//! [C: the position projection of Cline & Pai 2003, as for the joints] A pair the step looked at,
//! in its LCP or not, left overlapping deeper than `allowed` is pushed apart by rigid translations
//! of its fibres along the normal, a kinematic side not moving; Gauss–Seidel passes. Velocities
//! are not touched, so no momentum is injected.
//!
//! The linearised rows keep a pair's gap at its closest points to first order (and the turning
//! of those material points to second), so what a step leaves is its truncation error. One
//! term of it is not small on crossing segments that turn while they slide across each other: the
//! closest points move along segments whose normal turns, and the error is about the slide times
//! the turn [R: 0.19 d_f in one step at 800 rpm, 8 thou, tuft 0, layer 15, where a fibre was hooked
//! beside two others; the rows had predicted a gap of 0]. Being second order in the step, it
//! shrinks 4× when the step is halved: so the projection reports the worst *new* overlap, and the
//! step that made too much is taken again, split finer ([`super::scene::Scene::step`]).

use super::chain::SegmentState;
use crate::geometry::{capsule_gap, contact_normal};

/// A contact's identity across steps: fibre, segment, fibre, segment, and which contact of the
/// segment pair ([`super::assemble::ContactRows::point`]).
pub type ContactKey = [usize; 5];

/// Gauss–Seidel passes at most (it stops once no pair is deeper than allowed).
const PASSES: usize = 16;

/// A pair the step looked at and its gap when it looked, mm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Looked {
    /// The contact.
    pub key: ContactKey,
    /// Its gap at detection (closest points of the segments for `key[4] == 0`), mm.
    pub gap: f64,
}

/// Pushes apart the pairs `looked` at that overlap deeper than `allowed` (mm) after a step; a
/// fibre with `kinematic[f]` is not moved. Returns the step's worst new overlap before any push:
/// the largest depth a pair reached beyond both `allowed` and the depth it started the step at, mm.
pub fn project_contacts(
    fibres: &mut [Vec<SegmentState>],
    kinematic: &[bool],
    looked: &[Looked],
    radius: f64,
    allowed: f64,
    length: f64,
) -> f64 {
    // Clumps of carded fibres at one tooth need more than a few passes (4 left 0.13–0.20 d_f).
    // After the first pass, a pair can only have changed if one of its fibres was pushed since
    // its last look (in the pass before, or earlier in this one): the others are skipped, which
    // gives the same pushes in the same order.
    let mut before = vec![true; fibres.len()];
    let mut pushed = vec![false; fibres.len()];
    let mut worst_new = 0.0_f64;
    for pass in 0..PASSES {
        let mut any = false;
        for &Looked { key: [fi, si, fj, sj, point], gap: gap0 } in looked {
            if point != 0 || fi == fj || !(before[fi] || before[fj] || pushed[fi] || pushed[fj]) {
                continue;
            }
            let (a0, a1) = fibres[fi][si].ends(length);
            let (b0, b1) = fibres[fj][sj].ends(length);
            let (cp, gap) = capsule_gap(a0, a1, b0, b1, radius, radius);
            if gap >= -allowed {
                continue;
            }
            if pass == 0 {
                worst_new = worst_new.max(-gap - allowed.max(-gap0));
            }
            let (wi, wj) = (f64::from(u8::from(!kinematic[fi])), f64::from(u8::from(!kinematic[fj])));
            if wi + wj == 0.0 {
                continue;
            }
            let n = contact_normal(a0, a1, b0, b1, &cp);
            let push = (-allowed - gap) * 1.0001;
            for s in &mut fibres[fi] {
                s.centre -= n * push * wi / (wi + wj);
            }
            for s in &mut fibres[fj] {
                s.centre += n * push * wj / (wi + wj);
            }
            pushed[fi] |= wi > 0.0;
            pushed[fj] |= wj > 0.0;
            any = true;
        }
        if !any {
            break;
        }
        std::mem::swap(&mut before, &mut pushed);
        pushed.iter_mut().for_each(|b| *b = false);
    }
    worst_new
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::{project_contacts, Looked};
    use crate::sim::chain::segments_from_points;

    const R: f64 = 0.006;

    /// Two one-segment fibres crossing at right angles, `gap` apart (mm) in z.
    fn crossing(gap: f64) -> Vec<Vec<crate::sim::chain::SegmentState>> {
        let z = 2.0 * R + gap;
        vec![
            segments_from_points(&[Vector3::new(-0.5, 0.0, 0.0), Vector3::new(0.5, 0.0, 0.0)], Vector3::zeros()),
            segments_from_points(&[Vector3::new(0.0, -0.5, z), Vector3::new(0.0, 0.5, z)], Vector3::zeros()),
        ]
    }

    fn gap(f: &[Vec<crate::sim::chain::SegmentState>]) -> f64 {
        f[1][0].centre.z - f[0][0].centre.z - 2.0 * R
    }

    #[test]
    fn a_new_overlap_is_reported_and_pushed_back_to_the_allowed_depth_the_dynamic_side_moving() {
        let allowed = 0.01 * 2.0 * R;
        let mut f = crossing(-0.2 * 2.0 * R);
        let looked = [Looked { key: [0, 0, 1, 0, 0], gap: 0.0 }];
        let new = project_contacts(&mut f, &[true, false], &looked, R, allowed, 1.0);
        assert!((new - (0.2 * 2.0 * R - allowed)).abs() < 1e-12, "{new}");
        // Pushed to the allowed depth, a hair beyond it (1e-4 of the excess).
        let excess = 0.2 * 2.0 * R - allowed;
        assert!(gap(&f) > -allowed && gap(&f) < -allowed + 1e-3 * excess, "{}", gap(&f));
        assert_eq!(f[0][0].centre, Vector3::zeros(), "the kinematic fibre moved");
    }

    #[test]
    fn an_overlap_the_step_started_with_is_not_new_and_only_its_deepening_counts() {
        let allowed = 0.01 * 2.0 * R;
        let looked = [Looked { key: [0, 0, 1, 0, 0], gap: -0.15 * 2.0 * R }];
        let new = project_contacts(&mut crossing(-0.2 * 2.0 * R), &[false, false], &looked, R, allowed, 1.0);
        assert!((new - 0.05 * 2.0 * R).abs() < 1e-12, "{new}");
        let shallower = project_contacts(&mut crossing(-0.1 * 2.0 * R), &[false, false], &looked, R, allowed, 1.0);
        assert_eq!(shallower, 0.0);
        let apart = project_contacts(&mut crossing(0.001), &[false, false], &looked, R, allowed, 1.0);
        assert_eq!(apart, 0.0);
    }
}
