//! Problem families shared by the unit tests of the solvers.

use crate::lcp::matrix::{DenseMatrix, Matrix};
use crate::lcp::problem::Lcp;
use crate::rng::Rng;

/// Murty's upper-triangular problem of size n (1 on the diagonal, 2 above) with
/// q_i = −(2ⁿ⁺¹ − 2ⁱ⁺¹), as in `lcp_exp_murty2.dat` for n = 6: Lemke takes 2ⁿ − 1 pivots and
/// the unique solution is 2ⁿ e_n.
pub fn murty(n: usize) -> Lcp {
    let mut m = DenseMatrix::zeros(n, n);
    for i in 0..n {
        m.set(i, i, 1.0);
        for j in i + 1..n {
            m.set(i, j, 2.0);
        }
    }
    let top = 2f64.powi(n as i32 + 1);
    let q = (0..n).map(|i| -(top - 2f64.powi(i as i32 + 1))).collect();
    Lcp::new(Matrix::Dense(m), q).unwrap_or_else(|_| unreachable!())
}

/// A random P-matrix problem: M = S + K with S SPD (AᵀA + I) and K skew, so M + Mᵀ ≻ 0.
pub fn random_p_matrix_lcp(n: usize, seed: u64) -> Lcp {
    let mut r = Rng::new(seed);
    let a: Vec<f64> = (0..n * n).map(|_| r.normal()).collect();
    let mut m = DenseMatrix::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            let s: f64 = (0..n).map(|k| a[k * n + i] * a[k * n + j]).sum::<f64>() / n as f64;
            m.set(i, j, s + if i == j { 1.0 } else { 0.0 });
        }
    }
    for i in 0..n {
        for j in i + 1..n {
            let k = r.range(-1.0, 1.0);
            m.set(i, j, m.get(i, j) + k);
            m.set(j, i, m.get(j, i) - k);
        }
    }
    let q = (0..n).map(|_| r.range(-5.0, 5.0)).collect();
    Lcp::new(Matrix::Dense(m), q).unwrap_or_else(|_| unreachable!())
}

/// A random SPD problem M = AᵀA/n + 0.1 I.
pub fn random_spd_lcp(n: usize, seed: u64) -> Lcp {
    let mut r = Rng::new(seed);
    let a: Vec<f64> = (0..n * n).map(|_| r.normal()).collect();
    let mut m = DenseMatrix::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            let s: f64 = (0..n).map(|k| a[k * n + i] * a[k * n + j]).sum::<f64>() / n as f64;
            m.set(i, j, s + if i == j { 0.1 } else { 0.0 });
        }
    }
    let q = (0..n).map(|_| r.range(-5.0, 5.0)).collect();
    Lcp::new(Matrix::Dense(m), q).unwrap_or_else(|_| unreachable!())
}
