//! Projected Gauss–Seidel, scalar or by blocks: the baseline of the benchmarks.
//!
//! w = M z + q is kept up to date by column updates (`w += Δz_j M[:, j]`), so one sweep costs one
//! pass over M's stored entries whatever the storage. A scalar block updates
//! z_i ← max(0, z_i − ω w_i / M_ii) and needs M_ii > 0. A larger block (one friction contact
//! `[p_n, β, γ]`, whose γ row has a zero diagonal) is solved exactly as a small LCP with Lemke,
//! the others held fixed: the non-smooth block Gauss–Seidel of Siconos (NSGS) on the LCP form.
//! A block whose natural-map residual is already below tol·scale/(10√n) is skipped (all such
//! blocks together stay below a tenth of the tolerance), which spares Lemke on separated and
//! settled contacts.
//! w is recomputed from scratch every `refresh` sweeps so that rounding does not drift.

use std::time::Instant;

use crate::lcp::lemke::{self, LemkeParams};
use crate::lcp::matrix::{DenseMatrix, Matrix};
use crate::lcp::problem::{natural_map_error, Lcp};
use crate::lcp::report::Termination;
use crate::lcp::Real;

/// Parameters of PGS.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PgsParams {
    /// Natural-map error at which it stops [1e-5].
    pub tol: Real,
    /// Sweeps at most [10 000].
    pub max_sweeps: usize,
    /// Relaxation factor ω of scalar updates [1.0].
    pub omega: Real,
    /// Recompute w from scratch every this many sweeps [20].
    pub refresh: usize,
    /// Wall-time limit, seconds [none].
    pub time_limit: Option<Real>,
    /// Stop as stagnated when the error falls by less than this factor per sweep, on average
    /// over the last [`CONTRACTION_WINDOW`] sweeps [none: never]. The policy uses it to hand
    /// over to Newton as soon as PGS's linear convergence is slow.
    pub min_contraction: Option<Real>,
}

/// Sweeps over which the contraction rate of `min_contraction` is averaged.
pub const CONTRACTION_WINDOW: usize = 5;

impl Default for PgsParams {
    fn default() -> Self {
        Self { tol: 1e-5, max_sweeps: 10_000, omega: 1.0, refresh: 20, time_limit: None, min_contraction: None }
    }
}

/// The result of PGS.
#[derive(Clone, Debug, PartialEq)]
pub struct PgsOutcome {
    /// Why it stopped.
    pub termination: Termination,
    /// Sweeps taken.
    pub sweeps: usize,
    /// Natural-map error of `z`.
    pub error: Real,
    /// The last iterate.
    pub z: Vec<Real>,
}

/// Runs PGS from `z0`.
pub fn solve(lcp: &Lcp, z0: &[Real], p: &PgsParams) -> PgsOutcome {
    let start = Instant::now();
    let n = lcp.n();
    let scale = lcp.error_scale();
    // A partition that does not cover 0..n exactly (the field is public) is ignored.
    let sizes: Vec<usize> =
        lcp.blocks.clone().filter(|b| b.iter().sum::<usize>() == n && !b.contains(&0)).unwrap_or_else(|| vec![1; n]);
    let mut offsets = Vec::with_capacity(sizes.len());
    let mut at = 0;
    for &s in &sizes {
        offsets.push(at);
        at += s;
    }
    let diag = lcp.m.diagonal();
    // Local matrices of the multi-unknown blocks, extracted once.
    let local: Vec<Option<Lcp>> =
        sizes.iter().zip(&offsets).map(|(&s, &o)| (s > 1).then(|| local_block(&lcp.m, o, s))).collect();
    let mut z: Vec<Real> = z0.iter().map(|&v| if v.is_finite() { v.max(0.0) } else { 0.0 }).collect();
    let mut w = vec![0.0; n];
    lcp.w(&z, &mut w);
    if sizes.iter().zip(&offsets).any(|(&s, &o)| s == 1 && (diag[o].is_nan() || diag[o] <= 0.0)) {
        let error = natural_map_error(&z, &w, scale);
        return PgsOutcome { termination: Termination::Inapplicable, sweeps: 0, error, z };
    }
    let lemke_params = LemkeParams::default();
    // Scratch of the block solves, reused across blocks and sweeps.
    let skip_tol = 0.1 * p.tol * scale / (n.max(1) as Real).sqrt();
    let (mut ws, mut local_q) = (lemke::Workspace::default(), Vec::new());
    let mut error = natural_map_error(&z, &w, scale);
    let mut history = [error; CONTRACTION_WINDOW];
    let mut sweeps = 0;
    let termination = loop {
        if error <= p.tol {
            break Termination::Converged;
        }
        if sweeps >= p.max_sweeps {
            break Termination::MaxIterations;
        }
        if p.time_limit.is_some_and(|t| start.elapsed().as_secs_f64() > t) {
            break Termination::TimeLimit;
        }
        if let Some(c) = p.min_contraction {
            // history holds the errors of the last WINDOW sweeps, oldest at sweeps % WINDOW.
            let old = history[sweeps % CONTRACTION_WINDOW];
            if sweeps >= CONTRACTION_WINDOW && (error.is_nan() || error >= old * c.powi(CONTRACTION_WINDOW as i32)) {
                break Termination::Stagnated;
            }
            history[sweeps % CONTRACTION_WINDOW] = error;
        }
        for ((&s, &o), loc) in sizes.iter().zip(&offsets).zip(&local) {
            match loc {
                None => {
                    let new = (z[o] - p.omega * w[o] / diag[o]).max(0.0);
                    let dz = new - z[o];
                    if dz != 0.0 {
                        z[o] = new;
                        lcp.m.axpy_col(o, dz, &mut w);
                    }
                }
                Some(block) => {
                    // A block that already solves its local LCP (to a share of the tolerance so
                    // small that all blocks together stay below a tenth of it) is left as it is.
                    let solved = (o..o + s).all(|i| (z[i] - (z[i] - w[i]).max(0.0)).abs() <= skip_tol);
                    if solved {
                        continue;
                    }
                    // Local LCP(M_bb, r) with r = w_b − M_bb z_b.
                    local_q.clear();
                    local_q
                        .extend((0..s).map(|i| w[o + i] - (0..s).map(|j| block.m.get(i, j) * z[o + j]).sum::<Real>()));
                    let (termination, _) = lemke::solve_with(&block.m, &local_q, &lemke_params, &mut ws);
                    if termination == Termination::Converged {
                        for (j, &v) in ws.z.iter().enumerate() {
                            let dz = v - z[o + j];
                            if dz != 0.0 {
                                z[o + j] = v;
                                lcp.m.axpy_col(o + j, dz, &mut w);
                            }
                        }
                    }
                }
            }
        }
        sweeps += 1;
        if sweeps % p.refresh.max(1) == 0 {
            lcp.w(&z, &mut w);
        }
        error = natural_map_error(&z, &w, scale);
        if !error.is_finite() {
            break Termination::Diverged;
        }
    };
    // Report the error of the returned z computed afresh.
    let error = lcp.error(&z);
    let termination =
        if termination == Termination::Converged && error > p.tol { Termination::Stagnated } else { termination };
    PgsOutcome { termination, sweeps, error, z }
}

fn local_block(m: &Matrix, o: usize, s: usize) -> Lcp {
    let mut d = DenseMatrix::zeros(s, s);
    for i in 0..s {
        for j in 0..s {
            d.set(i, j, m.get(o + i, o + j));
        }
    }
    // Shape is square and finite by construction (M is validated).
    Lcp::new(Matrix::Dense(d), vec![0.0; s]).unwrap_or_else(|_| unreachable!())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_an_spd_problem_and_refuses_a_zero_diagonal() {
        let m = DenseMatrix::from_rows(&[&[4.0, 1.0, 0.0], &[1.0, 3.0, 1.0], &[0.0, 1.0, 2.0]]);
        let lcp = Lcp::new(Matrix::Dense(m), vec![-1.0, 2.0, -3.0]).unwrap();
        let out = solve(&lcp, &[0.0; 3], &PgsParams { tol: 1e-12, ..Default::default() });
        assert_eq!(out.termination, Termination::Converged);
        assert!(lcp.certificate(&out.z, 1e-10).holds());
        let zero = Lcp::new(Matrix::Dense(DenseMatrix::from_rows(&[&[0.0]])), vec![-1.0]).unwrap();
        assert_eq!(solve(&zero, &[0.0], &PgsParams::default()).termination, Termination::Inapplicable);
    }
}
