//! The Newton system without its fixed rows. A row with b_i = 0 exactly reads a_i x_i = r_i: FB
//! Newton's rows at z_i = 0 < w_i (the inactive side, where φ's gradient is exactly (−1, 0)) are
//! such rows, and at a friction LCP's iterates they are about half of them (PGS leaves exact zeros
//! and a Newton step with d_i = 0 keeps them). They are solved first, their columns moved to the
//! right-hand side, r_R − diag(b_R) M_RI x_I, and only `H_RR` is factorised: exact, and the caller
//! still checks the whole system's residual (docs/notes/2026-12-24-reduced-newton.md).
//!
//! The dense path factorises `H_RR` in the leading block of its own buffers and allocates nothing;
//! the sparse path builds `M_RR` and its solver when the set of fixed rows changes.

use super::{choose, Factor, LinSolver, Singular, DENSE_MAX_N};
use crate::lcp::matrix::{CscMatrix, Matrix};
use crate::lcp::Real;

/// Above this many unknowns the fixed rows are solved apart (at or below it the dense LU is cheap
/// and allocates nothing, which a rebuilt sparse system would).
pub(super) const MIN_N: usize = DENSE_MAX_N;
/// ... when at least this share of the rows is fixed.
const MIN_SHARE: f64 = 0.125;

/// The scratch of a reduced solve, sized for n when the solver is built.
pub(super) struct Reduction {
    /// Whether each row is fixed in this solve.
    fixed: Vec<bool>,
    /// The rows kept, in order, and each row's place among them (`usize::MAX` when fixed).
    keep: Vec<usize>,
    slot: Vec<usize>,
    /// The kept rows' right-hand side, then their solution.
    rr: Vec<Real>,
    /// The sparse paths' system on the kept rows, for the set of fixed rows it was built for.
    sub: Option<SubSystem>,
}

struct SubSystem {
    fixed: Vec<bool>,
    m: Matrix,
    inner: LinSolver,
    a: Vec<Real>,
    b: Vec<Real>,
}

impl Reduction {
    pub(super) fn new(n: usize) -> Self {
        Self {
            fixed: vec![false; n],
            keep: Vec::with_capacity(n),
            slot: vec![usize::MAX; n],
            rr: Vec::with_capacity(n),
            sub: None,
        }
    }

    /// Marks the fixed rows (b_i = 0, a_i ≠ 0); whether there are enough to solve them apart.
    pub(super) fn applies(&mut self, a: &[Real], b: &[Real]) -> bool {
        let mut count = 0;
        for (i, f) in self.fixed.iter_mut().enumerate() {
            *f = b[i] == 0.0 && a[i] != 0.0;
            count += usize::from(*f);
        }
        count > 0 && count as f64 >= MIN_SHARE * a.len() as f64
    }

    /// The rows kept in the last solve (for the tests).
    #[cfg(test)]
    pub(super) fn kept(&self) -> &[usize] {
        &self.keep
    }
}

impl SubSystem {
    /// `M_RR` for the kept rows, with a solver of its own (never reduced again).
    fn new(m: &Matrix, fixed: &[bool], keep: &[usize], slot: &[usize]) -> Self {
        let (mut col_ptr, mut row_idx, mut values) = (vec![0], Vec::new(), Vec::new());
        for &j in keep {
            m.for_each_col_of(j, |i, v| {
                if slot[i] != usize::MAX && v != 0.0 {
                    row_idx.push(slot[i]);
                    values.push(v);
                }
            });
            col_ptr.push(row_idx.len());
        }
        let nr = keep.len();
        let csc = CscMatrix::from_parts(nr, nr, col_ptr, row_idx, values)
            .unwrap_or_else(|| unreachable!("a sub-matrix of a valid matrix, its rows in order"));
        let m = Matrix::Sparse(csc);
        let inner = LinSolver::with_reduction(&m, choose(&m), false);
        Self { fixed: fixed.to_vec(), m, inner, a: vec![0.0; nr], b: vec![0.0; nr] }
    }
}

impl LinSolver {
    /// Solves the fixed rows that [`Reduction::applies`] marked, moves their columns to the
    /// right-hand side and solves the kept rows' system. `rhs0` holds the right-hand side.
    pub(super) fn solve_reduced(
        &mut self,
        m: &Matrix,
        a: &[Real],
        b: &[Real],
        shift: Real,
        rhs: &mut [Real],
    ) -> Result<(), Singular> {
        let Self { factor, rhs0, mx, reduction, .. } = self;
        let r = reduction.as_mut().unwrap_or_else(|| unreachable!("called only when a reduction applies"));
        r.keep.clear();
        for i in 0..rhs.len() {
            if r.fixed[i] {
                r.slot[i] = usize::MAX;
            } else {
                r.slot[i] = r.keep.len();
                r.keep.push(i);
            }
        }
        // x_I = r_I / a_I, and M x_I (x zero on the kept rows) into `mx`.
        for i in 0..rhs.len() {
            rhs[i] = if r.fixed[i] { rhs0[i] / a[i] } else { 0.0 };
        }
        mx.fill(0.0);
        m.mul_acc(rhs, mx);
        r.rr.clear();
        r.rr.extend(r.keep.iter().map(|&i| rhs0[i] - b[i] * mx[i]));
        // A dense solver's factor is made with it; a sparse one's is not used here.
        match factor {
            Some(Factor::Dense(d)) => {
                d.solve_kept(m, (a, b, shift), (&r.keep, &r.slot), &mut r.rr)?;
            }
            _ => {
                if r.sub.as_ref().is_none_or(|s| s.fixed != r.fixed) {
                    r.sub = Some(SubSystem::new(m, &r.fixed, &r.keep, &r.slot));
                }
                let s = r.sub.as_mut().unwrap_or_else(|| unreachable!());
                for (k, &i) in r.keep.iter().enumerate() {
                    s.a[k] = a[i];
                    s.b[k] = b[i];
                }
                s.inner.solve(&s.m, &s.a, &s.b, shift, &mut r.rr)?;
            }
        }
        for (k, &i) in r.keep.iter().enumerate() {
            rhs[i] = r.rr[k];
        }
        Ok(())
    }
}
