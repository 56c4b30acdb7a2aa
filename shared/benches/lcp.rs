//! Criterion harness for the LCP solvers on seeded friction LCPs of ~300 contacts (1800
//! unknowns, n_d = 4), the size of one tuft sub-step's problem, at the paper's tolerance 1e-5.
//!
//! `cargo bench -p shared --bench lcp`. Problems are generated outside the timed part; the
//! iteration counts of each method are printed beside the times.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use shared::lcp::generator::{friction_lcp, FrictionParams};
use shared::lcp::{solve, Method, SolveOptions};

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
            let opts = SolveOptions { method, tol: 1e-5, ..SolveOptions::default() };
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

criterion_group!(benches, bench);
criterion_main!(benches);
