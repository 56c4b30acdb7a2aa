//! tuftsweep's library: the numerics (LCP solvers), and, in later stages, the fibre physics,
//! statistics and wire types. The binaries (`tuftsweep`, `tuftsweep-worker`) stay thin and
//! call into this crate.

#[cfg(test)]
mod alloc_count;
pub mod budget;
pub mod config;
pub mod contact;
pub mod evaluate;
pub mod files;
pub mod geometry;
pub mod journal;
pub mod lcp;
pub mod model;
pub mod protocol;
pub mod rng;
pub mod sim;
pub mod stats;
pub mod sweep;
pub mod tuft;
