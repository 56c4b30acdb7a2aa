//! The Newton system `H d = r` with `H = diag(a) + diag(b) (M + εI)`, solved with faer.
//!
//! Dense partial-pivot LU for small or dense problems; sparse LU for large sparse ones, with the
//! symbolic factorisation computed once per pattern (the pattern of M plus the diagonal) and
//! only the numeric factorisation redone per Newton iteration (docs/solver.md; measured in docs/notes/2026-12-13-lcp-solver.md: dense LU
//! to ~1000 unknowns, sparse beyond when the coupling is local; on the generator's friction
//! problems sparse wins from a few hundred unknowns, docs/notes/2026-12-13-lcp-solver.md). Every solve checks its residual, so a
//! near-singular H is reported as singular on both paths.
//!
//! Above [`reduced::MIN_N`] unknowns, rows with b_i = 0 exactly (FB Newton's rows at z_i = 0 < w_i,
//! about half of a friction LCP's) are solved first and only the other rows' system is factorised
//! ([`reduced`]; measured on recorded scene LCPs: docs/notes/2026-12-24-reduced-newton.md). The
//! whole system's sparse analysis is made only when a solve needs it.
//!
//! Allocation: the dense path's scratch is made when the solver is built, and neither its solve
//! nor its reduced solve allocates. faer's simplicial sparse LU keeps its buffers in `NumericLu`
//! and grows them only when a pivot sequence needs more fill than any before;
//! `Factorisation::SparseSimplicial` forces it and never reduces, so it is the allocation-free
//! sparse path. faer's supernodal LU (which faer picks for denser patterns, and which is 5–7×
//! faster there, docs/notes/2026-12-13-lcp-solver.md) allocates contribution blocks in every
//! factorisation, and `Factorisation::Sparse`'s reduced system is rebuilt (allocating) when its
//! set of fixed rows changes. The policy takes faer's choice, `Sparse`.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::{factor, solve as dense_solve};
use faer::perm::PermRef;
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuSymbolicParams, NumericLu, SymbolicLu};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};

use crate::lcp::matrix::Matrix;
use crate::lcp::Real;

mod reduced;

/// The Newton matrix was numerically singular (or its solution not finite).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Singular;

/// Problems up to this size always use dense LU. Measured (`cargo bench -p shared --bench lcp`,
/// group newton_5_iterations, docs/notes/2026-12-13-lcp-solver.md): dense is faster at n = 120 (1.6× on a 17 % full M,
/// 7× on a 53 % full one), sparse at n = 600 (3.5× at 3 % fill, 1.6× at 12 %) and beyond.
const DENSE_MAX_N: usize = 200;
/// Above `DENSE_MAX_N`, dense LU is still used when M has more than this fraction of entries.
const DENSE_MIN_FILL: f64 = 0.30;
/// Never dense above this size, however full M is: the n² buffer (128 MB here) is the limit the
/// dense Lemke tableau keeps too.
const DENSE_LIMIT_N: usize = 4000;
/// A pivot smaller than this times the largest one marks the dense factor singular.
const PIVOT_RATIO: Real = 1e-13;

/// Which factorisation a solver uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Factorisation {
    /// Dense partial-pivot LU.
    Dense,
    /// Sparse LU with a reused symbolic factorisation; faer picks simplicial or supernodal by
    /// the pattern's flop ratio (supernodal is 5–7× faster on dense-contact patterns, but
    /// allocates its contribution blocks in every numeric factorisation).
    Sparse,
    /// Sparse LU forced simplicial: never allocates after the first solves (slower on dense
    /// contact patterns).
    SparseSimplicial,
}

/// Chooses the factorisation by size and fill.
pub(crate) fn choose(m: &Matrix) -> Factorisation {
    let n = m.nrows();
    let fill = m.nnz() as f64 / (n as f64 * n as f64).max(1.0);
    if n <= DENSE_MAX_N || (fill > DENSE_MIN_FILL && n <= DENSE_LIMIT_N) {
        Factorisation::Dense
    } else {
        Factorisation::Sparse
    }
}

enum Factor {
    Dense(DenseLu),
    Sparse(Box<SparseLu>),
}

impl Factor {
    /// The factorisation of `kind` for matrices shaped like `m` (a sparse one's symbolic analysis
    /// is made here).
    fn new(m: &Matrix, kind: Factorisation) -> Self {
        match kind {
            Factorisation::Dense => Factor::Dense(DenseLu::new(m.nrows())),
            Factorisation::Sparse => Factor::Sparse(Box::new(SparseLu::new(m, false))),
            Factorisation::SparseSimplicial => Factor::Sparse(Box::new(SparseLu::new(m, true))),
        }
    }
}

/// A relative residual ‖H x − r‖∞ / ‖r‖∞ above this marks the solve failed (near-singular H:
/// the sparse LU accepts any non-zero pivot, so a bad solve shows only in its residual).
const RESIDUAL_TOL: Real = 1e-6;

pub(crate) struct LinSolver {
    kind: Factorisation,
    /// The whole system's factorisation: the dense one at once, a sparse one (its symbolic
    /// analysis) only when a solve first needs it, as a reduced solve does not.
    factor: Option<Factor>,
    rhs0: Vec<Real>,
    mx: Vec<Real>,
    /// Fixed rows solved apart ([`reduced`]); `None` at or below [`reduced::MIN_N`] unknowns, on
    /// the forced-simplicial path and inside a reduced system.
    reduction: Option<Box<reduced::Reduction>>,
}

impl LinSolver {
    /// Builds the solver (and all its scratch) for matrices shaped like `m`.
    pub(crate) fn new(m: &Matrix, kind: Factorisation) -> Self {
        Self::with_reduction(m, kind, kind != Factorisation::SparseSimplicial)
    }

    fn with_reduction(m: &Matrix, kind: Factorisation, reduce: bool) -> Self {
        let n = m.nrows();
        let factor = (kind == Factorisation::Dense).then(|| Factor::new(m, kind));
        let reduction = (reduce && n > reduced::MIN_N).then(|| Box::new(reduced::Reduction::new(n)));
        Self { kind, factor, rhs0: vec![0.0; n], mx: vec![0.0; n], reduction }
    }

    pub(crate) fn kind(&self) -> Factorisation {
        self.kind
    }

    /// Solves `(diag(a) + diag(b)(M + shift·I)) x = rhs` in place; checks the residual.
    pub(crate) fn solve(
        &mut self,
        m: &Matrix,
        a: &[Real],
        b: &[Real],
        shift: Real,
        rhs: &mut [Real],
    ) -> Result<(), Singular> {
        self.rhs0.copy_from_slice(rhs);
        if self.reduction.as_mut().is_some_and(|r| r.applies(a, b)) {
            self.solve_reduced(m, a, b, shift, rhs)?;
        } else {
            let kind = self.kind;
            match self.factor.get_or_insert_with(|| Factor::new(m, kind)) {
                Factor::Dense(d) => d.solve(m, a, b, shift, rhs),
                Factor::Sparse(s) => s.solve(m, a, b, shift, rhs),
            }?;
        }
        if !rhs.iter().all(|v| v.is_finite()) {
            return Err(Singular);
        }
        // Residual of H x = r in O(nnz), small beside the factorisation: mx = M x.
        self.mx.fill(0.0);
        m.mul_acc(rhs, &mut self.mx);
        let (mut worst, mut scale) = (0.0 as Real, 0.0 as Real);
        for i in 0..rhs.len() {
            let hx = a[i] * rhs[i] + b[i] * (self.mx[i] + shift * rhs[i]);
            worst = worst.max((hx - self.rhs0[i]).abs());
            scale = scale.max(self.rhs0[i].abs());
        }
        if worst <= RESIDUAL_TOL * scale.max(Real::MIN_POSITIVE) {
            Ok(())
        } else {
            Err(Singular)
        }
    }
}

pub(crate) struct DenseLu {
    n: usize,
    h: Vec<Real>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    mem: MemBuffer,
}

impl DenseLu {
    fn new(n: usize) -> Self {
        let req = StackReq::any_of(&[
            factor::lu_in_place_scratch::<usize, Real>(n, n, Par::Seq, Default::default()),
            dense_solve::solve_in_place_scratch::<usize, Real>(n, 1, Par::Seq),
        ]);
        Self { n, h: vec![0.0; n * n], perm: vec![0; n], perm_inv: vec![0; n], mem: MemBuffer::new(req) }
    }

    fn solve(&mut self, m: &Matrix, a: &[Real], b: &[Real], shift: Real, rhs: &mut [Real]) -> Result<(), Singular> {
        let n = self.n;
        self.h.fill(0.0);
        let h = &mut self.h;
        m.for_each_col(|j, rows, vals| {
            let col = &mut h[j * n..(j + 1) * n];
            match rows {
                None => col.iter_mut().zip(vals).zip(b).for_each(|((c, &v), &bi)| *c = bi * v),
                Some(rows) => rows.iter().zip(vals).for_each(|(&i, &v)| col[i] = b[i] * v),
            }
        });
        for i in 0..n {
            h[i + i * n] += a[i] + b[i] * shift;
        }
        self.factor_and_solve(n, rhs)
    }

    /// The system on the rows `keep` only (`slot[i]`: row i's place in `keep`, or `usize::MAX`),
    /// in the leading `keep.len()`² of the same buffers: nothing is allocated.
    fn solve_kept(
        &mut self,
        m: &Matrix,
        (a, b, shift): (&[Real], &[Real], Real),
        (keep, slot): (&[usize], &[usize]),
        rhs: &mut [Real],
    ) -> Result<(), Singular> {
        let nr = keep.len();
        let h = &mut self.h[..nr * nr];
        h.fill(0.0);
        for (kj, &j) in keep.iter().enumerate() {
            let col = &mut h[kj * nr..(kj + 1) * nr];
            m.for_each_col_of(j, |i, v| {
                if slot[i] != usize::MAX {
                    col[slot[i]] = b[i] * v;
                }
            });
        }
        for (k, &i) in keep.iter().enumerate() {
            h[k + k * nr] += a[i] + b[i] * shift;
        }
        self.factor_and_solve(nr, rhs)
    }

    /// LU of the leading n × n of `h`, the pivot check, and the solve of `rhs` (length n).
    fn factor_and_solve(&mut self, n: usize, rhs: &mut [Real]) -> Result<(), Singular> {
        let mut hm = MatMut::from_column_major_slice_mut(&mut self.h[..n * n], n, n);
        let (perm, perm_inv) = (&mut self.perm[..n], &mut self.perm_inv[..n]);
        let stack = MemStack::new(&mut self.mem);
        factor::lu_in_place(hm.rb_mut(), perm, perm_inv, Par::Seq, stack, Default::default());
        let (mut lo, mut hi) = (Real::INFINITY, 0.0 as Real);
        for i in 0..n {
            let u = hm[(i, i)].abs();
            lo = lo.min(u);
            hi = hi.max(u);
        }
        if lo.is_nan() || lo <= PIVOT_RATIO * hi {
            return Err(Singular);
        }
        let perm = PermRef::new_checked(&self.perm[..n], &self.perm_inv[..n], n);
        let rhs = MatMut::from_column_major_slice_mut(rhs, n, 1);
        let stack = MemStack::new(&mut self.mem);
        dense_solve::solve_in_place(hm.rb(), hm.rb(), perm, rhs, Par::Seq, stack);
        Ok(())
    }
}

pub(crate) struct SparseLu {
    n: usize,
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, Real>,
    values: Vec<Real>,
    /// For each stored entry of M (in M's column order), its slot in `values`.
    m_slot: Vec<usize>,
    /// For each i, the slot of H's (i, i) entry.
    diag_slot: Vec<usize>,
    mem: MemBuffer,
    /// Set when the symbolic analysis failed; every solve then reports singular.
    broken: bool,
}

impl SparseLu {
    fn new(m: &Matrix, simplicial: bool) -> Self {
        let n = m.nrows();
        // Pattern of H = pattern(M) ∪ diagonal, sorted by row within each column.
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(m.nnz() + n);
        let mut m_slot = Vec::with_capacity(m.nnz());
        let mut diag_slot = vec![0; n];
        col_ptr.push(0);
        m.for_each_col(|j, rows, vals| {
            let mut diag_done = false;
            for k in 0..vals.len() {
                let i = rows.map_or(k, |r| r[k]);
                if i > j && !diag_done {
                    diag_slot[j] = row_idx.len();
                    row_idx.push(j);
                    diag_done = true;
                }
                if i == j {
                    diag_done = true;
                    diag_slot[j] = row_idx.len();
                }
                m_slot.push(row_idx.len());
                row_idx.push(i);
            }
            if !diag_done {
                diag_slot[j] = row_idx.len();
                row_idx.push(j);
            }
            col_ptr.push(row_idx.len());
        });
        let nnz = row_idx.len();
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let params = if simplicial {
            LuSymbolicParams {
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
                ..Default::default()
            }
        } else {
            LuSymbolicParams::default()
        };
        let analysed = factorize_symbolic_lu(pattern.as_ref(), params);
        let broken = analysed.is_err();
        let symbolic = match analysed {
            Ok(s) => s,
            // A 1×1 identity pattern always analyses; keep a valid object to stay total.
            Err(_) => {
                let one = SymbolicSparseColMat::new_checked(1, 1, vec![0, 1], None, vec![0]);
                factorize_symbolic_lu(one.as_ref(), Default::default()).unwrap_or_else(|_| unreachable!())
            }
        };
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<Real>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<Real>(1, Par::Seq),
        ]);
        Self {
            n,
            pattern,
            symbolic,
            numeric: NumericLu::new(),
            values: vec![0.0; nnz],
            m_slot,
            diag_slot,
            mem: MemBuffer::new(req),
            broken,
        }
    }

    fn solve(&mut self, m: &Matrix, a: &[Real], b: &[Real], shift: Real, rhs: &mut [Real]) -> Result<(), Singular> {
        if self.broken {
            return Err(Singular);
        }
        self.values.fill(0.0);
        let (values, m_slot) = (&mut self.values, &self.m_slot);
        let mut k = 0;
        m.for_each_col(|_, rows, vals| {
            for (idx, &v) in vals.iter().enumerate() {
                let i = rows.map_or(idx, |r| r[idx]);
                values[m_slot[k]] = b[i] * v;
                k += 1;
            }
        });
        for i in 0..self.n {
            values[self.diag_slot[i]] += a[i] + b[i] * shift;
        }
        let h = SparseColMatRef::new(self.pattern.as_ref(), &self.values);
        let stack = MemStack::new(&mut self.mem);
        let lu = self
            .symbolic
            .factorize_numeric_lu(&mut self.numeric, h, Par::Seq, stack, Default::default())
            .map_err(|_| Singular)?;
        let rhs = MatMut::from_column_major_slice_mut(rhs, self.n, 1);
        let stack = MemStack::new(&mut self.mem);
        lu.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, stack);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcp::matrix::{CscMatrix, DenseMatrix};
    use crate::rng::Rng;

    /// A random sparse, diagonally dominated matrix of size n.
    fn banded(n: usize, seed: u64) -> DenseMatrix {
        let mut r = Rng::new(seed);
        let mut d = DenseMatrix::zeros(n, n);
        for i in 0..n {
            for j in i.saturating_sub(3)..(i + 4).min(n) {
                d.set(i, j, r.range(-1.0, 1.0));
            }
            d.set(i, i, 4.0 + r.uniform());
        }
        d
    }

    #[test]
    fn dense_and_sparse_solve_the_same_system() {
        let n = 60;
        let d = banded(n, 3);
        let dense = Matrix::Dense(d.clone());
        let sparse = Matrix::Sparse(CscMatrix::from_dense(&d));
        let mut r = Rng::new(4);
        let a: Vec<Real> = (0..n).map(|_| r.range(-1.0, 0.0)).collect();
        let b: Vec<Real> = (0..n).map(|_| r.range(-1.0, -0.5)).collect();
        let x: Vec<Real> = (0..n).map(|_| r.normal()).collect();
        // rhs = H x with H = diag(a) + diag(b)(M + 0.5 I).
        let mut rhs = vec![0.0; n];
        dense.mul_add(&x, &vec![0.0; n], &mut rhs);
        for i in 0..n {
            rhs[i] = b[i] * (rhs[i] + 0.5 * x[i]) + a[i] * x[i];
        }
        for (m, kind) in
            [(&dense, Factorisation::Dense), (&sparse, Factorisation::Sparse), (&sparse, Factorisation::Dense)]
        {
            let mut s = LinSolver::new(m, kind);
            for _ in 0..2 {
                let mut y = rhs.clone();
                s.solve(m, &a, &b, 0.5, &mut y).unwrap();
                let err = y.iter().zip(&x).map(|(p, q)| (p - q).abs()).fold(0.0, Real::max);
                // Well-conditioned (diagonally dominant): a few hundred ε is plenty.
                assert!(err < 1e-12, "{kind:?}: {err}");
            }
        }
    }

    /// rhs = H x with H = diag(a) + diag(b)(M + shift I).
    fn rhs_of(m: &Matrix, a: &[Real], b: &[Real], shift: Real, x: &[Real]) -> Vec<Real> {
        let n = x.len();
        let mut mx = vec![0.0; n];
        m.mul_acc(x, &mut mx);
        (0..n).map(|i| a[i] * x[i] + b[i] * (mx[i] + shift * x[i])).collect()
    }

    #[test]
    fn fixed_rows_are_solved_apart_and_the_rest_matches_the_whole_system() {
        let n = 3 * reduced::MIN_N;
        let d = banded(n, 11);
        let (dense, sparse) = (Matrix::Dense(d.clone()), Matrix::Sparse(CscMatrix::from_dense(&d)));
        let mut r = Rng::new(12);
        let x: Vec<Real> = (0..n).map(|_| r.normal()).collect();
        let a: Vec<Real> = (0..n).map(|_| r.range(-1.0, -0.1)).collect();
        // Two sets of fixed rows (b_i = 0), about half of them each, then the first again.
        let mut sets = Vec::new();
        for seed in [13, 14] {
            let mut r = Rng::new(seed);
            sets.push((0..n).map(|_| if r.uniform() < 0.5 { 0.0 } else { r.range(-1.0, -0.5) }).collect::<Vec<_>>());
        }
        sets.push(sets[0].clone());
        let kept = |s: &LinSolver| s.reduction.as_ref().map(|r| r.kept().to_vec());
        for (m, kind) in [
            (&sparse, Factorisation::Sparse),
            (&dense, Factorisation::Sparse),
            (&dense, Factorisation::Dense),
            (&sparse, Factorisation::SparseSimplicial),
        ] {
            let mut s = LinSolver::new(m, kind);
            let reduces = kind != Factorisation::SparseSimplicial;
            for b in &sets {
                let mut y = rhs_of(m, &a, b, 0.25, &x);
                s.solve(m, &a, b, 0.25, &mut y).unwrap();
                let err = y.iter().zip(&x).map(|(p, q)| (p - q).abs()).fold(0.0, Real::max);
                assert!(err < 1e-12, "{kind:?}: {err}");
                // The reduced system is of the other rows, and the whole one was never factorised
                // (the dense one's buffers are made at once); the forced-simplicial path is whole.
                let others: Vec<usize> = (0..n).filter(|&i| b[i] != 0.0).collect();
                assert_eq!(kept(&s), reduces.then_some(others), "{kind:?}");
                assert_eq!(s.factor.is_some(), !reduces || kind == Factorisation::Dense, "{kind:?}");
            }
            if !reduces {
                continue;
            }
            // Few fixed rows: the whole system, with the same answer.
            let few: Vec<Real> =
                sets[1].iter().enumerate().map(|(i, &v)| if i % 50 == 0 { 0.0 } else { v.min(-0.5) }).collect();
            let mut y = rhs_of(m, &a, &few, 0.25, &x);
            s.solve(m, &a, &few, 0.25, &mut y).unwrap();
            assert!(s.factor.is_some(), "{kind:?}");
            let err = y.iter().zip(&x).map(|(p, q)| (p - q).abs()).fold(0.0, Real::max);
            assert!(err < 1e-12, "{kind:?}: {err}");
            // A row with a_i = b_i = 0 is not fixed: it stays in the reduced system and makes it
            // singular, as it makes the whole one.
            let (mut a0, mut y) = (a.clone(), vec![1.0; n]);
            a0[7] = 0.0;
            let mut b0 = sets[0].clone();
            b0[7] = 0.0;
            assert_eq!(s.solve(m, &a0, &b0, 0.25, &mut y), Err(Singular), "{kind:?}");
            assert!(kept(&s).is_some_and(|k| k.contains(&7)), "{kind:?}");
        }
    }

    #[test]
    fn a_missing_diagonal_is_added_to_the_pattern() {
        // Columns with no stored diagonal (every third) and entries above and below it.
        let n = 30;
        let mut d = banded(n, 8);
        for i in (0..n).step_by(3) {
            d.set(i, i, 0.0);
        }
        let sparse = Matrix::Sparse(CscMatrix::from_dense(&d));
        let dense = Matrix::Dense(d);
        let a = vec![-2.0; n];
        let b = vec![-0.5; n];
        let x: Vec<Real> = (0..n).map(|i| (i as Real).sin()).collect();
        let mut rhs = vec![0.0; n];
        dense.mul_add(&x, &vec![0.0; n], &mut rhs);
        for i in 0..n {
            rhs[i] = b[i] * rhs[i] + a[i] * x[i];
        }
        for (m, kind) in [
            (&sparse, Factorisation::Sparse),
            (&sparse, Factorisation::SparseSimplicial),
            (&dense, Factorisation::Sparse),
            (&dense, Factorisation::Dense),
        ] {
            let mut s = LinSolver::new(m, kind);
            let mut y = rhs.clone();
            s.solve(m, &a, &b, 0.0, &mut y).unwrap();
            let err = y.iter().zip(&x).map(|(p, q)| (p - q).abs()).fold(0.0, Real::max);
            assert!(err < 1e-12, "{kind:?}: {err}");
        }
    }

    #[test]
    fn singular_systems_are_reported() {
        let d = DenseMatrix::from_rows(&[&[1.0, 2.0], &[2.0, 4.0]]);
        let m = Matrix::Dense(d);
        let mut s = LinSolver::new(&m, Factorisation::Dense);
        let mut rhs = vec![1.0, 1.0];
        assert_eq!(s.solve(&m, &[0.0, 0.0], &[1.0, 1.0], 0.0, &mut rhs), Err(Singular));
        // And on the sparse paths (a zero pivot shows as a non-finite solution there).
        let near = Matrix::Sparse(CscMatrix::from_dense(&DenseMatrix::from_rows(&[&[1.0, 2.0], &[2.0, 4.0]])));
        for kind in [Factorisation::Sparse, Factorisation::SparseSimplicial, Factorisation::Dense] {
            let mut s = LinSolver::new(&near, kind);
            let mut rhs = vec![1.0, 0.0];
            assert_eq!(s.solve(&near, &[0.0, 0.0], &[1.0, 1.0], 0.0, &mut rhs), Err(Singular), "{kind:?}");
        }
    }
}
