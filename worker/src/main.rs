//! `tuftsweep-worker`: the worker process of a sweep.
//!
//! The sweep protocol over iceoryx2 arrives with the sweep issue; until then the worker only
//! reports its version, so that the coordinator and the tests can already find the binary beside
//! the coordinator's. Running it without `--version` says so and exits non-zero rather than
//! pretending to work.

use clap::Parser;

/// The tuftsweep worker (started by `tuftsweep run`, not by hand).
#[derive(Parser, Debug)]
#[command(name = "tuftsweep-worker", version, about)]
struct Args {}

fn main() -> std::process::ExitCode {
    let _args = Args::parse();
    eprintln!(
        "tuftsweep-worker: the sweep protocol is not built yet; workers are started by `tuftsweep run` (issue 4)"
    );
    std::process::ExitCode::from(1)
}
