//! Linear complementarity problems: find z ≥ 0 with w = M z + q ≥ 0 and zᵀw = 0.
//!
//! This module solves *an* LCP and knows nothing of fibres (ARCHITECTURE.md's dependency rule). It has
//! problem types ([`Lcp`], [`Matrix`]), readers for the Siconos and Matrix Market formats
//! ([`io`]), the methods — Fischer–Burmeister semismooth Newton ([`fb_newton`]), Lemke's
//! complementary pivoting on a dense tableau ([`lemke`]) and on a sparse LU of the basis
//! ([`lemke_sparse`]), projected Gauss–Seidel ([`pgs`]) — and the solve policy that combines them
//! ([`policy`]). Its tests and benchmarks use `sim::synthetic`'s friction LCPs.

pub mod fb_newton;
pub mod io;
pub mod lemke;
pub mod lemke_sparse;
mod linsolve;
pub use linsolve::Factorisation;
pub mod matrix;
pub mod pgs;
pub mod policy;
pub mod problem;
pub mod report;
#[cfg(test)]
mod testing;

/// The scalar type of all numerics.
pub type Real = f64;

pub use matrix::{CscMatrix, DenseMatrix, Matrix};
pub use policy::{solve, Method, SolveOptions};
pub use problem::{Certificate, Lcp, LcpError};
pub use report::{SolveReport, Status};
