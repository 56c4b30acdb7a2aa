//! tuftsweep's library: the numerics (LCP solvers), and, in later stages, the fibre physics,
//! statistics and wire types. The binaries (`tuftsweep`, `tuftsweep-worker`) stay thin and
//! call into this crate.

pub mod lcp;
pub mod rng;
