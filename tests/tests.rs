//! End-to-end tests: they run the real `tuftsweep` binary.
//!
//! The binary is found through `TUFTSWEEP_BIN`, else beside this test executable
//! (`target/<profile>/tuftsweep`); build it first (`cargo build --workspace`).

mod bench_cli;
mod case_cli;
mod common;
mod fuzz_cli;
mod hostile_cli;
mod lcp_cli;
mod slurm_cli;
mod study_cli;
mod sweep_cli;
