//! Lemke's complementary pivoting method with the lexicographic rule against cycling.
//!
//! w − M z − d z₀ = q with the covering vector d = 1 (Cottle, Pang & Stone, *The Linear
//! Complementarity Problem*, 1992, §4.4). The basis inverse B⁻¹ is kept explicitly (dense, row
//! major) beside the basic values b̄ = B⁻¹ q; an entering column is computed as B⁻¹ A_j, which
//! for a z column touches only M's stored entries. The lexicographic minimum-ratio rule compares
//! rows of [b̄, B⁻¹] and so never cycles, in exact arithmetic. Termination: z₀ leaves (a solution),
//! no blocking row (a secondary ray: for copositive-plus M this proves infeasibility, CPS
//! Thm 4.4.12; otherwise it is only a failure of the method), or the pivot limit.
//!
//! Each pivot costs O(n²): this is the certified fall-back and the baseline, not the fast path.

use std::time::Instant;

use crate::lcp::matrix::Matrix;
use crate::lcp::problem::Lcp;
use crate::lcp::report::Termination;
use crate::lcp::Real;

/// Parameters of Lemke's method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LemkeParams {
    /// Pivots at most [`None`: 50·n + 1000].
    pub max_pivots: Option<usize>,
    /// Entries of the entering column at or below this (relative to its largest) do not block
    /// [1e-11].
    pub pivot_tol: Real,
    /// Ratios within this relative distance count as ties for the lexicographic rule [1e-9].
    pub tie_tol: Real,
    /// Wall-time limit, seconds [none].
    pub time_limit: Option<Real>,
    /// Larger problems are refused (`Inapplicable`): the dense tableau takes 8·n·(n+1) bytes,
    /// 128 MB at the default [4000].
    pub max_n: usize,
}

impl Default for LemkeParams {
    fn default() -> Self {
        Self { max_pivots: None, pivot_tol: 1e-11, tie_tol: 1e-9, time_limit: None, max_n: 4000 }
    }
}

/// The result of Lemke's method.
#[derive(Clone, Debug, PartialEq)]
pub struct LemkeOutcome {
    /// Why it stopped.
    pub termination: Termination,
    /// Pivots taken.
    pub pivots: usize,
    /// The complementary solution read off the final basis (zeros for non-basic z), clamped at
    /// zero. Meaningful when `termination` is `Converged`.
    pub z: Vec<Real>,
}

/// A variable of w − M z − d z₀ = q: the basis of both Lemke methods is one of these a row.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Var {
    W(usize),
    Z(usize),
    Z0,
}

/// Runs Lemke's method on `lcp`.
pub fn solve(lcp: &Lcp, p: &LemkeParams) -> LemkeOutcome {
    let mut ws = Workspace::default();
    let (termination, pivots) = solve_with(&lcp.m, &lcp.q, p, &mut ws);
    LemkeOutcome { termination, pivots, z: ws.z }
}

/// Reusable scratch of [`solve_with`]: the tableau, the basis, the entering column, the ties and
/// the answer `z`. Solving many small LCPs (PGS's contact blocks) through one workspace does not
/// allocate once its buffers have grown to the largest size.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    t: Vec<Real>,
    basis: Vec<Var>,
    col: Vec<Real>,
    ties: Vec<usize>,
    /// The last answer (see [`LemkeOutcome::z`]).
    pub z: Vec<Real>,
}

/// Lemke's method on LCP(`m`, `q`) with the scratch of `ws`; the answer is left in `ws.z`.
/// Returns the termination and the pivots taken.
pub fn solve_with(m: &Matrix, q: &[Real], p: &LemkeParams, ws: &mut Workspace) -> (Termination, usize) {
    let start = Instant::now();
    let n = q.len();
    let max_pivots = p.max_pivots.unwrap_or(50 * n + 1000);
    ws.z.clear();
    ws.z.resize(n, 0.0);
    if q.iter().all(|&qi| qi >= 0.0) {
        return (Termination::Converged, 0);
    }
    if n > p.max_n {
        return (Termination::Inapplicable, 0);
    }
    // Ties: ratios within tie_tol · max(|θ|, ‖q‖∞). The floor is deliberate: on degenerate
    // problems rounding separates ratios that are equal in exact arithmetic by far more than
    // tie_tol·|θ|, and without the floor the lexicographic rule is not applied and Lemke cycles
    // (measured: lcp_tobenna hit the pivot limit with a floor of 1e-12·‖q‖∞). The price is that a
    // row whose ratio exceeds the minimum by up to tie_tol·‖q‖∞ may be chosen; the policy's
    // Newton polish and the recomputed error absorb it. The floor is ‖q‖∞, not 1, because
    // LCP(M, αq) is solved by α z: with an absolute floor, a problem at the scale of 1e-10 (a
    // contact block of a slow scene) made every ratio a tie and Lemke's answer wrong by the floor
    // (`sim::contact_pgs`'s test of a scene scaled by 1e-10 ended at z = 0).
    let floor = q.iter().fold(0.0 as Real, |a, v| a.max(v.abs()));
    // Tableau rows: [B⁻¹ (n entries) | b̄], row major, width n + 1.
    let width = n + 1;
    let Workspace { t, basis, col, ties, z } = ws;
    t.clear();
    t.resize(n * width, 0.0);
    for i in 0..n {
        t[i * width + i] = 1.0;
        t[i * width + n] = q[i];
    }
    basis.clear();
    basis.extend((0..n).map(Var::W));
    col.clear();
    col.resize(n, 0.0);
    ties.clear();

    // First pivot: z₀ enters with column −d = −1 (B = I); it must rise to max(−q_i), the leaving
    // row is the lexicographic maximum of −[q_i, e_iᵀ], i.e. the most negative q_i.
    col.fill(-1.0);
    let mut r = 0;
    for i in 1..n {
        let (qi, qr) = (q[i], q[r]);
        if qi < qr - p.tie_tol * qr.abs().max(floor) {
            r = i;
        } else if (qi - qr).abs() <= p.tie_tol * qr.abs().max(floor) && i > r {
            // lexicographic tie-break on −e_i: the larger index gives the larger −[q, e] row.
            // Rows of B⁻¹ = I: −e_i vs −e_r; compare at column min(i, r) = r: −1 (for r) vs 0.
            // The lexicographic max is therefore the row i with the later index.
            r = i;
        }
    }
    pivot(t, width, n, r, col);
    let mut leaving = basis[r];
    basis[r] = Var::Z0;
    // Counted as Siconos and the reference solutions count: not the initial z₀ pivot.
    let mut pivots = 0;

    loop {
        if leaving == Var::Z0 {
            break;
        }
        if pivots >= max_pivots {
            read_z(t, width, n, basis, z);
            return (Termination::MaxPivots, pivots);
        }
        if p.time_limit.is_some_and(|tl| start.elapsed().as_secs_f64() > tl) {
            read_z(t, width, n, basis, z);
            return (Termination::TimeLimit, pivots);
        }
        let entering = match leaving {
            Var::W(i) => Var::Z(i),
            Var::Z(i) => Var::W(i),
            Var::Z0 => unreachable!(),
        };
        // Entering column B⁻¹ A_j: A for w_j is e_j, for z_j it is −M[:, j].
        match entering {
            Var::W(j) => (0..n).for_each(|i| col[i] = t[i * width + j]),
            Var::Z(j) => {
                for (i, c) in col.iter_mut().enumerate() {
                    let row = &t[i * width..i * width + n];
                    *c = -match m {
                        Matrix::Dense(d) => row.iter().zip(d.col(j)).map(|(a, b)| a * b).sum::<Real>(),
                        Matrix::Sparse(s) => {
                            let (rows, vals) = s.col(j);
                            rows.iter().zip(vals).map(|(&k, v)| row[k] * v).sum::<Real>()
                        }
                    };
                }
            }
            Var::Z0 => unreachable!(),
        }
        let cmax = col.iter().fold(0.0 as Real, |a, c| a.max(c.abs()));
        let ptol = p.pivot_tol * cmax.max(Real::MIN_POSITIVE);
        // Minimum ratio b̄_i / c_i over rows with c_i > tol.
        let mut theta = Real::INFINITY;
        for i in 0..n {
            if col[i] > ptol {
                theta = theta.min(t[i * width + n] / col[i]);
            }
        }
        if !theta.is_finite() {
            read_z(t, width, n, basis, z);
            return (Termination::SecondaryRay, pivots);
        }
        ties.clear();
        for i in 0..n {
            if col[i] > ptol && t[i * width + n] / col[i] <= theta + p.tie_tol * theta.abs().max(floor) {
                ties.push(i);
            }
        }
        let r = if let Some(&i0) = ties.iter().find(|&&i| basis[i] == Var::Z0) {
            i0 // z₀ leaving ends the method: always prefer it.
        } else {
            lexicographic_min(t, width, col, ties, p.tie_tol)
        };
        pivot(t, width, n, r, col);
        leaving = basis[r];
        basis[r] = entering;
        pivots += 1;
    }
    read_z(t, width, n, basis, z);
    (Termination::Converged, pivots)
}

/// Breaks a tie among `rows` by the rows of B⁻¹ divided by the pivot column, column by column.
fn lexicographic_min(t: &[Real], width: usize, col: &[Real], rows: &mut Vec<usize>, tie_tol: Real) -> usize {
    let n = width - 1;
    for k in 0..n {
        if rows.len() <= 1 {
            break;
        }
        let best = rows.iter().map(|&i| t[i * width + k] / col[i]).fold(Real::INFINITY, Real::min);
        rows.retain(|&i| t[i * width + k] / col[i] <= best + tie_tol * best.abs().max(1.0));
    }
    rows[0]
}

/// Pivots the tableau on row r with entering column `col` (= B⁻¹ A_j).
fn pivot(t: &mut [Real], width: usize, n: usize, r: usize, col: &[Real]) {
    let inv = 1.0 / col[r];
    let (before, rest) = t.split_at_mut(r * width);
    let (row_r, after) = rest.split_at_mut(width);
    row_r.iter_mut().for_each(|v| *v *= inv);
    let update = |i: usize, row: &mut [Real]| {
        let f = col[i];
        if f != 0.0 {
            row.iter_mut().zip(row_r.iter()).for_each(|(v, &pr)| *v -= f * pr);
        }
    };
    for (i, row) in before.chunks_exact_mut(width).enumerate() {
        update(i, row);
    }
    for (k, row) in after.chunks_exact_mut(width).enumerate() {
        update(r + 1 + k, row);
    }
    debug_assert_eq!(before.len() / width + 1 + after.len() / width, n);
}

fn read_z(t: &[Real], width: usize, n: usize, basis: &[Var], z: &mut [Real]) {
    z.fill(0.0);
    for (i, v) in basis.iter().enumerate() {
        if let Var::Z(j) = *v {
            z[j] = t[i * width + n].max(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcp::matrix::DenseMatrix;

    #[test]
    fn solves_a_p_matrix_problem() {
        // deudeu: M = [[2, 1], [1, 2]], q = (−5, −6) → z = (4/3, 7/3).
        let m = DenseMatrix::from_rows(&[&[2.0, 1.0], &[1.0, 2.0]]);
        let lcp = Lcp::new(Matrix::Dense(m), vec![-5.0, -6.0]).unwrap();
        let out = solve(&lcp, &LemkeParams::default());
        assert_eq!(out.termination, Termination::Converged);
        assert!((out.z[0] - 4.0 / 3.0).abs() < 1e-14 && (out.z[1] - 7.0 / 3.0).abs() < 1e-14, "{:?}", out.z);
    }

    #[test]
    fn murty_takes_two_to_the_n_minus_one_pivots() {
        for n in [4, 6, 10] {
            let out = solve(&crate::lcp::testing::murty(n), &LemkeParams::default());
            assert_eq!(out.termination, Termination::Converged);
            let mut expect = vec![0.0; n];
            expect[n - 1] = (1u64 << n) as f64;
            assert_eq!(out.z, expect);
            assert_eq!(out.pivots, (1 << n) - 1, "n = {n}");
        }
    }

    #[test]
    fn an_infeasible_problem_ends_on_a_ray() {
        // w = −z − 1 can never be ≥ 0 with z ≥ 0.
        let lcp = Lcp::new(Matrix::Dense(DenseMatrix::from_rows(&[&[-1.0]])), vec![-1.0]).unwrap();
        assert_eq!(solve(&lcp, &LemkeParams::default()).termination, Termination::SecondaryRay);
    }

    #[test]
    fn q_nonnegative_needs_no_pivot() {
        let lcp = Lcp::new(Matrix::Dense(DenseMatrix::from_rows(&[&[1.0]])), vec![2.0]).unwrap();
        let out = solve(&lcp, &LemkeParams::default());
        assert_eq!((out.termination, out.pivots, out.z), (Termination::Converged, 0, vec![0.0]));
    }
}
