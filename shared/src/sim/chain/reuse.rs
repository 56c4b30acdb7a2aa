//! A fibre's elimination kept for the steps that follow (`fidelity.elimination_reuse_rad`): its
//! rows and factors depend only on the segments' axes and the anchor's place, so while a fibre
//! has hardly turned, its free velocity can be taken through them instead of a new elimination.

use nalgebra::{Const, SMatrix, SVector, Vector3};

use super::{rows, velocity_vector_in, Anchor, ChainDynamics, SegmentInertia, SegmentState, M18};

/// A three-segment fibre's elimination as it was made: the joint rows G_j, G_j M⁻¹ and the
/// factor of S_j, the anchor's rows, A_j G_aᵀ and the factor of S_a, and A, all at the axes of
/// that step. None of them depends on the step's length or on the velocities, so a later step
/// takes its free velocity through them in two small products a stage.
#[derive(Clone, Debug)]
pub struct ChainFactors {
    pub(super) gj: SMatrix<f64, 6, 18>,
    pub(super) gm: SMatrix<f64, 6, 18>,
    pub(super) sj: nalgebra::Cholesky<f64, Const<6>>,
    pub(super) anchor: Option<AnchorFactors>,
    pub(super) a: M18,
}

/// The anchor's stage of a kept elimination.
#[derive(Clone, Debug)]
pub(super) struct AnchorFactors {
    pub(super) ga: SMatrix<f64, 3, 18>,
    pub(super) ag: SMatrix<f64, 18, 3>,
    pub(super) sa: nalgebra::Cholesky<f64, Const<3>>,
}

impl ChainFactors {
    /// Whether the factors were made with an anchor.
    pub fn anchored(&self) -> bool {
        self.anchor.is_some()
    }

    /// The chain's dynamics now through the kept elimination, into `out`: the right-hand sides
    /// (the joints' drift and turning, the anchor's target and correction) from the chain as it
    /// is; the rows, the factors and A as they were made.
    pub fn reuse_into(
        &self,
        out: &mut ChainDynamics,
        segs: &[SegmentState],
        m: &SegmentInertia,
        anchor: Option<&Anchor>,
        h: f64,
        baumgarte: f64,
    ) {
        let nu: SVector<f64, 18> = velocity_vector_in(segs, Const::<18>);
        let anchor = anchor.filter(|_| self.anchor.is_some());
        let (_, b, correction) = rows(segs, m, anchor, h, baumgarte, Const::<9>, Const::<18>);
        self.free_velocity_into(out, &nu, &b, correction);
    }

    /// The free velocity (and the anchor's bias) of velocities `nu` for the right-hand sides `b`
    /// (joint rows, then the anchor's) and the anchor's `correction`, through these factors,
    /// stored into `out` with A: the elimination's last stage, made anew or reused.
    pub(super) fn free_velocity_into(
        &self,
        out: &mut ChainDynamics,
        nu: &SVector<f64, 18>,
        b: &SVector<f64, 9>,
        correction: Option<Vector3<f64>>,
    ) {
        let bj = b.fixed_rows::<6>(0).into_owned();
        let mut v_free = nu + self.gm.transpose() * self.sj.solve(&(bj - self.gj * nu));
        let mut v_bias = None;
        if let (Some(af), Some(correction)) = (&self.anchor, correction) {
            let ba = b.fixed_rows::<3>(6).into_owned();
            v_free += af.ag * af.sa.solve(&(ba - af.ga * v_free));
            v_bias = Some(af.ag * af.sa.solve(&correction));
        }
        out.store(&self.a, &v_free, v_bias.as_ref());
    }
}
