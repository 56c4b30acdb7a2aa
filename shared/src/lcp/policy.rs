//! The solve policy: a correct answer on hard problems, fast where Newton works.
//!
//! `auto` (docs/solver.md): (0) a few projected Gauss–Seidel sweeps as Newton's warm start (cheap:
//! one pass over M each; `pgs_warmup`, 0 turns it off); (1) FB Newton; (1b) from
//! [`SPARSE_LEMKE_MIN_N`] unknowns, Lemke on a sparse LU of the basis, polished by FB Newton; (2) on failure, proximal-point FB
//! Newton on LCP(M + εI, q − ε z_k) with ε falling by 10 per outer step, warm-started; (3) a long
//! PGS run polished by Newton (`pgs_fallback`, cheap, uncertified); (4) Lemke on the dense tableau
//! with the lexicographic rule (up to its size limit), its answer polished by FB Newton; (5)
//! otherwise the best iterate with an honest status. `infeasible` is reported only on two pieces of evidence together:
//! Lemke ended on a secondary ray and Newton stopped at a stationary point of ψ, stagnated or
//! failed its line search (not merely ran out of iterations or time). For a copositive-plus M the
//! ray alone is a proof (Cottle, Pang & Stone, Thm 4.4.12); for other matrices it is evidence,
//! and the report's stages show it. The returned error is always recomputed from the
//! returned z; `converged` is never reported above the tolerance; z is always finite.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::lcp::fb_newton::{FbNewton, NewtonOutcome, NewtonParams};
use crate::lcp::lemke::{self, LemkeParams};
use crate::lcp::lemke_sparse;
use crate::lcp::pgs::{self, BlockOperator, PgsParams};
use crate::lcp::problem::Lcp;
use crate::lcp::report::{MethodUsed, SolveReport, Stage, Status, Termination};
use crate::lcp::Real;

/// Which method `solve` uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The policy: PGS warm-up, FB Newton, proximal Newton, PGS + polish, Lemke + polish.
    #[default]
    Auto,
    /// FB Newton alone.
    FbNewton,
    /// Lemke alone.
    Lemke,
    /// Projected Gauss–Seidel alone (by blocks when the problem has them).
    Pgs,
    /// Lemke on a sparse LU of the basis alone, from z = 0.
    SparseLemke,
}

/// The PGS warm-up of `auto`, before Newton.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Warmup {
    /// None: Newton first (the paper's order, literally).
    Off,
    /// PGS runs to the tolerance, to divergence or to `max_sweeps` sweeps, then Newton and the
    /// other fall-backs. On scene LCPs (≈ 5000 unknowns, a tuft's contact network) one FB Newton
    /// iteration costs as much as hundreds of PGS sweeps (a sparse LU with heavy fill), so PGS to
    /// the tolerance is the fast path (`docs/decisions.md`).
    ToTolerance {
        /// Sweeps at most.
        max_sweeps: usize,
    },
    /// PGS goes on while its error falls by at least `factor` a sweep (averaged over 5 sweeps),
    /// at most `max_sweeps`, then Newton takes over where PGS is slow.
    WhileContracting {
        /// Sweeps at most.
        max_sweeps: usize,
        /// The contraction factor, in (0, 1).
        factor: Real,
    },
}

impl Warmup {
    /// The warm-up for LCPs in general (`tuftsweep lcp`, the criterion benchmarks): PGS while it
    /// contracts by 0.95 a sweep, 200 sweeps at most. On the synthetic friction set it brings
    /// Newton within its quadratic range (1–4 iterations), and on problems PGS cannot solve (the
    /// non-symmetric ones of the Siconos set) it hands over at once; a case's LCPs run PGS to the
    /// tolerance instead (the default, `docs/decisions.md`).
    pub const GENERAL: Warmup = Warmup::WhileContracting { max_sweeps: 200, factor: 0.95 };

    /// Sweeps at most (0 when off).
    pub fn max_sweeps(self) -> usize {
        match self {
            Warmup::Off => 0,
            Warmup::ToTolerance { max_sweeps } | Warmup::WhileContracting { max_sweeps, .. } => max_sweeps,
        }
    }
}

/// Options of a solve: the one set of the solver's knobs, for a case's LCPs (`[solver]` of a
/// configuration reads into it) and for `tuftsweep lcp`. `Default` is the documented default of
/// every knob (a test asserts it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    /// The method [auto].
    pub method: Method,
    /// Natural-map error tolerance of the answer, and of every stage [1e-5, the paper's].
    pub tol: Real,
    /// Wall-time limit of the whole solve, seconds; each stage gets what is left [none].
    pub time_limit: Option<Real>,
    /// `auto` only: the PGS warm-up [PGS to the tolerance, 10 000 sweeps at most].
    pub warmup: Warmup,
    /// FB Newton iterations at most, per Newton stage [100].
    pub newton_iterations: usize,
    /// `auto` only: outer proximal steps at most [12]; ε starts at 1e-2 · max|M_ij| and falls by
    /// 10 per step.
    pub proximal_steps: usize,
    /// `auto` only: Newton iterations at most over all proximal steps [60]: past that, Lemke is
    /// cheaper.
    pub proximal_iterations: usize,
    /// `auto` only: PGS sweeps at most of the fall-back run between proximal Newton and Lemke
    /// [2000]; 0 skips it.
    pub pgs_fallback: usize,
    /// `pgs` alone: sweeps at most [10 000].
    pub pgs_sweeps: usize,
    /// `auto` only: from this many unknowns, Lemke on a sparse basis right after FB Newton
    /// [`SPARSE_LEMKE_MIN_N`]; `usize::MAX` keeps the policy as it was before it (dense Lemke last).
    pub sparse_lemke_min_n: usize,
}

impl Default for SolveOptions {
    fn default() -> Self {
        Self {
            method: Method::Auto,
            tol: 1e-5,
            time_limit: None,
            warmup: Warmup::ToTolerance { max_sweeps: 10_000 },
            newton_iterations: 100,
            proximal_steps: 12,
            proximal_iterations: 60,
            pgs_fallback: 2000,
            pgs_sweeps: 10_000,
            sparse_lemke_min_n: SPARSE_LEMKE_MIN_N,
        }
    }
}

/// Solves a problem given first as a block operator, whose matrix `assemble` builds only if it is
/// needed: when `auto` starts with PGS to the tolerance, PGS runs on `op` (in `scratch`), and only
/// if it falls short is the matrix built and the policy run on it from PGS's point, PGS's stage
/// first in the report; otherwise the matrix is built at once. `op` and `assemble` must describe
/// the same LCP.
pub fn solve_operator(
    op: &mut dyn BlockOperator,
    scratch: &mut pgs::Scratch,
    assemble: &mut dyn FnMut() -> Lcp,
    z0: &[Real],
    opts: &SolveOptions,
) -> SolveReport {
    let Warmup::ToTolerance { max_sweeps } = opts.warmup else {
        return solve_warm(&assemble(), z0, opts);
    };
    if opts.method != Method::Auto || max_sweeps == 0 {
        return solve_warm(&assemble(), z0, opts);
    }
    let start = Instant::now();
    let params =
        PgsParams { stall_window: Some(STALL_SWEEPS), ..PgsParams::with(opts.tol, max_sweeps, None, opts.time_limit) };
    let out = pgs::solve_operator(op, scratch, z0, &params);
    let seconds = start.elapsed().as_secs_f64();
    let converged = out.error <= opts.tol;
    // PGS's own reason (the sweep limit, the stall rule, the time limit), converged only below
    // the tolerance.
    let termination = if converged {
        Termination::Converged
    } else if out.termination == Termination::Converged {
        Termination::Stagnated
    } else {
        out.termination
    };
    let stage = Stage { method: MethodUsed::Pgs, iterations: out.sweeps, termination, error: out.error, seconds };
    tracing::trace!(n = out.z.len(), sweeps = out.sweeps, error = out.error, seconds, converged, "scene pgs");
    if converged {
        return SolveReport {
            n: out.z.len(),
            status: Status::Converged,
            error: out.error,
            tol: opts.tol,
            method: MethodUsed::Pgs,
            iterations: out.sweeps,
            stages: vec![stage],
            seconds,
            z: out.z,
        };
    }
    // PGS has had its turn: the assembled problem goes to the fall-backs without a second one.
    let mut r = solve_warm(&assemble(), &out.z, &SolveOptions { warmup: Warmup::Off, ..*opts });
    r.stages.insert(0, stage);
    tracing::trace!(
        n = r.n,
        method = ?r.method,
        error = r.error,
        seconds = start.elapsed().as_secs_f64(),
        stages = ?r.stages.iter().map(|s| (s.method, s.iterations, s.seconds)).collect::<Vec<_>>(),
        "scene fall-back"
    );
    r
}

/// A scene's PGS (run to the tolerance on the contacts' operator) stops as stagnated when its
/// error has not halved in this many sweeps: on the scene's degenerate LCPs at 1e-8 it stalls
/// near 1e-7 … 1e-8 within tens of sweeps and would otherwise spend its whole budget there
/// (docs/notes/2026-12-24-sparse-fallback.md).
pub const STALL_SWEEPS: usize = 1000;

/// From this many unknowns `auto`'s general warm-up ([`Warmup::GENERAL`]) runs PGS to the
/// tolerance (stopped when it stalls) instead of only while it contracts: on the synthetic set's
/// problems of 8 000–30 000 unknowns PGS alone solved in 0.07–0.12 s what FB Newton took seconds
/// for (docs/notes/2026-12-24-sparse-fallback.md).
pub const PGS_FIRST_N: usize = 4000;

/// From this many unknowns `auto` pivots on a sparse basis ([`lemke_sparse`]) right after FB
/// Newton, before the proximal and PGS fall-backs (measured: docs/notes/2026-12-24-sparse-fallback.md).
pub const SPARSE_LEMKE_MIN_N: usize = 200;

/// Solves from z = 0.
pub fn solve(lcp: &Lcp, opts: &SolveOptions) -> SolveReport {
    solve_warm(lcp, &vec![0.0; lcp.n()], opts)
}

/// Solves from the warm start `z0` (Lemke ignores it).
pub fn solve_warm(lcp: &Lcp, z0: &[Real], opts: &SolveOptions) -> SolveReport {
    let start = Instant::now();
    // A limit that is NaN, negative, infinite or past the clock's range means "no limit".
    let deadline =
        opts.time_limit.and_then(|t| std::time::Duration::try_from_secs_f64(t).ok()).and_then(|d| start.checked_add(d));
    let mut run = Run { lcp, opts, stages: Vec::new(), best: None, infeasible: false, deadline };
    match opts.method {
        Method::FbNewton => {
            let mut fb = FbNewton::new(lcp);
            run.newton(&mut fb, z0, MethodUsed::FbNewton);
        }
        Method::Lemke => {
            run.lemke();
        }
        Method::Pgs => {
            run.pgs(z0, opts.pgs_sweeps, None, None);
        }
        Method::Auto => run.auto(z0),
        Method::SparseLemke => {
            run.sparse_lemke();
        }
    }
    run.finish(start)
}

struct Run<'a> {
    lcp: &'a Lcp,
    opts: &'a SolveOptions,
    stages: Vec<Stage>,
    /// Best answer so far: (error, method, z).
    best: Option<(Real, MethodUsed, Vec<Real>)>,
    /// Set when the evidence for infeasibility is complete.
    infeasible: bool,
    /// When the whole solve must stop.
    deadline: Option<Instant>,
}

impl Run<'_> {
    fn converged(&self) -> bool {
        self.best.as_ref().is_some_and(|b| b.0 <= self.opts.tol)
    }

    /// What is left of the time limit (the stage's own limit, if smaller, wins).
    fn remaining(&self, own: Option<Real>) -> Option<Real> {
        let left = self.deadline.map(|d| d.saturating_duration_since(Instant::now()).as_secs_f64());
        match (left, own) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    fn best_z(&self) -> Vec<Real> {
        self.best.as_ref().map_or_else(|| vec![0.0; self.lcp.n()], |b| b.2.clone())
    }

    fn out_of_time(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }

    fn newton_params(&self) -> NewtonParams {
        NewtonParams {
            tol: self.opts.tol,
            max_iter: self.opts.newton_iterations,
            time_limit: self.remaining(None),
            ..NewtonParams::default()
        }
    }

    fn pgs(
        &mut self,
        z0: &[Real],
        max_sweeps: usize,
        min_contraction: Option<Real>,
        stall_window: Option<usize>,
    ) -> (Termination, Vec<Real>) {
        let p = PgsParams {
            stall_window,
            ..PgsParams::with(self.opts.tol, max_sweeps, min_contraction, self.remaining(None))
        };
        let t = Instant::now();
        let out = pgs::solve(self.lcp, z0, &p);
        self.record(MethodUsed::Pgs, out.sweeps, out.termination, t, out.z.clone());
        (out.termination, out.z)
    }

    /// Records a stage; its error is recomputed on the original problem from `z`.
    fn record(
        &mut self,
        method: MethodUsed,
        iterations: usize,
        termination: Termination,
        t: Instant,
        z: Vec<Real>,
    ) -> Real {
        // A diverged iterate (non-finite, or so large its error overflows) is replaced by zero:
        // the report must stay finite.
        let mut z: Vec<Real> = if z.iter().all(|v| v.is_finite()) { z } else { vec![0.0; self.lcp.n()] };
        let mut error = self.lcp.error(&z);
        if !error.is_finite() {
            z.fill(0.0);
            error = self.lcp.error(&z);
        }
        // A method's own "converged" (Lemke: z₀ left the basis) stands only if the recomputed error
        // agrees.
        let termination = if termination == Termination::Converged && error > self.opts.tol {
            Termination::Stagnated
        } else {
            termination
        };
        self.stages.push(Stage { method, iterations, termination, error, seconds: t.elapsed().as_secs_f64() });
        if self.best.as_ref().is_none_or(|b| error < b.0) {
            self.best = Some((error, method, z));
        }
        error
    }

    fn newton(&mut self, fb: &mut FbNewton, z0: &[Real], method: MethodUsed) -> NewtonOutcome {
        let t = Instant::now();
        let out = fb.solve(self.lcp, z0, &self.newton_params());
        self.record(method, out.iterations, out.termination, t, fb.z().to_vec());
        out
    }

    /// An FB Newton pass from another method's answer `z`, recorded as `method`.
    fn polish(&mut self, fb: &mut FbNewton, z: &[Real], method: MethodUsed) {
        let t = Instant::now();
        let out = fb.solve(self.lcp, z, &self.newton_params());
        self.record(method, out.iterations, out.termination, t, fb.z().to_vec());
    }

    fn sparse_lemke(&mut self) -> (Termination, Vec<Real>) {
        let t = Instant::now();
        let p = LemkeParams { time_limit: self.remaining(None), ..LemkeParams::default() };
        let out = lemke_sparse::solve(self.lcp, &p);
        self.record(MethodUsed::SparseLemke, out.pivots, out.termination, t, out.z.clone());
        (out.termination, out.z)
    }

    fn lemke(&mut self) -> (Termination, Vec<Real>) {
        let t = Instant::now();
        let p = LemkeParams { time_limit: self.remaining(None), ..LemkeParams::default() };
        let out = lemke::solve(self.lcp, &p);
        self.record(MethodUsed::Lemke, out.pivots, out.termination, t, out.z.clone());
        (out.termination, out.z)
    }

    fn auto(&mut self, z0: &[Real]) {
        let lcp = self.lcp;
        let warm;
        // The warm-up: to the tolerance (stopped when it stalls), or while it contracts; from
        // [`PGS_FIRST_N`] unknowns always to the tolerance, since one Newton iteration's sparse LU
        // costs as much as hundreds of sweeps there.
        let (sweeps, contraction) = match self.opts.warmup {
            Warmup::WhileContracting { .. } if lcp.n() >= PGS_FIRST_N => (self.opts.pgs_sweeps, None),
            Warmup::WhileContracting { max_sweeps, factor } => (max_sweeps, Some(factor)),
            w => (w.max_sweeps(), None),
        };
        let stall = contraction.is_none().then_some(STALL_SWEEPS);
        let z0 = if sweeps > 0 {
            warm = self.pgs(z0, sweeps, contraction, stall).1;
            if self.converged() {
                return;
            }
            // Start Newton from whichever of the two points is better (PGS may make a
            // non-symmetric problem worse, or not apply at all).
            if lcp.error(&warm) < lcp.error(z0) {
                &warm[..]
            } else {
                z0
            }
        } else {
            z0
        };
        // Built only now: its symbolic factorisation is wasted work when PGS has finished.
        let mut fb = FbNewton::new(lcp);
        let first = self.newton(&mut fb, z0, MethodUsed::FbNewton);
        if self.converged() || self.out_of_time() {
            return;
        }
        // On a large problem, pivoting on a sparse basis is cheaper than the proximal and PGS
        // fall-backs below (docs/notes/2026-12-24-sparse-fallback.md), and it finishes where they
        // stall: it goes next.
        let sparse = lcp.n() >= self.opts.sparse_lemke_min_n;
        let mut ray = false;
        if sparse {
            let (end, z) = self.sparse_lemke();
            ray = end == Termination::SecondaryRay;
            if end == Termination::Converged && !self.converged() {
                self.polish(&mut fb, &z, MethodUsed::SparseLemkePolished);
            }
            if self.converged() || self.out_of_time() {
                return;
            }
        }
        // Inexact proximal point on M + εI, warm-started from the best point so far: each
        // subproblem is solved only to a tenth of the current error (never below tol / 10).
        let t = Instant::now();
        let mut anchor = self.best_z();
        let mut outer_error = lcp.error(&anchor);
        let mut eps = 1e-2 * lcp.m.max_abs().max(Real::MIN_POSITIVE);
        let mut iterations = 0;
        let mut termination = Termination::MaxIterations;
        for _ in 0..self.opts.proximal_steps {
            let budget = self.opts.proximal_iterations.saturating_sub(iterations);
            if budget == 0 {
                break;
            }
            let p = NewtonParams {
                tol: (0.1 * outer_error).max(0.1 * self.opts.tol),
                max_iter: budget.min(self.opts.newton_iterations),
                ..self.newton_params()
            };
            let start = anchor.clone();
            let out = fb.solve_proximal(lcp, &start, &anchor, eps, &p);
            iterations += out.iterations;
            anchor.copy_from_slice(fb.z());
            outer_error = lcp.error(&anchor);
            if outer_error <= self.opts.tol {
                termination = Termination::Converged;
                break;
            }
            if self.out_of_time() {
                termination = Termination::TimeLimit;
                break;
            }
            eps *= 0.1;
        }
        if termination != Termination::Converged && !self.out_of_time() {
            // Finish with a plain Newton pass from the proximal point (fast local convergence).
            let fin = fb.solve(lcp, &anchor, &self.newton_params());
            iterations += fin.iterations;
            if fin.termination == Termination::Converged {
                termination = Termination::Converged;
            }
            anchor.copy_from_slice(fb.z());
        }
        self.record(MethodUsed::ProximalNewton, iterations, termination, t, anchor);
        if self.converged() || self.out_of_time() {
            return;
        }
        // Cheap, uncertified fall-back: a long PGS run from the best point, polished by Newton.
        // It costs one pass over M per sweep where a Lemke pivot costs O(n²).
        if self.opts.pgs_fallback > 0 {
            let from = self.best_z();
            let (end, z) = self.pgs(&from, self.opts.pgs_fallback, None, None);
            let ran = !matches!(end, Termination::Inapplicable | Termination::Diverged);
            if ran && !self.converged() && !self.out_of_time() {
                self.polish(&mut fb, &z, MethodUsed::PgsPolished);
            }
            if self.converged() || self.out_of_time() {
                return;
            }
        }
        // Certified fall-back: Lemke, then polish.
        // (Dense, up to its size limit, also after a sparse run that failed: its lexicographic rule
        // does not cycle.)
        let (lemke_end, z) = self.lemke();
        let lemke_end =
            if lemke_end == Termination::Inapplicable && ray { Termination::SecondaryRay } else { lemke_end };
        if lemke_end == Termination::Converged {
            self.polish(&mut fb, &z, MethodUsed::LemkePolished);
        }
        // Infeasibility needs both pieces of evidence: the ray, and Newton stuck (not merely out
        // of iterations or time) at a non-solution.
        let newton_stuck = matches!(
            first.termination,
            Termination::StationaryPoint | Termination::Stagnated | Termination::LineSearchFailed
        );
        self.infeasible = !self.converged() && lemke_end == Termination::SecondaryRay && newton_stuck;
    }

    fn finish(self, start: Instant) -> SolveReport {
        let n = self.lcp.n();
        let (error, method, z) =
            self.best.unwrap_or_else(|| (self.lcp.error(&vec![0.0; n]), MethodUsed::FbNewton, vec![0.0; n]));
        let status = if error <= self.opts.tol {
            Status::Converged
        } else if self.infeasible {
            Status::Infeasible
        } else {
            Status::NotConverged
        };
        SolveReport {
            n,
            status,
            error,
            tol: self.opts.tol,
            method,
            iterations: self.stages.iter().map(|s| s.iterations).sum(),
            stages: self.stages,
            seconds: start.elapsed().as_secs_f64(),
            z,
        }
    }
}

#[cfg(test)]
mod tests;
