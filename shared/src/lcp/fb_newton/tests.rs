use proptest::prelude::*;
use proptest::test_runner::RngSeed;

use super::*;
use crate::lcp::matrix::{DenseMatrix, Matrix};
use crate::lcp::testing::{murty, random_p_matrix_lcp};

proptest! {
    // A fixed seed: the same cases on every run.
    #![proptest_config(ProptestConfig { rng_seed: RngSeed::Fixed(0xfb), ..ProptestConfig::default() })]

    /// φ's gradient matches central differences away from the kink at (0, 0).
    #[test]
    fn fb_gradient_matches_finite_differences(a in -10.0f64..10.0, b in -10.0f64..10.0) {
        prop_assume!(a.hypot(b) > 1e-2);
        let h = 1e-6;
        let (ga, gb) = fb_gradient(a, b);
        let fa = (fb(a + h, b) - fb(a - h, b)) / (2.0 * h);
        let fbb = (fb(a, b + h) - fb(a, b - h)) / (2.0 * h);
        // Central differences: error O(h² φ''') with φ''' ~ 1/r²; plus rounding ε/h ≈ 1e-10.
        prop_assert!((ga - fa).abs() < 1e-6 && (gb - fbb).abs() < 1e-6, "{ga} {fa} {gb} {fbb}");
    }

    /// The Jacobian H = diag(D_a) + diag(D_b) M of Φ(z) = φ(z, Mz + q) matches finite
    /// differences of Φ at points with no degenerate index.
    #[test]
    fn newton_jacobian_matches_finite_differences(seed in 0u64..1000) {
        let lcp = random_p_matrix_lcp(6, seed);
        let mut rng = crate::rng::Rng::new(seed + 7);
        let z: Vec<f64> = (0..6).map(|_| rng.range(-2.0, 2.0)).collect();
        let phi = |z: &[f64]| {
            let mut w = vec![0.0; 6];
            lcp.w(z, &mut w);
            z.iter().zip(&w).map(|(&a, &b)| fb(a, b)).collect::<Vec<_>>()
        };
        let mut w = vec![0.0; 6];
        lcp.w(&z, &mut w);
        prop_assume!(z.iter().zip(&w).all(|(a, b)| a.hypot(*b) > 1e-2));
        let h = 1e-6;
        for j in 0..6 {
            let (mut zp, mut zm) = (z.clone(), z.clone());
            zp[j] += h;
            zm[j] -= h;
            let (pp, pm) = (phi(&zp), phi(&zm));
            for i in 0..6 {
                let (da, db) = fb_gradient(z[i], w[i]);
                let hij = db * lcp.m.get(i, j) + if i == j { da } else { 0.0 };
                let fd = (pp[i] - pm[i]) / (2.0 * h);
                prop_assert!((hij - fd).abs() < 1e-5 * (1.0 + hij.abs()), "H[{i},{j}] = {hij}, fd {fd}");
            }
        }
    }

    /// On random P-matrix problems Newton converges and the certificate holds.
    #[test]
    fn certificates_on_p_matrix_problems(seed in 0u64..10_000, n in 2usize..40) {
        let lcp = random_p_matrix_lcp(n, seed);
        let (z, out) = solve_from_zero(&lcp, &NewtonParams { tol: 1e-10, ..Default::default() });
        prop_assert_eq!(out.termination, Termination::Converged);
        // Tolerance basis: error ≤ 1e-10 · max(‖q‖, 1) bounds each |min(z_i, w_i)|; the products
        // z_i w_i are then bounded by that times the solution's size (≤ 1e3 here).
        let tol = 1e-10 * lcp.error_scale() * 1e3;
        let cert = lcp.certificate(&z, tol);
        prop_assert!(cert.holds(), "{:?}", cert);
    }
}

#[test]
fn murty_family_is_easy_for_newton() {
    for n in [6, 16] {
        let lcp = murty(n);
        let (z, out) = solve_from_zero(&lcp, &NewtonParams { tol: 1e-12, ..Default::default() });
        assert_eq!(out.termination, Termination::Converged, "n = {n}: {out:?}");
        // The unique solution is 2ⁿ e_n.
        let scale = (1u64 << n) as f64;
        for (i, &zi) in z.iter().enumerate() {
            let expect = if i == n - 1 { scale } else { 0.0 };
            assert!((zi - expect).abs() <= 1e-9 * scale, "z[{i}] = {zi}");
        }
        assert!(out.iterations < 60, "{}", out.iterations);
    }
}

#[test]
fn a_warm_start_at_the_solution_takes_no_iteration() {
    let m = DenseMatrix::from_rows(&[&[2.0, 1.0], &[1.0, 2.0]]);
    let lcp = Lcp::new(Matrix::Dense(m), vec![-5.0, -6.0]).unwrap();
    let mut s = FbNewton::new(&lcp);
    let out = s.solve(&lcp, &[4.0 / 3.0, 7.0 / 3.0], &NewtonParams::default());
    assert_eq!((out.termination, out.iterations), (Termination::Converged, 0));
}

#[test]
fn degenerate_start_is_handled() {
    // z = 0 with q = 0 rows: every index of those rows is degenerate at the start.
    let m = DenseMatrix::from_rows(&[&[1.0, -1.0, 0.0], &[-1.0, 2.0, 0.0], &[0.0, 0.0, 1.0]]);
    let lcp = Lcp::new(Matrix::Dense(m), vec![0.0, 0.0, -1.0]).unwrap();
    let (z, out) = solve_from_zero(&lcp, &NewtonParams { tol: 1e-12, ..Default::default() });
    assert_eq!(out.termination, Termination::Converged, "{out:?}");
    assert!(z.iter().all(|v| v.is_finite()));
    assert!((z[2] - 1.0).abs() < 1e-12);
}

/// Regression: a separated friction contact leaves its slack γ undetermined, so H is singular
/// exactly there; the solver used to fall back to gradient steps at every iteration from a warm
/// start (hundreds of iterations). With the regularised direction it converges quadratically.
#[test]
fn warm_start_with_separated_contacts_converges_quadratically() {
    use crate::sim::synthetic::{friction_lcp, FrictionParams};
    let g = friction_lcp(&FrictionParams { contacts: 40, seed: 3, ..Default::default() });
    let (z_star, out) = solve_from_zero(&g.lcp, &NewtonParams { tol: 1e-10, max_iter: 200, ..Default::default() });
    // The reference may come from any method; get it to 1e-10 with the policy if Newton alone
    // cannot.
    let z_star = if out.termination == Termination::Converged {
        z_star
    } else {
        let opts =
            crate::lcp::SolveOptions { tol: 1e-10, warmup: crate::lcp::policy::Warmup::GENERAL, ..Default::default() };
        crate::lcp::policy::solve(&g.lcp, &opts).z
    };
    let mut next = g.lcp.clone();
    let mut rng = crate::rng::Rng::new(99);
    for q in &mut next.q {
        *q *= 1.0 + 0.01 * rng.normal();
    }
    let mut s = FbNewton::new(&next);
    let out = s.solve(&next, &z_star, &NewtonParams { tol: 1e-8, ..Default::default() });
    assert_eq!(out.termination, Termination::Converged, "{out:?}");
    assert!(out.iterations <= 10 && out.gradient_steps == 0, "{out:?}");
    assert!(out.regularised_steps > 0, "the problem no longer exercises the singular case");
}
