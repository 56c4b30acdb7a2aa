//! The detect stage: candidate contacts within the step's margin, with their rows. The broad
//! phase (the near list, kept across steps) or every pair, then an exact cheap bound, then the
//! capsules' closest points; nearly parallel segments get contacts along their facing stretch.

use nalgebra::{DVector, Vector3};

use super::Scene;
use crate::contact::{all_pairs, Segment};
use crate::geometry::{apart_beyond, capsule_gap, contact_normal, facing_ends, ClosestPoints};
use crate::sim::assemble::ContactRows;
use crate::sim::chain::segment_velocities;

/// Nearly parallel segments, sin θ at most this, touch along a line: besides the contact at their
/// closest points they get one at each end of the stretch where they face each other, when that
/// end is within the margin and a quarter of a segment or more from the closest points [R: one
/// contact let two fibres on one tooth, 0.04 rad apart, sink 0.9 d_f into each other in a step].
const LINE_CONTACT_SIN: f64 = 0.1;
/// How far (in A's segment parameter) an end of the facing stretch must be from the closest
/// points to be a contact of its own.
const LINE_CONTACT_SPACING: f64 = 0.25;

/// How far beyond the contact distance (2 r + margin) the near list looks when it is built: a
/// segment is looked for anew once it has moved (factor − 1) / 2 of that distance. The list
/// only narrows the search (the contacts found do not depend on it); 4–6 cost least, measured
/// (docs/notes/2026-12-23-default-and-cost.md, "A cheaper step").
const NEAR_REACH: f64 = 5.0;

impl Scene {
    /// Which fibres move relative to the feed with velocities `nu`.
    pub(super) fn moving(&self, nu: &[&DVector<f64>]) -> Vec<bool> {
        let feed = Vector3::new(self.params.scaled_feed_speed, 0.0, 0.0);
        nu.iter().map(|v| segment_velocities(v).any(|(sv, w)| (sv - feed).norm() > 1e-9 || w.norm() > 1e-9)).collect()
    }

    /// Candidate contacts within the margin, with rows, for the pairs with a fibre in `mask` and
    /// none in `skip` (pairs already found). Records the deepest overlap seen.
    pub(super) fn detect(&mut self, mask: &[bool], skip: &[bool]) -> Vec<ContactRows> {
        let p = &self.params;
        let l = p.inertia.length;
        let segs: Vec<Segment> = self
            .fibres
            .iter()
            .enumerate()
            .flat_map(|(f, chain)| {
                chain.iter().enumerate().map(move |(k, s)| {
                    let (a, b) = s.ends(l);
                    Segment { fibre: f as u32, index: k as u32, a, b }
                })
            })
            .collect();
        let mut out = Vec::new();
        let mut deepest = 0.0_f64;
        let active: Vec<bool> = segs.iter().map(|s| mask[s.fibre as usize]).collect();
        let margin = self.margin;
        let mut pairs = Vec::new();
        if p.broad_phase {
            self.near.candidates(&segs, &active, 2.0 * p.radius + margin, NEAR_REACH, l, &mut pairs);
        } else {
            all_pairs(&segs, &active, &mut pairs);
        }
        for (i, j) in pairs {
            let (si, sj) = (&segs[i], &segs[j]);
            let (fi, fj) = (si.fibre as usize, sj.fibre as usize);
            // Many candidates are still apart: a cheap bound drops them exactly.
            if skip[fi] || skip[fj] || apart_beyond(si.a, si.b, sj.a, sj.b, 2.0 * p.radius + margin) {
                continue;
            }
            let (cp, gap) = capsule_gap(si.a, si.b, sj.a, sj.b, p.radius, p.radius);
            deepest = deepest.max(-gap);
            if -gap > 0.05 * 2.0 * p.radius {
                let k = [fi, si.index as usize, fj, sj.index as usize, 0];
                tracing::debug!(
                    step = self.steps, time = self.time, fi, fj, si = si.index, sj = sj.index,
                    depth = -gap / (2.0 * p.radius), in_pairs = self.pairs.iter().any(|p| p.key == k),
                    roles = ?(self.roles[fi].name(), self.roles[fj].name()), "deep overlap"
                );
            }
            if gap > margin {
                continue;
            }
            let (ki, kj) = (si.index as usize, sj.index as usize);
            let st = [&self.fibres[fi][ki], &self.fibres[fj][kj]];
            let contact = |c: &ClosestPoints, gap: f64, point: usize| {
                let n = contact_normal(si.a, si.b, sj.a, sj.b, c);
                let pts = [c.point_a + p.radius * n, c.point_b - p.radius * n];
                ContactRows { point, ..ContactRows::new([fi, fj], [ki, kj], st, pts, n, gap, p.mu, p.directions) }
            };
            out.push(contact(&cp, gap, 0));
            let (d1, d2) = (si.b - si.a, sj.b - sj.a);
            if d1.cross(&d2).norm() <= LINE_CONTACT_SIN * d1.norm() * d2.norm() {
                for (k, end) in facing_ends(si.a, si.b, sj.a, sj.b).into_iter().flatten().enumerate() {
                    let gap = end.distance - 2.0 * p.radius;
                    if gap <= margin && (end.s - cp.s).abs() >= LINE_CONTACT_SPACING {
                        out.push(contact(&end, gap, k + 1));
                    }
                }
            }
        }
        self.invariants.penetration = self.invariants.penetration.max(deepest / (2.0 * p.radius));
        out
    }
}
