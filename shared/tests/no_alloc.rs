//! The FB Newton iteration loop must not allocate (docs/solver.md): count the allocations of a solve
//! with a counting global allocator, after a first solve has sized every buffer.

use shared::lcp::fb_newton::{FbNewton, NewtonParams};
use shared::lcp::{Factorisation, Lcp};
use shared::sim::synthetic::{friction_lcp, FrictionParams};

// The counting global allocator the library's unit tests use, compiled into this test too.
#[path = "../src/alloc_count.rs"]
mod alloc_count;
use alloc_count::allocations as count;

/// Allocations of a solve of `lcp` with q perturbed (other pivots than the sizing solve),
/// after a first solve of `lcp` itself has sized the buffers.
fn allocations_of_second_solve(lcp: &Lcp, kind: Factorisation) -> (usize, usize) {
    let mut fb = FbNewton::with_factorisation(lcp, kind);
    let z0 = vec![0.0; lcp.n()];
    let p = NewtonParams { tol: 1e-10, ..NewtonParams::default() };
    fb.solve(lcp, &z0, &p);
    let mut other = lcp.clone();
    for (i, q) in other.q.iter_mut().enumerate() {
        *q *= 1.0 + 0.05 * ((i * 7919 % 13) as f64 / 13.0 - 0.5);
    }
    let before = count();
    let out = fb.solve(&other, &z0, &p);
    (count() - before, out.iterations)
}

#[test]
fn dense_newton_iterations_do_not_allocate() {
    let lcp = friction_lcp(&FrictionParams { contacts: 60, seed: 4, ..Default::default() }).lcp;
    let (allocs, iterations) = allocations_of_second_solve(&lcp, Factorisation::Dense);
    assert!(iterations >= 3, "too easy a problem to test the loop ({iterations} iterations)");
    assert_eq!(allocs, 0, "{allocs} allocations in a solve of {iterations} iterations");
}

/// The simplicial sparse path: faer's numeric LU may grow its buffers when a pivot sequence
/// needs more fill than any before. On a sparse- and a dense-contact problem, a re-solve with
/// other data allocates at most a few times, never per iteration. (faer's supernodal LU, the
/// default `Sparse` on dense patterns, allocates in every factorisation: see linsolve.rs.)
#[test]
fn simplicial_sparse_newton_iterations_allocate_at_most_a_few_times() {
    for per_fibre in [2.0, 8.0] {
        let p = FrictionParams { contacts: 300, contacts_per_fibre: per_fibre, seed: 4, ..Default::default() };
        let lcp = friction_lcp(&p).lcp;
        let (allocs, iterations) = allocations_of_second_solve(&lcp, Factorisation::SparseSimplicial);
        assert!(iterations >= 3, "too easy a problem to test the loop ({iterations} iterations)");
        eprintln!("{per_fibre} contacts per fibre: {allocs} allocations in {iterations} iterations");
        assert!(allocs < iterations.min(4), "{allocs} allocations in a solve of {iterations} iterations");
        // For the record (docs/notes/2026-12-13-lcp-solver.md), not asserted: faer's own choice, which is supernodal on
        // the dense-contact pattern.
        let (allocs, iterations) = allocations_of_second_solve(&lcp, Factorisation::Sparse);
        eprintln!("  faer's choice: {allocs} allocations in {iterations} iterations");
    }
}
