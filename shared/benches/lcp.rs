//! Criterion harness for the LCP solvers on seeded friction LCPs of ~300 contacts (1800
//! unknowns, n_d = 4), the size of one tuft sub-step's problem, at the paper's tolerance 1e-5.
//!
//! `cargo bench -p shared --bench lcp`. Problems are generated outside the timed part; the
//! iteration counts of each method are printed beside the times.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use shared::lcp::fb_newton::{FbNewton, NewtonParams};
use shared::lcp::policy::Warmup;
use shared::lcp::{solve, Factorisation, Method, SolveOptions};
use shared::sim::synthetic::{friction_lcp, FrictionParams};

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("friction_1800");
    group.sample_size(10);
    for (label, per_fibre) in [("sparse", 2.0), ("dense", 8.0)] {
        let p = FrictionParams {
            contacts: 300,
            directions: 4,
            contacts_per_fibre: per_fibre,
            seed: 11,
            ..Default::default()
        };
        let lcp = friction_lcp(&p).lcp;
        for (method, name) in [(Method::Auto, "auto"), (Method::FbNewton, "fb-newton"), (Method::Pgs, "pgs")] {
            let opts = SolveOptions { method, tol: 1e-5, warmup: Warmup::GENERAL, ..SolveOptions::default() };
            let r = solve(&lcp, &opts);
            eprintln!(
                "{label}/{name}: n = {}, {:?}, error {:.2e}, {} iterations",
                r.n, r.status, r.error, r.iterations
            );
            group.bench_with_input(BenchmarkId::new(name, label), &lcp, |b, lcp| b.iter(|| solve(lcp, &opts)));
        }
    }
    group.finish();
}

/// Dense against sparse LU (faer's choice, and forced simplicial) inside FB Newton: the
/// evidence for `linsolve::choose` and for keeping faer's supernodal path. Time per
/// solve of a fixed number of Newton iterations (5, stagnation off), so the ratio is the ratio
/// of per-iteration costs.
fn factorisation(c: &mut Criterion) {
    let mut group = c.benchmark_group("newton_5_iterations");
    group.sample_size(10);
    for contacts in [20, 100, 300] {
        for (label, per_fibre) in [("sparse", 2.0), ("dense", 8.0)] {
            let p = FrictionParams {
                contacts,
                directions: 4,
                contacts_per_fibre: per_fibre,
                seed: 5,
                ..Default::default()
            };
            let lcp = friction_lcp(&p).lcp;
            let fill = lcp.m.nnz() as f64 / (lcp.n() * lcp.n()) as f64;
            eprintln!("n = {} {label} contact: M {:.0} % full", lcp.n(), 100.0 * fill);
            let params =
                NewtonParams { tol: 0.0, max_iter: 5, stagnation_window: usize::MAX, ..NewtonParams::default() };
            let z0 = vec![0.0; lcp.n()];
            for kind in [Factorisation::Dense, Factorisation::Sparse, Factorisation::SparseSimplicial] {
                let mut fb = FbNewton::with_factorisation(&lcp, kind);
                let id = BenchmarkId::new(format!("{kind:?}"), format!("{}-{label}", lcp.n()));
                group.bench_function(id, |b| b.iter(|| fb.solve(&lcp, &z0, &params)));
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench, factorisation);
criterion_main!(benches);
