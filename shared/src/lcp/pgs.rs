//! Projected Gauss–Seidel, scalar or by blocks, on any [`BlockOperator`]: an assembled LCP, or a
//! form of it that never builds the matrix (the scene's contacts).
//!
//! On an assembled LCP, w = M z + q is kept up to date by column updates (`w += Δz_j M[:, j]`),
//! so one sweep costs one pass over M's stored entries whatever the storage. A scalar block updates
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
    /// Stop as stagnated when the error has not halved in this many sweeps [none: never]: a run
    /// that stalls (on the scene's degenerate friction LCPs, near 1e-7 … 1e-8) hands over to the
    /// fall-backs without spending its whole sweep budget.
    pub stall_window: Option<usize>,
}

impl PgsParams {
    /// The defaults with these four set.
    pub fn with(tol: Real, max_sweeps: usize, min_contraction: Option<Real>, time_limit: Option<Real>) -> Self {
        Self { tol, max_sweeps, min_contraction, time_limit, ..Self::default() }
    }
}

/// Sweeps over which the contraction rate of `min_contraction` is averaged.
pub const CONTRACTION_WINDOW: usize = 5;

impl Default for PgsParams {
    fn default() -> Self {
        Self {
            tol: 1e-5,
            max_sweeps: 10_000,
            omega: 1.0,
            refresh: 20,
            time_limit: None,
            min_contraction: None,
            stall_window: None,
        }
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

/// What block PGS needs of a problem, whatever holds it: an assembled [`Lcp`] ([`Assembled`]), or
/// a form that never builds the matrix (the scene's contacts, `sim::contact_pgs`). The blocks
/// partition the unknowns in order; the operator keeps whatever state makes `w` cheap (w itself,
/// or the bodies' velocities) and updates it when a block's z changes.
pub trait BlockOperator {
    /// The number of unknowns.
    fn n(&self) -> usize;
    /// The number of blocks.
    fn blocks(&self) -> usize;
    /// Block `i`'s first unknown and size.
    fn block(&self, i: usize) -> (usize, usize);
    /// Block `i`'s own matrix M_bb (a block of more than one unknown).
    fn block_matrix(&self, i: usize) -> &Matrix;
    /// M_ii of a block of one unknown.
    fn diagonal(&self, i: usize) -> Real;
    /// Block `i`'s w at `z`, from the state, into `out` (its size).
    fn block_w(&self, i: usize, z: &[Real], out: &mut [Real]);
    /// Sets block `i` of `z` to `new` and updates the state.
    fn set_block(&mut self, i: usize, z: &mut [Real], new: &[Real]);
    /// Recomputes the state from `z` from scratch (against rounding drift).
    fn refresh(&mut self, z: &[Real]);
    /// The whole w at `z`, from the state.
    fn w(&self, z: &[Real], out: &mut [Real]);
    /// ‖q‖₂ floored at 1, the error's denominator.
    fn scale(&self) -> Real;
}

/// An assembled LCP as a [`BlockOperator`]: blocks from its partition (scalar ones otherwise), w
/// kept up to date by column updates (`w += Δz_j M[:, j]`).
pub struct Assembled<'a> {
    lcp: &'a Lcp,
    blocks: Vec<(usize, usize)>,
    diag: Vec<Real>,
    /// The multi-unknown blocks' local matrices, extracted once.
    local: Vec<Option<Matrix>>,
    w: Vec<Real>,
}

impl<'a> Assembled<'a> {
    /// The operator of `lcp` (a partition that does not cover 0..n exactly is ignored: the field
    /// is public).
    pub fn new(lcp: &'a Lcp) -> Self {
        let n = lcp.n();
        let sizes: Vec<usize> = lcp
            .blocks
            .clone()
            .filter(|b| b.iter().sum::<usize>() == n && !b.contains(&0))
            .unwrap_or_else(|| vec![1; n]);
        let mut blocks = Vec::with_capacity(sizes.len());
        let mut at = 0;
        for &s in &sizes {
            blocks.push((at, s));
            at += s;
        }
        let local = blocks.iter().map(|&(o, s)| (s > 1).then(|| local_block(&lcp.m, o, s))).collect();
        Self { lcp, blocks, diag: lcp.m.diagonal(), local, w: vec![0.0; n] }
    }
}

impl BlockOperator for Assembled<'_> {
    fn n(&self) -> usize {
        self.lcp.n()
    }
    fn blocks(&self) -> usize {
        self.blocks.len()
    }
    fn block(&self, i: usize) -> (usize, usize) {
        self.blocks[i]
    }
    fn block_matrix(&self, i: usize) -> &Matrix {
        self.local[i].as_ref().unwrap_or(&self.lcp.m)
    }
    fn diagonal(&self, i: usize) -> Real {
        self.diag[self.blocks[i].0]
    }
    fn block_w(&self, i: usize, _z: &[Real], out: &mut [Real]) {
        let (o, s) = self.blocks[i];
        out.copy_from_slice(&self.w[o..o + s]);
    }
    fn set_block(&mut self, i: usize, z: &mut [Real], new: &[Real]) {
        let o = self.blocks[i].0;
        for (j, &v) in new.iter().enumerate() {
            let dz = v - z[o + j];
            if dz != 0.0 {
                z[o + j] = v;
                self.lcp.m.axpy_col(o + j, dz, &mut self.w);
            }
        }
    }
    fn refresh(&mut self, z: &[Real]) {
        self.lcp.w(z, &mut self.w);
    }
    fn w(&self, _z: &[Real], out: &mut [Real]) {
        out.copy_from_slice(&self.w);
    }
    fn scale(&self) -> Real {
        self.lcp.error_scale()
    }
}

/// What a PGS run needs besides its operator: the buffers of its sweeps and of its blocks'
/// Lemke solves, kept so that a run in grown buffers allocates only its answer.
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    w: Vec<Real>,
    wb: Vec<Real>,
    local_q: Vec<Real>,
    lemke: lemke::Workspace,
}

/// Runs PGS on `lcp` from `z0`.
pub fn solve(lcp: &Lcp, z0: &[Real], p: &PgsParams) -> PgsOutcome {
    solve_operator(&mut Assembled::new(lcp), &mut Scratch::default(), z0, p)
}

/// Runs block PGS on `op` from `z0` (cut or padded with zeros to `op.n()`). A scalar block updates
/// z_i ← max(0, z_i − ω w_i / M_ii) and needs M_ii > 0; a larger one is solved exactly as a small
/// LCP with Lemke, the others held fixed; a block already solved to a tenth of the tolerance's
/// share is skipped. The returned error is computed afresh from the returned z.
pub fn solve_operator(op: &mut dyn BlockOperator, scratch: &mut Scratch, z0: &[Real], p: &PgsParams) -> PgsOutcome {
    let start = Instant::now();
    let n = op.n();
    let scale = op.scale();
    let mut z: Vec<Real> = z0.iter().map(|&v| if v.is_finite() { v.max(0.0) } else { 0.0 }).collect();
    z.resize(n, 0.0);
    let Scratch { w, wb, local_q, lemke: ws } = scratch;
    w.clear();
    w.resize(n, 0.0);
    op.refresh(&z);
    op.w(&z, w);
    let inapplicable = (0..op.blocks()).any(|i| {
        let d = op.diagonal(i);
        op.block(i).1 == 1 && (d.is_nan() || d <= 0.0)
    });
    if inapplicable {
        let error = natural_map_error(&z, w, scale);
        return PgsOutcome { termination: Termination::Inapplicable, sweeps: 0, error, z };
    }
    let lemke_params = LemkeParams::default();
    // Scratch of the block solves, reused across blocks and sweeps.
    let skip_tol = 0.1 * p.tol * scale / (n.max(1) as Real).sqrt();
    let mut error = natural_map_error(&z, w, scale);
    let mut history = [error; CONTRACTION_WINDOW];
    let mut sweeps = 0;
    // The error at the last halving, and the sweep it came at.
    let mut halved = (error, 0usize);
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
        if error <= 0.5 * halved.0 {
            halved = (error, sweeps);
        } else if p.stall_window.is_some_and(|w| sweeps - halved.1 >= w) {
            break Termination::Stagnated;
        }
        for i in 0..op.blocks() {
            let (o, s) = op.block(i);
            wb.clear();
            wb.resize(s, 0.0);
            op.block_w(i, &z, wb);
            if s == 1 {
                let new = (z[o] - p.omega * wb[0] / op.diagonal(i)).max(0.0);
                op.set_block(i, &mut z, &[new]);
                continue;
            }
            // A block that already solves its local LCP (to a share of the tolerance so small
            // that all blocks together stay below a tenth of it) is left as it is.
            let zb = &z[o..o + s];
            if zb.iter().zip(wb.iter()).all(|(&zi, &wi)| (zi - (zi - wi).max(0.0)).abs() <= skip_tol) {
                continue;
            }
            // Local LCP(M_bb, r) with r = w_b − M_bb z_b.
            let m = op.block_matrix(i);
            local_q.clear();
            local_q.extend((0..s).map(|i| wb[i] - (0..s).map(|j| m.get(i, j) * zb[j]).sum::<Real>()));
            let (termination, _) = lemke::solve_with(m, local_q, &lemke_params, ws);
            if termination == Termination::Converged {
                op.set_block(i, &mut z, &ws.z);
            }
        }
        sweeps += 1;
        if sweeps % p.refresh.max(1) == 0 {
            op.refresh(&z);
        }
        op.w(&z, w);
        error = natural_map_error(&z, w, scale);
        if !error.is_finite() {
            break Termination::Diverged;
        }
    };
    // Report the error of the returned z computed afresh.
    op.refresh(&z);
    op.w(&z, w);
    let error = natural_map_error(&z, w, scale);
    let termination =
        if termination == Termination::Converged && error > p.tol { Termination::Stagnated } else { termination };
    PgsOutcome { termination, sweeps, error, z }
}

fn local_block(m: &Matrix, o: usize, s: usize) -> Matrix {
    let mut d = DenseMatrix::zeros(s, s);
    for i in 0..s {
        for j in 0..s {
            d.set(i, j, m.get(o + i, o + j));
        }
    }
    Matrix::Dense(d)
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
