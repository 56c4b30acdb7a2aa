//! Fischer–Burmeister semismooth Newton (the paper's method), as docs/solver.md specifies it.
//!
//! φ(a, b) = √(a² + b²) − a − b, Φ_i = φ(z_i, w_i), merit ψ = ½‖Φ‖². Newton system
//! H d = −Φ with H = diag(D_a) + diag(D_b) M; at degenerate indices (z_i = w_i = 0) the element of
//! De Luca, Facchinei & Kanzow (Math. Programming 75, 1996) built from e (1 on the degenerate
//! set) and M e. Armijo line search on ψ. Where H is singular (the LCP's solution is not unique
//! there, e.g. the slack γ of a separated friction contact) the direction of the regularised
//! H + δ·diag(D_b) is tried first; the gradient step −∇ψ = −Hᵀ Φ is taken when no Newton
//! direction is a descent direction.
//!
//! The solver optionally works on the shifted problem LCP(M + εI, q̃), which the proximal-point
//! fall-back of the policy uses. All vectors are allocated in [`FbNewton::new`]; the iteration
//! loop allocates nothing itself, and nothing at all with dense or simplicial sparse LU
//! (`tests/no_alloc.rs`); faer's supernodal sparse LU allocates inside each factorisation.

use std::time::Instant;

use crate::lcp::linsolve::{self, Factorisation, LinSolver};
use crate::lcp::problem::{natural_map_error, Lcp};
use crate::lcp::report::Termination;
use crate::lcp::Real;

/// The Fischer–Burmeister function φ(a, b) = √(a² + b²) − a − b, computed without overflow,
/// and without cancellation where a, b > 0 (there it equals −2ab / (√(a² + b²) + a + b)).
#[inline]
pub fn fb(a: Real, b: Real) -> Real {
    let r = a.hypot(b);
    if a > 0.0 && b > 0.0 {
        -2.0 * a * b / (r + a + b)
    } else {
        r - a - b
    }
}

/// The partial derivatives (∂φ/∂a, ∂φ/∂b) where φ is differentiable ((a, b) ≠ 0).
#[inline]
pub fn fb_gradient(a: Real, b: Real) -> (Real, Real) {
    let r = a.hypot(b);
    (a / r - 1.0, b / r - 1.0)
}

/// Parameters of FB Newton. Defaults in brackets are the values of [`NewtonParams::default`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonParams {
    /// Natural-map error at which the solve stops [1e-5, the paper's figure].
    pub tol: Real,
    /// Newton iterations at most [100].
    pub max_iter: usize,
    /// Armijo constant σ [1e-4].
    pub armijo_sigma: Real,
    /// Step halvings at most in one line search [40].
    pub max_halvings: usize,
    /// Descent test ∇ψᵀd ≤ −ρ‖d‖^p: ρ [1e-8].
    pub descent_rho: Real,
    /// Descent test exponent p [2.1].
    pub descent_p: Real,
    /// |z_i| + |w_i| below this marks index i degenerate [1e-12 · scale].
    pub degenerate_threshold: Real,
    /// Stop as stagnated when neither the best error nor the merit ψ has fallen by half in this
    /// many iterations [10].
    pub stagnation_window: usize,
    /// Wall-time limit in seconds [none]; no iteration is begun that would end past it if it took
    /// as long as the last one.
    pub time_limit: Option<Real>,
    /// When H is singular, retry with H + δ·diag(D_b), δ = this × max|M_ij| [1e-8]; 0 goes
    /// straight to the gradient step.
    pub singular_shift: Real,
}

impl Default for NewtonParams {
    fn default() -> Self {
        Self {
            tol: 1e-5,
            max_iter: 100,
            armijo_sigma: 1e-4,
            max_halvings: 40,
            descent_rho: 1e-8,
            descent_p: 2.1,
            degenerate_threshold: 1e-12,
            stagnation_window: 10,
            time_limit: None,
            singular_shift: 1e-8,
        }
    }
}

/// The outcome of one FB Newton run (the iterate is left in the solver: [`FbNewton::z`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonOutcome {
    /// Why it stopped.
    pub termination: Termination,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Natural-map error of the returned iterate on the (shifted) problem solved.
    pub error: Real,
    /// Merit ψ = ½‖Φ‖² there.
    pub merit: Real,
    /// ‖∇ψ‖ there.
    pub gradient_norm: Real,
    /// Gradient steps taken in place of Newton steps.
    pub gradient_steps: usize,
    /// Newton directions taken from the regularised system because H was singular.
    pub regularised_steps: usize,
}

/// FB Newton with its scratch memory, for problems of one size and pattern.
pub struct FbNewton {
    n: usize,
    lin: LinSolver,
    z: Vec<Real>,
    w: Vec<Real>,
    phi: Vec<Real>,
    da: Vec<Real>,
    db: Vec<Real>,
    d: Vec<Real>,
    grad: Vec<Real>,
    tmp: Vec<Real>,
    z_trial: Vec<Real>,
    w_trial: Vec<Real>,
    best_z: Vec<Real>,
    q_eff: Vec<Real>,
}

impl FbNewton {
    /// Allocates everything for problems shaped like `lcp`.
    pub fn new(lcp: &Lcp) -> Self {
        Self::with_factorisation(lcp, linsolve::choose(&lcp.m))
    }

    /// As [`FbNewton::new`] with the factorisation forced.
    pub fn with_factorisation(lcp: &Lcp, kind: Factorisation) -> Self {
        let n = lcp.n();
        let v = || vec![0.0; n];
        Self {
            n,
            lin: LinSolver::new(&lcp.m, kind),
            z: v(),
            w: v(),
            phi: v(),
            da: v(),
            db: v(),
            d: v(),
            grad: v(),
            tmp: v(),
            z_trial: v(),
            w_trial: v(),
            best_z: v(),
            q_eff: v(),
        }
    }

    /// The factorisation in use.
    pub fn factorisation(&self) -> Factorisation {
        self.lin.kind()
    }

    /// The current iterate (the best one found after [`FbNewton::solve`]).
    pub fn z(&self) -> &[Real] {
        &self.z
    }

    /// Solves LCP(M, q) from `z0`.
    pub fn solve(&mut self, lcp: &Lcp, z0: &[Real], p: &NewtonParams) -> NewtonOutcome {
        self.q_eff.copy_from_slice(&lcp.q);
        self.run(lcp, z0, 0.0, p)
    }

    /// Solves the proximal subproblem LCP(M + εI, q − ε·anchor) from `z0`.
    pub fn solve_proximal(
        &mut self,
        lcp: &Lcp,
        z0: &[Real],
        anchor: &[Real],
        eps: Real,
        p: &NewtonParams,
    ) -> NewtonOutcome {
        for ((qe, &qi), &a) in self.q_eff.iter_mut().zip(&lcp.q).zip(anchor) {
            *qe = qi - eps * a;
        }
        self.run(lcp, z0, eps, p)
    }

    /// w = (M + shift·I) z + q_eff.
    fn eval_w(lcp: &Lcp, shift: Real, q_eff: &[Real], z: &[Real], w: &mut [Real]) {
        lcp.m.mul_add(z, q_eff, w);
        if shift != 0.0 {
            for (wi, &zi) in w.iter_mut().zip(z) {
                *wi += shift * zi;
            }
        }
    }

    fn merit(z: &[Real], w: &[Real]) -> Real {
        0.5 * z.iter().zip(w).map(|(&a, &b)| fb(a, b).powi(2)).sum::<Real>()
    }

    fn run(&mut self, lcp: &Lcp, z0: &[Real], shift: Real, p: &NewtonParams) -> NewtonOutcome {
        let start = Instant::now();
        let n = self.n;
        let scale = norm(&self.q_eff).max(1.0);
        self.z.copy_from_slice(z0);
        if self.z.iter().any(|v| !v.is_finite()) {
            self.z.fill(0.0);
        }
        Self::eval_w(lcp, shift, &self.q_eff, &self.z, &mut self.w);
        let mut psi = Self::merit(&self.z, &self.w);
        let mut err = natural_map_error(&self.z, &self.w, scale);
        let mut best_err = err;
        self.best_z.copy_from_slice(&self.z);
        let mut best_at = 0;
        let mut psi_ref = psi;
        let mut out = NewtonOutcome {
            termination: Termination::MaxIterations,
            iterations: 0,
            error: err,
            merit: psi,
            gradient_norm: Real::NAN,
            gradient_steps: 0,
            regularised_steps: 0,
        };
        let deg = p.degenerate_threshold * scale;
        let delta = p.singular_shift * lcp.m.max_abs().max(Real::MIN_POSITIVE);
        let mut last_iteration = 0.0;
        for it in 0..=p.max_iter {
            if err <= p.tol {
                out.termination = Termination::Converged;
                break;
            }
            if it == p.max_iter {
                break;
            }
            if it - best_at >= p.stagnation_window {
                out.termination = Termination::Stagnated;
                break;
            }
            // An iteration is not started when the last one's time would take the solve past the
            // limit: one factorisation can take seconds at 10 000 unknowns, and it is not stopped
            // inside.
            let elapsed = start.elapsed().as_secs_f64();
            if p.time_limit.is_some_and(|t| elapsed + last_iteration > t) {
                out.termination = Termination::TimeLimit;
                break;
            }
            out.iterations = it + 1;
            // Φ and the generalised Jacobian H = diag(da) + diag(db)(M + shift I).
            let mut any_degenerate = false;
            for i in 0..n {
                let (a, b) = (self.z[i], self.w[i]);
                self.phi[i] = fb(a, b);
                if a.abs() + b.abs() <= deg {
                    any_degenerate = true;
                    self.tmp[i] = 1.0; // e
                } else {
                    self.tmp[i] = 0.0;
                    let (ga, gb) = fb_gradient(a, b);
                    self.da[i] = ga;
                    self.db[i] = gb;
                }
            }
            if any_degenerate {
                // (M + shift I) e into `grad` (used as scratch here).
                self.grad.fill(0.0);
                lcp.m.mul_acc(&self.tmp, &mut self.grad);
                for (g, &e) in self.grad.iter_mut().zip(&self.tmp) {
                    *g += shift * e;
                }
                for i in 0..n {
                    if self.tmp[i] == 1.0 {
                        let (ga, gb) = fb_gradient(1.0, self.grad[i]);
                        self.da[i] = ga;
                        self.db[i] = gb;
                    }
                }
            }
            // ∇ψ = Hᵀ Φ = da∘Φ + (M + shift I)ᵀ (db∘Φ).
            for i in 0..n {
                self.tmp[i] = self.db[i] * self.phi[i];
            }
            lcp.m.mul_transpose(&self.tmp, &mut self.grad);
            for i in 0..n {
                self.grad[i] += shift * self.tmp[i] + self.da[i] * self.phi[i];
            }
            let gnorm = norm(&self.grad);
            out.gradient_norm = gnorm;
            if gnorm <= 1e-14 * scale.max(psi.sqrt()) {
                out.termination = Termination::StationaryPoint;
                break;
            }
            // Newton direction, or the gradient direction.
            for i in 0..n {
                self.d[i] = -self.phi[i];
            }
            let mut newton_ok = self.lin.solve(&lcp.m, &self.da, &self.db, shift, &mut self.d).is_ok();
            if !newton_ok && p.singular_shift > 0.0 {
                // H is singular where the LCP's solution is not unique (e.g. the slack γ of a
                // separated friction contact): take the Newton direction of the slightly
                // regularised system H + δ·diag(D_b), i.e. of LCP(M + δI, q), instead.
                for i in 0..n {
                    self.d[i] = -self.phi[i];
                }
                newton_ok = self.lin.solve(&lcp.m, &self.da, &self.db, shift + delta, &mut self.d).is_ok();
                out.regularised_steps += 1;
            }
            let mut slope = dot(&self.grad, &self.d);
            let dn = norm(&self.d);
            let mut is_gradient = false;
            if !newton_ok || slope.is_nan() || slope > -p.descent_rho * dn.powf(p.descent_p) {
                self.use_gradient_direction();
                slope = -gnorm * gnorm;
                is_gradient = true;
            }
            // Armijo line search, with one retry along the gradient if Newton's step fails.
            let mut accepted = self.line_search(lcp, shift, psi, slope, p);
            if accepted.is_none() && !is_gradient {
                self.use_gradient_direction();
                slope = -gnorm * gnorm;
                is_gradient = true;
                accepted = self.line_search(lcp, shift, psi, slope, p);
            }
            if is_gradient {
                out.gradient_steps += 1;
            }
            match accepted {
                Some(new_psi) => {
                    std::mem::swap(&mut self.z, &mut self.z_trial);
                    std::mem::swap(&mut self.w, &mut self.w_trial);
                    psi = new_psi;
                }
                None => {
                    out.termination = if newton_ok { Termination::LineSearchFailed } else { Termination::Singular };
                    break;
                }
            }
            err = natural_map_error(&self.z, &self.w, scale);
            if err < 0.5 * best_err || psi < 0.5 * psi_ref {
                best_at = it + 1;
                psi_ref = psi;
            }
            if err < best_err {
                best_err = err;
                self.best_z.copy_from_slice(&self.z);
            }
            last_iteration = start.elapsed().as_secs_f64() - elapsed;
        }
        // Return the best iterate seen, with its own error and merit.
        if best_err < err {
            self.z.copy_from_slice(&self.best_z);
            Self::eval_w(lcp, shift, &self.q_eff, &self.z, &mut self.w);
            psi = Self::merit(&self.z, &self.w);
            err = best_err;
            if out.termination == Termination::Converged && err > p.tol {
                out.termination = Termination::Stagnated;
            }
        }
        out.error = err;
        out.merit = psi;
        out
    }

    fn use_gradient_direction(&mut self) {
        for (d, g) in self.d.iter_mut().zip(&self.grad) {
            *d = -g;
        }
    }

    /// Backtracking on ψ along `d`; leaves the accepted point in `z_trial`/`w_trial`.
    fn line_search(&mut self, lcp: &Lcp, shift: Real, psi: Real, slope: Real, p: &NewtonParams) -> Option<Real> {
        let mut t = 1.0;
        for _ in 0..p.max_halvings {
            for ((zt, &z), &d) in self.z_trial.iter_mut().zip(&self.z).zip(&self.d) {
                *zt = z + t * d;
            }
            Self::eval_w(lcp, shift, &self.q_eff, &self.z_trial, &mut self.w_trial);
            let trial = Self::merit(&self.z_trial, &self.w_trial);
            if trial.is_finite() && trial <= psi + p.armijo_sigma * t * slope {
                return Some(trial);
            }
            t *= 0.5;
        }
        None
    }
}

fn dot(a: &[Real], b: &[Real]) -> Real {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[Real]) -> Real {
    dot(a, a).sqrt()
}

/// Solves with default parameters from z = 0 (a convenience for tests and tools).
pub fn solve_from_zero(lcp: &Lcp, p: &NewtonParams) -> (Vec<Real>, NewtonOutcome) {
    let mut s = FbNewton::new(lcp);
    let z0 = vec![0.0; lcp.n()];
    let out = s.solve(lcp, &z0, p);
    (s.z().to_vec(), out)
}

#[cfg(test)]
mod tests;
