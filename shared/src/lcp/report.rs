//! What a solve returns: the answer and everything needed to trust it.

use serde::Serialize;

use crate::lcp::Real;

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The natural-map error is at or below the tolerance.
    Converged,
    /// The evidence says no solution exists: Lemke ended on a secondary ray *and* FB Newton got
    /// stuck at a non-solution (stationary point of the merit, stagnation or a failed line
    /// search; not merely out of iterations). Evidence, not proof, unless M is copositive-plus.
    Infeasible,
    /// Neither of the above: the error reached is in the report.
    NotConverged,
}

/// Why one method stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// Error ≤ tolerance.
    Converged,
    /// The iteration limit was reached.
    MaxIterations,
    /// No progress over a window of iterations.
    Stagnated,
    /// The Newton matrix was singular or its solution not finite.
    Singular,
    /// The line search found no acceptable step.
    LineSearchFailed,
    /// The merit gradient vanished while the merit did not (a stationary non-solution).
    StationaryPoint,
    /// Lemke: the entering column has no blocking row (secondary ray).
    SecondaryRay,
    /// Lemke: the pivot limit was reached.
    MaxPivots,
    /// The time limit was reached.
    TimeLimit,
    /// The method cannot run on this matrix (e.g. PGS with a non-positive diagonal entry).
    Inapplicable,
    /// The iterates grew without bound (PGS on a matrix it does not converge for).
    Diverged,
}

/// Which method produced an answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MethodUsed {
    /// Fischer–Burmeister semismooth Newton.
    FbNewton,
    /// Proximal-point FB Newton on M + εI.
    ProximalNewton,
    /// Lemke's method.
    Lemke,
    /// Lemke followed by an FB Newton polish.
    LemkePolished,
    /// Projected Gauss–Seidel.
    Pgs,
    /// PGS followed by an FB Newton polish.
    PgsPolished,
    /// Lemke's method on a sparse LU of the basis.
    SparseLemke,
    /// Sparse Lemke followed by an FB Newton polish.
    SparseLemkePolished,
}

/// One method's run inside a solve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stage {
    /// The method.
    pub method: MethodUsed,
    /// Iterations (Newton steps, pivots or sweeps).
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// Natural-map error at its end.
    pub error: Real,
    /// Wall time, seconds.
    pub seconds: Real,
}

/// The result of a solve.
#[derive(Clone, Debug, Serialize)]
pub struct SolveReport {
    /// Problem size.
    pub n: usize,
    /// Outcome.
    pub status: Status,
    /// Natural-map error of `z`, recomputed from scratch.
    pub error: Real,
    /// The tolerance it was compared with.
    pub tol: Real,
    /// The method whose answer is returned.
    pub method: MethodUsed,
    /// Iterations summed over stages.
    pub iterations: usize,
    /// Each method run, in order.
    pub stages: Vec<Stage>,
    /// Wall time of the whole solve, seconds.
    pub seconds: Real,
    /// The answer (the best iterate found when not converged). Always finite.
    pub z: Vec<Real>,
}
