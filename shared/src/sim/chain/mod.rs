//! One fibre as a chain of rigid segments joined by spherical joints (docs/model.md §5–§7).
//!
//! A segment has 6 velocities `(v, ω)` about its centre. Its spin about its own axis is dropped
//! as a degree of freedom [R, docs/model.md §10 allows it]: the rotational inverse inertia is
//! `(I − a aᵀ) / I⊥`, so the axial inertia (I∥/I⊥ ≈ 2e-4, the term that made MuJoCo blow up)
//! never enters. The bilateral rows `G ν⁺ = b` — joints, and the grip or card anchor when the
//! fibre has one — are eliminated here, per fibre (a Schur complement, S = G M⁻¹ Gᵀ ≤ 9 × 9):
//!
//! ```text
//! ν⁺ = ν_free + A p,   ν_free = ν + M⁻¹Gᵀ S⁻¹ (b − G ν),   A = M⁻¹ − M⁻¹Gᵀ S⁻¹ G M⁻¹
//! ```
//!
//! where `p` is the generalised contact impulse on the fibre. Drift is corrected by Baumgarte:
//! `b = target − (γ_B / h) C(q)`.

use nalgebra::allocator::Allocator;
use nalgebra::{
    Const, DMatrix, DVector, DefaultAllocator, Dim, Dyn, Matrix3, OMatrix, OVector, SMatrix, SVector, Vector3,
};
use smallvec::SmallVec;

mod reuse;

use reuse::AnchorFactors;
pub use reuse::ChainFactors;

/// The state of one rigid segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentState {
    /// Centre, mm.
    pub centre: Vector3<f64>,
    /// Unit axis (from the segment's first joint point to its second).
    pub axis: Vector3<f64>,
    /// Velocity of the centre, mm/ms.
    pub v: Vector3<f64>,
    /// Angular velocity, rad/ms (kept perpendicular to `axis`).
    pub w: Vector3<f64>,
}

impl SegmentState {
    /// The segment's end points for length `l`.
    pub fn ends(&self, l: f64) -> (Vector3<f64>, Vector3<f64>) {
        (self.centre - 0.5 * l * self.axis, self.centre + 0.5 * l * self.axis)
    }

    /// The velocity of the material point at lever `r` from the centre.
    pub fn point_velocity(&self, r: &Vector3<f64>) -> Vector3<f64> {
        self.v + self.w.cross(r)
    }

    /// Advances the segment by `h` with its velocities: r ← r + h v, the axis rotated by h ω
    /// (Rodrigues) and renormalised; ω loses any component along the new axis.
    pub fn integrate(&mut self, h: f64) {
        self.centre += h * self.v;
        let angle = self.w.norm() * h;
        if angle > 0.0 {
            let k = self.w / self.w.norm();
            let a = self.axis;
            self.axis = a * angle.cos() + k.cross(&a) * angle.sin() + k * k.dot(&a) * (1.0 - angle.cos());
        }
        self.axis = self.axis.normalize();
        self.w -= self.axis * self.axis.dot(&self.w);
    }
}

/// Segments of a fibre from its chain of joint points, all moving with velocity `v`.
pub fn segments_from_points(points: &[Vector3<f64>], v: Vector3<f64>) -> Vec<SegmentState> {
    points
        .windows(2)
        .map(|w| SegmentState { centre: 0.5 * (w[0] + w[1]), axis: (w[1] - w[0]).normalize(), v, w: Vector3::zeros() })
        .collect()
}

/// The joint points of a chain for display and evaluation: the first end, the mid-points of
/// each joint's two (nearly coincident) end points, the last end (inline for three segments:
/// the scene asks for them per fibre per sub-step).
pub fn joint_points(segs: &[SegmentState], l: f64) -> SmallVec<[Vector3<f64>; 4]> {
    let mut out = SmallVec::with_capacity(segs.len() + 1);
    for (k, s) in segs.iter().enumerate() {
        let (a, b) = s.ends(l);
        if k == 0 {
            out.push(a);
        } else if let Some(last) = out.last_mut() {
            *last = 0.5 * (*last + a);
        }
        out.push(b);
    }
    out
}

/// The largest joint separation |end_k − start_{k+1}| of a chain, mm.
pub fn joint_separation(segs: &[SegmentState], l: f64) -> f64 {
    segs.windows(2).map(|w| (w[0].ends(l).1 - w[1].ends(l).0).norm()).fold(0.0, f64::max)
}

/// Mass properties of a segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentInertia {
    /// Mass m, µg.
    pub mass: f64,
    /// Transverse moment of inertia I⊥, µg·mm².
    pub inertia_perp: f64,
    /// Length l, mm.
    pub length: f64,
}

/// A prescribed motion of one material point of the fibre (a grip or a card): the point must
/// reach `target` at the end of the sub-step, so its velocity is (target − p) / h — the
/// prescribed velocity with the whole position error corrected in one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor {
    /// Segment index.
    pub segment: usize,
    /// Position along the segment's axis from its centre, mm (−l/2..l/2).
    pub along: f64,
    /// Where the point must be at the end of the sub-step, mm.
    pub target: Vector3<f64>,
    /// The target's velocity, mm/ms.
    pub velocity: Vector3<f64>,
    /// The fastest the point is driven to close an error (its distance from where the target
    /// was at the step's start), mm/ms [R: the tooth speed for a card, four for a grip]. Without
    /// a limit, an error left by a violent step is closed in the next one at error / h, which in
    /// a finely split step is hundreds of mm/ms and spins the fibre (measured: 0.33 rad in one
    /// step, 0.26 d_f overlaps).
    pub max_correction: f64,
}

impl Anchor {
    /// The anchored point's position in the chain now.
    pub fn position(&self, segs: &[SegmentState]) -> Vector3<f64> {
        let s = &segs[self.segment];
        s.centre + self.along * s.axis
    }
}

/// Post-stabilisation of the joints [C: Cline & Pai 2003, position projection]: the centres are
/// moved, axes kept, so that consecutive segments share their joint points exactly, with the
/// mean of the centres unchanged (equal segment masses: the centre of mass does not move).
/// Returns the largest joint separation before the projection, mm.
pub fn project_joints(segs: &mut [SegmentState], l: f64) -> f64 {
    let drift = joint_separation(segs, l);
    if segs.len() < 2 {
        return drift;
    }
    // Chain from an origin P₀: c_k = P₀ + l Σ_{i<k} a_i + (l/2) a_k; P₀ keeps the mean centre.
    let mut offsets: SmallVec<[Vector3<f64>; 3]> = SmallVec::with_capacity(segs.len());
    let mut acc = Vector3::zeros();
    for s in segs.iter() {
        offsets.push(acc + 0.5 * l * s.axis);
        acc += l * s.axis;
    }
    let n = segs.len() as f64;
    let p0 = segs.iter().zip(&offsets).map(|(s, o)| s.centre - o).sum::<Vector3<f64>>() / n;
    for (s, o) in segs.iter_mut().zip(&offsets) {
        s.centre = p0 + o;
    }
    drift
}

/// The eliminated dynamics of one fibre for one sub-step.
#[derive(Clone, Debug)]
pub struct ChainDynamics {
    /// Constrained inverse mass A (6 N_s square).
    pub a: DMatrix<f64>,
    /// Velocity with the bilateral constraints enforced and no contact impulse.
    pub v_free: DVector<f64>,
    /// The part of `v_free` that closes the anchor's position error (the correction beyond the
    /// target's velocity), when the fibre has an anchor: a step integrates with it, and a carded
    /// fibre's is then taken off its velocity (`fidelity.split_card_correction`).
    pub v_bias: Option<DVector<f64>>,
}

fn skew(r: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -r.z, r.y, r.z, 0.0, -r.x, -r.y, r.x, 0.0)
}

/// Stacks the velocities of a chain into one vector `[v_0, ω_0, v_1, ω_1, …]`.
pub fn velocity_vector(segs: &[SegmentState]) -> DVector<f64> {
    velocity_vector_in(segs, Dyn(6 * segs.len()))
}

/// [`velocity_vector`] in a vector of dimension `n` (= 6 N_s).
fn velocity_vector_in<D: Dim>(segs: &[SegmentState], n: D) -> OVector<f64, D>
where
    DefaultAllocator: Allocator<D>,
{
    let mut out = OVector::<f64, D>::zeros_generic(n, Const::<1>);
    for (k, s) in segs.iter().enumerate() {
        out.fixed_rows_mut::<3>(6 * k).copy_from(&s.v);
        out.fixed_rows_mut::<3>(6 * k + 3).copy_from(&s.w);
    }
    out
}

/// A stacked velocity vector's segments as (v, ω) pairs: [`velocity_vector`] read back.
pub fn segment_velocities(nu: &DVector<f64>) -> impl Iterator<Item = (Vector3<f64>, Vector3<f64>)> + '_ {
    nu.as_slice().chunks(6).map(|c| (Vector3::new(c[0], c[1], c[2]), Vector3::new(c[3], c[4], c[5])))
}

/// Writes a stacked velocity vector back into the chain.
pub fn set_velocities(segs: &mut [SegmentState], nu: &DVector<f64>) {
    for (k, s) in segs.iter_mut().enumerate() {
        s.v = nu.fixed_rows::<3>(6 * k).into_owned();
        s.w = nu.fixed_rows::<3>(6 * k + 3).into_owned();
    }
}

/// The unconstrained inverse mass, spin about each axis dropped.
fn inverse_mass(segs: &[SegmentState], m: &SegmentInertia) -> DMatrix<f64> {
    let n = Dyn(6 * segs.len());
    inverse_mass_in(segs, m, n)
}

/// `(I − a aᵀ) / I⊥`: a segment's rotational inverse inertia, spin about its axis `a` dropped.
fn rotational_inverse_inertia(axis: &Vector3<f64>, inertia_perp: f64) -> Matrix3<f64> {
    (Matrix3::identity() - axis * axis.transpose()) / inertia_perp
}

/// [`inverse_mass`] in a matrix of dimension `n` (= 6 N_s): dynamic, or fixed for three segments.
fn inverse_mass_in<D: Dim>(segs: &[SegmentState], m: &SegmentInertia, n: D) -> OMatrix<f64, D, D>
where
    DefaultAllocator: Allocator<D, D>,
{
    let mut minv = OMatrix::<f64, D, D>::zeros_generic(n, n);
    for (k, s) in segs.iter().enumerate() {
        for i in 0..3 {
            minv[(6 * k + i, 6 * k + i)] = 1.0 / m.mass;
        }
        let rot = rotational_inverse_inertia(&s.axis, m.inertia_perp);
        minv.fixed_view_mut::<3, 3>(6 * k + 3, 6 * k + 3).copy_from(&rot);
    }
    minv
}

/// Eliminates the joints (and the anchor) of a chain for a sub-step of length `h`; the joints'
/// drift is corrected with Baumgarte factor `baumgarte`.
///
/// The anchor is slightly compliant [R]: its rows get the constraint-force mixing
/// `anchor_compliance / m` (ODE's CFM), i.e. the anchored point yields like a body of mass
/// m / anchor_compliance. A rigid anchor makes the contact LCP infeasible whenever a contact sits
/// at an anchored point and is driven closed by another anchored or held fibre (two carded
/// fibres hooked side by side: measured, impulses of 3e3 µN·ms and a blow-up); with the
/// compliance such a contact makes the anchor give way instead.
pub fn chain_dynamics(
    segs: &[SegmentState],
    m: &SegmentInertia,
    anchor: Option<&Anchor>,
    h: f64,
    baumgarte: f64,
    anchor_compliance: f64,
) -> ChainDynamics {
    let joints = segs.len().saturating_sub(1);
    let compliance = anchor_compliance / m.mass;
    if segs.len() == 3 {
        let mut out = ChainDynamics::given(DVector::zeros(0));
        eliminate_three(&mut out, segs, m, anchor, h, baumgarte, compliance, None);
        return out;
    }
    let minv = inverse_mass(segs, m);
    let nu = velocity_vector(segs);
    if joints == 0 && anchor.is_none() {
        return ChainDynamics { a: minv, v_free: nu, v_bias: None };
    }
    let n = 6 * segs.len();
    let rows_n = 3 * joints + if anchor.is_some() { 3 } else { 0 };
    let (g, b, correction) = rows(segs, m, anchor, h, baumgarte, Dyn(rows_n), Dyn(n));
    eliminate(minv, nu, &g, &b, 3 * joints, correction, compliance)
}

/// [`chain_dynamics`] into `out`, whose buffers a three-segment chain reuses (the scene keeps
/// one per fibre across sub-steps, so the elimination allocates nothing). With `keep`, a
/// three-segment chain's elimination is kept there for the steps that reuse it
/// ([`ChainFactors::reuse_into`]); other chains keep nothing.
#[allow(clippy::too_many_arguments)]
pub fn chain_dynamics_into(
    out: &mut ChainDynamics,
    segs: &[SegmentState],
    m: &SegmentInertia,
    anchor: Option<&Anchor>,
    h: f64,
    baumgarte: f64,
    anchor_compliance: f64,
    mut keep: Option<&mut Option<ChainFactors>>,
) {
    if let Some(k) = keep.as_deref_mut() {
        *k = None;
    }
    if segs.len() == 3 {
        eliminate_three(out, segs, m, anchor, h, baumgarte, anchor_compliance / m.mass, keep);
    } else {
        *out = chain_dynamics(segs, m, anchor, h, baumgarte, anchor_compliance);
    }
}

type M18 = SMatrix<f64, 18, 18>;

impl ChainDynamics {
    /// No eliminated dynamics (a 0 × 0 A): a fibre whose velocity `v_free` is given.
    pub fn given(v_free: DVector<f64>) -> Self {
        ChainDynamics { a: DMatrix::zeros(0, 0), v_free, v_bias: None }
    }

    /// Overwrites `self` with a three-segment chain's results, in its own buffers when they
    /// have the shape already.
    fn store(&mut self, a: &M18, v: &SVector<f64, 18>, bias: Option<&SVector<f64, 18>>) {
        if self.a.shape() != (18, 18) {
            self.a = DMatrix::zeros(18, 18);
        }
        self.a.copy_from_slice(a.as_slice());
        if self.v_free.len() != 18 {
            self.v_free = DVector::zeros(18);
        }
        self.v_free.copy_from_slice(v.as_slice());
        if let (Some(b), Some(x)) = (bias, self.v_bias.as_mut()) {
            if x.len() == 18 {
                x.copy_from_slice(b.as_slice());
                return;
            }
        }
        self.v_bias = bias.map(|b| DVector::from_column_slice(b.as_slice()));
    }
}

/// The bilateral rows `G ν = b` of a chain: 3 per joint, then 3 for the anchor if any, and the
/// anchor's correction velocity (the part of its `b` beyond the target's velocity).
///
/// `rows` × `n` is the shape of `G`: the rows above and 6 N_s, or more rows (left zero).
#[allow(clippy::type_complexity)]
fn rows<R: Dim, C: Dim>(
    segs: &[SegmentState],
    m: &SegmentInertia,
    anchor: Option<&Anchor>,
    h: f64,
    baumgarte: f64,
    rows: R,
    n: C,
) -> (OMatrix<f64, R, C>, OVector<f64, R>, Option<Vector3<f64>>)
where
    DefaultAllocator: Allocator<R, C> + Allocator<R>,
{
    let joints = segs.len().saturating_sub(1);
    let mut g = OMatrix::<f64, R, C>::zeros_generic(rows, n);
    let mut b = OVector::<f64, R>::zeros_generic(rows, Const::<1>);
    let gain = baumgarte / h;
    for k in 0..joints {
        let (r1, r2) = (0.5 * m.length * segs[k].axis, -0.5 * m.length * segs[k + 1].axis);
        let o = 3 * k;
        g.fixed_view_mut::<3, 3>(o, 6 * k).copy_from(&Matrix3::identity());
        g.fixed_view_mut::<3, 3>(o, 6 * k + 3).copy_from(&(-skew(&r1)));
        g.fixed_view_mut::<3, 3>(o, 6 * (k + 1)).copy_from(&(-Matrix3::identity()));
        g.fixed_view_mut::<3, 3>(o, 6 * (k + 1) + 3).copy_from(&skew(&r2));
        let c = (segs[k].centre + r1) - (segs[k + 1].centre + r2);
        // A point at lever r on a segment turning at ω moves h(v + ω×r) + ½h² ω×(ω×r) in a step:
        // the second-order term, with the step's starting ω, is fed forward so that rotating
        // joints do not drift apart by r θ²/2 a step.
        let (w1, w2) = (segs[k].w, segs[k + 1].w);
        let curve = 0.5 * h * (w1.cross(&w1.cross(&r1)) - w2.cross(&w2.cross(&r2)));
        b.fixed_rows_mut::<3>(o).copy_from(&(-gain * c - curve));
    }
    if let Some(an) = anchor {
        let o = 3 * joints;
        let s = an.segment;
        let r = an.along * segs[s].axis;
        g.fixed_view_mut::<3, 3>(o, 6 * s).copy_from(&Matrix3::identity());
        g.fixed_view_mut::<3, 3>(o, 6 * s + 3).copy_from(&(-skew(&r)));
        let correction = (an.target - an.position(segs)) / h - an.velocity;
        let speed = correction.norm();
        let correction = if speed > an.max_correction { correction * (an.max_correction / speed) } else { correction };
        b.fixed_rows_mut::<3>(o).copy_from(&(an.velocity + correction));
        return (g, b, Some(correction));
    }
    (g, b, None)
}

/// The two eliminations of [`chain_dynamics`] for `jr` joint rows (then 3 anchor rows if the
/// anchor's `correction` is given) of `g ν = b`, on the unconstrained `minv` and velocity `nu`.
fn eliminate(
    minv: DMatrix<f64>,
    nu: DVector<f64>,
    g: &DMatrix<f64>,
    b: &DVector<f64>,
    jr: usize,
    correction: Option<Vector3<f64>>,
    compliance: f64,
) -> ChainDynamics {
    // Stage 1, the joints, exactly: A_j = M⁻¹ − M⁻¹G_jᵀ S_j⁻¹ G_j M⁻¹ (G_j A_j = 0).
    let (gj, bj) = (g.rows(0, jr).into_owned(), b.rows(0, jr).into_owned());
    let gm = &gj * &minv;
    // S_j is SPD: every row block moves a segment's translation, whose inverse mass is 1/m.
    let Some(chol) = (&gm * gj.transpose()).cholesky() else {
        return ChainDynamics { a: minv, v_free: nu, v_bias: None };
    };
    let mut v_free = &nu + gm.transpose() * chol.solve(&(bj - &gj * &nu));
    let mut a = &minv - gm.transpose() * chol.solve(&gm);
    // Stage 2, the anchor, on the jointed chain and with its compliance: the joints stay exact
    // whatever the anchor does (A = A_j − A_j G_aᵀ S_a⁻¹ G_a A_j keeps G_j A = 0).
    let mut v_bias = None;
    if let Some(correction) = correction {
        let (ga, ba) = (g.rows(jr, 3).into_owned(), b.rows(jr, 3).into_owned());
        let ag = &a * ga.transpose();
        let mut sa = &ga * &ag;
        for i in 0..3 {
            sa[(i, i)] += compliance;
        }
        if let Some(ca) = sa.cholesky() {
            v_free += &ag * ca.solve(&(ba - &ga * &v_free));
            v_bias = Some(&ag * ca.solve(&DVector::from_column_slice(correction.as_slice())));
            a -= &ag * ca.solve(&ag.transpose());
        }
    }
    ChainDynamics { a, v_free, v_bias }
}

/// `a b` for fixed sizes without the 3 × 3 blocks of `b` that are exactly zero (`K` and `C`
/// multiples of 3). nalgebra's product of fixed-size matrices sums each entry's terms in
/// ascending order of k (`gemm` as column axpys), and so does this; a term left out is a signed
/// zero, which leaves a sum unchanged. So the result is nalgebra's bit for bit, but for the sign
/// of an entry whose terms are all zero. The elimination's matrices are mostly zero blocks (a
/// joint row touches 2 of 3 segments, M⁻¹ is block diagonal), so this does a fraction of the
/// work; one test a block, not a term, keeps its branches few and predictable.
fn times_sparse<const R: usize, const K: usize, const C: usize>(
    a: &SMatrix<f64, R, K>,
    b: &SMatrix<f64, K, C>,
) -> SMatrix<f64, R, C> {
    let mut out = SMatrix::<f64, R, C>::zeros();
    for jb in (0..C).step_by(3) {
        for kb in (0..K).step_by(3) {
            if b.fixed_view::<3, 3>(kb, jb).iter().all(|&x| x == 0.0) {
                continue;
            }
            for j in jb..jb + 3 {
                for k in kb..kb + 3 {
                    let x = b[(k, j)];
                    // Column-major storage: column j of `out`, column k of `a`.
                    let (o, y) = (&mut out.as_mut_slice()[j * R..(j + 1) * R], &a.as_slice()[k * R..(k + 1) * R]);
                    for i in 0..R {
                        o[i] += y[i] * x;
                    }
                }
            }
        }
    }
    out
}

/// [`chain_dynamics`]'s two eliminations for the default fibre of three segments, in fixed-size
/// matrices (18 velocities, 6 joint rows, 3 anchor rows): the same formulas without a heap
/// allocation or a general matrix product per step, stored into `out`.
#[allow(clippy::too_many_arguments)]
fn eliminate_three(
    out: &mut ChainDynamics,
    segs: &[SegmentState],
    m: &SegmentInertia,
    anchor: Option<&Anchor>,
    h: f64,
    baumgarte: f64,
    compliance: f64,
    keep: Option<&mut Option<ChainFactors>>,
) {
    let minv: M18 = inverse_mass_in(segs, m, Const::<18>);
    let nu: SVector<f64, 18> = velocity_vector_in(segs, Const::<18>);
    let (g, b, correction) = rows(segs, m, anchor, h, baumgarte, Const::<9>, Const::<18>);
    let gj = g.fixed_rows::<6>(0).into_owned();
    let gm = times_sparse(&gj, &minv);
    let Some(chol) = (times_sparse(&gm, &gj.transpose())).cholesky() else { return out.store(&minv, &nu, None) };
    // M⁻¹Gᵀ S⁻¹ G M⁻¹ = gmᵀ Y, entry by entry the transpose of Yᵀ gm (the same products summed in
    // the same order), which skips gm's zeros.
    let mut a = minv - times_sparse(&chol.solve(&gm).transpose(), &gm).transpose();
    let mut anchor_factors = None;
    if correction.is_some() {
        let ga = g.fixed_rows::<3>(6).into_owned();
        let ag = times_sparse(&a, &ga.transpose());
        let sa = ga * ag + Matrix3::identity() * compliance;
        if let Some(ca) = sa.cholesky() {
            a -= ag * ca.solve(&ag.transpose());
            anchor_factors = Some(AnchorFactors { ga, ag, sa: ca });
        }
    }
    let factors = ChainFactors { gj, gm, sj: chol, anchor: anchor_factors, a };
    factors.free_velocity_into(out, &nu, &b, correction);
    if let Some(keep) = keep {
        *keep = Some(factors);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain() -> Vec<SegmentState> {
        let pts = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(1.0 + 0.6, 0.8, 0.0),
            Vector3::new(1.6, 0.8, 1.0),
        ];
        segments_from_points(&pts, Vector3::new(1.0, 0.0, 0.0))
    }

    const M: SegmentInertia = SegmentInertia { mass: 0.156, inertia_perp: 0.156 / 12.0, length: 1.0 };

    /// The fixed-size elimination of a three-segment fibre is the general one, to rounding.
    #[test]
    fn three_segment_elimination_matches_the_general_one() {
        let segs = chain();
        let m = M;
        let anchor = Anchor {
            segment: 1,
            along: 0.2,
            target: segs[1].centre + Vector3::new(0.01, 0.0, 0.0),
            velocity: Vector3::new(2.0, 0.0, 0.0),
            max_correction: 5.0,
        };
        for a in [None, Some(&anchor)] {
            let d = chain_dynamics(&segs, &m, a, 0.01, 0.2, 0.01);
            let minv = inverse_mass(&segs, &m);
            let nu = velocity_vector(&segs);
            let n_rows = 6 + if a.is_some() { 3 } else { 0 };
            let (g, b, correction) = rows(&segs, &m, a, 0.01, 0.2, Dyn(n_rows), Dyn(18));
            let e = eliminate(minv, nu, &g, &b, 6, correction, 0.01 / m.mass);
            assert!((&d.a - &e.a).amax() <= 1e-12 * e.a.amax(), "{}", (&d.a - &e.a).amax());
            assert!((&d.v_free - &e.v_free).amax() <= 1e-12 * e.v_free.amax().max(1.0));
            assert_eq!(d.v_bias.is_some(), a.is_some());
            if let (Some(db), Some(eb)) = (&d.v_bias, &e.v_bias) {
                assert!((db - eb).amax() <= 1e-12 * eb.amax().max(1.0));
            }
        }
    }

    /// nalgebra's dense products of the elimination, as `eliminate_three` had them before it
    /// skipped the zeros: the oracle of the test below.
    fn eliminate_three_dense(segs: &[SegmentState], m: &SegmentInertia, anchor: Option<&Anchor>) -> ChainDynamics {
        let (h, baumgarte, compliance) = (0.003, 0.2, 0.01 / m.mass);
        let minv: M18 = inverse_mass_in(segs, m, Const::<18>);
        let nu: SVector<f64, 18> = velocity_vector_in(segs, Const::<18>);
        let (g, b, correction) = rows(segs, m, anchor, h, baumgarte, Const::<9>, Const::<18>);
        let (gj, bj) = (g.fixed_rows::<6>(0).into_owned(), b.fixed_rows::<6>(0).into_owned());
        let gm = gj * minv;
        let chol = (gm * gj.transpose()).cholesky().expect("S is SPD");
        let mut v_free = nu + gm.transpose() * chol.solve(&(bj - gj * nu));
        let mut a = minv - gm.transpose() * chol.solve(&gm);
        let mut v_bias = None;
        if let Some(correction) = correction {
            let (ga, ba) = (g.fixed_rows::<3>(6).into_owned(), b.fixed_rows::<3>(6).into_owned());
            let ag = a * ga.transpose();
            let ca = (ga * ag + Matrix3::identity() * compliance).cholesky().expect("S_a is SPD");
            v_free += ag * ca.solve(&(ba - ga * v_free));
            v_bias = Some(ag * ca.solve(&correction));
            a -= ag * ca.solve(&ag.transpose());
        }
        let mut out = ChainDynamics::given(DVector::zeros(0));
        out.store(&a, &v_free, v_bias.as_ref());
        out
    }

    /// Skipping the zeros changes no bit: on random chains, moving and turning, with and without
    /// an anchor on each segment, A, ν_free and the bias equal the dense products' exactly.
    #[test]
    fn skipping_zeros_gives_the_dense_products_bit_for_bit() {
        let mut r = crate::rng::Rng::new(32);
        let v3 = |r: &mut crate::rng::Rng, s: f64| Vector3::from(r.unit_vector()) * r.range(0.0, s);
        for trial in 0..300 {
            let mut pts = vec![v3(&mut r, 2.0)];
            for _ in 0..3 {
                let next = pts[pts.len() - 1] + Vector3::from(r.unit_vector());
                pts.push(next);
            }
            let mut segs = segments_from_points(&pts, v3(&mut r, 5.0));
            for s in &mut segs {
                s.v += v3(&mut r, 1.0);
                s.w = v3(&mut r, 3.0);
                s.w -= s.axis * s.axis.dot(&s.w);
                // Joints a little apart, as a step leaves them before the projection.
                s.centre += v3(&mut r, 1e-3);
            }
            let seg = trial % 3;
            let an = Anchor {
                segment: seg,
                along: r.range(-0.5, 0.5),
                target: segs[seg].centre + v3(&mut r, 0.05),
                velocity: v3(&mut r, 5.0),
                max_correction: 4.0,
            };
            for a in [None, Some(&an)] {
                let want = eliminate_three_dense(&segs, &M, a);
                let got = chain_dynamics(&segs, &M, a, 0.003, 0.2, 0.01);
                assert_eq!(got.a, want.a, "trial {trial}: A");
                assert_eq!(got.v_free, want.v_free, "trial {trial}: v_free");
                assert_eq!(got.v_bias, want.v_bias, "trial {trial}: bias");
            }
        }
    }

    /// A kept elimination depends on the axes alone: reused with other velocities, another step
    /// length and a moved anchor target, it gives what a new elimination gives, bit for bit.
    #[test]
    fn a_kept_elimination_reused_on_the_same_axes_is_a_new_one() {
        let mut segs = chain();
        let an = |target: Vector3<f64>| Anchor {
            segment: 1,
            along: 0.2,
            target,
            velocity: Vector3::new(2.0, 0.0, 0.0),
            max_correction: 5.0,
        };
        for with_anchor in [false, true] {
            let a0 = an(segs[1].centre);
            let mut keep = None;
            let mut first = ChainDynamics::given(DVector::zeros(0));
            chain_dynamics_into(&mut first, &segs, &M, with_anchor.then_some(&a0), 0.01, 0.2, 0.01, Some(&mut keep));
            let keep = keep.expect("a three-segment chain keeps its elimination");
            assert_eq!(keep.anchored(), with_anchor);
            segs[0].v = Vector3::new(0.4, -1.0, 0.2);
            segs[2].w = Vector3::new(0.0, 0.0, 3.0) - segs[2].axis * segs[2].axis.z * 3.0;
            segs[1].centre += Vector3::new(1e-3, 0.0, -2e-3);
            let a1 = an(segs[1].centre + Vector3::new(0.0, 0.01, 0.0));
            let anchor = with_anchor.then_some(&a1);
            let fresh = chain_dynamics(&segs, &M, anchor, 0.004, 0.2, 0.01);
            let mut reused = ChainDynamics::given(DVector::zeros(0));
            keep.reuse_into(&mut reused, &segs, &M, anchor, 0.004, 0.2);
            assert_eq!(reused.a, fresh.a);
            assert_eq!(reused.v_free, fresh.v_free);
            assert_eq!(reused.v_bias, fresh.v_bias);
        }
    }

    /// The free velocity satisfies the joint rows, and A maps any impulse to a velocity change
    /// that keeps them: G A = 0.
    #[test]
    fn joints_hold_under_any_impulse() {
        let mut segs = chain();
        segs[1].v = Vector3::new(0.3, -2.0, 0.5);
        let d = chain_dynamics(&segs, &M, None, 0.02, 0.0, 0.0);
        let p = DVector::from_fn(18, |i, _| ((i * 7919) % 13) as f64 - 6.0);
        let nu = &d.v_free + &d.a * p;
        set_velocities(&mut segs, &nu);
        for k in 0..2 {
            let r1 = 0.5 * segs[k].axis;
            let r2 = -0.5 * segs[k + 1].axis;
            let rel = segs[k].point_velocity(&r1) - segs[k + 1].point_velocity(&r2);
            assert!(rel.norm() < 1e-9, "joint {k}: {rel}");
        }
        // A is symmetric positive semi-definite.
        assert!((&d.a - d.a.transpose()).amax() < 1e-9 * d.a.amax());
        let e = d.a.clone().symmetric_eigenvalues();
        assert!(e.min() > -1e-9 * e.max(), "{e}");
    }

    /// An anchored point far from its target closes the error no faster than `max_correction`
    /// on top of the target's own velocity.
    #[test]
    fn an_anchor_closes_a_large_error_at_a_bounded_speed() {
        let segs = chain();
        let velocity = Vector3::new(4.9, 0.0, 0.0);
        let h = 1e-4;
        // 50 µm off, to be closed in one step of 0.1 µs: 500 mm/ms without the limit.
        let target = segs[2].centre + 0.25 * segs[2].axis + h * velocity + Vector3::new(0.0, 0.05, 0.0);
        let an = Anchor { segment: 2, along: 0.25, target, velocity, max_correction: 15.0 };
        let d = chain_dynamics(&segs, &M, Some(&an), h, 0.2, 0.0);
        let mut s2 = segs.clone();
        set_velocities(&mut s2, &d.v_free);
        let v = s2[2].point_velocity(&(0.25 * segs[2].axis));
        assert!(((v - velocity).norm() - 15.0).abs() < 1e-6, "{v}");
        assert!((v - velocity).normalize().y > 1.0 - 1e-9, "towards the target: {v}");
    }

    /// The correction's share of the free velocity is all of the anchored point's error term: the
    /// free velocity less it moves the point at the target's velocity, and it keeps the joints.
    #[test]
    fn the_bias_is_the_correction_alone() {
        let segs = chain();
        let (velocity, h) = (Vector3::new(4.9, 0.0, 0.0), 1e-3);
        let error = Vector3::new(0.0, 0.003, -0.002);
        let target = segs[2].centre + 0.25 * segs[2].axis + h * velocity + error;
        let an = Anchor { segment: 2, along: 0.25, target, velocity, max_correction: f64::INFINITY };
        let d = chain_dynamics(&segs, &M, Some(&an), h, 0.2, 0.0);
        let bias = d.v_bias.as_ref().expect("an anchored fibre has a bias");
        let point = |nu: &DVector<f64>| {
            let mut s2 = segs.clone();
            set_velocities(&mut s2, nu);
            (s2[2].point_velocity(&(0.25 * segs[2].axis)), s2)
        };
        let (with, _) = point(&d.v_free);
        assert!((with - (velocity + error / h)).norm() < 1e-9, "{with}");
        let (without, s2) = point(&(&d.v_free - bias));
        assert!((without - velocity).norm() < 1e-9, "{without}");
        for k in 0..2 {
            let (r1, r2) = (0.5 * segs[k].axis, -0.5 * segs[k + 1].axis);
            let rel = s2[k].point_velocity(&r1) - s2[k + 1].point_velocity(&r2);
            let drift = (segs[k].centre + r1) - (segs[k + 1].centre + r2);
            assert!(rel.norm() < 1e-9 + 0.2 / h * drift.norm(), "joint {k}: {rel}");
        }
        assert!(chain_dynamics(&segs, &M, None, h, 0.2, 0.0).v_bias.is_none());
    }

    /// An anchored point gets the prescribed velocity; the rest of the chain follows by the
    /// joints only.
    #[test]
    fn an_anchor_moves_its_point() {
        let segs = chain();
        let velocity = Vector3::new(4.9, 0.0, 0.0);
        let target = segs[2].centre + 0.25 * segs[2].axis + 0.02 * velocity;
        let an = Anchor { segment: 2, along: 0.25, target, velocity: Vector3::zeros(), max_correction: f64::INFINITY };
        let d = chain_dynamics(&segs, &M, Some(&an), 0.02, 0.2, 0.0);
        let mut s2 = segs.clone();
        set_velocities(&mut s2, &d.v_free);
        let v = s2[2].point_velocity(&(0.25 * segs[2].axis));
        assert!((v - velocity).norm() < 1e-9, "{v}");
        // Spin about each axis stays zero.
        for s in &s2 {
            assert!(s.w.dot(&s.axis).abs() < 1e-9);
        }
    }

    /// Rodrigues keeps the axis a unit vector and a pure rotation keeps the joint on its place to
    /// second order.
    #[test]
    fn integration_keeps_unit_axes() {
        let mut s = chain()[0];
        s.w = Vector3::new(0.0, 0.0, 3.0);
        for _ in 0..100 {
            s.integrate(0.01);
        }
        assert!((s.axis.norm() - 1.0).abs() < 1e-12);
        let angle = 3.0_f64;
        assert!((s.axis - Vector3::new(angle.cos(), angle.sin(), 0.0)).norm() < 1e-9);
    }

    /// Projection closes the joints exactly, keeps the axes and the mean centre.
    #[test]
    fn projection_closes_joints() {
        let mut segs = chain();
        segs[1].centre += Vector3::new(0.01, -0.02, 0.005);
        let mean: Vector3<f64> = segs.iter().map(|s| s.centre).sum();
        let axes: Vec<_> = segs.iter().map(|s| s.axis).collect();
        let drift = project_joints(&mut segs, 1.0);
        assert!(drift > 0.02, "{drift}");
        assert!(joint_separation(&segs, 1.0) < 1e-12);
        assert!((segs.iter().map(|s| s.centre).sum::<Vector3<f64>>() - mean).norm() < 1e-12);
        assert!(segs.iter().zip(&axes).all(|(s, a)| s.axis == *a));
    }

    #[test]
    fn joint_points_round_trip() {
        let pts = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0), Vector3::new(1.0, 1.0, 0.0)];
        let segs = segments_from_points(&pts, Vector3::zeros());
        let back = joint_points(&segs, 1.0);
        for (a, b) in pts.iter().zip(&back) {
            assert!((a - b).norm() < 1e-12);
        }
        assert!(joint_separation(&segs, 1.0) < 1e-12);
    }
}
