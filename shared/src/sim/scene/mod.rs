//! One sub-step of the scene, as named stages: classify → dynamics → detect → solve (assemble +
//! LCP per island, in rounds) → integrate. The state (`Scene`) is plain data; the stages are
//! functions over it with a timer each.
//!
//! - `classify` — roles at a step's start, withdrawal, and the anchors of grips and cards;
//! - `detect` — candidate contacts within the margin (broad and narrow phase, line contacts);
//! - `solve` — each fibre's eliminated dynamics, then the contact LCPs per island, in rounds.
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

mod classify;
mod detect;
mod solve;

use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::{DVector, Vector3};

use super::assemble::Impulse;
use super::chain::{
    joint_points, joint_separation, project_joints, segment_velocities, set_velocities, ChainDynamics, SegmentInertia,
    SegmentState,
};
use super::contact_pgs;
use super::projection::{project_contacts, worst_new_overlap, ContactKey, Looked};
use super::roles::Role;
use super::stats::{Invariants, SolverStats, StageTimes};
use super::teeth::Teeth;
use crate::budget::Budget;
use crate::contact::NearList;
use crate::lcp::SolveOptions;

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
    /// The feed speed after the ×K scale-up, v_f,eff = K v_f = Δx_K / h (the speed of the lap and
    /// of a gripped point), mm/ms; `model::TakerIn::feed_speed` is the real v_f.
    pub scaled_feed_speed: f64,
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
    /// Contact-set rounds at most per step (`fidelity.contact_rounds`).
    pub max_rounds: usize,
    /// Largest rotation of a segment in one step, rad (`fidelity.max_rotation_rad`): a sub-step is
    /// split into equal steps so that no segment turns more than this. The joint and contact rows
    /// carry the second-order (centripetal) term of a turning point's path, so what they miss is
    /// third order, r θ³/6 at a segment's end.
    pub max_rotation: f64,
    /// Steps at most per sub-step (`fidelity.max_splits`).
    pub max_splits: u32,
    /// Compliance of grips and cards, as a fraction of a segment's inverse mass
    /// (`fidelity.anchor_compliance`).
    pub anchor_compliance: f64,
    /// A card's correction velocity moves its fibre in a step but is not kept after it.
    pub split_card_correction: bool,
    /// What a tooth's path is tested against for hooking (`fidelity.hooking`).
    pub hooking: crate::config::Hooking,
    /// A fibre's elimination is reused while no segment has turned more than this since, rad
    /// (`fidelity.elimination_reuse_rad`; 0: made anew every step).
    pub elimination_reuse: f64,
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
    /// Per fibre, its elimination kept for reuse (`fidelity.elimination_reuse_rad` on).
    kept: Vec<Option<solve::Kept>>,
    /// Eliminations made and reused so far.
    pub eliminations: [u64; 2],
    /// Steps taken (sub-steps and their parts), retried ones included.
    pub steps: u32,
    /// Steps taken again, split finer, because the solve made a segment turn too far or the step
    /// left too deep a new overlap ([`NEW_OVERLAP_RETRY`]).
    pub retried: u32,
    /// Of those, the ones taken again for a new overlap.
    pub overlap_retries: u32,
    /// The case's time budget: once it has run out, a sub-step stops between its steps and solves
    /// stop at once (the case is then failed by its caller) [none].
    pub budget: Budget,
    /// Where the step's LCPs are written, if anywhere (`tuftsweep case --dump-lcp`).
    pub dump: Option<super::dump::LcpDump>,
}

/// A step that leaves a pair overlapping deeper than this (fraction of d_f, beyond the allowed
/// overlap and the depth the pair started at) is taken again, split finer, once a sub-step [R:
/// half the invariant's 0.1 d_f]. The error is second order in the step ([`super::projection`]),
/// so splitting by the square root of the excess brings it under.
pub const NEW_OVERLAP_RETRY: f64 = 0.05;

fn lap(t: &mut Instant) -> f64 {
    let now = Instant::now();
    let s = (now - *t).as_secs_f64();
    *t = now;
    s
}

impl Scene {
    /// A scene with the fibres (joint-point chains) moving with the feed.
    pub fn new(fibres: &[Vec<Vector3<f64>>], teeth: Teeth, params: SceneParams) -> Self {
        let feed = Vector3::new(params.scaled_feed_speed, 0.0, 0.0);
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
            kept: vec![None; n],
            eliminations: [0; 2],
            steps: 0,
            retried: 0,
            overlap_retries: 0,
            budget: Budget::UNLIMITED,
            dump: None,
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

    /// One sub-step, split into equal steps where the scene moves fast (`max_rotation`, margin);
    /// left unfinished once the budget has run out.
    pub fn step(&mut self) {
        let p = &self.params;
        let w_max = self.fibres.iter().flatten().map(|s| s.w.norm()).fold(0.0, f64::max);
        let by_rotation = w_max * p.h / p.max_rotation;
        let max_splits = p.max_splits.max(1);
        let mut k = (by_rotation.ceil() as u32).clamp(1, max_splits);
        if tracing::enabled!(tracing::Level::TRACE) {
            self.trace_split(k);
        }
        let (h_sub, max_rotation) = (p.h, p.max_rotation);
        let mut done = 0.0;
        let retry_depth = NEW_OVERLAP_RETRY * 2.0 * self.params.radius;
        let mut overlap_retry_used = false;
        // A step that the solve itself set spinning faster than twice the limit (a fibre jerked by
        // a tooth), or that left too deep a new overlap, is taken again, split finer, from the
        // saved state.
        while done < h_sub * (1.0 - 1e-9) {
            if self.budget.exceeded() {
                return;
            }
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

    /// What set a sub-step's split into `k` steps: the fastest-turning fibre and its role, and how
    /// many fibres turn fast enough to need half, a quarter or a tenth of the split on their own,
    /// the split the fibres that are not carded would need, and the steps the turning fibres
    /// would take each at its own split or at its island's (`RUST_LOG=shared::sim::scene=trace`;
    /// docs/notes/2026-12-24-what-sets-the-step.md).
    fn trace_split(&self, k: u32) {
        let p = &self.params;
        let spins: Vec<f64> = self.fibres.iter().map(|f| f.iter().map(|s| s.w.norm()).fold(0.0, f64::max)).collect();
        // The split a spin needs by itself (the same rule as `step`'s).
        let split = |w: f64| (w * p.h / p.max_rotation).ceil();
        let fastest = (0..spins.len()).max_by(|&a, &b| spins[a].total_cmp(&spins[b]));
        let needing = |share: f64| spins.iter().filter(|&&w| w * p.h / p.max_rotation > share * f64::from(k)).count();
        let fastest_of = |keep: &dyn Fn(usize) -> bool| {
            split((0..spins.len()).filter(|&f| keep(f)).map(|f| spins[f]).fold(0.0, f64::max))
        };
        let without_carded = fastest_of(&|f| !matches!(self.roles[f], Role::Carded(_)));
        let mut touching = vec![false; spins.len()];
        for l in self.pairs.iter().filter(|l| l.gap <= 0.5 * p.radius) {
            touching[l.key[0]] = true;
            touching[l.key[2]] = true;
        }
        let in_contact = fastest_of(&|f| touching[f]);
        // A bound on what a split per fibre could save: the steps each turning fibre needs by
        // itself, summed, against every turning fibre taking all k.
        let turning_fibres = || (0..spins.len()).filter(|&f| spins[f] > 0.0);
        let (turning, own_steps) =
            (turning_fibres().count(), turning_fibres().map(|f| split(spins[f]).max(1.0)).sum::<f64>());
        // The same with one split per island of fibres linked by pairs within the margin.
        let mut uf = crate::evaluate::UnionFind::new(spins.len());
        for l in &self.pairs {
            let (a, b) = (l.key[0], l.key[2]);
            if !self.roles[a].kinematic() && !self.roles[b].kinematic() {
                uf.union(a, b);
            }
        }
        let mut island_k = vec![0.0_f64; spins.len()];
        for (f, &w) in spins.iter().enumerate() {
            let r = uf.find(f);
            island_k[r] = island_k[r].max(split(w));
        }
        let island_steps: f64 = turning_fibres().map(|f| island_k[uf.find(f)].max(1.0)).sum();
        tracing::trace!(
            step = self.steps,
            k,
            fibre = fastest,
            role = fastest.map(|f| self.roles[f].name()),
            over_half = needing(0.5),
            over_quarter = needing(0.25),
            over_tenth = needing(0.1),
            without_carded,
            in_contact,
            turning,
            own_steps,
            island_steps,
            "split"
        );
    }

    /// The largest speed relative to the feed of a segment's point (centre speed plus half a
    /// segment's length times the spin) of segments with velocities (v, ω), mm/ms.
    fn fastest_point(&self, velocities: impl Iterator<Item = (Vector3<f64>, Vector3<f64>)>) -> f64 {
        let (l, feed) = (self.params.inertia.length, self.params.scaled_feed_speed);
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
