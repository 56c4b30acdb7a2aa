//! The dynamics and solve stages: each fibre's joints and anchor eliminated, then the contact
//! LCPs, island by island, in rounds that add the contacts the new velocities would close.

use std::time::Instant;

use nalgebra::{DVector, Vector3};
use smallvec::smallvec;

use super::{lap, Scene};
use crate::lcp::policy::solve_operator;
use crate::lcp::SolveReport;
use crate::sim::assemble::{accumulate, assemble, normal_offset, ContactRows, FibreTerms, Impulse};
use crate::sim::chain::{chain_dynamics_into, segment_velocities, velocity_vector, ChainDynamics, ChainFactors};
use crate::sim::contact_pgs::ContactOperator;
use crate::sim::islands::{cone_excess, island_is_static, islands};
use crate::sim::projection::{ContactKey, Looked};
use crate::sim::roles::Role;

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

/// A fibre's elimination kept for reuse, with the axes it was made at and its anchor's segment
/// and place along it.
#[derive(Clone, Debug)]
pub(super) struct Kept {
    factors: ChainFactors,
    axes: [Vector3<f64>; 3],
    anchor: Option<(usize, f64)>,
}

impl Scene {
    /// Joints and anchors eliminated per fibre; held fibres get the feed velocity, kinematic. A
    /// free fibre moving rigidly with the feed keeps its velocity (its joint rows hold), and its A
    /// is left empty until a contact needs it ([`Self::ensure_dynamics`]). Written into the last
    /// step's vectors (`dynamics_buffer`), which `step_once` gives back.
    pub(super) fn dynamics(&mut self) -> Vec<ChainDynamics> {
        let feed = Vector3::new(self.params.scaled_feed_speed, 0.0, 0.0);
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

    /// Fibre `f`'s eliminated dynamics for this step into `out`: made anew, or, with
    /// `fidelity.elimination_reuse_rad` on, through the elimination kept from an earlier step
    /// while no segment has turned more than that since and the anchor is the same.
    fn chain_into(&mut self, f: usize, out: &mut ChainDynamics) {
        let anchor = self.anchor(f, self.time + self.h);
        let (h, reuse) = (self.h, self.params.elimination_reuse);
        let p = &self.params;
        let segs = &self.fibres[f];
        let place = anchor.map(|a| (a.segment, a.along));
        let reusing = reuse > 0.0 && segs.len() == 3;
        if let Some(k) = self.kept[f].as_ref().filter(|_| reusing) {
            let cos = reuse.cos();
            if k.anchor == place && segs.iter().zip(&k.axes).all(|(s, a)| s.axis.dot(a) >= cos) {
                k.factors.reuse_into(out, segs, &p.inertia, anchor.as_ref(), h, p.baumgarte);
                self.eliminations[1] += 1;
                return;
            }
        }
        let mut keep = None;
        let keeping = reusing.then_some(&mut keep);
        chain_dynamics_into(out, segs, &p.inertia, anchor.as_ref(), h, p.baumgarte, p.anchor_compliance, keeping);
        if reusing {
            let axes = [segs[0].axis, segs[1].axis, segs[2].axis];
            self.kept[f] = keep.map(|factors| Kept { factors, axes, anchor: place });
        }
        self.eliminations[0] += 1;
    }

    /// Computes the full dynamics of every dynamic fibre of the contacts `set` that lacks it.
    fn ensure_dynamics(
        &mut self,
        dynamics: &mut [ChainDynamics],
        cands: &[ContactRows],
        set: &[usize],
        dynamic: &[bool],
    ) {
        for &c in set {
            for &f in &cands[c].fibre {
                if dynamic[f] && dynamics[f].a.nrows() == 0 {
                    self.chain_into(f, &mut dynamics[f]);
                }
            }
        }
    }

    /// The contact LCPs in rounds; returns every fibre's new velocity.
    pub(super) fn solve(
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
            for (place, island) in
                islands(&cands, &set, &dynamic, self.fibres.len(), p.split_islands).into_iter().enumerate()
            {
                let mut clock = Instant::now();
                if p.skip_static_islands && island_is_static(&cands, &island, &terms, &offsets) {
                    self.solver.skipped_islands += 1;
                    island.iter().for_each(|&c| z[c].iter_mut().for_each(|v| *v = 0.0));
                    continue;
                }
                let z0: Vec<f64> = island.iter().flat_map(|&c| z[c].iter().copied()).collect();
                let (r, assembled) = self.solve_island(&cands, &island, &terms, &offsets, &z0, &mut clock);
                if self.dump.is_some() {
                    self.dump_island(&cands, &island, &terms, &offsets, (&r, assembled), (round, place));
                }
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

    /// One island's LCP, by the solver's policy on the contacts' operator: block PGS without
    /// assembling the LCP when the policy starts with PGS run to the tolerance (the default), the
    /// assembled LCP only when that falls short or another policy needs it. Times go to
    /// `assemble` and `solve`.
    fn solve_island(
        &mut self,
        cands: &[ContactRows],
        island: &[usize],
        terms: &FibreTerms<'_>,
        offsets: &[f64],
        z0: &[f64],
        clock: &mut Instant,
    ) -> (SolveReport, Option<crate::lcp::Lcp>) {
        // A solve may take no longer than the case has left.
        let mut o = self.params.solver;
        if let Some(left) = self.budget.remaining_s() {
            o.time_limit = Some(o.time_limit.map_or(left, |t| t.min(left)));
        }
        let mut assembling = 0.0;
        // The LCP the policy assembled, kept when the step's LCPs are written.
        let mut assembled = None;
        let keep = self.dump.is_some();
        let mut assemble_lcp = || {
            let t = Instant::now();
            let lcp = assemble(cands, island, terms, offsets);
            assembling += t.elapsed().as_secs_f64();
            if keep {
                assembled = Some(lcp.clone());
            }
            lcp
        };
        let (mut op, scratch) = ContactOperator::new(&mut self.pgs, cands, island, terms, offsets);
        let r = solve_operator(&mut op, scratch, &mut assemble_lcp, z0, &o);
        let total = lap(clock);
        self.times.assemble += assembling;
        self.times.solve += total - assembling;
        (r, assembled)
    }

    /// Writes an island's LCP to the dump (`tuftsweep case --dump-lcp`) when it qualifies: the
    /// one the policy assembled, or, when PGS finished on the operator, the same rows assembled
    /// now. Not timed as the solver's.
    fn dump_island(
        &self,
        cands: &[ContactRows],
        island: &[usize],
        terms: &FibreTerms<'_>,
        offsets: &[f64],
        (r, assembled): (&SolveReport, Option<crate::lcp::Lcp>),
        (round, place): (usize, usize),
    ) {
        let Some(dump) = self.dump.as_ref() else { return };
        let fell_back = r.stages.len() > 1 || r.method != crate::lcp::report::MethodUsed::Pgs;
        if !dump.wants(r.n, fell_back) {
            return;
        }
        let lcp = assembled.unwrap_or_else(|| assemble(cands, island, terms, offsets));
        let mut fibres: Vec<usize> = island.iter().flat_map(|&c| cands[c].fibre).collect();
        fibres.sort_unstable();
        fibres.dedup();
        dump.write(&lcp, r, (self.steps, round, place, island.len(), fibres.len()), self.params.mu, self.h);
    }
}
