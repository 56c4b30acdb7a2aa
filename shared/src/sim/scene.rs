//! One sub-step of the scene, as named stages: classify → dynamics → detect → solve (assemble +
//! LCP per island, in rounds) → integrate. The state (`Scene`) is plain data; the stages are
//! functions over it with a timer each.
//!
//! The contact set of a sub-step [R, "model only what the scene needs"]: candidate pairs are
//! segment pairs within the contact margin, at least one of them on a fibre that moves relative to
//! the feed (two fibres moving with the feed cannot close a gap). A pair enters the LCP when its
//! normal row would be violated by the velocities without it, or when it carried impulse in the
//! previous sub-step; after a solve, pairs that the new velocities would close enter too and the
//! LCP is solved again (warm-started), up to `max_rounds` rounds. A pair that is not in the LCP
//! provably has no impulse: its normal row holds without one. A pair has one contact, at its
//! closest points, unless the segments are nearly parallel: then also one at each end of the
//! stretch where they face each other, so that the line they touch along is held.

use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::{DVector, Vector3};
use smallvec::smallvec;

use super::assemble::{accumulate, assemble, normal_offset, ContactRows, FibreTerms, Impulse};
use super::chain::{
    chain_dynamics_into, joint_points, joint_separation, project_joints, segment_velocities, set_velocities,
    velocity_vector, Anchor, ChainDynamics, SegmentInertia, SegmentState,
};
use super::contact_pgs;
use super::islands::{cone_excess, island_is_static, islands};
use super::projection::{project_contacts, worst_new_overlap, ContactKey, Looked};
use super::roles::{arc_length, card_wins, first_crossing, Grip, Hook, Role};
use super::stats::{Invariants, SolverStats, StageTimes};
use super::teeth::Teeth;
use crate::contact::{all_pairs, NearList, Segment};
use crate::geometry::{apart_beyond, capsule_gap, contact_normal, facing_ends, ClosestPoints};
use crate::lcp::policy::solve_warm;
use crate::lcp::report::{MethodUsed, Stage, Termination};
use crate::lcp::{Method, SolveOptions, SolveReport, Status};

/// Everything a sub-step needs that does not change during a case.
#[derive(Clone, Debug)]
pub struct SceneParams {
    /// Segment mass properties.
    pub inertia: SegmentInertia,
    /// Fibre radius, mm.
    pub radius: f64,
    /// Fibre–fibre friction coefficient.
    pub mu: f64,
    /// Sub-step h_sub, ms.
    pub h: f64,
    /// Friction directions n_d.
    pub directions: usize,
    /// Speculative-contact margin, mm.
    pub margin: f64,
    /// Baumgarte factor γ_B.
    pub baumgarte: f64,
    /// Overlap kept without correction, mm [R: 0.01 d_f].
    pub allowed_overlap: f64,
    /// Fraction of an overlap beyond `allowed_overlap` that a step corrects [0.8, R]. The
    /// linearised rows miss a rotating segment's curvature by r θ²/2 a step (≤ 0.02 d_f at
    /// `max_rotation` 0.03), so the steady overlap is about allowed + that / this fraction.
    pub contact_correction: f64,
    /// Feed speed after the ×K scale-up, v_f,eff = Δx_K / h, mm/ms.
    pub feed_speed: f64,
    /// LCP solver options.
    pub solver: SolveOptions,
    /// Solve contact islands separately.
    pub split_islands: bool,
    /// Skip islands that z = 0 solves.
    pub skip_static_islands: bool,
    /// Cull segment pairs with the near list; off, every pair goes to the narrow phase.
    pub broad_phase: bool,
    /// Carded fibres clear ahead of the rest become kinematic ([`Role::Withdrawn`]).
    pub drop_withdrawn_fibres: bool,
    /// Contact-set rounds at most per step [10, R].
    pub max_rounds: usize,
    /// Largest rotation of a segment in one step, rad [0.1, R]: a sub-step is split into equal
    /// steps so that no segment turns more than this. The joint and contact rows carry the
    /// second-order (centripetal) term of a turning point's path, so what they miss is third
    /// order, r θ³/6 ≈ 0.007 d_f at a segment's end.
    pub max_rotation: f64,
    /// Steps at most per sub-step [32].
    pub max_splits: u32,
    /// Compliance of grips and cards, as a fraction of a segment's inverse mass [0.01, R].
    pub anchor_compliance: f64,
    /// A card's correction velocity moves its fibre in a step but is not kept after it.
    pub split_card_correction: bool,
}

/// The state of a case in progress.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Per fibre, its segments.
    pub fibres: Vec<Vec<SegmentState>>,
    /// Per fibre, its role in the current sub-step.
    pub roles: Vec<Role>,
    /// The teeth.
    pub teeth: Teeth,
    /// Time, ms.
    pub time: f64,
    /// The parameters.
    pub params: SceneParams,
    /// Impulses of the previous sub-step by contact (warm start and contact persistence).
    warm: BTreeMap<ContactKey, Impulse>,
    /// Fibres ever hooked.
    pub ever_carded: Vec<bool>,
    /// Solver statistics so far.
    pub solver: SolverStats,
    /// Invariants so far.
    pub invariants: Invariants,
    /// Time per stage so far.
    pub times: StageTimes,
    /// The current step's length, ms (the sub-step, or a part of it).
    h: f64,
    /// The current step's contact margin, mm.
    margin: f64,
    /// The contacts the current step looked at (its candidates within the margin, in the LCP or
    /// not), with their gaps then: the contact post-stabilisation keeps all of their segment pairs
    /// apart, and the step's new overlap is measured against those gaps.
    pairs: Vec<Looked>,
    /// The near segment pairs, kept across steps (detection's broad phase).
    pub(super) near: NearList,
    /// The matrix-free PGS's buffers, kept across solves.
    pgs: contact_pgs::Workspace,
    /// The fibres as a step found them, to take it again (kept, so saving them reuses its
    /// vectors).
    retry_fibres: Vec<Vec<SegmentState>>,
    /// A step's velocities, the contact impulses by fibre and one A·impulse, kept so that a
    /// round of the contact solve allocates no vectors.
    velocity_buffers: (Vec<DVector<f64>>, Vec<DVector<f64>>, DVector<f64>),
    /// Every fibre's eliminated dynamics of the last step, kept for their buffers.
    dynamics_buffer: Vec<ChainDynamics>,
    /// Steps taken (sub-steps and their parts), retried ones included.
    pub steps: u32,
    /// Steps taken again, split finer, because the solve made a segment turn too far or the step
    /// left too deep a new overlap ([`NEW_OVERLAP_RETRY`]).
    pub retried: u32,
    /// Of those, the ones taken again for a new overlap.
    pub overlap_retries: u32,
}

/// Nearly parallel segments, sin θ at most this, touch along a line: besides the contact at their
/// closest points they get one at each end of the stretch where they face each other, when that
/// end is within the margin and a quarter of a segment or more from the closest points [R: one
/// contact let two fibres on one tooth, 0.04 rad apart, sink 0.9 d_f into each other in a step].
const LINE_CONTACT_SIN: f64 = 0.1;
/// How far (in A's segment parameter) an end of the facing stretch must be from the closest
/// points to be a contact of its own.
const LINE_CONTACT_SPACING: f64 = 0.25;

/// A grip closes its error at up to this many tooth speeds, a card at one [R]: at one, carded
/// neighbours swinging about a gripped fibre dragged its compliant grip faster than it closed, and
/// the error grew step after step (12.3 µm at 600 rpm, 8 thou, tuft 6, layer 46; 5 µm allowed).
/// Still a limit, so that an error is not closed at error / h in a finely split step.
const GRIP_CORRECTION_SPEEDS: f64 = 4.0;

/// A step that leaves a pair overlapping deeper than this (fraction of d_f, beyond the allowed
/// overlap and the depth the pair started at) is taken again, split finer, once a sub-step [R:
/// half the invariant's 0.1 d_f]. The error is second order in the step ([`super::projection`]),
/// so splitting by the square root of the excess brings it under.
pub const NEW_OVERLAP_RETRY: f64 = 0.05;

/// How far beyond the contact distance (2 r + margin) the near list looks when it is built: a
/// segment is looked for anew once it has moved (factor − 1) / 2 of that distance. The list
/// only narrows the search (the contacts found do not depend on it); 4–6 cost least, measured
/// (3, the earlier value, re-listed about 40 of 600 segments in 9 steps of 10; BENCHMARKS.md,
/// "A cheaper step").
const NEAR_REACH: f64 = 5.0;

fn lap(t: &mut Instant) -> f64 {
    let now = Instant::now();
    let s = (now - *t).as_secs_f64();
    *t = now;
    s
}

/// Makes `v` a copy of `from`, or `n` zeros, reusing its buffer when it already has length `n`.
fn refill(v: &mut DVector<f64>, n: usize, from: Option<&DVector<f64>>) {
    if v.len() != n {
        *v = DVector::zeros(n);
    }
    match from {
        Some(x) => v.copy_from(x),
        None => v.fill(0.0),
    }
}

/// Makes `vs` one vector per fibre of `dynamics`, each its ν_free (`copy`) or zeros.
fn per_fibre(vs: &mut Vec<DVector<f64>>, dynamics: &[ChainDynamics], copy: bool) {
    vs.truncate(dynamics.len());
    vs.resize_with(dynamics.len(), || DVector::zeros(0));
    for (v, d) in vs.iter_mut().zip(dynamics) {
        refill(v, d.v_free.len(), copy.then_some(&d.v_free));
    }
}

impl Scene {
    /// A scene with the fibres (joint-point chains) moving with the feed.
    pub fn new(fibres: &[Vec<Vector3<f64>>], teeth: Teeth, params: SceneParams) -> Self {
        let feed = Vector3::new(params.feed_speed, 0.0, 0.0);
        let fibres: Vec<Vec<SegmentState>> =
            fibres.iter().map(|f| super::chain::segments_from_points(f, feed)).collect();
        let n = fibres.len();
        Self {
            fibres,
            roles: vec![Role::Free; n],
            teeth,
            time: 0.0,
            params,
            warm: BTreeMap::new(),
            ever_carded: vec![false; n],
            solver: SolverStats::default(),
            invariants: Invariants::default(),
            times: StageTimes::default(),
            h: 0.0,
            margin: 0.0,
            pairs: Vec::new(),
            near: NearList::default(),
            pgs: contact_pgs::Workspace::default(),
            retry_fibres: Vec::new(),
            velocity_buffers: (Vec::new(), Vec::new(), DVector::zeros(0)),
            dynamics_buffer: Vec::new(),
            steps: 0,
            retried: 0,
            overlap_retries: 0,
        }
    }

    /// The fibres as joint-point chains.
    pub fn chains(&self) -> Vec<Vec<Vector3<f64>>> {
        self.fibres.iter().map(|f| joint_points(f, self.params.inertia.length).to_vec()).collect()
    }

    /// True while some fibre is in the nip (gripped or held).
    pub fn any_gripped(&self) -> bool {
        self.roles.iter().any(|r| matches!(r, Role::Gripped(_) | Role::Held))
    }

    /// One sub-step, split into equal steps where the scene moves fast (`max_rotation`, margin).
    pub fn step(&mut self) {
        let p = &self.params;
        let w_max = self.fibres.iter().flatten().map(|s| s.w.norm()).fold(0.0, f64::max);
        let by_rotation = w_max * p.h / p.max_rotation;
        let max_splits = p.max_splits.max(1);
        let mut k = (by_rotation.ceil() as u32).clamp(1, max_splits);
        let (h_sub, max_rotation) = (p.h, p.max_rotation);
        let mut done = 0.0;
        let retry_depth = NEW_OVERLAP_RETRY * 2.0 * self.params.radius;
        let mut overlap_retry_used = false;
        // A step that the solve itself set spinning faster than twice the limit (a fibre jerked by
        // a tooth), or that left too deep a new overlap, is taken again, split finer, from the
        // saved state.
        while done < h_sub * (1.0 - 1e-9) {
            self.h = (h_sub / f64::from(k)).min(h_sub - done);
            // Pairs are looked at within the margin (per sub-step, so scaled to this step),
            // widened to what two of the fastest points can close in the step (with a reserve for
            // what the solve adds).
            let v_max = self.fastest_point(self.fibres.iter().flatten().map(|s| (s.v, s.w)));
            self.margin = (self.params.margin * self.h / h_sub).max(2.5 * v_max * self.h);
            // What a step changes, to take it again (`withdraw` reads the last step's pairs before
            // `solve` rebuilds them).
            self.retry_fibres.clone_from(&self.fibres);
            let saved = (
                self.roles.clone(),
                self.warm.clone(),
                self.ever_carded.clone(),
                self.pairs.clone(),
                (self.time, self.invariants, self.solver),
            );
            let (turned, new_overlap) = self.step_once();
            let by_turn = turned > 2.0 * max_rotation;
            let by_overlap = new_overlap > retry_depth && !overlap_retry_used;
            if (by_turn || by_overlap) && k < max_splits {
                std::mem::swap(&mut self.fibres, &mut self.retry_fibres);
                (self.roles, self.warm, self.ever_carded, self.pairs, (self.time, self.invariants, self.solver)) =
                    saved;
                self.retried += 1;
                let mut finer = 1.0_f64;
                if by_turn {
                    finer = turned / max_rotation;
                }
                if by_overlap {
                    tracing::debug!(
                        step = self.steps,
                        new_overlap_df = new_overlap / (2.0 * self.params.radius),
                        k,
                        "step taken again: new overlap"
                    );
                    overlap_retry_used = true;
                    self.overlap_retries += 1;
                    finer = finer.max((new_overlap / retry_depth).sqrt());
                }
                k = ((f64::from(k) * finer).ceil() as u32).clamp(k + 1, max_splits);
                continue;
            }
            done += self.h;
        }
    }

    /// The largest speed relative to the feed of a segment's point (centre speed plus half a
    /// segment's length times the spin) of segments with velocities (v, ω), mm/ms.
    fn fastest_point(&self, velocities: impl Iterator<Item = (Vector3<f64>, Vector3<f64>)>) -> f64 {
        let (l, feed) = (self.params.inertia.length, self.params.feed_speed);
        velocities.map(|(v, w)| Vector3::new(v.x - feed, v.y, v.z).norm() + 0.5 * l * w.norm()).fold(0.0, f64::max)
    }

    /// One step of length `self.h`; returns the largest rotation of a segment in it, rad, and the
    /// worst new overlap it left before the contact post-stabilisation, mm.
    fn step_once(&mut self) -> (f64, f64) {
        self.steps += 1;
        let mut clock = Instant::now();
        self.classify();
        self.times.classify += lap(&mut clock);
        let mut dynamics = self.dynamics();
        self.times.dynamics += lap(&mut clock);
        let moving = self.moving(&dynamics.iter().map(|d| &d.v_free).collect::<Vec<_>>());
        let candidates = self.detect(&moving, &vec![false; moving.len()]);
        self.times.detect += lap(&mut clock);
        // `solve` times its own detect (of fibres set moving by a solve), assemble and solve parts.
        let nu = self.solve(&mut dynamics, candidates, moving);
        let _ = lap(&mut clock);
        let turned = nu.iter().flat_map(|v| segment_velocities(v).map(|(_, w)| w.norm())).fold(0.0, f64::max) * self.h;
        let split = |f: usize| self.params.split_card_correction && matches!(self.roles[f], Role::Carded(_));
        let bias: Vec<Option<&DVector<f64>>> =
            dynamics.iter().enumerate().map(|(f, d)| d.v_bias.as_ref().filter(|_| split(f))).collect();
        self.integrate(&nu, &bias);
        self.velocity_buffers.0 = nu;
        self.dynamics_buffer = dynamics;
        let kinematic: Vec<bool> = self.roles.iter().map(Role::kinematic).collect();
        let (r, allowed, l) = (self.params.radius, self.params.allowed_overlap, self.params.inertia.length);
        let new_overlap = worst_new_overlap(&self.fibres, &kinematic, &self.pairs, r, allowed, l);
        project_contacts(&mut self.fibres, &kinematic, &self.pairs, r, allowed, l);
        self.times.integrate += lap(&mut clock);
        (turned, new_overlap)
    }

    /// Roles at the start of the sub-step, then hooking by the teeth's paths over it.
    fn classify(&mut self) {
        let (t0, t1, l) = (self.time, self.time + self.h, self.params.inertia.length);
        if self.params.drop_withdrawn_fibres {
            self.withdraw();
        }
        for f in 0..self.fibres.len() {
            if matches!(self.roles[f], Role::Carded(_) | Role::Withdrawn(_)) {
                continue;
            }
            let points = joint_points(&self.fibres[f], l);
            let max_x = points.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
            self.roles[f] = if max_x < 0.0 {
                Role::Held
            } else if let Some((segment, along)) = first_crossing(&points, l) {
                match self.roles[f] {
                    Role::Gripped(g) => Role::Gripped(g),
                    _ => {
                        let s = &self.fibres[f][segment];
                        Role::Gripped(Grip { segment, along, origin: s.centre + along * s.axis, since: t0 })
                    }
                }
            } else {
                Role::Free
            };
            if matches!(self.roles[f], Role::Held) {
                continue;
            }
            let hook = self.fibres[f].iter().enumerate().find_map(|(k, s)| {
                let (a, b) = s.ends(l);
                self.teeth.hook(a, b, t0, t1).map(|c| (k, c))
            });
            let Some((segment, c)) = hook else { continue };
            let along = (c.s - 0.5) * l;
            if let Role::Gripped(g) = self.roles[f] {
                let total = l * self.fibres[f].len() as f64;
                if !card_wins(arc_length(g.segment, g.along, l), arc_length(segment, along, l), total) {
                    continue;
                }
            }
            let s = &self.fibres[f][segment];
            let p = s.centre + along * s.axis;
            let offset = Vector3::new(p.x - c.tooth_at.x, p.y - c.tooth_at.y, p.z);
            self.roles[f] = Role::Carded(Hook { segment, along, column: c.column, tooth: c.tooth, offset });
            self.ever_carded[f] = true;
        }
    }

    /// A carded fibre that the last step found near nothing and whose every point is ahead in x
    /// of every fibre not carded (by more than the step's margin and a diameter) becomes
    /// [`Role::Withdrawn`]; a withdrawn fibre the last step found near a fibre that is not
    /// kinematic is carded again, so two fibres never meet as kinematic and dynamic by accident
    /// of this reduction alone.
    fn withdraw(&mut self) {
        let l = self.params.inertia.length;
        let mut near = vec![false; self.fibres.len()];
        for Looked { key: k, .. } in &self.pairs {
            let (a, b) = (k[0], k[2]);
            near[a] |= !self.roles[b].kinematic() || matches!(self.roles[b], Role::Withdrawn(_));
            near[b] |= !self.roles[a].kinematic() || matches!(self.roles[a], Role::Withdrawn(_));
        }
        let front = self
            .fibres
            .iter()
            .zip(&self.roles)
            .filter(|(_, r)| !matches!(r, Role::Carded(_) | Role::Withdrawn(_)))
            .flat_map(|(c, _)| joint_points(c, l))
            .map(|p| p.x)
            .fold(f64::NEG_INFINITY, f64::max);
        let clearance = self.margin.max(self.params.margin) + 2.0 * self.params.radius;
        for ((role, chain), &near) in self.roles.iter_mut().zip(&self.fibres).zip(&near) {
            *role = match *role {
                Role::Carded(h) if !near => {
                    let back = joint_points(chain, l).iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
                    if back > front + clearance {
                        Role::Withdrawn(h)
                    } else {
                        Role::Carded(h)
                    }
                }
                Role::Withdrawn(h) if near => Role::Carded(h),
                r => r,
            };
        }
    }

    /// Where a hooked point must be at time t.
    fn card_target(&self, h: &Hook, t: f64) -> Vector3<f64> {
        let x = self.teeth.column_x(h.column, t).unwrap_or(self.teeth.x0);
        Vector3::new(x + h.offset.x, self.teeth.tooth_y(h.column, h.tooth) + h.offset.y, h.offset.z)
    }

    /// The anchor of fibre f, if any, with its target at time t.
    fn anchor(&self, f: usize, t: f64) -> Option<Anchor> {
        match self.roles[f] {
            Role::Gripped(g) => Some(Anchor {
                segment: g.segment,
                along: g.along,
                target: g.target(t, self.params.feed_speed),
                velocity: Vector3::new(self.params.feed_speed, 0.0, 0.0),
                max_correction: GRIP_CORRECTION_SPEEDS * self.teeth.speed,
            }),
            Role::Carded(h) => Some(Anchor {
                segment: h.segment,
                along: h.along,
                target: self.card_target(&h, t),
                velocity: Vector3::new(self.teeth.speed, 0.0, 0.0),
                max_correction: self.teeth.speed,
            }),
            Role::Held | Role::Free | Role::Withdrawn(_) => None,
        }
    }

    /// Joints and anchors eliminated per fibre; held fibres get the feed velocity, kinematic. A
    /// free fibre moving rigidly with the feed keeps its velocity (its joint rows hold), and its A
    /// is left empty until a contact needs it ([`Self::ensure_dynamics`]). Written into the last
    /// step's vectors (`dynamics_buffer`), which `step_once` gives back.
    fn dynamics(&mut self) -> Vec<ChainDynamics> {
        let feed = Vector3::new(self.params.feed_speed, 0.0, 0.0);
        let mut out = std::mem::take(&mut self.dynamics_buffer);
        out.truncate(self.fibres.len());
        out.resize_with(self.fibres.len(), || ChainDynamics::given(DVector::zeros(0)));
        for (f, d) in out.iter_mut().enumerate() {
            let quiet = self.fibres[f].iter().all(|s| s.v == feed && s.w == Vector3::zeros());
            match self.roles[f] {
                Role::Held => {
                    for s in &mut self.fibres[f] {
                        (s.v, s.w) = (feed, Vector3::zeros());
                    }
                }
                Role::Withdrawn(_) => {
                    let tooth = Vector3::new(self.teeth.speed, 0.0, 0.0);
                    for s in &mut self.fibres[f] {
                        (s.v, s.w) = (tooth, Vector3::zeros());
                    }
                }
                Role::Free if quiet => {}
                _ => {
                    self.chain_into(f, d);
                    continue;
                }
            }
            *d = ChainDynamics::given(velocity_vector(&self.fibres[f]));
        }
        out
    }

    fn chain_into(&self, f: usize, out: &mut ChainDynamics) {
        let anchor = self.anchor(f, self.time + self.h);
        let p = &self.params;
        chain_dynamics_into(
            out,
            &self.fibres[f],
            &p.inertia,
            anchor.as_ref(),
            self.h,
            p.baumgarte,
            p.anchor_compliance,
        );
    }

    /// Computes the full dynamics of every dynamic fibre of the contacts `set` that lacks it.
    fn ensure_dynamics(&self, dynamics: &mut [ChainDynamics], cands: &[ContactRows], set: &[usize], dynamic: &[bool]) {
        for &c in set {
            for &f in &cands[c].fibre {
                if dynamic[f] && dynamics[f].a.nrows() == 0 {
                    self.chain_into(f, &mut dynamics[f]);
                }
            }
        }
    }

    /// Which fibres move relative to the feed with velocities `nu`.
    fn moving(&self, nu: &[&DVector<f64>]) -> Vec<bool> {
        let feed = Vector3::new(self.params.feed_speed, 0.0, 0.0);
        nu.iter().map(|v| segment_velocities(v).any(|(sv, w)| (sv - feed).norm() > 1e-9 || w.norm() > 1e-9)).collect()
    }

    /// Candidate contacts within the margin, with rows, for the pairs with a fibre in `mask` and
    /// none in `skip` (pairs already found). Records the deepest overlap seen.
    fn detect(&mut self, mask: &[bool], skip: &[bool]) -> Vec<ContactRows> {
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

    /// The contact LCPs in rounds; returns every fibre's new velocity.
    fn solve(
        &mut self,
        dynamics: &mut [ChainDynamics],
        mut cands: Vec<ContactRows>,
        mut moving: Vec<bool>,
    ) -> Vec<DVector<f64>> {
        let mut p = self.params.clone();
        p.h = self.h;
        let dynamic: Vec<bool> = self.roles.iter().map(|r| !r.kinematic()).collect();
        let offset =
            |c: &ContactRows| normal_offset(c.gap, p.h, p.allowed_overlap, p.contact_correction) + p.h * c.curvature;
        let mut offsets: Vec<f64> = cands.iter().map(offset).collect();
        let key = |c: &ContactRows| [c.fibre[0], c.segment[0], c.fibre[1], c.segment[1], c.point];
        let closing = |ct: &ContactRows, off: f64, nu: &[&DVector<f64>]| {
            ct.row_velocity(0, [nu[ct.fibre[0]], nu[ct.fibre[1]]]) + off < -1e-9
        };
        let free: Vec<&DVector<f64>> = dynamics.iter().map(|d| &d.v_free).collect();
        let mut active: Vec<bool> = (0..cands.len())
            .map(|c| self.warm.contains_key(&key(&cands[c])) || closing(&cands[c], offsets[c], &free))
            .collect();
        drop(free);
        let mut z: Vec<Impulse> = cands
            .iter()
            .map(|c| self.warm.get(&key(c)).cloned().unwrap_or_else(|| smallvec![0.0; c.block()]))
            .collect();
        // ν is set in every round (there is at least one) before it is read.
        let (mut nu, mut imp, mut a_imp) = std::mem::take(&mut self.velocity_buffers);
        for round in 0..p.max_rounds.max(1) {
            let set: Vec<usize> = (0..cands.len()).filter(|&c| active[c]).collect();
            if round == 0 {
                self.solver.contacts += set.len() as u64;
            }
            self.ensure_dynamics(dynamics, &cands, &set, &dynamic);
            let terms = FibreTerms { dynamics, dynamic: &dynamic };
            for island in islands(&cands, &set, &dynamic, self.fibres.len(), p.split_islands) {
                let mut clock = Instant::now();
                if p.skip_static_islands && island_is_static(&cands, &island, &terms, &offsets) {
                    self.solver.skipped_islands += 1;
                    island.iter().for_each(|&c| z[c].iter_mut().for_each(|v| *v = 0.0));
                    continue;
                }
                let z0: Vec<f64> = island.iter().flat_map(|&c| z[c].iter().copied()).collect();
                let r = self.solve_island(&cands, &island, &terms, &offsets, &z0, &mut clock);
                self.solver.record(&r);
                let pn_max = r.z.iter().copied().fold(0.0, f64::max).max(f64::MIN_POSITIVE);
                let mut o = 0;
                for &c in &island {
                    let b = cands[c].block();
                    z[c].copy_from_slice(&r.z[o..o + b]);
                    self.invariants.cone_excess =
                        self.invariants.cone_excess.max(cone_excess(&cands[c], &z[c], pn_max));
                    o += b;
                }
            }
            // Velocities with the impulses of every active contact.
            per_fibre(&mut imp, dynamics, false);
            let flat: Vec<f64> = set.iter().flat_map(|&c| z[c].iter().copied()).collect();
            accumulate(&cands, &set, &flat, &mut imp);
            per_fibre(&mut nu, dynamics, true);
            for f in 0..nu.len() {
                let d = &dynamics[f];
                if dynamic[f] && d.a.nrows() > 0 {
                    // ν_free + A·imp, rounded as `&v_free + &a * &imp` is.
                    refill(&mut a_imp, d.a.nrows(), None);
                    d.a.mul_to(&imp[f], &mut a_imp);
                    nu[f] += &a_imp;
                }
            }
            let refs: Vec<&DVector<f64>> = nu.iter().collect();
            // Fibres a solve set moving bring their own candidate pairs (with fibres still at rest).
            let now = self.moving(&refs);
            let mut fresh: Vec<bool> = now.iter().zip(&moving).map(|(&a, &b)| a && !b).collect();
            let mut skip = moving.clone();
            // Velocities the solve gave that outrun the margin (a fibre struck by a carded one)
            // need a wider look: every moving fibre's pairs again, within the wider margin.
            let needed = 2.0 * self.fastest_point(nu.iter().flat_map(segment_velocities)) * p.h;
            if needed > self.margin {
                self.margin = 1.25 * needed;
                fresh.clone_from(&now);
                skip.iter_mut().for_each(|b| *b = false);
            }
            if fresh.iter().any(|&b| b) {
                let mut clock = Instant::now();
                let known: std::collections::HashSet<ContactKey> = cands.iter().map(key).collect();
                let mut extra = self.detect(&fresh, &skip);
                extra.retain(|ct| !known.contains(&key(ct)));
                self.times.detect += lap(&mut clock);
                for ct in extra {
                    offsets.push(offset(&ct));
                    z.push(smallvec![0.0; ct.block()]);
                    active.push(false);
                    cands.push(ct);
                }
                moving = now;
            }
            let new: Vec<usize> =
                (0..cands.len()).filter(|&c| !active[c] && closing(&cands[c], offsets[c], &refs)).collect();
            if new.is_empty() {
                break;
            }
            if round + 1 == p.max_rounds.max(1) {
                self.solver.unresolved_substeps += 1;
                break;
            }
            self.solver.extra_rounds += 1;
            new.into_iter().for_each(|c| active[c] = true);
        }
        self.warm = (0..cands.len())
            .filter(|&c| active[c] && z[c].iter().any(|&v| v > 0.0))
            .map(|c| (key(&cands[c]), z[c].clone()))
            .collect();
        self.pairs = cands.iter().map(|c| Looked { key: key(c), gap: c.gap }).collect();
        // The velocities go to the caller, who gives their vectors back (`step_once`).
        self.velocity_buffers = (Vec::new(), imp, a_imp);
        nu
    }

    /// One island's LCP: block PGS without assembling it when the policy starts with PGS run to
    /// the tolerance (the default), else, or when that PGS fails, the assembled LCP and the
    /// solver's policy from PGS's point. Times go to `assemble` and `solve`.
    fn solve_island(
        &mut self,
        cands: &[ContactRows],
        island: &[usize],
        terms: &FibreTerms<'_>,
        offsets: &[f64],
        z0: &[f64],
        clock: &mut Instant,
    ) -> SolveReport {
        let o = &self.params.solver;
        let mut z0 = z0.to_vec();
        let mut prior = Vec::new();
        if o.method == Method::Auto && o.pgs_warmup > 0 && o.pgs_warmup_contraction >= 1.0 {
            let mf = contact_pgs::solve_in(&mut self.pgs, cands, island, terms, offsets, &z0, o.tol, o.pgs_warmup);
            let seconds = lap(clock);
            self.times.solve += seconds;
            let stage = Stage {
                method: MethodUsed::Pgs,
                iterations: mf.sweeps,
                termination: if mf.error <= o.tol { Termination::Converged } else { Termination::MaxIterations },
                error: mf.error,
                seconds,
            };
            if mf.error <= o.tol {
                return SolveReport {
                    n: mf.z.len(),
                    status: Status::Converged,
                    error: mf.error,
                    tol: o.tol,
                    method: MethodUsed::Pgs,
                    iterations: mf.sweeps,
                    stages: vec![stage],
                    seconds,
                    z: mf.z,
                };
            }
            prior.push(stage);
            z0 = mf.z;
        }
        let lcp = assemble(cands, island, terms, offsets);
        self.times.assemble += lap(clock);
        let mut r = solve_warm(&lcp, &z0, o);
        self.times.solve += lap(clock);
        if !prior.is_empty() {
            prior.append(&mut r.stages);
            r.stages = prior;
        }
        r
    }

    /// New velocities, then positions and the joints' post-stabilisation; checks the anchors
    /// and the joints. A fibre's `bias` (a card's correction velocity, when split) moves it in
    /// the step and is then taken off its velocities.
    fn integrate(&mut self, nu: &[DVector<f64>], bias: &[Option<&DVector<f64>>]) {
        let (h, l) = (self.h, self.params.inertia.length);
        let t1 = self.time + h;
        for (f, nu_f) in nu.iter().enumerate() {
            set_velocities(&mut self.fibres[f], nu_f);
            let anchor = self.anchor(f, t1);
            for s in &mut self.fibres[f] {
                s.integrate(h);
            }
            if let Some(b) = bias[f] {
                for (k, s) in self.fibres[f].iter_mut().enumerate() {
                    s.v -= b.fixed_rows::<3>(6 * k);
                    s.w -= b.fixed_rows::<3>(6 * k + 3);
                    s.w -= s.axis * s.axis.dot(&s.w);
                }
            }
            let drift = project_joints(&mut self.fibres[f], l) / l;
            if drift > 0.01 {
                tracing::debug!(
                    step = self.steps,
                    fibre = f,
                    drift,
                    h,
                    role = self.roles[f].name(),
                    "large joint drift"
                );
            }
            let inv = &mut self.invariants;
            inv.joint_drift = inv.joint_drift.max(drift);
            inv.joint_separation = inv.joint_separation.max(joint_separation(&self.fibres[f], l) / l);
            if let Some(a) = anchor {
                let err = (a.position(&self.fibres[f]) - a.target).norm();
                match self.roles[f] {
                    Role::Gripped(_) => inv.grip_position_error = inv.grip_position_error.max(err),
                    _ => inv.card_position_error = inv.card_position_error.max(err),
                }
            }
            let finite = self.fibres[f].iter().all(|s| {
                s.centre.iter().chain(s.axis.iter()).chain(s.v.iter()).chain(s.w.iter()).all(|x| x.is_finite())
            });
            inv.non_finite |= !finite;
        }
        self.time = t1;
    }
}
