//! Lemke's method on a sparse basis: the certified fall-back for problems the dense tableau of
//! [`super::lemke`] makes slow (O(n²) a pivot) or refuses (above 4 000 unknowns).
//!
//! w − M z − d z₀ = q with d = 1, as in [`super::lemke`], but the basis is held as a sparse LU of
//! its columns (faer), refactorised every [`REFACTOR`] pivots, with the pivots in between applied
//! as product-form eta vectors (the revised simplex method's classic update; Chvátal 1983,
//! ch. 7). Nothing of size n² is stored: a pivot costs one solve with the factors and the etas.
//!
//! Ties of the ratio test prefer z₀ (it ends the method), then the largest pivot; there is no
//! lexicographic rule (it needs rows of B⁻¹), so a degenerate problem could cycle until the pivot
//! limit, which is then reported, and the policy goes on to the dense method where the size
//! allows. A warm start from a guessed basis (PATH's crash basis) was tried and is not here: on
//! the scene's problems the basis guessed from PGS's stalled point was numerically singular
//! every time (docs/notes/2026-12-24-sparse-fallback.md).

use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuSymbolicParams, NumericLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};

use crate::lcp::lemke::{LemkeParams, Var};
use crate::lcp::problem::Lcp;
use crate::lcp::report::Termination;
use crate::lcp::Real;

/// Pivots between refactorisations of the basis.
pub const REFACTOR: usize = 64;

/// The result.
#[derive(Clone, Debug, PartialEq)]
pub struct SparseLemkeOutcome {
    /// Why it stopped (`Singular`: a basis could not be factorised).
    pub termination: Termination,
    /// Pivots taken.
    pub pivots: usize,
    /// Refactorisations of the basis.
    pub factorisations: usize,
    /// The complementary point read off the final basis, clamped at zero.
    pub z: Vec<Real>,
}

/// A sparse LU of the basis B (columns e_i for w_i, −M[:, i] for z_i, −1 for z₀) and the etas of
/// the pivots since.
struct Basis<'a> {
    lcp: &'a Lcp,
    vars: Vec<Var>,
    symbolic: Option<faer::sparse::linalg::lu::SymbolicLu<usize>>,
    numeric: NumericLu<usize, Real>,
    pattern: Option<SymbolicSparseColMat<usize>>,
    values: Vec<Real>,
    mem: MemBuffer,
    /// The pivots since the factorisation.
    etas: Vec<Eta>,
}

/// One pivot as a product-form eta: its row, the entering column B⁻¹ a off that row as (index,
/// value) pairs, and the pivot entry.
struct Eta {
    row: usize,
    column: Vec<(usize, Real)>,
    pivot: Real,
}

impl<'a> Basis<'a> {
    /// Column `v` of [I, −M, −d], pushed as (row, value) pairs.
    fn column(&self, v: Var, out: &mut Vec<(usize, Real)>) {
        out.clear();
        match v {
            Var::W(i) => out.push((i, 1.0)),
            Var::Z(j) => self.lcp.m.for_each_col_of(j, |i, x| out.push((i, -x))),
            // The covering vector d = 1.
            Var::Z0 => out.extend((0..self.vars.len()).map(|i| (i, -1.0))),
        }
    }

    /// Factorises the current basis; false if faer finds it singular.
    fn factorise(&mut self) -> bool {
        let n = self.vars.len();
        self.symbolic = None;
        self.pattern = None;
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut rows = Vec::new();
        self.values.clear();
        col_ptr.push(0);
        let mut col = Vec::new();
        for k in 0..n {
            self.column(self.vars[k], &mut col);
            col.sort_unstable_by_key(|e| e.0);
            for &(i, x) in &col {
                rows.push(i);
                self.values.push(x);
            }
            col_ptr.push(rows.len());
        }
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows);
        let Ok(symbolic) = factorize_symbolic_lu(pattern.as_ref(), LuSymbolicParams::default()) else {
            return false;
        };
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<Real>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<Real>(1, Par::Seq),
        ]);
        self.mem = MemBuffer::new(req);
        let h = SparseColMatRef::new(pattern.as_ref(), &self.values);
        let stack = MemStack::new(&mut self.mem);
        if symbolic.factorize_numeric_lu(&mut self.numeric, h, Par::Seq, stack, Default::default()).is_err() {
            return false;
        }
        self.symbolic = Some(symbolic);
        self.pattern = Some(pattern);
        self.etas.clear();
        true
    }

    /// Factorises the basis afresh and solves x = B⁻¹ q again (no etas' rounding left in either);
    /// false if it is singular.
    fn refresh(&mut self, x: &mut [Real]) -> bool {
        x.copy_from_slice(&self.lcp.q);
        self.factorise() && self.solve(x)
    }

    /// x ← B⁻¹ x; false if the factorisation is missing or the answer not finite.
    fn solve(&mut self, x: &mut [Real]) -> bool {
        let (Some(symbolic), Some(_)) = (&self.symbolic, &self.pattern) else { return false };
        let n = x.len();
        let lu = faer::sparse::linalg::lu::LuRef::<'_, usize, Real>::new_unchecked(symbolic, &self.numeric);
        let stack = MemStack::new(&mut self.mem);
        lu.solve_in_place_with_conj(Conj::No, MatMut::from_column_major_slice_mut(x, n, 1), Par::Seq, stack);
        for eta in &self.etas {
            let xr = x[eta.row] / eta.pivot;
            if xr != 0.0 {
                for &(i, e) in &eta.column {
                    x[i] -= e * xr;
                }
            }
            x[eta.row] = xr;
        }
        x.iter().all(|v| v.is_finite())
    }
}

/// Sparse Lemke on `lcp` from the textbook start (every w basic), with the dense method's
/// parameters (its `max_n` aside: nothing here is of size n²).
pub fn solve(lcp: &Lcp, p: &LemkeParams) -> SparseLemkeOutcome {
    let start = Instant::now();
    let n = lcp.n();
    let max_pivots = p.max_pivots.unwrap_or(50 * n + 1000);
    let mut basis = Basis {
        lcp,
        vars: (0..n).map(Var::W).collect(),
        symbolic: None,
        numeric: NumericLu::new(),
        pattern: None,
        values: Vec::new(),
        mem: MemBuffer::new(StackReq::EMPTY),
        etas: Vec::new(),
    };
    let outcome = |termination, pivots, factorisations, basis: &Basis<'_>, x: &[Real]| {
        let mut z = vec![0.0; n];
        for (k, v) in basis.vars.iter().enumerate() {
            if let Var::Z(j) = *v {
                z[j] = x[k].max(0.0);
            }
        }
        SparseLemkeOutcome { termination, pivots, factorisations, z }
    };
    let mut x = lcp.q.clone();
    if x.iter().all(|&v| v >= 0.0) {
        return outcome(Termination::Converged, 0, 0, &basis, &x);
    }
    let mut factorisations = 1;
    if !basis.refresh(&mut x) {
        return outcome(Termination::Singular, 0, factorisations, &basis, &vec![0.0; n]);
    }
    // z₀ enters with column −d = −1 (B = I) and rises to max(−q_i): the most negative q_i leaves.
    let mut c: Vec<Real> = vec![-1.0; n];
    let r = (0..n).min_by(|&a, &b| x[a].total_cmp(&x[b])).unwrap_or(0);
    let mut pivots = 0;
    let mut leaving = pivot(&mut basis, &mut x, &c, r, Var::Z0);
    let floor = lcp.q.iter().fold(0.0 as Real, |a, v| a.max(v.abs()));
    let mut a = Vec::new();
    loop {
        if leaving == Var::Z0 {
            return outcome(Termination::Converged, pivots, factorisations, &basis, &x);
        }
        if pivots >= max_pivots {
            return outcome(Termination::MaxPivots, pivots, factorisations, &basis, &x);
        }
        if p.time_limit.is_some_and(|t| start.elapsed().as_secs_f64() > t) {
            return outcome(Termination::TimeLimit, pivots, factorisations, &basis, &x);
        }
        let entering = match leaving {
            Var::W(i) => Var::Z(i),
            Var::Z(i) => Var::W(i),
            Var::Z0 => unreachable!("handled above"),
        };
        basis.column(entering, &mut a);
        let mut fresh = basis.etas.is_empty();
        let (ptol, theta) = loop {
            c.fill(0.0);
            for &(i, v) in &a {
                c[i] = v;
            }
            if !basis.solve(&mut c) {
                return outcome(Termination::Singular, pivots, factorisations, &basis, &x);
            }
            let cmax = c.iter().fold(0.0 as Real, |m, v| m.max(v.abs()));
            let ptol = p.pivot_tol * cmax.max(Real::MIN_POSITIVE);
            let theta = (0..n).filter(|&i| c[i] > ptol).map(|i| x[i].max(0.0) / c[i]).fold(Real::INFINITY, Real::min);
            if theta.is_finite() || fresh {
                break (ptol, theta);
            }
            // No row blocks the entering column: before that is reported as a ray, the basis is
            // factorised afresh and x and the column solved again, so that the etas' rounding
            // cannot make one.
            fresh = true;
            factorisations += 1;
            if !basis.refresh(&mut x) {
                return outcome(Termination::Singular, pivots, factorisations, &basis, &x);
            }
        };
        if !theta.is_finite() {
            return outcome(Termination::SecondaryRay, pivots, factorisations, &basis, &x);
        }
        let tie = theta + p.tie_tol * theta.abs().max(floor);
        let mut r = usize::MAX;
        for i in 0..n {
            if c[i] > ptol && x[i].max(0.0) / c[i] <= tie {
                let better = r == usize::MAX || basis.vars[i] == Var::Z0 || (basis.vars[r] != Var::Z0 && c[i] > c[r]);
                if better {
                    r = i;
                }
            }
        }
        pivots += 1;
        leaving = pivot(&mut basis, &mut x, &c, r, entering);
        if basis.etas.len() >= REFACTOR {
            factorisations += 1;
            if !basis.refresh(&mut x) {
                return outcome(Termination::Singular, pivots, factorisations, &basis, &x);
            }
        }
    }
}

/// Pivots `entering` (its column in basis coordinates `c`) in at row `r`; returns the variable
/// that left.
fn pivot(basis: &mut Basis<'_>, x: &mut [Real], c: &[Real], r: usize, entering: Var) -> Var {
    let theta = x[r] / c[r];
    for (xi, &ci) in x.iter_mut().zip(c) {
        *xi -= theta * ci;
    }
    x[r] = theta;
    let column = c.iter().enumerate().filter(|&(i, &v)| i != r && v != 0.0).map(|(i, &v)| (i, v)).collect();
    basis.etas.push(Eta { row: r, column, pivot: c[r] });
    std::mem::replace(&mut basis.vars[r], entering)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::lcp::lemke;
    use crate::lcp::matrix::{CscMatrix, DenseMatrix, Matrix};
    use crate::lcp::testing::{murty, random_p_matrix_lcp};
    use crate::sim::synthetic::{friction_lcp, FrictionParams};

    fn sparse(lcp: &Lcp) -> Lcp {
        let m = Matrix::Sparse(CscMatrix::from_dense(&lcp.m.to_dense()));
        Lcp::new(m, lcp.q.clone()).unwrap()
    }

    /// A P-matrix LCP has one solution: the sparse method must find the dense method's, in as many
    /// pivots.
    #[test]
    fn agrees_with_the_dense_tableau_on_p_matrix_problems() {
        for seed in 0..8 {
            let lcp = sparse(&random_p_matrix_lcp(30, seed));
            let dense = lemke::solve(&lcp, &LemkeParams::default());
            assert_eq!(dense.termination, Termination::Converged);
            let cold = solve(&lcp, &LemkeParams::default());
            assert_eq!(cold.termination, Termination::Converged, "seed {seed}");
            let off = cold.z.iter().zip(&dense.z).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(off < 1e-9, "seed {seed}: {off}");
            assert!(lcp.error(&cold.z) < 1e-12, "seed {seed}");
            assert_eq!(cold.pivots, dense.pivots, "seed {seed}");
        }
    }

    /// Murty's problem: 2ⁿ − 1 pivots, as the dense method takes, across several refactorisations.
    #[test]
    fn murty_takes_the_textbook_pivots_across_refactorisations() {
        let lcp = sparse(&murty(8));
        let out = solve(&lcp, &LemkeParams::default());
        assert_eq!((out.termination, out.pivots), (Termination::Converged, 255));
        assert!(out.factorisations > 255 / REFACTOR);
        assert_eq!(out.z[7], 256.0);
        assert!(out.z[..7].iter().all(|&v| v == 0.0));
    }

    #[test]
    fn an_infeasible_problem_ends_on_a_ray_and_limits_are_kept() {
        let lcp = Lcp::new(Matrix::Dense(DenseMatrix::from_rows(&[&[-1.0]])), vec![-1.0]).unwrap();
        assert_eq!(solve(&lcp, &LemkeParams::default()).termination, Termination::SecondaryRay);
        let lcp = sparse(&murty(8));
        let out = solve(&lcp, &LemkeParams { max_pivots: Some(10), ..Default::default() });
        assert_eq!((out.termination, out.pivots), (Termination::MaxPivots, 10));
    }

    /// The scene's kind of problem, friction contacts with separated slacks, of a size where the
    /// etas are refactorised many times: solved to 1e-10, the error recomputed from z.
    #[test]
    fn solves_friction_problems() {
        for seed in 1..4 {
            let g = friction_lcp(&FrictionParams { contacts: 60, seed, ..Default::default() });
            let out = solve(&g.lcp, &LemkeParams::default());
            assert_eq!(out.termination, Termination::Converged, "seed {seed}");
            assert!(out.factorisations > 2, "seed {seed}: {out:?}");
            assert!(g.lcp.error(&out.z) < 1e-10, "seed {seed}: {}", g.lcp.error(&out.z));
        }
    }
}
