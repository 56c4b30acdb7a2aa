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
//! shrinks 4× when the step is halved: so [`worst_new_overlap`] measures it before the projection,
//! and the step that made too much is taken again, split finer ([`super::scene::Scene::step`]).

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

/// The worst new overlap a step left among the pairs `looked` at, mm: the largest depth a pair
/// reached beyond both `allowed` and the depth it started the step at. Pairs of two kinematic
/// fibres are left out (no step of the dynamics moves them), as are a segment pair's line-contact
/// points (its closest points are at least as deep).
pub fn worst_new_overlap(
    fibres: &[Vec<SegmentState>],
    kinematic: &[bool],
    looked: &[Looked],
    radius: f64,
    allowed: f64,
    length: f64,
) -> f64 {
    looked
        .iter()
        .filter(|l| l.key[4] == 0 && l.key[0] != l.key[2] && !(kinematic[l.key[0]] && kinematic[l.key[2]]))
        .map(|&Looked { key: [fi, si, fj, sj, _], gap: gap0 }| {
            let (a0, a1) = fibres[fi][si].ends(length);
            let (b0, b1) = fibres[fj][sj].ends(length);
            let (_, gap) = capsule_gap(a0, a1, b0, b1, radius, radius);
            (-gap - allowed.max(-gap0)).max(0.0)
        })
        .fold(0.0, f64::max)
}

/// Pushes apart the pairs `looked` at that overlap deeper than `allowed` (mm) after a step; a
/// fibre with `kinematic[f]` is not moved.
pub fn project_contacts(
    fibres: &mut [Vec<SegmentState>],
    kinematic: &[bool],
    looked: &[Looked],
    radius: f64,
    allowed: f64,
    length: f64,
) {
    // Clumps of carded fibres at one tooth need more than a few passes (4 left 0.13–0.20 d_f).
    // After the first pass, a pair can only have changed if one of its fibres was pushed since
    // its last look (in the pass before, or earlier in this one): the others are skipped, which
    // gives the same pushes in the same order.
    let mut before = vec![true; fibres.len()];
    let mut pushed = vec![false; fibres.len()];
    for _ in 0..PASSES {
        let mut any = false;
        for &Looked { key: [fi, si, fj, sj, point], .. } in looked {
            if point != 0 || fi == fj || !(before[fi] || before[fj] || pushed[fi] || pushed[fj]) {
                continue;
            }
            let (a0, a1) = fibres[fi][si].ends(length);
            let (b0, b1) = fibres[fj][sj].ends(length);
            let (cp, gap) = capsule_gap(a0, a1, b0, b1, radius, radius);
            if gap >= -allowed {
                continue;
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
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::{project_contacts, worst_new_overlap, Looked};
    use crate::sim::chain::{segments_from_points, SegmentState};

    const R: f64 = 0.006;
    const D: f64 = 2.0 * R;
    const ALLOWED: f64 = 0.01 * D;

    /// A one-segment fibre from a to b.
    fn rod(a: [f64; 3], b: [f64; 3]) -> Vec<SegmentState> {
        segments_from_points(&[Vector3::from(a), Vector3::from(b)], Vector3::zeros())
    }

    /// Two one-segment fibres crossing at right angles, `gap` apart (mm) in z.
    fn crossing(gap: f64) -> Vec<Vec<SegmentState>> {
        vec![rod([-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]), rod([0.0, -0.5, D + gap], [0.0, 0.5, D + gap])]
    }

    fn gap(f: &[Vec<SegmentState>]) -> f64 {
        f[1][0].centre.z - f[0][0].centre.z - D
    }

    const PAIR: [usize; 5] = [0, 0, 1, 0, 0];

    #[test]
    fn a_new_overlap_is_measured_and_pushed_back_to_the_allowed_depth_the_dynamic_side_moving() {
        let mut f = crossing(-0.2 * D);
        let looked = [Looked { key: PAIR, gap: 0.0 }];
        let new = worst_new_overlap(&f, &[true, false], &looked, R, ALLOWED, 1.0);
        assert!((new - (0.2 * D - ALLOWED)).abs() < 1e-12, "{new}");
        project_contacts(&mut f, &[true, false], &looked, R, ALLOWED, 1.0);
        // Pushed to the allowed depth, a hair beyond it (1e-4 of the excess).
        let excess = 0.2 * D - ALLOWED;
        assert!(gap(&f) > -ALLOWED && gap(&f) < -ALLOWED + 1e-3 * excess, "{}", gap(&f));
        assert_eq!(f[0][0].centre, Vector3::zeros(), "the kinematic fibre moved");
    }

    #[test]
    fn an_overlap_the_step_started_with_is_not_new_and_only_its_deepening_counts() {
        let looked = [Looked { key: PAIR, gap: -0.15 * D }];
        let new =
            |f: &[Vec<SegmentState>], kinematic: &[bool]| worst_new_overlap(f, kinematic, &looked, R, ALLOWED, 1.0);
        assert!((new(&crossing(-0.2 * D), &[false, false]) - 0.05 * D).abs() < 1e-12);
        assert_eq!(new(&crossing(-0.1 * D), &[false, false]), 0.0, "shallower than it started");
        assert_eq!(new(&crossing(0.001), &[false, false]), 0.0, "apart");
        assert_eq!(new(&crossing(-0.5 * D), &[true, true]), 0.0, "two kinematic fibres: no step moves them");
    }

    /// One fibre across two others, both overlapping it: the measure is taken before any push, so
    /// it is the deeper of the two whatever the order of the pairs (a push for one pair moves the
    /// shared fibre and changes the other's depth), and the projection clears both.
    #[test]
    fn the_measure_of_pairs_sharing_a_fibre_does_not_depend_on_their_order() {
        let fibres = vec![
            rod([-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]),
            rod([-0.3, -0.5, D - 0.3 * D], [-0.3, 0.5, D - 0.3 * D]),
            rod([0.3, -0.5, -D + 0.2 * D], [0.3, 0.5, -D + 0.2 * D]),
        ];
        let a = Looked { key: [0, 0, 1, 0, 0], gap: 0.0 };
        let b = Looked { key: [0, 0, 2, 0, 0], gap: 0.0 };
        let free = [false; 3];
        for looked in [[a, b], [b, a]] {
            let new = worst_new_overlap(&fibres, &free, &looked, R, ALLOWED, 1.0);
            assert!((new - (0.3 * D - ALLOWED)).abs() < 1e-12, "{looked:?}: {new}");
            let mut f = fibres.clone();
            project_contacts(&mut f, &free, &looked, R, ALLOWED, 1.0);
            // Gauss–Seidel converges geometrically: cleared to far below the allowed depth.
            let left = worst_new_overlap(&f, &free, &looked, R, ALLOWED, 1.0);
            assert!(left < 1e-6 * ALLOWED, "{looked:?}: {left} mm left");
        }
    }
}
