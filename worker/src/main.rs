//! `tuftsweep-worker`: the worker process of a sweep. Started by `tuftsweep run`, not by hand:
//! it pulls cases from its coordinator over iceoryx2, runs them with `shared`, and sends the
//! outcomes back (see `shared::protocol`).

use clap::Parser;

mod cases;
mod run;

/// The tuftsweep worker (started by `tuftsweep run`, not by hand).
#[derive(Parser, Debug)]
#[command(name = "tuftsweep-worker", version, about)]
pub struct Args {
    /// The run id of the coordinator (the iceoryx2 prefix and service root).
    #[arg(long)]
    run: String,
    /// This worker's id, given by the coordinator.
    #[arg(long)]
    worker: u32,
    /// The sweep's base case configuration (TOML); each case sets its speed and gauge on it.
    #[arg(long)]
    config: std::path::PathBuf,
    /// Each case's time limit, seconds (tuft generation included): a case still running then
    /// stops and is sent back as failed.
    #[arg(long)]
    case_time_limit_s: Option<f64>,
    /// The coordinator's pid: the worker is killed when its parent dies, and exits at once if its
    /// parent is already another process.
    #[arg(long)]
    coordinator_pid: Option<u32>,
    /// Announce this protocol version instead of the real one (tests of the handshake).
    #[arg(long, hide = true)]
    fake_protocol_version: Option<u32>,
    /// Sleep this long before each case (tests that kill a worker mid-sweep).
    #[arg(long, hide = true)]
    test_delay_ms: Option<u64>,
}

fn main() -> std::process::ExitCode {
    let args = Args::parse();
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()))
        .init();
    match run::run(&args) {
        Ok(run::End::NoMoreWork) => std::process::ExitCode::SUCCESS,
        Ok(run::End::CoordinatorGone) => std::process::ExitCode::from(3),
        Ok(run::End::Terminated) => std::process::ExitCode::from(130),
        Err(e) => {
            let bad_input = e.chain().any(|c| c.is::<run::Rejected>());
            eprintln!("tuftsweep-worker {}: error: {e:#}", args.worker);
            std::process::ExitCode::from(if bad_input { 2 } else { 1 })
        }
    }
}
