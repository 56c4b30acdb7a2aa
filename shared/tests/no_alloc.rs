//! The FB Newton iteration loop must not allocate (SOLVER.md): count the allocations of a solve
//! with a counting global allocator, after a first solve has sized every buffer.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use shared::lcp::fb_newton::{FbNewton, NewtonParams};
use shared::lcp::generator::{friction_lcp, FrictionParams};
use shared::lcp::{Factorisation, Lcp};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

#[allow(unsafe_code)]
// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_of_second_solve(lcp: &Lcp, kind: Factorisation) -> (usize, usize) {
    let mut fb = FbNewton::with_factorisation(lcp, kind);
    let z0 = vec![0.0; lcp.n()];
    let p = NewtonParams { tol: 1e-10, ..NewtonParams::default() };
    fb.solve(lcp, &z0, &p);
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let out = fb.solve(lcp, &z0, &p);
    (ALLOCATIONS.load(Ordering::Relaxed) - before, out.iterations)
}

#[test]
fn newton_iterations_do_not_allocate() {
    let lcp = friction_lcp(&FrictionParams { contacts: 60, seed: 4, ..Default::default() }).lcp;
    for kind in [Factorisation::Dense, Factorisation::Sparse] {
        let (allocs, iterations) = allocations_of_second_solve(&lcp, kind);
        assert!(iterations >= 3, "{kind:?}: too easy a problem to test the loop ({iterations} iterations)");
        assert_eq!(allocs, 0, "{kind:?}: {allocs} allocations in a solve of {iterations} iterations");
    }
}
