//! An LCP instance and the measures of how well a candidate solves it.
//!
//! Find z ≥ 0 with w = M z + q ≥ 0 and zᵀw = 0.

use crate::lcp::matrix::Matrix;
use crate::lcp::Real;

/// One linear complementarity problem.
#[derive(Clone, Debug)]
pub struct Lcp {
    /// The square matrix M.
    pub m: Matrix,
    /// The vector q (length n).
    pub q: Vec<Real>,
    /// Optional partition of the unknowns into consecutive blocks (sizes summing to n), e.g.
    /// one block per friction contact `[p_n, β_1..β_nd, γ]`. Block PGS uses it; the other
    /// solvers ignore it.
    pub blocks: Option<Vec<usize>>,
}

/// Why an [`Lcp`] could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LcpError {
    /// M is not square or q has the wrong length.
    #[error("M is {rows}×{cols} and q has {q} entries: expected a square M with one q entry per row")]
    Shape {
        /// Rows of M.
        rows: usize,
        /// Columns of M.
        cols: usize,
        /// Length of q.
        q: usize,
    },
    /// A NaN or infinity in M or q.
    #[error("M or q holds a NaN or infinite value")]
    NonFinite,
    /// The block partition does not sum to n.
    #[error("the block sizes sum to {sum}, expected n = {n} (and no empty block)")]
    Blocks {
        /// Sum of the block sizes.
        sum: usize,
        /// Problem size.
        n: usize,
    },
}

impl Lcp {
    /// Validates and builds a problem.
    pub fn new(m: Matrix, q: Vec<Real>) -> Result<Self, LcpError> {
        if m.nrows() != m.ncols() || q.len() != m.nrows() {
            return Err(LcpError::Shape { rows: m.nrows(), cols: m.ncols(), q: q.len() });
        }
        if m.has_non_finite() || q.iter().any(|v| !v.is_finite()) {
            return Err(LcpError::NonFinite);
        }
        Ok(Self { m, q, blocks: None })
    }

    /// Attaches a block partition.
    pub fn with_blocks(mut self, blocks: Vec<usize>) -> Result<Self, LcpError> {
        let sum: usize = blocks.iter().sum();
        if sum != self.n() || blocks.contains(&0) {
            return Err(LcpError::Blocks { sum, n: self.n() });
        }
        self.blocks = Some(blocks);
        Ok(self)
    }

    /// Number of unknowns.
    pub fn n(&self) -> usize {
        self.q.len()
    }

    /// `w = M z + q`.
    pub fn w(&self, z: &[Real], w: &mut [Real]) {
        self.m.mul_add(z, &self.q, w);
    }

    /// ‖q‖₂ floored at 1: the denominator of the natural-map error (docs/solver.md).
    pub fn error_scale(&self) -> Real {
        norm2(&self.q).max(1.0)
    }

    /// The natural-map error `‖z − max(0, z − w)‖₂ / max(‖q‖₂, 1)` of `z`.
    pub fn error(&self, z: &[Real]) -> Real {
        let mut w = vec![0.0; self.n()];
        self.w(z, &mut w);
        natural_map_error(z, &w, self.error_scale())
    }

    /// Checks the complementarity certificate of `z` against `tol` (the caller scales it).
    pub fn certificate(&self, z: &[Real], tol: Real) -> Certificate {
        let mut w = vec![0.0; self.n()];
        self.w(z, &mut w);
        Certificate::of(z, &w, tol)
    }
}

/// The three parts of an LCP certificate, each as its worst violation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Certificate {
    /// max(0, −min z).
    pub z_negativity: Real,
    /// max(0, −min w).
    pub w_negativity: Real,
    /// max |z_i w_i|.
    pub complementarity: Real,
    /// The tolerance the parts were compared with.
    pub tol: Real,
}

impl Certificate {
    /// Measures `z` and `w = Mz + q`.
    pub fn of(z: &[Real], w: &[Real], tol: Real) -> Self {
        let mut c = Self { z_negativity: 0.0, w_negativity: 0.0, complementarity: 0.0, tol };
        for (&zi, &wi) in z.iter().zip(w) {
            c.z_negativity = c.z_negativity.max(-zi);
            c.w_negativity = c.w_negativity.max(-wi);
            c.complementarity = c.complementarity.max((zi * wi).abs());
        }
        c
    }

    /// True when all three parts are within the tolerance.
    pub fn holds(&self) -> bool {
        self.z_negativity <= self.tol && self.w_negativity <= self.tol && self.complementarity <= self.tol
    }
}

/// The natural-map error of `z` given `w = Mz + q` and the scale `max(‖q‖, 1)`.
pub fn natural_map_error(z: &[Real], w: &[Real], scale: Real) -> Real {
    // Scaled like `norm2` so that entries near 1e200 do not overflow to inf/inf = NaN.
    let r = |(&zi, &wi): (&Real, &Real)| (zi - (zi - wi).max(0.0)).abs();
    let big = z.iter().zip(w).map(r).fold(0.0, Real::max);
    if big == 0.0 || !big.is_finite() {
        return big / scale;
    }
    let s: Real = z.iter().zip(w).map(|p| (r(p) / big).powi(2)).sum();
    big * s.sqrt() / scale
}

/// Euclidean norm, scaled by the largest entry so that it neither overflows nor underflows.
pub fn norm2(x: &[Real]) -> Real {
    let big = x.iter().fold(0.0, |a: Real, v| a.max(v.abs()));
    if big == 0.0 || !big.is_finite() {
        return big;
    }
    big * x.iter().map(|v| (v / big).powi(2)).sum::<Real>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcp::matrix::DenseMatrix;

    #[test]
    fn error_is_zero_at_the_solution_and_scaled_by_q() {
        // M = I, q = (-1, 2): z = (1, 0), w = (0, 2).
        let lcp =
            Lcp::new(Matrix::Dense(DenseMatrix::from_rows(&[&[1.0, 0.0], &[0.0, 1.0]])), vec![-1.0, 2.0]).unwrap();
        assert_eq!(lcp.error(&[1.0, 0.0]), 0.0);
        // z = 0: w = q, z − max(0, z − w) = (−1, 0) → ‖·‖ = 1, ‖q‖ = √5.
        let e = lcp.error(&[0.0, 0.0]);
        assert!((e - 1.0 / 5f64.sqrt()).abs() < 1e-15);
        assert!(lcp.certificate(&[1.0, 0.0], 1e-12).holds());
        assert!(!lcp.certificate(&[0.0, 0.0], 1e-12).holds());
    }

    #[test]
    fn tiny_q_does_not_blow_up_the_error() {
        let lcp = Lcp::new(Matrix::Dense(DenseMatrix::from_rows(&[&[1.0]])), vec![1e-15]).unwrap();
        assert!(lcp.error(&[0.0]) <= 1e-15);
    }

    #[test]
    fn bad_shapes_and_values_are_errors() {
        let m = Matrix::Dense(DenseMatrix::zeros(2, 2));
        assert!(matches!(Lcp::new(m.clone(), vec![0.0]), Err(LcpError::Shape { .. })));
        assert_eq!(Lcp::new(m.clone(), vec![0.0, Real::NAN]).unwrap_err(), LcpError::NonFinite);
        let lcp = Lcp::new(m, vec![0.0, 0.0]).unwrap();
        assert!(lcp.clone().with_blocks(vec![1, 1]).is_ok());
        assert!(lcp.with_blocks(vec![3]).is_err());
    }
}
