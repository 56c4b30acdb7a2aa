//! tuftsweep's library: every piece of numerics (the LCP solver), physics (the fibre scene, one
//! case end to end, virtual tufts), statistics, the sweep's plan and journal, and the wire types;
//! the binaries (`tuftsweep`, `tuftsweep-worker`) stay thin and call into it. ARCHITECTURE.md
//! draws its modules and their dependencies; docs/model.md is the model they implement.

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
